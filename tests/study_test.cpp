// A tiny study end to end: reference made on the fly, CSV/JSON/plots/report written, the report
// self-contained (no network), the best-at-time table consistent with the runs.
#include "study/study.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "image/image.h"
#include "integrator/run.h"
#include "scene/builtin.h"
#include "test_util.h"

using namespace vslcuts;

TEST(Study, TinyStudyWritesEveryArtefact) {
  StudyParams p;
  p.scene = "builtin:cornell_box";
  p.outDir = test::tempPath("study");
  p.reference = test::tempPath("study_ref.exr");
  p.makeReference = 0.5;
  p.width = p.height = 16;
  p.methods = {"pt", "vpl", "vsl-cuts", "vsl-mrcs"};
  p.sweeps["--stochastic"] = {"false", "true"};
  p.sweeps["--rows"] = {"50"};
  p.sweeps["--clusters"] = {"20", "100"};
  p.ptTimes = {0.05, 0.2};
  p.lights = {200, 800};
  p.spps = {1, 2};
  p.quiet = true;
  Log log;
  log.quiet = true;
  StudyResult r = runStudy(p, log);
  // pt: 2 times; vpl: 2 light counts x 2 spp; cuts: x 2 (deterministic, stochastic); MRCS: x 2 clusters.
  const size_t runs = 2u + 2u * 2u + 2u * 2u * 2u + 2u * 2u * 2u;
  ASSERT_EQ(r.runs.size(), runs);
  for (const StudyRun& run : r.runs) {
    EXPECT_GT(run.seconds, 0.0) << run.name;
    EXPECT_TRUE(std::isfinite(run.metrics.relMse)) << run.name;
    EXPECT_FALSE(test::readFile(p.outDir + "/runs/" + run.name + ".exr").empty());
    EXPECT_FALSE(test::readFile(p.outDir + "/runs/" + run.name + "_error.png").empty());
  }
  // The path tracer converges: more time, less error.
  EXPECT_LT(r.runs[1].metrics.relMse, r.runs[0].metrics.relMse);
  std::string csv = test::readFile(p.outDir + "/study.csv");
  EXPECT_EQ(size_t(std::count(csv.begin(), csv.end(), '\n')), 1 + runs);
  nlohmann::json j = nlohmann::json::parse(test::readFile(p.outDir + "/study.json"));
  ASSERT_EQ(j["runs"].size(), runs);
  for (const auto& run : j["runs"]) {
    EXPECT_TRUE(run["warnings"].is_array());
    EXPECT_TRUE(run["stats"].contains("counters"));
  }
  // The MRCS runs carry their clustering figures, the cut runs theirs.
  EXPECT_EQ(j["runs"][runs - 1]["stats"]["many_light"]["mrcs"]["rows"], 50);
  EXPECT_TRUE(j["runs"][6]["stats"].contains("cut"));
  std::string svg = test::readFile(p.outDir + "/relmse_vs_time.svg");
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  for (const char* curve : {"vsl-cuts", "vsl-cuts stochastic", "vsl-mrcs c20", "vsl-mrcs c100", "vpl", "pt"})
    EXPECT_NE(svg.find(curve), std::string::npos) << curve;
  EXPECT_FALSE(test::readFile(p.outDir + "/relmse_vs_time.png").empty());
  std::string html = test::readFile(p.outDir + "/index.html");
  EXPECT_NE(html.find("relmse_vs_time.svg"), std::string::npos);
  EXPECT_NE(html.find("runs/vpl_200_2spp.png"), std::string::npos);
  EXPECT_NE(html.find("runs/vsl-mrcs_800_r50_c100_2spp.png"), std::string::npos);
  EXPECT_NE(html.find("relMSE at equal time"), std::string::npos);
  EXPECT_NE(html.find("<th>vsl-mrcs c100</th>"), std::string::npos);
  EXPECT_EQ(html.find("http"), std::string::npos);  // opens with no network
  // Every other run against the path tracer at equal error, in the JSON and the report.
  for (const auto& run : j["runs"]) {
    if (run["method"] == "pt") {
      EXPECT_FALSE(run.contains("speedup_vs_pt"));
      continue;
    }
    ASSERT_TRUE(run.contains("pt_seconds_at_equal_error")) << run["name"];
    EXPECT_GT(run["pt_seconds_at_equal_error"].get<double>(), 0.0);
    EXPECT_NEAR(run["speedup_vs_pt"].get<double>(),
                run["pt_seconds_at_equal_error"].get<double>() / run["seconds"].get<double>(), 1e-9);
  }
  EXPECT_NE(html.find("Against the path tracer at equal error"), std::string::npos);
}

