// Distributed renders over MPI (loopback, `mpiexec --oversubscribe -n 3`): the image equals one
// process's bit for bit whatever the rank and thread counts (pt, vsl, vsl-cuts, with AOVs and
// several passes), a checkpoint written by one rank count resumes under another, a 2-rank study
// has the one-process study's metrics, and a rank that fails to load the scene, dies or hangs
// ends the job with a non-zero exit, never a hang.
// Skipped with a message when the build has no MPI (-DVSLCUTS_MPI=ON).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "image/image.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

class Mpi : public ::testing::Test {
 protected:
  void SetUp() override {
#ifndef VSLCUTS_MPIEXEC
    GTEST_SKIP() << "MPI tests skipped: this build has no MPI (configure with -DVSLCUTS_MPI=ON, "
                    "Debian packages libopenmpi-dev openmpi-bin)";
#else
    if (!std::ifstream(VSLCUTS_MPIEXEC)) GTEST_SKIP() << "MPI tests skipped: " << VSLCUTS_MPIEXEC << " is missing";
    // CI containers run as root, which Open MPI refuses unless told.
    setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
    setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
#endif
  }
#ifdef VSLCUTS_MPIEXEC
  static std::string mpiexec(int ranks) {
    return std::string(VSLCUTS_MPIEXEC) + " --oversubscribe -n " + std::to_string(ranks) + " ";
  }
#endif
  static std::string cli() { return VSLCUTS_CLI; }
};

#ifdef VSLCUTS_MPIEXEC
size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST_F(Mpi, RenderEqualsOneProcessBitForBit) {
  struct Case {
    std::string method, args;
    int tiles;  // tile passes: 16x16 tiles of the image times passes of at most 8 samples
  };
  const Case cases[] = {
      {"pt", "builtin:cornell_box --width 40 --height 24 --spp 6", 3 * 2 * 1},
      {"vsl", "builtin:glossy_room --width 24 --height 24 --spp 2 --lights 1500", 2 * 2 * 1},
      // AOVs (the cut-size layer too), grouped samples and three passes (8 + 8 + 4).
      {"vsl-cuts", "builtin:glossy_room --width 36 --height 20 --spp 20 --lights 3000 --aovs", 3 * 2 * 3},
      // Progressive: three iterations, each with its own light set traced in shares by the ranks.
      {"vsl-cuts", "builtin:glossy_room --width 24 --height 24 --spp 2 --lights 1000 --iterations 3", 2 * 2 * 1 * 3},
      {"vpl-mrcs",
       "builtin:cornell_glossy --width 24 --height 24 --spp 1 --lights 800 --iterations 3 --rows 32 --clusters 60",
       2 * 2 * 1 * 3},
  };
  for (const Case& c : cases) {
    const std::string tag = c.method + (c.args.find("--iterations") != std::string::npos ? "_progressive" : "");
    std::string one = test::tempPath("mpi_one_" + tag + ".exr");
    std::string many = test::tempPath("mpi_many_" + tag + ".exr");
    std::string stats = test::tempPath("mpi_many_" + tag + ".json");
    std::string args = " render " + c.args + " --method " + c.method + " --seed 3 -q --no-png ";
    test::RunResult r1 = test::runCli(args + "--threads 2 -o " + one);
    ASSERT_EQ(r1.exitCode, 0) << r1.output;
    test::RunResult r3 = test::runShell(mpiexec(3) + cli() + args + "--threads 1 -o " + many + " --stats " + stats);
    ASSERT_EQ(r3.exitCode, 0) << r3.output;
    std::string a = test::readFile(one), b = test::readFile(many);
    ASSERT_GT(a.size(), 100u);
    EXPECT_TRUE(a == b) << c.method << ": the 3-rank EXR differs from the one-process EXR";
    nlohmann::json j = nlohmann::json::parse(test::readFile(stats));
    ASSERT_TRUE(j.contains("mpi")) << j.dump();
    EXPECT_EQ(j["mpi"]["ranks"], 3);
    ASSERT_EQ(j["mpi"]["per_rank"].size(), 3u);
    int tiles = 0;
    for (const auto& r : j["mpi"]["per_rank"]) tiles += r["tiles"].get<int>();
    EXPECT_EQ(tiles, c.tiles) << c.method << ": every tile pass is rendered exactly once";
    EXPECT_EQ(j["mpi"]["tiles"], c.tiles);
    if (c.method != "pt" && tag == c.method) {  // (progressive: the light sets are traced during the render)
      EXPECT_GT(j["mpi"]["per_rank"][1]["bytes_sent_prepare"].get<double>(), 0) << "light shares";
    }
  }
}

// A checkpoint of 2 ranks, resumed by 3, ends as one uninterrupted one-process render (the first
// part a multiple of the cut's sample group of 4, so that no group is split).
TEST_F(Mpi, CheckpointOfOneRankCountResumesUnderAnother) {
  std::string ck = test::tempPath("mpi_resume.ckpt");
  std::remove(ck.c_str());
  std::string full = test::tempPath("mpi_resume_full.exr"), part = test::tempPath("mpi_resume_part.exr"),
              rest = test::tempPath("mpi_resume_rest.exr");
  std::string args = " render builtin:glossy_room --method vsl-cuts --width 24 --height 24 --lights 2000 -q --no-png ";
  ASSERT_EQ(test::runCli(args + "--spp 12 -o " + full).exitCode, 0);
  test::RunResult a = test::runShell(mpiexec(2) + cli() + args + "--spp 4 -o " + part + " --checkpoint " + ck);
  ASSERT_EQ(a.exitCode, 0) << a.output;
  test::RunResult b =
      test::runShell(mpiexec(3) + cli() + args + "--spp 12 -o " + rest + " --checkpoint " + ck + " --resume");
  ASSERT_EQ(b.exitCode, 0) << b.output;
  Image x = readExr(full), y = readExr(rest);
  ASSERT_EQ(x.data.size(), y.data.size());
  EXPECT_TRUE(x.data == y.data) << "resumed distributed render differs from one uninterrupted render";
  EXPECT_FALSE(readExr(part).data == x.data);
}

