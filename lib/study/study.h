// Error-against-time studies: a grid of methods and budgets rendered against one reference, with
// each run's parameters, wall time (preparation included) and error metrics, written as CSV and
// JSON, log-log plots of error against time (SVG and PNG) and an HTML report that needs no
// network.
//
// | parameter     | default                    | meaning                                        |
// |---------------|----------------------------|------------------------------------------------|
// | methods       | pt, vpl, vsl, and vsl-X    | methods to run (vpl is the clamped baseline;   |
// |               | for every other gatherer   | defaultStudyMethods)                           |
// | ptTimes       | 1, 2, 4, 8, 16 s           | time budgets of the path tracer                |
// | lights        | 1e3, 1e4, 1e5              | light counts of the many-light methods         |
// | sweeps        | the rows' (methods.cpp):   | the method options swept: a run per value,     |
// |               | --cut-error 0.02,          | crossed with the method's other sweeps         |
// |               | --stochastic false,true,   |                                                |
// |               | --rows 300, --clusters     |                                                |
// |               | 300,1000, --tree-samples 8 |                                                |
// | options       | none                       | method options given once, for every run       |
// | spps          | 4                          | samples per pixel of the many-light methods    |
// | maxPairs      | 4e9                        | brute-force runs above this many light-pixel   |
// |               |                            | pairs are skipped (and listed as skipped)      |
#pragma once

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/log.h"
#include "core/process_group.h"
#include "core/sampler.h"
#include "image/metrics.h"
#include "integrator/methods.h"
#include "scene/scene.h"

namespace vslcuts {

// pt, the brute force of every light kind (vpl, the clamped baseline, and vsl), and every other
// gatherer with VSLs (vsl-cuts, vsl-mrcs, vsl-tree): from the registry, so that a new gatherer
// joins the default study.
std::vector<std::string> defaultStudyMethods();

struct StudyParams {
  std::string scene;  // path or builtin:NAME
  // How the scene is loaded: as `render` loads it (a scene with no light lit by the default
  // environment, with a warning, unless defaultLight is false).
  LoadOptions load = [] {
    LoadOptions o;
    o.defaultLight = true;
    return o;
  }();
  std::string reference;          // EXR
  double makeReference = 0;       // > 0: render the reference for this many seconds if it is missing
  int width = 256, height = 256;  // of a reference made here
  std::string outDir = "study";
  std::vector<std::string> methods = defaultStudyMethods();
  std::vector<double> ptTimes = {1, 2, 4, 8, 16};
  std::vector<size_t> lights = {1000, 10000, 100000};
  // The method options' sweeps by option name ("--cut-error": {"0.01", "0.02"}); an option whose
  // registry row declares a sweep (method_option.h) and that is not here takes the row's.
  std::map<std::string, std::vector<std::string>> sweeps;
  // Method options given once ("--direct": "cut"), for every run whose method uses them.
  std::map<std::string, std::string> options;
  std::vector<int> spps = {4};  // anti-aliasing: at 1 spp visible emitter edges dominate relMSE
  double maxPairs = 4e9;
  uint64_t seed = 1;
  // Every run's, as render's --max-depth, --rr-depth and --sampler (a reference made here takes
  // the same path length and roulette, so that it converges to what the runs estimate).
  PathParams path;
  SamplerKind sampler = SamplerKind::Sobol;
  int threads = 0;
  bool quiet = false;
  // --shard K/N (1 <= K <= N): only the grid's runs i with i % N == K - 1, written with their
  // index to OUT/shard-K-of-N.json (and OUT/runs/) for mergeStudies; 0: the whole grid.
  int shard = 0, shards = 0;
  // > 0: every many-light configuration (light count, cell, spp) also renders progressively
  // (integrator/progressive.h) for this many seconds: one run whose iterations give a whole
  // curve of error against time.
  double progressiveTime = 0;
  double radiusAlpha = 0.3;  // integrator/progressive.h kDefaultRadiusAlpha
  // An MPI job: runs are handed out one at a time to whichever rank is free, each timed on its
  // own rank; rank 0 writes every output (the other ranks return an empty result).
  ProcessGroup* processes = nullptr;
};

struct StudyRun {
  std::string name, method;
  std::string curve;  // the plot's series: the method, "+ stochastic" for stochastic cuts
  std::vector<std::string> warnings;
  nlohmann::json stats;  // the run's record (integrator/run_report.h)
  nlohmann::json params;
  double seconds = 0;
  ImageMetrics metrics;
  // The path tracer's time for this run's relMSE (timeForError over the study's pt runs; NaN for
  // pt runs or without them) and whether that lay past its runs.
  double ptSecondsAtEqualError = NAN;
  bool ptExtrapolated = false;
  // A progressive run: (elapsed seconds, relMSE) after each of its iterations.
  bool progressive = false;
  std::vector<std::pair<double, double>> iterationCurve;
  // ptSecondsAtEqualError / seconds (NaN without it or without a time).
  double speedupVsPt() const { return seconds > 0 ? ptSecondsAtEqualError / seconds : NAN; }
};

// The time at which a curve of (seconds, relMSE) runs first reaches relMSE e: from the earliest
// run at or below e, log-log interpolated with the run before it (which lies above e); before
// the first run, 1/t back from it; never reached, 1/t on from its lowest error (relMSE x t
// constant, the Monte Carlo rate). A later, noisier run (fireflies) never makes the curve look
// slower. NaN for an empty curve or e <= 0. `extrapolated` (may be null) says whether e lay
// outside the runs.
double timeForError(std::vector<std::pair<double, double>> curve, double e, bool* extrapolated = nullptr);
// Whether the curve's relMSE never rises with time (a path tracer's that does has fireflies).
bool errorFallsWithTime(std::vector<std::pair<double, double>> curve);

struct StudyResult {
  std::vector<StudyRun> runs;
  std::vector<std::string> skipped;
  // At a few equal times: which method has the lowest relMSE (log-log interpolation).
  std::vector<std::pair<double, std::string>> bestAtTime;
  // The same times: every curve's interpolated relMSE (NaN outside its runs).
  std::vector<std::pair<double, std::map<std::string, double>>> atTime;
  // Whether the path tracer's relMSE falls with time (a curve that rises again has fireflies).
  bool ptErrorFalls = true;
};

StudyResult runStudy(const StudyParams& params, Log& log);
// The study of shards written by `--shard K/N` runs into `dirs` (all N of them, one grid): the
// same CSV, JSON, plots and report as one run of the whole grid, in params.outDir.
StudyResult mergeStudies(const StudyParams& params, const std::vector<std::string>& dirs, Log& log);

}  // namespace vslcuts
