// Statistical tests of every BSDF sampler against its pdf, plus reciprocity and energy.
//
// Chi-square goodness of fit: N samples are binned on the sphere in coordinates adapted to the
// lobe (angle theta' to the mirror direction, compressed as g = theta' / (theta' + s) with s
// of the order of the roughness, so sharp lobes are resolved), expected counts come from the
// pdf integrated over each bin by a 24x96 midpoint rule, failed samples form one more bin whose
// expectation is N (1 - integral of the pdf). Bins expected below 5 are pooled. The family of
// K configurations is tested at an overall significance of 1% with the Sidak correction
// (per test alpha = 1 - 0.99^(1/K)): a correct sampler fails the whole suite with probability
// 1%, but seeds are fixed, so the result is reproducible.
#include "material/bsdf.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

struct Config {
  Config(std::string n, const ReflectionBsdf& b) : name(std::move(n)), bsdf(b) {}
  Config(std::string n, const SurfaceBsdf& b) : name(std::move(n)), bsdf(b) {}
  std::string name;
  SurfaceBsdf bsdf;
};

std::vector<Config> configs() {
  std::vector<Config> c;
  c.push_back({"lambert", ReflectionBsdf::lambert(Spectrum(0.5f))});
  for (float a : {1e-3f, 0.01f, 0.1f, 0.5f, 1.0f}) {
    c.push_back({"dielectric_a" + std::to_string(a),
                 ReflectionBsdf::metalRough(Spectrum(0.6f, 0.5f, 0.4f), 0.0f, a, a, Spectrum(0.04f), 1.0f)});
    c.push_back({"metal_a" + std::to_string(a),
                 ReflectionBsdf::metalRough(Spectrum(0.9f, 0.8f, 0.6f), 1.0f, a, a, Spectrum(0.04f), 1.0f)});
  }
  c.push_back(
      {"metal_aniso_0.05_0.5", ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, 0.05f, 0.5f, Spectrum(0.04f), 1.0f)});
  c.push_back({"dielectric_aniso_0.3_0.02",
               ReflectionBsdf::metalRough(Spectrum(0.5f), 0.0f, 0.3f, 0.02f, Spectrum(0.04f), 1.0f)});
  c.push_back({"ward_0.05_0.2", ReflectionBsdf::ward(Spectrum(0.2f), Spectrum(0.5f), 0.05f, 0.2f)});
  c.push_back({"ward_0.01", ReflectionBsdf::ward(Spectrum(0.1f), Spectrum(0.8f), 0.01f, 0.01f)});
  c.push_back({"ward_0.3", ReflectionBsdf::ward(Spectrum(0.3f), Spectrum(0.3f), 0.3f, 0.3f)});
  c.push_back({"ward_1e-3_0.05", ReflectionBsdf::ward(Spectrum(0.0f), Spectrum(0.9f), 1e-3f, 0.05f)});
  // KHR_materials_transmission (thin-walled): lobes on both sides of the surface.
  for (float a : {0.02f, 0.2f, 0.6f})
    c.push_back({"transmission_a" + std::to_string(a),
                 SurfaceBsdf::gltf(Spectrum(0.9f, 0.8f, 0.7f), 0.0f, a, a, Spectrum(0.04f), 1.0f, 0.7f)});
  c.push_back({"transmission_aniso_0.4_0.05",
               SurfaceBsdf::gltf(Spectrum(0.8f), 0.0f, 0.4f, 0.05f, Spectrum(0.04f), 1.0f, 1.0f)});
  return c;
}

Vec3 upper(Vec3 w) {
  w.z = std::abs(w.z);
  return w;
}

Vec3 dirFromAngles(float thetaDeg, float phi) {
  float t = glm::radians(thetaDeg);
  return Vec3(std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi), std::cos(t));
}

const float kIncidences[] = {0.0f, 45.0f, 85.0f};
constexpr int kThetaBins = 24, kPhiBins = 24, kSub = 24, kSubPhi = 96;
constexpr int kSamples = 200000;

