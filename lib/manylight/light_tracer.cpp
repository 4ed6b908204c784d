#include "manylight/light_tracer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <type_traits>

#include "core/error.h"
#include "core/interrupt.h"
#include "core/rng.h"

namespace vslcuts {

namespace {

constexpr int kMaxLightDepth = 1024;

// One light path; returns the rays it traced.
uint64_t tracePath(const Scene& scene, const LightTraceParams& p, uint64_t pathIndex, std::vector<VirtualLight>& out) {
  Rng rng = Rng::forKey(p.seed ^ 0x6c696768745f7472ULL, pathIndex);
  EmissionSample es;
  float ul = rng.uniform();
  Vec2 up(rng.uniform(), rng.uniform()), ud(rng.uniform(), rng.uniform());
  if (!scene.lights.sampleEmission(scene, ul, up, ud, &es)) return 0;
  Spectrum beta = es.weight;
  Ray ray{glm::dot(es.n, es.n) > 0 ? offsetRayOrigin(es.p, es.n, es.d) : es.p, es.d, kInf};
  int maxStore = p.maxDepth < 0 ? kMaxLightDepth : p.maxDepth - 1;
  uint64_t rays = 0;
  for (uint32_t depth = 1; depth <= uint32_t(kMaxLightDepth); ++depth) {
    if (int(depth) > maxStore) break;
    SurfaceInteraction si;
    ++rays;
    if (!scene.intersect(ray, &si)) break;
    Frame frame;
    SurfaceBsdf bsdf = scene.bsdf(si, &frame);
    Vec3 wIn = frame.toLocal(-ray.d);
    if (wIn.z <= 0) break;
    // A sharp lobe emits nothing as a light: the camera paths trace it (many_light.h); the
    // light path goes on through the whole BSDF below.
    const bool sharp = bsdf.hasSharpLobe(p.sharpAlpha);
    const SurfaceBsdf emits = sharp ? bsdf.smoothPart() : bsdf;
    if (emits.hasNonDelta() && !(sharp && emits.isBlack())) {
      VirtualLight vl;
      vl.p = si.p;
      vl.frame = frame;
      vl.wIn = wIn;
      vl.bsdf = emits.r;
      vl.flux = beta;
      vl.ng = si.ng;
      vl.depth = uint16_t(depth);  // depth <= kMaxLightDepth
      if (!emits.hasTransmission()) {
        out.push_back(vl);
      } else {
        // A transmitting vertex becomes two reflection-only lights (bsdf.h): its reflection,
        // and its transmission as the mirrored lobe in the frame turned over, which emits
        // through the surface: f_t(wIn, w) = f'(wIn, flipZ(w)) and flipZ(local w) is w in the
        // flipped frame. The light's side (shadow-ray offsets) turns over with it.
        vl.bsdf = emits.reflection();
        if (vl.bsdf.hasNonDelta()) out.push_back(vl);
        if (emits.r.alphaX > 0) {
          vl.bsdf = emits.transmissionMirrored();
          vl.frame = frame.turnedOver();
          vl.ng = -si.ng;
          out.push_back(vl);
        }
      }
    }
    BsdfSample bs;
    float uc = rng.uniform();
    Vec2 u(rng.uniform(), rng.uniform());
    if (!bsdf.sample(wIn, uc, u, &bs)) break;
    Vec3 wOut = frame.toWorld(bs.wi);
    float ngOut = glm::dot(wOut, si.ng);
    if (!sameSide(wOut, si.ng, bs.wi, bsdf)) break;  // shading-normal leak through the surface
    // Adjoint BSDF with shading normals: |wIn.ns| |wOut.ng| / (|wIn.ng| |wOut.ns|).
    float ngIn = std::abs(glm::dot(-ray.d, si.ng));
    float corr = (wIn.z * std::abs(ngOut)) / std::max(ngIn * std::abs(bs.wi.z), 1e-12f);
    beta *= bs.weight * corr;
    ray = Ray{offsetRayOrigin(si.p, si.ng, wOut), wOut, kInf};
    if (int(depth) >= p.rrDepth) {
      float q = std::max(0.0f, 1.0f - maxComponent(beta / glm::max(es.weight, Spectrum(1e-30f))));
      if (rng.uniform() < q) break;
      beta /= 1.0f - q;
    }
    if (isBlack(beta) || !isFinite(beta)) break;
  }
  return rays;
}

// Every rank traced paths [size * r / ranks, size * (r + 1) / ranks) of the batch; afterwards
// every rank holds all of them, as if it had traced the batch alone.
void gatherShares(ProcessGroup& processes, size_t batch, std::vector<std::vector<VirtualLight>>& perPath,
                  std::vector<uint64_t>& rays) {
  static_assert(std::is_trivially_copyable_v<VirtualLight>, "virtual lights travel as bytes");
  const int ranks = processes.size(), me = processes.rank();
  Packer mine;
  for (size_t i = batch * size_t(me) / size_t(ranks); i < batch * size_t(me + 1) / size_t(ranks); ++i) {
    mine.put(rays[i]);
    mine.put(uint64_t(perPath[i].size()));
    mine.putBytes(perPath[i].data(), perPath[i].size() * sizeof(VirtualLight));
  }
  std::vector<std::string> all = processes.allgather(mine.bytes);
  for (int r = 0; r < ranks; ++r) {
    if (r == me) continue;
    Unpacker in(all[size_t(r)]);
    for (size_t i = batch * size_t(r) / size_t(ranks); i < batch * size_t(r + 1) / size_t(ranks); ++i) {
      rays[i] = in.get<uint64_t>();
      uint64_t n = in.get<uint64_t>();
      if (n > (uint64_t(1) << 20)) throw Error("malformed light-path share from rank " + std::to_string(r));
      perPath[i].resize(size_t(n));
      in.getBytes(perPath[i].data(), size_t(n) * sizeof(VirtualLight));
    }
  }
}

}  // namespace

VirtualLightSet traceVirtualLights(const Scene& scene, const LightTraceParams& p) {
  auto t0 = std::chrono::steady_clock::now();
  VirtualLightSet set;
  if (p.count == 0) return set;
  if (scene.lights.empty()) throw Error("no emitters to trace virtual lights from");
  tbb::task_arena arena(p.threads > 0 ? p.threads : tbb::task_arena::automatic);
  const size_t batch = 4096;
  // Reserved once (a path rarely stores more than a few lights past the count): growing by
  // doubling would hold the old and the new array at once, 2x the set at its peak.
  set.lights.reserve(p.count + 64 + p.reserveExtra);
  uint64_t next = 0;
  bool done = false;
  // A scene whose paths store nothing (e.g. all mirrors) must not loop forever.
  const uint64_t maxPaths = std::max<uint64_t>(uint64_t(p.count) * 1000, 1u << 20);
  while (!done && next < maxPaths) {
    checkInterrupt("light tracing");
    std::vector<std::vector<VirtualLight>> perPath(batch);
    std::vector<uint64_t> rays(batch, 0);
    // This rank's share of the batch (all of it in one process).
    const int ranks = p.processes ? p.processes->size() : 1, me = p.processes ? p.processes->rank() : 0;
    const size_t b0 = batch * size_t(me) / size_t(ranks), b1 = batch * size_t(me + 1) / size_t(ranks);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(b0, b1, 64), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) rays[i] = tracePath(scene, p, next + i, perPath[i]);
      });
    });
    if (p.processes) gatherShares(*p.processes, batch, perPath, rays);
    for (size_t i = 0; i < batch && !done; ++i) {
      set.paths++;
      set.rays += rays[i];
      for (VirtualLight& vl : perPath[i]) set.lights.push_back(vl);
      if (set.lights.size() >= p.count) done = true;
    }
    next += batch;
  }
  float inv = set.paths > 0 ? float(1.0 / double(set.paths)) : 0.0f;
  for (VirtualLight& vl : set.lights) {
    vl.flux *= inv;
    if (vl.bsdf.model != BsdfModel::Diffuse) set.anyGlossy = true;
  }
  set.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return set;
}

}  // namespace vslcuts
