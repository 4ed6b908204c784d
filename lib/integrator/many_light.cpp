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
    cameraPoints(*ctx_.scene, ray, c, out);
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

Spectrum ManyLightIntegrator::Li(const Scene& scene, const Ray& cameraRay, Rng& rng, RayCounters& counters,
                                 Aovs* aovs) const {
  return cameraPath(scene, cameraRay, rng, counters, aovs, nullptr);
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
                                       const Spectrum& beta, int depth, const Ray& ray, Rng* rng, RayCounters& counters,
                                       std::vector<ShadingPoint>* deferred) const {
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
  return continuation(scene, sideRay, side, rng, counters, deferred);
}

// ---- The three ways a path starts (many_light.h), and the walk they share ----

Spectrum ManyLightIntegrator::cameraPath(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters,
                                         Aovs* aovs, std::vector<ShadingPoint>* deferred) const {
  ++counters.cameraRays;
  Walk w;
  w.rng = &rng;
  w.sides = setup_.deltaPaths;
  w.aovs = aovs;
  w.deferred = deferred;
  w.ray = ray;
  return walk(scene, w, counters);
}

void ManyLightIntegrator::cameraPoints(const Scene& scene, const Ray& ray, RayCounters& counters,
                                       std::vector<ShadingPoint>& out) const {
  ++counters.cameraRays;
  Walk w;
  w.sides = setup_.deltaPaths;
  w.deferred = &out;
  w.ray = ray;
  walk(scene, w, counters);
}

Spectrum ManyLightIntegrator::continuation(const Scene& scene, const Ray& ray, const PathStart& start, Rng* rng,
                                           RayCounters& counters, std::vector<ShadingPoint>* deferred) const {
  // It spawns no side path of its own, so that a path never branches more than once; its first
  // vertex is the start's hit, reached through a smooth lobe (only what that vertex's sharp or
  // delta lobes reflect counts: the virtual lights carry the rest).
  Walk w;
  w.rng = rng;
  w.isContinuation = true;
  w.deferred = deferred;
  w.ray = ray;
  w.beta = start.beta;
  w.depth = start.depth;
  w.countEmission = false;
  w.sharpOnly = true;
  w.pending = true;
  w.pendingHit = start.hit;
  return walk(scene, w, counters);
}

bool ManyLightIntegrator::nextVertex(const Scene& scene, Walk& w, ShadingPoint& x) const {
  if (w.pending) {
    x.si = w.pendingHit;
    w.pending = false;
  } else if (!scene.intersect(w.ray, &x.si)) {
    // The environment counts in full at depth 0 or after delta bounces (not for the gatherers'
    // own camera points, which collect shading points only); after any other bounce it was that
    // vertex's direct light.
    if (w.countEmission && scene.lights.hasEnv() && w.rng) w.L += w.beta * scene.lights.envRadiance(w.ray.d);
    return false;
  }
  // The key of the point's light evaluations: the path stream's next two outputs, read from a
  // copy so the path goes on as before (they are mixed by a hash before use); the gatherers'
  // own camera points key by the ray.
  if (w.rng) {
    Rng peek = *w.rng;
    x.key = uint64_t(peek.nextU32()) << 32 | peek.nextU32();
  } else {
    const std::array<uint32_t, 6> b = rayBits(w.ray);
    x.key =
        hashCombine(hashCombine(uint64_t(b[0]) << 32 | b[1], uint64_t(b[2]) << 32 | b[3]), uint64_t(b[4]) << 32 | b[5]);
  }
  return true;
}

