#include "integrator/auto_method.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/rng.h"
#include "integrator/progressive.h"
#include "integrator/render_detail.h"

namespace vslcuts {

namespace {

constexpr int kPilotIterations = 4;
constexpr double kPilotPixels = 1024, kMinPilotPixels = 256;
// The pilot's share of the budget (in ray units) above its fewest pixels.
constexpr double kPilotShare = 0.04;
// B is left out without its Rm pass where its low estimate is this many times the best other's.
constexpr double kScreenMargin = 2;
// A light-pixel pair's cost in ray units: a VSL pair is a shadow ray and its MIS rounds' BSDF
// and cone evaluations. With the path tracer's rays a second as the unit, the cuts' time less
// their rays' gives 1.87-2.07 rays a pair on the patch, glossy and Cornell rooms
// (docs/hybrid.md, Cost units).
constexpr double kPairCost = 2.0;
constexpr double kTilePrior = 16;
// A gatherer takes a tile only where its predicted relMSE is this many times below the path
// tracer's: the pilot's bias estimate is the fragile part of the prediction (on the glossy
// Cornell box it put A's at a tenth of what 20 s then showed), and the path tracer has none.
constexpr double kUnbiasedMargin = 1.2;
// The fewest paths a sample of a render the path tracer has all of.
constexpr double kAllPtRepeats = 8;
// Standard errors taken off a bias estimate (one-sided, 97.7% under a normal approximation).
constexpr double kBiasZ = 2;
// A progressive gatherer's error falls more slowly than 1 / time: its radii shrink and its
// variance per iteration grows. Measured on the wide spot room (docs/benchmarks/progressive.md):
// progressive VSL cuts fall as t^-0.66 where the path tracer falls as t^-1, so over N iterations
// its error is its first iterations' variance / N times about N^0.35.
constexpr double kGatherPenaltyExponent = 0.35;
// Ray units a second of this project's 2-core machine (path tracer and cuts alike, with
// kPairCost): only to predict the iterations a time budget holds. A fixed figure, so that the
// choice depends on the budget and not on the timing or the thread count.
constexpr double kNominalRate = 8e6;
constexpr uint64_t kPilotSeed = 0x6175746f70696c74ULL;  // "autopilt"
// relMSE's denominator floor (image/metrics.cpp): a pixel's error relative to lum^2 + this.
constexpr double kRelFloor = 1e-2;

// Forwards to an estimator, saying how many of its paths make a sample.
class Repeated : public Integrator {
 public:
  Repeated() = default;
  Repeated(const Integrator* inner, int repeats) : inner_(inner), repeats_(repeats) {}
  const char* name() const override { return inner_->name(); }
  Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters, Aovs* aovs) const override {
    return inner_->Li(scene, ray, rng, counters, aovs);
  }
  Spectrum LiSampled(const Scene& scene, const Ray& ray, Sampler& sampler, RayCounters& counters,
                     Aovs* aovs) const override {
    return inner_->LiSampled(scene, ray, sampler, counters, aovs);
  }
  int sampleGroup() const override { return inner_->sampleGroup(); }
  void LiGroup(const Scene& scene, const Ray* rays, Rng* rngs, int n, Rng& groupRng, RayCounters& counters, Aovs* aovs,
               Spectrum* out) const override {
    inner_->LiGroup(scene, rays, rngs, n, groupRng, counters, aovs, out);
  }
  int repeats() const override { return repeats_; }

