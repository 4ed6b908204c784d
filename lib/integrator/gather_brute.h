// Brute force: every light at every shading point (--method vpl, vsl).
#pragma once

#include "manylight/gatherer.h"

namespace vslcuts {

std::unique_ptr<Gatherer> makeBruteGatherer();
// The brute-force sum at x, shared with the gatherers that fall back to it (few lights).
Spectrum gatherAll(const GatherContext& ctx, const ShadingPoint& x, Rng& rng, RayCounters& c);

}  // namespace vslcuts
