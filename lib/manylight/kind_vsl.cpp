#include "manylight/kind_vsl.h"

#include "manylight/emitter_samples.h"

namespace vslcuts {

namespace {

class VslKind : public LightKind {
 public:
  explicit VslKind(const VslParams& p) : p_(p) {}
  const char* name() const override { return "vsl"; }

  void declareStats(StatNames& n) override {
    rounds_ = n.addSum("mis_rounds");
    fallbacks_ = n.addSum("vsl_vpl_fallbacks");
    closedForm_ = n.addSum("vsl_closed_form_pairs");
  }

  bool randomized() const override { return true; }
  Spectrum eval(const VirtualLight& l, const ShadingPoint& x, Rng& rng, RayCounters& c) const override {
    if (l.emitter != EmitterKind::Surface) return emitterContribution(l, x);  // punctual: a point
    VslStats vs;
    Spectrum v = vslContribution(l, x.si.p, x.frame, x.bsdf, x.wo, p_, rng, &vs);
    c.sum[rounds_] += vs.rounds;
    c.sum[fallbacks_] += vs.vplFallbacks;
    c.sum[closedForm_] += vs.closedForm;
    return v;
  }

  float exact(const VirtualLight& l, const ShadingPoint& x, Rng& rng) const override {
    if (l.emitter != EmitterKind::Surface) return luminance(emitterContribution(l, x));
    // Many rounds: the estimator's noise then only blurs the slack ratios.
    VslParams vp = p_;
    vp.minRounds = vp.maxRounds = 16;
    return luminance(vslContribution(l, x.si.p, x.frame, x.bsdf, x.wo, vp, rng));
  }

  void report(const RayCounters& c, uint64_t pairs, nlohmann::json& out) const override {
    out["mis_rounds_per_pair"] = pairs ? double(c.sum[rounds_]) / double(pairs) : 0.0;
    out["vsl_vpl_fallbacks"] = c.sum[fallbacks_];
    out["vsl_closed_form_pairs"] = c.sum[closedForm_];
  }

 private:
  VslParams p_;
  int rounds_ = 0, fallbacks_ = 0, closedForm_ = 0;
};

}  // namespace

std::unique_ptr<LightKind> makeVslKind(const VslParams& p) { return std::make_unique<VslKind>(p); }

}  // namespace vslcuts
