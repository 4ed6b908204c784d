// The vslcuts command `render`: a scene to an EXR (and PNG preview), with --stats, checkpoints and MPI ranks.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "core/error.h"
#include "image/image.h"
#include "image/metrics.h"
#include "integrator/memory.h"
#include "integrator/run.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"

namespace vslcuts::cli {

using json = nlohmann::json;

namespace {

std::string replaceExtension(const std::string& path, const std::string& ext) {
  size_t slash = path.find_last_of('/');
  size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + ext;
  return path.substr(0, dot) + ext;
}

}  // namespace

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
  onEveryRank(gProcesses, [&] {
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
  RenderParams rp = a.render;
  rp.processes = gProcesses;
  const bool progressive = resolveRun(*scene, mp, rp, a.iterations);  // integrator/run.h
  Image reference;                                                    // rank 0 alone scores the image
  if (!a.reference.empty() && lead()) {
    reference = readExr(a.reference);
    if (reference.width != rp.width || reference.height != rp.height)
      throw InputError(a.reference, "is " + std::to_string(reference.width) + "x" + std::to_string(reference.height) +
                                        " but the render is " + std::to_string(rp.width) + "x" +
                                        std::to_string(rp.height));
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
    id["sampler"] = samplerName(rp.sampler);
    id["light_sampler"] = lightSamplerName(scene->lights.samplerChoice);
    id["solid_angle_min"] = scene->lights.solidAngleMin;
    rp.identity = id.dump();
  }
  // Refuse what cannot fit before allocating any of it (every rank checks its own machine).
  MemoryEstimate mem;
  onEveryRank(gProcesses, [&] { mem = checkRunMemory(*scene, mp, rp, a.maxMemory, "--max-memory", a.force); });
  const uint64_t bytes0 = gProcesses ? gProcesses->bytesSent : 0;
  uint64_t prepBytes = 0;
  rp.onIteration = scoreIterations(reference.width > 0 ? &reference : nullptr);  // integrator/run.h
  RunOutcome run = prepareAndRender(*scene, mp, rp, progressive, a.radiusAlpha, [&](const json& prep) {
    prepBytes = gProcesses ? gProcesses->bytesSent - bytes0 : 0;
    for (const std::string& w : prepareWarnings(prep)) log.warn(scene->name + ": " + w);
    log.info(
        "vslcuts: " + scene->name + ": " + std::to_string(scene->stats.triangles) + " triangles, " +
        std::to_string(scene->lights.count()) + " lights; " + std::to_string(rp.width) + "x" +
        std::to_string(rp.height) + ", method " + mp.method +
        (prep.contains("lights") ? ", " + std::to_string(prep["lights"].get<size_t>()) + " virtual lights" : "") +
        (progressive
             ? ", progressive: " +
                   (rp.iterations > 0 ? std::to_string(rp.iterations) + " iterations" : std::string("iterations")) +
                   " of " + std::to_string(mp.trace.count) + " new lights and " + std::to_string(rp.spp) + " spp" +
                   (rp.timeBudget > 0 ? " for " + std::to_string(int(std::lround(rp.timeBudget))) + " s" : "")
             : "") +
        (gProcesses ? ", " + std::to_string(gProcesses->size()) + " MPI ranks" : ""));
  });
  const double prepSeconds = run.prepareSeconds;
  RenderOutput& out = run.out;
  json& prep = run.prepare;
  if (progressive)
    for (const std::string& w : prepareWarnings(prep)) log.warn(scene->name + ": " + w);
  const Integrator& used = *run.used;
  if (prep.contains("auto") && prep["auto"].contains("summary"))
    log.info("vslcuts: auto: " + prep["auto"]["summary"].get<std::string>());
  log.info("vslcuts: " + planLine(planJson(*scene, prep)));
  // Every rank's preparation figures to rank 0 (the last collective: afterwards only rank 0
  // works, and an error there ends it alone).
  json mpi;
  if (gProcesses) {
    Packer mine;
    mine.put(loadSeconds), mine.put(prepSeconds), mine.put(prepBytes);
    std::vector<std::string> all = gProcesses->allgather(mine.bytes);
    gSettled = true;
    if (!lead()) return 0;
    mpi = {{"ranks", gProcesses->size()}, {"per_rank", json::array()}};
    uint64_t tiles = 0, bytes = 0;
    for (int r = 0; r < gProcesses->size(); ++r) {
      Unpacker in(all[size_t(r)]);
      double load = in.get<double>(), prepare = in.get<double>();
      uint64_t pb = in.get<uint64_t>();
      const RankStats& rs = out.stats.ranks.at(size_t(r));
      tiles += rs.tiles;
      bytes += pb + rs.bytesSent;
      mpi["per_rank"].push_back({{"rank", r},
                                 {"threads", rs.threads},
                                 {"tiles", rs.tiles},
                                 {"time_load", load},
                                 {"time_prepare", prepare},
                                 {"time_render_busy", rs.busySeconds},
                                 {"bytes_sent_prepare", pb},
                                 {"bytes_sent_render", rs.bytesSent}});
    }
    mpi["tiles"] = tiles;
    mpi["bytes_sent"] = bytes;
    mpi["bytes_sent_per_rank"] = double(bytes) / gProcesses->size();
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
    RunRecord rec = runRecord(*scene, run, params);  // integrator/run.h
    rec.loadSeconds = loadSeconds;
    rec.warnings = log.warnings;
    rec.outputPath = a.output;
    rec.full = true;
    rec.memory = &mem;
    json j = runJson(rec);
    if (!mpi.is_null()) j["mpi"] = mpi;
    if (reference.width > 0) {
      ImageMetrics m = compareImages(out.color, reference);
      j["error"] = {{"reference", a.reference}, {"relmse", m.relMse}, {"rmse", m.rmse},
                    {"mare", m.mare},           {"ssim", m.ssim},     {"mean_luminance_ratio", m.meanRatio}};
    }
    std::ofstream f(a.statsFile);
    if (!f) throw InputError(a.statsFile, "cannot write the stats file");
    f << j.dump(2) << "\n";
  }
  char line[640];
  // What the run did: a progressive run's iterations and light sets beside the samples.
  std::string did = std::to_string(st.spp) + " spp";
  if (progressive && !out.stats.iterations.empty())
    did += " (" + std::to_string(out.stats.iterations.size()) + " iterations of " + std::to_string(mp.trace.count) +
           " new lights)";
  std::snprintf(line, sizeof line,
                "vslcuts: %s%s written; %.2f s render, %s, %.2f Mrays/s, mean luminance %.4g, "
                "%llu non-finite samples rejected",
                a.output.c_str(), a.noPng ? "" : (" + " + png).c_str(), st.seconds, did.c_str(), mrays,
                out.color.meanLuminance(), (unsigned long long)st.nonFinite);
  std::fprintf(stderr, "%s\n", line);
  if (out.stats.interrupted) {
    std::fprintf(stderr, "vslcuts: interrupted; the image so far (%d spp) was written%s\n", st.spp,
                 rp.checkpointPath.empty() ? "" : (", checkpoint " + rp.checkpointPath).c_str());
    return 130;
  }
  return 0;
}

}  // namespace vslcuts::cli
