#include "manylight/vsl.h"

#include "core/sampling.h"

namespace vslcuts {

namespace {
// Angular width of a BSDF's sharpest non-diffuse lobe (radians, roughly alpha); pi for diffuse.
double lobeWidth(const ReflectionBsdf& b) {
  if (b.model == BsdfModel::Diffuse) return kPi;
  if (b.model == BsdfModel::MetalRough && b.alphaX == 0) return kPi;  // delta part is not sampled here
  return std::max(1e-4, double(std::min(b.alphaX, b.alphaY)));
}
}  // namespace

VslCone vslCone(const Vec3& x, const Vec3& nx, const Vec3& y, double r) {
  VslCone c;
  // Float throughout: every step is a correctly rounded difference, product, quotient or square
  // root, each within a float's relative precision, and the cancellation-free 1 - cos keeps tiny
  // cones exact. (One reciprocal serves the axis and s.)
  Vec3 d = y - x;
  float dist = glm::length(d);
  c.dist = dist;
  float inv = dist > 0 ? 1.0f / dist : 0.0f;
  c.axis = dist > 0 ? d * inv : nx;
  if (dist <= r) {
    c.inside = true;
    c.cosMax = 0;
    c.oneMinusCos = 1;
    c.sinMax = 1;
    return c;
  }
  float s = float(r) * inv;
  float cm = std::sqrt(std::max(0.0f, (1 - s) * (1 + s)));
  c.sinMax = s;
  c.cosMax = cm;
  c.oneMinusCos = s * s / (1 + cm);
  return c;
}

Spectrum vplContribution(const VirtualLight& l, const Vec3& x, const Frame& fx, const ReflectionBsdf& bx,
                         const Vec3& woLocal) {
  glm::dvec3 dd = glm::dvec3(l.p) - glm::dvec3(x);
  double d2 = glm::dot(dd, dd);
  if (!(d2 > 0)) return Spectrum(0);
  Vec3 w = Vec3(dd / std::sqrt(d2));
  Vec3 wx = fx.toLocal(w), wl = l.frame.toLocal(-w);
  if (wx.z <= 0 || wl.z <= 0) return Spectrum(0);
  Spectrum f = bx.eval(woLocal, wx) * l.bsdf.eval(l.wIn, wl);
  return l.flux * f * float(double(wx.z) * wl.z / d2);
}

int vslRounds(const ReflectionBsdf& bx, const ReflectionBsdf& bl, double thetaMax, const VslParams& p) {
  // Cone samples miss a lobe narrower than the cone; when both lobes are narrow (and maybe
  // misaligned), neither BSDF technique covers the other's lobe either: add rounds in proportion
  // to how much sharper the wider of the two lobes is than the cone.
  double ratio = thetaMax / std::max(lobeWidth(bx), lobeWidth(bl));
  int n = p.minRounds + int(std::min(double(p.maxRounds), std::floor(ratio)));
  return std::max(p.minRounds, std::min(p.maxRounds, n));
}

Spectrum vslContribution(const VirtualLight& l, const Vec3& x, const Frame& fx, const ReflectionBsdf& bx,
                         const Vec3& wo, const VslParams& params, Rng& rng, VslStats* stats) {
  // A light on a surface reaches only its own side of it. Its sphere spreads where the light
  // is, but does not make it emit from behind the surface: a receiver behind the light's
  // tangent plane gets nothing. (Without this, receivers within r of a wall's far side got the
  // part of the cone integral whose directions leave the light's hemisphere backwards: light
  // through closed walls, ~0.4% of the open scene's mean in tests/leak_test.cpp.)
  if (!(glm::dot(glm::dvec3(x) - glm::dvec3(l.p), glm::dvec3(l.ng)) > 0)) return Spectrum(0);
  double r = l.radius;
  VslCone cone = vslCone(x, fx.n, l.p, r);
  if (!(r > 0) || (!cone.inside && cone.sinMax < params.vplLimit)) {
    // Exact small-cone limit: the integrand is constant over Omega and |Omega| / (pi r^2) -> 1/d^2.
    if (stats) ++stats->vplFallbacks;
    return vplContribution(l, x, fx, bx, wo);
  }
  // Whole cone below the receiver's horizon or outside the light's emitting hemisphere.
  const Vec3& nl = l.frame.n;
  if (glm::dot(fx.n, cone.axis) < -cone.sinMax || glm::dot(nl, -cone.axis) < -cone.sinMax) {
    if (stats) ++stats->culled;
    return Spectrum(0);
  }
  if (bx.model == BsdfModel::Diffuse && l.bsdf.model == BsdfModel::Diffuse) {
    double cx = glm::dot(fx.n, cone.axis), cl = -glm::dot(nl, cone.axis);
    if (cx >= cone.sinMax && cl >= cone.sinMax) {
      // Both cosines positive over the whole cone: the integral of (n_x.w)(m.w), m = -n_l, is
      // n_x^T (Integral of w w^T) m with Integral w w^T = A a a^T + B (I - a a^T) over the cone:
      // A = Integral cos^2 = 2 pi (1 - c^3) / 3, B = pi (1 - c)^2 (2 + c) / 3 (c = cos theta_max),
      // both written with 1 - c for precision. Exact; no sampling needed.
      double c = cone.cosMax, omc = cone.oneMinusCos;
      double A = 2 * kPi * omc * (1 + c + c * c) / 3, B = kPi * omc * omc * (2 + c) / 3;
      double nm = -double(glm::dot(fx.n, nl));
      double integral = A * cx * cl + B * (nm - cx * cl);
      if (stats) ++stats->closedForm;
      return l.flux * (l.bsdf.diffuse * bx.diffuse) * float(kInvPi * kInvPi * integral / (kPi * r * r));
    }
  }
  Frame coneFrame = Frame::fromNormal(cone.axis);
  double omega = cone.solidAngle();
  float pCone = float(1.0 / omega);
  auto inCone = [&](const Vec3& w) {
    // 1 - w.axis <= 1 - cos(theta_max), in the cancellation-free form for tiny cones.
    Vec3 lw = coneFrame.toLocal(w);
    if (cone.inside) return lw.z >= 0;
    if (lw.z <= 0) return false;
    double sin2 = double(lw.x) * lw.x + double(lw.y) * lw.y;
    double omc = sin2 / (1 + lw.z);
    return omc <= cone.oneMinusCos;
  };
  // A BSDF technique whose lobe is much wider than the cone almost never lands inside it: it is
  // left out of the mixture (zero samples, and its density out of the balance heuristic), which
  // keeps the estimator unbiased and saves its sample and pdf evaluations.
  // So is one whose density is so low in the cone that its samples almost never land there:
  // when |Omega| max_Omega p_t < hitChance, technique t has at most that share of the balance
  // weight anywhere in the cone, and cone sampling already carries the integral (in the glossy
  // room 97-99.9% of the BSDF samples fell outside the cone before this rule).
  // (The width rule takes theta_max ~ s + s^3 / 6, the start of asin's series: a choice of
  // techniques needs no exact angle, any fixed rule leaves the estimator unbiased.)
  const double thetaApprox = cone.sinMax * (1 + cone.sinMax * cone.sinMax / 6);
  auto lands = [&](const ReflectionBsdf& b, const Vec3& fixedDir, const Vec3& axisLocal) {
    if (cone.inside) return true;
    if (thetaApprox < params.coneOnlyRatio * lobeWidth(b)) return false;
    float pMax = b.pdfBoundInCone(fixedDir, axisLocal, float(cone.cosMax), float(cone.sinMax));
    return !(float(omega) * pMax < params.hitChance);
  };
  bool useX = lands(bx, wo, fx.toLocal(cone.axis));
  bool useL = lands(l.bsdf, l.wIn, l.frame.toLocal(-cone.axis));
  // Integrand g(w) and the sum of the densities of the techniques in use at w.
  // (evalPdf: each BSDF's value and density in one pass.)
  auto evalTerm = [&](const Vec3& w, Spectrum* g) -> float {
    Vec3 wx = fx.toLocal(w), wl = l.frame.toLocal(-w);
    float px, pl;
    Spectrum fxv = bx.evalPdf(wo, wx, &px), flv = l.bsdf.evalPdf(l.wIn, wl, &pl);
    float pSum = pCone + (useX ? px : 0.0f) + (useL ? pl : 0.0f);
    *g = wx.z <= 0 || wl.z <= 0 ? Spectrum(0) : fxv * flv * (wx.z * wl.z);
    return pSum;
  };
  // Both lobes much wider than the cone: the integrand is nearly constant over it, BSDF samples
  // would almost never land inside, and uniform cone sampling alone is near-exact. Using one
  // technique only is still unbiased; it saves two BSDF samples and their evaluations.
  if (!useX && !useL) {
    Vec3 w = coneFrame.toWorld(sampleUniformCone(Vec2(rng.uniform(), rng.uniform()), float(cone.oneMinusCos)));
    Vec3 wx = fx.toLocal(w), wl = l.frame.toLocal(-w);
    if (stats) ++stats->coneOnly;
    if (wx.z <= 0 || wl.z <= 0) return Spectrum(0);
    Spectrum g = bx.eval(wo, wx) * l.bsdf.eval(l.wIn, wl) * (wx.z * wl.z);
    return l.flux * g * float(omega / (kPi * r * r));
  }
  int rounds = vslRounds(bx, l.bsdf, std::asin(std::min(1.0, cone.sinMax)), params);
  glm::dvec3 sum(0);
  for (int k = 0; k < rounds; ++k) {
    Vec3 ws[3];
    bool ok[3];
    // 1. uniform in the cone
    ws[0] = coneFrame.toWorld(sampleUniformCone(Vec2(rng.uniform(), rng.uniform()), float(cone.oneMinusCos)));
    ok[0] = true;
    // 2. BSDF sampling at x (the direction only: its density and value come from evalTerm,
    // and most samples of a small cone fall outside it)
    Vec3 wi;
    ok[1] = ok[2] = false;
    if (useX) {
      float uc = rng.uniform();
      Vec2 u(rng.uniform(), rng.uniform());
      ok[1] = bx.sampleDirection(wo, uc, u, &wi);
      if (ok[1]) ws[1] = fx.toWorld(wi);
    }
    // 3. BSDF sampling at the light: outgoing v from the light, w = -v
    if (useL) {
      float uc = rng.uniform();
      Vec2 u(rng.uniform(), rng.uniform());
      ok[2] = l.bsdf.sampleDirection(l.wIn, uc, u, &wi);
      if (ok[2]) ws[2] = -l.frame.toWorld(wi);
    }
    for (int t = 0; t < 3; ++t) {
      if (!ok[t] || !inCone(ws[t])) continue;  // outside the cone: contributes 0, still counted
      Spectrum g;
      float pSum = evalTerm(ws[t], &g);
      if (pSum > 0 && !isBlack(g)) sum += glm::dvec3(g) / double(pSum);
    }
  }
  if (stats) stats->rounds += uint64_t(rounds);
  double norm = 1.0 / (kPi * r * r * rounds);
  return l.flux * Spectrum(sum * norm);
}

}  // namespace vslcuts
