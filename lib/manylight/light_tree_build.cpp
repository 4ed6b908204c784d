// The light tree's top-down build: the binned splits, the two parallel passes (partition, fill),
// the representatives, the tightened cones and the node layout.
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <stdexcept>

#include "core/interrupt.h"
#include "core/rng.h"
#include "manylight/light_tree_internal.h"

namespace vslcuts {

using light_tree_detail::mergeNodes;
using light_tree_detail::SplitCost;

namespace {
constexpr int kBins = 12;
// Subtrees of at least this many lights build their two halves in parallel.
constexpr size_t kParallelBuildLights = size_t(1) << 14;

// Ritter's bounding cone of many directions, in linear time: the cone spanned by the direction
// farthest from the first and the one farthest from that, grown by merge() for each direction
// outside it. Inside is decided by the dot product where it is clearly inside, by the angle
// otherwise.
template <class Get>
DirCone ritterCone(size_t m, Get get) {
  size_t f1 = 0, f2 = 0;
  float d1 = 2, d2 = 2;
  Vec3 a0 = get(0);
  for (size_t k = 0; k < m; ++k) {
    float d = glm::dot(a0, get(k));
    if (d < d1) d1 = d, f1 = k;
  }
  Vec3 a1 = get(f1);
  for (size_t k = 0; k < m; ++k) {
    float d = glm::dot(a1, get(k));
    if (d < d2) d2 = d, f2 = k;
  }
  Vec3 a2 = get(f2);
  Vec3 sum = a1 + a2;
  float len = glm::length(sum);
  if (!(len > 1e-3f)) return DirCone{a1, -1, kPi, 0};
  float t = std::min(kPi, 0.5f * angleBetween(a1, a2) * 1.0001f + 1e-6f);
  DirCone c{sum / len, std::cos(t), t, std::sin(t)};
  for (size_t k = 0; k < m; ++k) {
    Vec3 a = get(k);
    if (glm::dot(c.axis, a) >= c.cosTheta + 1e-5f) continue;
    if (angleBetween(c.axis, a) <= c.angle()) continue;
    c = merge(c, DirCone::of(a));
    if (c.cosTheta <= -1) break;
  }
  return c;
}
}  // namespace

LightTree::LightTree(const std::vector<VirtualLight>& lights, float diag, uint64_t seed, LightTreeBuild method,
                     int rebuiltSubtreeLights)
    : lights_(&lights), id_(light_tree_detail::newTreeId()), seed_(seed) {
  checkInterrupt("the light tree build");
  auto t0 = std::chrono::steady_clock::now();
  if (lights.empty()) return;
  if (lights.size() > kMaxLights)
    throw std::runtime_error("light tree: " + std::to_string(lights.size()) + " lights, at most " +
                             std::to_string(kMaxLights) + " are supported");
  if (rebuiltSubtreeLights < 1 || rebuiltSubtreeLights > kMaxRebuiltSubtreeLights)
    throw std::invalid_argument("light tree: leaf lights must be 1.." + std::to_string(kMaxRebuiltSubtreeLights));
  rebuiltSubtreeLights_ = method == LightTreeBuild::Agglomerative ? 1 : rebuiltSubtreeLights;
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
    glossy_[i] = glossyLight(uint32_t(i));
  }
  // Every stored node without a stored child holds more than rebuiltSubtreeLights lights, so there are at
  // most n / (rebuiltSubtreeLights + 1) of them and about as many above them.
  if (method == LightTreeBuild::Agglomerative) nodes_.reserve(lights.size() - 1);
  order_.resize(lights.size());
  for (size_t i = 0; i < order_.size(); ++i) order_[i] = uint32_t(i);
  if (method == LightTreeBuild::Agglomerative) {
    root_ = buildAgglomerative();
  } else {
    std::vector<uint32_t> shape;
    shape.reserve(2 * lights.size() / size_t(rebuiltSubtreeLights_ + 1) + 1);
    partition(order_, 0, order_.size(), 1, shape, stats_.depth);
    std::vector<uint32_t> sizes(shape.size());
    subtreeSizes(shape, 0, 0, order_.size(), sizes);
    nodes_.resize(shape.size());
    std::vector<Pending> pending(shape.size());
    root_ = fill(shape, sizes, 0, 0, order_.size(), pending);
    chooseRepresentatives(pending);
  }
  // What only the build needs goes before the layout pass (memory per light at the peak).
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
      if (nodes_[size_t(i)].child[c] >= 0) pos[size_t(nodes_[size_t(i)].child[c])] = next++;
    for (int c = 1; c >= 0; --c)
      if (nodes_[size_t(i)].child[c] >= 0) stack.push_back(nodes_[size_t(i)].child[c]);
  }
  if (size_t(next) != n) throw std::logic_error("light tree: nodes unreachable from the root");
  for (LightTreeNode& node : nodes_)
    for (int c = 0; c < 2; ++c)
      if (node.child[c] >= 0) node.child[c] = pos[size_t(node.child[c])];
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

