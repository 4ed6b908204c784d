#include "material/microfacet.h"

namespace vslcuts {

Vec3 GgxDistribution::sampleVisibleNormal(const Vec3& wo, const Vec2& u) const {
  // Stretch the view vector to the configuration of a unit-roughness hemisphere.
  Vec3 vh = glm::normalize(Vec3(alphaX * wo.x, alphaY * wo.y, wo.z));
  float lensq = vh.x * vh.x + vh.y * vh.y;
  Vec3 t1 = lensq > 0 ? Vec3(-vh.y, vh.x, 0) / std::sqrt(lensq) : Vec3(1, 0, 0);
  Vec3 t2 = glm::cross(vh, t1);
  // Uniform point on the projected disk, warped onto the visible half.
  float r = std::sqrt(u.x);
  float phi = 2.0f * kPi * u.y;
  float p1 = r * std::cos(phi);
  float p2 = r * std::sin(phi);
  float s = 0.5f * (1.0f + vh.z);
  p2 = (1.0f - s) * safeSqrt(1.0f - p1 * p1) + s * p2;
  Vec3 nh = p1 * t1 + p2 * t2 + safeSqrt(1.0f - p1 * p1 - p2 * p2) * vh;
  // Unstretch.
  Vec3 h(alphaX * nh.x, alphaY * nh.y, std::max(1e-7f, nh.z));
  return glm::normalize(h);
}

}  // namespace vslcuts
