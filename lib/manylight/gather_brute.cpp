#include "manylight/gather_brute.h"

namespace vslcuts {

Spectrum gatherAll(const GatherContext& ctx, const ShadingPoint& x, Rng& rng, RayCounters& c) {
  glm::dvec3 sum(0);
  const std::vector<VirtualLight>& lights = *ctx.lights;
  for (size_t i = 0; i < lights.size(); ++i)
    if (ctx.depthAllows(lights[i], x)) sum += glm::dvec3(ctx.pair(uint32_t(i), x, c));
  return Spectrum(sum);
}

namespace {

class BruteGatherer : public Gatherer {
 public:
  const char* name() const override { return "brute"; }
  Spectrum gather(const GatherContext& ctx, const ShadingPoint& x, Rng& rng, RayCounters& c, float*) const override {
    return gatherAll(ctx, x, rng, c);
  }
};

}  // namespace

std::unique_ptr<Gatherer> makeBruteGatherer() { return std::make_unique<BruteGatherer>(); }

}  // namespace vslcuts
