// Memory: impossible runs are refused before allocating, with the estimate;
// an allocation that fails anyway ends in a clear message, never a bare std::bad_alloc; the
// estimate covers what the light set and the tree hold. Limits are set with --max-memory or
// `ulimit -v`, so the tests do not depend on the machine's memory.
#include "integrator/memory.h"

#include <gtest/gtest.h>

#include <chrono>

#include "test_util.h"

using namespace vslcuts;

namespace {
// The CLI told it may use 3 GB (--max-memory; the machine's own limit is read the same way).
test::RunResult limited(const std::string& args) { return test::runCli(args + " --max-memory 3e9"); }

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif
#else
constexpr bool kAsan = false;
#endif
}  // namespace

TEST(Memory, ImpossibleImageIsRefusedAtOnceWithTheEstimate) {
  auto t0 = std::chrono::steady_clock::now();
  // 16384^2 pixels at 39 bytes: 10.5 GB.
  test::RunResult r =
      limited("render builtin:cornell_box --width 16384 --height 16384 -q -o " + test::tempPath("huge_image.exr"));
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--width/--height: the run needs about 10.5 GB"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("may use 3.0 GB (--max-memory)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_LT(s, 20) << "refused only after starting";
}

TEST(Memory, ImpossibleLightCountIsRefusedAtOnce) {
  test::RunResult r =
      limited("render builtin:glossy_room --method vsl-cuts --lights 1073741824 --width 16 --height 16 -q -o " +
              test::tempPath("huge_lights.exr"));
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--lights: the run needs about"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1073741824 lights at"), std::string::npos) << r.output;
}

// With --force the run starts; when memory then runs out, the message says so plainly.
// (A real address-space limit, ulimit -v 1.5 GB: AddressSanitizer reserves terabytes of shadow
// memory and cannot start under one, so the sanitizer build skips this test.)
TEST(Memory, ForcedRunThatRunsOutSaysSo) {
  if (kAsan) GTEST_SKIP() << "AddressSanitizer cannot run under ulimit -v";
  test::RunResult r = test::runShell("sh -c 'ulimit -v 1500000; " + std::string(VSLCUTS_CLI) +
                                     " render builtin:glossy_room --method vsl-cuts --lights 50000000 --width 16 "
                                     "--height 16 --force -q -o " +
                                     test::tempPath("forced.exr") + "'");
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
  // A light record, plus the radii's k-NN, plus a tree node and weight per light, plus a float
  // per MRCS row.
  EXPECT_GE(vsl.bytesPerLight, double(sizeof(VirtualLight)));
  EXPECT_GE(cuts.bytesPerLight, vsl.bytesPerLight + LightTree::bytesPerLight(m.many.rebuiltSubtreeLights) - 64);
  EXPECT_GE(mrcs.bytesPerLight, double(sizeof(VirtualLight)) + 4.0 * 300);
  EXPECT_EQ(cuts.lights, uint64_t(cuts.bytesPerLight * 1e6));
}
