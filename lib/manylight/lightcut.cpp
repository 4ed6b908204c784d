#include "manylight/lightcut.h"

#include <algorithm>

namespace vslcuts {

ReceiverBound receiverBound(const CutPoint& pt) {
  ReceiverBound rb;
  rb.points.extend(pt.x);
  rb.normals = DirCone::of(pt.frame.n);
  rb.mirrors = DirCone::of(pt.frame.toWorld(Vec3(-pt.wo.x, -pt.wo.y, pt.wo.z)));
  rb.wos = DirCone::of(pt.frame.toWorld(pt.wo));
  rb.lobe = lobeBound(*pt.bsdf, pt.wo);
  rb.albedo = albedoBound(*pt.bsdf);
  rb.anisotropic = rb.lobe.gloss.any() && rb.lobe.alphaX != rb.lobe.alphaY;
  rb.frame = pt.frame;
  return rb;
}

ReceiverBound merge(const ReceiverBound& a, const ReceiverBound& b) {
  ReceiverBound m = a;
  m.points.extend(b.points);
  m.normals = merge(a.normals, b.normals);
  m.mirrors = merge(a.mirrors, b.mirrors);
  m.wos = merge(a.wos, b.wos);
  m.lobe.maxWith(b.lobe);
  m.albedo = std::max(a.albedo, b.albedo);
  m.anisotropic = false;  // the two-alpha bound needs one frame
  return m;
}

float NodeBoundTerms::combine() const {
  // The flux is inside e.
  float m = mD + mG;
  float b = g * std::min(std::min(mD * eD, jointDD) + mD * eG + mG * (eD + eG), normalJoint);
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

NodeBoundTerms nodeBoundTerms(const LightTreeNode& n, const ReceiverBound& rb) {
  NodeBoundTerms t;
  // A node holding a point (an emitter of `--direct cut`, radius 0) keeps m g e alone: g is the
  // sphere bound with r_min = 0, which is at least 1 / d^2, so m g e bounds its points and its
  // spheres alike, while the area terms know nothing of the points.
  t.spherical = n.rMin > 0;
  // Points only (r_max = 0): the sphere box is the box, and the sphere bound with r_min = r_max = 0
  // is 1 / d^2, the point bound.
  const bool spheres = n.rMax > 0;
  // Every direction from a receiver into a light's sphere points into D = (box of the spheres)
  // - (box of the receivers); the bounds below take D with the receivers at the origin.
  const Vec3 o(0);
  Box3 D = minkowskiDifference(spheres ? n.sphereBox : n.box, rb.points);
  float cosX = widenByCone(boxCosineBound(D, o, rb.normals.axis), rb.normals);
  float cosL = cosX > 0 ? orientedCosineBound(D, o, n.normals) : 0.0f;
  if (cosX <= 0 || cosL <= 0) return t;  // every term 0
  Box3 centres = minkowskiDifference(n.box, rb.points);
  t.g = spheres ? sphereGeometryBound(centres, o, n.rMin, n.rMax) : pointGeometryBound(centres, o);
  // Glossy lobes: the half vector is at least half the angle between the lobe axis (mirror
  // direction) and the directions to the box, since reflecting about h instead of n rotates the
  // mirror direction by at most 2 angle(h, n); a cone of mirror directions takes its half-angle off.
  t.mD = rb.lobe.diffuse * cosX;
  bool glossy = rb.lobe.gloss.any(), glossyLights = n.emitGloss.any();
  BoxView view;
  if (glossy || glossyLights) view = BoxView::of(D, o);
  HalfAngle thetaH;
  float stretch = 0, cosDX = 0;
  if (glossy) {
    thetaH = view.halfMinAngle(rb.mirrors, false);
    if (rb.anisotropic) {
      // Anisotropic lobe: the cone of half vectors bounds P(h) with both alphas.
      Vec3 hAxis;
      float hAngle;
      if (!view.inside && halfVectorCone(rb.wos.axis, view.dir, view.gamma() * 1.0001f + 1e-6f, &hAxis, &hAngle)) {
        Vec3 hl = rb.frame.toLocal(hAxis);
        stretch = stretchedCapMin(hl, hAngle, rb.lobe.alphaX, rb.lobe.alphaY);
        HalfAngle cap = HalfAngle::ofAngle(safeAcos(hl.z) - hAngle);
        if (cap.atLeast(thetaH)) thetaH = cap;
      }
    }
    // wo.h = cos(angle(wo, wi) / 2) >= cos(largest angle from wo to the box / 2) bounds Fresnel.
    cosDX = view.cosHalfMaxAngle(rb.wos, false);
    // The incident direction's cosine is at most cosX: GGX masking there.
    t.mG = glossyBound(rb.lobe.gloss, thetaH, cosDX, stretch, maskingFactor(rb.lobe.gloss, cosX));
  }
  EmissionGeometry eg;
  if (glossyLights) eg = emissionGeometry(n, view);
  t.eD = n.emitDiffuse * cosL;
  if (glossyLights) t.eG = glossyBound(n.emitGloss, eg.thetaH, eg.cosD, 0.0f, maskingFactor(n.emitGloss, cosL));
  // Factors that face away (docs/cut_bounds.md, "Receivers and lights that face away"):
  // a(w) = angle(w, receiver normal) and b(w) = angle(-w, light normal), each to the nearest
  // normal of its cone, sum to at least G = facingGap (the triangle inequality on the sphere).
  // Diffuse with diffuse: cos a cos b = (cos(a - b) + cos(a + b)) / 2 <= (1 + cos G) / 2 while
  // G < pi, and 0 from pi on (one cosine is then negative).
  const float gap = facingGap(rb.normals, n.normals);
  if (gap > 0 && t.mD > 0 && t.eD > 0)
    t.jointDD = rb.lobe.diffuse * n.emitDiffuse * (gap < kPi ? 0.5f * (1 + std::cos(gap)) : 0.0f);
  // Every lobe at once: each side's f cos falls with its angle from the normal (the diffuse
  // cosine; GGX masking, maskingFactor; both 0 from pi/2 on). For any s, every direction has
  // a >= s or b >= G - s, so every light has
  //   f_x cos_x f_i cos_i <= m(s) e_i(B) + m(A) e_i(G - s),
  // m(A) = m and e(B) = e the bounds above (A = acos(cosX), B = acos(cosL), the box's own
  // angles), m(s) and e(G - s) the same with the cosine and masking taken at that angle. It
  // gains only when A + B < G; s = A + (G - A - B) / 2 splits what is left in two. It bites on
  // coplanar and facing-away receivers and lights (G near pi), where the product m e of the
  // box's bounds is far from 0.
  {
    // Any s is a valid split (the branches hold for every s); A and B only choose a good one,
    // so a fast acos does (Abramowitz and Stegun 4.4.45, within 7e-5 rad).
    auto acosFast = [](float c) {
      float a = std::abs(clampf(c, -1.0f, 1.0f));
      float r = std::sqrt(1 - a) * (1.5707288f + a * (-0.2121144f + a * (0.0742610f - 0.0187293f * a)));
      return c >= 0 ? r : kPi - r;
    };
    const float A = acosFast(cosX), B = acosFast(cosL);
    if (gap > A + B) {
      const float s = A + 0.5f * (gap - A - B);
      const float cs = s < 0.5f * kPi ? std::cos(s) : 0.0f, ce = gap - s < 0.5f * kPi ? std::cos(gap - s) : 0.0f;
      float mS = rb.lobe.diffuse * cs;
      if (glossy) mS += glossyBound(rb.lobe.gloss, thetaH, cosDX, stretch, maskingFactor(rb.lobe.gloss, cs));
      float eS = n.emitDiffuse * ce;
      if (glossyLights) eS += glossyBound(n.emitGloss, eg.thetaH, eg.cosD, 0.0f, maskingFactor(n.emitGloss, ce));
      t.normalJoint = mS * (t.eD + t.eG) + (t.mD + t.mG) * eS;
    }
  }
  if (t.spherical) {
    t.rhoX = rb.albedo;
    t.eArea = emissionBound(n.emitDiffuseArea, n.emitGlossArea, cosL, eg);
    t.albedoArea = n.albedoArea;
  }
  return t;
}

float nodeBound(const LightTreeNode& n, const ReceiverBound& rb) { return nodeBoundTerms(n, rb).combine(); }

namespace {
// A cut node with what its refinement needs (a rebuilt subtree is not rebuilt again). The heap
// orders (bound, index) pairs, 8 bytes each, not the 40-byte entries, so that sifting moves
// little.
struct Entry {
  float bound;
  int32_t node;
  uint32_t rep;
  float lum, repLum;
  int32_t child[2];
  Spectrum repValue;  // the representative's contribution, unscaled
};
struct HeapItem {
  float bound;
  uint32_t entry;
  bool operator<(const HeapItem& o) const { return bound < o.bound; }
};
}  // namespace

Spectrum evaluateCut(const LightTree& tree, const CutPoint& pt, const CutParams& p,
                     const std::function<Spectrum(uint32_t)>& evalLight, Rng& rng, CutStats& stats, float known,
                     std::vector<std::pair<int32_t, float>>* refined) {
  if (tree.empty()) return Spectrum(0);
  ReceiverBound rb = receiverBound(pt);
  thread_local std::vector<Entry> entries;
  thread_local std::vector<HeapItem> heap;
  entries.clear();
  heap.clear();
  known = std::isfinite(known) ? std::max(known, 0.0f) : 0.0f;
  // Estimate of a subtree (a node or a light) = repValue * lum(subtree) / lum(rep); a light's
  // is its value.
  auto estimate = [](float lum, float repLum, const Spectrum& rv) {
    return repLum > 0 ? rv * (lum / repLum) : Spectrum(0);
  };
  LightTreeNode scratch;
  // An inner node into the cut: its estimate joins the total and it waits on the heap.
  auto push = [&](int32_t ref, const LightTreeNode& n, const Spectrum& rv, Spectrum& total) {
    total += estimate(n.lum, n.repLum, rv);
    float b = nodeBound(n, rb);
    heap.push_back({b, uint32_t(entries.size())});
    entries.push_back({b, ref, n.rep, n.lum, n.repLum, {n.child[0], n.child[1]}, rv});
    std::push_heap(heap.begin(), heap.end());
  };
  Spectrum total(0);
  size_t cutSize = 1;
  {
    const int32_t root = tree.root();
    ++stats.evaluations;
    if (LightTree::isLeaf(root)) {
      total = evalLight(tree.lightOf(root));
    } else {
      const LightTreeNode& n = tree.cached(root, scratch);
      push(root, n, evalLight(n.rep), total);
    }
  }
  while (!heap.empty() && int(cutSize) < p.maxCut) {
    if (!(heap.front().bound > p.error * std::max(known + std::max(luminance(total), 0.0f), p.floorLuminance))) break;
    std::pop_heap(heap.begin(), heap.end());
    const Entry top = entries[heap.back().entry];
    heap.pop_back();
    if (refined) refined->push_back({top.node, top.bound});
    total -= estimate(top.lum, top.repLum, top.repValue);
    for (int c = 0; c < 2; ++c) {
      int32_t ci = top.child[c];
      if (LightTree::isLeaf(ci)) {
        uint32_t light = tree.lightOf(ci);
        if (light == top.rep) {
          total += top.repValue;  // exact
        } else {
          total += evalLight(light);
          ++stats.evaluations;
        }
        continue;
      }
      const LightTreeNode& cn = tree.cached(ci, scratch);
      Spectrum rv;
      if (cn.rep == top.rep) {
        rv = top.repValue;
      } else {
        rv = evalLight(cn.rep);
        ++stats.evaluations;
      }
      push(ci, cn, rv, total);
    }
    ++cutSize;
  }
  // Stopped by the size limit with a node still above the threshold?
  if (!heap.empty() && int(cutSize) >= p.maxCut) {
    float worst = heap.front().bound;  // still a max-heap
    if (worst > p.error * std::max(known + std::max(luminance(total), 0.0f), p.floorLuminance)) ++stats.capped;
  }
  // Stochastic cuts draw a light for every interior cut node; a capped cut for the nodes whose
  // bound is above all the pixel has (sampleCapped). P(light) = lum(light) / lum(node), so the
  // estimate keeps its form.
  const bool capped = !heap.empty() && int(cutSize) >= p.maxCut;
  if (p.stochastic || (capped && p.sampleCapped)) {
    // Whether a node is drawn must not depend on its own estimate (keeping the large fixed
    // estimates and redrawing the small ones would bias the mean up): the whole light it is
    // compared with leaves the node's own estimate out. The other nodes' representatives are
    // drawn independently of it (disjoint subtrees).
    const float all = known + std::max(luminance(total), 0.0f);
    for (const HeapItem& h : heap) {
      const Entry& e = entries[h.entry];
      if (!p.stochastic) {
        float own = luminance(estimate(e.lum, e.repLum, e.repValue));
        if (!(h.bound > kCappedDrawShare * std::max(all - own, p.floorLuminance))) continue;
      }
      total -= estimate(e.lum, e.repLum, e.repValue);
      uint32_t light = tree.drawLight(e.child, rng, scratch);
      Spectrum rv = light == e.rep ? e.repValue : evalLight(light);
      if (light != e.rep) ++stats.evaluations;
      if (!p.stochastic) ++stats.cappedDraws;
      total += estimate(e.lum, tree.lightLum(light), rv);
    }
  }
  ++stats.cuts;
  stats.cutNodes += cutSize;
  stats.maxCutSize = std::max<uint64_t>(stats.maxCutSize, cutSize);
  return glm::max(total, Spectrum(0));
}

void cutSlack(const LightTree& tree, const CutPoint& pt, const CutParams& p, const std::vector<float>& exact,
              std::vector<float>* ratios) {
  if (tree.empty() || LightTree::isLeaf(tree.root())) return;
  // Exact subtree sums: a reference < 0 sums its leaf positions; the stored nodes' children
  // come after them in the node array.
  const std::vector<LightTreeNode>& nodes = tree.nodes();
  auto rangeSum = [&](int32_t ref) {
    size_t first, count;
    LightTree::leafRange(ref, &first, &count);
    double s = 0;
    for (size_t k = 0; k < count; ++k) s += exact[tree.lightAt(first + k)];
    return s;
  };
  std::vector<double> sum(nodes.size(), 0.0);
  auto of = [&](int32_t ref) { return ref >= 0 ? sum[size_t(ref)] : rangeSum(ref); };
  for (size_t k = nodes.size(); k-- > 0;) sum[k] = of(nodes[k].child[0]) + of(nodes[k].child[1]);
  std::vector<std::pair<int32_t, float>> refined;
  CutStats cs;
  CutParams q = p;
  q.stochastic = false;
  Rng rng(0, 0);
  evaluateCut(
      tree, pt, q, [&](uint32_t i) { return Spectrum(exact[i]); }, rng, cs, 0.0f, &refined);
  for (const auto& [node, bound] : refined)
    if (of(node) > 0) ratios->push_back(float(double(bound) / of(node)));
}

}  // namespace vslcuts