struct ChiSquareResult {
  double stat = 0, dof = 0, pValue = 1;
};

// Samples `sampler`, bins, and compares against the pdf of `model` (the same BSDF, except in
// the test that the test can fail). The bins are finest about the mirror direction, or about
// the straight-through one (-wo) for `throughAxis`, where a transmission lobe lives.
ChiSquareResult chiSquare(const SurfaceBsdf& sampler, const SurfaceBsdf& bsdf, const Vec3& wo, uint64_t seed,
                          bool throughAxis = false) {
  Vec3 axis = throughAxis ? -wo : Vec3(-wo.x, -wo.y, wo.z);
  Frame fr = Frame::fromNormal(axis);
  // Bin edges in theta' equidistant in G = theta/(2(theta+s)) + theta/(2 pi): fine near the lobe
  // axis (scale s), still linear at large angles where a diffuse lobe lives.
  double s =
      bsdf.r.model == BsdfModel::Diffuse && !bsdf.hasTransmission() ? 1.0 : std::sqrt(bsdf.r.alphaX * bsdf.r.alphaY);
  auto G = [&](double th) { return 0.5 * th / (th + s) + 0.5 * th / kPi; };
  std::vector<double> edges(kThetaBins + 1);
  for (int i = 0; i <= kThetaBins; ++i) {
    double target = G(kPi) * i / kThetaBins, lo = 0, hi = kPi;
    for (int it = 0; it < 100; ++it) (G(0.5 * (lo + hi)) < target ? lo : hi) = 0.5 * (lo + hi);
    edges[i] = 0.5 * (lo + hi);
  }
  edges[0] = 0;
  edges[kThetaBins] = kPi;
  auto toBin = [&](const Vec3& w) {
    Vec3 l = fr.toLocal(w);
    double th = std::atan2(std::sqrt(double(l.x) * l.x + double(l.y) * l.y), double(l.z));
    int i = int(std::upper_bound(edges.begin(), edges.end(), th) - edges.begin()) - 1;
    i = std::min(kThetaBins - 1, std::max(0, i));
    double ph = std::atan2(double(l.y), double(l.x)) + kPi;
    int j = std::min(kPhiBins - 1, std::max(0, int(ph / (2 * kPi) * kPhiBins)));
    return i * kPhiBins + j;
  };
  const int nb = kThetaBins * kPhiBins;
  std::vector<double> observed(nb + 1, 0.0), expected(nb + 1, 0.0);
  Rng rng = Rng::forKey(seed, 17);
  for (int k = 0; k < kSamples; ++k) {
    BsdfSample bs;
    float uc = rng.uniform();
    Vec2 u(rng.uniform(), rng.uniform());
    if (sampler.sample(wo, uc, u, &bs) && !bs.delta) {
      observed[toBin(bs.wi)] += 1;
    } else {
      observed[nb] += 1;
    }
  }
  double total = 0;
  for (int i = 0; i < kThetaBins; ++i)
    for (int j = 0; j < kPhiBins; ++j) {
      double acc = 0;
      double dth = (edges[i + 1] - edges[i]) / kSub, dph = 2 * kPi / kPhiBins / kSubPhi;
      for (int a = 0; a < kSub; ++a)
        for (int b = 0; b < kSubPhi; ++b) {
          double th = edges[i] + (a + 0.5) * dth;
          double ph = (j + (b + 0.5) / kSubPhi) * 2 * kPi / kPhiBins - kPi;
          Vec3 l(float(std::sin(th) * std::cos(ph)), float(std::sin(th) * std::sin(ph)), float(std::cos(th)));
          acc += bsdf.pdf(wo, fr.toWorld(l)) * std::sin(th) * dth * dph;
        }
      expected[i * kPhiBins + j] = acc * kSamples;
      total += acc;
    }
  expected[nb] = std::max(0.0, 1.0 - total) * kSamples;
  // Pool small bins (both counts) into one.
  ChiSquareResult r;
  double pooledO = 0, pooledE = 0;
  int used = 0;
  for (int i = 0; i <= nb; ++i) {
    if (expected[i] < 5) {
      pooledO += observed[i];
      pooledE += expected[i];
      continue;
    }
    r.stat += sqr(float(observed[i] - expected[i])) / expected[i];
    ++used;
  }
  if (pooledE >= 5) {
    r.stat += (pooledO - pooledE) * (pooledO - pooledE) / pooledE;
    ++used;
  } else if (pooledO > 20) {
    // Samples where the pdf says there should be (almost) none.
    r.stat = 1e9;
  }
  r.dof = std::max(1, used - 1);
  r.pValue = test::chiSquareSurvival(r.stat, r.dof);
  return r;
}

}  // namespace