Spectrum ManyLightIntegrator::directAt(const Scene& scene, const Walk& w, const ShadingPoint& x, const Lobes& lobes,
                                       RayCounters& counters) const {
  if (!w.rng) return Spectrum(0);
  Rng& rng = *w.rng;
  const SurfaceBsdf& lit = w.sharpOnly ? lobes.sharp : lobes.full;  // the lobes whose direct light is wanted here
  if (!setup_.directByCut) return directLighting(scene, x.si, lit, x.frame, x.wo, rng, counters);
  // The emitters are lights of the cut, which the smooth part meets; the environment is sampled
  // beside it, and a sharp part samples its direct light as the path tracer does.
  Spectrum direct(0);
  if (lobes.gathers && setup_.environmentSampled)
    direct = environmentLighting(scene, x.si, lobes.smooth, x.frame, x.wo, rng, counters);
  if (lobes.hasSharp) direct += directLighting(scene, x.si, lobes.sharp, x.frame, x.wo, rng, counters);
  return direct;
}

void ManyLightIntegrator::gatherAt(Walk& w, ShadingPoint& x, const SurfaceBsdf& smooth, float weight,
                                   RayCounters& counters) const {
  x.beta = w.beta * weight;
  x.depth = w.depth;
  // A transmitting point is two reflection-only receivers (bsdf.h): the reflection, and the
  // transmission as the mirrored lobe in the frame turned over (flipZ(local wi) is wi in it),
  // whose shadow rays leave from the far side. Both see the point's known light; a group counts
  // it once.
  x.bsdf = smooth.reflection();
  ShadingPoint xt;
  const bool transmits = smooth.hasTransmission() && smooth.r.alphaX > 0;
  if (transmits) {
    xt = x;
    xt.bsdf = smooth.transmissionMirrored();
    xt.frame = x.frame.turnedOver();
    xt.si.ng = -x.si.ng;
    xt.transmitted = true;
  }
  for (ShadingPoint* p : {&x, transmits ? &xt : nullptr}) {
    if (!p || !p->bsdf.hasNonDelta()) continue;
    if (w.deferred) {
      w.deferred->push_back(*p);
    } else {
      // The first hit's layers (the cut size) add over the two halves of a transmitting point.
      float half[kAovSlots] = {};
      float* aov = w.aovs && w.depth == 1 ? (p == &x ? w.aovs->extra : half) : nullptr;
      // Each half adds to the path's sum on its own (as one sum it would round differently).
      w.L += x.beta * gatherer_->gather(ctx_, *p, *w.rng, counters, aov);
      if (aov == half)
        for (int k = 0; k < kAovSlots; ++k) w.aovs->extra[k] += half[k];
    }
  }
}

bool ManyLightIntegrator::throughLobes(const Scene& scene, Walk& w, const ShadingPoint& x, const Lobes& lobes,
                                       bool bounced, RayCounters& counters) const {
  // A scene without sharp or delta lobes ends every camera path here, as instant radiosity does;
  // so does the last vertex --max-depth allows (what follows would count nothing). The smooth
  // part's ray goes on where it meets a delta lobe, or a sharp one with path caustics.
  const bool sharpPaths = setup_.sharpAlpha > 0 && setup_.sharpCaustics;
  if ((!lobes.hasSharp && !sharpPaths && !setup_.deltaPaths) || w.depth >= lobes.maxDepth) return false;
  // With caustics carried by lights a sharp vertex goes on through its sharp part alone, and its
  // smooth part's ray onto a delta lobe is a side path (picking between the two would trace the
  // sharp reflection a fraction sharpProbability of the time).
  if (lobes.hasSharp && !sharpPaths && w.sides && !w.sharpOnly && !lobes.smooth.isBlack() && !bounced)
    w.L += sidePath(scene, x, lobes.smooth, w.beta, w.depth, w.ray, w.rng, counters, w.deferred);
  // One path on: through the sharp part (all the light it reflects), or through the smooth part
  // onto a sharp or delta lobe (the light that lobe reflects, which no virtual light carries),
  // picked in proportion to the lobes' weights so that the path never branches.
  Rng keyed;
  Rng& r = w.rng ? *w.rng : (keyed = keyedByRay(w.ray, w.depth));
  const float pSharp = !lobes.hasSharp ? 0.0f
                       : (w.sharpOnly || lobes.smooth.isBlack() || !sharpPaths || bounced)
                           ? 1.0f
                           : lobes.full.sharpProbability(x.wo.z);
  const bool viaSharp = pSharp >= 1 || (pSharp > 0 && r.uniform() < pSharp);
  const float prob = viaSharp ? pSharp : 1.0f - pSharp;
  const SurfaceBsdf& part = viaSharp ? lobes.sharp : lobes.smooth;
  BsdfSample bs;
  float uc = r.uniform();
  Vec2 u(r.uniform(), r.uniform());
  if (!(prob > 0) || !part.sample(x.wo, uc, u, &bs) || bs.delta) return false;
  const Vec3 wi = x.frame.toWorld(bs.wi);
  if (!sameSide(wi, x.si.ng, bs.wi, part)) return false;
  w.beta *= bs.weight / prob;
  if (w.depth >= setup_.rrDepth) {
    const float survive = rouletteSurvival(w.beta);
    if (!(r.uniform() < survive)) return false;
    w.beta /= survive;
  }
  if (isBlack(w.beta) || !isFinite(w.beta)) return false;
  w.ray = Ray{offsetRayOrigin(x.si.p, x.si.ng, wi), wi, kInf};
  ++counters.bounceRays;
  if (!viaSharp) {
    // The smooth lobe's ray counts only where it lands on a delta lobe, or a sharp one with path
    // caustics (elsewhere the virtual lights carry it).
    if (!scene.intersect(w.ray, &w.pendingHit) || !smoothRayGoesOn(scene, w.pendingHit)) return false;
    w.pending = true;
  }
  w.countEmission = false;
  w.sharpOnly = !viaSharp;
  return true;
}

