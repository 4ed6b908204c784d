// The render driver: tiles over oneTBB, one RNG stream per (seed, pixel, sample) so the image is
// bit-identical for any thread count, fixed sample counts or a time budget, NaN/Inf rejection.
#pragma once

#include <string>
#include <vector>

#include "core/cluster.h"
#include "image/image.h"
#include "core/interrupt.h"  // requestInterrupt(): running renders stop after their current pass
#include "integrator/integrator.h"

namespace vslcuts {

struct RenderParams {
  int width = 0, height = 0;  // 0: from the camera's aspect ratio, 512 on the long side
  int spp = 16;
  double timeBudget = 0;      // seconds; > 0 renders passes of passSpp until the budget is spent
  int passSpp = 1;
  uint64_t seed = 0;
  int threads = 0;            // 0: all cores
  bool quiet = false;
  bool aovs = false;
  int pixelStride = 1;        // > 1: only pixels with x and y divisible by it (benchmark subsets)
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
  Cluster* cluster = nullptr;
};

// One rank's share of a distributed render.
struct RankStats {
  int threads = 0;
  uint64_t tiles = 0;       // tile passes rendered
  double busySeconds = 0;   // rendering (not waiting)
  uint64_t bytesSent = 0;   // by the render's messages
};

struct RenderStats {
  double seconds = 0;
  bool interrupted = false;   // stopped early by requestInterrupt() (e.g. Ctrl-C)
  int resumedSpp = 0;         // samples per pixel taken over from a checkpoint
  int spp = 0;                // samples per pixel actually taken
  uint64_t samples = 0, nonFinite = 0;
  RayCounters rays;
  std::vector<RankStats> ranks;  // distributed: per rank, rank 0 first (empty in one process)
};

struct RenderOutput {
  Image color, albedo, normal, depth;
  std::vector<Image> extra;             // with aovs: the integrator's own layers (one channel)
  std::vector<std::string> extraNames;  // their names (Integrator::aovNames)
  RenderStats stats;
};

RenderOutput render(const Scene& scene, const Integrator& integrator, const RenderParams& params);
// Resolves 0 width/height from the camera.
void resolveResolution(const Scene& scene, RenderParams& params);

}  // namespace vslcuts
