// Many-light integrators over a set of virtual lights: a light kind (VPL, VSL) and a gatherer
// (brute force, cuts, MRCS), see manylight/light_kind.h. Camera rays follow delta lobes to the
// first non-delta vertex x; there the emitted and the direct light are computed exactly (light +
// BSDF sampling with MIS) and the gatherer adds the virtual lights' indirect light. A light of
// light-path depth j serves x at depth k when j + k <= maxDepth, so --max-depth means what it
// means for the path tracer.
//
// Sharp lobes (--sharp-alpha: a specular lobe narrower than that GGX/Ward alpha) are traced as a
// path, since a virtual light's connection through them is a spike that a clamp cuts off and a
// sphere blurs. A surface's BSDF f = f_smooth + f_sharp (SurfaceBsdf::sharpPart). Virtual lights
// are stored with f_smooth and gathered with it, so they carry the paths on which both ends of
// every connection are smooth. The missing light at x is
//   int [f_sharp(x) L_r(h) + f_smooth(x) L_r,sharp(h)] cos dw,
// for h the point seen in direction w and L_r the light h reflects (its emission is x's direct
// light): one BSDF sample of x continues the path, picked between the two terms in proportion to
// the lobes' weights. Through f_sharp, h is a vertex like x (direct light, virtual lights for its
// smooth part, one path on); through f_smooth, only a hit on a sharp lobe goes on, and there
// only that lobe's direct light and its own continuation count. Each term is an unbiased
// estimate, so the sum is the virtual lights' answer for their light set plus the path tracer's
// for the sharp paths. With --sharp-caustics lights (the VSLs' default) the second term stays
// with the virtual lights instead: they keep their whole BSDF, so a smooth receiver's gather
// carries the light that sharp lobes reflect onto it, and only f_sharp(x) is traced. A scene
// without sharp or delta lobes never continues (bit for bit the plain method).
//
// Delta lobes (a perfect mirror, clear glass) hold no virtual light, and a light's connection is
// a straight shadow ray, so instant radiosity misses every path on which x sees light through
// one (the room in a mirror sphere, a lamp's light reflected by it). With deltaPaths (a scene
// with a delta lobe, `--delta-paths`) the smooth term above also goes on where x's sampled ray
// meets a delta lobe, whatever --sharp-caustics says: the chain of delta bounces is followed to
// its first non-delta vertex z, which counts as a camera path's would (its emission, direct
// light and gather). A ray that meets a non-delta surface first stops: the lights carry it.
// Where the path goes on through another lobe of x anyway (a delta coat over a smooth base, or
// a sharp lobe whose caustics the lights carry), the smooth part's ray is a side path: traced
// from its hit as the main path would be, without side paths of its own (so a path branches at
// most once, and light that needs two such branches is left out). Picking one of the two
// instead would trace a coat's visible reflection a fraction F of the time.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "integrator/integrator.h"
#include "manylight/gatherer.h"

