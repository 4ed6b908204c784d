// Light tracing: the virtual lights' flux per depth in the furnace, the same light set for any
// thread count.
#include "manylight/light_tracer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "test_util.h"

using namespace vslcuts;

using test::loadTestScene;

// In the closed furnace every light path hits a wall: the first-hit lights carry exactly the
// emitted power, the second-hit ones rho times it (Lambertian sampling weight is exactly rho and
// Russian roulette starts at depth 3); deeper levels are unbiased but random.
TEST(LightTracer, FluxPerDepthInTheFurnace) {
  auto scene = loadTestScene("furnace.gltf");
  LightTraceParams p;
  p.count = 20000;
  p.seed = 3;
  VirtualLightSet set = traceVirtualLights(*scene, p);
  ASSERT_GE(set.lights.size(), p.count);
  double power = kPi * 24.0 * 1.0;  // pi A Le, six 2x2 m walls
  std::map<uint32_t, double> perDepth;
  for (const VirtualLight& l : set.lights) perDepth[l.depth] += l.flux.y;
  EXPECT_NEAR(perDepth[1], power * double(set.paths - 0) / set.paths, 1e-3 * power);
  // The last path may be cut short of nothing (whole paths are kept), so depth 1 and 2 are exact
  // up to float rounding.
  EXPECT_NEAR(perDepth[2], 0.5 * power, 1e-3 * power);
  // Depth 3: each path survives roulette with probability 1/4 carrying 4 rho^2 Phi / P.
  double s = 0.25, se = 0.25 * power * std::sqrt((1 - s) / (s * set.paths));
  EXPECT_NEAR(perDepth[3], 0.25 * power, 4.5 * se + 1e-3 * power);
}

TEST(LightTracer, DeterministicForAnyThreadCount) {
  auto scene = loadTestScene("furnace.gltf");
  LightTraceParams p;
  p.count = 5000;
  p.seed = 9;
  p.threads = 1;
  VirtualLightSet a = traceVirtualLights(*scene, p);
  p.threads = 2;
  VirtualLightSet b = traceVirtualLights(*scene, p);
  ASSERT_EQ(a.lights.size(), b.lights.size());
  for (size_t i = 0; i < a.lights.size(); ++i) {
    ASSERT_EQ(a.lights[i].p, b.lights[i].p);
    ASSERT_EQ(a.lights[i].flux, b.lights[i].flux);
  }
}
