#include "manylight/light_tree.h"

#include <stdexcept>

#include <algorithm>
#include <chrono>
#include <functional>
#include <queue>

#include "core/interrupt.h"
#include "core/rng.h"

namespace vslcuts {

namespace {
constexpr int kBins = 12;

// Split-cost accumulator. The normal-cone term uses 1 - |mean normal| as a cheap proxy for
// 1 - cos(beta) (0 for parallel normals, 1 for normals that cancel); exact cones are merged
// per node after the split.
struct Cluster {
  Box3 box;
  Vec3 normalSum{0};
  double lum = 0;
  uint32_t count = 0;
  void add(const Box3& b, const Vec3& n, double l) {
    box.extend(b);
    normalSum += n;
    lum += l;
    ++count;
  }
  void add(const Cluster& o) {
    if (!o.count) return;
    box.extend(o.box);
    normalSum += o.normalSum;
    lum += o.lum;
    count += o.count;
  }
  double cost(double c2) const {
    if (!count) return 0;
    double a = box.diagonal(), b = 1.0 - glm::length(normalSum) / count;
    return std::max(lum, 1e-30) * (a * a + c2 * b * b);
  }
};
}  // namespace

LightTree::LightTree(const std::vector<VirtualLight>& lights, float diag, uint64_t seed,
                     LightTreeBuild method)
    : lights_(&lights), seed_(seed) {
  checkInterrupt("the light tree build");
  auto t0 = std::chrono::steady_clock::now();
  if (lights.empty()) return;
  c2_ = std::max(diag * diag, 1e-12f);
  far_ = farLightDistance(std::sqrt(c2_));  // a flat or empty scene still gets a far distance > 0
  lum_.resize(lights.size());
  glossy_.resize(lights.size());
  for (size_t i = 0; i < lights.size(); ++i) {
    const VirtualLight& l = lights[i];
    lum_[i] = std::max(luminance(l.flux), 0.0f);
    // A directional light's stand-in point is R away: weighed by R^2 its point-light bound
    // covers its irradiance (virtual_light.h). The cut estimates a node as rep value x lum(node)
    // / lum(rep) with the representative drawn in proportion to lum: any positive weights keep
    // that unbiased, so the weights need not be the flux.
    if (l.emitter == EmitterKind::Directional) lum_[i] *= far_ * far_;
    glossy_[i] = l.emitter == EmitterKind::Surface && lobeBound(l.bsdf, l.wIn).gloss.any();
  }
  nodes_.reserve(lights.size() - 1);  // the leaves are the lights themselves
  std::vector<uint32_t> idx(lights.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = uint32_t(i);
  if (method == LightTreeBuild::Agglomerative)
    root_ = buildAgglomerative();
  else
    root_ = build(idx, 0, idx.size(), 1);
  // What only the build needs goes before the layout pass (memory per light at the peak).
  std::vector<uint32_t>().swap(idx);
  std::vector<uint8_t>().swap(glossy_);
  relayout();
  stats_.nodes = nodes_.size();
  stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Puts the two children of every node next to each other (one cache line fetch brings the
// sibling the cut is about to bound too), parents still before their children: the root, then
// for each node in depth-first order its two children side by side.
// In place: the new position of every node first (4 bytes per node), then the permutation
// applied cycle by cycle, so the nodes are never held twice.
void LightTree::relayout() {
  const size_t n = nodes_.size();
  if (n < 3 || root_ != 0) return;
  std::vector<int32_t> pos(n, -1);  // old index -> new index
  pos[0] = 0;
  int32_t next = 1;
  std::vector<int32_t> stack{0};  // old indices whose children are still to be placed
  while (!stack.empty()) {
    int32_t i = stack.back();
    stack.pop_back();
    for (int c = 0; c < 2; ++c)
      if (!isLeaf(nodes_[size_t(i)].child[c])) pos[size_t(nodes_[size_t(i)].child[c])] = next++;
    for (int c = 1; c >= 0; --c)
      if (!isLeaf(nodes_[size_t(i)].child[c])) stack.push_back(nodes_[size_t(i)].child[c]);
  }
  if (size_t(next) != n) throw std::logic_error("light tree: nodes unreachable from the root");
  for (LightTreeNode& node : nodes_)
    for (int c = 0; c < 2; ++c)
      if (!isLeaf(node.child[c])) node.child[c] = pos[size_t(node.child[c])];
  // Each cycle of the permutation: carry the node at i to pos[i] until the cycle closes.
  for (size_t i = 0; i < n; ++i) {
    while (pos[i] != int32_t(i)) {
      size_t j = size_t(pos[i]);
      std::swap(nodes_[i], nodes_[j]);
      std::swap(pos[i], pos[j]);
    }
  }
}

// Direction clustered by the split cost: the lobe axis for glossy emitters (their emission is
// concentrated around it), the normal otherwise.
Vec3 LightTree::costDir(uint32_t i) const {
  const VirtualLight& l = (*lights_)[i];
  return glossy_[i] ? l.frame.toWorld(Vec3(-l.wIn.x, -l.wIn.y, l.wIn.z)) : l.frame.n;
}

LightTreeNode LightTree::leafNode(uint32_t i) const {
  const VirtualLight& l = (*lights_)[i];
  const float w = lum_[i];
  // An emitter's wIn is no direction (a spot's cone): its Lambertian lobe is bounded at normal
  // incidence, which is all its flux / pi needs.
  const Vec3 wIn = l.emitter == EmitterKind::Surface ? l.wIn : Vec3(0, 0, 1);
  const LobeBound eb = lobeBound(l.bsdf, wIn);
  LightTreeNode n;
  n.box.extend(l.p);
  n.normals = DirCone::of(l.frame.n);
  switch (l.emitter) {
    case EmitterKind::Surface:
      break;
    case EmitterKind::Point:  // emits every way: cos_l bounded by 1
      n.normals = DirCone{l.frame.n, -1.0f, kPi, 0.0f};
      break;
    case EmitterKind::Spot: {  // within its outer cone (falloff <= 1 there, 0 outside)
      float c = std::clamp(l.wIn.y, -1.0f, 1.0f);
      n.normals = DirCone{l.frame.n, c, safeAcos(c), safeSqrt(1 - c * c)};
      break;
    }
    case EmitterKind::Directional:
      // Every receiver's exact direction -n meets the box around the stand-in (virtual_light.h);
      // the margin covers the float rounding of coordinates of the stand-in's magnitude.
      n.box = n.box.grown(0.5f * std::sqrt(c2_) * 1.001f + 4e-7f * (std::abs(l.p.x) + std::abs(l.p.y) + std::abs(l.p.z)));
      break;
  }
  n.sphereBox = n.box.grown(l.radius);
  n.lum = w;
  n.rMin = n.rMax = l.radius;
  n.emitDiffuse = w * eb.diffuse;
  n.emitGloss.accumulate(eb.gloss, w);
  if (l.radius > 0) {
    float area = w / (kPi * l.radius * l.radius);
    n.emitDiffuseArea = area * eb.diffuse;
    n.emitGlossArea.accumulate(eb.gloss, area);
    n.albedoArea = area * albedoBound(l.bsdf);
  }
  n.lobeAxes = DirCone::of(l.frame.toWorld(Vec3(-wIn.x, -wIn.y, wIn.z)));
  n.inDirs = DirCone::of(l.frame.toWorld(wIn));
  n.rep = i;
  n.repLum = w;
  n.child[0] = n.child[1] = leafRef(i);  // no children: the light itself
  return n;
}

int32_t LightTree::build(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth) {
  stats_.depth = std::max(stats_.depth, depth);
  if (end - begin == 1) return leafRef(idx[begin]);
  const std::vector<VirtualLight>& L = *lights_;
  size_t mid = begin;
  // The first split that can separates the lights at infinity from the rest (their stand-ins
  // would make one bin of all the others), then the other emitters that are not surfaces (a
  // point light's cone is the sphere, and in a spherical tree a node holding a point loses its
  // area terms: keep them out of the virtual lights' subtrees), then glossy from diffuse
  // emitters: glossy clusters then keep narrow lobe-axis cones and their falloff bounds bite.
  const std::function<bool(uint32_t)> firstSplits[] = {
      [&](uint32_t i) { return L[i].emitter == EmitterKind::Directional; },
      [&](uint32_t i) { return L[i].emitter != EmitterKind::Surface; },
      [&](uint32_t i) { return glossy_[i] != 0; }};
  bool separated = false;
  for (const auto& kind : firstSplits) {
    size_t n = size_t(std::count_if(idx.begin() + begin, idx.begin() + end, kind));
    if (n == 0 || n == end - begin) continue;
    mid = size_t(std::partition(idx.begin() + begin, idx.begin() + end, kind) - idx.begin());
    separated = true;
    break;
  }
  if (!separated) {
    Box3 cb;
    for (size_t i = begin; i < end; ++i) cb.extend(L[idx[i]].p);
    Vec3 ext = cb.hi - cb.lo;
    int bestAxis = -1, bestSplit = -1;
    double bestCost = kInf;
    // Past depth 64 (pathological clustering), split by count so the depth stays O(log n) + 64.
    for (int axis = 0; axis < 3 && depth <= 64; ++axis) {
      if (!(ext[axis] > 0)) continue;
      Cluster bins[kBins];
      float scale = kBins / ext[axis];
      for (size_t i = begin; i < end; ++i) {
        const VirtualLight& l = L[idx[i]];
        int b = std::min(kBins - 1, int((l.p[axis] - cb.lo[axis]) * scale));
        // The cost sees the spheres, so that lights of very different radii are kept apart.
        bins[b].add(Box3{l.p, l.p}.grown(l.radius), costDir(idx[i]), lum_[idx[i]]);
      }
      Cluster right[kBins];
      Cluster acc;
      for (int b = kBins - 1; b > 0; --b) {
        acc.add(bins[b]);
        right[b] = acc;
      }
      Cluster left;
      for (int s = 1; s < kBins; ++s) {
        left.add(bins[s - 1]);
        if (!left.count || !right[s].count) continue;
        double c = left.cost(c2_) + right[s].cost(c2_);
        if (c < bestCost) {
          bestCost = c;
          bestAxis = axis;
          bestSplit = s;
        }
      }
    }
    if (bestAxis < 0) {
      mid = begin + (end - begin) / 2;  // coincident centres: split by count
    } else {
      float scale = kBins / ext[bestAxis];
      auto it = std::partition(idx.begin() + begin, idx.begin() + end, [&](uint32_t i) {
        return std::min(kBins - 1, int((L[i].p[bestAxis] - cb.lo[bestAxis]) * scale)) < bestSplit;
      });
      mid = size_t(it - idx.begin());
      if (mid == begin || mid == end) mid = begin + (end - begin) / 2;
    }
  }
  int32_t self = int32_t(nodes_.size());
  nodes_.emplace_back();
  int32_t a = build(idx, begin, mid, depth + 1);
  int32_t b = build(idx, mid, end, depth + 1);
  makeInner(self, a, b);
  return self;
}

void LightTree::makeInner(int32_t self, int32_t a, int32_t b) {
  const LightTreeNode na = nodeFor(a), nb = nodeFor(b);
  LightTreeNode n;
  n.box = na.box;
  n.box.extend(nb.box);
  n.sphereBox = na.sphereBox;
  n.sphereBox.extend(nb.sphereBox);
  n.normals = merge(na.normals, nb.normals);
  n.lum = na.lum + nb.lum;
  n.rMin = std::min(na.rMin, nb.rMin);
  n.rMax = std::max(na.rMax, nb.rMax);
  n.emitDiffuse = na.emitDiffuse + nb.emitDiffuse;
  n.emitGloss = na.emitGloss;
  n.emitGloss.accumulate(nb.emitGloss, 1.0f);
  n.emitDiffuseArea = na.emitDiffuseArea + nb.emitDiffuseArea;
  n.emitGlossArea = na.emitGlossArea;
  n.emitGlossArea.accumulate(nb.emitGlossArea, 1.0f);
  n.albedoArea = na.albedoArea + nb.albedoArea;
  // Only glossy lights constrain the lobe-axis cone.
  if (!na.emitGloss.any()) {
    n.lobeAxes = nb.lobeAxes, n.inDirs = nb.inDirs;
  } else if (!nb.emitGloss.any()) {
    n.lobeAxes = na.lobeAxes, n.inDirs = na.inDirs;
  } else {
    n.lobeAxes = merge(na.lobeAxes, nb.lobeAxes);
    n.inDirs = merge(na.inDirs, nb.inDirs);
  }
  // Representative: one of the children's, with probability proportional to luminous flux.
  float u = Rng::forKey(seed_, uint64_t(self), 0x7265705fULL).uniform();
  double tot = double(na.lum) + nb.lum;
  bool first = tot > 0 ? u * tot < na.lum : u < 0.5f;
  n.rep = first ? na.rep : nb.rep;
  n.repLum = first ? na.repLum : nb.repLum;
  n.child[0] = a;
  n.child[1] = b;
  nodes_[self] = n;
}

// Bottom-up agglomerative build (Lightcuts' original): repeatedly merge the pair of clusters
// whose union has the smallest metric I (alpha^2 + c^2 (1 - cos beta)^2), with exact cones.
// Best partners are found by brute force and refreshed lazily, so it costs O(n^2): a reference
// for comparison at up to ~10^4 lights, not for 10^6.
int32_t LightTree::buildAgglomerative() {
  const std::vector<VirtualLight>& L = *lights_;
  size_t n = L.size();
  struct C {
    Box3 box;
    DirCone cone;
    double lum;
    int32_t left = -1, right = -1;
    uint32_t light = 0;
    bool alive = true;
  };
  std::vector<C> cs;
  cs.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    C c;
    c.box.extend(L[i].p);
    c.cone = DirCone::of(costDir(uint32_t(i)));
    c.lum = lum_[i];
    c.light = uint32_t(i);
    cs.push_back(c);
  }
  auto cost = [&](const C& a, const C& b) {
    Box3 bx = a.box;
    bx.extend(b.box);
    double d = bx.diagonal(), cb = 1.0 - merge(a.cone, b.cone).cosTheta;
    return std::max(a.lum + b.lum, 1e-30) * (d * d + double(c2_) * cb * cb);
  };
  struct Cand {
    double cost;
    int32_t a, b;
    bool operator>(const Cand& o) const { return cost > o.cost; }
  };
  std::priority_queue<Cand, std::vector<Cand>, std::greater<Cand>> heap;
  auto best = [&](int32_t a) {
    Cand c{kInf, a, -1};
    for (size_t j = 0; j < cs.size(); ++j)
      if (cs[j].alive && int32_t(j) != a) {
        double v = cost(cs[a], cs[j]);
        if (v < c.cost) c = Cand{v, a, int32_t(j)};
      }
    if (c.b >= 0) heap.push(c);
  };
  for (size_t i = 0; i < n; ++i) best(int32_t(i));
  size_t alive = n;
  while (alive > 1 && !heap.empty()) {
    Cand top = heap.top();
    heap.pop();
    if (!cs[top.a].alive) continue;
    if (!cs[top.b].alive) {
      best(top.a);
      continue;
    }
    C m;
    m.box = cs[top.a].box;
    m.box.extend(cs[top.b].box);
    m.cone = merge(cs[top.a].cone, cs[top.b].cone);
    m.lum = cs[top.a].lum + cs[top.b].lum;
    m.left = top.a, m.right = top.b;
    cs[top.a].alive = cs[top.b].alive = false;
    cs.push_back(m);
    --alive;
    best(int32_t(cs.size() - 1));
  }
  int32_t root = int32_t(cs.size() - 1);
  // Emit in pre-order so the root is node 0, as in the top-down build.
  std::function<int32_t(int32_t, size_t)> emit = [&](int32_t ci, size_t depth) -> int32_t {
    stats_.depth = std::max(stats_.depth, depth);
    if (cs[ci].left < 0) return leafRef(cs[ci].light);
    int32_t self = int32_t(nodes_.size());
    nodes_.emplace_back();
    int32_t a = emit(cs[ci].left, depth + 1);
    int32_t b = emit(cs[ci].right, depth + 1);
    makeInner(self, a, b);
    return self;
  };
  return emit(root, 1);
}

}  // namespace vslcuts
