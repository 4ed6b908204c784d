// The vslcuts command `compare`: error metrics and error maps of a test EXR against a reference.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "core/error.h"
#include "image/image.h"
#include "image/metrics.h"

namespace vslcuts::cli {

using json = nlohmann::json;

int runCompare(const CompareArgs& a) {
  Image t = readExr(a.test), r = readExr(a.ref);
  if (t.width != r.width || t.height != r.height)
    throw InputError(a.test, "is " + std::to_string(t.width) + "x" + std::to_string(t.height) + " but " + a.ref +
                                 " is " + std::to_string(r.width) + "x" + std::to_string(r.height));
  if (size_t n = countNonFinite(r)) throw InputError(a.ref, std::to_string(n) + " NaN/Inf pixels in the reference");
  size_t badTest = countNonFinite(t);
  ImageMetrics m = compareImages(t, r);
  if (!a.errorMap.empty()) writePngPreview(a.errorMap, errorMap(t, r, a.maxError));
  if (!a.signedMap.empty()) writePngPreview(a.signedMap, signedErrorMap(t, r, a.maxError));
  if (a.json) {
    json j = {{"test", a.test},
              {"reference", a.ref},
              {"width", t.width},
              {"height", t.height},
              {"rmse", m.rmse},
              {"relmse", m.relMse},
              {"mare", m.mare},
              {"ssim", m.ssim},
              {"mean_luminance_ratio", m.meanRatio},
              {"test_non_finite_pixels", badTest}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("test       %s\nreference  %s (%dx%d)\n", a.test.c_str(), a.ref.c_str(), r.width, r.height);
    std::printf("RMSE       %.6g\nrelMSE     %.6g\nMARE       %.6g\nSSIM       %.6f\nmean ratio %.6f\n", m.rmse,
                m.relMse, m.mare, m.ssim, m.meanRatio);
    if (badTest) std::printf("warning: %zu NaN/Inf pixels in the test image\n", badTest);
  }
  return 0;
}

}  // namespace vslcuts::cli
