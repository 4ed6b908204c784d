// Many-light integrators over a set of virtual lights: a light kind (VPL, VSL) and a gatherer
// (brute force, cuts, MRCS), see manylight/light_kind.h. Camera rays follow delta lobes to the
// first non-delta vertex x; there the emitted and the direct light are computed exactly (light +
// BSDF sampling with MIS) and the gatherer adds the virtual lights' indirect light. A light of
// light-path depth j serves x at depth k when j + k <= maxDepth, so --max-depth means what it
// means for the path tracer.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "integrator/integrator.h"
#include "manylight/gatherer.h"

namespace vslcuts {

struct ManyLightSetup {
  std::string name;      // the method's name
  int maxDepth = -1;
  uint64_t seed = 0;     // for the gatherer's own choices (tree representatives, MRCS)
  int width = 0, height = 0;  // the image, for gatherers that sample it before rendering
  int threads = 0;
  bool quiet = true;
  bool directByCut = false;  // the lights include emitter samples (depth 0): no sampled direct light
  bool environmentSampled = false;  // with directByCut: the environment alone is sampled per point
};

class ManyLightIntegrator : public Integrator {
 public:
  // Takes the lights by value: a kind may rewrite them (the baseline's diffuse emission).
  // `stats` receives the kind's and the gatherer's preparation figures.
  ManyLightIntegrator(const Scene& scene, std::vector<VirtualLight> lights, std::unique_ptr<LightKind> kind,
                      std::unique_ptr<Gatherer> gatherer, const ManyLightSetup& setup, nlohmann::json& stats);
  const char* name() const override { return setup_.name.c_str(); }
  Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters,
              Aovs* aovs) const override;
  int sampleGroup() const override { return gatherer_->sampleGroup(); }
  void LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& groupRng,
               RayCounters& counters, Aovs* aovs, Spectrum* out) const override;
  const StatNames& statNames() const override { return names_; }
  std::vector<std::string> aovNames() const override { return gatherer_->aovNames(); }
  // The kind's and the gatherer's figures of a finished render; `full` adds costly diagnostics
  // (the cut's bound slack).
  nlohmann::json report(const RayCounters& counters, bool full) const override;

  size_t lightCount() const { return lights_.size(); }
  const std::vector<VirtualLight>& lights() const { return lights_; }
  const Gatherer& gatherer() const { return *gatherer_; }
  size_t droppedForDepth() const { return droppedForDepth_; }

 private:
  // One camera path: emission, direct light and (deferred == null) the indirect light at every
  // non-delta vertex; otherwise those vertices are appended to `deferred` (with `direct` false
  // no direct light is computed: the points alone, for gatherers that sample the image).
  Spectrum tracePath(const Scene& scene, const Ray& ray, Rng* rng, RayCounters& counters, Aovs* aovs,
                     std::vector<ShadingPoint>* deferred) const;
  std::vector<VirtualLight> lights_;
  std::unique_ptr<LightKind> kind_;
  std::unique_ptr<Gatherer> gatherer_;
  ManyLightSetup setup_;
  StatNames names_;
  GatherContext ctx_;
  size_t droppedForDepth_ = 0;
};

}  // namespace vslcuts
