// Scaling of light cuts with the number of virtual lights, measured in one run:
//
//   vslcuts_bench_cuts [SCENE] [--size S] [--ref-spp N] [--lights a,b,...] [--subset K]
//                      [--method vsl|vpl] [--build topdown|agglomerative] [--stochastic] [--threads T]
//                      [--max-cut N] [--spp N] [--cut-floor F] [--vsl-hit-chance H]
//
// (a) per light count: light tracing, k-NN and tree build times, tree and light memory, cut
//     render time, average and maximum cut, the % of cuts that hit --max-cut, the median and
//     90th percentile of bound / exact contribution over refined nodes (probe pixels); brute force on every K-th pixel
//     in x and y (its time times K^2 is the extrapolated full-image brute-force time);
// (b) light-pixel evaluations per second in the cut loop against Embree's raw rtcOccluded1 rate
//     for random surface-to-surface rays on the same scene;
// (c) error of the cut image against brute force (on the subset) and against a path-traced
//     reference (whole image; the reference's own noise adds to it).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>

#include "bench_util.h"
#include "image/metrics.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"

using namespace vslcuts;

namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double rawOcclusionRate(const Scene& scene, tbb::task_arena& arena) {
  SurfaceSampler surface(scene);
  const size_t n = 2000000;
  auto t0 = std::chrono::steady_clock::now();
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) {
        Rng rng = Rng::forKey(9, i);
        Vec3 n0, n1;
        Vec3 p0 = surface.sample(rng, &n0), p1 = surface.sample(rng, &n1);
        scene.visible(p0, n0, p1, n1);
      }
    });
  });
  return n / since(t0);
}
}  // namespace

