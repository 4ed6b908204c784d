// The study's plan: the grid of runs (methods, budgets, light counts, swept options) and one run
// rendered and scored.
#include <chrono>
#include <memory>

#include "core/error.h"
#include "image/metrics.h"
#include "integrator/methods.h"
#include "integrator/progressive.h"
#include "integrator/run.h"
#include "integrator/run_report.h"
#include "study/study_internal.h"

namespace vslcuts {

std::vector<std::string> defaultStudyMethods() {
  std::vector<std::string> out = {"pt"};
  for (const MethodInfo& m : methods())
    if (m.kind && (m.gatherer->suffix.empty() || m.kind->studyEveryGatherer)) out.push_back(m.name);
  return out;
}

}  // namespace vslcuts

namespace vslcuts::study_detail {

Plan planStudy(const StudyParams& p, int width, int height) {
  Plan plan;
  auto known = [](const std::string& name) {
    for (const MethodOption* o : methodOptions())
      if (o->name == name) return true;
    return false;
  };
  for (const auto& [name, values] : p.sweeps) {
    if (!known(name)) throw InputError(name, "is not an option of any method");
    if (values.empty()) throw InputError(name, "sweeps no value");
  }
  for (const auto& kv : p.options)
    if (!known(kv.first)) throw InputError(kv.first, "is not an option of any method");
  for (const std::string& m : p.methods) {
    const MethodInfo& info = methodInfo(m);
    if (!info.kind) {
      for (double t : p.ptTimes) {
        RunSpec r;
        r.name = m + "_" + fmt(t) + "s";
        r.rp.timeBudget = t;
        r.rp.seed = p.seed;
        r.mp.method = m;
        plan.runs.push_back(r);
      }
      continue;
    }
    // The method's grid: every combination of its options' sweeps (the study's, else the rows'),
    // on the options given once.
    struct Cell {
      std::string suffix, curve;
      MethodParams mp;
    };
    Cell base{"", m, {}};
    base.mp.method = m;
    for (const MethodOption* o : info.options())
      if (auto it = p.options.find(o->name); it != p.options.end()) o->parse(base.mp, it->second);
    std::vector<Cell> cells = {base};
    for (const MethodOption* o : info.options()) {
      auto it = p.sweeps.find(o->name);
      const std::vector<std::string>& values = it != p.sweeps.end() ? it->second : o->sweep;
      if (values.empty()) continue;
      const bool flag = o->type == OptionType::Flag || o->type == OptionType::Boolean;
      std::vector<Cell> next;
      for (const Cell& c : cells)
        for (const std::string& v : values) {
          Cell d = c;
          o->parse(d.mp, v);
          d.suffix += flag ? (v == "true" ? "_" + o->tag : "") : "_" + o->tag + v;
          if (values.size() > 1) d.curve += flag ? (v == "true" ? " " + o->key() : "") : " " + o->tag + v;
          next.push_back(d);
        }
      cells = std::move(next);
    }
    for (size_t n : p.lights)
      for (const Cell& cell : cells)
        for (int spp : p.spps) {
          double pairs = double(width) * height * spp * double(n);
          std::string name =
              m + "_" + std::to_string(n) + cell.suffix + (p.spps.size() > 1 ? "_" + std::to_string(spp) + "spp" : "");
          if (info.gatherer->name == "brute" && pairs > p.maxPairs) {
            plan.skipped.push_back(name + ": " + fmt(pairs) + " light-pixel pairs is over the brute-force limit " +
                                   fmt(p.maxPairs));
            continue;
          }
          RunSpec r;
          r.name = name;
          r.mp = cell.mp;
          r.curve = cell.curve;
          r.mp.method = m;
          r.mp.trace.count = n;
          r.rp.spp = spp;
          r.rp.seed = p.seed;
          plan.runs.push_back(r);
          if (p.progressiveTime > 0) {
            r.name = name + "_progressive_" + fmt(p.progressiveTime) + "s";
            r.progressive = true;  // as `render --time` on a many-light method (resolveRun)
            r.rp.timeBudget = p.progressiveTime;
            plan.runs.push_back(r);
          }
        }
  }
  return plan;
}

// Renders one run (timed from the preparation on, in this process alone) and scores it.
StudyRun executeRun(const StudyParams& p, const Scene& scene, const Image& ref, RunSpec spec, Log& log, Image* color) {
  MethodParams& mp = spec.mp;
  RenderParams& rp = spec.rp;
  rp.width = ref.width, rp.height = ref.height, rp.threads = p.threads, rp.quiet = p.quiet;
  rp.sampler = p.sampler;
  mp.path = p.path;
  // The CLI's and Python's rules (integrator/run.h): a progressive run's defaults and budget (the
  // iterations a time budget holds), the image's aspect for view culling, the seed and threads.
  const bool progressive = resolveRun(scene, mp, rp, spec.progressive ? 0 : 1);
  if (progressive != spec.progressive) throw Error("study: " + spec.name + ": the plan and resolveRun disagree");
  auto t0 = std::chrono::steady_clock::now();
  std::vector<std::pair<double, double>> iterationCurve;
  if (spec.progressive)
    rp.onIteration = scoreIterations(&ref, [&](const Image&, IterationRecord& rec) {
      iterationCurve.push_back({rec.elapsed, std::max(rec.relMse, 1e-12)});
    });
  RunOutcome outcome = prepareAndRender(scene, mp, rp, spec.progressive, p.radiusAlpha);  // integrator/run.h
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  RenderOutput& out = outcome.out;
  const nlohmann::json& prep = outcome.prepare;
  StudyRun run;
  run.name = spec.name;
  run.method = mp.method;
  run.progressive = spec.progressive;
  run.iterationCurve = iterationCurve;
  // A curve per method over the light counts, and one per value of an option swept over
  // several (planStudy).
  run.curve = spec.curve.empty() ? mp.method : spec.curve;
  // A progressive run is a curve of its own (its iterations).
  if (spec.progressive) run.curve += " progressive " + std::to_string(mp.trace.count) + " lights";
  run.params = runParams(scene, mp, rp, out, spec.progressive, p.radiusAlpha);  // as render's
  run.seconds = secs;
  run.metrics = compareImages(out.color, ref);
  for (const std::string& w : prepareWarnings(prep)) {
    run.warnings.push_back(w);
    log.warn("study: " + spec.name + ": " + w);
  }
  if (out.stats.nonFinite > 0)
    run.warnings.push_back(std::to_string(out.stats.nonFinite) + " non-finite samples rejected");
  RunRecord rec = runRecord(scene, outcome, run.params);  // integrator/run.h
  rec.warnings = run.warnings;
  run.stats = runJson(rec);
  log.info("study: " + spec.name + ": " + fmt(secs) + " s, relMSE " + fmt(run.metrics.relMse));
  *color = std::move(out.color);
  return run;
}

}  // namespace vslcuts::study_detail
