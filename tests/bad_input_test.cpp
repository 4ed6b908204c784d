// Bad input: every malformed scene file or impossible option must end in a clear message that
// names the file (or option) and the problem, and a non-zero exit -- never a crash (a signal,
// exit code >= 128) and never a hang. NaN-vertex and degenerate triangles are skipped with a
// warning that counts them; if that leaves a valid lit scene the render succeeds.
//
// The scene files are generated here, in a temporary directory, with the tests' glTF builder
// (test_gltf.h): a small valid base scene (a diffuse floor quad lit by an emissive quad above it,
// with a camera), written as .gltf with a base64 data URI, as .gltf with an external .bin, or as
// .glb, and then corrupted per test.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/log.h"
#include "image/image.h"
#include "scene/gltf_loader.h"
#include "scene/scene.h"
#include "test_gltf.h"
#include "test_util.h"

namespace {

using json = nlohmann::json;
using vslcuts::InputError;
using vslcuts::Log;
using vslcuts::test::base64;
using vslcuts::test::readFile;
using vslcuts::test::RunResult;
using vslcuts::test::tempPath;
using vslcuts::test::writeFile;

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

const std::string kSmall = " --width 16 --height 16 --spp 1 -q ";

bool fileExists(const std::string& path) { return std::ifstream(path).good(); }

// The base scene, built with the shared glTF builder (test_gltf.h), whose doc, bin and writers
// the tests use. Tests change the vertex/index arrays (before build()) or the JSON (after). The
// layout the corruptions below refer to: bufferView 0 holds both position arrays (floor at 0,
// light at 48: 96 bytes), bufferView 1 both index arrays (floor, then light: 24 bytes), bufferView
// 2 the extra triangles; accessors 0-3 are floor positions, light positions, floor indices and
// light indices, 4 the extra positions; nodes 0-2 floor, light, camera; material 0 the floor's.
struct TestScene : vslcuts::test::GltfBuilder {
  // Floor: y = 0, [-1, 1]^2 in x and z, counter-clockwise seen from +y.
  std::vector<float> floorPos = {-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1};
  std::vector<uint16_t> floorIdx = {0, 2, 1, 0, 3, 2};
  // Light: y = 1, [-0.5, 0.5]^2, counter-clockwise seen from below (emits downwards).
  std::vector<float> lightPos = {-0.5f, 1, -0.5f, 0.5f, 1, -0.5f, 0.5f, 1, 0.5f, -0.5f, 1, 0.5f};
  std::vector<uint16_t> lightIdx = {0, 1, 2, 0, 2, 3};
  // Optional third primitive on the floor mesh: non-indexed triangles (9 floats each).
  std::vector<float> extraPos;
  float emission = 4.0f;
  bool camera = true;  // without one the renderer frames the scene bounds

