// The environment light. Uniform: a Lambertian quad (rho 0.5, ior 1: no specular layer) alone
// under an environment of radiance 1 reflects exactly rho x 1 = 0.5 (nothing occludes its
// hemisphere and nothing else is there to bounce from), and the background is exactly 1; the
// path tracer and the many-light methods (whose lights on the quad cannot light the quad: cos 0)
// both converge to it. The light tracer's first-hit lights carry the flux that reaches the quad
// from both sides, L A integral |cos| = 2 pi L A. Image-based: the map sampler against its
// density (chi-square) and one bright texel against the analytic directional answer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/rng.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "manylight/emitter_samples.h"
#include "manylight/light_tracer.h"
#include "scene/environment.h"
#include "test_gltf.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

// A Lambertian quad (rho 0.5, ior 1: no specular layer) with corners `pos`; the caller may add
// to it (e.g. a camera) before loading it.
test::GltfBuilder lambertQuad(const float (&pos)[12]) {
  test::GltfBuilder b;
  b.useExtension("KHR_materials_ior");
  int mat = b.material({{"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.5, 0.5, 1}}, {"metallicFactor", 0}}},
                        {"extensions", {{"KHR_materials_ior", {{"ior", 1.0}}}}}});
  b.quad(pos, mat);
  return b;
}

// The quad in z = 0 facing +Z, seen by the default camera.
std::unique_ptr<Scene> quadUnderEnvironment(const LoadOptions& opt) {
  const float pos[12] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
  return lambertQuad(pos).load(opt);
}

}  // namespace

TEST(Environment, NoLightIsAnErrorUnlessADefaultLightIsAsked) {
  EXPECT_THROW(quadUnderEnvironment(LoadOptions{}), InputError);
  LoadOptions def;
  def.defaultLight = true;
  auto s = quadUnderEnvironment(def);
  EXPECT_TRUE(s->lights.hasEnv());
  EXPECT_EQ(s->lights.envL, Spectrum(1));
}

namespace {

// A 24x24, 16-spp render of the quad: the mean and its standard error over the pixels whose
// footprint lies wholly on it (all four corners hit it), and the largest deviation from 1 of
// the pixels wholly off it.
struct QuadPixels {
  double mean = 0, se = 0, backgroundError = 0;
  int n = 0, background = 0;
};
QuadPixels renderQuad(const Scene& scene, const Integrator& integ) {
  const int size = 24;
  RenderParams rp;
  rp.width = rp.height = size;
  rp.spp = 16;
  rp.quiet = true;
  RenderOutput out = render(scene, integ, rp);
  QuadPixels q;
  std::vector<double> on;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      int hits = 0;
      for (int c = 0; c < 4; ++c) {
        SurfaceInteraction si;
        hits += scene.intersect(scene.camera.generateRay(float(x + (c & 1)), float(y + (c >> 1)), size, size), &si);
      }
      float v = luminance(out.color.rgb(x, y));
      if (hits == 4) {
        on.push_back(v);
      } else if (hits == 0) {
        q.backgroundError = std::max(q.backgroundError, double(std::abs(v - 1.0f)));
        ++q.background;
      }
    }
  q.n = int(on.size());
  if (q.n > 1) {
    const test::SeedStats st = test::meanAndError(on);
    q.mean = st.mean;
    q.se = st.se;
  }
  return q;
}

}  // namespace

