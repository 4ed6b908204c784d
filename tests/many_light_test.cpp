// The brute-force many-light integrators against analytic answers and the path tracer (light
// tracing is tested in light_tracer_test.cpp, the k-NN radii in vsl_radius_test.cpp). Many-light
// images share one light set across pixels, so their pixels are correlated: independent
// estimates come from independent light sets (seeds), and tolerances use Student's t quantile
// for the number of seeds at two-sided 1e-3.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "manylight/emitter_samples.h"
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

// The furnace with a perfect mirror sphere (F0 = 1, roughness 0) in view: the field stays
// uniform, so every pixel is still 2, but a wall sees part of its light (emission and the
// walls' reflection) through the mirror, where no virtual light is stored and a light's shadow
// ray cannot bend. With the delta paths (many_light.h) a smooth point's sampled ray goes on
// through the mirror and the answer is 2 within the light sets' noise (t at 1e-3 over 12
// seeds) and the blur's allowance below; without them instant radiosity's paths lose that light: the mean falls clearly
// below 2 (7% at this sphere's size), which shows the check can fail. VSLs, whose pairs are bounded: points seen
// through the mirror reach the walls' edges, where an unclamped VPL pair has no finite variance. The cut at zero error
// (its samples' points gathered as a group) takes the same paths: it equals brute force on the same lights.
TEST(ManyLight, FurnaceSeenThroughAMirror) {
  auto scene = loadTestScene("furnace_mirror.gltf");
  MethodParams mp;
  mp.method = "vsl";
  mp.trace.count = 2000;
  SeedStats s = renderSeeds(*scene, mp, 16, 1, 12);
  double tol = tQuantile1e3(s.n - 1) * s.se;
  // Plus 1% for the VSL blur where a sphere meets a wall's edge, which the mirror shows (the
  // blur's measured size on the cross-check's boxes: 0.4-1.3% of the mean).
  EXPECT_NEAR(s.mean, 2.0, tol + 0.02);
  EXPECT_LT(tol, 0.05);
  MethodParams off = mp;
  off.many.deltaPaths = false;
  SeedStats o = renderSeeds(*scene, off, 16, 1, 12);
  EXPECT_LT(o.mean, 2.0 - tQuantile1e3(o.n - 1) * o.se - 0.06);

  RenderOutput brute = test::renderMethod(*scene, mp, 16, 2, 5);
  MethodParams cut = mp;
  cut.method = "vsl-cuts";
  for (auto [name, value] :
       {std::pair{"--cut-error", "0"}, {"--max-cut", "16777216"}, {"--cut-floor", "0"}, {"--direct", "sample"}})
    setMethodOption(cut, name, value);
  RenderOutput exact = test::renderMethod(*scene, cut, 16, 2, 5);
  EXPECT_NEAR(exact.color.meanLuminance() / brute.color.meanLuminance(), 1.0, 1e-4);
}

