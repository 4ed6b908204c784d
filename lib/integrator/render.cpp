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

namespace vslcuts {

namespace {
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

// Accumulates samples [s0, s1) of every pixel of a tile into double sums.
constexpr int kMaxGroup = 16;
constexpr uint64_t kGroupStream = uint64_t(1) << 62;  // the groups' streams, apart from the samples'

void renderTile(const Scene& scene, const Integrator& integ, const RenderParams& p, int tx, int ty,
                int s0, int s1, Accumulators& acc, ThreadCounters& tc) {
  const int group = std::clamp(integ.sampleGroup(), 1, kMaxGroup);
  int x0 = tx * kTile, y0 = ty * kTile;
  int x1 = std::min(x0 + kTile, p.width), y1 = std::min(y0 + kTile, p.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      if (p.pixelStride > 1 && (x % p.pixelStride || y % p.pixelStride)) continue;
      size_t pix = size_t(y) * p.width + x, a = acc.at(x, y);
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
          rays[k] = scene.camera.generateRay(x + rngs[k].uniform(), y + rngs[k].uniform(), p.width, p.height);
        }
        Rng groupRng = Rng::forKey(p.seed, pix, kGroupStream | uint64_t(g0));
        if (n == 1)
          L[0] = integ.Li(scene, rays[0], rngs[0], tc.rays, p.aovs ? &av[0] : nullptr);
        else
          integ.LiGroup(scene, rays, rngs, n, groupRng, tc.rays, p.aovs ? av : nullptr, L);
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
// Checkpoint format 2: magic, then (identity length, identity, width, height, aovs, samples
// done, non-finite count, the per-pixel sums) and an FNV-1a 64 checksum of all of that, so a
// truncated, tampered or bit-flipped file is refused rather than resumed.
constexpr char kMagic[8] = {'V', 'S', 'L', 'C', 'K', 'P', 'T', '2'};
constexpr int32_t kMaxCheckpointSpp = 1 << 24;  // the --spp limit

struct Fnv1a {
  uint64_t h = 0xcbf29ce484222325ULL;
  void add(const void* data, size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ULL;
  }
};

void writeCheckpoint(const RenderParams& p, const Accumulators& acc, int done, uint64_t nonFinite) {
  std::string tmp = p.checkpointPath + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw InputError(p.checkpointPath, "cannot write the checkpoint");
    f.write(kMagic, 8);
    Fnv1a sum;
    auto out = [&](const void* data, size_t n) {
      f.write(static_cast<const char*>(data), std::streamsize(n));
      sum.add(data, n);
    };
    auto put = [&](const auto& v) { out(&v, sizeof v); };
    auto blob = [&](const auto& v) { out(v.data(), v.size() * sizeof(v[0])); };
    put(uint64_t(p.identity.size()));
    out(p.identity.data(), p.identity.size());
    put(int32_t(p.width)), put(int32_t(p.height)), put(uint8_t(p.aovs)), put(int32_t(done));
    put(nonFinite);
    blob(acc.color);
    if (p.aovs) {
      blob(acc.normal), blob(acc.albedoDepth);
      for (const auto& e : acc.extra) blob(e);
    }
    uint64_t h = sum.h;
    f.write(reinterpret_cast<const char*>(&h), sizeof h);
    if (!f) throw InputError(p.checkpointPath, "cannot write the checkpoint (disk full?)");
  }
  // Atomic replace: an interruption while writing never leaves a half checkpoint.
  if (std::rename(tmp.c_str(), p.checkpointPath.c_str()) != 0)
    throw InputError(p.checkpointPath, "cannot replace the checkpoint");
}

// Returns the samples done, 0 when there is no checkpoint; throws when it does not match or is
// damaged (bad checksum, samples out of range, non-finite or negative sums).
int readCheckpoint(const RenderParams& p, Accumulators& acc, uint64_t* nonFinite) {
  std::ifstream f(p.checkpointPath, std::ios::binary);
  if (!f) return 0;
  char magic[8];
  if (!f.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0)
    throw InputError(p.checkpointPath, "not a vslcuts checkpoint (or one of an older format)");
  Fnv1a sum;
  auto in = [&](void* data, size_t n) {
    if (!f.read(static_cast<char*>(data), std::streamsize(n))) return false;
    sum.add(data, n);
    return true;
  };
  auto get = [&](auto& v) { return in(&v, sizeof v); };
  auto blob = [&](auto& v) { return in(v.data(), v.size() * sizeof(v[0])); };
  uint64_t idLen = 0;
  if (!get(idLen) || idLen > (1u << 20)) throw InputError(p.checkpointPath, "not a vslcuts checkpoint");
  std::string id(idLen, '\0');
  int32_t w = 0, h = 0, done = 0;
  uint8_t aovs = 0;
  if (!in(&id[0], idLen) || !get(w) || !get(h) || !get(aovs) || !get(done) || !get(*nonFinite))
    throw InputError(p.checkpointPath, "truncated checkpoint");
  if (id != p.identity || w != p.width || h != p.height || bool(aovs) != p.aovs)
    throw InputError(p.checkpointPath, "was made by a different render (scene, method, parameters, size or "
                                       "--aovs differ); remove it or choose another --checkpoint");
  bool ok = blob(acc.color);
  if (p.aovs) {
    ok = ok && blob(acc.normal) && blob(acc.albedoDepth);
    for (auto& e : acc.extra) ok = ok && blob(e);
  }
  uint64_t stored = 0;
  if (!ok || !f.read(reinterpret_cast<char*>(&stored), sizeof stored)) throw InputError(p.checkpointPath, "truncated checkpoint");
  if (stored != sum.h) throw InputError(p.checkpointPath, "damaged checkpoint (checksum mismatch)");
  if (done < 1 || done > kMaxCheckpointSpp)
    throw InputError(p.checkpointPath, "damaged checkpoint (" + std::to_string(done) + " samples done)");
  if (*nonFinite > uint64_t(done) * uint64_t(w) * uint64_t(h))
    throw InputError(p.checkpointPath, "damaged checkpoint (more rejected samples than samples)");
  for (const glm::dvec3& c : acc.color)
    if (!(c.x >= 0 && c.y >= 0 && c.z >= 0 && std::isfinite(c.x + c.y + c.z)))
      throw InputError(p.checkpointPath, "damaged checkpoint (a pixel sum is negative or not finite)");
  return done;
}
// Distributed renders (RenderParams::cluster). Messages: a worker's result/request (its thread
// count, then rendered tiles with their sums; none in its first request), rank 0's work (the
// pass's samples and tiles with their sums so far, or the end), and at the end the worker's
// counters and figures.
enum : int { kTagResult = 7101, kTagWork = 7102, kTagStats = 7103 };

void forTilePixels(const RenderParams& p, int t, int tilesX, const std::function<void(int, int)>& f) {
  int x0 = (t % tilesX) * kTile, y0 = (t / tilesX) * kTile;
  for (int y = y0; y < std::min(y0 + kTile, p.height); ++y)
    for (int x = x0; x < std::min(x0 + kTile, p.width); ++x) f(x, y);
}

// A tile's sums in pixel order: colour; with AOVs normal, albedo + depth and the extra layers.
void packTile(const Accumulators& acc, const RenderParams& p, int t, int tilesX, Packer& out) {
  forTilePixels(p, t, tilesX, [&](int x, int y) {
    size_t a = acc.at(x, y);
    out.put(acc.color[a]);
    if (p.aovs) {
      out.put(acc.normal[a]);
      out.put(acc.albedoDepth[a]);
      for (const auto& e : acc.extra) out.put(e[a]);
    }
  });
}
void unpackTile(Unpacker& in, const RenderParams& p, int t, int tilesX, Accumulators& acc) {
  forTilePixels(p, t, tilesX, [&](int x, int y) {
    size_t a = acc.at(x, y);
    acc.color[a] = in.get<glm::dvec3>();
    if (p.aovs) {
      acc.normal[a] = in.get<glm::dvec3>();
      acc.albedoDepth[a] = in.get<glm::dvec4>();
      for (auto& e : acc.extra) e[a] = in.get<double>();
    }
  });
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Rank 0's side: one shared tile counter per pass, drawn from by its own threads one tile at a
// time and by a serving thread in chunks (a rank's thread count) for the other ranks. A rank
// gets its next chunk when it returns the last, so a slow rank simply renders fewer tiles.
class Coordinator {
 public:
  Coordinator(Cluster& c, const RenderParams& p, int tilesX, int ntiles, Accumulators& acc)
      : c_(c), p_(p), tilesX_(tilesX), ntiles_(ntiles), acc_(acc), threads_(size_t(c.size()), 0),
        nonFinite_(size_t(c.size()), 0), contacted_(size_t(c.size()), false), bytes0_(c.bytesSent) {}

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

  Cluster& c_;
  const RenderParams& p_;
  int tilesX_, ntiles_;
  Accumulators& acc_;
  std::vector<int> threads_;
  std::vector<uint64_t> nonFinite_;  // rejected samples so far, per rank
  std::vector<bool> contacted_;
  std::vector<int> idle_;  // ranks waiting for tiles
  uint64_t bytes0_;
};

// A worker rank: renders the tiles it is sent on top of the sums that come with them.
RenderOutput renderWorker(const Scene& scene, const Integrator& integ, const RenderParams& p, size_t extraLayers) {
  Cluster& c = *p.cluster;
  const uint64_t bytes0 = c.bytesSent;
  tbb::task_arena arena(p.threads > 0 ? p.threads : tbb::task_arena::automatic);
  tbb::enumerable_thread_specific<ThreadCounters> counters;
  const int tilesX = (p.width + kTile - 1) / kTile;
  RankStats rs;
  rs.threads = arena.max_concurrency();
  Packer request;
  request.put(int32_t(rs.threads)), request.put(uint64_t(0)), request.put(int32_t(0));
  c.send(0, kTagResult, request.bytes);
  auto start = std::chrono::steady_clock::now();
  for (;;) {
    std::string msg = c.recv(0, kTagWork, "tiles from rank 0");
    Unpacker in(msg);
    if (in.get<int32_t>() == 0) break;
    int s0 = in.get<int32_t>(), s1 = in.get<int32_t>(), n = in.get<int32_t>();
    std::vector<int> tiles(size_t(std::max(n, 0)));
    std::vector<Accumulators> bufs(tiles.size());
    for (size_t k = 0; k < tiles.size(); ++k) {
      tiles[k] = in.get<int32_t>();
      Accumulators& b = bufs[k];
      b.allocate(size_t(kTile) * kTile, p.aovs, extraLayers);
      b.ox = (tiles[k] % tilesX) * kTile, b.oy = (tiles[k] / tilesX) * kTile, b.stride = kTile;
      unpackTile(in, p, tiles[k], tilesX, b);
    }
    auto t0 = std::chrono::steady_clock::now();
    arena.execute([&] {
      tbb::parallel_for(0, n, 1, [&](int k) {
        renderTile(scene, integ, p, tiles[size_t(k)] % tilesX, tiles[size_t(k)] / tilesX, s0, s1, bufs[size_t(k)],
                   counters.local());
      });
    });
    rs.busySeconds += secondsSince(t0);
    rs.tiles += uint64_t(n);
    uint64_t nonFinite = 0;
    for (const ThreadCounters& t : counters) nonFinite += t.nonFinite;
    Packer out;
    out.put(int32_t(rs.threads)), out.put(nonFinite), out.put(int32_t(n));
    for (size_t k = 0; k < tiles.size(); ++k) {
      out.put(int32_t(tiles[k]));
      packTile(bufs[k], p, tiles[k], tilesX, out);
    }
    c.send(0, kTagResult, out.bytes);
  }
  ThreadCounters total;
  for (const ThreadCounters& t : counters) {
    total.rays += t.rays;
    total.nonFinite += t.nonFinite;
  }
  rs.bytesSent = c.bytesSent - bytes0;
  Packer st;
  st.put(total.rays), st.put(total.nonFinite), st.put(rs);
  c.send(0, kTagStats, st.bytes);
  RenderOutput out;
  out.stats.seconds = secondsSince(start);
  return out;
}

// The mean images of `done` samples per pixel from the sums (only the colour when colourOnly).
void writeImages(const Accumulators& acc, const RenderParams& p, int done, std::vector<std::string> names,
                 RenderOutput& out, bool colourOnly = false) {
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

}  // namespace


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
  const bool distributed = p.cluster && p.cluster->size() > 1;
  if (distributed && p.cluster->rank() != 0) return renderWorker(scene, integ, p, extraLayers);
  Accumulators acc;
  acc.allocate(npix, p.aovs, extraLayers);
  acc.stride = p.width;
  int tilesX = (p.width + kTile - 1) / kTile, tilesY = (p.height + kTile - 1) / kTile;
  int ntiles = tilesX * tilesY;
  tbb::enumerable_thread_specific<ThreadCounters> counters;
  auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };

