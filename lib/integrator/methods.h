// From a method name and its parameter structs to a ready integrator: the one place that knows
// which stages each method needs (pt: none; vpl: light tracing; vsl: + k-NN radii).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "integrator/many_light.h"
#include "integrator/path_tracer.h"
#include "manylight/light_tracer.h"
#include "manylight/vsl_radius.h"

namespace vslcuts {

struct MethodParams {
  std::string method = "pt";
  PathParams path;
  LightTraceParams trace;
  ManyLightParams many;
  VslRadiusParams radius;
  bool cullView = true;   // drop virtual lights that cannot reach what the camera sees
  float viewAspect = 0;   // image aspect for that test (0: the camera's, else 1)
};

const std::vector<std::string>& methodNames();
int defaultSpp(const std::string& method);

// Builds the integrator (tracing lights etc. as the method needs); `stats` receives the
// preparation figures (lights, radii, times). Throws InputError for an unknown method.
std::unique_ptr<Integrator> makeIntegrator(const Scene& scene, MethodParams params,
                                           nlohmann::json* stats);

nlohmann::json toJson(const MethodParams& p);

// The cut figures of a render (empty for methods without cuts): average and largest cut, cuts
// that hit --max-cut (count, %), the share of cuts that ended by the threshold, and with
// `slackPixels` > 0 the median and 90th percentile of bound / exact contribution over refined
// nodes at that many probe pixels (ManyLightIntegrator::cutSlack; timed as "time_slack").
nlohmann::json cutStatsJson(const Scene& scene, const Integrator& integ, const RayCounters& rays,
                            int width, int height, int slackPixels);
// Probe pixels for cutSlack within about `budget` light evaluations (4 to 64).
int slackPixelsFor(size_t lights, double budget = 2e7);

}  // namespace vslcuts
