// Sharp lobes (--sharp-alpha, many_light.h): a surface's BSDF splits into a smooth part, which
// takes and gives virtual light, and a sharp part, which the camera paths trace. The split sums
// to the whole BSDF, its lobe choice is the whole BSDF's, the light set holds no sharp lobe, and
// the many-light estimate stays unbiased for its light set while a scene without sharp lobes
// renders bit for bit as before.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/log.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "integrator/methods.h"
#include "integrator/run_report.h"
#include "manylight/light_tracer.h"
#include "material/bsdf.h"
#include "scene/builtin.h"
#include "scene/gltf_loader.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

std::vector<std::pair<std::string, SurfaceBsdf>> sharpSurfaces() {
  return {
      {"dielectric",
       SurfaceBsdf(ReflectionBsdf::metalRough(Spectrum(0.6f, 0.5f, 0.4f), 0.0f, 2e-3f, 2e-3f, Spectrum(0.04f), 1.0f))},
      {"metal",
       SurfaceBsdf(ReflectionBsdf::metalRough(Spectrum(0.9f, 0.8f, 0.6f), 1.0f, 1e-3f, 4e-3f, Spectrum(0.04f), 1.0f))},
      {"half_metal",
       SurfaceBsdf(ReflectionBsdf::metalRough(Spectrum(0.7f), 0.5f, 5e-3f, 5e-3f, Spectrum(0.04f), 1.0f))},
      {"ward", SurfaceBsdf(ReflectionBsdf::ward(Spectrum(0.02f), Spectrum(0.9f), 1e-3f, 2e-3f))},
      {"transmission", SurfaceBsdf::gltf(Spectrum(0.9f, 0.8f, 0.7f), 0.0f, 3e-3f, 3e-3f, Spectrum(0.04f), 1.0f, 0.6f)}};
}

Vec3 randomDirection(Rng& rng) { return sampleUniformSphere(Vec2(rng.uniform(), rng.uniform())); }

}  // namespace

TEST(SharpLobes, WhichLobesAreSharp) {
  for (auto& [name, b] : sharpSurfaces()) {
    SCOPED_TRACE(name);
    EXPECT_TRUE(b.hasSharpLobe(0.01f));
    EXPECT_FALSE(b.hasSharpLobe(1e-3f)) << "the threshold is strict: no lobe is narrower than alpha 1e-3";
    EXPECT_FALSE(b.hasSharpLobe(0.0f));
    EXPECT_FALSE(b.smoothPart().hasSharpLobe(1.0f));
  }
  EXPECT_FALSE(SurfaceBsdf(ReflectionBsdf::lambert(Spectrum(0.5f))).hasSharpLobe(1.0f));
  // A delta mirror is followed as a delta lobe, not sampled as a sharp one.
  EXPECT_FALSE(
      SurfaceBsdf(ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, 0, 0, Spectrum(0.04f), 1.0f)).hasSharpLobe(1.0f));
  // No specular layer (ior 1): nothing to trace.
  EXPECT_FALSE(SurfaceBsdf(ReflectionBsdf::metalRough(Spectrum(0.5f), 0.0f, 1e-3f, 1e-3f, Spectrum(0), 0.0f))
                   .hasSharpLobe(0.01f));
}