 private:
  const Integrator* inner_ = nullptr;
  int repeats_ = 1;
};

class TiledIntegrator : public Integrator {
 public:
  TiledIntegrator(std::array<std::unique_ptr<Integrator>, kEstimators> owned, const AutoChoice& choice)
      : owned_(std::move(owned)), choice_(choice) {
    for (int e = 0; e < kEstimators; ++e) {
      if (!owned_[e]) continue;
      delegates_[e] = Repeated(owned_[e].get(), choice_.repeats[e]);
      if (!primary_ || e != int(Estimator::Pt)) primary_ = owned_[e].get();
    }
  }
  const char* name() const override { return "auto"; }
  Spectrum Li(const Scene& scene, const Ray& ray, Rng& rng, RayCounters& counters, Aovs* aovs) const override {
    return primary_->Li(scene, ray, rng, counters, aovs);
  }
  const Integrator& forTile(int tile) const override {
    const size_t t = size_t(tile) < choice_.tile.size() ? size_t(tile) : 0;
    return delegates_[int(choice_.tile[t])];
  }
  int sampleGroup() const override {
    int g = 1;
    for (int e = 0; e < kEstimators; ++e)
      if (owned_[e]) g = std::max(g, owned_[e]->sampleGroup());
    return g;
  }
  // A and B are one kind and one gatherer: their counter slots and layers are the same.
  const StatNames& statNames() const override { return primary_->statNames(); }
  std::vector<std::string> aovNames() const override { return primary_->aovNames(); }
  nlohmann::json report(const RayCounters& counters, bool full) const override {
    nlohmann::json j = primary_->report(counters, full);
    j["auto"] = choice_.toJson();
    return j;
  }

 private:
  std::array<std::unique_ptr<Integrator>, kEstimators> owned_;
  std::array<Repeated, kEstimators> delegates_;
  AutoChoice choice_;
  const Integrator* primary_ = nullptr;
};

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

}  // namespace

const char* estimatorName(Estimator e) {
  switch (e) {
    case Estimator::Pt:
      return "pt";
    case Estimator::A:
      return "A";
    case Estimator::B:
      return "B";
  }
  return "?";
}

bool AutoChoice::uses(Estimator e) const { return std::find(tile.begin(), tile.end(), e) != tile.end(); }

double AutoChoice::share(Estimator e) const {
  return tile.empty() ? 0.0 : double(std::count(tile.begin(), tile.end(), e)) / double(tile.size());
}

nlohmann::json AutoChoice::toJson() const {
  nlohmann::json j = {{"tiles", tile.size()},        {"tiles_x", tilesX},
                      {"tiles_y", tilesY},           {"pilot_seconds", pilotSeconds},
                      {"pilot_pixels", pilotPixels}, {"pilot_pass_seconds", passSeconds},
                      {"B_screened_out", screenedB}, {"estimators", nlohmann::json::object()}};
  for (int e = 0; e < kEstimators; ++e)
    j["estimators"][estimatorName(Estimator(e))] = {
        {"share", share(Estimator(e))},
        {"cost_per_sample", cost[e]},
        {"relative_variance", variance[e]},
        {"efficiency", cost[e] * variance[e] > 0 ? 1.0 / (cost[e] * variance[e]) : 0.0},
        {"predicted_iterations", iterations[e]},
        {"rate_penalty", penalty[e]},
        {"relative_bias2", bias2[e]},
        {"bias_scale", biasScale[e]},
        {"predicted_relmse", predictedRelMse[e]},
        {"repeats", repeats[e]}};
  j["estimator_help"] = {{"pt", "the path tracer"},
                         {"A", "VSL cuts, depth-1 lights gathered"},
                         {"B", "VSL cuts, first bounce traced (--first-bounce trace)"}};
  std::string map;
  for (int y = 0; y < tilesY; ++y) {
    for (int x = 0; x < tilesX; ++x) map += estimatorName(tile[size_t(y * tilesX + x)])[0];
    if (y + 1 < tilesY) map += '/';
  }
  j["tile_map"] = map;  // rows from the top, p = path tracer
  j["gather_probability_B"] = gatherProbability;
  return j;
}

std::string AutoChoice::summary() const {
  std::string s;
  for (int e = 0; e < kEstimators; ++e) {
    const Estimator x = Estimator(e);
    s += std::string(s.empty() ? "" : ", ") + estimatorName(x) + " " +
         std::to_string(int(std::lround(100 * share(x)))) + "% of tiles (predicted relMSE " + fmt(predictedRelMse[e]) +
         (repeats[e] > 1 ? ", " + std::to_string(repeats[e]) + " paths a sample" : "") + ")";
  }
  return s + (screenedB ? "; B screened out" : "; B gathers with probability " + fmt(gatherProbability)) + "; pilot " +
         fmt(pilotSeconds) + " s on " + std::to_string(pilotPixels) + " pixels";
}

