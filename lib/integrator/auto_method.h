// `--method auto`: the best image for the time, chosen per image tile by measurement among three
// estimators (docs/hybrid.md):
//   pt  the path tracer;
//   A   VSL cuts with the depth-1 lights gathered (the progressive many-light method);
//   B   VSL cuts with one indirect bounce traced and the lights of depth >= 2 gathered
//       (--first-bounce trace, many_light.h).
// A pilot renders each estimator over kPilotIterations independent light sets, on a 16th of the
// image's pixels (every n-th of each row and column; 256 to kPilotPixels) or fewer where that
// would cost more than kPilotShare of the budget, outside the image. Per tile it
// measures the between-iteration relative variance V of a sample (which holds the light set's
// share, unlike the spread of one iteration's samples), and per estimator a deterministic cost
// c per sample in ray units (rays + kPairCost x light-pixel pairs), so that the choice depends
// on neither the timing nor the thread count. B is measured with and without its gather, which
// gives the gather probability q of least variance x cost (--gather-probability). Each tile takes the estimator of
// least V c, its efficiency's inverse, times a gatherer's penalty for its slower rate over the iterations the budget
// holds (kGatherPenaltyExponent), plus a gatherer's squared bias: the pilot's mean against the path tracer's (counted
// only beyond kBiasZ standard errors), shrunk as the radii will over those iterations. Precisely, the predicted relMSE
// V / (budget / c) + bias^2 is least. The render then runs iterations as a progressive method does; a tile that chose
// the path tracer makes each of its samples the mean of `repeats` paths, as many as cost what the costliest chosen
// gatherer's sample costs, so that every tile spends about the same time per iteration. All three estimators are
// consistent for the same limit and the choice comes from samples independent of the image's, so the image is
// consistent.
//
// | parameter           | default | meaning                                                 |
// |---------------------|---------|---------------------------------------------------------|
// | kPilotIterations    | 4       | light sets (and path-traced passes) per estimator        |
// | kPilotPixels        | 1024    | most pilot pixels (a 16th of the image, at least 256)    |
// | kPilotShare         | 0.04    | the pilot's share of the budget above 256 pixels         |
// | kScreenMargin       | 2       | B left out, unmeasured in full, this far behind          |
// | kPairCost           | see .cpp| a light-pixel pair's cost in rays (measured)             |
// | kTilePrior          | 16      | pixels' weight of the image-wide V in a tile's estimate  |
// | kGatherPenaltyExp.  | 0.35    | a gatherer's error over N iterations: V / N x N^0.35     |
// | kUnbiasedMargin     | 1.2     | a gatherer must be predicted this much below pt          |
// | kBiasZ              | 2       | standard errors taken off a bias estimate                |
// | kAllPtRepeats       | 8       | fewest paths a sample when pt has every tile             |
#pragma once

#include <array>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integrator/methods.h"

namespace vslcuts {

enum class Estimator : uint8_t { Pt = 0, A = 1, B = 2 };
constexpr int kEstimators = 3;
const char* estimatorName(Estimator e);

struct AutoChoice {
  int tilesX = 0, tilesY = 0;
  std::vector<Estimator> tile;                 // row-major, render_detail.h's tiles
  std::array<double, kEstimators> cost{};      // ray units per sample
  std::array<double, kEstimators> variance{};  // image-wide relative variance of one sample
  std::array<int, kEstimators> repeats{1, 1, 1};
  // A gatherer's predicted iterations in the budget and the factor its slower rate costs over
  // them (1 for the path tracer and for one light set).
  std::array<double, kEstimators> iterations{1, 1, 1}, penalty{1, 1, 1};
  // A gatherer's squared relative bias in the pilot (the spheres' blur, against the path
  // tracer), the factor by which the budget's iterations shrink it, and each estimator's
  // predicted relMSE at the budget (image-wide).
  std::array<double, kEstimators> bias2{}, biasScale{1, 1, 1}, predictedRelMse{};
  float gatherProbability = 1;  // B's (--gather-probability), from the pilot
  // The image's mean luminance the pilot's first light set probed for the cut's threshold
  // floor (CutParams::floorMean), reused by every iteration; < 0: not probed.
  float floorMean = -1;
  double pilotSeconds = 0;
  size_t pilotPixels = 0;
  std::map<std::string, double> passSeconds;  // the pilot's time per pass (A's first build in A)
  // B left out on its screen (its low estimate far above the best other's; auto_method.cpp).
  bool screenedB = false;
  bool uses(Estimator e) const;
  double share(Estimator e) const;  // of the tiles
  nlohmann::json toJson() const;
  std::string summary() const;  // one line: the shares, costs and repeats
};

// The parameters of estimator e's method from those of `auto` (the options it was given).
MethodParams autoComponent(const MethodParams& base, Estimator e);
// The pilot and the per-tile choice, for an image of base.width x base.height; `alpha` is the
// progressive radius schedule's (the pilot's light sets are the first iterations' of their own).
AutoChoice chooseEstimators(const Scene& scene, const MethodParams& base, double alpha);
// The integrator of one iteration: the estimators the choice uses, on the light sets of
// `iteration` (methods' iterationParams already applied), each tile rendered by its own.
std::unique_ptr<Integrator> makeTiledIntegrator(const Scene& scene, const AutoChoice& choice,
                                                const MethodParams& iteration, nlohmann::json* stats);

}  // namespace vslcuts
