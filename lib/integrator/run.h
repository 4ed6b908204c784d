// What `vslcuts render`, the Python module's render() and a study's run share between a loaded
// scene and the image: the defaults a request leaves open, the progressive rule, the memory
// check, the iterations' error, the run's parameters as recorded (the EXR header, --stats,
// Python's .params, a study's params) and its record. One place, so the three front ends cannot
// drift apart.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>

#include "integrator/memory.h"
#include "integrator/methods.h"
#include "integrator/progressive.h"
#include "integrator/render.h"
#include "integrator/run_report.h"

namespace vslcuts {

// A many-light method renders iterations of a new light set each when asked for more than one,
// and by default under a time budget (more time then means more light sets, not only more
// samples); `iterations` 1 is one light set, 0 the default.
bool isProgressiveRun(const std::string& method, int iterations, double timeBudget);

// Fills in what the request leaves open and puts the run's mode into both parameter sets: spp 0
// is the method's default, the resolution the camera's (render.h), the iterations `iterations`,
// the progressive defaults (setProgressive), the image size in mp and, when the request gave a
// size, the aspect of the view-culling test, the budget `auto` plans for (iterations, seconds,
// samples per iteration). The render's seed, threads, MPI ranks and quiet are the owners of the
// method's (the lights' seed, threads and ranks, the preparation's progress bars, shown on
// rank 0 only); a front end that traces its lights with another seed sets it after this.
// Returns whether the run is progressive.
bool resolveRun(const Scene& scene, MethodParams& mp, RenderParams& rp, int iterations);

// The run's memory estimate (with the emitters that --direct cut adds). Unless `force`, a run
// that exceeds what this process may use (limitBytes > 0 lowers it, named `limitName`) is an
// InputError that names --lights or --width/--height, with the estimate and the limit.
MemoryEstimate checkRunMemory(const Scene& scene, const MethodParams& mp, const RenderParams& rp, double limitBytes = 0,
                              const std::string& limitName = "--max-memory", bool force = false);

// A run's preparation and render, as every front end (the CLI, Python, the study) does them:
// a progressive run renders iterations of a ProgressiveSource (a new light set each, or `auto`'s
// estimators), another one integrator (makeIntegrator). `prepare` is the preparation's figures
// (of the last iteration when progressive) and `used` the integrator that rendered (the last
// iteration's), valid while the outcome lives.
struct RunOutcome {
  RenderOutput out;
  nlohmann::json prepare;
  double prepareSeconds = 0;  // before the render (one integrator; 0 for iterations, timed in them)
  const Integrator* used = nullptr;
  std::unique_ptr<Integrator> integrator;
  std::unique_ptr<ProgressiveSource> source;
};
// Prepares and renders; `afterPrepare` (optional) runs between the two, given the preparation's
// figures (the CLI's plan line and warnings).
RunOutcome prepareAndRender(const Scene& scene, const MethodParams& mp, const RenderParams& rp, bool progressive,
                            double radiusAlpha, const std::function<void(const nlohmann::json&)>& afterPrepare = {});

// The iteration callback of every front end: each iteration's error against `reference` (when
// not null; relMSE and the mean ratio in its record, as --stats' iterations.per_iteration[]),
// then `then` (when set: Python's on_iteration, the study's curve). Empty when both are.
std::function<void(const Image&, IterationRecord&)> scoreIterations(
    const Image* reference, std::function<void(const Image&, IterationRecord&)> then = {});

// The record (integrator/run_report.h) of a run: the scene, the integrator that rendered, its
// preparation's figures and time, the output and `params` (runParams and a front end's own
// keys); a front end adds its load time, warnings, output path and memory estimate.
RunRecord runRecord(const Scene& scene, const RunOutcome& run, const nlohmann::json& params);

// The run's parameters as recorded: the method's options (the registry rows), the scene, size,
// samples, budget, seed, interruption and resumption, and for a progressive run its iterations,
// samples per iteration and radius schedule.
nlohmann::json runParams(const Scene& scene, const MethodParams& mp, const RenderParams& rp, const RenderOutput& out,
                         bool progressive, double radiusAlpha);

}  // namespace vslcuts
