// glTF loader features: node transforms, index types, interleaved and sparse accessors,
// generated normals, textures (sRGB decoding), punctual lights, emissive strength, cameras.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>

#include "core/color.h"
#include "core/rng.h"
#include "scene/builtin.h"
#include "scene/gltf_loader.h"
#include "test_gltf.h"
#include "test_util.h"

using namespace vslcuts;
using json = nlohmann::json;

namespace {

using test::GltfBuilder;
using test::pngDataUri;

// The emissive quad at y = 5 facing down that gives most scenes here a light.
void addEmitter(GltfBuilder& b) {
  int pos = b.vec3({{-1, 5, -1}, {1, 5, -1}, {1, 5, 1}, {-1, 5, 1}});
  int idx = b.indices(std::vector<uint32_t>{0, 2, 1, 0, 3, 2});
  int mat = b.material({{"emissiveFactor", {1, 1, 1}}});
  b.node({{"mesh", b.mesh(GltfBuilder::primitive(pos, idx, mat))}});
}

bool hasPosition(const Scene& s, const Vec3& p, float eps = 1e-5f) {
  for (const Vec3& q : s.mesh.positions)
    if (glm::length(q - p) < eps) return true;
  return false;
}

}  // namespace

TEST(Gltf, NodeHierarchyTrsAndMatrix) {
  GltfBuilder b;
  addEmitter(b);
  int pos = b.vec3({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  int m = b.mesh({{"attributes", {{"POSITION", pos}}}});
  // child: translate (1,0,0) after parent: matrix scale 2 + translate (0,0,3); rotation 90 deg
  // about z on the child. World of vertex (1,0,0): parent(child(v)).
  int child = b.node(
      {{"mesh", m}, {"translation", {1, 0, 0}}, {"rotation", {0, 0, std::sin(kPi / 4), std::cos(kPi / 4)}}}, false);
  b.node({{"children", {child}}, {"matrix", {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 3, 1}}});
  Log log;
  auto s = b.load(log);
  // child(v) = R v + (1,0,0): (0,0,0)->(1,0,0); (1,0,0)->(1,1,0); (0,1,0)->(0,0,0)
  // parent: 2x + (0,0,3)
  EXPECT_TRUE(hasPosition(*s, {2, 0, 3}));
  EXPECT_TRUE(hasPosition(*s, {2, 2, 3}));
  EXPECT_TRUE(hasPosition(*s, {0, 0, 3}));
}

TEST(Gltf, IndexTypesAndNonIndexed) {
  for (int type : {5121, 5123, 5125, -1}) {
    GltfBuilder b;
    addEmitter(b);
    int pos = b.vec3({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}});
    json prim = {{"attributes", {{"POSITION", pos}}}};
    if (type == 5121) prim["indices"] = b.indices(std::vector<uint8_t>{0, 1, 2, 1, 3, 2});
    if (type == 5123) prim["indices"] = b.indices(std::vector<uint16_t>{0, 1, 2, 1, 3, 2});
    if (type == 5125) prim["indices"] = b.indices(std::vector<uint32_t>{0, 1, 2, 1, 3, 2});
    if (type == -1) {
      int pos6 = b.vec3({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}});
      prim["attributes"]["POSITION"] = pos6;
    }
    b.node({{"mesh", b.mesh(prim)}});
    Log log;
    auto s = b.load(log);
    EXPECT_EQ(s->stats.triangles, 2u + 2u) << type;  // 2 emitter + 2 quad
  }
}

