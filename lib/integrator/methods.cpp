#include "integrator/methods.h"

#include <algorithm>

#include "core/error.h"
#include "manylight/emitter_samples.h"
#include "manylight/gather_brute.h"
#include "manylight/view_cull.h"

namespace vslcuts {

namespace {

const char* clampModeName(ClampMode m) {
  const char* names[] = {"none", "term", "geometry"};
  return names[int(m)];
}

// Light kinds.
const LightKindInfo kVpl{
    "vpl", false, {"--clamp-mode", "--clamp", "--clamp-distance", "--diffuse-emission"},
    [](const MethodParams& p) { return makeVplKind(p.many.vpl); },
    [](const MethodParams& p, nlohmann::json& j) {
      j["clamp_mode"] = clampModeName(p.many.vpl.clampMode);
      j["clamp"] = p.many.vpl.clamp;
      j["clamp_distance"] = p.many.vpl.clampDistance;
      j["diffuse_emission"] = p.many.vpl.diffuseEmission;
    }};
const LightKindInfo kVsl{
    "vsl", true, {"--vsl-k", "--vsl-scale", "--vsl-rmin", "--vsl-rmax", "--vsl-max-rounds", "--vsl-hit-chance"},
    [](const MethodParams& p) { return makeVslKind(p.many.vsl); },
    [](const MethodParams& p, nlohmann::json& j) {
      j["vsl_k"] = p.radius.k;
      j["vsl_scale"] = p.radius.scale;
      j["vsl_rmin"] = p.radius.rMin;
      j["vsl_rmax"] = p.radius.rMax;
      j["vsl_min_rounds"] = p.many.vsl.minRounds;
      j["vsl_max_rounds"] = p.many.vsl.maxRounds;
      j["vsl_hit_chance"] = p.many.vsl.hitChance;
    }};

// Gatherers.
const GathererInfo kBrute{"brute", {}, false, [](const MethodParams&) { return makeBruteGatherer(); },
                          [](const MethodParams&, nlohmann::json&) {}};
const GathererInfo kCut{
    "cut", {"--cut-error", "--cut-floor", "--max-cut", "--stochastic", "--cut-group", "--direct", "--direct-samples", "--direct-env"},
    true,
    [](const MethodParams& p) {
      return makeCutGatherer(CutGatherParams{p.many.cut, p.many.treeThreshold, p.many.treeBuild, p.many.treeLeafLights});
    },
    [](const MethodParams& p, nlohmann::json& j) {
      j["cut_error"] = p.many.cut.error;
      j["max_cut"] = p.many.cut.maxCut;
      j["stochastic"] = p.many.cut.stochastic;
      j["cut_group"] = p.many.cut.group;
      const char* modes[] = {"sample", "cut", "auto"};
      j["direct"] = modes[int(p.many.direct)];
      if (p.many.direct != DirectMode::Sample) {
        j["direct_samples"] = p.many.directSamples;
        j["direct_env"] = p.many.envInCut ? "cut" : "sample";
      }
    }};
const GathererInfo kMrcs{"mrcs", {"--rows", "--clusters"}, false,
                         [](const MethodParams& p) { return makeMrcsGatherer(p.many.mrcs); },
                         [](const MethodParams& p, nlohmann::json& j) {
                           j["rows"] = p.many.mrcs.rows;
                           j["clusters"] = p.many.mrcs.clusters;
                         }};

const std::vector<std::string> kLightOptions = {"--lights", "--cull-view", "--iterations", "--radius-alpha"};

}  // namespace

const std::vector<MethodInfo>& methods() {
  static const std::vector<MethodInfo> table = {
      {"pt", nullptr, nullptr, 16, "reference path tracer"},
      {"vpl", &kVpl, &kBrute, 4, "instant radiosity, the clamped baseline, every light at every pixel"},
      {"vsl", &kVsl, &kBrute, 4, "virtual spherical lights, every light at every pixel"},
      {"vpl-cuts", &kVpl, &kCut, 4, "VPLs with a light tree and per-pixel cuts"},
      {"vsl-cuts", &kVsl, &kCut, 4, "VSLs with a light tree and per-pixel cuts"},
      {"vpl-mrcs", &kVpl, &kMrcs, 4, "VPLs with matrix row-column sampling (one clustering for the image)"},
      {"vsl-mrcs", &kVsl, &kMrcs, 4, "VSLs with matrix row-column sampling (Hasan et al. 2009)"},
  };
  return table;
}

bool MethodInfo::usesOption(const std::string& o) const {
  auto in = [&](const std::vector<std::string>& v) { return std::find(v.begin(), v.end(), o) != v.end(); };
  if (!kind) return false;
  return in(kLightOptions) || in(kind->options) || in(gatherer->options);
}

nlohmann::json methodsJson() {
  nlohmann::json out = nlohmann::json::array();
  for (const MethodInfo& m : methods()) {
    nlohmann::json options = nlohmann::json::array();
    if (m.kind)
      for (const auto* list : {&kLightOptions, &m.kind->options, &m.gatherer->options})
        for (const std::string& o : *list) options.push_back(o);
    out.push_back({{"name", m.name},
                   {"kind", m.kind ? nlohmann::json(m.kind->name) : nlohmann::json()},
                   {"gatherer", m.gatherer ? nlohmann::json(m.gatherer->name) : nlohmann::json()},
                   {"default_spp", m.defaultSpp},
                   {"help", m.help},
                   {"options", options}});
  }
  return out;
}

std::vector<std::string> methodSpecificOptions() {
  std::vector<std::string> out = kLightOptions;
  for (const MethodInfo& m : methods())
    if (m.kind) {
      out.insert(out.end(), m.kind->options.begin(), m.kind->options.end());
      out.insert(out.end(), m.gatherer->options.begin(), m.gatherer->options.end());
    }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

const std::vector<std::string>& methodNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const MethodInfo& m : methods()) v.push_back(m.name);
    return v;
  }();
  return names;
}

