// Error metrics between a test image and a reference (per-pixel luminance unless noted).
#pragma once

#include "image/image.h"

namespace vslcuts {

struct ImageMetrics {
  double rmse = 0;       // over RGB channels
  double relMse = 0;     // mean of (t - r)^2 / (r^2 + eps), eps = 1e-2, on luminance
  double mare = 0;       // mean of |t - r| / (r + eps), on luminance
  double meanRatio = 0;  // mean luminance of test / reference
};

// Throws Error when the sizes differ.
ImageMetrics compareImages(const Image& test, const Image& ref);

}  // namespace vslcuts
