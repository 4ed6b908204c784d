// The emitter tree (next-event estimation's light choice by a light tree). On a scene with every
// kind of light (one- and two-sided emissive triangles facing anywhere, point and spot lights,
// a directional light and the environment) and random receivers:
// - the choice probabilities sum to one over all lights (to float rounding), and sample()
//   returns the pmf() of what it picked;
// - the sampling frequency matches pmf() (chi-square; each receiver's test fails by chance with
//   probability 1e-4);
// - a light the tree never picks for a receiver cannot reach it (randomised check of its
//   emission and the receiver's cosine), so the choice is unbiased;
// - direct-light estimates with the tree and with power sampling agree (Welch's t at a Sidak-
//   corrected two-sided 1e-4 over the receivers), and so do path-traced images;
// - with one emitter the image equals power sampling's bit for bit;
// - the tree takes 28 (2n - 1) + 8 n bytes for n lights and stays shallow for coincident ones.
#include "scene/emitter_tree.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>

#include "core/rng.h"
#include "core/sampling.h"
#include "integrator/path_tracer.h"
#include "integrator/render.h"
#include "scene/direct_light.h"
#include "scene/scene.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

void aimCamera(Scene& s);

using test::addFloor;
using test::addTriangle;

// A 10 x 10 m Lambertian floor (y = 0, facing up) under `tris` small emissive triangles facing
// random ways (a third of them two-sided), `points` point lights and `spots` spot lights at
// random places 0.3-3 m above it, plus a directional light and an environment when asked.
std::unique_ptr<Scene> mixedScene(LightSamplerKind kind, int tris, int points, int spots, bool infinite,
                                  uint64_t seed = 7) {
  auto s = std::make_unique<Scene>();
  Material floor;
  floor.baseColor = Spectrum(0.5f);
  Material oneSided, twoSided;
  oneSided.emission = Spectrum(4, 3, 2);
  twoSided.emission = Spectrum(1, 2, 3);
  twoSided.doubleSided = true;
  s->materials = {floor, oneSided, twoSided};
  addFloor(*s, 5, 0);
  Rng rng(seed, 1);
  auto place = [&] { return Vec3(8 * rng.uniform() - 4, 0.3f + 2.7f * rng.uniform(), 8 * rng.uniform() - 4); };
  for (int i = 0; i < tris; ++i) {
    Vec3 c = place();
    Vec3 n = sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
    Frame f = Frame::fromNormal(n);
    float size = 0.05f + 0.3f * rng.uniform();
    addTriangle(*s, c + size * f.t, c + size * f.b, c - size * (f.t + f.b), i % 3 == 0 ? 2 : 1);
  }
  for (int i = 0; i < points + spots; ++i) {
    PunctualLight l;
    l.position = place();
    l.intensity = Spectrum(0.5f + rng.uniform(), 1, 0.5f + rng.uniform());
    if (i >= points) {
      l.type = LightType::Spot;
      l.direction = sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
      l.cosOuter = std::cos(0.3f + 0.8f * rng.uniform());
      l.cosInner = std::cos(std::acos(l.cosOuter) * rng.uniform());
    }
    s->lights.punctual.push_back(l);
  }
  if (infinite) {
    PunctualLight sun;
    sun.type = LightType::Directional;
    sun.direction = glm::normalize(Vec3(0.3f, -1, 0.2f));
    sun.intensity = Spectrum(2);
    s->lights.punctual.push_back(sun);
    s->lights.envL = Spectrum(0.3f);
  }
  s->lights.samplerChoice = kind;
  s->commit();
  aimCamera(*s);
  return s;
}

// A camera at (0, 5, 7) looking at the floor's centre (cameras look down their -Z).
void aimCamera(Scene& s) {
  Vec3 eye(0, 5, 7), fwd = glm::normalize(Vec3(0) - eye);
  Vec3 right = glm::normalize(glm::cross(fwd, Vec3(0, 1, 0))), up = glm::cross(right, fwd);
  s.camera.yfov = glm::radians(60.0f);
  s.camera.cameraToWorld = Mat4(Vec4(right, 0), Vec4(up, 0), Vec4(-fwd, 0), Vec4(eye, 1));
}

// The pilot looks through the camera: aimed, marked as the file's own, and the scene committed.
std::unique_ptr<Scene> committedWithCamera(std::unique_ptr<Scene> s) {
  aimCamera(*s);
  s->hasCamera = true;
  s->commit();
  return s;
}

struct Receiver {
  Vec3 p, n;
};