TEST(Gltf, InterleavedAndSparseAccessors) {
  GltfBuilder b;
  addEmitter(b);
  // Interleaved POSITION + NORMAL, stride 24.
  std::vector<Vec3> interleaved;
  for (const Vec3& v : {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)})
    interleaved.insert(interleaved.end(), {v, Vec3(0, 0, 1)});
  size_t off = b.bytes(interleaved);
  int bv = b.bufferView(off, interleaved.size() * sizeof(Vec3), 24);
  int pos = b.accessor({{"bufferView", bv},
                        {"componentType", 5126},
                        {"count", 3},
                        {"type", "VEC3"},
                        {"min", {0, 0, 0}},
                        {"max", {1, 1, 0}}});
  // Sparse substitution: vertex 2 becomes (0, 3, 0).
  int iview = b.bufferView(b.bytes(std::vector<uint16_t>{2}), 2);
  int vview = b.bufferView(b.bytes(std::vector<Vec3>{{0, 3, 0}}), 12);
  json& acc = b.doc["accessors"][pos];
  acc["sparse"] = {
      {"count", 1}, {"indices", {{"bufferView", iview}, {"componentType", 5123}}}, {"values", {{"bufferView", vview}}}};
  acc["max"] = {1, 3, 0};
  int nrm =
      b.accessor({{"bufferView", bv}, {"byteOffset", 12}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}});
  b.node({{"mesh", b.mesh({{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}}})}});
  Log log;
  auto s = b.load(log);
  EXPECT_TRUE(hasPosition(*s, {0, 3, 0}));
  EXPECT_FALSE(hasPosition(*s, {0, 1, 0}));
  EXPECT_TRUE(hasPosition(*s, {1, 0, 0}));
  size_t withNormal = 0;
  for (size_t i = 0; i < s->mesh.positions.size(); ++i)
    if (s->mesh.vertexHasNormal[i]) {
      ++withNormal;
      EXPECT_NEAR(s->mesh.normals[i].z, 1.0f, 1e-6f);
    }
  EXPECT_EQ(withNormal, 3u);  // the emitter has none: flat normals are used there
}

