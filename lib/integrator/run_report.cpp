#include "integrator/run_report.h"

#include <sys/resource.h>

#include <cmath>
#include <cstdio>

namespace vslcuts {

namespace {
// A number in a message: up to 3 significant digits.
std::string fmtNumber(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}
}  // namespace

std::vector<std::string> prepareWarnings(const nlohmann::json& prep) {
  std::vector<std::string> out;
  if (prep.is_object() && prep.contains("warnings") && prep["warnings"].is_array())
    for (const auto& w : prep["warnings"])
      if (w.is_string()) out.push_back(w.get<std::string>());
  return out;
}

uint64_t counterByName(const Integrator& integ, const RayCounters& c, const std::string& name) {
  const StatNames& n = integ.statNames();
  for (size_t i = 0; i < n.sums.size(); ++i)
    if (n.sums[i] == name) return c.sum[i];
  for (size_t i = 0; i < n.maxima.size(); ++i)
    if (n.maxima[i] == name) return c.max[i];
  return 0;
}

nlohmann::json lightSamplerJson(const LightSet& lights) {
  nlohmann::json j = {{"kind", lights.useTree ? "tree" : "power"}, {"reason", lights.samplerReason}};
  if (lights.useTree) {
    const EmitterTree& t = lights.tree;
    j["tree"] = {{"emitters", t.lightCount()},
                 {"nodes", t.nodeCount()},
                 {"depth", t.depth()},
                 {"bytes", t.bytes()},
                 {"bytes_per_emitter", t.lightCount() ? double(t.bytes()) / double(t.lightCount()) : 0.0},
                 {"build_seconds", lights.treeSeconds},
                 {"p_infinite", lights.pInfinite}};
  }
  return j;
}

nlohmann::json planJson(const Scene& scene, const nlohmann::json& prep) {
  nlohmann::json plan = nlohmann::json::array();
  auto stage = [&](const std::string& name, bool on, const std::string& why, double seconds = NAN) {
    nlohmann::json s = {{"stage", name}, {"on", on}, {"why", why}};
    if (std::isfinite(seconds)) s["seconds"] = seconds;
    plan.push_back(s);
  };
  const LightSet& ls = scene.lights;
  stage("emitter_tree", ls.useTree, ls.samplerReason, ls.useTree ? ls.treeSeconds : NAN);
  stage("environment", ls.hasEnv(),
        ls.envMap     ? "an environment map, importance-sampled"
        : ls.hasEnv() ? "a uniform environment"
                      : "none");
  size_t alpha = 0, transmitting = 0;
  for (const Material& m : scene.materials) {
    alpha += m.alphaMode != Material::Alpha::Opaque;
    transmitting += m.transmission > 0;
  }
  const size_t alphaTris = scene.stats.alphaTriangles;
  stage("alpha_filter", alphaTris > 0,
        alphaTris > 0 ? std::to_string(alpha) + " MASK or BLEND materials on " + std::to_string(alphaTris) + " of " +
                            std::to_string(scene.stats.triangles) +
                            " triangles, in an Embree geometry of their own (the filter runs on their hits only)"
        : alpha > 0 ? std::to_string(alpha) + " MASK or BLEND materials, on no triangle"
                    : "every material is opaque");
  size_t texBytes = 0;
  for (const Texture& t : scene.textures) texBytes += t.bytes();
  stage("textures", !scene.textures.empty(),
        scene.textures.empty()
            ? "none"
            : std::to_string(scene.textures.size()) + " images, " + std::to_string(texBytes) + " bytes",
        scene.textures.empty() ? NAN : scene.stats.timeImages);
  stage("transmission", transmitting > 0,
        transmitting > 0 ? std::to_string(transmitting) + " transmitting materials (two receivers per point)" : "none");
  if (!prep.is_object() || !prep.contains("lights")) return plan;
  auto num = [&](const nlohmann::json& j, const char* k) {
    return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NAN;
  };
  stage("virtual_lights", true, std::to_string(prep["lights"].get<size_t>()) + " lights", num(prep, "time_generation"));
  stage("knn", prep.contains("radius"), prep.contains("radius") ? "the spheres' radii" : "points have no radius",
        num(prep, "time_knn"));
  bool glossy = prep.value("glossy_lights", false);
  stage("glossy_lobes", glossy, glossy ? "some light has a glossy lobe" : "every light is Lambertian");
  if (prep.contains("sharp_lobes")) {
    const auto& sl = prep["sharp_lobes"];
    bool on = sl.value("on", false);
    double a = num(sl, "alpha");
    stage("sharp_lobes", on,
          on ? "a material may have a lobe narrower than alpha " + fmtNumber(a) + "; caustics by " +
                   sl.value("caustics", std::string("?"))
          : a > 0 ? "no material has a lobe narrower than alpha " + fmtNumber(a)
                  : "--sharp-alpha 0");
  }
  if (prep.contains("dropped_outside_view"))
    stage("view_cull", true, std::to_string(prep["dropped_outside_view"].get<size_t>()) + " lights dropped");
  else
    stage("view_cull", false, prep.value("view_cull", std::string("no lights")));
  if (prep.contains("tree")) {
    const auto& t = prep["tree"];
    if (t.contains("skipped"))
      stage("light_tree", false, t["skipped"].get<std::string>());
    else
      stage("light_tree", true, std::to_string(t.value("nodes", size_t(0))) + " nodes", num(t, "time_build"));
  } else {
    stage("light_tree", false, "the gatherer uses none");
  }
  if (prep.contains("direct")) {
    const auto& d = prep["direct"];
    bool cut = d.value("mode", std::string()) == "cut";
    stage("direct_in_cut", cut,
          cut ? std::to_string(d.value("emitter_samples", size_t(0))) + " emitter samples and " +
                    std::to_string(d.value("punctual_lights", size_t(0))) + " punctual lights in the tree"
              : d.value("reason", std::string("sampled")));
  }
  return plan;
}

std::string planLine(const nlohmann::json& plan) {
  std::string on, off;
  for (const auto& s : plan) {
    std::string name = s["stage"].get<std::string>();
    if (s["on"].get<bool>()) {
      if (s.contains("seconds")) name += " " + fmtNumber(s["seconds"].get<double>()) + " s";
      on += (on.empty() ? "" : ", ") + name;
    } else {
      off += (off.empty() ? "" : ", ") + name;
    }
  }
  return "plan: " + (on.empty() ? std::string("-") : on) + "; off: " + (off.empty() ? std::string("-") : off);
}

uint64_t peakRssBytes() {
  rusage u{};
  return getrusage(RUSAGE_SELF, &u) == 0 ? uint64_t(u.ru_maxrss) * 1024 : 0;  // Linux: kB
}

nlohmann::json iterationsJson(const RenderStats& st) {
  nlohmann::json list = nlohmann::json::array();
  double prepare = 0, total = 0;
  for (const IterationRecord& it : st.iterations) {
    nlohmann::json e = {{"iteration", it.iteration},
                        {"spp", it.spp},
                        {"time_prepare", it.prepareSeconds},
                        {"time_render", it.renderSeconds},
                        {"elapsed", it.elapsed}};
    if (std::isfinite(it.relMse)) e["relmse"] = it.relMse;
    if (std::isfinite(it.meanRatio)) e["mean_luminance_ratio"] = it.meanRatio;
    list.push_back(e);
    prepare += it.prepareSeconds;
    total += it.prepareSeconds + it.renderSeconds;
  }
  return {{"count", st.iterations.size()},
          {"resumed", st.resumedIterations},
          {"prepare_share", total > 0 ? prepare / total : 0.0},
          {"per_iteration", list}};
}

nlohmann::json runJson(const RunRecord& r) {
  const RenderStats& st = r.output->stats;
  const Scene& scene = *r.scene;
  int w = r.output->color.width, h = r.output->color.height;
  double mrays =
      double(st.rays.cameraRays + st.rays.bounceRays + st.rays.shadowRays) / std::max(st.seconds, 1e-9) * 1e-6;
  nlohmann::json counters = nlohmann::json::object();
  const StatNames& names = r.integrator->statNames();
  for (size_t i = 0; i < names.sums.size(); ++i) counters[names.sums[i]] = st.rays.sum[i];
  for (size_t i = 0; i < names.maxima.size(); ++i) counters[names.maxima[i]] = st.rays.max[i];
  nlohmann::json j = {{"params", r.params},
                      {"time",
                       {{"load", r.loadSeconds},
                        {"load_phases",
                         {{"parse", scene.stats.timeParse},
                          {"images", scene.stats.timeImages},
                          {"meshes", scene.stats.timeMeshes},
                          {"lights", scene.stats.timeLights},
                          {"bvh", scene.stats.timeBvh}}},
                        {"prepare", r.prepareSeconds},
                        {"render", st.seconds}}},
                      {"many_light", r.prepare.is_null() ? nlohmann::json::object() : r.prepare},
                      {"counters", counters},
                      {"shadow_rays_per_pixel", double(st.rays.shadowRays) / double(std::max(1, w * h))},
                      {"samples", st.samples},
                      {"spp", st.spp},
                      {"non_finite_rejected", st.nonFinite},
                      {"rays",
                       {{"camera", st.rays.cameraRays},
                        {"bounce", st.rays.bounceRays},
                        {"shadow", st.rays.shadowRays},
                        {"mrays_per_second", mrays}}},
                      {"scene",
                       {{"triangles", scene.stats.triangles},
                        {"skipped_degenerate", scene.stats.skippedDegenerate},
                        {"skipped_non_finite", scene.stats.skippedNonFinite},
                        {"emissive_triangles", scene.stats.emissiveTriangles},
                        {"emissive_black_dropped", scene.stats.emissiveBlackDropped},
                        {"textures", scene.textures.size()},
                        {"texture_bytes",
                         [&] {
                           size_t b = 0;
                           for (const Texture& t : scene.textures) b += t.bytes();
                           return b;
                         }()},
                        {"punctual_lights", scene.stats.punctualLights}}},
                      {"light_sampler", lightSamplerJson(scene.lights)},
                      {"plan", planJson(scene, r.prepare)},
                      {"memory", {{"peak_rss", peakRssBytes()}}},
                      {"mean_luminance", r.output->color.meanLuminance()},
                      {"warnings", r.warnings},
                      {"output", r.outputPath}};
  // The method's figures (pairs, MIS rounds, the cut, the clustering) at the top level.
  nlohmann::json own = r.integrator->report(st.rays, r.full);
  for (auto it = own.begin(); it != own.end(); ++it) j[it.key()] = it.value();
  if (own.contains("light_pixel_pairs") && st.samples > 0)
    j["pairs_per_pixel"] = double(own["light_pixel_pairs"].get<uint64_t>()) / double(std::max(1, w * h));
  if (!st.iterations.empty()) j["iterations"] = iterationsJson(st);
  j["interrupted"] = st.interrupted;
  if (r.memory) {
    j["memory"]["estimate"] = r.memory->total();
    j["memory"]["estimate_image"] = r.memory->image;
    j["memory"]["estimate_bytes_per_light"] = r.memory->bytesPerLight;
  }
  return j;
}

}  // namespace vslcuts
