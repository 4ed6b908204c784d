#include "integrator/progressive.h"

#include "core/error.h"
#include "core/rng.h"

namespace vslcuts {

double radiusScaleSquared(int j, double alpha) {
  double s2 = 1;
  for (int k = 2; k <= j; ++k) s2 *= (k - 1 + alpha) / k;
  return s2;
}

MethodParams iterationParams(const MethodParams& base, int i, double alpha) {
  MethodParams p = base;
  if (i <= 0) return p;
  // A light set of its own: light paths, emitter samples, tree representatives and MRCS choices
  // all derive from the trace seed.
  p.trace.seed = hashCombine(base.trace.seed ^ 0x70726f6772657373ULL, uint64_t(i));
  const double s2 = radiusScaleSquared(i + 1, alpha);
  p.radius.shrink = base.radius.shrink * float(std::sqrt(s2));
  p.many.vpl.clampScale = base.many.vpl.clampScale * float(1.0 / s2);
  return p;
}

ProgressiveSource::ProgressiveSource(const Scene& scene, const MethodParams& base, double alpha)
    : scene_(scene), base_(base), alpha_(alpha) {
  if (!(alpha > 0 && alpha < 1)) throw InputError("--radius-alpha", "must lie in (0, 1)");
  const MethodInfo& info = methodInfo(base.method);
  if (!info.kind) throw InputError("--method", base.method + " has no light set to renew per iteration");
  aovNames_ = info.gatherer->make(base)->aovNames();
}

const Integrator& ProgressiveSource::integrator(int iteration) {
  current_.reset();  // one light set in memory at a time
  prepare_ = nlohmann::json();
  if (methodInfo(base_.method).automatic) {
    if (!choice_) choice_ = std::make_unique<AutoChoice>(chooseEstimators(scene_, base_, alpha_));
    current_ = makeTiledIntegrator(scene_, *choice_, iterationParams(base_, iteration, alpha_), &prepare_);
    return *current_;
  }
  current_ = makeIntegrator(scene_, iterationParams(base_, iteration, alpha_), &prepare_);
  return *current_;
}

}  // namespace vslcuts
