#include "integrator/gather_cut.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>

#include "integrator/gather_brute.h"
#include "integrator/methods.h"
#include "manylight/group_cut.h"

namespace vslcuts {

int slackPixelsFor(size_t lights, double budget) {
  return int(std::clamp(budget / double(std::max<size_t>(lights, 1)), 4.0, 64.0));
}

namespace {

class CutGatherer : public Gatherer {
 public:
  explicit CutGatherer(const CutGatherParams& p) : p_(p), cut_(p.cut) {}
  const char* name() const override { return "cut"; }
  bool needsDepthFilter() const override { return true; }
  void declareStats(StatNames& n) override {
    cuts_ = n.addSum("cuts");
    nodes_ = n.addSum("cut_nodes");
    capped_ = n.addSum("cuts_capped");
    cappedDraws_ = n.addSum("capped_draws");
    largest_ = n.addMax("largest_cut");
    overDefault_ = n.addSum("cuts_over_default_cap");
  }
  std::vector<std::string> aovNames() const override { return {"cutsize"}; }

  void prepare(const GatherContext& ctx, std::vector<VirtualLight>& lights, nlohmann::json& stats) override {
    if (lights.size() > p_.treeThreshold) {
      tree_ = std::make_unique<LightTree>(lights, ctx.scene->bounds().diagonal(), ctx.seed, p_.treeBuild,
                                          p_.rebuiltSubtreeLights);
      // The lights of a subtree then lie together in memory (the rebuilt subtrees and the
      // representatives of neighbouring cut nodes read neighbouring records).
      tree_->reorderLights(lights);
      stats["tree"] = {
          {"nodes", tree_->stats().nodes},
          {"depth", tree_->stats().depth},
          {"bytes_per_node", LightTree::bytesPerNode()},
          {"leaf_lights", tree_->rebuiltSubtreeLights()},
          {"bytes_per_light", double(tree_->nodes().size() * LightTree::bytesPerNode()) / double(ctx.lights->size()) +
                                  2 * sizeof(uint32_t)},
          {"time_build", tree_->stats().seconds}};
      if (p_.cut.floorFraction > 0) {
        auto t0 = std::chrono::steady_clock::now();
        const bool known = p_.cut.floorMean >= 0;
        double mean = known ? double(p_.cut.floorMean) : probeMeanLuminance(ctx);
        cut_.floorLuminance = float(p_.cut.floorFraction * mean);
        stats["threshold_floor"] = {
            {"fraction", p_.cut.floorFraction},
            {"probe_mean_luminance", mean},
            {"probed", !known},
            {"luminance", cut_.floorLuminance},
            {"time", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
      }
    } else {
      stats["tree"] = {
          {"skipped", "at most " + std::to_string(p_.treeThreshold) + " lights: every light is evaluated, no tree"}};
    }
  }

  int sampleGroup() const override { return tree_ && !cut_.stochastic ? std::max(1, cut_.group) : 1; }

  Spectrum gather(const GatherContext& ctx, const ShadingPoint& x, Rng& rng, RayCounters& c,
                  float* aov) const override {
    if (!tree_) return gatherAll(ctx, x, rng, c);
    CutPoint pt{x.si.p, x.frame, x.wo, &x.bsdf};
    CutStats cs;
    auto eval = [&](uint32_t i) { return ctx.pair(i, x, c); };
    Spectrum s = evaluateCut(*tree_, pt, cut_, eval, rng, cs, luminance(x.known));
    count(cs, c);
    if (aov) aov[0] = float(cs.cutNodes);
    return s;
  }

  Spectrum gatherGroup(const GatherContext& ctx, const std::vector<ShadingPoint>& pts, float known, Rng& rng,
                       RayCounters& c, float* aov) const override {
    thread_local std::vector<GatherPoint> gp;
    gp.clear();
    for (const ShadingPoint& x : pts) gp.push_back({CutPoint{x.si.p, x.frame, x.wo, &x.bsdf}, x.beta});
    CutStats cs;
    auto eval = [&](uint32_t light, uint32_t point) { return ctx.pair(light, pts[point], c); };
    Spectrum s = evaluateGroupCut(*tree_, gp, cut_, eval, rng, cs, known);
    count(cs, c);
    if (aov) aov[0] = float(cs.cutNodes);
    return s;
  }

  void report(const GatherContext& ctx, const RayCounters& c, bool full, nlohmann::json& out) const override {
    if (!tree_) return;
    double cuts = double(c.sum[cuts_]);
    uint64_t capped = c.sum[capped_];
    nlohmann::json j = {
        {"average", cuts > 0 ? double(c.sum[nodes_]) / cuts : 0.0},
        {"max", c.max[largest_]},
        {"cuts", c.sum[cuts_]},
        {"capped", capped},
        {"capped_percent", cuts > 0 ? 100.0 * double(capped) / cuts : 0.0},
        {"capped_draws_per_capped_cut", capped > 0 ? double(c.sum[cappedDraws_]) / double(capped) : 0.0},
        {"over_default_cap_percent", cuts > 0 ? 100.0 * double(c.sum[overDefault_]) / cuts : 0.0},
        {"ended_by_threshold_percent", cuts > 0 ? 100.0 * (1.0 - double(capped) / cuts) : 0.0}};
    if (full && ctx.width > 0 && ctx.height > 0) {
      auto t0 = std::chrono::steady_clock::now();
      Slack s = slack(ctx, slackPixelsFor(ctx.lights->size()));
      j["slack"] = {{"points", s.points},
                    {"refined_nodes", s.nodes},
                    {"median", s.median},
                    {"p90", s.p90},
                    {"time_slack", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
    }
    out["cut"] = j;
  }

 private:
  struct Slack {
    size_t points = 0, nodes = 0;
    double median = 0, p90 = 0;
  };

  void count(const CutStats& cs, RayCounters& c) const {
    c.sum[cuts_] += cs.cuts;
    c.sum[capped_] += cs.capped;
    c.sum[cappedDraws_] += cs.cappedDraws;
    c.sum[nodes_] += cs.cutNodes;
    // Cuts that the default cap would have stopped (this run's cap may be larger): cs holds one
    // cut (or one shared cut of a pixel's samples) per call.
    if (cs.cutNodes > uint64_t(CutParams{}.maxCut)) c.sum[overDefault_] += cs.cuts;
    c.max[largest_] = std::max(c.max[largest_], cs.maxCutSize);
  }

  // The image's mean luminance for the threshold floor, from 16 x 16 jittered camera rays: each
  // ray's shading points, their emission and the cut without the floor (at most 1,000 nodes),
  // weighted by their path throughput; rays that hit nothing count as 0. Direct light sampled
  // beside the cut (--direct sample) and the environment are not in it, which only lowers the
  // floor. Deterministic: one random
  // stream per probe, summed in probe order.
  double probeMeanLuminance(const GatherContext& ctx) const {
    if (!ctx.cameraPoints || ctx.width <= 0 || ctx.height <= 0) return 0.0;
    constexpr int n = 16;
    std::vector<double> value(n * n, 0.0);
    CutParams q = p_.cut;
    q.floorLuminance = 0;
    q.maxCut = std::min(q.maxCut, 1000);
    q.stochastic = false;
    const Scene& scene = *ctx.scene;
    tbb::task_arena arena(ctx.threads > 0 ? ctx.threads : tbb::task_arena::automatic);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, n * n), [&](const tbb::blocked_range<int>& r) {
        std::vector<ShadingPoint> pts;
        RayCounters rc;
        for (int k = r.begin(); k < r.end(); ++k) {
          Rng rng = Rng::forKey(ctx.seed, 0x666c6f6f72ULL, uint64_t(k));
          float px = (float(k % n) + rng.uniform()) * float(ctx.width) / n;
          float py = (float(k / n) + rng.uniform()) * float(ctx.height) / n;
          pts.clear();
          ctx.cameraPoints(scene.camera.generateRay(std::min(px, ctx.width - 1e-3f), std::min(py, ctx.height - 1e-3f),
                                                    ctx.width, ctx.height),
                           rc, pts);
          for (const ShadingPoint& x : pts) {
            CutPoint pt{x.si.p, x.frame, x.wo, &x.bsdf};
            CutStats cs;
            auto eval = [&](uint32_t i) { return ctx.pair(i, x, rc); };
            float v = luminance(x.beta * (x.known + evaluateCut(*tree_, pt, q, eval, rng, cs, luminance(x.known))));
            if (std::isfinite(v) && v > 0) value[size_t(k)] += v;
          }
        }
      });
    });
    double sum = 0;
    for (double v : value) sum += v;
    return sum / (n * n);
  }

