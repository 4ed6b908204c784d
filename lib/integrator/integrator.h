// What every integrator shares: per-thread counters and the per-sample entry point.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/counters.h"
#include "core/rng.h"
#include "core/sampler.h"
#include "scene/scene.h"

namespace vslcuts {

// Russian roulette on a camera path of throughput beta (from the roulette's depth on): the path
// goes on with this probability and beta is divided by it (unbiased for any probability in
// (0, 1]). sqrt of the throughput's largest component, as Blender Cycles does, where pbrt takes
// the component itself: in a bright closed room the light still to come after a few bounces is
// not small when the throughput is, and ending those paths early cost more noise than their
// rays (measured: docs/benchmarks/sampling.md, "Russian roulette").
inline float rouletteSurvival(const Spectrum& beta) { return std::min(1.0f, std::sqrt(maxComponent(beta))); }

// The longest camera path of any integrator (--max-depth -1 means up to this): guards against a
// pathological albedo of 1 where Russian roulette would not end a path.
constexpr int kMaxBounces = 1024;

// First-hit feature buffers, averaged over a pixel's samples; `extra` are the method's own
// layers (Integrator::aovNames, e.g. the cut size; kAovSlots, core/counters.h).
struct Aovs {
  Spectrum albedo{0};
  Vec3 normal{0};
  float depth = 0;
  float extra[kAovSlots] = {};
};

// Fills the feature buffers from the first shading point of a camera path.
inline void recordFirstHit(Aovs* aovs, const SurfaceBsdf& bsdf, const Frame& frame, const Vec3& woLocal, float t) {
  aovs->albedo = bsdf.albedoApprox(std::max(woLocal.z, 0.0f));
  aovs->normal = frame.n;
  aovs->depth = t;
}

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual const char* name() const = 0;
  // Radiance along a camera ray. `aovs` may be null.
  virtual Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters, Aovs* aovs) const = 0;
  // The same with the path's sample values from `sampler` (--sampler): an integrator that
  // assigns dimensions by purpose overrides it (the path tracer); the default draws all from
  // the path's stream, sampler.rng(). The camera's jitter took dimensions 0 and 1.
  virtual Spectrum LiSampled(const Scene& scene, const Ray& ray, Sampler& sampler, RayCounters& counters,
                             Aovs* aovs) const {
    return Li(scene, ray, sampler.rng(), counters, aovs);
  }
  // How many samples of one pixel the integrator evaluates together (the cut methods share one
  // light cut among them); 1: each sample alone.
  virtual int sampleGroup() const { return 1; }
  // The method's counter slots and extra AOV layers (see RayCounters, Aovs).
  virtual const StatNames& statNames() const {
    static const StatNames none;
    return none;
  }
  virtual std::vector<std::string> aovNames() const { return {}; }
  // The integrator that renders image tile `tile` (row-major, render_detail.h's kTile), and how
  // many of its paths, each with its own camera sample, make one of that tile's samples (their
  // mean): a composite (`--method auto`, integrator/auto_method.h) answers per tile.
  virtual const Integrator& forTile(int /*tile*/) const { return *this; }
  virtual int repeats() const { return 1; }
  // The method's own figures of a finished render (from its counter slots); `full` adds costly
  // diagnostics. Merged into the run's JSON (integrator/run_report.h).
  virtual nlohmann::json report(const RayCounters& /*counters*/, bool /*full*/) const {
    return nlohmann::json::object();
  }
  // Radiance of n camera rays of one pixel: `rngs[k]` is sample k's stream, `groupRng` the
  // group's own; `aovs` is null or n entries. The default evaluates each ray alone.
  virtual void LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& /*groupRng*/, RayCounters& counters,
                       Aovs* aovs, Spectrum* out) const {
    for (int k = 0; k < n; ++k) out[k] = Li(scene, rays[k], rngs[k], counters, aovs ? &aovs[k] : nullptr);
  }
};

}  // namespace vslcuts
