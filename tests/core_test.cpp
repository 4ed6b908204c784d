// lib/core against the contracts its headers state: exact answers where there are some (sRGB,
// luminance, math helpers, Morton codes, frames, cone unions, the PCG32 and SplitMix64 reference
// outputs, radical inverses, the discrete distribution's cdf, large arrays, counters, logs,
// the progress bar's lines, message packing, rank agreement), and statistical tests where the
// contract is a distribution (RNG uniformity and stream independence, the sampling warps
// against their densities).
//
// Statistical tests are Pearson chi-square tests against expected counts from the density
// integrated over each bin (bins expected below 5 pooled, a sample where the density is zero
// failing at once), each at a false-failure rate of 1e-6: a correct implementation fails one
// with probability 1e-6 (a family of K tests in one TEST shares that rate, 1e-6 / K each, Sidak
// to first order). Seeds are fixed, so every run gives the same statistics.
// CoreSampling.TheChiSquareRejectsAWrongPdf shows that the same harness rejects densities 5-10%
// wrong at these sample counts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <limits>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/box.h"
#include "core/color.h"
#include "core/cone.h"
#include "core/counters.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/large_array.h"
#include "core/log.h"
#include "core/math.h"
#include "core/process_group.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

constexpr double kAlpha = 1e-6;                  // false-failure rate of each statistical test
constexpr double kPiD = 3.14159265358979323846;  // kPi is a float

// p-value of Pearson's chi-square of `counts` against sum(counts) x `prob`. Bins expected below
// 5 are pooled into one; a count in a bin of probability 0 gives p = 0 (a sample where the
// density is zero).
double chiSquareP(const std::vector<double>& counts, const std::vector<double>& prob, double* statOut = nullptr) {
  double n = 0;
  for (double c : counts) n += c;
  double chi2 = 0, poolCount = 0, poolExpected = 0;
  int bins = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    double e = n * prob[i];
    if (prob[i] <= 0) {
      if (counts[i] > 0) return 0.0;
      continue;
    }
    if (e < 5) {
      poolCount += counts[i], poolExpected += e;
      continue;
    }
    chi2 += (counts[i] - e) * (counts[i] - e) / e;
    ++bins;
  }
  if (poolExpected > 0) chi2 += (poolCount - poolExpected) * (poolCount - poolExpected) / poolExpected, ++bins;
  if (statOut) *statOut = chi2;
  return bins > 1 ? test::chiSquareSurvival(chi2, bins - 1) : 1.0;
}

// Simpson's rule over [a, b] with n (even) panels.
double simpson(const std::function<double(double)>& f, double a, double b, int n = 64) {
  double h = (b - a) / n, s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4 : 2);
  return s * h / 3;
}

