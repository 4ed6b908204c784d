#include "integrator/render.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <thread>

#include "core/error.h"
#include "core/interrupt.h"
#include "core/progress.h"
#include "integrator/render_detail.h"

namespace vslcuts {

namespace render_detail {

constexpr int kMaxGroup = 16;
constexpr uint64_t kGroupStream = uint64_t(1) << 62;  // the groups' streams, apart from the samples'

constexpr uint64_t kRepeatStream = uint64_t(1) << 61;  // a repeated sample's further paths
constexpr uint64_t kSobolKey = 0x736f626f6c706978ULL;  // "sobolpix": the pixels' scrambles

void renderTile(const Scene& scene, const Integrator& whole, const RenderParams& p, int tx, int ty, int s0, int s1,
                Accumulators& acc, ThreadCounters& tc) {
  const int tilesX = (p.width + kTile - 1) / kTile;
  const Integrator& integ = whole.forTile(ty * tilesX + tx);
  const int repeats = std::max(1, integ.repeats());
  const int group = repeats > 1 ? 1 : std::clamp(integ.sampleGroup(), 1, kMaxGroup);
  // Sobol: a pixel's samples are consecutive indices of its sequence, a repeated sample's
  // paths consecutive within it (core/sampler.h).
  const bool sobol = p.sampler == SamplerKind::Sobol;
  auto sobolIndex = [repeats](int sample, int j) { return uint32_t(sample) * uint32_t(repeats) + uint32_t(j); };
  int x0 = tx * kTile, y0 = ty * kTile;
  int x1 = std::min(x0 + kTile, p.width), y1 = std::min(y0 + kTile, p.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      if (p.pixelStride > 1 && (x % p.pixelStride || y % p.pixelStride)) continue;
      size_t pix = size_t(y) * p.width + x, a = acc.at(x, y);
      const uint64_t pixelKey = hashCombine(p.seed ^ kSobolKey, pix);
      // Samples are evaluated in groups of G aligned to multiples of G (clipped to the pass), so
      // the grouping does not depend on threads; each sample keeps its own stream.
      for (int g0 = s0; g0 < s1;) {
        int g1 = std::min(s1, (g0 / group + 1) * group), n = g1 - g0;
        Ray rays[kMaxGroup];
        Rng rngs[kMaxGroup];
        Aovs av[kMaxGroup];
        Spectrum L[kMaxGroup];
        for (int k = 0; k < n; ++k) {
          rngs[k] = Rng::forKey(p.seed, pix, uint64_t(g0 + k));
          if (sobol) {
            Sampler s(rngs[k], pixelKey, sobolIndex(g0 + k, 0));
            const Vec2 u = s.get2D();
            rays[k] = scene.camera.generateRay(x + u.x, y + u.y, p.width, p.height);
          } else {
            rays[k] = scene.camera.generateRay(x + rngs[k].uniform(), y + rngs[k].uniform(), p.width, p.height);
          }
        }
        Rng groupRng = Rng::forKey(p.seed, pix, kGroupStream | uint64_t(g0));
        // The path's sampler after the camera's dimensions (its Sobol index j of sample g0).
        auto pathSampler = [&](Rng& r, int j) {
          Sampler s = sobol ? Sampler(r, pixelKey, sobolIndex(g0, j)) : Sampler(r);
          s.setDimension(2);
          return s;
        };
        if (repeats > 1) {
          // The mean of `repeats` paths, the first on the sample's own stream (and its AOVs).
          Sampler s0 = pathSampler(rngs[0], 0);
          L[0] = integ.LiSampled(scene, rays[0], s0, tc.rays, p.aovs ? &av[0] : nullptr);
          for (int j = 1; j < repeats; ++j) {
            Rng r = Rng::forKey(p.seed, pix, kRepeatStream | (uint64_t(g0) << 16) | uint64_t(j));
            Ray ray;
            Sampler s = pathSampler(r, j);
            if (sobol) {
              s.setDimension(0);
              const Vec2 u = s.get2D();
              ray = scene.camera.generateRay(x + u.x, y + u.y, p.width, p.height);
            } else {
              ray = scene.camera.generateRay(x + r.uniform(), y + r.uniform(), p.width, p.height);
            }
            L[0] += integ.LiSampled(scene, ray, s, tc.rays, nullptr);
          }
          L[0] /= float(repeats);
        } else if (n == 1) {
          Sampler s0 = pathSampler(rngs[0], 0);
          L[0] = integ.LiSampled(scene, rays[0], s0, tc.rays, p.aovs ? &av[0] : nullptr);
        } else {
          integ.LiGroup(scene, rays, rngs, n, groupRng, tc.rays, p.aovs ? av : nullptr, L);
        }
        for (int k = 0; k < n; ++k) {
          if (!isFinite(L[k]) || L[k].x < 0 || L[k].y < 0 || L[k].z < 0) {
            ++tc.nonFinite;  // rejected: counted and reported, never written
            L[k] = Spectrum(0);
          }
          acc.color[a] += glm::dvec3(L[k]);
          if (p.aovs) {
            acc.albedoDepth[a] += glm::dvec4(av[k].albedo, av[k].depth);
            acc.normal[a] += glm::dvec3(av[k].normal);
            for (size_t e = 0; e < acc.extra.size(); ++e) acc.extra[e][a] += av[k].extra[e];
          }
        }
        g0 = g1;
      }
    }
}
void writeImages(const Accumulators& acc, const RenderParams& p, int done, std::vector<std::string> names,
                 RenderOutput& out, bool colourOnly) {
  const size_t npix = size_t(p.width) * p.height;
  out.color = Image(p.width, p.height, 3);
  double inv = done > 0 ? 1.0 / done : 0.0;
  for (size_t i = 0; i < npix; ++i)
    for (int c = 0; c < 3; ++c) out.color.data[3 * i + c] = float(acc.color[i][c] * inv);
  if (p.aovs && !colourOnly) {
    out.albedo = Image(p.width, p.height, 3);
    out.normal = Image(p.width, p.height, 3);
    out.depth = Image(p.width, p.height, 1);
    out.extraNames = std::move(names);
    out.extraNames.resize(acc.extra.size());
    out.extra.assign(acc.extra.size(), Image(p.width, p.height, 1));
    for (size_t i = 0; i < npix; ++i) {
      for (int c = 0; c < 3; ++c) {
        out.albedo.data[3 * i + c] = float(acc.albedoDepth[i][c] * inv);
        out.normal.data[3 * i + c] = float(acc.normal[i][c] * inv);
      }
      out.depth.data[i] = float(acc.albedoDepth[i][3] * inv);
      for (size_t e = 0; e < acc.extra.size(); ++e) out.extra[e].data[i] = float(acc.extra[e][i] * inv);
    }
  }
}

using Counters = tbb::enumerable_thread_specific<ThreadCounters>;

// One pass of samples [s0, s1) over every tile: on this process's threads, or handed out to the
// ranks by `coord`. `prog` (may be null) advances by a tile's samples.
void renderPass(const Scene& scene, const Integrator& integ, const RenderParams& p, int tilesX, int ntiles, int s0,
                int s1, Accumulators& acc, Counters& counters, tbb::task_arena& arena, Coordinator* coord,
                Progress* prog) {
  if (coord) {
    coord->pass(
        s0, s1, prog,
        [&](int t) { renderTile(scene, integ, p, t % tilesX, t / tilesX, s0, s1, acc, counters.local()); }, arena);
    return;
  }
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, ntiles, 1), [&](const tbb::blocked_range<int>& r) {
      for (int t = r.begin(); t < r.end(); ++t) {
        renderTile(scene, integ, p, t % tilesX, t / tilesX, s0, s1, acc, counters.local());
        if (prog) prog->add(uint64_t(s1 - s0));
      }
    });
  });
}

