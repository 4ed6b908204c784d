// Pinhole camera with glTF conventions: looks down -Z of its node, +Y up, vertical field of view,
// pixel (0, 0) at the top-left of the image.
#pragma once

#include "core/math.h"
#include "scene/ray.h"

namespace vslcuts {

struct Camera {
  Mat4 cameraToWorld{1.0f};
  float yfov = 0.8f;         // radians
  float aspectRatio = 0.0f;  // glTF's; 0 when the file gives none

  // Ray through film position (x, y) in pixels (continuous) of a width x height image. The
  // image's own aspect ratio is used with the vertical field of view held fixed.
  Ray generateRay(float x, float y, int width, int height) const;
  Vec3 position() const { return Vec3(cameraToWorld[3]); }
  Vec3 forward() const { return glm::normalize(Vec3(cameraToWorld * Vec4(0, 0, -1, 0))); }
};

}  // namespace vslcuts