// A direction warp against a density in solid angle that depends on z = cos(theta) only: n
// samples binned in nz x nphi cells of equal solid angle over z in [zLo, zHi] and every phi,
// plus one bin for samples outside that band (probability 1 - the density's integral over it).
// Every sample must be a unit vector. Returns the chi-square p-value.
struct WarpCheck {
  double p = 1, chi2 = 0, integral = 0;
  int nonUnit = 0;
};
WarpCheck checkWarp(const std::function<Vec3(const Vec2&)>& warp, const std::function<double(double)>& pdf, double zLo,
                    double zHi, int n, uint64_t seed, int nz = 16, int nphi = 16) {
  std::vector<double> prob(size_t(nz * nphi) + 1, 0.0), counts(prob.size(), 0.0);
  const double dz = (zHi - zLo) / nz, dphi = 2 * kPi / nphi;
  WarpCheck r;
  for (int i = 0; i < nz; ++i) {
    double pz = dphi * simpson(pdf, zLo + i * dz, zLo + (i + 1) * dz);
    for (int j = 0; j < nphi; ++j) prob[size_t(i * nphi + j)] = pz;
    r.integral += pz * nphi;
  }
  prob.back() = std::max(0.0, 1 - r.integral);
  if (prob.back() < 1e-9) prob.back() = 0;  // rounding of an integral that is 1
  Rng rng = Rng::forKey(seed, 17);
  for (int k = 0; k < n; ++k) {
    Vec3 w = warp(Vec2(rng.uniform(), rng.uniform()));
    r.nonUnit += std::abs(glm::length(w) - 1.0f) > 1e-5f;
    double z = std::clamp(double(w.z), -1.0, 1.0), phi = std::atan2(double(w.y), double(w.x));
    if (phi < 0) phi += 2 * kPi;
    int iz = int(std::floor((z - zLo) / dz)), iphi = std::min(nphi - 1, int(phi / dphi));
    if (z == zHi) iz = nz - 1;
    counts[iz >= 0 && iz < nz ? size_t(iz * nphi + iphi) : prob.size() - 1] += 1;
  }
  r.p = chiSquareP(counts, prob, &r.chi2);
  return r;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// color.h and the luminance of math.h

// IEC 61966-2-1's published points: code 0.5 decodes to 0.214041, linear 0.5 encodes to
// 0.735357, the ends are fixed, and the two pieces meet at the 0.04045 / 0.0031308 threshold.
TEST(CoreColor, SrgbMatchesTheStandardsPoints) {
  EXPECT_EQ(srgbToLinear(0.0f), 0.0f);
  EXPECT_NEAR(srgbToLinear(1.0f), 1.0f, 1e-6f);
  EXPECT_NEAR(srgbToLinear(0.5f), 0.214041f, 1e-6f);
  EXPECT_NEAR(srgbToLinear(188 / 255.0f), 0.502886f, 1e-6f);
  EXPECT_NEAR(srgbToLinear(0.04045f), 0.0031308f, 1e-7f);
  EXPECT_NEAR(srgbToLinear(std::nextafter(0.04045f, 1.0f)), 0.0031308f, 1e-7f);
  EXPECT_NEAR(srgbToLinear(0.02f), 0.02f / 12.92f, 1e-9f);  // the linear piece
  EXPECT_EQ(linearToSrgb(0.0f), 0.0f);
  EXPECT_NEAR(linearToSrgb(1.0f), 1.0f, 1e-6f);
  EXPECT_NEAR(linearToSrgb(0.5f), 0.735357f, 1e-6f);
  EXPECT_NEAR(linearToSrgb(0.0031308f), 0.04045f, 1e-6f);
  EXPECT_NEAR(linearToSrgb(0.001f), 0.01292f, 1e-7f);
}

// Decode then encode gives every 8-bit code back (to float rounding), encode then decode every
// linear value; both are increasing; the encoder clamps its input to [0, 1].
TEST(CoreColor, SrgbRoundTripsAndClamps) {
  for (int c = 0; c <= 255; ++c) {
    float v = c / 255.0f;
    ASSERT_NEAR(linearToSrgb(srgbToLinear(v)), v, 2e-6f) << c;
  }
  float prevEnc = -1, prevDec = -1;
  for (int k = 0; k <= 4096; ++k) {
    float x = k / 4096.0f;
    ASSERT_NEAR(srgbToLinear(linearToSrgb(x)), x, 1e-5f * x + 1e-8f) << x;
    float e = linearToSrgb(x), d = srgbToLinear(x);
    ASSERT_GT(e, prevEnc) << x;
    ASSERT_GT(d, prevDec) << x;
    prevEnc = e, prevDec = d;
  }
  EXPECT_EQ(linearToSrgb(-0.5f), 0.0f);
  EXPECT_EQ(linearToSrgb(-kInf), 0.0f);
  EXPECT_NEAR(linearToSrgb(7.0f), 1.0f, 1e-6f);
  EXPECT_NEAR(linearToSrgb(kInf), 1.0f, 1e-6f);
}

// Rec. 709 / sRGB weights, summing to 1: a grey's luminance is its value.
TEST(CoreColor, LuminanceWeightsAreRec709) {
  EXPECT_EQ(luminance(Spectrum(1, 0, 0)), 0.2126f);
  EXPECT_EQ(luminance(Spectrum(0, 1, 0)), 0.7152f);
  EXPECT_EQ(luminance(Spectrum(0, 0, 1)), 0.0722f);
  EXPECT_NEAR(luminance(Spectrum(1)), 1.0f, 1e-6f);
  for (float g : {0.0f, 1e-6f, 0.25f, 3.0f, 1e6f}) EXPECT_NEAR(luminance(Spectrum(g)), g, 1e-6f * std::max(1.0f, g));
  EXPECT_NEAR(luminance(Spectrum(2, 4, 8)), 2 * 0.2126f + 4 * 0.7152f + 8 * 0.0722f, 1e-6f);
}

// ---------------------------------------------------------------------------------------------
// math.h and box.h

TEST(CoreMath, ScalarHelpers) {
  EXPECT_EQ(sqr(-3.0f), 9.0f);
  EXPECT_EQ(safeSqrt(-1e-7f), 0.0f);
  EXPECT_EQ(safeSqrt(16.0f), 4.0f);
  EXPECT_EQ(clampf(2.0f, 0.0f, 1.0f), 1.0f);
  EXPECT_EQ(clampf(-2.0f, 0.0f, 1.0f), 0.0f);
  EXPECT_EQ(clampf(0.25f, 0.0f, 1.0f), 0.25f);
  EXPECT_EQ(safeAcos(1.0000001f), 0.0f);
  EXPECT_EQ(safeAcos(-1.5f), std::acos(-1.0f));
  EXPECT_EQ(safeAcos(0.0f), std::acos(0.0f));
  EXPECT_EQ(maxComponent(Vec3(-1, 7, 3)), 7.0f);
  EXPECT_EQ(maxComponent(Vec3(-1, -7, -3)), -1.0f);
  EXPECT_EQ(pow5(2.0f), 32.0f);
  EXPECT_EQ(pow5(0.5f), 1.0f / 32);
  EXPECT_EQ(pow5(-1.0f), -1.0f);
  EXPECT_TRUE(isBlack(Spectrum(0)));
  EXPECT_TRUE(isBlack(Spectrum(-0.0f)));
  EXPECT_FALSE(isBlack(Spectrum(0, 1e-30f, 0)));
  EXPECT_TRUE(isFinite(Spectrum(1e38f, -1e38f, 0)));
  EXPECT_FALSE(isFinite(Spectrum(0, kInf, 0)));
  EXPECT_FALSE(isFinite(Spectrum(std::numeric_limits<float>::quiet_NaN(), 0, 0)));
  EXPECT_NEAR(kPi * kInvPi, 1.0f, 1e-7f);
}

TEST(CoreMath, LocalTrigonometryAndReflection) {
  Vec3 w = glm::normalize(Vec3(1, 2, 2));  // cos 2/3
  EXPECT_NEAR(cosTheta(w), 2.0f / 3, 1e-6f);
  EXPECT_NEAR(absCosTheta(-w), 2.0f / 3, 1e-6f);
  EXPECT_NEAR(cos2Theta(w), 4.0f / 9, 1e-6f);
  EXPECT_NEAR(sin2Theta(w), 5.0f / 9, 1e-6f);
  EXPECT_NEAR(tan2Theta(w), 5.0f / 4, 1e-5f);
  EXPECT_EQ(sin2Theta(Vec3(0, 0, 1.0000001f)), 0.0f);  // never negative
  EXPECT_TRUE(sameHemisphere(Vec3(0, 0, 1), Vec3(1, 0, 0.1f)));
  EXPECT_FALSE(sameHemisphere(Vec3(0, 0, 1), Vec3(1, 0, -0.1f)));
  EXPECT_FALSE(sameHemisphere(Vec3(0, 0, 1), Vec3(1, 0, 0)));  // the horizon is neither
  Vec3 r = reflect(glm::normalize(Vec3(1, 1, 0)), Vec3(0, 1, 0));
  EXPECT_NEAR(r.x, -std::sqrt(0.5f), 1e-6f);
  EXPECT_NEAR(r.y, std::sqrt(0.5f), 1e-6f);
  EXPECT_EQ(r.z, 0.0f);
}

// 10 bits per axis interleaved, x lowest, for points at cell centres of a 1023-wide box, against
// a bit-by-bit interleave; the box's corners, a flat axis (0) and points outside (clamped).
TEST(CoreMath, MortonCodeInterleavesTenBitsPerAxis) {
  const Vec3 lo(0), ext(1023);
  auto centre = [](uint32_t x, uint32_t y, uint32_t z) { return Vec3(x + 0.5f, y + 0.5f, z + 0.5f); };
  auto reference = [](uint32_t x, uint32_t y, uint32_t z) {
    uint32_t m = 0;
    for (int b = 0; b < 10; ++b)
      m |= ((x >> b) & 1u) << (3 * b) | ((y >> b) & 1u) << (3 * b + 1) | ((z >> b) & 1u) << (3 * b + 2);
    return m;
  };
  EXPECT_EQ(mortonCode(centre(1, 0, 0), lo, ext), 1u);
  EXPECT_EQ(mortonCode(centre(0, 1, 0), lo, ext), 2u);
  EXPECT_EQ(mortonCode(centre(0, 0, 1), lo, ext), 4u);
  EXPECT_EQ(mortonCode(centre(2, 0, 0), lo, ext), 8u);
  EXPECT_EQ(mortonCode(Vec3(1023, 0, 0), lo, ext), 0x09249249u);
  EXPECT_EQ(mortonCode(Vec3(0, 1023, 0), lo, ext), 0x12492492u);
  EXPECT_EQ(mortonCode(Vec3(0, 0, 1023), lo, ext), 0x24924924u);
  EXPECT_EQ(mortonCode(lo, lo, ext), 0u);
  EXPECT_EQ(mortonCode(lo + ext, lo, ext), 0x3fffffffu);
  EXPECT_EQ(mortonCode(Vec3(-5, 2000, 0.5f), lo, ext), reference(0, 1023, 0));
  EXPECT_EQ(mortonCode(Vec3(5, 7, 9), Vec3(5, 0, 0), Vec3(0, 1023, 1023)), reference(0, 7, 9));
  Rng rng = Rng::forKey(3, 1);
  for (int k = 0; k < 2000; ++k) {
    uint32_t x = rng.nextU32() % 1024, y = rng.nextU32() % 1024, z = rng.nextU32() % 1024;
    ASSERT_EQ(mortonCode(centre(x, y, z), lo, ext), reference(x, y, z)) << x << " " << y << " " << z;
  }
}

// fromNormal: orthonormal and right-handed (t x b = n) everywhere, also at and next to n = -z
// where it switches sign; toLocal and toWorld are inverse; fromNormalTangent keeps the
// tangent's direction in the plane and falls back to fromNormal for a degenerate one; the
// turned-over frame's local coordinates are this one's with z negated.
TEST(CoreMath, FramesAreOrthonormal) {
  Rng rng = Rng::forKey(4, 1);
  std::vector<Vec3> normals = {Vec3(0, 0, 1), Vec3(0, 0, -1), glm::normalize(Vec3(1e-4f, 0, -1)),
                               glm::normalize(Vec3(0, 1e-7f, -1)), Vec3(1, 0, 0)};
  for (int k = 0; k < 2000; ++k) normals.push_back(sampleUniformSphere(Vec2(rng.uniform(), rng.uniform())));
  for (const Vec3& n : normals) {
    Frame f = Frame::fromNormal(n);
    ASSERT_NEAR(glm::length(f.t), 1.0f, 1e-5f) << n.x << " " << n.y << " " << n.z;
    ASSERT_NEAR(glm::length(f.b), 1.0f, 1e-5f);
    ASSERT_NEAR(glm::dot(f.t, f.b), 0.0f, 1e-5f);
    ASSERT_NEAR(glm::dot(f.t, n), 0.0f, 1e-5f);
    ASSERT_NEAR(glm::dot(f.b, n), 0.0f, 1e-5f);
    ASSERT_NEAR(glm::length(glm::cross(f.t, f.b) - n), 0.0f, 1e-5f);
    Vec3 v(rng.uniform() - 0.5f, 2 * rng.uniform(), -rng.uniform());
    ASSERT_NEAR(glm::length(f.toWorld(f.toLocal(v)) - v), 0.0f, 1e-5f);
    EXPECT_NEAR(f.toLocal(n).z, 1.0f, 1e-5f);
    Vec3 over = f.turnedOver().toLocal(v), here = f.toLocal(v);
    ASSERT_EQ(over.x, here.x);
    ASSERT_EQ(over.y, here.y);
    ASSERT_EQ(over.z, -here.z);
  }
  Vec3 n = glm::normalize(Vec3(0, 1, 1));
  Frame g = Frame::fromNormalTangent(n, Vec3(3, 0.5f, 0));
  Vec3 expectT = glm::normalize(Vec3(3, 0.5f, 0) - n * glm::dot(n, Vec3(3, 0.5f, 0)));
  EXPECT_NEAR(glm::length(g.t - expectT), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(g.b - glm::cross(n, expectT)), 0.0f, 1e-6f);
  for (const Vec3& bad : {Vec3(0), 2.0f * n}) {
    Frame h = Frame::fromNormalTangent(n, bad), ref = Frame::fromNormal(n);
    EXPECT_EQ(h.t, ref.t);
    EXPECT_EQ(h.b, ref.b);
  }
}

TEST(CoreMath, BoxesExtendMeasureAndGrow) {
  Box3 b;
  EXPECT_FALSE(b.valid());
  EXPECT_EQ(b.diagonal(), 0.0f);
  b.extend(Vec3(1, 2, 3));
  EXPECT_TRUE(b.valid());
  EXPECT_EQ(b.diagonal(), 0.0f);
  b.extend(Vec3(4, 6, 3));
  EXPECT_EQ(b.diagonal(), 5.0f);
  EXPECT_EQ(b.centre(), Vec3(2.5f, 4, 3));
  EXPECT_EQ(b.distance2(Vec3(2, 3, 3)), 0.0f);    // inside
  EXPECT_EQ(b.distance2(Vec3(7, 10, 3)), 25.0f);  // 3, 4 beyond the corner
  EXPECT_EQ(b.distance2(Vec3(2, 3, 5)), 4.0f);    // 2 above a face
  EXPECT_EQ(b.grown(1).distance2(Vec3(2, 3, 5)), 1.0f);
  Box3 c;
  c.extend(Vec3(-1, 0, 0));
  c.extend(b);
  EXPECT_EQ(c.lo, Vec3(-1, 0, 0));
  EXPECT_EQ(c.hi, Vec3(4, 6, 3));
  c.extend(Box3());  // an empty box changes nothing
  EXPECT_EQ(c.lo, Vec3(-1, 0, 0));
  EXPECT_EQ(c.hi, Vec3(4, 6, 3));
}

// ---------------------------------------------------------------------------------------------
// cone.h

TEST(CoreCone, ConstructorsAndAngles) {
  DirCone a = DirCone::withAngle(Vec3(0, 1, 0), 0.3f);
  EXPECT_EQ(a.angle(), 0.3f);
  EXPECT_EQ(a.sinAngle(), std::sin(0.3f));
  EXPECT_EQ(a.cosTheta, std::cos(0.3f));
  EXPECT_FALSE(a.isSphere());
  DirCone fromCos{Vec3(0, 0, 1), 0.5f};  // angle and sine derived
  EXPECT_NEAR(fromCos.angle(), kPi / 3, 1e-6f);
  EXPECT_NEAR(fromCos.sinAngle(), std::sqrt(0.75f), 1e-6f);
  DirCone one = DirCone::of(Vec3(1, 0, 0));
  EXPECT_EQ(one.angle(), 0.0f);
  EXPECT_EQ(one.sinAngle(), 0.0f);
  EXPECT_EQ(one.cosTheta, 1.0f);
  for (float t : {kPi, 4.0f}) {
    DirCone s = DirCone::withAngle(Vec3(0, 0, 1), t);
    EXPECT_TRUE(s.isSphere()) << t;
    EXPECT_EQ(s.angle(), kPi);
    EXPECT_EQ(s.sinAngle(), 0.0f);
  }
  EXPECT_TRUE(DirCone::sphere().isSphere());
}

// atan2 of |a x b| and a.b: right at 1e-6 rad (acos of the float dot product gives 0 there),
// next to pi, at pi/2 and for equal and opposite vectors.
TEST(CoreCone, AngleBetweenIsAccurateAtBothEnds) {
  for (double t : {1e-6, 1e-4, 0.01, 1.0, kPiD / 2, kPiD - 1e-3, kPiD - 1e-5}) {
    Vec3 b(float(std::sin(t)), 0, float(std::cos(t)));
    // Relative to the distance from the nearer end, plus float's spacing next to pi.
    EXPECT_NEAR(angleBetween(Vec3(0, 0, 1), b), t, 1e-3 * std::min(t, kPiD - t) + 3e-7) << t;
  }
  EXPECT_NEAR(angleBetween(Vec3(0, 0, 1), Vec3(0, 0, 1)), 0.0f, 0.0f);
  EXPECT_NEAR(angleBetween(Vec3(0, 0, 1), Vec3(0, 0, -1)), kPi, 1e-6f);
  EXPECT_NEAR(angleBetween(Vec3(1, 0, 0), Vec3(0, 1, 0)), kPi / 2, 1e-6f);
}

// The union of two directions 90 degrees apart is the cone of half-angle 45 degrees about their
// bisector (widened by the documented float margin only); of two opposite ones a hemisphere.
TEST(CoreCone, UnionOfTwoDirections) {
  DirCone m = merge(DirCone::of(Vec3(1, 0, 0)), DirCone::of(Vec3(0, 1, 0)));
  EXPECT_NEAR(glm::length(m.axis - glm::normalize(Vec3(1, 1, 0))), 0.0f, 1e-6f);
  EXPECT_GE(m.angle(), kPi / 4);
  EXPECT_LE(m.angle(), kPi / 4 * 1.0001f + 2e-6f);
  for (const Vec3& w : {Vec3(1, 0, 0), Vec3(0, 1, 0)}) EXPECT_LE(angleBetween(w, m.axis), m.angle());
  DirCone o = merge(DirCone::of(Vec3(0, 0, 1)), DirCone::of(Vec3(0, 0, -1)));
  EXPECT_NEAR(o.axis.z, 0.0f, 1e-6f);
  EXPECT_GE(o.angle(), kPi / 2);
  EXPECT_LE(o.angle(), kPi / 2 * 1.0001f + 3e-5f);
}

// A cone that holds the other is the union itself, returned unchanged (either order); a sphere
// absorbs anything; half-angles that reach pi give the sphere.
TEST(CoreCone, UnionKeepsAConeThatHoldsTheOther) {
  DirCone big = DirCone::withAngle(Vec3(0, 0, 1), 0.5f);
  DirCone small = DirCone::withAngle(glm::normalize(Vec3(std::sin(0.2f), 0, std::cos(0.2f))), 0.1f);
  for (const DirCone& m : {merge(big, small), merge(small, big)}) {
    EXPECT_EQ(m.axis, big.axis);
    EXPECT_EQ(m.cosTheta, big.cosTheta);
    EXPECT_EQ(m.angle(), big.angle());
  }
  EXPECT_TRUE(merge(DirCone::sphere(), small).isSphere());
  EXPECT_TRUE(merge(small, DirCone::sphere()).isSphere());
  // (2 + pi + 1.2) / 2 > pi.
  EXPECT_TRUE(merge(DirCone::withAngle(Vec3(0, 0, 1), 2.0f), DirCone::withAngle(Vec3(0, 0, -1), 1.2f)).isSphere());
}

// Random pairs neither of which holds the other, with ta + d + tb < 2 pi: the union holds both
// (each cone's axis distance plus its half-angle within the union's) and is the smallest such
// cone: a cone of half-angle t about c holds cone a only if angle(a, c) + ta <= t, and likewise
// b, so d <= angle(a, c) + angle(c, b) <= 2 t - ta - tb, t >= (ta + d + tb) / 2; the union's
// half-angle is that, widened by the documented margin (x 1.0001 + 2e-5) only.
TEST(CoreCone, UnionIsTheSmallestConeHoldingBoth) {
  Rng rng = Rng::forKey(5, 1);
  int tested = 0;
  for (int k = 0; k < 20000; ++k) {
    Vec3 wa = sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
    Vec3 wb = sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
    float ta = 1.2f * rng.uniform() * rng.uniform(), tb = 1.2f * rng.uniform() * rng.uniform();
    float d = angleBetween(wa, wb);
    if (d + tb <= ta + 1e-3f || d + ta <= tb + 1e-3f || ta + d + tb >= 2 * kPi - 1e-3f) continue;
    ++tested;
    DirCone a = DirCone::withAngle(wa, ta), b = DirCone::withAngle(wb, tb);
    DirCone m = merge(a, b);
    ASSERT_FALSE(m.isSphere()) << k;
    float tight = 0.5f * (ta + d + tb);
    for (const DirCone& c : {a, b}) ASSERT_LE(angleBetween(c.axis, m.axis) + c.angle(), m.angle() + 1e-5f) << k;
    ASSERT_GE(m.angle(), tight - 1e-5f) << k;
    ASSERT_LE(m.angle(), tight * 1.0001f + 2e-5f + 1e-5f) << k;
  }
  EXPECT_GT(tested, 10000);
}

// ---------------------------------------------------------------------------------------------
// rng.h

// PCG32 as O'Neill's reference implementation: pcg32_srandom_r(42, 54) then six outputs, the
// pcg32-demo's first line; mixBits is SplitMix64's finaliser (its first two outputs from seed 0).
TEST(CoreRng, ReferenceOutputs) {
  Rng r(54, 42);
  for (uint32_t expect : {0xa15c02b7u, 0x7b47f409u, 0xba1d3330u, 0x83d2f293u, 0xbfa4784bu, 0xcbed606eu})
    EXPECT_EQ(r.nextU32(), expect);
  EXPECT_EQ(mixBits(0x9e3779b97f4a7c15ULL), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(mixBits(2 * 0x9e3779b97f4a7c15ULL), 0x6e789e6aa1b965f4ULL);
}

// The same key gives the same stream (re-seeding too); changing any one part of the key gives
// another stream (no equal value at the same position in the first 64 of 7 streams: 1,344
// comparisons, 3e-7 by chance).
TEST(CoreRng, StreamsAreDeterministicPerKey) {
  Rng a = Rng::forKey(1, 2, 3), b = Rng::forKey(1, 2, 3), c(9, 9);
  c.seed(hashCombine(hashCombine(1, 2), 3), mixBits(hashCombine(hashCombine(1, 2), 3) + 1));
  for (int i = 0; i < 1000; ++i) {
    uint32_t x = a.nextU32();
    ASSERT_EQ(x, b.nextU32()) << i;
    ASSERT_EQ(x, c.nextU32()) << i;
  }
  const uint64_t keys[][3] = {{1, 2, 3}, {2, 2, 3}, {1, 3, 3}, {1, 2, 4}, {0, 0, 0}, {3, 2, 1}, {1, 2, 0}};
  const size_t nk = sizeof keys / sizeof keys[0];
  std::vector<std::vector<uint32_t>> first(nk);
  for (size_t k = 0; k < nk; ++k) {
    Rng r = Rng::forKey(keys[k][0], keys[k][1], keys[k][2]);
    for (int i = 0; i < 64; ++i) first[k].push_back(r.nextU32());
  }
  for (size_t i = 0; i < nk; ++i)
    for (size_t j = i + 1; j < nk; ++j)
      for (int t = 0; t < 64; ++t) ASSERT_NE(first[i][t], first[j][t]) << i << " " << j << " at " << t;
  // The stream (seq) and the start (offset) both matter.
  EXPECT_NE(Rng(1, 0).nextU32(), Rng(2, 0).nextU32());
  EXPECT_NE(Rng(1, 0).nextU32(), Rng(1, 1).nextU32());
}

// uniform(): 24-bit values k / 2^24 in [0, 1); uniformDouble(): 53-bit values in [0, 1). Both
// uniform: 2^20 values each in 1,024 bins (chi-square, 1e-6 / 2 each). (This covers the former
// smoke_test.cpp's Rng.UniformInUnitInterval, 10^5 values of uniform() in [0, 1).)
TEST(CoreRng, UniformValuesAreUniform) {
  const int n = 1 << 20, bins = 1024;
  Rng r = Rng::forKey(6, 1);
  std::vector<double> cf(bins, 0.0), cd(bins, 0.0), prob(bins, 1.0 / bins);
  int outside = 0, offGrid = 0;
  for (int i = 0; i < n; ++i) {
    float u = r.uniform();
    double v = r.uniformDouble();
    outside += !(u >= 0.0f && u < 1.0f) + !(v >= 0.0 && v < 1.0);
    offGrid +=
        (std::ldexp(u, 24) != std::floor(std::ldexp(u, 24))) + (std::ldexp(v, 53) != std::floor(std::ldexp(v, 53)));
    cf[std::min(size_t(bins - 1), size_t(u * bins))] += 1;
    cd[std::min(size_t(bins - 1), size_t(v * bins))] += 1;
  }
  EXPECT_EQ(outside, 0);
  EXPECT_EQ(offGrid, 0);
  EXPECT_GT(chiSquareP(cf, prob), kAlpha / 2);
  EXPECT_GT(chiSquareP(cd, prob), kAlpha / 2);
}

// Consecutive values of one stream, and values at the same position of streams with adjacent
// keys (the pixel, the sample, the seed), are independent: pairs binned 32 x 32 (chi-square) and
// their correlation coefficient within z(1e-6 / K) / sqrt(n), for the K = 5 pairs of streams
// together at 1e-6 (1e-6 / 10 per statistic).
TEST(CoreRng, ConsecutiveValuesAndAdjacentStreamsAreIndependent) {
  const int n = 1 << 18, side = 32;
  struct Pair {
    const char* what;
    Rng a, b;
    bool consecutive;
  };
  std::vector<Pair> pairs = {{"consecutive values", Rng::forKey(7, 1), Rng(), true},
                             {"adjacent pixels", Rng::forKey(7, 100), Rng::forKey(7, 101), false},
                             {"adjacent samples", Rng::forKey(7, 100, 5), Rng::forKey(7, 100, 6), false},
                             {"adjacent seeds", Rng::forKey(7, 100), Rng::forKey(8, 100), false},
                             {"seed 0 and 1, pixel 0", Rng::forKey(0, 0), Rng::forKey(1, 0), false}};
  const double perStat = kAlpha / (2 * pairs.size());
  const double zMax = test::normalQuantileTwoSided(perStat);
  std::vector<double> prob(size_t(side * side), 1.0 / (side * side));
  for (Pair& p : pairs) {
    std::vector<double> counts(prob.size(), 0.0);
    double sx = 0, sy = 0, sxy = 0, sxx = 0, syy = 0;
    for (int i = 0; i < n; ++i) {
      double x = p.a.uniform(), y = p.consecutive ? p.a.uniform() : p.b.uniform();
      counts[size_t(int(x * side) * side + int(y * side))] += 1;
      sx += x, sy += y, sxy += x * y, sxx += x * x, syy += y * y;
    }
    double cov = sxy / n - sx / n * sy / n;
    double corr = cov / std::sqrt((sxx / n - sx / n * sx / n) * (syy / n - sy / n * sy / n));
    EXPECT_GT(chiSquareP(counts, prob), perStat) << p.what;
    EXPECT_LT(std::abs(corr), zMax / std::sqrt(double(n))) << p.what;
  }
}

// ---------------------------------------------------------------------------------------------
// sampling.h

// The densities integrate to 1 over the sphere (Simpson in z = cos theta, phi uniform).
TEST(CoreSampling, DensitiesIntegrateToOne) {
  EXPECT_NEAR(2 * kPi * simpson([](double z) { return cosineHemispherePdf(float(z)); }, -1, 1, 256), 1.0, 1e-6);
  EXPECT_NEAR(4 * kPi * uniformSpherePdf(), 1.0, 1e-6);
  EXPECT_EQ(cosineHemispherePdf(-0.5f), 0.0f);
  EXPECT_EQ(cosineHemispherePdf(0.0f), 0.0f);
  EXPECT_NEAR(cosineHemispherePdf(1.0f), kInvPi, 1e-7f);
}

// The cosine-weighted hemisphere, the uniform sphere and uniform cones (the whole sphere, a
// hemisphere cap of cos 0.5, a narrow cone of cos 0.99) against their densities: 200,000
// samples, 16 x 16 bins of equal solid angle over the band the density covers plus one bin for
// samples outside it (which must stay empty), unit vectors only; 1e-6 / 5 per warp.
TEST(CoreSampling, WarpsMatchTheirDensities) {
  const int n = 200000;
  const double alpha = kAlpha / 5;
  WarpCheck cosine = checkWarp(
      sampleCosineHemisphere, [](double z) { return cosineHemispherePdf(float(z)); }, 0, 1, n, 1);
  EXPECT_NEAR(cosine.integral, 1.0, 1e-6);
  EXPECT_GT(cosine.p, alpha) << "chi2 " << cosine.chi2;
  EXPECT_EQ(cosine.nonUnit, 0);
  WarpCheck sphere = checkWarp(
      sampleUniformSphere, [](double) { return double(uniformSpherePdf()); }, -1, 1, n, 2);
  EXPECT_GT(sphere.p, alpha) << "chi2 " << sphere.chi2;
  EXPECT_EQ(sphere.nonUnit, 0);
  for (float omc : {2.0f, 0.5f, 0.01f}) {
    double cosMax = double(1.0f - omc);  // the band as the warp computes it in float
    WarpCheck cone = checkWarp([omc](const Vec2& u) { return sampleUniformCone(u, omc); },
                               [omc](double) { return 1.0 / (2 * kPi * omc); }, cosMax, 1, n, 3);
    EXPECT_NEAR(cone.integral, 1.0, 1e-5) << omc;
    EXPECT_GT(cone.p, alpha) << "1 - cos " << omc << ": chi2 " << cone.chi2;
    EXPECT_EQ(cone.nonUnit, 0) << omc;
  }
}

// A uniform cone's sample sits at the angle with 1 - cos theta = u.x (1 - cos theta_max), which
// the separate 1 - cos keeps for cones down to 1e-10 (where cos theta_max is 1 in float): the
// angle against 2 asin(sqrt(u.x omc / 2)) in double to 1e-5 relative, and phi = 2 pi u.y.
TEST(CoreSampling, UniformConeKeepsTinyCones) {
  for (float omc : {1e-10f, 1e-7f, 1e-4f, 0.1f, 1.0f, 2.0f})
    for (float ux : {1.0f, 0.5f, 0.01f})
      for (float uy : {0.0f, 0.3f}) {
        Vec3 w = sampleUniformCone(Vec2(ux, uy), omc);
        double r = std::hypot(double(w.x), double(w.y));
        double theta = std::atan2(r, double(w.z));
        double expect = 2 * std::asin(std::sqrt(double(ux) * double(omc) / 2));
        ASSERT_NEAR(theta, expect, 1e-5 * expect) << omc << " " << ux;
        if (r > 0) {
          ASSERT_NEAR(std::atan2(double(w.y), double(w.x)), 2 * kPi * uy, 1e-5) << omc << " " << uy;
        }
      }
}

// The concentric map takes the square's centre to the disk's, the square's L-infinity rings to
// circles (|d| = max(|2u - 1|)), and is uniform: 200,000 points in 16 x 16 equal-area cells
// (r^2, phi), 1e-6. The cosine hemisphere is the disk lifted to the sphere.
TEST(CoreSampling, ConcentricDiskIsUniformAndKeepsRings) {
  EXPECT_EQ(sampleConcentricDisk(Vec2(0.5f)), Vec2(0));
  EXPECT_NEAR(glm::length(sampleConcentricDisk(Vec2(1, 0.5f)) - Vec2(1, 0)), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(sampleConcentricDisk(Vec2(0.5f, 1)) - Vec2(0, 1)), 0.0f, 1e-6f);
  const int n = 200000, side = 16;
  Rng rng = Rng::forKey(8, 1);
  std::vector<double> counts(size_t(side * side), 0.0), prob(counts.size(), 1.0 / (side * side));
  for (int k = 0; k < n; ++k) {
    Vec2 u(rng.uniform(), rng.uniform());
    Vec2 d = sampleConcentricDisk(u);
    float ring = std::max(std::abs(2 * u.x - 1), std::abs(2 * u.y - 1));
    ASSERT_NEAR(glm::length(d), ring, 1e-6f) << u.x << " " << u.y;
    double phi = std::atan2(double(d.y), double(d.x));
    if (phi < 0) phi += 2 * kPi;
    int ir = std::min(side - 1, int(glm::dot(d, d) * side)), ip = std::min(side - 1, int(phi / (2 * kPi) * side));
    counts[size_t(ir * side + ip)] += 1;
    Vec3 w = sampleCosineHemisphere(u);
    ASSERT_EQ(w.x, d.x);
    ASSERT_EQ(w.y, d.y);
    ASSERT_GE(w.z, 0.0f);
  }
  EXPECT_GT(chiSquareP(counts, prob), kAlpha);
}

// Heitz's square-to-triangle map: barycentrics in the triangle, uniform over it (200,000 points
// in the triangle's 8 x 8 grid cells: 28 whole, 8 halves on the diagonal, 1e-6).
TEST(CoreSampling, UniformTriangleIsUniform) {
  const int n = 200000, side = 8;
  Rng rng = Rng::forKey(9, 1);
  std::vector<double> counts(size_t(side * side), 0.0), prob(counts.size(), 0.0);
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j)
      prob[size_t(i * side + j)] =
          i + j < side - 1 ? 2.0 / (side * side) : (i + j == side - 1 ? 1.0 / (side * side) : 0);
  for (int k = 0; k < n; ++k) {
    Vec2 b = sampleUniformTriangle(Vec2(rng.uniform(), rng.uniform()));
    ASSERT_GE(b.x, 0.0f);
    ASSERT_GE(b.y, 0.0f);
    ASSERT_LE(b.x + b.y, 1.0f);
    counts[size_t(std::min(side - 1, int(b.x * side)) * side + std::min(side - 1, int(b.y * side)))] += 1;
  }
  EXPECT_GT(chiSquareP(counts, prob), kAlpha);
}

// The radical inverse mirrors the bits: 1 -> 1/2, 2 -> 1/4, 3 -> 3/4, 6 -> 3/8, and the first 2^k
// values are the 2^k fractions j / 2^k in some order.
TEST(CoreSampling, RadicalInverseMirrorsTheBits) {
  EXPECT_EQ(radicalInverse2(0), 0.0);
  EXPECT_EQ(radicalInverse2(1), 0.5);
  EXPECT_EQ(radicalInverse2(2), 0.25);
  EXPECT_EQ(radicalInverse2(3), 0.75);
  EXPECT_EQ(radicalInverse2(6), 0.375);
  EXPECT_EQ(radicalInverse2(0x80000000u), 0x1p-32);
  EXPECT_EQ(radicalInverse2(0xffffffffu), 1 - 0x1p-32);
  const int k = 12;
  std::vector<int> seen(1 << k, 0);
  for (uint32_t i = 0; i < (1u << k); ++i) {
    double v = radicalInverse2(i) * (1 << k);
    ASSERT_EQ(v, std::floor(v)) << i;
    ++seen[size_t(v)];
  }
  for (int s : seen) ASSERT_EQ(s, 1);
}

// The octant (x, y, z axes) subtends pi / 2 with a right angle at each vertex; Arvo's
// construction puts u = (u.x, 0) at b, (1, 1) at c, and every sample inside the octant.
TEST(CoreSampling, SphericalTriangleOfTheOctant) {
  SphericalTriangle t = sphericalTriangle(glm::dvec3(2, 0, 0), glm::dvec3(0, 3, 0), glm::dvec3(0, 0, 0.5));
  EXPECT_NEAR(t.area, kPiD / 2, 1e-12);
  EXPECT_NEAR(t.cosAlpha, 0.0, 1e-12);
  EXPECT_NEAR(t.sinAlpha, 1.0, 1e-12);
  EXPECT_EQ(sphericalTriangle(glm::dvec3(1, 0, 0), glm::dvec3(2, 0, 0), glm::dvec3(0, 1, 0)).area, 0.0);
  EXPECT_EQ(sphericalTriangle(glm::dvec3(0), glm::dvec3(2, 0, 0), glm::dvec3(0, 1, 0)).area, 0.0);
  for (float ux : {0.0f, 0.4f, 1.0f})
    EXPECT_NEAR(glm::length(sampleSphericalTriangle(t, Vec2(ux, 0)) - Vec3(0, 1, 0)), 0, 1e-6f);
  EXPECT_NEAR(glm::length(sampleSphericalTriangle(t, Vec2(1, 1)) - Vec3(0, 0, 1)), 0.0f, 1e-4f);
  Rng rng = Rng::forKey(10, 1);
  for (int k = 0; k < 10000; ++k) {
    Vec3 w = sampleSphericalTriangle(t, Vec2(rng.uniform(), rng.uniform()));
    ASSERT_NEAR(glm::length(w), 1.0f, 1e-6f);
    ASSERT_GE(std::min({w.x, w.y, w.z}), -1e-6f);
  }
}

// Weights {0, 1, 0, 3}: pmf 0, 1/4, 0, 3/4; u in [0, 1/4) picks 1 and [1/4, 1) picks 3, remapped
// to where u sits inside its index's share; zero weights are never picked; bad weights throw.
TEST(CoreSampling, DistributionInvertsItsCdf) {
  Distribution1D d({0, 1, 0, 3});
  EXPECT_EQ(d.size(), 4u);
  EXPECT_FALSE(d.empty());
  EXPECT_EQ(d.total(), 4.0);
  EXPECT_EQ(d.pmf(0), 0.0f);
  EXPECT_EQ(d.pmf(1), 0.25f);
  EXPECT_EQ(d.pmf(2), 0.0f);
  EXPECT_EQ(d.pmf(3), 0.75f);
  float r = -1;
  EXPECT_EQ(d.sample(0.0f, &r), 1u);
  EXPECT_EQ(r, 0.0f);
  EXPECT_EQ(d.sample(0.125f, &r), 1u);
  EXPECT_EQ(r, 0.5f);
  EXPECT_EQ(d.sample(0.25f, &r), 3u);
  EXPECT_EQ(r, 0.0f);
  EXPECT_EQ(d.sample(0.625f, &r), 3u);
  EXPECT_EQ(r, 0.5f);
  EXPECT_EQ(d.sample(std::nextafter(1.0f, 0.0f), &r), 3u);
  EXPECT_LT(r, 1.0f);
  EXPECT_TRUE(Distribution1D().empty());
  EXPECT_TRUE(Distribution1D({0, 0}).empty());
  for (double bad : {-1.0, double(kInf), std::numeric_limits<double>::quiet_NaN()})
    EXPECT_THROW(Distribution1D({1, bad}), std::invalid_argument) << bad;
}

// 64 random weights (every fifth zero): 200,000 picks against the pmf, and the remapped u
// uniform and independent of the pick (64 x 8 cells against pmf / 8), 1e-6 / 2 each.
TEST(CoreSampling, DistributionSamplesItsPmf) {
  const int n = 200000, m = 64, ub = 8;
  Rng rng = Rng::forKey(11, 1);
  std::vector<double> w(m);
  for (int i = 0; i < m; ++i) w[size_t(i)] = i % 5 == 0 ? 0.0 : double(rng.uniform()) * rng.uniform();
  Distribution1D d(w);
  double total = 0;
  for (double x : w) total += x;
  std::vector<double> counts(m, 0.0), prob(m), joint(size_t(m * ub), 0.0), jointProb(joint.size());
  for (int i = 0; i < m; ++i) {
    prob[size_t(i)] = w[size_t(i)] / total;
    EXPECT_NEAR(d.pmf(size_t(i)), prob[size_t(i)], 1e-7) << i;
    for (int j = 0; j < ub; ++j) jointProb[size_t(i * ub + j)] = prob[size_t(i)] / ub;
  }
  for (int k = 0; k < n; ++k) {
    float r;
    size_t i = d.sample(rng.uniform(), &r);
    ASSERT_LT(i, size_t(m));
    ASSERT_GE(r, 0.0f);
    ASSERT_LT(r, 1.0f);
    counts[i] += 1;
    joint[i * ub + size_t(r * ub)] += 1;
  }
  EXPECT_GT(chiSquareP(counts, prob), kAlpha / 2);
  EXPECT_GT(chiSquareP(joint, jointProb), kAlpha / 2);
}

// The harness above can fail: at the same sample counts it rejects (p below 1e-6) the cosine
// warp against cos^1.1 (normalised), the uniform sphere against 5% more density in the upper
// hemisphere, a cone against the density of a cone 10% wider, and the concentric disk's lift
// against the uniform hemisphere.
TEST(CoreSampling, TheChiSquareRejectsAWrongPdf) {
  const int n = 200000;
  WarpCheck exponent = checkWarp(
      sampleCosineHemisphere, [](double z) { return 2.1 / (2 * kPi) * std::pow(z, 1.1); }, 0, 1, n, 1);
  EXPECT_LT(exponent.p, kAlpha) << "chi2 " << exponent.chi2;
  WarpCheck tilted = checkWarp(
      sampleUniformSphere, [](double z) { return (z > 0 ? 1.05 : 0.95) / (4 * kPi); }, -1, 1, n, 2);
  EXPECT_LT(tilted.p, kAlpha) << "chi2 " << tilted.chi2;
  WarpCheck wider = checkWarp([](const Vec2& u) { return sampleUniformCone(u, 0.5f); },
                              [](double) { return 1.0 / (2 * kPi * 0.55); }, 0.45, 1, n, 3);
  EXPECT_LT(wider.p, kAlpha) << "chi2 " << wider.chi2;
  WarpCheck uniform = checkWarp(
      sampleCosineHemisphere, [](double) { return 1.0 / (2 * kPi); }, 0, 1, n, 4);
  EXPECT_LT(uniform.p, kAlpha) << "chi2 " << uniform.chi2;
}

// ---------------------------------------------------------------------------------------------
// large_array.h

struct Plain {
  float x;
  int32_t i;
};

// n elements of uninitialised storage, 2 MiB-aligned, that keep what is written (here 6 MiB, so
// more than one huge page); reset() to another size or to none.
TEST(CoreLargeArray, SizesAlignmentAndContents) {
  LargeArray<uint64_t> none;
  EXPECT_EQ(none.size(), 0u);
  EXPECT_EQ(none.data(), nullptr);
  const size_t n = size_t(3) << 18;  // 6 MiB of uint64_t
  LargeArray<uint64_t> a(n);
  ASSERT_EQ(a.size(), n);
  ASSERT_NE(a.data(), nullptr);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(a.data()) % (uintptr_t(2) << 20), 0u);
  for (size_t i = 0; i < n; ++i) a[i] = i * 2654435761u;
  const LargeArray<uint64_t>& ca = a;
  for (size_t i = 0; i < n; ++i) ASSERT_EQ(ca[i], i * 2654435761u) << i;
  EXPECT_EQ(&ca[n - 1], ca.data() + n - 1);
  a.reset(5);
  EXPECT_EQ(a.size(), 5u);
  for (size_t i = 0; i < 5; ++i) a[i] = 7 * i;
  EXPECT_EQ(a[4], 28u);
  a.reset();
  EXPECT_EQ(a.size(), 0u);
  EXPECT_EQ(a.data(), nullptr);
  LargeArray<Plain> p(3);
  p[2] = Plain{1.5f, -4};
  EXPECT_EQ(p[2].x, 1.5f);
  EXPECT_EQ(p[2].i, -4);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p.data()) % (uintptr_t(2) << 20), 0u);
  LargeArray<Plain> q = std::move(p);
  ASSERT_EQ(q.size(), 3u);
  EXPECT_EQ(q[2].i, -4);
  // A moved-from array is empty: no size without storage to index.
  EXPECT_EQ(p.size(), 0u);  // NOLINT(bugprone-use-after-move): the state after a move is the contract
  EXPECT_EQ(p.data(), nullptr);
  LargeArray<Plain> r(7);
  r = std::move(q);
  EXPECT_EQ(r.size(), 3u);
  EXPECT_EQ(r[2].i, -4);
  EXPECT_EQ(q.size(), 0u);  // NOLINT(bugprone-use-after-move)
}