std::vector<Receiver> receivers(int count, uint64_t seed) {
  Rng rng(seed, 2);
  std::vector<Receiver> r;
  for (int i = 0; i < count; ++i) {
    Vec3 p(9 * rng.uniform() - 4.5f, 3.5f * rng.uniform(), 9 * rng.uniform() - 4.5f);
    Vec3 n = i % 5 == 4 ? Vec3(0) : sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
    if (i % 5 == 0) p.y = 0, n = Vec3(0, 1, 0);  // on the floor
    r.push_back({p, n});
  }
  return r;
}

// --light-sampler auto's pilot (lights.cpp) against an independent measurement: at 1,024 camera
// points (other jitter than the pilot's) 32 direct-light estimates each with both samplers give
// each point's variance v_t,i; each sampler's cost c_t per estimate is its shadow rays plus
// kPilotLevelCost per tree level visited (counted as the pilot counts them), and
// d_i = c_tree v_tree,i - c_power v_power,i. This is simpler than the pilot's own figure (which
// adds the emission seen and one bounce, and weights each point's variance as relMSE does): the
// two scenes are a lit floor seen directly, where direct light is the whole variance the sampler
// changes, so both must agree there. The scene is as built when |mean d| > 3.29 standard errors
// (two-sided 0.1%, normal over 1,024 points), and the pilot must have kept the sampler that the
// sign of mean d says is better.
double verifiedTreeAdvantage(Scene& s) {
  std::vector<std::array<double, 2>> v;
  const bool chosen = s.lights.useTree;
  RayCounters c[2];
  uint64_t levels = 0, estimates = 0;
  for (int k = 0; k < 1024; ++k) {
    Rng rng(99, uint64_t(k));
    SurfaceInteraction si;
    Ray ray = s.camera.generateRay(32 * rng.uniform(), 32 * rng.uniform(), 32, 32);
    if (!s.intersect(ray, &si)) continue;
    Frame frame;
    SurfaceBsdf bsdf = s.bsdf(si, &frame);
    Vec3 wo = frame.toLocal(-ray.d);
    if (wo.z <= 0) continue;
    std::array<double, 2> vi;
    for (int t = 0; t < 2; ++t) {
      s.lights.useTree = t == 1;
      EmitterTree::countLevels(t == 1 ? &levels : nullptr);
      std::vector<double> e;
      for (int j = 0; j < 32; ++j) e.push_back(luminance(directLighting(s, si, bsdf, frame, wo, rng, c[t])));
      vi[t] = test::sampleVariance(e);
    }
    EmitterTree::countLevels(nullptr);
    estimates += 32;
    v.push_back(vi);
  }
  s.lights.useTree = chosen;
  const double cost[2] = {double(c[0].shadowRays) / double(estimates),
                          (double(c[1].shadowRays) + LightSet::kPilotLevelCost * double(levels)) / double(estimates)};
  std::vector<double> d;
  for (const auto& vi : v) d.push_back(cost[1] * vi[1] - cost[0] * vi[0]);
  const test::SeedStats st = test::meanAndError(d, test::Divisor::N);  // over n, as it always was
  EXPECT_GT(v.size(), 500u);
  EXPECT_GT(std::abs(st.mean), 3.29 * st.se) << "the scene does not separate the samplers";
  return -st.mean;  // > 0: the tree is better
}

std::unique_ptr<Scene> pilotScene(bool corridor) {
  auto s = std::make_unique<Scene>();
  Material floor, light;
  floor.baseColor = Spectrum(0.5f);
  light.emission = Spectrum(10);
  s->materials = {floor, light};
  auto down = [&](Vec3 c, float r, int m) {  // a small triangle at c facing down
    addTriangle(*s, c + Vec3(-r, 0, -r), c + Vec3(r, 0, -r), c + Vec3(0, 0, r), m);
  };
  if (corridor) {
    // 64 equal lights 1 m apart, 1 m above a long wide floor: a point's nearest lights dominate.
    addTriangle(*s, Vec3(-33, 0, -8), Vec3(-33, 0, 8), Vec3(33, 0, 8), 0);
    addTriangle(*s, Vec3(-33, 0, -8), Vec3(33, 0, 8), Vec3(33, 0, -8), 0);
    for (int i = 0; i < 64; ++i) down(Vec3(-31.5f + i, 1, 0), 0.1f, 1);
  } else {
    // One bright light over the floor and 30 dim ones 50 m away: power sampling is near optimal,
    // and the tree costs more per sample.
    Material dim;
    dim.emission = Spectrum(1e-3f);
    s->materials.push_back(dim);
    addFloor(*s, 5, 0);
    down(Vec3(0, 3, 0), 1.0f, 1);
    for (int i = 0; i < 30; ++i) down(Vec3(50 + 0.5f * i, 3, 0), 0.1f, 2);
  }
  return committedWithCamera(std::move(s));
}