bool LightTree::glossyLight(uint32_t i) const {
  const VirtualLight& l = (*lights_)[i];
  return l.emitter == EmitterKind::Surface && lobeBound(l.bsdf, l.wIn).gloss.any();  // as leaf()
}

size_t LightTree::splitRange(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth) {
  const std::vector<VirtualLight>& L = *lights_;
  size_t mid = begin;
  // The first split that can separates the lights at infinity from the rest (their stand-ins
  // would make one bin of all the others), then the other emitters that are not surfaces (a
  // point light's cone is the sphere, and in a spherical tree a node holding a point loses its
  // area terms: keep them out of the virtual lights' subtrees), then glossy from diffuse
  // emitters: glossy clusters then keep narrow lobe-axis cones and their falloff bounds bite.
  const std::function<bool(uint32_t)> firstSplits[] = {
      [&](uint32_t i) { return L[i].emitter == EmitterKind::Directional; },
      [&](uint32_t i) { return L[i].emitter != EmitterKind::Surface; }, [&](uint32_t i) { return glossy_[i] != 0; }};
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
    // Glossy lights (the glossy split came first, so all of them or none) are also split
    // along the three coordinates of their lobe axes: lights in one place lit from different
    // directions emit into different directions, and a node's lobe-axis cone is what its
    // glossy emission bound falls off with.
    const bool dirAxes = glossy_[idx[begin]] != 0;
    Box3 db;
    if (dirAxes)
      for (size_t i = begin; i < end; ++i) db.extend(costDir(idx[i]));
    // Axes 0-2 position, 3-5 lobe axis: their low ends and bin scales.
    const float lows[6] = {cb.lo.x, cb.lo.y, cb.lo.z, db.lo.x, db.lo.y, db.lo.z};
    float scales[6];
    for (int a = 0; a < 6; ++a) {
      float e = a < 3 ? ext[a] : db.hi[a - 3] - db.lo[a - 3];
      scales[a] = e > 0 ? kBins / e : 0.0f;  // 0 (or inf for a denormal extent): not split
    }
    auto coord = [&](uint32_t li, int axis) { return axis < 3 ? L[li].p[axis] : costDir(li)[axis - 3]; };
    for (int axis = 0; axis < (dirAxes ? 6 : 3) && depth <= 64; ++axis) {
      const float lo = lows[axis], scale = scales[axis];
      if (!(scale > 0 && scale < kInf)) continue;
      SplitCost bins[kBins];
      for (size_t i = begin; i < end; ++i) {
        const VirtualLight& l = L[idx[i]];
        int b = std::min(kBins - 1, int((coord(idx[i], axis) - lo) * scale));
        // The cost sees the spheres, so that lights of very different radii are kept apart.
        bins[b].add(Box3{l.p, l.p}.grown(l.radius), costDir(idx[i]), lum_[idx[i]]);
      }
      SplitCost right[kBins];
      SplitCost acc;
      for (int b = kBins - 1; b > 0; --b) {
        acc.add(bins[b]);
        right[b] = acc;
      }
      SplitCost left;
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
      const float lo = lows[bestAxis], scale = scales[bestAxis];
      auto it = std::partition(idx.begin() + begin, idx.begin() + end, [&](uint32_t i) {
        return std::min(kBins - 1, int((coord(i, bestAxis) - lo) * scale)) < bestSplit;
      });
      mid = size_t(it - idx.begin());
      if (mid == begin || mid == end) mid = begin + (end - begin) / 2;
    }
  }
  return mid;
}

