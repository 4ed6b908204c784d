#include "scene/gltf_loader.h"

#include <stb_image.h>
#include <tbb/parallel_for.h>
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>

#include "scene/gltf_schema.h"

#include <limits.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <map>
#include <set>

#include "core/color.h"
#include "core/error.h"

namespace vslcuts {

namespace {

namespace tg = tinygltf;

const std::set<std::string> kSupportedExtensions = {
    "KHR_lights_punctual",         "KHR_materials_emissive_strength", "KHR_materials_ior",
    "KHR_materials_specular",      "KHR_materials_anisotropy",        "KHR_texture_transform",
    "KHR_materials_transmission",  "KHR_materials_volume"};

size_t componentSize(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

int componentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

double readComponent(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      double v = int8_t(*p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

class Loader {
 public:
  Loader(const tg::Model& model, const std::string& file, Log& log, const LoadOptions& options)
      : m_(model), file_(file), log_(log), options_(options) {}

  std::unique_ptr<Scene> build();

 private:
  const tg::Model& m_;
  std::string file_;
  Log& log_;
  LoadOptions options_;
  std::unique_ptr<Scene> scene_;
  std::map<int, int> textureIndex_;  // glTF texture -> Scene texture (per colour space)
  std::map<int, int> imageTexture_;  // glTF image -> the Scene texture holding its texels (per colour space)
  std::set<std::string> warned_;
  size_t nodeInstances_ = 0;  // nodes visited: a DAG of nodes listing children twice grows 2^depth

  [[noreturn]] void fail(const std::string& what) const { throw InputError(file_, what); }
  void warnOnce(const std::string& what) {
    if (warned_.insert(what).second) log_.warn(file_ + ": " + what);
  }

  // Reads accessor `index` as doubles, `comps` per element, checking every byte range.
  std::vector<double> readAccessor(int index, const std::string& what, int* compsOut) const;
  void loadMaterials();
  int loadTexture(int gltfTexture, bool srgb, const std::string& slot);
  // A texture slot (TextureInfo or NormalTextureInfo): the texture, its texCoord and its
  // KHR_texture_transform.
  template <class Info>
  TextureRef loadTextureRef(const Info& info, bool srgb, const std::string& slot);
  bool usesTexCoord1_ = false;
  void loadNode(int node, const glm::dmat4& parent, int depth);
  void loadMesh(int mesh, const glm::dmat4& xf);
  void loadCamera(int camera, const glm::dmat4& xf);
  void loadLight(int light, const glm::dmat4& xf);
};

std::vector<double> Loader::readAccessor(int index, const std::string& what, int* compsOut) const {
  if (index < 0 || index >= int(m_.accessors.size()))
    fail(what + ": accessor " + std::to_string(index) + " does not exist");
  const tg::Accessor& a = m_.accessors[index];
  std::string name = what + " (accessor " + std::to_string(index) + ")";
  int comps = componentCount(a.type);
  size_t csize = componentSize(a.componentType);
  if (comps == 0 || csize == 0) fail(name + ": unsupported accessor type");
  *compsOut = comps;
  // Bound the allocation below before the exact range checks in readView: every element of a
  // bufferView-backed accessor takes at least one byte of the buffer; one without a bufferView
  // (all zeros, or sparse) gets a fixed limit.
  if (a.bufferView >= 0 && a.bufferView < int(m_.bufferViews.size())) {
    int bi = m_.bufferViews[a.bufferView].buffer;
    if (bi >= 0 && bi < int(m_.buffers.size()) && a.count > m_.buffers[bi].data.size())
      fail(name + ": accessor out of range (count " + std::to_string(a.count) + " but buffer " +
           std::to_string(bi) + " has only " + std::to_string(m_.buffers[bi].data.size()) + " bytes)");
  } else if (a.bufferView < 0 && a.count > (size_t(1) << 26) / size_t(comps)) {
    fail(name + ": count " + std::to_string(a.count) + " is too large for an accessor without a bufferView");
  }
  // The exact range of the accessor in its bufferView, before anything is allocated for it (a
  // MAT4 accessor takes 128 bytes of doubles per element).
  if (a.bufferView >= 0 && a.bufferView < int(m_.bufferViews.size()) && a.count > 0) {
    const tg::BufferView& v = m_.bufferViews[a.bufferView];
    size_t elem = size_t(comps) * csize, stride = v.byteStride ? v.byteStride : elem;
    size_t span = a.count - 1 > SIZE_MAX / std::max<size_t>(stride, 1) ? SIZE_MAX : (a.count - 1) * stride;
    size_t need = span > SIZE_MAX - a.byteOffset - elem ? SIZE_MAX : span + a.byteOffset + elem;
    if (a.byteOffset > SIZE_MAX - elem || need > v.byteLength)
      fail(name + ": accessor out of range (needs " + (need == SIZE_MAX ? std::string("more than 2^64") : std::to_string(need)) +
           " bytes of bufferView " + std::to_string(a.bufferView) + ", which has " + std::to_string(v.byteLength) + ")");
  }
  std::vector<double> out(a.count * size_t(comps), 0.0);
  // Saturating arithmetic for the range checks: offsets near 2^64 must not wrap around.
  auto add = [](size_t x, size_t y) { return x > SIZE_MAX - y ? SIZE_MAX : x + y; };
  auto mul = [](size_t x, size_t y) { return y != 0 && x > SIZE_MAX / y ? SIZE_MAX : x * y; };

  auto readView = [&](int viewIndex, size_t byteOffset, size_t count, int ncomp, int ctype,
                      size_t elemStrideDefault, const std::string& label,
                      const std::function<void(size_t, const unsigned char*)>& sink) {
    if (viewIndex < 0 || viewIndex >= int(m_.bufferViews.size()))
      fail(label + ": bufferView " + std::to_string(viewIndex) + " does not exist");
    const tg::BufferView& v = m_.bufferViews[viewIndex];
    if (v.buffer < 0 || v.buffer >= int(m_.buffers.size()))
      fail(label + ": buffer " + std::to_string(v.buffer) + " does not exist");
    const tg::Buffer& b = m_.buffers[v.buffer];
    if (add(v.byteOffset, v.byteLength) > b.data.size())
      fail(label + ": bufferView " + std::to_string(viewIndex) + " runs past the end of buffer " +
           std::to_string(v.buffer) + " (" + std::to_string(add(v.byteOffset, v.byteLength)) + " > " +
           std::to_string(b.data.size()) + " bytes; truncated or missing buffer?)");
    size_t elem = size_t(ncomp) * componentSize(ctype);
    if (v.byteStride && v.byteStride < elem)
      fail(label + ": bufferView " + std::to_string(viewIndex) + " has byteStride " + std::to_string(v.byteStride) +
           ", smaller than its " + std::to_string(elem) + "-byte elements (they would overlap)");
    size_t stride = v.byteStride ? v.byteStride : elemStrideDefault;
    if (count == 0) return;
    size_t need = add(add(byteOffset, mul(stride, count - 1)), elem);
    if (need > v.byteLength)
      fail(label + ": accessor out of range (needs " + std::to_string(need) +
           " bytes of bufferView " + std::to_string(viewIndex) + ", which has " +
           std::to_string(v.byteLength) + ")");
    const unsigned char* base = b.data.data() + v.byteOffset + byteOffset;
    for (size_t i = 0; i < count; ++i) sink(i, base + i * stride);
  };

  if (a.bufferView >= 0) {
    readView(a.bufferView, a.byteOffset, a.count, comps, a.componentType, size_t(comps) * csize,
             name, [&](size_t i, const unsigned char* p) {
               for (int c = 0; c < comps; ++c)
                 out[i * comps + c] = readComponent(p + c * csize, a.componentType, a.normalized);
             });
  }
  if (a.sparse.isSparse) {
    size_t n = size_t(std::max(a.sparse.count, 0));
    // Checked before anything is allocated: a sparse count cannot exceed the accessor's.
    if (n > a.count)
      fail(name + ": sparse count " + std::to_string(n) + " exceeds the accessor's count " + std::to_string(a.count));
    std::vector<size_t> idx(n);
    int ictype = a.sparse.indices.componentType;
    if (componentSize(ictype) == 0) fail(name + ": bad sparse index type");
    readView(a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset), n, 1, ictype,
             componentSize(ictype), name + " sparse indices", [&](size_t i, const unsigned char* p) {
               idx[i] = size_t(readComponent(p, ictype, false));
             });
    readView(a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset), n, comps,
             a.componentType, size_t(comps) * csize, name + " sparse values",
             [&](size_t i, const unsigned char* p) {
               if (idx[i] >= a.count) fail(name + ": sparse index out of range");
               for (int c = 0; c < comps; ++c)
                 out[idx[i] * comps + c] = readComponent(p + c * csize, a.componentType, a.normalized);
             });
  }
  return out;
}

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
        float x = bytes == 2 ? (p[0] | (p[1] << 8)) / 65535.0f : [&] { float f; std::memcpy(&f, p, 4); return f; }();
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
      return w == TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE ? Wrap::Clamp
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
    float rotation = v.Has("rotation") && v.Get("rotation").IsNumber() ? float(v.Get("rotation").GetNumberAsDouble()) : 0.0f;
    if (!std::isfinite(offset.x) || !std::isfinite(offset.y) || !std::isfinite(scale.x) || !std::isfinite(scale.y) ||
        !std::isfinite(rotation))
      fail(slot + ": non-finite KHR_texture_transform");
    r.setTransform(offset, rotation, scale);
    if (v.Has("texCoord") && v.Get("texCoord").IsInt()) texCoord = v.Get("texCoord").GetNumberAsInt();
  }
  if (texCoord < 0 || texCoord > 1) {
    warnOnce(slot + ": texCoord " + std::to_string(texCoord) + " is not supported (TEXCOORD_0 and _1 are); TEXCOORD_0 used");
    texCoord = 0;
  }
  r.texCoord = texCoord;
  usesTexCoord1_ = usesTexCoord1_ || texCoord == 1;
  return r;
}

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
        if (val.Has("anisotropyTexture"))
          warnOnce(label + ": anisotropyTexture is not supported; factors used");
      } else if (ext == "KHR_materials_transmission") {
        m.transmission = float(numberOr(val, "transmissionFactor", 0.0));
        if (!(m.transmission >= 0.0f && m.transmission <= 1.0f))
          fail(label + ": KHR_materials_transmission transmissionFactor must be in [0, 1]");
        if (val.Has("transmissionTexture"))
          m.transmissionTex = loadTextureRef(textureInfoOf(val.Get("transmissionTexture")), false,
                                             label + " transmissionTexture");
      } else if (ext == "KHR_materials_volume") {
        // Read as a thin wall: no refraction inside, the attenuation of one normal crossing.
        float thickness = float(numberOr(val, "thicknessFactor", 0.0));
        float dist = float(numberOr(val, "attenuationDistance", kInf));
        Spectrum color = vec3Or(val, "attenuationColor", Spectrum(1));
        if (!(thickness >= 0) || !(dist > 0) || !isFinite(color) || std::min({color.x, color.y, color.z}) < 0 ||
            !std::isfinite(thickness))
          fail(label + ": KHR_materials_volume needs thicknessFactor >= 0, attenuationDistance > 0 and a "
                       "non-negative finite attenuationColor");
        if (thickness > 0 && std::isfinite(dist))
          m.volumeTint = glm::pow(glm::min(color, Spectrum(1)), Spectrum(thickness / dist));
        if (thickness > 0)
          warnOnce(label + ": KHR_materials_volume is rendered thin-walled (no refraction; attenuation of "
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
    if (!isFinite(m.baseColor) || !isFinite(m.emission) || !std::isfinite(m.roughness) ||
        !std::isfinite(m.metallic) || !std::isfinite(m.baseAlpha) || !std::isfinite(m.specularFactor) ||
        !isFinite(m.specularColor) || !std::isfinite(m.anisotropyStrength) || !std::isfinite(m.anisotropyRotation) ||
        !isFinite(m.wardRhoD) || !isFinite(m.wardRhoS) || !std::isfinite(m.wardAlphaX) || !std::isfinite(m.wardAlphaY) ||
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

void Loader::loadMesh(int meshIndex, const glm::dmat4& xf) {
  if (meshIndex < 0 || meshIndex >= int(m_.meshes.size()))
    fail("mesh " + std::to_string(meshIndex) + " does not exist");
  const tg::Mesh& mesh = m_.meshes[meshIndex];
  glm::dmat3 nxf = glm::transpose(glm::inverse(glm::dmat3(xf)));
  bool flip = glm::determinant(glm::dmat3(xf)) < 0;
  TriangleMesh& out = scene_->mesh;
  int defaultMaterial = int(scene_->materials.size()) - 1;

  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const tg::Primitive& prim = mesh.primitives[pi];
    std::string label = "mesh " + std::to_string(meshIndex) + " primitive " + std::to_string(pi);
    if (prim.mode != TINYGLTF_MODE_TRIANGLES) {
      static const char* names[] = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP", "TRIANGLES",
                                    "TRIANGLE_STRIP", "TRIANGLE_FAN"};
      std::string mode = prim.mode >= 0 && prim.mode <= 6 ? names[prim.mode] : std::to_string(prim.mode);
      warnOnce("primitive mode " + mode + " is not supported; such primitives are skipped");
      continue;
    }
    if (!prim.targets.empty()) warnOnce("morph targets are not supported; base shape used");
    auto attr = [&](const char* n) {
      auto it = prim.attributes.find(n);
      return it == prim.attributes.end() ? -1 : it->second;
    };
    int posAcc = attr("POSITION");
    if (posAcc < 0) fail(label + ": no POSITION attribute");
    int comps = 0;
    std::vector<double> pos = readAccessor(posAcc, label + " POSITION", &comps);
    if (comps != 3) fail(label + ": POSITION must be VEC3");
    size_t nv = pos.size() / 3;
    std::vector<double> nrm, uv, uv1, tan;
    if (attr("NORMAL") >= 0) {
      nrm = readAccessor(attr("NORMAL"), label + " NORMAL", &comps);
      if (comps != 3 || nrm.size() != pos.size()) fail(label + ": NORMAL must be VEC3 with one per vertex");
    }
    if (attr("TEXCOORD_0") >= 0) {
      uv = readAccessor(attr("TEXCOORD_0"), label + " TEXCOORD_0", &comps);
      if (comps != 2 || uv.size() != nv * 2) fail(label + ": TEXCOORD_0 must be VEC2 with one per vertex");
    }
    if (attr("TEXCOORD_1") >= 0) {
      uv1 = readAccessor(attr("TEXCOORD_1"), label + " TEXCOORD_1", &comps);
      if (comps != 2 || uv1.size() != nv * 2) fail(label + ": TEXCOORD_1 must be VEC2 with one per vertex");
    }
    if (attr("TANGENT") >= 0) {
      tan = readAccessor(attr("TANGENT"), label + " TANGENT", &comps);
      if (comps != 4 || tan.size() != nv * 4) fail(label + ": TANGENT must be VEC4 with one per vertex");
    }
    std::vector<uint32_t> idx;
    if (prim.indices >= 0) {
      std::vector<double> ix = readAccessor(prim.indices, label + " indices", &comps);
      const tg::Accessor& ia = m_.accessors[prim.indices];
      if (comps != 1 || ia.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
        fail(label + ": indices must be unsigned integer scalars");
      idx.reserve(ix.size());
      for (double d : ix) {
        if (d < 0 || d >= double(nv))
          fail(label + ": index " + std::to_string(int64_t(d)) + " out of range (" +
               std::to_string(nv) + " vertices)");
        idx.push_back(uint32_t(d));
      }
    } else {
      idx.resize(nv);
      for (size_t i = 0; i < nv; ++i) idx[i] = uint32_t(i);
    }
    if (idx.size() % 3 != 0) warnOnce(label + ": index count is not a multiple of 3; the rest is ignored");

    int material = prim.material;
    if (material >= int(m_.materials.size())) fail(label + ": material " + std::to_string(material) + " does not exist");
    if (material < 0) material = defaultMaterial;
    bool anisotropic = scene_->materials[material].anisotropyStrength > 0 ||
                       scene_->materials[material].kind == Material::Kind::Ward;
    if (uv1.empty() && usesTexCoord1_) {
      const Material& mm = scene_->materials[material];
      for (const TextureRef* r : {&mm.baseColorTex, &mm.metallicRoughnessTex, &mm.normalTex, &mm.emissiveTex})
        if (r->valid() && r->texCoord == 1)
          warnOnce(label + ": its material reads TEXCOORD_1, which the primitive does not have; (0, 0) used");
    }

    uint32_t base = uint32_t(out.positions.size());
    for (size_t v = 0; v < nv; ++v) {
      glm::dvec4 p = xf * glm::dvec4(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2], 1.0);
      out.positions.push_back(Vec3(p));
      bool hasN = false;
      Vec3 n(0);
      if (!nrm.empty()) {
        glm::dvec3 nn = nxf * glm::dvec3(nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]);
        double l = glm::length(nn);
        if (l > 0 && std::isfinite(l)) {
          n = Vec3(nn / l);
          hasN = true;
        }
      }
      out.normals.push_back(n);
      out.vertexHasNormal.push_back(hasN);
      out.uvs.push_back(uv.empty() ? Vec2(0) : Vec2(uv[2 * v], uv[2 * v + 1]));
      out.uvs1.push_back(uv1.empty() ? Vec2(0) : Vec2(uv1[2 * v], uv1[2 * v + 1]));
      Vec4 t(0);
      if (!tan.empty()) {
        glm::dvec3 tt = glm::dmat3(xf) * glm::dvec3(tan[4 * v], tan[4 * v + 1], tan[4 * v + 2]);
        double l = glm::length(tt);
        if (l > 0 && std::isfinite(l)) t = Vec4(Vec3(tt / l), tan[4 * v + 3] < 0 ? -1.0f : 1.0f);
      }
      out.tangents.push_back(t);
    }
    bool needTangents = tan.empty() && (anisotropic || scene_->materials[material].normalTex.valid());
    if (needTangents && uv.empty())
      warnOnce(label + ": anisotropic or normal-mapped material without TANGENT or TEXCOORD_0; "
               "an arbitrary tangent frame is used");

    size_t firstIndex = out.indices.size();
    for (size_t t = 0; t + 2 < idx.size(); t += 3) {
      uint32_t a = idx[t], b = idx[t + 1], c = idx[t + 2];
      if (flip) std::swap(b, c);
      const Vec3 &pa = out.positions[base + a], &pb = out.positions[base + b], &pc = out.positions[base + c];
      if (!isFinite(pa) || !isFinite(pb) || !isFinite(pc)) {
        ++scene_->stats.skippedNonFinite;
        continue;
      }
      Vec3 e1 = pb - pa, e2 = pc - pa;
      Vec3 cr = glm::cross(e1, e2);
      float area2 = glm::length(cr);
      // Degenerate: zero area relative to its edge lengths (collinear or repeated vertices).
      if (!(area2 > 1e-12f * std::max(glm::dot(e1, e1), glm::dot(e2, e2)))) {
        ++scene_->stats.skippedDegenerate;
        continue;
      }
      out.indices.insert(out.indices.end(), {base + a, base + b, base + c});
      out.triMaterial.push_back(material);
      if (needTangents && !uv.empty()) {
        // Tangent along +u from the triangle's uv parameterisation, accumulated per vertex.
        Vec2 du1 = out.uvs[base + b] - out.uvs[base + a], du2 = out.uvs[base + c] - out.uvs[base + a];
        float det = du1.x * du2.y - du2.x * du1.y;
        if (std::abs(det) > 1e-20f) {
          Vec3 tg = (e1 * du2.y - e2 * du1.y) / det;
          float sign = glm::dot(glm::cross(cr, tg), (e2 * du1.x - e1 * du2.x) / det) < 0 ? -1.f : 1.f;
          for (uint32_t k : {a, b, c}) {
            Vec4& T = out.tangents[base + k];
            T = Vec4(Vec3(T) + tg, sign);
          }
        }
      }
    }
    if (needTangents && !uv.empty())
      for (size_t v = 0; v < nv; ++v) {
        Vec4& T = out.tangents[base + v];
        float l = glm::length(Vec3(T));
        T = l > 0 ? Vec4(Vec3(T) / l, T.w) : Vec4(0);
      }

    // Drop the vertices no kept triangle uses (those of skipped NaN/Inf or degenerate triangles)
    // so that they cannot reach the scene bounds, the default camera framing or Embree.
    std::vector<uint32_t> remap(nv, UINT32_MAX);
    for (size_t i = firstIndex; i < out.indices.size(); ++i) remap[out.indices[i] - base] = 0;
    uint32_t next = base;
    for (size_t v = 0; v < nv; ++v) {
      if (remap[v] == UINT32_MAX) continue;
      remap[v] = next;
      out.positions[next] = out.positions[base + v];
      out.normals[next] = out.normals[base + v];
      out.vertexHasNormal[next] = out.vertexHasNormal[base + v];
      out.uvs[next] = out.uvs[base + v];
      out.uvs1[next] = out.uvs1[base + v];
      out.tangents[next] = out.tangents[base + v];
      ++next;
    }
    out.positions.resize(next);
    out.normals.resize(next);
    out.vertexHasNormal.resize(next);
    out.uvs.resize(next);
    out.uvs1.resize(next);
    out.tangents.resize(next);
    for (size_t i = firstIndex; i < out.indices.size(); ++i) out.indices[i] = remap[out.indices[i] - base];
  }
}

