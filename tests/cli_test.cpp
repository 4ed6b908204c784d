// The vslcuts command line: help, default scene, --stats JSON, info, determinism across thread
// counts, and the --aovs EXR layers.
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "image/image.h"
#include "test_util.h"

namespace {

using json = nlohmann::json;
using vslcuts::test::readFile;
using vslcuts::test::RunResult;
using vslcuts::test::tempPath;

size_t fileSize(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  return f ? size_t(f.tellg()) : 0;
}

const std::vector<std::string> kRenderOptions = {"--spp", "--seed", "--threads", "--max-depth", "--method"};

void expectListsRenderOptions(const std::string& args) {
  SCOPED_TRACE(args);
  RunResult r = vslcuts::test::runCli(args);
  EXPECT_EQ(r.exitCode, 0) << r.output;
  for (const std::string& opt : kRenderOptions)
    EXPECT_NE(r.output.find(opt), std::string::npos) << "help does not list " << opt << ":\n" << r.output;
}

TEST(CliHelp, TopLevelHelpListsRenderOptions) { expectListsRenderOptions("--help"); }

TEST(CliHelp, RenderHelpListsOptions) {
  expectListsRenderOptions("render --help");
  RunResult r = vslcuts::test::runCli("render --help");
  // The method's known values are shown, so a user can discover them: every registered name in
  // the option's set of values.
  size_t at = r.output.find("--method TEXT:{");
  ASSERT_NE(at, std::string::npos) << r.output;
  at += std::string("--method TEXT:{").size();
  std::string set = "," + r.output.substr(at, r.output.find('}', at) - at) + ",";
  for (const std::string& name : vslcuts::methodNames())
    EXPECT_NE(set.find("," + name + ","), std::string::npos) << "--method does not list " << name << ": " << set;
}

// Every method warns about an option that it does not use and keeps quiet about one it uses (the
// registry decides which, MethodInfo::usesOption).
TEST(CliWarnings, OptionsAMethodDoesNotUseAreNamed) {
  const std::vector<std::pair<std::string, std::string>> candidates = {
      {"--lights", "50"}, {"--max-cut", "10"}, {"--rows", "10"}, {"--vsl-k", "5"}, {"--clamp", "1"}};
  std::string out = tempPath("cli_warn.exr");
  for (const vslcuts::MethodInfo& m : vslcuts::methods()) {
    int unused = 0, used = 0;
    for (const auto& [opt, value] : candidates) {
      bool uses = m.usesOption(opt);
      if ((uses && used) || (!uses && unused)) continue;
      (uses ? used : unused) = 1;
      RunResult r = vslcuts::test::runCli("render builtin:cornell_box --method " + m.name + " " + opt + " " + value +
                                          " --width 4 --height 4 --spp 1 --no-png -o " + out);
      EXPECT_EQ(r.exitCode, 0) << r.output;
      std::string warning = opt + " has no effect with --method " + m.name;
      if (uses) {
        EXPECT_EQ(r.output.find(warning), std::string::npos) << r.output;
      } else {
        EXPECT_NE(r.output.find(warning), std::string::npos) << r.output;
      }
    }
    EXPECT_EQ(unused, 1) << m.name << ": every candidate option is used";
    if (m.kind) {
      EXPECT_EQ(used, 1) << m.name << ": no candidate option is used";
    }
  }
}

TEST(CliHelp, NoSubcommandIsAnError) {
  RunResult r = vslcuts::test::runCli("");
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_LT(r.exitCode, 128) << r.output;
  EXPECT_NE(r.output.find("subcommand"), std::string::npos) << r.output;
}

TEST(CliRender, DefaultSceneWritesExrAndPng) {
  std::string exr = tempPath("cli_default.exr"), png = tempPath("cli_default.png");
  RunResult r = vslcuts::test::runCli("render --width 16 --height 16 --spp 2 --lights 2000 -q -o '" + exr + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_GT(fileSize(exr), 0u);
  EXPECT_GT(fileSize(png), 0u);
  EXPECT_EQ(readFile(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << "not a PNG";
  std::map<std::string, std::string> attrs;
  vslcuts::Image img = vslcuts::readExr(exr, &attrs);
  EXPECT_EQ(img.width, 16);
  EXPECT_EQ(img.height, 16);
  EXPECT_GT(img.meanLuminance(), 0.0) << "the default scene rendered black";
  for (float v : img.data) ASSERT_TRUE(std::isfinite(v));
  ASSERT_TRUE(attrs.count("vslcuts/params"));
  json params = json::parse(attrs["vslcuts/params"]);
  // Neither a scene nor a method: the showcase, the glossy room with `auto`.
  EXPECT_EQ(params["scene"], "builtin:glossy_room");
  EXPECT_EQ(params["method"], "auto");
  EXPECT_EQ(params["spp"], 2);
  EXPECT_EQ(params["lights"], 2000);
  // A method alone renders the default scene, a scene alone `auto`.
  std::string m = tempPath("cli_default_method.exr"), sc = tempPath("cli_default_scene.exr");
  ASSERT_EQ(
      vslcuts::test::runCli("render --method pt --width 8 --height 8 --spp 1 -q --no-png -o '" + m + "'").exitCode, 0);
  ASSERT_EQ(
      vslcuts::test::runCli("render builtin:cornell_glossy --width 8 --height 8 --spp 1 -q --no-png -o '" + sc + "'")
          .exitCode,
      0);
  vslcuts::readExr(m, &attrs);
  EXPECT_EQ(json::parse(attrs["vslcuts/params"])["scene"], "builtin:cornell_box");
  vslcuts::readExr(sc, &attrs);
  EXPECT_EQ(json::parse(attrs["vslcuts/params"])["method"], "auto");
}

TEST(CliRender, NoPngWritesOnlyExr) {
  std::string exr = tempPath("cli_nopng.exr"), png = tempPath("cli_nopng.png");
  RunResult r =
      vslcuts::test::runCli("render builtin:cornell_box --width 16 --height 16 --spp 1 -q --no-png -o '" + exr + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_GT(fileSize(exr), 0u);
  EXPECT_FALSE(std::ifstream(png).good());
}

TEST(CliRender, StatsJsonHasTimeRaysAndNonFinite) {
  std::string exr = tempPath("cli_stats.exr"), stats = tempPath("cli_stats.json");
  RunResult r = vslcuts::test::runCli("render builtin:cornell_box --method pt --width 16 --height 16 --spp 2 -q -o '" +
                                      exr + "' --stats '" + stats + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  json st;
  ASSERT_NO_THROW(st = json::parse(readFile(stats))) << readFile(stats);
  for (const char* key : {"time", "rays", "non_finite_rejected"}) ASSERT_TRUE(st.contains(key)) << key;
  ASSERT_TRUE(st["time"].is_object());
  EXPECT_TRUE(st["time"]["render"].is_number());
  EXPECT_GE(st["time"]["render"].get<double>(), 0.0);
  for (const char* phase : {"parse", "images", "meshes", "lights", "bvh"})
    EXPECT_GE(st["time"]["load_phases"][phase].get<double>(), 0.0) << phase;
  EXPECT_TRUE(st["scene"]["texture_bytes"].is_number());
  ASSERT_TRUE(st["rays"].is_object());
  EXPECT_EQ(st["rays"]["camera"].get<uint64_t>(), 16u * 16u * 2u) << "one camera ray per sample";
  EXPECT_GT(st["rays"]["shadow"].get<uint64_t>(), 0u);
  EXPECT_TRUE(st["non_finite_rejected"].is_number_integer());
  EXPECT_EQ(st["non_finite_rejected"].get<int64_t>(), 0);
  EXPECT_EQ(st["spp"], 2);
  EXPECT_EQ(st["output"], exr);
}

TEST(CliInfo, BuiltinCornellBoxListsTriangles) {
  RunResult r = vslcuts::test::runCli("info builtin:cornell_box");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex("triangles\\s+(\\d+)"))) << r.output;
  EXPECT_GT(std::stoi(m[1]), 10) << r.output;  // a box with a light: at least a dozen triangles
  EXPECT_NE(r.output.find("emissive"), std::string::npos) << r.output;
  // The run plan: the scene's stages once, then a line per many-light method (the cuts build a
  // tree, brute force does not; VSLs need the k-NN, VPLs do not).
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex("\\n  vsl-cuts +([^\\n]*)"))) << r.output;
  const std::string cuts = m[1];
  EXPECT_NE(cuts.find("light_tree"), std::string::npos) << cuts;
  EXPECT_LT(cuts.find("knn"), cuts.find("; off:")) << cuts;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex("\\n  vpl +([^\\n]*)"))) << r.output;
  const std::string brute = m[1];
  EXPECT_GT(brute.find("light_tree"), brute.find("; off:")) << brute;
  EXPECT_GT(brute.find("knn"), brute.find("; off:")) << brute;
  EXPECT_NE(r.output.find("plan       "), std::string::npos) << r.output;
}

