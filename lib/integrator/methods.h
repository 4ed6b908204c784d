// The method registry: every rendering method is one row (name, light kind, gatherer, default
// spp, help), a light kind or a gatherer one row of its own table with its options and JSON.
// cli/, study/ and the stability suite read these tables; makeIntegrator builds what a row names
// (pt: nothing; vpl: light tracing; vsl: + k-NN radii; then the kind and the gatherer).
//
// Adding a gatherer: one file, lib/integrator/gather_NAME.cpp, holding the Gatherer, its options
// (RowValue constants, method_option.h) and a function returning its GathererInfo row; and one
// line in gatherers() (methods.cpp) that declares and lists that function. The methods KIND-SUFFIX
// for every light kind, the CLI's options and help, the run JSON, the memory estimate, the
// study's sweeps, the Python keywords and `info --methods` all come from the row
// (gather_tree.cpp is the example). Every gatherer lives in lib/integrator/gather_*.cpp with its
// row; the cut's and MRCS's options read typed parameters in ManyLightParams, which `auto`, the
// run plan and the tests read too.
//
// Adding a light kind: its LightKind (manylight/kind_NAME.cpp) and its LightKindInfo row here
// (methods.cpp), whose functions do every kind-specific step (the set's preparation, its
// identity, the progressive schedule, memory); nothing else asks which kind a method has.
#pragma once

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integrator/gather_cut.h"
#include "integrator/gather_mrcs.h"
#include "integrator/many_light.h"
#include "integrator/method_option.h"
#include "integrator/path_tracer.h"
#include "manylight/kind_vpl.h"
#include "manylight/kind_vsl.h"
#include "manylight/light_tracer.h"
#include "manylight/vsl_radius.h"

