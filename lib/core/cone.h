// A cone of directions and the smallest cone holding two of them: the one cone type of the
// light tree, the emitter tree and the group cut's receiver bounds (pbrt-v4's DirectionCone).
#pragma once

#include "core/math.h"

namespace vslcuts {

// Axis and the cosine of the half-angle (-1: all directions). The angle itself is kept too where
// it is known (merge, of): below ~3e-4 rad its float cosine is 1.
struct DirCone {
  Vec3 axis{0, 0, 1};
  float cosTheta = 1;
  float theta = -1;     // half-angle; < 0: derive from cosTheta
  float sinTheta = -1;  // its sine; < 0: derive from cosTheta
  float angle() const { return cosTheta <= -1 ? kPi : (theta >= 0 ? theta : safeAcos(cosTheta)); }
  float sinAngle() const {
    return cosTheta <= -1 ? 0.0f : (sinTheta >= 0 ? sinTheta : safeSqrt(1 - cosTheta * cosTheta));
  }
  bool isSphere() const { return cosTheta <= -1; }
  static DirCone of(const Vec3& w) { return DirCone{w, 1.0f, 0.0f, 0.0f}; }
  static DirCone withAngle(const Vec3& w, float theta);  // theta >= pi: the whole sphere
  static DirCone sphere(const Vec3& w = Vec3(0, 0, 1)) { return DirCone{w, -1.0f, kPi, 0.0f}; }
};

// Angle between unit vectors, accurate at small angles and next to pi (atan2 of |a x b| and
// a.b; acos of the dot product loses ~3e-4 rad next to 1 in float).
float angleBetween(const Vec3& a, const Vec3& b);

// Smallest cone containing both (Conty & Kulla 2018, sec. 4.1; pbrt-v4 Union): half-angle
// (theta_a + d + theta_b) / 2 around an axis rotated from a's towards b's. Exactly opposite axes
// have no plane of rotation; any great circle through both axes serves, so the axis is rotated
// towards any perpendicular. Widened by a float margin, so members never fall outside.
DirCone merge(const DirCone& a, const DirCone& b);

}  // namespace vslcuts