TEST(BsdfSampling, ChiSquareAllModels) {
  std::vector<Config> cs = configs();
  int K = 0;
  for (const Config& c : cs) K += int(std::size(kIncidences)) * (c.bsdf.hasTransmission() ? 2 : 1);
  double alpha = 1.0 - std::pow(0.99, 1.0 / K);
  uint64_t seed = 1;
  for (const Config& c : cs)
    for (float inc : kIncidences)
      for (int through = 0; through < (c.bsdf.hasTransmission() ? 2 : 1); ++through) {
        Vec3 wo = dirFromAngles(inc, 0.7f);
        ChiSquareResult r = chiSquare(c.bsdf, c.bsdf, wo, seed++, through == 1);
        EXPECT_GT(r.pValue, alpha) << c.name << " at " << inc << " deg" << (through ? " (binned about -wo)" : "")
                                   << ": chi2 " << r.stat << " dof " << r.dof;
      }
}

// The test must be able to fail: GGX sampled with alpha 0.2 but claimed (pdf) with 0.22, and
// Ward sampled with its anisotropy axes swapped.
TEST(BsdfSampling, ChiSquareDetectsAWrongPdf) {
  Vec3 wo = dirFromAngles(30, 0.3f);
  SurfaceBsdf sampled(ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, 0.2f, 0.2f, Spectrum(0.04f), 1.0f));
  SurfaceBsdf claimed(ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, 0.22f, 0.22f, Spectrum(0.04f), 1.0f));
  EXPECT_GT(chiSquare(sampled, sampled, wo, 99).pValue, 1e-3);
  EXPECT_LT(chiSquare(sampled, claimed, wo, 99).pValue, 1e-6);
  SurfaceBsdf wardA(ReflectionBsdf::ward(Spectrum(0.1f), Spectrum(0.6f), 0.05f, 0.2f));
  SurfaceBsdf wardB(ReflectionBsdf::ward(Spectrum(0.1f), Spectrum(0.6f), 0.2f, 0.05f));
  EXPECT_LT(chiSquare(wardA, wardB, wo, 98).pValue, 1e-6);
  // A transmission lobe claimed with 20% less transmission than it samples.
  SurfaceBsdf glassA = SurfaceBsdf::gltf(Spectrum(0.8f), 0.0f, 0.2f, 0.2f, Spectrum(0.04f), 1.0f, 0.6f);
  SurfaceBsdf glassB = SurfaceBsdf::gltf(Spectrum(0.8f), 0.0f, 0.2f, 0.2f, Spectrum(0.04f), 1.0f, 0.48f);
  EXPECT_GT(chiSquare(glassA, glassA, wo, 97, true).pValue, 1e-3);
  EXPECT_LT(chiSquare(glassA, glassB, wo, 97, true).pValue, 1e-6);
}

TEST(BsdfSampling, SampleWeightMatchesEvalOverPdf) {
  Rng rng = Rng::forKey(3, 3);
  for (const Config& c : configs())
    for (float inc : kIncidences) {
      Vec3 wo = dirFromAngles(inc, 1.1f);
      for (int k = 0; k < 2000; ++k) {
        BsdfSample bs;
        if (!c.bsdf.sample(wo, rng.uniform(), Vec2(rng.uniform(), rng.uniform()), &bs)) continue;
        ASSERT_FALSE(bs.delta);
        float p = c.bsdf.pdf(wo, bs.wi);
        ASSERT_NEAR(bs.pdf, p, 1e-3f * p) << c.name;
        Spectrum w = c.bsdf.eval(wo, bs.wi) * std::abs(bs.wi.z) / p;
        for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(bs.weight[ch], w[ch], 1e-3f * (w[ch] + 1e-6f)) << c.name;
        ASSERT_TRUE(isFinite(bs.weight)) << c.name;
      }
    }
}

