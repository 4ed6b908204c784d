// Light-tree sampling (--method vpl-tree, vsl-tree): at each shading point, --tree-samples lights
// are drawn by descending the light tree, each child chosen in proportion to its node bound at
// the point (Conty Estevez and Kulla 2018 applied to virtual lights; a stochastic lightcut of
// size 1, Yuksel 2019), and each is weighted by 1 / its probability: unbiased for the light set,
// with no threshold and no cap. At most ManyLightParams::treeThreshold lights (16): no tree,
// every light is evaluated.
//
// The whole gatherer, its options and its registry row are in this file (methods.h: Adding a
// gatherer); methods.cpp lists treeSamplingGatherer().
#include <cmath>

#include "integrator/gather_brute.h"
#include "integrator/methods.h"
#include "manylight/light_tree.h"
#include "manylight/lightcut.h"

namespace vslcuts {

namespace {

const RowValue<int> kSamples{"--tree-samples", 8};  // lights drawn per shading point (a shadow ray each)

struct TreeSamplingParams {
  int samples;
  size_t treeThreshold;
  int rebuiltSubtreeLights;
};

class TreeSamplingGatherer : public Gatherer {
 public:
  explicit TreeSamplingGatherer(const TreeSamplingParams& p) : p_(p) {}
  const char* name() const override { return "tree"; }
  bool needsDepthFilter() const override { return true; }
  void declareStats(StatNames& n) override {
    draws_ = n.addSum("tree_draws");
    zero_ = n.addSum("tree_draws_zero_bound");
    steps_ = n.addSum("tree_steps");
  }

  void prepare(const GatherContext& ctx, std::vector<VirtualLight>& lights, nlohmann::json& stats) override {
    if (lights.size() <= p_.treeThreshold) {
      stats["tree"] = {
          {"skipped", "at most " + std::to_string(p_.treeThreshold) + " lights: every light is evaluated, no tree"}};
      return;
    }
    tree_ = std::make_unique<LightTree>(lights, ctx.scene->bounds().diagonal(), ctx.seed, LightTreeBuild::TopDown,
                                        p_.rebuiltSubtreeLights);
    tree_->reorderLights(lights);
    stats["tree"] = {{"nodes", tree_->stats().nodes},
                     {"depth", tree_->stats().depth},
                     {"leaf_lights", tree_->rebuiltSubtreeLights()},
                     {"time_build", tree_->stats().seconds},
                     {"samples_per_point", p_.samples}};
  }

  Spectrum gather(const GatherContext& ctx, const ShadingPoint& x, Rng& pathRng, RayCounters& c,
                  float* /*aov*/) const override {
    if (!tree_) return gatherAll(ctx, x, pathRng, c);
    // The draws have a stream of their own keyed by the point, so the camera path's stream is
    // untouched: the same paths as brute force (a comparison of the two is of the gatherers).
    Rng rng = Rng::forKey(x.key, 0x7472656573616d70ULL);
    const CutPoint pt{x.si.p, x.frame, x.wo, &x.bsdf};
    const ReceiverBound rb = receiverBound(pt);
    Spectrum sum(0);
    LightTreeNode scratch, childScratch[2];
    for (int k = 0; k < p_.samples; ++k) {
      ++c.sum[draws_];
      int32_t ref = tree_->root();
      double prob = 1;
      bool zero = false;
      while (!LightTree::isLeaf(ref)) {
        const LightTreeNode& n = tree_->node(ref, scratch);
        const int32_t child[2] = {n.child[0], n.child[1]};
        // Each child's weight is its bound at x (an upper bound of its light there: a child
        // bounded by 0 holds no light for x, so never drawing it keeps the estimate unbiased).
        // Where a bound is not finite (x inside a node's box of points) the flux decides.
        double w[2];
        for (int s = 0; s < 2; ++s) {
          const LightTreeNode& cn = LightTree::isLeaf(child[s])
                                        ? (childScratch[s] = tree_->leafNode(tree_->lightOf(child[s])))
                                        : tree_->node(child[s], childScratch[s]);
          // The bound itself: it beat Conty Estevez and Kulla's importance (the distance to the
          // node's centre) and the flux alone by 6-18x in relMSE (docs/benchmarks/gatherers_mrcs.md).
          w[s] = double(nodeBound(cn, rb));
        }
        if (!std::isfinite(w[0]) || !std::isfinite(w[1]))
          w[0] = double(tree_->lum(child[0])), w[1] = double(tree_->lum(child[1]));
        const double total = w[0] + w[1];
        ++c.sum[steps_];
        if (!(total > 0)) {
          zero = true;
          break;
        }
        const int pick = rng.uniform() * total < w[0] ? 0 : 1;
        prob *= w[pick] / total;
        ref = child[pick];
      }
      if (zero) {
        ++c.sum[zero_];
        continue;
      }
      Spectrum v = ctx.pair(tree_->lightOf(ref), x, c);
      if (!isBlack(v)) sum += v / float(prob);
    }
    return sum / float(p_.samples);
  }

  void report(const GatherContext&, const RayCounters& c, bool, nlohmann::json& out) const override {
    if (!tree_) return;
    double draws = double(c.sum[draws_]);
    out["tree_sampling"] = {{"draws", c.sum[draws_]},
                            {"zero_bound_percent", draws > 0 ? 100.0 * double(c.sum[zero_]) / draws : 0.0},
                            {"steps_per_draw", draws > 0 ? double(c.sum[steps_]) / draws : 0.0}};
  }

 private:
  TreeSamplingParams p_;
  std::unique_ptr<LightTree> tree_;
  int draws_ = 0, zero_ = 0, steps_ = 0;
};

}  // namespace

const GathererInfo& treeSamplingGatherer() {
  static const GathererInfo row{
      "tree",
      "tree",
      "{noun} sampled per shading point by descending the light tree",
      {kSamples
           .option(1, 1 << 16,
                   "tree sampling: lights drawn per shading point by descending the light tree in proportion to "
                   "the children's bounds (one shadow ray each)")
           .swept({"8"}, "k"),
       rebuiltSubtreeLightsOption()},
      false,
      [](const MethodParams& p) -> std::unique_ptr<Gatherer> {
        return std::make_unique<TreeSamplingGatherer>(
            TreeSamplingParams{kSamples.value(p), p.many.treeThreshold, p.many.rebuiltSubtreeLights});
      },
      treeBytesPerLight,
      false};
  return row;
}

}  // namespace vslcuts
