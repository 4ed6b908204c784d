// Reference path tracer (--method pt).
//
// Unidirectional path tracing with next-event estimation. Area lights are sampled by power and
// combined with BSDF sampling by the power heuristic (Veach 1997); punctual lights are delta
// lights and only reached by NEE; delta BSDF lobes skip NEE. Russian roulette from rrDepth on,
// surviving with sqrt of the throughput (rouletteSurvival, integrator.h). maxDepth has pbrt's meaning: 1 = direct light
// only, 2 = one indirect bounce, -1 = unlimited (Russian roulette ends paths; a hard cap of
// kMaxBounces guards against a pathological albedo of 1).
//
// | parameter | default | meaning                                      |
// |-----------|---------|----------------------------------------------|
// | maxDepth  | -1      | longest path in segments, -1 = unlimited     |
// | rrDepth   | 3       | first depth at which Russian roulette starts |
#pragma once

#include "integrator/integrator.h"

namespace vslcuts {

struct PathParams {
  int maxDepth = -1;
  int rrDepth = 3;
};

class PathTracer : public Integrator {
 public:
  static constexpr int kMaxBounces = vslcuts::kMaxBounces;
  explicit PathTracer(const PathParams& p) : params_(p) {}
  const char* name() const override { return "pt"; }
  Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters, Aovs* aovs) const override;
  // Dimensions: the camera's 0 and 1, then kDimsPerBounce per bounce from kFirstBounceDim (the
  // light choice, the light's point, the BSDF's lobe and direction, Russian roulette).
  Spectrum LiSampled(const Scene& scene, const Ray& ray, Sampler& sampler, RayCounters& counters,
                     Aovs* aovs) const override;
  static constexpr uint32_t kFirstBounceDim = 2, kDimsPerBounce = 8;

 private:
  PathParams params_;
};

}  // namespace vslcuts
