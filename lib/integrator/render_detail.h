// Internal to the renderer's files (render.cpp: passes and iterations; render_checkpoint.cpp:
// the checkpoint format; render_distributed.cpp: the MPI tile coordinator and worker ranks):
// the per-pixel sums, a tile's samples and what the three share. Not part of the library's API.
#pragma once

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "core/process_group.h"
#include "core/progress.h"
#include "integrator/render.h"

namespace vslcuts::render_detail {

constexpr int kTile = 16;

struct ThreadCounters {
  RayCounters rays;
  uint64_t nonFinite = 0;
};

// Per-pixel double sums of the image, or of one tile (a distributed render's rank holds only
// the tiles it renders): pixel (x, y) is at (y - oy) * stride + (x - ox).
struct Accumulators {
  std::vector<glm::dvec3> color, normal;
  std::vector<glm::dvec4> albedoDepth;
  std::vector<std::vector<double>> extra;  // the integrator's own AOV layers
  int ox = 0, oy = 0, stride = 0;
  void allocate(size_t n, bool aovs, size_t extraLayers) {
    color.assign(n, glm::dvec3(0));
    if (aovs) {
      normal.assign(n, glm::dvec3(0));
      albedoDepth.assign(n, glm::dvec4(0));
      extra.assign(extraLayers, std::vector<double>(n, 0.0));
    }
  }
  size_t at(int x, int y) const { return size_t(y - oy) * size_t(stride) + size_t(x - ox); }
};

// Accumulates samples [s0, s1) of every pixel of tile (tx, ty) into the sums (render.cpp).
void renderTile(const Scene& scene, const Integrator& integ, const RenderParams& p, int tx, int ty, int s0, int s1,
                Accumulators& acc, ThreadCounters& tc);

// The mean images of `done` samples per pixel from the sums (only the colour when colourOnly).
void writeImages(const Accumulators& acc, const RenderParams& p, int done, std::vector<std::string> names,
                 RenderOutput& out, bool colourOnly = false);

inline double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Checkpoints (render_checkpoint.cpp): written atomically; readCheckpoint returns the samples
// done, 0 when there is no checkpoint, and throws when it does not match or is damaged (bad
// checksum, samples out of range, non-finite or negative sums).
void writeCheckpoint(const RenderParams& p, const Accumulators& acc, int done, uint64_t nonFinite);
int readCheckpoint(const RenderParams& p, Accumulators& acc, uint64_t* nonFinite);

// Distributed renders (RenderParams::processes). Messages: a worker's result/request (its thread
// count, then rendered tiles with their sums; none in its first request), rank 0's work (the
// pass's samples and tiles with their sums so far, or the end), and at the end the worker's
// counters and figures.
enum : int { kTagResult = 7101, kTagWork = 7102, kTagStats = 7103 };

// A tile's sums in pixel order: colour; with AOVs normal, albedo + depth and the extra layers
// (render_distributed.cpp).
void packTile(const Accumulators& acc, const RenderParams& p, int t, int tilesX, Packer& out);
void unpackTile(Unpacker& in, const RenderParams& p, int t, int tilesX, Accumulators& acc);

// Rank 0's side: one shared tile counter per pass, drawn from by its own threads one tile at a
// time and by a serving thread in chunks (a rank's thread count) for the other ranks. A rank
// gets its next chunk when it returns the last, so a slow rank simply renders fewer tiles.
class Coordinator {
 public:
  Coordinator(ProcessGroup& c, const RenderParams& p, int tilesX, int ntiles, Accumulators& acc)
      : c_(c),
        p_(p),
        tilesX_(tilesX),
        ntiles_(ntiles),
        acc_(acc),
        threads_(size_t(c.size()), 0),
        nonFinite_(size_t(c.size()), 0),
        contacted_(size_t(c.size()), false),
        bytes0_(c.bytesSent) {}

  template <class RenderLocal>
  void pass(int s0, int s1, Progress* prog, const RenderLocal& renderLocal, tbb::task_arena& arena) {
    std::atomic<int> next{0};
    std::string failure;
    std::thread server([&] {
      try {
        serve(s0, s1, next, prog);
      } catch (const std::exception& e) {
        failure = e.what();
      }
    });
    auto t0 = std::chrono::steady_clock::now();
    try {
      arena.execute([&] {
        tbb::parallel_for(0, arena.max_concurrency(), 1, [&](int) {
          for (int t; (t = next.fetch_add(1)) < ntiles_;) {
            renderLocal(t);
            ++localTiles;
            if (prog) prog->add(uint64_t(s1 - s0));
          }
        });
      });
    } catch (const std::exception& e) {
      // The serving thread and the other ranks would wait for tiles that never come.
      c_.abort(std::string("distributed render: ") + e.what(), 1);
    }
    localBusy += secondsSince(t0);
    server.join();
    if (!failure.empty()) c_.abort("distributed render: " + failure, 1);
  }