namespace vslcuts {

enum class DirectMode { Sample, Cut, Auto };
// The light that a sharp lobe reflects onto a smooth one (a caustic, many_light.h): traced from
// the camera side (Path), or carried by virtual lights stored with their whole BSDF (Lights);
// Auto: Lights for spheres, which bound a sharp lobe's spike, Path for points, whose clamp
// would drop it (docs/methods.md, "Sharp lobes traced as paths").
enum class SharpCaustics { Auto, Path, Lights };
// The light of one indirect bounce at a gathering vertex (docs/hybrid.md): gathered from the
// depth-1 virtual lights (Gather, estimator A), or traced as a path, one BSDF sample and the
// direct light at its hit, with only the lights of depth >= 2 gathered (Trace, estimator B).
enum class FirstBounce { Gather, Trace };

// The many-light methods' parameters, by part.
struct ManyLightParams {
  VplParams vpl;
  VslParams vsl;
  CutParams cut;
  size_t treeThreshold = 16;  // cuts: at most this many lights, no tree (every light is evaluated)
  LightTreeBuild treeBuild = LightTreeBuild::TopDown;
  int rebuiltSubtreeLights = kDefaultRebuiltSubtreeLights;  // light_tree.h: subtrees rebuilt, not stored
  MrcsParams mrcs;
  // Cuts: direct light sampled per shading point (Sample), or the emitters as lights in the tree
  // with the virtual lights (Cut, manylight/emitter_samples.h: emissive-triangle point samples,
  // the punctual lights, and with envInCut directional samples of the environment), or Cut when
  // the scene has more than kAutoTreeEmitters emitters (Auto, the default). directSamples
  // 0: one per emissive triangle, at least 4096, and 4096 of the environment.
  DirectMode direct = DirectMode::Auto;
  size_t directSamples = 0;
  // With the cut: the environment as directional samples in the tree (true) or sampled per
  // shading point with MIS against the BSDF (false, `--direct-env sample`, the default).
  bool envInCut = false;
  SharpCaustics sharpCaustics = SharpCaustics::Auto;
  // A smooth lobe's ray that meets a delta lobe (a perfect mirror, clear glass) is traced on
  // through it (many_light.h), where the scene has one: no virtual light can be stored there.
  bool deltaPaths = true;
  FirstBounce firstBounce = FirstBounce::Gather;
  // B: each gathering vertex gathers with this probability, weighted by its inverse (Russian
  // roulette on the gather, so that several traced bounces share one cut's cost); 0 leaves the
  // gather out (biased: `auto`'s pilot measures the rest's variance with it).
  float gatherProbability = 1;
};

struct TracedLights;

struct MethodParams {
  std::string method = "pt";
  PathParams path;
  LightTraceParams trace;
  ManyLightParams many;
  VslRadiusParams radius;
  bool cullView = true;       // drop virtual lights that cannot reach what the camera sees
  float viewAspect = 0;       // image aspect for that test (0: the camera's, else 1)
  int width = 0, height = 0;  // the image, for gatherers that sample it first (MRCS); 0: the camera's
  bool progressive = false;   // the render's light sets are progressive iterations (setProgressive)
  bool quiet = true;          // no progress bars while preparing
  // The run's budget as resolveRun (run.h) sets it, for `auto`'s choice (auto_method.h): the
  // iterations asked for (0: as many as the time allows), the time budget and the samples of
  // an iteration.
  int budgetIterations = 0;
  double budgetSeconds = 0;
  int iterationSpp = 1;
  // The options of rows in files of their own (RowValue, method_option.h), by name: what was
  // set; an option absent here has its row's default.
  std::map<std::string, double> rowValues;
  // Lights traced beforehand (traceMethodLights) for the many-light methods to use in place of
  // tracing their own: several gatherers on one set. Null: each traces its own.
  std::shared_ptr<const TracedLights> traced;
};

// A many-light method's traced lights before its gatherer sees them (and, for VSLs, their
// radii): what makeIntegrator would trace for `identity`'s parameters, shared by renders of
// methods whose tracing is the same (the light kind, count, seed, depths, sharp-lobe rule and
// radius parameters; identity holds them as JSON).
// What a light kind's own step after tracing gave a set (LightKindInfo::prepareSet; VSLs: the
// k-NN radii and their figures).
struct PreparedSet {
  RadiusStats radius;    // the radius clamps used (0 for points: emitter samples stay points)
  nlohmann::json stats;  // merged into the method's stats
};
struct TracedLights {
  VirtualLightSet set;
  PreparedSet prepared;  // the kind's step done on `set`
  nlohmann::json identity;
};
// Traces the lights that makeIntegrator traces for a many-light method `params.method`
// (InputError for the path tracer and `auto`).
std::shared_ptr<const TracedLights> traceMethodLights(const Scene& scene, const MethodParams& params);

// A light kind's row: what the kind does beyond its LightKind (manylight/light_kind.h), which
// needs the method's parameters. Every step is the kind's own function, so the code that runs
// a method never asks which kind it has.
struct LightKindInfo {
  std::string name;
  std::string noun;                   // "VSLs": a method's help says "{noun} with ..."
  std::string title;                  // "virtual spherical lights": the brute-force method's help
  std::vector<MethodOption> options;  // its own options (method_option.h)
  std::unique_ptr<LightKind> (*make)(const MethodParams&);
  // Its step between tracing and the gatherer, on the set as traced (VSLs assign the k-NN
  // radii), the parameters that step reads (added to the set's identity, so that a shared set
  // is the one this method would make), and its peak memory per light beyond the light record.
  PreparedSet (*prepareSet)(std::vector<VirtualLight>& lights, const MethodParams& p, float sceneDiagonal);
  void (*addIdentity)(const MethodParams& p, nlohmann::json& identity);
  double prepareBytesPerLight;
  // Progressive iteration j's parameters from the first's, s_j^2 the schedule's factor
  // (progressive.h: VSL radii times s_j, the VPL clamp over s_j^2).
  void (*iterate)(MethodParams& p, const MethodParams& first, double s2);
  // --sharp-caustics auto: the lights keep their sharp lobes and carry the caustics (spheres
  // bound a spike), or the camera paths trace them (a point's clamp would drop it).
  SharpCaustics autoCaustics;
  // A study compares all of this kind's gatherers by default (the project's own kind), or its
  // brute force alone.
  bool studyEveryGatherer;
  // The stability suite's envelope of its methods' mean over the path tracer's at their
  // defaults (lib/study/stability.cpp; a clamp loses light), and what its brute-force method
  // is called there.
  float stableLo, stableHi;
  const char* stableName;
  // Its parameters' progressive defaults on or off (setProgressive).
  void (*setProgressive)(MethodParams& p, bool progressive);
};

struct GathererInfo {
  std::string name;
  // Its methods are KIND-suffix for every light kind (KIND alone when empty), with this help,
  // "{noun}" and "{title}" replaced by the kind's.
  std::string suffix;
  std::string help;
  std::vector<MethodOption> options;
  bool directInTree = false;  // can take the scene's emitters as lights (--direct cut, DirectPlan)
  std::unique_ptr<Gatherer> (*make)(const MethodParams&);
  // Its peak memory per light beyond the light records (the memory estimate, memory.h).
  double (*bytesPerLight)(const MethodParams&);
  // Whether a setting makes it brute force exactly (cuts at zero error, a cluster per light),
  // or it is a sampler, unbiased for the light set only in expectation (bench/cross_check.py).
  bool exactSetting = true;
};

struct MethodInfo {
  std::string name;
  const LightKindInfo* kind = nullptr;  // null: the path tracer
  const GathererInfo* gatherer = nullptr;
  int defaultSpp = 4;
  std::string help;
  // Its options: every many-light method's (--lights, --cull-view), its kind's, its gatherer's;
  // none for the path tracer.
  std::vector<const MethodOption*> options() const;
  // Whether a CLI option (e.g. "--max-cut") means something for this method.
  bool usesOption(const std::string& option) const;
  // `auto` (integrator/auto_method.h): the path tracer or VSL cuts with either first bounce,
  // chosen per tile by a pilot; it takes VSL cuts' options.
  bool automatic = false;
};

const std::vector<const LightKindInfo*>& lightKinds();
const std::vector<const GathererInfo*>& gatherers();
// "pt", then every light kind with every gatherer, by gatherer, then "auto".
const std::vector<MethodInfo>& methods();
// Sets a method option by its CLI name (any method's); throws InputError for an unknown name or value.
void setMethodOption(MethodParams& p, const std::string& name, const std::string& value);
// The option shared by the gatherers that walk the light tree (--tree-leaf-lights).
MethodOption rebuiltSubtreeLightsOption();
// A light tree's peak bytes per light (the gatherers' memory estimate).
double treeBytesPerLight(const MethodParams& p);
const std::vector<std::string>& methodNames();
// Throws InputError naming the known methods.
const MethodInfo& methodInfo(const std::string& name);
int defaultSpp(const std::string& method);
// Every method as JSON: name, kind and gatherer (null for the path tracer), default spp, help and
// the options it uses (`vslcuts info --methods`, what benches and scripts iterate).
nlohmann::json methodsJson();
// Every method's options, each once (the CLI's render options and "has no effect" warnings).
std::vector<const MethodOption*> methodOptions();

// Direct light through the cut: whether (the cut methods with --direct cut, or auto on a scene of
// more than kAutoTreeEmitters emitters), the tree lights makeIntegrator adds for it
// (manylight/emitter_samples.h) and whether the environment is sampled per point instead.
struct DirectPlan {
  bool cut = false;
  bool environmentSampled = false;
  size_t triangleSamples = 0, punctual = 0, environmentSamples = 0;
  std::string reason;  // why direct light is sampled, when it is
  size_t lights() const { return triangleSamples + punctual + environmentSamples; }
};
DirectPlan directPlan(const Scene& scene, const MethodParams& params);

// Builds the integrator (tracing lights etc. as the method needs); `stats` receives the
// preparation figures (lights, radii, tree, clustering, times) and `stats["warnings"]` the
// warnings. Throws InputError for an unknown method.
std::unique_ptr<Integrator> makeIntegrator(const Scene& scene, MethodParams params, nlohmann::json* stats);

// Marks the parameters as those of a progressive render (new light sets per iteration), which
// changes the defaults of the VPL clamp, the VPL emission and the VSL radius scale.
// The progressive defaults on or off: MethodParams::progressive and every light kind's own.
void setProgressive(MethodParams& p, bool progressive);

// The method and every option it uses, resolved (the run JSON and the checkpoint identity).
nlohmann::json toJson(const MethodParams& p);

}  // namespace vslcuts