// ---------------------------------------------------------------------------------------------
// counters.h

TEST(CoreCounters, CountersAddAndSlotsAreNamed) {
  RayCounters a, b;
  a.cameraRays = 1, a.bounceRays = 2, a.shadowRays = 3, a.sum[0] = 10, a.max[0] = 5, a.max[11] = 1;
  b.cameraRays = 10, b.bounceRays = 20, b.shadowRays = 30, b.sum[0] = 1, b.sum[11] = 4, b.max[0] = 7, b.max[11] = 0;
  a += b;
  EXPECT_EQ(a.cameraRays, 11u);
  EXPECT_EQ(a.bounceRays, 22u);
  EXPECT_EQ(a.shadowRays, 33u);
  EXPECT_EQ(a.sum[0], 11u);
  EXPECT_EQ(a.sum[11], 4u);
  EXPECT_EQ(a.max[0], 7u);   // the larger
  EXPECT_EQ(a.max[11], 1u);  // kept
  StatNames names;
  EXPECT_EQ(names.addSum("cut size"), 0);
  EXPECT_EQ(names.addSum("lights"), 1);
  EXPECT_EQ(names.addMax("depth"), 0);
  for (int i = 1; i < kStatSlots; ++i) EXPECT_EQ(names.addMax("m" + std::to_string(i)), i);
  EXPECT_THROW(names.addMax("one too many"), std::logic_error);
  EXPECT_EQ(names.maxima.size(), size_t(kStatSlots));
  EXPECT_EQ(names.sums, (std::vector<std::string>{"cut size", "lights"}));
}