// Ranks 1 and 2 cannot open their scene: one error naming the rank and the file, exit non-zero.
TEST_F(Mpi, SceneFailingOnSomeRanksEndsTheJobWithOneError) {
  std::string out = test::tempPath("mpi_fail.exr");
  std::string good = cli() + " render builtin:cornell_box --width 16 --height 16 -q -o " + out;
  std::string bad = cli() + " render /nonexistent/vslcuts_scene.gltf --width 16 --height 16 -q -o " + out;
  test::RunResult r = test::runShell(mpiexec(1) + good + " : -n 2 " + bad, 60);
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_LT(r.exitCode, 128) << "killed by the test's timeout: the job hung\n" << r.output;
  EXPECT_EQ(count(r.output, "vslcuts: error:"), 1u) << r.output;
  EXPECT_NE(r.output.find("rank 1: /nonexistent/vslcuts_scene.gltf"), std::string::npos) << r.output;
}

// A rank killed 2 s into a 40 s render ends the job at once (well before the test's 30 s
// limit; mpiexec itself exits with the killed rank's status).
TEST_F(Mpi, RankThatDiesEndsTheJob) {
  std::string out = test::tempPath("mpi_dies.exr");
  std::string args = " render builtin:cornell_box --method pt --time 40 --width 32 --height 32 -q --no-png -o " + out;
  auto t0 = std::chrono::steady_clock::now();
  test::RunResult r = test::runShell(mpiexec(2) + cli() + args + " : -n 1 timeout -s KILL 2 " + cli() + args, 30);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_LT(seconds, 20) << "the job went on after a rank died\n" << r.output;
}

// A rank that stops answering (SIGSTOP) ends the job after --mpi-timeout.
TEST_F(Mpi, RankThatHangsEndsTheJobAfterTheTimeout) {
  std::string out = test::tempPath("mpi_hangs.exr"), script = test::tempPath("mpi_hang.sh");
  std::string args =
      " render builtin:cornell_box --method pt --time 40 --width 32 --height 32 -q --no-png --mpi-timeout 3 -o " + out;
  test::writeFile(script, "#!/bin/sh\n" + cli() + args + " &\npid=$!\nsleep 1.5\nkill -STOP $pid\nwait $pid\n");
  test::RunResult r = test::runShell(mpiexec(2) + cli() + args + " : -n 1 sh " + script, 40);
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.exitCode, 128 + 9) << "killed by the test's timeout: the job hung\n" << r.output;
  EXPECT_NE(r.output.find("a rank has hung"), std::string::npos) << r.output;
}

// Ctrl-C on mpiexec: rank 0 writes the image so far.
TEST_F(Mpi, InterruptWritesTheImageSoFar) {
  std::string out = test::tempPath("mpi_interrupted.exr");
  std::remove(out.c_str());
  std::string cmd = "sh -c '" + mpiexec(3) + cli() +
                    " render builtin:cornell_box --method pt --time 60 --width 32 --height 32 -q --no-png -o " + out +
                    " & pid=$!; sleep 2; kill -INT $pid; wait $pid; echo exit=$?'";
  test::RunResult r = test::runShell(cmd, 50);
  EXPECT_NE(r.output.find("interrupted; the image so far"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("exit=0"), std::string::npos) << r.output;
  Image img = readExr(out);
  EXPECT_EQ(img.width, 32);
  EXPECT_GT(img.meanLuminance(), 0.0);
}

// A 2-rank study has the runs and metrics of the one-process study (fixed sample counts, so that
// the metrics repeat exactly; times differ).
TEST_F(Mpi, StudyOnTwoRanksEqualsOneProcess) {
  std::string ref = test::tempPath("mpi_study_ref.exr"), one = test::tempPath("mpi_study_one"),
              two = test::tempPath("mpi_study_two");
  std::remove(ref.c_str());
  std::string args = " study builtin:cornell_box --reference " + ref +
                     " --make-reference 0.3 --width 16 --height 16 --methods vpl,vsl-cuts --lights 150,300 -q ";
  // The 2-rank study first: it renders the missing reference on both ranks.
  test::RunResult b = test::runShell(mpiexec(2) + cli() + args + "--threads 1 --out " + two);
  ASSERT_EQ(b.exitCode, 0) << b.output;
  EXPECT_EQ(readExr(ref).width, 16);
  test::RunResult a = test::runCli(args + "--out " + one);
  ASSERT_EQ(a.exitCode, 0) << a.output;
  nlohmann::json x = nlohmann::json::parse(test::readFile(one + "/study.json"));
  nlohmann::json y = nlohmann::json::parse(test::readFile(two + "/study.json"));
  ASSERT_EQ(x["runs"].size(), 6u);
  ASSERT_EQ(y["runs"].size(), x["runs"].size());
  for (size_t i = 0; i < x["runs"].size(); ++i) {
    EXPECT_EQ(y["runs"][i]["name"], x["runs"][i]["name"]);
    for (const char* m : {"relmse", "rmse", "mare", "ssim", "mean_luminance_ratio"})
      EXPECT_EQ(y["runs"][i][m], x["runs"][i][m]) << x["runs"][i]["name"] << " " << m;
    EXPECT_FALSE(test::readFile(two + "/runs/" + x["runs"][i]["name"].get<std::string>() + ".exr").empty());
  }
}
#else
TEST_F(Mpi, Skipped) {}
#endif

}  // namespace
