#include "material/texture.h"

#include "core/color.h"

namespace vslcuts {

namespace {
int wrapIndex(int i, int n, Wrap w) {
  switch (w) {
    case Wrap::Clamp:
      return std::min(std::max(i, 0), n - 1);
    case Wrap::Mirror: {
      int period = 2 * n;
      int m = ((i % period) + period) % period;
      return m < n ? m : period - 1 - m;
    }
    case Wrap::Repeat:
    default:
      return ((i % n) + n) % n;
  }
}
}  // namespace

// The 256 code values decoded, sRGB and linear.
struct Decode8 {
  float srgb[256], linear[256];
  Decode8() {
    for (int k = 0; k < 256; ++k) srgb[k] = srgbToLinear(k / 255.0f), linear[k] = k / 255.0f;
  }
};
const Decode8& decode8() {
  static const Decode8 table;
  return table;
}

void Texture::set8(int width, int height, std::vector<uint8_t> rgba8, bool srgb) {
  width_ = width, height_ = height, srgb_ = srgb, shared_ = false;
  texels8_ = std::make_shared<const std::vector<uint8_t>>(std::move(rgba8));
  texelsF_.reset();
}

void Texture::setFloat(int width, int height, std::vector<Vec4> linear) {
  width_ = width, height_ = height, srgb_ = false, shared_ = false;
  texelsF_ = std::make_shared<const std::vector<Vec4>>(std::move(linear));
  texels8_.reset();
}

void Texture::shareTexels(const Texture& other) {
  width_ = other.width_, height_ = other.height_, srgb_ = other.srgb_, shared_ = true;
  texels8_ = other.texels8_;
  texelsF_ = other.texelsF_;
}

Vec4 Texture::at(size_t k) const {
  if (texelsF_) return (*texelsF_)[k];
  const uint8_t* p = &(*texels8_)[4 * k];
  const Decode8& d = decode8();
  const float* c = srgb_ ? d.srgb : d.linear;
  return Vec4(c[p[0]], c[p[1]], c[p[2]], d.linear[p[3]]);
}

Vec4 Texture::texel(int i, int j) const {
  return at(size_t(wrapIndex(j, height_, wrapT)) * width_ + wrapIndex(i, width_, wrapS));
}

Vec4 Texture::sample(const Vec2& uv) const {
  if (width_ == 0 || height_ == 0) return Vec4(1);
  if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) return at(0);
  float x = uv.x * width_ - 0.5f, y = uv.y * height_ - 0.5f;
  // Keep the float->int conversion in range for absurd uvs.
  x = clampf(x, -1e6f, 1e6f);
  y = clampf(y, -1e6f, 1e6f);
  if (nearest) return texel(int(std::floor(x + 0.5f)), int(std::floor(y + 0.5f)));
  int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  float fx = x - x0, fy = y - y0;
  return (1 - fx) * (1 - fy) * texel(x0, y0) + fx * (1 - fy) * texel(x0 + 1, y0) + (1 - fx) * fy * texel(x0, y0 + 1) +
         fx * fy * texel(x0 + 1, y0 + 1);
}

}  // namespace vslcuts