// Renders the built-in Cornell box at 32x32, 4 spp and returns the EXR's RGB.
vslcuts::Image renderCornell(int threads, uint64_t seed) {
  std::string exr = tempPath("det_t" + std::to_string(threads) + "_s" + std::to_string(seed) + ".exr");
  RunResult r =
      vslcuts::test::runCli("render builtin:cornell_box --width 32 --height 32 --spp 4 --seed " + std::to_string(seed) +
                            " --threads " + std::to_string(threads) + " -q --no-png -o '" + exr + "'");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  if (r.exitCode != 0) return {};
  std::map<std::string, std::string> attrs;
  vslcuts::Image img = vslcuts::readExr(exr, &attrs);
  EXPECT_EQ(json::parse(attrs["vslcuts/params"])["seed"].get<uint64_t>(), seed);
  return img;
}

TEST(CliDeterminism, SameSeedSameImageForAnyThreadCount) {
  vslcuts::Image a = renderCornell(1, 7), b = renderCornell(2, 7);
  ASSERT_EQ(a.width, 32);
  ASSERT_EQ(a.height, 32);
  ASSERT_EQ(b.width, 32);
  ASSERT_EQ(b.height, 32);
  EXPECT_GT(a.meanLuminance(), 0.0) << "a black image would be trivially identical";
  ASSERT_EQ(a.data.size(), b.data.size());
  size_t differ = 0;
  for (size_t i = 0; i < a.data.size(); ++i) differ += a.data[i] != b.data[i];
  EXPECT_EQ(differ, 0u) << "of " << a.data.size() << " floats differ between --threads 1 and 2";

  vslcuts::Image c = renderCornell(2, 8);
  ASSERT_EQ(c.data.size(), a.data.size());
  size_t differSeed = 0;
  for (size_t i = 0; i < a.data.size(); ++i) differSeed += a.data[i] != c.data[i];
  EXPECT_GT(differSeed, a.data.size() / 4) << "a different seed should change most pixels";
}

