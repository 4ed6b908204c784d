// A binary light tree over virtual lights (Lightcuts, Walter et al. 2005) for per-pixel cuts.
//
// Built top-down (the default; an O(n^2) bottom-up agglomerative build is kept for comparison):
// at each node the lights are binned by centroid (12 bins per axis) and split
// where the Lightcuts cluster metric I_C (alpha_C^2 + c^2 (1 - cos beta_C)^2) summed over both
// sides is smallest (alpha = box diagonal, beta = normal-cone half-angle, c = scene diagonal);
// coincident centroids are split by count. The leaves are the lights themselves, and subtrees of
// at most rebuiltSubtreeLights lights are ordered by a fixed rule (the separating splits, then halves
// along the widest axis) and not stored: node() rebuilds them from their lights, so only the
// nodes above them take memory. Each node keeps the box of
// light centres, the normal cone, the flux, r_min/r_max of its spheres, bounds of its lights'
// flux-weighted emission bounds (diffuse and glossy), the cone of glossy lobe axes, and a representative drawn from its
// children's in proportion to luminous flux (so a node is an unbiased estimator of its subtree over builds).
#pragma once

#include <cstdint>
#include <vector>

#include "manylight/bounds.h"
#include "manylight/virtual_light.h"

namespace vslcuts {

struct LightTreeNode {
  Box3 box;         // light centres
  Box3 sphereBox;   // the lights' spheres (centres grown by each radius; = box for points)
  DirCone normals;  // light normals
  float lum = 0;    // luminance of the lights' flux
  // Luminance of the representative's flux: the estimate's scale lum / repLum, kept in the node
  // the cut has just loaded (reading it from the light array would cost a cache miss per evaluation).
  float repLum = 0;
  float rMin = 0, rMax = 0;
  // Emission bounds weighted by flux: sum_i lum(Phi_i) diffuse_i and sum_i lum(Phi_i) norm_i
  // (widest alpha), so that sum_i lum(Phi_i) f_i cos_i <= emitDiffuse cos + glossy(emitGloss).
  float emitDiffuse = 0;
  GlossyLobe emitGloss;
  // Spherical lights: the same sums weighted by 1 / (pi r_i^2), and sum_i lum(Phi_i) rho_i /
  // (pi r_i^2) with rho_i a bound of light i's directional albedo (the sphere bounds, lightcut.h).
  float emitDiffuseArea = 0, albedoArea = 0;
  GlossyLobe emitGlossArea;
  DirCone lobeAxes;             // mirror directions of the glossy lights' incident directions
  DirCone inDirs;               // the glossy lights' incident directions (for the Fresnel bound)
  uint32_t rep = 0;             // representative light
  int32_t child[2] = {-1, -1};  // node references (LightTree: stored >= 0, rebuilt or lights < 0)
};

struct LightTreeStats {
  size_t nodes = 0, depth = 0;
  double seconds = 0;
};

enum class LightTreeBuild { TopDown, Agglomerative };

// Subtrees of at most this many lights are not stored (LightTree::node rebuilds them): about 1 /
// (1 + rebuiltSubtreeLights / 2) of the nodes are kept (memory per light), and a rebuilt node
// costs one leaf bound per light under it. 1 stores every inner node.
constexpr int kDefaultRebuiltSubtreeLights = 8;
constexpr int kMaxRebuiltSubtreeLights = 16;

class LightTree {
 public:
  LightTree() = default;
  // rebuiltSubtreeLights: subtrees of at most this many lights (1..kMaxRebuiltSubtreeLights) are rebuilt when
  // used instead of stored; the agglomerative build stores every node.
  LightTree(const std::vector<VirtualLight>& lights, float sceneDiagonal, uint64_t seed,
            LightTreeBuild method = LightTreeBuild::TopDown, int rebuiltSubtreeLights = kDefaultRebuiltSubtreeLights);
  // The stored inner nodes, the root first (none when the root is a rebuilt subtree or a light).
  const std::vector<LightTreeNode>& nodes() const { return nodes_; }
  bool empty() const { return lum_.empty(); }
  size_t lights() const { return lum_.size(); }
  int rebuiltSubtreeLights() const { return rebuiltSubtreeLights_; }
  const LightTreeStats& stats() const { return stats_; }
  static constexpr size_t bytesPerNode() { return sizeof(LightTreeNode); }
  // Bytes the tree takes per light while it is built: its stored nodes, the leaf order and a
  // weight per light. Stored nodes per light: (n - 1) / n with every node stored, else about
  // 1.7 / (rebuiltSubtreeLights + 1) (a stored node without stored children holds more than
  // rebuiltSubtreeLights lights).
  static double bytesPerLight(int rebuiltSubtreeLights = kDefaultRebuiltSubtreeLights) {
    double nodes = rebuiltSubtreeLights <= 1 ? 1.0 : 1.7 / (rebuiltSubtreeLights + 1);
    return nodes * double(sizeof(LightTreeNode)) + 2 * sizeof(uint32_t);
  }
  // Light limit of the node references below.
  static constexpr size_t kMaxLights = size_t(1) << 28;

