// Shared by the benchmarks: random points on a scene's surfaces (raw shadow-ray rates), metrics on
// a pixel subset (brute force is rendered on every k-th pixel in x and y).
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "image/metrics.h"
#include "scene/scene.h"

namespace vslcuts {

// "1,2.5,3" -> {1, 2.5, 3} (the benchmarks' comma-separated list options).
template <class T>
std::vector<T> parseList(const std::string& s) {
  std::vector<T> v;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) v.push_back(T(std::stod(tok)));
  return v;
}

// Area-uniform points on every triangle of a scene.
class SurfaceSampler {
 public:
  explicit SurfaceSampler(const Scene& scene) : scene_(scene) {
    std::vector<double> areas(scene.mesh.triMaterial.size());
    for (size_t t = 0; t < areas.size(); ++t) areas[t] = scene.triangleArea(uint32_t(t));
    dist_ = Distribution1D(areas);
  }
  Vec3 sample(Rng& rng, Vec3* n) const {
    uint32_t tri = uint32_t(dist_.sample(rng.uniform()));
    *n = scene_.triangleNormal(tri);
    return scene_.pointOnTriangle(tri, sampleUniformTriangle(Vec2(rng.uniform(), rng.uniform())));
  }

 private:
  const Scene& scene_;
  Distribution1D dist_;
};

// Metrics over the pixels of the subset only.
inline ImageMetrics subsetMetrics(const Image& a, const Image& b, int k) {
  int w = (a.width + k - 1) / k, h = (a.height + k - 1) / k;
  Image sa(w, h), sb(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        sa.at(x, y)[c] = a.at(x * k, y * k)[c];
        sb.at(x, y)[c] = b.at(x * k, y * k)[c];
      }
  return compareImages(sa, sb);
}

}  // namespace vslcuts
