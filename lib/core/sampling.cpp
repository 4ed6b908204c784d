#include "core/sampling.h"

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
  for (size_t i = 0; i < weights.size(); ++i)
    pmf_[i] = total_ > 0 ? float(weights[i] / total_) : 0.0f;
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

}  // namespace vslcuts
