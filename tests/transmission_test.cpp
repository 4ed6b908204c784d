// KHR_materials_transmission (thin-walled). The BSDF: its two reflection-only halves give back the
// whole (the form the many-light receivers, virtual lights and cut bounds use), it is reciprocal
// through the wall, and the delta lobe goes straight through. Scenes: a white delta wall
// (F + (1 - F) = 1) under a uniform environment is invisible, exactly; light that reaches a floor
// only through a rough pane gives the path tracer's answer with every many-light method, each a
// mean over independent seeds within t(1e-3) times the combined standard error. The glTF
// extension (factor, texture, volume attenuation) is read as the README says.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "manylight/light_tracer.h"
#include "material/bsdf.h"
#include "material/microfacet.h"
#include "test_gltf.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

using test::renderSeeds;
using test::SeedStats;
using test::tQuantile1e3;

SurfaceBsdf glass(float alpha, float transmission, const Spectrum& base = Spectrum(0.9f, 0.8f, 0.7f)) {
  return SurfaceBsdf::gltf(base, 0.0f, alpha, alpha, Spectrum(0.04f), 1.0f, transmission);
}

Vec3 randomDir(Rng& rng, bool up) {
  Vec3 w = sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
  w.z = up ? std::abs(w.z) : -std::abs(w.z);
  return w;
}

struct Quad {
  float pos[12];
  int material;
};

// A glTF scene of quads (one mesh each) with the given materials; the caller may add to it (e.g.
// a camera) before loading it.
test::GltfBuilder quadScene(const std::vector<Quad>& quads, const std::vector<nlohmann::json>& materials) {
  test::GltfBuilder b;
  for (const char* ext : {"KHR_materials_ior", "KHR_materials_transmission", "KHR_materials_emissive_strength"})
    b.useExtension(ext);
  for (const nlohmann::json& m : materials) b.material(m);
  for (const Quad& q : quads) b.quad(q.pos, q.material);
  return b;
}

// A grey thin-walled glTF material: base colour, roughness and transmission factor.
nlohmann::json glassMaterial(float roughness, float base, float transmission) {
  return {{"pbrMetallicRoughness",
           {{"baseColorFactor", {base, base, base, 1}}, {"metallicFactor", 0}, {"roughnessFactor", roughness}}},
          {"doubleSided", true},
          {"extensions", {{"KHR_materials_transmission", {{"transmissionFactor", transmission}}}}}};
}

}  // namespace

// Against formulas written out here (not through the code's own mirrored half): below the
// surface T base (1 - F(wo.h')) D(h') G2(wo, wi') / (4 cos_o |cos_i|), wi' = flipZ(wi) and h' their
// half vector, F the dielectric's scalar Schlick; above it the opaque glTF BSDF with the diffuse
// scaled by 1 - T; the mirrored half gives the same below; reciprocal through the wall.
TEST(Transmission, TheTwoMirroredHalvesAreTheBsdf) {
  Rng rng = Rng::forKey(41, 1);
  const Spectrum base(0.9f, 0.8f, 0.7f);
  for (float alpha : {0.01f, 0.2f, 0.7f})
    for (int k = 0; k < 2000; ++k) {
      SurfaceBsdf b = glass(alpha, 0.6f, base);
      ASSERT_TRUE(b.hasTransmission());
      Vec3 wo = randomDir(rng, true), up = randomDir(rng, true), down = randomDir(rng, false);
      Vec3 wr = flipZ(down), h = glm::normalize(wo + wr);
      GgxDistribution ggx{b.r.alphaX, b.r.alphaY};
      float fresnel = 0.04f + 0.96f * std::pow(1.0f - std::max(0.0f, glm::dot(wo, h)), 5.0f);
      Spectrum expect = 0.6f * base * (1.0f - fresnel) * (ggx.D(h) * ggx.G2(wo, wr) / (4.0f * wo.z * std::abs(down.z)));
      Spectrum t = b.eval(wo, down), t2 = b.transmissionMirrored().eval(wo, wr);
      Spectrum r = b.eval(wo, up);
      Spectrum r2 = ReflectionBsdf::metalRough(base * 0.4f, 0.0f, alpha, alpha, Spectrum(0.04f), 1.0f).eval(wo, up);
      for (int c = 0; c < 3; ++c) {
        ASSERT_NEAR(t[c], expect[c], 1e-4f * std::max(1e-2f, expect[c])) << "alpha " << alpha;
        ASSERT_NEAR(t2[c], expect[c], 1e-4f * std::max(1e-2f, expect[c])) << "alpha " << alpha;
        ASSERT_NEAR(r[c], r2[c], 1e-5f * std::max(1.0f, r2[c]));
      }
      EXPECT_TRUE(isBlack(b.reflection().eval(wo, down)));
      // Reciprocity through the wall: f(wo, wi) = f(wi, wo), and a thin wall is symmetric under
      // turning it over, so f(wi, wo) = f(flipZ(wi), flipZ(wo)) with the first argument on top.
      Spectrum back = b.eval(flipZ(down), flipZ(wo));
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(t[c], back[c], 1e-4f * std::max(1e-2f, t[c]));
    }
  // Without transmission nothing is seen below; the transmission half carries T base (1 - F).
  EXPECT_TRUE(isBlack(glass(0.3f, 0.0f).eval(Vec3(0, 0, 1), Vec3(0.1f, 0, -0.99f))));
  SurfaceBsdf t = glass(0.3f, 0.5f, Spectrum(1.0f));
  EXPECT_NEAR(t.transmission.x, 0.5f, 1e-6f);
  EXPECT_NEAR(t.r.diffuse.x, 0.5f, 1e-6f);
  // The mirrored half's Fresnel is T (1 - F): 0.5 x 0.96 at normal incidence, 0 at grazing.
  ReflectionBsdf half = t.transmissionMirrored();
  EXPECT_TRUE(half.complementFresnel);
  EXPECT_NEAR(half.specularFresnel(1.0f).x, 0.5f * 0.96f, 1e-6f);
  EXPECT_NEAR(half.specularFresnel(0.0f).x, 0.0f, 1e-6f);
  float f0, f90;
  half.fresnelRange(&f0, &f90);
  EXPECT_NEAR(f0, 0.5f * 0.96f, 1e-6f);
  EXPECT_NEAR(f90, 0.0f, 1e-6f);
}

