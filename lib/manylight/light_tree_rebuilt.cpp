// The light tree's rebuilt subtrees: subtrees of at most rebuiltSubtreeLights lights, ordered by a fixed rule
// at the build and rebuilt from their lights when used (with a per-thread cache).
#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/rng.h"
#include "manylight/light_tree_internal.h"

namespace vslcuts {

using light_tree_detail::SplitCost;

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

// The build's split cost of a run of lights (SplitCost) at every split position, lowest first,
// ties to the most even split: the same function orders a small subtree (orderSmall) and finds
// its children again (rebuild).
template <class Get>
int cheapestSplit(int s, double c2, Get get, double* cost = nullptr) {
  SplitCost right[kMaxRebuiltSubtreeLights];
  SplitCost acc;
  for (int k = s - 1; k > 0; --k) {
    Box3 b;
    Vec3 dir;
    double l;
    get(k, &b, &dir, &l);
    acc.add(b, dir, l);
    right[k] = acc;
  }
  SplitCost left;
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
  int o[kMaxRebuiltSubtreeLights];
  for (int axis = 0; axis < (glossy ? 6 : 3); ++axis) {
    for (int k = 0; k < n; ++k) o[k] = k;
    std::sort(o, o + n, [&](int a, int b) {
      const SplitItem &x = items[a], &y = items[b];
      auto key = [&](const SplitItem& t) {
        return std::make_tuple(axis < 3 ? t.p[axis] : t.dir[axis - 3], t.p.x, t.p.y, t.p.z, t.radius, t.lum, t.dir.x,
                               t.dir.y, t.dir.z);
      };
      return key(x) < key(y);
    });
    double c;
    int mid = cheapestSplit(
        n, c2,
        [&](int k, Box3* b, Vec3* dir, double* l) {
          const SplitItem& t = items[o[k]];
          *b = Box3{t.p, t.p}.grown(t.radius);
          *dir = t.dir;
          *l = t.lum;
        },
        &c);
    if (c < bestCost) {
      bestCost = c, best = mid;
      if (order) std::copy(o, o + n, order);
    }
  }
  return best;
}
}  // namespace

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
      n.box =
          n.box.grown(0.5f * std::sqrt(c2_) * 1.001f + 4e-7f * (std::abs(l.p.x) + std::abs(l.p.y) + std::abs(l.p.z)));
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
  uint8_t kinds[kMaxRebuiltSubtreeLights];
  for (int k = lo; k < hi; ++k) kinds[k - lo] = m[k].kind;
  int c = separatingSplit(kinds, hi - lo);
  if (c) return lo + c;
  SplitItem items[kMaxRebuiltSubtreeLights] = {};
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

// A subtree of s <= rebuiltSubtreeLights lights at leaf positions [p, p + s), from its lights: the bounds
// are merged over all of them at once (sums, boxes, cones as in mergeCones), the children are
// where orderSmall() split it, and the representative is smallRep()'s.
void LightTree::rebuild(size_t p, size_t s, LightTreeNode& out) const {
  Leaf m[kMaxRebuiltSubtreeLights];
  const int n = int(s);
  for (int k = 0; k < n; ++k) leaf(lightAt(p + size_t(k)), m[k]);
  out = m[0].node;
  const DirCone* normals[kMaxRebuiltSubtreeLights] = {};
  const DirCone* axes[kMaxRebuiltSubtreeLights] = {};
  const DirCone* ins[kMaxRebuiltSubtreeLights] = {};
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

// Orders the lights of a subtree of at most rebuiltSubtreeLights by the rule smallSplit() follows: the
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
  SplitItem items[kMaxRebuiltSubtreeLights] = {};
  uint32_t ids[kMaxRebuiltSubtreeLights];
  for (int k = 0; k < n; ++k) {
    uint32_t i = ids[k] = idx[begin + size_t(k)];
    items[k] = SplitItem{L[i].p, costDir(i), L[i].radius, lum_[i]};
  }
  int order[kMaxRebuiltSubtreeLights];
  int mid = bestSmallSplit(items, n, c2_, glossy_[idx[begin]] != 0, order);
  for (int k = 0; k < n; ++k) idx[begin + size_t(k)] = ids[order[k]];
  orderSmall(idx, begin, begin + size_t(mid), depth + 1, maxDepth);
  orderSmall(idx, begin + size_t(mid), end, depth + 1, maxDepth);
}

}  // namespace vslcuts