// f = f_smooth + f_sharp for every pair of directions (both sides of a transmitting surface),
// and the density of the whole BSDF's sampler is the mixture P(sharp) pdf_sharp + (1 - P) pdf_smooth:
// so picking a part with sharpProbability and sampling it is sampling the whole BSDF. The sums
// are exact up to float rounding (relative 1e-4).
TEST(SharpLobes, TheTwoPartsSumToTheWholeBsdf) {
  Rng rng = Rng::forKey(3, 4);
  for (auto& [name, b] : sharpSurfaces()) {
    SCOPED_TRACE(name);
    const SurfaceBsdf smooth = b.smoothPart(), sharp = b.sharpPart();
    int checked = 0;
    for (int i = 0; i < 20000; ++i) {
      Vec3 wo = randomDirection(rng), wi = randomDirection(rng);
      wo.z = std::abs(wo.z);
      if (wo.z < 1e-3f) continue;
      // Half the pairs near the mirror direction, where the sharp lobe is not ~0.
      if (i % 2) wi = glm::normalize(Vec3(-wo.x, -wo.y, wo.z) + 2e-3f * randomDirection(rng));
      Spectrum f = b.eval(wo, wi), sum = smooth.eval(wo, wi) + sharp.eval(wo, wi);
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(sum[c], f[c], 1e-4f * std::max(1.0f, f[c])) << i;
      float p = b.sharpProbability(wo.z);
      ASSERT_GE(p, 0.0f);
      ASSERT_LE(p, 1.0f);
      float mix = p * sharp.pdf(wo, wi) + (1 - p) * smooth.pdf(wo, wi), whole = b.pdf(wo, wi);
      ASSERT_NEAR(mix, whole, 1e-4f * std::max(1.0f, whole)) << i;
      ++checked;
    }
    EXPECT_GT(checked, 15000);
    EXPECT_FALSE(sharp.sharpPart().isBlack());
  }
  // A sharp metal has no smooth part at all.
  EXPECT_TRUE(sharpSurfaces()[1].second.smoothPart().isBlack());
}

// The light tracer stores no sharp lobe: a light on a sharp surface keeps its smooth part, a
// surface without one stores nothing (the path goes on). Without the threshold the same scene
// stores sharp lobes, so the check can fail.
TEST(SharpLobes, TheLightSetHoldsNoSharpLobe) {
  Log log;
  log.quiet = true;
  auto scene = loadGltf(std::string(VSLCUTS_SCENE_DATA) + "/stiff/sharp_lobes.gltf", log);
  LightTraceParams tp;
  tp.count = 4000;
  tp.seed = 9;
  tp.sharpAlpha = 0.01f;
  VirtualLightSet set = traceVirtualLights(*scene, tp);
  ASSERT_GE(set.lights.size(), tp.count);
  for (const VirtualLight& vl : set.lights) ASSERT_FALSE(vl.bsdf.hasSharpLobe(0.01f));
  tp.sharpAlpha = 0;
  VirtualLightSet plain = traceVirtualLights(*scene, tp);
  size_t sharp = 0;
  for (const VirtualLight& vl : plain.lights) sharp += vl.bsdf.hasSharpLobe(0.01f);
  EXPECT_GT(sharp, plain.lights.size() / 10);
}

// Unclamped VPLs with whole-BSDF emission are unbiased for their light set, and with the sharp
// lobes traced they stay so: over 12 light sets of 8,000 (each with its own camera samples) their
// mean is the path tracer's within Student's 99.9% quantile for 11 degrees of freedom times the combined
// standard error (a false alarm once in a thousand runs), a tolerance that must stay under 25%
// of the mean. On data/stiff/sharp_lobes (a mirror-like
// metal floor, a near-mirror Ward back wall), where without the split the same estimate is so
// heavy-tailed (cross-check: 0.72 +- 0.59 of the path tracer) that no such test could pass.
TEST(SharpLobes, UnclampedVplsStayUnbiased) {
  VSLCUTS_STATISTICS_ONLY_IN_RELEASE();
  Log log;
  log.quiet = true;
  auto scene = loadGltf(std::string(VSLCUTS_SCENE_DATA) + "/stiff/sharp_lobes.gltf", log);
  MethodParams mp;
  mp.method = "vpl";
  mp.trace.count = 8000;
  mp.many.vpl.clampMode = ClampMode::None;
  mp.many.vpl.diffuseEmission = false;
  test::SeedStats st = test::renderSeeds(*scene, mp, 16, 4, 12);
  // The reference: 8 path-traced images, their spread giving its standard error.
  std::vector<double> ref;
  for (uint64_t s = 0; s < 8; ++s) ref.push_back(test::renderPt(*scene, 16, 128, -1, 500 + s).color.meanLuminance());
  const test::SeedStats r = test::meanAndError(ref);
  const double tol = test::tQuantile1e3(st.n - 1) * std::sqrt(st.se * st.se + r.se * r.se);
  EXPECT_NEAR(st.mean, r.mean, tol) << "se " << st.se << " ref se " << r.se;
  EXPECT_GT(st.se, 0.0);
  // The bound must be able to fail: under a quarter of the path tracer's mean (measured 20%),
  // so that the estimate without the split, 28% low on average, would sit outside it.
  EXPECT_LT(tol, 0.25 * r.mean) << "se " << st.se << " ref se " << r.se;
}

