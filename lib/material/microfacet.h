// Anisotropic GGX (Trowbridge-Reitz) microfacet distribution with height-correlated Smith masking
// (Heitz 2014, "Understanding the Masking-Shadowing Function") and visible-normal sampling
// (Heitz 2018, "Sampling the GGX Distribution of Visible Normals"). Local frame: n = +z, alpha_x
// along the tangent.
#pragma once

#include "core/math.h"

namespace vslcuts {

struct GgxDistribution {
  float alphaX = 1, alphaY = 1;

  // D(h) = 1 / (pi ax ay (hx^2/ax^2 + hy^2/ay^2 + hz^2)^2), h on the upper hemisphere.
  float D(const Vec3& h) const {
    if (h.z <= 0) return 0;
    float e = sqr(h.x / alphaX) + sqr(h.y / alphaY) + sqr(h.z);
    return 1.0f / (kPi * alphaX * alphaY * e * e);
  }
  // Smith Lambda: (-1 + sqrt(1 + (ax^2 wx^2 + ay^2 wy^2) / wz^2)) / 2.
  float lambda(const Vec3& w) const {
    float z2 = sqr(w.z);
    if (z2 == 0) return kInf;
    float a2t2 = (sqr(alphaX * w.x) + sqr(alphaY * w.y)) / z2;
    return 0.5f * (std::sqrt(1.0f + a2t2) - 1.0f);
  }
  float G1(const Vec3& w) const { return 1.0f / (1.0f + lambda(w)); }
  // Height-correlated masking-shadowing.
  float G2(const Vec3& wo, const Vec3& wi) const { return 1.0f / (1.0f + lambda(wo) + lambda(wi)); }
  // Density of visible normals for wo (wo.z > 0): G1(wo) max(0, wo.h) D(h) / wo.z.
  float visibleD(const Vec3& wo, const Vec3& h) const { return G1(wo) * std::max(0.0f, glm::dot(wo, h)) * D(h) / wo.z; }
  Vec3 sampleVisibleNormal(const Vec3& wo, const Vec2& u) const;
};

// Schlick's Fresnel with an explicit F90: F0 + (F90 - F0)(1 - c)^5.
inline Spectrum schlick(const Spectrum& f0, float f90, float cosTheta) {
  float m = pow5(clampf(1.0f - cosTheta, 0.0f, 1.0f));
  return f0 + (Spectrum(f90) - f0) * m;
}
inline Spectrum schlick(const Spectrum& f0, const Spectrum& f90, float cosTheta) {
  float m = pow5(clampf(1.0f - cosTheta, 0.0f, 1.0f));
  return f0 + (f90 - f0) * m;
}
inline float schlick(float f0, float f90, float cosTheta) {
  return f0 + (f90 - f0) * pow5(clampf(1.0f - cosTheta, 0.0f, 1.0f));
}

}  // namespace vslcuts
