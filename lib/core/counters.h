// Per-thread counters of a render and the names of a method's counter slots: what every layer
// that renders (manylight's light kinds and gatherers, the integrators) counts into.
#pragma once

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace vslcuts {

// Per-thread counters, summed over threads at the end of a render. The rays are common to every
// integrator; the slots belong to the method, which names them (Integrator::statNames): `sum`
// slots add up, `max` slots keep the largest value.
constexpr int kStatSlots = 12;
struct RayCounters {
  uint64_t cameraRays = 0, bounceRays = 0, shadowRays = 0;
  uint64_t sum[kStatSlots] = {};
  uint64_t max[kStatSlots] = {};
  void operator+=(const RayCounters& o) {
    cameraRays += o.cameraRays;
    bounceRays += o.bounceRays;
    shadowRays += o.shadowRays;
    for (int i = 0; i < kStatSlots; ++i) {
      sum[i] += o.sum[i];
      max[i] = std::max(max[i], o.max[i]);
    }
  }
};

// The names of a method's counter slots (index i names sum[i] or max[i]).
struct StatNames {
  std::vector<std::string> sums, maxima;
  int addSum(const std::string& name) { return add(sums, name); }
  int addMax(const std::string& name) { return add(maxima, name); }

 private:
  static int add(std::vector<std::string>& v, const std::string& name) {
    if (v.size() >= size_t(kStatSlots)) throw std::logic_error("more than kStatSlots counters: " + name);
    v.push_back(name);
    return int(v.size()) - 1;
  }
};

// A method's own first-hit layers beside albedo, normal and depth (e.g. the cut size).
constexpr int kAovSlots = 2;

}  // namespace vslcuts
