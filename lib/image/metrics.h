// Error metrics between a test image and a reference (per-pixel luminance unless noted).
#pragma once

#include "image/image.h"

namespace vslcuts {

// relMSE's weight of a pixel: 1 / (reference^2 + kRelMseEpsilon), on luminance (the light
// sampler's pilot weights its points alike).
constexpr double kRelMseEpsilon = 1e-2;

struct ImageMetrics {
  double rmse = 0;       // over RGB channels
  double relMse = 0;     // mean of (t - r)^2 / (r^2 + kRelMseEpsilon), on luminance
  double mare = 0;       // mean of |t - r| / (r + eps), on luminance
  double meanRatio = 0;  // mean luminance of test / reference
  double ssim = 0;       // on tone-mapped luminance (see ssim())
};

// Throws Error when the sizes differ.
ImageMetrics compareImages(const Image& test, const Image& ref);

// Mean SSIM (Wang et al. 2004) of the luminance after the PNG preview's tone map (clamped to
// [0, 1], sRGB-encoded), 11x11 Gaussian window with sigma 1.5, C1 = 0.01^2, C2 = 0.03^2.
double ssim(const Image& test, const Image& ref);

// False-colour map of the per-pixel relative error |t - r| / (r + 0.01) on luminance, 0 (dark
// blue) to `maxError` and beyond (yellow), as an RGB image in [0, 1].
Image errorMap(const Image& test, const Image& ref, double maxError = 1.0);
// Where the test is too bright (red) or too dark (blue): (t - r) / (r + 0.01) on luminance,
// white at 0, full colour at +-maxError.
Image signedErrorMap(const Image& test, const Image& ref, double maxError = 0.2);

// Pixels that are NaN or Inf in any channel.
size_t countNonFinite(const Image& img);

}  // namespace vslcuts