  // doc and bin are valid after build(); buffers[0] has no uri (the writers add it).
  TestScene& build() {
    GltfBuilder& b = *this;
    b = GltfBuilder();
    const size_t floorAt = b.bytes(floorPos), lightAt = b.bytes(lightPos);
    const int posView = b.bufferView(floorAt, bin.size() - floorAt, 0, kArrayBuffer);
    const size_t floorIdxAt = b.bytes(floorIdx), lightIdxAt = b.bytes(lightIdx);
    const int idxView = b.bufferView(floorIdxAt, bin.size() - floorIdxAt, 0, kElementArrayBuffer);
    auto positions = [&](const std::vector<float>& p, size_t at) {
      return b.accessor(withMinMax({{"bufferView", posView},
                                    {"byteOffset", at - floorAt},
                                    {"componentType", kFloat},
                                    {"count", p.size() / 3},
                                    {"type", "VEC3"}},
                                   p.data(), p.size() / 3));
    };
    auto indices = [&](const std::vector<uint16_t>& ix, size_t at) {
      return b.accessor({{"bufferView", idxView},
                         {"byteOffset", at - floorIdxAt},
                         {"componentType", kUnsignedShort},
                         {"count", ix.size()},
                         {"type", "SCALAR"}});
    };
    const int floorPosAcc = positions(floorPos, floorAt), lightPosAcc = positions(lightPos, lightAt);
    const int floorIdxAcc = indices(floorIdx, floorIdxAt), lightIdxAcc = indices(lightIdx, lightIdxAt);

    const int diffuse =
        b.material({{"name", "diffuse"},
                    {"pbrMetallicRoughness",
                     {{"baseColorFactor", {0.8, 0.8, 0.8, 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}});
    const int emitter =
        b.material({{"name", "emitter"},
                    {"pbrMetallicRoughness", {{"baseColorFactor", {0.0, 0.0, 0.0, 1.0}}, {"metallicFactor", 0.0}}},
                    {"emissiveFactor", {1.0, 1.0, 1.0}},
                    {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", emission}}}}}});
    b.useExtension("KHR_materials_emissive_strength");

    json floorPrims = json::array({primitive(floorPosAcc, floorIdxAcc, diffuse)});
    if (!extraPos.empty()) {
      // min/max omitted: JSON cannot hold the NaNs some tests put here.
      size_t at = b.bytes(extraPos);
      int view = b.bufferView(at, extraPos.size() * 4, 0, kArrayBuffer);
      int acc = b.accessor({{"bufferView", view},
                            {"byteOffset", 0},
                            {"componentType", kFloat},
                            {"count", extraPos.size() / 3},
                            {"type", "VEC3"}});
      floorPrims.push_back(primitive(acc, -1, diffuse));
    }
    b.node({{"name", "floor"}, {"mesh", b.meshOf(floorPrims, "floor")}});
    b.node(
        {{"name", "light"}, {"mesh", b.meshOf(json::array({primitive(lightPosAcc, lightIdxAcc, emitter)}), "light")}});
    // The camera node is there either way; without `camera` the scene does not list it.
    b.node({{"name", "camera"}, {"camera", b.perspectiveCamera(0.8, 0.01, 1.0)}, {"translation", {0.0, 0.6, 3.0}}},
           camera);
    return *this;
  }
};

std::unique_ptr<vslcuts::Scene> load(const std::string& path, Log& log) { return vslcuts::loadGltf(path, log); }

// `text` with every occurrence of `path` removed, so that a word of the file's name cannot pass
// for a description of the problem.
std::string withoutPath(std::string text, const std::string& path) {
  for (size_t at; (at = text.find(path)) != std::string::npos;) text.erase(at, path.size());
  return text;
}

// The loader API must throw InputError naming the file and the problem; the CLI must print
// that, exit non-zero without a signal, and write no image.
void expectRejected(const std::string& path, const std::vector<std::string>& problem, const std::string& cliArgs = "") {
  SCOPED_TRACE(path);
  {
    Log log;
    try {
      load(path, log);
      ADD_FAILURE() << "loadGltf accepted a bad file";
    } catch (const InputError& e) {
      std::string what = e.what();
      EXPECT_NE(what.find(path), std::string::npos) << "message does not name the file: " << what;
      for (const std::string& p : problem)
        EXPECT_NE(withoutPath(what, path).find(p), std::string::npos) << "message lacks '" << p << "': " << what;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "threw something other than InputError: " << e.what();
    }
  }
  std::string out = path + ".out.exr";
  RunResult r = vslcuts::test::runCli("render '" + path + "'" + kSmall + "-o '" + out + "'" + cliArgs);
  EXPECT_LT(r.exitCode, 128) << "the CLI died from a signal (crash or hang):\n" << r.output;
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find(path), std::string::npos) << "CLI message does not name the file:\n" << r.output;
  for (const std::string& p : problem)
    EXPECT_NE(withoutPath(r.output, path).find(p), std::string::npos) << "CLI message lacks '" << p << "':\n"
                                                                      << r.output;
  EXPECT_NE(withoutPath(r.output, path).find("error"), std::string::npos) << r.output;
  EXPECT_FALSE(fileExists(out)) << "an image was written for a bad input";
}

// The CLI must refuse the option with a message naming it, exit non-zero and not crash.
void expectOptionRejected(const std::string& args, const std::string& option) {
  SCOPED_TRACE(args);
  std::string out = tempPath("option_" + std::to_string(std::hash<std::string>()(args)) + ".exr");
  RunResult r = vslcuts::test::runCli("render " + args + " -q -o '" + out + "'");
  EXPECT_LT(r.exitCode, 128) << r.output;
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(withoutPath(r.output, out).find(option), std::string::npos) << "message does not name " << option << ":\n"
                                                                        << r.output;
  EXPECT_FALSE(fileExists(out));
}

// ---------------------------------------------------------------------------------------------
// The base scene itself must be valid in all three forms, or the corruptions below prove nothing.

TEST(BadInputBase, ValidSceneLoadsInAllThreeForms) {
  TestScene s;
  s.build();
  std::string glb = tempPath("base_valid.glb");
  writeFile(glb, s.glbBytes());
  for (const std::string& path :
       {s.writeEmbedded("base_valid_embedded.gltf"), s.writeExternal("base_valid_external.gltf"), glb}) {
    SCOPED_TRACE(path);
    Log log;
    std::unique_ptr<vslcuts::Scene> scene;
    ASSERT_NO_THROW(scene = load(path, log));
    EXPECT_EQ(scene->stats.triangles, 4u);
    EXPECT_EQ(scene->stats.emissiveTriangles, 2u);
    EXPECT_EQ(scene->stats.skippedDegenerate, 0u);
    EXPECT_EQ(scene->stats.skippedNonFinite, 0u);
    EXPECT_TRUE(scene->hasCamera);
    EXPECT_TRUE(log.warnings.empty()) << log.warnings.front();
  }
}

TEST(BadInputBase, ValidSceneRendersThroughTheCli) {
  TestScene s;
  std::string path = s.build().writeEmbedded("base_render.gltf");
  std::string out = tempPath("base_render.exr"), stats = tempPath("base_render.json");
  RunResult r = vslcuts::test::runCli("render '" + path + "'" + kSmall + "-o '" + out + "' --stats '" + stats + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_TRUE(fileExists(out));
  json st = json::parse(readFile(stats));
  EXPECT_GT(st["mean_luminance"].get<double>(), 0.0) << "the base scene renders black";
  EXPECT_TRUE(st["warnings"].empty()) << st["warnings"].dump();
}

// ---------------------------------------------------------------------------------------------
// Files that cannot be read or parsed.

TEST(BadInputFile, NonexistentFile) { expectRejected(tempPath("does_not_exist.gltf"), {"cannot open"}); }

TEST(BadInputFile, EmptyFile) {
  std::string path = tempPath("empty.gltf");
  writeFile(path, "");
  expectRejected(path, {"empty"});
}

TEST(BadInputFile, EmptyGlb) {
  std::string path = tempPath("empty.glb");
  writeFile(path, "");
  expectRejected(path, {"empty"});
}

TEST(BadInputFile, MalformedJson) {
  TestScene s;
  std::string text = s.build().doc.dump(1);
  // A stray comma after the first member: no longer JSON.
  size_t brace = text.find('{');
  text.insert(brace + 1, ",,");
  std::string path = tempPath("malformed.gltf");
  writeFile(path, text);
  expectRejected(path, {"not a valid glTF"});
}

TEST(BadInputFile, NotJsonAtAll) {
  std::string path = tempPath("garbage.gltf");
  writeFile(path, "this is not a glTF file\n\x01\x02\x03");
  expectRejected(path, {"not a valid glTF"});
}

TEST(BadInputFile, JsonButNotGltf) {
  std::string path = tempPath("json_not_gltf.gltf");
  writeFile(path, "[1, 2, 3]");
  expectRejected(path, {"not a valid glTF"});
}

TEST(BadInputFile, TruncatedGltf) {
  TestScene s;
  std::string text = s.build().doc.dump(1);
  for (size_t cut : {size_t(1), text.size() / 3, text.size() / 2, text.size() - 2}) {
    std::string path = tempPath("truncated_" + std::to_string(cut) + ".gltf");
    writeFile(path, text.substr(0, cut));
    expectRejected(path, {"not a valid glTF"});
  }
}

TEST(BadInputFile, TruncatedGlb) {
  TestScene s;
  std::string glb = s.build().glbBytes();
  uint32_t jsonLen;
  std::memcpy(&jsonLen, glb.data() + 12, 4);
  size_t binStart = 20 + jsonLen;  // BIN chunk header
  std::vector<size_t> cuts = {2,
                              4,
                              8,
                              11,
                              12,
                              16,
                              19,
                              20,
                              20 + jsonLen / 2,
                              binStart,
                              binStart + 4,
                              binStart + 8,
                              binStart + 8 + 40,
                              glb.size() - 4,
                              glb.size() - 1};
  for (size_t cut : cuts) {
    ASSERT_LT(cut, glb.size());
    std::string path = tempPath("cut_" + std::to_string(cut) + ".glb");
    writeFile(path, glb.substr(0, cut));
    // Shorter than the magic it is not recognisable as binary glTF, so it fails as JSON.
    expectRejected(path, {cut < 4 ? "not a valid glTF" : "truncated"});
  }
}

TEST(BadInputFile, GlbWithWrongLengthField) {
  // The header claims more bytes than the file has (a truncated download with intact header).
  TestScene s;
  std::string glb = s.build().glbBytes();
  uint32_t len = uint32_t(glb.size() + 1000);
  std::memcpy(&glb[8], &len, 4);
  std::string path = tempPath("wrong_length.glb");
  writeFile(path, glb);
  expectRejected(path, {"truncated", std::to_string(len)});
}

// ---------------------------------------------------------------------------------------------
// Buffers and accessors.

TEST(BadInputBuffer, MissingExternalBin) {
  TestScene s;
  std::string path = s.build().writeExternal("missing_bin.gltf", /*writeBin=*/false);
  expectRejected(path, {"missing_bin.bin", "not found"});
}

TEST(BadInputBuffer, TruncatedExternalBin) {
  TestScene s;
  s.build();
  std::string path = s.writeExternal("short_bin.gltf", true, s.bin.size() / 2);
  expectRejected(path, {});
}

TEST(BadInputBuffer, BufferViewPastEndOfBuffer) {
  TestScene s;
  s.build();
  s.doc["bufferViews"][1]["byteLength"] = 4096;
  expectRejected(s.writeEmbedded("view_past_buffer.gltf"), {"bufferView"});
}

TEST(BadInputBuffer, AccessorCountOutOfRange) {
  TestScene s;
  s.build();
  s.doc["accessors"][0]["count"] = 1000;  // the floor positions: 4 in the bufferView
  expectRejected(s.writeEmbedded("accessor_count.gltf"), {"accessor", "out of range"});
}

TEST(BadInputBuffer, AccessorOffsetOutOfRange) {
  TestScene s;
  s.build();
  s.doc["accessors"][1]["byteOffset"] = 60;  // light positions: 48 + 60 > 96-byte view
  expectRejected(s.writeEmbedded("accessor_offset.gltf"), {"accessor", "out of range"});
}

TEST(BadInputBuffer, AccessorCountTooLargeToAllocate) {
  // Must be an InputError naming the file, not std::bad_alloc (or gigabytes zero-filled).
  TestScene s;
  s.build();
  s.doc["accessors"][0]["count"] = 4000000000ull;
  expectRejected(s.writeEmbedded("accessor_count_huge.gltf"), {"accessor", "out of range"});
}

TEST(BadInputBuffer, AccessorOffsetNear2To64DoesNotWrapAround) {
  TestScene s;
  s.build();
  s.doc["accessors"][0]["byteOffset"] = 18446744073709551600ull;
  expectRejected(s.writeEmbedded("accessor_offset_huge.gltf"), {"accessor", "out of range"});
}

TEST(BadInputBuffer, BufferViewOffsetNear2To64DoesNotWrapAround) {
  TestScene s;
  s.build();
  s.doc["bufferViews"][0]["byteOffset"] = 18446744073709551600ull;
  expectRejected(s.writeEmbedded("view_offset_huge.gltf"), {"bufferView 0 runs past the end"});
}

TEST(BadInputBuffer, AccessorWithoutBufferViewHugeCount) {
  // No bufferView means all zeros; a count of 30 million must not allocate and zero 720 MB.
  TestScene s;
  s.build();
  s.doc["accessors"][0].erase("bufferView");
  s.doc["accessors"][0].erase("byteOffset");
  s.doc["accessors"][0]["count"] = 30000000;
  expectRejected(s.writeEmbedded("accessor_no_view_huge.gltf"), {"too large"});
}

TEST(BadInputBuffer, GlbBinChunkShorterThanBuffer) {
  TestScene s;
  s.build();
  s.doc["buffers"][0]["byteLength"] = s.bin.size() + 64;
  std::string path = tempPath("short_bin_chunk.glb");
  writeFile(path, s.glbBytes());
  expectRejected(path, {});
}

TEST(BadInputBuffer, NonexistentAccessor) {
  TestScene s;
  s.build();
  s.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 42;
  expectRejected(s.writeEmbedded("accessor_missing.gltf"), {"42"});
}

TEST(BadInputBuffer, IndexOutOfRange) {
  TestScene s;
  s.floorIdx[4] = 9;  // the floor has 4 vertices
  expectRejected(s.build().writeEmbedded("index_range.gltf"), {"index 9 out of range"});
}

TEST(BadInputBuffer, IndexOutOfRangeInGlb) {
  TestScene s;
  s.lightIdx[0] = 60000;
  std::string path = tempPath("index_range.glb");
  writeFile(path, s.build().glbBytes());
  expectRejected(path, {"index 60000 out of range"});
}

// ---------------------------------------------------------------------------------------------
// Geometry that is skipped with a counted warning, and scenes that end up unlit.

TEST(BadInputGeometry, NaNTrianglesAreSkippedWithACountedWarning) {
  TestScene s;
  s.extraPos = {kNaN,  0,     0,    0.5f, 0,     0,    0,    0,     0.5f,    // one NaN coordinate
                kNaN,  kNaN,  kNaN, kNaN, kNaN,  kNaN, kNaN, kNaN,  kNaN,    // all NaN
                -0.2f, 0.01f, 0.2f, 0.2f, 0.01f, 0.2f, 0,    0.01f, -0.2f};  // valid, kept
  s.build();
  std::string path = s.writeEmbedded("nan_positions.gltf");
  Log log;
  std::unique_ptr<vslcuts::Scene> scene;
  ASSERT_NO_THROW(scene = load(path, log));
  EXPECT_EQ(scene->stats.skippedNonFinite, 2u);
  EXPECT_EQ(scene->stats.skippedDegenerate, 0u);
  EXPECT_EQ(scene->stats.triangles, 5u);
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_NE(log.warnings[0].find(path), std::string::npos) << log.warnings[0];
  EXPECT_NE(log.warnings[0].find("2 triangles with NaN"), std::string::npos) << log.warnings[0];

  std::string out = tempPath("nan_positions.exr"), stats = tempPath("nan_positions.json");
  RunResult r = vslcuts::test::runCli("render '" + path + "'" + kSmall + "-o '" + out + "' --stats '" + stats + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("warning: " + path + ": 2 triangles with NaN"), std::string::npos) << r.output;
  EXPECT_TRUE(fileExists(out));
  json st = json::parse(readFile(stats));
  EXPECT_EQ(st["scene"]["skipped_non_finite"].get<int>(), 2);
  EXPECT_EQ(st["non_finite_rejected"].get<int>(), 0) << "skipped triangles leaked NaN into the image";
  EXPECT_GT(st["mean_luminance"].get<double>(), 0.0);
}

TEST(BadInputGeometry, InfTrianglesAreSkippedToo) {
  TestScene s;
  s.extraPos = {kInf, 0, 0, 0.5f, 0, 0, 0, 0, 0.5f};
  s.build();
  Log log;
  std::unique_ptr<vslcuts::Scene> scene;
  ASSERT_NO_THROW(scene = load(s.writeEmbedded("inf_positions.gltf"), log));
  EXPECT_EQ(scene->stats.skippedNonFinite, 1u);
  EXPECT_EQ(scene->stats.triangles, 4u);
  // The scene bounds (and so the default camera framing) must not be poisoned by the skipped vertex.
  EXPECT_TRUE(std::isfinite(scene->bounds().diagonal())) << "bounds include the skipped Inf vertex";
}

TEST(BadInputGeometry, InfTriangleInASceneWithoutCameraStillRenders) {
  // The default camera frames the scene bounds: a skipped Inf vertex in them gave an Inf camera
  // position and Embree aborted (SIGABRT) on the first camera ray.
  TestScene s;
  s.camera = false;
  s.extraPos = {kInf, 0, 0, 0.5f, 0, 0, 0, 0, 0.5f};
  std::string path = s.build().writeEmbedded("inf_no_camera.gltf");
  std::string out = tempPath("inf_no_camera.exr"), stats = tempPath("inf_no_camera.json");
  RunResult r = vslcuts::test::runCli("render '" + path + "'" + kSmall + "-o '" + out + "' --stats '" + stats + "'");
  ASSERT_LT(r.exitCode, 128) << "crashed:\n" << r.output;
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("1 triangles with NaN/Inf vertices skipped"), std::string::npos) << r.output;
  json st = json::parse(readFile(stats));
  EXPECT_GT(st["mean_luminance"].get<double>(), 0.0);
  EXPECT_EQ(st["non_finite_rejected"].get<int>(), 0);
}

TEST(BadInputGeometry, DegenerateTrianglesAreSkippedWithACountedWarning) {
  TestScene s;
  s.extraPos = {100,  0, 0,    150,  0, 0,    200,  0, 0,      // collinear, far outside the scene
                0,    0, 0,    0,    0, 0,    1,    0, 1,      // repeated vertex
                0.5f, 0, 0.5f, 0.5f, 0, 0.5f, 0.5f, 0, 0.5f};  // a point
  s.build();
  std::string path = s.writeEmbedded("degenerate.gltf");
  Log log;
  std::unique_ptr<vslcuts::Scene> scene;
  ASSERT_NO_THROW(scene = load(path, log));
  EXPECT_EQ(scene->stats.skippedDegenerate, 3u);
  EXPECT_EQ(scene->stats.skippedNonFinite, 0u);
  EXPECT_EQ(scene->stats.triangles, 4u);
  // Skipped triangles do not count towards the scene bounds (the base scene is [-1,0,-1]-[1,1,1]).
  EXPECT_FLOAT_EQ(scene->bounds().hi.x, 1.0f);
  EXPECT_FLOAT_EQ(scene->bounds().lo.x, -1.0f);
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_NE(log.warnings[0].find(path + ": 3 degenerate"), std::string::npos) << log.warnings[0];

  std::string out = tempPath("degenerate.exr"), stats = tempPath("degenerate.json");
  RunResult r = vslcuts::test::runCli("render '" + path + "'" + kSmall + "-o '" + out + "' --stats '" + stats + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("warning: " + path + ": 3 degenerate"), std::string::npos) << r.output;
  json st = json::parse(readFile(stats));
  EXPECT_EQ(st["scene"]["skipped_degenerate"].get<int>(), 3);
  EXPECT_GT(st["mean_luminance"].get<double>(), 0.0);
}

// With --no-default-light (and in the library by default) a scene with no light is an error; the
// CLI otherwise lights it with a white environment and says so.
TEST(BadInputGeometry, SceneWithNoLights) {
  TestScene s;
  s.emission = 0.0f;
  std::string path = s.build().writeEmbedded("no_lights.gltf");
  expectRejected(path, {"no light sources"}, " --no-default-light");
  std::string out = tempPath("no_lights_env.exr"), stats = tempPath("no_lights_env.json");
  RunResult r = vslcuts::test::runCli("render '" + path + "'" + kSmall + "-o '" + out + "' --stats '" + stats + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("uniform white environment"), std::string::npos) << r.output;
  json st = json::parse(readFile(stats));
  EXPECT_GT(st["mean_luminance"].get<double>(), 0.0);
  EXPECT_EQ(st["warnings"].size(), 1u) << st["warnings"].dump();
  // `study` loads the scene as `render` does, with the same flag.
  const std::string study = " study '" + path + "' --reference '" + tempPath("no_lights_ref.exr") +
                            "' --make-reference 0.2 --width 8 --height 8 --methods pt,vpl --pt-times 0.05 --lights 100 "
                            "--out '" +
                            tempPath("no_lights_study") + "' -q";
  r = vslcuts::test::runCli(study);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("uniform white environment"), std::string::npos) << r.output;
  r = vslcuts::test::runCli(study + " --no-default-light");
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("no light sources"), std::string::npos) << r.output;
}

TEST(BadInputGeometry, NoLightsLeftAfterSkippingNaNEmitter) {
  // Every light vertex NaN: both emissive triangles are skipped, nothing lights the floor.
  TestScene s;
  for (float& v : s.lightPos) v = kNaN;
  expectRejected(s.build().writeEmbedded("nan_light.gltf"), {"no light sources"}, " --no-default-light");
}

TEST(BadInputGeometry, NothingLeftAfterSkippingDegenerates) {
  TestScene s;
  for (size_t i = 0; i < s.floorPos.size(); ++i) s.floorPos[i] = 0.25f;
  for (size_t i = 0; i < s.lightPos.size(); ++i) s.lightPos[i] = 1.0f;
  expectRejected(s.build().writeEmbedded("all_degenerate.gltf"), {"no renderable triangles"});
}

// ---------------------------------------------------------------------------------------------
// Impossible options and unknown scenes on the command line.

TEST(BadInputOptions, UnknownMethod) { expectOptionRejected("--method lightcutz" + kSmall, "--method"); }
TEST(BadInputOptions, ZeroSpp) { expectOptionRejected("--width 16 --height 16 --spp 0", "--spp"); }
TEST(BadInputOptions, NegativeWidth) { expectOptionRejected("--width -5 --height 16 --spp 1", "--width"); }
TEST(BadInputOptions, ZeroHeight) { expectOptionRejected("--width 16 --height 0 --spp 1", "--height"); }
TEST(BadInputOptions, NonNumericSpp) { expectOptionRejected("--width 16 --height 16 --spp many", "--spp"); }
TEST(BadInputOptions, NegativeThreads) { expectOptionRejected("--threads -3" + kSmall, "--threads"); }
TEST(BadInputOptions, MaxDepthBelowMinusOne) { expectOptionRejected("--max-depth -2" + kSmall, "--max-depth"); }
TEST(BadInputOptions, UnknownFlag) { expectOptionRejected("--frobnicate" + kSmall, "--frobnicate"); }
TEST(BadInputOptions, NegativeSeed) { expectOptionRejected("--seed -1" + kSmall, "--seed"); }

TEST(BadInputOptions, UnknownBuiltinScene) {
  expectOptionRejected("builtin:no_such_scene" + kSmall, "builtin:no_such_scene");
  RunResult r = vslcuts::test::runCli("render builtin:no_such_scene" + kSmall);
  EXPECT_NE(r.output.find("cornell_box"), std::string::npos) << "the known scenes are not listed:\n" << r.output;
}

TEST(BadInputOptions, UnwritableOutput) {
  std::string out = tempPath("no_such_dir/out.exr");
  RunResult r = vslcuts::test::runCli("render" + kSmall + "-o '" + out + "'");
  EXPECT_LT(r.exitCode, 128) << r.output;
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find(out), std::string::npos) << r.output;
}

// NaN and Inf compare false with both ends of a range: every numeric option refuses them by name.
TEST(BadInputOptions, NaNAndInfAreRefused) {
  for (const char* opt :
       {"--cut-error", "--vsl-scale", "--vsl-rmin", "--clamp", "--clamp-distance", "--exposure", "--time"})
    for (const char* v : {"nan", "inf", "-nan"}) expectOptionRejected(std::string(opt) + " " + v + kSmall, opt);
}

TEST(BadInputOptions, StudyRefusesEmptyOrNegativeGrids) {
  for (const char* args : {"--lights 0", "--pt-times -1", "--pt-times nan", "--cut-error nan", "--max-cut 0"}) {
    RunResult r = vslcuts::test::runCli(std::string("study builtin:cornell_box --reference none.exr ") + args);
    EXPECT_LT(r.exitCode, 128) << args << r.output;
    EXPECT_NE(r.exitCode, 0) << args << r.output;
    std::string opt = std::string(args).substr(0, std::string(args).find(' '));
    EXPECT_NE(r.output.find(opt), std::string::npos) << args << r.output;
  }
}

// -o NAME.png would be overwritten by the preview: refused before rendering. A folder that does
// not exist is found before the render too (the run takes no render time).
TEST(BadInputOptions, OutputPathsAreCheckedBeforeRendering) {
  std::string png = tempPath("out_is_png.png");
  RunResult r = vslcuts::test::runCli("render" + kSmall + "-o '" + png + "'");
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find(png), std::string::npos) << r.output;
  EXPECT_FALSE(fileExists(png));
  std::string stats = tempPath("no_such_dir_2/stats.json"), out = tempPath("stats_dir_missing.exr");
  r = vslcuts::test::runCli("render" + kSmall + "-o '" + out + "' --stats '" + stats + "'");
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find(stats), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("render "), std::string::npos) << "the render ran before the check:\n" << r.output;
  EXPECT_FALSE(fileExists(out)) << "an image was written although the stats file cannot be";
}

// Outputs are written to a temporary file and renamed: no temporary is left behind, and an
// existing output is replaced whole.
TEST(BadInputOptions, OutputsAreReplacedAtomically) {
  std::string dir = tempPath("atomic_dir");
  ASSERT_EQ(std::system(("mkdir -p '" + dir + "'").c_str()), 0);
  std::string out = dir + "/out.exr";
  writeFile(out, "previous");
  RunResult r = vslcuts::test::runCli("render" + kSmall + "-o '" + out + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(readFile(out), "previous");
  std::string listing;
  {
    FILE* p = popen(("ls -a '" + dir + "'").c_str(), "r");
    char buf[256];
    while (p && fgets(buf, sizeof buf, p)) listing += buf;
    if (p) pclose(p);
  }
  EXPECT_EQ(listing.find(".tmp."), std::string::npos) << listing;
}

// JSON nested 15,000 levels deep (tinygltf's recursive conversion would overflow the stack): a
// clear error, no crash, in a .gltf file and in a GLB's JSON chunk.
TEST(BadInputJson, DeepNestingIsRefused) {
  std::string deep = std::string(15000, '[') + std::string(15000, ']');
  std::string json = R"({"asset":{"version":"2.0"},"extras":)" + deep + "}";
  std::string path = tempPath("deep_nesting.gltf");
  writeFile(path, json);
  expectRejected(path, {"nested deeper than"});
  std::string glbPath = tempPath("deep_nesting.glb");
  writeFile(glbPath, vslcuts::test::GltfBuilder::glb(json));  // a JSON chunk only
  expectRejected(glbPath, {"nested deeper than"});
}

// Coordinates Embree cannot trace (it aborts on rays near 1.8e18) are refused with the limit.
TEST(BadInputGeometry, CoordinatesBeyondTheTraceableRangeAreRefused) {
  TestScene s;
  for (float& v : s.floorPos) v *= 1e17f;  // the same shape, 1e17 times larger
  expectRejected(s.build().writeEmbedded("huge_coordinates.gltf"), {"1e16"});
}

// A scene may read buffers only from inside its own folder, and only regular files: a "../"
// escape and a FIFO (which would block) are refused naming the URI, absolute paths and
// /dev/zero are looked up inside the folder only (not found);
// --allow-outside-paths lets the escaping (regular) file through.
TEST(BadInputSecurity, BuffersOutsideTheSceneFolderAreRefused) {
  std::string dir = tempPath("sandbox_scene"), outside = tempPath("sandbox_secret.bin");
  ASSERT_EQ(std::system(("mkdir -p '" + dir + "'").c_str()), 0);
  TestScene s;
  s.build();
  writeFile(outside, s.bin);
  std::string fifo = dir + "/pipe.bin";
  ASSERT_EQ(std::system(("rm -f '" + fifo + "' && mkfifo '" + fifo + "'").c_str()), 0);
  for (const std::string& uri :
       {std::string("../sandbox_secret.bin"), outside, std::string("/dev/zero"), std::string("pipe.bin")}) {
    SCOPED_TRACE(uri);
    json d = s.doc;
    d["buffers"][0]["uri"] = uri;
    std::string path = dir + "/scene.gltf";
    writeFile(path, d.dump());
    // Relative URIs that escape or are not regular files are refused by the folder check; an
    // absolute URI is looked up inside the folder only, where it does not exist.
    std::string name = uri.substr(uri.find_last_of('/') + 1);
    if (uri[0] == '/')
      expectRejected(path, {name, "not found"});
    else
      expectRejected(path, {name, "refused"});
  }
  // The escaping regular file with the flag: accepted.
  json d = s.doc;
  d["buffers"][0]["uri"] = "../sandbox_secret.bin";
  std::string path = dir + "/scene_allowed.gltf", out = dir + "/allowed.exr";
  writeFile(path, d.dump());
  RunResult r = vslcuts::test::runCli("render '" + path + "'" + kSmall + "-o '" + out + "' --allow-outside-paths");
  EXPECT_EQ(r.exitCode, 0) << r.output;
}

// The only light emits nothing (a point light of intensity 0): a scene with no light.
TEST(BadInputGeometry, OnlyLightWithNoPowerIsNoLight) {
  TestScene s;
  s.emission = 0.0f;
  s.build();
  s.lightNode(s.punctualLight({{"type", "point"}, {"intensity", 0.0}}), vslcuts::Vec3(0, 1, 0));
  expectRejected(s.writeEmbedded("zero_power_light.gltf"), {"no light sources"}, " --no-default-light");
}

// GLB version 1 is not glTF 2.0.
TEST(BadInputGlb, VersionOneIsRefused) {
  TestScene s;
  s.build();
  std::string glb = s.glbBytes();
  uint32_t v1 = 1;
  std::memcpy(&glb[4], &v1, 4);
  std::string path = tempPath("version1.glb");
  writeFile(path, glb);
  expectRejected(path, {"version 1"});
}

TEST(BadInputOptions, InfoOnABadFile) {
  std::string path = tempPath("info_garbage.gltf");
  writeFile(path, "{ nope");
  RunResult r = vslcuts::test::runCli("info '" + path + "'");
  EXPECT_LT(r.exitCode, 128) << r.output;
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find(path), std::string::npos) << r.output;
}

}  // namespace