// The one-pass evalPdf equals eval and pdf, and sampleDirection draws the direction sample()
// draws for the same random numbers (false exactly where sample() gives a delta lobe or no
// direction), for every reflection configuration and random directions on both hemispheres.
TEST(BsdfSampling, EvalPdfAndSampleDirectionMatchTheirParts) {
  Rng rng = Rng::forKey(5, 5);
  int compared = 0, directions = 0;
  for (const Config& c : configs()) {
    if (c.bsdf.hasTransmission()) continue;  // the reflection ReflectionBsdf (what the virtual lights use)
    const ReflectionBsdf& b = c.bsdf.r;
    for (float inc : kIncidences) {
      Vec3 wo = dirFromAngles(inc, 1.1f);
      for (int k = 0; k < 2000; ++k) {
        Vec3 wi = sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
        float p;
        Spectrum f = b.evalPdf(wo, wi, &p);
        float pRef = b.pdf(wo, wi);
        Spectrum fRef = b.eval(wo, wi);
        ASSERT_NEAR(p, pRef, 1e-5f * pRef + 1e-12f) << c.name;
        for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(f[ch], fRef[ch], 1e-5f * fRef[ch] + 1e-12f) << c.name;
        ++compared;
        float uc = rng.uniform();
        Vec2 u(rng.uniform(), rng.uniform());
        BsdfSample bs;
        bool full = b.sample(wo, uc, u, &bs) && !bs.delta;
        Vec3 w;
        bool dir = b.sampleDirection(wo, uc, u, &w);
        // sample() also refuses a direction of zero density (sampleDirection leaves that to
        // the caller's density, which is then 0).
        if (dir && !full) {
          ASSERT_EQ(b.pdf(wo, w), 0.0f) << c.name;
          continue;
        }
        ASSERT_EQ(full, dir) << c.name;
        if (full) {
          ASSERT_EQ(bs.wi.x, w.x) << c.name;
          ASSERT_EQ(bs.wi.y, w.y) << c.name;
          ASSERT_EQ(bs.wi.z, w.z) << c.name;
          ++directions;
        }
      }
    }
  }
  EXPECT_GT(compared, 10000);
  EXPECT_GT(directions, 5000);
}

