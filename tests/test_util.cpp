#include "test_util.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "integrator/render.h"
#include "scene/gltf_loader.h"

namespace vslcuts::test {

std::string tempPath(const std::string& name) {
  static std::string dir = [] {
    char tmpl[] = "/tmp/vslcuts_test_XXXXXX";
    const char* d = mkdtemp(tmpl);
    if (!d) throw std::runtime_error("mkdtemp failed");
    return std::string(d);
  }();
  return dir + "/" + name;
}

std::unique_ptr<Scene> loadTestScene(const std::string& name) {
  Log log;
  log.quiet = true;
  return loadGltf(std::string(VSLCUTS_TEST_DATA) + "/" + name, log);
}

void writeFile(const std::string& path, const std::string& content) {
  std::ofstream f(path, std::ios::binary);
  f << content;
}

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

RunResult runCli(const std::string& args, int timeoutSeconds) {
  return runShell(std::string(VSLCUTS_CLI) + " " + args, timeoutSeconds);
}

RunResult runShell(const std::string& command, int timeoutSeconds) {
  std::string cmd = "timeout -s KILL " + std::to_string(timeoutSeconds) + " " + command + " 2>&1";
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  int status = pclose(p);
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out += t[(v >> (6 * k)) & 63];
  }
  size_t rest = in.size() - i;
  if (rest > 0) {
    uint32_t v = uint8_t(in[i]) << 16;
    if (rest == 2) v |= uint8_t(in[i + 1]) << 8;
    out += t[(v >> 18) & 63];
    out += t[(v >> 12) & 63];
    out += rest == 2 ? t[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

namespace {
// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes: series for x < a+1, else
// continued fraction).
double gammaQ(double a, double x) {
  if (x <= 0) return 1.0;
  double gln = std::lgamma(a);
  if (x < a + 1) {
    double ap = a, sum = 1.0 / a, del = sum;
    for (int n = 0; n < 1000; ++n) {
      ap += 1;
      del *= x / ap;
      sum += del;
      if (std::abs(del) < std::abs(sum) * 1e-15) break;
    }
    return 1.0 - sum * std::exp(-x + a * std::log(x) - gln);
  }
  double b = x + 1 - a, c = 1e300, d = 1 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::abs(c) < 1e-300) c = 1e-300;
    d = 1 / d;
    double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-15) break;
  }
  return std::exp(-x + a * std::log(x) - gln) * h;
}
}  // namespace

double chiSquareSurvival(double x, double k) { return gammaQ(0.5 * k, 0.5 * x); }

double normalQuantileTwoSided(double p) {
  // Bisection on erfc: P(|Z| > z) = erfc(z / sqrt 2).
  double lo = 0, hi = 40;
  for (int i = 0; i < 200; ++i) {
    double mid = 0.5 * (lo + hi);
    if (std::erfc(mid / std::sqrt(2.0)) > p)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

double tQuantile1e3(int df) {
  static const std::map<int, double> t = {{1, 636.6}, {2, 31.60}, {3, 12.92}, {4, 8.61},  {5, 6.87}, {6, 5.96},
                                          {7, 5.41},  {8, 5.04},  {9, 4.78},  {11, 4.44}, {15, 4.07}};
  auto it = t.upper_bound(std::max(df, 1));
  return std::prev(it)->second;
}

void addTriangle(Scene& s, const Vec3& a, const Vec3& b, const Vec3& c, int material) {
  uint32_t base = uint32_t(s.mesh.positions.size());
  s.mesh.positions.insert(s.mesh.positions.end(), {a, b, c});
  s.mesh.indices.insert(s.mesh.indices.end(), {base, base + 1, base + 2});
  s.mesh.triMaterial.push_back(material);
}

void addFloor(Scene& s, float half, int material) {
  addTriangle(s, Vec3(-half, 0, -half), Vec3(-half, 0, half), Vec3(half, 0, half), material);
  addTriangle(s, Vec3(-half, 0, -half), Vec3(half, 0, half), Vec3(half, 0, -half), material);
}

RenderOutput renderMethod(const Scene& scene, MethodParams mp, int size, int spp, uint64_t seed, nlohmann::json* prep,
                          int threads, SamplerKind sampler) {
  if (mp.width <= 0 || mp.height <= 0) mp.width = mp.height = size;
  auto integ = makeIntegrator(scene, mp, prep);
  RenderParams rp;
  rp.width = rp.height = size;
  rp.spp = spp;
  rp.seed = seed;
  rp.quiet = true;
  rp.threads = threads;
  rp.sampler = sampler;
  return render(scene, *integ, rp);
}

RenderOutput renderPt(const Scene& scene, int size, int spp, int maxDepth, uint64_t seed) {
  MethodParams mp;
  mp.method = "pt";
  mp.path.maxDepth = maxDepth;
  return renderMethod(scene, mp, size, spp, seed);
}

SeedStats renderSeeds(const Scene& scene, MethodParams mp, int size, int spp, int seeds, uint64_t traceSeed0,
                      uint64_t renderSeed0) {
  std::vector<double> v;
  for (int s = 0; s < seeds; ++s) {
    mp.trace.seed = traceSeed0 + uint64_t(s);
    RenderOutput out = renderMethod(scene, mp, size, spp, renderSeed0 + uint64_t(s));
    EXPECT_EQ(out.stats.nonFinite, 0u);
    v.push_back(out.color.meanLuminance());
  }
  return meanAndError(v);
}

double sampleVariance(const std::vector<double>& v, Divisor divisor) {
  if (v.empty()) return 0;
  double mean = 0, var = 0;
  for (double x : v) mean += x / double(v.size());
  const double d = divisor == Divisor::N ? double(v.size()) : double(std::max<size_t>(1, v.size() - 1));
  for (double x : v) var += (x - mean) * (x - mean) / d;
  return var;
}

SeedStats meanAndError(const std::vector<double>& v, Divisor divisor) {
  SeedStats st;
  st.n = int(v.size());
  if (v.empty()) return st;
  for (double x : v) st.mean += x / double(v.size());
  const double var = sampleVariance(v, divisor);
  st.sd = std::sqrt(var);
  st.se = std::sqrt(var / double(v.size()));
  return st;
}

}  // namespace vslcuts::test