// ---------------------------------------------------------------------------------------------
// log.h, error.h, interrupt.h

// Warnings are kept and printed as "warning: ..." unless silent; info lines are printed unless
// quiet (quiet does not hide warnings).
TEST(CoreLog, WarningsAreKeptAndPrintedUnlessSilent) {
  Log log;
  testing::internal::CaptureStderr();
  log.warn("first");
  log.info("some info");
  log.quiet = true;
  log.info("hidden info");
  log.warn("second");
  log.silent = true;
  log.warn("third");
  std::string out = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "warning: first\nsome info\nwarning: second\n");
  EXPECT_EQ(log.warnings, (std::vector<std::string>{"first", "second", "third"}));
}

TEST(CoreLog, ErrorsNameWhereAndInterruptsNameThePhase) {
  InputError e("scene.gltf", "accessor 3 out of range");
  EXPECT_STREQ(e.what(), "scene.gltf: accessor 3 out of range");
  const Error& base = e;
  EXPECT_STREQ(base.what(), "scene.gltf: accessor 3 out of range");
  struct Reset {
    ~Reset() { interruptFlag().store(false); }
  } reset;
  EXPECT_FALSE(interruptRequested());
  EXPECT_NO_THROW(checkInterrupt("tracing"));
  requestInterrupt();
  EXPECT_TRUE(interruptRequested());
  try {
    checkInterrupt("tracing");
    ADD_FAILURE() << "no Interrupted";
  } catch (const Interrupted& i) {
    EXPECT_STREQ(i.what(), "interrupted during tracing");
  }
}

