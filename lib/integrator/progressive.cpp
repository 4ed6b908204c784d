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
  // The kind's schedule (the path tracer has none).
  if (const LightKindInfo* kind = methodInfo(base.method).kind)
    kind->iterate(p, base, radiusScaleSquared(i + 1, alpha));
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
  const MethodInfo& info = methodInfo(base_.method);
  const bool automatic = info.automatic;
  if (automatic && !choice_) {
    choice_ = std::make_unique<AutoChoice>(chooseEstimators(scene_, base_, alpha_));
    // The pilot probed the cut's floor on its first light set: every iteration reuses it.
    if (choice_->floorMean >= 0) base_.many.cut.floorMean = choice_->floorMean;
  }
  auto make = [&](int i) {
    const MethodParams p = iterationParams(base_, i, alpha_);
    return automatic ? makeTiledIntegrator(scene_, *choice_, p, &prepare_) : makeIntegrator(scene_, p, &prepare_);
  };
  // The cut's threshold floor is a fraction of the image's mean luminance, probed with cuts
  // before the render (gather_cut.cpp): the same quantity in every iteration, so it is probed on
  // iteration 0's light set alone and reused (the probe cost 60 of a 90-ms preparation of 10^4
  // lights). A render resumed at a later iteration first builds iteration 0 for it, so that its
  // floor, and its image, are those of the render it continues. Only the cut gatherer probes
  // (other methods' resumes build no extra light set).
  const bool cuts =
      info.usesOption("--cut-floor") && (!automatic || choice_->uses(Estimator::A) || choice_->uses(Estimator::B));
  if (!floorProbed_ && cuts && base_.many.cut.floorMean < 0 && base_.many.cut.floorFraction > 0) {
    floorProbed_ = true;
    current_ = make(0);
    // Without a cut gatherer, or with too few lights for a tree, there is nothing to reuse.
    if (prepare_.contains("threshold_floor"))
      base_.many.cut.floorMean = prepare_["threshold_floor"]["probe_mean_luminance"].get<float>();
    if (iteration == 0) return *current_;
    current_.reset();
    prepare_ = nlohmann::json();
  }
  current_ = make(iteration);
  return *current_;
}

}  // namespace vslcuts