// Wrong JSON types (a string where glTF wants an integer, ...) would be dropped silently by the
// parser and a default used: an error naming the field instead. Free-form extras stay free.
TEST(BadInputJson, WrongTypesNameTheField) {
  {
    TestScene s;
    s.build();
    s.doc["accessors"][0]["count"] = "4";
    expectRejected(s.writeEmbedded("type_count.gltf"), {"accessors[0].count", "integer"});
  }
  {
    TestScene s;
    s.build();
    s.doc["accessors"][2]["count"] = 6.0;  // 6.0 is a number, not an integer (the spec's and tinygltf's view)
    expectRejected(s.writeEmbedded("type_count_float.gltf"), {"accessors[2].count", "integer"});
  }
  {
    TestScene s;
    s.build();
    s.doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] = "high";
    expectRejected(s.writeEmbedded("type_metallic.gltf"),
                   {"materials[0].pbrMetallicRoughness.metallicFactor", "number"});
  }
  {
    TestScene s;
    s.build();
    s.doc["nodes"][2]["translation"] = {0.0, "up", 3.0};
    expectRejected(s.writeEmbedded("type_translation.gltf"), {"nodes[2].translation[1]", "number"});
  }
  {
    TestScene s;
    s.build();
    s.doc["meshes"][0]["primitives"] = {{"attributes", {{"POSITION", 0}}}};  // an object, not an array
    expectRejected(s.writeEmbedded("type_primitives.gltf"), {"meshes[0].primitives", "array"});
  }
  {
    TestScene s;
    s.build();
    s.doc["materials"][0]["extras"] = {{"index", "anything"}, {"count", {1, "two"}}};
    Log log;
    log.quiet = true;
    EXPECT_NO_THROW(load(s.writeEmbedded("type_extras_ok.gltf"), log));
  }
}

