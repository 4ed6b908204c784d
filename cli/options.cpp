// The vslcuts command's options: those of render, compare, study and info, the scene options
// render and study share, and the method options from the registry rows.
#include <cstdio>
#include <limits>

#include "cli.h"
#include "integrator/method_option.h"
#include "integrator/path_tracer.h"

namespace vslcuts::cli {

CLI::Validator finiteValidator() {
  return CLI::Validator(
      [](std::string& v) {
        std::string l;
        for (char c : v) l += char(std::tolower(static_cast<unsigned char>(c)));
        return l.find("nan") != std::string::npos || l.find("inf") != std::string::npos
                   ? std::string("must be a finite number")
                   : std::string();
      },
      "FINITE");
}

LoadOptions SceneArgs::resolve() {
  LoadOptions o = load;
  if (envColor.size() == 3) o.envColor = Spectrum(envColor[0], envColor[1], envColor[2]);
  if (!envFile.empty()) o.envMap = EnvironmentMap::load(envFile, envScale, envRotate);
  o.defaultLight = !noDefaultLight;
  o.lightSampler = lightSampler == "tree"    ? LightSamplerKind::Tree
                   : lightSampler == "power" ? LightSamplerKind::Power
                                             : LightSamplerKind::Auto;
  return o;
}

void addSceneOptions(CLI::App* app, SceneArgs& a) {
  const CLI::Validator finiteNumber = finiteValidator();
  app->add_option("--env-color", a.envColor, "A uniform environment of this radiance R,G,B around the scene")
      ->delimiter(',')
      ->expected(3)
      ->check(CLI::Range(0.0f, 1e30f))
      ->check(finiteNumber);
  app->add_option("--env", a.envFile, "An equirectangular environment map (.exr or .hdr), +Y up, -Z at its centre")
      ->check(CLI::ExistingFile);
  app->add_option("--env-scale", a.envScale, "Scale of the --env radiance")
      ->capture_default_str()
      ->check(CLI::Range(0.0f, 1e30f))
      ->check(finiteNumber);
  app->add_option("--env-rotate", a.envRotate, "Rotation of --env about +Y, degrees")
      ->capture_default_str()
      ->check(CLI::Range(-1e6f, 1e6f))
      ->check(finiteNumber);
  app->add_option("--light-sampler", a.lightSampler,
                  "Next-event estimation's light choice: power, tree (a light tree weighing each emitter by its "
                  "bound at the receiver), auto (with two or more emitters a pilot at the camera's points keeps the "
                  "one with the lower variance x cost; the plan records both)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "power", "tree"}));
  app->add_option("--solid-angle-min", a.load.solidAngleMin,
                  "Next-event estimation's point on an emitting triangle: uniform in the solid angle it subtends "
                  "where its area / distance^2 is at least this, else uniform in its area (0: always by solid "
                  "angle, inf: always by area)")
      ->default_str(std::to_string(LightSet::kDefaultSolidAngleMin).substr(0, 3))
      ->check(CLI::Range(0.0f, std::numeric_limits<float>::infinity()));
  app->add_option("--max-texture-pixels", a.load.maxTexturePixels,
                  "Refuse scene images with more pixels than this (their headers are read before decoding)")
      ->capture_default_str()
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 40));
  app->add_flag("--allow-outside-paths", a.load.allowOutsidePaths,
                "Let a scene's buffers and images lie outside its folder (refused by default)");
  app->add_flag("--no-default-light", a.noDefaultLight,
                "A scene with no light is an error (default: lit by a uniform white environment, with a warning)");
}