TEST(EmitterTree, ThePilotChoosesPowerWhereOneEmitterDominates) {
  auto s = pilotScene(false);
  EXPECT_FALSE(s->lights.useTree) << s->lights.samplerReason;
  EXPECT_LT(verifiedTreeAdvantage(*s), 0.0);
  EXPECT_NE(s->lights.samplerReason.find("pilot"), std::string::npos) << s->lights.samplerReason;
  EXPECT_FALSE(mixedScene(LightSamplerKind::Power, 40, 5, 5, true)->lights.useTree);
}

TEST(EmitterTree, ThePilotChoosesTheTreeWhereNearbyLightsDominate) {
  auto s = pilotScene(true);
  EXPECT_TRUE(s->lights.useTree) << s->lights.samplerReason;
  EXPECT_GT(verifiedTreeAdvantage(*s), 0.0);
  EXPECT_NE(s->lights.samplerReason.find("64 finite emitters"), std::string::npos) << s->lights.samplerReason;
}

// A hall of 64 emitting tiles 3 m above a 24 x 24 m floor on a 3 m grid, at four radiance levels
// (1, 2, 4, 8) that carry equal power (32, 16, 8, 4 tiles, the rest dark, spread over the grid):
// power sampling picks a tile by its level only, the tree by distance too. The pilot kept the
// tree on this kind of hall before as well; the scene where it went wrong was a dim-level
// variant measured at 1.31-1.56x for power (docs/benchmarks/feature_pairs.md).
std::unique_ptr<Scene> equalPowerHall() {
  auto s = std::make_unique<Scene>();
  Material floor;
  floor.baseColor = Spectrum(0.5f);
  s->materials = {floor};
  for (float level : {1.0f, 2.0f, 4.0f, 8.0f}) {
    Material m;
    m.emission = Spectrum(level);
    s->materials.push_back(m);
  }
  addFloor(*s, 12, 0);
  Rng rng(5, 0);
  const int counts[4] = {32, 16, 8, 4};
  std::vector<int> levelOf;
  for (int l = 0; l < 4; ++l) levelOf.insert(levelOf.end(), size_t(counts[l]), l + 1);
  levelOf.resize(64, -1);
  for (int i = 63; i > 0; --i) std::swap(levelOf[size_t(i)], levelOf[rng.nextU32() % uint32_t(i + 1)]);
  for (int i = 0; i < 64; ++i) {
    if (levelOf[size_t(i)] < 0) continue;
    Vec3 c(-10.5f + 3 * float(i % 8), 3, -10.5f + 3 * float(i / 8));
    const float r = 0.3f;
    addTriangle(*s, c + Vec3(-r, 0, -r), c + Vec3(r, 0, -r), c + Vec3(0, 0, r), levelOf[size_t(i)]);
  }
  return committedWithCamera(std::move(s));
}

TEST(EmitterTree, ThePilotChoosesTheTreeInAnEqualPowerHall) {
  auto s = equalPowerHall();
  EXPECT_TRUE(s->lights.useTree) << s->lights.samplerReason;
  EXPECT_GT(verifiedTreeAdvantage(*s), 0.0);
  EXPECT_NE(s->lights.samplerReason.find("relative variance x cost"), std::string::npos) << s->lights.samplerReason;
}

// A street: 256 x 256 spot lights 4 m up on a 4 m grid over a 1 km floor, each lighting a disc of
// 4 m radius below it, and a camera that sees a few metres of it. Power sampling picks one of the
// two or three spots that reach a point with probability about 1/22,000 per choice, so the
// pilot's 8,000 power samples find no light (variance 0): the pilot must see that as missed light,
// not as a perfect sampler (it chose power here before it did).
std::unique_ptr<Scene> streetScene() {
  auto s = std::make_unique<Scene>();
  Material floor;
  floor.baseColor = Spectrum(0.5f);
  s->materials = {floor};
  addFloor(*s, 512, 0);
  for (int i = 0; i < 256; ++i)
    for (int j = 0; j < 256; ++j) {
      PunctualLight l;
      l.type = LightType::Spot;
      l.position = Vec3(-510 + 4 * i, 4, -510 + 4 * j);
      l.direction = Vec3(0, -1, 0);
      l.intensity = Spectrum(20);
      l.cosOuter = std::cos(glm::radians(45.0f));
      l.cosInner = std::cos(glm::radians(30.0f));
      s->lights.punctual.push_back(l);
    }
  return committedWithCamera(std::move(s));
}

