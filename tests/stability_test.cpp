// The tiny stability suite (the full one is bench/vslcuts_bench_stability): every stiff scene
// of data/stiff with every registered method and the radius extremes, 16x16, 2 spp, 300 lights.
#include "study/stability.h"

#include <gtest/gtest.h>

#include "integrator/methods.h"

using namespace vslcuts;

TEST(Stability, StiffScenesWithEveryMethod) {
  StabilityParams p;
  p.scenes = stiffScenes(VSLCUTS_SCENE_DATA);
  ASSERT_GE(p.scenes.size(), 6u);
  Log log;
  log.quiet = true;
  std::vector<StabilityRow> rows = runStability(p, log);
  // Every registered method at its defaults, plus unclamped VPLs and the two radius extremes.
  EXPECT_EQ(rows.size(), p.scenes.size() * (methods().size() + 3));
  for (const StabilityRow& r : rows)
    EXPECT_TRUE(r.pass) << r.scene << " / " << r.variant << ": " << r.why << " (ratio " << r.ratio << " in [" << r.lo
                        << ", " << r.hi << "], max " << r.maxPixel << " bound " << r.bound << ")";
}
