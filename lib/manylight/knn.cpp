#include "manylight/knn.h"

#include "core/interrupt.h"

#include <flann/flann.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace vslcuts {

std::vector<float> kthNeighbourDistances(const std::vector<Vec3>& points, int k, int threads) {
  size_t n = points.size();
  std::vector<float> out(n, kInf);
  if (n < 2 || k < 1) return out;
  int kk = int(std::min<size_t>(size_t(k), n - 1)) + 1;  // + the point itself
  // FLANN reads the points where they are (three packed floats each) and, without reordering,
  // keeps no copy of them: the index adds its permutation and nodes only (memory per light).
  static_assert(sizeof(Vec3) == 3 * sizeof(float), "Vec3 must be three packed floats");
  float* data = const_cast<float*>(&points[0].x);
  flann::Matrix<float> dataset(data, n, 3);
  flann::Index<flann::L2_Simple<float>> index(dataset, flann::KDTreeSingleIndexParams(12, false));
  index.buildIndex();
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  const size_t chunk = 4096;
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, chunk), [&](const tbb::blocked_range<size_t>& r) {
      if (interruptRequested()) return;  // checked after the search (results unused)
      size_t m = r.size();
      std::vector<size_t> idx(m * kk);
      std::vector<float> dist(m * kk);
      flann::Matrix<float> q(data + 3 * r.begin(), m, 3);
      flann::Matrix<size_t> mi(idx.data(), m, kk);
      flann::Matrix<float> md(dist.data(), m, kk);
      flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
      sp.cores = 1;
      index.knnSearch(q, mi, md, size_t(kk), sp);
      // Sorted squared distances; the query itself is one of the zero-distance entries.
      for (size_t i = 0; i < m; ++i) out[r.begin() + i] = std::sqrt(std::max(0.0f, md[i][kk - 1]));
    });
  });
  checkInterrupt("the k-nearest-neighbour search");
  return out;
}

}  // namespace vslcuts
