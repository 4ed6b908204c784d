// _vslcuts: the library bound for Python (the package `vslcuts`, python/vslcuts/__init__.py, is
// the thin layer users import). Method options are the registry rows' (integrator/method_option.h):
// a keyword is an option's key, so nothing here lists them a second time.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <mutex>
#include <optional>
#include <shared_mutex>

#include "core/error.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "image/image.h"
#include "image/metrics.h"
#include "integrator/memory.h"
#include "integrator/methods.h"
#include "integrator/path_tracer.h"
#include "integrator/progressive.h"
#include "integrator/render.h"
#include "integrator/run.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"
#include "scene/environment.h"
#include "study/study.h"

namespace py = pybind11;
using namespace vslcuts;

namespace {

py::object fromJson(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

// An image handed to NumPy without a copy: its pixel buffer moves into a capsule that the array
// keeps as its base, freed with the array.
py::array_t<float> toArray(Image&& img) {
  auto* pixels = new std::vector<float>(std::move(img.data));
  py::capsule owner(pixels, [](void* p) { delete static_cast<std::vector<float>*>(p); });
  return py::array_t<float>({size_t(img.height), size_t(img.width), size_t(img.channels)}, pixels->data(), owner);
}

Image fromArray(const py::array_t<float, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 3 || (a.shape(2) != 3 && a.shape(2) != 1))
    throw py::value_error("an image is an (H, W, 3) or (H, W, 1) array");
  Image img(int(a.shape(1)), int(a.shape(0)), int(a.shape(2)));
  std::memcpy(img.data.data(), a.data(), img.data.size() * sizeof(float));
  return img;
}

struct PyScene {
  std::shared_ptr<Scene> scene;
  // Renders share the scene; one with its own camera swaps it in and back, alone (render()).
  std::shared_ptr<std::shared_mutex> cameraLock = std::make_shared<std::shared_mutex>();
  std::string source;  // the path or builtin:NAME it was loaded from, and how (for study())
  LoadOptions load;
  std::vector<std::string> warnings;
  double loadSeconds = 0;
};

// Camera to world, column-major (glTF's node matrix): looks down -Z, +Y up.
std::vector<float> cameraMatrix(const Camera& c) {
  std::vector<float> m(16);
  for (int col = 0; col < 4; ++col)
    for (int row = 0; row < 4; ++row) m[size_t(4 * col + row)] = c.cameraToWorld[col][row];
  return m;
}

nlohmann::json sceneInfo(const PyScene& s) {
  const Scene& sc = *s.scene;
  const Box3& b = sc.bounds();
  size_t texBytes = 0;
  for (const Texture& t : sc.textures) texBytes += t.bytes();
  return {{"name", sc.name},
          {"triangles", sc.stats.triangles},
          {"skipped_degenerate", sc.stats.skippedDegenerate},
          {"skipped_non_finite", sc.stats.skippedNonFinite},
          {"materials", sc.materials.size()},
          {"textures", sc.textures.size()},
          {"texture_bytes", texBytes},
          {"lights",
           {{"emissive_triangles", sc.stats.emissiveTriangles},
            {"punctual", sc.stats.punctualLights},
            {"environment", sc.lights.hasEnv()},
            {"total_power", sc.lights.totalPower()}}},
          {"bounds", {{b.lo.x, b.lo.y, b.lo.z}, {b.hi.x, b.hi.y, b.hi.z}}},
          {"camera",
           {{"from_file", sc.hasCamera},
            {"yfov_degrees", sc.camera.yfov * 180.0 / kPi},
            {"aspect_ratio", sc.camera.aspectRatio},
            {"matrix", cameraMatrix(sc.camera)}}},
          {"load_seconds", s.loadSeconds},
          {"warnings", s.warnings}};
}

// Load errors as Python expects them: a missing file is FileNotFoundError, any other bad scene
// a SceneError (a ValueError), both with the CLI's message.
// A plain reference, kept for the process's life: a py::object global would be released after
// the interpreter has finalized.
PyObject* gSceneError = nullptr;
PyObject* gCancelled = nullptr;

[[noreturn]] void fileNotFound(const std::string& path) {
  PyErr_SetString(PyExc_FileNotFoundError, (path + ": no such file").c_str());
  throw py::error_already_set();
}

// The CLI's scene options (`--env-color`, `--env`, `--env-scale`, `--env-rotate`,
// `--light-sampler`, `--max-texture-pixels`, `--no-default-light`, `--allow-outside-paths`).
PyScene loadScene(const std::string& arg, std::optional<std::vector<float>> envColor, std::optional<std::string> env,
                  float envScale, float envRotate, const std::string& lightSampler, std::optional<float> solidAngleMin,
                  std::optional<uint64_t> maxTexturePixels, bool defaultLight, bool allowOutsidePaths) {
  LoadOptions o;
  o.defaultLight = defaultLight;
  o.allowOutsidePaths = allowOutsidePaths;
  if (envColor) {
    if (envColor->size() != 3) throw py::value_error("env_color: three numbers (R, G, B)");
    for (float c : *envColor)
      if (!(c >= 0 && std::isfinite(c))) throw py::value_error("env_color: finite numbers >= 0");
    o.envColor = Spectrum((*envColor)[0], (*envColor)[1], (*envColor)[2]);
  }
  if (!(envScale >= 0 && std::isfinite(envScale))) throw py::value_error("env_scale: a finite number >= 0");
  if (!std::isfinite(envRotate)) throw py::value_error("env_rotate: a finite number of degrees");
  if (lightSampler == "tree")
    o.lightSampler = LightSamplerKind::Tree;
  else if (lightSampler == "power")
    o.lightSampler = LightSamplerKind::Power;
  else if (lightSampler != "auto")
    throw py::value_error("light_sampler: auto, power or tree, not '" + lightSampler + "'");
  if (solidAngleMin) {
    if (!(*solidAngleMin >= 0)) throw py::value_error("solid_angle_min: a number >= 0 (inf: always by area)");
    o.solidAngleMin = *solidAngleMin;
  }
  if (maxTexturePixels) {
    if (*maxTexturePixels < 1) throw py::value_error("max_texture_pixels: at least 1");
    o.maxTexturePixels = *maxTexturePixels;
  }
  if (env) {
    if (!std::ifstream(*env).good()) fileNotFound(*env);
    try {
      o.envMap = EnvironmentMap::load(*env, envScale, envRotate);
    } catch (const Error& e) {
      PyErr_SetString(gSceneError, e.what());
      throw py::error_already_set();
    }
  }
  if (arg.rfind("builtin:", 0) != 0 && !std::ifstream(arg).good()) fileNotFound(arg);
  Log log;
  log.quiet = true;
  PyScene s;
  auto t0 = std::chrono::steady_clock::now();
  try {
    py::gil_scoped_release release;
    s.scene = loadSceneArg(arg, log, o);
  } catch (const Error& e) {
    PyErr_SetString(gSceneError, e.what());
    throw py::error_already_set();
  }
  s.loadSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.warnings = log.warnings;
  s.source = arg;
  s.load = o;
  return s;
}

// Ctrl-C while a render runs without the GIL: Python runs its signal handlers only on the main
// thread between bytecodes, so for the render's time SIGINT gets a handler of ours that asks the
// renderer to stop (it does within a tile); the render then raises KeyboardInterrupt. Nested
// and concurrent renders share one installation (the first installs, the last restores).
class SigintScope {
 public:
  SigintScope() {
    std::lock_guard<std::mutex> lock(mutex());
    if (depth()++ == 0) {
      hit().store(false);
      previous() = std::signal(SIGINT, &SigintScope::onSigint);
    }
  }
  ~SigintScope() {
    std::lock_guard<std::mutex> lock(mutex());
    if (--depth() == 0) std::signal(SIGINT, previous());
  }
  static bool hitSince() { return hit().load(); }