TEST(Transmission, TheDeltaLobeGoesStraightThrough) {
  SurfaceBsdf b = glass(0.0f, 1.0f, Spectrum(1.0f));
  EXPECT_TRUE(b.hasDeltaLobe());
  EXPECT_FALSE(b.hasNonDelta());
  Vec3 wo = glm::normalize(Vec3(0.3f, -0.2f, 0.8f));
  int through = 0, mirrored = 0;
  Rng rng = Rng::forKey(42, 1);
  for (int k = 0; k < 4000; ++k) {
    BsdfSample s;
    ASSERT_TRUE(b.sample(wo, rng.uniform(), Vec2(rng.uniform(), rng.uniform()), &s));
    ASSERT_TRUE(s.delta);
    // White: each lobe's weight over its probability is 1 (F / F and (1 - F) / (1 - F)).
    EXPECT_NEAR(luminance(s.weight), 1.0f, 1e-5f);
    if (s.wi.z < 0) {
      ++through;
      EXPECT_NEAR(glm::length(s.wi + wo), 0.0f, 1e-6f);
    } else {
      ++mirrored;
    }
  }
  // Picked in proportion to F (about 0.04 at this angle) and 1 - F: binomial, 5 sigma.
  double pF = luminance(b.deltaReflectance(wo.z)) /
              (luminance(b.deltaReflectance(wo.z)) + luminance(b.deltaTransmittance(wo.z)));
  EXPECT_NEAR(mirrored / 4000.0, pF, 5 * std::sqrt(pF * (1 - pF) / 4000));
  EXPECT_GT(through, 0);
}

// A white delta wall in front of a uniform environment of radiance 1: F + (1 - F) = 1, so every
// pixel is 1 whether it sees the wall or not (to float rounding), with every method.
TEST(Transmission, AWhiteDeltaWallUnderAUniformSkyIsInvisible) {
  LoadOptions opt;
  opt.envColor = Spectrum(1);
  std::vector<Quad> quads = {{{-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, 0}};
  auto scene = quadScene(quads, {glassMaterial(0.0f, 1.0f, 1.0f)}).load(opt);
  for (const char* method : {"pt", "vpl", "vsl-cuts"}) {
    MethodParams mp;
    mp.method = method;
    mp.trace.count = 500;
    auto integ = makeIntegrator(*scene, mp, nullptr);
    RenderParams rp;
    rp.width = rp.height = 12;
    rp.spp = 4;
    rp.quiet = true;
    RenderOutput out = render(*scene, *integ, rp);
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 12; ++x)
        ASSERT_NEAR(luminance(out.color.rgb(x, y)), 1.0f, 1e-4f) << method << " " << x << "," << y;
  }
}