// ---------------------------------------------------------------------------------------------
// progress.h (stderr captured: a file, not a terminal)

namespace {

// The lines printed on stderr (captured) while `body` runs.
std::vector<std::string> stderrLines(const std::function<void()>& body, bool* tty = nullptr) {
  testing::internal::CaptureStderr();
  if (tty) *tty = isatty(2);
  body();
  std::stringstream ss(testing::internal::GetCapturedStderr());
  std::vector<std::string> lines;
  for (std::string l; std::getline(ss, l);) lines.push_back(l);
  return lines;
}

}  // namespace

// Not a terminal: a line "label  NN% (T.Ts)" at each new tenth reached, 0% to 100% once each
// for 100 steps of 1; nothing more from done() or the destructor. A jump prints only the tenth
// it lands in; past the total is 100%; a total of 0 counts as 1.
TEST(CoreProgress, NotATerminalPrintsALineEachTenth) {
  bool tty = true;
  std::vector<std::string> lines = stderrLines(
      [] {
        Progress p("render", 100, false);
        for (int i = 0; i < 100; ++i) p.add(1);
        p.done();
        p.done();
      },
      &tty);
  ASSERT_FALSE(tty) << "captured stderr is a terminal?";
  ASSERT_EQ(lines.size(), 11u);
  const std::regex line(R"(render +(\d+)% \(\d+\.\ds\))");
  for (size_t k = 0; k < lines.size(); ++k) {
    std::smatch m;
    ASSERT_TRUE(std::regex_match(lines[k], m, line)) << lines[k];
    EXPECT_EQ(std::stoi(m[1]), int(10 * k)) << lines[k];
  }
  lines = stderrLines([] {
    Progress p("jump", 10, false);
    p.add(5);
    p.add(25);
  });
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0].substr(0, 10), "jump  50% ");
  EXPECT_EQ(lines[1].substr(0, 10), "jump 100% ");
  lines = stderrLines([] {
    Progress p("zero", 0, false);
    p.add(1);
  });
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].substr(0, 10), "zero 100% ");
}

