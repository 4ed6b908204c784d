// VSL radii from the local density of lights (Hasan et al. 2009, sec. 5):
// r_i = scale * (distance from y_i to its k-th nearest light), clamped to [rMin, rMax], then times
// a progressive iteration's shrink factor.
// Duplicate positions give 0 (lifted to rMin), isolated lights huge r (cut to rMax).
#pragma once

#include <vector>

#include "manylight/virtual_light.h"

namespace vslcuts {

// The k-NN radius's scale when a render is progressive: its iterations average the noise of
// smaller spheres away, and their blur's bias falls more slowly than r^2 where a glossy lobe is
// narrower than the sphere; 0.5 brought the means within 1% at about the same relMSE
// (docs/progressive.md).
constexpr float kProgressiveRadiusScale = 0.5f;

struct VslRadiusParams {
  int k = 10;
  float scale = 0;           // 0: the mode's default, 1 for one light set, kProgressiveRadiusScale when progressive
  bool progressive = false;  // the light set is one iteration of a progressive render
  float resolvedScale() const { return scale > 0 ? scale : progressive ? kProgressiveRadiusScale : 1.0f; }
  float rMin = 0;  // 0: 1e-4 x scene diagonal
  float rMax = 0;  // 0: 0.05 x scene diagonal
  // A progressive iteration's radius schedule s_i (integrator/progressive.h): every radius, and
  // both clamps, times this; 1 for a single light set.
  float shrink = 1.0f;
};

struct RadiusStats {
  float min = 0, median = 0, max = 0, rMin = 0, rMax = 0;  // rMin, rMax: the clamps used (with shrink)
  double seconds = 0;
};

RadiusStats assignVslRadii(std::vector<VirtualLight>& lights, const VslRadiusParams& p, float sceneDiagonal,
                           int threads = 0);

}  // namespace vslcuts
