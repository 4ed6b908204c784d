// Matrix row-column sampling (integrator/gather_mrcs.h): the clustering on synthetic reduced
// matrices (every column in one cluster, zero columns in clusters of their own chosen by power,
// weights total / own norm or power, unbiased for any pixel, degenerate inputs), brute force when there are as many
// clusters as lights, and the image unbiased over the representative choice (Student's t over seeds).
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/rng.h"
#include "image/metrics.h"
#include "integrator/gather_mrcs.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

// m columns of R rows: a few families of similar columns, every fifth column zero.
std::vector<float> syntheticColumns(size_t m, size_t R, uint64_t seed) {
  Rng rng = Rng::forKey(seed, 1);
  std::vector<float> c(m * R, 0.0f);
  for (size_t j = 0; j < m; ++j) {
    if (j % 5 == 0) continue;
    size_t family = j % 7;
    float scale = 0.1f + 4.0f * rng.uniform();
    for (size_t r = 0; r < R; ++r)
      c[j * R + r] = scale * (1.0f + std::sin(float(family * r) * 0.7f)) + 0.05f * rng.uniform();
  }
  return c;
}

double norm(const std::vector<float>& c, size_t R, uint32_t j) {
  double s = 0;
  for (size_t r = 0; r < R; ++r) s += double(c[j * R + r]) * c[j * R + r];
  return std::sqrt(s);
}

// Positions in the unit cube and powers in [0.5, 1.5) for m synthetic lights.
void syntheticLights(size_t m, uint64_t seed, std::vector<Vec3>& position, std::vector<double>& power) {
  Rng rng = Rng::forKey(seed, 2);
  position.resize(m), power.resize(m);
  for (size_t j = 0; j < m; ++j) {
    position[j] = Vec3(rng.uniform(), rng.uniform(), rng.uniform());
    power[j] = 0.5 + rng.uniform();
  }
}

}  // namespace

TEST(Mrcs, ClustersPartitionEveryColumnAndWeightByNormOrPower) {
  const size_t m = 500, R = 24;
  std::vector<float> cols = syntheticColumns(m, R, 3);
  std::vector<Vec3> pos;
  std::vector<double> power;
  syntheticLights(m, 4, pos, power);
  for (size_t C : {size_t(1), size_t(7), size_t(60), size_t(399)}) {
    MrcsClustering cl = mrcsCluster(cols, R, C, 11, pos, power);
    EXPECT_EQ(cl.zeroColumns, m / 5) << C;
    EXPECT_LE(cl.clusters.size(), C);
    EXPECT_GE(cl.clusters.size(), std::min<size_t>(C, 7)) << "fewer clusters than families";
    // The zero columns get their share of the power times 3 / rows in clusters, one at least
    // (a single cluster stays with the seen columns).
    double zeroPower = 0, total = 0;
    for (size_t j = 0; j < m; ++j) total += power[j], zeroPower += j % 5 == 0 ? power[j] : 0.0;
    EXPECT_EQ(cl.unseenClusters,
              C == 1 ? 0 : std::clamp<size_t>(size_t(std::lround(3.0 / R * C * zeroPower / total)), 1, C - 1))
        << C;
    std::set<uint32_t> seen;
    for (const auto& c : cl.clusters) {
      ASSERT_FALSE(c.members.empty());
      double total = 0;
      for (uint32_t j : c.members) {
        EXPECT_EQ(j % 5 == 0, c.unseen) << "a zero column in a seen cluster, or the reverse";
        EXPECT_TRUE(seen.insert(j).second) << "column " << j << " in two clusters";
        total += c.unseen ? power[j] : norm(cols, R, j);
      }
      // The weight is the cluster's total over the representative's own (norm, or power when unseen).
      double own = c.unseen ? power[c.representative] : norm(cols, R, c.representative);
      EXPECT_GT(own, 0.0);
      EXPECT_NE(std::find(c.members.begin(), c.members.end(), c.representative), c.members.end());
      EXPECT_NEAR(c.weight, c.members.size() == 1 ? 1.0 : total / own, 1e-9 * c.weight);
    }
    EXPECT_EQ(seen.size(), C == 1 ? m - m / 5 : m) << C;
  }
}