TEST(EmitterTree, ThePilotSeesLightThatPowerSamplingMissed) {
  auto s = streetScene();
  EXPECT_TRUE(s->lights.useTree) << s->lights.samplerReason;
  EXPECT_NE(s->lights.samplerReason.find("power sampling found"), std::string::npos) << s->lights.samplerReason;
  // Exact check, not statistical: at floor points in view, a light choice's second moment is
  // sum_i f_i^2 / pmf_i over the spots (f_i: spot i's unoccluded irradiance there, the open floor
  // hides nothing; a point light's sample has no other randomness), so each sampler's variance
  // (second moment - (sum_i f_i)^2) is computed over all 65,536 lights with each sampler's pmf.
  const LightSet& ls = s->lights;
  const bool chosen = ls.useTree;
  for (Vec3 x : {Vec3(0, 0, 0), Vec3(1.3f, 0, -0.7f), Vec3(-2.1f, 0, 1.9f)}) {
    double m2[2] = {0, 0}, mean = 0;
    for (size_t i = 0; i < ls.punctual.size(); ++i) {
      const PunctualLight& l = ls.punctual[i];
      Vec3 d = x - l.position;
      float d2 = glm::dot(d, d);
      double f = maxComponent(l.intensity) * LightSet::spotFalloff(l, glm::dot(glm::normalize(d), l.direction)) *
                 (-d.y / std::sqrt(d2)) / d2;
      if (!(f > 0)) continue;
      mean += f;
      for (int t = 0; t < 2; ++t) {
        s->lights.useTree = t == 1;
        float pmf = s->lights.pmfFor(x + Vec3(0, 1e-3f, 0), Vec3(0, 1, 0), i);
        ASSERT_GT(pmf, 0.0f) << "a light that reaches the point must be possible";
        m2[t] += f * f / pmf;
      }
    }
    s->lights.useTree = chosen;
    ASSERT_GT(mean, 0.0) << "no spot reaches the point";
    const double varPower = m2[0] - mean * mean, varTree = m2[1] - mean * mean;
    // A tree sample costs at most a shadow ray and two traversals of the tree's levels.
    const double treeCost = 1 + 2 * LightSet::kPilotLevelCost * ls.tree.depth();
    EXPECT_LT(varTree * treeCost, 0.01 * varPower) << "the tree should be far better at (" << x.x << ", " << x.z << ")";
  }
}

TEST(EmitterTree, ProbabilitiesSumToOneAndMatchTheSample) {
  auto s = mixedScene(LightSamplerKind::Tree, 300, 30, 30, true);
  const LightSet& L = s->lights;
  ASSERT_TRUE(L.useTree);
  EXPECT_FLOAT_EQ(L.pInfinite, 2.0f / 3.0f);  // two infinite lights and the tree
  Rng rng(3, 3);
  for (const Receiver& r : receivers(60, 11)) {
    double sum = 0;
    for (size_t i = 0; i < L.count(); ++i) sum += L.pmfFor(r.p, r.n, i);
    // Either every light can be chosen (sum 1), or no finite one can reach r (sum pInfinite).
    bool finiteReach = false;
    for (int k = 0; k < 64; ++k) {
      size_t i;
      float pmf;
      float u = L.pInfinite + (1 - L.pInfinite) * rng.uniform();
      if (L.chooseFor(r.p, r.n, u, &i, &pmf)) {
        finiteReach = true;
        EXPECT_NEAR(pmf, L.pmfFor(r.p, r.n, i), 1e-6f * pmf) << "light " << i;
      }
    }
    // Mass that reaches a node whose children both bound to zero is a failed sample (no light
    // can be reached there), so the sum is at most one; the chi-square test counts failures.
    EXPECT_LE(sum, 1.0 + 2e-5) << "receiver " << r.p.x << "," << r.p.y << "," << r.p.z;
    EXPECT_GE(sum, finiteReach ? L.pInfinite + 1e-3 : L.pInfinite - 2e-5);
  }
}