// A scene without sharp lobes never continues a camera path: the glossy Cornell box (alphas 0.09
// and up) renders bit for bit with the threshold at its default and at 0, for every light kind.
TEST(SharpLobes, ASceneWithoutThemIsUnchanged) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  for (const char* method : {"vpl-cuts", "vsl-cuts", "vsl"}) {
    SCOPED_TRACE(method);
    MethodParams mp;
    mp.method = method;
    mp.trace.count = 500;
    mp.trace.seed = 4;
    RenderOutput a = test::renderMethod(*scene, mp, 16, 2, 3);
    mp.trace.sharpAlpha = 0;
    RenderOutput b = test::renderMethod(*scene, mp, 16, 2, 3);
    ASSERT_EQ(a.color.data.size(), b.color.data.size());
    for (size_t i = 0; i < a.color.data.size(); ++i) ASSERT_EQ(a.color.data[i], b.color.data[i]) << i;
  }
}

// The run plan (--stats "plan") says which stages run and why: the sharp lobes and the view cull
// they turn off on sharp_lobes, neither on the Cornell box; the k-NN for VSLs only; the tree.
TEST(SharpLobes, ThePlanSaysWhatRuns) {
  Log log;
  log.quiet = true;
  auto stageOf = [](const nlohmann::json& plan, const std::string& name) {
    for (const auto& s : plan)
      if (s["stage"] == name) return s;
    ADD_FAILURE() << "no stage " << name << " in " << plan.dump();
    return nlohmann::json();
  };
  auto sharp = loadGltf(std::string(VSLCUTS_SCENE_DATA) + "/stiff/sharp_lobes.gltf", log);
  auto box = loadBuiltinScene("cornell_box", log);
  for (const char* method : {"vsl-cuts", "vpl-cuts"}) {
    SCOPED_TRACE(method);
    MethodParams mp;
    mp.method = method;
    mp.trace.count = 300;
    nlohmann::json prep;
    makeIntegrator(*sharp, mp, &prep);
    nlohmann::json plan = planJson(*sharp, prep);
    EXPECT_TRUE(stageOf(plan, "sharp_lobes")["on"].get<bool>());
    EXPECT_NE(stageOf(plan, "sharp_lobes")["why"].get<std::string>().find(std::string(method) == "vsl-cuts" ? "lights"
                                                                                                            : "path"),
              std::string::npos);
    EXPECT_FALSE(stageOf(plan, "view_cull")["on"].get<bool>());
    EXPECT_EQ(stageOf(plan, "knn")["on"].get<bool>(), std::string(method) == "vsl-cuts");
    EXPECT_TRUE(stageOf(plan, "light_tree")["on"].get<bool>());
    EXPECT_TRUE(stageOf(plan, "light_tree").contains("seconds"));
    makeIntegrator(*box, mp, &prep);
    plan = planJson(*box, prep);
    EXPECT_FALSE(stageOf(plan, "sharp_lobes")["on"].get<bool>());
    EXPECT_FALSE(stageOf(plan, "direct_in_cut")["on"].get<bool>());
    EXPECT_FALSE(stageOf(plan, "environment")["on"].get<bool>());
    EXPECT_NE(planLine(plan).find("light_tree"), std::string::npos);
  }
  // The path tracer's plan is the scene's stages alone.
  nlohmann::json plan = planJson(*box, nlohmann::json());
  EXPECT_FALSE(plan.empty());
  for (const auto& s : plan) EXPECT_NE(s["stage"], "light_tree");
}
