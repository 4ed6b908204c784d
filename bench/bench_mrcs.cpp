// Gatherers side by side on one light set: light cuts (per pixel, adaptive) against matrix
// row-column sampling (one clustering shared by the image), measured in one run:
//
//   vslcuts_bench_mrcs [SCENE] [--size S] [--lights N] [--spp N] [--subset K] [--threads T]
//                      [--kind vsl|vpl] [--rows R] [--clusters a,b,...] [--cut-errors a,b,...]
//
// Every run renders the whole image; its wall time includes light tracing, k-NN, the tree or
// the reduced matrix and clustering. Error: mean ratio and relMSE against brute force over the
// same lights on every K-th pixel in x and y (same seeds, so the exact direct light cancels and
// the difference is the gatherer's). Last, the relMSE of each gatherer at a few equal times
// (log-log interpolation between its runs) and which one is lower.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>

#include "bench_util.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "scene/builtin.h"

using namespace vslcuts;

namespace {

double interpolate(std::vector<std::pair<double, double>> pts, double t) {
  std::sort(pts.begin(), pts.end());
  for (size_t i = 0; i + 1 < pts.size(); ++i)
    if (pts[i].first <= t && t <= pts[i + 1].first) {
      double u = (std::log(t) - std::log(pts[i].first)) / std::max(1e-12, std::log(pts[i + 1].first / pts[i].first));
      return std::exp((1 - u) * std::log(pts[i].second) + u * std::log(pts[i + 1].second));
    }
  return NAN;
}

}  // namespace

int main(int argc, char** argv) {
  std::string sceneArg = "builtin:glossy_room", kind = "vsl", clustersArg = "300,1000,3000",
              errorsArg = "0.02,0.05,0.1";
  int size = 512, spp = 4, subset = 16, threads = 0, rows = 300;
  size_t lights = 100000;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--size")
      size = std::stoi(next());
    else if (a == "--lights")
      lights = std::stoul(next());
    else if (a == "--spp")
      spp = std::stoi(next());
    else if (a == "--subset")
      subset = std::stoi(next());
    else if (a == "--threads")
      threads = std::stoi(next());
    else if (a == "--kind")
      kind = next();
    else if (a == "--rows")
      rows = std::stoi(next());
    else if (a == "--clusters")
      clustersArg = next();
    else if (a == "--cut-errors")
      errorsArg = next();
    else
      sceneArg = a;
  }
  try {
    Log log;
    log.quiet = true;
    auto scene = loadSceneArg(sceneArg, log);
    RenderParams rp;
    rp.width = rp.height = size;
    rp.threads = threads;
    rp.quiet = true;
    rp.spp = spp;
    rp.seed = 1;
    auto base = [&](const std::string& method) {
      MethodParams mp;
      mp.method = method;
      mp.trace.count = lights;
      mp.trace.seed = 1;
      mp.trace.threads = threads;
      mp.width = mp.height = size;
      return mp;
    };
    auto t0 = std::chrono::steady_clock::now();
    auto brute = makeIntegrator(*scene, base(kind), nullptr);
    RenderParams bp = rp;
    bp.pixelStride = subset;
    RenderOutput bf = render(*scene, *brute, bp);
    double bfSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "scene %s, %dx%d, %d spp, %zu %s lights; brute force on every %d-th pixel: %.1f s (x %d = %.0f s "
        "for the image)\n",
        scene->name.c_str(), size, size, spp, lights, kind.c_str(), subset, bfSeconds, subset * subset,
        bfSeconds * subset * subset);
    std::printf("%-28s %9s %9s %9s %10s %9s %9s %10s\n", "run", "prepare s", "render s", "total s", "pairs/px", "vsBF",
                "relBF", "unseen %");
    std::map<std::string, std::vector<std::pair<double, double>>> curves;
    auto run = [&](const std::string& label, const std::string& curve, const MethodParams& mp) {
      auto t1 = std::chrono::steady_clock::now();
      nlohmann::json prep;
      auto integ = makeIntegrator(*scene, mp, &prep);
      double tPrep = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      RenderOutput out = render(*scene, *integ, rp);
      double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      ImageMetrics m = subsetMetrics(out.color, bf.color, subset);
      nlohmann::json rep = integ->report(out.stats.rays, false);
      double pairs = double(rep.value("light_pixel_pairs", uint64_t(0))) / double(size * size);
      double unseen = prep.contains("mrcs") ? 100.0 * prep["mrcs"].value("zero_column_flux_share", 0.0) : 0.0;
      std::printf("%-28s %9.2f %9.2f %9.2f %10.0f %9.4f %9.5f %10.2f\n", label.c_str(), tPrep, out.stats.seconds, total,
                  pairs, m.meanRatio, m.relMse, unseen);
      std::fflush(stdout);
      curves[curve].push_back({total, std::max(m.relMse, 1e-12)});
    };
    for (float e : parseList<float>(errorsArg)) {
      MethodParams mp = base(kind + "-cuts");
      mp.many.cut.error = e;
      char label[64];
      std::snprintf(label, sizeof label, "%s-cuts e=%g", kind.c_str(), e);
      run(label, kind + "-cuts", mp);
    }
    for (int c : parseList<int>(clustersArg)) {
      MethodParams mp = base(kind + "-mrcs");
      mp.many.mrcs.rows = rows;
      mp.many.mrcs.clusters = c;
      char label[64];
      std::snprintf(label, sizeof label, "%s-mrcs r=%d c=%d", kind.c_str(), rows, c);
      run(label, kind + "-mrcs", mp);
    }
    // Equal time: both curves interpolated where their time ranges overlap.
    const auto& a = curves[kind + "-cuts"];
    const auto& b = curves[kind + "-mrcs"];
    auto range = [](const std::vector<std::pair<double, double>>& v) {
      double lo = INFINITY, hi = 0;
      for (auto& p : v) lo = std::min(lo, p.first), hi = std::max(hi, p.first);
      return std::make_pair(lo, hi);
    };
    auto [alo, ahi] = range(a);
    auto [blo, bhi] = range(b);
    double lo = std::max(alo, blo), hi = std::min(ahi, bhi);
    if (lo < hi) {
      std::printf("equal time   %s relMSE   %s relMSE   lower\n", (kind + "-cuts").c_str(), (kind + "-mrcs").c_str());
      for (int k = 0; k <= 4; ++k) {
        double t = lo * std::pow(hi / lo, k / 4.0), ea = interpolate(a, t), eb = interpolate(b, t);
        std::printf("%8.1f s   %14.5f   %14.5f   %s\n", t, ea, eb, ea < eb ? "cuts" : "mrcs");
      }
    } else {
      std::printf("the time ranges of the two gatherers do not overlap (cuts %.1f-%.1f s, mrcs %.1f-%.1f s)\n", alo,
                  ahi, blo, bhi);
    }
    std::printf(
        "vsBF/relBF: mean ratio and relMSE against brute force on the subset; unseen %%: flux share of the "
        "lights that reach none of the MRCS rows (not rendered).\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vslcuts_bench_mrcs: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
