// Light tracing, k-NN radii and the brute-force many-light integrators against analytic answers
// and the path tracer. Many-light images share one light set across pixels, so their pixels are
// correlated: independent estimates come from independent light sets (seeds), and tolerances use
// Student's t quantile for the number of seeds at two-sided 1e-3.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/error.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "manylight/knn.h"
#include "scene/builtin.h"
#include "scene/gltf_loader.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

using test::renderSeeds;
using test::SeedStats;
using test::tQuantile1e3;

using test::loadTestScene;


}  // namespace

// In the closed furnace every light path hits a wall: the first-hit lights carry exactly the
// emitted power, the second-hit ones rho times it (Lambertian sampling weight is exactly rho and
// Russian roulette starts at depth 3); deeper levels are unbiased but random.
TEST(LightTracer, FluxPerDepthInTheFurnace) {
  auto scene = loadTestScene("furnace.gltf");
  LightTraceParams p;
  p.count = 20000;
  p.seed = 3;
  VirtualLightSet set = traceVirtualLights(*scene, p);
  ASSERT_GE(set.lights.size(), p.count);
  double power = kPi * 24.0 * 1.0;  // pi A Le, six 2x2 m walls
  std::map<uint32_t, double> perDepth;
  for (const VirtualLight& l : set.lights) perDepth[l.depth] += l.flux.y;
  EXPECT_NEAR(perDepth[1], power * double(set.paths - 0) / set.paths, 1e-3 * power);
  // The last path may be cut short of nothing (whole paths are kept), so depth 1 and 2 are exact
  // up to float rounding.
  EXPECT_NEAR(perDepth[2], 0.5 * power, 1e-3 * power);
  // Depth 3: each path survives roulette with probability 1/4 carrying 4 rho^2 Phi / P.
  double s = 0.25, se = 0.25 * power * std::sqrt((1 - s) / (s * set.paths));
  EXPECT_NEAR(perDepth[3], 0.25 * power, 4.5 * se + 1e-3 * power);
}

TEST(LightTracer, DeterministicForAnyThreadCount) {
  auto scene = loadTestScene("furnace.gltf");
  LightTraceParams p;
  p.count = 5000;
  p.seed = 9;
  p.threads = 1;
  VirtualLightSet a = traceVirtualLights(*scene, p);
  p.threads = 2;
  VirtualLightSet b = traceVirtualLights(*scene, p);
  ASSERT_EQ(a.lights.size(), b.lights.size());
  for (size_t i = 0; i < a.lights.size(); ++i) {
    ASSERT_EQ(a.lights[i].p, b.lights[i].p);
    ASSERT_EQ(a.lights[i].flux, b.lights[i].flux);
  }
}

TEST(Knn, DistancesDuplicatesAndDegenerateSets) {
  std::vector<Vec3> line;
  for (int i = 0; i < 50; ++i) line.push_back(Vec3(float(i), 0, 0));  // all on a line
  std::vector<float> d = kthNeighbourDistances(line, 2);
  EXPECT_FLOAT_EQ(d[0], 2.0f);   // end point: neighbours at 1 and 2
  EXPECT_FLOAT_EQ(d[25], 1.0f);  // interior: 1, 1
  std::vector<Vec3> dup(20, Vec3(1, 2, 3));
  for (float v : kthNeighbourDistances(dup, 5)) EXPECT_EQ(v, 0.0f);
  EXPECT_TRUE(std::isinf(kthNeighbourDistances({Vec3(0)}, 8)[0]));  // a single light
  std::vector<float> few = kthNeighbourDistances({Vec3(0), Vec3(3, 4, 0)}, 8);
  EXPECT_FLOAT_EQ(few[0], 5.0f);  // fewer than k others: the farthest one
}

TEST(VslRadius, ClampedToTheRange) {
  std::vector<VirtualLight> ls(3);
  ls[0].p = ls[1].p = Vec3(0);  // duplicates: 0 -> rMin
  ls[2].p = Vec3(100, 0, 0);    // isolated -> rMax
  VslRadiusParams p;
  p.k = 1;
  p.rMin = 0.01f;
  p.rMax = 0.5f;
  RadiusStats st = assignVslRadii(ls, p, 10.0f);
  EXPECT_FLOAT_EQ(ls[0].radius, 0.01f);
  EXPECT_FLOAT_EQ(ls[2].radius, 0.5f);
  EXPECT_FLOAT_EQ(st.max, 0.5f);
}

