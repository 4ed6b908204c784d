// Conservative bounds for light-cut refinement (Walter et al. 2005, sec. 4; docs/cut_bounds.md): upper
// bounds of each factor of a cluster's contribution to a shading point, so that
// sum_i lum(C_i) <= lum(I_C) * M_ub * G_ub * E_ub. Each is proved by a randomized test against the
// exact contribution of every light of random clusters (tests/bounds_test.cpp).
#pragma once

#include <algorithm>

#include "core/box.h"
#include "core/cone.h"
#include "core/math.h"
#include "material/bsdf.h"

namespace vslcuts {

// Upper bound of cos(angle(v, axis)) over all v in the box (B - x): the box trick with the
// corners expressed in a frame around axis (the tangential minimum is taken per axis of that
// frame, which is what makes it conservative). 1 when x is inside B.
float boxCosineBound(const Box3& b, const Vec3& x, const Vec3& axis);
// The same for directions from the box towards x, i.e. over v in (x - B).
float boxCosineBoundToward(const Box3& b, const Vec3& x, const Vec3& axis);

// The box of differences b - x for b in B and x in X (directions from X into B point into it;
// a point x is the degenerate box X = {x}).
inline Box3 minkowskiDifference(const Box3& b, const Box3& x) { return Box3{b.lo - x.hi, b.hi - x.lo}; }

// Widens the cosine bound cMin of the smallest angle to a cone's axis by the cone's half-angle:
// 1 when the angle is within it, else cos(theta - beta).
float widenByCone(float cMin, const DirCone& cone);

// Upper bound of the emitting cosine n_i . (x - y)/|x - y| for normals n_i in `cone` and y in B:
// 1 when the smallest angle theta from the axis to (x - B) is within the cone's half-angle
// beta, else cos(theta - beta) (written with cosines and sines: no acos in the cut loop).
float orientedCosineBound(const Box3& b, const Vec3& x, const DirCone& cone);

// Geometric term bounds: point lights 1 / d_min^2 (inf inside the box); spherical lights the
// bound of the note, finite everywhere for rMin > 0:
//   min( 2 / max(d^2, rMin^2), 1 / (d^2 - rMax^2) [d > rMax] ),  d = distance from x to the box.
float pointGeometryBound(const Box3& b, const Vec3& x);
float sphereGeometryBound(const Box3& b, const Vec3& x, float rMin, float rMax);

// Glossy part of a BSDF for a fixed outgoing direction: f_spec cos_i <= norm * shape(theta_h),
// theta_h the half-vector angle, shape(0) <= 1 (GGX) or its maximum (Ward), each non-increasing
// in theta_h and non-decreasing in alpha. Clusters keep the largest norm and the widest alpha.
struct GlossyLobe {
  float ggxNorm = 0, ggxAlpha = 0;    // G1(wo) / (4 pi ax ay cos_o) (Fresnel apart), max alpha
  float f0 = 0, f90 = 0;              // Schlick parameters of the GGX lobes (max)
  float wardNorm = 0, wardAlpha = 0;  // max rho_s / (4 pi ax ay cos_o), max alpha
  // For the masking bound (maskingFactor): the largest Smith Lambda of the fixed direction (wo
  // of a receiver, w_in of a light) and the smallest alpha of the GGX lobes.
  float ggxLambdaMax = 0, ggxAlphaMin = kInf;
  bool any() const { return ggxNorm > 0 || wardNorm > 0; }
  // Flux-weighted accumulation for clusters: sum_i Phi_i norm_i, widest alpha.
  void accumulate(const GlossyLobe& o, float weight) {
    ggxNorm += weight * o.ggxNorm;
    wardNorm += weight * o.wardNorm;
    if (o.ggxNorm > 0) {
      ggxAlpha = std::max(ggxAlpha, o.ggxAlpha);
      f0 = std::max(f0, o.f0);
      f90 = std::max(f90, o.f90);
      ggxLambdaMax = std::max(ggxLambdaMax, o.ggxLambdaMax);
      ggxAlphaMin = std::min(ggxAlphaMin, o.ggxAlphaMin);
    }
    if (o.wardNorm > 0) wardAlpha = std::max(wardAlpha, o.wardAlpha);
  }
  // Pointwise maximum, for a set of receivers (each bound by the largest of everything).
  void maxWith(const GlossyLobe& o) {
    ggxNorm = std::max(ggxNorm, o.ggxNorm);
    wardNorm = std::max(wardNorm, o.wardNorm);
    ggxAlpha = std::max(ggxAlpha, o.ggxAlpha);
    wardAlpha = std::max(wardAlpha, o.wardAlpha);
    f0 = std::max(f0, o.f0);
    f90 = std::max(f90, o.f90);
    ggxLambdaMax = std::max(ggxLambdaMax, o.ggxLambdaMax);
    ggxAlphaMin = std::min(ggxAlphaMin, o.ggxAlphaMin);
  }
};
// Bound of f_spec cos_i over all incident directions whose half vector is at least thetaH from
// the normal and makes a cosine of at least cosD with wo (Schlick's F is monotone in it; 0 is
// always safe). `stretchMin` is a lower bound of P(h) = h^T diag(1/ax^2, 1/ay^2, 1) h over those
// half vectors (stretchedCapMin; 0: unknown), which is what an anisotropic lobe falls off with.
// The half-vector angle theta_h enters as cos^2, sin^2 and tan^2 (HalfAngle: computed from the
// cosine and sine of the full angle without acos, exact near 0 where sharp lobes need it).
struct HalfAngle {
  float c2 = 1, s2 = 0, t = 0;  // cos^2, sin^2, tan^2 of theta_h
  static HalfAngle ofAngle(float thetaH);
  // Half of the angle whose cosine and sine are (c, s), s >= 0.
  static HalfAngle halfOf(float c, float s);
  bool atLeast(const HalfAngle& o) const { return t >= o.t; }
};
// `ggxScale` multiplies the GGX part (a maskingFactor; the Ward part has no masking term).
float glossyBound(const GlossyLobe& g, const HalfAngle& h, float cosD = 0.0f, float stretchMin = 0.0f,
                  float ggxScale = 1.0f);
inline float glossyBound(const GlossyLobe& g, float thetaH, float cosD = 0.0f, float stretchMin = 0.0f) {
  return glossyBound(g, HalfAngle::ofAngle(thetaH), cosD, stretchMin);
}
// Bound of G2(w_fixed, w) / G1(w_fixed) over directions w whose cosine with the normal is at
// most `cosTheta` (at least theta = acos(cosTheta) from it), for
// the GGX lobes of g (height-correlated Smith: G2 = 1 / (1 + L_fixed + L(w)), G1 = 1 / (1 +
// L_fixed)): (1 + L_max) / (1 + L_max + L(theta)), with L(theta) = (sqrt(1 + a^2 tan^2 theta) - 1)
// / 2 at the smallest alpha (Lambda grows with the projected alpha and with theta, and the ratio
// grows with L_fixed); 0 for cosTheta <= 0 (below the horizon a reflection lobe is 0). The
// glossy bounds' norm holds G1(w_fixed), so f_spec cos <= norm shape maskingFactor.
float maskingFactor(const GlossyLobe& g, float cosTheta);

// Lower bound of P(h) = h^T diag(1/ax^2, 1/ay^2, 1) h over the unit vectors h (local frame) within
// angle gamma of the unit axis c. P's only local minima on the sphere are +-z (value 1), so when
// neither lies in the cap the minimum is on its boundary circle, where P is a trigonometric
// polynomial of degree 2 in the circle's angle t: A0 + A1 cos t + B1 sin t + A2 cos 2t + B2 sin 2t
// >= A0 - |(A1, B1)| - |(A2, B2)|. Needs ax, ay <= 1 (0, "no information", otherwise).
float stretchedCapMin(const Vec3& c, float gamma, float ax, float ay);

// A cone (unit axis, half-angle) that contains every half vector normalize(wo + wi) for wi within
// gamma of the unit axis a: |dh| <= |dwi| / |wo + wi| = |dwi| / (2 cos(angle(wo, wi) / 2)), so the
// half vectors stay within gamma / (2 cos(theta_max / 2)) of normalize(wo + a), theta_max the
// largest angle between wo and the cone. False when that is not a useful cone.
bool halfVectorCone(const Vec3& wo, const Vec3& a, float gamma, Vec3* axis, float* halfAngle);

// Upper bound of the directional albedo Integral f(wo, wi) cos_i dwi over every wo: the diffuse
// lobe's reflectance (times the largest 1 - F of the layer) plus the specular lobe's largest
// Fresnel (GGX: the visible normals integrate to one, so Integral F D G2 / (4 cos_o) dwi <= max F;
// Ward in the bounded-albedo form: rho_s).
float albedoBound(const ReflectionBsdf& b);

// A BSDF's reflectance bound: f cos_i <= diffuse * cos_i + glossy part, for a given wo.
struct LobeBound {
  float diffuse = 0;  // max channel of the diffuse lobe / pi
  GlossyLobe gloss;
  float alphaX = 0, alphaY = 0;  // the lobe's own alphas (the receiver's anisotropic bound)
  float specularPeak() const { return glossyBound(gloss, 0.0f, 0.0f); }
  void maxWith(const LobeBound& o);
};
LobeBound lobeBound(const ReflectionBsdf& b, const Vec3& woLocal);

// Lower bound of angle(w, a) + angle(-w, b) over every direction w, each angle measured to the
// nearest direction of its cone: by the triangle inequality on the sphere, angle(w, a) +
// angle(w, -b) >= angle(a, -b), less both half-angles (and 5e-4 rad of rounding slack), clamped
// at 0. With a a receiver's normals (or mirror directions) and b a cluster's normals (or lobe
// axes): where they point away from each other, no direction is near the peak of both factors.
float facingGap(const DirCone& a, const DirCone& b);

// The directions between x and the points of a box, through its bounding sphere of radius R at
// distance d: computed once per node and shared by all its angle bounds. Angles are combined as
// cosine-sine pairs (no acos/asin): the angular radius has sin = R/d, and the angle to an axis
// has cos = dot and sin = |cross|, accurate at small angles where float acos is not.
struct BoxView {
  Vec3 dir{0, 0, 1};          // unit direction from x to the box centre
  float cosG = -1, sinG = 0;  // angular radius gamma
  bool inside = true;         // x within the bounding sphere: every direction possible
  static BoxView of(const Box3& b, const Vec3& x);
  float gamma() const { return inside ? kPi : float(std::atan2(sinG, cosG)); }
  // Half of the smallest angle between unit `axis` and the directions from x to the box
  // (toward = false) or from the box to x (toward = true), less a cone half-angle beta (clamped
  // at 0): what the glossy bounds take. 0 inside.
  // beta is the half-angle of `cone` (its axis is the axis); toward a plain axis: beta = 0.
  HalfAngle halfMinAngle(const DirCone& cone, bool toward) const;
  // Cosine of half the largest such angle plus beta (0 when that reaches pi): the Fresnel bound.
  float cosHalfMaxAngle(const DirCone& cone, bool toward) const;
};

}  // namespace vslcuts