MethodParams autoComponent(const MethodParams& base, Estimator e) {
  MethodParams p = base;
  p.method = e == Estimator::Pt ? "pt" : "vsl-cuts";
  p.many.firstBounce = e == Estimator::B ? FirstBounce::Trace : FirstBounce::Gather;
  return p;
}

AutoChoice chooseEstimators(const Scene& scene, const MethodParams& base, double alpha) {
  const auto t0 = std::chrono::steady_clock::now();
  RenderParams rp;
  rp.width = base.width;
  rp.height = base.height;
  resolveResolution(scene, rp);
  const int w = rp.width, h = rp.height;
  AutoChoice c;
  c.tilesX = (w + render_detail::kTile - 1) / render_detail::kTile;
  c.tilesY = (h + render_detail::kTile - 1) / render_detail::kTile;
  const double npix = double(w) * double(h);
  auto strideFor = [&](double pixels) { return std::max(1, int(std::lround(std::sqrt(npix / pixels)))); };
  auto pixelsOf = [&](int stride) {
    std::vector<size_t> px;
    for (int y = 0; y < h; y += stride)
      for (int x = 0; x < w; x += stride) px.push_back(size_t(y) * size_t(w) + size_t(x));
    return px;
  };
  // The pilot's passes: A, B with its gather (T), B without it (R: the traced part alone, so
  // that B's gather can be played with a probability q) of one path a sample (R1, beside T for
  // the gather's variance) and of many (Rm, for the rest's own), and the path tracer.
  enum Pass { kA, kT, kR1, kRm, kPt, kPasses };
  const char* passNames[kPasses] = {"A", "B", "B_rest_1", "B_rest_repeated", "pt"};
  MethodParams pilotBase = base;
  pilotBase.trace.seed = hashCombine(base.trace.seed ^ kPilotSeed, 1);
  auto passParams = [&](int pass, int k) {
    const Estimator e = pass == kA ? Estimator::A : pass == kPt ? Estimator::Pt : Estimator::B;
    MethodParams mp = iterationParams(autoComponent(pilotBase, e), k, alpha);
    // R never gathers: it traces no lights (a light set it would not read cost 4 of the
    // pilot's 16 light-set builds and a third of its time on the wide spot room).
    if (pass == kR1 || pass == kRm) mp.many.gatherProbability = 0, mp.trace.count = 0;
    // The cut's floor (a fraction of the image's mean luminance) is probed on the first light
    // set and reused by the rest, and by the render's iterations (c.floorMean).
    if (c.floorMean >= 0) mp.many.cut.floorMean = c.floorMean;
    return mp;
  };
  auto make = [&](int pass, int k) {
    nlohmann::json st;
    auto made = makeIntegrator(scene, passParams(pass, k), &st);
    if (c.floorMean < 0 && st.contains("threshold_floor"))
      c.floorMean = st["threshold_floor"]["probe_mean_luminance"].get<float>();
    return made;
  };
  auto renderPass = [&](const Integrator& integ, int pass, int k, int stride) {
    RenderParams pr = rp;
    pr.spp = 1;
    pr.seed = hashCombine(base.trace.seed ^ kPilotSeed, uint64_t(2 + pass * kPilotIterations + k));
    pr.threads = base.trace.threads;
    pr.quiet = true;
    pr.pixelStride = stride;
    return render(scene, integ, pr);
  };
  auto rayUnits = [&](const Integrator& integ, const RenderOutput& out) {
    const nlohmann::json rep = integ.report(out.stats.rays, false);
    const double pairs = rep.contains("light_pixel_pairs") ? rep["light_pixel_pairs"].get<double>() : 0.0;
    return double(out.stats.rays.cameraRays + out.stats.rays.bounceRays + out.stats.rays.shadowRays) +
           kPairCost * pairs;
  };
  // The pilot's size: its cost kept to about kPilotShare of the budget's ray units, between
  // kMinPilotPixels (all of a small image) and a 16th of the image (at most kPilotPixels). Its
  // cost per pixel is about kPilotIterations x 3 of A's samples (A, T, the path tracer's
  // repeated paths), so A's first light set is measured first on the fewest pixels; that
  // integrator then renders the chosen pixels too.
  const int coarse = strideFor(std::min(kMinPilotPixels, npix));
  auto firstA = make(kA, 0);
  RenderOutput firstOut = renderPass(*firstA, kA, 0, coarse);
  const double coarseCost = rayUnits(*firstA, firstOut) / double(pixelsOf(coarse).size());
  const double spp = std::max(1, base.iterationSpp);
  const double budgetUnits = base.budgetSeconds > 0 && base.budgetIterations <= 0
                                 ? base.budgetSeconds * kNominalRate
                                 : std::max(1, base.budgetIterations) * spp * coarseCost * npix;
  const double affordable = kPilotShare * budgetUnits / (3 * kPilotIterations * std::max(coarseCost, 1.0));
  const double most = std::clamp(npix / 16, kMinPilotPixels, kPilotPixels);
  const int stride = affordable >= most              ? strideFor(most)
                     : affordable <= kMinPilotPixels ? coarse
                                                     : strideFor(affordable);
  const std::vector<size_t> pixels = pixelsOf(stride);
  const size_t n = pixels.size();
  c.pilotPixels = n;
  // lum[pass][k][i]: pilot pixel i's luminance in that pass's k-th iteration.
  std::vector<std::vector<std::vector<float>>> lum(kPasses, std::vector<std::vector<float>>(kPilotIterations));
  std::array<double, kPasses> passCost{};
  std::array<bool, kPasses> ran{};
  // The gatherers first: a path-traced pass then takes as many paths a sample as cost what
  // their sample does, so that it sees the path tracer's rare bright paths (a small lit area
  // found by a BSDF sample) about as often as the render will; 1-path passes would miss them
  // and understate its variance many times over.
  int ptRepeats = 1;
  auto runPass = [&](int pass) {
    const bool repeated = pass == kPt || pass == kRm;
    // As many paths as cost a gatherer's sample, from R1's cost (about a path-traced sample's).
    if (pass == kPt)
      ptRepeats =
          int(std::clamp(std::lround(std::max(passCost[kA], passCost[kT]) / std::max(passCost[kR1], 1.0)), 1L, 4096L));
    double units = 0;
    const auto start = std::chrono::steady_clock::now();
    for (int k = 0; k < kPilotIterations; ++k) {
      std::unique_ptr<Integrator> made = pass == kA && k == 0 ? std::move(firstA) : make(pass, k);
      const Repeated integ(made.get(), repeated ? ptRepeats : 1);
      RenderOutput out =
          pass == kA && k == 0 && stride == coarse ? std::move(firstOut) : renderPass(integ, pass, k, stride);
      units += rayUnits(*made, out);
      std::vector<float>& v = lum[size_t(pass)][size_t(k)];
      v.resize(n);
      for (size_t i = 0; i < n; ++i) {
        const float* px = &out.color.data[3 * pixels[i]];
        v[i] = luminance(Spectrum(px[0], px[1], px[2]));
      }
    }
    passCost[size_t(pass)] = units / double(kPilotIterations * n * size_t(repeated ? ptRepeats : 1));
    ran[size_t(pass)] = true;
    c.passSeconds[passNames[pass]] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  for (int pass : {kA, kT, kR1, kPt}) runPass(pass);

  // Per pixel, relative to mean^2 + the floor, with the mean over the unbiased passes (A, T and
  // the path tracer all estimate the image): the between-iteration variance of A's and the path
  // tracer's samples; for B, that of the rest R (a, from Rm), and of the gather G = T - R,
  // whose passes are independent: Var G ~ Var T - Var R1 (alike in how often they miss the
  // rest's rare paths) and (E G)^2 ~ (mean T - mean Rm)^2 less the means' own variance.
  // The gatherers' bias, the blur of their spheres: (mean A - mean pt)^2 less the two means'
  // own variance (the path tracer is unbiased), and the same for B (T). Until Rm has run, R1
  // stands in for it (one path a sample, which misses the rare paths: B's variance comes out
  // low, so that B can be screened out on it, never in).
  const double K = kPilotIterations;
  enum Figure { kFa, kFpt, kFrest, kFgatherVar, kFgatherMean2, kFbiasA, kFbiasB, kFigures };
  using PixelFigures = std::array<double, kFigures>;
  const int ntiles = c.tilesX * c.tilesY;
  std::vector<PixelFigures> tileSum;
  std::vector<double> tileCount;
  PixelFigures img{};
  double q = 1, perPixel = 0;
  struct Split {
    double traced, gathered, bias2;
  };
  auto split = [&](const PixelFigures& f, Estimator e) -> Split {
    if (e == Estimator::Pt) return {f[kFpt], 0, 0};
    if (e == Estimator::A) return {0, f[kFa], f[kFbiasA]};
    return {f[kFrest], f[kFgatherVar] / q + f[kFgatherMean2] * (1 / q - 1), f[kFbiasB]};
  };
  // The predicted relMSE of the budget: V / samples (the gathered part times the penalty), the
  // samples being the budget over the estimator's cost, plus the squared bias shrunk.
  auto predicted = [&](const Split& sp, int e) {
    const double samples = perPixel / c.cost[size_t(e)];
    const double bs = c.biasScale[size_t(e)];
    return (sp.traced + sp.gathered * c.penalty[size_t(e)]) / samples + sp.bias2 * bs * bs;
  };
  // A gatherer's squared bias counts only where the pilot resolves it: its estimate less
  // kBiasZ standard errors (from the figure's spread over the pixels), clipped at 0. Where the
  // path tracer's pilot is far noisier than the bias (the glossy room: 144 per path), the
  // unclipped estimate is noise of noise, and it had put half the room's tiles on the path tracer,
  // which A beat there 5x; other figures are their mean, clipped at 0.
  PixelFigures imgRaw{}, spread{};
  auto significant = [&](int f, double mean, double weight) {
    const bool bias = f == kFbiasA || f == kFbiasB;
    return std::max(mean - (bias && weight > 0 ? kBiasZ * std::sqrt(spread[size_t(f)] / weight) : 0.0), 0.0);
  };
  auto analyse = [&] {
    const int rest = ran[kRm] ? kRm : kR1;
    const double restPaths = ran[kRm] ? ptRepeats : 1;
    std::vector<PixelFigures> fig(n);
    for (size_t i = 0; i < n; ++i) {
      std::array<double, kPasses> mean{}, var{};
      for (int pass = 0; pass < kPasses; ++pass) {
        if (!ran[size_t(pass)]) continue;
        for (int k = 0; k < kPilotIterations; ++k) mean[size_t(pass)] += lum[size_t(pass)][size_t(k)][i] / K;
        for (int k = 0; k < kPilotIterations; ++k) {
          const double d = lum[size_t(pass)][size_t(k)][i] - mean[size_t(pass)];
          var[size_t(pass)] += d * d / (K - 1);
        }
      }
      const double m = (mean[kA] + mean[kT] + mean[kPt]) / 3;
      const double norm = m * m + kRelFloor;
      // Differences of estimates (the gather's, the biases) may come out negative at a pixel;
      // they are kept so, and clipped at 0 only in a tile's or the image's mean (clipping each
      // pixel would turn their noise into a positive bias).
      auto rel = [&](double v) { return std::isfinite(v) ? v / norm : 0.0; };
      const double g = mean[kT] - mean[size_t(rest)], dA = mean[kA] - mean[kPt], dB = mean[kT] - mean[kPt];
      // var[] of a pass is that of its samples: the path tracer's and Rm's hold ptRepeats paths.
      fig[i] = {rel(var[kA]),
                rel(var[kPt] * ptRepeats),
                rel(var[size_t(rest)] * restPaths),
                rel(var[kT] - var[kR1]),
                rel(g * g - (var[kT] + var[size_t(rest)]) / K),
                rel(dA * dA - (var[kA] + var[kPt]) / K),
                rel(dB * dB - (var[kT] + var[kPt]) / K)};
    }
    // Per tile: its pixels' mean, shrunk toward the image's by kTilePrior pixels' weight (a
    // tile of few pilot pixels, or of a rare firefly, leans on the image-wide figure).
    tileSum.assign(static_cast<size_t>(ntiles), PixelFigures{});
    tileCount.assign(size_t(ntiles), 0);
    img = PixelFigures{};
    for (size_t i = 0; i < n; ++i) {
      const int x = int(pixels[i] % size_t(w)), y = int(pixels[i] / size_t(w));
      const size_t t = size_t((y / render_detail::kTile) * c.tilesX + x / render_detail::kTile);
      for (int f = 0; f < kFigures; ++f)
        tileSum[t][size_t(f)] += fig[i][size_t(f)], img[size_t(f)] += fig[i][size_t(f)];
      tileCount[t] += 1;
    }
    // The spread of each figure over the pixels, for the bias figures' standard errors.
    for (int f = 0; f < kFigures; ++f) {
      imgRaw[size_t(f)] = n > 0 ? img[size_t(f)] / double(n) : 0.0;
      double ss = 0;
      for (size_t i = 0; i < n; ++i)
        ss += (fig[i][size_t(f)] - imgRaw[size_t(f)]) * (fig[i][size_t(f)] - imgRaw[size_t(f)]);
      spread[size_t(f)] = n > 1 ? ss / double(n - 1) : 0.0;
    }
    for (int f = 0; f < kFigures; ++f) img[size_t(f)] = significant(f, imgRaw[size_t(f)], double(n));
    // B's gather probability: the one-region form of efficiency-aware Russian roulette (Rath
    // et al. 2022): with the rest's variance a and cost c_R, the gather's second moment b and
    // cost c_G, V(q) = a + b / q - (E G)^2 and c(q) = c_R + q c_G, least V c at
    // q* = sqrt(b c_R / ((a - (E G)^2) c_G)), kept in [1/64, 1].
    const double cRest = passCost[size_t(rest)], cGather = std::max(passCost[kT] - passCost[kR1], 1e-9);
    const double b = img[kFgatherVar] + img[kFgatherMean2];
    const double aEff = std::max(img[kFrest] - img[kFgatherMean2], 1e-3 * img[kFrest] + 1e-12);
    c.gatherProbability = float(std::clamp(std::sqrt(b * cRest / (aEff * cGather)), 1.0 / 64, 1.0));
    q = c.gatherProbability;
    c.cost = {passCost[kPt], passCost[kA], cRest + q * cGather};
    for (int e = 0; e < kEstimators; ++e) {
      const Split sp = split(img, Estimator(e));
      c.variance[size_t(e)] = sp.traced + sp.gathered;
      c.bias2[size_t(e)] = sp.bias2;
    }
    // The budget in ray units a pixel; a gatherer's iterations in it (all of the image its
    // own) set its rate penalty and how far its radii, and with them its blur, shrink.
    perPixel = base.budgetSeconds > 0 && base.budgetIterations <= 0
                   ? budgetUnits / npix
                   : std::max(1, base.budgetIterations) * spp * std::max(c.cost[1], c.cost[2]);
    double pilotShrink = 0;  // the pilot's mean s_j^2
    for (int k = 1; k <= kPilotIterations; ++k) pilotShrink += radiusScaleSquared(k, alpha) / K;
    for (int e = 1; e < kEstimators; ++e) {
      double iterations = base.budgetIterations > 0 ? base.budgetIterations : perPixel / (spp * c.cost[size_t(e)]);
      c.iterations[size_t(e)] = std::max(1.0, std::floor(iterations));
      const int its = int(std::min(c.iterations[size_t(e)], 1e6));
      c.penalty[size_t(e)] = its > 1 ? std::pow(double(its), kGatherPenaltyExponent) : 1.0;
      // The blur is O(r^2): the mean image's is the pilot's times mean s_j^2 over the
      // iterations over the pilot's mean (one light set, iteration 0 alone, keeps the largest
      // radii). s_j^2 by progressive.h's recurrence as j runs (radiusScaleSquared(j) would redo
      // it for every j); beyond 4,096 iterations the mean moves little.
      const int terms = std::min(its, 4096);
      double shrink = 0, s2 = 1;
      for (int j = 1; j <= terms; ++j) {
        if (j > 1) s2 *= (j - 1 + alpha) / j;
        shrink += s2;
      }
      shrink /= terms;
      c.biasScale[size_t(e)] = pilotShrink > 0 ? shrink / pilotShrink : 1.0;
    }
    for (int e = 0; e < kEstimators; ++e) c.predictedRelMse[size_t(e)] = predicted(split(img, Estimator(e)), e);
  };
  analyse();
  // B is screened on R1's (low) figure of its rest: where even that puts it kScreenMargin
  // above the best of the path tracer and A image-wide, Rm (a path-traced pass of its own, a
  // third of the pilot) is not run and no tile takes B. (Screening B on R1 alone, before T,
  // saved nothing: one path a sample misses the rare paths that make most of B's error.)
  const double bestOther = std::min(c.predictedRelMse[0], c.predictedRelMse[1] * kUnbiasedMargin);
  c.screenedB = c.predictedRelMse[2] > kScreenMargin * bestOther;
  if (!c.screenedB) {
    runPass(kRm);
    analyse();
  }
  c.tile.resize(size_t(ntiles));
  for (size_t t = 0; t < size_t(ntiles); ++t) {
    const double wt = 1.0 / (tileCount[t] + kTilePrior);
    PixelFigures f;
    for (int k = 0; k < kFigures; ++k)
      f[size_t(k)] =
          significant(k, (tileSum[t][size_t(k)] + kTilePrior * imgRaw[size_t(k)]) * wt, tileCount[t] + kTilePrior);
    int best = 0;
    double bestScore = 0;
    for (int e = 0; e < (c.screenedB ? 2 : kEstimators); ++e) {
      // A black tile (every figure 0) takes the cheapest estimator.
      const double score =
          predicted(split(f, Estimator(e)), e) * (e == 0 ? 1.0 : kUnbiasedMargin) + 1e-15 * c.cost[size_t(e)];
      if (e == 0 || score < bestScore) best = e, bestScore = score;
    }
    c.tile[t] = Estimator(best);
  }
  // A path-traced sample costs what the costliest chosen gatherer's does (or, when the path
  // tracer has every tile, B's and at least kAllPtRepeats paths, so that an iteration stays long
  // against its fixed costs).
  const double ptCost = std::max(c.cost[size_t(Estimator::Pt)], 1.0);
  double ref = 0;
  for (Estimator e : {Estimator::A, Estimator::B})
    if (c.uses(e)) ref = std::max(ref, c.cost[size_t(e)]);
  if (ref == 0) ref = std::max(c.cost[size_t(Estimator::B)], kAllPtRepeats * ptCost);
  c.repeats[size_t(Estimator::Pt)] = int(std::clamp(std::lround(ref / ptCost), 1L, 4096L));
  c.pilotSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return c;
}

std::unique_ptr<Integrator> makeTiledIntegrator(const Scene& scene, const AutoChoice& choice,
                                                const MethodParams& iteration, nlohmann::json* stats) {
  std::array<std::unique_ptr<Integrator>, kEstimators> owned;
  nlohmann::json st = nlohmann::json::object();
  size_t lights = 0;
  for (int e = 0; e < kEstimators; ++e) {
    const Estimator x = Estimator(e);
    if (!choice.uses(x)) continue;
    nlohmann::json s;
    MethodParams mp = autoComponent(iteration, x);
    if (x == Estimator::B) mp.many.gatherProbability = choice.gatherProbability;
    owned[size_t(e)] = makeIntegrator(scene, mp, &s);
    if (x == Estimator::Pt) continue;
    if (s.contains("lights")) lights += s["lights"].get<size_t>();
    // A's figures first, B's beside them (their warnings joined).
    if (st.empty()) {
      st = s;
    } else {
      for (const auto& wng : s["warnings"]) st["warnings"].push_back(wng);
    }
    st[std::string("estimator_") + estimatorName(x)] = s;
  }
  if (lights > 0 || st.contains("lights")) st["lights"] = lights;
  if (!st.contains("warnings")) st["warnings"] = nlohmann::json::array();
  st["auto"] = choice.toJson();
  st["auto"]["summary"] = choice.summary();
  if (stats) *stats = st;
  return std::make_unique<TiledIntegrator>(std::move(owned), choice);
}

}  // namespace vslcuts
