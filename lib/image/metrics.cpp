#include "image/metrics.h"

#include "core/error.h"

namespace vslcuts {

ImageMetrics compareImages(const Image& t, const Image& r) {
  if (t.width != r.width || t.height != r.height)
    throw Error("image sizes differ: " + std::to_string(t.width) + "x" + std::to_string(t.height) +
                " vs " + std::to_string(r.width) + "x" + std::to_string(r.height));
  const double eps = 1e-2;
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
  return m;
}

}  // namespace vslcuts