// A bufferView's byteStride smaller than the element it strides over would read elements that
// overlap: refused.
TEST(BadInputBuffer, ByteStrideSmallerThanTheElement) {
  TestScene s;
  s.build();
  s.doc["bufferViews"][0]["byteStride"] = 4;  // positions: VEC3 float, 12 bytes
  expectRejected(s.writeEmbedded("stride_small.gltf"), {"byteStride", "smaller"});
}

// A sparse count beyond the accessor's own count is refused before anything is allocated (a
// 1.5 KB file asked for 16 GiB).
TEST(BadInputBuffer, SparseCountBeyondTheAccessorIsRefused) {
  TestScene s;
  s.build();
  s.doc["accessors"][0]["sparse"] = {{"count", 2147483647},
                                     {"indices", {{"bufferView", 1}, {"componentType", 5123}}},
                                     {"values", {{"bufferView", 0}}}};
  expectRejected(s.writeEmbedded("sparse_huge.gltf"), {"sparse", "count"});
}

// A node DAG (each node lists the next twice) would expand to 2^30 mesh instances: capped.
TEST(BadInputJson, NodeDagExpansionIsCapped) {
  TestScene s;
  s.build();
  json nodes = s.doc["nodes"];
  size_t first = nodes.size();
  const int kLevels = 30;
  for (int k = 0; k < kLevels; ++k) {
    json n = {{"name", "dag" + std::to_string(k)}};
    if (k + 1 < kLevels)
      n["children"] = {first + k + 1, first + k + 1};
    else
      n["mesh"] = 0;
    nodes.push_back(n);
  }
  s.doc["nodes"] = nodes;
  s.doc["scenes"][0]["nodes"].push_back(first);
  expectRejected(s.writeEmbedded("node_dag.gltf"), {"node instances"});
}

