// Memory a run will need, estimated before anything is allocated, so that an impossible request
// (a 32768^2 image, 2^30 lights) is refused at once with the figure instead of thrashing or
// dying in std::bad_alloc an hour later. The per-light bytes are the sizes of what each phase
// holds at its peak (the lights, the k-NN index, the light tree, the MRCS columns), from the
// code's own types; bench/bench_memory.py checks them against the measured peak RSS.
#pragma once

#include <cstdint>
#include <string>

#include "integrator/methods.h"

namespace vslcuts {

struct MemoryEstimate {
  uint64_t image = 0;        // per-pixel sums and the output layers
  uint64_t lights = 0;       // the virtual lights and what the method builds over them, at the peak
  double bytesPerLight = 0;  // lights / the light count
  uint64_t total() const { return image + lights; }
};

// For `--lights` lights (the view cull may drop some; not counted) and a width x height image.
// extraLights: lights added to the traced ones (the emitters of --direct cut, directPlan()).
MemoryEstimate estimateMemory(const MethodParams& method, int width, int height, bool aovs, size_t extraLights = 0);

// What this process may use: the smallest of the physical memory, the cgroup's limit (v2
// memory.max or v1 memory.limit_in_bytes) and RLIMIT_AS; `source` names which.
uint64_t availableMemory(std::string* source = nullptr);

std::string formatBytes(double bytes);

}  // namespace vslcuts
