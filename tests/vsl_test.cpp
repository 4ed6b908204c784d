// The VSL cone integral: its small-radius limit, the MIS estimator against dense quadrature,
// continuity at d = r, and the stiff cases (tiny and huge radii, x inside the sphere, grazing). Statistical
// comparisons use z = normal quantile at 1e-3 / (number of configurations) on the standard
// error of the mean of independent estimates.
#include "manylight/vsl.h"

#include <gtest/gtest.h>

#include "core/sampling.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

struct Case {
  std::string name;
  ReflectionBsdf bx, bl;
};

std::vector<Case> cases() {
  ReflectionBsdf lam = ReflectionBsdf::lambert(Spectrum(0.6f));
  ReflectionBsdf ggx = ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, 0.2f, 0.2f, Spectrum(0.04f), 1.0f);
  ReflectionBsdf ggxA = ReflectionBsdf::metalRough(Spectrum(0.5f), 0.0f, 0.3f, 0.08f, Spectrum(0.04f), 1.0f);
  ReflectionBsdf ward = ReflectionBsdf::ward(Spectrum(0.1f), Spectrum(0.7f), 0.08f, 0.3f);
  ReflectionBsdf sharp = ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, 0.05f, 0.05f, Spectrum(0.04f), 1.0f);
  return {{"diffuse-diffuse", lam, lam}, {"ggx-diffuse", ggx, lam},   {"diffuse-ggx", lam, ggx},
          {"ggx-ward", ggx, ward},       {"aniso-aniso", ggxA, ward}, {"sharp-sharp", sharp, sharp}};
}

struct Config {
  Vec3 x{0}, wo;
  Frame fx;
  VirtualLight light;
};

// Receiver at the origin facing +z; light at distance d in direction (theta, phi), its normal
// turned towards x by `tilt`; its incident direction chosen so the light's mirror lobe points
// near x (a glossy highlight), offset by `miss`.
Config makeConfig(const Case& s, double d, double r, float theta, float phi, float tilt, float miss) {
  Config c;
  c.fx = Frame::fromNormal(Vec3(0, 0, 1));
  Vec3 dir(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
  c.light.p = Vec3(dir * float(d));
  Vec3 toX = -dir;
  Vec3 side = glm::normalize(glm::cross(toX, Vec3(0.3f, 0.9f, 0.1f)));
  Vec3 nl = glm::normalize(toX * std::cos(tilt) + side * std::sin(tilt));
  c.light.frame = Frame::fromNormal(nl);
  c.light.ng = nl;
  Vec3 out = c.light.frame.toLocal(toX);
  Vec3 mirrorIn(-out.x, -out.y, out.z);
  Frame mf = Frame::fromNormal(mirrorIn);
  c.light.wIn = glm::normalize(mf.toWorld(Vec3(std::sin(miss), 0, std::cos(miss))));
  if (c.light.wIn.z < 0.05f) c.light.wIn = glm::normalize(Vec3(c.light.wIn.x, c.light.wIn.y, 0.05f));
  c.light.bsdf = s.bl;
  c.light.flux = Spectrum(1.0f);
  c.light.radius = float(r);
  // Viewer near the mirror direction of the light at x.
  c.wo = glm::normalize(Vec3(-dir.x, -dir.y, dir.z) + Vec3(0.1f, 0.05f, 0));
  (void)s;
  return c;
}

// Dense midpoint quadrature of the cone integral in cone coordinates (theta, phi).
Spectrum quadrature(const Config& c, const ReflectionBsdf& bx, int nTheta, int nPhi) {
  VslCone cone = vslCone(c.x, c.fx.n, c.light.p, c.light.radius);
  Frame cf = Frame::fromNormal(cone.axis);
  double thetaMax = cone.inside ? kPi / 2 : std::asin(std::min(1.0, cone.sinMax));
  glm::dvec3 sum(0);
  for (int i = 0; i < nTheta; ++i) {
    double th = (i + 0.5) * thetaMax / nTheta;
    for (int j = 0; j < nPhi; ++j) {
      double ph = (j + 0.5) * 2 * kPi / nPhi;
      Vec3 w =
          cf.toWorld(Vec3(float(std::sin(th) * std::cos(ph)), float(std::sin(th) * std::sin(ph)), float(std::cos(th))));
      Vec3 wx = c.fx.toLocal(w), wl = c.light.frame.toLocal(-w);
      if (wx.z <= 0 || wl.z <= 0) continue;
      Spectrum g = bx.eval(c.wo, wx) * c.light.bsdf.eval(c.light.wIn, wl) * (wx.z * wl.z);
      sum += glm::dvec3(g) * std::sin(th);
    }
  }
  double dOmega = (thetaMax / nTheta) * (2 * kPi / nPhi);
  return c.light.flux * Spectrum(sum * dOmega / (kPi * double(c.light.radius) * c.light.radius));
}

struct Estimate {
  glm::dvec3 mean{0}, se{0};
};

Estimate estimate(const Config& c, const ReflectionBsdf& bx, int n, uint64_t seed, VslParams p = {}) {
  glm::dvec3 s(0), s2(0);
  for (int k = 0; k < n; ++k) {
    Rng rng = Rng::forKey(seed, uint64_t(k));
    glm::dvec3 v(vslContribution(c.light, c.x, c.fx, bx, c.wo, p, rng));
    s += v;
    s2 += v * v;
  }
  Estimate e;
  e.mean = s / double(n);
  e.se = glm::sqrt(glm::max(s2 / double(n) - e.mean * e.mean, glm::dvec3(0)) / double(n));
  return e;
}

}  // namespace