void Loader::loadCamera(int ci, const glm::dmat4& xf) {
  if (scene_->hasCamera) return;  // the first perspective camera in traversal order wins
  if (ci < 0 || ci >= int(m_.cameras.size())) fail("camera " + std::to_string(ci) + " does not exist");
  const tg::Camera& c = m_.cameras[ci];
  if (c.type != "perspective") {
    warnOnce("camera " + std::to_string(ci) + " is " + c.type + "; only perspective cameras are used");
    return;
  }
  if (!(c.perspective.yfov > 0 && c.perspective.yfov < kPi)) fail("camera " + std::to_string(ci) + ": yfov must be in (0, pi)");
  Camera cam;
  cam.yfov = float(c.perspective.yfov);
  cam.aspectRatio = float(c.perspective.aspectRatio);
  // Remove scale from the node transform: a camera is a rigid frame.
  glm::dmat4 m = xf;
  for (int i = 0; i < 3; ++i) {
    glm::dvec3 col(m[i]);
    double l = glm::length(col);
    if (!(l > 0)) fail("camera " + std::to_string(ci) + ": singular node transform");
    m[i] = glm::dvec4(col / l, 0.0);
  }
  cam.cameraToWorld = Mat4(m);
  scene_->camera = cam;
  scene_->hasCamera = true;
}

