// Virtual point lights (instant radiosity), the clamped baseline.
//
// | parameter       | default | meaning                                                   |
// |-----------------|---------|-----------------------------------------------------------|
// | clampMode       | term    | term: min(C_i, c) on the luminance of each contribution;   |
// |                 |         | geometry: G = cos cos / d^2 <= b (Kollig-Keller); none     |
// | clamp           | auto    | c (term) or b (geometry); auto from clampDistance          |
// | clampDistance   | auto    | auto clamp: the value at this distance (scene diagonals);  |
// |                 |         | 0.05 for one light set, 0.01 when progressive              |
// | diffuseEmission | auto    | lights emit only their diffuse part (classic baseline):    |
// |                 |         | true for one light set, false when progressive             |
#pragma once

#include <optional>

#include "manylight/light_kind.h"

namespace vslcuts {

enum class ClampMode { None, Term, Geometry };

// The automatic clamp's distance for one light set (the classic baseline) and for the iterations
// of a progressive render. Progressive lights emit their whole BSDF, whose glossy peaks a clamp
// sized for Lambert cuts hard; smaller distances begin to make fireflies (the measurement:
// docs/progressive.md).
constexpr float kClampDistance = 0.05f;
constexpr float kProgressiveClampDistance = 0.01f;

struct VplParams {
  ClampMode clampMode = ClampMode::Term;
  float clamp = 0;                      // 0: automatic
  float clampDistance = 0;              // in scene diagonals; 0: the mode's default (above)
  std::optional<bool> diffuseEmission;  // unset: the mode's default
  // The light set is one iteration of a progressive render: sets the two defaults above (the
  // dropped glossy emission would be a bias that no number of iterations removes).
  bool progressive = false;
  // A progressive iteration's clamp schedule 1 / s_i^2 (integrator/progressive.h): the clamp, given
  // or automatic, times this; 1 for a single light set.
  float clampScale = 1.0f;

  bool emitsDiffuseOnly() const { return diffuseEmission.value_or(!progressive); }
  float autoClampDistance() const {
    return clampDistance > 0 ? clampDistance : progressive ? kProgressiveClampDistance : kClampDistance;
  }
};

std::unique_ptr<LightKind> makeVplKind(const VplParams& p);

}  // namespace vslcuts
