// Progressive many-light rendering (integrator/progressive.h): the radius and clamp schedules,
// iterations that converge where one light set cannot, and determinism (threads, resume).
#include "integrator/progressive.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "integrator/render.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

// One integrator for every iteration: today's single light set, rendered in iterations.
class FixedSource : public IterationSource {
 public:
  explicit FixedSource(const Integrator& integ) : integ_(integ) {}
  const Integrator& integrator(int) override { return integ_; }
  bool progressive() const override { return false; }
  std::vector<std::string> aovNames() const override { return integ_.aovNames(); }

 private:
  const Integrator& integ_;
};

RenderParams smallParams(int size, int spp, int iterations) {
  RenderParams rp;
  rp.width = rp.height = size;
  rp.spp = spp;
  rp.iterations = iterations;
  rp.seed = 11;
  rp.quiet = true;
  return rp;
}

// The per-pixel luminance of each iteration's own image, recovered from the running means.
struct IterationImages {
  std::vector<std::vector<double>> lum;  // [iteration][pixel]
};
RenderParams recording(RenderParams rp, IterationImages& rec) {
  auto prev = std::make_shared<std::vector<double>>();
  rp.onIteration = [&rec, prev](const Image& mean, IterationRecord& r) {
    const size_t n = size_t(mean.width) * mean.height;
    const int k = int(rec.lum.size()) + 1;  // iterations so far (equal spp each)
    std::vector<double> cur(n), own(n);
    for (size_t i = 0; i < n; ++i) {
      cur[i] = luminance(Spectrum(mean.data[3 * i], mean.data[3 * i + 1], mean.data[3 * i + 2]));
      own[i] = k * cur[i] - (k - 1) * (prev->empty() ? 0.0 : (*prev)[i]);
    }
    *prev = cur;
    rec.lum.push_back(own);
  };
  return rp;
}

// Mean over pixels of (mean of iterations [0, n) - expected)^2.
double msePerPixel(const IterationImages& im, size_t n, double expected) {
  const size_t px = im.lum[0].size();
  double s = 0;
  for (size_t i = 0; i < px; ++i) {
    double m = 0;
    for (size_t k = 0; k < n; ++k) m += im.lum[k][i];
    m /= double(n);
    s += (m - expected) * (m - expected);
  }
  return s / double(px);
}

}  // namespace

TEST(Progressive, RadiusScheduleFollowsTheRecurrence) {
  for (double alpha : {0.5, 2.0 / 3.0, 0.9}) {
    EXPECT_DOUBLE_EQ(radiusScaleSquared(1, alpha), 1.0);
    EXPECT_DOUBLE_EQ(radiusScaleSquared(2, alpha), (1 + alpha) / 2);
    for (int j = 2; j <= 2000; j = j * 3 / 2 + 1) {
      // PPM: r_{j}^2 = r_{j-1}^2 (j - 1 + alpha) / j.
      EXPECT_NEAR(radiusScaleSquared(j, alpha), radiusScaleSquared(j - 1, alpha) * (j - 1 + alpha) / j, 1e-15);
      // Closed form Gamma(j + alpha) / (Gamma(1 + alpha) Gamma(j + 1)).
      double closed = std::exp(std::lgamma(j + alpha) - std::lgamma(1 + alpha) - std::lgamma(j + 1.0));
      EXPECT_NEAR(radiusScaleSquared(j, alpha), closed, 1e-10 * closed) << j;
    }
    // The rate j^(alpha - 1) / Gamma(1 + alpha) that the consistency argument uses.
    const int j = 100000;
    EXPECT_NEAR(radiusScaleSquared(j, alpha) * std::pow(j, 1 - alpha) * std::tgamma(1 + alpha), 1.0, 1e-4);
  }
}

