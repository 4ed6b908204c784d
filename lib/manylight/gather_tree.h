// Light-tree sampling (--method vpl-tree, vsl-tree): at each shading point, `samples` lights are
// drawn by descending the light tree, each child chosen in proportion to its node bound at the
// point (Conty Estevez and Kulla 2018 applied to virtual lights; a stochastic lightcut of size 1,
// Yuksel 2019), and each is weighted by 1 / its probability: unbiased for the light set, with no
// threshold and no cap. At most treeThreshold lights: no tree, every light is evaluated.
#pragma once

#include "manylight/gatherer.h"
#include "manylight/light_tree.h"

namespace vslcuts {

struct TreeSamplingParams {
  int samples = 8;  // lights drawn per shading point (one shadow ray each)
  size_t treeThreshold = 16;
  int rebuiltSubtreeLights = kDefaultRebuiltSubtreeLights;
};

std::unique_ptr<Gatherer> makeTreeSamplingGatherer(const TreeSamplingParams& p);

}  // namespace vslcuts
