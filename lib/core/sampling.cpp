#include "core/sampling.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vslcuts {

Vec2 sampleConcentricDisk(const Vec2& u) {
  Vec2 o = 2.0f * u - Vec2(1.0f);
  if (o.x == 0 && o.y == 0) return Vec2(0);
  float r, theta;
  if (std::abs(o.x) > std::abs(o.y)) {
    r = o.x;
    theta = 0.25f * kPi * (o.y / o.x);
  } else {
    r = o.y;
    theta = 0.5f * kPi - 0.25f * kPi * (o.x / o.y);
  }
  return r * Vec2(std::cos(theta), std::sin(theta));
}

Vec3 sampleCosineHemisphere(const Vec2& u) {
  Vec2 d = sampleConcentricDisk(u);
  float z = safeSqrt(1.0f - d.x * d.x - d.y * d.y);
  return Vec3(d.x, d.y, z);
}

Vec3 sampleUniformSphere(const Vec2& u) {
  float z = 1.0f - 2.0f * u.x;
  float r = safeSqrt(1.0f - z * z);
  float phi = 2.0f * kPi * u.y;
  return Vec3(r * std::cos(phi), r * std::sin(phi), z);
}

Vec3 sampleUniformCone(const Vec2& u, float oneMinusCos) {
  // 1 - cos(theta) uniform in [0, oneMinusCos]; sin^2 = (1-cos)(1+cos) avoids cancellation.
  float omc = u.x * oneMinusCos;
  float cosT = 1.0f - omc;
  float sinT = safeSqrt(omc * (2.0f - omc));
  float phi = 2.0f * kPi * u.y;
  return Vec3(sinT * std::cos(phi), sinT * std::sin(phi), cosT);
}

Vec2 sampleUniformTriangle(const Vec2& u) {
  float b0, b1;
  if (u.x < u.y) {
    b0 = u.x / 2;
    b1 = u.y - b0;
  } else {
    b1 = u.y / 2;
    b0 = u.x - b1;
  }
  return Vec2(b0, b1);
}

Distribution1D::Distribution1D(const std::vector<double>& weights) {
  pmf_.resize(weights.size());
  cdf_.resize(weights.size() + 1);
  cdf_[0] = 0;
  for (size_t i = 0; i < weights.size(); ++i) {
    double w = weights[i];
    if (!(w >= 0) || !std::isfinite(w)) throw std::invalid_argument("Distribution1D: bad weight");
    cdf_[i + 1] = cdf_[i] + w;
  }
  total_ = cdf_.back();
  for (size_t i = 0; i < weights.size(); ++i) pmf_[i] = total_ > 0 ? float(weights[i] / total_) : 0.0f;
}

size_t Distribution1D::sample(float u, float* uRemapped) const {
  double target = double(u) * total_;
  // First index with cdf_[i+1] > target, skipping zero-weight entries.
  size_t lo = 0, hi = pmf_.size() - 1;
  while (lo < hi) {
    size_t mid = (lo + hi) / 2;
    if (cdf_[mid + 1] > target)
      hi = mid;
    else
      lo = mid + 1;
  }
  if (uRemapped) {
    double w = cdf_[lo + 1] - cdf_[lo];
    *uRemapped = w > 0 ? float(std::min((target - cdf_[lo]) / w, 0x1.fffffep-1)) : 0.0f;
  }
  return lo;
}

SphericalTriangle sphericalTriangle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  SphericalTriangle t;
  const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
  if (!(la > 0 && lb > 0 && lc > 0)) return t;
  t.a = a / la;
  t.b = b / lb;
  t.c = c / lc;
  // Van Oosterom and Strackee (1983): tan(area / 2) = |a.(b x c)| / (1 + a.b + b.c + c.a), for
  // unit vectors; no cancellation for small triangles (the angle sum would lose them).
  const double det = std::abs(glm::dot(t.a, glm::cross(t.b, t.c)));
  const double ab = glm::dot(t.a, t.b), bc = glm::dot(t.b, t.c), ca = glm::dot(t.c, t.a);
  t.area = det > 0 ? 2 * std::atan2(det, 1 + ab + bc + ca) : 0.0;
  // The angle alpha at a between the great circles a-b and a-c, as its cosine and sine:
  // (a x b).(a x c) = b.c - (a.b)(a.c), and |(a x b) x (a x c)| = |a.(b x c)|.
  const double x = bc - ab * ca, h = std::sqrt(x * x + det * det);
  t.cosAlpha = h > 0 ? x / h : 1.0;
  t.sinAlpha = h > 0 ? det / h : 0.0;
  return t;
}

Vec3 sampleSphericalTriangle(const SphericalTriangle& t, const Vec2& u) {
  // The sub-triangle (a, b, c') of area u.x * area: c' on arc ac from Arvo's closed form.
  const double areaP = double(u.x) * t.area, ca = t.cosAlpha, sa = t.sinAlpha, cosAB = glm::dot(t.a, t.b);
  const double sp = std::sin(areaP), cp0 = std::cos(areaP);
  const double s = sp * ca - cp0 * sa, co = cp0 * ca + sp * sa;  // sin and cos of areaP - alpha
  const double uu = co - ca, vv = s + sa * cosAB;
  const double den = (vv * s + uu * co) * sa;
  double q = den != 0 ? ((vv * co - uu * s) * ca - vv) / den : 1.0;
  q = std::clamp(q, -1.0, 1.0);
  glm::dvec3 perp = t.c - glm::dot(t.c, t.a) * t.a;
  const double lp = glm::length(perp);
  const glm::dvec3 cp = lp > 0 ? q * t.a + std::sqrt(std::max(0.0, 1 - q * q)) * (perp / lp) : t.a;
  // A point on arc b c' with the cosine to b uniform: uniform in the sub-triangle's area.
  const double z = 1 - double(u.y) * (1 - glm::dot(cp, t.b));
  glm::dvec3 perp2 = cp - glm::dot(cp, t.b) * t.b;
  const double l2 = glm::length(perp2);
  const glm::dvec3 w = l2 > 0 ? z * t.b + std::sqrt(std::max(0.0, 1 - z * z)) * (perp2 / l2) : t.b;
  return Vec3(glm::normalize(w));
}

}  // namespace vslcuts
