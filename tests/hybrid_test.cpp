// Estimator B (--first-bounce trace, many_light.h, docs/hybrid.md): emission and direct light as
// the path tracer takes them, one indirect bounce traced (a BSDF sample and the direct light at
// its hit), and only the virtual lights of depth >= 2 gathered. Each path must be counted once,
// and --max-depth must keep its meaning. Many-light images share one light set across pixels, so
// independent estimates come from independent light sets (seeds); tolerances are Student's t at
// two-sided 1e-3 for the seeds' degrees of freedom (a false alarm once in a thousand runs), and
// each test bounds its tolerance so that a miscount (a bounce counted twice or not at all) fails.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/log.h"
#include "integrator/methods.h"
#include "scene/builtin.h"
#include "scene/gltf_loader.h"
#include "test_util.h"

using namespace vslcuts;
using test::loadTestScene;
using test::renderSeeds;
using test::SeedStats;
using test::tQuantile1e3;

namespace {

MethodParams traced(const std::string& method, int maxDepth) {
  MethodParams mp;
  mp.method = method;
  mp.path.maxDepth = maxDepth;
  mp.trace.count = 2000;
  mp.many.vpl.clampMode = ClampMode::None;
  mp.many.vpl.diffuseEmission = false;
  mp.many.firstBounce = FirstBounce::Trace;
  return mp;
}

}  // namespace

// The white furnace (Le = 1, rho = 0.5): a path of k bounces carries 0.5^k, so at --max-depth D
// every pixel is sum_{k=0..D} 0.5^k: 1.75 at D = 2 (emission, direct light and the traced bounce
// alone: no light of depth >= 2 can serve a first hit), 1.875 at D = 3 (the depth-2 lights add
// the third bounce) and 2 unlimited. The bounce counted twice would add 0.25 and left out would
// take it away; each tolerance is held below a fifth of that. Unclamped VPLs (unbiased for their
// light set) and VSLs with cuts, whose blur is far below the noise in this uniform field
// (many_light_test.cpp, FurnaceVsl); and VSL cuts whose gather is played with probability 1/4.
TEST(Hybrid, TheFurnaceCountsEachBounceOnce) {
  auto scene = loadTestScene("furnace.gltf");
  for (auto [depth, want] : {std::pair{2, 1.75}, {3, 1.875}, {-1, 2.0}}) {
    for (const char* m : {"vpl", "vsl-cuts"}) {
      MethodParams mp = traced(m, depth);
      SeedStats s = renderSeeds(*scene, mp, 12, 2, 6);
      double tol = tQuantile1e3(s.n - 1) * s.se;
      EXPECT_NEAR(s.mean, want, tol + 1e-3) << m << " at --max-depth " << depth;
      EXPECT_LT(tol, 0.05) << m << " at --max-depth " << depth;
    }
  }
  // B's gather played with probability 1/4 and weighted by 4 (--gather-probability): still 2.
  {
    MethodParams mp = traced("vsl-cuts", -1);
    mp.many.gatherProbability = 0.25f;
    SeedStats s = renderSeeds(*scene, mp, 12, 16, 8);
    double tol = tQuantile1e3(s.n - 1) * s.se;
    EXPECT_NEAR(s.mean, 2.0, tol + 1e-3) << "gather probability 1/4";
    EXPECT_LT(tol, 0.05);
  }
  // At --max-depth 2 no light is kept: the image is the path tracer's two bounces.
  nlohmann::json st;
  makeIntegrator(*scene, traced("vpl", 2), &st);
  EXPECT_EQ(st["lights"].get<size_t>(), 0u);
  EXPECT_GT(st["first_bounce"]["dropped_depth1_lights"].get<size_t>(), 0u);
  // Unlimited depth: every light of depth 1 is dropped, the others kept.
  makeIntegrator(*scene, traced("vpl", -1), &st);
  EXPECT_GT(st["lights"].get<size_t>(), 0u);
}

// The furnace with a perfect mirror sphere in view (many_light_test.cpp, FurnaceSeenThroughAMirror):
// the traced bounce that meets the mirror goes on through it (the delta paths), so the answer is
// still 2, within t at 1e-3 over 8 light sets and the 1% blur allowance of that test.
TEST(Hybrid, TheMirrorFurnaceStaysTwo) {
  auto scene = loadTestScene("furnace_mirror.gltf");
  MethodParams mp = traced("vsl", -1);
  SeedStats s = renderSeeds(*scene, mp, 12, 2, 8);
  double tol = tQuantile1e3(s.n - 1) * s.se;
  EXPECT_NEAR(s.mean, 2.0, tol + 0.02);
  EXPECT_LT(tol, 0.05);
}

// The mean over `seeds` of (B's image mean - the other method's), each pair rendered with the
// same camera samples (the render seed fixes every pixel's sample positions) and, for two
// many-light methods, the same light paths, so the noise they share cancels: that of emitters
// and sharp highlights seen at pixel edges, and of the light set.
SeedStats paired(const Scene& scene, const MethodParams& b, const MethodParams& other, int spp, int seeds) {
  std::vector<double> d;
  for (int s = 0; s < seeds; ++s) {
    MethodParams mb = b, mo = other;
    mb.trace.seed = mo.trace.seed = 1000 + uint64_t(s);
    double vb = test::renderMethod(scene, mb, 12, spp, 77 + uint64_t(s)).color.meanLuminance();
    double vo = test::renderMethod(scene, mo, 12, spp, 77 + uint64_t(s)).color.meanLuminance();
    d.push_back(vb - vo);
  }
  return test::meanAndError(d);
}

