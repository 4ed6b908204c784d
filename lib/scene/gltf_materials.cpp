// glTF materials and textures: images to Scene textures, texture slots, material factors and extensions.
#include <cstring>

#include "core/color.h"
#include "scene/gltf_loader_internal.h"

namespace vslcuts::gltf {

int Loader::loadTexture(int t, bool srgb, const std::string& slot) {
  if (t < 0) return -1;
  if (t >= int(m_.textures.size())) fail(slot + ": texture " + std::to_string(t) + " does not exist");
  int key = t * 2 + (srgb ? 1 : 0);
  auto it = textureIndex_.find(key);
  if (it != textureIndex_.end()) return it->second;
  const tg::Texture& tex = m_.textures[t];
  if (tex.source < 0 || tex.source >= int(m_.images.size())) {
    warnOnce(slot + ": texture " + std::to_string(t) +
             " has no image this renderer can decode (KTX2/basisu are not supported); ignored");
    return -1;
  }
  const tg::Image& img = m_.images[tex.source];
  if (img.width <= 0 || img.height <= 0 || img.image.empty()) {
    warnOnce(slot + ": image " + std::to_string(tex.source) + " could not be decoded; ignored");
    return -1;
  }
  Texture out;
  // An image already converted for this colour space (by another glTF texture, e.g. with
  // another sampler) is shared.
  int imageKey = tex.source * 2 + (srgb ? 1 : 0);
  auto decoded = imageTexture_.find(imageKey);
  if (decoded != imageTexture_.end()) {
    out.shareTexels(scene_->textures[size_t(decoded->second)]);
  } else {
    int nc = img.component;
    size_t bytes = size_t(img.bits / 8);
    if (nc < 1 || nc > 4 || (bytes != 1 && bytes != 2 && bytes != 4)) fail(slot + ": unsupported image format");
    size_t n = size_t(img.width) * img.height;
    if (n * nc * bytes > img.image.size()) fail(slot + ": image data truncated");
    if (bytes == 1) {
      // 8-bit stays 8-bit: grey to RGB, missing alpha opaque; decoded at lookup.
      std::vector<uint8_t> px(4 * n);
      for (size_t i = 0; i < n; ++i) {
        const unsigned char* p = &img.image[i * nc];
        uint8_t r = p[0], g = nc >= 3 ? p[1] : p[0], b = nc >= 3 ? p[2] : p[0];
        uint8_t a = nc == 4 ? p[3] : nc == 2 ? p[1] : 255;
        px[4 * i] = r, px[4 * i + 1] = g, px[4 * i + 2] = b, px[4 * i + 3] = a;
      }
      out.set8(img.width, img.height, std::move(px), srgb);
    } else {
      std::vector<Vec4> texels(n);
      for (size_t i = 0; i < n; ++i) {
        Vec4 v(0, 0, 0, 1);
        for (int c = 0; c < nc; ++c) {
          const unsigned char* p = &img.image[(i * nc + c) * bytes];
          float x = bytes == 2 ? (p[0] | (p[1] << 8)) / 65535.0f : [&] {
            float f;
            std::memcpy(&f, p, 4);
            return f;
          }();
          v[c] = (srgb && c < 3) ? srgbToLinear(x) : x;
        }
        if (nc == 1) v = Vec4(v.x, v.x, v.x, 1);
        if (nc == 2) v = Vec4(v.x, v.x, v.x, v.y);
        texels[i] = v;
      }
      out.setFloat(img.width, img.height, std::move(texels));
    }
  }
  if (tex.sampler >= 0 && tex.sampler < int(m_.samplers.size())) {
    const tg::Sampler& s = m_.samplers[tex.sampler];
    auto wrap = [](int w) {
      return w == TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE     ? Wrap::Clamp
             : w == TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT ? Wrap::Mirror
                                                          : Wrap::Repeat;
    };
    out.wrapS = wrap(s.wrapS);
    out.wrapT = wrap(s.wrapT);
    out.nearest = s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
  }
  int idx = int(scene_->textures.size());
  scene_->textures.push_back(std::move(out));
  textureIndex_[key] = idx;
  imageTexture_.emplace(imageKey, idx);
  return idx;
}

template <class Info>
TextureRef Loader::loadTextureRef(const Info& info, bool srgb, const std::string& slot) {
  TextureRef r;
  r.index = loadTexture(info.index, srgb, slot);
  if (r.index < 0) return r;
  int texCoord = info.texCoord;
  auto ext = info.extensions.find("KHR_texture_transform");
  if (ext != info.extensions.end()) {
    const tg::Value& v = ext->second;
    auto vec2 = [&](const char* key, Vec2 def) {
      if (!v.Has(key) || !v.Get(key).IsArray() || v.Get(key).ArrayLen() < 2) return def;
      return Vec2(float(v.Get(key).Get(0).GetNumberAsDouble()), float(v.Get(key).Get(1).GetNumberAsDouble()));
    };
    Vec2 offset = vec2("offset", Vec2(0)), scale = vec2("scale", Vec2(1));
    float rotation =
        v.Has("rotation") && v.Get("rotation").IsNumber() ? float(v.Get("rotation").GetNumberAsDouble()) : 0.0f;
    if (!std::isfinite(offset.x) || !std::isfinite(offset.y) || !std::isfinite(scale.x) || !std::isfinite(scale.y) ||
        !std::isfinite(rotation))
      fail(slot + ": non-finite KHR_texture_transform");
    r.setTransform(offset, rotation, scale);
    if (v.Has("texCoord") && v.Get("texCoord").IsInt()) texCoord = v.Get("texCoord").GetNumberAsInt();
  }
  if (texCoord < 0 || texCoord > 1) {
    warnOnce(slot + ": texCoord " + std::to_string(texCoord) +
             " is not supported (TEXCOORD_0 and _1 are); TEXCOORD_0 used");
    texCoord = 0;
  }
  r.texCoord = texCoord;
  usesTexCoord1_ = usesTexCoord1_ || texCoord == 1;
  return r;
}

namespace {

// A textureInfo object inside an extension (tinygltf parses only the core slots).
tg::TextureInfo textureInfoOf(const tg::Value& v) {
  tg::TextureInfo t;
  if (!v.IsObject()) return t;
  if (v.Has("index") && v.Get("index").IsInt()) t.index = v.Get("index").GetNumberAsInt();
  if (v.Has("texCoord") && v.Get("texCoord").IsInt()) t.texCoord = v.Get("texCoord").GetNumberAsInt();
  if (v.Has("extensions") && v.Get("extensions").IsObject()) {
    const tg::Value& e = v.Get("extensions");
    for (const std::string& k : e.Keys()) t.extensions[k] = e.Get(k);
  }
  return t;
}

double numberOr(const tg::Value& v, const char* key, double def) {
  if (!v.IsObject() || !v.Has(key)) return def;
  const tg::Value& x = v.Get(key);
  return x.IsNumber() ? x.GetNumberAsDouble() : def;
}

Spectrum vec3Or(const tg::Value& v, const char* key, Spectrum def) {
  if (!v.IsObject() || !v.Has(key)) return def;
  const tg::Value& x = v.Get(key);
  if (!x.IsArray() || x.ArrayLen() < 3) return def;
  for (int i = 0; i < 3; ++i) def[i] = float(x.Get(i).GetNumberAsDouble());
  return def;
}

}  // namespace

void Loader::loadMaterials() {
  for (size_t mi = 0; mi < m_.materials.size(); ++mi) {
    const tg::Material& gm = m_.materials[mi];
    std::string label = "material " + std::to_string(mi) + (gm.name.empty() ? "" : " '" + gm.name + "'");
    Material m;
    m.name = gm.name;
    const auto& pbr = gm.pbrMetallicRoughness;
    if (pbr.baseColorFactor.size() >= 3)
      m.baseColor = Spectrum(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]);
    m.metallic = float(pbr.metallicFactor);
    m.roughness = float(pbr.roughnessFactor);
    m.baseColorTex = loadTextureRef(pbr.baseColorTexture, true, label + " baseColorTexture");
    m.metallicRoughnessTex = loadTextureRef(pbr.metallicRoughnessTexture, false, label + " metallicRoughnessTexture");
    m.normalTex = loadTextureRef(gm.normalTexture, false, label + " normalTexture");
    m.normalScale = float(gm.normalTexture.scale);
    if (gm.emissiveFactor.size() >= 3)
      m.emission = Spectrum(gm.emissiveFactor[0], gm.emissiveFactor[1], gm.emissiveFactor[2]);
    m.emissiveTex = loadTextureRef(gm.emissiveTexture, true, label + " emissiveTexture");
    m.doubleSided = gm.doubleSided;
    if (pbr.baseColorFactor.size() >= 4) m.baseAlpha = float(pbr.baseColorFactor[3]);
    if (gm.alphaMode == "MASK") {
      m.alphaMode = Material::Alpha::Mask;
      m.alphaCutoff = float(gm.alphaCutoff);
      if (!std::isfinite(m.alphaCutoff)) fail(label + ": non-finite alphaCutoff");
    } else if (gm.alphaMode == "BLEND") {
      m.alphaMode = Material::Alpha::Blend;
    } else if (!gm.alphaMode.empty() && gm.alphaMode != "OPAQUE") {
      warnOnce(label + ": alphaMode " + gm.alphaMode + " is unknown; rendered opaque");
    }
    if (gm.occlusionTexture.index >= 0)
      warnOnce(label + ": occlusionTexture ignored (a global illumination renderer computes occlusion)");

    for (const auto& [ext, val] : gm.extensions) {
      if (ext == "KHR_materials_emissive_strength") {
        m.emission *= float(numberOr(val, "emissiveStrength", 1.0));
      } else if (ext == "KHR_materials_ior") {
        m.ior = float(numberOr(val, "ior", 1.5));
        if (!(m.ior >= 1.0f) || !std::isfinite(m.ior)) fail(label + ": KHR_materials_ior ior must be >= 1");
      } else if (ext == "KHR_materials_specular") {
        m.specularFactor = float(numberOr(val, "specularFactor", 1.0));
        m.specularColor = vec3Or(val, "specularColorFactor", Spectrum(1));
        if (val.Has("specularTexture") || val.Has("specularColorTexture"))
          warnOnce(label + ": KHR_materials_specular textures are not supported; factors used");
      } else if (ext == "KHR_materials_anisotropy") {
        m.anisotropyStrength = clampf(float(numberOr(val, "anisotropyStrength", 0.0)), 0, 1);
        m.anisotropyRotation = float(numberOr(val, "anisotropyRotation", 0.0));
        if (val.Has("anisotropyTexture")) warnOnce(label + ": anisotropyTexture is not supported; factors used");
      } else if (ext == "KHR_materials_transmission") {
        m.transmission = float(numberOr(val, "transmissionFactor", 0.0));
        if (!(m.transmission >= 0.0f && m.transmission <= 1.0f))
          fail(label + ": KHR_materials_transmission transmissionFactor must be in [0, 1]");
        if (val.Has("transmissionTexture"))
          m.transmissionTex =
              loadTextureRef(textureInfoOf(val.Get("transmissionTexture")), false, label + " transmissionTexture");
      } else if (ext == "KHR_materials_volume") {
        // Read as a thin wall: no refraction inside, the attenuation of one normal crossing.
        float thickness = float(numberOr(val, "thicknessFactor", 0.0));
        float dist = float(numberOr(val, "attenuationDistance", kInf));
        Spectrum color = vec3Or(val, "attenuationColor", Spectrum(1));
        if (!(thickness >= 0) || !(dist > 0) || !isFinite(color) || std::min({color.x, color.y, color.z}) < 0 ||
            !std::isfinite(thickness))
          fail(label +
               ": KHR_materials_volume needs thicknessFactor >= 0, attenuationDistance > 0 and a "
               "non-negative finite attenuationColor");
        if (thickness > 0 && std::isfinite(dist))
          m.volumeTint = glm::pow(glm::min(color, Spectrum(1)), Spectrum(thickness / dist));
        if (thickness > 0)
          warnOnce(label +
                   ": KHR_materials_volume is rendered thin-walled (no refraction; attenuation of "
                   "one crossing at normal incidence)");
        if (val.Has("thicknessTexture")) warnOnce(label + ": thicknessTexture is not supported; factor used");
      } else {
        warnOnce(label + ": material extension " + ext + " is not supported; ignored");
      }
    }
    if (gm.extras.IsObject() && gm.extras.Has("vslcuts")) {
      const tg::Value& x = gm.extras.Get("vslcuts");
      std::string model = x.Has("model") && x.Get("model").IsString() ? x.Get("model").Get<std::string>() : "";
      if (model == "ward") {
        m.kind = Material::Kind::Ward;
        m.wardRhoD = vec3Or(x, "rho_d", Spectrum(0));
        m.wardRhoS = vec3Or(x, "rho_s", Spectrum(0.5f));
        m.wardAlphaX = float(numberOr(x, "alpha_x", 0.1));
        m.wardAlphaY = float(numberOr(x, "alpha_y", m.wardAlphaX));
        if (!(m.wardAlphaX > 0) || !(m.wardAlphaY > 0))
          fail(label + ": extras.vslcuts ward alpha_x and alpha_y must be > 0");
        if (maxComponent(m.wardRhoD + m.wardRhoS) > 1.0f)
          warnOnce(label + ": ward rho_d + rho_s exceeds 1 (not energy conserving)");
      } else if (!model.empty()) {
        fail(label + ": extras.vslcuts.model '" + model + "' is unknown (known: ward)");
      }
    }
    if (m.alphaMode == Material::Alpha::Blend && m.isEmissive()) {
      // Stochastic coverage of an emitter would need the coverage in light sampling too.
      m.alphaMode = Material::Alpha::Opaque;
      warnOnce(label + ": alphaMode BLEND on an emissive material is rendered opaque");
    }
    if (!isFinite(m.baseColor) || !isFinite(m.emission) || !std::isfinite(m.roughness) || !std::isfinite(m.metallic) ||
        !std::isfinite(m.baseAlpha) || !std::isfinite(m.specularFactor) || !isFinite(m.specularColor) ||
        !std::isfinite(m.anisotropyStrength) || !std::isfinite(m.anisotropyRotation) || !isFinite(m.wardRhoD) ||
        !isFinite(m.wardRhoS) || !std::isfinite(m.wardAlphaX) || !std::isfinite(m.wardAlphaY) ||
        !std::isfinite(m.normalScale))
      fail(label + ": non-finite material factor (a value overflows a float or is NaN/Inf)");
    scene_->materials.push_back(m);
  }
  // Default material for primitives without one (glTF: white, metallic 1, roughness 1 would be
  // a dark metal; most tools expect a neutral diffuse, so use that and say so).
  Material def;
  def.name = "(default)";
  def.metallic = 0;
  def.baseColor = Spectrum(0.8f);
  scene_->materials.push_back(def);
}

}  // namespace vslcuts::gltf
