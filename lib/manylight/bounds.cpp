#include "manylight/bounds.h"

namespace vslcuts {

float facingGap(const DirCone& a, const DirCone& b) {
  if (a.cosTheta <= -1 || b.cosTheta <= -1) return 0.0f;
  // 5e-4 rad of slack: a cone's angle from a float cosine (DirCone::angle without theta) is
  // off by up to 3.5e-4 rad near 0.
  float gap = angleBetween(a.axis, -b.axis) - a.angle() - b.angle() - 5e-4f;
  return std::max(gap, 0.0f);
}

namespace {
float coneBoxBound(const Vec3& lo, const Vec3& hi, const Vec3& axis) {
  // Corners of the box [lo, hi] (already relative to x) in a frame around axis, their extents.
  // A linear function's extremes over a box are at its centre plus or minus the half extents
  // weighted by the function's absolute coefficients: the same as the 8 corners, fewer steps.
  Frame f = Frame::fromNormal(axis);
  Vec3 c = 0.5f * (lo + hi), h = 0.5f * (hi - lo);
  Vec3 cl(glm::dot(c, f.t), glm::dot(c, f.b), glm::dot(c, f.n));
  Vec3 hl(glm::dot(h, glm::abs(f.t)), glm::dot(h, glm::abs(f.b)), glm::dot(h, glm::abs(f.n)));
  Vec3 mn = cl - hl, mx = cl + hl;
  float zHi = mx.z;
  if (zHi <= 0) return 0.0f;
  float mX = (mn.x <= 0 && mx.x >= 0) ? 0.0f : std::min(std::abs(mn.x), std::abs(mx.x));
  float mY = (mn.y <= 0 && mx.y >= 0) ? 0.0f : std::min(std::abs(mn.y), std::abs(mx.y));
  float den = std::sqrt(mX * mX + mY * mY + zHi * zHi);
  return den > 0 ? std::min(1.0f, zHi / den) : 1.0f;
}
}  // namespace

float boxCosineBound(const Box3& b, const Vec3& x, const Vec3& axis) { return coneBoxBound(b.lo - x, b.hi - x, axis); }

float boxCosineBoundToward(const Box3& b, const Vec3& x, const Vec3& axis) {
  return coneBoxBound(x - b.hi, x - b.lo, axis);
}

float widenByCone(float cMin, const DirCone& cone) {
  if (cone.cosTheta <= -1) return 1.0f;
  float cBeta = cone.cosTheta, sBeta = cone.sinAngle();
  if (sBeta == 0) return cMin;
  if (cMin >= cBeta) return 1.0f;
  float sMin = safeSqrt(1 - cMin * cMin);
  return clampf(cMin * cBeta + sMin * sBeta, 0.0f, 1.0f);
}

float orientedCosineBound(const Box3& b, const Vec3& x, const DirCone& cone) {
  if (cone.cosTheta <= -1) return 1.0f;
  // cos of the smallest angle between the axis and (x - B), widened by the cone.
  return widenByCone(boxCosineBoundToward(b, x, cone.axis), cone);
}

float pointGeometryBound(const Box3& b, const Vec3& x) {
  float d2 = b.distance2(x);
  return d2 > 0 ? 1.0f / d2 : kInf;
}

float sphereGeometryBound(const Box3& b, const Vec3& x, float rMin, float rMax) {
  float d2 = b.distance2(x);
  float g = 2.0f / std::max(d2, rMin * rMin);
  if (d2 > rMax * rMax) g = std::min(g, 1.0f / (d2 - rMax * rMax));
  return g;
}

void LobeBound::maxWith(const LobeBound& o) {
  diffuse = std::max(diffuse, o.diffuse);
  gloss.maxWith(o.gloss);
  alphaX = std::max(alphaX, o.alphaX);
  alphaY = std::max(alphaY, o.alphaY);
}

LobeBound lobeBound(const ReflectionBsdf& b, const Vec3& wo) {
  LobeBound lb;
  lb.diffuse = maxComponent(b.diffuse) * kInvPi;
  if (wo.z <= 0) return LobeBound{};  // the BSDF is zero for every incident direction
  float cosO = wo.z;
  if (b.model == BsdfModel::MetalRough && b.alphaX > 0) {
    // f cos_i = F D G2 / (4 cos_o) <= F D G1(wo) / (4 cos_o) (G2 <= G1(wo) as Lambda >= 0;
    // G1 / cos_o stays finite at grazing); D <= shape(theta_h) / (pi ax ay); F is bounded by
    // glossyBound from the range of wo.h.
    float g1 = GgxDistribution{b.alphaX, b.alphaY}.G1(wo);
    lb.gloss.ggxNorm = g1 / (kPi * b.alphaX * b.alphaY * 4.0f * cosO);
    b.fresnelRange(&lb.gloss.f0, &lb.gloss.f90);
    lb.gloss.ggxAlpha = std::max(b.alphaX, b.alphaY);
    lb.gloss.ggxLambdaMax = GgxDistribution{b.alphaX, b.alphaY}.lambda(wo);
    lb.gloss.ggxAlphaMin = std::min(b.alphaX, b.alphaY);
    lb.alphaX = b.alphaX, lb.alphaY = b.alphaY;
  } else if (b.model == BsdfModel::Ward) {
    // GMD Ward: f cos_i = rho_s e^{-E} cos_i / (pi ax ay 4 (wo.h)^2 h_z^4); with
    // 2 (wo.h) h_z = cos_i + cos_o and (cos_i + cos_o)^2 >= 4 cos_i cos_o this is at most
    // rho_s / (4 pi ax ay cos_o) * e^{-E} / h_z^2, and e^{-E} / h_z^2 <= e^{-t/a^2} (1 + t)
    // with t = tan^2(theta_h) and a the larger alpha.
    lb.gloss.wardNorm = maxComponent(b.specular) / (kPi * b.alphaX * b.alphaY * 4.0f * cosO);
    lb.gloss.wardAlpha = std::max(b.alphaX, b.alphaY);
    lb.alphaX = b.alphaX, lb.alphaY = b.alphaY;
  }
  return lb;
}

HalfAngle HalfAngle::ofAngle(float thetaH) {
  float th = clampf(thetaH, 0.0f, 0.5f * kPi);
  float c = std::cos(th), sn = std::sin(th);
  HalfAngle h;
  h.c2 = c * c;
  h.s2 = sn * sn;
  h.t = th < 0.5f * kPi - 1e-6f ? sqr(std::tan(th)) : kInf;
  return h;
}

HalfAngle HalfAngle::halfOf(float c, float s) {
  // tan(a/2) = s / (1 + c), cos^2(a/2) = (1 + c) / 2, sin^2(a/2) = s^2 / (2 (1 + c)): no
  // cancellation for small a (for a past pi/2, (1 - c) / 2 has none either).
  HalfAngle h;
  c = clampf(c, -1.0f, 1.0f);
  s = std::max(0.0f, s);
  float onePlus = 1 + c;
  h.c2 = 0.5f * onePlus;
  h.s2 = c >= 0 ? s * s / (2 * onePlus) : 0.5f * (1 - c);
  h.t = onePlus > 1e-12f ? sqr(s / onePlus) : kInf;
  return h;
}

float maskingFactor(const GlossyLobe& g, float cosTheta) {
  if (!(cosTheta > 0)) return 0.0f;
  if (!(g.ggxAlphaMin < kInf) || cosTheta >= 1) return 1.0f;
  // x = a^2 tan^2 theta from the cosine; Lambda = (sqrt(1 + x) - 1) / 2 = x / (2 (sqrt(1 + x) + 1)).
  float x = sqr(g.ggxAlphaMin) * ((1 - cosTheta) * (1 + cosTheta) / sqr(cosTheta));
  if (!(x < 1e30f)) return 0.0f;  // grazing: Lambda -> inf (and x / sqrt(x) would be inf / inf)
  float lambda = 0.5f * x / (std::sqrt(1.0f + x) + 1.0f);
  return clampf((1.0f + g.ggxLambdaMax) / (1.0f + g.ggxLambdaMax + lambda), 0.0f, 1.0f);
}

float glossyBound(const GlossyLobe& g, const HalfAngle& h, float cosD, float stretchMin, float ggxScale) {
  const float c2 = h.c2, s2 = h.s2, t = h.t;
  float v = 0;
  if (g.ggxNorm > 0) {
    // GGX: D(h) = 1 / (pi ax ay P(h)^2) with P(h) >= cos^2 + sin^2 / a^2 (a the larger alpha,
    // monotone in theta_h, finite up to pi/2) and P(h) >= stretchMin.
    float a2 = sqr(g.ggxAlpha);
    float p = std::max(c2 + s2 / a2, stretchMin);
    // Schlick's F is monotone between F0 (wo.h = 1) and F90 (wo.h = 0).
    float f = std::max(g.f0, schlick(g.f0, g.f90, clampf(cosD, 0.0f, 1.0f)));
    v += ggxScale * f * g.ggxNorm / sqr(p);
  }
  if (g.wardNorm > 0) {
    // The exponent E = (hx^2/ax^2 + hy^2/ay^2) / hz^2 = P / hz^2 - 1 is at least t / a^2 and at
    // least q = stretchMin / cos^2 - 1 (hz <= cos theta_h). With 1 / hz^2 = 1 + t', the bound is
    // the max over t' >= t of e^{-max(t'/a^2, q)} (1 + t') = h(max(t, q a^2, a^2 - 1)),
    // h(t) = e^{-t/a^2} (1 + t) (h rises up to a^2 - 1, then falls; below q a^2 the factor
    // e^{-q} (1 + t') is at most h(q a^2)).
    float a2 = sqr(g.wardAlpha);
    float q = c2 > 0 ? stretchMin / c2 - 1.0f : 0.0f;
    float tt = std::max({t, q * a2, a2 - 1.0f});
    float shape = std::isfinite(tt) ? std::exp(-tt / a2) * (1.0f + tt) : 0.0f;
    v += g.wardNorm * shape;
  }
  return v;
}

float stretchedCapMin(const Vec3& c, float gamma, float ax, float ay) {
  // The argument needs both alphas below 1 (then +-z are the only local minima, value 1, and
  // P >= 1 everywhere). An alpha of exactly 1 still gives P >= 1; above 1, P dips below 1.
  if (!(ax > 0) || !(ay > 0) || ax > 1 || ay > 1) return 0.0f;
  if (!(gamma < 0.5f * kPi) || ax == 1 || ay == 1) return 1.0f;
  double cg = std::cos(double(gamma)), sg = std::sin(double(gamma));
  if (std::abs(double(c.z)) >= cg) return 1.0f;  // +z or -z inside the cap
  Frame f = Frame::fromNormal(c);
  glm::dvec3 A(1.0 / (double(ax) * ax), 1.0 / (double(ay) * ay), 1.0);
  auto q = [&](const Vec3& u, const Vec3& v) { return A.x * u.x * v.x + A.y * u.y * v.y + A.z * u.z * v.z; };
  double cc = q(c, c), c1 = q(c, f.t), c2 = q(c, f.b), e11 = q(f.t, f.t), e22 = q(f.b, f.b), e12 = q(f.t, f.b);
  double a0 = cg * cg * cc + sg * sg * 0.5 * (e11 + e22);
  double h1 = 2 * cg * sg * std::hypot(c1, c2);
  double h2 = sg * sg * std::hypot(0.5 * (e11 - e22), e12);
  // A little slack for the float frame and rounding.
  return float(std::max(1.0, (a0 - h1 - h2) * (1 - 1e-4)));
}

bool halfVectorCone(const Vec3& wo, const Vec3& a, float gamma, Vec3* axis, float* halfAngle) {
  float thetaMax = safeAcos(glm::dot(wo, a)) + gamma;
  if (!(thetaMax < kPi - 1e-3f)) return false;
  Vec3 s = wo + a;
  float len = glm::length(s);
  if (!(len > 1e-6f)) return false;
  *axis = s / len;
  *halfAngle = gamma / (2.0f * std::cos(0.5f * thetaMax)) * 1.0001f + 1e-6f;
  return *halfAngle < 0.5f * kPi;
}

float albedoBound(const ReflectionBsdf& b) {
  float d = maxComponent(b.diffuse);
  switch (b.model) {
    case BsdfModel::Diffuse:
      return d;
    case BsdfModel::Ward:
      return d + maxComponent(b.specular);
    case BsdfModel::MetalRough: {
      float layer = 1.0f - std::min(b.f0Diffuse, b.f90Diffuse);
      float f0, f90;
      b.fresnelRange(&f0, &f90);
      float spec = b.alphaX > 0 ? std::max(f0, f90) : 0.0f;
      return d * clampf(layer, 0.0f, 1.0f) + spec;
    }
  }
  return 1.0f;
}

BoxView BoxView::of(const Box3& b, const Vec3& x) {
  BoxView v;
  Vec3 c = 0.5f * (b.lo + b.hi) - x;
  // The radius rounded up: the bounding sphere about the rounded centre must hold the box's
  // corners, so it also takes the rounding of the centre and of c - x (half an ulp of each
  // coordinate, 6e-8 x its magnitude; twice that here).
  float R = 0.5f * glm::length(b.hi - b.lo) * (1 + 1e-6f) +
            1.2e-7f * (std::abs(c.x) + std::abs(c.y) + std::abs(c.z) + std::abs(x.x) + std::abs(x.y) + std::abs(x.z) +
                       std::abs(b.lo.x + b.hi.x) + std::abs(b.lo.y + b.hi.y) + std::abs(b.lo.z + b.hi.z)),
        d = glm::length(c);
  if (d <= R || d == 0) return v;
  v.inside = false;
  float inv = 1.0f / d;
  v.dir = c * inv;
  v.sinG = R * inv;
  v.cosG = std::sqrt((1 - v.sinG) * (1 + v.sinG));
  return v;
}

namespace {
// Rounding slack: angles are widened (or narrowed) by 2e-6 rad, above the float error of the dot
// and cross products of unit vectors (a few 1e-7 absolute) and of the pair products below.
constexpr float kSlackCos = 1.0f, kSlackSin = 2e-6f;  // cos, sin of 2e-6 (cos is 1 in float)

// Cosine and sine of the angle between unit a and b: the sine from |a x b| (accurate at small
// angles: its absolute error is a few 1e-7, below the slack), the cosine from it where the angle
// is small (a float dot product is 1 below ~3e-4 rad), else from the dot product. For unit
// inputs the pair is a unit vector to within 1e-6, which the slack covers too. Float: the double
// version cost 5% of a cut.
void cosSinBetween(const Vec3& a, const Vec3& b, float* c, float* s) {
  float sn = std::min(glm::length(glm::cross(a, b)), 1.0f), cs = glm::dot(a, b);
  if (sn < 0.5f) cs = std::copysign(std::sqrt(1 - sn * sn), cs);
  *c = clampf(cs, -1.0f, 1.0f);
  *s = sn;
}
}  // namespace

HalfAngle BoxView::halfMinAngle(const DirCone& cone, bool toward) const {
  if (inside || cone.cosTheta <= -1) return HalfAngle{};
  float cA, sA;
  cosSinBetween(toward ? -cone.axis : cone.axis, dir, &cA, &sA);
  float cB = cone.cosTheta, sB = cone.sinAngle();
  // phi = gamma + beta + slack; the angle delta = A - phi when positive.
  float cP = cosG * cB - sinG * sB, sP = sinG * cB + cosG * sB;
  float cP2 = cP * kSlackCos - sP * kSlackSin, sP2 = sP * kSlackCos + cP * kSlackSin;
  if (sP2 < 0) return HalfAngle{};  // phi >= pi
  // A <= phi exactly when sin(A - phi) <= 0 (both angles in [0, pi]): compared by the sine,
  // which float resolves at small angles where the cosines would both round to 1.
  float cD = cA * cP2 + sA * sP2, sD = sA * cP2 - cA * sP2;
  if (sD <= 0) return HalfAngle{};
  return HalfAngle::halfOf(cD, sD);
}

float BoxView::cosHalfMaxAngle(const DirCone& cone, bool toward) const {
  if (inside || cone.cosTheta <= -1) return 0.0f;
  float cA, sA;
  cosSinBetween(toward ? -cone.axis : cone.axis, dir, &cA, &sA);
  float cB = cone.cosTheta, sB = cone.sinAngle();
  float cP = cosG * cB - sinG * sB, sP = sinG * cB + cosG * sB;
  if (sP < 0) return 0.0f;  // gamma + beta >= pi
  // M = A + phi + slack; cos(M / 2) = sqrt((1 + cos M) / 2) while M < pi.
  float cM = cA * cP - sA * sP, sM = sA * cP + cA * sP;
  float cM2 = cM * kSlackCos - sM * kSlackSin, sM2 = sM * kSlackCos + cM * kSlackSin;
  if (sM2 < 0) return 0.0f;  // M >= pi (M is in [0, 2 pi))
  // cos^2(M / 2) = (1 + cos M) / 2, which cancels near M = pi; there sin^2 M / (2 (1 - cos M)).
  float c2 = cM2 >= 0 ? 0.5f * (1 + cM2) : sM2 * sM2 / (2 * (1 - cM2));
  return std::sqrt(std::max(0.0f, c2));
}

}  // namespace vslcuts
