// Progressive many-light rendering: iteration i (0-based) traces its own light set, prepares it
// (radii, tree, MRCS rows) and renders its samples; the image is the mean over the iterations,
// and memory stays one light set whatever their number (render.h, renderIterations).
//
// Consistency (docs/progressive.md has the derivation). Iteration i uses the radius scale s_i and
// the VPL clamp scale 1 / s_i^2 of progressive photon mapping's recurrence (Hachisuka and Jensen
// 2009; Knaus and Zwicker 2011), with the 1-based index j = i + 1:
//
//   s_1 = 1,   s_j^2 = s_{j-1}^2 (j - 1 + alpha) / j  =  prod_{k=2..j} (k - 1 + alpha) / k,
//
// so s_j^2 = Gamma(j + alpha) / (Gamma(1 + alpha) Gamma(j + 1)) ~ j^(alpha - 1) / Gamma(1 + alpha).
// A VSL's blur bias is O(r^2) and falls as s_j^2; its variance grows at most as 1 / s_j^2 (the
// sphere's peak, Phi / (pi r^2)). Over N iterations the mean's bias is O(N^(alpha - 1)) and its
// variance O(N^(-alpha)), both -> 0 for alpha in (0, 1): the mean is consistent. The clamp
// c_j = c_1 / s_j^2 rises as j^(1 - alpha); clamped VPLs converge the same way.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>

#include "integrator/auto_method.h"
#include "integrator/methods.h"
#include "integrator/render.h"

namespace vslcuts {

// 0.3, not photon mapping's 2/3: at equal time it gives the lower relMSE on the glossy room and
// the wide spot room (the variance grows far less than the 1 / r^2 that 2/3 guards against);
// docs/progressive.md.
constexpr float kDefaultRadiusAlpha = 0.3f;

// s_j^2 for the 1-based iteration j (1 at j = 1), computed in double by the recurrence.
double radiusScaleSquared(int j, double alpha);
// The method parameters of 0-based iteration i: iteration 0 is the base (so one iteration is a
// single-light-set render, bit for bit); later ones have their own light-set seed (keyed by the
// seed and i), radii times s_{i+1} and the VPL clamp times 1 / s_{i+1}^2.
MethodParams iterationParams(const MethodParams& base, int i, double alpha);

// Builds a new integrator for each iteration of a many-light method (makeIntegrator on
// iterationParams), dropping the previous one first; for `auto`, the pilot's choice once and
// then each iteration's estimators (auto_method.h).
class ProgressiveSource : public IterationSource {
 public:
  ProgressiveSource(const Scene& scene, const MethodParams& base, double alpha);
  const Integrator& integrator(int iteration) override;
  bool progressive() const override { return true; }
  std::vector<std::string> aovNames() const override { return aovNames_; }
  // The preparation figures of the latest iteration (makeIntegrator's stats).
  const nlohmann::json& lastPrepare() const { return prepare_; }
  const Integrator* current() const { return current_.get(); }

 private:
  const Scene& scene_;
  MethodParams base_;
  double alpha_;
  std::unique_ptr<AutoChoice> choice_;  // `auto`: the pilot's, made before the first iteration
  bool floorProbed_ = false;            // the cut's floor taken from iteration 0 (or not needed)
  std::unique_ptr<Integrator> current_;
  nlohmann::json prepare_;
  std::vector<std::string> aovNames_;
};

}  // namespace vslcuts