// Pixels whose footprint lies wholly on the quad against 0.5, with z = 4.5 on the standard error
// of their mean; pixels wholly off it must be exactly 1. The tolerance must stay under 5% of 0.5
// (measured 0.9% for the path tracer, 2.1% for VPLs and VSL cuts), so that a 5% error fails.
TEST(Environment, LambertianQuadReflectsRhoTimesTheEnvironment) {
  LoadOptions opt;
  opt.envColor = Spectrum(1);
  auto scene = quadUnderEnvironment(opt);
  for (const char* method : {"pt", "vpl", "vsl-cuts"}) {
    MethodParams mp;
    mp.method = method;
    mp.trace.count = 2000;
    mp.many.vpl.clampMode = ClampMode::None;
    auto integ = makeIntegrator(*scene, mp, nullptr);
    QuadPixels q = renderQuad(*scene, *integ);
    ASSERT_GT(q.n, 20) << "the quad covers too few pixels for the test";
    ASSERT_GT(q.background, 0);
    EXPECT_LT(q.backgroundError, 1e-5) << method << ": a background pixel is not exactly 1";
    const double tol = 4.5 * q.se + 1e-4;
    EXPECT_NEAR(q.mean, 0.5, tol) << method << " over " << q.n << " pixels, standard error " << q.se;
    EXPECT_LT(tol, 0.05 * 0.5) << method << ": a 5% error would pass";
  }
}

// The environment through the cut (--direct cut): N directional lights drawn by the
// environment's density carry L / (N pdf) each, so at cut error 0 the quad's radiance at max-depth
// 1 is sum_k 2 L cos+_k / N (uniform sphere, rho 0.5), an unbiased estimate of 0.5 over sample
// sets (a camera ray to the quad's centre shows it). 16 independent sets within t(15, 1e-3)
// standard errors, and that tolerance below 2% of 0.5 (N = 4096 from a shifted Hammersley set).
TEST(Environment, DirectionalSamplesThroughTheCut) {
  LoadOptions opt;
  opt.envColor = Spectrum(1);
  auto scene = quadUnderEnvironment(opt);
  Ray ray = scene->camera.generateRay(0.5f, 0.5f, 1, 1);
  SurfaceInteraction si;
  ASSERT_TRUE(scene->intersect(ray, &si));
  for (const char* method : {"vpl-cuts", "vsl-cuts"}) {
    std::vector<double> v;
    for (uint64_t seed = 1; seed <= 16; ++seed) {
      MethodParams mp;
      mp.method = method;
      mp.path.maxDepth = 1;
      mp.trace.count = 0;  // direct light only: no virtual light could serve
      mp.trace.seed = seed;
      mp.many.direct = DirectMode::Cut;
      mp.many.envInCut = true;
      mp.many.cut.error = 0;
      mp.many.cut.maxCut = 1 << 20;
      nlohmann::json st;
      auto integ = makeIntegrator(*scene, mp, &st);
      ASSERT_EQ(st["direct"]["environment_samples"].get<size_t>(), kDefaultEnvironmentSamples);
      RayCounters c;
      Rng rng(seed, 4);
      v.push_back(luminance(integ->Li(*scene, ray, rng, c, nullptr)));
    }
    const test::SeedStats st = test::meanAndError(v);
    double tol = test::tQuantile1e3(st.n - 1) * st.se;
    EXPECT_NEAR(st.mean, 0.5, tol) << method;
    EXPECT_LT(tol, 0.02 * 0.5) << method;
    EXPECT_GT(st.sd, 0) << method << ": the sample sets do not differ";
  }
}

