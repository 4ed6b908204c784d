// Basic vector types, constants and numerically careful helpers shared by every stage.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <glm/glm.hpp>
#include <limits>

namespace vslcuts {

using Vec2 = glm::vec2;
using Vec3 = glm::vec3;
using Vec4 = glm::vec4;
using Mat4 = glm::mat4;
using Spectrum = glm::vec3;  // linear sRGB radiometric triple

constexpr float kPi = 3.14159265358979323846f;
constexpr float kInvPi = 0.31830988618379067154f;
constexpr float kInf = std::numeric_limits<float>::infinity();

inline float sqr(float x) { return x * x; }
inline float safeSqrt(float x) { return std::sqrt(std::max(0.0f, x)); }
inline float clampf(float x, float lo, float hi) { return std::min(hi, std::max(lo, x)); }
inline float safeAcos(float x) { return std::acos(clampf(x, -1.0f, 1.0f)); }
inline float maxComponent(const Vec3& v) { return std::max(v.x, std::max(v.y, v.z)); }
inline float luminance(const Spectrum& s) { return 0.2126f * s.x + 0.7152f * s.y + 0.0722f * s.z; }
inline bool isBlack(const Spectrum& s) { return s.x == 0.0f && s.y == 0.0f && s.z == 0.0f; }
inline bool isFinite(const Spectrum& s) { return std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.z); }
// A 30-bit Morton code of p in the box [lo, lo + ext]: 10 bits per axis interleaved (x lowest),
// so that neighbouring codes are neighbouring points. An axis of zero extent gives 0.
inline uint32_t mortonCode(const Vec3& p, const Vec3& lo, const Vec3& ext) {
  auto spread10 = [](uint32_t v) {  // 10 bits to every third of 30
    v &= 0x3ff;
    v = (v | (v << 16)) & 0x030000ffu;
    v = (v | (v << 8)) & 0x0300f00fu;
    v = (v | (v << 4)) & 0x030c30c3u;
    return (v | (v << 2)) & 0x09249249u;
  };
  uint32_t q[3];
  for (int a = 0; a < 3; ++a) {
    float t = ext[a] > 0 ? (p[a] - lo[a]) / ext[a] : 0.0f;
    q[a] = uint32_t(std::clamp(t, 0.0f, 1.0f) * 1023.0f);
  }
  return spread10(q[0]) | spread10(q[1]) << 1 | spread10(q[2]) << 2;
}

inline float pow5(float x) {
  float x2 = x * x;
  return x2 * x2 * x;
}

// Orthonormal frame (t, b, n); local coordinates have n = +z.
struct Frame {
  Vec3 t{1, 0, 0}, b{0, 1, 0}, n{0, 0, 1};

  Frame() = default;
  Frame(const Vec3& t_, const Vec3& b_, const Vec3& n_) : t(t_), b(b_), n(n_) {}

  // Duff et al. 2017, "Building an Orthonormal Basis, Revisited": branchless and continuous
  // except at n.z = -1 where it switches sign.
  static Frame fromNormal(const Vec3& n) {
    float sign = std::copysign(1.0f, n.z);
    float a = -1.0f / (sign + n.z);
    float b = n.x * n.y * a;
    return Frame(Vec3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3(b, sign + n.y * n.y * a, -n.y), n);
  }
  // Gram-Schmidt of a tangent against n; falls back to fromNormal for a degenerate tangent.
  static Frame fromNormalTangent(const Vec3& n, const Vec3& tangent) {
    Vec3 t = tangent - n * glm::dot(n, tangent);
    float len2 = glm::dot(t, t);
    if (!(len2 > 1e-12f)) return fromNormal(n);
    t /= std::sqrt(len2);
    return Frame(t, glm::cross(n, t), n);
  }
  Vec3 toLocal(const Vec3& v) const { return Vec3(glm::dot(v, t), glm::dot(v, b), glm::dot(v, n)); }
  // The frame of the surface's other side: its local coordinates are this frame's with z negated
  // (left-handed; nothing rebuilds b from n x t).
  Frame turnedOver() const { return Frame(t, b, -n); }
  Vec3 toWorld(const Vec3& v) const { return t * v.x + b * v.y + n * v.z; }
};

// Local-frame trigonometry (n = +z).
inline float cosTheta(const Vec3& w) { return w.z; }
inline float absCosTheta(const Vec3& w) { return std::abs(w.z); }
inline float cos2Theta(const Vec3& w) { return w.z * w.z; }
inline float sin2Theta(const Vec3& w) { return std::max(0.0f, 1.0f - cos2Theta(w)); }
inline float tan2Theta(const Vec3& w) { return sin2Theta(w) / cos2Theta(w); }
inline bool sameHemisphere(const Vec3& a, const Vec3& b) { return a.z * b.z > 0.0f; }
inline Vec3 reflect(const Vec3& wo, const Vec3& n) { return -wo + 2.0f * glm::dot(wo, n) * n; }

}  // namespace vslcuts
