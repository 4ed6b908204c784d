#include "manylight/knn.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <flann/flann.hpp>

#include "core/interrupt.h"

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
  // Queries in Morton order: consecutive queries walk the same part of the k-d tree, which then
  // stays in the caches (the lights come in light-path order, scattered over the scene: at 10^7
  // lights the search in that order was cache-bound). Each query's answer does not depend on the
  // order, so neither do the radii.
  Vec3 lo(kInf), hi(-kInf);
  for (const Vec3& p : points) lo = glm::min(lo, p), hi = glm::max(hi, p);
  const Vec3 ext = glm::max(hi - lo, Vec3(1e-30f));
  std::vector<uint64_t> keyed(n);  // Morton code << 32 | point index
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) {
        keyed[i] = uint64_t(mortonCode(points[i], lo, ext)) << 32 | uint64_t(i);
      }
    });
    tbb::parallel_sort(keyed.begin(), keyed.end());
  });
  const size_t chunk = 4096;
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, chunk), [&](const tbb::blocked_range<size_t>& r) {
      if (interruptRequested()) return;  // checked after the search (results unused)
      size_t m = r.size();
      std::vector<float> qs(3 * m);
      for (size_t i = 0; i < m; ++i) {
        const Vec3& p = points[uint32_t(keyed[r.begin() + i])];
        qs[3 * i] = p.x, qs[3 * i + 1] = p.y, qs[3 * i + 2] = p.z;
      }
      std::vector<size_t> idx(m * kk);
      std::vector<float> dist(m * kk);
      flann::Matrix<float> q(qs.data(), m, 3);
      flann::Matrix<size_t> mi(idx.data(), m, kk);
      flann::Matrix<float> md(dist.data(), m, kk);
      flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
      sp.cores = 1;
      index.knnSearch(q, mi, md, size_t(kk), sp);
      // Sorted squared distances; the query itself is one of the zero-distance entries.
      for (size_t i = 0; i < m; ++i) out[uint32_t(keyed[r.begin() + i])] = std::sqrt(std::max(0.0f, md[i][kk - 1]));
    });
  });
  checkInterrupt("the k-nearest-neighbour search");
  return out;
}

}  // namespace vslcuts