CLI::App* addRenderCommand(CLI::App& app, RenderCommand& c, double& mpiTimeout) {
  const CLI::Validator finiteNumber = finiteValidator();
  RenderArgs& ra = c.args;
  std::map<std::string, std::string>& methodValues = c.methodValues;
  std::map<std::string, bool>& methodFlags = c.methodFlags;
  CLI::App* render = app.add_subcommand("render", "Render a glTF scene to EXR (+ PNG preview)");
  render->add_option("scene", ra.scene,
                     std::string("glTF file (.gltf/.glb) or builtin:NAME; default: the built-in Cornell box, "
                                 "or with no --method either builtin:") +
                         kShowcaseScene + " with " + kShowcaseMethod + " for " + std::to_string(int(kShowcaseSeconds)) +
                         " s (progressive, 1 spp an iteration, " + std::to_string(kShowcaseSize) + "x" +
                         std::to_string(kShowcaseSize) + ")");
  render->add_option("-o,--output", ra.output, "Output EXR; a tone-mapped PNG is written beside it")
      ->capture_default_str();
  ra.render.spp = 0;
  std::string methodHelp = "Integrator:";
  for (const MethodInfo& m : methods()) methodHelp += "\n  " + m.name + ": " + m.help;
  ra.m.method = "auto";
  render->add_option("--method", ra.m.method, methodHelp)->capture_default_str()->check(CLI::IsMember(methodNames()));
  render
      ->add_option("--spp", ra.render.spp,
                   "Samples per pixel, of each iteration when progressive (default: 16 for pt, 4 for vpl/vsl and auto)")
      ->check(CLI::Range(1, 1 << 24));
  render
      ->add_option(
          "--time", ra.render.timeBudget,
          "Time budget in seconds: the path tracer (and --iterations 1) renders 1-spp passes until it is spent; the "
          "many-light methods render progressive iterations of --spp samples, each with new lights")
      ->check(CLI::Range(0.0, 1e7))
      ->check(finiteNumber);
  render->add_option("--width", ra.render.width, "Image width (default: 512 on the long side, camera aspect)")
      ->check(CLI::Range(1, 1 << 15));
  render->add_option("--height", ra.render.height, "Image height")->check(CLI::Range(1, 1 << 15));
  render
      ->add_option("--max-depth", ra.m.path.maxDepth, "Longest path (pbrt's meaning: 1 = direct only); -1 = unlimited")
      ->capture_default_str()
      ->check(CLI::Range(-1, PathTracer::kMaxBounces));
  render->add_option("--rr-depth", ra.m.path.rrDepth, "Depth at which Russian roulette starts")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  // CLI11 2.1 would otherwise read "-1" as 2^64 - 1 without a word.
  CLI::Validator nonNegative(
      [](std::string& v) { return v.rfind('-', 0) == 0 ? std::string("must be >= 0") : std::string(); }, "NONNEGATIVE");
  render->add_option("--seed", ra.render.seed, "Random seed (same seed, same image for any --threads)")
      ->capture_default_str()
      ->check(nonNegative);
  render
      ->add_option_function<std::string>(
          "--sampler", [&ra](const std::string& v) { ra.render.sampler = samplerFromName(v); },
          "Camera paths' sample values: sobol (Owen-scrambled Sobol points: the camera's jitter of every method, "
          "every dimension of the path tracer) or independent (one random stream per sample); virtual lights' "
          "paths are independent either way")
      ->check(CLI::IsMember({"independent", "sobol"}))
      ->default_str(samplerName(RenderParams().sampler));
  render->add_option("--threads", ra.render.threads, "Worker threads (0 = all cores)")
      ->capture_default_str()
      ->check(CLI::Range(0, 4096));
  render->add_option("--stats", ra.statsFile, "Write the run's figures as JSON");
  render
      ->add_option("--iterations", ra.iterations,
                   "vpl/vsl: progressive rendering: this many iterations of --spp samples, each with a new set of "
                   "--lights lights, radii shrunk and the clamp raised by the --radius-alpha schedule; the image "
                   "is their mean (0: 1 with --spp, as many as --time allows with --time; 1: one light set)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 20));
  render
      ->add_option("--radius-alpha", ra.radiusAlpha,
                   "vpl/vsl progressive: iteration j's VSL radii times s_j and VPL clamp over s_j^2, with s_j^2 = "
                   "prod_{k=2..j} (k - 1 + alpha) / k (progressive photon mapping's schedule)")
      ->capture_default_str()
      ->check(CLI::Range(1e-3, 0.999))
      ->check(finiteNumber);
  render
      ->add_option("--reference", ra.reference,
                   "A reference EXR of the same size: --stats records the error of the result and, when "
                   "progressive, of the mean after each iteration (one run, a whole error-against-time curve)")
      ->check(CLI::ExistingFile);
  // The methods' own options, from the registry rows that declare them (integrator/method_option.h).
  for (const MethodOption* o : methodOptions()) {
    if (o->type == OptionType::Flag) {
      render->add_flag(o->name, methodFlags[o->name], o->help);
      continue;
    }
    render->add_option(o->name, methodValues[o->name], o->help)
        ->default_str(o->get(ra.m))
        ->type_name(o->typeText())
        ->check(CLI::Validator([o](std::string& v) { return o->check(v); }, ""));
  }
  addSceneOptions(render, c.scene);
  render->add_option("--exposure", ra.exposure, "PNG preview exposure in stops")
      ->capture_default_str()
      ->check(finiteNumber)
      ->check(CLI::Range(-100.0f, 100.0f));
  render->add_flag("--aovs", ra.render.aovs,
                   "Add albedo, normal and depth layers to the EXR (and cutsize for the cut methods)");
  render->add_flag("--no-png", ra.noPng, "Do not write the PNG preview");
  render
      ->add_option("--max-memory", ra.maxMemory,
                   "Refuse runs whose memory estimate exceeds this many bytes (0: the machine's memory, cgroup "
                   "limit or ulimit -v)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e18))
      ->check(finiteNumber);
  render->add_flag("--force", ra.force,
                   "Render even when the memory estimate exceeds what this machine (or cgroup, "
                   "or ulimit -v) allows");
  render->add_flag("-q,--quiet", ra.render.quiet, "No progress bar or info lines");
  render->add_option("--checkpoint", ra.render.checkpointPath,
                     "Save the running sums here (every --checkpoint-interval s, at the end, on Ctrl-C)");
  render->add_option("--checkpoint-interval", ra.render.checkpointSeconds, "Seconds between checkpoints")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7))
      ->check(finiteNumber);
  render
      ->add_option("--mpi-timeout", mpiTimeout,
                   "Under MPI: seconds a rank waits for another before it ends the job as hung")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e7))
      ->check(finiteNumber);
  render->add_flag("--resume", ra.render.resume,
                   "Continue from --checkpoint if it exists (same scene, method and parameters; --spp is the new "
                   "total, --time the additional time)");

  // `vslcuts --help` shows the render options too, not only the subcommand names.
  app.footer([render] {
    std::string h = render->help("vslcuts");
    while (!h.empty() && h.back() == '\n') h.pop_back();
    return h;
  });
  return render;
}