namespace vslcuts {

struct ManyLightSetup {
  std::string name;  // the method's name
  int maxDepth = -1;
  uint64_t seed = 0;          // for the gatherer's own choices (tree representatives, MRCS)
  int width = 0, height = 0;  // the image, for gatherers that sample it before rendering
  int threads = 0;
  bool quiet = true;
  bool directByCut = false;         // the lights include emitter samples (depth 0): no sampled direct light
  bool environmentSampled = false;  // with directByCut: the environment alone is sampled per point
  // Specular lobes narrower than this alpha are path-traced (the header; 0: none), with Russian
  // roulette from depth rrDepth.
  float sharpAlpha = 0;
  bool sharpCaustics = true;  // the smooth lobes' paths onto sharp ones (false: the lights carry them)
  bool deltaPaths = false;    // the smooth lobes' paths onto delta ones (the header)
  int rrDepth = 3;
  // Estimator B (docs/hybrid.md): each gathering vertex traces one bounce of its smooth part and
  // takes the direct light at its hit, in place of the depth-1 lights, which the set then lacks.
  bool traceFirstBounce = false;
  float gatherProbability = 1;  // B: a point gathers with this probability, weighted by 1 / it (0: never)
};

class ManyLightIntegrator : public Integrator {
 public:
  // Takes the lights by value: a kind may rewrite them (the baseline's diffuse emission).
  // `stats` receives the kind's and the gatherer's preparation figures.
  ManyLightIntegrator(const Scene& scene, std::vector<VirtualLight> lights, std::unique_ptr<LightKind> kind,
                      std::unique_ptr<Gatherer> gatherer, const ManyLightSetup& setup, nlohmann::json& stats);
  const char* name() const override { return setup_.name.c_str(); }
  Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters, Aovs* aovs) const override;
  int sampleGroup() const override { return gatherer_->sampleGroup(); }
  void LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& groupRng, RayCounters& counters, Aovs* aovs,
               Spectrum* out) const override;
  const StatNames& statNames() const override { return names_; }
  std::vector<std::string> aovNames() const override { return gatherer_->aovNames(); }
  // The kind's and the gatherer's figures of a finished render; `full` adds costly diagnostics
  // (the cut's bound slack).
  nlohmann::json report(const RayCounters& counters, bool full) const override;

  size_t lightCount() const { return lights_.size(); }
  const std::vector<VirtualLight>& lights() const { return lights_; }
  const Gatherer& gatherer() const { return *gatherer_; }
  size_t droppedForDepth() const { return droppedForDepth_; }

 private:
  // A continuation's start: the hit of a smooth lobe's ray, its throughput and the depth of the
  // vertex it left.
  struct PathStart {
    Spectrum beta;
    int depth = 0;
    SurfaceInteraction hit;
  };
  // A path, in one of three ways, each with the walk below:
  // - cameraPath: a camera path with its stream: emission, direct light and (deferred == null)
  //   the indirect light at every non-delta vertex; otherwise those vertices are appended to
  //   `deferred` (the samples of a pixel that share one gather, LiGroup);
  // - cameraPoints: the gatherers' own camera points (MRCS rows, the cut's pilot): the vertices
  //   alone, no light; the delta and sharp picks keyed by the ray;
  // - continuation: a path from `start`'s hit, reached through a smooth lobe (a side path, or
  //   estimator B's bounce where another lobe continues the main path), without side paths of
  //   its own; with the stream `rng` or, null, as cameraPoints does.
  Spectrum cameraPath(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters, Aovs* aovs,
                      std::vector<ShadingPoint>* deferred) const;
  void cameraPoints(const Scene& scene, const Ray& ray, RayCounters& counters, std::vector<ShadingPoint>& out) const;
  Spectrum continuation(const Scene& scene, const Ray& ray, const PathStart& start, Rng* rng, RayCounters& counters,
                        std::vector<ShadingPoint>* deferred) const;
  // The state of a path: how it was started, and how its next vertex was reached (the header's
  // split: from the camera or through a delta lobe, its emission counts and it reflects all its
  // light; through a sharp lobe, all its reflected light, its emission being the last vertex's
  // direct light; or through a smooth lobe onto a sharp or delta one, `sharpOnly`: only what
  // those lobes reflect, the virtual lights carry the rest).
  struct Walk {
    Rng* rng = nullptr;  // null: the vertices alone (cameraPoints, or a continuation of them)
    bool sides = false;  // may spawn side paths
    bool isContinuation = false;
    Aovs* aovs = nullptr;
    std::vector<ShadingPoint>* deferred = nullptr;
    Spectrum L{0}, beta{1};
    Ray ray;
    int depth = 0;
    bool countEmission = true, sharpOnly = false;
    bool pending = false;  // the next vertex is already found: pendingHit
    SurfaceInteraction pendingHit;
  };
  // A vertex's BSDF and its split into the smooth part (met by the virtual lights) and the sharp
  // part (traced on).
  struct Lobes {
    SurfaceBsdf full, smooth, sharp;  // sharp: SurfaceBsdf() (no lobe) where there is none
    bool hasSharp = false;
    bool gathers = false;  // the smooth part meets the virtual lights here
    int maxDepth = 0;      // --max-depth, kMaxBounces for unlimited
  };
  Spectrum walk(const Scene& scene, Walk& w, RayCounters& counters) const;
  // The vertex after w's ray (or its pending hit) into x, with its key; false where the path
  // ends (an escaped ray, after the environment's light where it counts).
  bool nextVertex(const Scene& scene, Walk& w, ShadingPoint& x) const;
  // The direct light of the lobes that want it at x (0 without a stream).
  Spectrum directAt(const Scene& scene, const Walk& w, const ShadingPoint& x, const Lobes& lobes,
                    RayCounters& counters) const;
  // x as the gatherer's receiver (two of them where it transmits), with the throughput times
  // `weight`: gathered now (into w.L), or appended to w.deferred.
  void gatherAt(Walk& w, ShadingPoint& x, const SurfaceBsdf& smooth, float weight, RayCounters& counters) const;
  // The path on from x: through its sharp or smooth lobes (throughLobes) or its delta lobes
  // (throughDelta), with any side path; false where it ends. `bounced`: B traced x's smooth ray.
  bool throughLobes(const Scene& scene, Walk& w, const ShadingPoint& x, const Lobes& lobes, bool bounced,
                    RayCounters& counters) const;
  bool throughDelta(const Scene& scene, Walk& w, const ShadingPoint& x, const Lobes& lobes, bool bounced,
                    RayCounters& counters) const;
  // Whether a smooth lobe's ray that first hits `hit` goes on (a delta lobe there, or a sharp one
  // with path caustics); elsewhere the virtual lights carry that light.
  bool smoothRayGoesOn(const Scene& scene, const SurfaceInteraction& hit) const;
  bool goesOn(const SurfaceBsdf& hitBsdf) const;
  // The smooth part `smooth` of x's BSDF sampled once: where the ray goes on (smoothRayGoesOn),
  // the path from its hit, as the main path would trace it, but without side paths of its own.
  Spectrum sidePath(const Scene& scene, const ShadingPoint& x, const SurfaceBsdf& smooth, const Spectrum& beta,
                    int depth, const Ray& ray, Rng* rng, RayCounters& counters,
                    std::vector<ShadingPoint>* deferred) const;
  // Estimator B's traced bounce at gathering vertex x (depth `depth` < max depth): one sample of
  // `smooth` to its hit h, and there the direct light that a depth-1 light at h would have
  // carried (h's BSDF as the light tracer stores it); returned without x's throughput. Where the
  // ray goes on at h (smoothRayGoesOn), *next and *nextRay are h with the throughput so far and
  // the ray to it, and *goesOnThere is true.
  Spectrum tracedBounce(const Scene& scene, const ShadingPoint& x, const SurfaceBsdf& smooth, const Spectrum& beta,
                        int depth, Rng& rng, RayCounters& counters, PathStart* next, Ray* nextRay,
                        bool* goesOnThere) const;
  std::vector<VirtualLight> lights_;
  std::unique_ptr<LightKind> kind_;
  std::unique_ptr<Gatherer> gatherer_;
  ManyLightSetup setup_;
  StatNames names_;
  GatherContext ctx_;
  size_t droppedForDepth_ = 0;
};

}  // namespace vslcuts