TEST(EmitterTree, SamplingFrequencyMatchesPmfChiSquare) {
  auto s = mixedScene(LightSamplerKind::Tree, 200, 20, 20, false);
  const LightSet& L = s->lights;
  const int kSamples = 400000;
  int tested = 0;
  for (const Receiver& r : receivers(4, 5)) {
    std::vector<double> count(L.count(), 0);
    Rng rng(17, uint64_t(tested));
    for (int k = 0; k < kSamples; ++k) {
      size_t i;
      float pmf;
      if (L.chooseFor(r.p, r.n, rng.uniform(), &i, &pmf)) count[i] += 1;
    }
    // Bins with fewer than 5 expected samples are pooled.
    double stat = 0, poolObs = 0, poolExp = 0;
    int bins = 0;
    for (size_t i = 0; i < L.count(); ++i) {
      double e = kSamples * double(L.pmfFor(r.p, r.n, i));
      if (e < 5) {
        poolObs += count[i], poolExp += e;
        EXPECT_FALSE(e == 0 && count[i] > 0) << "light " << i << " sampled with pmf 0";
        continue;
      }
      stat += (count[i] - e) * (count[i] - e) / e;
      ++bins;
    }
    // Failed samples are one more bin: expected N (1 - sum of pmf).
    double fails = kSamples, pmfSum = 0;
    for (double c : count) fails -= c;
    for (size_t i = 0; i < L.count(); ++i) pmfSum += L.pmfFor(r.p, r.n, i);
    double eFail = kSamples * std::max(0.0, 1 - pmfSum);
    if (eFail >= 5)
      stat += (fails - eFail) * (fails - eFail) / eFail, ++bins;
    else
      poolObs += fails, poolExp += eFail;
    if (poolExp >= 5) stat += (poolObs - poolExp) * (poolObs - poolExp) / poolExp, ++bins;
    if (bins < 2) continue;
    double p = test::chiSquareSurvival(stat, bins - 1);
    EXPECT_GT(p, 1e-4) << "chi2 " << stat << " over " << bins << " bins";
    ++tested;
  }
  EXPECT_GE(tested, 3);
}

// Whether a light can bring light to (p, n) at all: some point of it emits towards p from above
// the receiver's surface (random points on triangles; n = 0 accepts every direction).
bool canReach(const Scene& s, size_t i, const Receiver& r, Rng& rng) {
  const LightSet& L = s.lights;
  auto above = [&](const Vec3& x) { return r.n == Vec3(0) || glm::dot(x - r.p, r.n) > 0; };
  if (i < L.emissiveTris.size()) {
    uint32_t t = L.emissiveTris[i];
    Vec3 nl = s.triangleNormal(t);
    bool two = s.materials[s.mesh.triMaterial[t]].doubleSided;
    for (int k = 0; k < 256; ++k) {
      Vec3 x = s.pointOnTriangle(t, sampleUniformTriangle(Vec2(rng.uniform(), rng.uniform())));
      float c = glm::dot(nl, r.p - x);
      if ((c > 0 || (two && c < 0)) && above(x)) return true;
    }
    return false;
  }
  const PunctualLight& l = L.punctual[i - L.emissiveTris.size()];
  if (l.type == LightType::Directional) return true;
  if (!above(l.position)) return false;
  if (l.type == LightType::Point) return true;
  return LightSet::spotFalloff(l, glm::dot(glm::normalize(r.p - l.position), l.direction)) > 0;
}

TEST(EmitterTree, LightsNeverChosenCannotReachTheReceiver) {
  auto s = mixedScene(LightSamplerKind::Tree, 400, 40, 80, false);
  const LightSet& L = s->lights;
  Rng rng(23, 0);
  size_t zeros = 0;
  for (const Receiver& r : receivers(40, 29)) {
    for (size_t i = 0; i < L.count(); ++i) {
      if (L.pmfFor(r.p, r.n, i) > 0) continue;
      ++zeros;
      EXPECT_FALSE(canReach(*s, i, r, rng))
          << "light " << i << " has pmf 0 at receiver " << r.p.x << "," << r.p.y << "," << r.p.z;
    }
  }
  EXPECT_GT(zeros, 1000u);  // the check has cases: lights behind receivers or facing away
}

