// A light tree over the scene's own emitters (emissive triangles, point and spot lights) for
// next-event estimation: a binary BVH whose nodes bound position (a box), power and orientation
// (a cone of emitter normals widened by an emission spread), traversed from the root by
// choosing a child in proportion to an importance that bounds its contribution at the receiver
// (Conty Estevez & Kulla 2018, "Importance Sampling of Many Lights with Adaptive Tree Splitting";
// the same design as pbrt-v4's BVH light sampler). Derivations: docs/emitter_tree.md.
//
// The tree is built binary, then collapsed to 4-wide nodes whose four children are evaluated at
// once with SSE (half the levels, a quarter of the importance evaluations' time). A child's
// bounds are quantised to 28 bytes (box in 16-bit steps of the root box, normal in an
// octahedral 2x16-bit code, cosines in 15/16 bits, each rounded so the decoded bound contains
// the exact one); a leaf child is one light. With a 4-byte path per light for pmf() (8 bytes
// in trees deeper than 16 levels), a tree takes 45-62 bytes per light.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/box.h"
#include "core/large_array.h"
#include "core/math.h"

namespace vslcuts {

// What the tree knows of one emitter, or of a set of them.
struct EmitterBounds {
  Box3 box;               // where it emits from
  Vec3 w{0, 0, 1};        // axis of its normals
  float phi = 0;          // power (luminance, W)
  float cosO = 1;         // the normals lie within angle theta_o of w
  float cosE = 0;         // and emission within theta_e of a normal (pi/2 for a Lambertian emitter)
  bool twoSided = false;  // emits on both sides of each normal
};

// Bound (up to a constant) of the light that an emitter set can bring to a receiver at p with
// geometric normal n (n = 0: a point in space, any direction counts); 0 only where no emitter
// of the set can reach p: outside every emission cone or below the receiver's surface.
float emitterImportance(const EmitterBounds& b, const Vec3& p, const Vec3& n);

class EmitterTree {
 public:
  // lights[i] describes light i; lights with phi <= 0 are left out (never chosen, pmf 0).
  void build(const std::vector<EmitterBounds>& lights);
  bool empty() const { return lightCount_ == 0; }
  size_t lightCount() const { return lightCount_; }
  size_t nodeCount() const { return groups_.size(); }  // 4-wide nodes
  size_t bytes() const {
    return groups_.size() * sizeof(Group) + trail_.size() * sizeof(uint64_t) + trail32_.size() * sizeof(uint32_t);
  }
  int depth() const { return depth_; }  // levels of 4-wide nodes

  // Picks a light for the receiver (p, n) with probability pmf; false when none can reach it.
  bool sample(const Vec3& p, const Vec3& n, double u, uint32_t* light, float* pmf) const;
  // The probability with which sample() picks `light` for (p, n).
  float pmf(const Vec3& p, const Vec3& n, uint32_t light) const;
  // While a counter is set (on this thread; null: none), sample() and pmf() add to it the
  // 4-wide levels they visit: the light sampler's pilot measures the tree's cost with it.
  static void countLevels(uint64_t* counter);

  // The structure, for tests: child k (0-3) of 4-wide node g: its decoded bounds, its light
  // (a leaf; else -1), its node (an inner child; else -1). Empty children have power 0.
  EmitterBounds childBounds(size_t g, int k) const;
  int64_t childLight(size_t g, int k) const;
  int64_t childNode(size_t g, int k) const;
  float childImportance(size_t g, int k, const Vec3& p, const Vec3& n) const;  // what sample() uses

 private:
  struct Node {
    uint16_t qlo[3], qhi[3];  // box, in 1/65535 steps of the root box, rounded outwards
    uint32_t octW;            // octahedral code of the axis
    float phi;
    uint16_t qCosO;  // bit 15: two-sided; bits 0-14: cos theta_o rounded down
    uint16_t qCosE;  // cos theta_e rounded down
    uint32_t child;  // leaf (bit 31): the light's index; else the second child
  };
  static_assert(sizeof(Node) == 28, "nodes are 28 bytes");
  // Four children's Nodes, field by field (structure of arrays, for SSE loads).
  struct alignas(16) Group {
    uint16_t qlo[3][4], qhi[3][4];
    uint32_t octW[4];
    float phi[4];
    uint16_t qCosO[4], qCosE[4];
    uint32_t child[4];  // leaf (bit 31): the light; else a Group index; empty: phi 0
  };
  static_assert(sizeof(Group) == 112, "4-wide nodes are 112 bytes");
  struct Prim;
  Node encode(const EmitterBounds& b) const;
  EmitterBounds decode(const Node& nd) const;
  void importance4(const Group& g, const Vec3& p, const Vec3& n, float out[4]) const;
  void buildRange(Prim* prims, size_t count, uint32_t nodeIndex, int depth);
  uint32_t collapse(size_t binary, size_t lights, int depth, uint64_t trail, std::vector<Group>& out, int* maxDepth);

  LargeArray<Node> nodes_;         // the binary tree while building: depth first, a node's first
                                   // child follows it
  std::vector<Group> groups_;      // the 4-wide tree; group 0 is the root
  uint32_t single_ = 0;            // the light when there is only one (no groups)
  std::vector<uint64_t> trail_;    // per light: bits 2k, 2k+1 = its child at 4-wide depth k
  std::vector<uint32_t> trail32_;  // the same in 32 bits when the tree is at most 16 levels deep
  Vec3 rootLo_{0}, rootExtent_{0}, boxHalfStep_{0};
  size_t lightCount_ = 0;
  int depth_ = 0;
  int capDepth_ = 62;  // below this binary depth splits are balanced (build)
};

}  // namespace vslcuts
