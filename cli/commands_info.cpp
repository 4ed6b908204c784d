// The vslcuts command `info`: what a scene contains and each method's run plan (or the methods as JSON).
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "core/error.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"

namespace vslcuts::cli {

using json = nlohmann::json;

int runInfo(const InfoArgs& a) {
  if (a.methods) {
    std::printf("%s\n", methodsJson().dump(2).c_str());
    return 0;
  }
  const std::string& sceneArg = a.scene;
  Log log;
  LoadOptions lo;
  lo.defaultLight = true;
  std::unique_ptr<Scene> scene = loadSceneArg(sceneArg, log, lo);
  const Box3& b = scene->bounds();
  std::printf("scene      %s\ntriangles  %zu (skipped: %zu degenerate, %zu non-finite)\n", scene->name.c_str(),
              scene->stats.triangles, scene->stats.skippedDegenerate, scene->stats.skippedNonFinite);
  size_t texBytes = 0;
  for (const Texture& t : scene->textures) texBytes += t.bytes();
  std::printf(
      "materials  %zu\ntextures   %zu (%.1f MB)\nlights     %zu emissive triangles, %zu punctual; %.4g W total\n",
      scene->materials.size(), scene->textures.size(), double(texBytes) * 1e-6, scene->stats.emissiveTriangles,
      scene->stats.punctualLights, scene->lights.totalPower());
  const LightSet& ls = scene->lights;
  std::printf("sampler    %s (%s)", ls.useTree ? "tree" : "power", ls.samplerReason.c_str());
  if (ls.useTree)
    std::printf(": %zu nodes, depth %d, %.1f bytes per emitter, built in %.3f s", ls.tree.nodeCount(), ls.tree.depth(),
                double(ls.tree.bytes()) / double(std::max<size_t>(1, ls.tree.lightCount())), ls.treeSeconds);
  std::printf("\n");
  std::printf("bounds     [%g %g %g] - [%g %g %g]\ncamera     %s, yfov %.2f deg\n", b.lo.x, b.lo.y, b.lo.z, b.hi.x,
              b.hi.y, b.hi.z, scene->hasCamera ? "from file" : "default framing", glm::degrees(scene->camera.yfov));
  // The run plan (run_report.h): the scene's stages once, then each method's own, prepared with a
  // small light set (the k-NN, tree and clustering decisions do not depend on the count).
  const json scenePlan = planJson(*scene, json());
  std::printf("plan       %s\n", planLine(scenePlan).substr(6).c_str());
  for (const MethodInfo& m : methods()) {
    if (!m.kind) continue;
    MethodParams mp;
    mp.method = m.name;
    mp.trace.count = 1000;
    json prep;
    try {
      makeIntegrator(*scene, mp, &prep);
    } catch (const Error& e) {
      std::printf("  %-9s cannot prepare: %s\n", m.name.c_str(), e.what());
      continue;
    }
    json own = json::array();
    for (const json& st : planJson(*scene, prep)) {
      bool sceneStage = false;
      for (const json& s0 : scenePlan) sceneStage = sceneStage || s0["stage"] == st["stage"];
      if (!sceneStage) own.push_back(st);
    }
    std::printf("  %-9s %s\n", m.name.c_str(), planLine(own).substr(6).c_str());
  }
  std::printf(
      "           (the methods' stages with 1,000 lights; --stats of a render holds its own plan with reasons)\n");
  std::printf("built-in   ");
  for (const auto& n : builtinSceneNames()) std::printf("%s ", n.c_str());
  std::printf("\n");
  return 0;
}

}  // namespace vslcuts::cli