// Irradiance-like direct estimate sum L cos / pdf (no visibility) with each sampler: same mean.
// The tolerance must stay under 20% of the mean at every receiver (measured 1.3-8.1%), so that
// a sampler 20% off power sampling's mean at any receiver fails.
TEST(EmitterTree, DirectEstimateAgreesWithPowerSampling) {
  auto tree = mixedScene(LightSamplerKind::Tree, 150, 15, 15, true);
  auto power = mixedScene(LightSamplerKind::Power, 150, 15, 15, true);
  ASSERT_TRUE(tree->lights.useTree);
  ASSERT_FALSE(power->lights.useTree);
  const int kSamples = 200000;
  std::vector<Receiver> rs = receivers(6, 41);
  double z = test::normalQuantileTwoSided(1e-4 / double(rs.size()));
  for (const Receiver& r : rs) {
    if (r.n == Vec3(0)) continue;
    double mean[2], var[2];
    for (int m = 0; m < 2; ++m) {
      const Scene& sc = m ? *power : *tree;
      Rng rng(101, uint64_t(m));
      std::vector<double> v(kSamples, 0.0);
      for (int k = 0; k < kSamples; ++k) {
        LightSample ls;
        if (sc.lights.sample(sc, r.p, r.n, rng.uniform(), Vec2(rng.uniform(), rng.uniform()), &ls))
          v[k] = luminance(ls.L) * std::max(0.0f, glm::dot(ls.wi, r.n)) / ls.pdf;
      }
      const test::SeedStats st = test::meanAndError(v);
      mean[m] = st.mean;
      var[m] = st.se * st.se;
    }
    const double tol = z * std::sqrt(var[0] + var[1]);
    EXPECT_LT(std::abs(mean[0] - mean[1]), tol) << "tree " << mean[0] << " power " << mean[1];
    EXPECT_LT(tol, 0.2 * mean[1]) << "a 20% error would pass at this receiver";
  }
}

RenderOutput renderPt(const Scene& scene, int spp, uint64_t seed) { return test::renderPt(scene, 24, spp, -1, seed); }

TEST(EmitterTree, PathTracedImageAgreesWithPowerSampling) {
  auto tree = mixedScene(LightSamplerKind::Tree, 150, 15, 15, true);
  auto power = mixedScene(LightSamplerKind::Power, 150, 15, 15, true);
  RenderOutput a = renderPt(*tree, 8, 1), b = renderPt(*power, 8, 2);
  EXPECT_EQ(a.stats.nonFinite, 0u);
  EXPECT_GT(a.color.meanLuminance(), 0.05);
  // Welch's t over the pixels' luminance (independent estimates of the same pixel values):
  // the difference of the two images' means against its standard error, z(1e-4). The tolerance
  // must stay under 20% of the image mean (measured 8.9%), so that an image 20% off fails.
  std::vector<double> d;
  for (int y = 0; y < a.color.height; ++y)
    for (int x = 0; x < a.color.width; ++x) d.push_back(luminance(a.color.rgb(x, y)) - luminance(b.color.rgb(x, y)));
  const test::SeedStats st = test::meanAndError(d);
  const double tol = test::normalQuantileTwoSided(1e-4) * st.se + 1e-7;
  EXPECT_LT(std::abs(st.mean), tol) << "mean difference " << st.mean;
  EXPECT_LT(tol, 0.2 * b.color.meanLuminance()) << "a 20% error would pass";
}

// The floor under one emitter 1.5 m above its centre: a triangle facing down or a point light.
std::unique_ptr<Scene> oneEmitter(LightSamplerKind kind, bool triangle) {
  auto s = mixedScene(kind, 0, 0, 0, false);
  if (triangle) {
    addTriangle(*s, Vec3(-0.3f, 1.5f, -0.3f), Vec3(0.3f, 1.5f, -0.3f), Vec3(0, 1.5f, 0.4f), 1);
  } else {
    PunctualLight l;
    l.position = Vec3(0, 1.5f, 0);
    l.intensity = Spectrum(3);
    s->lights.punctual.push_back(l);
  }
  s->commit();
  aimCamera(*s);
  return s;
}

TEST(EmitterTree, OneEmitterGivesTheSameImageAsPowerSampling) {
  for (int tris : {1, 0}) {
    auto tree = oneEmitter(LightSamplerKind::Tree, tris);
    auto power = oneEmitter(LightSamplerKind::Power, tris);
    ASSERT_TRUE(tree->lights.useTree);
    RenderOutput a = renderPt(*tree, 4, 9), b = renderPt(*power, 4, 9);
    ASSERT_EQ(a.color.data.size(), b.color.data.size());
    EXPECT_TRUE(a.color.data == b.color.data) << (tris ? "one triangle" : "one point light");
    EXPECT_GT(a.color.meanLuminance(), 0.0);
  }
}

