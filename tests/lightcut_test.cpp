// The cut's error guarantee against brute force: error within the bounds, zero error is brute
// force, capped cuts keep the mean, the threshold and its floor.
#include "manylight/lightcut.h"

#include <gtest/gtest.h>

#include <memory>

#include "image/metrics.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "light_tree_test_util.h"
#include "manylight/group_cut.h"
#include "manylight/vsl.h"
#include "scene/builtin.h"
#include "test_util.h"

using namespace vslcuts;

using test::randomShadingPoints;
using test::TestPoint;
using test::vslQuadrature;

// The cut guarantee: with every unrefined node's error at most its bound and the refinement
// stopping when the largest bound is below error x total, |cut - brute force| is at most the sum
// of the cut's bounds; with error 0 the cut reaches the leaves and equals brute force.
TEST(Lightcut, ErrorIsWithinTheBoundsAndZeroErrorIsBruteForce) {
  Log log;
  log.quiet = true;
  for (const char* sceneName : {"cornell_box", "cornell_glossy"}) {
    auto scene = loadBuiltinScene(sceneName, log);
    for (bool spherical : {false, true}) {
      MethodParams mp;
      mp.method = spherical ? "vsl" : "vpl";
      mp.trace.count = 1500;
      mp.many.vpl.clampMode = ClampMode::None;
      mp.many.vpl.diffuseEmission = false;
      LightTraceParams tp;
      tp.count = 1500;
      VirtualLightSet set = traceVirtualLights(*scene, tp);
      if (spherical) assignVslRadii(set.lights, VslRadiusParams{}, scene->bounds().diagonal());
      LightTree tree(set.lights, scene->bounds().diagonal(), 5,
                     spherical ? LightTreeBuild::Agglomerative : LightTreeBuild::TopDown);
      Rng rng(16, 1);
      std::vector<TestPoint> pts = randomShadingPoints(*scene, rng, 400, 60);
      for (const TestPoint& sp : pts) {
        const SurfaceInteraction& si = sp.si;
        const Frame& fr = sp.frame;
        const ReflectionBsdf& bsdf = sp.bsdf;
        const Vec3& wo = sp.wo;
        // Deterministic per-light values (VSL: the quadrature), visibility included.
        std::vector<Spectrum> value(set.lights.size());
        double brute = 0;
        for (size_t i = 0; i < set.lights.size(); ++i) {
          const VirtualLight& l = set.lights[i];
          Spectrum c = spherical ? vslQuadrature(l, si.p, fr, bsdf, wo, 24) : vplContribution(l, si.p, fr, bsdf, wo);
          if (!isBlack(c) && !scene->visible(si.p, si.ng, l.p, l.ng)) c = Spectrum(0);
          value[i] = c;
          brute += luminance(c);
        }
        auto eval = [&](uint32_t i) { return value[i]; };
        CutPoint pt{si.p, fr, wo, &bsdf};
        CutStats cs;
        CutParams cp;
        cp.maxCut = 1 << 30;
        Spectrum cut = evaluateCut(tree, pt, cp, eval, rng, cs);
        // Guaranteed: |error| <= cut size x error x total (each unrefined bound <= error x total).
        double total = luminance(cut);
        EXPECT_LE(std::abs(total - brute), double(cs.cutNodes) * cp.error * total + 1e-6 * brute + 1e-12)
            << sceneName << (spherical ? " vsl" : " vpl");
        CutParams zero = cp;
        zero.error = 0;
        CutStats zs;
        Spectrum all = evaluateCut(tree, pt, zero, eval, rng, zs);
        EXPECT_NEAR(luminance(all), brute, 1e-4 * brute + 1e-9);
        EXPECT_LE(zs.cutNodes, set.lights.size());  // zero-bound nodes (no light reaches x) stay
      }
      EXPECT_GE(pts.size(), 40u);
    }
  }
}

// Image level: the cut images' mean stays within the cut error threshold of brute force on the
// same light set (same seed); per pixel the guarantee is the test above.
TEST(Lightcut, ImagesMatchBruteForceOnTheMean) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_box", log);
  for (const char* m : {"vpl", "vsl"}) {
    double means[2];
    for (int cuts = 0; cuts < 2; ++cuts) {
      MethodParams mp;
      mp.method = std::string(m) + (cuts ? "-cuts" : "");
      mp.trace.count = 2000;
      mp.trace.seed = 4;
      nlohmann::json st;
      auto integ = makeIntegrator(*scene, mp, &st);
      if (cuts) {
        EXPECT_TRUE(st.contains("tree"));
      }
      RenderParams rp;
      rp.width = rp.height = 24;
      rp.spp = 1;
      rp.seed = 3;
      rp.quiet = true;
      RenderOutput out = render(*scene, *integ, rp);
      EXPECT_EQ(out.stats.nonFinite, 0u);
      means[cuts] = out.color.meanLuminance();
      if (cuts) {
        EXPECT_LT(out.stats.rays.shadowRays, uint64_t(24 * 24 * 2000 / 2)) << m;
      }
    }
    EXPECT_NEAR(means[1], means[0], CutParams{}.error * means[0]) << m;
  }
}

