// Long references: checkpoints, resuming (bit-identical to one uninterrupted render), refusal of
// a foreign or damaged checkpoint, and Ctrl-C writing the image so far.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "core/error.h"
#include "image/image.h"
#include "integrator/path_tracer.h"
#include "integrator/render.h"
#include "test_util.h"

using namespace vslcuts;

namespace {
RenderParams params(int spp, const std::string& ck, bool resume) {
  RenderParams rp;
  rp.width = rp.height = 16;
  rp.spp = spp;
  rp.seed = 5;
  rp.quiet = true;
  rp.checkpointPath = ck;
  rp.resume = resume;
  rp.identity = "furnace pt seed 5";
  return rp;
}
}  // namespace

TEST(Checkpoint, ResumeIsBitIdenticalToOneRender) {
  auto scene = test::loadTestScene("furnace.gltf");
  PathTracer pt(PathParams{});
  RenderOutput full = render(*scene, pt, params(8, "", false));
  std::string ck = test::tempPath("resume.ckpt");
  std::remove(ck.c_str());
  RenderOutput half = render(*scene, pt, params(3, ck, true));  // no file yet: starts from 0
  EXPECT_EQ(half.stats.resumedSpp, 0);
  RenderOutput rest = render(*scene, pt, params(8, ck, true));
  EXPECT_EQ(rest.stats.resumedSpp, 3);
  EXPECT_EQ(rest.stats.spp, 8);
  EXPECT_EQ(rest.color.data, full.color.data);
  EXPECT_NE(half.color.data, full.color.data);
}

TEST(Checkpoint, ForeignOrDamagedCheckpointsAreRefused) {
  auto scene = test::loadTestScene("furnace.gltf");
  PathTracer pt(PathParams{});
  std::string ck = test::tempPath("foreign.ckpt");
  std::remove(ck.c_str());
  render(*scene, pt, params(2, ck, false));
  RenderParams other = params(4, ck, true);
  other.identity = "another render";
  EXPECT_THROW(render(*scene, pt, other), InputError);
  RenderParams size = params(4, ck, true);
  size.width = 8;
  EXPECT_THROW(render(*scene, pt, size), InputError);
  std::string data = test::readFile(ck);
  test::writeFile(ck, data.substr(0, data.size() / 2));
  try {
    render(*scene, pt, params(4, ck, true));
    FAIL() << "a truncated checkpoint was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(ck), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos);
  }
  test::writeFile(ck, "garbage");
  EXPECT_THROW(render(*scene, pt, params(4, ck, true)), InputError);
}

// Tampered checkpoints: the samples-done field set to INT_MAX (which once overflowed the pass
// loop), one flipped bit in the pixel sums, a NaN sum: each is refused as damaged.
TEST(Checkpoint, TamperedCheckpointsAreRefused) {
  auto scene = test::loadTestScene("furnace.gltf");
  PathTracer pt(PathParams{});
  std::string ck = test::tempPath("tampered.ckpt");
  std::remove(ck.c_str());
  render(*scene, pt, params(2, ck, false));
  const std::string good = test::readFile(ck);
  uint64_t idLen = 0;
  std::memcpy(&idLen, good.data() + 8, 8);
  const size_t doneAt = 16 + idLen + 4 + 4 + 1, sumsAt = doneAt + 4 + 8;
  auto expectDamaged = [&](std::string bad, const char* what) {
    SCOPED_TRACE(what);
    test::writeFile(ck, bad);
    try {
      render(*scene, pt, params(4, ck, true));
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("damaged"), std::string::npos) << e.what();
    }
  };
  std::string bad = good;
  int32_t big = 2147483647;
  std::memcpy(&bad[doneAt], &big, 4);
  expectDamaged(bad, "done = INT_MAX");
  bad = good;
  bad[sumsAt + 3] ^= 0x10;
  expectDamaged(bad, "a flipped bit");
  bad = good;
  double nan = std::nan("");
  std::memcpy(&bad[sumsAt], &nan, 8);
  expectDamaged(bad, "a NaN sum");
  // The untouched file still resumes.
  test::writeFile(ck, good);
  EXPECT_NO_THROW(render(*scene, pt, params(4, ck, true)));
}

TEST(Checkpoint, InterruptWritesTheImageSoFar) {
  std::string out = test::tempPath("interrupted.exr"), ck = test::tempPath("interrupted.ckpt");
  std::string cmd = "sh -c '" + std::string(VSLCUTS_CLI) +
                    " render builtin:cornell_box --method pt --time 60 --width 32 --height 32 -q --no-png -o " + out +
                    " --checkpoint " + ck + " & pid=$!; sleep 1.5; kill -INT $pid; wait $pid; echo exit=$?' 2>&1";
  std::string output = test::runShell(cmd, 90).output;
  EXPECT_NE(output.find("exit=130"), std::string::npos) << output;
  EXPECT_NE(output.find("interrupted"), std::string::npos) << output;
  Image img = readExr(out);
  EXPECT_EQ(img.width, 32);
  EXPECT_GT(img.meanLuminance(), 0.0);
  EXPECT_FALSE(test::readFile(ck).empty());
}

// Ctrl-C while the virtual lights are being traced (10^7 of them would take minutes): the run
// stops within a few seconds, says where, exits 130 and writes nothing.
TEST(Checkpoint, InterruptDuringPreparationStopsSoon) {
  std::string out = test::tempPath("interrupted_prep.exr");
  std::string cmd =
      "sh -c 'start=$(date +%s); " + std::string(VSLCUTS_CLI) +
      " render builtin:glossy_room --method vsl-cuts --lights 10000000 --width 16 --height 16 -q -o " + out +
      " & pid=$!; sleep 1; kill -INT $pid; wait $pid; echo exit=$? seconds=$(( $(date +%s) - start ))' 2>&1";
  std::string output = test::runShell(cmd, 90).output;
  EXPECT_NE(output.find("exit=130"), std::string::npos) << output;
  EXPECT_NE(output.find("interrupted during light tracing"), std::string::npos) << output;
  size_t s = output.find("seconds=");
  ASSERT_NE(s, std::string::npos) << output;
  EXPECT_LE(std::stoi(output.substr(s + 8)), 10) << output;
  EXPECT_FALSE(test::readFile(out).size() > 0) << "an image was written";
}