// A large rough white pane (roughness 0.5, transmission 1) at z = 0.5 over a Lambertian floor at
// z = 0, a 1 m^2 emitter at z = 1: all light reaching the floor came through the pane, and every
// shadow ray across it is blocked. A camera between pane and floor looks down at the floor with
// the emitter facing down (the floor is lit by the pane's transmission, stored as lights of their
// own), and up at the pane with the emitter facing up at a Lambertian ceiling (z = 2; the pane's
// transmission half receives the ceiling's lights through it). Each many-light method agrees
// with the path tracer within t(1e-3) x the combined standard error of 10 seeds each, and that
// tolerance must stay below 20% of the mean (the power: dropping the receiver's transmission
// half loses 92% of the pane's light). A pane with no transmission leaves
// the floor black.
TEST(Transmission, LightThroughARoughPaneAgreesWithThePathTracer) {
  auto makeScene = [](float transmission, bool lookUp) {
    const std::vector<nlohmann::json> materials = {
        glassMaterial(0.5f, 0.9f, transmission),
        {{"pbrMetallicRoughness", {{"baseColorFactor", {0.6, 0.6, 0.6, 1}}, {"metallicFactor", 0}}},
         {"extensions", {{"KHR_materials_ior", {{"ior", 1.0}}}}}},
        {{"emissiveFactor", {1, 1, 1}},
         {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 8}}}}},
         {"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}}}}};
    std::vector<Quad> quads = {
        {{-20, -20, 0.5f, 20, -20, 0.5f, 20, 20, 0.5f, -20, 20, 0.5f}, 0},
        {{-20, -20, 0, 20, -20, 0, 20, 20, 0, -20, 20, 0}, 1},
    };
    if (lookUp) {
      quads.push_back({{-20, -20, 2, -20, 20, 2, 20, 20, 2, 20, -20, 2}, 1});                  // ceiling, faces -Z
      quads.push_back({{-0.5f, -0.5f, 1, 0.5f, -0.5f, 1, 0.5f, 0.5f, 1, -0.5f, 0.5f, 1}, 2});  // emitter, faces +Z
    } else {
      quads.push_back({{-0.5f, -0.5f, 1, -0.5f, 0.5f, 1, 0.5f, 0.5f, 1, 0.5f, -0.5f, 1}, 2});  // emitter, faces -Z
    }
    test::GltfBuilder b = quadScene(quads, materials);
    nlohmann::json camera = {{"camera", b.perspectiveCamera(1.2, 0.01)}, {"translation", {0, 0, 0.3}}};
    if (lookUp) camera["rotation"] = {1, 0, 0, 0};
    b.node(camera);
    return b.load();
  };
  for (bool lookUp : {false, true}) {
    // Under the sanitizers one view (its code paths are the other's; 68 s there for both).
    if (test::kSanitized && lookUp) continue;
    auto scene = makeScene(1.0f, lookUp);
    const char* view = lookUp ? "looking up at the pane" : "looking down at the floor";
    MethodParams pt;
    pt.method = "pt";
    SeedStats ref = renderSeeds(*scene, pt, 12, 64, 10);
    ASSERT_GT(ref.mean, 0.02) << view << ": no light came through the pane";
    for (const char* method : {"vpl", "vsl", "vsl-cuts"}) {
      MethodParams mp;
      mp.method = method;
      mp.trace.count = 6000;  // the view up through the pane: three bounces, the noisier one
      mp.many.vpl.clampMode = ClampMode::None;
      mp.many.vpl.diffuseEmission = false;  // the classic baseline drops transmission with gloss
      mp.many.cut.error = 0;
      SeedStats s = renderSeeds(*scene, mp, 12, 1, 10);
      double tol = tQuantile1e3(9) * std::sqrt(s.se * s.se + ref.se * ref.se);
      EXPECT_NEAR(s.mean, ref.mean, tol) << method << " " << view;
      EXPECT_LT(tol, 0.2 * ref.mean) << method << " " << view << ": too noisy to tell";
    }
  }
  auto opaque = makeScene(0.0f, false);
  MethodParams pt;
  pt.method = "pt";
  SeedStats dark = renderSeeds(*opaque, pt, 12, 16, 3);
  EXPECT_LT(dark.mean, 1e-6);
}

TEST(Transmission, GltfExtensionIsReadWithItsTextureAndVolume) {
  std::vector<Quad> quads = {{{-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, 0}};
  LoadOptions opt;
  opt.envColor = Spectrum(1);
  const nlohmann::json mat = {
      {"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 1}}, {"metallicFactor", 0}, {"roughnessFactor", 0.5}}},
      {"extensions",
       {{"KHR_materials_transmission", {{"transmissionFactor", 0.75}}},
        {"KHR_materials_volume",
         {{"thicknessFactor", 0.5}, {"attenuationDistance", 1.0}, {"attenuationColor", {0.25, 1, 1}}}}}}};
  auto scene = quadScene(quads, {mat}).load(opt);
  const Material& m = scene->materials[0];
  EXPECT_FLOAT_EQ(m.transmission, 0.75f);
  EXPECT_NEAR(m.volumeTint.x, 0.5f, 1e-5f);  // 0.25^(0.5 / 1)
  EXPECT_NEAR(m.volumeTint.y, 1.0f, 1e-6f);
  SurfaceInteraction si;
  ASSERT_TRUE(scene->intersect(Ray{Vec3(0, 0, 1), Vec3(0, 0, -1), kInf}, &si));
  Frame f;
  SurfaceBsdf b = scene->bsdf(si, &f);
  EXPECT_NEAR(b.transmission.x, 0.75f * 0.5f, 1e-5f);
  EXPECT_NEAR(b.transmission.y, 0.75f, 1e-5f);
  EXPECT_NEAR(b.r.diffuse.y, 0.25f, 1e-5f);
  // Out of range: a clear error naming the field.
  const nlohmann::json bad = {{"extensions", {{"KHR_materials_transmission", {{"transmissionFactor", 1.5}}}}}};
  try {
    quadScene(quads, {bad}).load(opt);
    FAIL() << "transmissionFactor 1.5 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("transmissionFactor"), std::string::npos) << e.what();
  }
}
