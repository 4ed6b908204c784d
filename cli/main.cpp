// The vslcuts command: `render` (and `info`). Every failure ends in one line on stderr and a
// non-zero exit.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "core/error.h"
#include "image/image.h"
#include "integrator/path_tracer.h"
#include "integrator/render.h"
#include "scene/builtin.h"

using namespace vslcuts;
using json = nlohmann::json;

namespace {

struct RenderArgs {
  std::string scene, output = "render.exr", method = "pt", statsFile;
  RenderParams render;
  PathParams path;
  float exposure = 0;
  bool noPng = false;
};

std::string replaceExtension(const std::string& path, const std::string& ext) {
  size_t slash = path.find_last_of('/');
  size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + ext;
  return path.substr(0, dot) + ext;
}

int runRender(const RenderArgs& a) {
  Log log;
  log.quiet = a.render.quiet;
  auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<Scene> scene = loadSceneArg(a.scene, log);
  double loadSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::unique_ptr<Integrator> integ;
  if (a.method == "pt") integ = std::make_unique<PathTracer>(a.path);
  if (!integ) throw InputError("--method", "unknown method '" + a.method + "' (known: pt)");

  RenderParams rp = a.render;
  resolveResolution(*scene, rp);
  log.info("vslcuts: " + scene->name + ": " + std::to_string(scene->stats.triangles) + " triangles, " +
           std::to_string(scene->lights.count()) + " lights; " + std::to_string(rp.width) + "x" +
           std::to_string(rp.height) + ", method " + a.method);
  RenderOutput out = render(*scene, *integ, rp);

  json params = {{"scene", scene->name},
                 {"method", a.method},
                 {"width", rp.width},
                 {"height", rp.height},
                 {"spp", rp.timeBudget > 0 ? out.stats.spp : rp.spp},
                 {"time_budget", rp.timeBudget},
                 {"seed", rp.seed},
                 {"max_depth", a.path.maxDepth},
                 {"rr_depth", a.path.rrDepth}};
  std::vector<ExrLayer> layers = {{"", {"R", "G", "B"}, &out.color}};
  if (rp.aovs) {
    layers.push_back({"albedo", {"R", "G", "B"}, &out.albedo});
    layers.push_back({"normal", {"X", "Y", "Z"}, &out.normal});
    layers.push_back({"depth", {"Z"}, &out.depth});
  }
  writeExr(a.output, layers, {{"vslcuts/params", params.dump()}, {"software", "vslcuts 0.1"}});
  std::string png = replaceExtension(a.output, ".png");
  if (!a.noPng) writePngPreview(png, out.color, a.exposure);

  const RenderStats& st = out.stats;
  double mrays = (st.rays.cameraRays + st.rays.bounceRays + st.rays.shadowRays) / std::max(st.seconds, 1e-9) * 1e-6;
  json stats = {{"params", params},
                {"time", {{"load", loadSeconds}, {"render", st.seconds}}},
                {"samples", st.samples},
                {"spp", st.spp},
                {"non_finite_rejected", st.nonFinite},
                {"rays", {{"camera", st.rays.cameraRays}, {"bounce", st.rays.bounceRays},
                          {"shadow", st.rays.shadowRays}, {"mrays_per_second", mrays}}},
                {"scene", {{"triangles", scene->stats.triangles},
                           {"skipped_degenerate", scene->stats.skippedDegenerate},
                           {"skipped_non_finite", scene->stats.skippedNonFinite},
                           {"emissive_triangles", scene->stats.emissiveTriangles},
                           {"punctual_lights", scene->stats.punctualLights}}},
                {"mean_luminance", out.color.meanLuminance()},
                {"warnings", log.warnings},
                {"output", a.output}};
  if (!a.statsFile.empty()) {
    std::ofstream f(a.statsFile);
    if (!f) throw InputError(a.statsFile, "cannot write the stats file");
    f << stats.dump(2) << "\n";
  }
  char line[512];
  std::snprintf(line, sizeof line,
                "vslcuts: %s%s written; %.2f s render, %d spp, %.2f Mrays/s, mean luminance %.4g, "
                "%llu non-finite samples rejected",
                a.output.c_str(), a.noPng ? "" : (" + " + png).c_str(), st.seconds, st.spp, mrays,
                out.color.meanLuminance(), (unsigned long long)st.nonFinite);
  std::fprintf(stderr, "%s\n", line);
  return 0;
}

int runInfo(const std::string& sceneArg) {
  Log log;
  std::unique_ptr<Scene> scene = loadSceneArg(sceneArg, log);
  const Bounds3& b = scene->bounds();
  std::printf("scene      %s\ntriangles  %zu (skipped: %zu degenerate, %zu non-finite)\n", scene->name.c_str(),
              scene->stats.triangles, scene->stats.skippedDegenerate, scene->stats.skippedNonFinite);
  std::printf("materials  %zu\ntextures   %zu\nlights     %zu emissive triangles, %zu punctual; %.4g W total\n",
              scene->materials.size(), scene->textures.size(), scene->stats.emissiveTriangles,
              scene->stats.punctualLights, scene->lights.totalPower());
  std::printf("bounds     [%g %g %g] - [%g %g %g]\ncamera     %s, yfov %.2f deg\n", b.lo.x, b.lo.y, b.lo.z,
              b.hi.x, b.hi.y, b.hi.z, scene->hasCamera ? "from file" : "default framing",
              glm::degrees(scene->camera.yfov));
  std::printf("built-in   ");
  for (const auto& n : builtinSceneNames()) std::printf("%s ", n.c_str());
  std::printf("\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vslcuts: many-light renderer for glossy global illumination (virtual spherical lights, lightcuts)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "vslcuts 0.1.0");

  RenderArgs ra;
  CLI::App* render = app.add_subcommand("render", "Render a glTF scene to EXR (+ PNG preview)");
  render->add_option("scene", ra.scene, "glTF file (.gltf/.glb) or builtin:NAME; default: the built-in Cornell box");
  render->add_option("-o,--output", ra.output, "Output EXR; a tone-mapped PNG is written beside it")->capture_default_str();
  render->add_option("--method", ra.method, "Integrator: pt (reference path tracer)")
      ->capture_default_str()->check(CLI::IsMember({"pt"}));
  render->add_option("--spp", ra.render.spp, "Samples per pixel")->capture_default_str()->check(CLI::Range(1, 1 << 24));
  render->add_option("--time", ra.render.timeBudget, "Time budget in seconds (overrides --spp; renders 1-spp passes)")
      ->check(CLI::Range(0.0, 1e7));
  render->add_option("--width", ra.render.width, "Image width (default: 512 on the long side, camera aspect)")
      ->check(CLI::Range(1, 1 << 15));
  render->add_option("--height", ra.render.height, "Image height")->check(CLI::Range(1, 1 << 15));
  render->add_option("--max-depth", ra.path.maxDepth, "Longest path (pbrt's meaning: 1 = direct only); -1 = unlimited")
      ->capture_default_str()->check(CLI::Range(-1, PathTracer::kMaxBounces));
  render->add_option("--rr-depth", ra.path.rrDepth, "Depth at which Russian roulette starts")->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  // CLI11 2.1 would otherwise read "-1" as 2^64 - 1 without a word.
  CLI::Validator nonNegative(
      [](std::string& v) { return v.rfind('-', 0) == 0 ? std::string("must be >= 0") : std::string(); },
      "NONNEGATIVE");
  render->add_option("--seed", ra.render.seed, "Random seed (same seed, same image for any --threads)")
      ->capture_default_str()->check(nonNegative);
  render->add_option("--threads", ra.render.threads, "Worker threads (0 = all cores)")->capture_default_str()
      ->check(CLI::Range(0, 4096));
  render->add_option("--stats", ra.statsFile, "Write the run's figures as JSON");
  render->add_option("--exposure", ra.exposure, "PNG preview exposure in stops")->capture_default_str();
  render->add_flag("--aovs", ra.render.aovs, "Add albedo, normal and depth layers to the EXR");
  render->add_flag("--no-png", ra.noPng, "Do not write the PNG preview");
  render->add_flag("-q,--quiet", ra.render.quiet, "No progress bar or info lines");

  // `vslcuts --help` shows the render options too, not only the subcommand names.
  app.footer([render] {
    std::string h = render->help("vslcuts");
    while (!h.empty() && h.back() == '\n') h.pop_back();
    return h;
  });

  std::string infoScene;
  CLI::App* info = app.add_subcommand("info", "Print what a scene contains");
  info->add_option("scene", infoScene, "glTF file or builtin:NAME");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (*render) return runRender(ra);
    if (*info) return runInfo(infoScene);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vslcuts: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
