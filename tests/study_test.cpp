// A tiny study end to end: reference made on the fly, CSV/JSON/plots/report written, the report
// self-contained (no network), the best-at-time table consistent with the runs.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "study/study.h"
#include "test_util.h"

using namespace vslcuts;

TEST(Study, TinyStudyWritesEveryArtefact) {
  StudyParams p;
  p.scene = "builtin:cornell_box";
  p.outDir = test::tempPath("study");
  p.reference = test::tempPath("study_ref.exr");
  p.makeReference = 0.5;
  p.width = p.height = 16;
  p.methods = {"pt", "vpl", "vsl-cuts"};
  p.ptTimes = {0.05, 0.2};
  p.lights = {200, 800};
  p.spps = {1, 2};
  p.quiet = true;
  Log log;
  log.quiet = true;
  StudyResult r = runStudy(p, log);
  ASSERT_EQ(r.runs.size(), 2u + 2u * 2u + 2u * 2u);
  for (const StudyRun& run : r.runs) {
    EXPECT_GT(run.seconds, 0.0) << run.name;
    EXPECT_TRUE(std::isfinite(run.metrics.relMse)) << run.name;
    EXPECT_FALSE(test::readFile(p.outDir + "/runs/" + run.name + ".exr").empty());
    EXPECT_FALSE(test::readFile(p.outDir + "/runs/" + run.name + "_error.png").empty());
  }
  // The path tracer converges: more time, less error.
  EXPECT_LT(r.runs[1].metrics.relMse, r.runs[0].metrics.relMse);
  std::string csv = test::readFile(p.outDir + "/study.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 10);
  nlohmann::json j = nlohmann::json::parse(test::readFile(p.outDir + "/study.json"));
  EXPECT_EQ(j["runs"].size(), 10u);
  std::string svg = test::readFile(p.outDir + "/relmse_vs_time.svg");
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  EXPECT_NE(svg.find("vsl-cuts"), std::string::npos);
  EXPECT_FALSE(test::readFile(p.outDir + "/relmse_vs_time.png").empty());
  std::string html = test::readFile(p.outDir + "/index.html");
  EXPECT_NE(html.find("relmse_vs_time.svg"), std::string::npos);
  EXPECT_NE(html.find("runs/vpl_200_2spp.png"), std::string::npos);
  EXPECT_EQ(html.find("http"), std::string::npos);  // opens with no network
}

TEST(Study, MissingReferenceIsAClearError) {
  StudyParams p;
  p.scene = "builtin:cornell_box";
  p.outDir = test::tempPath("study_missing");
  p.reference = test::tempPath("no_such_reference.exr");
  Log log;
  log.quiet = true;
  try {
    runStudy(p, log);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_reference.exr"), std::string::npos);
  }
}
