// Direct light from the real emitters (area and punctual lights) at a surface point: the path
// tracer's next-event estimation and the many-light methods' exact direct term.
#pragma once

#include "core/counters.h"
#include "core/rng.h"
#include "core/sampler.h"
#include "scene/scene.h"

namespace vslcuts {

// Direct light at a surface point from the real emitters: one light sample (MIS-weighted against
// the BSDF for area lights). Shared by the path tracer and the many-light methods.
Spectrum sampleDirect(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf, const Frame& frame,
                      const Vec3& woLocal, Sampler& sampler, RayCounters& counters);

// Full direct light at a non-delta surface point: one light sample and one BSDF sample, both
// MIS-weighted (the BSDF sample's ray is traced to find an emitter).
Spectrum directLighting(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf, const Frame& frame,
                        const Vec3& woLocal, Sampler& sampler, RayCounters& counters);

// The environment's light alone at a non-delta surface point (the other emitters are lights of
// the cut, `--direct cut`): one direction drawn by the environment's own density and one BSDF
// sample, MIS-weighted between the two (power heuristic); a BSDF ray that hits anything counts
// nothing here.
Spectrum environmentLighting(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                             const Frame& frame, const Vec3& woLocal, Sampler& sampler, RayCounters& counters);

// The same on a path's own stream (each value its next output).
inline Spectrum sampleDirect(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                             const Frame& frame, const Vec3& woLocal, Rng& rng, RayCounters& counters) {
  Sampler s(rng);
  return sampleDirect(scene, si, bsdf, frame, woLocal, s, counters);
}
inline Spectrum directLighting(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                               const Frame& frame, const Vec3& woLocal, Rng& rng, RayCounters& counters) {
  Sampler s(rng);
  return directLighting(scene, si, bsdf, frame, woLocal, s, counters);
}
inline Spectrum environmentLighting(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                                    const Frame& frame, const Vec3& woLocal, Rng& rng, RayCounters& counters) {
  Sampler s(rng);
  return environmentLighting(scene, si, bsdf, frame, woLocal, s, counters);
}

// The receiver normal for the light choice: none (a point in space) where light may also arrive
// from below, so the emitter tree does not rule out lights behind a transmitting surface.
inline Vec3 lightChoiceNormal(const SurfaceInteraction& si, const SurfaceBsdf& bsdf) {
  return bsdf.hasTransmission() && bsdf.r.alphaX > 0 ? Vec3(0) : si.ng;
}

inline float powerHeuristic(float a, float b) {
  float a2 = a * a, b2 = b * b;
  return a2 + b2 > 0 ? a2 / (a2 + b2) : 0.0f;
}

}  // namespace vslcuts
