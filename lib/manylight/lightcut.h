// Per-shading-point light cuts (Walter et al. 2005) over a LightTree, for point (VPL) or
// spherical (VSL) lights.
//
// The cut starts at the root; every cut node is estimated by its representative's exact
// contribution (one shadow ray) scaled by lum(I_C) / lum(I_rep), and bounded by
// lum(I_C) M_ub G_ub E_ub (bounds.h, V_ub = 1). The node with the largest bound is refined while
// that bound exceeds `error` x the current total (luminance) and the cut has fewer than maxCut
// nodes; the child that owns its parent's representative reuses its value. Leaves are exact.
// With `stochastic`, every non-leaf node of the final cut is re-estimated by one light sampled
// within it in proportion to flux (Stochastic Lightcuts, Yuksel 2019): noise instead of the
// correlated error of fixed representatives.
//
// | parameter  | default | meaning                                   |
// |------------|---------|-------------------------------------------|
// | error      | 0.02    | relative error threshold (Weber's law)    |
// | maxCut     | 1000    | largest cut (a budget, see below)         |
// | stochastic | false   | sample a light per cut node               |
// | group      | 4       | samples of a pixel sharing one cut        |
// | floorFraction | 0.01 | dark pixels: threshold floor, x mean luminance |
#pragma once

#include <functional>
#include <vector>

#include "core/rng.h"
#include "manylight/light_tree.h"

