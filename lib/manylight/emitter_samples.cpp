#include "manylight/emitter_samples.h"

#include <algorithm>
#include <cmath>

#include "core/rng.h"

namespace vslcuts {

size_t defaultEmitterSamples(const Scene& scene) {
  return std::max<size_t>(4096, scene.lights.emissiveTris.size());
}

size_t appendEmitterSamples(const Scene& scene, size_t count, uint64_t seed, float rMin, float rMax,
                            std::vector<VirtualLight>& out) {
  const LightSet& ls = scene.lights;
  size_t added = 0;
  out.reserve(out.size() + count);
  for (size_t k = 0; k < count; ++k) {
    Rng rng = Rng::forKey(seed ^ 0x6469726563745f73ULL, k);
    float uLight = float((double(k) + rng.uniform()) / double(count));
    size_t i;
    float pl;
    if (!ls.choose(std::min(uLight, 0.99999994f), &i, &pl) || i >= ls.emissiveTris.size()) continue;
    float u0 = rng.uniform(), u1 = rng.uniform(), us = rng.uniform();
    AreaPoint a = ls.sampleAreaPoint(scene, i, Vec2(u0, u1), us);
    if (isBlack(a.Le) || !(pl > 0)) continue;
    VirtualLight l;
    l.p = a.p;
    l.frame = Frame::fromNormal(a.n);
    l.wIn = Vec3(0, 0, 1);
    l.bsdf = Bsdf::lambert(Spectrum(1));
    l.flux = a.Le * float(kPi * double(a.area) * a.sides / (double(count) * pl));
    l.ng = a.n;
    l.depth = 0;
    if (rMax > 0) {
      double expected = std::max(1.0, double(count) * pl);
      l.radius = std::clamp(float(std::sqrt(double(a.area) / (kPi * expected))), rMin, rMax);
    }
    out.push_back(l);
    ++added;
  }
  return added;
}

}  // namespace vslcuts
