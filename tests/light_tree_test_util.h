// Random light clusters, exact contributions and shading points shared by the light tree's
// tests: bounds_test.cpp, light_tree_test.cpp, lightcut_test.cpp and group_cut_test.cpp.
#pragma once

#include <algorithm>
#include <vector>

#include "core/rng.h"
#include "core/sampling.h"
#include "manylight/light_tree.h"
#include "manylight/vsl.h"
#include "scene/scene.h"

namespace vslcuts::test {

inline ReflectionBsdf randomBsdf(Rng& rng) {
  float u = rng.uniform();
  float a = 0.02f + 0.6f * rng.uniform(), b = 0.02f + 0.6f * rng.uniform();
  if (u < 0.3f) return ReflectionBsdf::lambert(Spectrum(rng.uniform(), rng.uniform(), rng.uniform()));
  if (u < 0.5f) return ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, a, a, Spectrum(0.04f), 1.0f);
  if (u < 0.65f) return ReflectionBsdf::metalRough(Spectrum(0.5f, 0.4f, 0.3f), 0.0f, a, b, Spectrum(0.04f), 1.0f);
  // A thin wall's transmission as the many-light methods see it: the mirrored half, Fresnel
  // T (1 - F), with F90 = 1 or (KHR_materials_specular 0.5) F90 = 0.5.
  if (u < 0.75f)
    return SurfaceBsdf::gltf(Spectrum(0.9f, 0.7f, 0.5f), 0.0f, a, b, Spectrum(u < 0.7f ? 0.04f : 0.02f),
                             u < 0.7f ? 1.0f : 0.5f, 1.0f)
        .transmissionMirrored();
  return ReflectionBsdf::ward(Spectrum(0.1f), Spectrum(0.6f), a, b);
}

inline Vec3 randomDir(Rng& rng) { return sampleUniformSphere(Vec2(rng.uniform(), rng.uniform())); }

// One of the six axis directions, as the walls, floors and ceilings of real rooms face.
inline Vec3 axisDir(Rng& rng) {
  Vec3 w(0);
  w[std::min(int(3 * rng.uniform()), 2)] = rng.uniform() < 0.5f ? -1.0f : 1.0f;
  return w;
}

inline Vec3 randomUpper(Rng& rng) {
  Vec3 w = sampleCosineHemisphere(Vec2(rng.uniform(), rng.uniform()));
  w.z = std::max(w.z, 0.02f);
  return glm::normalize(w);
}

// A random cluster: lights in a box of size `extent` around `centre`, normals within a cone.
// A room-like cluster has every normal an axis direction or its exact opposite (a floor and a
// ceiling, two opposite walls): the cones' degenerate case.
inline std::vector<VirtualLight> randomCluster(Rng& rng, int n, const Vec3& centre, float extent, float rMin,
                                               float rMax, bool room = false) {
  Vec3 axis = randomDir(rng);
  float spread = rng.uniform() * 2.0f;
  Vec3 roomAxis(0, 0, 1), roomOther(0, 0, 1);
  if (room) roomAxis = axisDir(rng), roomOther = rng.uniform() < 0.5f ? -roomAxis : axisDir(rng);
  std::vector<VirtualLight> ls(n);
  for (VirtualLight& l : ls) {
    l.p = centre + extent * (Vec3(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5f);
    Vec3 nrm = room ? (rng.uniform() < 0.5f ? roomAxis : roomOther) : glm::normalize(axis + spread * randomDir(rng));
    l.frame = Frame::fromNormal(nrm);
    l.ng = nrm;
    l.wIn = randomUpper(rng);
    l.bsdf = randomBsdf(rng);
    l.flux = Spectrum(rng.uniform() + 0.01f, rng.uniform() + 0.01f, rng.uniform() + 0.01f);
    l.radius = rMin + (rMax - rMin) * rng.uniform();
    l.depth = 1;
  }
  return ls;
}

// The exact VSL contribution by dense quadrature of the cone integral (no visibility).
inline Spectrum vslQuadrature(const VirtualLight& l, const Vec3& x, const Frame& fx, const ReflectionBsdf& bx,
                              const Vec3& wo, int n) {
  VslCone cone = vslCone(x, fx.n, l.p, l.radius);
  Frame cf = Frame::fromNormal(cone.axis);
  double thetaMax = cone.inside ? kPi / 2 : std::asin(std::min(1.0, cone.sinMax));
  glm::dvec3 sum(0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double th = (i + 0.5) * thetaMax / n, ph = (j + 0.5) * 2 * kPi / n;
      Vec3 w =
          cf.toWorld(Vec3(float(std::sin(th) * std::cos(ph)), float(std::sin(th) * std::sin(ph)), float(std::cos(th))));
      Vec3 wx = fx.toLocal(w), wl = l.frame.toLocal(-w);
      if (wx.z <= 0 || wl.z <= 0) continue;
      sum += glm::dvec3(bx.eval(wo, wx) * l.bsdf.eval(l.wIn, wl) * (wx.z * wl.z)) * std::sin(th);
    }
  double dOmega = (thetaMax / n) * (2 * kPi / n);
  return l.flux * Spectrum(sum * dOmega / (kPi * double(l.radius) * l.radius));
}

// The lights under a node reference (stored, rebuilt or a light).
inline void collectLights(const LightTree& t, int32_t ref, std::vector<uint32_t>& out) {
  if (LightTree::isLeaf(ref)) {
    out.push_back(t.lightOf(ref));
    return;
  }
  LightTreeNode n = t.nodeFor(ref);
  collectLights(t, n.child[0], out);
  collectLights(t, n.child[1], out);
}

// Every node reference of a tree: its stored and rebuilt inner nodes and its lights (whose
// bounds as a node of their own the group cut uses against sets of receivers).
inline std::vector<int32_t> allRefs(const LightTree& t) { return t.allRefs(); }

// Shading points of random camera rays through a 64x64 image that have a non-delta lobe facing
// the camera: at most `count` of `tries` rays.
struct TestPoint {
  SurfaceInteraction si;
  Frame frame;
  ReflectionBsdf bsdf;
  Vec3 wo;
};
inline std::vector<TestPoint> randomShadingPoints(const Scene& scene, Rng& rng, int tries, int count) {
  std::vector<TestPoint> out;
  for (int k = 0; k < tries && int(out.size()) < count; ++k) {
    Ray r = scene.camera.generateRay(64 * rng.uniform(), 64 * rng.uniform(), 64, 64);
    TestPoint sp;
    if (!scene.intersect(r, &sp.si)) continue;
    sp.bsdf = scene.bsdf(sp.si, &sp.frame).reflection();
    sp.wo = sp.frame.toLocal(-r.d);
    if (sp.wo.z > 0 && sp.bsdf.hasNonDelta()) out.push_back(sp);
  }
  return out;
}

// A bound holds for an exact contribution up to rounding (0.1% and 1e-12).
inline bool holds(float bound, double exact) { return double(bound) * (1 + 1e-3) + 1e-12 >= exact; }

}  // namespace vslcuts::test