CLI::App* addCompareCommand(CLI::App& app, CompareArgs& a) {
  const CLI::Validator finiteNumber = finiteValidator();
  CLI::App* compare = app.add_subcommand("compare", "Error metrics of a test EXR against a reference EXR");
  compare->add_option("test", a.test, "Test image (EXR)")->required();
  compare->add_option("reference", a.ref, "Reference image (EXR; not needed with --hash)");
  compare->add_flag("--json", a.json, "Print the metrics as JSON");
  CLI::Option* errorMap =
      compare->add_option("--error-map", a.errorMap, "Write a false-colour map of |t - r| / (r + 0.01) (PNG)");
  CLI::Option* signedMap =
      compare->add_option("--signed-map", a.signedMap,
                          "Write a map of (t - r) / (r + 0.01): red where the test is brighter, blue where darker, "
                          "white where equal (PNG)");
  compare
      ->add_flag("--hash", a.hash,
                 "Print a hash of each image's pixels (every layer's size and float values, not the header) "
                 "instead of the metrics")
      ->excludes(errorMap)
      ->excludes(signedMap);
  compare->add_option("--max-error", a.maxError, "Relative error at the top of the error maps' colour scales")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 1e6))
      ->check(finiteNumber);
  return compare;
}

CLI::App* addStudyCommand(CLI::App& app, StudyCommand& c, double& mpiTimeout) {
  const CLI::Validator finiteNumber = finiteValidator();
  StudyParams& sp = c.params;
  std::map<std::string, std::vector<std::string>>& studySweeps = c.sweeps;
  std::map<std::string, std::string>& studyValues = c.values;
  std::map<std::string, bool>& studyFlags = c.flags;
  CLI::App* study = app.add_subcommand(
      "study", "Run a grid of methods and budgets against a reference: CSV, JSON, plots, HTML report");
  study->add_option("scene", sp.scene, "glTF file or builtin:NAME (not with --merge)");
  study->add_option("--reference", sp.reference, "Reference EXR (path tracer; with --merge: default the shards' own)");
  study->add_option("--make-reference", sp.makeReference, "Render the reference for this many seconds if it is missing")
      ->check(CLI::Range(0.0, 1e7))
      ->check(finiteNumber);
  study->add_option("--width", sp.width, "Width of a reference made here")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 15));
  study->add_option("--height", sp.height, "Height of a reference made here")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 15));
  study->add_option("--out", sp.outDir, "Output folder")->capture_default_str();
  study->add_option("--methods", sp.methods, "Methods, comma-separated")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::IsMember(methodNames()));
  study->add_option("--pt-times", sp.ptTimes, "Time budgets of the path tracer (s)")
      ->delimiter(',')
      ->capture_default_str()
      ->check(finiteNumber)
      ->check(CLI::Range(1e-3, 1e7));
  study->add_option("--lights", sp.lights, "Light counts of the many-light methods")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::Range(size_t(1), size_t(1) << 30));
  // The methods' options, from their registry rows: a swept one takes a list (a run per value),
  // any other one value for every run whose method uses it. --cut-errors, --mrcs-rows and
  // --mrcs-clusters are the sweeps' older names.
  const std::map<std::string, std::string> olderNames = {
      {"--cut-error", "--cut-errors"}, {"--rows", "--mrcs-rows"}, {"--clusters", "--mrcs-clusters"}};
  for (const MethodOption* o : methodOptions()) {
    if (o->name == "--lights") continue;  // the study's own list, below
    auto older = olderNames.find(o->name);
    const std::string names = o->name + (older != olderNames.end() ? "," + older->second : "");
    auto valid = CLI::Validator([o](std::string& v) { return o->check(v); }, "");
    if (!o->sweep.empty()) {
      std::string values;
      for (const std::string& v : o->sweep) values += (values.empty() ? "" : ",") + v;
      study->add_option(names, studySweeps[o->name], o->help + " (a list: a run for each)")
          ->delimiter(',')
          ->default_str(values)
          ->type_name(o->typeText().empty() ? "BOOLEAN" : o->typeText())
          ->check(valid);
    } else if (o->type == OptionType::Flag) {
      study->add_flag(names, studyFlags[o->name], o->help);
    } else {
      study->add_option(names, studyValues[o->name], o->help)
          ->default_str(o->get(MethodParams{}))
          ->type_name(o->typeText())
          ->check(valid);
    }
  }
  study->add_option("--spp", sp.spps, "Samples per pixel of the many-light methods (a list)")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  study->add_option("--max-pairs", sp.maxPairs, "Skip brute-force runs above this many light-pixel pairs")
      ->capture_default_str();
  study->add_option("--seed", sp.seed, "Random seed")->capture_default_str();
  study
      ->add_option("--max-depth", sp.path.maxDepth,
                   "Longest path of every run and of a reference made here (as for render); -1 = unlimited")
      ->capture_default_str()
      ->check(CLI::Range(-1, PathTracer::kMaxBounces));
  study->add_option("--rr-depth", sp.path.rrDepth, "Depth at which Russian roulette starts (as for render)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  study
      ->add_option_function<std::string>(
          "--sampler", [&sp](const std::string& v) { sp.sampler = samplerFromName(v); },
          "Camera paths' sample values of every run: sobol or independent (as for render)")
      ->check(CLI::IsMember({"independent", "sobol"}))
      ->default_str(samplerName(RenderParams().sampler));
  study->add_option("--threads", sp.threads, "Worker threads (0 = all cores)")
      ->capture_default_str()
      ->check(CLI::Range(0, 4096));
  study->add_flag("-q,--quiet", sp.quiet, "No progress bars or info lines");
  study
      ->add_option("--progressive-time", sp.progressiveTime,
                   "Also render every many-light configuration progressively for this many seconds (new lights "
                   "each iteration; one run gives a curve of error against time; 0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7))
      ->check(finiteNumber);
  study->add_option("--radius-alpha", sp.radiusAlpha, "Progressive runs: the radius schedule's alpha (as for render)")
      ->capture_default_str()
      ->check(CLI::Range(1e-3, 0.999))
      ->check(finiteNumber);
  addSceneOptions(study, c.scene);
  study->add_option("--shard", c.shard,
                    "K/N: run only every N-th run of the grid from the K-th (job arrays without MPI); writes "
                    "OUT/shard-K-of-N.json and OUT/runs/ for --merge");
  study
      ->add_option("--merge", c.mergeDirs,
                   "Merge the shards written into these folders into one study in --out (no runs)")
      ->check(CLI::ExistingDirectory);
  study
      ->add_option("--mpi-timeout", mpiTimeout,
                   "Under MPI: seconds a rank waits for another before it ends the job as hung")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e7))
      ->check(finiteNumber);
  return study;
}