// For any pixel (any values g_j of the lights, zero columns included) the clusters' estimate
// sum_c w_c g_rep(c) is unbiased over the seeds. H0: E[estimate - sum_j g_j] = 0; two-sided
// Student's t over 400 seeds at 0.1% (|t| < 3.32). Without the unseen clusters the same test
// fails: the zero columns hold a fifth of sum g here, and the test checks that their omission
// is rejected.
TEST(Mrcs, EstimateIsUnbiasedForLightsTheRowsMiss) {
  const size_t m = 500, R = 24, C = 60;
  std::vector<float> cols = syntheticColumns(m, R, 6);
  std::vector<Vec3> pos;
  std::vector<double> power;
  syntheticLights(m, 7, pos, power);
  Rng rng = Rng::forKey(8, 3);
  std::vector<double> g(m);
  double truth = 0;
  for (size_t j = 0; j < m; ++j) truth += g[j] = rng.uniformDouble();
  const int K = 400;
  std::vector<double> d[2];
  for (int k = 0; k < K; ++k) {
    MrcsClustering cl = mrcsCluster(cols, R, C, uint64_t(k), pos, power);
    double all = 0, seenOnly = 0;
    for (const auto& c : cl.clusters) {
      all += c.weight * g[c.representative];
      if (!c.unseen) seenOnly += c.weight * g[c.representative];
    }
    d[0].push_back(all - truth);
    d[1].push_back(seenOnly - truth);
  }
  double t[2];
  for (int v = 0; v < 2; ++v) {
    const test::SeedStats st = test::meanAndError(d[v]);
    ASSERT_GT(st.sd, 0.0) << "the choice made no difference: the test cannot fail";
    t[v] = st.mean / st.se;
  }
  EXPECT_LT(std::abs(t[0]), 3.32) << "with the unseen clusters";
  EXPECT_GT(std::abs(t[1]), 3.32) << "dropping the unseen lights must be rejected";
}

TEST(Mrcs, SplittingLowersTheTotalCost) {
  // More clusters from the same start can only split further: the summed cost falls.
  const size_t m = 400, R = 16;
  std::vector<float> cols = syntheticColumns(m, R, 5);
  std::vector<Vec3> pos;
  std::vector<double> power;
  syntheticLights(m, 5, pos, power);
  auto total = [&](size_t C) {
    double s = 0;
    for (const auto& c : mrcsCluster(cols, R, C, 2, pos, power).clusters) s += c.cost;
    return s;
  };
  double c30 = total(30), c300 = total(300);
  EXPECT_LT(c300, c30);
  EXPECT_GE(c300, 0.0);
}

TEST(Mrcs, DegenerateInputsGiveAClearResult) {
  const size_t R = 8;
  // All rows zero: nothing to render, every column counted as zero.
  std::vector<float> zeros(50 * R, 0.0f);
  std::vector<Vec3> pos;
  std::vector<double> power;
  syntheticLights(50, 1, pos, power);
  // All rows zero: every cluster follows position and power, and together they hold every light.
  MrcsClustering z = mrcsCluster(zeros, R, 10, 1, pos, power);
  EXPECT_EQ(z.zeroColumns, 50u);
  EXPECT_EQ(z.clusters.size(), 10u);
  EXPECT_EQ(z.unseenClusters, 10u);
  size_t members = 0;
  for (const auto& c : z.clusters) members += c.members.size();
  EXPECT_EQ(members, 50u);
  // Black lights in zero columns: nothing to render.
  EXPECT_TRUE(mrcsCluster(zeros, R, 10, 1, pos, std::vector<double>(50, 0.0)).clusters.empty());
  // More clusters than lights: one light per cluster, weight 1, zero columns included.
  std::vector<float> cols = syntheticColumns(20, R, 9);
  MrcsClustering one = mrcsCluster(cols, R, 1000, 1, pos, power);
  ASSERT_EQ(one.clusters.size(), 20u);
  for (size_t j = 0; j < 20; ++j) {
    EXPECT_EQ(one.clusters[j].representative, j);
    EXPECT_EQ(one.clusters[j].weight, 1.0);
  }
  // No columns at all, or no rows.
  EXPECT_TRUE(mrcsCluster({}, R, 10, 1, {}, {}).clusters.empty());
  EXPECT_TRUE(mrcsCluster(cols, 0, 10, 1, pos, power).clusters.empty());
}

