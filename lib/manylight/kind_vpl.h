// Virtual point lights (instant radiosity), the clamped baseline.
//
// | parameter       | default | meaning                                                   |
// |-----------------|---------|-----------------------------------------------------------|
// | clampMode       | term    | term: min(C_i, c) on the luminance of each contribution;   |
// |                 |         | geometry: G = cos cos / d^2 <= b (Kollig-Keller); none     |
// | clamp           | auto    | c (term) or b (geometry); auto from clampDistance          |
// | clampDistance   | 0.05    | auto clamp: the value at distance 0.05 x scene diagonal    |
// | diffuseEmission | true    | lights emit only their diffuse part (classic baseline)     |
#pragma once

#include "manylight/light_kind.h"

namespace vslcuts {

enum class ClampMode { None, Term, Geometry };

struct VplParams {
  ClampMode clampMode = ClampMode::Term;
  float clamp = 0;              // 0: automatic
  float clampDistance = 0.05f;  // in scene diagonals
  bool diffuseEmission = true;
  // A progressive iteration's clamp schedule 1 / s_i^2 (integrator/progressive.h): the clamp, given
  // or automatic, times this; 1 for a single light set.
  float clampScale = 1.0f;
};

std::unique_ptr<LightKind> makeVplKind(const VplParams& p);

}  // namespace vslcuts
