// One light cut shared by the samples of a pixel: a small product of the light tree with a tree
// of the samples' shading points (Multidimensional Lightcuts, Walter et al. 2006, with the
// gather points of one pixel instead of the whole image).
//
// A cut entry pairs a light node C with a gather node G. Its estimate is one representative
// pair, the light of C at the representative point of G, scaled by lum(I_C) / lum(I_rep) and by
// W_G / w_rep (w = the largest channel of a point's path weight, W_G their sum; the point is
// drawn in proportion to w, so the entry is unbiased over that choice); its bound is
// W_G x nodeBound(C, merged receiver bound of G) (lightcut.h, docs/cut_bounds.md), which covers
// every point of G. The entry with the largest bound is refined while it exceeds error x (the
// known light of the points + the estimate): its light node, or its gather node when the light
// node is a leaf or the points are spread wider than the lights; the child that keeps the
// parent's representative pair reuses its value, the other costs one evaluation. With error 0
// every light meets every point: the per-point cuts' sum exactly. One evaluation (one shadow
// ray) serves all the points where the bounds allow, which is what makes 4 samples per pixel
// cost less than 4 cuts.
#pragma once

#include <functional>
#include <vector>

#include "manylight/lightcut.h"

namespace vslcuts {

struct GatherPoint {
  CutPoint pt;
  Spectrum weight{1};  // path throughput from the camera to the point, over the group's samples
};

// `evalLight(light, point)` returns the light's contribution at gather point `point`, visibility
// included. `known` is the luminance of the light already known at the points, weighted as they
// are. Returns sum_j weight_j x (the indirect light at point j), estimated by the shared cut.
Spectrum evaluateGroupCut(const LightTree& tree, const std::vector<GatherPoint>& points, const CutParams& p,
                          const std::function<Spectrum(uint32_t, uint32_t)>& evalLight, Rng& rng, CutStats& stats,
                          float known);

}  // namespace vslcuts