bool ManyLightIntegrator::throughDelta(const Scene& scene, Walk& w, const ShadingPoint& x, const Lobes& lobes,
                                       bool bounced, RayCounters& counters) const {
  const SurfaceBsdf& full = lobes.full;
  // A delta coat over a smooth base (a roughness-0 plastic): the path goes on through the delta
  // lobe below, and the base's own ray onto a delta or sharp lobe is a side path.
  if (w.sides && !w.sharpOnly && full.hasNonDelta() && w.depth < lobes.maxDepth && !bounced)
    w.L += sidePath(scene, x, full, w.beta, w.depth, w.ray, w.rng, counters, w.deferred);
  // Delta lobes are followed without branching: the mirror (weighted by its Fresnel term) or, for
  // a thin transmitting wall, straight through (T (1 - F)), one of the two picked in proportion
  // to its weight. The gatherers' own camera points (no random number) pick with a generator
  // keyed by the ray, so that surfaces seen only in the glass's reflection still become MRCS rows
  // in proportion.
  Spectrum fr = full.deltaReflectance(x.wo.z), ft = full.r.alphaX == 0 ? full.deltaTransmittance(x.wo.z) : Spectrum(0);
  bool through = false;
  if (!isBlack(ft)) {
    float pr = luminance(fr), pt = luminance(ft);
    float pThrough = pr + pt > 0 ? pt / (pr + pt) : 1.0f;
    float u = w.rng ? w.rng->uniform() : keyedByRay(w.ray, w.depth).uniform();
    through = u < pThrough;
    float prob = through ? pThrough : 1.0f - pThrough;
    if (!(prob > 0)) return false;
    w.beta *= (through ? ft : fr) / prob;
  } else {
    w.beta *= fr;
  }
  const Vec3 wi = through ? w.ray.d : x.frame.toWorld(Vec3(-x.wo.x, -x.wo.y, x.wo.z));
  if ((glm::dot(wi, x.si.ng) > 0) == through || isBlack(w.beta)) return false;
  w.ray = Ray{offsetRayOrigin(x.si.p, x.si.ng, wi), wi, kInf};
  ++counters.bounceRays;
  w.countEmission = true;
  w.sharpOnly = false;
  return true;
}

