// Light must not leak through walls. The only emitter sits in a closed box of zero-thickness
// walls floating over a floor, and the camera sees the box and the floor from outside: every
// method must give a black image (the path tracer does so exactly). Opening the box's front lets
// the light out: the same methods then give a lit image, against which the sealed one is
// measured; the sealed one must be exactly black. The same with the box standing on the floor
// and a point light in it.
#include <gtest/gtest.h>

#include "integrator/methods.h"
#include "integrator/render.h"
#include "scene/scene.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

void quad(Scene& s, Vec3 a, Vec3 b, Vec3 c, Vec3 d, int material) {
  uint32_t base = uint32_t(s.mesh.positions.size());
  s.mesh.positions.insert(s.mesh.positions.end(), {a, b, c, d});
  s.mesh.indices.insert(s.mesh.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  s.mesh.triMaterial.push_back(material);
  s.mesh.triMaterial.push_back(material);
}

// Floor y = 0 (10 x 10 m); box [-0.5, 0.5] x [0.2, 1.2] x [-0.5, 0.5] with walls facing in; a
// 0.3 x 0.3 m emitter under the box's top facing down; the front wall (towards the camera) is
// left out when `open`.
std::unique_ptr<Scene> boxScene(bool open, bool onFloor = false, bool pointLight = false) {
  auto s = std::make_unique<Scene>();
  Material grey;
  grey.baseColor = Spectrum(0.6f);
  Material lamp;
  lamp.emission = Spectrum(20);
  s->materials = {grey, lamp};
  quad(*s, Vec3(-5, 0, -5), Vec3(-5, 0, 5), Vec3(5, 0, 5), Vec3(5, 0, -5), 0);
  const float x0 = -0.5f, x1 = 0.5f, y0 = onFloor ? 0.0f : 0.2f, y1 = y0 + 1.0f, z0 = -0.5f, z1 = 0.5f;
  quad(*s, Vec3(x0, y0, z0), Vec3(x0, y0, z1), Vec3(x1, y0, z1), Vec3(x1, y0, z0), 0);             // bottom, +y
  quad(*s, Vec3(x0, y1, z0), Vec3(x1, y1, z0), Vec3(x1, y1, z1), Vec3(x0, y1, z1), 0);             // top, -y
  quad(*s, Vec3(x0, y0, z0), Vec3(x1, y0, z0), Vec3(x1, y1, z0), Vec3(x0, y1, z0), 0);             // back, +z
  if (!open) quad(*s, Vec3(x1, y0, z1), Vec3(x0, y0, z1), Vec3(x0, y1, z1), Vec3(x1, y1, z1), 0);  // front, -z
  quad(*s, Vec3(x0, y0, z1), Vec3(x0, y0, z0), Vec3(x0, y1, z0), Vec3(x0, y1, z1), 0);             // left, +x
  quad(*s, Vec3(x1, y0, z0), Vec3(x1, y0, z1), Vec3(x1, y1, z1), Vec3(x1, y1, z0), 0);             // right, -x
  const float h = 0.15f, y = y1 - 0.02f;
  if (pointLight) {
    PunctualLight l;
    l.position = Vec3(0.1f, y0 + 0.5f, -0.1f);
    l.intensity = Spectrum(10);
    s->lights.punctual.push_back(l);
  } else {
    quad(*s, Vec3(-h, y, -h), Vec3(h, y, -h), Vec3(h, y, h), Vec3(-h, y, h), 1);  // faces -y
  }
  s->commit();
  // Camera at (0, 2.5, 4) looking at (0, 0.4, 0).
  Vec3 eye(0, 2.5f, 4), fwd = glm::normalize(Vec3(0, 0.4f, 0) - eye);
  Vec3 right = glm::normalize(glm::cross(fwd, Vec3(0, 1, 0))), up = glm::cross(right, fwd);
  s->camera.yfov = glm::radians(50.0f);
  s->camera.cameraToWorld = Mat4(Vec4(right, 0), Vec4(up, 0), Vec4(-fwd, 0), Vec4(eye, 1));
  return s;
}

double meanLuminance(const Scene& scene, const std::string& method, size_t* nonFinite) {
  MethodParams mp;
  mp.method = method;
  // Smaller under the sanitizers (86 s a test there at the release size): darkness is exact
  // at any size, and the open box stays well above 0.005.
  mp.trace.count = test::kSanitized ? 1000 : 3000;
  mp.trace.seed = 5;
  auto integ = makeIntegrator(scene, mp, nullptr);
  RenderParams rp;
  rp.width = rp.height = test::kSanitized ? 16 : 32;
  rp.spp = 2;
  rp.seed = 3;
  rp.quiet = true;
  RenderOutput out = render(scene, *integ, rp);
  *nonFinite = out.stats.nonFinite;
  return out.color.meanLuminance();
}

TEST(Leak, SealedBoxIsBlackWithEveryMethod) {
  auto sealed = boxScene(false), open = boxScene(true);
  for (const MethodInfo& info : methods()) {
    const std::string m = info.name;
    size_t bad = 0;
    double lit = meanLuminance(*open, m, &bad);
    EXPECT_EQ(bad, 0u) << m;
    double dark = meanLuminance(*sealed, m, &bad);
    EXPECT_EQ(bad, 0u) << m;
    EXPECT_GT(lit, 0.005) << m;  // the open box lets light out (about 0.009)
    EXPECT_EQ(dark, 0.0) << m << ": sealed " << dark << " against open " << lit;
  }
}

// The box standing on the floor (its bottom face on the floor's plane) with a point light in
// it: no light may reach the floor outside, exactly (the path tracer gives exactly 0 there).
TEST(Leak, BoxOnTheFloorIsExactlyDark) {
  auto sealed = boxScene(false, true, true), open = boxScene(true, true, true);
  for (const MethodInfo& info : methods()) {
    const std::string m = info.name;
    size_t bad = 0;
    double lit = meanLuminance(*open, m, &bad);
    EXPECT_GT(lit, 0.005) << m;  // the open box lets light out (about 0.009)
    double dark = meanLuminance(*sealed, m, &bad);
    EXPECT_EQ(bad, 0u) << m;
    EXPECT_EQ(dark, 0.0) << m << ": sealed " << dark << " against open " << lit;
  }
}

}  // namespace