// The path tracer's time at equal error: exact on a 1/t curve inside and outside its runs, log-log
// between runs of another rate, extrapolation flagged, NaN without runs.
TEST(Study, TimeForErrorInterpolatesAndExtrapolatesByOneOverT) {
  std::vector<std::pair<double, double>> oneOverT = {{4, 2.0}, {16, 0.5}, {64, 0.125}};  // relMSE x t = 8
  bool ext = true;
  EXPECT_NEAR(timeForError(oneOverT, 1.0, &ext), 8.0, 1e-9);
  EXPECT_FALSE(ext);
  EXPECT_NEAR(timeForError(oneOverT, 0.01, &ext), 800.0, 1e-6);  // past the grid
  EXPECT_TRUE(ext);
  EXPECT_NEAR(timeForError(oneOverT, 4.0, &ext), 2.0, 1e-9);  // before it
  EXPECT_TRUE(ext);
  EXPECT_NEAR(timeForError(oneOverT, 0.125, &ext), 64.0, 1e-9);
  EXPECT_FALSE(ext);
  // relMSE ~ 1/t^2 between the runs: log-log interpolation follows it exactly.
  std::vector<std::pair<double, double>> square = {{64, 1.0 / 4096}, {1, 1.0}};  // unsorted on purpose
  EXPECT_NEAR(timeForError(square, 1.0 / 64, &ext), 8.0, 1e-9);
  EXPECT_TRUE(std::isnan(timeForError({}, 0.1)));
  EXPECT_TRUE(std::isnan(timeForError(oneOverT, 0.0)));
  EXPECT_TRUE(errorFallsWithTime(oneOverT));
  EXPECT_TRUE(errorFallsWithTime(square));
}

// A path tracer whose later run has fireflies (the Sponza study: 0.0009 at 2 s, 0.0004 at 8 s,
// 0.0028 at 32 s): the time for an error is when the curve first reaches it, never taken from the
// noisier later run, and the curve is flagged as not falling.
TEST(Study, TimeForErrorTakesTheEarliestRunAtOrBelow) {
  std::vector<std::pair<double, double>> fireflies = {{2, 0.0009}, {8, 0.0004}, {32, 0.0028}};
  bool ext = false;
  EXPECT_NEAR(timeForError(fireflies, 0.0152, &ext), 2 * 0.0009 / 0.0152, 1e-12);  // before the first run
  EXPECT_TRUE(ext);
  EXPECT_NEAR(timeForError(fireflies, 0.0009, &ext), 2.0, 1e-12);
  EXPECT_FALSE(ext);
  // Between 2 s and 8 s (log-log), not between 8 s and 32 s.
  const double t = timeForError(fireflies, 0.0006, &ext);
  EXPECT_FALSE(ext);
  EXPECT_NEAR(std::log(t / 2) / std::log(8.0 / 2), std::log(0.0006 / 0.0009) / std::log(0.0004 / 0.0009), 1e-9);
  // Never reached: 1/t on from the lowest error (8 s), not from the last run.
  EXPECT_NEAR(timeForError(fireflies, 0.0001, &ext), 8 * 0.0004 / 0.0001, 1e-9);
  EXPECT_TRUE(ext);
  EXPECT_FALSE(errorFallsWithTime(fireflies));
}

