#include "manylight/lightcut.h"

#include <algorithm>

namespace vslcuts {

ReceiverBound receiverBound(const CutPoint& pt) {
  ReceiverBound rb;
  rb.lobe = lobeBound(*pt.bsdf, pt.wo);
  rb.mirror = pt.frame.toWorld(Vec3(-pt.wo.x, -pt.wo.y, pt.wo.z));
  rb.wo = pt.frame.toWorld(pt.wo);
  rb.albedo = albedoBound(*pt.bsdf);
  rb.anisotropic = rb.lobe.gloss.any() && rb.lobe.alphaX != rb.lobe.alphaY;
  return rb;
}

float NodeBoundTerms::combine() const {
  float b = m * g * e;  // the flux is inside e
  if (spherical) b = std::min({b, rhoX * eArea, m * albedoArea});
  return std::isnan(b) ? kInf : b;
}

namespace {
// Where a node's glossy emission can reach x: the half-angle from the lobe-axis cone to the
// directions towards x (its half is a lower bound of the lights' half-vector angle) and the
// cosine bounding Fresnel from the incident directions. Shared by e and eArea.
struct EmissionGeometry {
  HalfAngle thetaH;
  float cosD = 0;
};
EmissionGeometry emissionGeometry(const LightTreeNode& n, const BoxView& view) {
  return EmissionGeometry{view.halfMinAngle(n.lobeAxes, true), view.cosHalfMaxAngle(n.inDirs, true)};
}
float emissionBound(float emitDiffuse, const GlossyLobe& gloss, float cosL, const EmissionGeometry& eg) {
  float e = emitDiffuse * cosL;
  if (gloss.any()) e += glossyBound(gloss, eg.thetaH, eg.cosD);
  return e;
}
}  // namespace

NodeBoundTerms nodeBoundTerms(const LightTreeNode& n, const CutPoint& pt, const ReceiverBound& rb,
                              bool spherical) {
  NodeBoundTerms t;
  t.spherical = spherical;
  // Every direction from x into a light's sphere points into the box of the spheres.
  const Box3& dirBox = spherical ? n.sphereBox : n.box;
  float cosX = boxCosineBound(dirBox, pt.x, pt.frame.n);
  float cosL = cosX > 0 ? orientedCosineBound(dirBox, pt.x, n.normals) : 0.0f;
  if (cosX <= 0 || cosL <= 0) return t;  // every term 0
  t.g = spherical ? sphereGeometryBound(n.box, pt.x, n.rMin, n.rMax) : pointGeometryBound(n.box, pt.x);
  // Glossy lobes: the half vector is at least half the angle between the lobe axis (mirror
  // direction) and the directions to the box, since reflecting about h instead of n rotates the
  // mirror direction by at most 2 angle(h, n).
  t.m = rb.lobe.diffuse * cosX;
  bool glossy = rb.lobe.gloss.any(), glossyLights = n.emitGloss.any();
  BoxView view;
  if (glossy || glossyLights) view = BoxView::of(dirBox, pt.x);
  if (glossy) {
    HalfAngle thetaH = view.halfMinAngle(DirCone::of(rb.mirror), false);
    float stretch = 0;
    if (rb.anisotropic) {
      // Anisotropic lobe: the cone of half vectors bounds P(h) with both alphas.
      Vec3 hAxis;
      float hAngle;
      if (!view.inside && halfVectorCone(rb.wo, view.dir, view.gamma() * 1.0001f + 1e-6f, &hAxis, &hAngle)) {
        Vec3 hl = pt.frame.toLocal(hAxis);
        stretch = stretchedCapMin(hl, hAngle, rb.lobe.alphaX, rb.lobe.alphaY);
        HalfAngle cap = HalfAngle::ofAngle(safeAcos(hl.z) - hAngle);
        if (cap.atLeast(thetaH)) thetaH = cap;
      }
    }
    // wo.h = cos(angle(wo, wi) / 2) >= cos(largest angle from wo to the box / 2) bounds Fresnel.
    t.m += glossyBound(rb.lobe.gloss, thetaH, view.cosHalfMaxAngle(DirCone::of(rb.wo), false), stretch);
  }
  EmissionGeometry eg;
  if (glossyLights) eg = emissionGeometry(n, view);
  t.e = emissionBound(n.emitDiffuse, n.emitGloss, cosL, eg);
  if (spherical) {
    t.rhoX = rb.albedo;
    t.eArea = emissionBound(n.emitDiffuseArea, n.emitGlossArea, cosL, eg);
    t.albedoArea = n.albedoArea;
  }
  return t;
}

float nodeBound(const LightTreeNode& n, const CutPoint& pt, const ReceiverBound& rb, bool spherical) {
  return nodeBoundTerms(n, pt, rb, spherical).combine();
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
                     const std::function<Spectrum(uint32_t)>& evalLight, Rng& rng, CutStats& stats,
                     float known, std::vector<std::pair<int32_t, float>>* refined) {
  const std::vector<LightTreeNode>& nodes = tree.nodes();
  if (nodes.empty()) return Spectrum(0);
  ReceiverBound rb = receiverBound(pt);
  thread_local std::vector<Entry> heap;
  heap.clear();
  known = std::isfinite(known) ? std::max(known, 0.0f) : 0.0f;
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
    if (!nodes[0].leaf()) heap.push_back({nodeBound(nodes[0], pt, rb, spherical), 0, rv});
  }
  while (!heap.empty() && int(cutSize) < p.maxCut) {
    std::pop_heap(heap.begin(), heap.end());
    Entry top = heap.back();
    if (!(top.bound > p.error * (known + std::max(luminance(total), 0.0f)))) {
      std::push_heap(heap.begin(), heap.end());
      break;
    }
    heap.pop_back();
    if (refined) refined->push_back({top.node, top.bound});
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
      if (!cn.leaf()) {
        heap.push_back({nodeBound(cn, pt, rb, spherical), ci, rv});
        std::push_heap(heap.begin(), heap.end());
      }
    }
    ++cutSize;
  }
  // Stopped by the size limit with a node still above the threshold?
  if (!heap.empty() && int(cutSize) >= p.maxCut) {
    float worst = heap.front().bound;  // still a max-heap
    if (worst > p.error * (known + std::max(luminance(total), 0.0f))) ++stats.capped;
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

void cutSlack(const LightTree& tree, const CutPoint& pt, bool spherical, const CutParams& p,
              const std::vector<float>& exact, std::vector<float>* ratios) {
  const std::vector<LightTreeNode>& nodes = tree.nodes();
  if (nodes.empty()) return;
  // Exact subtree sums: children come after their parent in the node array.
  std::vector<double> sum(nodes.size(), 0.0);
  for (size_t k = nodes.size(); k-- > 0;)
    sum[k] = nodes[k].leaf() ? double(exact[nodes[k].rep]) : sum[nodes[k].child[0]] + sum[nodes[k].child[1]];
  std::vector<std::pair<int32_t, float>> refined;
  CutStats cs;
  CutParams q = p;
  q.stochastic = false;
  Rng rng(0, 0);
  evaluateCut(tree, pt, spherical, q, [&](uint32_t i) { return Spectrum(exact[i]); }, rng, cs, 0.0f, &refined);
  for (const auto& [node, bound] : refined)
    if (sum[node] > 0) ratios->push_back(float(double(bound) / sum[node]));
}

}  // namespace vslcuts