  tbb::task_arena arena(p.threads > 0 ? p.threads : tbb::task_arena::automatic);
  std::unique_ptr<Coordinator> coord;
  if (distributed) coord = std::make_unique<Coordinator>(*p.cluster, p, tilesX, ntiles, acc);
  int done = 0;
  uint64_t resumedNonFinite = 0;
  if (p.resume && !p.checkpointPath.empty()) done = readCheckpoint(p, acc, &resumedNonFinite);
  const int resumed = done;
  double lastCheckpoint = 0;
  // After every pass: a checkpoint when one is due; true when the render must stop early.
  auto afterPass = [&] {
    bool stop = interruptRequested();
    if (!p.checkpointPath.empty() && (stop || elapsed() - lastCheckpoint >= p.checkpointSeconds)) {
      uint64_t nf = resumedNonFinite + (coord ? coord->remoteNonFinite() : 0);
      for (const ThreadCounters& c : counters) nf += c.nonFinite;
      writeCheckpoint(p, acc, done, nf);
      lastCheckpoint = elapsed();
    }
    return stop;
  };
  bool interrupted = false;
  auto pass = [&](int s0, int s1, Progress* prog) {
    if (coord) {
      coord->pass(s0, s1, prog, [&](int t) {
        renderTile(scene, integ, p, t % tilesX, t / tilesX, s0, s1, acc, counters.local());
      }, arena);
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
  };

  if (p.timeBudget > 0) {
    Progress prog(std::string("render ") + integ.name(), uint64_t(std::ceil(p.timeBudget * 10)),
                  p.quiet);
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
    Progress prog(std::string("render ") + integ.name(), uint64_t(ntiles) * p.spp, p.quiet);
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
  if (!p.checkpointPath.empty() && !interrupted) {
    uint64_t nf = resumedNonFinite + (coord ? coord->remoteNonFinite() : 0);
    for (const ThreadCounters& c : counters) nf += c.nonFinite;
    writeCheckpoint(p, acc, done, nf);
  }

  RenderOutput out;
  if (coord) {
    double busy = coord->localBusy;
    uint64_t localTiles = coord->localTiles.load();
    std::vector<RankStats> ranks = coord->finish(out.stats.rays, out.stats.nonFinite);
    ranks[0].threads = arena.max_concurrency();
    ranks[0].tiles = localTiles;
    ranks[0].busySeconds = busy;
    out.stats.ranks = ranks;
  }
  out.stats.interrupted = interrupted;
  out.stats.resumedSpp = resumed;
  out.stats.nonFinite += resumedNonFinite;
  out.stats.seconds = elapsed();
  out.stats.spp = done;
  out.stats.samples = uint64_t(npix) * done;
  for (const ThreadCounters& c : counters) {
    out.stats.rays += c.rays;
    out.stats.nonFinite += c.nonFinite;
  }
  writeImages(acc, p, done, integ.aovNames(), out);
  return out;
}

RenderOutput renderIterations(const Scene& scene, IterationSource& source, const RenderParams& pIn) {
  RenderParams p = pIn;
  resolveResolution(scene, p);
  if (p.spp < 1) throw InputError("--spp", "an iteration needs at least one sample per pixel");
  if (p.iterations <= 0 && !(p.timeBudget > 0)) p.iterations = 1;
  const size_t npix = size_t(p.width) * p.height;
  const size_t extraLayers = std::min(source.aovNames().size(), size_t(kAovSlots));
  Cluster* cluster = p.cluster && p.cluster->size() > 1 ? p.cluster : nullptr;
  const bool lead = !cluster || cluster->rank() == 0;
  Accumulators acc;
  int done = 0;
  uint64_t resumedNonFinite = 0;
  if (lead) {
    acc.allocate(npix, p.aovs, extraLayers);
    acc.stride = p.width;
    if (p.resume && !p.checkpointPath.empty()) done = readCheckpoint(p, acc, &resumedNonFinite);
    if (done % p.spp != 0)
      throw InputError(p.checkpointPath, "holds " + std::to_string(done) + " samples per pixel, not whole iterations of " +
                                             std::to_string(p.spp) + " (--spp is the samples of one iteration)");
  }
  const int tilesX = (p.width + kTile - 1) / kTile, tilesY = (p.height + kTile - 1) / kTile;
  const int ntiles = tilesX * tilesY;
  const int startIteration = done / p.spp;
  tbb::enumerable_thread_specific<ThreadCounters> counters;
  tbb::task_arena arena(p.threads > 0 ? p.threads : tbb::task_arena::automatic);
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return secondsSince(t0); };
  RenderOutput out;
  if (cluster) out.stats.ranks.resize(size_t(cluster->size()));
  std::unique_ptr<Progress> prog;
  if (lead)
    prog = std::make_unique<Progress>(
        "render " + std::string(source.progressive() ? "progressive" : "iterations"),
        p.timeBudget > 0 ? uint64_t(std::ceil(p.timeBudget * 10)) : uint64_t(std::max(0, p.iterations - startIteration)),
        p.quiet);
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
    if (cluster) {
      Packer m;
      m.put(next);
      const std::string bytes = cluster->broadcast(m.bytes, 0);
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
      if (cluster || done == 0) throw;
      interrupted = true;
      break;
    }
    const double prepared = elapsed();
    if (!lead) {
      renderWorker(scene, *integ, p, extraLayers);
      continue;
    }
    std::unique_ptr<Coordinator> coord;
    if (cluster) coord = std::make_unique<Coordinator>(*cluster, p, tilesX, ntiles, acc);
    const int s0 = next * p.spp, s1 = s0 + p.spp;
    // Passes of a few samples: Ctrl-C stops within one of them.
    const int step = std::max(1, std::min(p.spp, 8));
    for (int a = s0; a < s1 && !interrupted;) {
      const int b = std::min(s1, a + step);
      if (coord) {
        coord->pass(a, b, nullptr, [&](int t) {
          renderTile(scene, *integ, p, t % tilesX, t / tilesX, a, b, acc, counters.local());
        }, arena);
      } else {
        arena.execute([&] {
          tbb::parallel_for(tbb::blocked_range<int>(0, ntiles, 1), [&](const tbb::blocked_range<int>& r) {
            for (int t = r.begin(); t < r.end(); ++t)
              renderTile(scene, *integ, p, t % tilesX, t / tilesX, a, b, acc, counters.local());
          });
        });
      }
      done = a = b;
      interrupted = interruptRequested();
    }
    if (coord) {
      const double busy = coord->localBusy;
      const uint64_t localTiles = coord->localTiles.load();
      std::vector<RankStats> ranks = coord->finish(out.stats.rays, out.stats.nonFinite);
      ranks[0].threads = arena.max_concurrency();
      ranks[0].tiles = localTiles;
      ranks[0].busySeconds = busy;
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
    uint64_t nonFinite = resumedNonFinite + out.stats.nonFinite;
    for (const ThreadCounters& c : counters) nonFinite += c.nonFinite;
    if (!p.checkpointPath.empty()) writeCheckpoint(p, acc, done, nonFinite);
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
  out.stats.spp = done;
  out.stats.samples = uint64_t(npix) * uint64_t(done - startIteration * p.spp);
  for (const ThreadCounters& c : counters) {
    out.stats.rays += c.rays;
    out.stats.nonFinite += c.nonFinite;
  }
  writeImages(acc, p, done, source.aovNames(), out);
  return out;
}

}  // namespace vslcuts
