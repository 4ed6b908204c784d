// Renders the built-in Cornell box with the path tracer through the installed library, and
// prints its mean luminance: what a C++ user of find_package(vslcuts) writes first.
#include <cstdio>

#include "core/log.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "scene/builtin.h"

int main() {
  using namespace vslcuts;
  Log log;
  log.quiet = true;
  auto scene = loadSceneArg("builtin:cornell_box", log);
  MethodParams mp;
  mp.method = "pt";
  auto integrator = makeIntegrator(*scene, mp, nullptr);
  RenderParams rp;
  rp.width = rp.height = 8;
  rp.spp = 4;
  rp.quiet = true;
  RenderOutput out = render(*scene, *integrator, rp);
  const double mean = out.color.meanLuminance();
  std::printf("mean luminance %.6f\n", mean);
  return mean > 0 ? 0 : 1;
}
