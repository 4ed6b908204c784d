#include "integrator/path_tracer.h"

#include "scene/direct_light.h"

namespace vslcuts {

Spectrum PathTracer::Li(const Scene& scene, const Ray& cameraRay, Rng& rng, RayCounters& counters, Aovs* aovs) const {
  Sampler s(rng);
  return LiSampled(scene, cameraRay, s, counters, aovs);
}

Spectrum PathTracer::LiSampled(const Scene& scene, const Ray& cameraRay, Sampler& rng, RayCounters& counters,
                               Aovs* aovs) const {
  Spectrum L(0), beta(1);
  Ray ray = cameraRay;
  bool specularBounce = false;
  float prevPdf = 0;
  Vec3 prevP(0), prevN(0);  // the last vertex and its normal (for the light choice pmf)
  int depth = 0;
  const int maxDepth = params_.maxDepth < 0 ? kMaxBounces : std::min(params_.maxDepth, kMaxBounces);
  ++counters.cameraRays;
  for (;;) {
    SurfaceInteraction si;
    if (!scene.intersect(ray, &si)) {
      // The environment: in full where no light sample could have found it, else MIS-weighted.
      if (scene.lights.hasEnv())
        L += beta * scene.lights.envRadiance(ray.d) *
             (depth == 0 || specularBounce ? 1.0f : powerHeuristic(prevPdf, scene.lights.pdfEnv(ray.d)));
      break;
    }
    if (scene.lights.triLight[si.tri] >= 0) {
      Spectrum le = scene.lights.emitted(scene, si.tri, si.uv, si.frontFace);
      if (!isBlack(le)) {
        if (depth == 0 || specularBounce) {
          L += beta * le;
        } else {
          float pl = scene.lights.pdfArea(scene, si.tri, prevP, prevN, si.p, si.ng);
          L += beta * le * powerHeuristic(prevPdf, pl);
        }
      }
    }
    if (depth == maxDepth) break;
    ++depth;

    Frame frame;
    SurfaceBsdf bsdf = scene.bsdf(si, &frame);
    Vec3 wo = frame.toLocal(-ray.d);
    if (aovs && depth == 1) recordFirstHit(aovs, bsdf, frame, wo, si.t);
    // An interpolated normal can face away from the viewer on silhouettes: no reflection there.
    if (wo.z <= 0) break;
    rng.setDimension(kFirstBounceDim + uint32_t(depth - 1) * kDimsPerBounce);
    if (bsdf.hasNonDelta()) L += beta * sampleDirect(scene, si, bsdf, frame, wo, rng, counters);

    rng.setDimension(kFirstBounceDim + uint32_t(depth - 1) * kDimsPerBounce + 3);
    BsdfSample bs;
    float uc = rng.get1D();
    Vec2 u = rng.get2D();
    if (!bsdf.sample(wo, uc, u, &bs)) break;
    Vec3 wi = frame.toWorld(bs.wi);
    if (!sameSide(wi, si.ng, bs.wi, bsdf)) break;  // shading-normal leak through the surface
    beta *= bs.weight;
    specularBounce = bs.delta;
    prevPdf = bs.pdf;
    prevP = si.p;
    prevN = lightChoiceNormal(si, bsdf);
    ray = Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf};
    ++counters.bounceRays;
    if (depth >= params_.rrDepth) {
      const float survive = rouletteSurvival(beta);
      if (!(rng.get1D() < survive)) break;
      beta /= survive;
    }
    if (isBlack(beta)) break;
  }
  return L;
}

}  // namespace vslcuts