TEST(Progressive, IterationParamsShrinkRadiiAndRaiseTheClamp) {
  // Each kind's own schedule (its row's `iterate`): VSL radii times s_j, the VPL clamp over
  // s_j^2; neither touches the other's parameter, and the path tracer has none.
  const double alpha = 2.0 / 3.0;
  for (const char* method : {"vsl-cuts", "vpl-cuts", "pt"}) {
    SCOPED_TRACE(method);
    const bool vsl = std::string(method) == "vsl-cuts", vpl = std::string(method) == "vpl-cuts";
    MethodParams base;
    base.method = method;
    base.trace.seed = 42;
    MethodParams p0 = iterationParams(base, 0, alpha);
    EXPECT_EQ(p0.trace.seed, 42u);
    EXPECT_EQ(p0.radius.shrink, 1.0f);
    EXPECT_EQ(p0.many.vpl.clampScale, 1.0f);
    std::vector<uint64_t> seeds = {42};
    for (int i = 1; i < 50; ++i) {
      MethodParams p = iterationParams(base, i, alpha);
      const double s2 = radiusScaleSquared(i + 1, alpha);
      EXPECT_FLOAT_EQ(p.radius.shrink, vsl ? float(std::sqrt(s2)) : 1.0f);
      EXPECT_FLOAT_EQ(p.many.vpl.clampScale, vpl ? float(1 / s2) : 1.0f);  // c_j = c_1 / s_j^2
      if (vsl) {
        EXPECT_LT(p.radius.shrink, i == 1 ? 1.0f : iterationParams(base, i - 1, alpha).radius.shrink);
      }
      for (uint64_t s : seeds) EXPECT_NE(p.trace.seed, s) << "iteration " << i << " reuses a light set";
      seeds.push_back(p.trace.seed);
    }
  }
  // The radius clamps and the emitter samples' spheres shrink with the radii.
  std::vector<VirtualLight> lights(40);
  for (size_t i = 0; i < lights.size(); ++i) lights[i].p = Vec3(float(i), 0, 0);
  VslRadiusParams rp;
  rp.rMax = 100;
  RadiusStats a = assignVslRadii(lights, rp, 10.0f);
  const float r0 = lights[20].radius;
  rp.shrink = 0.25f;
  RadiusStats b = assignVslRadii(lights, rp, 10.0f);
  EXPECT_FLOAT_EQ(lights[20].radius, 0.25f * r0);
  EXPECT_FLOAT_EQ(b.rMin, 0.25f * a.rMin);
  EXPECT_FLOAT_EQ(b.rMax, 0.25f * a.rMax);
}

// One iteration is the single-light-set render, bit for bit; N iterations are bit-identical for
// 1 and 2 threads; resuming after iteration 2 of 4 equals 4 uninterrupted iterations.
TEST(Progressive, DeterministicForThreadsAndResume) {
  auto scene = test::loadTestScene("furnace.gltf");
  for (const char* m : {"vsl-cuts", "vpl-mrcs"}) {
    MethodParams mp;
    mp.method = m;
    mp.trace.count = 300;
    mp.many.mrcs.rows = 16;
    mp.many.mrcs.clusters = 40;
    auto integ = makeIntegrator(*scene, mp, nullptr);
    RenderOutput single = render(*scene, *integ, smallParams(12, 2, 1));
    ProgressiveSource one(*scene, mp, kDefaultRadiusAlpha);
    RenderOutput first = renderIterations(*scene, one, smallParams(12, 2, 1));
    EXPECT_EQ(first.color.data, single.color.data) << m;

    RenderParams t1 = smallParams(12, 2, 3), t2 = t1;
    t1.threads = 1, t2.threads = 2;
    ProgressiveSource s1(*scene, mp, kDefaultRadiusAlpha), s2(*scene, mp, kDefaultRadiusAlpha);
    RenderOutput a = renderIterations(*scene, s1, t1), b = renderIterations(*scene, s2, t2);
    EXPECT_EQ(a.color.data, b.color.data) << m;
    EXPECT_EQ(a.stats.spp, 6);
    EXPECT_EQ(a.stats.iterations.size(), 3u);
    EXPECT_NE(a.color.data, first.color.data) << m;
    if (std::string(m) == "vsl-cuts") {
      // The cut's floor is probed on iteration 0's light set alone; later iterations reuse it.
      const nlohmann::json& floor = s1.lastPrepare()["threshold_floor"];
      EXPECT_FALSE(floor["probed"].get<bool>());
      nlohmann::json st0;
      makeIntegrator(*scene, mp, &st0);
      EXPECT_TRUE(st0["threshold_floor"]["probed"].get<bool>());
      EXPECT_EQ(floor["probe_mean_luminance"], st0["threshold_floor"]["probe_mean_luminance"]);
    }

    std::string ck = test::tempPath(std::string("progressive_") + m + ".ckpt");
    std::remove(ck.c_str());
    RenderParams part = smallParams(12, 2, 2), rest = smallParams(12, 2, 4), whole = smallParams(12, 2, 4);
    part.checkpointPath = rest.checkpointPath = ck;
    part.identity = rest.identity = m;
    rest.resume = true;
    ProgressiveSource sp(*scene, mp, kDefaultRadiusAlpha), sr(*scene, mp, kDefaultRadiusAlpha),
        sw(*scene, mp, kDefaultRadiusAlpha);
    renderIterations(*scene, sp, part);
    RenderOutput resumed = renderIterations(*scene, sr, rest);
    RenderOutput full = renderIterations(*scene, sw, whole);
    EXPECT_EQ(resumed.stats.resumedIterations, 2) << m;
    ASSERT_EQ(resumed.stats.iterations.size(), 2u) << m;
    EXPECT_EQ(resumed.stats.iterations[0].iteration, 2) << m;
    EXPECT_EQ(resumed.color.data, full.color.data) << m;
    // A checkpoint of other iterations' size is refused.
    RenderParams odd = smallParams(12, 3, 4);
    odd.checkpointPath = ck;
    odd.identity = m;
    odd.resume = true;
    ProgressiveSource so(*scene, mp, kDefaultRadiusAlpha);
    EXPECT_THROW(renderIterations(*scene, so, odd), InputError) << m;
    std::remove(ck.c_str());
  }
}

