// Solid-angle sampling of emitting triangles (core/sampling.h's spherical triangles, LightSet::
// sample with solidAngleMin): the spherical triangle's area against Van Oosterom and
// Strackee's formula, the sampled directions' distribution against the uniform density in
// the triangle's solid angle (chi-square), sample()'s density against pdfArea() for the point it
// drew, and the direct light of receivers near a large emitter: the same mean as area sampling
// (Welch's t) at a lower variance.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "scene/direct_light.h"
#include "scene/scene.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

struct Tri {
  glm::dvec3 a, b, c;
};

// Triangles seen from the origin: about 1 sr, a thin sliver, one of 2e-3 sr and a wide one
// (about 2.5 sr, close overhead).
const Tri kTris[] = {{{-1, -0.5, 1}, {1.2, -0.3, 0.8}, {0.1, 1.1, 1.5}},
                     {{-1, 0, 1}, {1, 0.05, 1}, {0.9, 0.2, 1.2}},
                     {{0.02, 0, 1}, {0.07, 0.01, 1}, {0.03, 0.05, 1}},
                     {{-2, -2, 0.6}, {2, -2, 0.6}, {0, 2, 0.6}}};

double vanOosterom(const Tri& t) {
  const glm::dvec3 a = glm::normalize(t.a), b = glm::normalize(t.b), c = glm::normalize(t.c);
  return 2 * std::atan2(std::abs(glm::dot(a, glm::cross(b, c))), 1 + glm::dot(a, b) + glm::dot(b, c) + glm::dot(c, a));
}

// Inside the spherical triangle: on the inner side of its three great circles, as oriented by
// the triangle (the opposite signs would be the antipodal triangle).
bool inside(const Tri& t, const glm::dvec3& w) {
  const double o = glm::dot(glm::cross(t.a, t.b), t.c) > 0 ? 1 : -1;
  return o * glm::dot(glm::cross(t.a, t.b), w) >= 0 && o * glm::dot(glm::cross(t.b, t.c), w) >= 0 &&
         o * glm::dot(glm::cross(t.c, t.a), w) >= 0;
}

}  // namespace

TEST(SphericalTriangle, AreaMatchesVanOosterom) {
  for (const Tri& t : kTris) {
    const SphericalTriangle st = sphericalTriangle(t.a, t.b, t.c);
    EXPECT_NEAR(st.area, vanOosterom(t), 1e-9 * vanOosterom(t));
    EXPECT_GT(st.area, 0);
  }
  // Degenerate: collinear vertices or a vertex at the viewer.
  EXPECT_EQ(sphericalTriangle({0, 0, 1}, {0, 0, 2}, {1, 0, 1}).area, 0);
  EXPECT_EQ(sphericalTriangle({0, 0, 0}, {0, 1, 2}, {1, 0, 1}).area, 0);
}

// Directions binned on a (cos theta, phi) grid of 16 x 32 about the triangle's centre direction;
// a bin's expected share is the fraction of 128 x 128 stratified directions in it that fall inside
// the triangle, times the bin's solid angle over the triangle's. Bins expected below 5 are
// pooled. The test fails by chance with probability 1e-4 per triangle. Every sample must lie
// inside the triangle (up to rounding at its edges).
TEST(SphericalTriangle, SamplesAreUniformInSolidAngle) {
  const int nTheta = 16, nPhi = 32, sub = 128, n = 50000;
  for (const Tri& t : kTris) {
    const SphericalTriangle st = sphericalTriangle(t.a, t.b, t.c);
    const Frame f = Frame::fromNormal(Vec3(glm::normalize(st.a + st.b + st.c)));
    // The cap around the centre that holds the triangle: cos theta from the farthest vertex.
    double cosMin = 1;
    for (const glm::dvec3& v : {st.a, st.b, st.c}) cosMin = std::min(cosMin, glm::dot(v, glm::dvec3(f.n)));
    cosMin = std::max(-1.0, cosMin - 1e-3);
    auto dir = [&](double ct, double phi) {
      const double s = std::sqrt(std::max(0.0, 1 - ct * ct));
      return glm::dvec3(f.toWorld(Vec3(float(s * std::cos(phi)), float(s * std::sin(phi)), float(ct))));
    };
    auto bin = [&](const Vec3& w) {
      const Vec3 l = f.toLocal(w);
      const double ct = l.z, phi = std::atan2(double(l.y), double(l.x)) + kPi;
      const int i = std::clamp(int((1 - ct) / (1 - cosMin) * nTheta), 0, nTheta - 1);
      const int j = std::clamp(int(phi / (2 * kPi) * nPhi), 0, nPhi - 1);
      return i * nPhi + j;
    };
    std::vector<double> expected(nTheta * nPhi, 0.0), observed(nTheta * nPhi, 0.0);
    const double binSolid = (1 - cosMin) / nTheta * 2 * kPi / nPhi;
    for (int i = 0; i < nTheta; ++i)
      for (int j = 0; j < nPhi; ++j) {
        int in = 0;
        for (int a = 0; a < sub; ++a)
          for (int b = 0; b < sub; ++b) {
            const double ct = 1 - (i + (a + 0.5) / sub) / nTheta * (1 - cosMin);
            const double phi = (j + (b + 0.5) / sub) / nPhi * 2 * kPi - kPi;
            in += inside(t, dir(ct, phi));
          }
        expected[i * nPhi + j] = n * binSolid * in / (sub * sub) / st.area;
      }
    Rng rng(5, 9);
    int outside = 0;
    for (int k = 0; k < n; ++k) {
      const Vec3 w = sampleSphericalTriangle(st, Vec2(rng.uniform(), rng.uniform()));
      outside += !inside(t, glm::dvec3(w) * 1.0);
      observed[bin(w)] += 1;
    }
    EXPECT_LE(outside, n / 10000) << "samples outside the triangle";
    double chi2 = 0, pooledE = 0, pooledO = 0;
    int dof = -1;
    for (size_t b = 0; b < expected.size(); ++b) {
      if (expected[b] < 5) {
        pooledE += expected[b];
        pooledO += observed[b];
        continue;
      }
      chi2 += (observed[b] - expected[b]) * (observed[b] - expected[b]) / expected[b];
      ++dof;
    }
    if (pooledE > 0) {
      chi2 += (pooledO - pooledE) * (pooledO - pooledE) / pooledE;
      ++dof;
    }
    ASSERT_GT(dof, 10);
    EXPECT_GT(test::chiSquareSurvival(chi2, dof), 1e-4) << "chi2 " << chi2 << " dof " << dof << " area " << st.area;
  }
}

