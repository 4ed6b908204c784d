// Integrator tests against analytic answers. Tolerances come from the sample statistics: each
// pixel of a W x H image is an independent estimate, so the spread of the pixels gives the
// standard error of their mean; per-pixel bounds use z = normal quantile at 1e-3 / (W H) (Sidak-
// style), the mean uses z(1e-3). Fixed seeds make every run reproducible.
#include "integrator/render.h"

#include <gtest/gtest.h>

#include <cmath>

#include "integrator/path_tracer.h"
#include "scene/builtin.h"
#include "scene/gltf_loader.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

using test::loadTestScene;

using test::renderPt;

struct PixelStats {
  double mean = 0, sd = 0;
  int n = 0;
};

PixelStats luminanceStats(const Image& img) {
  std::vector<double> v;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) v.push_back(luminance(img.rgb(x, y)));
  const test::SeedStats st = test::meanAndError(v);
  PixelStats s;
  s.n = st.n;
  s.mean = st.mean;
  s.sd = st.sd;
  return s;
}

// Every pixel sees Le / (1 - rho) truncated after maxDepth bounces: Le * sum_{k<=D} rho^k.
void checkFurnace(int maxDepth, double expected) {
  auto scene = loadTestScene("furnace.gltf");
  RenderOutput out = renderPt(*scene, 16, 32, maxDepth);
  EXPECT_EQ(out.stats.nonFinite, 0u);
  PixelStats s = luminanceStats(out.color);
  double zPix = test::normalQuantileTwoSided(1e-3 / s.n), zMean = test::normalQuantileTwoSided(1e-3);
  double tolMean = zMean * s.sd / std::sqrt(double(s.n)) + 1e-5 * expected;
  EXPECT_NEAR(s.mean, expected, tolMean) << "max depth " << maxDepth << ", pixel sd " << s.sd;
  double tolPix = zPix * s.sd + 1e-5 * expected;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) ASSERT_NEAR(luminance(out.color.rgb(x, y)), expected, tolPix) << x << "," << y;
  // The tolerance must be informative: a few percent at most.
  EXPECT_LT(tolMean, 0.02 * expected);
}

}  // namespace

TEST(PathTracer, WhiteFurnaceConverges) {
  // rho = 0.5, Le = 1: Le / (1 - rho) = 2.
  checkFurnace(-1, 2.0);
}

TEST(PathTracer, MaxDepthHasPbrtMeaning) {
  checkFurnace(0, 1.0);   // emission only
  checkFurnace(1, 1.5);   // + direct
  checkFurnace(2, 1.75);  // + one indirect bounce
}

// A Lambertian plane (rho 0.5) at y = 0 under a point light of intensity I = 10 W/sr at height
// h = 1: L(p) = rho I h / (pi d^3). The pixel value is the average over the pixel footprint, so
// the reference integrates the formula over each pixel with a 16x16 rule; the jitter noise per
// pixel has the footprint's variance / spp.
TEST(PathTracer, PlaneUnderPointLightMatchesAnalytic) {
  auto scene = loadTestScene("plane_point.gltf");
  const int size = 32, spp = 16;
  RenderOutput out = renderPt(*scene, size, spp, 1);
  ASSERT_EQ(out.stats.nonFinite, 0u);
  const double rho = 0.5, I = 10, h = 1;
  double z = test::normalQuantileTwoSided(1e-3 / (size * size));
  int checked = 0;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      std::vector<double> footprint;
      const int q = 16;
      for (int a = 0; a < q; ++a)
        for (int b = 0; b < q; ++b) {
          Ray r = scene->camera.generateRay(x + (a + 0.5f) / q, y + (b + 0.5f) / q, size, size);
          ASSERT_LT(r.d.y, 0);
          double t = -r.o.y / r.d.y;
          double px = r.o.x + t * r.d.x, pz = r.o.z + t * r.d.z;
          double d = std::sqrt(px * px + h * h + pz * pz);
          footprint.push_back(rho * I * h / (kPi * d * d * d));
        }
      // The footprint's variance over the rule's points (divided by their number: the integral's).
      const double mean = test::meanAndError(footprint).mean;
      const double var = test::sampleVariance(footprint, test::Divisor::N);
      double tol = z * std::sqrt(var / spp) + 2e-3 * mean;  // + float and quadrature rounding
      EXPECT_NEAR(out.color.rgb(x, y).x, mean, tol) << x << "," << y;
      ++checked;
    }
  EXPECT_EQ(checked, size * size);
  // The centre pixel is close to the formula's peak rho I / (pi h^2).
  EXPECT_NEAR(out.color.rgb(size / 2, size / 2).x, rho * I / kPi, 0.02 * rho * I / kPi);
}

TEST(PathTracer, CornellBoxRedWallOnTheLeft) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_box", log);
  RenderOutput out = renderPt(*scene, 32, 4, -1);
  double leftR = 0, leftG = 0, rightR = 0, rightG = 0;
  for (int y = 8; y < 24; ++y) {
    leftR += out.color.rgb(1, y).x;
    leftG += out.color.rgb(1, y).y;
    rightR += out.color.rgb(30, y).x;
    rightG += out.color.rgb(30, y).y;
  }
  EXPECT_GT(leftR, 2 * leftG);
  EXPECT_GT(rightG, 2 * rightR);
}

TEST(PathTracer, GlossyScenesRenderWithoutNonFinite) {
  Log log;
  log.quiet = true;
  for (const char* name : {"cornell_glossy", "glossy_room", "veach_mis"}) {
    auto scene = loadBuiltinScene(name, log);
    RenderOutput out = renderPt(*scene, 32, 4, -1);
    EXPECT_EQ(out.stats.nonFinite, 0u) << name;
    for (float v : out.color.data) ASSERT_TRUE(std::isfinite(v)) << name;
    EXPECT_GT(out.color.meanLuminance(), 0.0) << name;
  }
}

TEST(PathTracer, TimeBudgetRendersAtLeastOnePass) {
  auto scene = loadTestScene("furnace.gltf");
  RenderParams rp;
  rp.width = rp.height = 8;
  rp.timeBudget = 0.2;
  rp.quiet = true;
  RenderOutput out = render(*scene, PathTracer(PathParams{}), rp);
  EXPECT_GE(out.stats.spp, 1);
  EXPECT_EQ(out.stats.samples, uint64_t(64) * out.stats.spp);
}