TEST(EmitterTree, SizeAndDepth) {
  // At most 64 bytes per light: 112-byte 4-wide nodes (one per ~2-4 lights) and an 8-byte path.
  std::vector<EmitterBounds> lights(5000);
  Rng rng(5, 5);
  for (EmitterBounds& b : lights) {
    b.box.extend(Vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 100.0f);
    b.phi = 1 + rng.uniform();
    b.cosO = -1;
  }
  EmitterTree t;
  t.build(lights);
  EXPECT_EQ(t.bytes(), 112 * t.nodeCount() + 4 * lights.size());  // 4-byte paths: depth <= 16
  EXPECT_LE(double(t.bytes()) / double(lights.size()), 64.0);
  EXPECT_LE(t.depth(), 12);
  // Coincident lights cannot be split by position: the build halves them, a balanced tree.
  std::vector<EmitterBounds> same(10000);
  for (EmitterBounds& b : same) b.box.extend(Vec3(1, 2, 3)), b.phi = 1, b.cosO = -1;
  t.build(same);
  EXPECT_LE(t.depth(), 8);  // 4-wide levels of a balanced binary tree of 10^4 leaves: ceil(14 / 2) + 1
  double sum = 0;
  for (uint32_t i = 0; i < same.size(); ++i) sum += t.pmf(Vec3(0), Vec3(0, 1, 0), i);
  EXPECT_NEAR(sum, 1.0, 1e-4);
  // Lights at x = 2^k make a chain (each split takes the farthest one off): deeper than 16
  // 4-wide levels, so paths take 8 bytes; probabilities still sum to one.
  std::vector<EmitterBounds> chain(64);
  for (size_t k = 0; k < chain.size(); ++k)
    chain[k].box.extend(Vec3(std::ldexp(1.0f, int(k)), 0, 0)), chain[k].phi = 1, chain[k].cosO = -1;
  t.build(chain);
  EXPECT_GT(t.depth(), 16);
  EXPECT_EQ(t.bytes(), 112 * t.nodeCount() + 8 * chain.size());
  sum = 0;
  for (uint32_t i = 0; i < chain.size(); ++i) sum += t.pmf(Vec3(3, 1, 0), Vec3(0), i);
  EXPECT_NEAR(sum, 1.0, 1e-4);
  // Lights of zero power are left out and never chosen.
  same[3].phi = 0;
  t.build(same);
  EXPECT_EQ(t.lightCount(), same.size() - 1);
  EXPECT_EQ(t.pmf(Vec3(0), Vec3(0), 3), 0.0f);
}

std::vector<EmitterBounds> clusteredLights(size_t count, uint64_t seed) {
  std::vector<EmitterBounds> lights(count);
  Rng rng(seed, 8);
  for (size_t k = 0; k < lights.size(); ++k) {
    EmitterBounds& b = lights[k];
    Vec3 c(rng.uniform() * 50, rng.uniform() * 5, rng.uniform() * 50);
    b.box.extend(c);
    b.box.extend(c + Vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 0.2f);
    // Clustered normals (most face down) with some spread-out ones and some spot-like cones.
    b.w = k % 4 ? glm::normalize(Vec3(0.2f * rng.uniform() - 0.1f, -1, 0.2f * rng.uniform() - 0.1f))
                : sampleUniformSphere(Vec2(rng.uniform(), rng.uniform()));
    b.phi = rng.uniform() + 0.01f;
    b.cosO = k % 7 == 0 ? std::cos(rng.uniform()) : 1.0f;
    b.cosE = k % 7 == 0 ? std::cos(0.5f * rng.uniform()) : 0.0f;
    b.twoSided = k % 5 == 0;
  }
  return lights;
}

// The lights below child k of 4-wide node g.
void lightsBelow(const EmitterTree& t, size_t g, int k, std::vector<uint32_t>* out) {
  if (t.childLight(g, k) >= 0) {
    out->push_back(uint32_t(t.childLight(g, k)));
    return;
  }
  int64_t c = t.childNode(g, k);
  if (c < 0) return;
  for (int j = 0; j < 4; ++j) lightsBelow(t, size_t(c), j, out);
}

TEST(EmitterTree, ReceiverAtAPointLightGetsFiniteProbabilities) {
  // Coincident lights: the root box has no extent, so r = 0, and at d = 0 the importance is
  // capped instead of inf (phi / 1e-30 overflows float; inf / inf would be a NaN choice).
  std::vector<EmitterBounds> lights(3);
  for (int k = 0; k < 3; ++k) lights[k].box.extend(Vec3(1, 0, 0)), lights[k].phi = 1e10f, lights[k].cosO = -1;
  EmitterTree t;
  t.build(lights);
  double sum = 0;
  for (uint32_t i = 0; i < 3; ++i) {
    float p = t.pmf(Vec3(1, 0, 0), Vec3(0), i);
    EXPECT_TRUE(std::isfinite(p));
    sum += p;
  }
  EXPECT_NEAR(sum, 1.0, 1e-5);
  uint32_t li;
  float pmf;
  ASSERT_TRUE(t.sample(Vec3(1, 0, 0), Vec3(0), 0.5, &li, &pmf));
  EXPECT_TRUE(std::isfinite(pmf) && pmf > 0);
  EXPECT_EQ(pmf, t.pmf(Vec3(1, 0, 0), Vec3(0), li));
}

