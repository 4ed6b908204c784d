// A binary light tree over virtual lights (Lightcuts, Walter et al. 2005) for per-pixel cuts.
//
// Built top-down (the default; an O(n^2) bottom-up agglomerative build is kept for comparison):
// at each node the lights are binned by centroid (12 bins per axis) and split
// where the Lightcuts cluster metric I_C (alpha_C^2 + c^2 (1 - cos beta_C)^2) summed over both
// sides is smallest (alpha = box diagonal, beta = normal-cone half-angle, c = scene diagonal);
// coincident centroids are split by count. Leaves hold one light. Each node keeps the box of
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
  int32_t child[2] = {-1, -1};
  bool leaf() const { return child[0] < 0; }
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
  const std::vector<LightTreeNode>& nodes() const { return nodes_; }
  bool empty() const { return nodes_.empty(); }
  const LightTreeStats& stats() const { return stats_; }
  static constexpr size_t bytesPerNode() { return sizeof(LightTreeNode); }

 private:
  int32_t build(std::vector<uint32_t>& idx, size_t begin, size_t end, size_t depth);
  int32_t makeLeaf(uint32_t light);
  void makeInner(int32_t self, int32_t a, int32_t b);
  void buildAgglomerative();
  void relayout();
  Vec3 costDir(uint32_t light) const;
  const std::vector<VirtualLight>* lights_ = nullptr;
  std::vector<LightTreeNode> nodes_;
  std::vector<float> lum_;  // build only
  std::vector<LobeBound> emit_;
  std::vector<Vec3> lobeAxis_, inDir_;
  float c2_ = 1;
  float far_ = 1;  // farLightDistance of the scene: a directional light's weight is lum R^2
  uint64_t seed_ = 0;
  LightTreeStats stats_;
};

}  // namespace vslcuts