  // Ends the workers and collects their counters; returns every rank's figures (rank 0's left
  // for the caller to fill).
  std::vector<RankStats> finish(RayCounters& rays, uint64_t& nonFinite) {
    std::vector<RankStats> ranks(size_t(c_.size()));
    Packer end;
    end.put(int32_t(0));
    for (int r = 1; r < c_.size(); ++r) {
      if (!contacted_[size_t(r)]) c_.recv(r, kTagResult, "a rank's first request for tiles");
      c_.send(r, kTagWork, end.bytes);
    }
    for (int r = 1; r < c_.size(); ++r) {
      std::string msg = c_.recv(r, kTagStats, "a rank's final figures");
      Unpacker in(msg);
      rays += in.get<RayCounters>();
      nonFinite += in.get<uint64_t>();
      ranks[size_t(r)] = in.get<RankStats>();
    }
    ranks[0].bytesSent = c_.bytesSent - bytes0_;
    return ranks;
  }

  // The other ranks' rejected samples so far (for checkpoints).
  uint64_t remoteNonFinite() const {
    uint64_t n = 0;
    for (uint64_t v : nonFinite_) n += v;
    return n;
  }

  double localBusy = 0;
  std::atomic<uint64_t> localTiles{0};

 private:
  void serve(int s0, int s1, std::atomic<int>& next, Progress* prog) {
    int outstanding = 0;
    Backoff backoff;
    auto lastHeard = std::chrono::steady_clock::now();
    for (;;) {
      while (!idle_.empty()) {
        int r = idle_.back();
        int chunk = std::max(1, threads_[size_t(r)]);
        int t0 = next.fetch_add(chunk);
        if (t0 >= ntiles_) break;
        int t1 = std::min(t0 + chunk, ntiles_);
        Packer w;
        w.put(int32_t(1)), w.put(int32_t(s0)), w.put(int32_t(s1)), w.put(int32_t(t1 - t0));
        for (int t = t0; t < t1; ++t) {
          w.put(int32_t(t));
          packTile(acc_, p_, t, tilesX_, w);
        }
        c_.send(r, kTagWork, w.bytes);
        idle_.pop_back();
        ++outstanding;
      }
      if (next.load() >= ntiles_ && outstanding == 0) return;
      int src = c_.probe(kTagResult);
      if (src < 0) {
        backoff.pause();
        if (outstanding > 0 && secondsSince(lastHeard) > c_.timeoutSeconds)
          c_.abort("no tiles came back for " + std::to_string(int(c_.timeoutSeconds)) + " s; a rank has hung", 1);
        continue;
      }
      backoff.reset();
      lastHeard = std::chrono::steady_clock::now();
      std::string msg = c_.recv(src, kTagResult, "a rank's tiles");
      Unpacker in(msg);
      threads_[size_t(src)] = in.get<int32_t>();
      nonFinite_[size_t(src)] = in.get<uint64_t>();
      contacted_[size_t(src)] = true;
      int n = in.get<int32_t>();
      if (n < 0 || n > ntiles_) throw Error("malformed tile message from rank " + std::to_string(src));
      for (int k = 0; k < n; ++k) {
        int t = in.get<int32_t>();
        if (t < 0 || t >= ntiles_) throw Error("malformed tile message from rank " + std::to_string(src));
        unpackTile(in, p_, t, tilesX_, acc_);
        if (prog) prog->add(uint64_t(s1 - s0));
      }
      if (n > 0) --outstanding;
      idle_.push_back(src);
    }
  }

  ProcessGroup& c_;
  const RenderParams& p_;
  int tilesX_, ntiles_;
  Accumulators& acc_;
  std::vector<int> threads_;
  std::vector<uint64_t> nonFinite_;  // rejected samples so far, per rank
  std::vector<bool> contacted_;
  std::vector<int> idle_;  // ranks waiting for tiles
  uint64_t bytes0_;
};

// A worker rank: renders the tiles it is sent on top of the sums that come with them
// (render_distributed.cpp).
RenderOutput renderWorker(const Scene& scene, const Integrator& integ, const RenderParams& p, size_t extraLayers);

}  // namespace vslcuts::render_detail