// A floor of white plastic with a delta coat (roughness 0) beside a mirror sphere: the path
// goes on through the coat's delta lobe, and the floor's diffuse base, which sees much of its
// light through the mirror, gets it from a side path (many_light.h). VSLs (1,000 lights, 8 spp,
// 12 light sets) against the path tracer (12 seeds of 64 spp): equal within t at 1e-3 of the
// combined standard error plus 5% of the mean, the VSL blur's envelope (docs/cross_check.md),
// which here also holds the light of paths that would branch twice (the floor seen through the
// mirror lighting itself through it again), left out by side paths. Measured apart: unclamped
// VPLs, which do not blur, 1-2% low over 128 light sets; these VSLs 4% low. Without the delta
// paths the mean is far below that band (19% below the path tracer; the cut, to keep the test
// short).
TEST(ManyLight, CoatedFloorBesideAMirror) {
  auto scene = loadTestScene("coat_mirror.gltf");
  MethodParams pt;
  SeedStats ref = renderSeeds(*scene, pt, 16, 64, 12);  // as many seeds as below: t for 11 dof holds
  MethodParams mp;
  mp.method = "vsl";
  mp.trace.count = 1000;
  SeedStats s = renderSeeds(*scene, mp, 16, 8, 12);
  const double bias = 0.05 * ref.mean;
  double tol = tQuantile1e3(s.n - 1) * std::hypot(s.se, ref.se);
  EXPECT_NEAR(s.mean, ref.mean, tol + bias);
  EXPECT_LT(tol, 0.07 * ref.mean);
  mp.method = "vsl-cuts";
  mp.many.deltaPaths = false;
  SeedStats o = renderSeeds(*scene, mp, 16, 8, 12);
  EXPECT_LT(o.mean, ref.mean - tQuantile1e3(o.n - 1) * std::hypot(o.se, ref.se) - bias);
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

// A point light that carries nearly all the power beside many emissive triangles (Khronos'
// LightsPunctualLamp's kind): here it stands outside the closed furnace, so the image is still the
// furnace's analytic 1.5 at max-depth 1. The triangles' samples are drawn from their own power, so
// every one of the --direct-samples is kept (stratified over the CDF of all lights, nearly every
// one landed on the point light and was dropped: unbiased, with a variance no render could
// average away), and the mean is 1.5 within t(1e-3) times its standard error over 8 seeds.
TEST(ManyLight, EmitterSamplesBesideAPowerfulPointLight) {
  auto scene = loadTestScene("furnace.gltf");
  PunctualLight outside;
  outside.position = scene->bounds().hi + Vec3(1);
  outside.intensity = Spectrum(1e5f);
  scene->lights.punctual.push_back(outside);
  scene->commit();
  double triPower = 0;
  for (size_t i = 0; i < scene->lights.emissiveTris.size(); ++i) triPower += scene->lights.power[i];
  ASSERT_LT(triPower, 1e-3 * scene->lights.totalPower());
  for (const char* m : {"vpl-cuts", "vsl-cuts"}) {
    MethodParams mp;
    mp.method = m;
    mp.path.maxDepth = 1;
    mp.many.direct = DirectMode::Cut;
    mp.many.directSamples = 1024;
    mp.many.cut.error = 0;
    nlohmann::json st;
    makeIntegrator(*scene, mp, &st);
    EXPECT_EQ(st["direct"]["emitter_samples"].get<size_t>(), 1024u) << m;
    EXPECT_EQ(st["direct"]["punctual_lights"].get<size_t>(), 1u) << m;
    SeedStats s = renderSeeds(*scene, mp, 12, 1, 8);
    double tol = tQuantile1e3(s.n - 1) * s.se;
    EXPECT_NEAR(s.mean, 1.5, tol) << m;
    EXPECT_LT(tol, 0.06 * 1.5) << m;
  }
}

namespace {

using test::addFloor;
using test::addTriangle;

// A 10 x 10 m floor (y = 0, Lambertian 0.5) and a Lambertian occluder triangle at y = 1.2 under
// `points` point and `spots` spot lights 0.3-3 m above the floor and a directional light (a sun
// at 35 degrees), the camera at (0, 5, 7) looking at the floor's centre.
std::unique_ptr<Scene> punctualScene(int points, int spots, uint64_t seed = 5) {
  auto s = std::make_unique<Scene>();
  Material m;
  m.baseColor = Spectrum(0.5f);
  s->materials = {m};
  addFloor(*s, 5, 0);
  addTriangle(*s, Vec3(-2, 1.2f, -2), Vec3(0, 1.2f, 2), Vec3(2, 1.2f, -2), 0);
  Rng rng(seed, 3);
  for (int i = 0; i < points + spots; ++i) {
    PunctualLight l;
    l.position = Vec3(8 * rng.uniform() - 4, 0.3f + 2.7f * rng.uniform(), 8 * rng.uniform() - 4);
    l.intensity = Spectrum(0.5f + rng.uniform(), 1, 0.5f + rng.uniform());
    if (i >= points) {
      l.type = LightType::Spot;
      l.direction = glm::normalize(Vec3(rng.uniform() - 0.5f, -1, rng.uniform() - 0.5f));
      l.cosOuter = std::cos(0.3f + 0.8f * rng.uniform());
      l.cosInner = std::cos(std::acos(l.cosOuter) * rng.uniform());
    }
    s->lights.punctual.push_back(l);
  }
  PunctualLight sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(Vec3(0.3f, -0.7f, 0.2f));
  sun.intensity = Spectrum(2);
  s->lights.punctual.push_back(sun);
  s->commit();
  Vec3 eye(0, 5, 7), fwd = glm::normalize(Vec3(0) - eye);
  Vec3 right = glm::normalize(glm::cross(fwd, Vec3(0, 1, 0))), up = glm::cross(right, fwd);
  s->camera.yfov = glm::radians(60.0f);
  s->camera.cameraToWorld = Mat4(Vec4(right, 0), Vec4(up, 0), Vec4(-fwd, 0), Vec4(eye, 1));
  return s;
}

}  // namespace

// Punctual lights through the cut: point, spot and directional lights are tree lights as they
// are (no sampling), so at cut error 0 and max-depth 1 the radiance along a camera ray is exactly
// sum_i f I_i falloff_i cos_i / d_i^2 V_i + f E cos V, written out here from the scene's lights:
// to float rounding for both kinds, at the 128 rays through a 16x16 image that hit (some in the occluder's
// shadow). At the default 2% threshold the image mean stays within 2% of it.
TEST(ManyLight, PunctualLightsThroughTheCutAreExact) {
  auto scene = punctualScene(20, 20);
  for (const char* m : {"vpl-cuts", "vsl-cuts"}) {
    MethodParams mp;
    mp.method = m;
    mp.path.maxDepth = 1;
    mp.many.direct = DirectMode::Cut;
    mp.many.cut.error = 0;
    nlohmann::json st;
    auto integ = makeIntegrator(*scene, mp, &st);
    EXPECT_EQ(st["direct"]["punctual_lights"].get<size_t>(), 41u) << m;
    Rng rng(9, 1);
    int shadowed = 0, checked = 0;
    for (int k = 0; k < 128; ++k) {
      Ray ray = scene->camera.generateRay(16 * rng.uniform(), 16 * rng.uniform(), 16, 16);
      SurfaceInteraction si;
      if (!scene->intersect(ray, &si)) continue;
      Frame f;
      ReflectionBsdf b = scene->bsdf(si, &f).reflection();
      Vec3 wo = f.toLocal(-ray.d);
      Spectrum expected(0);
      for (const PunctualLight& l : scene->lights.punctual) {
        Vec3 wi = l.type == LightType::Directional ? -l.direction : glm::normalize(l.position - si.p);
        float d2 = l.type == LightType::Directional ? 1.0f : glm::dot(l.position - si.p, l.position - si.p);
        Vec3 wl = f.toLocal(wi);
        if (wl.z <= 0 || wo.z <= 0) continue;
        Vec3 o = si.p + rayEpsilon(si.p) * si.ng;
        bool vis = l.type == LightType::Directional ? !scene->occluded(o, wi, kInf)
                                                    : scene->visibleSided(si.p, si.ng, l.position, Vec3(0));
        shadowed += !vis;
        float fall = l.type == LightType::Spot ? LightSet::spotFalloff(l, glm::dot(-wi, l.direction)) : 1.0f;
        if (vis) expected += b.eval(wo, wl) * l.intensity * (fall * wl.z / d2);
      }
      RayCounters c;
      Rng r2(k, 2);
      Spectrum got = integ->Li(*scene, ray, r2, c, nullptr);
      EXPECT_NEAR(luminance(got), luminance(expected), 1e-4f * luminance(expected) + 1e-7f) << m << " ray " << k;
      ++checked;
    }
    EXPECT_GT(checked, 60) << m;
    EXPECT_GT(shadowed, 10) << m << ": the occluder shadows nothing";
    // The default threshold against error 0 on the image.
    RenderParams rp;
    rp.width = rp.height = 16;
    rp.spp = 2;
    rp.quiet = true;
    double exact = render(*scene, *integ, rp).color.meanLuminance();
    mp.many.cut.error = 0.02f;
    auto approx = makeIntegrator(*scene, mp, nullptr);
    double mean = render(*scene, *approx, rp).color.meanLuminance();
    EXPECT_NEAR(mean, exact, 0.02 * exact) << m;
  }
}

// Which scenes send direct light through the cut by default: more than 8 emitters (the
// furnace's 12 emissive triangles with the default sample count; 41 punctual lights, also under
// an environment, which stays sampled), sampled with few emitters (the Cornell box's 2
// triangles, one point light) unless the render is progressive (new emitter samples every
// iteration); `cut` takes every kind of light; brute force and MRCS have no cut.
TEST(ManyLight, DirectThroughTheCutWhereThereAreManyEmitters) {
  auto furnace = loadTestScene("furnace.gltf");
  MethodParams mp;
  mp.method = "vsl-cuts";
  mp.trace.count = 500;
  mp.many.direct = DirectMode::Auto;
  nlohmann::json st;
  makeIntegrator(*furnace, mp, &st);
  ASSERT_TRUE(st.contains("direct"));
  EXPECT_EQ(st["direct"]["emitter_samples"].get<size_t>(), std::max<size_t>(4096, furnace->lights.emissiveTris.size()));
  auto many = punctualScene(20, 20);
  st = nlohmann::json();
  makeIntegrator(*many, mp, &st);
  ASSERT_TRUE(st.contains("direct"));
  EXPECT_EQ(st["direct"]["punctual_lights"].get<size_t>(), 41u);
  // One point light: sampled by default, through the cut when asked.
  auto point = loadTestScene("plane_point.gltf");
  st = nlohmann::json();
  makeIntegrator(*point, mp, &st);
  EXPECT_EQ(st["direct"]["mode"], "sample");
  MethodParams progressive = mp;
  setProgressive(progressive, true);
  st = nlohmann::json();
  makeIntegrator(*point, progressive, &st);
  EXPECT_EQ(st["direct"]["mode"], "cut") << "progressive iterations renew their emitter samples";
  progressive.method = "vpl-cuts";
  st = nlohmann::json();
  makeIntegrator(*point, progressive, &st);
  EXPECT_EQ(st["direct"]["mode"], "cut");
  mp.many.direct = DirectMode::Cut;
  st = nlohmann::json();
  makeIntegrator(*point, mp, &st);
  ASSERT_TRUE(st.contains("direct"));
  EXPECT_EQ(st["direct"]["punctual_lights"].get<size_t>(), point->lights.punctual.size());
  // Many emitters and an environment: the emitters through the cut, the environment sampled
  // (or in the tree as directional samples with --direct-env cut).
  many->lights.envL = Spectrum(0.2f);
  mp.many.direct = DirectMode::Auto;
  st = nlohmann::json();
  makeIntegrator(*many, mp, &st);
  ASSERT_TRUE(st.contains("direct"));
  EXPECT_TRUE(st["direct"]["environment_sampled"].get<bool>());
  EXPECT_EQ(st["direct"]["environment_samples"].get<size_t>(), 0u);
  mp.many.envInCut = true;
  st = nlohmann::json();
  makeIntegrator(*many, mp, &st);
  EXPECT_FALSE(st["direct"]["environment_sampled"].get<bool>());
  EXPECT_EQ(st["direct"]["environment_samples"].get<size_t>(), kDefaultEnvironmentSamples);
  mp.many.envInCut = false;
  // Two emissive triangles (the Cornell box): auto keeps sampled direct light.
  Log log;
  log.quiet = log.silent = true;
  auto box = loadBuiltinScene("cornell_box", log);
  st = nlohmann::json();
  makeIntegrator(*box, mp, &st);
  EXPECT_EQ(st["direct"]["mode"], "sample");
  EXPECT_NE(st["direct"]["reason"].get<std::string>().find("2 emitters"), std::string::npos) << st["direct"];
  // Brute force and MRCS have no cut: the option does not apply.
  mp.method = "vsl";
  st = nlohmann::json();
  makeIntegrator(*furnace, mp, &st);
  EXPECT_EQ(st["direct"]["mode"], "sample");
  EXPECT_NE(st["direct"]["reason"].get<std::string>().find("takes no emitters"), std::string::npos);
}
