// Scene materials as loaded from glTF (factors and texture references) and their evaluation into
// a ReflectionBsdf at a surface point.
#pragma once

#include <string>
#include <vector>

#include "material/bsdf.h"
#include "material/texture.h"

namespace vslcuts {

struct Material {
  enum class Kind : uint8_t { Gltf, Ward };
  std::string name;
  Kind kind = Kind::Gltf;
  // pbrMetallicRoughness
  Spectrum baseColor{1};
  TextureRef baseColorTex;
  float metallic = 1, roughness = 1;
  TextureRef metallicRoughnessTex;
  TextureRef normalTex;
  float normalScale = 1;
  // Emission: emissiveFactor * KHR_materials_emissive_strength, radiance in W/(m^2 sr).
  Spectrum emission{0};
  TextureRef emissiveTex;
  // KHR_materials_ior / KHR_materials_specular
  float ior = 1.5f;
  float specularFactor = 1;
  Spectrum specularColor{1};
  // KHR_materials_transmission (thin-walled; the factor times the texture's R channel) and the
  // attenuation of KHR_materials_volume at normal incidence through its thickness,
  // attenuationColor^(thickness / attenuationDistance), folded into the transmission tint.
  float transmission = 0;
  TextureRef transmissionTex;
  Spectrum volumeTint{1};
  // KHR_materials_anisotropy
  float anisotropyStrength = 0, anisotropyRotation = 0;
  // extras.vslcuts ward model
  Spectrum wardRhoD{0}, wardRhoS{0};
  float wardAlphaX = 0.1f, wardAlphaY = 0.1f;
  bool doubleSided = false;
  // glTF alphaMode: MASK cuts out where alpha < alphaCutoff; BLEND is stochastic coverage (a hit
  // is kept with probability alpha); alpha = baseColorFactor.a x the base colour texture's alpha.
  enum class Alpha : uint8_t { Opaque, Mask, Blend };
  Alpha alphaMode = Alpha::Opaque;
  float alphaCutoff = 0.5f;
  float baseAlpha = 1;

  bool isEmissive() const { return maxComponent(emission) > 0; }
};

// The GGX alphas of a metallic-roughness material at this roughness (evalMaterial clamps it to
// [0, 1] first): alpha = roughness^2 across the tangent (alphaY) and, with
// KHR_materials_anisotropy, mix(alpha, 1, s^2) along it (alphaX).
void roughnessAlphas(const Material& m, float roughness, float* alphaX, float* alphaY);

// Evaluates a material's textures at uv into a SurfaceBsdf. The anisotropy rotation is returned
// as the angle by which the caller rotates the tangent frame.
SurfaceBsdf evalMaterial(const Material& m, const std::vector<Texture>& textures, const TexCoords& uv,
                         float* anisotropyRotation = nullptr);
// Zero where an alpha mask cuts the surface out.
Spectrum evalEmission(const Material& m, const std::vector<Texture>& textures, const TexCoords& uv);
float evalAlpha(const Material& m, const std::vector<Texture>& textures, const TexCoords& uv);

}  // namespace vslcuts
