// The renderable scene: world-space triangles in one Embree BVH, materials, textures, lights and
// the camera. Built by the glTF loader (or by hand in tests) and immutable while rendering.
#pragma once

#include <embree3/rtcore.h>

#include <memory>
#include <string>
#include <vector>

#include "core/box.h"
#include "material/material.h"
#include "scene/camera.h"
#include "scene/lights.h"
#include "scene/ray.h"

namespace vslcuts {

struct SurfaceInteraction {
  Vec3 p;
  Vec3 ng;        // geometric normal, on the side of the incoming ray
  Frame shading;  // shading frame, n on the same side as ng
  TexCoords uv;   // TEXCOORD_0 and TEXCOORD_1
  float t = 0;
  uint32_t tri = 0;
  int material = 0;
  bool frontFace = true;  // the ray hit the counter-clockwise (emitting) side
};

struct TriangleMesh {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;  // per vertex; empty entries fall back to the face normal
  std::vector<Vec2> uvs;
  std::vector<Vec2> uvs1;      // TEXCOORD_1 (zero where a primitive has none)
  std::vector<Vec4> tangents;  // xyz + handedness; zero when not available
  std::vector<uint32_t> indices;
  std::vector<int> triMaterial;
  std::vector<uint8_t> vertexHasNormal;
};

struct SceneStats {
  size_t triangles = 0, skippedDegenerate = 0, skippedNonFinite = 0;
  size_t emissiveTriangles = 0, punctualLights = 0;
  size_t emissiveBlackDropped = 0;  // emissive-material triangles with a texture black over them
  size_t alphaTriangles = 0;        // MASK or BLEND triangles: the alpha filter's geometry
  // Load phases, seconds: file parse (JSON, buffers), image decoding (parallel), materials and
  // meshes, the light set, the BVH.
  double timeParse = 0, timeImages = 0, timeMeshes = 0, timeLights = 0, timeBvh = 0;
};

// How to light a scene beyond what its file brings: `envColor` > 0 adds a uniform environment
// of that radiance; a scene with no light at all is an error unless `defaultLight`, which lights
// it with a white environment (radiance 1) and a warning, as glTF viewers do.
struct LoadOptions {
  Spectrum envColor{0};
  std::shared_ptr<const EnvironmentMap> envMap;  // replaces envColor when set
  bool defaultLight = false;
  bool allowOutsidePaths = false;                 // external buffers and images may lie outside the scene's folder
  uint64_t maxTexturePixels = uint64_t(1) << 26;  // larger images are refused (header read first)
  LightSamplerKind lightSampler = LightSamplerKind::Auto;  // next-event estimation's light choice
  // Emitting triangles sampled by solid angle where area / distance^2 is at least this (lights.h;
  // infinity: by area); < 0: the default, LightSet::kDefaultSolidAngleMin.
  float solidAngleMin = -1;
};

// Where a shadow ray of length len towards `end` stops: a margin of half end's ray offset short
// of it, absolute (a relative margin skips walls close to the end of long rays).
float segmentEnd(float len, const Vec3& end);

class Scene {
 public:
  Scene();
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  TriangleMesh mesh;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  Camera camera;
  bool hasCamera = false;
  LightSet lights;
  SceneStats stats;
  std::string name;

  // Builds the BVH and the light distribution; call once after the mesh is filled.
  void commit();
  // false: every triangle in one Embree geometry with the alpha filter on all hits (what commit
  // did before the alpha-tested triangles got a geometry of their own; tests compare the two).
  bool separateAlphaGeometry = true;
  const Box3& bounds() const { return bounds_; }

  bool intersect(const Ray& ray, SurfaceInteraction* si) const;
  // True when the segment from o along unit d is blocked before tMax.
  bool occluded(const Vec3& o, const Vec3& d, float tMax) const;
  // Shadow ray between two surface points, offset at both ends.
  bool visible(const Vec3& p0, const Vec3& n0, const Vec3& p1, const Vec3& n1) const;
  // The same between two points each seen from one side: every end is offset along its own
  // normal (n0, n1 point to the side it is seen from), never towards the other end. For virtual
  // lights, whose contribution does not vanish when the other end lies behind a surface (a
  // sphere light next to a wall), an end offset through its surface would see through it.
  bool visibleSided(const Vec3& p0, const Vec3& n0, const Vec3& p1, const Vec3& n1) const;

  SurfaceBsdf bsdf(const SurfaceInteraction& si, Frame* frame) const;
  Vec3 triangleNormal(uint32_t tri) const;  // unit, counter-clockwise side
  float triangleArea(uint32_t tri) const;
  // Point and texture coordinates at barycentrics (b0, b1) of triangle tri.
  Vec3 pointOnTriangle(uint32_t tri, const Vec2& b, TexCoords* uv = nullptr) const;
  // Camera framing the whole scene, for files without a camera.
  void frameCamera();

 private:
  RTCDevice device_ = nullptr;
  RTCScene rtc_ = nullptr;
  Box3 bounds_;
  // Alpha-tested triangles (MASK or BLEND material) live in an Embree geometry of their own,
  // geometry 1 with the alpha filter, so that the filter runs only on their hits; the opaque
  // ones are geometry 0. Each geometry's primitive i is triangle geomTris_[g][i] of the mesh
  // (empty: the identity, when one geometry holds the whole mesh).
  std::vector<uint32_t> geomTris_[2];
  std::vector<float> embreeVertices_;  // shared by both geometries (16 bytes of padding at the end)

 public:
  // The mesh triangle of Embree's primitive `prim` of geometry `geom` (alpha filter, intersect).
  uint32_t meshTriangle(unsigned geom, unsigned prim) const {
    return geomTris_[geom].empty() ? prim : geomTris_[geom][prim];
  }
};

}  // namespace vslcuts