// With --direct cut and the environment sampled (--direct-env sample, the default), the cut holds
// no light of the environment and each shading point samples it with MIS against the BSDF: the
// quad's pixels give 0.5 (z = 4.5 on their mean over the pixels wholly on it), for both kinds;
// the tolerance stays under 5% of 0.5 (measured 2.0%), so that a 5% error fails, and so do the
// BSDF samples without their MIS weight (0.59, checked by hand).
TEST(Environment, SampledWhileTheOtherEmittersAreInTheCut) {
  LoadOptions opt;
  opt.envColor = Spectrum(1);
  auto scene = quadUnderEnvironment(opt);
  for (const char* method : {"vpl-cuts", "vsl-cuts"}) {
    MethodParams mp;
    mp.method = method;
    mp.trace.count = 2000;
    mp.many.vpl.clampMode = ClampMode::None;
    mp.many.direct = DirectMode::Cut;
    nlohmann::json st;
    auto integ = makeIntegrator(*scene, mp, &st);
    ASSERT_TRUE(st.contains("direct"));
    EXPECT_EQ(st["direct"]["environment_samples"].get<size_t>(), 0u);
    EXPECT_TRUE(st["direct"]["environment_sampled"].get<bool>());
    QuadPixels q = renderQuad(*scene, *integ);
    ASSERT_GT(q.n, 20);
    const double tol = 4.5 * q.se + 1e-4;
    EXPECT_NEAR(q.mean, 0.5, tol) << method << " over " << q.n << " pixels, standard error " << q.se;
    EXPECT_LT(tol, 0.05 * 0.5) << method << ": a 5% error would pass";
    EXPECT_GT(q.se, 0) << method << ": no noise at all (is the environment sampled?)";
  }
}

TEST(Environment, FirstHitLightsCarryTheFluxReachingTheQuad) {
  LoadOptions opt;
  opt.envColor = Spectrum(1);
  auto scene = quadUnderEnvironment(opt);
  LightTraceParams p;
  p.count = 20000;
  p.maxDepth = 2;  // first hits only
  VirtualLightSet set = traceVirtualLights(*scene, p);
  double flux = 0;
  for (const VirtualLight& l : set.lights) flux += luminance(l.flux);
  // Each path hits the quad with probability q (its projected area over the disc's); the
  // estimate is (number of hits) x (flux per path) / paths: binomial, relative error
  // sqrt((1 - q) / hits).
  double expected = 2 * kPi * 4.0, hits = double(set.lights.size());
  double q = hits / double(set.paths);
  EXPECT_NEAR(flux, expected, 4.5 * expected * std::sqrt((1 - q) / hits)) << set.paths << " paths";
}

namespace {

// A W x H map of random radiance (a few texels zero) for the sampler tests.
std::shared_ptr<EnvironmentMap> randomMap(int W, int H, float rotation) {
  Rng rng = Rng::forKey(17, 3);
  std::vector<float> rgb(size_t(W) * H * 3);
  for (size_t i = 0; i < rgb.size() / 3; ++i) {
    float v = i % 7 == 0 ? 0.0f : 4.0f * rng.uniform() * rng.uniform();
    rgb[3 * i] = v, rgb[3 * i + 1] = 0.5f * v, rgb[3 * i + 2] = v;
  }
  return std::make_shared<EnvironmentMap>(W, H, std::move(rgb), 1.0f, rotation);
}

}  // namespace

