// Warps from the unit square to directions and shapes, with their densities.
#pragma once

#include <vector>

#include "core/math.h"

namespace vslcuts {

// Cosine-weighted hemisphere around +z (Malley's method over a concentric disk).
Vec3 sampleCosineHemisphere(const Vec2& u);
inline float cosineHemispherePdf(float cosTheta) { return cosTheta > 0 ? cosTheta * kInvPi : 0.0f; }

Vec3 sampleUniformSphere(const Vec2& u);
inline float uniformSpherePdf() { return 0.25f * kInvPi; }

// Uniform over the cone {w : w.z >= cosThetaMax} around +z. oneMinusCos = 1 - cosThetaMax is
// passed separately so that tiny cones keep their precision.
Vec3 sampleUniformCone(const Vec2& u, float oneMinusCos);

Vec2 sampleConcentricDisk(const Vec2& u);

// The base-2 radical inverse of i in [0, 1): its bits mirrored about the binary point (the
// Hammersley and Halton points' second coordinate).
inline double radicalInverse2(uint32_t i) {
  i = (i << 16) | (i >> 16);
  i = ((i & 0x00ff00ffu) << 8) | ((i & 0xff00ff00u) >> 8);
  i = ((i & 0x0f0f0f0fu) << 4) | ((i & 0xf0f0f0f0u) >> 4);
  i = ((i & 0x33333333u) << 2) | ((i & 0xccccccccu) >> 2);
  i = ((i & 0x55555555u) << 1) | ((i & 0xaaaaaaaau) >> 1);
  return double(i) * 0x1p-32;
}

// Uniform barycentrics (b0, b1) on a triangle (Heitz 2019's low-distortion square-to-triangle map).
Vec2 sampleUniformTriangle(const Vec2& u);

// A spherical triangle: triangle (a, b, c) seen from the origin (its vertices relative to the
// viewer), in double precision.
struct SphericalTriangle {
  glm::dvec3 a, b, c;                 // unit directions to the vertices
  double cosAlpha = 1, sinAlpha = 0;  // the angle at a
  double area = 0;                    // solid angle (0 when degenerate)
};
SphericalTriangle sphericalTriangle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c);
// A direction uniform in the spherical triangle's solid angle for u in [0,1)^2 (Arvo 1995,
// "Stratified sampling of spherical triangles": u.x picks the sub-triangle of area u.x * area
// by its third vertex on arc ac, u.y a point on the arc from b to it, by the cosine); its
// density is 1 / area. Needs area > 0.
Vec3 sampleSphericalTriangle(const SphericalTriangle& t, const Vec2& u);

// Discrete distribution over non-negative weights: sampling in O(log n), pdf in O(1).
class Distribution1D {
 public:
  Distribution1D() = default;
  explicit Distribution1D(const std::vector<double>& weights);
  size_t size() const { return pmf_.size(); }
  bool empty() const { return pmf_.empty() || total_ <= 0; }
  double total() const { return total_; }
  // Picks an index for u in [0,1); remaps u to a fresh uniform for reuse. Needs !empty() (the
  // callers check it: an empty distribution has nothing to pick).
  size_t sample(float u, float* uRemapped = nullptr) const;
  float pmf(size_t i) const { return pmf_[i]; }

 private:
  std::vector<float> pmf_;
  std::vector<double> cdf_;
  double total_ = 0;
};

}  // namespace vslcuts
