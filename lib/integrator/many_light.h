// Many-light integrators over a set of virtual lights, brute force (every light, every pixel):
// --method vpl (instant radiosity, the clamped baseline) and --method vsl (virtual spherical
// lights). Camera rays follow delta lobes to the first non-delta vertex x; there the emitted and
// the direct light are computed exactly (light + BSDF sampling with MIS) and the virtual lights
// add the indirect light. A light of light-path depth j serves x at depth k when j + k <= maxDepth,
// so --max-depth means what it means for the path tracer.
//
// | parameter                 | default | meaning                                                 |
// |---------------------------|---------|---------------------------------------------------------|
// | vpl.clampMode             | term    | term: min(C_i, c) on the luminance of each contribution; |
// |                           |         | geometry: G = cos cos / d^2 <= b (Kollig-Keller); none   |
// | vpl.clamp                 | auto    | c (term) or b (geometry); auto from clampDistance        |
// | vpl.clampDistance         | 0.05    | auto clamp: the value at distance 0.05 x scene diagonal  |
// | vpl.diffuseEmission       | true    | lights emit only their diffuse part (classic baseline)   |
// | vsl (see manylight/vsl.h) |         | MIS rounds, small-cone limit                             |
#pragma once

#include <memory>
#include <vector>

#include "integrator/integrator.h"
#include "manylight/lightcut.h"
#include "manylight/virtual_light.h"
#include "manylight/vsl.h"

namespace vslcuts {

enum class ManyLightMethod { Vpl, Vsl };
enum class ClampMode { None, Term, Geometry };

struct VplParams {
  ClampMode clampMode = ClampMode::Term;
  float clamp = 0;            // 0: automatic
  float clampDistance = 0.05f;  // in scene diagonals
  bool diffuseEmission = true;
};

struct ManyLightParams {
  ManyLightMethod method = ManyLightMethod::Vpl;
  int maxDepth = -1;
  bool cuts = false;          // light tree + per-pixel cuts instead of brute force
  CutParams cut;
  size_t treeThreshold = 16;  // at most this many lights: no tree, every light is evaluated
  LightTreeBuild treeBuild = LightTreeBuild::TopDown;
  uint64_t seed = 0;          // representative choice in the tree
  VplParams vpl;
  VslParams vsl;
};

class ManyLightIntegrator : public Integrator {
 public:
  // Takes the lights by value: the baseline's diffuse emission rewrites their BSDFs.
  ManyLightIntegrator(const Scene& scene, std::vector<VirtualLight> lights, const ManyLightParams& p);
  const char* name() const override;
  Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters,
              Aovs* aovs) const override;
  // The cut methods share one cut among cut.group samples of a pixel (not with --stochastic).
  int sampleGroup() const override;
  void LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& groupRng,
               RayCounters& counters, Aovs* aovs, Spectrum* out) const override;
  float clampValue() const { return clamp_; }
  size_t lightCount() const { return lights_.size(); }
  const std::vector<VirtualLight>& lights() const { return lights_; }
  const LightTree* tree() const { return tree_.get(); }
  size_t droppedForDepth() const { return droppedForDepth_; }

  // Slack of the cut bounds (cut methods): at up to `pixels` pixel centres of a width x height
  // image (a stratified grid), the cut is run with exact unoccluded per-light values and every
  // refined node's bound / exact contribution is collected. Costs pixels x lights evaluations.
  struct Slack {
    size_t points = 0, nodes = 0;
    double median = 0, p90 = 0;
  };
  Slack cutSlack(const Scene& scene, int width, int height, int pixels) const;

 private:
  // A shading point whose indirect light waits for the group's cut.
  struct GatherRecord {
    SurfaceInteraction si;
    Bsdf bsdf;
    Frame frame;
    Vec3 wo;
    Spectrum beta;
    float known;  // lum(beta x (direct + emission)) there
    int depth;
  };
  // One camera path: emission, direct light and (deferred == null) the indirect light at every
  // non-delta vertex; otherwise those vertices are appended to `deferred`.
  Spectrum tracePath(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters, Aovs* aovs,
                     std::vector<GatherRecord>* deferred) const;
  Spectrum indirect(const Scene& scene, const SurfaceInteraction& si, const Bsdf& bsdf,
                    const Frame& frame, const Vec3& wo, int depth, Rng& rng,
                    RayCounters& counters, float* cutSize, float known) const;
  Spectrum evalLight(const Scene& scene, const VirtualLight& l, const SurfaceInteraction& si,
                     const Bsdf& bsdf, const Frame& frame, const Vec3& wo, Rng& rng,
                     RayCounters& counters, VslStats& vs) const;
  std::vector<VirtualLight> lights_;
  ManyLightParams params_;
  float clamp_ = 0;
  std::unique_ptr<LightTree> tree_;
  size_t droppedForDepth_ = 0;
};

}  // namespace vslcuts