void Loader::loadLight(int li, const glm::dmat4& xf) {
  if (li < 0 || li >= int(m_.lights.size())) fail("KHR_lights_punctual light " + std::to_string(li) + " does not exist");
  const tg::Light& l = m_.lights[li];
  PunctualLight pl;
  Spectrum color(1);
  if (l.color.size() >= 3) color = Spectrum(l.color[0], l.color[1], l.color[2]);
  pl.intensity = color * float(l.intensity);
  pl.position = Vec3(xf * glm::dvec4(0, 0, 0, 1));
  pl.direction = Vec3(glm::normalize(glm::dvec3(xf * glm::dvec4(0, 0, -1, 0))));
  if (l.type == "point") {
    pl.type = LightType::Point;
  } else if (l.type == "spot") {
    pl.type = LightType::Spot;
    pl.cosInner = float(std::cos(l.spot.innerConeAngle));
    pl.cosOuter = float(std::cos(l.spot.outerConeAngle));
  } else if (l.type == "directional") {
    pl.type = LightType::Directional;
  } else {
    fail("light " + std::to_string(li) + ": unknown type '" + l.type + "'");
  }
  if (l.range > 0) warnOnce("KHR_lights_punctual range is ignored (inverse-square falloff is kept)");
  if (!isFinite(pl.intensity) || !isFinite(pl.position) || !isFinite(pl.direction))
    fail("light " + std::to_string(li) + ": non-finite colour, intensity or transform");
  scene_->lights.punctual.push_back(pl);
}