TEST(Mrcs, AsManyClustersAsLightsIsBruteForceBitForBit) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  for (const char* kind : {"vpl", "vsl"}) {
    MethodParams bf;
    bf.method = kind;
    bf.trace.count = 300;
    bf.trace.seed = 4;
    MethodParams mr = bf;
    mr.method = std::string(kind) + "-mrcs";
    mr.many.mrcs.rows = 16;
    mr.many.mrcs.clusters = 100000;
    RenderOutput a = test::renderMethod(*scene, bf, 16, 2, 1), b = test::renderMethod(*scene, mr, 16, 2, 1);
    ASSERT_EQ(a.color.data.size(), b.color.data.size());
    size_t differ = 0;
    for (size_t i = 0; i < a.color.data.size(); ++i) differ += a.color.data[i] != b.color.data[i];
    EXPECT_EQ(differ, 0u) << kind;
  }
}

// With fewer clusters than lights the image is an unbiased estimate of brute force on the same
// lights over the representative choice (and the rows' jitter): with 64 rows every light reaches
// some row (checked: no zero columns); with 3 rows many reach none, and their clusters, chosen by
// power, keep the estimate unbiased. VPLs without clamping make each pair deterministic, so seeds
// differ only in the choices. The near field (the default) splits each cluster per pixel into
// members evaluated themselves and a representative for the rest, and must stay unbiased.
// H0: E[mean(MRCS) - mean(brute)] = 0; two-sided Student's t with
// 63 degrees of freedom at 0.1% (|t| < 3.39); a 5% bias of the weights gives t = 4.5 (measured).
// The tolerance, 3.39 standard errors, stays under 5% of the brute-force mean (measured 0.4% with
// 64 rows, 2.2% with 3), so that a 5% bias of the image mean fails.
TEST(Mrcs, UnbiasedOverRepresentativeChoices) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_box", log);
  MethodParams bf;
  bf.method = "vpl";
  bf.trace.count = 400;
  bf.trace.seed = 4;
  bf.many.vpl.clampMode = ClampMode::None;
  bf.many.vpl.diffuseEmission = false;
  const int size = 12;
  double brute = test::renderMethod(*scene, bf, size, 1, 2).color.meanLuminance();
  for (int rows : {64, 3}) {
    const int K = 64;
    std::vector<double> diffs;
    double zeroShare = 0;
    for (int k = 0; k < K; ++k) {
      MethodParams mr = bf;
      mr.method = "vpl-mrcs";
      mr.many.mrcs.rows = rows;
      mr.many.mrcs.clusters = 48;
      mr.many.mrcs.seed = uint64_t(k);
      nlohmann::json prep;
      double d = test::renderMethod(*scene, mr, size, 1, 2, &prep).color.meanLuminance() - brute;
      if (rows == 64) {
        ASSERT_EQ(prep["mrcs"]["zero_columns"], 0) << "a light reaches no row: the test's premise fails";
      }
      zeroShare += prep["mrcs"]["zero_column_flux_share"].get<double>() / K;
      ASSERT_LE(prep["mrcs"]["clusters"].get<int>(), 48);
      ASSERT_GT(prep["mrcs"]["clusters_with_near_field"].get<int>(), 0) << "the near field's split is not tested";
      diffs.push_back(d);
    }
    if (rows == 3) {
      EXPECT_GT(zeroShare, 0.1) << "the rows miss too few lights for the test to mean anything";
    }
    const test::SeedStats st = test::meanAndError(diffs);
    ASSERT_GT(st.sd, 0.0) << "the representative choice made no difference: the test cannot fail";
    const double t = st.mean / st.se, tol = 3.39 * st.se;
    EXPECT_LT(tol, 0.05 * brute) << rows << " rows: a 5% bias would pass";
    EXPECT_LT(std::abs(t), 3.39) << rows << " rows: mean difference " << st.mean << " of " << brute << ", sd " << st.sd
                                 << ", unseen flux " << zeroShare;
  }
}