 private:
  static void onSigint(int) {
    hit().store(true);
    requestInterrupt();
  }
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static int& depth() {
    static int d = 0;
    return d;
  }
  static std::atomic<bool>& hit() {
    static std::atomic<bool> h{false};
    return h;
  }
  using Handler = void (*)(int);
  static Handler& previous() {
    static Handler h = SIG_DFL;
    return h;
  }
};

// A render's progress for a Python callable fn(done, total), and its cancellation by an Event:
// called with the GIL from whichever thread advanced the bar (the render runs without it). When
// fn returns False, raises, or cancel.is_set(), the render is asked to stop (within a tile);
// the first exception is kept, the callable is not called again, and the exception is raised
// when the render has returned.
class ProgressToPython {
 public:
  ProgressToPython(py::object fn, py::object cancel) : fn_(std::move(fn)), cancel_(std::move(cancel)) {}
  ~ProgressToPython() {
    py::gil_scoped_acquire gil;
    fn_ = py::object();
    cancel_ = py::object();
    iterationFn_ = py::object();
    error_.reset();
  }
  ProgressCallback callback() {
    if (fn_.is_none() && cancel_.is_none()) return {};
    return [this](uint64_t done, uint64_t total) {
      py::gil_scoped_acquire gil;
      if (error_ || cancelled_) return;
      try {
        if (!cancel_.is_none() && cancel_.attr("is_set")().cast<bool>()) cancelled_ = true;
        if (!cancelled_ && !fn_.is_none() && fn_(done, total).ptr() == Py_False) cancelled_ = true;
      } catch (py::error_already_set& e) {
        error_.emplace(std::move(e));
      }
      if (error_ || cancelled_) requestInterrupt();
    };
  }
  bool cancelled() const { return cancelled_ || error_.has_value(); }
  // on_iteration=fn(image, info) after each progressive iteration: the mean image so far (a
  // copy) and {iteration, spp, elapsed}; False or an exception stops the render as above.
  std::function<void(const Image&, IterationRecord&)> iterationCallback(py::object fn) {
    iterationFn_ = std::move(fn);
    if (iterationFn_.is_none()) return {};
    return [this](const Image& mean, IterationRecord& rec) {
      py::gil_scoped_acquire gil;
      if (error_ || cancelled_) return;
      try {
        Image copy = mean;
        py::dict info;
        info["iteration"] = rec.iteration;
        info["spp"] = rec.spp;
        info["elapsed"] = rec.elapsed;
        if (iterationFn_(toArray(std::move(copy)), info).ptr() == Py_False) cancelled_ = true;
      } catch (py::error_already_set& e) {
        error_.emplace(std::move(e));
      }
      if (error_ || cancelled_) requestInterrupt();
    };
  }
  // With the GIL held.
  void raiseIfFailed() {
    if (error_) {
      py::error_already_set e = std::move(*error_);
      error_.reset();
      throw e;
    }
  }