// Quiet: nothing printed; the callback still hears the end, once, as (done, total) with done
// clamped to the total, and any call before it in order (at most every 200 ms).
TEST(CoreProgress, QuietPrintsNothingAndCallsBackAtTheEnd) {
  std::vector<std::pair<uint64_t, uint64_t>> calls;
  std::vector<std::string> lines = stderrLines([&] {
    Progress p("quiet", 40, true, [&](uint64_t d, uint64_t t) { calls.push_back({d, t}); });
    for (int i = 0; i < 50; ++i) p.add(1);
    p.done();
    size_t atDone = calls.size();
    p.done();
    EXPECT_EQ(calls.size(), atDone) << "done() twice called back twice";
  });
  EXPECT_TRUE(lines.empty()) << lines.front();
  ASSERT_FALSE(calls.empty());
  EXPECT_EQ(calls.back(), (std::pair<uint64_t, uint64_t>{40, 40}));
  for (size_t k = 0; k < calls.size(); ++k) {
    EXPECT_LE(calls[k].first, 40u);
    EXPECT_EQ(calls[k].second, 40u);
    if (k) {
      EXPECT_GE(calls[k].first, calls[k - 1].first);
    }
  }
  // Without done(), the destructor ends the bar.
  calls.clear();
  stderrLines([&] {
    Progress p("quiet", 10, true, [&](uint64_t d, uint64_t t) { calls.push_back({d, t}); });
    p.add(3);
  });
  ASSERT_FALSE(calls.empty());
  EXPECT_EQ(calls.back(), (std::pair<uint64_t, uint64_t>{3, 10}));
}

