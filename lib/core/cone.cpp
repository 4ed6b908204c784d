#include "core/cone.h"

namespace vslcuts {

DirCone DirCone::withAngle(const Vec3& w, float theta) {
  if (theta >= kPi) return sphere(w);
  return DirCone{w, std::cos(theta), theta, std::sin(theta)};
}

float angleBetween(const Vec3& a, const Vec3& b) { return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)); }

DirCone merge(const DirCone& a, const DirCone& b) {
  if (a.isSphere() || b.isSphere()) return DirCone::sphere(a.axis);
  float ta = a.angle(), tb = b.angle();
  float d = angleBetween(a.axis, b.axis);
  if (std::min(d + tb, kPi) <= ta) return a;
  if (std::min(d + ta, kPi) <= tb) return b;
  float t = 0.5f * (ta + d + tb);
  if (t >= kPi) return DirCone::sphere(a.axis);
  // Rotate a's axis towards b's by t - ta, in the plane of the two axes. The plane's tangent at
  // a is (a x b) x a, exactly perpendicular to a; b - a (a.b) is not, next to +-a.
  Vec3 c = glm::cross(a.axis, b.axis);
  float cl = glm::length(c);
  Vec3 ortho;
  float margin = 1e-6f;
  if (cl > 1e-5f) {
    ortho = glm::normalize(glm::cross(c / cl, a.axis));
  } else if (d < 0.5f * kPi) {
    // Parallel to 1e-5 rad: b reaches at most d + tb from a's axis.
    return DirCone::withAngle(a.axis, std::min(kPi, std::max(ta, d + tb) * 1.0001f + 2e-5f));
  } else {
    // Opposite to 1e-5 rad: any perpendicular spans a plane with both; the rotated axis is then
    // at most 2 (pi - d) < 2e-5 rad farther from b's than in b's own plane.
    ortho = Frame::fromNormal(a.axis).t;
    margin = 2e-5f;
  }
  float rot = t - ta;
  Vec3 axis = glm::normalize(a.axis * std::cos(rot) + ortho * std::sin(rot));
  // Widen by a little so rounding (of the axis rotation too) never leaves a member outside.
  return DirCone::withAngle(axis, std::min(kPi, t * 1.0001f + margin));
}

}  // namespace vslcuts
