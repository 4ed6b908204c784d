#pragma once

#include "core/math.h"

namespace vslcuts {

struct Ray {
  Vec3 o, d;  // d is unit length
  float tMax = kInf;
};

// Offset for spawning rays off a surface: a few ulps of the largest coordinate, so the same code
// works for scenes in millimetres and in kilometres (float has ~6e-8 relative precision).
inline float rayEpsilon(const Vec3& p) {
  float m = std::max(std::abs(p.x), std::max(std::abs(p.y), std::abs(p.z)));
  return 1e-5f * std::max(m, 1e-3f);
}

inline Vec3 offsetRayOrigin(const Vec3& p, const Vec3& ng, const Vec3& w) {
  float eps = rayEpsilon(p);
  return glm::dot(w, ng) >= 0 ? p + eps * ng : p - eps * ng;
}

}  // namespace vslcuts