// An image header claiming 16384 x 16384 pixels is refused before decoding (a small PNG can
// claim that many), naming the limit's option.
TEST(BadInputBuffer, HugeImagesAreRefusedBeforeDecoding) {
  auto be32 = [](uint32_t v) {
    std::string s(4, '\0');
    for (int i = 0; i < 4; ++i) s[i] = char(v >> (24 - 8 * i));
    return s;
  };
  auto crc = [](const std::string& bytes) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : bytes) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1)));
    }
    return c ^ 0xffffffffu;
  };
  std::string ihdr = "IHDR" + be32(16384) + be32(16384) + std::string("\x08\x06\x00\x00\x00", 5);
  std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + be32(13) + ihdr + be32(crc(ihdr));
  std::string idat = "IDAT" + std::string("\x78\x9c\x03\x00\x00\x00\x00\x01", 8);
  png += be32(8) + idat + be32(crc(idat));
  std::string iend = "IEND";
  png += be32(0) + iend + be32(crc(iend));
  TestScene s;
  s.build();
  int texture = s.texture(s.image("data:image/png;base64," + base64(png)));
  s.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", texture}};
  expectRejected(s.writeEmbedded("huge_image.gltf"), {"268435456 pixels", "--max-texture-pixels"});
}

// Writes img as an EXR, then overwrites the header's dataWindow (xMin yMin xMax yMax).
void writeExrWithWindow(const std::string& path, const vslcuts::Image& img, const std::array<int32_t, 4>& box) {
  vslcuts::writeExr(path, {vslcuts::ExrLayer{"", {"R", "G", "B"}, &img}});
  std::string bytes = readFile(path);
  const std::string tag = std::string("dataWindow\0box2i\0", 17);
  size_t at = bytes.find(tag);
  ASSERT_NE(at, std::string::npos);
  std::memcpy(&bytes[at + tag.size() + 4], box.data(), sizeof(int32_t) * 4);  // after the 4-byte size
  writeFile(path, bytes);
}

