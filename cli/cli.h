// The vslcuts command's parts: the globals of an MPI job, each command's arguments, the options
// that fill them (options.cpp) and the commands (commands_*.cpp).
#pragma once

#include <CLI/CLI.hpp>
#include <map>
#include <string>
#include <vector>

#include "core/process_group.h"
#include "integrator/methods.h"
#include "integrator/progressive.h"
#include "integrator/render.h"
#include "scene/scene.h"
#include "study/study.h"

namespace vslcuts::cli {

// The MPI job this process is a rank of (null: one process). Until `settled`, an error on one
// rank would leave the others waiting in a collective, so it ends the whole job at once.
extern ProcessGroup* gProcesses;
extern bool gSettled;
inline bool lead() { return !gProcesses || gProcesses->rank() == 0; }

struct RenderArgs {
  std::string scene, output = "render.exr", statsFile;
  RenderParams render;
  MethodParams m;
  float exposure = 0;
  bool noPng = false;
  bool force = false;
  double maxMemory = 0;              // bytes; 0: what the machine allows
  std::vector<std::string> ignored;  // options the method does not use
  LoadOptions load;
  std::string envFile;
  float envScale = 1, envRotate = 0;
  // Progressive many-light renders: iterations in all (0: one with --spp, as many as --time
  // allows with it), the radius schedule's alpha, a reference for the per-iteration error.
  int iterations = 0;
  double radiusAlpha = kDefaultRadiusAlpha;
  std::string reference;
};

// How a scene is loaded (the environment, the default light, file access, the light sampler):
// the same options, and the same meaning, for `render` and `study`.
struct SceneArgs {
  std::vector<float> envColor;
  std::string envFile;
  float envScale = 1, envRotate = 0;
  std::string lightSampler = "auto";
  bool noDefaultLight = false;
  LoadOptions load;
  // The load options these say (reads the environment map).
  LoadOptions resolve();
};

struct CompareArgs {
  std::string test, ref, errorMap, signedMap;
  bool json = false;
  bool hash = false;  // print each file's pixel hash instead of the metrics (no reference needed)
  double maxError = 1.0;
};

struct InfoArgs {
  std::string scene;
  bool methods = false;  // print the methods as JSON instead
};

// `render` as parsed: its arguments, its scene options and the method options given, by name.
// What `vslcuts render` with no scene and no method renders (resolveRenderCommand).
constexpr const char* kShowcaseScene = "glossy_room";
constexpr const char* kShowcaseMethod = "auto";
constexpr double kShowcaseSeconds = 60;
constexpr int kShowcaseSize = 256;

struct RenderCommand {
  RenderArgs args;
  SceneArgs scene;
  std::map<std::string, std::string> methodValues;
  std::map<std::string, bool> methodFlags;
};

// `study` as parsed: the study's parameters, its scene options, the method options given (sweeps,
// values, flags, by name), --shard K/N and the folders of --merge.
struct StudyCommand {
  StudyParams params;
  SceneArgs scene;
  std::map<std::string, std::vector<std::string>> sweeps;
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;
  std::string shard;
  std::vector<std::string> mergeDirs;
};

// Options (options.cpp). The add*Command functions add a subcommand and its options to `app`;
// mpiTimeout is the one --mpi-timeout of render and study.
// NaN compares false with both ends of CLI::Range and would pass it: refuse it everywhere.
CLI::Validator finiteValidator();
void addSceneOptions(CLI::App* app, SceneArgs& a);
CLI::App* addRenderCommand(CLI::App& app, RenderCommand& c, double& mpiTimeout);
CLI::App* addCompareCommand(CLI::App& app, CompareArgs& a);
CLI::App* addStudyCommand(CLI::App& app, StudyCommand& c, double& mpiTimeout);
CLI::App* addInfoCommand(CLI::App& app, InfoArgs& a);
// After the parse: the options given into c.args (render) and c.params (study).
void resolveRenderCommand(CLI::App* render, RenderCommand& c);
void resolveStudyCommand(CLI::App* study, StudyCommand& c);

// The commands (commands_*.cpp): each returns the exit code.
int runRender(const RenderArgs& a);
int runStudyCommand(StudyCommand& c);
int runCompare(const CompareArgs& a);
int runInfo(const InfoArgs& a);

}  // namespace vslcuts::cli