// Pass 1 of the top-down build: partitions idx (the leaf order) and appends the split position of
// every stored node to `shape` in pre-order (self, left subtree, right subtree). The two halves
// of a large range are partitioned in parallel (disjoint ranges of idx; the right half's shape
// is appended after the left's), so the result does not depend on the thread count.
void LightTree::partition(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth,
                          std::vector<uint32_t>& shape, size_t& maxDepth) {
  maxDepth = std::max(maxDepth, depth);
  if (end - begin == 1) return;
  if (end - begin <= size_t(rebuiltSubtreeLights_)) {  // not stored: rebuilt from its lights when used
    orderSmall(idx, begin, end, depth, maxDepth);
    return;
  }
  const size_t mid = splitRange(idx, begin, end, depth);
  shape.push_back(uint32_t(mid));
  if (end - begin >= kParallelBuildLights) {
    checkInterrupt("the light tree build");  // Ctrl-C: within a fraction of a second
    std::vector<uint32_t> right;
    size_t rightDepth = 0;
    tbb::parallel_invoke([&] { partition(idx, begin, mid, depth + 1, shape, maxDepth); },
                         [&] { partition(idx, mid, end, depth + 1, right, rightDepth); });
    shape.insert(shape.end(), right.begin(), right.end());
    maxDepth = std::max(maxDepth, rightDepth);
  } else {
    partition(idx, begin, mid, depth + 1, shape, maxDepth);
    partition(idx, mid, end, depth + 1, shape, maxDepth);
  }
}

// The stored nodes of the subtree of range [begin, end) whose node is shape[index]; each one's
// count into sizes (what the fill needs to place a right subtree).
size_t LightTree::subtreeSizes(const std::vector<uint32_t>& shape, size_t index, size_t begin, size_t end,
                               std::vector<uint32_t>& sizes) const {
  if (end - begin <= size_t(rebuiltSubtreeLights_)) return 0;
  const size_t mid = shape[index];
  const size_t left = subtreeSizes(shape, index + 1, begin, mid, sizes);
  const size_t right = subtreeSizes(shape, index + 1 + left, mid, end, sizes);
  sizes[index] = uint32_t(1 + left + right);
  return 1 + left + right;
}

// Pass 2: node `index` (the pre-order index one thread would have given it) of range [begin,
// end) from its children, bounds merged and cones tightened; the representative comes later.
int32_t LightTree::fill(const std::vector<uint32_t>& shape, const std::vector<uint32_t>& sizes, size_t index,
                        size_t begin, size_t end, std::vector<Pending>& pending) {
  if (end - begin == 1) return rangeRef(begin, 1);
  if (end - begin <= size_t(rebuiltSubtreeLights_)) return rangeRef(begin, end - begin);
  const size_t mid = shape[index];
  const size_t leftNodes = mid - begin > size_t(rebuiltSubtreeLights_) ? sizes[index + 1] : 0;
  int32_t a = 0, b = 0;
  auto left = [&] { a = fill(shape, sizes, index + 1, begin, mid, pending); };
  auto right = [&] { b = fill(shape, sizes, index + 1 + leftNodes, mid, end, pending); };
  if (end - begin >= kParallelBuildLights)
    tbb::parallel_invoke(left, right);
  else
    left(), right();
  const LightTreeNode na = a >= 0 ? nodes_[size_t(a)] : nodeFor(a), nb = b >= 0 ? nodes_[size_t(b)] : nodeFor(b);
  LightTreeNode n = mergeNodes(na, nb);
  n.child[0] = a;
  n.child[1] = b;
  Pending& pd = pending[index];
  const LightTreeNode* kids[2] = {&na, &nb};
  for (int k = 0; k < 2; ++k) pd.rep[k] = kids[k]->rep, pd.repLum[k] = kids[k]->repLum, pd.lum[k] = kids[k]->lum;
  tightenCones(n, order_.data() + begin, end - begin);
  nodes_[index] = n;
  return int32_t(index);
}