// Progressive runs in a study: one run per configuration with a curve of its iterations, marked
// in the JSON and named in the plot.
TEST(Study, ProgressiveRunsGiveCurves) {
  StudyParams p;
  p.scene = "builtin:cornell_glossy";
  p.outDir = test::tempPath("study_progressive");
  p.reference = test::tempPath("study_progressive_ref.exr");
  p.makeReference = 0.3;
  p.width = p.height = 16;
  p.methods = {"pt", "vsl-cuts"};
  p.sweeps["--stochastic"] = {"false"};
  // Direct light sampled: through the cut (the progressive default) each iteration would also
  // build the 4,096 emitter samples into its tree, 14x its 300 lights, and under the sanitizer
  // only one iteration would fit in the budget.
  p.options["--direct"] = "sample";
  p.ptTimes = {0.05, 0.2};
  p.lights = {300};
  p.spps = {1};
  p.progressiveTime = 1.0;
  p.quiet = true;
  Log log;
  log.quiet = true;
  StudyResult r = runStudy(p, log);
  ASSERT_EQ(r.runs.size(), 4u);
  const StudyRun& prog = r.runs[3];
  EXPECT_TRUE(prog.progressive);
  EXPECT_FALSE(r.runs[2].progressive);
  ASSERT_GE(prog.iterationCurve.size(), 2u);
  for (size_t i = 1; i < prog.iterationCurve.size(); ++i)
    EXPECT_GT(prog.iterationCurve[i].first, prog.iterationCurve[i - 1].first);
  EXPECT_NEAR(prog.iterationCurve.back().second, std::max(prog.metrics.relMse, 1e-12), 1e-9 * prog.metrics.relMse);
  EXPECT_EQ(prog.params["iterations"].get<size_t>(), prog.iterationCurve.size());
  nlohmann::json j = nlohmann::json::parse(test::readFile(p.outDir + "/study.json"));
  EXPECT_TRUE(j["runs"][3]["progressive"].get<bool>());
  EXPECT_EQ(j["runs"][3]["iteration_curve"].size(), prog.iterationCurve.size());
  EXPECT_FALSE(j["runs"][2]["progressive"].get<bool>());
  EXPECT_TRUE(j.contains("pt_error_falls_with_time"));
  std::string svg = test::readFile(p.outDir + "/relmse_vs_time.svg");
  EXPECT_NE(svg.find("vsl-cuts progressive 300 lights"), std::string::npos);
}

// A study's run goes through the render's pipeline (integrator/run.h): `auto` in a progressive
// run plans for the study's time budget, its pilot choosing what `render --time` chooses (and not
// one light set's worth, as when the study set its parameters by hand), and the run's params are
// render's (scene, size, sampler, interruption).
TEST(Study, AutoPlansForTheStudysBudgetAsRenderDoes) {
  StudyParams p;
  p.scene = "builtin:cornell_box";
  p.outDir = test::tempPath("study_auto");
  p.reference = test::tempPath("study_auto_ref.exr");
  p.makeReference = 0.2;
  p.width = 24, p.height = 16;
  p.methods = {"auto"};
  p.sweeps["--stochastic"] = {"false"};
  p.lights = {300};
  p.spps = {1};
  p.progressiveTime = 0.5;
  p.threads = 2;
  p.quiet = true;
  Log log;
  log.quiet = true;
  StudyResult r = runStudy(p, log);
  ASSERT_EQ(r.runs.size(), 2u);
  const StudyRun& prog = r.runs[1];
  ASSERT_TRUE(prog.progressive);
  ASSERT_TRUE(prog.stats.contains("auto")) << prog.stats.dump();

  // The same run as `render --method auto --lights 300 --spp 1 --time 0.5 --seed 1 --width 24
  // --height 16` makes it.
  std::unique_ptr<Scene> scene = loadSceneArg(p.scene, log, p.load);
  MethodParams mp;
  mp.method = "auto";
  mp.trace.count = 300;
  RenderParams rp;
  rp.width = 24, rp.height = 16, rp.spp = 1, rp.timeBudget = 0.5, rp.seed = 1, rp.threads = 2, rp.quiet = true;
  const bool progressive = resolveRun(*scene, mp, rp, 0);
  ASSERT_TRUE(progressive);
  RunOutcome own = prepareAndRender(*scene, mp, rp, progressive, p.radiusAlpha);
  ASSERT_TRUE(own.prepare.contains("auto"));
  const nlohmann::json& mine = prog.stats["auto"]["estimators"];
  const nlohmann::json& render = own.prepare["auto"]["estimators"];
  for (const char* e : {"A", "B"}) EXPECT_EQ(mine[e]["predicted_iterations"], render[e]["predicted_iterations"]) << e;
  EXPECT_EQ(prog.stats["auto"]["pilot_pixels"], own.prepare["auto"]["pilot_pixels"]);
  EXPECT_EQ(prog.params["time_budget"].get<double>(), 0.5);
  EXPECT_EQ(prog.params["scene"], scene->name);
  EXPECT_EQ(prog.params["width"], 24);
  EXPECT_EQ(prog.params["height"], 16);
  EXPECT_EQ(prog.params["sampler"], "sobol");
  EXPECT_EQ(prog.params["interrupted"], false);
  EXPECT_EQ(prog.stats["interrupted"], false);  // the record's schema, as render --stats
  EXPECT_EQ(prog.params["resumed_spp"], 0);
}

