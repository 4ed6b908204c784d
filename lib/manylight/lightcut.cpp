#include "manylight/lightcut.h"

#include <algorithm>

namespace vslcuts {

ReceiverBound receiverBound(const CutPoint& pt) {
  ReceiverBound rb;
  rb.lobe = lobeBound(*pt.bsdf, pt.wo);
  rb.mirror = pt.frame.toWorld(Vec3(-pt.wo.x, -pt.wo.y, pt.wo.z));
  rb.wo = pt.frame.toWorld(pt.wo);
  return rb;
}

float nodeBound(const LightTreeNode& n, const CutPoint& pt, const ReceiverBound& rb, bool spherical) {
  Box3 dirBox = spherical ? n.box.grown(n.rMax) : n.box;
  float g = spherical ? sphereGeometryBound(n.box, pt.x, n.rMin, n.rMax) : pointGeometryBound(n.box, pt.x);
  float cosX = boxCosineBound(dirBox, pt.x, pt.frame.n);
  if (cosX <= 0) return 0.0f;
  // Glossy lobes: the half vector is at least half the angle between the lobe axis (mirror
  // direction) and the directions to the box, since reflecting about h instead of n rotates the
  // mirror direction by at most 2 angle(h, n).
  float m = rb.lobe.diffuse * cosX;
  // wo.h = cos(angle(wo, wi) / 2) >= cos(largest angle from wo to the box / 2) bounds Fresnel.
  if (rb.lobe.gloss.any())
    m += glossyBound(rb.lobe.gloss, 0.5f * minAngleToBox(rb.mirror, dirBox, pt.x, false),
                     std::cos(0.5f * maxAngleToBox(rb.wo, dirBox, pt.x, false)));
  float cosL = orientedCosineBound(dirBox, pt.x, n.normals);
  if (cosL <= 0) return 0.0f;
  float e = n.emitDiffuse * cosL;
  if (n.emitGloss.any()) {
    float beta = n.lobeAxes.cosTheta <= -1 ? kPi : safeAcos(n.lobeAxes.cosTheta);
    float delta = std::max(0.0f, minAngleToBox(n.lobeAxes.axis, dirBox, pt.x, true) - beta);
    float betaIn = n.inDirs.cosTheta <= -1 ? kPi : safeAcos(n.inDirs.cosTheta);
    float maxD = std::min(kPi, maxAngleToBox(n.inDirs.axis, dirBox, pt.x, true) + betaIn);
    e += glossyBound(n.emitGloss, 0.5f * delta, std::cos(0.5f * maxD));
  }
  float b = m * g * e;  // the flux is inside e
  return std::isnan(b) ? kInf : b;
}

namespace {
struct Entry {
  float bound;
  int32_t node;
  Spectrum repValue;  // the representative's contribution, unscaled
  bool operator<(const Entry& o) const { return bound < o.bound; }
};
}  // namespace

Spectrum evaluateCut(const LightTree& tree, const CutPoint& pt, bool spherical, const CutParams& p,
                     const std::function<Spectrum(uint32_t)>& evalLight, Rng& rng, CutStats& stats) {
  const std::vector<LightTreeNode>& nodes = tree.nodes();
  if (nodes.empty()) return Spectrum(0);
  ReceiverBound rb = receiverBound(pt);
  thread_local std::vector<Entry> heap;
  thread_local std::vector<std::pair<int32_t, Spectrum>> leaves;
  heap.clear();
  leaves.clear();
  // Node estimate = repValue * lum(node) / lum(representative light).
  auto estimate = [&](int32_t ni, const Spectrum& rv, float repLum) {
    return repLum > 0 ? rv * (nodes[ni].lum / repLum) : Spectrum(0);
  };
  auto repLumOf = [&](uint32_t light) { return tree.lightLum(light); };
  Spectrum total(0);
  size_t cutSize = 1;
  {
    uint32_t r = nodes[0].rep;
    Spectrum rv = evalLight(r);
    ++stats.evaluations;
    total = estimate(0, rv, repLumOf(r));
    if (nodes[0].leaf()) {
      leaves.push_back({0, total});
    } else {
      heap.push_back({nodeBound(nodes[0], pt, rb, spherical), 0, rv});
    }
  }
  while (!heap.empty() && int(cutSize) < p.maxCut) {
    std::pop_heap(heap.begin(), heap.end());
    Entry top = heap.back();
    if (!(top.bound > p.error * std::max(luminance(total), 0.0f))) {
      std::push_heap(heap.begin(), heap.end());
      break;
    }
    heap.pop_back();
    const LightTreeNode& n = nodes[top.node];
    uint32_t parentRep = n.rep;
    total -= estimate(top.node, top.repValue, repLumOf(parentRep));
    for (int c = 0; c < 2; ++c) {
      int32_t ci = n.child[c];
      const LightTreeNode& cn = nodes[ci];
      Spectrum rv;
      if (cn.rep == parentRep) {
        rv = top.repValue;
      } else {
        rv = evalLight(cn.rep);
        ++stats.evaluations;
      }
      Spectrum est = estimate(ci, rv, repLumOf(cn.rep));
      total += est;
      if (cn.leaf()) {
        leaves.push_back({ci, est});
      } else {
        heap.push_back({nodeBound(cn, pt, rb, spherical), ci, rv});
        std::push_heap(heap.begin(), heap.end());
      }
    }
    ++cutSize;
  }
  if (p.stochastic) {
    // Replace each interior cut node's fixed-representative estimate by one flux-proportional
    // sample of its subtree: P(light) = lum(light) / lum(node), so the estimate keeps its form.
    for (const Entry& e : heap) {
      total -= estimate(e.node, e.repValue, repLumOf(nodes[e.node].rep));
      int32_t ni = e.node;
      while (!nodes[ni].leaf()) {
        const LightTreeNode& n = nodes[ni];
        float la = nodes[n.child[0]].lum, lb = nodes[n.child[1]].lum;
        float u = rng.uniform();
        ni = (la + lb > 0 ? u * (la + lb) < la : u < 0.5f) ? n.child[0] : n.child[1];
      }
      uint32_t light = nodes[ni].rep;
      Spectrum rv = light == nodes[e.node].rep ? e.repValue : evalLight(light);
      if (light != nodes[e.node].rep) ++stats.evaluations;
      total += estimate(e.node, rv, repLumOf(light));
    }
  }
  ++stats.cuts;
  stats.cutNodes += cutSize;
  stats.maxCutSize = std::max<uint64_t>(stats.maxCutSize, cutSize);
  return glm::max(total, Spectrum(0));
}

}  // namespace vslcuts
