// A light tree over the scene's own emitters (emissive triangles, point and spot lights) for
// next-event estimation: a binary BVH whose nodes bound position (a box), power and orientation
// (a cone of emitter normals widened by an emission spread), traversed from the root by
// choosing a child in proportion to an importance that bounds its contribution at the receiver
// (Conty Estevez & Kulla 2018, "Importance Sampling of Many Lights with Adaptive Tree Splitting";
// the same design as pbrt-v4's BVH light sampler). Derivations: docs/emitter_tree.md.
//
// Nodes are quantised to 28 bytes (box in 16-bit steps of the root box, normal in an octahedral
// 2x16-bit code, cosines in 15/16 bits, each rounded so the decoded bound contains the exact
// one); a leaf holds one light, so a tree of n lights has 2n-1 nodes plus an 8-byte path per
// light for pmf(): 64 bytes per light.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "core/box.h"
#include "core/math.h"

namespace vslcuts {

// What the tree knows of one emitter, or of a set of them.
struct EmitterBounds {
  Box3 box;            // where it emits from
  Vec3 w{0, 0, 1};     // axis of its normals
  float phi = 0;       // power (luminance, W)
  float cosO = 1;      // the normals lie within angle theta_o of w
  float cosE = 0;      // and emission within theta_e of a normal (pi/2 for a Lambertian emitter)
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
  bool empty() const { return nodes_.empty(); }
  size_t lightCount() const { return lightCount_; }
  size_t nodeCount() const { return nodes_.size(); }
  size_t bytes() const { return nodes_.size() * sizeof(Node) + trail_.size() * sizeof(uint64_t); }
  int depth() const { return depth_; }

  // Picks a light for the receiver (p, n) with probability pmf; false when none can reach it.
  bool sample(const Vec3& p, const Vec3& n, double u, uint32_t* light, float* pmf) const;
  // The probability with which sample() picks `light` for (p, n).
  float pmf(const Vec3& p, const Vec3& n, uint32_t light) const;

  // The structure, for tests: the decoded bounds of node i, the light of a leaf (-1 for an inner
  // node) and an inner node's second child (its first is i + 1).
  EmitterBounds nodeBounds(size_t i) const;
  int64_t leafLight(size_t i) const { return nodes_[i].child & 0x80000000u ? int64_t(nodes_[i].child & 0x7fffffffu) : -1; }
  size_t secondChild(size_t i) const { return nodes_[i].child; }

 private:
  struct Node {
    uint16_t qlo[3], qhi[3];  // box, in 1/65535 steps of the root box, rounded outwards
    uint32_t octW;            // octahedral code of the axis
    float phi;
    uint16_t qCosO;           // bit 15: two-sided; bits 0-14: cos theta_o rounded down
    uint16_t qCosE;           // cos theta_e rounded down
    uint32_t child;           // leaf (bit 31): the light's index; else the second child
  };
  static_assert(sizeof(Node) == 28, "nodes are 28 bytes");
  struct Prim;
  Node encode(const EmitterBounds& b) const;
  float importance(const Node& nd, const Vec3& p, const Vec3& n) const;
  void buildRange(Prim* prims, size_t count, uint32_t nodeIndex, int depth, uint64_t trail);

  std::vector<Node> nodes_;       // depth first: a node's first child follows it
  std::vector<uint64_t> trail_;   // per light: bit k = which child at depth k (0 first, 1 second)
  Vec3 rootLo_{0}, rootExtent_{0}, boxHalfStep_{0};
  size_t lightCount_ = 0;
  int depth_ = 0;
  int capDepth_ = 62;                      // below this depth splits are balanced (build)
  std::atomic<int>* depthOut_ = nullptr;  // deepest leaf so far (build)
};

}  // namespace vslcuts