TEST(Mrcs, StatsReportRowsClustersAndPhasesForAnyThreadCount) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  MethodParams mp;
  mp.method = "vsl-mrcs";
  mp.trace.count = 1500;
  mp.trace.seed = 4;
  mp.many.mrcs.rows = 40;
  mp.many.mrcs.clusters = 200;
  nlohmann::json prep;
  RenderOutput one = test::renderMethod(*scene, mp, 16, 1, 3, &prep, 1);
  RenderOutput two = test::renderMethod(*scene, mp, 16, 1, 3, nullptr, 2);
  EXPECT_EQ(prep["mrcs"]["rows"], 40);
  EXPECT_LE(prep["mrcs"]["clusters"].get<int>(), 200);
  EXPECT_GT(prep["mrcs"]["clusters"].get<int>(), 100);
  EXPECT_GT(prep["mrcs"]["row_pairs"].get<uint64_t>(), 0u);
  EXPECT_TRUE(prep["mrcs"].contains("time_rows") && prep["mrcs"].contains("time_clustering"));
  size_t differ = 0;
  for (size_t i = 0; i < one.color.data.size(); ++i) differ += one.color.data[i] != two.color.data[i];
  EXPECT_EQ(differ, 0u) << "the clustering depends on the thread count";
}

// At a fixed cluster count the error against brute force on the same lights must not grow with
// the light count. Without the near field it does: each representative carries its cluster's flux
// in its own sphere, which shrinks as the lights get denser (splotches next to it, sharper
// highlights on glossy receivers). With the near field (members within the cluster's spread are
// evaluated themselves) and the cluster's spread as the sphere beyond it, both scales follow the
// cluster, not the light count. Glossy room, 16x16, 2 spp, 100 rows and clusters, 2,000 against
// 20,000 VSLs, eight seeds (fixed: the figures are deterministic); the statistic is the mean over
// the seeds of log(relMSE at 20,000 / relMSE at 2,000), paired by seed.
TEST(Mrcs, NearFieldKeepsTheErrorAsLightsGrow) {
  VSLCUTS_STATISTICS_ONLY_IN_RELEASE();
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("glossy_room", log);
  // The reference is the brute force on the same light set and camera samples: a VSL pair's
  // random numbers are keyed by its shading point and light, so what differs is the clustering
  // and the representatives' own noise, weighted by their clusters.
  auto renderSet = [&](MethodParams mp, uint64_t seed) {
    mp.trace.seed = seed;
    return test::renderMethod(*scene, mp, 16, 2, seed).color;
  };
  constexpr int kSeeds = 8;
  double logRise[2] = {0, 0}, mean[2] = {0, 0};  // [near field on, off]
  for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
    double e[2][2];
    for (int k = 0; k < 2; ++k) {
      MethodParams bf;
      bf.method = "vsl";
      bf.trace.count = k == 0 ? 2000 : 20000;
      Image ref = renderSet(bf, seed);
      for (int near = 0; near < 2; ++near) {
        MethodParams mr = bf;
        mr.method = "vsl-mrcs";
        mr.many.mrcs.rows = 100;
        mr.many.mrcs.clusters = 100;
        mr.many.mrcs.nearField = near == 0 ? 1.0f : 0.0f;
        mr.many.mrcs.clusterSpheres = near == 0;
        ImageMetrics m = compareImages(renderSet(mr, seed), ref);
        e[near][k] = m.relMse;
        mean[near] += m.meanRatio / (2 * kSeeds);
      }
    }
    for (int near = 0; near < 2; ++near) logRise[near] += std::log(e[near][1] / e[near][0]) / kSeeds;
  }
  // Measured with Sobol camera samples: 0.83x with the near field (the error falls), 1.67x
  // without (four seeds of independent samples gave 0.82x and 2.24x, four Sobol seeds 1.31x
  // without: hence eight).
  EXPECT_LT(std::exp(logRise[0]), 1.2) << "with the near field the error rises with the light count";
  EXPECT_GT(std::exp(logRise[1]), 1.4) << "without it the error no longer rises: the test cannot tell them apart";
  // The near field is unbiased; the grown spheres beyond it blur (a bias, not noise), and lose
  // light at grazing receivers only at the near field's edge. 3% is the bias allowed for that
  // blur, a bound stated here, not derived from the samples (the old calibrated spheres kept
  // 0.93 and 0.89 of the light uncalibrated on this scene); measured 0.982.
  EXPECT_NEAR(mean[0], 1.0, 0.03);
}
