// The light tree's internals, shared by light_tree.cpp (storage and queries), light_tree_build.cpp
// (the top-down build), light_tree_rebuilt.cpp (the subtrees rebuilt on demand) and
// light_tree_agglomerative.cpp.
#pragma once

#include <algorithm>
#include <cstdint>

#include "manylight/light_tree.h"

namespace vslcuts::light_tree_detail {

// Split-cost accumulator. The normal-cone term uses 1 - |mean normal| as a cheap proxy for
// 1 - cos(beta) (0 for parallel normals, 1 for normals that cancel); exact cones are merged
// per node after the split.
struct SplitCost {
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
  void add(const SplitCost& o) {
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

// The bounds of the union of two nodes (no representative, no children).
LightTreeNode mergeNodes(const LightTreeNode& na, const LightTreeNode& nb);

// A new tree id (never 0): it tags a tree's entries in the rebuilt-node cache.
uint64_t newTreeId();

}  // namespace vslcuts::light_tree_detail