TEST(EmitterTree, NodeBoundsContainTheirLights) {
  // Every node's decoded (quantised) bounds hold the exact bounds of each light below it: box
  // inside box, normal inside the cone, emission spread no wider; the powers add up; every
  // light is below exactly one leaf.
  std::vector<EmitterBounds> lights = clusteredLights(3000, 8);
  EmitterTree t;
  t.build(lights);
  std::vector<int> leaves(lights.size(), 0);
  size_t checked = 0;
  for (size_t g = 0; g < t.nodeCount(); ++g)
    for (int k = 0; k < 4; ++k) {
      std::vector<uint32_t> below;
      lightsBelow(t, g, k, &below);
      if (below.empty()) continue;
      if (t.childLight(g, k) >= 0) ++leaves[below[0]];
      EmitterBounds nb = t.childBounds(g, k);
      double phi = 0;
      for (uint32_t li : below) {
        const EmitterBounds& b = lights[li];
        phi += b.phi;
        for (int a = 0; a < 3; ++a) {
          ASSERT_LE(nb.box.lo[a], b.box.lo[a]) << "node " << g << "." << k;
          ASSERT_GE(nb.box.hi[a], b.box.hi[a]) << "node " << g << "." << k;
        }
        // The light's cone (axis b.w, half-angle acos b.cosO) inside the node's.
        glm::dvec3 u(nb.w), v(b.w);
        double angle = 2 * std::atan2(glm::length(u - v), glm::length(u + v)) + std::acos(double(b.cosO));
        ASSERT_TRUE(nb.cosO <= -1 || angle <= std::acos(double(nb.cosO)) + 1e-6) << "node " << g << "." << k;
        ASSERT_LE(nb.cosE, b.cosE) << "node " << g << "." << k;
        ASSERT_TRUE(nb.twoSided || !b.twoSided);
        ++checked;
      }
      EXPECT_NEAR(nb.phi, phi, 1e-4 * phi) << "node " << g << "." << k;
    }
  for (size_t i = 0; i < lights.size(); ++i) EXPECT_EQ(leaves[i], 1) << "light " << i;
  EXPECT_GT(checked, lights.size() * 5);
}

TEST(EmitterTree, VectorImportanceMatchesTheScalarOne) {
  // sample() evaluates four children at once (SSE); it must compute emitterImportance() of the
  // decoded bounds, up to float rounding (relative 1e-3 plus the slack below) in all but 0.1%
  // of the cases (a cone boundary within rounding).
  std::vector<EmitterBounds> lights = clusteredLights(2000, 9);
  EmitterTree t;
  t.build(lights);
  Rng rng(31, 0);
  size_t cases = 0, off = 0;
  for (const Receiver& r : receivers(40, 3)) {
    Vec3 p = r.p * Vec3(6, 2, 6);  // over the lights' 50 x 5 x 50 m
    for (size_t g = 0; g < t.nodeCount(); ++g)
      for (int k = 0; k < 4; ++k) {
        EmitterBounds b = t.childBounds(g, k);
        if (!(b.phi > 0)) continue;
        float v = t.childImportance(g, k, p, r.n), s = emitterImportance(b, p, r.n);
        ++cases;
        // The test decodes the box corner by corner, sample() centre and extent: the centres
        // differ by float rounding, which moves grazing cosines near 0 by ~1e-4. Hence an
        // absolute slack of 1e-3 of the unclamped scale phi / (d^2 + r^2).
        Vec3 h = 0.5f * (b.box.hi - b.box.lo);
        Vec3 dc = p - b.box.centre();
        float scale = b.phi / (glm::dot(dc, dc) + glm::dot(h, h));
        if (!(std::abs(v - s) <= 1e-3f * std::max(v, s) + 1e-3f * scale)) ++off;
      }
  }
  EXPECT_GT(cases, 100000u);
  EXPECT_LE(double(off), 1e-3 * double(cases)) << off << " of " << cases;
}

}  // namespace
