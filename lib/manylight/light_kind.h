// The two halves of a many-light method (the registry in integrator/methods.cpp pairs them):
//
// - a light kind (kind_vpl.cpp, kind_vsl.cpp) says how one virtual light lights a shading point
//   before visibility, and what the cut bounds need to know about its lights;
// - a gatherer (integrator/gather_*.cpp) chooses which lights a
//   shading point evaluates and how their values add up.
//
// Both declare their own counters and report their own figures; the integrator
// (integrator/many_light.h) traces the camera paths, adds the exact emission and direct light
// and hands the shading points to the gatherer.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/counters.h"
#include "core/rng.h"
#include "manylight/virtual_light.h"
#include "scene/scene.h"

namespace vslcuts {

// A non-delta vertex of a camera path, waiting for its indirect light.
struct ShadingPoint {
  SurfaceInteraction si;
  ReflectionBsdf bsdf;
  Frame frame;
  Vec3 wo;                   // local
  Spectrum beta;             // path throughput from the camera
  Spectrum known;            // direct light + emission there (not weighted): what a cut threshold already sees
  int depth;                 // 1 at the first hit
  bool transmitted = false;  // the transmission half of a transmitting point (frame turned over)
  // Keys the random numbers of each light's evaluation here (GatherContext::pairWith), so that a
  // pair's estimate does not depend on which gatherer asks, in which order, or how often.
  uint64_t key = 0;
};

class LightKind {
 public:
  virtual ~LightKind() = default;
  virtual const char* name() const = 0;
  virtual void declareStats(StatNames& /*names*/) {}
  // Once, on the final light set, before any evaluation (and before the gatherer builds its
  // tree); figures go to `stats`. The cut bounds read a light's shape from its radius (a sphere,
  // or a point at radius 0; lightcut.h): a kind whose value ignores the radius sets it to 0 here.
  virtual void prepare(const Scene& /*scene*/, std::vector<VirtualLight>& /*lights*/, nlohmann::json& /*stats*/) {}
  // Whether eval draws random numbers (the VSL cone integral): pairWith then keys them by the
  // point and the light.
  virtual bool randomized() const { return false; }
  // Light l's contribution at x before visibility, not weighted by x.beta.
  virtual Spectrum eval(const VirtualLight& l, const ShadingPoint& x, Rng& rng, RayCounters& c) const = 0;
  // The same without the estimator's noise or clamps, for bound-slack diagnostics (luminance).
  virtual float exact(const VirtualLight& l, const ShadingPoint& x, Rng& rng) const = 0;
  // The kind's figures of a finished render (from its counters).
  virtual void report(const RayCounters& /*c*/, uint64_t /*pairs*/, nlohmann::json& /*out*/) const {}
};

}  // namespace vslcuts
