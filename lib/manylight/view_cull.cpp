#include "manylight/view_cull.h"

#include <algorithm>

namespace vslcuts {

Box3 visibleBounds(const Scene& scene, float aspect, int grid, float margin) {
  Box3 box;
  int w = std::max(1, int(std::lround(grid * std::max(aspect, 1.0f))));
  int h = std::max(1, int(std::lround(grid / std::min(aspect, 1.0f))));
  for (int y = 0; y <= h; ++y)
    for (int x = 0; x <= w; ++x) {  // pixel corners, so the image border is sampled too
      Ray ray = scene.camera.generateRay(float(x), float(y), w, h);
      for (int bounce = 0; bounce < 8; ++bounce) {
        SurfaceInteraction si;
        if (!scene.intersect(ray, &si)) break;
        box.extend(si.p);
        Frame f;
        Bsdf b = scene.bsdf(si, &f);
        if (!b.hasDeltaLobe()) break;
        Vec3 wo = f.toLocal(-ray.d);
        Vec3 wi = f.toWorld(Vec3(-wo.x, -wo.y, wo.z));
        ray = Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf};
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