// White furnace, Le = 1, rho = 0.5: every pixel is 2. Unclamped VPLs are unbiased (instant
// radiosity without clamping is a consistent, unbiased estimator), so only the light-set noise
// enters; the camera at the centre sees only wall points at least 0.42 m from any edge, where the
// VPL geometry term is bounded, so the variance is finite.
TEST(ManyLight, FurnaceUnclampedVpl) {
  auto scene = loadTestScene("furnace.gltf");
  MethodParams mp;
  mp.method = "vpl";
  mp.trace.count = 2000;
  mp.many.vpl.clampMode = ClampMode::None;
  SeedStats s = renderSeeds(*scene, mp, 16, 1, 6);
  double tol = tQuantile1e3(s.n - 1) * s.se;
  EXPECT_NEAR(s.mean, 2.0, tol);
  EXPECT_LT(tol, 0.05);
}

// VSLs blur each light over its sphere, a bias of order (r/d)^2 for the few lights close to a
// visible point; in the furnace the radiance field is uniform and r <= 0.05 x diagonal, so the
// bias is far below the light-set noise that sets the tolerance.
TEST(ManyLight, FurnaceVsl) {
  auto scene = loadTestScene("furnace.gltf");
  MethodParams mp;
  mp.method = "vsl";
  mp.trace.count = 2000;
  SeedStats s = renderSeeds(*scene, mp, 16, 1, 6);
  double tol = tQuantile1e3(s.n - 1) * s.se;
  EXPECT_NEAR(s.mean, 2.0, tol);
  EXPECT_LT(tol, 0.05);
}

// Two Lambertian plates 0.5 m apart under a point light, --max-depth 2 (direct + one bounce):
// VPL (unclamped) and VSL against the path tracer, each mean over independent seeds; the
// difference must stay within t(1e-3) times the combined standard error.
TEST(ManyLight, TwoPlatesAgreeWithThePathTracer) {
  auto scene = loadTestScene("two_plates.gltf");
  MethodParams pt;
  pt.path.maxDepth = 2;
  SeedStats ref = renderSeeds(*scene, pt, 16, 128, 8);
  for (const char* m : {"vpl", "vsl"}) {
    MethodParams mp;
    mp.method = m;
    mp.path.maxDepth = 2;
    mp.trace.count = 2000;
    mp.many.vpl.clampMode = ClampMode::None;
    SeedStats s = renderSeeds(*scene, mp, 16, 16, 8);
    double tol = tQuantile1e3(7) * std::sqrt(s.se * s.se + ref.se * ref.se);
    EXPECT_NEAR(s.mean, ref.mean, tol) << m << ": se " << s.se << ", path tracer se " << ref.se;
    EXPECT_LT(tol, 0.03 * ref.mean) << m;
  }
  // The bounce matters: direct light alone is clearly darker.
  MethodParams direct;
  direct.path.maxDepth = 1;
  SeedStats d = renderSeeds(*scene, direct, 16, 16, 3);
  EXPECT_LT(d.mean, 0.97 * ref.mean);
}

TEST(ManyLight, MaxDepthOneUsesNoVirtualLights) {
  auto scene = loadTestScene("furnace.gltf");
  MethodParams mp;
  mp.method = "vpl";
  mp.path.maxDepth = 1;
  nlohmann::json st;
  auto integ = makeIntegrator(*scene, mp, &st);
  EXPECT_EQ(st["lights"].get<size_t>(), 0u);
  RenderParams rp;
  rp.width = rp.height = 8;
  rp.spp = 4;
  rp.quiet = true;
  RenderOutput out = render(*scene, *integ, rp);
  EXPECT_NEAR(out.color.meanLuminance(), 1.5, 0.05);  // Le + rho Le, direct is exact MC
}

