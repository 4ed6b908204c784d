// What every integrator shares: per-thread counters and the per-sample entry point.
#pragma once

#include <algorithm>
#include <cstdint>

#include "core/rng.h"
#include "scene/scene.h"

namespace vslcuts {

struct RayCounters {
  uint64_t cameraRays = 0, bounceRays = 0, shadowRays = 0;
  uint64_t lightPairs = 0, misRounds = 0, vplFallbacks = 0, closedForm = 0;  // many-light
  uint64_t cuts = 0, cutNodes = 0, maxCutSize = 0, cutsCapped = 0;
  void operator+=(const RayCounters& o) {
    cameraRays += o.cameraRays;
    bounceRays += o.bounceRays;
    shadowRays += o.shadowRays;
    lightPairs += o.lightPairs;
    misRounds += o.misRounds;
    vplFallbacks += o.vplFallbacks;
    closedForm += o.closedForm;
    cuts += o.cuts;
    cutNodes += o.cutNodes;
    cutsCapped += o.cutsCapped;
    maxCutSize = std::max(maxCutSize, o.maxCutSize);
  }
};

// First-hit feature buffers, averaged over a pixel's samples.
struct Aovs {
  Spectrum albedo{0};
  Vec3 normal{0};
  float depth = 0;
  float cutSize = 0;  // light-cut nodes at the first shading point (cut methods)
};

// Fills the feature buffers from the first shading point of a camera path.
inline void recordFirstHit(Aovs* aovs, const Bsdf& bsdf, const Frame& frame, const Vec3& woLocal, float t) {
  aovs->albedo = bsdf.albedoApprox(std::max(woLocal.z, 0.0f));
  aovs->normal = frame.n;
  aovs->depth = t;
}

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual const char* name() const = 0;
  // Radiance along a camera ray. `aovs` may be null.
  virtual Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters,
                      Aovs* aovs) const = 0;
  // How many samples of one pixel the integrator evaluates together (the cut methods share one
  // light cut among them); 1: each sample alone.
  virtual int sampleGroup() const { return 1; }
  // Radiance of n camera rays of one pixel: `rngs[k]` is sample k's stream, `groupRng` the
  // group's own; `aovs` is null or n entries. The default evaluates each ray alone.
  virtual void LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& /*groupRng*/,
                       RayCounters& counters, Aovs* aovs, Spectrum* out) const {
    for (int k = 0; k < n; ++k) out[k] = Li(scene, rays[k], rngs[k], counters, aovs ? &aovs[k] : nullptr);
  }
};

}  // namespace vslcuts
