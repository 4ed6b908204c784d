#include "integrator/many_light.h"

#include <algorithm>

#include "integrator/path_tracer.h"
#include "manylight/group_cut.h"

namespace vslcuts {

const char* ManyLightIntegrator::name() const {
  bool vsl = params_.method == ManyLightMethod::Vsl;
  if (params_.cuts) return vsl ? "vsl-cuts" : "vpl-cuts";
  return vsl ? "vsl" : "vpl";
}

ManyLightIntegrator::ManyLightIntegrator(const Scene& scene, std::vector<VirtualLight> lights,
                                         const ManyLightParams& p)
    : lights_(std::move(lights)), params_(p) {
  bool vpl = p.method == ManyLightMethod::Vpl;
  if (p.cuts && p.maxDepth >= 0) {
    // A tree cannot skip lights per pixel: keep those that can serve a first hit (depth 1).
    // Points behind mirrors (depth > 1) then use lights one level deeper than --max-depth allows.
    size_t before = lights_.size();
    lights_.erase(std::remove_if(lights_.begin(), lights_.end(),
                                 [&](const VirtualLight& l) { return int(l.depth) + 1 > p.maxDepth; }),
                  lights_.end());
    droppedForDepth_ = before - lights_.size();
  }
  if (vpl && p.vpl.diffuseEmission)
    for (VirtualLight& l : lights_) l.bsdf = Bsdf::lambert(l.bsdf.diffuse);
  clamp_ = p.vpl.clamp;
  if (vpl && p.vpl.clampMode != ClampMode::None && !(clamp_ > 0)) {
    // Automatic clamp: what an average light gives at distance d_c on a white Lambertian receiver
    // at normal incidence, Phi_avg / (pi^2 d_c^2) (Lambert at both ends); b = 1 / d_c^2.
    double dc = std::max(1e-6, double(p.vpl.clampDistance) * scene.bounds().diagonal());
    double flux = 0;
    for (const VirtualLight& l : lights_) flux += luminance(l.flux);
    double avg = lights_.empty() ? 0.0 : flux / double(lights_.size());
    clamp_ = p.vpl.clampMode == ClampMode::Geometry ? float(1.0 / (dc * dc))
                                                    : float(avg / (kPi * kPi * dc * dc));
  }
  if (p.cuts && lights_.size() > p.treeThreshold)
    tree_ = std::make_unique<LightTree>(lights_, scene.bounds().diagonal(), p.seed, p.treeBuild);
}

Spectrum ManyLightIntegrator::evalLight(const Scene& scene, const VirtualLight& l,
                                        const SurfaceInteraction& si, const Bsdf& bsdf,
                                        const Frame& frame, const Vec3& wo, Rng& rng,
                                        RayCounters& counters, VslStats& vs) const {
  ++counters.lightPairs;
  Spectrum c;
  if (params_.method == ManyLightMethod::Vsl) {
    c = vslContribution(l, si.p, frame, bsdf, wo, params_.vsl, rng, &vs);
  } else if (params_.vpl.clampMode == ClampMode::Geometry) {
    Vec3 d = l.p - si.p;
    float d2 = glm::dot(d, d);
    if (!(d2 > 0)) return Spectrum(0);
    Vec3 w = d / std::sqrt(d2);
    Vec3 wx = frame.toLocal(w), wl = l.frame.toLocal(-w);
    if (wx.z <= 0 || wl.z <= 0) return Spectrum(0);
    float g = std::min(wx.z * wl.z / d2, clamp_);
    c = l.flux * bsdf.eval(wo, wx) * l.bsdf.eval(l.wIn, wl) * g;
  } else {
    c = vplContribution(l, si.p, frame, bsdf, wo);
    if (params_.vpl.clampMode == ClampMode::Term) {
      float lum = luminance(c);
      if (lum > clamp_) c *= clamp_ / lum;
    }
  }
  if (isBlack(c)) return c;
  ++counters.shadowRays;
  return scene.visible(si.p, si.ng, l.p, l.ng) ? c : Spectrum(0);
}

Spectrum ManyLightIntegrator::indirect(const Scene& scene, const SurfaceInteraction& si,
                                       const Bsdf& bsdf, const Frame& frame, const Vec3& wo,
                                       int depth, Rng& rng, RayCounters& counters,
                                       float* cutSize, float known) const {
  VslStats vs;
  glm::dvec3 sum(0);
  if (tree_) {
    CutPoint pt{si.p, frame, wo, &bsdf};
    CutStats cs;
    auto eval = [&](uint32_t i) { return evalLight(scene, lights_[i], si, bsdf, frame, wo, rng, counters, vs); };
    sum = glm::dvec3(evaluateCut(*tree_, pt, params_.method == ManyLightMethod::Vsl, params_.cut,
                                 eval, rng, cs, known));
    counters.cuts += cs.cuts;
    counters.cutsCapped += cs.capped;
    counters.cutNodes += cs.cutNodes;
    if (cutSize) *cutSize = float(cs.cutNodes);
    counters.maxCutSize = std::max(counters.maxCutSize, cs.maxCutSize);
  } else {
    for (const VirtualLight& l : lights_) {
      if (params_.maxDepth >= 0 && int(l.depth) + depth > params_.maxDepth) continue;
      sum += glm::dvec3(evalLight(scene, l, si, bsdf, frame, wo, rng, counters, vs));
    }
  }
  counters.misRounds += vs.rounds;
  counters.vplFallbacks += vs.vplFallbacks;
  counters.closedForm += vs.closedForm;
  return Spectrum(sum);
}

ManyLightIntegrator::Slack ManyLightIntegrator::cutSlack(const Scene& scene, int width, int height,
                                                      int pixels) const {
  Slack out;
  if (!tree_ || pixels <= 0) return out;
  int n = std::max(1, int(std::lround(std::sqrt(double(pixels)))));
  std::vector<float> ratios, exact(lights_.size());
  bool vsl = params_.method == ManyLightMethod::Vsl;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      Ray ray = scene.camera.generateRay((i + 0.5f) * width / n, (j + 0.5f) * height / n, width, height);
      SurfaceInteraction si;
      if (!scene.intersect(ray, &si)) continue;
      Frame frame;
      Bsdf bsdf = scene.bsdf(si, &frame);
      Vec3 wo = frame.toLocal(-ray.d);
      if (wo.z <= 0 || !bsdf.hasNonDelta()) continue;
      // Exact per-light values: the VSL estimator with many rounds (its noise only blurs the
      // ratios), the VPL term as it is.
      VslParams vp = params_.vsl;
      vp.minRounds = vp.maxRounds = 16;
      Rng rng = Rng::forKey(0x736c61636bULL, uint64_t(j), uint64_t(i));
      for (size_t k = 0; k < lights_.size(); ++k)
        exact[k] = luminance(vsl ? vslContribution(lights_[k], si.p, frame, bsdf, wo, vp, rng)
                                 : vplContribution(lights_[k], si.p, frame, bsdf, wo));
      CutPoint pt{si.p, frame, wo, &bsdf};
      vslcuts::cutSlack(*tree_, pt, vsl, params_.cut, exact, &ratios);
      ++out.points;
    }
  out.nodes = ratios.size();
  if (ratios.empty()) return out;
  auto quantile = [&](double q) {
    size_t k = std::min(ratios.size() - 1, size_t(q * double(ratios.size())));
    std::nth_element(ratios.begin(), ratios.begin() + long(k), ratios.end());
    return double(ratios[k]);
  };
  out.median = quantile(0.5);
  out.p90 = quantile(0.9);
  return out;
}

