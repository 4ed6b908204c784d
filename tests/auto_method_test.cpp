// `--method auto` (integrator/auto_method.h): a pilot chooses per image tile among the path
// tracer, estimator A (VSL cuts, depth-1 lights gathered) and estimator B (the first bounce
// traced); each tile is then rendered by its own estimator. These tests check the dispatch
// (a tile's pixels are its estimator's, bit for bit), the determinism of the choice and of the
// image for any thread count, and the choice itself on two scenes whose answer is known from
// the benches: the path tracer on the directly lit Cornell box, A on the room lit through a
// small patch (docs/hybrid.md).
#include "integrator/auto_method.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "core/log.h"
#include "integrator/progressive.h"
#include "scene/builtin.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

std::unique_ptr<Scene> builtin(const char* name) {
  Log log;
  log.quiet = true;
  return loadBuiltinScene(name, log);
}

MethodParams autoParams(int size, int iterations) {
  MethodParams mp;
  mp.method = "auto";
  mp.trace.count = 2000;
  mp.width = mp.height = size;
  mp.budgetIterations = iterations;
  return mp;
}

RenderOutput renderWith(const Scene& scene, const Integrator& integ, int size, int spp, int threads) {
  RenderParams rp;
  rp.width = rp.height = size;
  rp.spp = spp;
  rp.seed = 5;
  rp.threads = threads;
  rp.quiet = true;
  return render(scene, integ, rp);
}

}  // namespace

// A choice made by hand, half the tiles path-traced and half by A: each tile's pixels equal,
// bit for bit, those of the estimator rendered alone on the same light set and samples.
TEST(Auto, EachTileIsItsEstimators) {
  auto scene = builtin("cornell_box");
  const int size = 32;  // 2 x 2 tiles
  AutoChoice c;
  c.tilesX = c.tilesY = 2;
  c.tile = {Estimator::Pt, Estimator::A, Estimator::A, Estimator::Pt};
  MethodParams base = autoParams(size, 1);
  nlohmann::json st;
  auto tiled = makeTiledIntegrator(*scene, c, base, &st);
  EXPECT_EQ(st["auto"]["tile_map"].get<std::string>(), "pA/Ap");
  RenderOutput mixed = renderWith(*scene, *tiled, size, 2, 0);
  auto pt = makeIntegrator(*scene, autoComponent(base, Estimator::Pt), nullptr);
  auto a = makeIntegrator(*scene, autoComponent(base, Estimator::A), nullptr);
  RenderOutput ptOut = renderWith(*scene, *pt, size, 2, 0), aOut = renderWith(*scene, *a, size, 2, 0);
  int fromPt = 0, fromA = 0;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const bool isPt = (x < 16) == (y < 16);
      const float* want = &(isPt ? ptOut : aOut).color.data[3 * size_t(y * size + x)];
      const float* got = &mixed.color.data[3 * size_t(y * size + x)];
      ASSERT_EQ(std::memcmp(want, got, 3 * sizeof(float)), 0) << x << "," << y;
      (isPt ? fromPt : fromA)++;
    }
  EXPECT_EQ(fromPt, 512);
  EXPECT_EQ(fromA, 512);
  // The two estimators' images differ (else the check above could not tell them apart).
  EXPECT_NE(std::memcmp(ptOut.color.data.data(), aOut.color.data.data(), 3 * sizeof(float) * 16), 0);
}

// The path tracer's tiles take `repeats` paths a sample. Over 8 seeds each, the mean of 16-path
// samples equals the plain path tracer's within Student's t at two-sided 1e-3 (7 degrees of
// freedom) of the combined standard error, and their seed-to-seed variance is below the plain
// one's: it should be 16x smaller, and F(7, 7) exceeds 16 about 7 times in 10,000, while
// repeats that did nothing (ratio 1) would fail half the time.
TEST(Auto, RepeatedPathsKeepTheMean) {
  auto scene = builtin("cornell_box");
  const int size = 16;
  AutoChoice c;
  c.tilesX = c.tilesY = 1;
  c.tile = {Estimator::Pt};
  c.repeats[0] = 16;
  MethodParams base = autoParams(size, 1);
  auto tiled = makeTiledIntegrator(*scene, c, base, nullptr);
  auto pt = makeIntegrator(*scene, autoComponent(base, Estimator::Pt), nullptr);
  RenderParams rp;
  rp.width = rp.height = size;
  rp.spp = 4;
  rp.quiet = true;
  std::vector<double> rep, plain;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    rp.seed = seed;
    rep.push_back(render(*scene, *tiled, rp).color.meanLuminance());
    plain.push_back(render(*scene, *pt, rp).color.meanLuminance());
  }
  const test::SeedStats r = test::meanAndError(rep), p = test::meanAndError(plain);
  EXPECT_NEAR(r.mean, p.mean, test::tQuantile1e3(7) * std::hypot(r.se, p.se));
  EXPECT_LT(r.se, p.se) << "16 paths a sample should cut the spread 4x";
}

