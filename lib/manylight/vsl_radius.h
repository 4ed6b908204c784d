// VSL radii from the local density of lights (Hasan et al. 2009, sec. 5):
// r_i = scale * (distance from y_i to its k-th nearest light), clamped to [rMin, rMax], then times
// a progressive iteration's shrink factor.
// Duplicate positions give 0 (lifted to rMin), isolated lights huge r (cut to rMax).
#pragma once

#include <vector>

#include "manylight/virtual_light.h"

namespace vslcuts {

struct VslRadiusParams {
  int k = 10;
  float scale = 1.0f;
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

RadiusStats assignVslRadii(std::vector<VirtualLight>& lights, const VslRadiusParams& p,
                           float sceneDiagonal, int threads = 0);

}  // namespace vslcuts
