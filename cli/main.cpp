// The vslcuts command: `render` (and `info`). Every failure ends in one line on stderr and a
// non-zero exit.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <map>
#include <iostream>

#include "core/cluster.h"
#include "core/error.h"
#include "image/image.h"
#include "image/metrics.h"
#include "integrator/memory.h"
#include "integrator/methods.h"
#include "integrator/progressive.h"
#include "integrator/render.h"
#include "integrator/run.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"
#include "study/study.h"

using namespace vslcuts;
using json = nlohmann::json;

namespace {

// The MPI job this process is a rank of (null: one process). Until `settled`, an error on one
// rank would leave the others waiting in a collective, so it ends the whole job at once.
Cluster* gCluster = nullptr;
bool gSettled = false;
bool lead() { return !gCluster || gCluster->rank() == 0; }

struct RenderArgs {
  std::string scene, output = "render.exr", statsFile;
  RenderParams render;
  MethodParams m;
  float exposure = 0;
  bool noPng = false;
  bool force = false;
  double maxMemory = 0;  // bytes; 0: what the machine allows
  std::vector<std::string> ignored;  // options the method does not use
  LoadOptions load;
  std::string envFile;
  float envScale = 1, envRotate = 0;
  // Progressive many-light renders: iterations in all (0: one with --spp, as many as --time
  // allows with it), the radius schedule's alpha, a reference for the per-iteration error.
  int iterations = 0;
  double radiusAlpha = kDefaultRadiusAlpha;
  std::string reference;
};

// NaN compares false with both ends of CLI::Range and would pass it: refuse it everywhere.
CLI::Validator finiteValidator() {
  return CLI::Validator(
      [](std::string& v) {
        std::string l;
        for (char c : v) l += char(std::tolower(static_cast<unsigned char>(c)));
        return l.find("nan") != std::string::npos || l.find("inf") != std::string::npos
                   ? std::string("must be a finite number")
                   : std::string();
      },
      "FINITE");
}

// How a scene is loaded (the environment, the default light, file access, the light sampler):
// the same options, and the same meaning, for `render` and `study`.
struct SceneArgs {
  std::vector<float> envColor;
  std::string envFile;
  float envScale = 1, envRotate = 0;
  std::string lightSampler = "auto";
  bool noDefaultLight = false;
  LoadOptions load;
  // The load options these say (reads the environment map).
  LoadOptions resolve() {
    LoadOptions o = load;
    if (envColor.size() == 3) o.envColor = Spectrum(envColor[0], envColor[1], envColor[2]);
    if (!envFile.empty()) o.envMap = EnvironmentMap::load(envFile, envScale, envRotate);
    o.defaultLight = !noDefaultLight;
    o.lightSampler = lightSampler == "tree"    ? LightSamplerKind::Tree
                     : lightSampler == "power" ? LightSamplerKind::Power
                                               : LightSamplerKind::Auto;
    return o;
  }
};

void addSceneOptions(CLI::App* app, SceneArgs& a) {
  const CLI::Validator finiteNumber = finiteValidator();
  app->add_option("--env-color", a.envColor, "A uniform environment of this radiance R,G,B around the scene")
      ->delimiter(',')->expected(3)->check(CLI::Range(0.0f, 1e30f))->check(finiteNumber);
  app->add_option("--env", a.envFile, "An equirectangular environment map (.exr or .hdr), +Y up, -Z at its centre")
      ->check(CLI::ExistingFile);
  app->add_option("--env-scale", a.envScale, "Scale of the --env radiance")->capture_default_str()
      ->check(CLI::Range(0.0f, 1e30f))->check(finiteNumber);
  app->add_option("--env-rotate", a.envRotate, "Rotation of --env about +Y, degrees")->capture_default_str()
      ->check(CLI::Range(-1e6f, 1e6f))->check(finiteNumber);
  app->add_option("--light-sampler", a.lightSampler,
                  "Next-event estimation's light choice: power, tree (a light tree weighing each emitter by its "
                  "bound at the receiver), auto (tree above " + std::to_string(kAutoTreeEmitters) + " emitters)")
      ->capture_default_str()->check(CLI::IsMember({"auto", "power", "tree"}));
  app->add_option("--max-texture-pixels", a.load.maxTexturePixels,
                  "Refuse scene images with more pixels than this (their headers are read before decoding)")
      ->capture_default_str()->check(CLI::Range(uint64_t(1), uint64_t(1) << 40));
  app->add_flag("--allow-outside-paths", a.load.allowOutsidePaths,
                "Let a scene's buffers and images lie outside its folder (refused by default)");
  app->add_flag("--no-default-light", a.noDefaultLight,
                "A scene with no light is an error (default: lit by a uniform white environment, with a warning)");
}

std::string replaceExtension(const std::string& path, const std::string& ext) {
  size_t slash = path.find_last_of('/');
  size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + ext;
  return path.substr(0, dot) + ext;
}

int runRender(const RenderArgs& a) {
  Log log;
  log.quiet = a.render.quiet || !lead();
  log.silent = !lead();
  for (const std::string& w : a.ignored) log.warn("vslcuts: " + w);
  auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<Scene> scene;
  std::string png = replaceExtension(a.output, ".png");
  // Every rank loads the scene; rank 0 alone writes, and checks its outputs before the render,
  // not after it.
  onEveryRank(gCluster, [&] {
    if (lead()) {
      if (!a.noPng && png == a.output)
        throw InputError(a.output, "the output must be the EXR (the PNG preview is written beside it as " +
                                       replaceExtension(a.output, ".exr") + " -> .png); use -o NAME.exr");
      checkWritable(a.output);
      if (!a.noPng) checkWritable(png);
      if (!a.statsFile.empty()) checkWritable(a.statsFile);
      if (!a.render.checkpointPath.empty()) checkWritable(a.render.checkpointPath);
    }
    scene = loadSceneArg(a.scene, log, a.load);
  });
  double loadSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  MethodParams mp = a.m;
  mp.trace.seed = a.render.seed;
  mp.trace.threads = a.render.threads;
  mp.trace.cluster = gCluster;
  RenderParams rp = a.render;
  rp.cluster = gCluster;
  const bool progressive = resolveRun(*scene, mp, rp, a.iterations);  // integrator/run.h
  Image reference;  // rank 0 alone scores the image
  if (!a.reference.empty() && lead()) {
    reference = readExr(a.reference);
    if (reference.width != rp.width || reference.height != rp.height)
      throw InputError(a.reference, "is " + std::to_string(reference.width) + "x" + std::to_string(reference.height) +
                                        " but the render is " + std::to_string(rp.width) + "x" + std::to_string(rp.height));
    if (size_t n = countNonFinite(reference)) throw InputError(a.reference, std::to_string(n) + " NaN/Inf pixels");
  }
  if (!rp.checkpointPath.empty()) {
    json id = toJson(mp);
    if (progressive) id["progressive"] = {{"spp_per_iteration", rp.spp}, {"radius_alpha", a.radiusAlpha}};
    id["env_color"] = {a.load.envColor.x, a.load.envColor.y, a.load.envColor.z};
    id["env"] = a.envFile;
    id["env_scale"] = a.envScale;
    id["env_rotate"] = a.envRotate;
    id["scene"] = scene->name;
    id["seed"] = rp.seed;
    rp.identity = id.dump();
  }
  mp.quiet = rp.quiet || !lead();  // preparation progress bars (MRCS rows) on rank 0 only
  // Refuse what cannot fit before allocating any of it (every rank checks its own machine).
  MemoryEstimate mem;
  onEveryRank(gCluster, [&] { mem = checkRunMemory(*scene, mp, rp, a.maxMemory, "--max-memory", a.force); });
  json prep;
  t0 = std::chrono::steady_clock::now();
  const uint64_t bytes0 = gCluster ? gCluster->bytesSent : 0;
  std::unique_ptr<Integrator> integ;
  std::unique_ptr<ProgressiveSource> source;
  if (progressive)
    source = std::make_unique<ProgressiveSource>(*scene, mp, a.radiusAlpha);
  else
    integ = makeIntegrator(*scene, mp, &prep);
  double prepSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const uint64_t prepBytes = gCluster ? gCluster->bytesSent - bytes0 : 0;
  for (const std::string& w : prepareWarnings(prep)) log.warn(scene->name + ": " + w);
  log.info("vslcuts: " + scene->name + ": " + std::to_string(scene->stats.triangles) + " triangles, " +
           std::to_string(scene->lights.count()) + " lights; " + std::to_string(rp.width) + "x" +
           std::to_string(rp.height) + ", method " + mp.method +
           (prep.contains("lights") ? ", " + std::to_string(prep["lights"].get<size_t>()) + " virtual lights" : "") +
           (progressive ? ", progressive: " +
                              (rp.iterations > 0 ? std::to_string(rp.iterations) + " iterations" : std::string("iterations")) +
                              " of " + std::to_string(mp.trace.count) + " new lights and " + std::to_string(rp.spp) + " spp" +
                              (rp.timeBudget > 0 ? " for " + std::to_string(int(std::lround(rp.timeBudget))) + " s" : "")
                        : "") +
           (gCluster ? ", " + std::to_string(gCluster->size()) + " MPI ranks" : ""));
  if (reference.width > 0)
    rp.onIteration = [&](const Image& mean, IterationRecord& rec) {
      ImageMetrics m = compareImages(mean, reference);
      rec.relMse = m.relMse;
      rec.meanRatio = m.meanRatio;
    };
  RenderOutput out = progressive ? renderIterations(*scene, *source, rp) : render(*scene, *integ, rp);
  if (progressive) {
    prep = source->lastPrepare();
    for (const std::string& w : prepareWarnings(prep)) log.warn(scene->name + ": " + w);
  }
  const Integrator& used = progressive ? *source->current() : *integ;
  log.info("vslcuts: " + planLine(planJson(*scene, prep)));
  // Every rank's preparation figures to rank 0 (the last collective: afterwards only rank 0
  // works, and an error there ends it alone).
  json mpi;
  if (gCluster) {
    Packer mine;
    mine.put(loadSeconds), mine.put(prepSeconds), mine.put(prepBytes);
    std::vector<std::string> all = gCluster->allgather(mine.bytes);
    gSettled = true;
    if (!lead()) return 0;
    mpi = {{"ranks", gCluster->size()}, {"per_rank", json::array()}};
    uint64_t tiles = 0, bytes = 0;
    for (int r = 0; r < gCluster->size(); ++r) {
      Unpacker in(all[size_t(r)]);
      double load = in.get<double>(), prepare = in.get<double>();
      uint64_t pb = in.get<uint64_t>();
      const RankStats& rs = out.stats.ranks.at(size_t(r));
      tiles += rs.tiles;
      bytes += pb + rs.bytesSent;
      mpi["per_rank"].push_back({{"rank", r}, {"threads", rs.threads}, {"tiles", rs.tiles},
                                 {"time_load", load}, {"time_prepare", prepare}, {"time_render_busy", rs.busySeconds},
                                 {"bytes_sent_prepare", pb}, {"bytes_sent_render", rs.bytesSent}});
    }
    mpi["tiles"] = tiles;
    mpi["bytes_sent"] = bytes;
    mpi["bytes_sent_per_rank"] = double(bytes) / gCluster->size();
  }
  if (out.stats.resumedSpp > 0) {
    log.info("vslcuts: resumed from " + rp.checkpointPath + " at " + std::to_string(out.stats.resumedSpp) + " spp");
    // Samples are evaluated in aligned groups (one cut per group): a first part that ended inside
    // a group split it, so the sum differs (in rounding, not in expectation) from one render.
    if (out.stats.resumedSpp % used.sampleGroup() != 0 && lead())
      log.warn("vslcuts: the checkpoint ended inside a sample group of " + std::to_string(used.sampleGroup()) +
               " (--cut-group); the result is not bit-identical to one uninterrupted render");
  }

  json params = runParams(*scene, mp, rp, out, progressive, a.radiusAlpha);
  if (scene->lights.envMap) {
    params["env"] = a.envFile;
    params["env_scale"] = a.envScale;
    params["env_rotate"] = a.envRotate;
  } else if (scene->lights.hasEnv()) {
    params["env_color"] = {scene->lights.envL.x, scene->lights.envL.y, scene->lights.envL.z};
  }
  std::vector<ExrLayer> layers = {{"", {"R", "G", "B"}, &out.color}};
  if (rp.aovs) {
    layers.push_back({"albedo", {"R", "G", "B"}, &out.albedo});
    layers.push_back({"normal", {"X", "Y", "Z"}, &out.normal});
    layers.push_back({"depth", {"Z"}, &out.depth});
    for (size_t e = 0; e < out.extra.size(); ++e) layers.push_back({out.extraNames[e], {"Y"}, &out.extra[e]});
  }
  writeExr(a.output, layers, {{"vslcuts/params", params.dump()}, {"software", "vslcuts 0.1"}});
  if (!a.noPng) writePngPreview(png, out.color, a.exposure);

  const RenderStats& st = out.stats;
  double mrays = (st.rays.cameraRays + st.rays.bounceRays + st.rays.shadowRays) / std::max(st.seconds, 1e-9) * 1e-6;
  if (!a.statsFile.empty()) {
    RunRecord rec;
    rec.scene = scene.get();
    rec.integrator = &used;
    rec.params = params;
    rec.prepare = prep;
    rec.output = &out;
    rec.loadSeconds = loadSeconds;
    rec.prepareSeconds = prepSeconds;
    rec.warnings = log.warnings;
    rec.outputPath = a.output;
    rec.full = true;
    json j = runJson(rec);
    if (!mpi.is_null()) j["mpi"] = mpi;
    j["memory"]["estimate"] = mem.total();
    j["memory"]["estimate_image"] = mem.image;
    j["memory"]["estimate_bytes_per_light"] = mem.bytesPerLight;
    if (reference.width > 0) {
      ImageMetrics m = compareImages(out.color, reference);
      j["error"] = {{"reference", a.reference}, {"relmse", m.relMse}, {"rmse", m.rmse}, {"mare", m.mare},
                    {"ssim", m.ssim}, {"mean_luminance_ratio", m.meanRatio}};
    }
    std::ofstream f(a.statsFile);
    if (!f) throw InputError(a.statsFile, "cannot write the stats file");
    f << j.dump(2) << "\n";
  }
  char line[512];
  std::snprintf(line, sizeof line,
                "vslcuts: %s%s written; %.2f s render, %d spp, %.2f Mrays/s, mean luminance %.4g, "
                "%llu non-finite samples rejected",
                a.output.c_str(), a.noPng ? "" : (" + " + png).c_str(), st.seconds, st.spp, mrays,
                out.color.meanLuminance(), (unsigned long long)st.nonFinite);
  std::fprintf(stderr, "%s\n", line);
  if (out.stats.interrupted) {
    std::fprintf(stderr, "vslcuts: interrupted; the image so far (%d spp) was written%s\n", st.spp,
                 rp.checkpointPath.empty() ? "" : (", checkpoint " + rp.checkpointPath).c_str());
    return 130;
  }
  return 0;
}

struct CompareArgs {
  std::string test, ref, errorMap, signedMap;
  bool json = false;
  double maxError = 1.0;
};

int runCompare(const CompareArgs& a) {
  Image t = readExr(a.test), r = readExr(a.ref);
  if (t.width != r.width || t.height != r.height)
    throw InputError(a.test, "is " + std::to_string(t.width) + "x" + std::to_string(t.height) + " but " + a.ref +
                                 " is " + std::to_string(r.width) + "x" + std::to_string(r.height));
  if (size_t n = countNonFinite(r)) throw InputError(a.ref, std::to_string(n) + " NaN/Inf pixels in the reference");
  size_t badTest = countNonFinite(t);
  ImageMetrics m = compareImages(t, r);
  if (!a.errorMap.empty()) writePngPreview(a.errorMap, errorMap(t, r, a.maxError));
  if (!a.signedMap.empty()) writePngPreview(a.signedMap, signedErrorMap(t, r, a.maxError));
  if (a.json) {
    json j = {{"test", a.test}, {"reference", a.ref}, {"width", t.width}, {"height", t.height},
              {"rmse", m.rmse}, {"relmse", m.relMse}, {"mare", m.mare}, {"ssim", m.ssim},
              {"mean_luminance_ratio", m.meanRatio}, {"test_non_finite_pixels", badTest}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("test       %s\nreference  %s (%dx%d)\n", a.test.c_str(), a.ref.c_str(), r.width, r.height);
    std::printf("RMSE       %.6g\nrelMSE     %.6g\nMARE       %.6g\nSSIM       %.6f\nmean ratio %.6f\n", m.rmse,
                m.relMse, m.mare, m.ssim, m.meanRatio);
    if (badTest) std::printf("warning: %zu NaN/Inf pixels in the test image\n", badTest);
  }
  return 0;
}

int runInfo(const std::string& sceneArg) {
  Log log;
  LoadOptions lo;
  lo.defaultLight = true;
  std::unique_ptr<Scene> scene = loadSceneArg(sceneArg, log, lo);
  const Box3& b = scene->bounds();
  std::printf("scene      %s\ntriangles  %zu (skipped: %zu degenerate, %zu non-finite)\n", scene->name.c_str(),
              scene->stats.triangles, scene->stats.skippedDegenerate, scene->stats.skippedNonFinite);
  size_t texBytes = 0;
  for (const Texture& t : scene->textures) texBytes += t.bytes();
  std::printf("materials  %zu\ntextures   %zu (%.1f MB)\nlights     %zu emissive triangles, %zu punctual; %.4g W total\n",
              scene->materials.size(), scene->textures.size(), double(texBytes) * 1e-6, scene->stats.emissiveTriangles,
              scene->stats.punctualLights, scene->lights.totalPower());
  const LightSet& ls = scene->lights;
  std::printf("sampler    %s (%s)", ls.useTree ? "tree" : "power", ls.samplerReason.c_str());
  if (ls.useTree)
    std::printf(": %zu nodes, depth %d, %.1f bytes per emitter, built in %.3f s", ls.tree.nodeCount(), ls.tree.depth(),
                double(ls.tree.bytes()) / double(std::max<size_t>(1, ls.tree.lightCount())), ls.treeSeconds);
  std::printf("\n");
  std::printf("bounds     [%g %g %g] - [%g %g %g]\ncamera     %s, yfov %.2f deg\n", b.lo.x, b.lo.y, b.lo.z,
              b.hi.x, b.hi.y, b.hi.z, scene->hasCamera ? "from file" : "default framing",
              glm::degrees(scene->camera.yfov));
  // The run plan (run_report.h): the scene's stages once, then each method's own, prepared with a
  // small light set (the k-NN, tree and clustering decisions do not depend on the count).
  const json scenePlan = planJson(*scene, json());
  std::printf("plan       %s\n", planLine(scenePlan).substr(6).c_str());
  for (const MethodInfo& m : methods()) {
    if (!m.kind) continue;
    MethodParams mp;
    mp.method = m.name;
    mp.trace.count = 1000;
    json prep;
    try {
      makeIntegrator(*scene, mp, &prep);
    } catch (const Error& e) {
      std::printf("  %-9s cannot prepare: %s\n", m.name.c_str(), e.what());
      continue;
    }
    json own = json::array();
    for (const json& st : planJson(*scene, prep)) {
      bool sceneStage = false;
      for (const json& s0 : scenePlan) sceneStage = sceneStage || s0["stage"] == st["stage"];
      if (!sceneStage) own.push_back(st);
    }
    std::printf("  %-9s %s\n", m.name.c_str(), planLine(own).substr(6).c_str());
  }
  std::printf("           (the methods' stages with 1,000 lights; --stats of a render holds its own plan with reasons)\n");
  std::printf("built-in   ");
  for (const auto& n : builtinSceneNames()) std::printf("%s ", n.c_str());
  std::printf("\n");
  return 0;
}

}  // namespace

extern "C" void onInterrupt(int sig) {
  requestInterrupt();
  std::signal(sig, SIG_DFL);  // a second Ctrl-C stops at once
}

int runMain(int argc, char** argv);

int main(int argc, char** argv) {
  interruptFlag();  // the flag exists before the handler can touch it (a static initialised in a handler is not signal-safe)
  std::signal(SIGINT, onInterrupt);
  gCluster = startCluster(&argc, &argv);
  // mpirun passes Ctrl-C on to the ranks as SIGTERM: the same as Ctrl-C.
  if (gCluster) std::signal(SIGTERM, onInterrupt);
  int code = runMain(argc, argv);
  finalizeCluster();
  return code;
}

int runMain(int argc, char** argv) {
  CLI::App app{"vslcuts: many-light renderer for glossy global illumination (virtual spherical lights, lightcuts)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "vslcuts 0.1.0");

  const CLI::Validator finiteNumber = finiteValidator();
  RenderArgs ra;
  double mpiTimeout = 600;
  CLI::App* render = app.add_subcommand("render", "Render a glTF scene to EXR (+ PNG preview)");
  render->add_option("scene", ra.scene, "glTF file (.gltf/.glb) or builtin:NAME; default: the built-in Cornell box");
  render->add_option("-o,--output", ra.output, "Output EXR; a tone-mapped PNG is written beside it")->capture_default_str();
  ra.render.spp = 0;
  std::string methodHelp = "Integrator:";
  for (const MethodInfo& m : methods()) methodHelp += "\n  " + m.name + ": " + m.help;
  render->add_option("--method", ra.m.method, methodHelp)
      ->capture_default_str()->check(CLI::IsMember(methodNames()));
  render->add_option("--spp", ra.render.spp, "Samples per pixel, of each iteration when progressive (default: 16 for pt, 4 for vpl/vsl)")
      ->check(CLI::Range(1, 1 << 24));
  render->add_option("--time", ra.render.timeBudget, "Time budget in seconds: the path tracer (and --iterations 1) renders 1-spp passes until it is spent; the "
                     "many-light methods render progressive iterations of --spp samples, each with new lights")
      ->check(CLI::Range(0.0, 1e7))->check(finiteNumber);
  render->add_option("--width", ra.render.width, "Image width (default: 512 on the long side, camera aspect)")
      ->check(CLI::Range(1, 1 << 15));
  render->add_option("--height", ra.render.height, "Image height")->check(CLI::Range(1, 1 << 15));
  render->add_option("--max-depth", ra.m.path.maxDepth, "Longest path (pbrt's meaning: 1 = direct only); -1 = unlimited")
      ->capture_default_str()->check(CLI::Range(-1, PathTracer::kMaxBounces));
  render->add_option("--rr-depth", ra.m.path.rrDepth, "Depth at which Russian roulette starts")->capture_default_str()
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
  render->add_option("--iterations", ra.iterations,
                     "vpl/vsl: progressive rendering: this many iterations of --spp samples, each with a new set of "
                     "--lights lights, radii shrunk and the clamp raised by the --radius-alpha schedule; the image "
                     "is their mean (0: 1 with --spp, as many as --time allows with --time; 1: one light set)")
      ->capture_default_str()->check(CLI::Range(0, 1 << 20));
  render->add_option("--radius-alpha", ra.radiusAlpha,
                     "vpl/vsl progressive: iteration j's VSL radii times s_j and VPL clamp over s_j^2, with s_j^2 = "
                     "prod_{k=2..j} (k - 1 + alpha) / k (progressive photon mapping's schedule)")
      ->capture_default_str()->check(CLI::Range(1e-3, 0.999))->check(finiteNumber);
  render->add_option("--reference", ra.reference,
                     "A reference EXR of the same size: --stats records the error of the result and, when "
                     "progressive, of the mean after each iteration (one run, a whole error-against-time curve)")
      ->check(CLI::ExistingFile);
  // The methods' own options, from the registry rows that declare them (integrator/method_option.h).
  std::map<std::string, std::string> methodValues;
  std::map<std::string, bool> methodFlags;
  for (const MethodOption* o : methodOptions()) {
    if (o->type == OptionType::Flag) {
      render->add_flag(o->name, methodFlags[o->name], o->help);
      continue;
    }
    render->add_option(o->name, methodValues[o->name], o->help)
        ->default_str(o->get(ra.m))
        ->type_name(o->typeText())
        ->check(CLI::Validator([o](std::string& v) { return o->check(v); }, ""));
  }
  SceneArgs renderScene;
  addSceneOptions(render, renderScene);
  render->add_option("--exposure", ra.exposure, "PNG preview exposure in stops")->capture_default_str()
      ->check(finiteNumber)->check(CLI::Range(-100.0f, 100.0f));
  render->add_flag("--aovs", ra.render.aovs, "Add albedo, normal and depth layers to the EXR (and cutsize for the cut methods)");
  render->add_flag("--no-png", ra.noPng, "Do not write the PNG preview");
  render->add_option("--max-memory", ra.maxMemory,
                     "Refuse runs whose memory estimate exceeds this many bytes (0: the machine's memory, cgroup "
                     "limit or ulimit -v)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e18))->check(finiteNumber);
  render->add_flag("--force", ra.force, "Render even when the memory estimate exceeds what this machine (or cgroup, "
                                        "or ulimit -v) allows");
  render->add_flag("-q,--quiet", ra.render.quiet, "No progress bar or info lines");
  render->add_option("--checkpoint", ra.render.checkpointPath,
                     "Save the running sums here (every --checkpoint-interval s, at the end, on Ctrl-C)");
  render->add_option("--checkpoint-interval", ra.render.checkpointSeconds, "Seconds between checkpoints")
      ->capture_default_str()->check(CLI::Range(0.0, 1e7))->check(finiteNumber);
  render->add_option("--mpi-timeout", mpiTimeout,
                     "Under MPI: seconds a rank waits for another before it ends the job as hung")
      ->capture_default_str()->check(CLI::Range(1.0, 1e7))->check(finiteNumber);
  render->add_flag("--resume", ra.render.resume,
                   "Continue from --checkpoint if it exists (same scene, method and parameters; --spp is the new "
                   "total, --time the additional time)");

  // `vslcuts --help` shows the render options too, not only the subcommand names.
  app.footer([render] {
    std::string h = render->help("vslcuts");
    while (!h.empty() && h.back() == '\n') h.pop_back();
    return h;
  });

  CompareArgs ca;
  CLI::App* compare = app.add_subcommand("compare", "Error metrics of a test EXR against a reference EXR");
  compare->add_option("test", ca.test, "Test image (EXR)")->required();
  compare->add_option("reference", ca.ref, "Reference image (EXR)")->required();
  compare->add_flag("--json", ca.json, "Print the metrics as JSON");
  compare->add_option("--error-map", ca.errorMap, "Write a false-colour map of |t - r| / (r + 0.01) (PNG)");
  compare->add_option("--signed-map", ca.signedMap,
                      "Write a map of (t - r) / (r + 0.01): red where the test is brighter, blue where darker, white where equal (PNG)");
  compare->add_option("--max-error", ca.maxError, "Relative error at the top of the error maps' colour scales")
      ->capture_default_str()->check(CLI::Range(1e-6, 1e6))->check(finiteNumber);

  StudyParams sp;
  CLI::App* study = app.add_subcommand("study", "Run a grid of methods and budgets against a reference: CSV, JSON, plots, HTML report");
  study->add_option("scene", sp.scene, "glTF file or builtin:NAME (not with --merge)");
  study->add_option("--reference", sp.reference, "Reference EXR (path tracer; with --merge: default the shards' own)");
  study->add_option("--make-reference", sp.makeReference, "Render the reference for this many seconds if it is missing")
      ->check(CLI::Range(0.0, 1e7))->check(finiteNumber);
  study->add_option("--width", sp.width, "Width of a reference made here")->capture_default_str()->check(CLI::Range(1, 1 << 15));
  study->add_option("--height", sp.height, "Height of a reference made here")->capture_default_str()->check(CLI::Range(1, 1 << 15));
  study->add_option("--out", sp.outDir, "Output folder")->capture_default_str();
  study->add_option("--methods", sp.methods, "Methods, comma-separated")->delimiter(',')->capture_default_str()
      ->check(CLI::IsMember(methodNames()));
  study->add_option("--pt-times", sp.ptTimes, "Time budgets of the path tracer (s)")->delimiter(',')->capture_default_str()
      ->check(finiteNumber)->check(CLI::Range(1e-3, 1e7));
  study->add_option("--lights", sp.lights, "Light counts of the many-light methods")->delimiter(',')->capture_default_str()
      ->check(CLI::Range(size_t(1), size_t(1) << 30));
  // The methods' options, from their registry rows: a swept one takes a list (a run per value),
  // any other one value for every run whose method uses it. --cut-errors, --mrcs-rows and
  // --mrcs-clusters are the sweeps' older names.
  const std::map<std::string, std::string> olderNames = {
      {"--cut-error", "--cut-errors"}, {"--rows", "--mrcs-rows"}, {"--clusters", "--mrcs-clusters"}};
  std::map<std::string, std::vector<std::string>> studySweeps;
  std::map<std::string, std::string> studyValues;
  std::map<std::string, bool> studyFlags;
  for (const MethodOption* o : methodOptions()) {
    if (o->name == "--lights") continue;  // the study's own list, below
    auto older = olderNames.find(o->name);
    const std::string names = o->name + (older != olderNames.end() ? "," + older->second : "");
    auto valid = CLI::Validator([o](std::string& v) { return o->check(v); }, "");
    if (!o->sweep.empty()) {
      std::string values;
      for (const std::string& v : o->sweep) values += (values.empty() ? "" : ",") + v;
      study->add_option(names, studySweeps[o->name], o->help + " (a list: a run for each)")
          ->delimiter(',')->default_str(values)->type_name(o->typeText().empty() ? "BOOLEAN" : o->typeText())
          ->check(valid);
    } else if (o->type == OptionType::Flag) {
      study->add_flag(names, studyFlags[o->name], o->help);
    } else {
      study->add_option(names, studyValues[o->name], o->help)->default_str(o->get(MethodParams{}))
          ->type_name(o->typeText())->check(valid);
    }
  }
  study->add_option("--spp", sp.spps, "Samples per pixel of the many-light methods (a list)")->delimiter(',')
      ->capture_default_str()->check(CLI::Range(1, 1 << 20));
  study->add_option("--max-pairs", sp.maxPairs, "Skip brute-force runs above this many light-pixel pairs")->capture_default_str();
  study->add_option("--seed", sp.seed, "Random seed")->capture_default_str();
  study->add_option("--threads", sp.threads, "Worker threads (0 = all cores)")->capture_default_str()->check(CLI::Range(0, 4096));
  study->add_flag("-q,--quiet", sp.quiet, "No progress bars or info lines");
  study->add_option("--progressive-time", sp.progressiveTime,
                    "Also render every many-light configuration progressively for this many seconds (new lights "
                    "each iteration; one run gives a curve of error against time; 0: none)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e7))->check(finiteNumber);
  study->add_option("--radius-alpha", sp.radiusAlpha, "Progressive runs: the radius schedule's alpha (as for render)")
      ->capture_default_str()->check(CLI::Range(1e-3, 0.999))->check(finiteNumber);
  SceneArgs studyScene;
  addSceneOptions(study, studyScene);
  std::string shard;
  study->add_option("--shard", shard,
                    "K/N: run only every N-th run of the grid from the K-th (job arrays without MPI); writes "
                    "OUT/shard-K-of-N.json and OUT/runs/ for --merge");
  std::vector<std::string> mergeDirs;
  study->add_option("--merge", mergeDirs, "Merge the shards written into these folders into one study in --out (no runs)")
      ->check(CLI::ExistingDirectory);
  study->add_option("--mpi-timeout", mpiTimeout, "Under MPI: seconds a rank waits for another before it ends the job as hung")
      ->capture_default_str()->check(CLI::Range(1.0, 1e7))->check(finiteNumber);

  std::string infoScene;
  CLI::App* info = app.add_subcommand("info", "Print what a scene contains");
  info->add_option("scene", infoScene, "glTF file or builtin:NAME");
  bool infoMethods = false;
  info->add_flag("--methods", infoMethods, "Print the methods (name, light kind, gatherer, default spp, help, options) as JSON");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (!lead()) return e.get_exit_code();  // every rank parses alike: rank 0 alone says so
    return app.exit(e);
  }
  if (gCluster) gCluster->timeoutSeconds = mpiTimeout;
  try {
    if (*render) {
      ra.load = renderScene.resolve();
      ra.envFile = renderScene.envFile, ra.envScale = renderScene.envScale, ra.envRotate = renderScene.envRotate;
      // The methods' options given, set through their rows; those the chosen method does not use
      // are named rather than ignored silently.
      const MethodInfo& info = methodInfo(ra.m.method);
      for (const MethodOption* o : methodOptions()) {
        if (render->count(o->name) == 0) continue;
        o->parse(ra.m, o->type == OptionType::Flag ? (methodFlags[o->name] ? "true" : "false") : methodValues[o->name]);
        if (!info.usesOption(o->name)) ra.ignored.push_back(o->name + " has no effect with --method " + ra.m.method);
      }
      for (const char* o : {"--iterations", "--radius-alpha"})
        if (render->count(o) > 0 && !info.kind) ra.ignored.push_back(std::string(o) + " has no effect with --method " + ra.m.method);
      return runRender(ra);
    }
    if (gCluster && !lead() && (*info || *compare)) return 0;  // one answer, from rank 0
    if (*info && infoMethods) {
      std::printf("%s\n", methodsJson().dump(2).c_str());
      return 0;
    }
    if (*info) return runInfo(infoScene);
    if (*compare) return runCompare(ca);
    if (*study) {
      sp.load = studyScene.resolve();
      for (const MethodOption* o : methodOptions()) {
        if (o->name == "--lights" || study->count(o->name) == 0) continue;
        if (!o->sweep.empty())
          sp.sweeps[o->name] = studySweeps[o->name];
        else
          sp.options[o->name] = o->type == OptionType::Flag ? (studyFlags[o->name] ? "true" : "false") : studyValues[o->name];
      }
      Log log;
      log.quiet = sp.quiet || !lead();
      log.silent = !lead();
      if (!shard.empty()) {
        int k = 0, n = 0;
        char rest = 0;
        if (std::sscanf(shard.c_str(), "%d/%d%c", &k, &n, &rest) != 2 || n < 1 || k < 1 || k > n)
          throw InputError("--shard", "'" + shard + "' is not K/N with 1 <= K <= N");
        sp.shard = k, sp.shards = n;
      }
      if (!mergeDirs.empty()) {
        if (!shard.empty()) throw InputError("--merge", "merges shards; it runs none itself (drop --shard)");
        if (gCluster && !lead()) return 0;
        StudyResult r = mergeStudies(sp, mergeDirs, log);
        std::fprintf(stderr, "vslcuts: %zu runs merged into %s\n", r.runs.size(), sp.outDir.c_str());
        return 0;
      }
      if (sp.scene.empty()) throw InputError("study", "needs a scene (or --merge DIR...)");
      if (sp.reference.empty()) throw InputError("study", "needs --reference EXR");
      sp.cluster = gCluster;
      StudyResult r = runStudy(sp, log);
      gSettled = true;
      if (!lead()) return 0;
      if (sp.shards > 0) {
        std::fprintf(stderr, "vslcuts: shard %d/%d: %zu runs written to %s\n", sp.shard, sp.shards, r.runs.size(),
                     sp.outDir.c_str());
        return 0;
      }
      std::fprintf(stderr, "vslcuts: study of %zu runs written to %s (study.csv, study.json, relmse_vs_time.svg/.png, index.html)\n",
                   r.runs.size(), sp.outDir.c_str());
      for (const auto& [t, m] : r.bestAtTime) std::fprintf(stderr, "  at %8.3g s lowest relMSE: %s\n", t, m.c_str());
      for (const StudyRun& run : r.runs)
        if (std::isfinite(run.ptSecondsAtEqualError))
          std::fprintf(stderr, "  %s: relMSE %.4g in %.3g s; the path tracer needs %.4g s for it%s: %.3gx\n",
                       run.name.c_str(), run.metrics.relMse, run.seconds, run.ptSecondsAtEqualError,
                       run.ptExtrapolated ? " (1/t extrapolated)" : "", run.speedupVsPt());
      return 0;
    }
  } catch (const AgreedError& e) {
    if (lead()) std::fprintf(stderr, "vslcuts: error: %s\n", e.what());
    return 1;
  } catch (const Interrupted& e) {
    if (gCluster && !gSettled) gCluster->abort(std::string(e.what()) + "; nothing was written", 130);
    std::fprintf(stderr, "vslcuts: %s; nothing was written\n", e.what());
    return 130;
  } catch (const std::bad_alloc&) {
    std::string source;
    std::string msg = "out of memory: the run needs more than the " + formatBytes(double(availableMemory(&source))) +
                      " this process may use (" + source + "); use fewer --lights or a smaller image";
    if (gCluster && !gSettled) gCluster->abort(msg, 1);
    std::fprintf(stderr, "vslcuts: error: %s\n", msg.c_str());
    return 1;
  } catch (const std::exception& e) {
    if (gCluster && !gSettled) gCluster->abort(e.what(), 1);
    std::fprintf(stderr, "vslcuts: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