TEST(Vsl, ConeGeometryIsStableForTinyAndInsideCones) {
  VslCone c = vslCone(Vec3(0), Vec3(0, 0, 1), Vec3(0, 0, 1), 1e-7);
  EXPECT_NEAR(c.oneMinusCos, 0.5e-14, 1e-20);  // 1 - cos = s^2 / (1 + cos), no cancellation
  EXPECT_GT(c.solidAngle(), 0);
  VslCone in = vslCone(Vec3(0), Vec3(0, 0, 1), Vec3(0, 0, 0.5f), 1.0);
  EXPECT_TRUE(in.inside);
  EXPECT_EQ(in.cosMax, 0);
  VslCone at0 = vslCone(Vec3(0), Vec3(0, 0, 1), Vec3(0), 1.0);
  EXPECT_TRUE(at0.inside);
  EXPECT_NEAR(at0.axis.z, 1.0f, 1e-6f);  // d = 0: the receiver's normal
}

TEST(Vsl, SmallRadiusTendsToTheVplTerm) {
  for (const Case& s : cases()) {
    Config c = makeConfig(s, 1.0, 1e-3, 0.6f, 0.4f, 0.2f, 0.3f);
    Spectrum vpl = vplContribution(c.light, c.x, c.fx, s.bx, c.wo);
    ASSERT_GT(luminance(vpl), 0) << s.name;
    Estimate e = estimate(c, s.bx, 400, 11);
    // |Omega| / (pi r^2) = 1/d^2 (1 + O(s^2)) and the integrand varies by O(s / alpha) over the cone.
    for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(e.mean[ch], vpl[ch], 5 * e.se[ch] + 0.02 * vpl[ch]) << s.name;
    // Below vplLimit the exact limit is used.
    Config tiny = makeConfig(s, 1.0, 1e-7, 0.6f, 0.4f, 0.2f, 0.3f);
    Rng rng(1, 1);
    VslStats st;
    Spectrum v = vslContribution(tiny.light, tiny.x, tiny.fx, s.bx, tiny.wo, VslParams{}, rng, &st);
    EXPECT_EQ(st.vplFallbacks, 1u);
    EXPECT_NEAR(v.x, vplContribution(tiny.light, tiny.x, tiny.fx, s.bx, tiny.wo).x, 1e-5f * vpl.x);
  }
}