// An EXR whose header claims a 100,000 x 100,000 data window (OpenEXR would allocate its offset
// table, and vslcuts the pixels, from it) is refused from the header alone, naming the file.
TEST(BadInputFile, ExrDataWindowBeyondTheFileIsRefused) {
  vslcuts::Image img(4, 4);
  std::string path = tempPath("window_huge.exr");
  writeExrWithWindow(path, img, {0, 0, 99999, 99999});
  try {
    vslcuts::readExr(path);
    ADD_FAILURE() << "the EXR was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("data window"), std::string::npos) << e.what();
  }
  RunResult r = vslcuts::test::runCli("compare '" + path + "' '" + path + "'");
  EXPECT_LT(r.exitCode, 128) << r.output;
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("data window"), std::string::npos) << r.output;
}

// Found by fuzz_gltf: an emitter 3e9 m across (traceable, below the 1e16 limit) had an infinite
// area in float (the cross product's squared length overflowed) and so an infinite power, and
// the light distribution threw a bare std::invalid_argument. Areas are now computed in double.
TEST(BadInputGeometry, HugeButTraceableEmittersHaveFinitePower) {
  TestScene s;
  for (float& v : s.lightPos) v *= 3e9f;
  for (float& v : s.floorPos) v *= 3e9f;
  s.build();
  Log log;
  log.quiet = true;
  auto scene = load(s.writeEmbedded("huge_emitter.gltf"), log);
  EXPECT_TRUE(std::isfinite(scene->lights.totalPower()));
  EXPECT_GT(scene->lights.totalPower(), 0.0);
}

// Found by fuzz_exr: a data window far from the origin made readExr compute a base pointer
// outside its array (undefined behaviour, caught by UBSan in the sanitizer run). It reads.
TEST(BadInputFile, ExrDataWindowFarFromTheOriginReads) {
  vslcuts::Image img(4, 4);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = float(i);
  std::string path = tempPath("window_far.exr");
  writeExrWithWindow(path, img, {1000000000, 1000000000, 1000000003, 1000000003});
  vslcuts::Image back;
  try {
    back = vslcuts::readExr(path);
  } catch (const InputError& e) {
    // OpenEXR may refuse the moved window (its line offsets); a clear error is fine too.
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    return;
  }
  ASSERT_EQ(back.width, 4);
  ASSERT_EQ(back.height, 4);
  EXPECT_EQ(back.data, img.data);
}
