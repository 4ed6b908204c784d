// A binary light tree over virtual lights (Lightcuts, Walter et al. 2005) for per-pixel cuts.
//
// Built top-down (the default; an O(n^2) bottom-up agglomerative build is kept for comparison):
// at each node the lights are binned by centroid (12 bins per axis) and split
// where the Lightcuts cluster metric I_C (alpha_C^2 + c^2 (1 - cos beta_C)^2) summed over both
// sides is smallest (alpha = box diagonal, beta = normal-cone half-angle, c = scene diagonal);
// coincident centroids are split by count. The leaves are the lights themselves: the n - 1 inner
// nodes are stored, and a child reference < 0 is the light ~ref (leafNode() gives its bounds as
// a node, for the bounds of a single light against a set of receivers). Each node keeps the box of
// light centres, the normal cone, the flux, r_min/r_max of its spheres, bounds of its lights'
// flux-weighted emission bounds (diffuse and glossy), the cone of glossy lobe axes, and a representative drawn from its children's in
// proportion to luminous flux (so a node is an unbiased estimator of its subtree over builds).
#pragma once

#include <cstdint>
#include <vector>

#include "manylight/bounds.h"
#include "manylight/virtual_light.h"

namespace vslcuts {

struct LightTreeNode {
  Box3 box;            // light centres
  Box3 sphereBox;      // the lights' spheres (centres grown by each radius; = box for points)
  DirCone normals;     // light normals
  float lum = 0;       // luminance of the lights' flux
  // Luminance of the representative's flux: the estimate's scale lum / repLum, kept in the node
  // the cut has just loaded (reading it from the light array was a cache miss per evaluation).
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
  DirCone lobeAxes;       // mirror directions of the glossy lights' incident directions
  DirCone inDirs;         // the glossy lights' incident directions (for the Fresnel bound)
  uint32_t rep = 0;    // representative light
  int32_t child[2] = {-1, -1};  // inner nodes (>= 0) or lights (~light, < 0)
};

struct LightTreeStats {
  size_t nodes = 0, depth = 0;
  double seconds = 0;
};

enum class LightTreeBuild { TopDown, Agglomerative };

class LightTree {
 public:
  LightTree() = default;
  LightTree(const std::vector<VirtualLight>& lights, float sceneDiagonal, uint64_t seed,
            LightTreeBuild method = LightTreeBuild::TopDown);
  // The inner nodes (none for a single light), the root first.
  const std::vector<LightTreeNode>& nodes() const { return nodes_; }
  bool empty() const { return lum_.empty(); }
  size_t lights() const { return lum_.size(); }
  const LightTreeStats& stats() const { return stats_; }
  static constexpr size_t bytesPerNode() { return sizeof(LightTreeNode); }
  // Bytes the tree keeps per light: n - 1 nodes and a 4-byte weight per light.
  static constexpr double bytesPerLight() { return double(sizeof(LightTreeNode)) + sizeof(float); }

  // Node references: an inner node (>= 0) or a light (< 0, light ~ref).
  int32_t root() const { return root_; }
  static bool isLeaf(int32_t ref) { return ref < 0; }
  static int32_t leafRef(uint32_t light) { return ~int32_t(light); }
  static uint32_t lightOf(int32_t ref) { return uint32_t(~ref); }
  // The tree's weight of a subtree (luminance of the flux, x R^2 for a directional light) and
  // its representative with that light's weight: the cut's estimate is value(rep) x lum / repLum.
  float lum(int32_t ref) const { return isLeaf(ref) ? lum_[lightOf(ref)] : nodes_[size_t(ref)].lum; }
  uint32_t rep(int32_t ref) const { return isLeaf(ref) ? lightOf(ref) : nodes_[size_t(ref)].rep; }
  float repLum(int32_t ref) const { return isLeaf(ref) ? lum_[lightOf(ref)] : nodes_[size_t(ref)].repLum; }
  // A light as a node of its own (its bounds; children both leafRef(light)).
  LightTreeNode leafNode(uint32_t light) const;
  LightTreeNode nodeFor(int32_t ref) const { return isLeaf(ref) ? leafNode(lightOf(ref)) : nodes_[size_t(ref)]; }

 private:
  int32_t build(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth);
  void makeInner(int32_t self, int32_t a, int32_t b);
  int32_t buildAgglomerative();
  void relayout();
  Vec3 costDir(uint32_t light) const;
  const std::vector<VirtualLight>* lights_ = nullptr;
  std::vector<LightTreeNode> nodes_;
  int32_t root_ = 0;
  std::vector<float> lum_;  // per light: its weight (luminance of the flux, x R^2 when directional)
  std::vector<uint8_t> glossy_;  // build only: the light's lobe has a glossy part
  float c2_ = 1;
  float far_ = 1;  // farLightDistance of the scene: a directional light's weight is lum R^2
  uint64_t seed_ = 0;
  LightTreeStats stats_;
};

}  // namespace vslcuts