// Each case's tolerance stays under 7% of the quadrature (measured 0.2% for the closed form,
// 0.7-3.5% for the sampled cases), so that a 7% error in any one case fails; a 1% scale error of
// every case fails the test (at r/d = 0.05 the sampled cases' tolerance is 0.7-0.8%).
TEST(Vsl, MisEstimatorMatchesDenseQuadrature) {
  std::vector<Case> ss = cases();
  const double ratios[] = {0.05, 0.3, 0.9, 1.5};  // r / d; 1.5 = x inside the sphere
  double z = test::normalQuantileTwoSided(1e-3 / (ss.size() * std::size(ratios)));
  uint64_t seed = 100;
  for (const Case& s : ss)
    for (double ratio : ratios) {
      Config c = makeConfig(s, 1.0, ratio, 0.5f, 1.0f, 0.3f, 0.2f);
      Spectrum q = quadrature(c, s.bx, 600, 600);
      Estimate e = estimate(c, s.bx, 4000, seed++);
      for (int ch = 0; ch < 3; ++ch) {
        const double tol = z * e.se[ch] + 2e-3 * q[ch];
        EXPECT_NEAR(e.mean[ch], q[ch], tol) << s.name << " r/d " << ratio << " channel " << ch;
        EXPECT_LT(tol, 0.07 * q[ch]) << s.name << " r/d " << ratio << " channel " << ch << ": a 7% error would pass";
      }
    }
}

TEST(Vsl, DiffusePairsUseTheClosedFormWhereTheConeClearsBothHorizons) {
  Case s = cases()[0];
  Config c = makeConfig(s, 1.0, 0.2, 0.5f, 1.0f, 0.3f, 0.2f);
  Rng rng(1, 2);
  VslStats st;
  Spectrum a = vslContribution(c.light, c.x, c.fx, s.bx, c.wo, VslParams{}, rng, &st);
  EXPECT_EQ(st.closedForm, 1u);
  EXPECT_EQ(st.rounds, 0u);
  Spectrum q = quadrature(c, s.bx, 1000, 1000);
  EXPECT_NEAR(a.x, q.x, 1e-3f * q.x);
  // A cone that crosses the receiver's horizon is sampled instead: with both lobes much wider
  // than the cone, by the cone technique alone; still unbiased against quadrature, within a
  // tolerance under 10% of it (measured 4.1%), so that a 10% error fails.
  Config g = makeConfig(s, 1.0, 0.2, 1.45f, 1.0f, 0.3f, 0.2f);
  VslStats sg;
  vslContribution(g.light, g.x, g.fx, s.bx, g.wo, VslParams{}, rng, &sg);
  EXPECT_EQ(sg.closedForm, 0u);
  EXPECT_EQ(sg.coneOnly, 1u);
  Spectrum qg = quadrature(g, s.bx, 1000, 1000);
  Estimate e = estimate(g, s.bx, 4000, 21);
  ASSERT_GT(qg.x, 0);
  const double tol = test::normalQuantileTwoSided(1e-3) * e.se.x + 2e-3 * qg.x;
  EXPECT_NEAR(e.mean.x, qg.x, tol);
  EXPECT_LT(tol, 0.1 * qg.x) << "a 10% error would pass";
}

TEST(Vsl, ContinuousAtTheSphereSurface) {
  for (const Case& s : cases()) {
    Config out = makeConfig(s, 1.0, 1.0 - 1e-4, 0.5f, 1.0f, 0.3f, 0.2f);
    Config in = makeConfig(s, 1.0, 1.0 + 1e-4, 0.5f, 1.0f, 0.3f, 0.2f);
    Spectrum qo = quadrature(out, s.bx, 600, 600), qi = quadrature(in, s.bx, 600, 600);
    EXPECT_NEAR(qo.x, qi.x, 2e-3 * std::max(qo.x, qi.x) + 1e-9) << s.name;
  }
}

TEST(Vsl, StiffCasesStayFinite) {
  ReflectionBsdf sharpGgx = ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, 1e-3f, 1e-3f, Spectrum(0.04f), 1.0f);
  ReflectionBsdf sharpWard = ReflectionBsdf::ward(Spectrum(0.0f), Spectrum(0.9f), 1e-3f, 1e-3f);
  std::vector<Case> ss = cases();
  ss.push_back({"sharp1e-3", sharpGgx, sharpWard});
  uint64_t evaluated = 0;
  for (const Case& s : ss)
    for (double ratio : {1e-7, 1e-4, 0.5, 1.0, 2.0, 1e6})
      for (float theta : {0.0f, 1.2f, 1.55f, 1.5707f, 1.9f})  // up to grazing and below horizon
        for (float flux : {1e-6f, 1.0f, 1e6f}) {
          Config c = makeConfig(s, 1.0, ratio, theta, 0.3f, 0.0f, 0.0f);
          c.light.flux = Spectrum(flux);
          for (int k = 0; k < 20; ++k) {
            Rng rng = Rng::forKey(7, evaluated++);
            Spectrum v = vslContribution(c.light, c.x, c.fx, s.bx, c.wo, VslParams{}, rng);
            ASSERT_TRUE(isFinite(v)) << s.name << " r/d " << ratio << " theta " << theta;
            ASSERT_GE(v.x, 0.0f);
          }
        }
  // d = 0: the light sits on the shading point.
  Config c = makeConfig(ss[0], 1.0, 0.5, 0.5f, 0.3f, 0.0f, 0.0f);
  c.light.p = c.x;
  Rng rng(3, 3);
  EXPECT_TRUE(isFinite(vslContribution(c.light, c.x, c.fx, ss[0].bx, c.wo, VslParams{}, rng)));
}