glm::dmat4 nodeMatrix(const tg::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (n.translation.size() == 3) t[3] = glm::dvec4(n.translation[0], n.translation[1], n.translation[2], 1);
  if (n.rotation.size() == 4) {
    glm::dquat q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);  // glTF: x y z w
    r = glm::mat4_cast(glm::normalize(q));
  }
  if (n.scale.size() == 3) s = glm::scale(glm::dmat4(1.0), glm::dvec3(n.scale[0], n.scale[1], n.scale[2]));
  return t * r * s;
}

void Loader::loadNode(int ni, const glm::dmat4& parent, int depth) {
  if (ni < 0 || ni >= int(m_.nodes.size())) fail("node " + std::to_string(ni) + " does not exist");
  if (depth > 256) fail("node hierarchy deeper than 256 levels (a cycle?)");
  constexpr size_t kMaxNodeInstances = size_t(1) << 20;
  if (++nodeInstances_ > kMaxNodeInstances)
    fail("the node graph expands to more than " + std::to_string(kMaxNodeInstances) +
         " node instances (nodes listed as children of several parents, or twice; refused)");
  const tg::Node& n = m_.nodes[ni];
  glm::dmat4 xf = parent * nodeMatrix(n);
  if (n.skin >= 0) warnOnce("skins are not supported; meshes are rendered in bind pose");
  if (n.mesh >= 0) loadMesh(n.mesh, xf);
  if (n.camera >= 0) loadCamera(n.camera, xf);
  auto it = n.extensions.find("KHR_lights_punctual");
  if (it != n.extensions.end() && it->second.Has("light"))
    loadLight(it->second.Get("light").GetNumberAsInt(), xf);
  for (int c : n.children) loadNode(c, xf, depth + 1);
}

