#include "integrator/gather_brute.h"

#include "integrator/methods.h"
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

// Its registry row (methods.cpp lists it in gatherers()).
const GathererInfo& bruteGatherer() {
  static const GathererInfo row{"brute",
                                "",
                                "{title}, every light at every pixel",
                                {},
                                false,
                                [](const MethodParams&) { return makeBruteGatherer(); },
                                [](const MethodParams&) { return 0.0; }};
  return row;
}

}  // namespace vslcuts