// On rooms: the built-in Cornell box (diffuse) and glossy Cornell box, and data/stiff/sharp_lobes
// (a near-mirror metal floor and Ward wall, whose sharp lobes are traced as paths beside the
// traced bounce), paired over 8 seeds (t at 1e-3 for 7 degrees of freedom).
// - At --max-depth 2 B keeps no light (the furnace test), so it is a path tracer of emission,
//   direct light and the traced bounce, unbiased: against the path tracer the difference is 0
//   within t times its standard error, which is held below half of the bounce's share (the
//   depth-2 image less the direct light's), so a bounce left out fails, and so does one
//   counted twice.
// - Unlimited, B against A (the depth-1 lights gathered) on the same light paths with VSL
//   cuts: they differ only in how the one-bounce light is taken, so the difference is 0 within
//   t times its standard error plus 2% of the mean, the VSL blur of the depth-1 lights that A
//   has and B has not (the blur of all lights is 0.4-1.3% on these boxes, docs/cross_check.md);
//   A itself is checked against the path tracer by bench/cross_check.py and ManyLight tests.
//   (Against the path tracer itself the pair is too noisy here at a test's budget: the sharp
//   highlights of a 16-spp path tracer. Unclamped VPLs, unbiased but heavy-tailed at the rooms'
//   corners, need hundreds of light sets: over 200 they give 0.9868 of an 8,192-spp path
//   tracer on the Cornell box at 12x12, and the gathered depth-1 lights 0.9869.)
TEST(Hybrid, RoomsCountEachBounceOnce) {
  Log log;
  log.quiet = true;
  struct Case {
    std::string name;
    std::unique_ptr<Scene> scene;
  };
  Case cases[] = {{"cornell_box", loadBuiltinScene("cornell_box", log)},
                  {"cornell_glossy", loadBuiltinScene("cornell_glossy", log)},
                  {"sharp_lobes", loadGltf(std::string(VSLCUTS_SCENE_DATA) + "/stiff/sharp_lobes.gltf", log)}};
  for (const Case& c : cases) {
    // Under the sanitizers the scene of most code paths alone (sharp lobes traced and gathered;
    // 49 s there for the three).
    if (test::kSanitized && c.name != "sharp_lobes") continue;
    MethodParams pt2, direct;
    pt2.path.maxDepth = 2;
    direct.path.maxDepth = 1;
    const double full2 = test::renderMethod(*c.scene, pt2, 12, 256, 5).color.meanLuminance();
    const double bounce = full2 - test::renderMethod(*c.scene, direct, 12, 256, 5).color.meanLuminance();
    SeedStats d2 = paired(*c.scene, traced("vpl", 2), pt2, 32, 8);
    double tol2 = tQuantile1e3(7) * d2.se;
    EXPECT_NEAR(d2.mean, 0.0, tol2) << c.name << " at --max-depth 2: B - path tracer " << d2.mean << " +- " << d2.se;
    EXPECT_LT(tol2, 0.5 * bounce) << c.name << ": the bounce is " << bounce << " of " << full2;

    MethodParams b = traced("vsl-cuts", -1), a = b;
    a.many.firstBounce = FirstBounce::Gather;
    SeedStats d = paired(*c.scene, b, a, 8, 8);
    double tol = tQuantile1e3(7) * d.se;
    EXPECT_NEAR(d.mean, 0.0, tol + 0.02 * full2) << c.name << ": B - A " << d.mean << " +- " << d.se;
    EXPECT_LT(tol, 0.5 * bounce) << c.name;
  }
}

// B's cuts are smaller than A's for the same light paths on the glossy Cornell box (one light
// set): they hold only the dimmer, smoother depth >= 2 lights, and their threshold also counts the
// traced bounce (ShadingPoint::known). The test does not tell the two causes apart; it fails if
// B's cut is within 80% of A's.
TEST(Hybrid, CutsEndEarlier) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  MethodParams a;
  a.method = "vsl-cuts";
  a.trace.count = 4000;
  a.many.direct = DirectMode::Sample;
  MethodParams b = a;
  b.many.firstBounce = FirstBounce::Trace;
  nlohmann::json sa, sb;
  auto ia = makeIntegrator(*scene, a, &sa), ib = makeIntegrator(*scene, b, &sb);
  RenderParams rp;
  rp.width = rp.height = 16;
  rp.spp = 1;
  rp.quiet = true;
  RenderOutput oa = render(*scene, *ia, rp), ob = render(*scene, *ib, rp);
  nlohmann::json ra = ia->report(oa.stats.rays, false), rb = ib->report(ob.stats.rays, false);
  ASSERT_TRUE(ra.contains("cut") && rb.contains("cut")) << ra.dump();
  double na = ra["cut"]["average"].get<double>(), nb = rb["cut"]["average"].get<double>();
  EXPECT_LT(nb, 0.8 * na) << "cut nodes per point: gather " << na << ", trace " << nb;
}
