#include "manylight/view_cull.h"

#include <algorithm>

namespace vslcuts {

Box3 visibleBounds(const Scene& scene, float aspect, int grid, float margin) {
  Box3 box;
  int w = std::max(1, int(std::lround(grid * std::max(aspect, 1.0f))));
  int h = std::max(1, int(std::lround(grid / std::min(aspect, 1.0f))));
  for (int y = 0; y <= h; ++y)
    for (int x = 0; x <= w; ++x) {  // pixel corners, so the image border is sampled too
      // Through delta bounces: the mirror, and straight through a thin transmitting wall (both
      // followed, up to 8 bounces a path and 64 segments a pixel corner).
      std::vector<std::pair<Ray, int>> todo{{scene.camera.generateRay(float(x), float(y), w, h), 0}};
      for (int segments = 0; !todo.empty() && segments < 64; ++segments) {
        auto [ray, bounce] = todo.back();
        todo.pop_back();
        SurfaceInteraction si;
        if (!scene.intersect(ray, &si)) continue;
        box.extend(si.p);
        Frame f;
        SurfaceBsdf b = scene.bsdf(si, &f);
        if (!b.hasDeltaLobe() || bounce + 1 >= 8) continue;
        Vec3 wo = f.toLocal(-ray.d);
        if (!b.hasTransmission() || !isBlack(b.deltaReflectance(wo.z))) {
          Vec3 wi = f.toWorld(Vec3(-wo.x, -wo.y, wo.z));
          todo.push_back({Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf}, bounce + 1});
        }
        if (b.hasTransmission() && b.r.alphaX == 0)
          todo.push_back({Ray{offsetRayOrigin(si.p, si.ng, ray.d), ray.d, kInf}, bounce + 1});
      }
    }
  if (!box.valid()) return box;
  return box.grown(margin * scene.bounds().diagonal());
}

size_t cullOutsideView(std::vector<VirtualLight>& lights, const Box3& v) {
  if (!v.valid()) return 0;
  size_t before = lights.size();
  lights.erase(std::remove_if(lights.begin(), lights.end(),
                              [&](const VirtualLight& l) {
                                // A point light shines every way, a spot beyond its hemisphere past 90 degrees.
                                if (l.emitter == EmitterKind::Point || (l.emitter == EmitterKind::Spot && l.wIn.y < 0))
                                  return false;
                                // max of the linear function n.(c - y) over the box: at a corner.
                                float best = -kInf;
                                for (int i = 0; i < 8; ++i) {
                                  Vec3 c((i & 1) ? v.hi.x : v.lo.x, (i & 2) ? v.hi.y : v.lo.y,
                                         (i & 4) ? v.hi.z : v.lo.z);
                                  best = std::max(best, glm::dot(l.frame.n, c - l.p));
                                }
                                return best <= -l.radius;
                              }),
               lights.end());
  return before - lights.size();
}

}  // namespace vslcuts