const MethodInfo& methodInfo(const std::string& name) {
  for (const MethodInfo& m : methods())
    if (m.name == name) return m;
  std::string known;
  for (const auto& n : methodNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("--method", "unknown method '" + name + "' (known: " + known + ")");
}

int defaultSpp(const std::string& method) { return methodInfo(method).defaultSpp; }

DirectPlan directPlan(const Scene& scene, const MethodParams& p) {
  DirectPlan plan;
  const MethodInfo& info = methodInfo(p.method);
  if (!info.gatherer || !info.gatherer->directInTree || p.many.direct == DirectMode::Sample) return plan;
  const LightSet& ls = scene.lights;
  // Auto: through the cut where there are many emitters (sampling then wastes samples on lights
  // that hardly matter), sampled where a few emitters make light sampling with MIS cheap and
  // exact (the same rule as the light sampler's). The environment stays sampled (with MIS
  // against the BSDF) unless --direct-env cut: as fixed directions in the tree its glossy
  // reflections become dots (README, #11).
  if (p.many.direct == DirectMode::Auto && ls.emissiveTris.size() + ls.punctual.size() <= kAutoTreeEmitters)
    return plan;
  plan.cut = true;
  if (!ls.emissiveTris.empty()) plan.triangleSamples = p.many.directSamples > 0 ? p.many.directSamples : defaultEmitterSamples(scene);
  plan.punctual = ls.punctual.size();
  if (ls.hasEnv() && p.many.envInCut)
    plan.environmentSamples = p.many.directSamples > 0 ? p.many.directSamples : kDefaultEnvironmentSamples;
  plan.environmentSampled = ls.hasEnv() && !p.many.envInCut;
  return plan;
}

std::unique_ptr<Integrator> makeIntegrator(const Scene& scene, MethodParams p, nlohmann::json* stats) {
  const MethodInfo& info = methodInfo(p.method);
  if (!info.kind) return std::make_unique<PathTracer>(p.path);
  p.trace.maxDepth = p.path.maxDepth;
  // Checked (and counted, so the light set is allocated once) before any light is traced.
  const DirectPlan direct = directPlan(scene, p);
  p.trace.reserveExtra = direct.lights();
  VirtualLightSet set = traceVirtualLights(scene, p.trace);
  nlohmann::json st = {{"lights", set.lights.size()},
                       {"light_paths", set.paths},
                       {"light_rays", set.rays},
                       {"bytes_per_light_record", sizeof(VirtualLight)},  // the light alone; see "memory"
                       {"time_generation", set.seconds},
                       {"glossy_lights", set.anyGlossy},
                       {"warnings", nlohmann::json::array()}};
  if (set.lights.empty() && p.trace.count > 0 && p.path.maxDepth != 0 && p.path.maxDepth != 1)
    st["warnings"].push_back("no light path stored a virtual light (only delta surfaces or nothing hit?)");
  RadiusStats rs;
  if (info.kind->needsRadii) {
    rs = assignVslRadii(set.lights, p.radius, scene.bounds().diagonal(), p.trace.threads);
    st["radius"] = {{"min", rs.min}, {"median", rs.median}, {"max", rs.max},
                    {"clamp_min", rs.rMin}, {"clamp_max", rs.rMax}, {"k", p.radius.k},
                    {"scale", p.radius.scale}};
    st["time_knn"] = rs.seconds;
  }
  const bool directCut = direct.cut;
  if (directCut) {
    // The emitters as tree lights (after the k-NN: the triangle samples' radii come from their
    // area, the others are points).
    size_t got = appendEmitterSamples(scene, direct.triangleSamples, p.trace.seed, rs.rMin,
                                      info.kind->needsRadii ? rs.rMax : 0.0f, set.lights, p.radius.shrink);
    size_t punctual = appendPunctualLights(scene, set.lights);
    size_t env = appendEnvironmentSamples(scene, direct.environmentSamples, p.trace.seed, set.lights);
    st["direct"] = {{"mode", "cut"}, {"emitter_samples", got}, {"punctual_lights", punctual},
                    {"environment_samples", env}, {"environment_sampled", direct.environmentSampled}};
  }
  if (p.cullView && !set.lights.empty()) {
    float aspect = p.viewAspect > 0 ? p.viewAspect : (scene.camera.aspectRatio > 0 ? scene.camera.aspectRatio : 1.0f);
    size_t dropped = cullOutsideView(set.lights, visibleBounds(scene, aspect));
    st["dropped_outside_view"] = dropped;
  }
  ManyLightSetup setup;
  setup.name = info.name;
  setup.maxDepth = p.path.maxDepth;
  setup.seed = p.trace.seed;
  setup.width = p.width;
  setup.height = p.height;
  setup.threads = p.trace.threads;
  setup.quiet = p.quiet;
  setup.directByCut = directCut;
  setup.environmentSampled = directCut && direct.environmentSampled;
  auto integ = std::make_unique<ManyLightIntegrator>(scene, std::move(set.lights), info.kind->make(p),
                                                     info.gatherer->make(p), setup, st);
  if (stats) *stats = st;
  return integ;
}

nlohmann::json toJson(const MethodParams& p) {
  const MethodInfo& info = methodInfo(p.method);
  nlohmann::json j = {{"method", p.method}, {"max_depth", p.path.maxDepth}, {"rr_depth", p.path.rrDepth}};
  if (!info.kind) return j;
  j["lights"] = p.trace.count;
  j["cull_view"] = p.cullView;
  info.kind->toJson(p, j);
  info.gatherer->toJson(p, j);
  return j;
}

}  // namespace vslcuts
