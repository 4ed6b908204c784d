// Light tree and per-point cuts (--method vpl-cuts, vsl-cuts): lightcut.h for one point,
// group_cut.h for the samples of a pixel sharing one cut. At most treeThreshold lights: no
// tree, every light is evaluated.
#pragma once

#include "manylight/gatherer.h"
#include "manylight/lightcut.h"

namespace vslcuts {

struct CutGatherParams {
  CutParams cut;
  size_t treeThreshold = 16;
  LightTreeBuild treeBuild = LightTreeBuild::TopDown;
  int rebuiltSubtreeLights = kDefaultRebuiltSubtreeLights;
};

std::unique_ptr<Gatherer> makeCutGatherer(const CutGatherParams& p);

// Probe pixels for the bound-slack diagnostic within about `budget` light evaluations (4 to 64).
int slackPixelsFor(size_t lights, double budget = 2e7);

}  // namespace vslcuts