CLI::App* addInfoCommand(CLI::App& app, InfoArgs& a) {
  CLI::App* info = app.add_subcommand("info", "Print what a scene contains");
  info->add_option("scene", a.scene, "glTF file or builtin:NAME");
  info->add_flag("--methods", a.methods,
                 "Print the methods (name, light kind, gatherer, default spp, help, options) as JSON");
  return info;
}

void resolveRenderCommand(CLI::App* render, RenderCommand& c) {
  RenderArgs& ra = c.args;
  // `vslcuts render` with neither a scene nor a method shows what the renderer is for: a glossy
  // room with progressive VSL cuts for a minute (unless --spp, --time or --iterations say
  // otherwise). A scene given alone gets `auto` (integrator/auto_method.h), as does --method unset.
  if (ra.scene.empty() && render->count("--method") == 0) {
    ra.scene = std::string("builtin:") + kShowcaseScene;
    ra.m.method = kShowcaseMethod;
    if (render->count("--spp") == 0 && render->count("--time") == 0 && render->count("--iterations") == 0)
      ra.render.timeBudget = kShowcaseSeconds;
    // 1 spp an iteration (the progressive benches' choice: more light sets in the time) at 256x256,
    // so that the minute holds about ten iterations on two cores.
    if (render->count("--spp") == 0) ra.render.spp = 1;
    if (render->count("--width") == 0 && render->count("--height") == 0)
      ra.render.width = ra.render.height = kShowcaseSize;
  }
  ra.load = c.scene.resolve();
  ra.envFile = c.scene.envFile, ra.envScale = c.scene.envScale, ra.envRotate = c.scene.envRotate;
  // The methods' options given, set through their rows; those the chosen method does not use
  // are named rather than ignored silently.
  const MethodInfo& info = methodInfo(ra.m.method);
  for (const MethodOption* o : methodOptions()) {
    if (render->count(o->name) == 0) continue;
    o->parse(ra.m, o->type == OptionType::Flag ? (c.methodFlags[o->name] ? "true" : "false") : c.methodValues[o->name]);
    if (!info.usesOption(o->name)) ra.ignored.push_back(o->name + " has no effect with --method " + ra.m.method);
  }
  for (const char* o : {"--iterations", "--radius-alpha"})
    if (render->count(o) > 0 && !info.kind)
      ra.ignored.push_back(std::string(o) + " has no effect with --method " + ra.m.method);
}

void resolveStudyCommand(CLI::App* study, StudyCommand& c) {
  StudyParams& sp = c.params;
  sp.load = c.scene.resolve();
  for (const MethodOption* o : methodOptions()) {
    if (o->name == "--lights" || study->count(o->name) == 0) continue;
    if (!o->sweep.empty())
      sp.sweeps[o->name] = c.sweeps[o->name];
    else
      sp.options[o->name] = o->type == OptionType::Flag ? (c.flags[o->name] ? "true" : "false") : c.values[o->name];
  }
  if (!c.shard.empty()) {
    int k = 0, n = 0;
    char rest = 0;
    if (std::sscanf(c.shard.c_str(), "%d/%d%c", &k, &n, &rest) != 2 || n < 1 || k < 1 || k > n)
      throw InputError("--shard", "'" + c.shard + "' is not K/N with 1 <= K <= N");
    sp.shard = k, sp.shards = n;
  }
}

}  // namespace vslcuts::cli
