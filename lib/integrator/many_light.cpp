#include "integrator/many_light.h"

#include <algorithm>
#include <array>
#include <cstring>

#include "scene/direct_light.h"

namespace vslcuts {

ManyLightIntegrator::ManyLightIntegrator(const Scene& scene, std::vector<VirtualLight> lights,
                                         std::unique_ptr<LightKind> kind, std::unique_ptr<Gatherer> gatherer,
                                         const ManyLightSetup& setup, nlohmann::json& stats)
    : lights_(std::move(lights)), kind_(std::move(kind)), gatherer_(std::move(gatherer)), setup_(setup) {
  if (gatherer_->needsDepthFilter() && setup.maxDepth >= 0) {
    // A tree or a clustering cannot skip lights per point: keep those that can serve a first
    // hit (depth 1). A point at depth k > 1 (behind a mirror, or at the end of a sharp or delta
    // path) then uses lights up to k - 1 levels deeper than --max-depth allows; only brute
    // force filters per point.
    size_t before = lights_.size();
    lights_.erase(std::remove_if(lights_.begin(), lights_.end(),
                                 [&](const VirtualLight& l) { return int(l.depth) + 1 > setup.maxDepth; }),
                  lights_.end());
    droppedForDepth_ = before - lights_.size();
    if (droppedForDepth_ > 0) stats["dropped_for_max_depth"] = droppedForDepth_;
  }
  ctx_.pairSlot = names_.addSum("light_pixel_pairs");
  kind_->declareStats(names_);
  gatherer_->declareStats(names_);
  kind_->prepare(scene, lights_, stats);
  ctx_.scene = &scene;
  ctx_.lights = &lights_;
  ctx_.kind = kind_.get();
  ctx_.randomizedKind = kind_->randomized();
  ctx_.maxDepth = setup.maxDepth;
  ctx_.width = setup.width;
  ctx_.height = setup.height;
  ctx_.seed = setup.seed;
  ctx_.threads = setup.threads;
  ctx_.quiet = setup.quiet;
  ctx_.cameraPoints = [this](const Ray& ray, RayCounters& c, std::vector<ShadingPoint>& out) {
    tracePath(*ctx_.scene, ray, nullptr, c, nullptr, &out);
  };
  gatherer_->prepare(ctx_, lights_, stats);
}

nlohmann::json ManyLightIntegrator::report(const RayCounters& c, bool full) const {
  nlohmann::json j = nlohmann::json::object();
  uint64_t pairs = c.sum[ctx_.pairSlot];
  j["light_pixel_pairs"] = pairs;
  kind_->report(c, pairs, j);
  gatherer_->report(ctx_, c, full, j);
  return j;
}

Spectrum ManyLightIntegrator::Li(const Scene& scene, const Ray& cameraRay, Rng& rng,
                                 RayCounters& counters, Aovs* aovs) const {
  return tracePath(scene, cameraRay, &rng, counters, aovs, nullptr);
}

namespace {
// A ray's origin and direction as the bits of their six floats: keys the same ray always gives.
std::array<uint32_t, 6> rayBits(const Ray& ray) {
  std::array<uint32_t, 6> bits;
  std::memcpy(bits.data(), &ray.o, sizeof(Vec3));
  std::memcpy(bits.data() + 3, &ray.d, sizeof(Vec3));
  return bits;
}

// A generator keyed by a ray, for the gatherers' own camera points (no path stream): the same
// ray always makes the same choice.
Rng keyedByRay(const Ray& ray, int depth) {
  const std::array<uint32_t, 6> bits = rayBits(ray);
  return Rng::forKey((uint64_t(bits[0]) << 32 | bits[1]) ^ bits[2], (uint64_t(bits[3]) << 32 | bits[4]) ^ bits[5],
                     uint64_t(depth));
}
}  // namespace

bool ManyLightIntegrator::smoothRayGoesOn(const Scene& scene, const SurfaceInteraction& hit) const {
  Frame hf;
  return goesOn(scene.bsdf(hit, &hf));
}

bool ManyLightIntegrator::goesOn(const SurfaceBsdf& h) const {
  return (setup_.deltaPaths && h.hasDeltaLobe()) ||
         (setup_.sharpAlpha > 0 && setup_.sharpCaustics && h.hasSharpLobe(setup_.sharpAlpha));
}

Spectrum ManyLightIntegrator::tracedBounce(const Scene& scene, const ShadingPoint& x, const SurfaceBsdf& smooth,
                                           const Spectrum& beta, int depth, Rng& rng, RayCounters& counters,
                                           PathStart* next, Ray* nextRay, bool* goesOnThere) const {
  *goesOnThere = false;
  BsdfSample bs;
  float uc = rng.uniform();
  Vec2 u(rng.uniform(), rng.uniform());
  // A delta sample is the path's own continuation through that lobe (its weight is the other
  // lobes' share, so skipping it keeps this estimate of the non-delta part unbiased).
  if (!smooth.sample(x.wo, uc, u, &bs) || bs.delta) return Spectrum(0);
  const Vec3 wi = x.frame.toWorld(bs.wi);
  if (!sameSide(wi, x.si.ng, bs.wi, smooth) || isBlack(bs.weight) || !isFinite(bs.weight)) return Spectrum(0);
  const Ray ray{offsetRayOrigin(x.si.p, x.si.ng, wi), wi, kInf};
  ++counters.bounceRays;
  SurfaceInteraction h;
  // An escaped ray's environment, and an emitter it hits, were x's direct light (its MIS half).
  if (!scene.intersect(ray, &h)) return Spectrum(0);
  Frame hf;
  const SurfaceBsdf hb = scene.bsdf(h, &hf);
  const Vec3 wo = hf.toLocal(-wi);
  if (wo.z <= 0) return Spectrum(0);
  // The BSDF a light tracer's vertex at h stores (light_tracer.cpp): its smooth part where sharp
  // lobes are traced from the camera (their light is the path below), else all of it; where
  // lights carry the caustics, a sharp surface keeps its depth-1 lights (methods.cpp) and h's
  // direct light is theirs.
  Spectrum L(0);
  const bool sharp = hb.hasSharpLobe(setup_.sharpAlpha);
  const SurfaceBsdf emits = sharp && setup_.sharpCaustics ? hb.smoothPart() : hb;
  if (!(sharp && !setup_.sharpCaustics) && emits.hasNonDelta() && !(sharp && emits.isBlack()))
    L = bs.weight * directLighting(scene, h, emits, hf, wo, rng, counters);
  if (goesOn(hb)) {
    *goesOnThere = true;
    next->beta = beta * bs.weight;
    next->depth = depth;
    next->hit = h;
    *nextRay = ray;
  }
  return L;
}

Spectrum ManyLightIntegrator::sidePath(const Scene& scene, const ShadingPoint& x, const SurfaceBsdf& smooth,
                                       const Spectrum& beta, int depth, const Ray& ray, Rng* rng,
                                       RayCounters& counters, std::vector<ShadingPoint>* deferred) const {
  // A key of its own (not the delta pick's) for the gatherers' own camera points.
  Rng keyed;
  Rng& r = rng ? *rng : (keyed = keyedByRay(ray, depth | 0x10000));
  BsdfSample bs;
  float uc = r.uniform();
  Vec2 u(r.uniform(), r.uniform());
  // A delta sample is the main path's (its weight is the smooth lobes' share, so skipping it
  // keeps the estimate of the smooth part's integral unbiased).
  if (!smooth.sample(x.wo, uc, u, &bs) || bs.delta) return Spectrum(0);
  const Vec3 wi = x.frame.toWorld(bs.wi);
  if (!sameSide(wi, x.si.ng, bs.wi, smooth)) return Spectrum(0);
  PathStart side;
  side.beta = beta * bs.weight;
  if (isBlack(side.beta) || !isFinite(side.beta)) return Spectrum(0);
  side.depth = depth;
  const Ray sideRay{offsetRayOrigin(x.si.p, x.si.ng, wi), wi, kInf};
  ++counters.bounceRays;
  if (!scene.intersect(sideRay, &side.hit) || !smoothRayGoesOn(scene, side.hit)) return Spectrum(0);
  return tracePath(scene, sideRay, rng, counters, nullptr, deferred, &side);
}

Spectrum ManyLightIntegrator::tracePath(const Scene& scene, const Ray& cameraRay, Rng* rng,
                                        RayCounters& counters, Aovs* aovs,
                                        std::vector<ShadingPoint>* deferred, const PathStart* start) const {
  Spectrum L(0), beta(1);
  Ray ray = cameraRay;
  int depth = 0;
  const int maxDepth = setup_.maxDepth < 0 ? kMaxBounces : setup_.maxDepth;
  // How a vertex was reached (the header's split): from the camera or through a delta lobe (its
  // emission counts and it reflects all its light); through a sharp lobe (all its reflected
  // light; its emission was the last vertex's direct light); or through a smooth lobe, onto a
  // sharp or delta one (`sharpOnly`: only what those lobes reflect, the virtual lights carry
  // the rest).
  bool countEmission = true, sharpOnly = false;
  bool pending = false;  // the vertex is already found: `pendingHit`
  SurfaceInteraction pendingHit;
  // A side path (sidePath) starts on the hit of a smooth lobe's ray; it spawns no side path of
  // its own, so that a path never branches more than once.
  const bool sides = setup_.deltaPaths && !start;
  if (start) {
    beta = start->beta;
    depth = start->depth;
    countEmission = false;
    sharpOnly = true;
    pending = true;
    pendingHit = start->hit;
  } else {
    ++counters.cameraRays;
  }
  for (;;) {
    ShadingPoint x;
    if (pending) {
      x.si = pendingHit;
      pending = false;
    } else if (!scene.intersect(ray, &x.si)) {
      // The environment counts in full at depth 0 or after delta bounces (not for the
      // gatherers' own camera points, rng == null, which collect shading points only); after
      // any other bounce it was that vertex's direct light.
      if (countEmission && scene.lights.hasEnv() && rng) L += beta * scene.lights.envRadiance(ray.d);
      break;
    }
    const SurfaceInteraction& si = x.si;
    // The key of the point's light evaluations: the path stream's next two outputs, read from a
    // copy so the path goes on as before (they are mixed by a hash before use); the gatherers'
    // own camera points key by the ray.
    if (rng) {
      Rng peek = *rng;
      x.key = uint64_t(peek.nextU32()) << 32 | peek.nextU32();
    } else {
      const std::array<uint32_t, 6> b = rayBits(ray);
      x.key = hashCombine(hashCombine(uint64_t(b[0]) << 32 | b[1], uint64_t(b[2]) << 32 | b[3]), uint64_t(b[4]) << 32 | b[5]);
    }
    Spectrum Le(0);
    if (countEmission && scene.lights.triLight[si.tri] >= 0) Le = scene.lights.emitted(scene, si.tri, si.uv, si.frontFace);
    L += beta * Le;
    if (depth == maxDepth) break;
    ++depth;
    const SurfaceBsdf full = scene.bsdf(si, &x.frame);
    x.wo = x.frame.toLocal(-ray.d);
    if (aovs && depth == 1) recordFirstHit(aovs, full, x.frame, x.wo, si.t);
    if (x.wo.z <= 0) break;
    // The smooth part meets the virtual lights, the sharp part is traced on (SurfaceBsdf::sharpPart).
    const bool sharp = full.hasSharpLobe(setup_.sharpAlpha);
    const SurfaceBsdf smooth = sharp ? full.smoothPart() : full;
    const SurfaceBsdf sharpLobes = sharp ? full.sharpPart() : SurfaceBsdf();
    const bool gathers = !sharpOnly && smooth.hasNonDelta() && !(sharp && smooth.isBlack());
    const SurfaceBsdf& lit = sharpOnly ? sharpLobes : full;  // the lobes whose direct light is wanted here
    if (lit.hasNonDelta()) {
      Spectrum direct(0);
      if (rng && !setup_.directByCut) {
        direct = directLighting(scene, si, lit, x.frame, x.wo, *rng, counters);
      } else if (rng) {
        // The emitters are lights of the cut, which the smooth part meets; the environment is
        // sampled beside it, and a sharp part samples its direct light as the path tracer does.
        if (gathers && setup_.environmentSampled)
          direct = environmentLighting(scene, si, smooth, x.frame, x.wo, *rng, counters);
        if (sharp) direct += directLighting(scene, si, sharpLobes, x.frame, x.wo, *rng, counters);
      }
      L += beta * direct;
      // The cut's Weber threshold sees everything known at this point (its direct light and
      // emission), not only the indirect sum it estimates.
      x.known = direct + Le;
    }
    // Estimator B: the traced bounce stands in for the depth-1 lights, before the gather so that
    // the cut's threshold counts it.
    const bool bounced = setup_.traceFirstBounce && gathers && rng && depth < maxDepth;
    bool bounceGoesOn = false;
    PathStart bounceNext;
    Ray bounceRay;
    if (bounced) {
      const Spectrum i1 = tracedBounce(scene, x, smooth, beta, depth, *rng, counters, &bounceNext, &bounceRay, &bounceGoesOn);
      L += beta * i1;
      x.known += i1;
    }
    // B's Russian roulette on the gather (one draw for both halves of a transmitting point).
    float gatherWeight = 1;
    bool gatherHere = gathers;
    if (gathers && bounced && setup_.gatherProbability < 1) {
      const float q = setup_.gatherProbability;
      gatherHere = q > 0 && rng->uniform() < q;
      gatherWeight = gatherHere ? 1.0f / q : 0.0f;
    }
    if (gatherHere) {
      x.beta = beta * gatherWeight;
      x.depth = depth;
      // A transmitting point is two reflection-only receivers (bsdf.h): the reflection, and the
      // transmission as the mirrored lobe in the frame turned over (flipZ(local wi) is wi in it),
      // whose shadow rays leave from the far side. Both see the point's known light; a group
      // counts it once.
      x.bsdf = smooth.reflection();
      ShadingPoint xt;
      bool transmits = smooth.hasTransmission() && smooth.r.alphaX > 0;
      if (transmits) {
        xt = x;
        xt.bsdf = smooth.transmissionMirrored();
        xt.frame = x.frame.turnedOver();
        xt.si.ng = -si.ng;
        xt.transmitted = true;
      }
      for (ShadingPoint* p : {&x, transmits ? &xt : nullptr}) {
        if (!p || !p->bsdf.hasNonDelta()) continue;
        if (deferred) {
          deferred->push_back(*p);
        } else {
          // The first hit's layers (the cut size) add over the two halves of a transmitting point.
          float half[kAovSlots] = {};
          float* aov = aovs && depth == 1 ? (p == &x ? aovs->extra : half) : nullptr;
          L += x.beta * gatherer_->gather(ctx_, *p, *rng, counters, aov);
          if (aov == half)
            for (int k = 0; k < kAovSlots; ++k) aovs->extra[k] += half[k];
        }
      }
    }
    if (bounced) {
      // B: the traced bounce was the smooth part's ray. Where it goes on, it is the path's
      // continuation when no sharp or delta lobe continues the path, else a side path.
      const bool otherLobes = full.hasDeltaLobe() || sharp;
      if (bounceGoesOn && !otherLobes) {
        beta = bounceNext.beta;
        ray = bounceRay;
        pendingHit = bounceNext.hit;
        pending = true;
        countEmission = false;
        sharpOnly = true;
        continue;
      }
      if (bounceGoesOn && !start) L += tracePath(scene, bounceRay, rng, counters, nullptr, deferred, &bounceNext);
      if (!otherLobes) break;
    }
    if (!full.hasDeltaLobe()) {
      // A scene without sharp or delta lobes ends every camera path here, as instant radiosity
      // does; so does the last vertex --max-depth allows (what follows would count nothing).
      // The smooth part's ray goes on where it meets a delta lobe, or a sharp one with path caustics.
      const bool sharpPaths = setup_.sharpAlpha > 0 && setup_.sharpCaustics;
      if ((!sharp && !sharpPaths && !setup_.deltaPaths) || depth >= maxDepth) break;
      // With caustics carried by lights a sharp vertex goes on through its sharp part alone, and
      // its smooth part's ray onto a delta lobe is a side path (picking between the two would
      // trace the sharp reflection a fraction sharpProbability of the time).
      if (sharp && !sharpPaths && sides && !sharpOnly && !smooth.isBlack() && !bounced)
        L += sidePath(scene, x, smooth, beta, depth, ray, rng, counters, deferred);
      // One path on: through the sharp part (all the light it reflects), or through the smooth
      // part onto a sharp or delta lobe (the light that lobe reflects, which no virtual light
      // carries), picked in proportion to the lobes' weights so that the path never branches.
      Rng keyed;
      Rng& r = rng ? *rng : (keyed = keyedByRay(ray, depth));
      float pSharp = !sharp                                                           ? 0.0f
                     : (sharpOnly || smooth.isBlack() || !sharpPaths || bounced) ? 1.0f
                                                                                   : full.sharpProbability(x.wo.z);
      bool viaSharp = pSharp >= 1 || (pSharp > 0 && r.uniform() < pSharp);
      float prob = viaSharp ? pSharp : 1.0f - pSharp;
      const SurfaceBsdf& part = viaSharp ? sharpLobes : smooth;
      BsdfSample bs;
      float uc = r.uniform();
      Vec2 u(r.uniform(), r.uniform());
      if (!(prob > 0) || !part.sample(x.wo, uc, u, &bs) || bs.delta) break;
      Vec3 wi = x.frame.toWorld(bs.wi);
      if (!sameSide(wi, si.ng, bs.wi, part)) break;
      beta *= bs.weight / prob;
      if (depth >= setup_.rrDepth) {
        float q = std::max(0.0f, 1.0f - maxComponent(beta));
        if (r.uniform() < q) break;
        beta /= 1.0f - q;
      }
      if (isBlack(beta) || !isFinite(beta)) break;
      ray = Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf};
      ++counters.bounceRays;
      if (!viaSharp) {
        // The smooth lobe's ray counts only where it lands on a delta lobe, or a sharp one with
        // path caustics (elsewhere the virtual lights carry it).
        if (!scene.intersect(ray, &pendingHit) || !smoothRayGoesOn(scene, pendingHit)) break;
        pending = true;
      }
      countEmission = false;
      sharpOnly = !viaSharp;
      continue;
    }
    // A delta coat over a smooth base (a roughness-0 plastic): the path goes on through the delta
    // lobe below, and the base's own ray onto a delta or sharp lobe is a side path.
    if (sides && !sharpOnly && full.hasNonDelta() && depth < maxDepth && !bounced)
      L += sidePath(scene, x, full, beta, depth, ray, rng, counters, deferred);
    // Delta lobes are followed without branching: the mirror (weighted by its Fresnel term) or,
    // for a thin transmitting wall, straight through (T (1 - F)), one of the two picked in
    // proportion to its weight. The gatherers' own camera points (no random number) pick with a
    // generator keyed by the ray, so that surfaces seen only in the glass's reflection still
    // become MRCS rows in proportion.
    Spectrum fr = full.deltaReflectance(x.wo.z), ft = full.r.alphaX == 0 ? full.deltaTransmittance(x.wo.z) : Spectrum(0);
    bool through = false;
    if (!isBlack(ft)) {
      float pr = luminance(fr), pt = luminance(ft);
      float pThrough = pr + pt > 0 ? pt / (pr + pt) : 1.0f;
      float u = rng ? rng->uniform() : keyedByRay(ray, depth).uniform();
      through = u < pThrough;
      float prob = through ? pThrough : 1.0f - pThrough;
      if (!(prob > 0)) break;
      beta *= (through ? ft : fr) / prob;
    } else {
      beta *= fr;
    }
    Vec3 wi = through ? ray.d : x.frame.toWorld(Vec3(-x.wo.x, -x.wo.y, x.wo.z));
    if ((glm::dot(wi, si.ng) > 0) == through || isBlack(beta)) break;
    ray = Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf};
    ++counters.bounceRays;
    countEmission = true;
    sharpOnly = false;
  }
  return L;
}

void ManyLightIntegrator::LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& groupRng,
                                  RayCounters& counters, Aovs* aovs, Spectrum* out) const {
  if (sampleGroup() == 1) {
    Integrator::LiGroup(scene, rays, rngs, n, groupRng, counters, aovs, out);
    return;
  }
  // Every sample's emission and direct light as usual; its shading points wait for the
  // gatherer's shared evaluation, whose sum is spread evenly over the samples.
  thread_local std::vector<ShadingPoint> pts;
  pts.clear();
  for (int k = 0; k < n; ++k) out[k] = tracePath(scene, rays[k], &rngs[k], counters, aovs ? &aovs[k] : nullptr, &pts);
  if (pts.empty()) return;
  float known = 0;
  for (const ShadingPoint& x : pts)
    if (!x.transmitted) known += luminance(x.beta * x.known);
  float aov[kAovSlots] = {};
  Spectrum sum = gatherer_->gatherGroup(ctx_, pts, known, groupRng, counters, aov);
  for (int k = 0; k < n; ++k) {
    out[k] += sum / float(n);
    if (aovs) std::copy(aov, aov + kAovSlots, aovs[k].extra);
  }
}

}  // namespace vslcuts