// ReflectionBsdf::pdfBoundInCone bounds the sampling density over every direction of the cone (random
// cones of 1e-3 to 1 rad around random axes, 64 directions in each, the cone's edge included),
// and is tight where a narrow cone (below 0.05 rad) holds the lobe's peak (its axis the mirror
// direction): there it is within 5% of the density at the axis, so a bound 5% lower fails.
TEST(BsdfSampling, PdfBoundInConeHoldsOverTheCone) {
  Rng rng = Rng::forKey(6, 6);
  int cones = 0, tightCones = 0;
  for (const Config& c : configs()) {
    if (c.bsdf.hasTransmission()) continue;
    const ReflectionBsdf& b = c.bsdf.r;
    for (float inc : kIncidences) {
      Vec3 wo = dirFromAngles(inc, 0.7f);
      for (int k = 0; k < 300; ++k) {
        // A third of the cones around the mirror direction, a third anywhere, a third just off
        // the mirror direction (its nearest point delta = 0.1-1.5 theta away: the small-angle
        // arithmetic of sharp lobes).
        Vec3 m(-wo.x, -wo.y, wo.z);
        float theta = std::exp(std::log(1e-4f) * rng.uniform());
        Vec3 a = k % 3 == 1 ? m : sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
        Vec3 nearest(0);
        if (k % 3 == 2) {
          float off = theta * (1.1f + 1.4f * rng.uniform());
          Frame mf = Frame::fromNormal(m);
          float phi = 6.2831853f * rng.uniform();
          a = mf.toWorld(Vec3(std::sin(off) * std::cos(phi), std::sin(off) * std::sin(phi), std::cos(off)));
          // The cone's point nearest m: theta from a towards m.
          Vec3 t = glm::normalize(m - a * glm::dot(m, a));
          nearest = glm::normalize(a * std::cos(theta) + t * std::sin(theta));
        }
        float ct = std::cos(theta), st = std::sin(theta);
        float omc = 2 * sqr(std::sin(0.5f * theta));  // 1 - cos without cancellation (1 - ct is 2x off at 1e-4)
        float bound = b.pdfBoundInCone(wo, a, ct, st);
        if (!std::isfinite(bound)) {
          ASSERT_EQ(b.model, BsdfModel::Ward) << c.name;
          continue;
        }
        Frame f = Frame::fromNormal(a);
        float largest = 0;
        for (int j = 0; j < 64; ++j) {
          Vec3 local = j < 8    ? Vec3(st * std::cos(0.785f * j), st * std::sin(0.785f * j), ct)  // the edge
                       : j == 8 ? Vec3(0, 0, 1)                                                   // the axis
                                : sampleUniformCone(Vec2(rng.uniform(), rng.uniform()), omc);
          Vec3 w = j == 9 && k % 3 == 2 ? nearest : f.toWorld(local);
          float p = b.pdf(wo, w);
          ASSERT_LE(p, bound * (1 + 1e-4f) + 1e-6f) << c.name << " inc " << inc << " theta " << theta;
          largest = std::max(largest, p);
        }
        ++cones;
        if (k % 3 == 1 && theta < 0.05f && b.model != BsdfModel::Diffuse && largest > 0) {
          EXPECT_LE(bound, 1.05f * largest) << c.name << " inc " << inc << " theta " << theta;
          ++tightCones;
        }
      }
    }
  }
  EXPECT_GT(cones, 5000);
  EXPECT_GT(tightCones, 800);
}

TEST(ReflectionBsdf, Reciprocity) {
  Rng rng = Rng::forKey(4, 4);
  for (const Config& c : configs())
    for (int k = 0; k < 5000; ++k) {
      Vec3 a = upper(sampleUniformSphere(Vec2(rng.uniform(), rng.uniform())));
      Vec3 b = upper(sampleUniformSphere(Vec2(rng.uniform(), rng.uniform())));
      Spectrum fab = c.bsdf.eval(a, b), fba = c.bsdf.eval(b, a);
      for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(fab[ch], fba[ch], 1e-4f * std::max(fab[ch], 1e-3f)) << c.name;
    }
}

