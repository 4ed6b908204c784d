#include "integrator/methods.h"

#include <algorithm>
#include <chrono>

#include "core/error.h"
#include "manylight/view_cull.h"

namespace vslcuts {

const std::vector<std::string>& methodNames() {
  static const std::vector<std::string> names = {"pt", "vpl", "vsl", "vpl-cuts", "vsl-cuts"};
  return names;
}

int defaultSpp(const std::string& method) { return method == "pt" ? 16 : 4; }

std::unique_ptr<Integrator> makeIntegrator(const Scene& scene, MethodParams p, nlohmann::json* stats) {
  if (p.method == "pt") return std::make_unique<PathTracer>(p.path);
  bool known = std::find(methodNames().begin(), methodNames().end(), p.method) != methodNames().end();
  if (!known) {
    std::string known;
    for (const auto& n : methodNames()) known += (known.empty() ? "" : ", ") + n;
    throw InputError("--method", "unknown method '" + p.method + "' (known: " + known + ")");
  }
  p.trace.maxDepth = p.path.maxDepth;
  p.many.maxDepth = p.path.maxDepth;
  bool vsl = p.method == "vsl" || p.method == "vsl-cuts";
  p.many.method = vsl ? ManyLightMethod::Vsl : ManyLightMethod::Vpl;
  p.many.cuts = p.method == "vpl-cuts" || p.method == "vsl-cuts";
  p.many.seed = p.trace.seed;
  VirtualLightSet set = traceVirtualLights(scene, p.trace);
  nlohmann::json st = {{"lights", set.lights.size()},
                       {"light_paths", set.paths},
                       {"light_rays", set.rays},
                       {"bytes_per_light", sizeof(VirtualLight)},
                       {"time_generation", set.seconds},
                       {"glossy_lights", set.anyGlossy}};
  if (set.lights.empty() && p.trace.count > 0 && p.path.maxDepth != 0 && p.path.maxDepth != 1)
    st["warning"] = "no light path stored a virtual light (only delta surfaces or nothing hit?)";
  if (vsl) {
    RadiusStats rs = assignVslRadii(set.lights, p.radius, scene.bounds().diagonal(), p.trace.threads);
    st["radius"] = {{"min", rs.min}, {"median", rs.median}, {"max", rs.max},
                    {"clamp_min", rs.rMin}, {"clamp_max", rs.rMax}, {"k", p.radius.k},
                    {"scale", p.radius.scale}};
    st["time_knn"] = rs.seconds;
  }
  if (p.cullView && !set.lights.empty()) {
    float aspect = p.viewAspect > 0 ? p.viewAspect : (scene.camera.aspectRatio > 0 ? scene.camera.aspectRatio : 1.0f);
    size_t dropped = cullOutsideView(set.lights, visibleBounds(scene, aspect));
    st["dropped_outside_view"] = dropped;
  }
  auto integ = std::make_unique<ManyLightIntegrator>(scene, std::move(set.lights), p.many);
  if (!vsl) st["clamp_value"] = integ->clampValue();
  if (p.many.cuts) {
    if (const LightTree* t = integ->tree()) {
      st["tree"] = {{"nodes", t->stats().nodes}, {"depth", t->stats().depth},
                    {"bytes_per_node", LightTree::bytesPerNode()}, {"time_build", t->stats().seconds}};
    } else {
      st["tree"] = {{"skipped", "at most " + std::to_string(p.many.treeThreshold) +
                                    " lights: every light is evaluated, no tree"}};
    }
    if (integ->droppedForDepth() > 0) st["dropped_for_max_depth"] = integ->droppedForDepth();
  }
  if (stats) *stats = st;
  return integ;
}

nlohmann::json toJson(const MethodParams& p) {
  nlohmann::json j = {{"method", p.method}, {"max_depth", p.path.maxDepth}, {"rr_depth", p.path.rrDepth}};
  if (p.method == "pt") return j;
  j["lights"] = p.trace.count;
  j["cull_view"] = p.cullView;
  if (p.method.rfind("vpl", 0) == 0) {
    const char* modes[] = {"none", "term", "geometry"};
    j["clamp_mode"] = modes[int(p.many.vpl.clampMode)];
    j["clamp"] = p.many.vpl.clamp;
    j["clamp_distance"] = p.many.vpl.clampDistance;
    j["diffuse_emission"] = p.many.vpl.diffuseEmission;
  } else {
    j["vsl_k"] = p.radius.k;
    j["vsl_scale"] = p.radius.scale;
    j["vsl_rmin"] = p.radius.rMin;
    j["vsl_rmax"] = p.radius.rMax;
    j["vsl_min_rounds"] = p.many.vsl.minRounds;
    j["vsl_max_rounds"] = p.many.vsl.maxRounds;
  }
  if (p.method.find("cuts") != std::string::npos) {
    j["cut_error"] = p.many.cut.error;
    j["max_cut"] = p.many.cut.maxCut;
    j["stochastic"] = p.many.cut.stochastic;
    j["cut_group"] = p.many.cut.group;
  }
  return j;
}

nlohmann::json cutStatsJson(const Scene& scene, const Integrator& integ, const RayCounters& rays,
                            int width, int height, int slackPixels) {
  const auto* ml = dynamic_cast<const ManyLightIntegrator*>(&integ);
  if (!ml || !ml->tree()) return nlohmann::json::object();
  double cuts = double(rays.cuts);
  nlohmann::json j = {{"average", cuts > 0 ? double(rays.cutNodes) / cuts : 0.0},
                      {"max", rays.maxCutSize},
                      {"cuts", rays.cuts},
                      {"capped", rays.cutsCapped},
                      {"capped_percent", cuts > 0 ? 100.0 * double(rays.cutsCapped) / cuts : 0.0},
                      {"ended_by_threshold_percent", cuts > 0 ? 100.0 * (1.0 - double(rays.cutsCapped) / cuts) : 0.0}};
  if (slackPixels > 0) {
    auto t0 = std::chrono::steady_clock::now();
    ManyLightIntegrator::Slack s = ml->cutSlack(scene, width, height, slackPixels);
    j["slack"] = {{"points", s.points}, {"refined_nodes", s.nodes}, {"median", s.median}, {"p90", s.p90},
                  {"time_slack", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  }
  return j;
}

int slackPixelsFor(size_t lights, double budget) {
  return int(std::clamp(budget / double(std::max<size_t>(lights, 1)), 4.0, 64.0));
}

}  // namespace vslcuts
