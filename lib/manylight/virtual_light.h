// A virtual light: a vertex of a light path stored for many-light rendering. It re-emits the
// light that reached it through its own BSDF (glossy emission is kept).
#pragma once

#include "core/math.h"
#include "material/bsdf.h"

namespace vslcuts {

struct VirtualLight {
  Vec3 p;             // position
  Frame frame;        // shading frame at the light (n = frame.n, on the side the path came from)
  Vec3 wIn;           // incident direction in the local frame, pointing back along the path
  Bsdf bsdf;          // BSDF at the light
  Spectrum flux{0};   // path throughput / number of light paths, W
  Vec3 ng;            // geometric normal on the path's side (shadow-ray offsets)
  float radius = 0;   // VSL radius (0 for a VPL)
  uint32_t depth = 0; // scattering vertices on the light path up to this one (1 = first hit)
};

}  // namespace vslcuts