 private:
  py::object fn_, cancel_, iterationFn_;
  std::optional<py::error_already_set> error_;
  bool cancelled_ = false;
};

// The registry row's option of a keyword, or a TypeError naming the valid ones.
const MethodOption& optionForKeyword(const std::string& key, const char* function) {
  for (const MethodOption* o : methodOptions())
    if (o->key() == key) return *o;
  std::string known;
  for (const MethodOption* o : methodOptions()) known += (known.empty() ? "" : ", ") + o->key();
  throw py::type_error(std::string(function) + "() got an unexpected keyword argument '" + key +
                       "' (method options: " + known + ")");
}

std::string optionText(const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  // A float as Python prints it: the shortest text that reads back as the same number (the
  // study's run names carry it, "_e0.1" as the CLI's).
  if (py::isinstance<py::float_>(v)) return py::repr(v).cast<std::string>();
  return py::str(v).cast<std::string>();
}

// A method's parameters from its name and keyword options (the registry rows); unused ones warn.
MethodParams methodParams(const std::string& method, const py::kwargs& options, const char* function) {
  MethodParams mp;
  try {
    mp.method = method;
    methodInfo(method);
  } catch (const Error& e) {
    throw py::value_error(e.what());
  }
  const MethodInfo& info = methodInfo(method);
  py::list warnings;
  for (auto item : options) {
    const std::string key = py::str(item.first);
    const MethodOption* found = &optionForKeyword(key, function);
    try {
      found->parse(mp, optionText(item.second));
    } catch (const Error& e) {
      throw py::value_error(e.what());
    }
    if (!info.usesOption(found->name)) warnings.append(key + " has no effect with method " + method);
  }
  for (const auto& w : warnings) py::module_::import("warnings").attr("warn")(w);
  return mp;
}

// vslcuts.trace_lights: a method's traced lights (methods.h, TracedLights), for renders with
// other gatherers; the arrays are read-only views of the lights, kept alive by the set.
struct PyLightSet {
  std::shared_ptr<const TracedLights> traced;
  std::shared_ptr<Scene> scene;
};

// A field of every light, as a read-only strided view kept alive by the set: field(light) is
// its address in a light, `width` its components (0: a scalar per light).
template <class T, class Field>
py::array lightField(const py::object& self, Field field, int width) {
  const PyLightSet& l = self.cast<const PyLightSet&>();
  const auto& v = l.traced->set.lights;
  const T* base = v.empty() ? nullptr : field(v[0]);
  py::array a = width == 0 ? py::array_t<T>({v.size()}, {sizeof(VirtualLight)}, base, self)
                           : py::array_t<T>({v.size(), size_t(width)}, {sizeof(VirtualLight), sizeof(T)}, base, self);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

PyLightSet traceLightsPy(const PyScene& s, const std::string& method, uint64_t seed, int threads, int maxDepth,
                         int rrDepth, const py::kwargs& options) {
  MethodParams mp = methodParams(method, options, "trace_lights");
  mp.path.maxDepth = maxDepth;
  mp.path.rrDepth = rrDepth;
  mp.trace.seed = seed;
  mp.trace.threads = threads;
  PyLightSet l;
  l.scene = s.scene;
  try {
    py::gil_scoped_release release;
    std::shared_lock<std::shared_mutex> shared(*s.cameraLock);
    l.traced = traceMethodLights(*s.scene, mp);
  } catch (const Error& e) {
    throw py::value_error(e.what());
  }
  return l;
}

// The Python layer (vslcuts/__init__.py) has checked the arguments' types and ranges.
py::dict renderScene(const PyScene& s, const std::string& method, int width, int height, int spp, double time,
                     int iterations, double radiusAlpha, uint64_t seed, const std::string& sampler, int threads,
                     int maxDepth, int rrDepth, bool aovs, bool quiet, const py::object& progress,
                     const py::object& cancel, double maxMemory, bool force, const py::object& camera,
                     const py::object& lightSet, const py::object& onIteration, const py::object& referenceArg,
                     const py::kwargs& options) {
  // camera: None, or (16 floats column-major, yfov radians, aspect ratio or 0), checked by the
  // Python layer (vslcuts.Camera).
  std::optional<Camera> own;
  if (!camera.is_none()) {
    auto t = camera.cast<std::tuple<std::vector<float>, float, float>>();
    if (std::get<0>(t).size() != 16) throw py::value_error("camera: a 4x4 matrix");
    Camera c;
    for (int col = 0; col < 4; ++col)
      for (int row = 0; row < 4; ++row) c.cameraToWorld[col][row] = std::get<0>(t)[size_t(4 * col + row)];
    c.yfov = std::get<1>(t);
    c.aspectRatio = std::get<2>(t);
    own = c;
  }
  MethodParams mp = methodParams(method, options, "render");
  if (!lightSet.is_none()) {
    // The lights traced beforehand: their count and seed are the set's; the rest must match
    // (makeIntegrator refuses a set this method would not have traced).
    const PyLightSet& ls = lightSet.cast<const PyLightSet&>();
    if (ls.scene != s.scene) throw py::value_error("render(): light_set was traced on another scene");
    if (!methodInfo(method).kind || methodInfo(method).automatic)
      throw py::value_error("render(): light_set is for a many-light method, not '" + method + "'");
    if (iterations > 1) throw py::value_error("render(): light_set is one light set: iterations must be 0 or 1");
    iterations = 1;
    mp.trace.count = ls.traced->identity["lights"].get<size_t>();
    mp.traced = ls.traced;
  }
  RenderParams rp;
  rp.width = width;
  rp.height = height;
  rp.spp = spp;
  rp.timeBudget = time;
  rp.seed = seed;
  if (sampler == "sobol")
    rp.sampler = SamplerKind::Sobol;
  else if (sampler == "independent")
    rp.sampler = SamplerKind::Independent;
  else
    throw py::value_error("sampler must be 'sobol' or 'independent', not '" + sampler + "'");
  rp.threads = threads;
  rp.aovs = aovs;
  rp.quiet = quiet;
  ProgressToPython reporter(progress, cancel);
  rp.progress = reporter.callback();
  // --reference: each iteration's error against it, in stats["iterations"] (as the CLI's).
  std::optional<Image> reference;
  if (!referenceArg.is_none())
    reference = fromArray(referenceArg.cast<py::array_t<float, py::array::c_style | py::array::forcecast>>());
  rp.onIteration = scoreIterations(reference ? &*reference : nullptr, reporter.iterationCallback(onIteration));
  mp.path.maxDepth = maxDepth;
  mp.path.rrDepth = rrDepth;
  // The CLI's defaults and rules (integrator/run.h): 512 on the long side at the camera's
  // aspect, the method's spp, progressive under a time budget.
  // Renders with their own camera take the scene alone, and put its camera back after.
  std::shared_lock<std::shared_mutex> shared(*s.cameraLock, std::defer_lock);
  std::unique_lock<std::shared_mutex> alone(*s.cameraLock, std::defer_lock);
  {
    py::gil_scoped_release release;  // a render holding the lock may wait for the GIL (progress)
    if (own)
      alone.lock();
    else
      shared.lock();
  }
  struct CameraSwap {
    Scene& scene;
    std::optional<Camera> saved;
    ~CameraSwap() {
      if (saved) scene.camera = *saved;
    }
  } swap{*s.scene, std::nullopt};
  if (own) {
    swap.saved = s.scene->camera;
    s.scene->camera = *own;
  }
  const bool progressive = resolveRun(*s.scene, mp, rp, iterations);           // the seed, threads and quiet too
  if (mp.traced) mp.trace.seed = mp.traced->identity["seed"].get<uint64_t>();  // the light set's own
  if (reference && (reference->width != rp.width || reference->height != rp.height))
    throw py::value_error("render(): the reference is " + std::to_string(reference->width) + "x" +
                          std::to_string(reference->height) + " but the render is " + std::to_string(rp.width) + "x" +
                          std::to_string(rp.height));
  MemoryEstimate mem;
  try {
    mem = checkRunMemory(*s.scene, mp, rp, maxMemory, "max_memory", force);
  } catch (const InputError& e) {
    PyErr_SetString(PyExc_MemoryError, e.what());
    throw py::error_already_set();
  }

  RunOutcome run;
  bool beforeImage = false, sigint = false;
  {
    SigintScope scope;
    try {
      py::gil_scoped_release release;
      run = prepareAndRender(*s.scene, mp, rp, progressive, radiusAlpha);  // integrator/run.h
    } catch (const Interrupted&) {
      beforeImage = true;
    } catch (const Error& e) {
      interruptFlag().store(false);
      throw py::value_error(e.what());
    }
    sigint = SigintScope::hitSince();
    interruptFlag().store(false);
  }
  // Ctrl-C: KeyboardInterrupt; the callback's exception: raised; cancel or a False from the
  // callback: the image so far (stats["interrupted"]), or Cancelled if there is none yet.
  if (sigint) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  reporter.raiseIfFailed();
  if (beforeImage) {
    PyErr_SetString(gCancelled, "the render was cancelled while its lights were prepared: no image yet");
    throw py::error_already_set();
  }
  RenderOutput& out = run.out;
  // Stopped by cancel or a callback between two iterations or passes: the render loop ended
  // without marking it, but the image is partial all the same.
  if (reporter.cancelled()) out.stats.interrupted = true;
  const nlohmann::json& prep = run.prepare;

  nlohmann::json params = runParams(*s.scene, mp, rp, out, progressive, radiusAlpha);
  if (own) params["camera"] = {{"matrix", cameraMatrix(*own)}, {"yfov_degrees", own->yfov * 180.0 / kPi}};
  RunRecord rec = runRecord(*s.scene, run, params);  // integrator/run.h: the CLI's --stats record
  rec.loadSeconds = s.loadSeconds;
  rec.warnings = s.warnings;
  for (const auto& w : prepareWarnings(prep)) rec.warnings.push_back(w);
  rec.memory = &mem;
  nlohmann::json stats = runJson(rec);

  py::dict r;
  r["rgb"] = toArray(std::move(out.color));
  py::dict a;
  if (aovs) {
    a["albedo"] = toArray(std::move(out.albedo));
    a["normal"] = toArray(std::move(out.normal));
    a["depth"] = toArray(std::move(out.depth));
    for (size_t e = 0; e < out.extra.size(); ++e) a[py::str(out.extraNames[e])] = toArray(std::move(out.extra[e]));
  }
  r["aovs"] = a;
  r["stats"] = fromJson(stats);
  r["params"] = fromJson(params);
  return r;
}

// vslcuts study: the CLI's grid, written to `out` (the Python layer reads study.json back).
// Method options are keywords as for render(): a swept one (the row declares a sweep) takes a
// value or a list, a run for each; any other one value, for every run whose method uses it.
void runStudyPy(const py::object& sceneArg, const std::string& reference, double makeReference, int width, int height,
                const std::optional<std::vector<std::string>>& methodsList,
                const std::optional<std::vector<double>>& ptTimes, const std::optional<std::vector<size_t>>& lights,
                const std::optional<std::vector<int>>& spps, double progressiveTime, double radiusAlpha, uint64_t seed,
                const std::string& sampler, int maxDepth, int rrDepth, int threads, bool quiet, const std::string& out,
                const py::kwargs& options) {
  StudyParams sp;
  if (py::isinstance<PyScene>(sceneArg)) {
    const PyScene& s = sceneArg.cast<const PyScene&>();
    sp.scene = s.source;
    sp.load = s.load;
  } else {
    sp.scene = py::str(sceneArg).cast<std::string>();
  }
  sp.reference = reference;
  sp.makeReference = makeReference;
  if (width > 0) sp.width = width;
  if (height > 0) sp.height = height;
  if (methodsList) {
    for (const std::string& m : *methodsList) {
      try {
        methodInfo(m);
      } catch (const Error& e) {
        throw py::value_error(e.what());
      }
    }
    sp.methods = *methodsList;
  }
  if (ptTimes) sp.ptTimes = *ptTimes;
  if (lights) sp.lights = *lights;
  if (spps) sp.spps = *spps;
  sp.progressiveTime = progressiveTime;
  sp.radiusAlpha = radiusAlpha;
  sp.seed = seed;
  if (sampler != "sobol" && sampler != "independent")
    throw py::value_error("sampler must be 'sobol' or 'independent', not '" + sampler + "'");
  sp.sampler = samplerFromName(sampler);
  sp.path.maxDepth = maxDepth;
  sp.path.rrDepth = rrDepth;
  sp.threads = threads;
  sp.quiet = quiet;
  sp.outDir = out;
  for (auto item : options) {
    const std::string key = py::str(item.first);
    const MethodOption& o = optionForKeyword(key, "study");
    if (o.name == "--lights") throw py::type_error("study(): the light counts are lights=[...]");
    std::vector<std::string> values;
    if (py::isinstance<py::list>(item.second) || py::isinstance<py::tuple>(item.second)) {
      if (o.sweep.empty()) throw py::value_error(key + " is not swept by a study: give one value");
      for (auto v : item.second) values.push_back(optionText(v));
      if (values.empty()) throw py::value_error(key + ": an empty list");
    } else {
      values.push_back(optionText(item.second));
    }
    for (const std::string& v : values) {
      std::string why = o.check(v);
      if (!why.empty()) throw py::value_error(o.name + ": " + why);
    }
    if (!o.sweep.empty())
      sp.sweeps[o.name] = values;
    else
      sp.options[o.name] = values[0];
  }
  Log log;
  log.quiet = quiet;
  bool interrupted = false;
  {
    SigintScope sigint;
    try {
      py::gil_scoped_release release;
      runStudy(sp, log);
    } catch (const Interrupted&) {
      interrupted = true;
    } catch (const Error& e) {
      interruptFlag().store(false);
      throw py::value_error(e.what());
    }
    interrupted = interrupted || SigintScope::hitSince();
    interruptFlag().store(false);
  }
  if (interrupted) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
}

}  // namespace

PYBIND11_MODULE(_vslcuts, m) {
  m.doc() = "vslcuts: many-light rendering for glossy global illumination (the compiled core)";
  gSceneError = PyErr_NewException("vslcuts.SceneError", PyExc_ValueError, nullptr);  // a new reference, never released
  m.attr("SceneError") = py::handle(gSceneError);
  gCancelled = PyErr_NewException("vslcuts.Cancelled", PyExc_Exception, nullptr);  // likewise
  m.attr("Cancelled") = py::handle(gCancelled);
  m.attr("__version__") = VSLCUTS_VERSION;
  m.attr("_max_bounces") = PathTracer::kMaxBounces;

  py::class_<PyScene>(m, "Scene")
      .def_property_readonly("info", [](const PyScene& s) { return fromJson(sceneInfo(s)); })
      .def("__repr__", [](const PyScene& s) {
        return "<vslcuts.Scene " + s.scene->name + ": " + std::to_string(s.scene->stats.triangles) + " triangles>";
      });
  m.def("load_scene", &loadScene, py::arg("scene"), py::kw_only(), py::arg("env_color") = py::none(),
        py::arg("env") = py::none(), py::arg("env_scale") = 1.0f, py::arg("env_rotate") = 0.0f,
        py::arg("light_sampler") = "auto", py::arg("solid_angle_min") = py::none(),
        py::arg("max_texture_pixels") = py::none(), py::arg("default_light") = true,
        py::arg("allow_outside_paths") = false,
        "Loads a glTF file or builtin:NAME, with the CLI's scene options: env_color (R, G, B: a uniform "
        "environment), env (an equirectangular .exr or .hdr map, +Y up) with env_scale and env_rotate "
        "(degrees about +Y), light_sampler (auto, power or tree: next-event estimation's light choice), "
        "solid_angle_min (emitting triangles sampled by solid angle where area / distance^2 is at least this; "
        "inf: by area), "
        "max_texture_pixels (larger images are refused), allow_outside_paths. A scene with no light is lit "
        "by a white environment (with a warning in .info) unless default_light=False.");
  m.attr("_default_sampler") = samplerName(RenderParams().sampler);
  m.def("_render", &renderScene, py::arg("scene"), py::arg("method"), py::arg("width"), py::arg("height"),
        py::arg("spp"), py::arg("time"), py::arg("iterations"), py::arg("radius_alpha"), py::arg("seed"),
        py::arg("sampler"), py::arg("threads"), py::arg("max_depth"), py::arg("rr_depth"), py::arg("aovs"),
        py::arg("quiet"), py::arg("progress"), py::arg("cancel"), py::arg("max_memory"), py::arg("force"),
        py::arg("camera"), py::arg("light_set"), py::arg("on_iteration"), py::arg("reference"));
  py::class_<PyLightSet>(m, "LightSet")
      .def("__len__", [](const PyLightSet& l) { return l.traced->set.lights.size(); })
      .def_property_readonly("identity", [](const PyLightSet& l) { return fromJson(l.traced->identity); })
      .def_property_readonly("paths", [](const PyLightSet& l) { return l.traced->set.paths; })
      .def_property_readonly("seconds", [](const PyLightSet& l) { return l.traced->set.seconds; })
      .def_property_readonly("positions",
                             [](py::object self) {
                               return lightField<float>(
                                   self, [](const VirtualLight& v) { return &v.p.x; }, 3);
                             })
      .def_property_readonly("normals",
                             [](py::object self) {
                               return lightField<float>(
                                   self, [](const VirtualLight& v) { return &v.frame.n.x; }, 3);
                             })
      .def_property_readonly("flux",
                             [](py::object self) {
                               return lightField<float>(
                                   self, [](const VirtualLight& v) { return &v.flux.x; }, 3);
                             })
      .def_property_readonly("radii",
                             [](py::object self) {
                               return lightField<float>(
                                   self, [](const VirtualLight& v) { return &v.radius; }, 0);
                             })
      .def_property_readonly("depth",
                             [](py::object self) {
                               return lightField<uint16_t>(
                                   self, [](const VirtualLight& v) { return &v.depth; }, 0);
                             })
      .def("__repr__", [](const PyLightSet& l) {
        return "<vslcuts.LightSet " + l.traced->identity["kind"].get<std::string>() + ", " +
               std::to_string(l.traced->set.lights.size()) + " lights>";
      });
  m.def("_trace_lights", &traceLightsPy, py::arg("scene"), py::arg("method"), py::arg("seed"), py::arg("threads"),
        py::arg("max_depth"), py::arg("rr_depth"));
  m.def("_study", &runStudyPy, py::arg("scene"), py::arg("reference"), py::arg("make_reference"), py::arg("width"),
        py::arg("height"), py::arg("methods"), py::arg("pt_times"), py::arg("lights"), py::arg("spps"),
        py::arg("progressive_time"), py::arg("radius_alpha"), py::arg("seed"), py::arg("sampler"), py::arg("max_depth"),
        py::arg("rr_depth"), py::arg("threads"), py::arg("quiet"), py::arg("out"));
  m.def(
      "methods", [] { return fromJson(methodsJson()); },
      "Every method: name, light kind, gatherer, default spp, help and its options (key, type, range or "
      "choices, default, help).");
  m.def("builtin_scenes", &builtinSceneNames);
  m.def("read_exr", [](const std::string& path) {
    try {
      return toArray(readExr(path));  // a temporary: moved, not copied
    } catch (const Error& e) {
      throw py::value_error(e.what());
    }
  });
  // Every layer and the string attributes (the CLI's "vslcuts/params" among them).
  m.def("_read_exr_layers", [](const std::string& path) {
    std::map<std::string, std::string> attributes;
    std::vector<ExrReadLayer> layers;
    Image main;
    try {
      main = readExr(path, &attributes, &layers);
    } catch (const Error& e) {
      throw py::value_error(e.what());
    }
    py::dict aovs;
    for (ExrReadLayer& l : layers) aovs[py::str(l.name)] = toArray(std::move(l.image));
    py::dict attrs;
    for (const auto& [k, v] : attributes) attrs[py::str(k)] = v;
    return py::make_tuple(toArray(std::move(main)), aovs, attrs);
  });
  // A render as the CLI writes it: RGB, the AOV layers (albedo RGB, normal XYZ, depth Z, any
  // other one channel Y) and the parameters in the header.
  m.def("_write_render", [](const std::string& path,
                            const py::array_t<float, py::array::c_style | py::array::forcecast>& rgb,
                            const py::dict& aovs, const std::string& params) {
    Image color = fromArray(rgb);
    std::vector<Image> images;
    std::vector<std::string> names;
    for (auto item : aovs) {
      names.push_back(py::str(item.first));
      images.push_back(fromArray(item.second.cast<py::array_t<float, py::array::c_style | py::array::forcecast>>()));
      if (images.back().width != color.width || images.back().height != color.height)
        throw py::value_error("the AOV '" + names.back() + "' is not the image's size");
    }
    std::vector<ExrLayer> layers = {{"", {"R", "G", "B"}, &color}};
    for (size_t i = 0; i < images.size(); ++i) {
      const int c = images[i].channels;
      std::vector<std::string> ch = c == 3 ? (names[i] == "normal" ? std::vector<std::string>{"X", "Y", "Z"}
                                                                   : std::vector<std::string>{"R", "G", "B"})
                                           : std::vector<std::string>{names[i] == "depth" ? "Z" : "Y"};
      layers.push_back({names[i], ch, &images[i]});
    }
    try {
      writeExr(path, layers, {{"vslcuts/params", params}, {"software", "vslcuts " VSLCUTS_VERSION}});
    } catch (const Error& e) {
      throw py::value_error(e.what());
    }
  });
  m.def("write_exr",
        [](const std::string& path, const py::array_t<float, py::array::c_style | py::array::forcecast>& a) {
          Image img = fromArray(a);
          std::vector<std::string> ch =
              img.channels == 3 ? std::vector<std::string>{"R", "G", "B"} : std::vector<std::string>{"Y"};
          try {
            writeExr(path, {{"", ch, &img}}, {{"software", "vslcuts 0.1"}});
          } catch (const Error& e) {
            throw py::value_error(e.what());
          }
        });
  m.def(
      "write_png",
      [](const std::string& path, const py::array_t<float, py::array::c_style | py::array::forcecast>& a,
         float exposure) { writePngPreview(path, fromArray(a), exposure); },
      py::arg("path"), py::arg("rgb"), py::arg("exposure") = 0.0f);
  m.def("_compare", [](const py::array_t<float, py::array::c_style | py::array::forcecast>& t,
                       const py::array_t<float, py::array::c_style | py::array::forcecast>& r) {
    Image a = fromArray(t), b = fromArray(r);
    // What the CLI's compare refuses (cli/commands_compare.cpp), said with the sizes.
    if (a.width != b.width || a.height != b.height || a.channels != b.channels)
      throw py::value_error("compare(): the test is " + std::to_string(a.width) + "x" + std::to_string(a.height) + "x" +
                            std::to_string(a.channels) + " but the reference is " + std::to_string(b.width) + "x" +
                            std::to_string(b.height) + "x" + std::to_string(b.channels));
    if (size_t n = countNonFinite(b))
      throw py::value_error("compare(): " + std::to_string(n) + " NaN/Inf pixels in the reference");
    ImageMetrics m = compareImages(a, b);
    py::dict d;
    d["test_non_finite_pixels"] = countNonFinite(a);
    d["relmse"] = m.relMse, d["rmse"] = m.rmse, d["mare"] = m.mare, d["ssim"] = m.ssim;
    d["mean_luminance_ratio"] = m.meanRatio;
    return d;
  });
}