// Chi-square goodness of fit of the map sampler: 200,000 directions binned by texel against
// the expected counts N x (the texel's probability, from its luminance x sin theta); p > 1e-3.
// The density it returns equals pdf() of the same direction, and integrates to 1 (sum over the
// texels of pdf x solid angle).
TEST(Environment, MapSamplerMatchesItsDensity) {
  const int W = 16, H = 8;
  auto map = randomMap(W, H, 0.7f);
  std::vector<double> counts(size_t(W) * H, 0.0), expected(size_t(W) * H, 0.0);
  double total = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      // Probability of the texel = integral of pdf over its solid angle; pdf x sin theta is
      // constant over the texel, so = pdf(centre) sin(theta_c) x (2 pi / W) x (pi / H).
      float u = (x + 0.5f) / W, v = (y + 0.5f) / H;
      float th = v * float(kPi), ph = u * float(2 * kPi) - float(kPi);
      Vec3 dl(std::sin(th) * std::sin(ph), std::cos(th), -std::sin(th) * std::cos(ph));
      Vec3 d(std::cos(0.7f) * dl.x + std::sin(0.7f) * dl.z, dl.y, -std::sin(0.7f) * dl.x + std::cos(0.7f) * dl.z);
      int tx, ty;
      map->texelOf(d, &tx, &ty);
      ASSERT_EQ(tx, x);
      ASSERT_EQ(ty, y);
      double p = double(map->pdf(d)) * std::sin(th) * (2 * kPi / W) * (kPi / H);
      expected[size_t(y) * W + x] = p;
      total += p;
    }
  EXPECT_NEAR(total, 1.0, 1e-4);
  const int N = 200000;
  Rng rng = Rng::forKey(5, 9);
  int mismatched = 0;
  for (int k = 0; k < N; ++k) {
    float pdf;
    Vec3 d = map->sample(Vec2(rng.uniform(), rng.uniform()), &pdf);
    if (!(pdf > 0)) continue;
    mismatched += std::abs(pdf - map->pdf(d)) > 1e-3f * pdf;
    int x, y;
    map->texelOf(d, &x, &y);
    counts[size_t(y) * W + x] += 1;
  }
  EXPECT_LT(mismatched, N / 1000);  // texel-boundary rounding only
  double chi2 = 0;
  int bins = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    if (expected[i] == 0) {
      EXPECT_EQ(counts[i], 0.0) << "a black texel was sampled";
      continue;
    }
    double e = N * expected[i];
    chi2 += sqr(float(counts[i] - e)) / e;
    ++bins;
  }
  EXPECT_GT(test::chiSquareSurvival(chi2, bins - 1), 1e-3) << "chi2 " << chi2 << " over " << bins << " bins";
}

// One bright texel (radiance V) near the zenith, everything else black, over a Lambertian quad
// facing +Y (rho 0.5): the quad reflects rho / pi x E with E = V x integral of cos over the
// texel = V x (2 pi / W) x (sin^2 theta1 - sin^2 theta0) / 2, the analytic directional answer
// for that texel. Path tracer, z = 4.5 on the pixel mean; the tolerance stays under 0.5% of the
// answer (measured 0.085%), so that a 0.5% error fails.
TEST(Environment, OneBrightTexelGivesTheDirectionalAnswer) {
  const int W = 32, H = 16;
  const float V = 50;
  std::vector<float> rgb(size_t(W) * H * 3, 0.0f);
  const int tx = 5, ty = 1;
  for (int c = 0; c < 3; ++c) rgb[(size_t(ty) * W + tx) * 3 + c] = V;
  LoadOptions opt;
  opt.envMap = std::make_shared<EnvironmentMap>(W, H, std::move(rgb), 1.0f, 0.0f);
  // A quad in y = 0 facing +Y under a camera looking straight down at it (every pixel on it).
  const float pos[12] = {-1, 0, 1, 1, 0, 1, 1, 0, -1, -1, 0, -1};
  test::GltfBuilder b = lambertQuad(pos);
  b.node({{"camera", b.perspectiveCamera(0.3, 0.01)},
          {"translation", {0, 3, 0}},
          {"rotation", {-0.7071068, 0, 0, 0.7071068}}});
  auto scene = b.load(opt);
  double t0 = kPi * ty / H, t1 = kPi * (ty + 1) / H;
  double E = V * (2 * kPi / W) * (sqr(float(std::sin(t1))) - sqr(float(std::sin(t0)))) / 2;
  double expected = 0.5 / kPi * E;
  MethodParams mp;
  auto integ = makeIntegrator(*scene, mp, nullptr);
  RenderParams rp;
  rp.width = rp.height = 16;
  rp.spp = 16;
  rp.quiet = true;
  RenderOutput out = render(*scene, *integ, rp);
  std::vector<double> v;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) v.push_back(luminance(out.color.rgb(x, y)));
  const test::SeedStats st = test::meanAndError(v);
  const double tol = 4.5 * st.se + 1e-4 * expected;
  EXPECT_NEAR(st.mean, expected, tol) << "standard error " << st.se;
  EXPECT_LT(tol, 0.005 * expected) << "a 0.5% error would pass";
}
