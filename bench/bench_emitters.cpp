// Many real emitters: the emitter tree against power sampling for next-event estimation, in one
// run on this machine:
//
//   vslcuts_bench_emitters [--size S] [--hall N] [--street N] [--ref-spp R] [--budgets a,b,...]
//                          [--threads T] [--scenes DIR] [--build-counts a,b,...] [--vsls a,b,...]
//
// 1. Tree build: time (best of 3) and bytes per emitter for synthetic hall-like emitters (small
//    down-facing triangles under a 60 x 60 m ceiling, random power), 10^4 to 10^6.
// 2. The hall of N emissive quads and the street of N spot lights (written by
//    data/generate_many_lights.py into --scenes): a path-traced reference with the tree at
//    --ref-spp, then the path tracer with each sampler for equal wall-clock budgets (whole
//    passes until the budget is spent); relMSE against the reference and the ratio power / tree
//    (the time power needs for the tree's error, extrapolated by 1/t, over the tree's time).
// 3. On both: vsl-cuts with --direct sample and --direct cut at each --vsls count, 4 spp, timed
//    from light tracing to the end of the render.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "bench_util.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "image/metrics.h"
#include "integrator/methods.h"
#include "integrator/path_tracer.h"
#include "integrator/render.h"
#include "scene/emitter_tree.h"
#include "scene/gltf_loader.h"

using namespace vslcuts;

namespace {

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void benchBuild(const std::vector<size_t>& counts) {
  std::printf("## Emitter tree build (synthetic emitters)\n\n");
  std::printf(
      "| emitters | normals | build (s, best of 3) | nodes | depth | bytes per emitter |\n"
      "|---:|---|---:|---:|---:|---:|\n");
  for (size_t n : counts)
    for (bool random : {false, true}) {
      std::vector<EmitterBounds> lights(n);
      Rng rng(1, n);
      for (EmitterBounds& b : lights) {
        Vec3 c(60 * rng.uniform() - 30, 5.95f, 60 * rng.uniform() - 30);
        float h = 0.02f + 0.05f * rng.uniform();
        b.box.extend(c - Vec3(h, 0, h));
        b.box.extend(c + Vec3(h, 0, h));
        // Hall-like: all facing down; or facing anywhere (a lit mesh, a crowd of lamps).
        b.w = random ? sampleUniformSphere(Vec2(rng.uniform(), rng.uniform())) : Vec3(0, -1, 0);
        b.phi = (1 + 7 * rng.uniform()) * h * h;
      }
      EmitterTree t;
      double best = 1e30;
      for (int k = 0; k < 3; ++k) {
        auto t0 = std::chrono::steady_clock::now();
        t.build(lights);
        best = std::min(best, seconds(t0));
      }
      std::printf("| %zu | %s | %.3f | %zu | %d | %.1f |\n", n, random ? "random" : "one (down)", best, t.nodeCount(),
                  t.depth(), double(t.bytes()) / double(t.lightCount()));
    }
  std::printf("\n");
}

struct Run {
  double seconds, relMse;
  int spp;
};

Run renderFor(const Scene& scene, int size, int threads, double budget, int spp, const Image* ref) {
  RenderParams rp;
  rp.width = rp.height = size;
  rp.threads = threads;
  rp.quiet = true;
  rp.seed = 7;
  rp.spp = spp;
  rp.timeBudget = budget;
  RenderOutput out = render(scene, PathTracer(PathParams{}), rp);
  Run r{out.stats.seconds, ref ? compareImages(out.color, *ref).relMse : 0.0, out.stats.spp};
  return r;
}

void benchScene(const std::string& label, const std::string& path, int size, int threads, int refSpp,
                const std::vector<double>& budgets, const std::vector<size_t>& manyLights) {
  double bestPt = 1e30;
  Log log;
  log.quiet = true;
  LoadOptions lt, lp;
  lt.lightSampler = LightSamplerKind::Tree;
  lp.lightSampler = LightSamplerKind::Power;
  auto t0 = std::chrono::steady_clock::now();
  auto tree = loadGltf(path, log, lt);
  double load = seconds(t0);
  auto power = loadGltf(path, log, lp);
  std::printf("## %s (%s): %zu emitters, %dx%d, path tracer\n\n", label.c_str(), path.c_str(), tree->lights.count(),
              size, size);
  std::printf("load %.2f s (tree built in %.3f s, %.1f bytes per emitter)\n", load, tree->lights.treeSeconds,
              double(tree->lights.tree.bytes()) / double(std::max<size_t>(1, tree->lights.tree.lightCount())));
  RenderParams rp;
  rp.width = rp.height = size;
  rp.threads = threads;
  rp.quiet = true;
  rp.seed = 12345;  // not the test runs' seed
  rp.spp = refSpp;
  RenderOutput ref = render(*tree, PathTracer(PathParams{}), rp);
  std::printf("reference: tree, %d spp, %.1f s\n\n", refSpp, ref.stats.seconds);
  std::printf("| budget (s) | power: spp | power: relMSE | tree: spp | tree: relMSE | power / tree |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|\n");
  for (double b : budgets) {
    Run p = renderFor(*power, size, threads, b, 1, &ref.color);
    Run t = renderFor(*tree, size, threads, b, 1, &ref.color);
    // Equal time: scale each error to the budget by 1/t (their times differ by a pass at most).
    double rp_ = p.relMse * p.seconds / b, rt = t.relMse * t.seconds / b;
    std::printf("| %.1f | %d | %.4g | %d | %.4g | %.1fx |\n", b, p.spp, rp_, t.spp, rt, rp_ / rt);
    bestPt = std::min(bestPt, rt * b);
  }
  std::printf("\n");
  // The cut methods' direct light: sampled per shading point against the emitters in the tree
  // (the hall's emissive triangles as point samples, the street's spot lights as they are).
  std::printf(
      "vsl-cuts, %d spp, --direct sample against --direct cut (time: light tracing, k-NN, tree and "
      "render; relMSE x time is the error of one second, smaller is better)\n\n",
      4);
  std::printf(
      "| VSLs | direct | emitters in the tree | time s | average cut | relMSE | relMSE x time | sample / cut |\n");
  std::printf("|---:|---|---:|---:|---:|---:|---:|---:|\n");
  for (size_t n : manyLights) {
    double work[2] = {0, 0};
    for (DirectMode d : {DirectMode::Sample, DirectMode::Cut}) {
      MethodParams mp;
      mp.method = "vsl-cuts";
      mp.trace.count = n;
      mp.trace.threads = threads;
      mp.width = mp.height = size;
      mp.many.direct = d;
      nlohmann::json st;
      auto t1 = std::chrono::steady_clock::now();
      auto integ = makeIntegrator(*tree, mp, &st);
      RenderParams r4 = rp;
      r4.spp = 4;
      r4.seed = 7;
      RenderOutput out = render(*tree, *integ, r4);
      double secs = seconds(t1);
      double e = compareImages(out.color, ref.color).relMse;
      nlohmann::json rep = integ->report(out.stats.rays, false);
      double avgCut = rep.contains("cut") ? rep["cut"].value("average", 0.0) : 0.0;
      size_t samples = 0;
      if (st.contains("direct") && st["direct"]["mode"] == "cut")
        for (const char* k : {"emitter_samples", "punctual_lights", "environment_samples"})
          samples += st["direct"][k].get<size_t>();
      work[d == DirectMode::Cut] = e * secs;
      std::printf("| %zu | %s | %zu | %.2f | %.0f | %.4g | %.4g | %s |\n", n, d == DirectMode::Cut ? "cut" : "sample",
                  samples, secs, avgCut, e, e * secs,
                  d == DirectMode::Cut ? (std::to_string(work[0] / work[1]).substr(0, 5) + "x").c_str() : "");
    }
  }
  std::printf("\npath tracer (tree), best relMSE x time above: %.4g\n\n", bestPt);
}

}  // namespace

