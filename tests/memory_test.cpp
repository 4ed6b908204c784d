// Memory: impossible runs are refused before allocating, with the estimate (issue #13 item 9);
// an allocation that fails anyway ends in a clear message, never a bare std::bad_alloc; the
// estimate covers what the light set and the tree hold. Limits are set with `ulimit -v`, so the
// tests do not depend on the machine's memory.
#include <gtest/gtest.h>

#include <chrono>

#include "integrator/memory.h"
#include "test_util.h"

using namespace vslcuts;

namespace {
// The CLI under a 3 GB address-space limit (`availableMemory` reads RLIMIT_AS).
test::RunResult limited(const std::string& args, int limitKb = 3000000) {
  return test::runShell("sh -c 'ulimit -v " + std::to_string(limitKb) + "; " + std::string(VSLCUTS_CLI) + " " + args + "'",
                        60);
}
}  // namespace

TEST(Memory, ImpossibleImageIsRefusedAtOnceWithTheEstimate) {
  auto t0 = std::chrono::steady_clock::now();
  // 16384^2 pixels at 39 bytes: 10.5 GB.
  test::RunResult r = limited("render builtin:cornell_box --width 16384 --height 16384 -q -o " +
                              test::tempPath("huge_image.exr"));
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--width/--height: the run needs about 10.5 GB"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ulimit -v"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_LT(s, 20) << "refused only after starting";
}

TEST(Memory, ImpossibleLightCountIsRefusedAtOnce) {
  test::RunResult r = limited("render builtin:glossy_room --method vsl-cuts --lights 1073741824 --width 16 --height 16 -q -o " +
                              test::tempPath("huge_lights.exr"));
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--lights: the run needs about"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1073741824 lights at"), std::string::npos) << r.output;
}

// With --force the run starts; when memory then runs out, the message says so plainly.
TEST(Memory, ForcedRunThatRunsOutSaysSo) {
  test::RunResult r = limited("render builtin:glossy_room --method vsl-cuts --lights 50000000 --width 16 --height 16 "
                              "--force -q -o " + test::tempPath("forced.exr"), 1500000);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("vslcuts: error: out of memory"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("std::bad_alloc\n"), std::string::npos) << r.output;
}

TEST(Memory, EstimateGrowsWithWhatTheMethodBuilds) {
  MethodParams m;
  m.trace.count = 1000000;
  m.method = "vsl";
  MemoryEstimate vsl = estimateMemory(m, 64, 64, false);
  m.method = "vsl-cuts";
  MemoryEstimate cuts = estimateMemory(m, 64, 64, false);
  m.method = "vsl-mrcs";
  MemoryEstimate mrcs = estimateMemory(m, 64, 64, false);
  m.method = "pt";
  MemoryEstimate pt = estimateMemory(m, 64, 64, true);
  EXPECT_EQ(pt.lights, 0u);
  EXPECT_EQ(pt.image, uint64_t(64 * 64 * (39 + 108)));
  // A light record, plus the radii's k-NN, plus two tree nodes per light, plus a float per MRCS row.
  EXPECT_GE(vsl.bytesPerLight, double(sizeof(VirtualLight)));
  EXPECT_GE(cuts.bytesPerLight, vsl.bytesPerLight + 2.0 * sizeof(LightTreeNode) - 64);
  EXPECT_GE(mrcs.bytesPerLight, double(sizeof(VirtualLight)) + 4.0 * 300);
  EXPECT_EQ(cuts.lights, uint64_t(cuts.bytesPerLight * 1e6));
}
