// The light tree's storage and queries: node references, weights, light draws, every reference,
// and the lights put in leaf order.
#include <atomic>
#include <stdexcept>

#include "core/rng.h"
#include "manylight/light_tree_internal.h"

namespace vslcuts {

namespace light_tree_detail {
namespace {
std::atomic<uint64_t> treeIds{0};
}  // namespace
uint64_t newTreeId() { return ++treeIds; }
}  // namespace light_tree_detail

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
  id_ = light_tree_detail::newTreeId();  // nothing rebuilt before the reordering is valid after it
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

}  // namespace vslcuts
