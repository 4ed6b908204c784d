#include "integrator/direct_light.h"

namespace vslcuts {

Spectrum sampleDirect(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                      const Frame& frame, const Vec3& wo, Rng& rng, RayCounters& counters) {
  LightSample ls;
  float ul = rng.uniform();
  Vec2 u(rng.uniform(), rng.uniform());
  if (!scene.lights.sample(scene, si.p, lightChoiceNormal(si, bsdf), ul, u, &ls)) return Spectrum(0);
  Vec3 wi = frame.toLocal(ls.wi);
  if (!sameSide(ls.wi, si.ng, wi, bsdf)) return Spectrum(0);
  Spectrum f = bsdf.eval(wo, wi);
  if (isBlack(f)) return Spectrum(0);
  ++counters.shadowRays;
  bool vis;
  if (ls.delta || ls.infinite) {
    Vec3 o = offsetRayOrigin(si.p, si.ng, ls.wi);
    float tMax = std::isfinite(ls.dist) ? ls.dist * (1 - 1e-4f) : kInf;
    vis = !scene.occluded(o, ls.wi, tMax);
  } else {
    vis = scene.visible(si.p, si.ng, ls.p, ls.n);
  }
  if (!vis) return Spectrum(0);
  float w = ls.delta ? 1.0f : powerHeuristic(ls.pdf, bsdf.pdf(wo, wi));
  return f * ls.L * (std::abs(wi.z) * w / ls.pdf);
}

Spectrum directLighting(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                        const Frame& frame, const Vec3& wo, Rng& rng, RayCounters& counters) {
  Spectrum L = sampleDirect(scene, si, bsdf, frame, wo, rng, counters);
  BsdfSample bs;
  float uc = rng.uniform();
  Vec2 u(rng.uniform(), rng.uniform());
  if (!bsdf.sample(wo, uc, u, &bs) || bs.delta) return L;
  Vec3 wi = frame.toWorld(bs.wi);
  if (!sameSide(wi, si.ng, bs.wi, bsdf)) return L;
  SurfaceInteraction hit;
  ++counters.bounceRays;
  if (!scene.intersect(Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf}, &hit)) {
    // Escaped: the environment, MIS-weighted against its light sample.
    if (scene.lights.hasEnv())
      L += bs.weight * scene.lights.envRadiance(wi) * powerHeuristic(bs.pdf, scene.lights.pdfEnv(wi));
    return L;
  }
  if (scene.lights.triLight[hit.tri] < 0) return L;
  Spectrum le = scene.lights.emitted(scene, hit.tri, hit.uv, hit.frontFace);
  if (isBlack(le)) return L;
  float pl = scene.lights.pdfArea(scene, hit.tri, si.p, lightChoiceNormal(si, bsdf), hit.p, hit.ng);
  return L + bs.weight * le * powerHeuristic(bs.pdf, pl);
}

}  // namespace vslcuts
