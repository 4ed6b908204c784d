// Particle tracing from the real emitters into virtual lights (instant radiosity, Keller 1997).
//
// Paths start on an emitter chosen by power (cosine emission from area lights), scatter with the
// same BSDFs as the path tracer (adjoint shading-normal correction, Veach 1997 sec. 5.3) and end
// by Russian roulette. Every vertex with a non-delta lobe stores one virtual light carrying the
// light that arrived there; delta surfaces store nothing and the path goes on, and so do the
// sharp lobes (LightTraceParams::sharpAlpha). The emitter
// vertex itself stores nothing: direct light is computed exactly, virtual lights carry indirect
// light only. Paths are traced in batches with one RNG stream per path index and merged in path
// order until `count` lights are stored; the last path is kept whole, so a set can hold a few
// lights more than asked. Under MPI each batch is split over the ranks (see
// LightTraceParams::processes). Flux = path throughput / number of paths traced.
//
// | parameter | default | meaning                                                         |
// |-----------|---------|-----------------------------------------------------------------|
// | count     | 10000   | virtual lights to store (at least)                              |
// | maxDepth  | -1      | pbrt-style depth of the camera paths they serve: lights at light |
// |           |         | depth j >= maxDepth are not stored (they could never be used)   |
// | rrDepth   | 3       | light depth at which Russian roulette starts                    |
#pragma once

#include <vector>

#include "core/process_group.h"
#include "manylight/virtual_light.h"
#include "scene/scene.h"

namespace vslcuts {

struct LightTraceParams {
  size_t count = 10000;
  uint64_t seed = 0;
  int maxDepth = -1;
  int rrDepth = 3;
  int threads = 0;
  // Non-null: each batch of paths is traced in shares over the ranks and all-gathered, so every
  // rank ends with the set one process would trace (same paths, same order, bit for bit).
  ProcessGroup* processes = nullptr;
  size_t reserveExtra = 0;  // room for lights appended later (emitter samples), so the set moves once
  // Specular lobes narrower than this GGX/Ward alpha are path-traced by the many-light methods
  // (SurfaceBsdf::sharpPart): a light stored there carries the smooth part alone, and none is
  // stored where there is no smooth part. 0: none. The default, roughness 0.1, by measurement
  // (docs/benchmarks/sharp_lobes.md).
  float sharpAlpha = 0.01f;
};

struct VirtualLightSet {
  std::vector<VirtualLight> lights;
  uint64_t paths = 0;  // light paths traced (the flux normaliser)
  uint64_t rays = 0;
  double seconds = 0;
  bool anyGlossy = false;  // some light has a non-Lambertian lobe
};

VirtualLightSet traceVirtualLights(const Scene& scene, const LightTraceParams& params);

}  // namespace vslcuts