std::unique_ptr<Scene> Loader::build() {
  scene_ = std::make_unique<Scene>();
  scene_->name = file_;
  for (const std::string& ext : m_.extensionsRequired)
    if (!kSupportedExtensions.count(ext))
      warnOnce("required extension " + ext + " is not supported; the image may be wrong");
  for (const std::string& ext : m_.extensionsUsed)
    if (!kSupportedExtensions.count(ext) && std::find(m_.extensionsRequired.begin(), m_.extensionsRequired.end(), ext) == m_.extensionsRequired.end())
      warnOnce("extension " + ext + " is not supported; ignored");
  if (!m_.animations.empty()) warnOnce("animations are ignored");
  loadMaterials();
  int sceneIndex = m_.defaultScene >= 0 ? m_.defaultScene : 0;
  if (m_.scenes.empty()) {
    // No scene list: every root node (one that no node names as a child).
    std::vector<bool> child(m_.nodes.size(), false);
    for (const auto& n : m_.nodes)
      for (int c : n.children)
        if (c >= 0 && c < int(child.size())) child[c] = true;
    for (size_t i = 0; i < m_.nodes.size(); ++i)
      if (!child[i]) loadNode(int(i), glm::dmat4(1.0), 0);
  } else {
    if (sceneIndex >= int(m_.scenes.size())) fail("default scene " + std::to_string(sceneIndex) + " does not exist");
    for (int n : m_.scenes[sceneIndex].nodes) loadNode(n, glm::dmat4(1.0), 0);
  }
  const SceneStats& st = scene_->stats;
  if (st.skippedNonFinite > 0)
    log_.warn(file_ + ": " + std::to_string(st.skippedNonFinite) + " triangles with NaN/Inf vertices skipped");
  if (st.skippedDegenerate > 0)
    log_.warn(file_ + ": " + std::to_string(st.skippedDegenerate) + " degenerate (zero-area) triangles skipped");
  if (scene_->mesh.indices.empty() && scene_->lights.punctual.empty())
    fail("no renderable triangles");
  // Embree asserts (and aborts) on rays whose origin or extent reaches ~1.8e18; refuse geometry,
  // lights and cameras beyond kMaxCoordinate, well inside what it traces.
  constexpr float kMaxCoordinate = 1e16f;
  auto tooFar = [&](const Vec3& p) { return !(maxComponent(glm::abs(p)) <= kMaxCoordinate); };
  for (uint32_t i : scene_->mesh.indices)
    if (tooFar(scene_->mesh.positions[i]))
      fail("a vertex lies beyond +-1e16 from the origin, where rays cannot be traced");
  for (const PunctualLight& l : scene_->lights.punctual)
    if (tooFar(l.position)) fail("a light lies beyond +-1e16 from the origin, where rays cannot be traced");
  if (scene_->hasCamera && tooFar(Vec3(scene_->camera.cameraToWorld[3])))
    fail("the camera lies beyond +-1e16 from the origin, where rays cannot be traced");
  scene_->lights.envL = glm::max(options_.envColor, Spectrum(0));
  scene_->lights.envMap = options_.envMap;
  scene_->lights.samplerChoice = options_.lightSampler;
  scene_->commit();
  // Lights that emit nothing (zero or negative intensity, a spot with a closed cone) are no light.
  if (scene_->lights.empty() || !(scene_->lights.totalPower() > 0)) {
    if (!options_.defaultLight)
      fail("the scene has no light sources (no emissive material with non-zero emission on any "
           "triangle and no KHR_lights_punctual light with positive power); the image would be black");
    scene_->lights.envL = Spectrum(1);
    scene_->lights.build(*scene_);
    log_.warn(file_ + ": the scene has no light sources; lit by a uniform white environment (radiance 1). "
                      "--env-color R,G,B sets another, --no-default-light makes this an error");
  }
  return std::move(scene_);
}

