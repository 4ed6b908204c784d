#include "integrator/run.h"

#include "core/error.h"
#include "core/process_group.h"
#include "image/metrics.h"

namespace vslcuts {

bool isProgressiveRun(const std::string& method, int iterations, double timeBudget) {
  return methodInfo(method).kind && (iterations > 1 || (iterations == 0 && timeBudget > 0));
}

bool resolveRun(const Scene& scene, MethodParams& mp, RenderParams& rp, int iterations) {
  if (rp.width > 0 && rp.height > 0) mp.viewAspect = float(rp.width) / float(rp.height);
  if (rp.spp <= 0) rp.spp = defaultSpp(mp.method);
  resolveResolution(scene, rp);
  const bool progressive = isProgressiveRun(mp.method, iterations, rp.timeBudget);
  rp.iterations = iterations;
  setProgressive(mp, progressive);
  mp.width = rp.width;
  mp.height = rp.height;
  mp.trace.seed = rp.seed;
  mp.trace.threads = rp.threads;
  mp.trace.processes = rp.processes;
  // Preparation progress bars (MRCS rows) on rank 0 only.
  mp.quiet = rp.quiet || (rp.processes && rp.processes->rank() != 0);
  mp.budgetIterations = progressive ? iterations : 1;
  mp.budgetSeconds = rp.timeBudget;
  mp.iterationSpp = rp.spp;
  return progressive;
}

MemoryEstimate checkRunMemory(const Scene& scene, const MethodParams& mp, const RenderParams& rp, double limitBytes,
                              const std::string& limitName, bool force) {
  const size_t extra = directPlan(scene, mp).lights();  // emitters in the tree (--direct cut)
  MemoryEstimate mem = estimateMemory(mp, rp.width, rp.height, rp.aovs, extra);
  std::string source;
  uint64_t avail = availableMemory(&source);
  if (limitBytes > 0 && limitBytes < double(avail)) avail = uint64_t(limitBytes), source = limitName;
  if (mem.total() > avail && !force) {
    bool lights = mem.lights > mem.image;
    throw InputError(lights ? "--lights" : "--width/--height",
                     "the run needs about " + formatBytes(double(mem.total())) + " (image " +
                         formatBytes(double(mem.image)) + ", " + std::to_string(mp.trace.count + extra) +
                         " lights at " + std::to_string(int(mem.bytesPerLight)) +
                         " bytes each) but this process may use " + formatBytes(double(avail)) + " (" + source +
                         "); use fewer lights or a smaller image, "
                         "or --force to try anyway");
  }
  return mem;
}

RunOutcome prepareAndRender(const Scene& scene, const MethodParams& mp, const RenderParams& rp, bool progressive,
                            double radiusAlpha, const std::function<void(const nlohmann::json&)>& afterPrepare) {
  RunOutcome r;
  const auto t0 = std::chrono::steady_clock::now();
  if (progressive)
    r.source = std::make_unique<ProgressiveSource>(scene, mp, radiusAlpha);
  else
    r.integrator = makeIntegrator(scene, mp, &r.prepare);
  r.prepareSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (afterPrepare) afterPrepare(r.prepare);
  r.out = progressive ? renderIterations(scene, *r.source, rp) : render(scene, *r.integrator, rp);
  if (progressive) r.prepare = r.source->lastPrepare();
  r.used = progressive ? r.source->current() : r.integrator.get();
  return r;
}

std::function<void(const Image&, IterationRecord&)> scoreIterations(
    const Image* reference, std::function<void(const Image&, IterationRecord&)> then) {
  if (!reference && !then) return {};
  return [reference, then = std::move(then)](const Image& mean, IterationRecord& rec) {
    if (reference) {
      ImageMetrics m = compareImages(mean, *reference);
      rec.relMse = m.relMse;
      rec.meanRatio = m.meanRatio;
    }
    if (then) then(mean, rec);
  };
}

RunRecord runRecord(const Scene& scene, const RunOutcome& run, const nlohmann::json& params) {
  RunRecord rec;
  rec.scene = &scene;
  rec.integrator = run.used;
  rec.params = params;
  rec.prepare = run.prepare;
  rec.output = &run.out;
  rec.prepareSeconds = run.prepareSeconds;
  return rec;
}

nlohmann::json runParams(const Scene& scene, const MethodParams& mp, const RenderParams& rp, const RenderOutput& out,
                         bool progressive, double radiusAlpha) {
  nlohmann::json params = toJson(mp);
  params["scene"] = scene.name;
  params["width"] = rp.width;
  params["height"] = rp.height;
  params["spp"] = rp.timeBudget > 0 || progressive ? out.stats.spp : rp.spp;
  params["time_budget"] = rp.timeBudget;
  params["interrupted"] = out.stats.interrupted;
  params["resumed_spp"] = out.stats.resumedSpp;
  params["seed"] = rp.seed;
  params["sampler"] = samplerName(rp.sampler);
  if (progressive) {
    params["progressive"] = true;
    params["iterations"] = out.stats.resumedIterations + int(out.stats.iterations.size());
    params["spp_per_iteration"] = rp.spp;
    params["radius_alpha"] = radiusAlpha;
  }
  return params;
}

}  // namespace vslcuts
