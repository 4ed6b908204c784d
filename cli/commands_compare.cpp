// The vslcuts command `compare`: error metrics and error maps of a test EXR against a reference,
// or (--hash) a hash of each image's pixels.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "core/error.h"
#include "image/image.h"
#include "image/metrics.h"

namespace vslcuts::cli {

using json = nlohmann::json;

namespace {

// FNV-1a 64: any one changed byte changes it (each step is a bijection of the state); not a
// cryptographic hash.
struct Fnv1a {
  uint64_t h = 0xcbf29ce484222325ULL;
  void byte(unsigned char b) { h = (h ^ b) * 0x100000001b3ULL; }
  void u32(uint32_t v) {
    for (int k = 0; k < 4; ++k) byte((unsigned char)(v >> (8 * k)));  // little-endian on any machine
  }
  void str(const std::string& s) {
    for (char c : s) byte((unsigned char)c);
    byte(0);
  }
  void image(const Image& im) {
    u32(uint32_t(im.width)), u32(uint32_t(im.height)), u32(uint32_t(im.channels));
    for (float v : im.data) {
      uint32_t bits;
      std::memcpy(&bits, &v, 4);
      u32(bits);
    }
  }
};

// The hash of an EXR's pixels: the main RGB (or Y) and then every other layer in readExr's order,
// each with its name, channel names, size and the bits of its float values. The header (times,
// the commit, the parameters) is not part of it, so two renders of the same pixels hash alike.
std::string pixelHash(const std::string& path) {
  std::vector<ExrReadLayer> layers;
  Image main = readExr(path, nullptr, &layers);
  Fnv1a f;
  f.str("");
  f.str(main.channels == 3 ? "RGB" : "Y");
  f.image(main);
  for (const ExrReadLayer& l : layers) {
    f.str(l.name);
    std::string ch;
    for (const std::string& c : l.channelNames) ch += c + ",";
    f.str(ch);
    f.image(l.image);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", (unsigned long long)f.h);
  return hex;
}

int printHashes(const CompareArgs& a) {
  std::vector<std::string> files = {a.test};
  if (!a.ref.empty()) files.push_back(a.ref);
  json j = json::array();
  for (const std::string& file : files) {
    const std::string h = pixelHash(file);
    if (a.json)
      j.push_back({{"file", file}, {"pixel_hash", h}});
    else
      std::printf("%s  %s\n", h.c_str(), file.c_str());
  }
  if (a.json) std::printf("%s\n", j.dump(2).c_str());
  return 0;
}

}  // namespace

int runCompare(const CompareArgs& a) {
  if (a.hash) return printHashes(a);
  if (a.ref.empty()) throw InputError("compare", "needs a reference image (REFERENCE.exr), or --hash");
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