// Zero-error cuts are brute force exactly, for VSLs too: a pair's random numbers are keyed by its
// shading point and light (GatherContext::pair), so the order in which the cut evaluates the
// pairs and the camera paths do not change them (MRCS: mrcs_test.cpp, AsManyClustersAsLights).
TEST(Lightcut, ZeroErrorImagesAreBruteForceExactly) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  for (const char* kind : {"vpl", "vsl"}) {
    MethodParams bf;
    bf.method = kind;
    bf.trace.count = 3000;
    bf.trace.seed = 5;
    bf.many.direct = DirectMode::Sample;
    Image ref = test::renderMethod(*scene, bf, 16, 2, 9).color;
    MethodParams cut = bf;
    cut.method = std::string(kind) + "-cuts";
    cut.many.cut.error = 0;
    cut.many.cut.maxCut = 1 << 24;
    cut.many.cut.floorFraction = 0;
    ImageMetrics m = compareImages(test::renderMethod(*scene, cut, 16, 2, 9).color, ref);
    EXPECT_LT(m.relMse, 1e-9) << cut.method;
    EXPECT_NEAR(m.meanRatio, 1.0, 1e-5) << cut.method;
  }
}

// Capped cuts keep the mean: on the lamp (a point light and an emissive bulb in a shade, where
// 4-sample groups leave nodes unresolved at --max-cut), one light set's cut capped at 30 nodes is
// set against its uncapped cut, for 6 seeds of camera samples. With the unresolved nodes' lights
// drawn per point (CutParams::sampleCapped) the ratio's mean is 1 within Student's t (99.9%, 5
// degrees of freedom) x its standard error + 3%; with the fixed
// representatives the error is the tree's and stays whatever the samples.
TEST(Lightcut, CappedCutsKeepTheMean) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("lamp_shade", log);
  auto meanOf = [&](int maxCut, bool draw, uint64_t seed) {
    MethodParams mp;
    mp.method = "vsl-cuts";
    mp.trace.count = 20000;
    mp.trace.seed = 1;  // one light set (one tree): its fixed representatives' error stays
    mp.many.direct = DirectMode::Cut;
    mp.many.cut.maxCut = maxCut;
    mp.many.cut.sampleCapped = draw;
    auto integ = makeIntegrator(*scene, mp, nullptr);
    RenderParams rp;
    rp.width = rp.height = 24;
    rp.spp = 4;
    rp.seed = seed;  // the camera samples
    rp.quiet = true;
    return render(*scene, *integ, rp).color.meanLuminance();
  };
  for (bool draw : {true, false}) {
    std::vector<double> ratios;
    for (uint64_t seed = 1; seed <= 6; ++seed) ratios.push_back(meanOf(30, draw, seed) / meanOf(1 << 24, draw, seed));
    const test::SeedStats st = test::meanAndError(ratios);
    double tol = 6.87 * st.se + 0.03;
    if (draw) {
      EXPECT_NEAR(st.mean, 1.0, tol) << "sd " << st.sd;
    } else {
      EXPECT_GT(std::abs(st.mean - 1.0), tol) << "fixed representatives: mean ratio " << st.mean << " sd " << st.sd;
    }
  }
}

TEST(Lightcut, FewLightsSkipTheTree) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_box", log);
  MethodParams mp;
  mp.method = "vpl-cuts";
  mp.trace.count = 5;
  nlohmann::json st;
  auto integ = makeIntegrator(*scene, mp, &st);
  ASSERT_TRUE(st.contains("tree"));
  EXPECT_TRUE(st["tree"].contains("skipped"));
}

// The Weber threshold covers the light already known at the point (direct light, emission): a
// larger known part can only shorten the cut, a huge one stops it at the nodes whose bound is finite; a cut stopped by
// --max-cut with a bound still above the threshold is counted as capped, one that ended by the
// threshold is not.
namespace {
// The Cornell box and 1,500 of its virtual lights.
struct CornellLights {
  std::unique_ptr<Scene> scene;
  VirtualLightSet set;
};
CornellLights cornellLights() {
  Log log;
  log.quiet = true;
  CornellLights c;
  c.scene = loadBuiltinScene("cornell_box", log);
  LightTraceParams tp;
  tp.count = 1500;
  c.set = traceVirtualLights(*c.scene, tp);
  return c;
}
}  // namespace

