// The JSON record of one run (render parameters, times, rays, the method's own figures, scene
// counts, warnings): the one place that builds it, for `render --stats`, studies and benches.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integrator/memory.h"
#include "integrator/render.h"

namespace vslcuts {

struct RunRecord {
  const Scene* scene = nullptr;
  const Integrator* integrator = nullptr;
  nlohmann::json params;   // toJson(MethodParams) + the render's own (size, spp, seed, ...)
  nlohmann::json prepare;  // makeIntegrator's figures
  const RenderOutput* output = nullptr;
  double loadSeconds = 0, prepareSeconds = 0;
  std::vector<std::string> warnings;
  std::string outputPath;
  bool full = false;  // costly diagnostics (the cut's bound slack)
  // The run's memory estimate (checkRunMemory, integrator/run.h), when it made one: memory.estimate,
  // .estimate_image and .estimate_bytes_per_light beside the measured .peak_rss.
  const MemoryEstimate* memory = nullptr;
};

// The light sampler of next-event estimation: which, why, and the tree's size.
nlohmann::json lightSamplerJson(const LightSet& lights);
// The process's peak resident set so far (getrusage), bytes.
uint64_t peakRssBytes();
// The record: the same keys for `render --stats`, Python's stats and a study's runs (`interrupted`
// at the top level, as in params).
nlohmann::json runJson(const RunRecord& r);
// A progressive render's iterations: count, resumed, the preparation's share of their time, and
// per iteration its time, samples and (given a reference) error.
nlohmann::json iterationsJson(const RenderStats& st);
// The run plan (`plan` in --stats): each optional stage of the scene and of the method's
// preparation `prep` (null for the path tracer), whether it runs, why, and its measured seconds
// where it has any: the emitter tree, the environment, the alpha filter, textures,
// transmission; virtual lights, the k-NN, glossy lobes, sharp lobes, view culling, the light
// tree and direct light through the cut.
nlohmann::json planJson(const Scene& scene, const nlohmann::json& prep);
// The plan on one line: the stages that run (with their seconds) and those that do not.
std::string planLine(const nlohmann::json& plan);

// A method's counter by its slot name (Integrator::statNames); 0 when it has none of that name.
uint64_t counterByName(const Integrator& integ, const RayCounters& c, const std::string& name);

// The warnings in makeIntegrator's figures (an array under "warnings"), for the log.
std::vector<std::string> prepareWarnings(const nlohmann::json& prepare);

}  // namespace vslcuts
