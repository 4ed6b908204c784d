// The light tree's bottom-up agglomerative build (Lightcuts' original), kept for comparison.
#include <functional>
#include <queue>
#include <vector>

#include "core/rng.h"
#include "manylight/light_tree_internal.h"

namespace vslcuts {

using light_tree_detail::mergeNodes;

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
