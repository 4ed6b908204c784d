#include "material/material.h"

namespace vslcuts {

void roughnessAlphas(const Material& m, float roughness, float* alphaX, float* alphaY) {
  float alpha = roughness * roughness;
  float ax = alpha;
  // KHR_materials_anisotropy: alpha_t = mix(alpha, 1, s^2) along the (rotated) tangent.
  if (m.anisotropyStrength > 0) ax = glm::mix(alpha, 1.0f, sqr(m.anisotropyStrength));
  *alphaX = ax;
  *alphaY = alpha;
}

SurfaceBsdf evalMaterial(const Material& m, const std::vector<Texture>& textures, const TexCoords& uv,
                         float* anisotropyRotation) {
  if (anisotropyRotation) *anisotropyRotation = 0;
  if (m.kind == Material::Kind::Ward)
    return SurfaceBsdf(ReflectionBsdf::ward(m.wardRhoD, m.wardRhoS, m.wardAlphaX, m.wardAlphaY));

  Spectrum base = m.baseColor;
  if (m.baseColorTex.valid()) base *= Spectrum(textures[m.baseColorTex.index].sample(m.baseColorTex.uv(uv)));
  float metallic = m.metallic, roughness = m.roughness;
  if (m.metallicRoughnessTex.valid()) {
    Vec4 t = textures[m.metallicRoughnessTex.index].sample(
        m.metallicRoughnessTex.uv(uv));  // glTF: G = roughness, B = metallic
    roughness *= t.y;
    metallic *= t.z;
  }
  float ax, ay;
  roughnessAlphas(m, clampf(roughness, 0, 1), &ax, &ay);
  if (m.anisotropyStrength > 0 && anisotropyRotation) *anisotropyRotation = m.anisotropyRotation;
  // Dielectric F0 from the ior (KHR_materials_ior) scaled by KHR_materials_specular. ior = 1 has
  // no interface at all: F0 = F90 = 0, so the specular layer is off and the diffuse is Lambert.
  float f0 = sqr((m.ior - 1.0f) / (m.ior + 1.0f));
  Spectrum dielF0 = glm::min(Spectrum(f0) * m.specularColor, Spectrum(1)) * m.specularFactor;
  float dielF90 = f0 > 0 ? m.specularFactor : 0.0f;
  float transmission = m.transmission;
  if (transmission > 0 && m.transmissionTex.valid())
    transmission *= textures[m.transmissionTex.index].sample(m.transmissionTex.uv(uv)).x;
  SurfaceBsdf b = SurfaceBsdf::gltf(base, metallic, ax, ay, dielF0, dielF90, transmission);
  b.transmission *= m.volumeTint;
  return b;
}

float evalAlpha(const Material& m, const std::vector<Texture>& textures, const TexCoords& uv) {
  float a = m.baseAlpha;
  if (m.baseColorTex.valid()) a *= textures[m.baseColorTex.index].sample(m.baseColorTex.uv(uv)).w;
  return a;
}

Spectrum evalEmission(const Material& m, const std::vector<Texture>& textures, const TexCoords& uv) {
  if (m.alphaMode == Material::Alpha::Mask && evalAlpha(m, textures, uv) < m.alphaCutoff) return Spectrum(0);
  Spectrum e = m.emission;
  if (m.emissiveTex.valid()) e *= Spectrum(textures[m.emissiveTex.index].sample(m.emissiveTex.uv(uv)));
  return e;
}

}  // namespace vslcuts
