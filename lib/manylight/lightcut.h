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
// | maxCut     | 1000    | largest cut                               |
// | stochastic | false   | sample a light per cut node               |
#pragma once

#include <functional>
#include <vector>

#include "core/rng.h"
#include "manylight/light_tree.h"

namespace vslcuts {

struct CutParams {
  float error = 0.02f;
  int maxCut = 1000;
  bool stochastic = false;
};

struct CutStats {
  uint64_t cuts = 0, cutNodes = 0, maxCutSize = 0, evaluations = 0;
};

struct CutPoint {
  Vec3 x;
  Frame frame;
  Vec3 wo;  // local
  const Bsdf* bsdf;
};

// `evalLight(i)` returns light i's contribution including visibility.
Spectrum evaluateCut(const LightTree& tree, const CutPoint& pt, bool spherical, const CutParams& p,
                     const std::function<Spectrum(uint32_t)>& evalLight, Rng& rng, CutStats& stats);

// Per-shading-point data for the bounds: the receiver's lobe bound and mirror direction.
struct ReceiverBound {
  LobeBound lobe;
  Vec3 mirror;  // world reflection of wo: the receiver lobe's axis
  Vec3 wo;      // world outgoing direction
};
ReceiverBound receiverBound(const CutPoint& pt);
// The bound of one node at a shading point (exposed for the bound tests).
float nodeBound(const LightTreeNode& n, const CutPoint& pt, const ReceiverBound& rb, bool spherical);

}  // namespace vslcuts
