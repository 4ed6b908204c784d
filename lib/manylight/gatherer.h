// Gatherers: which virtual lights a shading point evaluates and how their values add up
// (manylight/light_kind.h has the overview). One file each in lib/integrator/, with its
// registry row (methods.h): gather_brute.cpp (every light), gather_cut.cpp (light tree and cuts),
// gather_mrcs.cpp (matrix row-column sampling), gather_tree.cpp (lights sampled by descending the
// light tree).
#pragma once

#include "manylight/light_kind.h"

namespace vslcuts {

// What a gatherer works with; owned by the integrator.
struct GatherContext {
  const Scene* scene = nullptr;
  const std::vector<VirtualLight>* lights = nullptr;
  const LightKind* kind = nullptr;
  bool randomizedKind = false;  // kind->randomized(), asked once
  int maxDepth = -1;            // a light of depth j serves a point of depth k when j + k <= maxDepth
  int pairSlot = 0;             // counter of light-pixel pairs (sum slot)
  int width = 0, height = 0;    // the image (0 when not known)
  uint64_t seed = 0;
  int threads = 0;
  bool quiet = true;  // no progress bars for preparation phases
  // The shading points of one camera ray (its path through delta bounces), for gatherers that
  // look at the image before rendering (MRCS rows). No direct light is computed.
  std::function<void(const Ray&, RayCounters&, std::vector<ShadingPoint>&)> cameraPoints;

  // One light-point pair with visibility: the kind's value, or zero when occluded. Its random
  // numbers (if the kind draws any) are keyed by the point and the light, so the cut at zero
  // error is brute force exactly, and the camera path's own stream is left untouched.
  Spectrum pair(uint32_t light, const ShadingPoint& x, RayCounters& c) const {
    return pairWith((*lights)[light], x, c);
  }
  // The same for a light that stands for others (a cluster's representative with its own sphere).
  Spectrum pairWith(const VirtualLight& l, const ShadingPoint& x, RayCounters& c) const {
    ++c.sum[pairSlot];
    // Kinds that draw no random numbers get an unused stream (not seeded per pair).
    static thread_local Rng unused;
    Spectrum v;
    if (randomizedKind) {
      Rng keyed = Rng::forKey(x.key, lightKey(l));
      v = kind->eval(l, x, keyed, c);
    } else {
      v = kind->eval(l, x, unused, c);
    }
    if (isBlack(v)) return v;
    ++c.shadowRays;
    if (l.emitter == EmitterKind::Directional) {  // a ray to infinity against the light's direction
      Vec3 o = x.si.p + rayEpsilon(x.si.p) * x.si.ng;
      return scene->occluded(o, -l.frame.n, kInf) ? Spectrum(0) : v;
    }
    // Each end stays on its own side (the receiver's ng faces the ray that found it, the light's
    // the path that left it): a VSL on the inner face of a closed wall must not light its outer
    // face, which an offset towards the other end would let through (tests/leak_test.cpp).
    return scene->visibleSided(x.si.p, x.si.ng, l.p, l.ng) ? v : Spectrum(0);
  }
  // Whether light l may serve point x under --max-depth.
  bool depthAllows(const VirtualLight& l, const ShadingPoint& x) const {
    return maxDepth < 0 || int(l.depth) + x.depth <= maxDepth;
  }
};

class Gatherer {
 public:
  virtual ~Gatherer() = default;
  virtual const char* name() const = 0;
  // A gatherer that cannot skip lights per point (a tree, a clustering) gets the light set with
  // the lights that cannot serve a first hit (depth + 1 > --max-depth) removed up front.
  virtual bool needsDepthFilter() const { return false; }
  virtual void declareStats(StatNames& /*names*/) {}
  virtual std::vector<std::string> aovNames() const { return {}; }
  // Once, after the kind's prepare, before rendering; figures go to `stats`. `lights` is the
  // set ctx.lights points to: a gatherer may reorder it (the cut puts it in its tree's leaf
  // order), and light indices mean positions in it from then on.
  virtual void prepare(const GatherContext& /*ctx*/, std::vector<VirtualLight>& /*lights*/, nlohmann::json& /*stats*/) {
  }
  // Samples of one pixel evaluated together (gatherGroup); 1: each alone.
  virtual int sampleGroup() const { return 1; }
  // Indirect light at x, not weighted by x.beta; `aov` is null or the kAovSlots layer values of
  // a first hit.
  virtual Spectrum gather(const GatherContext& ctx, const ShadingPoint& x, Rng& rng, RayCounters& c,
                          float* aov) const = 0;
  // The beta-weighted indirect light of the shading points of a sample group; `known` is the sum
  // of lum(beta x known) over them. The default gathers each point alone.
  virtual Spectrum gatherGroup(const GatherContext& ctx, const std::vector<ShadingPoint>& pts, float /*known*/,
                               Rng& rng, RayCounters& c, float* /*aov*/) const {
    Spectrum s(0);
    for (const ShadingPoint& x : pts) s += x.beta * gather(ctx, x, rng, c, nullptr);
    return s;
  }
  // The gatherer's figures of a finished render; `full` adds costly diagnostics.
  virtual void report(const GatherContext& /*ctx*/, const RayCounters& /*c*/, bool /*full*/,
                      nlohmann::json& /*out*/) const {}
};

}  // namespace vslcuts