// ---------------------------------------------------------------------------------------------
// process_group.h without MPI ranks

namespace {

// A process group of `errors.size()` ranks in one process: this one is `me`, the others'
// all-gathered values are fixed.
class FakeGroup : public ProcessGroup {
 public:
  FakeGroup(int me, std::vector<std::string> others) : me_(me), others_(std::move(others)) {}
  int rank() const override { return me_; }
  int size() const override { return int(others_.size()); }
  std::vector<std::string> allgather(const std::string& mine) override {
    std::vector<std::string> all = others_;
    all[size_t(me_)] = mine;
    ++collectives;
    return all;
  }
  std::string broadcast(const std::string& bytes, int) override { return bytes; }
  void send(int, int, const std::string&) override {}
  int probe(int) override { return -1; }
  std::string recv(int, int, const char*) override { return ""; }
  [[noreturn]] void abort(const std::string& message, int) override { throw std::runtime_error(message); }
  int collectives = 0;

 private:
  int me_;
  std::vector<std::string> others_;
};

}  // namespace

TEST(CoreProcessGroup, PackedValuesReadBackInOrder) {
  Packer p;
  p.put(int32_t(-7));
  p.put(3.25);
  p.put(uint64_t(1) << 40);
  const char tail[] = "xyz";
  p.putBytes(tail, 3);
  EXPECT_EQ(p.bytes.size(), 4u + 8 + 8 + 3);
  Unpacker u(p.bytes);
  EXPECT_EQ(u.get<int32_t>(), -7);
  EXPECT_EQ(u.get<double>(), 3.25);
  EXPECT_FALSE(u.done());
  EXPECT_EQ(u.get<uint64_t>(), uint64_t(1) << 40);
  char back[3];
  u.getBytes(back, 3);
  EXPECT_EQ(std::string(back, 3), "xyz");
  EXPECT_TRUE(u.done());
  EXPECT_THROW(u.get<char>(), std::runtime_error);
  const std::string shortMessage("abc");
  Unpacker v(shortMessage);
  EXPECT_THROW(v.get<uint64_t>(), std::runtime_error);
}

