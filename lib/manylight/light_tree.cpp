#include "manylight/light_tree.h"

#include <tbb/parallel_invoke.h>

#include <stdexcept>

#include <algorithm>
#include <chrono>
#include <functional>
#include <atomic>
#include <queue>
#include <tuple>

#include "core/interrupt.h"
#include "core/rng.h"

namespace vslcuts {

namespace {
constexpr int kBins = 12;
// Subtrees of at least this many lights build their two halves in parallel.
constexpr size_t kParallelBuildLights = size_t(1) << 14;
std::atomic<uint64_t> treeIds{0};  // a tree's id tags its entries in the rebuilt-node cache
LightTreeNode mergeNodes(const LightTreeNode& na, const LightTreeNode& nb);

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
                     LightTreeBuild method, int leafLights)
    : lights_(&lights), id_(++treeIds), seed_(seed) {
  checkInterrupt("the light tree build");
  auto t0 = std::chrono::steady_clock::now();
  if (lights.empty()) return;
  if (lights.size() > kMaxLights)
    throw std::runtime_error("light tree: " + std::to_string(lights.size()) + " lights, at most " +
                             std::to_string(kMaxLights) + " are supported");
  if (leafLights < 1 || leafLights > kMaxTreeLeafLights)
    throw std::invalid_argument("light tree: leaf lights must be 1.." + std::to_string(kMaxTreeLeafLights));
  leafLights_ = method == LightTreeBuild::Agglomerative ? 1 : leafLights;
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
  // Every stored node without a stored child holds more than leafLights lights, so there are at
  // most n / (leafLights + 1) of them and about as many above them.
  if (method == LightTreeBuild::Agglomerative) nodes_.reserve(lights.size() - 1);
  order_.resize(lights.size());
  for (size_t i = 0; i < order_.size(); ++i) order_[i] = uint32_t(i);
  if (method == LightTreeBuild::Agglomerative) {
    root_ = buildAgglomerative();
  } else {
    std::vector<uint32_t> shape;
    shape.reserve(2 * lights.size() / size_t(leafLights_ + 1) + 1);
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

uint32_t LightTree::drawLight(const int32_t child[2], Rng& rng, LightTreeNode& scratch) const {
  int32_t children[2] = {child[0], child[1]};
  for (;;) {
    float la = lum(children[0]), lb = lum(children[1]);
    float u = rng.uniform();
    int32_t ni = (la + lb > 0 ? u * (la + lb) < la : u < 0.5f) ? children[0] : children[1];
    if (isLeaf(ni)) return lightOf(ni);
    const LightTreeNode& n = node(ni, scratch);
    children[0] = n.child[0], children[1] = n.child[1];
  }
}

float LightTree::lum(int32_t ref) const {
  if (ref >= 0) return nodes_[size_t(ref)].lum;
  size_t p, s;
  leafRange(ref, &p, &s);
  float sum = 0;  // in leaf order, as rebuild() sums them
  for (size_t k = 0; k < s; ++k) sum += lum_[lightAt(p + k)];
  return sum;
}

const LightTreeNode& LightTree::node(int32_t ref, LightTreeNode& scratch) const {
  if (ref >= 0) return nodes_[size_t(ref)];
  size_t p, s;
  leafRange(ref, &p, &s);
  if (s == 1) {
    scratch = leafNode(lightAt(p));
    scratch.child[0] = scratch.child[1] = ref;
  } else {
    rebuild(p, s, scratch);
  }
  return scratch;
}

void LightTree::reorderLights(std::vector<VirtualLight>& lights) {
  if (&lights != lights_) throw std::logic_error("light tree: reorderLights on another light set");
  if (inLeafOrder_ || lights.empty()) return;
  // The representatives name lights: from light index to leaf position.
  {
    std::vector<uint32_t> position(order_.size());
    for (size_t p = 0; p < order_.size(); ++p) position[order_[p]] = uint32_t(p);
    for (LightTreeNode& n : nodes_) n.rep = position[n.rep];
  }
  // new[p] = old[order[p]], cycle by cycle with one record held aside; a visited position's
  // order entry becomes p itself.
  for (size_t start = 0; start < order_.size(); ++start) {
    if (order_[start] == start) continue;
    VirtualLight held = lights[start];
    float heldLum = lum_[start];
    size_t p = start;
    for (;;) {
      size_t from = order_[p];
      order_[p] = uint32_t(p);
      if (from == start) {
        lights[p] = held;
        lum_[p] = heldLum;
        break;
      }
      lights[p] = lights[from];
      lum_[p] = lum_[from];
      p = from;
    }
  }
  std::vector<uint32_t>().swap(order_);
  inLeafOrder_ = true;
  id_ = ++treeIds;  // nothing rebuilt before the reordering is valid after it
}

namespace {
struct CacheSlot {
  uint64_t tree = 0;  // 0: empty
  int32_t ref = 0;
  LightTreeNode node;
};
constexpr size_t kCacheSlots = 8192;  // x 224 B: about 1.8 MB per thread
}  // namespace

const LightTreeNode& LightTree::cached(int32_t ref, LightTreeNode& scratch) const {
  if (ref >= 0 || isLeaf(ref)) return node(ref, scratch);
  thread_local std::vector<CacheSlot> cache(kCacheSlots);
  // Subtrees of neighbouring positions map to neighbouring slots.
  CacheSlot& slot = cache[(uint32_t(~ref) * 0x9E3779B1u >> 19) & (kCacheSlots - 1)];
  if (slot.tree != id_ || slot.ref != ref) {
    size_t p, s;
    leafRange(ref, &p, &s);
    rebuild(p, s, slot.node);
    slot.tree = id_;
    slot.ref = ref;
  }
  return slot.node;
}

std::vector<int32_t> LightTree::allRefs() const {
  std::vector<int32_t> out;
  if (empty()) return out;
  std::vector<int32_t> stack{root_};
  LightTreeNode scratch;
  while (!stack.empty()) {
    int32_t r = stack.back();
    stack.pop_back();
    out.push_back(r);
    if (isLeaf(r)) continue;
    const LightTreeNode& n = node(r, scratch);
    stack.push_back(n.child[1]);
    stack.push_back(n.child[0]);
  }
  return out;
}

namespace {
// The build's separating splits as bits of a light: 1 directional, 2 not a surface, 4 glossy.
// Of a set of lights ordered with each split's members first, the first split whose members
// are some but not all of them splits it after its members; 0 when none does.
int separatingSplit(const uint8_t* kinds, int s) {
  for (int bit = 1; bit <= 4; bit <<= 1) {
    int c = 0;
    for (int k = 0; k < s; ++k) c += (kinds[k] & bit) ? 1 : 0;
    if (c > 0 && c < s) return c;
  }
  return 0;
}
uint8_t kindBits(EmitterKind e, bool glossy) {
  return uint8_t((e == EmitterKind::Directional ? 1 : 0) | (e != EmitterKind::Surface ? 2 : 0) | (glossy ? 4 : 0));
}
// A cone holding every member's cone, nearly the smallest. Cones of single directions (the
// lights' own) as Ritter's bounding sphere: the cone spanned by the two directions farthest
// apart, grown by merge() for each direction outside it (merge() with a direction is exact);
// widened as merge() widens. Cones with a width go through merge() one after the other.
DirCone mergeCones(const DirCone* const* c, int s) {
  bool directions = true, same = true;
  for (int k = 0; k < s; ++k) {
    directions = directions && c[k]->cosTheta >= 1;
    same = same && c[k]->axis == c[0]->axis;
  }
  if (same && directions) return DirCone::of(c[0]->axis);
  if (!directions) {
    DirCone m = *c[0];
    for (int k = 1; k < s; ++k) m = merge(m, *c[k]);
    return m;
  }
  int fi = 0, fj = 1;
  float minDot = 2;
  for (int i = 0; i < s; ++i)
    for (int j = i + 1; j < s; ++j) {
      float d = glm::dot(c[i]->axis, c[j]->axis);
      if (d < minDot) minDot = d, fi = i, fj = j;
    }
  Vec3 sum = c[fi]->axis + c[fj]->axis;
  float len = glm::length(sum);
  if (!(len > 1e-3f)) return DirCone{c[0]->axis, -1, kPi, 0};  // opposed: the whole sphere
  float t = std::min(kPi, 0.5f * angleBetween(c[fi]->axis, c[fj]->axis) * 1.0001f + 1e-6f);
  DirCone m{sum / len, std::cos(t), t, std::sin(t)};
  for (int k = 0; k < s; ++k)
    if (k != fi && k != fj && angleBetween(m.axis, c[k]->axis) > t) {
      m = merge(m, *c[k]);
      t = m.angle();
    }
  return m;
}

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

// The build's split cost of a run of lights (Cluster) at every split position, lowest first,
// ties to the most even split: the same function orders a small subtree (orderSmall) and finds
// its children again (rebuild).
template <class Get>
int cheapestSplit(int s, double c2, Get get, double* cost = nullptr) {
  Cluster right[kMaxTreeLeafLights];
  Cluster acc;
  for (int k = s - 1; k > 0; --k) {
    Box3 b;
    Vec3 dir;
    double l;
    get(k, &b, &dir, &l);
    acc.add(b, dir, l);
    right[k] = acc;
  }
  Cluster left;
  int best = s / 2;
  double bestCost = kInf;
  for (int j = 1; j < s; ++j) {
    Box3 b;
    Vec3 dir;
    double l;
    get(j - 1, &b, &dir, &l);
    left.add(b, dir, l);
    double c = left.cost(c2) + right[j].cost(c2);
    if (c < bestCost || (c == bestCost && std::abs(2 * j - s) < std::abs(2 * best - s))) bestCost = c, best = j;
  }
  if (cost) *cost = bestCost;
  return best;
}
// What the split cost sees of a light.
struct SplitItem {
  Vec3 p, dir;
  float radius, lum;
};
// The cheapest split of a small set of lights over the three axes of position, and for glossy
// lights also the three of their lobe axes (as build() splits; each sorted by that coordinate,
// ties by everything else the cost sees, so the sorted costs depend on the set alone): the
// size of the first part, and in `order` the set's indices sorted along the chosen axis.
int bestSmallSplit(const SplitItem* items, int n, double c2, bool glossy, int* order) {
  int best = n / 2;
  double bestCost = kInf;
  int o[kMaxTreeLeafLights];
  for (int axis = 0; axis < (glossy ? 6 : 3); ++axis) {
    for (int k = 0; k < n; ++k) o[k] = k;
    std::sort(o, o + n, [&](int a, int b) {
      const SplitItem &x = items[a], &y = items[b];
      auto key = [&](const SplitItem& t) {
        return std::make_tuple(axis < 3 ? t.p[axis] : t.dir[axis - 3], t.p.x, t.p.y, t.p.z, t.radius, t.lum,
                               t.dir.x, t.dir.y, t.dir.z);
      };
      return key(x) < key(y);
    });
    double c;
    int mid = cheapestSplit(n, c2, [&](int k, Box3* b, Vec3* dir, double* l) {
      const SplitItem& t = items[o[k]];
      *b = Box3{t.p, t.p}.grown(t.radius);
      *dir = t.dir;
      *l = t.lum;
    }, &c);
    if (c < bestCost) {
      bestCost = c, best = mid;
      if (order) std::copy(o, o + n, order);
    }
  }
  return best;
}
}  // namespace

// A light's part of a node: its bounds as a node of its own, its kind bits and its direction
// for the split cost (the lobe axis when glossy, else the normal).
struct LightTree::Leaf {
  LightTreeNode node;
  Vec3 costDir;
  uint8_t kind = 0;
};

void LightTree::leaf(uint32_t i, Leaf& out) const {
  const VirtualLight& l = (*lights_)[i];
  const float w = lum_[i];
  // An emitter's wIn is no direction (a spot's cone): its Lambertian lobe is bounded at normal
  // incidence, which is all its flux / pi needs.
  const bool surface = l.emitter == EmitterKind::Surface;
  const Vec3 wIn = surface ? l.wIn : Vec3(0, 0, 1);
  const LobeBound eb = lobeBound(l.bsdf, wIn);
  const bool glossy = surface && eb.gloss.any();
  LightTreeNode& n = out.node;
  n = LightTreeNode{};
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
  Vec3 mirror = l.frame.toWorld(Vec3(-wIn.x, -wIn.y, wIn.z));
  n.lobeAxes = DirCone::of(mirror);
  n.inDirs = DirCone::of(l.frame.toWorld(wIn));
  n.rep = i;
  n.repLum = w;
  out.costDir = glossy ? mirror : l.frame.n;
  out.kind = kindBits(l.emitter, glossy);
}

LightTreeNode LightTree::leafNode(uint32_t i) const {
  Leaf f;
  leaf(i, f);
  return f.node;  // children: node() sets both to the light's own reference
}

// Where members [lo, hi) of a small subtree split (orderSmall's rule): after a separating
// split's members, else at the cheapest split of their order.
int LightTree::smallSplit(const Leaf* m, int lo, int hi) const {
  uint8_t kinds[kMaxTreeLeafLights];
  for (int k = lo; k < hi; ++k) kinds[k - lo] = m[k].kind;
  int c = separatingSplit(kinds, hi - lo);
  if (c) return lo + c;
  SplitItem items[kMaxTreeLeafLights] = {};
  for (int k = lo; k < hi; ++k) {
    const VirtualLight& v = (*lights_)[m[k].node.rep];  // as orderSmall() sees it
    items[k - lo] = SplitItem{v.p, m[k].costDir, v.radius, lum_[m[k].node.rep]};
  }
  return lo + bestSmallSplit(items, hi - lo, c2_, (m[lo].kind & 4) != 0, nullptr);
}

// The representative of members [0, n) at leaf positions from p: an exponential race, each
// light's clock -ln(u) / lum with u keyed by its leaf position, the first to stop wins. Light i
// wins with probability lum_i / sum lum (the minimum of exponential clocks), as makeInner()'s
// draw between children gives, and a subtree's winner is the winner of one of its halves, so a
// child shares its parent's representative as in the stored tree. Lights of weight 0 win only
// when all are 0 (then by the smallest u).
int LightTree::smallRep(const Leaf* m, size_t p, int n) const {
  int best = 0;
  double bestClock = kInf, bestU = 2;
  for (int k = 0; k < n; ++k) {
    double u = 1.0 - double(Rng::forKey(seed_, uint64_t(p + size_t(k)), 0x73726570ULL).uniform());  // (0, 1]
    double l = m[k].node.lum;
    double clock = l > 0 ? -std::log(u) / l : kInf;
    if (clock < bestClock || (clock == kInf && bestClock == kInf && u < bestU)) best = k, bestClock = clock, bestU = u;
  }
  return best;
}

// A subtree of s <= leafLights lights at leaf positions [p, p + s), from its lights: the bounds
// are merged over all of them at once (sums, boxes, cones as in mergeCones), the children are
// where orderSmall() split it, and the representative is smallRep()'s.
void LightTree::rebuild(size_t p, size_t s, LightTreeNode& out) const {
  Leaf m[kMaxTreeLeafLights];
  const int n = int(s);
  for (int k = 0; k < n; ++k) leaf(lightAt(p + size_t(k)), m[k]);
  out = m[0].node;
  const DirCone* normals[kMaxTreeLeafLights] = {};
  const DirCone* axes[kMaxTreeLeafLights] = {};
  const DirCone* ins[kMaxTreeLeafLights] = {};
  int glossy = 0;
  out.lum = 0, out.emitDiffuse = 0, out.emitDiffuseArea = 0, out.albedoArea = 0;
  out.emitGloss = GlossyLobe{}, out.emitGlossArea = GlossyLobe{};
  for (int k = 0; k < n; ++k) {
    const LightTreeNode& a = m[k].node;
    out.box.extend(a.box);
    out.sphereBox.extend(a.sphereBox);
    out.lum += a.lum;
    out.rMin = std::min(out.rMin, a.rMin);
    out.rMax = std::max(out.rMax, a.rMax);
    out.emitDiffuse += a.emitDiffuse;
    out.emitGloss.accumulate(a.emitGloss, 1.0f);
    out.emitDiffuseArea += a.emitDiffuseArea;
    out.emitGlossArea.accumulate(a.emitGlossArea, 1.0f);
    out.albedoArea += a.albedoArea;
    normals[k] = &a.normals;
    // Only glossy lights constrain the lobe-axis cone (as in makeInner).
    if (a.emitGloss.any()) axes[glossy] = &a.lobeAxes, ins[glossy++] = &a.inDirs;
  }
  out.normals = mergeCones(normals, n);
  if (glossy > 0) {
    out.lobeAxes = mergeCones(axes, glossy);
    out.inDirs = mergeCones(ins, glossy);
  }
  int r = smallRep(m, p, n);
  out.rep = m[r].node.rep;
  out.repLum = m[r].node.repLum;
  int mid = smallSplit(m, 0, n);
  out.child[0] = rangeRef(p, size_t(mid));
  out.child[1] = rangeRef(p + size_t(mid), s - size_t(mid));
}

// Orders the lights of a subtree of at most leafLights by the rule smallSplit() follows: the
// separating splits first (their members first), else bestSmallSplit(), whose result depends
// on the set of lights alone, so rebuild() finds it again from the lights in any order.
void LightTree::orderSmall(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth, size_t& maxDepth) {
  maxDepth = std::max(maxDepth, depth);
  if (end - begin <= 1) return;
  const std::vector<VirtualLight>& L = *lights_;
  const int n = int(end - begin);
  auto kindOf = [&](uint32_t i) { return kindBits(L[i].emitter, glossy_[i] != 0); };
  for (int bit = 1; bit <= 4; bit <<= 1) {
    int c = 0;
    for (int k = 0; k < n; ++k) c += (kindOf(idx[begin + size_t(k)]) & bit) ? 1 : 0;
    if (c == 0 || c == n) continue;
    std::stable_partition(idx.begin() + long(begin), idx.begin() + long(end),
                          [&](uint32_t i) { return (kindOf(i) & bit) != 0; });
    orderSmall(idx, begin, begin + size_t(c), depth + 1, maxDepth);
    orderSmall(idx, begin + size_t(c), end, depth + 1, maxDepth);
    return;
  }
  SplitItem items[kMaxTreeLeafLights] = {};
  uint32_t ids[kMaxTreeLeafLights];
  for (int k = 0; k < n; ++k) {
    uint32_t i = ids[k] = idx[begin + size_t(k)];
    items[k] = SplitItem{L[i].p, costDir(i), L[i].radius, lum_[i]};
  }
  int order[kMaxTreeLeafLights];
  int mid = bestSmallSplit(items, n, c2_, glossy_[idx[begin]] != 0, order);
  for (int k = 0; k < n; ++k) idx[begin + size_t(k)] = ids[order[k]];
  orderSmall(idx, begin, begin + size_t(mid), depth + 1, maxDepth);
  orderSmall(idx, begin + size_t(mid), end, depth + 1, maxDepth);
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
    // Glossy lights (the glossy split came first, so all of them or none) are also split
    // along the three coordinates of their lobe axes: lights in one place lit from different
    // directions emit into different directions, and a node's lobe-axis cone is what its
    // glossy emission bound falls off with (on the glossy room at 10^5 VSLs this took the
    // average cut from 1,426 to 1,203 at 64x64).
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
      Cluster bins[kBins];
      for (size_t i = begin; i < end; ++i) {
        const VirtualLight& l = L[idx[i]];
        int b = std::min(kBins - 1, int((coord(idx[i], axis) - lo) * scale));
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
  if (end - begin <= size_t(leafLights_)) {  // not stored: rebuilt from its lights when used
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
  if (end - begin <= size_t(leafLights_)) return 0;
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
  if (end - begin <= size_t(leafLights_)) return rangeRef(begin, end - begin);
  const size_t mid = shape[index];
  const size_t leftNodes = mid - begin > size_t(leafLights_) ? sizes[index + 1] : 0;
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

namespace {
// The bounds of the union of two nodes (no representative, no children).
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
}  // namespace

bool LightTree::firstChildRepresents(size_t self, float lumA, float lumB) const {
  // One of the children's representatives, with probability proportional to their weights.
  float u = Rng::forKey(seed_, uint64_t(self), 0x7265705fULL).uniform();
  double tot = double(lumA) + lumB;
  return tot > 0 ? u * tot < lumA : u < 0.5f;
}

void LightTree::makeInner(int32_t self, int32_t a, int32_t b) {
  const LightTreeNode na = nodeFor(a), nb = nodeFor(b);
  LightTreeNode n = mergeNodes(na, nb);
  const bool first = firstChildRepresents(size_t(self), na.lum, nb.lum);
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
  // Emit in pre-order so the root is node 0, as in the top-down build; the lights take their
  // leaf positions in the same order.
  size_t position = 0;
  std::function<int32_t(int32_t, size_t)> emit = [&](int32_t ci, size_t depth) -> int32_t {
    stats_.depth = std::max(stats_.depth, depth);
    if (cs[ci].left < 0) {
      order_[position] = cs[ci].light;
      return rangeRef(position++, 1);
    }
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
