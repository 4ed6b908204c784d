#include "material/bsdf.h"

#include "core/sampling.h"

namespace vslcuts {

namespace {

// Ward half-vector density in solid angle of h (Walter 2005, "Notes on the Ward BRDF"):
// p(h) = exp(-tan^2(theta_h) (cos^2 phi / ax^2 + sin^2 phi / ay^2)) / (pi ax ay cos^3 theta_h).
float wardExponent(const Vec3& h, float ax, float ay) { return (sqr(h.x / ax) + sqr(h.y / ay)) / sqr(h.z); }
float wardHalfPdf(const Vec3& h, float ax, float ay) {
  if (h.z <= 0) return 0;
  return std::exp(-wardExponent(h, ax, ay)) / (kPi * ax * ay * h.z * h.z * h.z);
}

}  // namespace

ReflectionBsdf ReflectionBsdf::lambert(const Spectrum& rho) {
  ReflectionBsdf b;
  b.model = BsdfModel::Diffuse;
  b.diffuse = rho;
  return b;
}

ReflectionBsdf ReflectionBsdf::ward(const Spectrum& rhoD, const Spectrum& rhoS, float ax, float ay) {
  ReflectionBsdf b;
  b.model = BsdfModel::Ward;
  b.diffuse = rhoD;
  b.specular = rhoS;
  b.alphaX = std::max(ax, 1e-4f);
  b.alphaY = std::max(ay, 1e-4f);
  return b;
}

ReflectionBsdf ReflectionBsdf::metalRough(const Spectrum& base, float metallic, float ax, float ay,
                                          const Spectrum& dielectricF0, float dielectricF90) {
  ReflectionBsdf b;
  b.model = BsdfModel::MetalRough;
  metallic = clampf(metallic, 0, 1);
  b.diffuse = (1.0f - metallic) * base;
  b.specular = glm::mix(dielectricF0, base, metallic);
  b.f90 = glm::mix(dielectricF90, 1.0f, metallic);
  b.f0Diffuse = maxComponent(dielectricF0);
  b.f90Diffuse = dielectricF90;
  // alpha == 0 on both axes is the delta mirror; a tiny non-zero alpha stays GGX but is floored
  // so that D and Lambda stay finite in single precision.
  if (ax == 0 && ay == 0) {
    b.alphaX = b.alphaY = 0;
  } else {
    b.alphaX = std::max(ax, 1e-4f);
    b.alphaY = std::max(ay, 1e-4f);
  }
  if (vslcuts::isBlack(b.specular) && b.f90 == 0) b.model = BsdfModel::Diffuse;
  return b;
}

SurfaceBsdf SurfaceBsdf::gltf(const Spectrum& base, float metallic, float ax, float ay, const Spectrum& dielectricF0,
                              float dielectricF90, float transmission) {
  transmission = clampf(transmission, 0, 1);
  SurfaceBsdf s(ReflectionBsdf::metalRough(base, metallic, ax, ay, dielectricF0, dielectricF90));
  if (transmission > 0) {
    float m = clampf(metallic, 0, 1);
    s.r.diffuse = (1.0f - m) * (1.0f - transmission) * base;
    s.transmission = (1.0f - m) * transmission * base;
  }
  return s;
}

ReflectionBsdf ReflectionBsdf::mirroredTransmission(const Spectrum& T) const {
  ReflectionBsdf b;
  b.model = BsdfModel::MetalRough;
  b.complementFresnel = true;
  b.specular = T;
  b.f0Diffuse = f0Diffuse;
  b.f90Diffuse = f90Diffuse;
  b.alphaX = alphaX;
  b.alphaY = alphaY;
  return b;
}

SurfaceBsdf SurfaceBsdf::smoothPart() const {
  SurfaceBsdf s(r);
  if (r.model == BsdfModel::Ward) return SurfaceBsdf(ReflectionBsdf::lambert(r.diffuse));  // rho_d / pi
  // No specular layer: Schlick(0, 0) = 0 (the diffuse layer keeps its own F0/F90 coupling). The
  // alphas are those of a rough lobe so that no cut bound reads the sharp one; it has no weight.
  s.r.specular = Spectrum(0);
  s.r.f90 = 0;
  s.r.alphaX = s.r.alphaY = 1;
  return s;
}

SurfaceBsdf SurfaceBsdf::sharpPart() const {
  SurfaceBsdf s = *this;
  s.r.diffuse = Spectrum(0);
  return s;
}

float SurfaceBsdf::sharpProbability(float cosO) const {
  float ps, pt;
  r.lobeProbs(transmission, cosO, &ps, &pt);
  return ps + pt;
}

Spectrum SurfaceBsdf::albedoApprox(float cosO) const {
  return r.albedoApprox(cosO) + r.transmittance(transmission, cosO);
}

Spectrum ReflectionBsdf::specularFresnel(float c) const {
  return complementFresnel ? transmittance(specular, c) : schlick(specular, f90, c);
}

void ReflectionBsdf::fresnelRange(float* f0, float* f90v) const {
  // Schlick is linear in (1 - c)^5 between its end points; the complement T (1 - F) is Schlick's
  // with (T (1 - F0), T (1 - F90)), per channel at most the largest channel's.
  if (complementFresnel) {
    float t = maxComponent(specular);
    *f0 = t * (1.0f - f0Diffuse);
    *f90v = t * (1.0f - f90Diffuse);
  } else {
    *f0 = maxComponent(specular);
    *f90v = f90;
  }
}

bool ReflectionBsdf::hasNonDelta() const {
  switch (model) {
    case BsdfModel::Diffuse:
      return !vslcuts::isBlack(diffuse);
    case BsdfModel::Ward:
      return true;
    case BsdfModel::MetalRough:
      return alphaX > 0 || !vslcuts::isBlack(diffuse);
  }
  return false;
}

bool ReflectionBsdf::isBlack() const {
  return vslcuts::isBlack(diffuse) && vslcuts::isBlack(specular) &&
         (model != BsdfModel::MetalRough || f90 == 0 || complementFresnel);
}

Spectrum ReflectionBsdf::diffuseLayer(float cosO, float cosI) const {
  if (model != BsdfModel::MetalRough) return diffuse * kInvPi;
  // Reciprocal coupling: what enters through the specular interface and what leaves it.
  float tI = 1.0f - schlick(f0Diffuse, f90Diffuse, cosI);
  float tO = 1.0f - schlick(f0Diffuse, f90Diffuse, cosO);
  return diffuse * (kInvPi * tI * tO);
}

void ReflectionBsdf::lobeProbs(const Spectrum& T, float cosO, float* ps, float* pt) const {
  *ps = *pt = 0;
  bool transmits = !vslcuts::isBlack(T);
  if (model == BsdfModel::Diffuse && !transmits) return;
  float ws, wd, wt = 0;
  if (model == BsdfModel::Ward) {
    ws = luminance(specular);
    wd = luminance(diffuse);
  } else {
    ws = model == BsdfModel::Diffuse ? 0.0f : luminance(specularFresnel(cosO));
    float tO = 1.0f - schlick(f0Diffuse, f90Diffuse, cosO);
    wd = luminance(diffuse) * tO;
    if (transmits) wt = luminance(T) * tO;
  }
  float sum = ws + wd + wt;
  if (!(sum > 0)) {
    *ps = 0.5f;
    return;
  }
  *ps = ws / sum;
  *pt = wt / sum;
}

// The specular lobe's value (f) and density (p) at (wo, wi), either may be null: one half
// vector and one D for both (evalPdf), or each alone.
void ReflectionBsdf::specularTerms(const Vec3& wo, const Vec3& wi, Spectrum* f, float* p) const {
  if (f) *f = Spectrum(0);
  if (p) *p = 0;
  Vec3 h = wo + wi;
  float hl = glm::length(h);
  if (hl == 0) return;
  h /= hl;
  float oh = glm::dot(wo, h);
  if (model == BsdfModel::Ward) {
    // GMD 2010: rho_s/(pi ax ay) * (H.H)/(H.n)^4 * exp(-tan^2..) with the unnormalised
    // H = wi + wo; (H.H)/(H.n)^4 = 1 / (4 (wo.h)^2 h_z^4) for the unit h.
    if (f && h.z > 0 && oh > 0) {
      float e = std::exp(-wardExponent(h, alphaX, alphaY));
      *f = specular * (e / (kPi * alphaX * alphaY * 4.0f * oh * oh * sqr(sqr(h.z))));
    }
    if (p && oh > 0) *p = wardHalfPdf(h, alphaX, alphaY) / (4.0f * oh);
    return;
  }
  if (alphaX == 0) return;  // delta lobe: no density
  GgxDistribution ggx{alphaX, alphaY};
  float d = ggx.D(h);
  if (f && d != 0) *f = specularFresnel(std::max(0.0f, oh)) * (d * ggx.G2(wo, wi) / (4.0f * wo.z * wi.z));
  // Visible-normal density times the reflection Jacobian 1/(4 wo.h): G1(wo) D / (4 wo.z).
  if (p && oh > 0) *p = ggx.G1(wo) * d / (4.0f * wo.z);
}

Spectrum ReflectionBsdf::evalSpecular(const Vec3& wo, const Vec3& wi) const {
  Spectrum f;
  specularTerms(wo, wi, &f, nullptr);
  return f;
}

float ReflectionBsdf::pdfSpecular(const Vec3& wo, const Vec3& wi) const {
  float p;
  specularTerms(wo, wi, nullptr, &p);
  return p;
}

Spectrum ReflectionBsdf::evalWith(const Spectrum& T, const Vec3& wo, const Vec3& wi) const {
  if (wo.z <= 0) return Spectrum(0);
  if (wi.z <= 0) {
    // Thin-walled transmission: the specular lobe's shape about the mirrored direction, with the
    // complementary Fresnel T (1 - F).
    if (wi.z == 0 || vslcuts::isBlack(T) || alphaX == 0) return Spectrum(0);
    return mirroredTransmission(T).evalSpecular(wo, flipZ(wi));
  }
  Spectrum f = diffuseLayer(wo.z, wi.z);
  if (model != BsdfModel::Diffuse) f += evalSpecular(wo, wi);
  return f;
}

float ReflectionBsdf::pdfWith(const Spectrum& T, const Vec3& wo, const Vec3& wi) const {
  if (wo.z <= 0 || wi.z == 0) return 0;
  float ps, pt;
  lobeProbs(T, wo.z, &ps, &pt);
  if (wi.z < 0) return pt > 0 ? pt * pdfSpecular(wo, flipZ(wi)) : 0.0f;
  float p = (1.0f - ps - pt) * cosineHemispherePdf(wi.z);
  if (ps > 0) p += ps * pdfSpecular(wo, wi);
  return p;
}

bool ReflectionBsdf::lobeDirection(bool spec, const Vec3& wo, const Vec2& u, Vec3* wi) const {
  if (!spec) {
    *wi = sampleCosineHemisphere(u);
    return wi->z != 0;
  }
  Vec3 h;
  if (model == BsdfModel::Ward) {
    float phi = std::atan2(alphaY * std::sin(2 * kPi * u.y), alphaX * std::cos(2 * kPi * u.y));
    float c = std::cos(phi), sn = std::sin(phi);
    float t2 = -std::log(1.0f - u.x) / (sqr(c / alphaX) + sqr(sn / alphaY));
    // sin from tan, not from 1 - cos^2: that cancels catastrophically for sharp lobes.
    float cosH = 1.0f / std::sqrt(1.0f + t2);
    float sinH = std::sqrt(t2) * cosH;
    h = Vec3(sinH * c, sinH * sn, cosH);
  } else {
    h = GgxDistribution{alphaX, alphaY}.sampleVisibleNormal(wo, u);
  }
  *wi = reflect(wo, h);
  return wi->z > 0;
}

bool ReflectionBsdf::sampleDirection(const Vec3& wo, float uc, const Vec2& u, Vec3* wi) const {
  if (wo.z <= 0) return false;
  float ps, pt;
  lobeProbs(Spectrum(0), wo.z, &ps, &pt);
  bool spec = uc < ps;
  if (spec && model != BsdfModel::Ward && alphaX == 0) return false;  // the delta lobe
  return lobeDirection(spec, wo, u, wi);
}

float ReflectionBsdf::pdfBoundInCone(const Vec3& wo, const Vec3& a, float cosTheta, float sinTheta) const {
  if (wo.z <= 0) return 0.0f;
  float ps, pt;
  lobeProbs(Spectrum(0), wo.z, &ps, &pt);
  // Cosine lobe: cos_i / pi, at most cos(max(0, angle(a, n) - theta)) / pi.
  float cosN = a.z >= cosTheta ? 1.0f : std::max(0.0f, a.z * cosTheta + safeSqrt(1 - a.z * a.z) * sinTheta);
  float p = (1.0f - ps) * cosN * kInvPi;
  if (ps <= 0 || model == BsdfModel::Diffuse) return p;
  if (model == BsdfModel::Ward) return kInf;
  if (alphaX == 0) return p;  // the delta lobe is never sampled by sampleDirection
  const float aMax = std::max(alphaX, alphaY);
  if (aMax > 1) return kInf;  // D no longer falls with theta_h: no bound derived
  // Visible normals: p(wi) = G1(wo) D(h) / (4 cos_o). Reflecting about h instead of n moves the
  // mirror direction m by at most 2 angle(h, n), so theta_h >= delta / 2 with delta the angle
  // from m to the cone (angle(a, m) - theta), and D(h) <= 1 / (pi ax ay (cos^2 + sin^2 / a^2)^2)
  // with the larger alpha (bounds.h, glossyBound).
  Vec3 m(-wo.x, -wo.y, wo.z);
  float cA = glm::dot(a, m), sA = glm::length(glm::cross(a, m));
  float cD = cA * cosTheta + sA * sinTheta, sD = sA * cosTheta - cA * sinTheta;
  float pShape = 1.0f;
  // delta > 0 exactly when sin(A - theta) > 0 (A in [0, pi], theta in [0, pi / 2]): decided by
  // the sine, which float resolves where both cosines round to 1.
  if (sD > 0) {
    // cos^2 and sin^2 of delta / 2 (delta in (0, pi]); sin^2 = s^2 / (2 (1 + c)) has no
    // cancellation at small delta, where sharp lobes need it ((1 - c) / 2 does past pi / 2).
    float c2 = 0.5f * (1 + cD), s2 = cD >= 0 ? sD * sD / (2 * (1 + cD)) : 0.5f * (1 - cD);
    pShape = c2 + s2 / sqr(aMax);
  }
  GgxDistribution ggx{alphaX, alphaY};
  return p + ps * ggx.G1(wo) / (kPi * alphaX * alphaY * sqr(pShape) * 4.0f * wo.z);
}

Spectrum ReflectionBsdf::evalPdf(const Vec3& wo, const Vec3& wi, float* pdf) const {
  // evalWith and pdfWith with T = 0, sharing the half vector, D and the lobe probabilities.
  *pdf = 0;
  if (wo.z <= 0 || wi.z <= 0) return Spectrum(0);
  float ps, pt;
  lobeProbs(Spectrum(0), wo.z, &ps, &pt);
  Spectrum f = diffuseLayer(wo.z, wi.z);
  float p = (1.0f - ps - pt) * cosineHemispherePdf(wi.z);
  if (model != BsdfModel::Diffuse) {
    Spectrum fs;
    float psp;
    specularTerms(wo, wi, &fs, &psp);
    f += fs;
    if (ps > 0) p += ps * psp;
  }
  *pdf = p;
  return f;
}

bool ReflectionBsdf::sampleWith(const Spectrum& T, const Vec3& wo, float uc, const Vec2& u, BsdfSample* s) const {
  if (wo.z <= 0) return false;
  float ps, pt;
  lobeProbs(T, wo.z, &ps, &pt);
  bool spec = uc < ps, trans = !spec && uc < ps + pt;
  if ((spec || trans) && model != BsdfModel::Ward && alphaX == 0) {
    s->delta = true;
    if (spec) {
      s->wi = Vec3(-wo.x, -wo.y, wo.z);
      s->pdf = ps;
      s->weight = specularFresnel(wo.z) / ps;
    } else {
      s->wi = -wo;  // a thin wall does not bend the ray
      s->pdf = pt;
      s->weight = transmittance(T, wo.z) / pt;
    }
    return true;
  }
  Vec3 wi;
  if (!lobeDirection(spec || trans, wo, u, &wi)) return false;
  if (trans) wi = flipZ(wi);
  // With a delta lobe present, the density of this non-delta sample excludes the delta part:
  // pdf() already weights the continuous lobes by their selection probabilities.
  float p = pdfWith(T, wo, wi);
  if (!(p > 0)) return false;
  s->wi = wi;
  s->pdf = p;
  s->delta = false;
  s->weight = evalWith(T, wo, wi) * (std::abs(wi.z) / p);
  return true;
}

Spectrum ReflectionBsdf::albedoApprox(float cosO) const {
  switch (model) {
    case BsdfModel::Diffuse:
      return diffuse;
    case BsdfModel::Ward:
      return diffuse + specular;
    case BsdfModel::MetalRough: {
      float tO = 1.0f - schlick(f0Diffuse, f90Diffuse, cosO);
      return diffuse * tO + specularFresnel(cosO);
    }
  }
  return Spectrum(0);
}

}  // namespace vslcuts
