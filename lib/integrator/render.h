// The render driver: tiles over oneTBB, one RNG stream per (seed, pixel, sample) so the image is
// bit-identical for any thread count, fixed sample counts or a time budget, NaN/Inf rejection.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/interrupt.h"  // requestInterrupt(): running renders stop after their current pass
#include "core/process_group.h"
#include "core/progress.h"
#include "image/image.h"
#include "integrator/integrator.h"

namespace vslcuts {

struct IterationRecord;

struct RenderParams {
  int width = 0, height = 0;  // 0: from the camera's aspect ratio, 512 on the long side
  int spp = 16;
  double timeBudget = 0;  // seconds; > 0 renders passes of passSpp until the budget is spent
  int passSpp = 1;
  uint64_t seed = 0;
  // The camera paths' sample values (core/sampler.h): Sobol for the camera's jitter of every
  // method and for all of the path tracer's dimensions; virtual lights' paths stay independent.
  SamplerKind sampler = SamplerKind::Sobol;
  int threads = 0;  // 0: all cores
  bool quiet = false;
  bool aovs = false;
  int pixelStride = 1;  // > 1: only pixels with x and y divisible by it (benchmark subsets)
  // Checkpoints: the per-pixel sums and the samples done, written every checkpointSeconds, at
  // the end and on interruption; with resume, a render continues from the file when it exists
  // and was made with the same `identity` (scene + method + parameters), so that the result
  // equals one uninterrupted render of the same total samples, bit for bit.
  std::string checkpointPath;
  double checkpointSeconds = 300;
  bool resume = false;
  std::string identity;
  // Non-null (an MPI job): every rank calls render() with the same parameters. Rank 0 keeps the
  // sums, the passes, checkpoints and the result and hands tiles out dynamically, to its own
  // threads and in chunks to the other ranks, which render each tile on top of its sums so far
  // (sent along) and send the new sums back; so every pixel's sum is formed in sample order,
  // bit for bit as in one process. The other ranks return an empty RenderOutput.
  ProcessGroup* processes = nullptr;
  // renderIterations: the iterations in all (0: as many as timeBudget allows), each of `spp`
  // samples per pixel; a checkpoint is written after every iteration (and holds whole
  // iterations only), `resume` continues the iteration count.
  int iterations = 1;
  // Called on rank 0 after each iteration with the mean image so far (e.g. its error against a
  // reference, written into the record).
  std::function<void(const Image& meanSoFar, IterationRecord& record)> onIteration;
  // Called with the render's progress (samples x tiles, tenths of a second of a time budget, or
  // iterations), besides or instead of the bar (quiet); core/progress.h.
  ProgressCallback progress;
};

// One iteration of renderIterations.
struct IterationRecord {
  int iteration = 0;          // 0-based
  int spp = 0;                // samples per pixel of the mean so far
  double prepareSeconds = 0;  // building the iteration's integrator (light tracing, k-NN, tree, ...)
  double renderSeconds = 0;
  double elapsed = 0;                                        // since the render began, every preparation included
  double relMse = std::numeric_limits<double>::quiet_NaN();  // set by onIteration
  double meanRatio = std::numeric_limits<double>::quiet_NaN();
};

// The integrators of the iterations of a render: one for all (a single light set), or a new one
// per iteration (progressive many-light methods, integrator/progressive.h).
class IterationSource {
 public:
  virtual ~IterationSource() = default;
  // The integrator of 0-based iteration i, valid until the next call. In a distributed render
  // every rank calls it for the same i in the same order.
  virtual const Integrator& integrator(int iteration) = 0;
  virtual bool progressive() const = 0;
  virtual std::vector<std::string> aovNames() const = 0;
};

// One rank's share of a distributed render.
struct RankStats {
  int threads = 0;
  uint64_t tiles = 0;      // tile passes rendered
  double busySeconds = 0;  // rendering (not waiting)
  uint64_t bytesSent = 0;  // by the render's messages
};

struct RenderStats {
  double seconds = 0;
  bool interrupted = false;  // stopped early by requestInterrupt() (e.g. Ctrl-C)
  int resumedSpp = 0;        // samples per pixel taken over from a checkpoint
  int spp = 0;               // samples per pixel actually taken
  uint64_t samples = 0, nonFinite = 0;
  RayCounters rays;
  std::vector<RankStats> ranks;             // distributed: per rank, rank 0 first (empty in one process)
  std::vector<IterationRecord> iterations;  // renderIterations: those of this run (after any resumed)
  int resumedIterations = 0;
};

struct RenderOutput {
  Image color, albedo, normal, depth;
  std::vector<Image> extra;             // with aovs: the integrator's own layers (one channel)
  std::vector<std::string> extraNames;  // their names (Integrator::aovNames)
  RenderStats stats;
};

RenderOutput render(const Scene& scene, const Integrator& integrator, const RenderParams& params);
// Iterations 0, 1, ... of `spp` samples each, iteration i taking the camera samples [i spp,
// (i + 1) spp) of every pixel with source.integrator(i); the image is the mean of all samples.
// For a fixed seed and count the image is bit-identical for any thread or rank count, and a
// resumed render equals an uninterrupted one. Stops after params.iterations, or when the next
// iteration (predicted from the last) would pass params.timeBudget (at least one iteration), or
// on interruption (the partial iteration's samples stay in the image, not in the checkpoint).
RenderOutput renderIterations(const Scene& scene, IterationSource& source, const RenderParams& params);
// Resolves 0 width/height from the camera.
void resolveResolution(const Scene& scene, RenderParams& params);

}  // namespace vslcuts