// The ranks' figures of a finished distributed pass set (rank 0's: this process's threads and
// tiles); their rays and non-finite samples go into `stats`.
std::vector<RankStats> finishRanks(Coordinator& coord, tbb::task_arena& arena, RenderStats& stats) {
  const double busy = coord.localBusy;
  const uint64_t localTiles = coord.localTiles.load();
  std::vector<RankStats> ranks = coord.finish(stats.rays, stats.nonFinite);
  ranks[0].threads = arena.max_concurrency();
  ranks[0].tiles = localTiles;
  ranks[0].busySeconds = busy;
  return ranks;
}

// The non-finite samples rejected so far: the resumed ones, the other ranks' and this process's.
uint64_t nonFiniteSoFar(const Counters& counters, uint64_t resumed, const Coordinator* coord) {
  uint64_t nf = resumed + (coord ? coord->remoteNonFinite() : 0);
  for (const ThreadCounters& c : counters) nf += c.nonFinite;
  return nf;
}

// A render's end: this process's counters into out.stats, the mean of `done` samples per pixel
// into the images.
void finishOutput(const Counters& counters, const Accumulators& acc, const RenderParams& p, int done,
                  const std::vector<std::string>& aovNames, RenderOutput& out) {
  out.stats.spp = done;
  for (const ThreadCounters& c : counters) {
    out.stats.rays += c.rays;
    out.stats.nonFinite += c.nonFinite;
  }
  writeImages(acc, p, done, aovNames, out);
}

}  // namespace render_detail