// External buffers and images are read only from inside the scene's folder (after resolving
// symlinks) and only when they are regular files: a scene cannot make the renderer read other
// files, and a FIFO or a device is never opened. No shell expansion of paths (tinygltf's default
// uses wordexp).
struct SceneFolderFs {
  std::string root;      // resolved folder of the scene file; "" allows no external file
  std::string mainFile;  // the scene file itself, which tinygltf reads through the same callback
  bool allowOutside = false;
};
bool fsExists(const std::string& path, void*) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}
std::string fsExpand(const std::string& path, void*) { return path; }
bool fsWrite(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  *err = "writing is not supported";
  return false;
}
bool fsRead(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  const auto* fs = static_cast<const SceneFolderFs*>(user);
  if (path != fs->mainFile) {
    char resolved[PATH_MAX];
    struct stat st;
    if (!::realpath(path.c_str(), resolved) || ::stat(resolved, &st) != 0) {
      *err = "cannot be found";
      return false;
    }
    if (!S_ISREG(st.st_mode)) {
      *err = "is not a regular file (refused)";
      return false;
    }
    std::string real = resolved;
    if (!fs->allowOutside && (fs->root.empty() || real.compare(0, fs->root.size() + 1, fs->root + "/") != 0)) {
      *err = "is outside the scene's folder (refused; --allow-outside-paths allows it)";
      return false;
    }
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    *err = "cannot be opened";
    return false;
  }
  out->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return true;
}
tg::FsCallbacks sandboxedFs(SceneFolderFs* fs) { return tg::FsCallbacks{fsExists, fsExpand, fsRead, fsWrite, fs}; }