// The render-level options reach every run of a study (the path tracer's too), as render's
// --max-depth, --rr-depth and --sampler.
TEST(Study, RenderOptionsReachEveryRun) {
  StudyParams p;
  p.scene = "builtin:cornell_box";
  p.outDir = test::tempPath("study_depth");
  p.reference = test::tempPath("study_depth_ref.exr");
  p.makeReference = 0.1;
  p.width = p.height = 12;
  p.methods = {"pt", "vpl"};
  p.ptTimes = {0.05};
  p.lights = {100};
  p.spps = {1};
  p.path.maxDepth = 1;
  p.path.rrDepth = 2;
  p.sampler = SamplerKind::Independent;
  p.quiet = true;
  Log log;
  log.quiet = true;
  StudyResult r = runStudy(p, log);
  ASSERT_EQ(r.runs.size(), 2u);
  for (const StudyRun& run : r.runs) {
    EXPECT_EQ(run.params["max_depth"], 1) << run.name;
    EXPECT_EQ(run.params["rr_depth"], 2) << run.name;
    EXPECT_EQ(run.params["sampler"], "independent") << run.name;
  }
}

// The grid comes from the registry rows: a sweep given (tree samples) replaces the row's, the
// rows' own sweeps apply otherwise (deterministic and stochastic cuts), options given once reach
// the runs whose methods use them and no others, and a name no method has is refused.
TEST(Study, SweepsAndOptionsComeFromTheRows) {
  StudyParams p;
  p.scene = "builtin:cornell_glossy";
  p.outDir = test::tempPath("study_rows");
  p.reference = test::tempPath("study_rows_ref.exr");
  p.makeReference = 0.2;
  p.width = p.height = 12;
  p.methods = {"vsl-tree", "vpl-cuts"};
  p.sweeps["--tree-samples"] = {"1", "4"};
  p.options["--max-cut"] = "50";
  p.options["--clamp-distance"] = "0.02";
  p.lights = {200};
  p.spps = {1};
  p.quiet = true;
  Log log;
  log.quiet = true;
  StudyResult r = runStudy(p, log);
  ASSERT_EQ(r.runs.size(), 4u);
  const char* names[] = {"vsl-tree_200_k1", "vsl-tree_200_k4", "vpl-cuts_200_e0.02", "vpl-cuts_200_e0.02_stoch"};
  const char* curves[] = {"vsl-tree k1", "vsl-tree k4", "vpl-cuts", "vpl-cuts stochastic"};
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(r.runs[k].name, names[k]);
    EXPECT_EQ(r.runs[k].curve, curves[k]);
  }
  EXPECT_EQ(r.runs[0].params["tree_samples"], 1);
  EXPECT_EQ(r.runs[1].params["tree_samples"], 4);
  EXPECT_FALSE(r.runs[0].params.contains("clamp_distance"));  // a VSL method: not its option
  EXPECT_FALSE(r.runs[0].params.contains("max_cut"));
  for (size_t k : {2u, 3u}) {
    EXPECT_EQ(r.runs[k].params["max_cut"], 50);
    EXPECT_FLOAT_EQ(r.runs[k].params["clamp_distance"].get<float>(), 0.02f);
  }
  EXPECT_EQ(r.runs[3].params["stochastic"], true);

  for (auto bad : {std::make_pair(std::string("--no-such-option"), std::string("1")),
                   std::make_pair(std::string("--max-cut"), std::string("1.5"))}) {
    StudyParams q = p;
    q.options = {{bad.first, bad.second}};
    try {
      runStudy(q, log);
      ADD_FAILURE() << bad.first << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(bad.first), std::string::npos) << e.what();
    }
  }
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