// Per pixel, the variance of one iteration's value about the iterations' mean, averaged over
// pixels; and the standard error of the image mean over the iterations.
namespace {
struct Spread {
  double pixelVariance = 0, meanSe = 0, mean = 0;
};
Spread spread(const IterationImages& im) {
  const size_t px = im.lum[0].size(), n = im.lum.size();
  Spread s;
  std::vector<double> means(n, 0.0);
  std::vector<double> pixel(n);
  for (size_t i = 0; i < px; ++i) {
    for (size_t k = 0; k < n; ++k) pixel[k] = im.lum[k][i];
    s.pixelVariance += test::sampleVariance(pixel) / double(px);
    for (size_t k = 0; k < n; ++k) means[k] += im.lum[k][i] / double(px);
  }
  const test::SeedStats st = test::meanAndError(means);
  s.mean = st.mean;
  s.meanSe = st.se;
  return s;
}
}  // namespace

// Consistency in the white furnace (Le = 1, rho = 0.5: every pixel is 2), for clamped VPLs (the
// automatic term clamp, rising by the schedule) and VSLs (radii shrinking by it): 256 progressive
// iterations of 300 lights at 1 spp, against 256 iterations over one fixed light set.
// - The mean over iterations of independent light sets: the image mean is 2 within t(1e-3, 63)
//   standard errors of the per-iteration means (a tolerance under 1% of 2, measured 0.45%, so
//   that a 1% bias fails); the per-pixel squared error after all N
//   iterations is within 3x of what the measured per-iteration variance allows, sigma^2 / N
//   (mse N / sigma^2 is about chi^2_P / P over P pixels; with 64 pixels, or as few as 16
//   independent ones, 3x is exceeded with probability below 1e-4); and the error after 64
//   iterations is well below (< 1/4) the error after 4 (1/16 expected).
// - One light set fails the same test: its error is frozen in every iteration, so after N
//   iterations its squared error stays far above its own (camera-sample) variance / N.
TEST(Progressive, ConvergesWhereOneLightSetCannot) {
  auto scene = test::loadTestScene("furnace.gltf");
  for (const char* m : {"vpl", "vsl"}) {
    MethodParams mp;
    mp.method = m;
    mp.trace.count = 300;
    const int n = 256;
    IterationImages prog, fixed;
    ProgressiveSource src(*scene, mp, kDefaultRadiusAlpha);
    RenderOutput p = renderIterations(*scene, src, recording(smallParams(8, 1, n), prog));
    EXPECT_EQ(p.stats.nonFinite, 0u);
    auto integ = makeIntegrator(*scene, mp, nullptr);
    FixedSource fsrc(*integ);
    renderIterations(*scene, fsrc, recording(smallParams(8, 1, n), fixed));
    ASSERT_EQ(prog.lum.size(), size_t(n));
    Spread sp = spread(prog), sf = spread(fixed);
    const double mse4 = msePerPixel(prog, 4, 2.0), mse64 = msePerPixel(prog, 64, 2.0);
    const double mseN = msePerPixel(prog, n, 2.0), fixedN = msePerPixel(fixed, n, 2.0);
    const double tol = test::tQuantile1e3(n - 1) * sp.meanSe;
    EXPECT_NEAR(sp.mean, 2.0, tol) << m;
    EXPECT_LT(tol, 0.01 * 2.0) << m << ": a 1% bias would pass";
    EXPECT_LT(mseN, 3 * sp.pixelVariance / n) << m;
    EXPECT_LT(mse64, 0.25 * mse4) << m;
    EXPECT_GT(fixedN, 3 * sf.pixelVariance / n) << m << ": one light set passed the consistency test";
    std::printf(
        "%s: progressive mse after 4 %.3g, 64 %.3g, %d %.3g (sigma^2/N %.3g), mean %.5f +- %.5f; one set: "
        "mse %.3g (sigma^2/N %.3g), mean %.5f\n",
        m, mse4, mse64, n, mseN, sp.pixelVariance / n, sp.mean, sp.meanSe, fixedN, sf.pixelVariance / n, sf.mean);
  }
}