TEST(CliAovs, ExrHasAlbedoNormalDepthLayers) {
  std::string with = tempPath("aovs_on.exr"), without = tempPath("aovs_off.exr");
  RunResult r = vslcuts::test::runCli(
      "render builtin:cornell_box --width 16 --height 16 --spp 1 -q --no-png --aovs -o '" + with + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  r = vslcuts::test::runCli("render builtin:cornell_box --width 16 --height 16 --spp 1 -q --no-png -o '" + without +
                            "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;

  {
    Imf::InputFile file(with.c_str());
    const Imf::ChannelList& ch = file.header().channels();
    std::set<std::string> layers;
    ch.layers(layers);
    for (const char* l : {"albedo", "normal", "depth"}) EXPECT_TRUE(layers.count(l)) << "no layer " << l;
    for (const char* c :
         {"R", "G", "B", "albedo.R", "albedo.G", "albedo.B", "normal.X", "normal.Y", "normal.Z", "depth.Z"})
      EXPECT_NE(ch.findChannel(c), nullptr) << "no channel " << c;

    // The depth layer holds real distances: positive and finite where the box is seen.
    Imath::Box2i dw = file.header().dataWindow();
    int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
    std::vector<float> depth(size_t(w) * h, -1.0f), nx(size_t(w) * h), ny(nx), nz(nx);
    Imf::FrameBuffer fb;
    auto slice = [&](std::vector<float>& v) {
      return Imf::Slice(Imf::FLOAT, (char*)(v.data() - dw.min.x - size_t(dw.min.y) * w), sizeof(float),
                        sizeof(float) * w);
    };
    fb.insert("depth.Z", slice(depth));
    fb.insert("normal.X", slice(nx));
    fb.insert("normal.Y", slice(ny));
    fb.insert("normal.Z", slice(nz));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    // At 1 spp every pixel is one camera ray: a hit has a positive depth and a unit normal, a
    // miss (past the box's edge) has depth 0 and normal 0.
    size_t hits = 0, bad = 0;
    for (size_t i = 0; i < depth.size(); ++i) {
      float l = std::sqrt(nx[i] * nx[i] + ny[i] * ny[i] + nz[i] * nz[i]);
      if (std::isfinite(depth[i]) && depth[i] > 0) {
        ++hits;
        bad += !(std::abs(l - 1.0f) < 1e-3f);
      } else {
        bad += !(depth[i] == 0 && l == 0);
      }
    }
    EXPECT_GT(hits, depth.size() / 2) << "the camera looks into the box: most pixels hit it";
    EXPECT_EQ(bad, 0u) << "pixels with inconsistent depth/normal AOVs";
  }
  {
    Imf::InputFile file(without.c_str());
    std::set<std::string> layers;
    file.header().channels().layers(layers);
    EXPECT_TRUE(layers.empty()) << "layers written without --aovs";
  }
}

}  // namespace

namespace {
using json = nlohmann::json;
}

// --env with an EXR map written here: the render succeeds and records the map and its rotation
// in its parameters; a file that is not an environment map is refused naming it.
TEST(CliEnvironment, EnvMapFromExrAndBadFiles) {
  vslcuts::Image env(8, 4);
  for (float& v : env.data) v = 0.5f;
  std::string envPath = tempPath("env.exr"), out = tempPath("env_render.exr"), stats = tempPath("env_render.json");
  vslcuts::writeExr(envPath, {{"", {"R", "G", "B"}, &env}});
  RunResult r = vslcuts::test::runCli("render builtin:cornell_box --env '" + envPath +
                                      "' --env-rotate 90 --width 16 --height 16 --spp 1 -q -o '" + out + "' --stats '" +
                                      stats + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  json st = json::parse(readFile(stats));
  EXPECT_GT(st["mean_luminance"].get<double>(), 0.0);
  EXPECT_EQ(st["params"]["env"], envPath);
  EXPECT_EQ(st["params"]["env_rotate"], 90.0);
  std::string bad = tempPath("not_env.txt");
  vslcuts::test::writeFile(bad, "hello");
  r = vslcuts::test::runCli("render builtin:cornell_box --env '" + bad + "' --width 8 --height 8 --spp 1 -q -o '" +
                            out + "'");
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_LT(r.exitCode, 128) << r.output;
  EXPECT_NE(r.output.find(bad), std::string::npos) << r.output;
}