int main(int argc, char** argv) {
  std::string sceneArg = "builtin:glossy_room", lightsArg = "1000,10000,100000,1000000", method = "vsl";
  int size = 128, refSpp = 4096, subset = 8, threads = 0, maxCut = CutParams{}.maxCut, spp = 1;
  LightTreeBuild build = LightTreeBuild::TopDown;
  bool stochastic = false;
  float cutFloor = CutParams{}.floorFraction, hitChance = VslParams{}.hitChance;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--size")
      size = std::stoi(next());
    else if (a == "--ref-spp")
      refSpp = std::stoi(next());
    else if (a == "--lights")
      lightsArg = next();
    else if (a == "--subset")
      subset = std::stoi(next());
    else if (a == "--method")
      method = next();
    else if (a == "--threads")
      threads = std::stoi(next());
    else if (a == "--max-cut")
      maxCut = std::stoi(next());
    else if (a == "--spp")
      spp = std::stoi(next());
    else if (a == "--cut-floor")
      cutFloor = std::stof(next());
    else if (a == "--vsl-hit-chance")
      hitChance = std::stof(next());
    else if (a == "--stochastic")
      stochastic = true;
    else if (a == "--build")
      build = next() == "agglomerative" ? LightTreeBuild::Agglomerative : LightTreeBuild::TopDown;
    else
      sceneArg = a;
  }
  try {
    Log log;
    log.quiet = true;
    auto scene = loadSceneArg(sceneArg, log);
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    double raw = rawOcclusionRate(*scene, arena);
    RenderParams rp;
    rp.width = rp.height = size;
    rp.threads = threads;
    rp.quiet = true;
    rp.spp = refSpp;
    RenderOutput ref = render(*scene, PathTracer(PathParams{}), rp);
    std::printf("scene %s, %dx%d, %d threads, %s tree; reference: pt %d spp (%.1f s); raw rtcOccluded1 %.2f M/s\n",
                scene->name.c_str(), size, size, arena.max_concurrency(),
                build == LightTreeBuild::TopDown ? (stochastic ? "top-down, stochastic" : "top-down") : "agglomerative",
                refSpp, ref.stats.seconds, raw * 1e-6);
    std::printf("%9s %7s %7s %7s %8s %9s %8s %6s %7s %8s %7s %7s %9s %10s %8s %8s %7s %8s %8s %8s %8s\n", "lights",
                "trace", "knn", "tree", "mem MB", "cut s", "avg cut", "max", "capped%", "overDef%", "slack50",
                "slack90", "brute s*", "Meval/s", "eval/raw", "pair/VPL", "4spp/1", "vsBF", "relBF", "vsPT", "relPT");
    double firstCutSeconds = 0, firstAverage = 0;
    size_t firstLights = 0;
    std::stringstream ls(lightsArg);
    std::string tok;
    while (std::getline(ls, tok, ',')) {
      size_t n = std::stoul(tok);
      MethodParams mp;
      mp.method = method + "-cuts";
      mp.trace.count = n;
      mp.trace.threads = threads;
      mp.trace.seed = 1;
      mp.width = mp.height = size;
      mp.many.treeBuild = build;
      mp.many.cut.stochastic = stochastic;
      mp.many.cut.maxCut = maxCut;
      mp.many.cut.floorFraction = cutFloor;
      mp.many.vsl.hitChance = hitChance;
      nlohmann::json st;
      auto integ = makeIntegrator(*scene, mp, &st);
      rp.spp = spp;
      rp.pixelStride = 1;
      RenderOutput cut = render(*scene, *integ, rp);
      // Brute force on the subset, same light set (same seed).
      MethodParams bp = mp;
      bp.method = method;
      auto brute = makeIntegrator(*scene, bp, nullptr);
      rp.pixelStride = subset;
      RenderOutput bf = render(*scene, *brute, rp);
      double bruteFull = bf.stats.seconds * subset * subset;
      // Cost of one light-pixel pair against a VPL pair (same lights, same pixels, unclamped,
      // glossy emission kept): brute force times per pair.
      double pairRatio = 1.0;
      if (method == "vsl") {
        MethodParams vp = bp;
        vp.method = "vpl";
        vp.many.vpl.clampMode = ClampMode::None;
        vp.many.vpl.diffuseEmission = false;
        auto vplBrute = makeIntegrator(*scene, vp, nullptr);
        RenderOutput vbf = render(*scene, *vplBrute, rp);
        double perVsl =
            bf.stats.seconds / double(std::max<uint64_t>(counterByName(*brute, bf.stats.rays, "light_pixel_pairs"), 1));
        double perVpl = vbf.stats.seconds /
                        double(std::max<uint64_t>(counterByName(*vplBrute, vbf.stats.rays, "light_pixel_pairs"), 1));
        pairRatio = perVsl / perVpl;
      }
      ImageMetrics vsBf = subsetMetrics(cut.color, bf.color, subset);
      ImageMetrics vsPt = compareImages(cut.color, ref.color);
      const RayCounters& rc = cut.stats.rays;
      double lightsMB = double(st["lights"].get<size_t>()) * st["bytes_per_light_record"].get<size_t>() / 1e6;
      // The stored inner nodes and a weight per light (the leaves are the lights, small subtrees
      // are rebuilt from them).
      double treeMB = st["tree"].contains("nodes")
                          ? (double(st["tree"]["nodes"].get<size_t>()) * st["tree"]["bytes_per_node"].get<size_t>() +
                             4.0 * double(st["lights"].get<size_t>())) /
                                1e6
                          : 0.0;
      double tTree = st["tree"].contains("time_build") ? st["tree"]["time_build"].get<double>() : 0.0;
      // 4 samples per pixel sharing one cut per pixel, against this 1-sample render.
      double spp4Ratio = 0;
      if (spp == 1) {
        RenderParams r4 = rp;
        r4.spp = 4;
        r4.pixelStride = 1;
        spp4Ratio = render(*scene, *integ, r4).stats.seconds / cut.stats.seconds;
      }
      nlohmann::json rj = integ->report(rc, true);
      nlohmann::json cj = rj.value("cut", nlohmann::json::object());
      double slack50 = cj.contains("slack") ? cj["slack"]["median"].get<double>() : 0.0;
      double slack90 = cj.contains("slack") ? cj["slack"]["p90"].get<double>() : 0.0;
      double evalRate = double(counterByName(*integ, rc, "light_pixel_pairs")) / cut.stats.seconds;
      std::printf(
          "%9zu %7.2f %7.2f %7.2f %8.1f %9.2f %8.1f %6llu %7.2f %8.2f %7.2f %7.2f %9.1f %10.2f %7.0f%% %8.2f %7.2f "
          "%8.4f %8.4f %8.4f %8.4f\n",
          n, st["time_generation"].get<double>(), st.value("time_knn", 0.0), tTree, lightsMB + treeMB,
          cut.stats.seconds, cj.value("average", 0.0), (unsigned long long)cj.value("max", uint64_t(0)),
          cj.value("capped_percent", 0.0), cj.value("over_default_cap_percent", 0.0), slack50, slack90, bruteFull,
          evalRate * 1e-6, 100.0 * evalRate / raw, pairRatio, spp4Ratio, vsBf.meanRatio, vsBf.relMse, vsPt.meanRatio,
          vsPt.relMse);
      if (firstLights == 0) {
        firstLights = n, firstCutSeconds = cut.stats.seconds, firstAverage = cj.value("average", 0.0);
      } else if (firstCutSeconds > 0 && firstAverage > 0) {
        std::printf("%9s %zu -> %zu lights: cut render time %.2fx, average cut %.2fx\n", "", firstLights, n,
                    cut.stats.seconds / firstCutSeconds, cj.value("average", 0.0) / firstAverage);
      }
      std::fflush(stdout);
      writePngPreview("bench_cuts_" + method + "_" + tok + ".png", cut.color);
    }
    std::printf(
        "* brute force timed on every %d-th pixel in x and y, times %d. vsBF/relBF: mean ratio and "
        "relMSE against brute force on those pixels; vsPT/relPT: against the path tracer.\n",
        subset, subset * subset);
    std::printf(
        "  eval/raw: light-pixel evaluations per second in the cut against raw rtcOccluded1; pair/VPL: brute-force "
        "time per VSL pair over time per VPL pair (unclamped, glossy emission) on the subset; 4spp/1: render time at "
        "4 spp (one cut per pixel, --cut-group 4) over 1 spp; overDef%%: cuts larger than the default --max-cut (those "
        "it would have stopped); slack50/90: median and "
        "90th percentile of bound / exact over refined nodes at probe pixels; capped%%: cuts that hit --max-cut.\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vslcuts_bench_cuts: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