using namespace render_detail;

void resolveResolution(const Scene& scene, RenderParams& p) {
  float aspect = scene.camera.aspectRatio > 0 ? scene.camera.aspectRatio : 1.0f;
  if (p.width <= 0 && p.height <= 0) {
    if (aspect >= 1) {
      p.width = 512;
      p.height = std::max(1, int(std::lround(512 / aspect)));
    } else {
      p.height = 512;
      p.width = std::max(1, int(std::lround(512 * aspect)));
    }
  } else if (p.width <= 0) {
    p.width = std::max(1, int(std::lround(p.height * aspect)));
  } else if (p.height <= 0) {
    p.height = std::max(1, int(std::lround(p.width / aspect)));
  }
}

RenderOutput render(const Scene& scene, const Integrator& integ, const RenderParams& pIn) {
  RenderParams p = pIn;
  resolveResolution(scene, p);
  size_t npix = size_t(p.width) * p.height;
  const size_t extraLayers = std::min(integ.aovNames().size(), size_t(kAovSlots));
  const bool distributed = p.processes && p.processes->size() > 1;
  if (distributed && p.processes->rank() != 0) return renderWorker(scene, integ, p, extraLayers);
  Accumulators acc;
  acc.allocate(npix, p.aovs, extraLayers);
  acc.stride = p.width;
  int tilesX = (p.width + kTile - 1) / kTile, tilesY = (p.height + kTile - 1) / kTile;
  int ntiles = tilesX * tilesY;
  tbb::enumerable_thread_specific<ThreadCounters> counters;
  auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

  tbb::task_arena arena(p.threads > 0 ? p.threads : tbb::task_arena::automatic);
  std::unique_ptr<Coordinator> coord;
  if (distributed) coord = std::make_unique<Coordinator>(*p.processes, p, tilesX, ntiles, acc);
  int done = 0;
  uint64_t resumedNonFinite = 0;
  if (p.resume && !p.checkpointPath.empty()) done = readCheckpoint(p, acc, &resumedNonFinite);
  const int resumed = done;
  double lastCheckpoint = 0;
  // After every pass: a checkpoint when one is due; true when the render must stop early.
  auto afterPass = [&] {
    bool stop = interruptRequested();
    if (!p.checkpointPath.empty() && (stop || elapsed() - lastCheckpoint >= p.checkpointSeconds)) {
      writeCheckpoint(p, acc, done, nonFiniteSoFar(counters, resumedNonFinite, coord.get()));
      lastCheckpoint = elapsed();
    }
    return stop;
  };
  bool interrupted = false;
  auto pass = [&](int s0, int s1, Progress* prog) {
    renderPass(scene, integ, p, tilesX, ntiles, s0, s1, acc, counters, arena, coord.get(), prog);
  };

  if (p.timeBudget > 0) {
    Progress prog(std::string("render ") + integ.name(), uint64_t(std::ceil(p.timeBudget * 10)), p.quiet, p.progress);
    // Passes of at least one sample group, so that grouped samples are not split by passes.
    int step = std::max({1, p.passSpp, integ.sampleGroup()});
    // At least one pass; then more while the budget lasts (predicted from the last pass).
    double last = 0;
    uint64_t shown = 0;
    do {
      double start = elapsed();
      pass(done, done + step, nullptr);
      done += step;
      last = elapsed() - start;
      uint64_t ticks = uint64_t(std::min(p.timeBudget, elapsed()) * 10);
      prog.add(ticks - shown);
      shown = ticks;
      if ((interrupted = afterPass())) break;
    } while (elapsed() + last <= p.timeBudget);
  } else {
    Progress prog(std::string("render ") + integ.name(), uint64_t(ntiles) * p.spp, p.quiet, p.progress);
    // Passes of a few samples keep the progress bar moving without changing the result: every
    // sample has its own RNG stream and per-pixel sums are added in sample order.
    int step = std::max(1, std::min(p.spp, 8));
    prog.add(uint64_t(ntiles) * std::min(done, p.spp));
    while (done < p.spp) {
      int s1 = std::min(p.spp, done + step);
      pass(done, s1, &prog);
      done = s1;
      if ((interrupted = afterPass())) break;
    }
  }
  if (!p.checkpointPath.empty() && !interrupted)
    writeCheckpoint(p, acc, done, nonFiniteSoFar(counters, resumedNonFinite, coord.get()));

  RenderOutput out;
  if (coord) out.stats.ranks = finishRanks(*coord, arena, out.stats);
  out.stats.interrupted = interrupted;
  out.stats.resumedSpp = resumed;
  out.stats.nonFinite += resumedNonFinite;
  out.stats.seconds = elapsed();
  out.stats.samples = uint64_t(npix) * done;
  finishOutput(counters, acc, p, done, integ.aovNames(), out);
  return out;
}