// Each stored node's representative, drawn as makeInner draws it (firstChildRepresents). Children come
// after their parent, so in reverse order every child's representative is final first.
void LightTree::chooseRepresentatives(const std::vector<Pending>& pending) {
  for (size_t i = nodes_.size(); i-- > 0;) {
    LightTreeNode& n = nodes_[i];
    uint32_t rep[2];
    float repLum[2], lum[2];
    for (int k = 0; k < 2; ++k) {
      const int32_t c = n.child[k];
      if (c >= 0) {
        rep[k] = nodes_[size_t(c)].rep, repLum[k] = nodes_[size_t(c)].repLum, lum[k] = nodes_[size_t(c)].lum;
      } else {
        rep[k] = pending[i].rep[k], repLum[k] = pending[i].repLum[k], lum[k] = pending[i].lum[k];
      }
    }
    const bool first = firstChildRepresents(i, lum[0], lum[1]);
    n.rep = first ? rep[0] : rep[1];
    n.repLum = first ? repLum[0] : repLum[1];
  }
}

// The merged children's cones can be wider than the cone of the node's own directions: where
// Ritter's cone of these is narrower it replaces the merged one (both hold every light).
void LightTree::tightenCones(LightTreeNode& n, const uint32_t* ids, size_t count) const {
  const std::vector<VirtualLight>& L = *lights_;
  bool surfaces = true;
  for (size_t k = 0; k < count && surfaces; ++k) surfaces = L[ids[k]].emitter == EmitterKind::Surface;
  if (!surfaces) return;  // point and spot lights' cones have a width: merged ones stay
  auto take = [](DirCone& current, const DirCone& c) {
    if (c.angle() < current.angle()) current = c;
  };
  take(n.normals, ritterCone(count, [&](size_t k) { return L[ids[k]].frame.n; }));
  if (!n.emitGloss.any()) return;
  // The glossy lights (those of the lobe-axis cone; a glossy light of weight 0 only widens it).
  thread_local std::vector<uint32_t> glossy;
  glossy.clear();
  for (size_t k = 0; k < count; ++k)
    if (glossy_[ids[k]]) glossy.push_back(ids[k]);
  if (glossy.empty()) return;
  take(n.lobeAxes, ritterCone(glossy.size(), [&](size_t k) {
         const VirtualLight& l = L[glossy[k]];
         return l.frame.toWorld(Vec3(-l.wIn.x, -l.wIn.y, l.wIn.z));
       }));
  take(n.inDirs, ritterCone(glossy.size(), [&](size_t k) {
         const VirtualLight& l = L[glossy[k]];
         return l.frame.toWorld(l.wIn);
       }));
}

namespace light_tree_detail {
LightTreeNode mergeNodes(const LightTreeNode& na, const LightTreeNode& nb) {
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
  return n;
}
}  // namespace light_tree_detail

bool LightTree::firstChildRepresents(size_t self, float lumA, float lumB) const {
  // One of the children's representatives, with probability proportional to their weights.
  float u = Rng::forKey(seed_, uint64_t(self), 0x7265705fULL).uniform();
  double tot = double(lumA) + lumB;
  return tot > 0 ? u * tot < lumA : u < 0.5f;
}

}  // namespace vslcuts
