// Ray throughput of the path tracer against Embree's raw rates on the same scene, in one run.
//
//   vslcuts_bench_rays [SCENE] [--threads T] [--size S] [--spp N]
//
// Raw rates: rtcIntersect1 for camera rays of the scene's camera and rtcOccluded1 for shadow
// rays between random surface points (area-uniform), both through Scene's thin wrappers.
// Path tracer: a full render; its rays per second over all ray kinds, and paths per second.
// Ratios (path tracer / raw) are the figures to quote; absolute numbers depend on the machine.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "bench_util.h"
#include "core/rng.h"
#include "integrator/path_tracer.h"
#include "integrator/render.h"
#include "scene/builtin.h"

using namespace vslcuts;

namespace {

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::string sceneArg = "builtin:glossy_room";
  int threads = 0, size = 256, spp = 16;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--size") && i + 1 < argc)
      size = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--spp") && i + 1 < argc)
      spp = std::atoi(argv[++i]);
    else
      sceneArg = argv[i];
  }
  try {
    Log log;
    log.quiet = true;
    auto scene = loadSceneArg(sceneArg, log);
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    int nthreads = arena.max_concurrency();

    // Raw camera rays (closest hit).
    const size_t nCam = size_t(size) * size * 16;
    auto t0 = std::chrono::steady_clock::now();
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, nCam, 4096), [&](const tbb::blocked_range<size_t>& br) {
        for (size_t i = br.begin(); i < br.end(); ++i) {
          Rng rng = Rng::forKey(1, i);
          SurfaceInteraction si;
          Ray r = scene->camera.generateRay(rng.uniform() * size, rng.uniform() * size, size, size);
          scene->intersect(r, &si);
        }
      });
    });
    double camRate = nCam / seconds(t0);

    // Raw shadow rays between random surface points.
    SurfaceSampler surface(*scene);
    const size_t nShadow = 4000000;
    t0 = std::chrono::steady_clock::now();
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, nShadow, 4096), [&](const tbb::blocked_range<size_t>& br) {
        for (size_t i = br.begin(); i < br.end(); ++i) {
          Rng rng = Rng::forKey(2, i);
          Vec3 n0, n1;
          Vec3 p0 = surface.sample(rng, &n0);
          Vec3 p1 = surface.sample(rng, &n1);
          scene->visible(p0, n0, p1, n1);
        }
      });
    });
    double shadowRate = nShadow / seconds(t0);

    // The path tracer.
    RenderParams rp;
    rp.width = rp.height = size;
    rp.spp = spp;
    rp.threads = threads;
    rp.quiet = true;
    RenderOutput out = render(*scene, PathTracer(PathParams{}), rp);
    const RayCounters& rc = out.stats.rays;
    double total = double(rc.cameraRays + rc.bounceRays + rc.shadowRays);
    double ptRate = total / out.stats.seconds;
    double pathRate = double(out.stats.samples) / out.stats.seconds;

    std::printf("scene %s, %zu triangles, %d threads, %dx%d at %d spp\n", scene->name.c_str(), scene->stats.triangles,
                nthreads, size, size, spp);
    std::printf("%-34s %12s %10s\n", "measure", "Mrays/s", "ratio");
    std::printf("%-34s %12.2f %10s\n", "embree rtcIntersect1 (camera)", camRate * 1e-6, "1.00");
    std::printf("%-34s %12.2f %10.2f\n", "embree rtcOccluded1 (surface pairs)", shadowRate * 1e-6,
                shadowRate / camRate);
    std::printf("%-34s %12.2f %10.2f\n", "path tracer, all rays", ptRate * 1e-6, ptRate / shadowRate);
    std::printf("%-34s %12.2f\n", "path tracer, paths (M/s)", pathRate * 1e-6);
    std::printf(
        "rays per path %.2f (camera %.2f, bounce %.2f, shadow %.2f); ratio column of the "
        "path tracer is against rtcOccluded1\n",
        total / out.stats.samples, double(rc.cameraRays) / out.stats.samples, double(rc.bounceRays) / out.stats.samples,
        double(rc.shadowRays) / out.stats.samples);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vslcuts_bench_rays: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
