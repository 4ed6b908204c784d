// The full stability suite: every stiff scene of data/stiff with every method and the radius
// extremes, at a larger size, more samples and more lights than the CI version.
//
//   vslcuts_bench_stability [--size S] [--spp N] [--ref-spp N] [--lights N] [--threads T]
#include <cstdio>
#include <stdexcept>
#include <string>

#include "study/stability.h"

using namespace vslcuts;

int main(int argc, char** argv) {
  StabilityParams p;
  p.size = 48, p.spp = 4, p.refSpp = 1024, p.lights = 3000;
  std::string data = VSLCUTS_DATA_DIR;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--size")
      p.size = std::stoi(next());
    else if (a == "--spp")
      p.spp = std::stoi(next());
    else if (a == "--ref-spp")
      p.refSpp = std::stoi(next());
    else if (a == "--lights")
      p.lights = std::stoul(next());
    else if (a == "--threads")
      p.threads = std::stoi(next());
    else
      data = a;
  }
  try {
    p.scenes = stiffScenes(data);
    if (p.scenes.empty()) throw std::runtime_error(data + "/stiff: no stiff scenes");
    Log log;
    log.quiet = true;
    std::vector<StabilityRow> rows = runStability(p, log);
    std::printf("%dx%d, %d spp, %zu lights, reference pt %d spp\n", p.size, p.size, p.spp, p.lights, p.refSpp);
    std::printf("%-18s %-16s %8s %10s %10s %8s %16s %7s %s\n", "scene", "variant", "non-fin", "max px", "bound",
                "ratio", "envelope", "time s", "result");
    int failed = 0;
    for (const StabilityRow& r : rows) {
      std::printf("%-18s %-16s %8llu %10.3g %10.3g %8.3f [%6.3f, %6.3f] %7.2f %s\n", r.scene.c_str(), r.variant.c_str(),
                  (unsigned long long)r.nonFinite, r.maxPixel, r.bound, r.ratio, r.lo, r.hi, r.seconds,
                  r.pass ? "pass" : ("FAIL: " + r.why).c_str());
      failed += !r.pass;
    }
    std::printf("%zu runs, %d failed\n", rows.size(), failed);
    return failed ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vslcuts_bench_stability: error: %s\n", e.what());
    return 1;
  }
}
