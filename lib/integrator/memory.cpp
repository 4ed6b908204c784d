#include "integrator/memory.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>

namespace vslcuts {

MemoryEstimate estimateMemory(const MethodParams& m, int width, int height, bool aovs, size_t extraLights) {
  MemoryEstimate e;
  const double pixels = double(width) * double(height);
  // Per pixel: the double sums (colour 24 B; AOVs normal 24, albedo + depth 32, two extra
  // layers 16), the float output layers (12; AOVs 12 + 12 + 4 + 8) and the 8-bit PNG (3).
  double perPixel = 24 + 12 + 3;
  if (aovs) perPixel += 24 + 32 + 16 + 12 + 12 + 4 + 8;
  e.image = uint64_t(pixels * perPixel);
  const MethodInfo& info = methodInfo(m.method);
  if (!info.kind) return e;
  const double light = sizeof(VirtualLight);
  // Phases in order, each adding its own peak to what stays: light tracing (the set is reserved
  // once: no doubling), the kind's step (VSLs: the k-NN radii), then the gatherer (each row's
  // figure).
  double peak = light;
  peak = std::max(peak, light + info.kind->prepareBytesPerLight);
  peak = std::max(peak, light + info.gatherer->bytesPerLight(m));
  // `auto` may hold A's and B's light sets at once (auto_method.h; B's is A's less its depth-1
  // lights, so twice one set bounds both).
  if (info.automatic) peak *= 2;
  e.bytesPerLight = peak;
  e.lights = uint64_t(peak * double(m.trace.count + extraLights));
  return e;
}

namespace {
uint64_t readNumber(const char* path) {
  std::ifstream f(path);
  std::string s;
  if (!(f >> s) || s == "max") return UINT64_MAX;
  try {
    return std::stoull(s);
  } catch (...) {
    return UINT64_MAX;
  }
}
}  // namespace

uint64_t availableMemory(std::string* source) {
  uint64_t best = uint64_t(sysconf(_SC_PHYS_PAGES)) * uint64_t(sysconf(_SC_PAGE_SIZE));
  std::string from = "physical memory";
  auto take = [&](uint64_t v, const char* what) {
    if (v > 0 && v < best) best = v, from = what;
  };
  take(readNumber("/sys/fs/cgroup/memory.max"), "cgroup memory.max");
  take(readNumber("/sys/fs/cgroup/memory/memory.limit_in_bytes"), "cgroup memory.limit_in_bytes");
  rlimit rl{};
  if (getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) take(uint64_t(rl.rlim_cur), "ulimit -v");
  if (source) *source = from;
  return best;
}

std::string formatBytes(double b) {
  char s[32];
  if (b >= 1e9)
    std::snprintf(s, sizeof s, "%.1f GB", b * 1e-9);
  else if (b >= 1e6)
    std::snprintf(s, sizeof s, "%.0f MB", b * 1e-6);
  else
    std::snprintf(s, sizeof s, "%.0f kB", b * 1e-3);
  return s;
}

}  // namespace vslcuts
