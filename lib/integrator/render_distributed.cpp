// Distributed renders (RenderParams::processes, render_detail.h): the tiles' sums on the wire
// and the worker ranks' loop; rank 0's Coordinator is in the header.
#include <tbb/enumerable_thread_specific.h>

#include <functional>

#include "integrator/render_detail.h"

namespace vslcuts::render_detail {

namespace {
void forTilePixels(const RenderParams& p, int t, int tilesX, const std::function<void(int, int)>& f) {
  int x0 = (t % tilesX) * kTile, y0 = (t / tilesX) * kTile;
  for (int y = y0; y < std::min(y0 + kTile, p.height); ++y)
    for (int x = x0; x < std::min(x0 + kTile, p.width); ++x) f(x, y);
}
}  // namespace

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

// A worker rank: renders the tiles it is sent on top of the sums that come with them.
RenderOutput renderWorker(const Scene& scene, const Integrator& integ, const RenderParams& p, size_t extraLayers) {
  ProcessGroup& c = *p.processes;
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

}  // namespace vslcuts::render_detail