std::string resolvedFolder(const std::string& dir) {
  char resolved[PATH_MAX];
  return ::realpath(dir.empty() ? "." : dir.c_str(), resolved) ? std::string(resolved) : std::string();
}

// tinygltf converts JSON recursively: a file nesting arrays or objects thousands of levels deep
// overflows the stack. The nesting is measured first with nlohmann's SAX parser (iterative).
constexpr int kMaxJsonDepth = 256;
struct DepthProbe : nlohmann::json_sax<nlohmann::json> {
  int depth = 0, deepest = 0;
  bool push() {
    deepest = std::max(deepest, ++depth);
    return depth <= kMaxJsonDepth;  // false stops the parse
  }
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return push(); }
  bool key(string_t&) override { return true; }
  bool end_object() override { return --depth, true; }
  bool start_array(std::size_t) override { return push(); }
  bool end_array() override { return --depth, true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }
};

// Throws when the JSON nests deeper than kMaxJsonDepth (syntax errors are left to tinygltf).
void checkJsonDepth(const char* begin, const char* end, const std::string& name) {
  DepthProbe probe;
  nlohmann::json::sax_parse(begin, end, &probe, nlohmann::json::input_format_t::json, false);
  if (probe.deepest > kMaxJsonDepth)
    throw InputError(name, "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels (refused)");
}

// Images are not decoded while tinygltf parses (one after the other): the callback keeps each
// image's encoded bytes, and decode() decodes them all in parallel afterwards, as tinygltf's own
// loader would (stb_image, expanded to RGBA, 16-bit PNGs kept at 16 bits).
struct DeferredImages {
  std::vector<std::vector<unsigned char>> encoded;
  static bool keep(tg::Image* image, const int index, std::string*, std::string*, int, int, const unsigned char* bytes,
                   int size, void* user) {
    auto* d = static_cast<DeferredImages*>(user);
    if (index < 0) return false;
    if (size_t(index) >= d->encoded.size()) d->encoded.resize(size_t(index) + 1);
    d->encoded[size_t(index)].assign(bytes, bytes + std::max(size, 0));
    image->as_is = false;
    return true;
  }
  // Headers first: an image above maxPixels is refused before it is decoded (a 261 KB PNG
  // claiming 16384^2 pixels took 5 GB).
  void decode(tg::Model& model, const std::string& name, uint64_t maxPixels) {
    tbb::parallel_for(size_t(0), std::min(encoded.size(), model.images.size()), [&](size_t i) {
      const std::vector<unsigned char>& e = encoded[i];
      if (e.empty()) return;
      tg::Image& img = model.images[i];
      int w = 0, h = 0, comp = 0, n = int(e.size());
      if (stbi_info_from_memory(e.data(), n, &w, &h, &comp) && uint64_t(w) * uint64_t(h) > maxPixels)
        throw InputError(name, "image " + std::to_string(i) + " is " + std::to_string(w) + " x " + std::to_string(h) +
                                   " = " + std::to_string(uint64_t(w) * uint64_t(h)) + " pixels, more than --max-texture-pixels " +
                                   std::to_string(maxPixels) + " (raise it to load this image)");
      if (stbi_is_16_bit_from_memory(e.data(), n)) {
        if (stbi_us* px = stbi_load_16_from_memory(e.data(), n, &w, &h, &comp, 4)) {
          img.image.assign(reinterpret_cast<unsigned char*>(px), reinterpret_cast<unsigned char*>(px) + size_t(w) * h * 8);
          img.bits = 16;
          img.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
          stbi_image_free(px);
        }
      } else if (stbi_uc* px = stbi_load_from_memory(e.data(), n, &w, &h, &comp, 4)) {
        img.image.assign(px, px + size_t(w) * h * 4);
        img.bits = 8;
        img.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
        stbi_image_free(px);
      }
      if (!img.image.empty()) img.width = w, img.height = h, img.component = 4;
    });
    encoded.clear();
  }
};

