// The stability suite: stiff scenes (data/stiff/) rendered with every method and with radius
// extremes; each run must have zero NaN/Inf samples, a maximum pixel below a blow-up bound, and a
// mean luminance inside its method's expected-bias envelope relative to the path tracer.
//
// | check            | rule                                                                     |
// |------------------|--------------------------------------------------------------------------|
// | finite           | no non-finite sample rejected, every pixel finite                        |
// | bounded          | max pixel <= 100 x Le_max / (1 - rho_max): a blow-up detector            |
// | energy, pt       | within z(1e-3) standard errors of the mean pixel difference to the reference |
// | energy, others   | ratio to the reference inside the method's envelope (see variants())     |
#pragma once

#include <string>
#include <vector>

#include "core/log.h"

namespace vslcuts {

struct StabilityParams {
  std::vector<std::string> scenes;  // glTF paths
  int size = 16, spp = 2, refSpp = 64;
  size_t lights = 300;
  int threads = 0;
};

struct StabilityRow {
  std::string scene, variant;
  uint64_t nonFinite = 0;
  double maxPixel = 0, bound = 0, mean = 0, refMean = 0, ratio = 0, lo = 0, hi = 0, seconds = 0;
  bool pass = false;
  std::string why;  // empty when passed
};

std::vector<StabilityRow> runStability(const StabilityParams& p, Log& log);
// All stiff scenes shipped in data/stiff/ under `dataDir`.
std::vector<std::string> stiffScenes(const std::string& dataDir);

}  // namespace vslcuts
