// Helpers shared by the tests: temporary files, running the CLI, statistics.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "integrator/methods.h"
#include "integrator/render.h"
#include "scene/scene.h"

// A statistical test whose code paths other tests also run skips itself in the sanitizer build
// (10-30x slower there), where it adds minutes and no memory or UB check the others lack; the
// release build checks its statistics.
#ifdef VSLCUTS_SANITIZED
#define VSLCUTS_STATISTICS_ONLY_IN_RELEASE() \
  GTEST_SKIP() << "statistical: checked in the release build; its code paths run here in other tests"
#else
#define VSLCUTS_STATISTICS_ONLY_IN_RELEASE() (void)0
#endif

namespace vslcuts::test {
// The sanitizer build, where an exact (non-statistical) test may render a smaller problem.
#ifdef VSLCUTS_SANITIZED
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
}  // namespace vslcuts::test

namespace vslcuts::test {

std::string tempPath(const std::string& name);
// A scene from tests/data, loaded quietly.
std::unique_ptr<Scene> loadTestScene(const std::string& name);
void writeFile(const std::string& path, const std::string& content);
std::string readFile(const std::string& path);
struct RunResult {
  int exitCode = -1;
  std::string output;  // stdout + stderr
};
// Runs the vslcuts binary with the given argument string (shell-quoted by the caller) under
// `timeout -s KILL`, so a hang shows up as a signal (exit code >= 128) instead of blocking.
RunResult runCli(const std::string& args, int timeoutSeconds = 60);
// Runs a shell command the same way (stdout + stderr, killed after timeoutSeconds).
RunResult runShell(const std::string& command, int timeoutSeconds = 60);
std::string base64(const std::string& bytes);
// Upper tail probability of the chi-square distribution with k degrees of freedom.
double chiSquareSurvival(double x, double k);
// Two-sided normal quantile for a tail probability p (e.g. p = 1e-3 -> 3.29).
double normalQuantileTwoSided(double p);
// Two-sided Student t quantile at p = 1e-3 for df degrees of freedom, from a table; between
// tabulated values the next smaller df (the larger, conservative quantile).
double tQuantile1e3(int df);

// A triangle (a, b, c) of `material` appended to a hand-built scene's mesh.
void addTriangle(Scene& s, const Vec3& a, const Vec3& b, const Vec3& c, int material);
// A square floor [-half, half]^2 at y = 0 facing up (two triangles).
void addFloor(Scene& s, float half, int material);
// Renders a method on a scene for a test: size x size, spp samples, the render seed; the light
// set's seed is mp.trace.seed, and the image a gatherer samples first (MRCS rows) is size x size
// unless mp says otherwise. The path tracer when mp.method is "pt". `prep` receives the
// preparation's figures; `threads` 0: all cores; `sampler` the camera paths' (--sampler).
RenderOutput renderMethod(const Scene& scene, MethodParams mp, int size, int spp, uint64_t seed,
                          nlohmann::json* prep = nullptr, int threads = 0,
                          SamplerKind sampler = RenderParams().sampler);
// The path tracer at --max-depth maxDepth (-1: unlimited).
RenderOutput renderPt(const Scene& scene, int size, int spp, int maxDepth = -1, uint64_t seed = 1);

// Mean image luminance over `seeds` renders of size x size, each with its own light set
// (trace seed traceSeed0 + s) and camera samples (render seed renderSeed0 + s), and its standard
// error; every render must have no non-finite sample.
struct SeedStats {
  double mean = 0, se = 0;
  int n = 0;
  double sd = 0;  // the values' standard deviation (se = sd / sqrt(n))
};
// The denominator of a variance: n - 1 for the unbiased estimate from a sample (the default), n
// for the spread of the values themselves (E[x^2] - E[x]^2: a quadrature's points, or the
// population form some tests use on very many samples, where the two differ by 1 / n).
enum class Divisor { NMinus1, N };
// The variance of `values` (two-pass: about the mean); 0 for fewer than two values with n - 1.
double sampleVariance(const std::vector<double>& values, Divisor divisor = Divisor::NMinus1);
// The mean of independent values and its standard error (sd / sqrt(n), sd from sampleVariance).
SeedStats meanAndError(const std::vector<double>& values, Divisor divisor = Divisor::NMinus1);
SeedStats renderSeeds(const Scene& scene, MethodParams mp, int size, int spp, int seeds, uint64_t traceSeed0 = 1000,
                      uint64_t renderSeed0 = 77);

}  // namespace vslcuts::test