TEST(Lightcut, KnownLightRaisesTheThresholdAndCappedCutsAreCounted) {
  auto [scene, set] = cornellLights();
  LightTree tree(set.lights, scene->bounds().diagonal(), 5);
  Rng rng(17, 1);
  std::vector<TestPoint> pts = randomShadingPoints(*scene, rng, 200, 20);
  int shorter = 0;
  for (const TestPoint& sp : pts) {
    const SurfaceInteraction& si = sp.si;
    const Frame& fr = sp.frame;
    const ReflectionBsdf& bsdf = sp.bsdf;
    const Vec3& wo = sp.wo;
    auto eval = [&](uint32_t i) { return vplContribution(set.lights[i], si.p, fr, bsdf, wo); };
    CutPoint pt{si.p, fr, wo, &bsdf};
    CutParams cp;
    cp.maxCut = 1 << 30;
    CutStats s0, s1, s2, s3, s4;
    Spectrum c0 = evaluateCut(tree, pt, cp, eval, rng, s0, 0.0f);
    float total = luminance(c0);
    evaluateCut(tree, pt, cp, eval, rng, s1, total);
    evaluateCut(tree, pt, cp, eval, rng, s2, 1e9f * (total + 1.0f));
    evaluateCut(tree, pt, cp, eval, rng, s3, std::numeric_limits<float>::quiet_NaN());
    EXPECT_LE(s1.cutNodes, s0.cutNodes);
    // Only nodes with an infinite point-light bound (x inside their box) are still refined.
    EXPECT_LE(s2.cutNodes, s1.cutNodes);
    shorter += s2.cutNodes < s0.cutNodes;
    EXPECT_EQ(s3.cutNodes, s0.cutNodes);  // a non-finite known part is ignored
    EXPECT_EQ(s0.capped + s1.capped + s2.capped, 0u);
    CutParams small = cp;
    small.maxCut = 2;
    small.error = 0;
    evaluateCut(tree, pt, small, eval, rng, s4, 0.0f);
    EXPECT_EQ(s4.cutNodes, 2u);
    EXPECT_EQ(s4.capped, 1u);
  }
  EXPECT_GE(pts.size(), 10u);
  EXPECT_GE(shorter, int(pts.size()) / 2);
}

// The threshold floor: a point whose every light is occluded (all evaluations 0, bounds without
// visibility) refines every light whose bound is positive without it; with a floor F the cut ends once every bound is
// at most error x F, i.e. every node it refined had a bound above that, and those left are below
// it. Spherical (VSL) tree, so bounds are finite everywhere; also for a shared group cut.
TEST(Lightcut, ThresholdFloorEndsCutsInShadow) {
  auto [scene, set] = cornellLights();
  for (VirtualLight& l : set.lights) l.radius = 0.02f;
  LightTree tree(set.lights, scene->bounds().diagonal(), 5);
  Rng rng(18, 1);
  std::vector<TestPoint> pts = randomShadingPoints(*scene, rng, 100, 20);
  int ended = 0;
  for (const TestPoint& sp : pts) {
    CutPoint pt{sp.si.p, sp.frame, sp.wo, &sp.bsdf};
    auto dark = [&](uint32_t) { return Spectrum(0); };
    CutParams cp;
    cp.maxCut = 1 << 30;
    CutStats s0, s1;
    std::vector<std::pair<int32_t, float>> refined;
    EXPECT_EQ(luminance(evaluateCut(tree, pt, cp, dark, rng, s0, 0.0f)), 0.0f);
    // Pure Weber (threshold 0): every node with a positive bound is refined, down to the lights.
    EXPECT_GT(s0.cutNodes, set.lights.size() / 4);
    // A floor at the root's bound / 50: some nodes are refined, the cut ends well before the leaves.
    LightTreeNode scratch;
    float rootBound = nodeBound(tree.cached(tree.root(), scratch), receiverBound(pt));
    cp.floorLuminance = rootBound / (cp.error * 50);
    EXPECT_EQ(luminance(evaluateCut(tree, pt, cp, dark, rng, s1, 0.0f, &refined)), 0.0f);
    for (const auto& [node, bound] : refined) ASSERT_GT(bound, cp.error * cp.floorLuminance);
    EXPECT_LT(s1.cutNodes, s0.cutNodes);
    ended += s1.cutNodes < s0.cutNodes / 4;
    // A group of two points: the floor scales with their summed weight.
    std::vector<GatherPoint> gp = {{pt, Spectrum(1)}, {pt, Spectrum(1)}};
    CutStats g0, g1;
    CutParams gq = cp;
    gq.floorLuminance = 0;
    evaluateGroupCut(
        tree, gp, gq, [&](uint32_t, uint32_t) { return Spectrum(0); }, rng, g0, 0.0f);
    evaluateGroupCut(
        tree, gp, cp, [&](uint32_t, uint32_t) { return Spectrum(0); }, rng, g1, 0.0f);
    EXPECT_LT(g1.cutNodes, g0.cutNodes);
  }
  EXPECT_GE(pts.size(), 10u);
  EXPECT_GE(ended, int(pts.size()) / 2);
}