namespace {
StudyParams fixedGrid(const std::string& out, const std::string& ref) {
  StudyParams p;
  p.scene = "builtin:cornell_box";
  p.outDir = out;
  p.reference = ref;
  p.makeReference = 0.3;
  p.width = p.height = 16;
  p.methods = {"vpl", "vsl-cuts"};  // fixed sample counts: the metrics repeat exactly
  p.lights = {150, 300};
  p.quiet = true;
  return p;
}
}  // namespace

// Three shards (written into two folders) merge into the study one run of the grid writes.
TEST(Study, ShardsMergeIntoTheSameStudy) {
  Log log;
  log.quiet = true;
  std::string ref = test::tempPath("shard_ref.exr");
  std::remove(ref.c_str());
  StudyResult whole = runStudy(fixedGrid(test::tempPath("shard_whole"), ref), log);
  ASSERT_EQ(whole.runs.size(), 2u + 2u * 2u);
  std::string a = test::tempPath("shard_a"), b = test::tempPath("shard_b");
  for (int k = 1; k <= 3; ++k) {
    StudyParams p = fixedGrid(k == 2 ? b : a, ref);
    p.shard = k, p.shards = 3;
    StudyResult part = runStudy(p, log);
    EXPECT_EQ(part.runs.size(), 2u) << "shard " << k;
  }
  // A missing shard is named.
  StudyParams m = fixedGrid(test::tempPath("shard_merged"), ref);
  try {
    mergeStudies(m, {a}, log);
    FAIL() << "merged with shard 2 missing";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("shards missing: 2 of 3"), std::string::npos) << e.what();
  }
  StudyResult merged = mergeStudies(m, {a, b}, log);
  ASSERT_EQ(merged.runs.size(), whole.runs.size());
  for (size_t i = 0; i < whole.runs.size(); ++i) {
    EXPECT_EQ(merged.runs[i].name, whole.runs[i].name);
    EXPECT_EQ(merged.runs[i].metrics.relMse, whole.runs[i].metrics.relMse) << whole.runs[i].name;
    EXPECT_EQ(merged.runs[i].metrics.ssim, whole.runs[i].metrics.ssim) << whole.runs[i].name;
    EXPECT_FALSE(test::readFile(m.outDir + "/runs/" + whole.runs[i].name + ".png").empty());
  }
  nlohmann::json j = nlohmann::json::parse(test::readFile(m.outDir + "/study.json"));
  EXPECT_EQ(j["runs"].size(), whole.runs.size());
  EXPECT_FALSE(test::readFile(m.outDir + "/index.html").empty());
  EXPECT_FALSE(test::readFile(m.outDir + "/relmse_vs_time.svg").empty());
  // A shard twice (the same folder given twice) is refused.
  EXPECT_THROW(mergeStudies(m, {a, b, a}, log), InputError);
  // Merging into a shard's own folder, spelled differently, keeps its images (no self-copy).
  StudyParams into = fixedGrid(a + "/", ref);
  StudyResult again = mergeStudies(into, {a, b}, log);
  for (const StudyRun& r : again.runs) EXPECT_GT(test::readFile(a + "/runs/" + r.name + ".png").size(), 8u) << r.name;
  // Another reference than the shards were scored against is refused.
  Image other = readExr(ref);
  for (float& v : other.data) v *= 2;
  std::string otherRef = test::tempPath("shard_other_ref.exr");
  writeExr(otherRef, {{"", {"R", "G", "B"}, &other}}, {});
  StudyParams wrong = fixedGrid(test::tempPath("shard_wrong"), otherRef);
  try {
    mergeStudies(wrong, {a, b}, log);
    FAIL() << "merged against another reference";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is not the reference shard"), std::string::npos) << e.what();
  }
  // Shards never make the reference themselves (each would make its own).
  StudyParams noRef = fixedGrid(test::tempPath("shard_noref"), test::tempPath("shard_missing_ref.exr"));
  noRef.shard = 1, noRef.shards = 2;
  EXPECT_THROW(runStudy(noRef, log), InputError);
}