Spectrum ManyLightIntegrator::Li(const Scene& scene, const Ray& cameraRay, Rng& rng,
                                 RayCounters& counters, Aovs* aovs) const {
  return tracePath(scene, cameraRay, rng, counters, aovs, nullptr);
}

Spectrum ManyLightIntegrator::tracePath(const Scene& scene, const Ray& cameraRay, Rng& rng,
                                        RayCounters& counters, Aovs* aovs,
                                        std::vector<GatherRecord>* deferred) const {
  Spectrum L(0), beta(1);
  Ray ray = cameraRay;
  int depth = 0;
  const int maxDepth = params_.maxDepth < 0 ? PathTracer::kMaxBounces : params_.maxDepth;
  ++counters.cameraRays;
  for (;;) {
    SurfaceInteraction si;
    if (!scene.intersect(ray, &si)) break;
    // Reached only at depth 0 or after delta bounces: emission counts in full.
    Spectrum Le(0);
    if (scene.lights.triLight[si.tri] >= 0) Le = scene.lights.emitted(scene, si.tri, si.uv, si.frontFace);
    L += beta * Le;
    if (depth == maxDepth) break;
    ++depth;
    Frame frame;
    Bsdf bsdf = scene.bsdf(si, &frame);
    Vec3 wo = frame.toLocal(-ray.d);
    if (aovs && depth == 1) recordFirstHit(aovs, bsdf, frame, wo, si.t);
    if (wo.z <= 0) break;
    if (bsdf.hasNonDelta()) {
      Spectrum direct = directLighting(scene, si, bsdf, frame, wo, rng, counters);
      L += beta * direct;
      // The cut's Weber threshold sees everything known at this point (its direct light and
      // emission), not only the indirect sum it estimates.
      if (deferred) {
        deferred->push_back({si, bsdf, frame, wo, beta, luminance(beta * (direct + Le)), depth});
      } else {
        L += beta * indirect(scene, si, bsdf, frame, wo, depth, rng, counters,
                             aovs && depth == 1 ? &aovs->cutSize : nullptr, luminance(direct + Le));
      }
    }
    if (!bsdf.hasDeltaLobe()) break;
    // The mirror lobe is followed deterministically, weighted by its Fresnel term.
    beta *= schlick(bsdf.specular, bsdf.f90, wo.z);
    Vec3 wi = frame.toWorld(Vec3(-wo.x, -wo.y, wo.z));
    if (glm::dot(wi, si.ng) <= 0 || isBlack(beta)) break;
    ray = Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf};
    ++counters.bounceRays;
  }
  return L;
}