TEST(Vsl, BoundedByFluxOverProjectedArea) {
  // The integral of f_x cos over Omega is at most the albedo, so L <= Phi max(f_i cos) / (pi r^2):
  // for a Lambertian light, L <= Phi rho_i / pi / (pi r^2) * albedo_x.
  Case s = cases()[0];
  for (double ratio : {0.1, 0.9, 3.0}) {
    Config c = makeConfig(s, 1.0, ratio, 0.4f, 0.0f, 0.0f, 0.0f);
    Estimate e = estimate(c, s.bx, 2000, 5);
    double bound = 0.6 / kPi / (kPi * ratio * ratio) * 0.6;
    EXPECT_LE(e.mean.x, bound + 4 * e.se.x) << ratio;
  }
}

// The hit-chance rule (VslParams::hitChance) leaves out a BSDF technique whose samples would
// almost never land in the cone. Over cones from 0.002 to 0.3 rad, glossy highlights on and off
// axis: the estimate keeps its mean (the two estimators' difference within z(1e-3 / K) standard
// errors, a tolerance under 7% of the mean: measured at most 2.9%, so that a 7% change of the mean
// fails), its standard error grows by at most 10%, and the rule does leave techniques out (fewer MIS rounds).
TEST(Vsl, HitChanceRuleKeepsMeanAndNoise) {
  const double ratios[] = {0.002, 0.01, 0.05, 0.3};
  const float misses[] = {0.0f, 0.05f, 0.3f};
  std::vector<Case> ss = cases();
  double z = test::normalQuantileTwoSided(1e-3 / double(ss.size() * std::size(ratios) * std::size(misses)));
  uint64_t roundsWith = 0, roundsWithout = 0;
  for (const Case& s : ss) {
    for (double rd : ratios) {
      for (float miss : misses) {
        Config c = makeConfig(s, 1.0, rd, 0.6f, 0.4f, 0.2f, miss);
        VslParams off, on;
        off.hitChance = 0;
        const int n = 20000;
        // The same random streams: where nothing is left out the two estimates are identical.
        Estimate ea = estimate(c, s.bx, n, 7, off), eb = estimate(c, s.bx, n, 7, on);
        double ma = luminance(Spectrum(ea.mean)), mb = luminance(Spectrum(eb.mean));
        double sa = luminance(Spectrum(ea.se)), sb = luminance(Spectrum(eb.se));
        const double tol = z * std::hypot(sa, sb) + 1e-9 * ma;
        EXPECT_LE(std::abs(ma - mb), tol) << s.name << " r/d " << rd << " miss " << miss;
        EXPECT_LT(tol, 0.07 * ma) << s.name << " r/d " << rd << " miss " << miss << ": a 7% change would pass";
        EXPECT_LE(sb, 1.1 * sa + 1e-9 * ma) << s.name << " r/d " << rd << " miss " << miss;
        for (int k = 0; k < 200; ++k) {
          VslStats a, b;
          Rng r1 = Rng::forKey(9, uint64_t(k)), r2 = Rng::forKey(9, uint64_t(k));
          vslContribution(c.light, c.x, c.fx, s.bx, c.wo, off, r1, &a);
          vslContribution(c.light, c.x, c.fx, s.bx, c.wo, on, r2, &b);
          roundsWithout += a.rounds;
          roundsWith += b.rounds;
        }
      }
    }
  }
  EXPECT_LT(double(roundsWith), 0.9 * double(roundsWithout));
}