// The pilot and the image depend on neither the thread count nor the timing: the choice is
// made from ray counts, and the render is then the progressive one.
TEST(Auto, DeterministicForAnyThreadCount) {
  auto scene = builtin("cornell_box");
  MethodParams mp = autoParams(32, 2);
  setProgressive(mp, true);
  auto run = [&](int threads) {
    mp.trace.threads = threads;
    ProgressiveSource source(*scene, mp, kDefaultRadiusAlpha);
    RenderParams rp;
    rp.width = rp.height = 32;
    rp.spp = 1;
    rp.iterations = 2;
    rp.threads = threads;
    rp.seed = 3;
    rp.quiet = true;
    RenderOutput out = renderIterations(*scene, source, rp);
    return std::make_pair(out.color.data, source.lastPrepare()["auto"]["tile_map"].get<std::string>());
  };
  auto one = run(1), two = run(2);
  EXPECT_EQ(one.second, two.second);
  ASSERT_EQ(one.first.size(), two.first.size());
  EXPECT_EQ(std::memcmp(one.first.data(), two.first.data(), one.first.size() * sizeof(float)), 0);
}

// What it picks: on the Cornell box, lit directly by a ceiling lamp, every tile is path-traced
// (the benches: the path tracer is ahead of both gatherers there); on the room lit through a
// small patch, where a BSDF sample rarely finds the patch, at least three of its four tiles
// gather the depth-1 lights (A, 5-20x the path tracer at equal error in the benches; a tile that
// holds the lit patch itself, seen directly, may go to the path tracer with its Sobol points).
// 32x32, a 20-s budget's prediction.
TEST(Auto, PicksThePathTracerOnDirectLightAndTheGatherThroughAPatch) {
  auto box = builtin("cornell_box");
  MethodParams mp = autoParams(32, 0);
  mp.budgetSeconds = 20;
  mp.trace.count = 10000;
  setProgressive(mp, true);
  AutoChoice onBox = chooseEstimators(*box, mp, kDefaultRadiusAlpha);
  EXPECT_EQ(onBox.share(Estimator::Pt), 1.0) << onBox.summary();
  EXPECT_GT(onBox.repeats[0], 1);
  auto patch = builtin("spot_room_patch");
  AutoChoice onPatch = chooseEstimators(*patch, mp, kDefaultRadiusAlpha);
  EXPECT_GE(onPatch.share(Estimator::A), 0.75) << onPatch.summary();
  // The path tracer's measured variance there is far above the gatherer's (its rare paths
  // through the patch), not only its cost far below.
  EXPECT_GT(onPatch.variance[0], 100 * onPatch.variance[1]) << onPatch.summary();
}

// The pilot's size follows the budget: at most about kPilotShare of it (in ray units) above its
// fewest pixels (256), at most a 16th of the image; B is screened out without its repeated
// pass where even its low estimate is far behind (on the Cornell box, 20-56x at the benches).
TEST(Auto, ThePilotIsSizedByTheBudget) {
  auto box = builtin("cornell_box");
  MethodParams mp = autoParams(96, 0);
  mp.trace.count = 1000;
  setProgressive(mp, true);
  mp.budgetSeconds = 0.5;
  const AutoChoice tight = chooseEstimators(*box, mp, kDefaultRadiusAlpha);
  mp.budgetSeconds = 1000;
  const AutoChoice ample = chooseEstimators(*box, mp, kDefaultRadiusAlpha);
  EXPECT_EQ(tight.pilotPixels, 256u) << tight.summary();
  // A 16th of 96 x 96 = 576 pixels: every 4th of each row and column.
  EXPECT_EQ(ample.pilotPixels, 576u) << ample.summary();
  EXPECT_TRUE(ample.screenedB) << ample.summary();
  EXPECT_EQ(ample.share(Estimator::B), 0.0);
  EXPECT_GT(ample.predictedRelMse[2], 2 * ample.predictedRelMse[0]) << ample.summary();
}
