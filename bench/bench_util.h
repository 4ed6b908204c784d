// Shared by the benchmarks: random points on a scene's surfaces, for raw shadow-ray rates.
#pragma once

#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "scene/scene.h"

namespace vslcuts {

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

}  // namespace vslcuts