Spectrum ManyLightIntegrator::walk(const Scene& scene, Walk& w, RayCounters& counters) const {
  const int maxDepth = setup_.maxDepth < 0 ? kMaxBounces : setup_.maxDepth;
  for (;;) {
    ShadingPoint x;
    if (!nextVertex(scene, w, x)) break;
    const SurfaceInteraction& si = x.si;
    Spectrum Le(0);
    if (w.countEmission && scene.lights.triLight[si.tri] >= 0)
      Le = scene.lights.emitted(scene, si.tri, si.uv, si.frontFace);
    w.L += w.beta * Le;
    if (w.depth == maxDepth) break;
    ++w.depth;
    Lobes lobes;
    lobes.maxDepth = maxDepth;
    lobes.full = scene.bsdf(si, &x.frame);
    x.wo = x.frame.toLocal(-w.ray.d);
    if (w.aovs && w.depth == 1) recordFirstHit(w.aovs, lobes.full, x.frame, x.wo, si.t);
    if (x.wo.z <= 0) break;
    // The smooth part meets the virtual lights, the sharp part is traced on (SurfaceBsdf::sharpPart).
    lobes.hasSharp = lobes.full.hasSharpLobe(setup_.sharpAlpha);
    lobes.smooth = lobes.hasSharp ? lobes.full.smoothPart() : lobes.full;
    lobes.sharp = lobes.hasSharp ? lobes.full.sharpPart() : SurfaceBsdf();  // value-initialised: no lobe
    lobes.gathers = !w.sharpOnly && lobes.smooth.hasNonDelta() && !(lobes.hasSharp && lobes.smooth.isBlack());
    if ((w.sharpOnly ? lobes.sharp : lobes.full).hasNonDelta()) {
      const Spectrum direct = directAt(scene, w, x, lobes, counters);
      w.L += w.beta * direct;
      // The cut's Weber threshold sees everything known at this point (its direct light and
      // emission), not only the indirect sum it estimates.
      x.known = direct + Le;
    }
    // Estimator B: the traced bounce stands in for the depth-1 lights, before the gather so that
    // the cut's threshold counts it.
    const bool bounced = setup_.traceFirstBounce && lobes.gathers && w.rng && w.depth < maxDepth;
    bool bounceGoesOn = false;
    PathStart bounceNext;
    Ray bounceRay;
    if (bounced) {
      const Spectrum i1 = tracedBounce(scene, x, lobes.smooth, w.beta, w.depth, *w.rng, counters, &bounceNext,
                                       &bounceRay, &bounceGoesOn);
      w.L += w.beta * i1;
      x.known += i1;
    }
    // B's Russian roulette on the gather (one draw for both halves of a transmitting point).
    float gatherWeight = 1;
    bool gatherHere = lobes.gathers;
    if (lobes.gathers && bounced && setup_.gatherProbability < 1) {
      const float q = setup_.gatherProbability;
      gatherHere = q > 0 && w.rng->uniform() < q;
      gatherWeight = gatherHere ? 1.0f / q : 0.0f;
    }
    if (gatherHere) gatherAt(w, x, lobes.smooth, gatherWeight, counters);
    if (bounced) {
      // B: the traced bounce was the smooth part's ray. Where it goes on, it is the path's
      // continuation when no sharp or delta lobe continues the path, else a continuation of its own.
      const bool otherLobes = lobes.full.hasDeltaLobe() || lobes.hasSharp;
      if (bounceGoesOn && !otherLobes) {
        w.beta = bounceNext.beta;
        w.ray = bounceRay;
        w.pendingHit = bounceNext.hit;
        w.pending = true;
        w.countEmission = false;
        w.sharpOnly = true;
        continue;
      }
      if (bounceGoesOn && !w.isContinuation)
        w.L += continuation(scene, bounceRay, bounceNext, w.rng, counters, w.deferred);
      if (!otherLobes) break;
    }
    const bool on = lobes.full.hasDeltaLobe() ? throughDelta(scene, w, x, lobes, bounced, counters)
                                              : throughLobes(scene, w, x, lobes, bounced, counters);
    if (!on) break;
  }
  return w.L;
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
  for (int k = 0; k < n; ++k) out[k] = cameraPath(scene, rays[k], rngs[k], counters, aovs ? &aovs[k] : nullptr, &pts);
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
