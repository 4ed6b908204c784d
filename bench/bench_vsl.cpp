// Clamped VPL, unclamped VPL and VSL against a converged path-traced reference on one scene, at
// several light counts, brute force; all measured in one run.
//
//   vslcuts_bench_vsl [SCENE] [--size S] [--ref-spp N] [--spp N] [--lights a,b,c] [--threads T]
//
// Per run: mean-luminance ratio and relMSE against the reference, render time, light-pixel
// pairs and nanoseconds per pair (render time / pairs: includes camera rays and exact direct
// light, which matter at small light counts). The reference's own noise adds to every relMSE.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>

#include "image/metrics.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"

using namespace vslcuts;

int main(int argc, char** argv) {
  std::string sceneArg = "builtin:glossy_room", lightsArg = "1000,10000,100000", out = "bench_vsl";
  int size = 96, refSpp = 8192, spp = 1, threads = 0;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--size")
      size = std::stoi(next());
    else if (a == "--ref-spp")
      refSpp = std::stoi(next());
    else if (a == "--spp")
      spp = std::stoi(next());
    else if (a == "--lights")
      lightsArg = next();
    else if (a == "--threads")
      threads = std::stoi(next());
    else if (a == "--out")
      out = next();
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

    rp.spp = refSpp;
    MethodParams ptp;
    auto pt = makeIntegrator(*scene, ptp, nullptr);
    RenderOutput ref = render(*scene, *pt, rp);
    writeExr(out + "_reference.exr", {{"", {"R", "G", "B"}, &ref.color}});
    writePngPreview(out + "_reference.png", ref.color);
    std::printf("scene %s, %dx%d; reference: path tracer %d spp, %.1f s, mean luminance %.4f\n", scene->name.c_str(),
                size, size, refSpp, ref.stats.seconds, ref.color.meanLuminance());
    std::printf("%-14s %8s %12s %10s %10s %12s %10s\n", "method", "lights", "mean ratio", "relMSE", "time s", "pairs",
                "ns/pair");
    std::stringstream ls(lightsArg);
    std::string tok;
    while (std::getline(ls, tok, ',')) {
      size_t n = std::stoul(tok);
      struct Variant {
        const char* label;
        const char* method;
        ClampMode clamp;
        bool diffuse;
      } variants[] = {{"vpl-clamped", "vpl", ClampMode::Term, true},
                      {"vpl-unclamped", "vpl", ClampMode::None, false},
                      {"vsl", "vsl", ClampMode::None, false}};
      for (const Variant& v : variants) {
        MethodParams mp;
        mp.method = v.method;
        mp.trace.count = n;
        mp.trace.threads = threads;
        mp.many.vpl.clampMode = v.clamp;
        mp.many.vpl.diffuseEmission = v.diffuse;
        auto t0 = std::chrono::steady_clock::now();
        auto integ = makeIntegrator(*scene, mp, nullptr);
        double prep = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        rp.spp = spp;
        RenderOutput o = render(*scene, *integ, rp);
        ImageMetrics m = compareImages(o.color, ref.color);
        uint64_t pairs = counterByName(*integ, o.stats.rays, "light_pixel_pairs");
        double nsPair = pairs ? o.stats.seconds * 1e9 / double(pairs) : 0;
        std::printf("%-14s %8zu %12.4f %10.4f %10.2f %12llu %10.1f\n", v.label, n, m.meanRatio, m.relMse,
                    o.stats.seconds + prep, (unsigned long long)pairs, nsPair);
        std::fflush(stdout);
        std::string name = out + "_" + v.label + "_" + tok;
        writeExr(name + ".exr", {{"", {"R", "G", "B"}, &o.color}});
        writePngPreview(name + ".png", o.color);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vslcuts_bench_vsl: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