// The clamp schedule: a clamp tight enough to lose a seventh of the furnace's light
// (--clamp-distance 3) rises as c_j = c_1 / s_j^2 ~ j^(1 - alpha), so the later iterations lose
// less: the mean of iterations 192-255 is at most 0.7x as far from 2 as that of iterations 0-63
// (each block mean's standard error is about 0.003, against losses of 0.03-0.3), while one light
// set with the same clamp stays where it began.
TEST(Progressive, ClampRisesAndItsBiasFalls) {
  auto scene = test::loadTestScene("furnace.gltf");
  MethodParams mp;
  mp.method = "vpl";
  mp.trace.count = 300;
  mp.many.vpl.clampDistance = 3;
  const int n = 256;
  auto blockBias = [](const IterationImages& im, int a, int b) {
    double m = 0;
    for (int k = a; k < b; ++k)
      for (double v : im.lum[size_t(k)]) m += v / (double(b - a) * double(im.lum[0].size()));
    return 2.0 - m;
  };
  IterationImages prog, fixed;
  ProgressiveSource src(*scene, mp, kDefaultRadiusAlpha);
  renderIterations(*scene, src, recording(smallParams(8, 1, n), prog));
  auto integ = makeIntegrator(*scene, mp, nullptr);
  FixedSource fsrc(*integ);
  renderIterations(*scene, fsrc, recording(smallParams(8, 1, n), fixed));
  const double early = blockBias(prog, 0, 64), late = blockBias(prog, 192, 256);
  const double one = blockBias(fixed, 0, 64);
  EXPECT_GT(one, 0.2);  // the clamp bites
  EXPECT_LT(late, 0.7 * early);
  EXPECT_LT(early, one);
  EXPECT_GT(blockBias(fixed, 192, 256), 0.9 * one);
  std::printf("clamp loss: one set %.3f; progressive iterations 0-63 %.3f, 192-255 %.3f\n", one, early, late);
}

// The progressive defaults, resolved in the run JSON: the VSL radius scale, the VPL clamp's
// distance and emission; values given are kept.
TEST(Progressive, DefaultsOfTheMode) {
  MethodParams v;
  v.method = "vsl-cuts";
  EXPECT_FLOAT_EQ(toJson(v)["vsl_scale"].get<float>(), 1.0f);
  setProgressive(v, true);
  EXPECT_FLOAT_EQ(toJson(v)["vsl_scale"].get<float>(), kProgressiveRadiusScale);
  v.radius.scale = 2;
  EXPECT_FLOAT_EQ(toJson(v)["vsl_scale"].get<float>(), 2.0f);
  MethodParams c;
  c.method = "vpl-cuts";
  EXPECT_TRUE(toJson(c)["diffuse_emission"].get<bool>());
  setProgressive(c, true);
  EXPECT_FALSE(toJson(c)["diffuse_emission"].get<bool>());
  EXPECT_FLOAT_EQ(toJson(c)["clamp_distance"].get<float>(), kProgressiveClampDistance);
}