// Lights outside the view are dropped only when they cannot light anything the camera sees:
// with VPLs (whose evaluation draws no random numbers) the image is bit-identical with and
// without the culling, and on the glossy room some lights are dropped.
TEST(ManyLight, ViewCullingDropsOnlyUselessLights) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("glossy_room", log);
  std::vector<float> images[2];
  size_t dropped = 0;
  for (int cull = 0; cull < 2; ++cull) {
    MethodParams mp;
    mp.method = "vpl";
    mp.trace.count = 2000;
    mp.many.vpl.clampMode = ClampMode::None;
    mp.cullView = cull == 1;
    nlohmann::json st;
    auto integ = makeIntegrator(*scene, mp, &st);
    if (cull) dropped = st["dropped_outside_view"].get<size_t>();
    RenderParams rp;
    rp.width = rp.height = 24;
    rp.spp = 1;
    rp.quiet = true;
    images[cull] = render(*scene, *integ, rp).color.data;
  }
  EXPECT_GT(dropped, 0u);
  EXPECT_EQ(images[0], images[1]);
}

// Direct light through the cut (--direct cut): the furnace's emissive walls become point samples
// in the tree with the virtual lights; at threshold 0 the cut is every light, so the means are
// the analytic ones (1.5 for direct only: Le + rho Le; 2 in all: Le / (1 - rho)) within t(1e-3)
// times the standard error over independent light and emitter sample sets. Point samples on
// adjacent walls give heavy 1/d^2 tails, hence more seeds than the other furnace tests.
TEST(ManyLight, DirectThroughTheCutInTheFurnace) {
  auto scene = loadTestScene("furnace.gltf");
  for (const char* m : {"vpl-cuts", "vsl-cuts"})
    for (int depth : {1, -1}) {
      MethodParams mp;
      mp.method = m;
      mp.path.maxDepth = depth;
      mp.trace.count = 1000;
      mp.many.vpl.clampMode = ClampMode::None;
      mp.many.direct = DirectMode::Cut;
      mp.many.directSamples = 1024;
      mp.many.cut.error = 0;
      SeedStats s = renderSeeds(*scene, mp, 12, 1, 8);
      double expected = depth == 1 ? 1.5 : 2.0;
      double tol = tQuantile1e3(s.n - 1) * s.se;
      EXPECT_NEAR(s.mean, expected, tol) << m << " max-depth " << depth;
      EXPECT_LT(tol, 0.06 * expected) << m << " max-depth " << depth;
    }
}

TEST(ManyLight, DirectThroughTheCutOnlyWhereEveryLightIsATriangle) {
  auto furnace = loadTestScene("furnace.gltf");
  MethodParams mp;
  mp.method = "vsl-cuts";
  mp.trace.count = 500;
  mp.many.direct = DirectMode::Auto;
  nlohmann::json st;
  makeIntegrator(*furnace, mp, &st);
  ASSERT_TRUE(st.contains("direct"));
  EXPECT_EQ(st["direct"]["emitter_samples"].get<size_t>(), std::max<size_t>(4096, furnace->lights.emissiveTris.size()));
  // A point light cannot become a tree light: auto samples direct light, cut is refused.
  auto point = loadTestScene("plane_point.gltf");
  st = nlohmann::json();
  makeIntegrator(*point, mp, &st);
  EXPECT_FALSE(st.contains("direct"));
  mp.many.direct = DirectMode::Cut;
  try {
    makeIntegrator(*point, mp, nullptr);
    FAIL() << "--direct cut accepted a point light";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--direct"), std::string::npos) << e.what();
  }
  // Two emissive triangles (the Cornell box): auto keeps sampled direct light.
  Log log;
  log.quiet = log.silent = true;
  auto box = loadBuiltinScene("cornell_box", log);
  mp.many.direct = DirectMode::Auto;
  st = nlohmann::json();
  makeIntegrator(*box, mp, &st);
  EXPECT_FALSE(st.contains("direct"));
  // Brute force and MRCS have no cut: the option does not apply.
  mp.method = "vsl";
  st = nlohmann::json();
  makeIntegrator(*furnace, mp, &st);
  EXPECT_FALSE(st.contains("direct"));
}