namespace {
// A Lambert floor and a 2 x 2 m emitting triangle standing on it (x = 0, facing +x), one-sided.
std::unique_ptr<Scene> wallEmitter(float solidAngleMin) {
  auto s = std::make_unique<Scene>();
  Material floor, lamp;
  floor.baseColor = Spectrum(0.5f);
  lamp.baseColor = Spectrum(0);
  lamp.emission = Spectrum(2);
  s->materials = {floor, lamp};
  test::addFloor(*s, 5, 0);
  test::addTriangle(*s, Vec3(0, 0.01f, 1), Vec3(0, 0.01f, -1), Vec3(0, 2, 0), 1);
  s->lights.solidAngleMin = solidAngleMin;
  s->commit();
  return s;
}
}  // namespace

// For receivers on the floor from 2 cm to 3 m in front of the emitter, the density sample()
// reports is pdfArea()'s for the point it drew, and (at the default threshold) all but the far
// ones take the spherical branch.
TEST(TriangleSampling, SampleDensityIsPdfArea) {
  auto s = wallEmitter(LightSet::kDefaultSolidAngleMin);
  Rng rng(2, 4);
  int spherical = 0, area = 0;
  for (float x : {0.02f, 0.1f, 0.5f, 3.0f}) {
    const Vec3 p(x, 0, 0.3f), n(0, 1, 0);
    SphericalTriangle st;
    (s->lights.sphericalFor(*s, 2, p, &st) ? spherical : area)++;
    for (int k = 0; k < 200; ++k) {
      LightSample ls;
      if (!s->lights.sample(*s, p, n, rng.uniform(), Vec2(rng.uniform(), rng.uniform()), &ls)) continue;
      const float pdf = s->lights.pdfArea(*s, 2, p, n, ls.p, ls.n);
      ASSERT_NEAR(ls.pdf, pdf, 1e-4f * pdf) << "receiver at x = " << x;
      ASSERT_GT(ls.pdf, 0);
    }
  }
  EXPECT_GE(spherical, 3);
  // From 100 m the triangle subtends under 3e-4 sr: area sampling.
  SphericalTriangle st;
  EXPECT_FALSE(s->lights.sphericalFor(*s, 2, Vec3(100, 0, 0), &st));
}

// The direct light at receivers near the emitter (light and BSDF samples, MIS-weighted: the
// light sample alone is only its MIS share, which depends on the density): solid-angle and area sampling agree (Welch's
// t on 4,000 estimates each, two-sided 1e-4 per receiver), and solid-angle sampling's variance
// is lower where the triangle is near (area sampling's 1/d^2 is unbounded there). The
// tolerance stays under 25% of the mean (measured 11% at x = 0.05, 7% at 0.3, 4% at 1.5), so
// that a 25% disagreement fails at every receiver.
TEST(TriangleSampling, DirectLightAgreesWithAreaAtLowerVariance) {
  auto sa = wallEmitter(0), ar = wallEmitter(kInf);
  const int n = 4000;
  const double z = test::normalQuantileTwoSided(1e-4);
  for (float x : {0.05f, 0.3f, 1.5f}) {
    double mean[2], var[2];
    for (int which = 0; which < 2; ++which) {
      const Scene& s = which == 0 ? *sa : *ar;
      SurfaceInteraction si;
      ASSERT_TRUE(s.intersect(Ray{Vec3(x, 1, 0.3f), Vec3(0, -1, 0), kInf}, &si));
      Frame frame;
      const SurfaceBsdf bsdf = s.bsdf(si, &frame);
      const Vec3 wo = frame.toLocal(Vec3(0, 1, 0));
      Rng rng(11, uint64_t(which));
      RayCounters c;
      std::vector<double> v;
      for (int k = 0; k < n; ++k) v.push_back(luminance(directLighting(s, si, bsdf, frame, wo, rng, c)));
      test::SeedStats st = test::meanAndError(v);
      mean[which] = st.mean;
      var[which] = st.se * st.se;
    }
    const double tol = z * std::sqrt(var[0] + var[1]);
    EXPECT_NEAR(mean[0], mean[1], tol) << "receiver at x = " << x;
    EXPECT_LT(tol, 0.25 * mean[1]) << "receiver at x = " << x << ": a 25% error would pass";
    EXPECT_GT(mean[0], 0.01);
    if (x < 1) {
      EXPECT_LT(var[0] * 2, var[1]) << "receiver at x = " << x;
    }
  }
}