// The command: --iterations N renders N light sets, --time is progressive for a many-light
// method (and --iterations 1 keeps one light set), --reference gives each iteration's error in
// --stats, the last equal to the result's; a reference of another size is refused by name;
// --diffuse-emission auto is false and the automatic clamp's distance 0.01 (not 0.05) when
// progressive, and given values are kept.
TEST(Progressive, CommandLine) {
  const std::string ref = test::tempPath("progressive_ref.exr"), out = test::tempPath("progressive_out.exr");
  const std::string stats = test::tempPath("progressive_stats.json");
  const std::string base = " render builtin:cornell_glossy --width 16 --height 16 -q --no-png ";
  ASSERT_EQ(test::runCli(base + "--method pt --spp 16 -o " + ref).exitCode, 0);
  test::RunResult r = test::runCli(base + "--method vsl-cuts --lights 400 --spp 1 --iterations 3 --reference " + ref +
                                   " --stats " + stats + " -o " + out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(test::readFile(stats));
  EXPECT_TRUE(j["params"]["progressive"].get<bool>());
  EXPECT_FLOAT_EQ(j["params"]["vsl_scale"].get<float>(), kProgressiveRadiusScale);  // auto when progressive
  EXPECT_EQ(j["params"]["iterations"], 3);
  EXPECT_EQ(j["spp"], 3);
  ASSERT_EQ(j["iterations"]["per_iteration"].size(), 3u);
  const auto& last = j["iterations"]["per_iteration"][2];
  EXPECT_EQ(last["spp"], 3);
  EXPECT_DOUBLE_EQ(last["relmse"].get<double>(), j["error"]["relmse"].get<double>());
  EXPECT_GE(j["iterations"]["prepare_share"].get<double>(), 0.0);
  EXPECT_LT(j["iterations"]["prepare_share"].get<double>(), 1.0);

  r = test::runCli(base + "--method vpl-cuts --lights 400 --spp 1 --time 0.5 --stats " + stats + " -o " + out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  j = nlohmann::json::parse(test::readFile(stats));
  EXPECT_TRUE(j["params"]["progressive"].get<bool>());
  EXPECT_GE(j["iterations"]["count"].get<int>(), 1);
  EXPECT_FALSE(j["params"]["diffuse_emission"].get<bool>());  // auto: the whole BSDF when progressive
  EXPECT_FLOAT_EQ(j["params"]["clamp_distance"].get<float>(), kProgressiveClampDistance);
  r = test::runCli(base +
                   "--method vpl-cuts --lights 400 --spp 1 --iterations 2 --diffuse-emission true "
                   "--clamp-distance 0.2 --stats " +
                   stats + " -o " + out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  j = nlohmann::json::parse(test::readFile(stats));
  EXPECT_TRUE(j["params"]["diffuse_emission"].get<bool>());
  EXPECT_FLOAT_EQ(j["params"]["clamp_distance"].get<float>(), 0.2f);
  r = test::runCli(base + "--method vpl-cuts --lights 400 --spp 1 --time 0.3 --iterations 1 --stats " + stats + " -o " +
                   out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  j = nlohmann::json::parse(test::readFile(stats));
  EXPECT_FALSE(j["params"].contains("progressive"));
  EXPECT_FALSE(j.contains("iterations"));
  EXPECT_TRUE(j["params"]["diffuse_emission"].get<bool>());  // auto: the classic baseline for one set
  EXPECT_FLOAT_EQ(j["params"]["clamp_distance"].get<float>(), kClampDistance);

  r = test::runCli(
      " render builtin:cornell_glossy --width 8 --height 8 -q --no-png --method vsl --lights 100 "
      "--iterations 2 --reference " +
      ref + " -o " + out);
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.output.find(ref), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("is 16x16 but the render is 8x8"), std::string::npos) << r.output;
  r = test::runCli(base + "--method pt --spp 1 --iterations 2 -o " + out);
  EXPECT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("--iterations has no effect with --method pt"), std::string::npos) << r.output;
}