// agree(): the first failing rank's error with its rank, or "" when all succeeded.
// onEveryRank(): without a group the phase's own exception passes; with one, a failure on any
// rank (this one's std::bad_alloc too) is every rank's AgreedError, and Interrupted is not
// agreed on.
TEST(CoreProcessGroup, RanksAgreeOnTheFirstFailure) {
  FakeGroup ok(1, {"", "", ""}), failing(0, {"", "", "disk full"});
  EXPECT_EQ(ok.agree(""), "");
  EXPECT_EQ(ok.agree("mine"), "rank 1: mine");
  EXPECT_EQ(failing.agree("mine"), "rank 0: mine");
  EXPECT_EQ(failing.agree(""), "rank 2: disk full");

  EXPECT_THROW(onEveryRank(nullptr, [] { throw std::runtime_error("own"); }), std::runtime_error);
  EXPECT_THROW(onEveryRank(nullptr, [] { throw std::bad_alloc(); }), std::bad_alloc);
  EXPECT_NO_THROW(onEveryRank(nullptr, [] {}));
  EXPECT_NO_THROW(onEveryRank(&ok, [] {}));
  auto agreedMessage = [](ProcessGroup* g, const std::function<void()>& phase) {
    try {
      onEveryRank(g, phase);
    } catch (const AgreedError& e) {
      return std::string(e.what());
    }
    return std::string("(no AgreedError)");
  };
  EXPECT_EQ(agreedMessage(&failing, [] {}), "rank 2: disk full");
  EXPECT_EQ(agreedMessage(&ok, [] { throw std::bad_alloc(); }), "rank 1: out of memory (std::bad_alloc)");
  EXPECT_EQ(agreedMessage(&ok, [] { throw InputError("a.gltf", "bad"); }), "rank 1: a.gltf: bad");
  int before = ok.collectives;
  EXPECT_THROW(onEveryRank(&ok, [] { throw Interrupted("interrupted during tracing"); }), Interrupted);
  EXPECT_EQ(ok.collectives, before) << "Interrupted went through an agreement";
}

// A plain run (no launcher's variables) has no process group; Backoff's pauses double from 20 us
// to 1 ms: 20 of them sleep at least 20 + 40 + ... + 640 + 14 x 1000 us = 15.26 ms.
TEST(CoreProcessGroup, NoGroupWithoutALauncherAndBackoffGrows) {
  bool launched = false;
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
    launched |= std::getenv(v) != nullptr;
  if (!launched) {
    EXPECT_EQ(startProcessGroup(nullptr, nullptr), nullptr);
  }
  Backoff b;
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 20; ++i) b.pause();
  double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(us, 15260.0);
}
