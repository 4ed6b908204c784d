#include "manylight/kind_vpl.h"

#include <algorithm>

#include "manylight/emitter_samples.h"
#include "manylight/vsl.h"

namespace vslcuts {

namespace {

class VplKind : public LightKind {
 public:
  explicit VplKind(const VplParams& p) : p_(p) {}
  const char* name() const override { return "vpl"; }

  void prepare(const Scene& scene, std::vector<VirtualLight>& lights, nlohmann::json& stats) override {
    for (VirtualLight& l : lights) l.radius = 0;  // points, for the cut bounds
    if (p_.emitsDiffuseOnly()) {
      // A thin wall's transmission half has no diffuse lobe: as a diffuse emitter it is black.
      lights.erase(
          std::remove_if(lights.begin(), lights.end(), [](const VirtualLight& l) { return l.bsdf.complementFresnel; }),
          lights.end());
      for (VirtualLight& l : lights) l.bsdf = ReflectionBsdf::lambert(l.bsdf.diffuse);
    }
    clamp_ = p_.clamp;
    if (p_.clampMode != ClampMode::None && !(clamp_ > 0)) {
      // Automatic clamp: what an average light gives at distance d_c on a white Lambertian
      // receiver at normal incidence, Phi_avg / (pi^2 d_c^2) (Lambert at both ends); b = 1 / d_c^2.
      double dc = std::max(1e-6, double(p_.autoClampDistance()) * scene.bounds().diagonal());
      // Over the indirect lights: emitter samples (depth 0, `--direct cut`) are not clamped.
      double flux = 0;
      size_t n = 0;
      for (const VirtualLight& l : lights)
        if (l.depth > 0) flux += luminance(l.flux), ++n;
      double avg = n == 0 ? 0.0 : flux / double(n);
      clamp_ = p_.clampMode == ClampMode::Geometry ? float(1.0 / (dc * dc)) : float(avg / (kPi * kPi * dc * dc));
    }
    clamp_ *= p_.clampScale;
    stats["clamp_value"] = clamp_;
  }

  Spectrum eval(const VirtualLight& l, const ShadingPoint& x, Rng&, RayCounters&) const override {
    if (l.emitter != EmitterKind::Surface) return emitterContribution(l, x);     // punctual: exact
    if (l.depth == 0) return vplContribution(l, x.si.p, x.frame, x.bsdf, x.wo);  // direct light: exact
    if (p_.clampMode == ClampMode::Geometry) {
      // Kollig-Keller: the geometry term G = cos_x cos_l / d^2 is clamped to b.
      Vec3 d = l.p - x.si.p;
      float d2 = glm::dot(d, d);
      if (!(d2 > 0)) return Spectrum(0);
      Vec3 w = d / std::sqrt(d2);
      Vec3 wx = x.frame.toLocal(w), wl = l.frame.toLocal(-w);
      if (wx.z <= 0 || wl.z <= 0) return Spectrum(0);
      float g = std::min(wx.z * wl.z / d2, clamp_);
      return l.flux * x.bsdf.eval(x.wo, wx) * l.bsdf.eval(l.wIn, wl) * g;
    }
    Spectrum c = vplContribution(l, x.si.p, x.frame, x.bsdf, x.wo);
    if (p_.clampMode == ClampMode::Term) {
      float lum = luminance(c);
      if (lum > clamp_) c *= clamp_ / lum;
    }
    return c;
  }

  float exact(const VirtualLight& l, const ShadingPoint& x, Rng&) const override {
    if (l.emitter != EmitterKind::Surface) return luminance(emitterContribution(l, x));
    return luminance(vplContribution(l, x.si.p, x.frame, x.bsdf, x.wo));
  }

 private:
  VplParams p_;
  float clamp_ = 0;
};

}  // namespace

std::unique_ptr<LightKind> makeVplKind(const VplParams& p) { return std::make_unique<VplKind>(p); }

}  // namespace vslcuts
