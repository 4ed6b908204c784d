#include "material/bsdf.h"

#include "core/sampling.h"

namespace vslcuts {

namespace {

// Ward half-vector density in solid angle of h (Walter 2005, "Notes on the Ward BRDF"):
// p(h) = exp(-tan^2(theta_h) (cos^2 phi / ax^2 + sin^2 phi / ay^2)) / (pi ax ay cos^3 theta_h).
float wardExponent(const Vec3& h, float ax, float ay) {
  return (sqr(h.x / ax) + sqr(h.y / ay)) / sqr(h.z);
}
float wardHalfPdf(const Vec3& h, float ax, float ay) {
  if (h.z <= 0) return 0;
  return std::exp(-wardExponent(h, ax, ay)) / (kPi * ax * ay * h.z * h.z * h.z);
}

}  // namespace

Bsdf Bsdf::lambert(const Spectrum& rho) {
  Bsdf b;
  b.model = BsdfModel::Diffuse;
  b.diffuse = rho;
  return b;
}

Bsdf Bsdf::ward(const Spectrum& rhoD, const Spectrum& rhoS, float ax, float ay) {
  Bsdf b;
  b.model = BsdfModel::Ward;
  b.diffuse = rhoD;
  b.specular = rhoS;
  b.alphaX = std::max(ax, 1e-4f);
  b.alphaY = std::max(ay, 1e-4f);
  return b;
}

Bsdf Bsdf::metalRough(const Spectrum& base, float metallic, float ax, float ay,
                      const Spectrum& dielectricF0, float dielectricF90) {
  Bsdf b;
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

bool Bsdf::hasNonDelta() const {
  switch (model) {
    case BsdfModel::Diffuse: return !vslcuts::isBlack(diffuse);
    case BsdfModel::Ward: return true;
    case BsdfModel::MetalRough: return alphaX > 0 || !vslcuts::isBlack(diffuse);
  }
  return false;
}

bool Bsdf::isBlack() const {
  return vslcuts::isBlack(diffuse) && vslcuts::isBlack(specular) &&
         (model != BsdfModel::MetalRough || f90 == 0);
}

Spectrum Bsdf::diffuseLayer(float cosO, float cosI) const {
  if (model != BsdfModel::MetalRough) return diffuse * kInvPi;
  // Reciprocal coupling: what enters through the specular interface and what leaves it.
  float tI = 1.0f - schlick(f0Diffuse, f90Diffuse, cosI);
  float tO = 1.0f - schlick(f0Diffuse, f90Diffuse, cosO);
  return diffuse * (kInvPi * tI * tO);
}

float Bsdf::specularSelectProb(float cosO) const {
  float ws, wd;
  if (model == BsdfModel::Diffuse) return 0.0f;
  if (model == BsdfModel::Ward) {
    ws = luminance(specular);
    wd = luminance(diffuse);
  } else {
    ws = luminance(schlick(specular, f90, cosO));
    wd = luminance(diffuse) * (1.0f - schlick(f0Diffuse, f90Diffuse, cosO));
  }
  if (ws + wd <= 0) return 0.5f;
  return ws / (ws + wd);
}

Spectrum Bsdf::evalSpecular(const Vec3& wo, const Vec3& wi) const {
  Vec3 h = wo + wi;
  float hl = glm::length(h);
  if (hl == 0) return Spectrum(0);
  h /= hl;
  if (model == BsdfModel::Ward) {
    // GMD 2010: rho_s/(pi ax ay) * (H.H)/(H.n)^4 * exp(-tan^2..) with the unnormalised
    // H = wi + wo; (H.H)/(H.n)^4 = 1 / (4 (wo.h)^2 h_z^4) for the unit h.
    float oh = glm::dot(wo, h);
    if (h.z <= 0 || oh <= 0) return Spectrum(0);
    float e = std::exp(-wardExponent(h, alphaX, alphaY));
    return specular * (e / (kPi * alphaX * alphaY * 4.0f * oh * oh * sqr(sqr(h.z))));
  }
  if (alphaX == 0) return Spectrum(0);  // delta lobe: no density
  GgxDistribution ggx{alphaX, alphaY};
  float d = ggx.D(h);
  if (d == 0) return Spectrum(0);
  Spectrum f = schlick(specular, f90, std::max(0.0f, glm::dot(wo, h)));
  return f * (d * ggx.G2(wo, wi) / (4.0f * wo.z * wi.z));
}

float Bsdf::pdfSpecular(const Vec3& wo, const Vec3& wi) const {
  Vec3 h = wo + wi;
  float hl = glm::length(h);
  if (hl == 0) return 0;
  h /= hl;
  float oh = glm::dot(wo, h);
  if (oh <= 0) return 0;
  if (model == BsdfModel::Ward) return wardHalfPdf(h, alphaX, alphaY) / (4.0f * oh);
  if (alphaX == 0) return 0;
  GgxDistribution ggx{alphaX, alphaY};
  // Visible-normal density times the reflection Jacobian 1/(4 wo.h).
  return ggx.visibleD(wo, h) / (4.0f * oh);
}

Spectrum Bsdf::eval(const Vec3& wo, const Vec3& wi) const {
  if (wo.z <= 0 || wi.z <= 0) return Spectrum(0);
  Spectrum f = diffuseLayer(wo.z, wi.z);
  if (model != BsdfModel::Diffuse) f += evalSpecular(wo, wi);
  return f;
}

float Bsdf::pdf(const Vec3& wo, const Vec3& wi) const {
  if (wo.z <= 0 || wi.z <= 0) return 0;
  float ps = specularSelectProb(wo.z);
  float p = (1.0f - ps) * cosineHemispherePdf(wi.z);
  if (ps > 0) p += ps * pdfSpecular(wo, wi);
  return p;
}

bool Bsdf::sample(const Vec3& wo, float uc, const Vec2& u, BsdfSample* s) const {
  if (wo.z <= 0) return false;
  float ps = specularSelectProb(wo.z);
  bool spec = uc < ps;
  if (spec && hasDeltaLobe()) {
    s->wi = Vec3(-wo.x, -wo.y, wo.z);
    s->pdf = ps;
    s->delta = true;
    s->weight = schlick(specular, f90, wo.z) / ps;
    return true;
  }
  Vec3 wi;
  if (!spec) {
    wi = sampleCosineHemisphere(u);
  } else {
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
    wi = reflect(wo, h);
  }
  if (wi.z <= 0) return false;
  // With a delta lobe present, the density of this non-delta sample excludes the delta part:
  // pdf() already weights the continuous lobes by their selection probabilities.
  float p = pdf(wo, wi);
  if (!(p > 0)) return false;
  s->wi = wi;
  s->pdf = p;
  s->delta = false;
  s->weight = eval(wo, wi) * (wi.z / p);
  return true;
}

Spectrum Bsdf::albedoApprox(float cosO) const {
  switch (model) {
    case BsdfModel::Diffuse: return diffuse;
    case BsdfModel::Ward: return diffuse + specular;
    case BsdfModel::MetalRough: {
      float tO = 1.0f - schlick(f0Diffuse, f90Diffuse, cosO);
      return diffuse * tO + schlick(specular, f90, cosO);
    }
  }
  return Spectrum(0);
}

}  // namespace vslcuts
