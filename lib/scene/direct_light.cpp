#include "scene/direct_light.h"

namespace vslcuts {

namespace {
// One light sample's estimate f L |cos| w / pdf with visibility; w is the power heuristic
// against BSDF sampling (1 for delta lights).
Spectrum lightSampleEstimate(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                             const Frame& frame, const Vec3& wo, const LightSample& ls, RayCounters& counters) {
  Vec3 wi = frame.toLocal(ls.wi);
  if (!sameSide(ls.wi, si.ng, wi, bsdf)) return Spectrum(0);
  Spectrum f = bsdf.eval(wo, wi);
  if (isBlack(f)) return Spectrum(0);
  ++counters.shadowRays;
  bool vis;
  if (ls.delta || ls.infinite) {
    Vec3 o = offsetRayOrigin(si.p, si.ng, ls.wi);
    float tMax = std::isfinite(ls.dist) ? segmentEnd(ls.dist, ls.p) : kInf;
    vis = !scene.occluded(o, ls.wi, tMax);
  } else {
    vis = scene.visible(si.p, si.ng, ls.p, ls.n);
  }
  if (!vis) return Spectrum(0);
  float w = ls.delta ? 1.0f : powerHeuristic(ls.pdf, bsdf.pdf(wo, wi));
  return f * ls.L * (std::abs(wi.z) * w / ls.pdf);
}
// The BSDF half of MIS: a non-delta sample that leaves on the side light may come from, with
// its world direction; false when there is none.
bool bsdfSampleForMis(const SurfaceInteraction& si, const SurfaceBsdf& bsdf, const Frame& frame, const Vec3& wo,
                      Sampler& rng, BsdfSample* bs, Vec3* wi) {
  float uc = rng.get1D();
  Vec2 u = rng.get2D();
  if (!bsdf.sample(wo, uc, u, bs) || bs->delta) return false;
  *wi = frame.toWorld(bs->wi);
  return sameSide(*wi, si.ng, bs->wi, bsdf);
}
}  // namespace

Spectrum sampleDirect(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf, const Frame& frame,
                      const Vec3& wo, Sampler& rng, RayCounters& counters) {
  LightSample ls;
  float ul = rng.get1D();
  Vec2 u = rng.get2D();
  if (!scene.lights.sample(scene, si.p, lightChoiceNormal(si, bsdf), ul, u, &ls)) return Spectrum(0);
  return lightSampleEstimate(scene, si, bsdf, frame, wo, ls, counters);
}

Spectrum directLighting(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf, const Frame& frame,
                        const Vec3& wo, Sampler& rng, RayCounters& counters) {
  Spectrum L = sampleDirect(scene, si, bsdf, frame, wo, rng, counters);
  BsdfSample bs;
  Vec3 wi;
  if (!bsdfSampleForMis(si, bsdf, frame, wo, rng, &bs, &wi)) return L;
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

Spectrum environmentLighting(const Scene& scene, const SurfaceInteraction& si, const SurfaceBsdf& bsdf,
                             const Frame& frame, const Vec3& wo, Sampler& rng, RayCounters& counters) {
  const LightSet& lights = scene.lights;
  if (!lights.hasEnv()) return Spectrum(0);
  // The light technique's density of a direction is the environment's own (no light choice).
  Spectrum L(0);
  {
    Vec2 u = rng.get2D();
    float pdf;
    Vec3 w = lights.sampleEnvDirection(u, &pdf);
    if (pdf > 0) {
      LightSample ls;
      ls.wi = w;
      ls.dist = kInf;
      ls.L = lights.envRadiance(w);
      ls.pdf = pdf;
      ls.infinite = true;
      if (!isBlack(ls.L)) L += lightSampleEstimate(scene, si, bsdf, frame, wo, ls, counters);
    }
  }
  BsdfSample bs;
  Vec3 wi;
  if (!bsdfSampleForMis(si, bsdf, frame, wo, rng, &bs, &wi)) return L;
  ++counters.bounceRays;
  if (scene.occluded(offsetRayOrigin(si.p, si.ng, wi), wi, kInf)) return L;
  return L + bs.weight * lights.envRadiance(wi) * powerHeuristic(bs.pdf, lights.envDirectionPdf(wi));
}

}  // namespace vslcuts