namespace vslcuts {

// A capped cut draws a light per point for its nodes whose bound is above this share of the rest
// of the point's light (CutParams::sampleCapped). Lower shares draw more nodes: less of the
// shared representatives' error, more render time and noise (the measurements that chose 0.3
// are in docs/cross_check.md).
constexpr float kCappedDrawShare = 0.3f;

struct CutParams {
  float error = 0.02f;
  // A budget as much as a guard: the bounds' slack makes most refinement past about a thousand
  // nodes buy little (docs/benchmarks/glossy_cuts.md); 100000 leaves every cut to its bound.
  int maxCut = 1000;
  bool stochastic = false;
  // A cut stopped by maxCut: each node whose bound is above kCappedDrawShare of the point's
  // light (known + estimate, the node's own estimate left out so that the choice does not
  // depend on it; or the floor) gets a light drawn for this point in proportion to flux, as
  // --stochastic does, instead of its fixed representative. A fixed representative serves every
  // pixel, so an unresolved node's one draw would be shared by the whole image; drawn per point,
  // its error is noise that samples average away.
  bool sampleCapped = true;
  int group = 4;  // samples of a pixel that share one cut (group_cut.h); 1: a cut per sample
  // Below this luminance of (known + estimate) the threshold is error x floor (absolute): Weber's
  // law gives way where a pixel is dark, and a pixel whose light is all occluded (estimate 0,
  // bounds without visibility) would otherwise refine every node. 0: pure Weber.
  float floorLuminance = 0;
  // The cut gatherer's floor as a fraction of the image's mean luminance (probed before the
  // render); 0 disables it.
  float floorFraction = 0.01f;
  // That mean luminance where it is already known (a progressive render probes it once, on its
  // first light set, and every later iteration reuses it); < 0: probed by the gatherer.
  float floorMean = -1;
};

struct CutStats {
  uint64_t cuts = 0, cutNodes = 0, maxCutSize = 0, evaluations = 0;
  uint64_t capped = 0;       // cuts that stopped at maxCut with a bound still above the threshold
  uint64_t cappedDraws = 0;  // lights drawn for the unresolved nodes of capped cuts (sampleCapped)
};

struct CutPoint {
  Vec3 x;
  Frame frame;
  Vec3 wo;  // local
  const ReflectionBsdf* bsdf;
};

// `evalLight(i)` returns light i's contribution including visibility. `known` is the luminance
// of the light at this point that the cut does not estimate (the exact direct light and
// emission): the Weber threshold compares a node's bound with error x (known + cut estimate),
// the whole of what the pixel sees there, as Lightcuts does with direct light in its tree.
// `refined`, when given, receives (node, bound) of every node the cut refined.
Spectrum evaluateCut(const LightTree& tree, const CutPoint& pt, const CutParams& p,
                     const std::function<Spectrum(uint32_t)>& evalLight, Rng& rng, CutStats& stats, float known = 0.0f,
                     std::vector<std::pair<int32_t, float>>* refined = nullptr);

// Slack of the bounds at one shading point: runs the cut with every light's exact unoccluded
// luminance `exact` (indexed by light) and appends bound / (exact sum of the subtree) for every
// refined node whose lights contribute.
void cutSlack(const LightTree& tree, const CutPoint& pt, const CutParams& p, const std::vector<float>& exact,
              std::vector<float>* ratios);

// What the bounds need of the receiving side: one shading point (receiverBound) or a set of them
// (merge: the samples of a pixel that share a cut). Directions from the points into a cluster
// point into the Minkowski difference of the cluster's box and `points`; normals, mirror and
// outgoing directions lie in their cones; the lobe and albedo bounds are maxima over the set.
struct ReceiverBound {
  Box3 points;
  DirCone normals, mirrors, wos;  // world
  LobeBound lobe;
  float albedo = 0;          // bound of the directional albedo
  bool anisotropic = false;  // one point with an anisotropic lobe: the two-alpha bound
  Frame frame;               // that point's shading frame
};
ReceiverBound receiverBound(const CutPoint& pt);
ReceiverBound merge(const ReceiverBound& a, const ReceiverBound& b);

// The factors of a node's bound (docs/cut_bounds.md). With the maxima over the directions from x
// into the node's spheres, M_x of f_x cos_x and M_l,i of f_i cos_i, every light obeys
//   Integral_Omega f_x cos_x f_i cos_i dw <= min(|Omega| M_x M_l,i, rho_x M_l,i, rho_i M_x),
// so for the node  sum_i lum(Phi_i) / (pi r_i^2) Integral ... <=
//   min( m g e,  rhoX eArea,  m albedoArea )
// (point lights, and a spherical tree's nodes that hold a point emitter, r_min = 0: m g e alone).
// A light's shape is its radius: a sphere of that radius, a point at radius 0 (a light kind whose
// value ignores the radius keeps it 0, light_kind.h), so a node of points only (r_max = 0) takes
// the point bounds and the same code bounds both kinds.
//
// The product m e splits into the lobes' parts, m = mD + mG (diffuse, glossy receiver) and
// e = eD + eG (diffuse, glossy emission), and two bounds use that receivers and lights can face
// away from each other (docs/cut_bounds.md): `jointDD` bounds mD eD through the angle between
// the normals, `normalJoint` the whole product through the same angle, so
//   m e <= min( min(mD eD, jointDD) + mD eG + mG e,  normalJoint ).
struct NodeBoundTerms {
  float mD = 0, mG = 0;      // M_x: receiver f cos over the directions to the node (diffuse, glossy)
  float g = 0;               // |Omega| / (pi r^2) (spheres) or 1 / d^2 (points), maximum
  float eD = 0, eG = 0;      // sum_i lum(Phi_i) M_l,i (diffuse, glossy emission)
  float jointDD = kInf;      // bound of mD eD from the normals' gap (tight: a closed form)
  float normalJoint = kInf;  // bound of the whole m e from the normals' gap (two branches)
  float rhoX = 0;            // receiver directional albedo bound
  float eArea = 0;           // sum_i lum(Phi_i) M_l,i / (pi r_i^2)
  float albedoArea = 0;      // sum_i lum(Phi_i) rho_i / (pi r_i^2)
  bool spherical = false;    // the area terms apply (spheres only, r_min > 0)
  float combine() const;
};
NodeBoundTerms nodeBoundTerms(const LightTreeNode& n, const ReceiverBound& rb);
// The bound of one node at a receiver: nodeBoundTerms(...).combine().
float nodeBound(const LightTreeNode& n, const ReceiverBound& rb);

}  // namespace vslcuts