  // Node references: a stored inner node (>= 0), or (< 0) the subtree of s <= rebuiltSubtreeLights lights
  // at leaf positions [p, p + s) (the lights in leaf order are contiguous under every node), with
  // ~ref = p << 4 | (s - 1); s = 1 is a single light.
  int32_t root() const { return root_; }
  static bool isLeaf(int32_t ref) { return ref < 0 && (~ref & 15) == 0; }
  uint32_t lightOf(int32_t ref) const { return lightAt(uint32_t(~ref) >> 4); }
  // A reference < 0 as its leaf positions [first, first + count) and the light at a position.
  static void leafRange(int32_t ref, size_t* first, size_t* count) {
    *first = uint32_t(~ref) >> 4;
    *count = (uint32_t(~ref) & 15) + 1;
  }
  uint32_t lightAt(size_t position) const { return inLeafOrder_ ? uint32_t(position) : order_[position]; }
  // The tree's weight of a subtree (luminance of the flux, x R^2 for a directional light) and
  // its representative with that light's weight: the cut's estimate is value(rep) x lum / repLum.
  float lum(int32_t ref) const;
  uint32_t rep(int32_t ref) const {
    return ref >= 0 ? nodes_[size_t(ref)].rep : isLeaf(ref) ? lightOf(ref) : nodeFor(ref).rep;
  }
  float repLum(int32_t ref) const {
    return ref >= 0 ? nodes_[size_t(ref)].repLum : isLeaf(ref) ? lum_[lightOf(ref)] : nodeFor(ref).repLum;
  }
  // A light's own weight.
  float lightLum(uint32_t light) const { return lum_[light]; }
  // A light of the subtree with these children, drawn with probability lum(light) / lum(subtree)
  // by descending the tree (stochastic cuts, the unresolved nodes of capped cuts).
  uint32_t drawLight(const int32_t child[2], Rng& rng, LightTreeNode& scratch) const;
  // The node a reference names: a stored node, or one rebuilt into `scratch` from its lights
  // (a subtree's bounds merged from its lights' own, its representative and children as the
  // build drew them), or a light as a node of its own (children both the light).
  const LightTreeNode& node(int32_t ref, LightTreeNode& scratch) const;
  // node() with the rebuilt subtrees kept in a small per-thread cache (neighbouring cuts reach
  // the same subtrees): the reference is valid until this thread's next cached() call.
  const LightTreeNode& cached(int32_t ref, LightTreeNode& scratch) const;
  LightTreeNode nodeFor(int32_t ref) const {
    LightTreeNode s;
    return node(ref, s);
  }
  // A light as a node of its own (its bounds; children both the light's reference).
  LightTreeNode leafNode(uint32_t light) const;
  // Every node reference of the tree (stored, rebuilt and lights), the root first: 2n - 1.
  std::vector<int32_t> allRefs() const;
  // Puts the lights the tree was built on (`lights` must be that vector) in leaf order, in
  // place: light indices are leaf positions from then on (lightOf, rep), and the leaf order's
  // 4 bytes per light are freed.
  void reorderLights(std::vector<VirtualLight>& lights);

 private:
  static int32_t rangeRef(size_t p, size_t s) { return ~int32_t(uint32_t(p) << 4 | uint32_t(s - 1)); }
  // The top-down build in two passes: partition() splits the leaf order (large ranges' halves
  // in parallel) and records the split of every stored node in pre-order; fill() then makes the
  // nodes at those pre-order indices (again in parallel), the numbering one thread would have
  // given them, so the tree is the same for any thread count and no part is ever copied.
  // Representatives are drawn afterwards, bottom-up, keyed by the node index
  // (chooseRepresentatives); `Pending` holds a node's children's until then.
  struct Pending {
    uint32_t rep[2] = {0, 0};
    float repLum[2] = {0, 0}, lum[2] = {0, 0};
  };
  size_t splitRange(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth);
  void partition(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth, std::vector<uint32_t>& shape,
                 size_t& maxDepth);
  size_t subtreeSizes(const std::vector<uint32_t>& shape, size_t index, size_t begin, size_t end,
                      std::vector<uint32_t>& sizes) const;
  int32_t fill(const std::vector<uint32_t>& shape, const std::vector<uint32_t>& sizes, size_t index, size_t begin,
               size_t end, std::vector<Pending>& pending);
  void chooseRepresentatives(const std::vector<Pending>& pending);
  struct Leaf;
  void leaf(uint32_t light, Leaf& out) const;
  void orderSmall(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth, size_t& maxDepth);
  int smallSplit(const Leaf* m, int lo, int hi) const;
  int smallRep(const Leaf* m, size_t p, int n) const;
  void rebuild(size_t p, size_t s, LightTreeNode& out) const;
  // Whether node `self` takes its first child's representative (weights lumA, lumB): its own
  // random number, so the draw does not depend on the order nodes are made in.
  bool firstChildRepresents(size_t self, float lumA, float lumB) const;
  void makeInner(int32_t self, int32_t a, int32_t b);
  void tightenCones(LightTreeNode& n, const uint32_t* ids, size_t count) const;
  int32_t buildAgglomerative();
  void relayout();
  Vec3 costDir(uint32_t light) const;
  bool glossyLight(uint32_t light) const;
  const std::vector<VirtualLight>* lights_ = nullptr;
  std::vector<LightTreeNode> nodes_;
  int32_t root_ = 0;
  int rebuiltSubtreeLights_ = 1;
  std::vector<float> lum_;       // per light: its weight (luminance of the flux, x R^2 when directional)
  std::vector<uint32_t> order_;  // leaf position -> light (empty once the lights are in leaf order)
  bool inLeafOrder_ = false;
  uint64_t id_ = 0;              // tags this tree's entries in the rebuilt-node cache
  std::vector<uint8_t> glossy_;  // build only: the light's lobe has a glossy part
  float c2_ = 1;
  float far_ = 1;  // farLightDistance of the scene: a directional light's weight is lum R^2
  uint64_t seed_ = 0;
  LightTreeStats stats_;
};

}  // namespace vslcuts