  // At up to `pixels` pixel centres (a stratified grid) the cut is run with the kind's exact
  // unoccluded per-light values, and every refined node's bound / exact contribution is
  // collected. Costs pixels x lights evaluations.
  Slack slack(const GatherContext& ctx, int pixels) const {
    Slack out;
    const Scene& scene = *ctx.scene;
    const std::vector<VirtualLight>& lights = *ctx.lights;
    int n = std::max(1, int(std::lround(std::sqrt(double(pixels)))));
    std::vector<float> ratios, exact(lights.size());
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        Ray ray =
            scene.camera.generateRay((i + 0.5f) * ctx.width / n, (j + 0.5f) * ctx.height / n, ctx.width, ctx.height);
        ShadingPoint x;
        if (!scene.intersect(ray, &x.si)) continue;
        // The reflection half only: a probe pixel is one receiver (a transmitting point's
        // other half is a receiver of its own in the render).
        x.bsdf = scene.bsdf(x.si, &x.frame).reflection();
        x.wo = x.frame.toLocal(-ray.d);
        x.beta = Spectrum(1);
        x.known = Spectrum(0);
        x.depth = 1;
        if (x.wo.z <= 0 || !x.bsdf.hasNonDelta()) continue;
        Rng rng = Rng::forKey(0x736c61636bULL, uint64_t(j), uint64_t(i));
        for (size_t k = 0; k < lights.size(); ++k) exact[k] = ctx.kind->exact(lights[k], x, rng);
        CutPoint pt{x.si.p, x.frame, x.wo, &x.bsdf};
        cutSlack(*tree_, pt, p_.cut, exact, &ratios);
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

  CutGatherParams p_;
  CutParams cut_;  // p_.cut with the floor that prepare() probes
  std::unique_ptr<LightTree> tree_;
  int cuts_ = 0, nodes_ = 0, capped_ = 0, cappedDraws_ = 0, largest_ = 0, overDefault_ = 0;
};

}  // namespace

std::unique_ptr<Gatherer> makeCutGatherer(const CutGatherParams& p) { return std::make_unique<CutGatherer>(p); }

// Its registry row (methods.cpp lists it in gatherers()): the options read the typed
// parameters in ManyLightParams (p.many.cut and the direct light's), which `auto` and the run plan read too.
const GathererInfo& cutGatherer() {
  static const GathererInfo row{
      "cut",
      "cuts",
      "{noun} with a light tree and per-pixel cuts",
      {realOption(
           "--cut-error", [](MethodParams& p) -> float& { return p.many.cut.error; }, 0, 10,
           "cuts: relative error threshold of the cut")
           .swept({"0.02"}, "e"),
       realOption(
           "--cut-floor", [](MethodParams& p) -> float& { return p.many.cut.floorFraction; }, 0, 1,
           "cuts: dark pixels: below this fraction of the image's mean luminance (probed before the render) "
           "the threshold is absolute, --cut-error x fraction x mean (0: pure Weber; a pixel in shadow then "
           "refines its whole cut)"),
       integerOption(
           "--max-cut", [](MethodParams& p) -> int& { return p.many.cut.maxCut; }, 1, 1 << 24,
           "cuts: largest cut in nodes per shading point (a budget: raise it, e.g. 100000, for cuts that "
           "end by their error bound alone)"),
       rebuiltSubtreeLightsOption(),
       flagOption(
           "--stochastic", [](MethodParams& p) -> bool& { return p.many.cut.stochastic; },
           "cuts: sample one light per cut node instead of the fixed representative")
           .swept({"false", "true"}, "stoch"),
       integerOption(
           "--cut-group", [](MethodParams& p) -> int& { return p.many.cut.group; }, 1, 16,
           "cuts: samples of a pixel that share one cut (1: a cut per sample; not with --stochastic)"),
       choiceOption<DirectMode>(
           "--direct", [](MethodParams& p) -> DirectMode& { return p.many.direct; }, {"sample", "cut", "auto"},
           "cuts: direct light from sampled emitters (sample), or from the emitters as lights in "
           "the light tree with the virtual lights (cut: one cut covers direct and indirect "
           "light; emissive triangles as point samples, punctual lights as they are; the "
           "environment per --direct-env); auto: cut when the scene has more than " +
               std::to_string(kAutoTreeEmitters) + " emitters, and for progressive renders"),
       [] {
         MethodOption o = flagOption(
             "--direct-env", [](MethodParams& p) -> bool& { return p.many.envInCut; },
             "cuts with direct light through the cut: the environment sampled per shading "
             "point with MIS (sample), or as --direct-samples directional lights in the tree "
             "(cut; glossy reflections of it then show the directions)");
         o.type = OptionType::Choice;
         o.choices = {"sample", "cut"};
         o.get = [](const MethodParams& p) { return std::string(p.many.envInCut ? "cut" : "sample"); };
         o.set = [](MethodParams& p, const std::string& v) { p.many.envInCut = v == "cut"; };
         return o;
       }(),
       countOption(
           "--direct-samples", [](MethodParams& p) -> size_t& { return p.many.directSamples; }, 0,
           double(size_t(1) << 30),
           "cuts with --direct cut: point samples of the emissive triangles and directional samples of the "
           "environment, each (0: one per emissive triangle, at least 4096; 4096 of the environment)")},
      true,
      [](const MethodParams& p) {
        return makeCutGatherer(
            CutGatherParams{p.many.cut, p.many.treeThreshold, p.many.treeBuild, p.many.rebuiltSubtreeLights});
      },
      treeBytesPerLight};
  return row;
}

}  // namespace vslcuts