std::unique_ptr<Scene> finish(bool ok, tg::Model& model, const std::string& err, const std::string& warn,
                              const std::string& name, Log& log, DeferredImages& images, double parseSeconds,
                              const LoadOptions& options) {
  if (!ok) {
    std::string e = err.empty() ? "could not be parsed" : err;
    while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
    throw InputError(name, "not a valid glTF file: " + e);
  }
  if (!warn.empty()) {
    std::string w = warn;
    while (!w.empty() && w.back() == '\n') w.pop_back();
    log.warn(name + ": " + w);
  }
  auto t0 = std::chrono::steady_clock::now();
  images.decode(model, name, options.maxTexturePixels);
  auto t1 = std::chrono::steady_clock::now();
  std::unique_ptr<Scene> scene = Loader(model, name, log, options).build();
  SceneStats& st = scene->stats;
  st.timeParse = parseSeconds;
  st.timeImages = std::chrono::duration<double>(t1 - t0).count();
  // build() ends with the light set and the BVH, timed by Scene::commit.
  st.timeMeshes = std::max(0.0, std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() -
                                    st.timeLights - st.timeBvh);
  return scene;
}

}  // namespace

std::unique_ptr<Scene> loadGltf(const std::string& path, Log& log, const LoadOptions& options) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, "cannot open the file");
  char magic[4] = {0, 0, 0, 0};
  f.read(magic, 4);
  std::streamsize got = f.gcount();
  f.close();
  if (got == 0) throw InputError(path, "the file is empty");
  auto t0 = std::chrono::steady_clock::now();
  tg::TinyGLTF loader;
  DeferredImages images;
  loader.SetImageLoader(DeferredImages::keep, &images);
  size_t slash = path.find_last_of('/');
  SceneFolderFs sandbox{resolvedFolder(slash == std::string::npos ? "" : path.substr(0, slash)), path,
                        options.allowOutsidePaths};
  loader.SetFsCallbacks(sandboxedFs(&sandbox));
  tg::Model model;
  std::string err, warn;
  bool ok;
  if (got == 4 && std::memcmp(magic, "glTF", 4) == 0) {
    // tinygltf only says "Invalid glTF binary" for a file cut short: say that it is truncated.
    std::ifstream g(path, std::ios::binary | std::ios::ate);
    uint64_t size = uint64_t(g.tellg());
    uint32_t header[3] = {0, 0, 0};  // magic, version, total length (little-endian)
    g.seekg(0);
    g.read(reinterpret_cast<char*>(header), sizeof header);
    if (size < sizeof header)
      throw InputError(path, "truncated glTF binary: " + std::to_string(size) +
                                 " bytes, shorter than the 12-byte GLB header");
    if (header[1] != 2)
      throw InputError(path, "glTF binary version " + std::to_string(header[1]) + " is not supported (2 is)");
    if (header[2] > size)
      throw InputError(path, "truncated glTF binary: the header declares " + std::to_string(header[2]) +
                                 " bytes, the file has " + std::to_string(size));
    // The JSON chunk follows the header: length, type "JSON", then the text.
    uint32_t chunk[2] = {0, 0};
    g.seekg(12);
    if (g.read(reinterpret_cast<char*>(chunk), sizeof chunk) && chunk[0] <= size - 20) {
      std::string text(chunk[0], '\0');
      if (g.read(&text[0], std::streamsize(chunk[0]))) {
        checkJsonDepth(text.data(), text.data() + text.size(), path);
        checkGltfJsonTypes(text.data(), text.data() + text.size(), path);
      }
    }
    ok = loader.LoadBinaryFromFile(&model, &err, &warn, path);
  } else {
    std::ifstream g(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(g)), std::istreambuf_iterator<char>());
    checkJsonDepth(text.data(), text.data() + text.size(), path);
    checkGltfJsonTypes(text.data(), text.data() + text.size(), path);
    ok = loader.LoadASCIIFromFile(&model, &err, &warn, path);
  }
  return finish(ok, model, err, warn, path, log, images,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), options);
}

std::unique_ptr<Scene> loadGltfFromString(const std::string& json, const std::string& name,
                                          const std::string& baseDir, Log& log, const LoadOptions& options) {
  auto t0 = std::chrono::steady_clock::now();
  tg::TinyGLTF loader;
  DeferredImages images;
  loader.SetImageLoader(DeferredImages::keep, &images);
  SceneFolderFs sandbox{baseDir.empty() ? std::string() : resolvedFolder(baseDir), "", options.allowOutsidePaths};
  loader.SetFsCallbacks(sandboxedFs(&sandbox));
  tg::Model model;
  std::string err, warn;
  checkJsonDepth(json.data(), json.data() + json.size(), name);
  checkGltfJsonTypes(json.data(), json.data() + json.size(), name);
  bool ok = loader.LoadASCIIFromString(&model, &err, &warn, json.data(), unsigned(json.size()), baseDir);
  return finish(ok, model, err, warn, name, log, images,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), options);
}

}  // namespace vslcuts
