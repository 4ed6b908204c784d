// Image metrics against closed-form values, and `vslcuts compare` on good and bad pairs.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/color.h"
#include "core/error.h"
#include "image/metrics.h"
#include "material/texture.h"
#include "test_util.h"

using namespace vslcuts;

namespace {
Image constant(int w, int h, float v) {
  Image img(w, h, 3);
  for (float& x : img.data) x = v;
  return img;
}
}  // namespace

TEST(Metrics, ClosedFormValuesOnConstantImages) {
  Image r = constant(20, 10, 0.25f), t = constant(20, 10, 0.3f);
  ImageMetrics m = compareImages(t, r);
  EXPECT_NEAR(m.rmse, 0.05, 1e-6);
  EXPECT_NEAR(m.relMse, 0.0025 / (0.0625 + 0.01), 1e-6);
  EXPECT_NEAR(m.mare, 0.05 / 0.26, 1e-6);
  EXPECT_NEAR(m.meanRatio, 1.2, 1e-6);
  // Constant images: no variance, SSIM = (2 a b + C1) / (a^2 + b^2 + C1) of the tone-mapped values.
  double a = linearToSrgb(0.3f), b = linearToSrgb(0.25f);
  EXPECT_NEAR(m.ssim, (2 * a * b + 1e-4) / (a * a + b * b + 1e-4), 1e-6);
  ImageMetrics same = compareImages(r, r);
  EXPECT_EQ(same.rmse, 0.0);
  EXPECT_NEAR(same.ssim, 1.0, 1e-12);
  EXPECT_THROW(compareImages(constant(4, 4, 1), constant(4, 5, 1)), Error);
}

TEST(Metrics, SsimDropsWithNoise) {
  Image r = constant(32, 32, 0.2f), t = r;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) r.at(x, y)[0] = r.at(x, y)[1] = r.at(x, y)[2] = (x / 4 + y / 4) % 2 ? 0.6f : 0.1f;
  t = r;
  for (size_t i = 0; i < t.data.size(); i += 3) {
    float n = ((i * 2654435761u) % 1000) / 1000.0f - 0.5f;
    for (int c = 0; c < 3; ++c) t.data[i + c] = std::max(0.0f, t.data[i + c] + 0.2f * n);
  }
  double s = ssim(t, r);
  EXPECT_LT(s, 0.95);
  EXPECT_GT(s, 0.0);
}

TEST(CliCompare, MetricsJsonErrorMapAndBadPairs) {
  std::string a = test::tempPath("cmp_a.exr"), b = test::tempPath("cmp_b.exr"), c = test::tempPath("cmp_c.exr");
  Image ia = constant(8, 8, 0.3f), ib = constant(8, 8, 0.25f), ic = constant(4, 8, 0.25f);
  writeExr(a, {{"", {"R", "G", "B"}, &ia}});
  writeExr(b, {{"", {"R", "G", "B"}, &ib}});
  writeExr(c, {{"", {"R", "G", "B"}, &ic}});
  std::string map = test::tempPath("cmp_map.png");
  test::RunResult r = test::runCli("compare '" + a + "' '" + b + "' --json --error-map '" + map + "'");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_NEAR(j["mean_luminance_ratio"].get<double>(), 1.2, 1e-6);
  EXPECT_NEAR(j["rmse"].get<double>(), 0.05, 1e-6);
  EXPECT_FALSE(test::readFile(map).empty());

  test::RunResult sizes = test::runCli("compare '" + a + "' '" + c + "'");
  EXPECT_NE(sizes.exitCode, 0);
  EXPECT_LT(sizes.exitCode, 128);
  EXPECT_NE(sizes.output.find("8x8"), std::string::npos) << sizes.output;

  Image nan = ib;
  nan.at(3, 3)[1] = std::numeric_limits<float>::quiet_NaN();
  std::string n = test::tempPath("cmp_nan.exr");
  writeExr(n, {{"", {"R", "G", "B"}, &nan}});
  test::RunResult bad = test::runCli("compare '" + a + "' '" + n + "'");
  EXPECT_NE(bad.exitCode, 0);
  EXPECT_NE(bad.output.find("NaN"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find(n), std::string::npos) << bad.output;

  std::string junk = test::tempPath("cmp_junk.exr");
  test::writeFile(junk, "not an exr");
  test::RunResult unreadable = test::runCli("compare '" + junk + "' '" + b + "'");
  EXPECT_NE(unreadable.exitCode, 0);
  EXPECT_LT(unreadable.exitCode, 128);
  EXPECT_NE(unreadable.output.find(junk), std::string::npos);
}

// `compare A.exr --hash`: the same pixels hash alike whatever the header holds, a pixel one ulp
// off or another layer hashes otherwise (scripts/check_identical.py --record and --against).
TEST(CliCompare, HashOfThePixelsNotTheHeader) {
  std::string a = test::tempPath("hash_a.exr"), b = test::tempPath("hash_b.exr"), c = test::tempPath("hash_c.exr"),
              d = test::tempPath("hash_d.exr");
  Image ia = constant(8, 8, 0.3f), ic = ia, depth(8, 8, 1);
  ic.at(5, 2)[1] = std::nextafter(0.3f, 1.0f);
  writeExr(a, {{"", {"R", "G", "B"}, &ia}}, {{"vslcuts:seconds", "1.5"}, {"vslcuts:commit", "abc"}});
  writeExr(b, {{"", {"R", "G", "B"}, &ia}}, {{"vslcuts:seconds", "2.5"}});
  writeExr(c, {{"", {"R", "G", "B"}, &ic}});
  writeExr(d, {{"", {"R", "G", "B"}, &ia}, {"depth", {"Z"}, &depth}});
  auto hash = [](const std::string& file) {
    test::RunResult r = test::runCli("compare '" + file + "' --hash");
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find(file), std::string::npos) << r.output;
    return r.output.substr(0, r.output.find(' '));
  };
  const std::string ha = hash(a);
  EXPECT_EQ(ha.size(), 16u) << ha;
  EXPECT_EQ(hash(b), ha);
  EXPECT_NE(hash(c), ha);
  EXPECT_NE(hash(d), ha);

  test::RunResult j = test::runCli("compare '" + a + "' '" + c + "' --hash --json");
  ASSERT_EQ(j.exitCode, 0) << j.output;
  nlohmann::json arr = nlohmann::json::parse(j.output);
  ASSERT_EQ(arr.size(), 2u);
  EXPECT_EQ(arr[0]["pixel_hash"], ha);
  EXPECT_EQ(arr[1]["pixel_hash"], hash(c));

  test::RunResult noRef = test::runCli("compare '" + a + "'");
  EXPECT_NE(noRef.exitCode, 0);
  EXPECT_LT(noRef.exitCode, 128);
  EXPECT_NE(noRef.output.find("--hash"), std::string::npos) << noRef.output;
  test::RunResult withMap = test::runCli("compare '" + a + "' --hash --error-map '" + test::tempPath("m.png") + "'");
  EXPECT_NE(withMap.exitCode, 0);
  EXPECT_LT(withMap.exitCode, 128);
}
