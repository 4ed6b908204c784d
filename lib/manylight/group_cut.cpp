#include "manylight/group_cut.h"

#include <algorithm>

namespace vslcuts {

namespace {
struct GatherNode {
  ReceiverBound rb;
  float w = 0;       // sum of the points' weights (largest channel)
  uint32_t rep = 0;  // representative point
  int32_t child[2] = {-1, -1};
  bool leaf() const { return child[0] < 0; }
};

// Splits the points at the median of their widest axis; representatives drawn by weight.
int32_t buildGather(std::vector<GatherNode>& out, const std::vector<ReceiverBound>& leafBounds,
                    const std::vector<float>& w, std::vector<uint32_t>& idx, size_t b, size_t e,
                    const std::vector<GatherPoint>& pts, Rng& rng) {
  int32_t self = int32_t(out.size());
  out.emplace_back();
  if (e - b == 1) {
    out[self].rb = leafBounds[idx[b]];
    out[self].w = w[idx[b]];
    out[self].rep = idx[b];
    return self;
  }
  Box3 box;
  for (size_t i = b; i < e; ++i) box.extend(pts[idx[i]].pt.x);
  Vec3 ext = box.hi - box.lo;
  int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
  size_t mid = b + (e - b) / 2;
  std::nth_element(idx.begin() + long(b), idx.begin() + long(mid), idx.begin() + long(e),
                   [&](uint32_t i, uint32_t j) { return pts[i].pt.x[axis] < pts[j].pt.x[axis]; });
  int32_t c0 = buildGather(out, leafBounds, w, idx, b, mid, pts, rng);
  int32_t c1 = buildGather(out, leafBounds, w, idx, mid, e, pts, rng);
  GatherNode& n = out[self];
  n.child[0] = c0, n.child[1] = c1;
  n.rb = merge(out[c0].rb, out[c1].rb);
  n.w = out[c0].w + out[c1].w;
  float u = rng.uniform();
  n.rep = (n.w > 0 ? u * n.w < out[c0].w : u < 0.5f) ? out[c0].rep : out[c1].rep;
  return self;
}

struct Entry {
  float bound;
  int32_t light, gather;
  // The light node's representative, weights, children and box diagonal (a rebuilt subtree of
  // the light tree is not rebuilt to refine it).
  uint32_t rep;
  float lum, repLum, diagonal;
  int32_t child[2];
  Spectrum repValue;  // the representative pair's contribution, unweighted
  bool operator<(const Entry& o) const { return bound < o.bound; }
};
}  // namespace

Spectrum evaluateGroupCut(const LightTree& tree, const std::vector<GatherPoint>& points, const CutParams& p,
                          const std::function<Spectrum(uint32_t, uint32_t)>& evalLight, Rng& rng, CutStats& stats,
                          float known) {
  if (tree.empty() || points.empty()) return Spectrum(0);
  known = std::isfinite(known) ? std::max(known, 0.0f) : 0.0f;
  std::vector<ReceiverBound> leafBounds(points.size());
  std::vector<float> w(points.size());
  for (size_t j = 0; j < points.size(); ++j) {
    leafBounds[j] = receiverBound(points[j].pt);
    w[j] = std::max(maxComponent(points[j].weight), 0.0f);
  }
  std::vector<GatherNode> g;
  g.reserve(2 * points.size());
  std::vector<uint32_t> idx(points.size());
  for (size_t j = 0; j < idx.size(); ++j) idx[j] = uint32_t(j);
  buildGather(g, leafBounds, w, idx, 0, idx.size(), points, rng);

  // Entry estimate: the representative pair scaled to the light node's flux and the gather
  // node's weight (W_G / w_rep x weight_rep is weight_rep / P(rep)).
  auto estimate = [&](float lum, float repLum, int32_t gi, const Spectrum& rv) {
    float wr = w[g[gi].rep];
    if (!(repLum > 0) || !(wr > 0)) return Spectrum(0);
    return rv * points[g[gi].rep].weight * (lum / repLum * (g[gi].w / wr));
  };
  // A light reference (LightTree's: stored, rebuilt or a light) with its node, which a light
  // needs only for a bound against a set of points (its leafNode()).
  LightTreeNode scratch;
  struct LightRef {
    int32_t ref;
    uint32_t rep;
    float lum, repLum;
    const LightTreeNode* node;
  };
  auto describe = [&](int32_t li, bool needNode) {
    if (LightTree::isLeaf(li) && !needNode) {
      uint32_t l = tree.lightOf(li);
      return LightRef{li, l, tree.lightLum(l), tree.lightLum(l), nullptr};
    }
    const LightTreeNode& n = tree.cached(li, scratch);
    return LightRef{li, n.rep, n.lum, n.repLum, &n};
  };
  thread_local std::vector<Entry> heap;
  heap.clear();
  Spectrum total(0);
  size_t cutSize = 0;
  auto add = [&](const LightRef& l, int32_t gi, const Spectrum& rv) {
    total += estimate(l.lum, l.repLum, gi, rv);
    ++cutSize;
    if (LightTree::isLeaf(l.ref) && g[gi].leaf()) return;  // exact
    const LightTreeNode& n = *l.node;
    float diag = n.sphereBox.diagonal();  // the box itself for points (radius 0)
    heap.push_back(
        {g[gi].w * nodeBound(n, g[gi].rb), l.ref, gi, l.rep, l.lum, l.repLum, diag, {n.child[0], n.child[1]}, rv});
    std::push_heap(heap.begin(), heap.end());
  };
  {
    LightRef r = describe(tree.root(), !g[0].leaf() || !LightTree::isLeaf(tree.root()));
    add(r, 0, evalLight(r.rep, g[0].rep));
  }
  ++stats.evaluations;
  // The floor scales with the points' summed weight, as the estimate does.
  const float floorLum = p.floorLuminance * g[0].w;
  auto threshold = [&] { return p.error * std::max(known + std::max(luminance(total), 0.0f), floorLum); };
  while (!heap.empty() && int(cutSize) < p.maxCut) {
    std::pop_heap(heap.begin(), heap.end());
    Entry top = heap.back();
    if (!(top.bound > threshold())) {
      std::push_heap(heap.begin(), heap.end());
      break;
    }
    heap.pop_back();
    total -= estimate(top.lum, top.repLum, top.gather, top.repValue);
    --cutSize;
    const bool lightLeaf = LightTree::isLeaf(top.light);
    const GatherNode& gn = g[top.gather];
    // Split the gather node when the light node cannot be split, when the points are spread
    // wider than the lights, or when their normals or mirror directions differ by more than
    // 0.1 rad (points on different surfaces: the merged receiver bound is what is loose).
    constexpr float kConeSplit = 0.1f;
    bool splitGather =
        lightLeaf || (!gn.leaf() && (gn.rb.points.diagonal() > top.diagonal || gn.rb.normals.angle() > kConeSplit ||
                                     gn.rb.mirrors.angle() > kConeSplit));
    for (int c = 0; c < 2; ++c) {
      int32_t li = splitGather ? top.light : top.child[c];
      int32_t gi = splitGather ? gn.child[c] : top.gather;
      LightRef l = describe(li, !LightTree::isLeaf(li) || !g[gi].leaf());
      uint32_t point = g[gi].rep;
      Spectrum rv = top.repValue;
      if (l.rep != top.rep || point != gn.rep) {
        rv = evalLight(l.rep, point);
        ++stats.evaluations;
      }
      add(l, gi, rv);
    }
  }
  if (!heap.empty() && int(cutSize) >= p.maxCut && heap.front().bound > threshold()) {
    ++stats.capped;
    // The light nodes whose bound is above kCappedDrawShare of the rest of the group's light get
    // a light drawn for this group in proportion to flux (lightcut.h, CutParams::sampleCapped);
    // the gather nodes' representative points are drawn per group already.
    if (p.sampleCapped) {
      // All the group has but the node's own estimate, so that the choice does not depend on
      // it (lightcut.cpp, evaluateCut).
      const float all = known + std::max(luminance(total), 0.0f);
      for (const Entry& e : heap) {
        if (LightTree::isLeaf(e.light)) continue;
        float own = luminance(estimate(e.lum, e.repLum, e.gather, e.repValue));
        if (!(e.bound > kCappedDrawShare * std::max(all - own, floorLum))) continue;
        total -= estimate(e.lum, e.repLum, e.gather, e.repValue);
        uint32_t light = tree.drawLight(e.child, rng, scratch);
        uint32_t point = g[e.gather].rep;
        Spectrum rv = light == e.rep ? e.repValue : evalLight(light, point);
        if (light != e.rep) ++stats.evaluations;
        ++stats.cappedDraws;
        total += estimate(e.lum, tree.lightLum(light), e.gather, rv);
      }
    }
  }
  ++stats.cuts;
  stats.cutNodes += cutSize;
  stats.maxCutSize = std::max<uint64_t>(stats.maxCutSize, cutSize);
  return glm::max(total, Spectrum(0));
}

}  // namespace vslcuts