// Directional albedo by importance sampling: mean of the sample weights (failures count 0).
// It must not exceed 1 by more than 4 standard errors (one-sided, p ~ 3e-5 per case), and those
// 4 standard errors must stay under 0.02 up to 80 degrees (measured at most 0.008), so that an
// albedo 2% above 1 fails there; at 89 degrees, where the thin walls' transmission weights are
// heavy-tailed (measured up to 0.034), under 0.07.
TEST(ReflectionBsdf, EnergyConservation) {
  std::vector<Config> cs = configs();
  cs.push_back(
      {"white_dielectric_rough", ReflectionBsdf::metalRough(Spectrum(1.0f), 0.0f, 0.5f, 0.5f, Spectrum(0.04f), 1.0f)});
  cs.push_back(
      {"white_metal_rough", ReflectionBsdf::metalRough(Spectrum(1.0f), 1.0f, 1.0f, 1.0f, Spectrum(0.04f), 1.0f)});
  cs.push_back({"white_ward", ReflectionBsdf::ward(Spectrum(0.5f), Spectrum(0.5f), 0.5f, 0.5f)});
  cs.push_back({"white_glass_rough", SurfaceBsdf::gltf(Spectrum(1.0f), 0.0f, 0.3f, 0.3f, Spectrum(0.04f), 1.0f, 1.0f)});
  Rng rng = Rng::forKey(6, 6);
  for (const Config& c : cs)
    for (float inc : {0.0f, 30.0f, 60.0f, 80.0f, 89.0f}) {
      Vec3 wo = dirFromAngles(inc, 0.4f);
      const int n = 100000;
      std::vector<double> w[3];  // per channel; a failed sample weighs 0
      for (int k = 0; k < n; ++k) {
        BsdfSample bs;
        bool ok = c.bsdf.sample(wo, rng.uniform(), Vec2(rng.uniform(), rng.uniform()), &bs);
        for (int ch = 0; ch < 3; ++ch) w[ch].push_back(ok ? double(bs.weight[ch]) : 0.0);
      }
      for (int ch = 0; ch < 3; ++ch) {
        // The variance about the mean over n (not n - 1), as this test has always taken it.
        const test::SeedStats st = test::meanAndError(w[ch], test::Divisor::N);
        const double tol = 4 * st.se;
        EXPECT_LE(st.mean, 1.0 + tol) << c.name << " at " << inc << " deg";
        const double gain = inc < 85 ? 0.02 : 0.07;
        EXPECT_LT(tol, gain) << c.name << " at " << inc << " deg: an energy gain of " << gain << " would pass";
      }
    }
}

TEST(ReflectionBsdf, LambertAlbedoIsExact) {
  ReflectionBsdf b = ReflectionBsdf::lambert(Spectrum(0.3f, 0.5f, 0.7f));
  Rng rng = Rng::forKey(7, 7);
  for (int k = 0; k < 1000; ++k) {
    BsdfSample bs;
    ASSERT_TRUE(b.sample(dirFromAngles(40, 0), rng.uniform(), Vec2(rng.uniform(), rng.uniform()), &bs));
    EXPECT_NEAR(bs.weight.x, 0.3f, 1e-5f);
    EXPECT_NEAR(bs.weight.z, 0.7f, 1e-5f);
  }
}

TEST(ReflectionBsdf, IorOneIsPureLambert) {
  // KHR_materials_ior ior = 1: F0 = F90 = 0, the specular layer vanishes.
  ReflectionBsdf b = ReflectionBsdf::metalRough(Spectrum(0.5f), 0.0f, 0.25f, 0.25f, Spectrum(0.0f), 0.0f);
  EXPECT_EQ(b.model, BsdfModel::Diffuse);
  Spectrum f = b.eval(dirFromAngles(10, 0), dirFromAngles(70, 2));
  EXPECT_NEAR(f.x, 0.5f / kPi, 1e-6f);
}

TEST(ReflectionBsdf, RoughnessZeroIsADeltaMirror) {
  ReflectionBsdf b = ReflectionBsdf::metalRough(Spectrum(0.9f, 0.5f, 0.2f), 1.0f, 0.0f, 0.0f, Spectrum(0.04f), 1.0f);
  EXPECT_TRUE(b.hasDeltaLobe());
  EXPECT_FALSE(b.hasNonDelta());
  Vec3 wo = dirFromAngles(30, 0.5f);
  BsdfSample bs;
  ASSERT_TRUE(b.sample(wo, 0.3f, Vec2(0.2f, 0.7f), &bs));
  EXPECT_TRUE(bs.delta);
  EXPECT_NEAR(bs.wi.x, -wo.x, 1e-6f);
  EXPECT_NEAR(bs.wi.z, wo.z, 1e-6f);
  // Weight = Schlick F at cos 30 deg for F0 = base colour.
  float m = pow5(1 - std::cos(glm::radians(30.0f)));
  EXPECT_NEAR(bs.weight.x, 0.9f + 0.1f * m, 1e-5f);
  // No density anywhere: eval and pdf are zero off and on the mirror direction.
  EXPECT_EQ(b.pdf(wo, bs.wi), 0.0f);
  EXPECT_TRUE(isBlack(b.eval(wo, bs.wi)));
}