TEST(Gltf, BaseColorTextureIsDecodedFromSrgb) {
  GltfBuilder b;
  addEmitter(b);
  // 1x1 PNG of sRGB code 188 (linear 0.5029).
  unsigned char px[3] = {188, 188, 188};
  int tex = b.texture(b.image(pngDataUri(1, 1, px)));
  int mat = b.material({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", tex}}}, {"metallicFactor", 0.0}}}});
  int pos = b.vec3({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  b.node({{"mesh", b.mesh({{"attributes", {{"POSITION", pos}}}, {"material", mat}})}});
  Log log;
  auto s = b.load(log);
  ASSERT_EQ(s->textures.size(), 1u);
  Vec4 t = s->textures[0].sample(Vec2(0.5f));
  EXPECT_NEAR(t.x, srgbToLinear(188 / 255.0f), 1e-5f);
  EXPECT_NEAR(t.x, 0.5029f, 1e-3f);
  // 8-bit images stay 8-bit: 4 bytes a texel, decoded at lookup.
  EXPECT_EQ(s->textures[0].bytes(), 4u);
}

// An emissive texture whose top-left quarter is white and the rest black, on a unit square of
// 8 x 8 cells mapped one cell per texel: triangles that no lookup on them can find emitting are
// not lights; the others' power follows the texels they cover (pi x 0.25 m^2 x 1 for the white
// quarter; the 20 border cells that reach a white texel by bilinear filtering, the last column
// and row through the repeat wrap, keep 1% of it so that they stay samplable).
TEST(Gltf, EmissiveTexturePowerFollowsTheTexelsEachTriangleCovers) {
  GltfBuilder b;
  const int N = 8;
  unsigned char px[N * N * 3];
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < 3; ++c) px[(j * N + i) * 3 + c] = (i < N / 2 && j < N / 2) ? 255 : 0;
  int tex = b.texture(b.image(pngDataUri(N, N, px)));
  std::vector<Vec3> pos;
  std::vector<Vec2> uv;
  std::vector<uint32_t> idx;
  for (int j = 0; j <= N; ++j)
    for (int i = 0; i <= N; ++i) {
      pos.push_back(Vec3(float(i) / N, 1 - float(j) / N, 0));  // uv (0, 0) at the top left
      uv.push_back(Vec2(float(i) / N, float(j) / N));
    }
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) {
      uint32_t a = uint32_t(j * (N + 1) + i), c = a + uint32_t(N + 1);
      idx.insert(idx.end(), {a, c, a + 1, a + 1, c, c + 1});
    }
  int mat = b.material({{"emissiveFactor", {1, 1, 1}}, {"emissiveTexture", {{"index", tex}}}});
  b.node({{"mesh", b.mesh({{"attributes", {{"POSITION", b.vec3(pos)}, {"TEXCOORD_0", b.vec2(uv)}}},
                           {"indices", b.indices(idx)},
                           {"material", mat}})}});
  Log log;
  auto s = b.load(log);
  // A lookup in cell ci reads texels ci - 1 .. ci + 1 (wrapped): columns 0-4 and 7 reach a white
  // texel, and rows likewise (6 x 6 cells, 2 triangles each).
  EXPECT_EQ(s->lights.emissiveTris.size(), 72u);
  EXPECT_EQ(s->stats.emissiveBlackDropped, size_t(2 * N * N - 72));
  double expected = kPi * (0.25 + 20.0 / 64 * 0.01);
  EXPECT_NEAR(s->lights.totalPower(), expected, 1e-4 * expected);
}

// KHR_texture_transform on a slot that reads TEXCOORD_1 (the extension's texCoord overrides the
// slot's): hand-computed from the extension's GLSL (column-major), for uv1 = (0.1, 0.2), offset
// (0.5, 0.25), rotation pi/2, scale (2, 3): u' = -3 x 0.2 + 0.5 = -0.1, v' = 2 x 0.1 + 0.25 = 0.45.
// A ray hitting the triangle reads the second set at the hit.
TEST(Gltf, TextureTransformAndSecondUvSet) {
  GltfBuilder b;
  addEmitter(b);
  unsigned char px[3] = {255, 255, 255};
  int tex = b.texture(b.image(pngDataUri(1, 1, px)));
  b.useExtension("KHR_texture_transform");
  json xf = {{"offset", {0.5, 0.25}}, {"rotation", kPi / 2}, {"scale", {2, 3}}, {"texCoord", 1}};
  int mat = b.material(
      {{"pbrMetallicRoughness",
        {{"baseColorTexture", {{"index", tex}, {"texCoord", 0}, {"extensions", {{"KHR_texture_transform", xf}}}}},
         {"metallicRoughnessTexture", {{"index", tex}, {"texCoord", 3}}}}}});
  int pos = b.vec3({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  int uv0 = b.vec2({{0, 0}, {0, 0}, {0, 0}});
  int uv1 = b.vec2({{0, 0}, {1, 0}, {0, 1}});
  b.node({{"mesh", b.mesh({{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv0}, {"TEXCOORD_1", uv1}}},
                           {"material", mat}})}});
  Log log;
  auto s = b.load(log);
  const Material& m = s->materials[size_t(mat)];
  EXPECT_EQ(m.baseColorTex.texCoord, 1);
  TexCoords tc;
  tc.set[1] = Vec2(0.1f, 0.2f);
  Vec2 t = m.baseColorTex.uv(tc);
  EXPECT_NEAR(t.x, -0.1f, 1e-6f);
  EXPECT_NEAR(t.y, 0.45f, 1e-6f);
  // An unsupported set is reported and read as TEXCOORD_0.
  EXPECT_EQ(m.metallicRoughnessTex.texCoord, 0);
  bool warned = false;
  for (const std::string& w : log.warnings) warned = warned || w.find("texCoord 3") != std::string::npos;
  EXPECT_TRUE(warned);
  // The hit at (0.25, 0.5) carries TEXCOORD_1 = (0.25, 0.5) and TEXCOORD_0 = (0, 0).
  SurfaceInteraction si;
  ASSERT_TRUE(s->intersect(Ray{Vec3(0.25f, 0.5f, 1), Vec3(0, 0, -1), kInf}, &si));
  EXPECT_NEAR(si.uv.set[1].x, 0.25f, 1e-5f);
  EXPECT_NEAR(si.uv.set[1].y, 0.5f, 1e-5f);
  EXPECT_EQ(si.uv.set[0], Vec2(0));
}

// alphaMode MASK: a quad at y = 2 between the emitter (y = 5) and the origin, its base colour
// texture transparent on the left half (nearest filtering); rays and shadow rays pass through
// the cut-out and stop on the rest. BLEND with alpha 0.3 stops 30% of 20,000 rays of different
// directions (binomial standard error 0.0032; 4.5 of them allowed).
TEST(Gltf, AlphaMaskCutsOutAndBlendIsStochasticCoverage) {
  auto quadScene = [](const json& material, bool textured) {
    GltfBuilder b;
    addEmitter(b);
    if (textured) {
      unsigned char px[8] = {255, 255, 255, 0, 255, 255, 255, 255};  // left clear, right opaque
      // Texture 0, which the MASK material names.
      b.texture(b.image(pngDataUri(2, 1, px, 4)), b.sampler({{"magFilter", 9728}, {"minFilter", 9728}}));
    }
    int mat = b.material(material);
    int pos = b.vec3({{-1, 2, -1}, {1, 2, -1}, {1, 2, 1}, {-1, 2, 1}});
    int uv = b.vec2({{0, 0}, {1, 0}, {1, 1}, {0, 1}});
    int idx = b.indices(std::vector<uint32_t>{0, 1, 2, 0, 2, 3});
    b.node({{"mesh",
             b.mesh({{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}}, {"indices", idx}, {"material", mat}})}});
    Log log;
    return b.load(log);
  };
  auto mask = quadScene(
      {{"alphaMode", "MASK"}, {"alphaCutoff", 0.5}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}},
      true);
  EXPECT_FALSE(mask->occluded(Vec3(-0.5f, 0, 0), Vec3(0, 1, 0), 4));
  EXPECT_TRUE(mask->occluded(Vec3(0.5f, 0, 0), Vec3(0, 1, 0), 4));
  SurfaceInteraction si;
  ASSERT_TRUE(mask->intersect(Ray{Vec3(-0.5f, 0, 0), Vec3(0, 1, 0), kInf}, &si));
  EXPECT_NEAR(si.t, 5.0f, 1e-4f);  // through the hole to the emitter
  ASSERT_TRUE(mask->intersect(Ray{Vec3(0.5f, 0, 0), Vec3(0, 1, 0), kInf}, &si));
  EXPECT_NEAR(si.t, 2.0f, 1e-4f);

  auto blend =
      quadScene({{"alphaMode", "BLEND"}, {"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 0.3}}}}}, false);
  const int n = 20000;
  int blocked = 0;
  Rng rng = Rng::forKey(5, 1);
  for (int k = 0; k < n; ++k) {
    Vec3 d = glm::normalize(Vec3(0.2f * (rng.uniform() - 0.5f), 1, 0.2f * (rng.uniform() - 0.5f)));
    blocked += blend->occluded(Vec3(0, 0, 0), d, 3);
  }
  EXPECT_NEAR(double(blocked) / n, 0.3, 4.5 * std::sqrt(0.3 * 0.7 / n));
  // The same ray decides the same way (deterministic images).
  Vec3 d = glm::normalize(Vec3(0.01f, 1, 0.02f));
  EXPECT_EQ(blend->occluded(Vec3(0), d, 3), blend->occluded(Vec3(0), d, 3));
}

TEST(Gltf, PunctualLightsAndEmissiveStrength) {
  GltfBuilder b;
  int pos = b.vec3({{-1, 0, -1}, {1, 0, -1}, {1, 0, 1}});
  int mat = b.material({{"emissiveFactor", {0.5, 0.25, 1}},
                        {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}});
  b.node({{"mesh", b.mesh({{"attributes", {{"POSITION", pos}}}, {"material", mat}})}});
  b.useExtension("KHR_materials_emissive_strength");
  int lights[3] = {
      b.punctualLight({{"type", "point"}, {"color", {1, 0.5, 0.25}}, {"intensity", 8}}),
      b.punctualLight(
          {{"type", "spot"}, {"intensity", 2}, {"spot", {{"innerConeAngle", 0.1}, {"outerConeAngle", 0.5}}}}),
      b.punctualLight({{"type", "directional"}, {"intensity", 3}})};
  for (int i = 0; i < 3; ++i) b.lightNode(lights[i], Vec3(0, 2 + i, 0));
  Log log;
  auto s = b.load(log);
  ASSERT_EQ(s->lights.punctual.size(), 3u);
  EXPECT_EQ(s->lights.punctual[0].type, LightType::Point);
  EXPECT_NEAR(s->lights.punctual[0].intensity.y, 4.0f, 1e-6f);
  EXPECT_NEAR(s->lights.punctual[0].position.y, 2.0f, 1e-6f);
  EXPECT_EQ(s->lights.punctual[1].type, LightType::Spot);
  EXPECT_NEAR(s->lights.punctual[1].cosOuter, std::cos(0.5f), 1e-6f);
  EXPECT_EQ(s->lights.punctual[2].type, LightType::Directional);
  EXPECT_NEAR(s->lights.punctual[2].direction.z, -1.0f, 1e-6f);  // default -Z
  EXPECT_NEAR(s->materials[0].emission.x, 2.0f, 1e-6f);
  EXPECT_NEAR(s->materials[0].emission.z, 4.0f, 1e-6f);
  EXPECT_EQ(s->lights.emissiveTris.size(), 1u);
}

TEST(Gltf, CameraFromNodeAndDefaultFraming) {
  GltfBuilder b;
  addEmitter(b);
  b.node({{"camera", b.perspectiveCamera(0.6, 0.1, 2.0)}, {"translation", {0, 1, 10}}});
  Log log;
  auto s = b.load(log);
  EXPECT_TRUE(s->hasCamera);
  EXPECT_NEAR(s->camera.yfov, 0.6f, 1e-6f);
  EXPECT_NEAR(s->camera.position().z, 10.0f, 1e-5f);
  EXPECT_NEAR(s->camera.forward().z, -1.0f, 1e-6f);
  // Pixel (0,0) is top-left: its ray points up (+y) and left (-x).
  Ray r = s->camera.generateRay(0, 0, 64, 32);
  EXPECT_GT(r.d.y, 0);
  EXPECT_LT(r.d.x, 0);

  GltfBuilder nocam;
  addEmitter(nocam);
  auto s2 = nocam.load(log);
  EXPECT_FALSE(s2->hasCamera);
  Vec3 toCentre = glm::normalize(s2->bounds().centre() - s2->camera.position());
  EXPECT_NEAR(glm::dot(toCentre, s2->camera.forward()), 1.0f, 1e-5f);
}

TEST(Gltf, UnsupportedFeaturesWarnOnce) {
  GltfBuilder b;
  addEmitter(b);
  int pos = b.vec3({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  json prim = {{"attributes", {{"POSITION", pos}}}, {"mode", 1}};
  b.node({{"mesh", b.mesh(prim)}});
  b.node({{"mesh", b.mesh(prim)}});
  b.useExtension("KHR_materials_clearcoat");
  b.useExtension("KHR_materials_transmission");
  Log log;
  auto s = b.load(log);
  int lines = 0, clearcoat = 0, transmission = 0;
  for (const std::string& w : log.warnings) {
    if (w.find("LINES") != std::string::npos) ++lines;
    if (w.find("KHR_materials_clearcoat") != std::string::npos) ++clearcoat;
    if (w.find("KHR_materials_transmission") != std::string::npos) ++transmission;
  }
  EXPECT_EQ(lines, 1);
  EXPECT_EQ(clearcoat, 1);
  EXPECT_EQ(transmission, 0);  // supported
}

// Two glTF textures of one image with different samplers (nearest + clamp, bilinear + repeat):
// one decoded copy of the texels (bytes counted once), each its own wrap and filter; the image
// used as sRGB colour and as linear data is two conversions.
TEST(Gltf, TexturesOfOneImageShareItsTexels) {
  GltfBuilder b;
  addEmitter(b);
  unsigned char px[8] = {0, 0, 0, 255, 255, 255, 255, 255};
  int img = b.image(pngDataUri(2, 1, px, 4));
  int nearestClamp = b.texture(img, b.sampler({{"magFilter", 9728}, {"minFilter", 9728}, {"wrapS", 33071}}));
  int bilinear = b.texture(img, b.sampler({{"magFilter", 9729}}));
  int m0 = b.material({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", nearestClamp}}}}}});
  int m1 = b.material(
      {{"pbrMetallicRoughness",
        {{"baseColorTexture", {{"index", bilinear}}}, {"metallicRoughnessTexture", {{"index", bilinear}}}}}});
  int pos = b.vec3({{-1, 2, -1}, {1, 2, -1}, {1, 2, 1}});
  int uv = b.vec2({{0, 0}, {1, 0}, {1, 1}});
  int idx = b.indices(std::vector<uint32_t>{0, 1, 2});
  for (int m : {m0, m1})
    b.node({{"mesh",
             b.mesh({{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}}, {"indices", idx}, {"material", m}})}});
  Log log;
  auto s = b.load(log);
  ASSERT_EQ(s->textures.size(), 3u);  // sRGB nearest, sRGB bilinear, linear bilinear
  size_t bytes = 0, shared = 0;
  for (const Texture& t : s->textures) bytes += t.bytes(), shared += t.sharesTexels();
  EXPECT_EQ(shared, 1u);
  EXPECT_EQ(bytes, 2u * 2 * 4);  // two conversions of 2 texels x 4 bytes
  const Texture& a = s->textures[size_t(s->materials[size_t(m0)].baseColorTex.index)];
  const Texture& c = s->textures[size_t(s->materials[size_t(m1)].baseColorTex.index)];
  EXPECT_TRUE(a.nearest);
  EXPECT_FALSE(c.nearest);
  EXPECT_EQ(a.wrapS, Wrap::Clamp);
  EXPECT_EQ(c.wrapS, Wrap::Repeat);
  // Same texels: nearest at the left texel's centre is black, bilinear halfway is grey.
  EXPECT_NEAR(a.sample(Vec2(0.25f, 0.5f)).x, 0.0f, 1e-6f);
  EXPECT_NEAR(c.sample(Vec2(0.5f, 0.5f)).x, 0.5f, 1e-6f);
}

// Alpha-tested triangles live in an Embree geometry of their own (the filter runs on their hits
// only). The images are those of one geometry with the filter on every hit, bit for bit: the
// glossy Cornell box with one material BLEND (alpha 0.5) and another MASK (alpha 0.3, cut out),
// with the path tracer and with VSL cuts.
TEST(Gltf, AlphaTestedTrianglesApartGiveTheSameImages) {
  auto load = [](bool separate) {
    Log log;
    log.quiet = true;
    auto scene = loadBuiltinScene("cornell_glossy", log);
    std::map<int, size_t> used;
    for (int m : scene->mesh.triMaterial) ++used[m];
    std::vector<std::pair<size_t, int>> bySize;
    for (auto [m, n] : used) bySize.push_back({n, m});
    std::sort(bySize.begin(), bySize.end());
    EXPECT_GE(bySize.size(), 3u);
    Material& blend = scene->materials[size_t(bySize[0].second)];
    blend.alphaMode = Material::Alpha::Blend, blend.baseAlpha = 0.5f;
    Material& mask = scene->materials[size_t(bySize[1].second)];
    mask.alphaMode = Material::Alpha::Mask, mask.baseAlpha = 0.3f;
    scene->separateAlphaGeometry = separate;
    scene->commit();
    EXPECT_EQ(scene->stats.alphaTriangles, bySize[0].first + bySize[1].first);
    EXPECT_LT(scene->stats.alphaTriangles, scene->stats.triangles);
    return scene;
  };
  auto apart = load(true), together = load(false);
  Log log;
  log.quiet = true;
  auto opaque = loadBuiltinScene("cornell_glossy", log);
  for (const char* method : {"pt", "vsl-cuts"}) {
    MethodParams mp;
    mp.method = method;
    mp.trace.count = 500;
    Image a = test::renderMethod(*apart, mp, 24, 4, 3).color, b = test::renderMethod(*together, mp, 24, 4, 3).color;
    ASSERT_EQ(a.data.size(), b.data.size());
    size_t differ = 0;
    for (size_t i = 0; i < a.data.size(); ++i) differ += a.data[i] != b.data[i];
    EXPECT_EQ(differ, 0u) << method;
    // And the filter is at work: the image is not the opaque scene's.
    Image o = test::renderMethod(*opaque, mp, 24, 4, 3).color;
    EXPECT_NE(o.data, a.data) << method;
  }
}