int main(int argc, char** argv) {
  int size = 256, threads = 0, refSpp = 512;
  size_t hall = 100000, street = 10000;
  std::string scenes = "bench_scenes", budgetsArg = "2,4,8", buildArg = "10000,100000,1000000",
              manyArg = "10000,100000";
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--size")
      size = std::stoi(next());
    else if (a == "--hall")
      hall = std::stoul(next());
    else if (a == "--street")
      street = std::stoul(next());
    else if (a == "--ref-spp")
      refSpp = std::stoi(next());
    else if (a == "--budgets")
      budgetsArg = next();
    else if (a == "--threads")
      threads = std::stoi(next());
    else if (a == "--scenes")
      scenes = next();
    else if (a == "--build-counts")
      buildArg = next();
    else if (a == "--vsls")
      manyArg = next();
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  try {
    benchBuild(parseList<size_t>(buildArg));
    std::vector<double> budgets = parseList<double>(budgetsArg);
    for (auto [name, count] : {std::pair<std::string, size_t>{"hall", hall}, {"street", street}}) {
      if (count == 0) continue;
      std::string path = scenes + "/" + name + "_" + std::to_string(count) + ".gltf";
      std::string cmd = "python3 '" VSLCUTS_DATA_DIR "/generate_many_lights.py' " + name + " --count " +
                        std::to_string(count) + " --out '" + scenes + "' > /dev/null";
      if (std::system(cmd.c_str()) != 0) throw Error("cannot generate " + path + " (" + cmd + ")");
      benchScene(name, path, size, threads, refSpp, budgets, parseList<size_t>(manyArg));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vslcuts_bench_emitters: %s\n", e.what());
    return 1;
  }
  return 0;
}
