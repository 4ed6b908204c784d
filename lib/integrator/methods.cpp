#include "integrator/methods.h"

#include <algorithm>

#include "core/error.h"
#include "integrator/auto_method.h"
#include "integrator/gather_brute.h"
#include "integrator/progressive.h"
#include "manylight/emitter_samples.h"
#include "manylight/light_tree.h"
#include "manylight/view_cull.h"

namespace vslcuts {

namespace {

// Light kinds.
MethodOption diffuseEmissionOption() {
  MethodOption o;
  o.name = "--diffuse-emission";
  o.type = OptionType::Choice;
  o.choices = {"auto", "true", "false"};
  o.help =
      "vpl: lights emit only their diffuse part (true: the classic clamped baseline), or their whole BSDF "
      "(false); auto: true for one light set, false when progressive (the dropped glossy emission is a bias "
      "that no number of iterations removes)";
  o.get = [](const MethodParams& p) {
    const auto& d = p.many.vpl.diffuseEmission;
    return std::string(!d ? "auto" : *d ? "true" : "false");
  };
  o.set = [](MethodParams& p, const std::string& v) {
    if (v == "auto")
      p.many.vpl.diffuseEmission.reset();
    else
      p.many.vpl.diffuseEmission = v == "true";
  };
  o.json = [](const MethodParams& p) { return nlohmann::json(p.many.vpl.emitsDiffuseOnly()); };
  return o;
}

// Points: no step after tracing (the kind's prepare keeps every radius 0).
PreparedSet noPreparation(std::vector<VirtualLight>&, const MethodParams&, float) { return {}; }
void noIdentity(const MethodParams&, nlohmann::json&) {}

const LightKindInfo kVpl{
    "vpl",
    "VPLs",
    "instant radiosity, the clamped baseline",
    {choiceOption<ClampMode>(
         "--clamp-mode", [](MethodParams& p) -> ClampMode& { return p.many.vpl.clampMode; },
         {"none", "term", "geometry"}, "vpl: term (min(C_i, c) on luminance), geometry (cos cos / d^2 <= b) or none"),
     realOption(
         "--clamp", [](MethodParams& p) -> float& { return p.many.vpl.clamp; }, 0, 1e30,
         "vpl: the clamp c or b; 0 = automatic from --clamp-distance"),
     [] {
       MethodOption o = realOption(
           "--clamp-distance", [](MethodParams& p) -> float& { return p.many.vpl.clampDistance; }, 0, 10,
           "vpl: automatic clamp = an average light's value at this distance (scene "
           "diagonals); 0: 0.05 for one light set, 0.01 when progressive (the lights then "
           "emit their glossy peaks)");
       o.json = [](const MethodParams& p) { return nlohmann::json(p.many.vpl.autoClampDistance()); };
       return o;
     }(),
     diffuseEmissionOption()},
    [](const MethodParams& p) { return makeVplKind(p.many.vpl); },
    noPreparation,
    noIdentity,
    0,
    [](MethodParams& p, const MethodParams& first, double s2) {
      p.many.vpl.clampScale = first.many.vpl.clampScale * float(1.0 / s2);
    },
    SharpCaustics::Path,
    false,
    0.2f,
    1.05f,
    "vpl clamped",
    [](MethodParams& p, bool progressive) { p.many.vpl.progressive = progressive; }};

// The k-NN radii (manylight/vsl_radius.h) and what they read.
PreparedSet assignRadii(std::vector<VirtualLight>& lights, const MethodParams& p, float sceneDiagonal) {
  PreparedSet out;
  RadiusStats& rs = out.radius;
  rs = assignVslRadii(lights, p.radius, sceneDiagonal, p.trace.threads);
  out.stats["radius"] = {{"min", rs.min},
                         {"median", rs.median},
                         {"max", rs.max},
                         {"clamp_min", rs.rMin},
                         {"clamp_max", rs.rMax},
                         {"k", p.radius.k},
                         {"scale", p.radius.resolvedScale()}};
  out.stats["time_knn"] = rs.seconds;
  return out;
}
void radiusIdentity(const MethodParams& p, nlohmann::json& identity) {
  identity["radius"] = {{"k", p.radius.k},
                        {"scale", p.radius.resolvedScale()},
                        {"rmin", p.radius.rMin},
                        {"rmax", p.radius.rMax},
                        {"shrink", p.radius.shrink}};
}

const LightKindInfo kVsl{
    "vsl",
    "VSLs",
    "virtual spherical lights",
    {integerOption(
         "--vsl-k", [](MethodParams& p) -> int& { return p.radius.k; }, 1, 1024,
         "vsl: radius from the distance to the k-th nearest light"),
     [] {
       MethodOption o = realOption(
           "--vsl-scale", [](MethodParams& p) -> float& { return p.radius.scale; }, 0, 1e6,
           "vsl: radius scale s (0: 1 for one light set, 0.5 when progressive)");
       o.json = [](const MethodParams& p) { return nlohmann::json(p.radius.resolvedScale()); };
       return o;
     }(),
     realOption(
         "--vsl-rmin", [](MethodParams& p) -> float& { return p.radius.rMin; }, 0, 1e30,
         "vsl: smallest radius in scene units (0: 1e-4 x diagonal)"),
     realOption(
         "--vsl-rmax", [](MethodParams& p) -> float& { return p.radius.rMax; }, 0, 1e30,
         "vsl: largest radius in scene units (0: 0.05 x diagonal)"),
     integerOption(
         "--vsl-max-rounds", [](MethodParams& p) -> int& { return p.many.vsl.maxRounds; }, 1, 1024,
         "vsl: most MIS rounds per light-pixel pair"),
     realOption(
         "--vsl-hit-chance", [](MethodParams& p) -> float& { return p.many.vsl.hitChance; }, 0, 1,
         "vsl: a BSDF sampling technique is left out of a pair's MIS when the chance that its sample lands "
         "in the light's cone is bounded below this (0: never on that ground)")},
    [](const MethodParams& p) { return makeVslKind(p.many.vsl); },
    assignRadii,
    radiusIdentity,
    40,  // FLANN's permutation and nodes over the positions (no copy), the distances
    [](MethodParams& p, const MethodParams& first, double s2) {
      p.radius.shrink = first.radius.shrink * float(std::sqrt(s2));
    },
    SharpCaustics::Lights,
    true,
    0.4f,
    1.5f,
    "vsl",
    [](MethodParams& p, bool progressive) { p.radius.progressive = progressive; }};

// Every many-light method's.
const std::vector<MethodOption>& manyLightOptions() {
  static const std::vector<MethodOption> options = {
      countOption(
          "--lights", [](MethodParams& p) -> size_t& { return p.trace.count; }, 1, double(size_t(1) << 30),
          "vpl/vsl: virtual lights to store (light paths are traced until at least this many)"),
      booleanOption(
          "--cull-view", [](MethodParams& p) -> bool& { return p.cullView; },
          "vpl/vsl: drop virtual lights that cannot reach what the camera sees (true/false)"),
      realOption(
          "--sharp-alpha", [](MethodParams& p) -> float& { return p.trace.sharpAlpha; }, 0, 1,
          "vpl/vsl: specular lobes narrower than this GGX/Ward alpha (roughness^2) are path-traced, "
          "not lit by virtual lights (0: none)"),
      choiceOption<SharpCaustics>(
          "--sharp-caustics", [](MethodParams& p) -> SharpCaustics& { return p.many.sharpCaustics; },
          {"auto", "path", "lights"},
          "vpl/vsl: the light a sharp lobe reflects onto a smooth surface: traced from the camera "
          "(path) or carried by virtual lights on the sharp surfaces (lights); auto: lights for "
          "VSLs, path for VPLs"),
      booleanOption(
          "--delta-paths", [](MethodParams& p) -> bool& { return p.many.deltaPaths; },
          "vpl/vsl: trace a smooth surface's sampled ray on through the perfect mirrors and clear "
          "glass it meets, which hold no virtual light (false: instant radiosity's paths, which "
          "miss the light seen through them; true/false)"),
      choiceOption<FirstBounce>(
          "--first-bounce", [](MethodParams& p) -> FirstBounce& { return p.many.firstBounce; }, {"gather", "trace"},
          "vpl/vsl: light of one indirect bounce: from the depth-1 virtual lights (gather), or "
          "traced as a path (trace: a BSDF sample and the direct light at its hit; only "
          "lights of depth 2 and more are gathered, direct light is sampled; docs/hybrid.md)"),
      realOption(
          "--gather-probability", [](MethodParams& p) -> float& { return p.many.gatherProbability; }, 1e-4, 1,
          "vpl/vsl with --first-bounce trace: a shading point gathers the lights with this probability, "
          "weighted by its inverse (unbiased; several traced bounces then share one gather's cost)")};
  return options;
}

// Whether some surface may have a sharp lobe (ReflectionBsdf::hasSharpLobe): a rough bound from the
// materials' factors (a roughness texture may make any point sharp).
bool mayHaveSharpLobes(const Scene& scene, float sharpAlpha) {
  if (!(sharpAlpha > 0)) return false;
  for (const Material& m : scene.materials) {
    if (m.kind == Material::Kind::Ward) {
      if (std::max(m.wardAlphaX, m.wardAlphaY) < sharpAlpha && maxComponent(m.wardRhoS) > 0) return true;
      continue;
    }
    float ax, alpha;
    roughnessAlphas(m, m.roughness, &ax, &alpha);
    if (m.metallicRoughnessTex.valid() ? m.roughness > 0 : (alpha > 0 && std::max(ax, alpha) < sharpAlpha)) return true;
  }
  return false;
}

// Whether some surface may have a delta lobe (SurfaceBsdf::hasDeltaLobe: both GGX alphas 0, as
// evalMaterial computes them): alpha = roughness^2 is 0 in float for a roughness factor of 0 (or
// one whose square underflows), or for a roughness texture's texel of 0 (bilinear filtering
// reaches 0 only at such a texel's centre); anisotropy lifts alphaX above 0 and a metallic-0
// material at ior 1 without transmission is pure Lambert, so neither has one.
bool mayHaveDeltaLobes(const Scene& scene) {
  std::vector<int8_t> zeroTexel(scene.textures.size(), -1);  // per texture: a texel of roughness 0 (-1: not read)
  for (const Material& m : scene.materials) {
    if (m.kind == Material::Kind::Ward || m.anisotropyStrength > 0) continue;
    if (m.ior == 1.0f && m.metallic <= 0 && m.transmission <= 0) continue;
    if (m.roughness <= 0 || !(m.roughness * m.roughness > 0)) return true;  // evalMaterial clamps below 0 to 0
    if (!m.metallicRoughnessTex.valid()) continue;
    int8_t& z = zeroTexel[m.metallicRoughnessTex.index];
    if (z < 0) {
      const Texture& t = scene.textures[m.metallicRoughnessTex.index];
      z = 0;
      for (size_t k = 0; k < t.texelCount() && !z; ++k) z = t.at(k).y <= 0;
    }
    if (z) return true;
  }
  return false;
}

}  // namespace

// The gatherers' rows, each in its gatherer's file (methods.h: Adding a gatherer).
const GathererInfo& bruteGatherer();         // gather_brute.cpp
const GathererInfo& cutGatherer();           // gather_cut.cpp
const GathererInfo& mrcsGatherer();          // gather_mrcs.cpp
const GathererInfo& treeSamplingGatherer();  // gather_tree.cpp

const std::vector<const GathererInfo*>& gatherers() {
  static const std::vector<const GathererInfo*> table = {&bruteGatherer(), &cutGatherer(), &mrcsGatherer(),
                                                         &treeSamplingGatherer()};
  return table;
}

const std::vector<const LightKindInfo*>& lightKinds() {
  static const std::vector<const LightKindInfo*> table = {&kVpl, &kVsl};
  return table;
}

MethodOption rebuiltSubtreeLightsOption() {
  return integerOption(
      "--tree-leaf-lights", [](MethodParams& p) -> int& { return p.many.rebuiltSubtreeLights; }, 1,
      kMaxRebuiltSubtreeLights,
      "cuts, tree sampling: subtrees of the light tree with at most this many lights are rebuilt "
      "from their lights when reached instead of stored (1: every node stored, about 350 B per "
      "light; 8: about 190 B per light)");
}

double treeBytesPerLight(const MethodParams& p) {
  // The stored nodes, the leaf order and a weight per light, and while building a glossy flag
  // per light.
  return LightTree::bytesPerLight(p.many.rebuiltSubtreeLights) + 1.0;
}

const std::vector<MethodInfo>& methods() {
  static const std::vector<MethodInfo> table = [] {
    std::vector<MethodInfo> t = {{"pt", nullptr, nullptr, 16, "reference path tracer"}};
    auto replace = [](std::string text, const std::string& what, const std::string& by) {
      for (size_t at; (at = text.find(what)) != std::string::npos;) text.replace(at, what.size(), by);
      return text;
    };
    for (const GathererInfo* g : gatherers())
      for (const LightKindInfo* k : lightKinds())
        t.push_back({k->name + (g->suffix.empty() ? "" : "-" + g->suffix), k, g, 4,
                     replace(replace(g->help, "{noun}", k->noun), "{title}", k->title)});
    MethodInfo a{"auto", &kVsl, &cutGatherer(), 4,
                 "per image tile, the path tracer or VSL cuts with the first bounce gathered (A) or traced (B), "
                 "whichever a pilot measures the most efficient (docs/hybrid.md); the default"};
    a.automatic = true;
    t.push_back(a);
    return t;
  }();
  return table;
}

void setMethodOption(MethodParams& p, const std::string& name, const std::string& value) {
  for (const MethodOption* o : methodOptions())
    if (o->name == name) return o->parse(p, value);
  throw InputError(name, "no method has this option");
}

std::vector<const MethodOption*> MethodInfo::options() const {
  std::vector<const MethodOption*> out;
  if (!kind) return out;
  for (const auto* list : {&manyLightOptions(), &kind->options, &gatherer->options})
    for (const MethodOption& o : *list) out.push_back(&o);
  return out;
}

bool MethodInfo::usesOption(const std::string& name) const {
  for (const MethodOption* o : options())
    if (o->name == name) return true;
  return false;
}

nlohmann::json methodsJson() {
  nlohmann::json out = nlohmann::json::array();
  for (const MethodInfo& m : methods()) {
    nlohmann::json options = nlohmann::json::array();
    for (const MethodOption* o : m.options()) options.push_back(o->describe());
    out.push_back({{"name", m.name},
                   {"automatic", m.automatic},
                   {"kind", m.kind ? nlohmann::json(m.kind->name) : nlohmann::json()},
                   {"gatherer", m.gatherer ? nlohmann::json(m.gatherer->name) : nlohmann::json()},
                   {"exact_setting", m.gatherer ? m.gatherer->exactSetting : true},
                   {"default_spp", m.defaultSpp},
                   {"help", m.help},
                   {"options", options}});
  }
  return out;
}

std::vector<const MethodOption*> methodOptions() {
  std::vector<const MethodOption*> out;
  for (const MethodInfo& m : methods())
    for (const MethodOption* o : m.options())
      if (std::none_of(out.begin(), out.end(), [&](const MethodOption* x) { return x->name == o->name; }))
        out.push_back(o);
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
  if (!info.gatherer || !info.gatherer->directInTree) {
    plan.reason = "the gatherer takes no emitters: sampled per point";
    return plan;
  }
  if (p.many.direct == DirectMode::Sample) {
    plan.reason = "--direct sample";
    return plan;
  }
  if (p.many.firstBounce == FirstBounce::Trace) {
    plan.reason = "--first-bounce trace: the path tracer's direct light";
    return plan;
  }
  const LightSet& ls = scene.lights;
  // Auto: through the cut where there are many emitters (sampling then wastes samples on lights
  // that hardly matter), and for progressive renders whatever the count: each iteration draws
  // new emitter samples, so their error averages out like the rest of the light set's. Sampled
  // where a few emitters make light sampling with MIS cheap and a single light set would keep its
  // emitter samples' error (measured: docs/benchmarks/feature_pairs.md, `--direct auto`).
  // The environment stays sampled (with MIS against the BSDF) unless --direct-env cut: as fixed
  // directions in the tree its glossy reflections become dots (docs/benchmarks/emitters.md).
  const size_t emitters = ls.emissiveTris.size() + ls.punctual.size();
  const bool renewed = p.progressive;
  if (p.many.direct == DirectMode::Auto && (emitters == 0 || (emitters <= kAutoTreeEmitters && !renewed))) {
    plan.reason = std::to_string(emitters) + " emitters, at most " + std::to_string(kAutoTreeEmitters) +
                  ", one light set: light sampling with MIS";
    return plan;
  }
  plan.cut = true;
  if (!ls.emissiveTris.empty())
    plan.triangleSamples = p.many.directSamples > 0 ? p.many.directSamples : defaultEmitterSamples(scene);
  plan.punctual = ls.punctual.size();
  if (ls.hasEnv() && p.many.envInCut)
    plan.environmentSamples = p.many.directSamples > 0 ? p.many.directSamples : kDefaultEnvironmentSamples;
  plan.environmentSampled = ls.hasEnv() && !p.many.envInCut;
  return plan;
}

namespace {

// The light tracing of a many-light method: its trace parameters with the path's depth and the
// sharp-lobe rules applied (p is updated as makeIntegrator goes on with it), and their identity.
struct TracePlan {
  LightTraceParams trace;
  float sharpOption = 0;
  bool sharp = false;
  SharpCaustics caustics = SharpCaustics::Path;
  nlohmann::json identity;
};

TracePlan planTrace(const Scene& scene, MethodParams& p, const MethodInfo& info) {
  TracePlan t;
  p.trace.maxDepth = p.path.maxDepth;
  // The sharp lobes' paths only where a material may have one: other scenes render the plain method.
  t.sharpOption = p.trace.sharpAlpha;
  t.sharp = mayHaveSharpLobes(scene, p.trace.sharpAlpha);
  if (!t.sharp) p.trace.sharpAlpha = 0;
  // With caustics carried by lights, the lights keep their sharp lobes (only receivers split).
  t.caustics = p.many.sharpCaustics;
  if (t.caustics == SharpCaustics::Auto) t.caustics = info.kind->autoCaustics;
  t.trace = p.trace;
  if (t.caustics == SharpCaustics::Lights) t.trace.sharpAlpha = 0;
  t.identity = {{"kind", info.kind->name},       {"lights", t.trace.count},     {"seed", t.trace.seed},
                {"max_depth", t.trace.maxDepth}, {"rr_depth", t.trace.rrDepth}, {"sharp_alpha", t.trace.sharpAlpha}};
  info.kind->addIdentity(p, t.identity);
  return t;
}

}  // namespace

std::shared_ptr<const TracedLights> traceMethodLights(const Scene& scene, const MethodParams& params) {
  MethodParams p = params;
  const MethodInfo& info = methodInfo(p.method);
  if (!info.kind || info.automatic)
    throw InputError(p.method, "traces no virtual lights of its own: a light set is for a many-light method");
  TracePlan plan = planTrace(scene, p, info);
  auto t = std::make_shared<TracedLights>();
  t->set = traceVirtualLights(scene, plan.trace);
  t->prepared = info.kind->prepareSet(t->set.lights, p, scene.bounds().diagonal());
  t->identity = plan.identity;
  return t;
}

std::unique_ptr<Integrator> makeIntegrator(const Scene& scene, MethodParams p, nlohmann::json* stats) {
  const MethodInfo& info = methodInfo(p.method);
  if (!info.kind) return std::make_unique<PathTracer>(p.path);
  if (info.automatic) {
    const AutoChoice choice = chooseEstimators(scene, p, kDefaultRadiusAlpha);
    if (choice.floorMean >= 0) p.many.cut.floorMean = choice.floorMean;  // the pilot's probe
    return makeTiledIntegrator(scene, choice, p, stats);
  }
  const TracePlan plan = planTrace(scene, p, info);
  const float sharpOption = plan.sharpOption;
  const bool sharp = plan.sharp;
  const SharpCaustics caustics = plan.caustics;
  const bool delta = p.many.deltaPaths && mayHaveDeltaLobes(scene);
  // Checked (and counted, so the light set is allocated once) before any light is traced.
  const DirectPlan direct = directPlan(scene, p);
  p.trace.reserveExtra = direct.lights();
  LightTraceParams trace = plan.trace;
  trace.reserveExtra = p.trace.reserveExtra;
  VirtualLightSet set;
  bool prepared = false;  // the kind's step done (on the shared set, where this method's set is that set)
  if (p.traced) {
    // Lights traced beforehand: the very set this method would trace, or refused.
    if (p.traced->identity != plan.identity)
      throw InputError(p.method, "the light set was traced as " + p.traced->identity.dump() + ", this method traces " +
                                     plan.identity.dump());
    set = p.traced->set;
    set.lights.reserve(set.lights.size() + trace.reserveExtra);
    prepared = true;
  } else {
    set = traceVirtualLights(scene, trace);
  }
  nlohmann::json st = {{"lights", set.lights.size()},
                       {"light_paths", set.paths},
                       {"light_rays", set.rays},
                       {"bytes_per_light_record", sizeof(VirtualLight)},  // the light alone; see "memory"
                       {"time_generation", set.seconds},
                       {"glossy_lights", set.anyGlossy},
                       {"shared_light_set", p.traced != nullptr},
                       {"warnings", nlohmann::json::array()}};
  if (set.lights.empty() && p.trace.count > 0 && p.path.maxDepth != 0 && p.path.maxDepth != 1)
    st["warnings"].push_back("no light path stored a virtual light (only delta surfaces or nothing hit?)");
  const bool traceFirst = p.many.firstBounce == FirstBounce::Trace;
  if (traceFirst) {
    // Estimator B traces the paths of the depth-1 lights from the camera (many_light.h), except
    // where a light on a sharp lobe carries its caustic (SharpCaustics::Lights): a traced bounce
    // would find a sharp reflection of a small emitter only by its direct light's spike.
    const float keepSharp = caustics == SharpCaustics::Lights ? p.trace.sharpAlpha : 0.0f;
    const size_t before = set.lights.size();
    set.lights.erase(std::remove_if(set.lights.begin(), set.lights.end(),
                                    [&](const VirtualLight& l) {
                                      return l.depth < 2 && !(keepSharp > 0 && l.bsdf.hasSharpLobe(keepSharp));
                                    }),
                     set.lights.end());
    st["first_bounce"] = {{"mode", "trace"}, {"dropped_depth1_lights", before - set.lights.size()}};
    st["lights"] = set.lights.size();
    prepared = false;  // redone on the set that remains (VSLs: its radii)
  }
  const PreparedSet prep =
      prepared ? p.traced->prepared : info.kind->prepareSet(set.lights, p, scene.bounds().diagonal());
  const RadiusStats& rs = prep.radius;
  for (const auto& [key, value] : prep.stats.items()) st[key] = value;
  const bool directCut = direct.cut;
  if (directCut) {
    // The emitters as tree lights (after the k-NN: the triangle samples' radii come from their
    // area, the others are points).
    size_t got = appendEmitterSamples(scene, direct.triangleSamples, p.trace.seed, rs.rMin, rs.rMax, set.lights,
                                      p.radius.shrink);
    size_t punctual = appendPunctualLights(scene, set.lights);
    size_t env = appendEnvironmentSamples(scene, direct.environmentSamples, p.trace.seed, set.lights);
    st["direct"] = {{"mode", "cut"},
                    {"emitter_samples", got},
                    {"punctual_lights", punctual},
                    {"environment_samples", env},
                    {"environment_sampled", direct.environmentSampled}};
  } else {
    st["direct"] = {{"mode", "sample"}, {"reason", direct.reason}};
  }
  st["sharp_lobes"] = {{"alpha", sharpOption}, {"on", sharp}};
  if (sharp) st["sharp_lobes"]["caustics"] = caustics == SharpCaustics::Path ? "path" : "lights";
  st["delta_paths"] = delta;
  // The paths through sharp or delta lobes reach points anywhere, which the camera's box does not hold.
  if ((sharp || delta) && p.cullView)
    st["view_cull"] = "off: the paths through sharp or delta lobes reach points the camera's box does not hold";
  if (!p.cullView) st["view_cull"] = "off: --cull-view false";
  if (p.cullView && !sharp && !delta && !set.lights.empty()) {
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
  setup.sharpAlpha = p.trace.sharpAlpha;
  setup.sharpCaustics = caustics == SharpCaustics::Path;
  setup.deltaPaths = delta;
  setup.rrDepth = p.path.rrDepth;
  setup.traceFirstBounce = traceFirst;
  setup.gatherProbability = traceFirst ? std::clamp(p.many.gatherProbability, 0.0f, 1.0f) : 1.0f;
  auto integ = std::make_unique<ManyLightIntegrator>(scene, std::move(set.lights), info.kind->make(p),
                                                     info.gatherer->make(p), setup, st);
  if (stats) *stats = st;
  return integ;
}

void setProgressive(MethodParams& p, bool progressive) {
  p.progressive = progressive;
  for (const LightKindInfo* k : lightKinds()) k->setProgressive(p, progressive);
}

nlohmann::json toJson(const MethodParams& p) {
  const MethodInfo& info = methodInfo(p.method);
  nlohmann::json j = {{"method", p.method}, {"max_depth", p.path.maxDepth}, {"rr_depth", p.path.rrDepth}};
  for (const MethodOption* o : info.options()) j[o->key()] = o->value(p);
  return j;
}

}  // namespace vslcuts
