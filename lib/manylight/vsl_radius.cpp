#include "manylight/vsl_radius.h"

#include <algorithm>
#include <chrono>

#include "manylight/knn.h"

namespace vslcuts {

RadiusStats assignVslRadii(std::vector<VirtualLight>& lights, const VslRadiusParams& p, float diag, int threads) {
  auto t0 = std::chrono::steady_clock::now();
  RadiusStats st;
  st.rMin = (p.rMin > 0 ? p.rMin : 1e-4f * diag) * p.shrink;
  st.rMax = (p.rMax > 0 ? p.rMax : 0.05f * diag) * p.shrink;
  if (st.rMax < st.rMin) st.rMax = st.rMin;
  if (lights.empty()) return st;
  std::vector<Vec3> pts(lights.size());
  for (size_t i = 0; i < lights.size(); ++i) pts[i] = lights[i].p;
  std::vector<float> r = kthNeighbourDistances(pts, p.k, threads);
  std::vector<Vec3>().swap(pts);
  for (size_t i = 0; i < lights.size(); ++i) {  // the distances become the radii (their median below)
    float v = p.resolvedScale() * p.shrink * r[i];
    r[i] = lights[i].radius = clampf(std::isfinite(v) ? v : st.rMax, st.rMin, st.rMax);
  }
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  st.median = r[r.size() / 2];
  auto mm = std::minmax_element(r.begin(), r.end());
  st.min = *mm.first;
  st.max = *mm.second;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace vslcuts
