// A virtual light: a vertex of a light path stored for many-light rendering. It re-emits the
// light that reached it through its own BSDF (glossy emission is kept).
//
// With `--direct cut` the scene's own emitters join the same set (emitter_samples.h): point
// samples of emissive triangles (`emitter` Surface, depth 0, a Lambertian lobe) and the punctual
// lights, directional lights and directional samples of the environment, whose emission is not
// a BSDF's (`emitter` Point, Spot, Directional; see the fields for what each stores).
#pragma once

#include <cstring>

#include "core/math.h"
#include "core/rng.h"
#include "material/bsdf.h"

namespace vslcuts {

enum class EmitterKind : uint8_t {
  Surface,      // a light path vertex or an emissive-triangle sample: re-emits through `bsdf`
  Point,        // isotropic: intensity I = flux / pi in every direction (W/sr)
  Spot,         // intensity flux / pi times the glTF falloff about frame.n; wIn = (cosInner, cosOuter, 0)
  Directional,  // at infinity, shining along frame.n with irradiance E = flux / pi (W/m^2);
                // p is a stand-in far away (farLightDistance), only the tree bounds use it
};

struct VirtualLight {
  Vec3 p;               // position
  Frame frame;          // shading frame at the light (n = frame.n, on the side the path came from)
  Vec3 wIn;             // incident direction in the local frame, pointing back along the path
  ReflectionBsdf bsdf;  // BSDF at the light
  Spectrum flux{0};     // path throughput / number of light paths, W
  Vec3 ng;              // geometric normal on the path's side (shadow-ray offsets; 0: no offset)
  float radius = 0;     // VSL radius (0 for a VPL)
  uint16_t depth = 0;   // scattering vertices on the light path up to this one (1 = first hit)
  EmitterKind emitter = EmitterKind::Surface;
};

// Where a directional light's stand-in point sits: this many scene diagonals from the centre of
// the scene's box, against its direction. A receiver x in the box sees the light along -n from
// the point x - n R, which lies within half a diagonal of the stand-in; so a tree leaf whose box
// is the stand-in grown by half a diagonal holds that point, its direction bounds include -n,
// and its distance bound is at most R. The tree weighs the light by R^2 (lum(flux) R^2), which
// makes the point-light bound lum(flux) R^2 / (pi d_min^2) >= lum(E) (light_tree.cpp). The box's
// corners lie within sqrt(3) / 2 diagonals of the stand-in and the receiver within half of one of
// the centre, so at 10^3 diagonals the bound is loose by at most (R / (R - 1.37 diag))^2 - 1,
// about 0.3%; the box's margin covers float rounding at the stand-in's coordinates.
constexpr float kFarLightDiagonals = 1000.0f;

// A key of a light that survives reordering (the cut sorts the set into its tree's leaf order):
// its position's bits and its depth.
inline uint64_t lightKey(const VirtualLight& l) {
  uint32_t b[3];
  std::memcpy(b, &l.p, sizeof b);
  return hashCombine(hashCombine(uint64_t(b[0]) << 32 | b[1], b[2]), l.depth);
}
inline float farLightDistance(float sceneDiagonal) { return kFarLightDiagonals * sceneDiagonal; }

}  // namespace vslcuts
