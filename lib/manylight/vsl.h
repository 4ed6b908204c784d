// The contribution of one virtual spherical light (Hasan, Krivanek, Walter, Bala 2009) to a
// shading point, without visibility:
//
//   L = Phi / (pi r^2) * Integral over the cone Omega(x) of f_x(w, wo) <n_x.w>+ f_i(w_in, -w) <-n_i.w>+ dw
//
// Omega is the cone that the sphere of radius r at y subtends at x: axis w_c = (y - x)/d,
// sin(theta_max) = r/d. Estimated by the multi-sample balance heuristic over three techniques,
// one sample each per round: uniform in the cone, BSDF sampling at x, BSDF sampling at the light.
//
// | parameter  | default | meaning                                                          |
// |------------|---------|------------------------------------------------------------------|
// | minRounds  | 1       | MIS rounds for lobes wide compared with the cone                 |
// | maxRounds  | 8       | rounds when both lobes are much sharper than the cone            |
// | vplLimit   | 1e-4    | r/d below which the exact small-cone limit (the VPL term) is used |
// | coneOnlyRatio | 0.1  | a BSDF technique is left out when theta_max < ratio x its lobe width |
// |               |      | (both left out: cone sampling alone)                             |
// | hitChance     | 0.1  | a BSDF technique is left out when |Omega| x its density bound in |
// |               |      | the cone (ReflectionBsdf::pdfBoundInCone) is below this                    |
//
// Decisions where the paper (Hasan et al. 2009) is silent:
// - x inside the sphere (d <= r): the cone is the hemisphere around w_c (cos theta_max = 0), the
//   value the cone formula reaches at d = r, so the contribution is continuous there; at d = 0 the
//   axis is the receiver's normal.
// - diffuse at both ends with the cone above both horizons: the integral has a closed form
//   (n_x^T (Integral of w w^T over the cone) n_l), used instead of sampling.
// - horizons: a light is culled only when the whole cone is below the receiver's horizon
//   (n_x.w_c < -sin theta_max) or outside the light's hemisphere; partial cones are integrated.
#pragma once

#include "core/rng.h"
#include "manylight/virtual_light.h"

namespace vslcuts {

struct VslParams {
  int minRounds = 1;
  int maxRounds = 8;
  double vplLimit = 1e-4;
  double coneOnlyRatio = 0.1;  // BSDF technique left out when theta_max < this x its lobe width
  float hitChance = 0.1f;      // ... or when |Omega| x its largest density in the cone is below this
};

// Cone geometry with the cancellation-free forms: 1 - cos = s^2 / (1 + cos), s = r / d.
struct VslCone {
  Vec3 axis{0, 0, 1};
  double cosMax = 1, oneMinusCos = 0, sinMax = 0, dist = 0;
  double solidAngle() const { return 2 * 3.14159265358979323846 * oneMinusCos; }
  bool inside = false;  // d <= r
};
VslCone vslCone(const Vec3& x, const Vec3& nx, const Vec3& y, double r);

struct VslStats {
  uint64_t rounds = 0, vplFallbacks = 0, culled = 0, closedForm = 0, coneOnly = 0;
};

// The VPL term (no clamping): Phi f_i(w_in, -w) <-n_i.w>+ <n_x.w>+ / d^2 f_x(w, wo).
Spectrum vplContribution(const VirtualLight& l, const Vec3& x, const Frame& fx, const ReflectionBsdf& bx,
                         const Vec3& woLocal);

// The VSL estimate (unbiased for the cone integral), visibility excluded.
Spectrum vslContribution(const VirtualLight& l, const Vec3& x, const Frame& fx, const ReflectionBsdf& bx,
                         const Vec3& woLocal, const VslParams& params, Rng& rng, VslStats* stats = nullptr);

// Number of MIS rounds for a pair: more when both lobes are sharp compared with the cone.
int vslRounds(const ReflectionBsdf& bx, const ReflectionBsdf& bl, double thetaMax, const VslParams& params);

}  // namespace vslcuts