RenderOutput renderIterations(const Scene& scene, IterationSource& source, const RenderParams& pIn) {
  RenderParams p = pIn;
  resolveResolution(scene, p);
  if (p.spp < 1) throw InputError("--spp", "an iteration needs at least one sample per pixel");
  if (p.iterations <= 0 && !(p.timeBudget > 0)) p.iterations = 1;
  const size_t npix = size_t(p.width) * p.height;
  const size_t extraLayers = std::min(source.aovNames().size(), size_t(kAovSlots));
  ProcessGroup* processes = p.processes && p.processes->size() > 1 ? p.processes : nullptr;
  const bool lead = !processes || processes->rank() == 0;
  Accumulators acc;
  int done = 0;
  uint64_t resumedNonFinite = 0;
  if (lead) {
    acc.allocate(npix, p.aovs, extraLayers);
    acc.stride = p.width;
    if (p.resume && !p.checkpointPath.empty()) done = readCheckpoint(p, acc, &resumedNonFinite);
    if (done % p.spp != 0)
      throw InputError(p.checkpointPath, "holds " + std::to_string(done) +
                                             " samples per pixel, not whole iterations of " + std::to_string(p.spp) +
                                             " (--spp is the samples of one iteration)");
  }
  const int tilesX = (p.width + kTile - 1) / kTile, tilesY = (p.height + kTile - 1) / kTile;
  const int ntiles = tilesX * tilesY;
  const int startIteration = done / p.spp;
  tbb::enumerable_thread_specific<ThreadCounters> counters;
  tbb::task_arena arena(p.threads > 0 ? p.threads : tbb::task_arena::automatic);
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return secondsSince(t0); };
  RenderOutput out;
  if (processes) out.stats.ranks.resize(size_t(processes->size()));
  std::unique_ptr<Progress> prog;
  if (lead)
    prog = std::make_unique<Progress>("render " + std::string(source.progressive() ? "progressive" : "iterations"),
                                      p.timeBudget > 0 ? uint64_t(std::ceil(p.timeBudget * 10))
                                                       : uint64_t(std::max(0, p.iterations - startIteration)),
                                      p.quiet, p.progress);
  uint64_t shown = 0;
  bool interrupted = false;
  double lastIteration = 0;
  const Integrator* integ = nullptr;
  for (int iteration = startIteration;; ++iteration) {
    // Rank 0 decides whether another iteration runs (and tells the others: they prepare it too).
    int32_t next = -1;
    if (lead) {
      bool more = !interrupted && !interruptRequested() && (p.iterations <= 0 || iteration < p.iterations);
      if (more && p.timeBudget > 0 && iteration > startIteration) more = elapsed() + lastIteration <= p.timeBudget;
      next = more ? iteration : -1;
    }
    if (processes) {
      Packer m;
      m.put(next);
      const std::string bytes = processes->broadcast(m.bytes, 0);
      Unpacker in(bytes);
      next = in.get<int32_t>();
    }
    if (next < 0) break;
    const double start = elapsed();
    try {
      integ = &source.integrator(next);
    } catch (const Interrupted&) {
      // Ctrl-C while an iteration is prepared: the iterations done so far are the image (in one
      // process; a distributed job ends as when preparing its first light set).
      if (processes || done == 0) throw;
      interrupted = true;
      break;
    }
    const double prepared = elapsed();
    if (!lead) {
      renderWorker(scene, *integ, p, extraLayers);
      continue;
    }
    std::unique_ptr<Coordinator> coord;
    if (processes) coord = std::make_unique<Coordinator>(*processes, p, tilesX, ntiles, acc);
    const int s0 = next * p.spp, s1 = s0 + p.spp;
    // Passes of a few samples: Ctrl-C stops within one of them.
    const int step = std::max(1, std::min(p.spp, 8));
    for (int a = s0; a < s1 && !interrupted;) {
      const int b = std::min(s1, a + step);
      renderPass(scene, *integ, p, tilesX, ntiles, a, b, acc, counters, arena, coord.get(), nullptr);
      done = a = b;
      interrupted = interruptRequested();
    }
    if (coord) {
      const std::vector<RankStats> ranks = finishRanks(*coord, arena, out.stats);
      for (size_t r = 0; r < ranks.size(); ++r) {
        RankStats& s = out.stats.ranks[r];
        s.threads = ranks[r].threads;
        s.tiles += ranks[r].tiles;
        s.busySeconds += ranks[r].busySeconds;
        s.bytesSent += ranks[r].bytesSent;
      }
    }
    lastIteration = elapsed() - start;
    // Interrupted inside the iteration: its samples count, not in the checkpoint; the loop's top
    // then tells the other ranks to stop.
    if (done < s1) continue;
    // The other ranks' non-finite samples are in out.stats (finishRanks) by now.
    if (!p.checkpointPath.empty())
      writeCheckpoint(p, acc, done, nonFiniteSoFar(counters, resumedNonFinite + out.stats.nonFinite, nullptr));
    IterationRecord rec;
    rec.iteration = next;
    rec.spp = done;
    rec.prepareSeconds = prepared - start;
    rec.renderSeconds = elapsed() - prepared;
    rec.elapsed = elapsed();
    if (p.onIteration) {
      RenderOutput mean;
      writeImages(acc, p, done, {}, mean, /*colourOnly=*/true);
      p.onIteration(mean.color, rec);
    }
    out.stats.iterations.push_back(rec);
    if (p.timeBudget > 0) {
      const uint64_t ticks = uint64_t(std::min(p.timeBudget, elapsed()) * 10);
      prog->add(ticks - std::min(ticks, shown));
      shown = std::max(shown, ticks);
    } else {
      prog->add(1);
    }
  }
  if (!lead) return out;
  prog.reset();
  out.stats.interrupted = interrupted;
  out.stats.resumedSpp = startIteration * p.spp;
  out.stats.resumedIterations = startIteration;
  out.stats.nonFinite += resumedNonFinite;
  out.stats.seconds = elapsed();
  out.stats.samples = uint64_t(npix) * uint64_t(done - startIteration * p.spp);
  finishOutput(counters, acc, p, done, source.aovNames(), out);
  return out;
}

}  // namespace vslcuts
