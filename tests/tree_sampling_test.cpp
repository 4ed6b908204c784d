// Light-tree sampling (integrator/gather_tree.cpp, --method vpl-tree / vsl-tree): unbiased for its light set,
// brute force itself for a few lights, deterministic, and its figures reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/log.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "scene/builtin.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

// Mean image luminance of `method` on one light set (trace seed 5) for the camera seed.
double meanOn(const Scene& scene, const std::string& method, size_t lights, uint64_t seed, int samples = 8,
              int size = 16, int spp = 2) {
  MethodParams mp;
  mp.method = method;
  mp.trace.count = lights;
  mp.trace.seed = 5;
  setMethodOption(mp, "--tree-samples", std::to_string(samples));
  RenderOutput out = test::renderMethod(scene, mp, size, spp, seed);
  EXPECT_EQ(out.stats.nonFinite, 0u);
  return out.color.meanLuminance();
}

}  // namespace

// On one light set, the sampled image's mean over camera seeds equals brute force's: the ratio
// of the two, per seed (12 seeds, 32x32 at 4 spp), averages to 1 within Student's 99.9% quantile
// times its standard error (a false alarm once in a thousand runs), plus 0.2% for the ratio
// estimator's own bias; that tolerance must stay under 5%, so that a sampler 5% off fails. Both
// light kinds; the glossy Cornell box has lights behind receivers
// (bounds of zero) and glossy lobes (bounds far from uniform).
TEST(TreeSampling, UnbiasedForTheLightSet) {
  VSLCUTS_STATISTICS_ONLY_IN_RELEASE();
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  for (const char* kind : {"vpl", "vsl"}) {
    SCOPED_TRACE(kind);
    const int n = 12;
    std::vector<double> r;
    for (uint64_t s = 1; s <= uint64_t(n); ++s)
      r.push_back(meanOn(*scene, std::string(kind) + "-tree", 600, s, 4, 32, 4) /
                  meanOn(*scene, kind, 600, s, 8, 32, 4));
    const test::SeedStats st = test::meanAndError(r);
    const double tol = test::tQuantile1e3(n - 1) * st.se + 2e-3;
    EXPECT_NEAR(st.mean, 1.0, tol) << "se " << st.se;
    EXPECT_GT(st.se, 0.0) << "no sampling noise: the sampler is not sampling";
    // The bound must be able to fail: a sampler 5% off brute force is outside it.
    EXPECT_LT(tol, 0.05) << "se " << st.se;
  }
}

// More samples per point, less noise: the draws have their own stream (the camera paths are
// brute force's), so the difference to brute force on the same light set is the draws' error
// alone. Its median over the pixels of 6 seeds must fall at least 2x from 1 to 16 draws (4x for
// independent draws; the median, as a few near lights give the draws a heavy tail that makes
// squared errors swing 3x between runs).
TEST(TreeSampling, MoreSamplesLessNoise) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  auto medianError = [&](int samples) {
    std::vector<double> e;
    for (uint64_t s = 1; s <= 6; ++s) {
      MethodParams mp;
      mp.method = "vpl-tree";
      mp.trace.count = 600;
      mp.trace.seed = 5;
      setMethodOption(mp, "--tree-samples", std::to_string(samples));
      RenderOutput t = test::renderMethod(*scene, mp, 16, 2, s);
      mp.method = "vpl";
      RenderOutput b = test::renderMethod(*scene, mp, 16, 2, s);
      for (size_t k = 0; k < t.color.data.size(); ++k)
        e.push_back(std::fabs(double(t.color.data[k]) - b.color.data[k]));
    }
    std::nth_element(e.begin(), e.begin() + long(e.size() / 2), e.end());
    return e[e.size() / 2];
  };
  const double one = medianError(1), sixteen = medianError(16);
  EXPECT_LT(sixteen * 2, one) << "1 draw: " << one << ", 16 draws: " << sixteen;
  EXPECT_GT(sixteen, 0.0);
}

TEST(TreeSampling, FewLightsAreBruteForce) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  MethodParams mp;
  mp.method = "vsl-tree";
  mp.trace.count = 5;
  nlohmann::json st;
  auto integ = makeIntegrator(*scene, mp, &st);
  EXPECT_TRUE(st["tree"].contains("skipped")) << st.dump();
  MethodParams bf = mp;
  bf.method = "vsl";
  RenderOutput a = test::renderMethod(*scene, mp, 8, 1, 3), b = test::renderMethod(*scene, bf, 8, 1, 3);
  EXPECT_EQ(a.color.data, b.color.data);
}

TEST(TreeSampling, SameImageForAnyThreadCountAndReportsItsDraws) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("glossy_room", log);
  MethodParams mp;
  mp.method = "vsl-tree";
  mp.trace.count = 2000;
  RenderParams rp;
  rp.width = rp.height = 12;
  rp.spp = 2;
  rp.quiet = true;
  Image first;
  for (int threads : {1, 2}) {
    mp.trace.threads = threads;
    rp.threads = threads;
    auto integ = makeIntegrator(*scene, mp, nullptr);
    RenderOutput out = render(*scene, *integ, rp);
    if (threads == 1) {
      first = out.color;
      nlohmann::json rep = integ->report(out.stats.rays, false);
      ASSERT_TRUE(rep.contains("tree_sampling")) << rep.dump();
      EXPECT_GT(rep["tree_sampling"]["draws"].get<double>(), 0.0);
      EXPECT_GT(rep["tree_sampling"]["steps_per_draw"].get<double>(), 5.0);  // 2,000 lights: depth > 5
    } else {
      EXPECT_EQ(out.color.data, first.data);
    }
  }
}
