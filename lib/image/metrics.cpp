#include "image/metrics.h"

#include <vector>

#include "core/color.h"
#include "core/error.h"

namespace vslcuts {

ImageMetrics compareImages(const Image& t, const Image& r) {
  if (t.width != r.width || t.height != r.height)
    throw Error("image sizes differ: " + std::to_string(t.width) + "x" + std::to_string(t.height) + " vs " +
                std::to_string(r.width) + "x" + std::to_string(r.height));
  const double eps = kRelMseEpsilon;
  ImageMetrics m;
  double se = 0, rel = 0, are = 0, lt = 0, lr = 0;
  size_t n = size_t(t.width) * t.height;
  for (int y = 0; y < t.height; ++y)
    for (int x = 0; x < t.width; ++x) {
      Spectrum a = t.rgb(x, y), b = r.rgb(x, y);
      Spectrum d = a - b;
      se += glm::dot(d, d) / 3.0;
      double la = luminance(a), lb = luminance(b);
      rel += (la - lb) * (la - lb) / (lb * lb + eps);
      are += std::abs(la - lb) / (lb + eps);
      lt += la;
      lr += lb;
    }
  m.rmse = std::sqrt(se / double(n));
  m.relMse = rel / double(n);
  m.mare = are / double(n);
  m.meanRatio = lr > 0 ? lt / lr : 0.0;
  m.ssim = ssim(t, r);
  return m;
}

namespace {
std::vector<double> toneMappedLuminance(const Image& img) {
  std::vector<double> v(size_t(img.width) * img.height);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      float l = luminance(img.rgb(x, y));
      v[size_t(y) * img.width + x] = linearToSrgb(std::isfinite(l) ? l : 0.0f);
    }
  return v;
}
}  // namespace

double ssim(const Image& t, const Image& r) {
  if (t.width != r.width || t.height != r.height) throw Error("image sizes differ");
  const int w = t.width, h = t.height, rad = 5;
  const double c1 = 1e-4, c2 = 9e-4;
  std::vector<double> a = toneMappedLuminance(t), b = toneMappedLuminance(r);
  double kernel[2 * rad + 1], ks = 0;
  for (int i = -rad; i <= rad; ++i) ks += kernel[i + rad] = std::exp(-0.5 * i * i / (1.5 * 1.5));
  for (double& k : kernel) k /= ks;
  double sum = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      // Window clipped at the border and renormalised.
      double wsum = 0, ma = 0, mb = 0, aa = 0, bb = 0, ab = 0;
      for (int dy = -rad; dy <= rad; ++dy)
        for (int dx = -rad; dx <= rad; ++dx) {
          int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          double k = kernel[dx + rad] * kernel[dy + rad];
          double va = a[size_t(yy) * w + xx], vb = b[size_t(yy) * w + xx];
          wsum += k;
          ma += k * va;
          mb += k * vb;
          aa += k * va * va;
          bb += k * vb * vb;
          ab += k * va * vb;
        }
      ma /= wsum, mb /= wsum;
      double va = std::max(0.0, aa / wsum - ma * ma), vb = std::max(0.0, bb / wsum - mb * mb);
      double cov = ab / wsum - ma * mb;
      sum += ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    }
  return sum / (double(w) * h);
}

Image errorMap(const Image& t, const Image& r, double maxError) {
  if (t.width != r.width || t.height != r.height) throw Error("image sizes differ");
  // A viridis-like ramp through five stops.
  static const Spectrum stops[5] = {{0.267f, 0.005f, 0.329f},
                                    {0.229f, 0.322f, 0.546f},
                                    {0.128f, 0.567f, 0.551f},
                                    {0.369f, 0.789f, 0.383f},
                                    {0.993f, 0.906f, 0.144f}};
  Image out(t.width, t.height, 3);
  for (int y = 0; y < t.height; ++y)
    for (int x = 0; x < t.width; ++x) {
      double lt = luminance(t.rgb(x, y)), lr = luminance(r.rgb(x, y));
      double e = std::abs(lt - lr) / (std::abs(lr) + 0.01);
      double u = std::isfinite(e) ? std::min(1.0, e / maxError) : 1.0;
      double f = u * 4;
      int i = std::min(3, int(f));
      Spectrum c = glm::mix(stops[i], stops[i + 1], float(f - i));
      // Stored linear so that the PNG writer's sRGB encoding reproduces the ramp.
      for (int k = 0; k < 3; ++k) out.at(x, y)[k] = srgbToLinear(c[k]);
    }
  return out;
}

Image signedErrorMap(const Image& t, const Image& r, double maxError) {
  if (t.width != r.width || t.height != r.height) throw Error("image sizes differ");
  Image out(t.width, t.height, 3);
  for (int y = 0; y < t.height; ++y)
    for (int x = 0; x < t.width; ++x) {
      double lt = luminance(t.rgb(x, y)), lr = luminance(r.rgb(x, y));
      double e = (lt - lr) / (std::abs(lr) + 0.01);
      float u = std::isfinite(e) ? float(std::clamp(e / maxError, -1.0, 1.0)) : 1.0f;
      const Spectrum hot(0.80f, 0.10f, 0.10f), cold(0.10f, 0.25f, 0.85f);
      Spectrum c = glm::mix(Spectrum(1.0f), u >= 0 ? hot : cold, std::abs(u));
      for (int k = 0; k < 3; ++k) out.at(x, y)[k] = srgbToLinear(c[k]);
    }
  return out;
}

size_t countNonFinite(const Image& img) {
  size_t n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (!isFinite(img.rgb(x, y))) ++n;
  return n;
}

}  // namespace vslcuts
