#include "scene/camera.h"

namespace vslcuts {

Ray Camera::generateRay(float x, float y, int width, int height) const {
  float tanHalf = std::tan(0.5f * yfov);
  float aspect = float(width) / float(height);
  float cx = (2.0f * x / float(width) - 1.0f) * tanHalf * aspect;
  float cy = (1.0f - 2.0f * y / float(height)) * tanHalf;
  Vec3 d = glm::normalize(Vec3(cameraToWorld * Vec4(cx, cy, -1.0f, 0.0f)));
  return Ray{position(), d, kInf};
}

}  // namespace vslcuts
