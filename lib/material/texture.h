// Textures sampled bilinearly (or nearest) with glTF wrap modes. 8-bit images stay 8-bit (4
// bytes a texel; sRGB colour channels decoded through a 256-entry table at lookup), 16-bit and
// float images are stored as linear float RGBA (16 bytes a texel).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/math.h"

namespace vslcuts {

enum class Wrap : uint8_t { Repeat, Clamp, Mirror };

class Texture {
 public:
  Wrap wrapS = Wrap::Repeat, wrapT = Wrap::Repeat;
  bool nearest = false;

  // Row 0 = top of the image (glTF uv (0,0) = top-left). `rgba8` holds width x height x 4
  // bytes; with `srgb` the colour channels are sRGB-encoded (alpha is always linear).
  void set8(int width, int height, std::vector<uint8_t> rgba8, bool srgb);
  void setFloat(int width, int height, std::vector<Vec4> linear);
  // The texels of `other` (shared, not copied): glTF textures that differ only in their
  // sampler use one decoded image. The wrap and filter settings stay this texture's own.
  void shareTexels(const Texture& other);
  // Whether the texels are another texture's (bytes() then counts them once, in that one).
  bool sharesTexels() const { return shared_; }
  int width() const { return width_; }
  int height() const { return height_; }
  size_t texelCount() const { return size_t(width_) * height_; }
  size_t bytes() const {
    if (shared_) return 0;
    return (texels8_ ? texels8_->size() : 0) + (texelsF_ ? texelsF_->size() * sizeof(Vec4) : 0);
  }

  // Linear RGBA of texel k (row-major), of texel (i, j) with the wrap modes applied to
  // out-of-range indices as sample() reads them, and the filtered lookup at uv.
  Vec4 at(size_t k) const;
  Vec4 texel(int i, int j) const;
  Vec4 sample(const Vec2& uv) const;

 private:
  int width_ = 0, height_ = 0;
  bool srgb_ = false, shared_ = false;
  std::shared_ptr<const std::vector<uint8_t>> texels8_;
  std::shared_ptr<const std::vector<Vec4>> texelsF_;
};

// The texture coordinate sets at a surface point (glTF TEXCOORD_0 and TEXCOORD_1).
struct TexCoords {
  Vec2 set[2] = {Vec2(0), Vec2(0)};
};

// A material's use of a texture: which one, which coordinate set, and KHR_texture_transform
// (uv' = T R S (uv, 1): u' = a u + b v + c, v' = d u + e v + f).
struct TextureRef {
  int index = -1;
  int texCoord = 0;
  float a = 1, b = 0, c = 0, d = 0, e = 1, f = 0;
  bool valid() const { return index >= 0; }
  Vec2 uv(const TexCoords& tc) const {
    const Vec2& p = tc.set[texCoord];
    return Vec2(a * p.x + b * p.y + c, d * p.x + e * p.y + f);
  }
  // Offset, rotation (radians) and scale as KHR_texture_transform defines them: its GLSL
  // mat3(cos, sin, 0, -sin, cos, 0, 0, 0, 1) is column-major, so u' = cos sx u - sin sy v + ox,
  // v' = sin sx u + cos sy v + oy.
  void setTransform(const Vec2& offset, float rotation, const Vec2& scale) {
    float cr = std::cos(rotation), sr = std::sin(rotation);
    a = cr * scale.x, b = -sr * scale.y, c = offset.x;
    d = sr * scale.x, e = cr * scale.y, f = offset.y;
  }
};

}  // namespace vslcuts