int ManyLightIntegrator::sampleGroup() const {
  return tree_ && !params_.cut.stochastic ? std::max(1, params_.cut.group) : 1;
}

void ManyLightIntegrator::LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& groupRng,
                                  RayCounters& counters, Aovs* aovs, Spectrum* out) const {
  if (sampleGroup() == 1) {
    Integrator::LiGroup(scene, rays, rngs, n, groupRng, counters, aovs, out);
    return;
  }
  // Every sample's emission and direct light as usual; its shading points wait for one cut
  // shared by the group (manylight/group_cut.h), whose sum is spread evenly over the samples.
  thread_local std::vector<GatherRecord> recs;
  thread_local std::vector<GatherPoint> pts;
  recs.clear();
  pts.clear();
  for (int k = 0; k < n; ++k)
    out[k] = tracePath(scene, rays[k], rngs[k], counters, aovs ? &aovs[k] : nullptr, &recs);
  if (recs.empty()) return;
  float known = 0;
  for (const GatherRecord& r : recs) {
    pts.push_back({CutPoint{r.si.p, r.frame, r.wo, &r.bsdf}, r.beta});
    known += r.known;
  }
  VslStats vs;
  CutStats cs;
  auto eval = [&](uint32_t light, uint32_t point) {
    const GatherRecord& r = recs[point];
    return evalLight(scene, lights_[light], r.si, r.bsdf, r.frame, r.wo, groupRng, counters, vs);
  };
  Spectrum sum = evaluateGroupCut(*tree_, pts, params_.method == ManyLightMethod::Vsl, params_.cut, eval,
                                  groupRng, cs, known);
  for (int k = 0; k < n; ++k) {
    out[k] += sum / float(n);
    if (aovs) aovs[k].cutSize = float(cs.cutNodes);
  }
  counters.cuts += cs.cuts;
  counters.cutsCapped += cs.capped;
  counters.cutNodes += cs.cutNodes;
  counters.maxCutSize = std::max(counters.maxCutSize, cs.maxCutSize);
  counters.misRounds += vs.rounds;
  counters.vplFallbacks += vs.vplFallbacks;
  counters.closedForm += vs.closedForm;
}

}  // namespace vslcuts
