#include "scene/scene.h"

#include <chrono>
#include <cstdio>
#include <cstring>

#include "core/error.h"
#include "core/rng.h"

namespace vslcuts {

namespace {
void embreeError(void*, RTCError code, const char* str) {
  std::fprintf(stderr, "Embree error %d: %s\n", int(code), str ? str : "");
}
}  // namespace

Scene::Scene() {
  device_ = rtcNewDevice("threads=0");
  if (!device_) throw Error("Embree: cannot create a device");
  rtcSetDeviceErrorFunction(device_, embreeError, nullptr);
}

Scene::~Scene() {
  if (rtc_) rtcReleaseScene(rtc_);
  if (device_) rtcReleaseDevice(device_);
}

// In double: the squared length of a cross product of float edges overflows float for
// coordinates beyond ~1e9 (an infinite area made a light of infinite power; found by fuzz_gltf).
Vec3 Scene::triangleNormal(uint32_t tri) const {
  const uint32_t* idx = &mesh.indices[3 * size_t(tri)];
  glm::dvec3 a(mesh.positions[idx[0]]);
  glm::dvec3 n = glm::cross(glm::dvec3(mesh.positions[idx[1]]) - a, glm::dvec3(mesh.positions[idx[2]]) - a);
  double l = glm::length(n);
  return l > 0 ? Vec3(n / l) : Vec3(0, 0, 1);
}

float Scene::triangleArea(uint32_t tri) const {
  const uint32_t* idx = &mesh.indices[3 * size_t(tri)];
  glm::dvec3 a(mesh.positions[idx[0]]);
  return float(0.5 *
               glm::length(glm::cross(glm::dvec3(mesh.positions[idx[1]]) - a, glm::dvec3(mesh.positions[idx[2]]) - a)));
}

Vec3 Scene::pointOnTriangle(uint32_t tri, const Vec2& b, TexCoords* uv) const {
  const uint32_t* idx = &mesh.indices[3 * size_t(tri)];
  float b2 = 1 - b.x - b.y;
  if (uv) {
    uv->set[0] = b.x * mesh.uvs[idx[0]] + b.y * mesh.uvs[idx[1]] + b2 * mesh.uvs[idx[2]];
    uv->set[1] = b.x * mesh.uvs1[idx[0]] + b.y * mesh.uvs1[idx[1]] + b2 * mesh.uvs1[idx[2]];
  }
  return b.x * mesh.positions[idx[0]] + b.y * mesh.positions[idx[1]] + b2 * mesh.positions[idx[2]];
}

namespace {

// Embree filter for alpha-tested triangles (intersection and occlusion alike): a MASK hit below
// the cutoff is rejected; a BLEND hit is kept with probability alpha, decided by a hash of the
// triangle, the hit's barycentrics and the ray direction (deterministic for a given ray, so
// images stay independent of threads; different rays through one point decide independently).
void alphaFilter(const RTCFilterFunctionNArguments* args) {
  const Scene* scene = static_cast<const Scene*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    uint32_t tri = scene->meshTriangle(RTCHitN_geomID(args->hit, args->N, i), RTCHitN_primID(args->hit, args->N, i));
    const Material& m = scene->materials[scene->mesh.triMaterial[tri]];
    if (m.alphaMode == Material::Alpha::Opaque) continue;
    float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
    TexCoords uv;
    scene->pointOnTriangle(tri, Vec2(1 - u - v, u), &uv);  // Embree: p = (1-u-v) p0 + u p1 + v p2
    float alpha = evalAlpha(m, scene->textures, uv);
    bool keep;
    if (m.alphaMode == Material::Alpha::Mask) {
      keep = alpha >= m.alphaCutoff;
    } else {
      auto bits = [](float f) {
        uint32_t b;
        std::memcpy(&b, &f, 4);
        return uint64_t(b);
      };
      uint64_t h = hashCombine(
          hashCombine(tri, bits(u) << 32 | bits(v)),
          hashCombine(bits(RTCRayN_dir_x(args->ray, args->N, i)) << 32 | bits(RTCRayN_dir_y(args->ray, args->N, i)),
                      bits(RTCRayN_dir_z(args->ray, args->N, i))));
      keep = double(h >> 11) * 0x1p-53 < double(alpha);
    }
    if (!keep) args->valid[i] = 0;
  }
}

}  // namespace

void Scene::commit() {
  size_t nv = mesh.positions.size(), nt = mesh.indices.size() / 3;
  if (mesh.uvs.size() != nv) mesh.uvs.resize(nv, Vec2(0));
  if (mesh.uvs1.size() != nv) mesh.uvs1.resize(nv, Vec2(0));
  if (mesh.normals.size() != nv) mesh.normals.resize(nv, Vec3(0));
  if (mesh.vertexHasNormal.size() != nv) mesh.vertexHasNormal.resize(nv, 0);
  if (mesh.tangents.size() != nv) mesh.tangents.resize(nv, Vec4(0));
  if (materials.empty()) materials.push_back(Material{});
  bounds_ = Box3{};
  // Bounds over referenced vertices only: a stray (e.g. non-finite) vertex of a skipped
  // triangle must not move the default camera or the directional lights.
  for (uint32_t i : mesh.indices) bounds_.extend(mesh.positions[i]);
  stats.triangles = nt;

  auto t0 = std::chrono::steady_clock::now();
  if (rtc_) rtcReleaseScene(rtc_);
  rtc_ = rtcNewScene(device_);
  rtcSetSceneBuildQuality(rtc_, RTC_BUILD_QUALITY_HIGH);
  geomTris_[0].clear(), geomTris_[1].clear();
  embreeVertices_.clear();
  if (nt > 0) {
    // Split the triangles only when some are alpha-tested; otherwise one geometry as it comes.
    std::vector<uint32_t> alphaTris;
    for (size_t t = 0; t < nt; ++t)
      if (materials[size_t(mesh.triMaterial[t])].alphaMode != Material::Alpha::Opaque) alphaTris.push_back(uint32_t(t));
    stats.alphaTriangles = alphaTris.size();
    if (!alphaTris.empty() && alphaTris.size() < nt && separateAlphaGeometry) {
      size_t k = 0;
      for (size_t t = 0; t < nt; ++t)
        if (k < alphaTris.size() && alphaTris[k] == t)
          ++k;
        else
          geomTris_[0].push_back(uint32_t(t));
      geomTris_[1] = std::move(alphaTris);
    }  // (every triangle alpha-tested: one geometry, the identity, with the filter)
    const bool split = !geomTris_[1].empty();
    const bool filterAll = !split && stats.alphaTriangles > 0;  // one geometry, filtered
    // One vertex buffer for both; Embree reads vertex buffers 16 bytes at a time, hence the pad.
    embreeVertices_.resize(3 * nv + 4);
    for (size_t i = 0; i < nv; ++i) {
      embreeVertices_[3 * i + 0] = mesh.positions[i].x;
      embreeVertices_[3 * i + 1] = mesh.positions[i].y;
      embreeVertices_[3 * i + 2] = mesh.positions[i].z;
    }
    for (unsigned g = 0; g < (split ? 2u : 1u); ++g) {
      const size_t n = split ? geomTris_[g].size() : nt;
      RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
      rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, embreeVertices_.data(), 0,
                                 3 * sizeof(float), nv);
      auto* ix = static_cast<uint32_t*>(
          rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), n));
      if (!ix) throw Error("Embree: out of memory for " + std::to_string(nt) + " triangles");
      if (!split) {
        std::copy(mesh.indices.begin(), mesh.indices.end(), ix);
      } else {
        for (size_t i = 0; i < n; ++i) std::copy_n(&mesh.indices[3 * size_t(geomTris_[g][i])], 3, ix + 3 * i);
      }
      if ((split && g == 1) || filterAll) {
        rtcSetGeometryUserData(geom, this);
        rtcSetGeometryIntersectFilterFunction(geom, alphaFilter);
        rtcSetGeometryOccludedFilterFunction(geom, alphaFilter);
      }
      rtcCommitGeometry(geom);
      if (rtcAttachGeometry(rtc_, geom) != g) throw Error("Embree: unexpected geometry id");
      rtcReleaseGeometry(geom);
    }
  }
  rtcCommitScene(rtc_);
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) throw Error("Embree: scene build failed");
  auto t1 = std::chrono::steady_clock::now();
  if (!hasCamera) frameCamera();  // before the lights: the light sampler's pilot looks through it
  lights.build(*this);
  stats.timeBvh = std::chrono::duration<double>(t1 - t0).count();
  stats.timeLights = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  stats.emissiveTriangles = lights.emissiveTris.size();
  stats.emissiveBlackDropped = lights.droppedBlack;
  stats.punctualLights = lights.punctual.size();
}

bool Scene::intersect(const Ray& ray, SurfaceInteraction* si) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = ray.o.x;
  rh.ray.org_y = ray.o.y;
  rh.ray.org_z = ray.o.z;
  rh.ray.dir_x = ray.d.x;
  rh.ray.dir_y = ray.d.y;
  rh.ray.dir_z = ray.d.z;
  rh.ray.tnear = 0;
  rh.ray.tfar = ray.tMax;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.ray.time = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;

  uint32_t tri = meshTriangle(rh.hit.geomID, rh.hit.primID);
  const uint32_t* idx = &mesh.indices[3 * size_t(tri)];
  float u = rh.hit.u, v = rh.hit.v, w = 1 - u - v;  // Embree: p = w*p0 + u*p1 + v*p2
  si->t = rh.ray.tfar;
  si->p = w * mesh.positions[idx[0]] + u * mesh.positions[idx[1]] + v * mesh.positions[idx[2]];
  si->tri = tri;
  si->material = mesh.triMaterial[tri];
  si->uv.set[0] = w * mesh.uvs[idx[0]] + u * mesh.uvs[idx[1]] + v * mesh.uvs[idx[2]];
  si->uv.set[1] = w * mesh.uvs1[idx[0]] + u * mesh.uvs1[idx[1]] + v * mesh.uvs1[idx[2]];
  Vec3 ng = triangleNormal(tri);
  si->frontFace = glm::dot(ng, ray.d) < 0;
  if (!si->frontFace) ng = -ng;
  si->ng = ng;

  Vec3 ns = ng;
  if (mesh.vertexHasNormal[idx[0]] && mesh.vertexHasNormal[idx[1]] && mesh.vertexHasNormal[idx[2]]) {
    Vec3 n = w * mesh.normals[idx[0]] + u * mesh.normals[idx[1]] + v * mesh.normals[idx[2]];
    float l = glm::length(n);
    if (l > 0) {
      ns = n / l;
      if (glm::dot(ns, ng) < 0) ns = -ns;
    }
  }
  Vec4 t4 = w * mesh.tangents[idx[0]] + u * mesh.tangents[idx[1]] + v * mesh.tangents[idx[2]];
  Frame f = Frame::fromNormalTangent(ns, Vec3(t4));
  // Keep the bitangent's handedness from glTF's tangent.w for normal mapping.
  if (t4.w < 0) f.b = -f.b;
  si->shading = f;
  return true;
}

bool Scene::occluded(const Vec3& o, const Vec3& d, float tMax) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  r.org_x = o.x;
  r.org_y = o.y;
  r.org_z = o.z;
  r.dir_x = d.x;
  r.dir_y = d.y;
  r.dir_z = d.z;
  r.tnear = 0;
  r.tfar = tMax;
  r.mask = 0xFFFFFFFFu;
  r.flags = 0;
  r.time = 0;
  rtcOccluded1(rtc_, &ctx, &r);
  return r.tfar == -kInf;
}

float segmentEnd(float len, const Vec3& end) {
  // The end point is already off its surface (or a point in space): stop a small absolute margin
  // short of it. A relative margin (len x 1e-4) let a long ray stop short of a wall that lies
  // closer than that to the end, e.g. a light in the corner of a closed box (tests/leak_test.cpp).
  return std::max(0.0f, len - 0.5f * rayEpsilon(end));
}

bool Scene::visible(const Vec3& p0, const Vec3& n0, const Vec3& p1, const Vec3& n1) const {
  Vec3 d = p1 - p0;
  Vec3 o0 = offsetRayOrigin(p0, n0, d);
  Vec3 o1 = glm::dot(n1, n1) > 0 ? offsetRayOrigin(p1, n1, -d) : p1;
  Vec3 dd = o1 - o0;
  float len = glm::length(dd);
  if (!(len > 0)) return true;
  return !occluded(o0, dd / len, segmentEnd(len, p1));
}

bool Scene::visibleSided(const Vec3& p0, const Vec3& n0, const Vec3& p1, const Vec3& n1) const {
  Vec3 o0 = p0 + rayEpsilon(p0) * n0, o1 = p1 + rayEpsilon(p1) * n1;
  Vec3 dd = o1 - o0;
  float len = glm::length(dd);
  if (!(len > 0)) return true;
  return !occluded(o0, dd / len, segmentEnd(len, p1));
}

SurfaceBsdf Scene::bsdf(const SurfaceInteraction& si, Frame* frame) const {
  const Material& m = materials[si.material];
  float rot = 0;
  SurfaceBsdf b = evalMaterial(m, textures, si.uv, &rot);
  Frame f = si.shading;
  if (m.normalTex.valid()) {
    Vec4 t = textures[m.normalTex.index].sample(m.normalTex.uv(si.uv));
    Vec3 nt(m.normalScale * (2 * t.x - 1), m.normalScale * (2 * t.y - 1), 2 * t.z - 1);
    Vec3 n = glm::normalize(f.toWorld(nt));
    // A normal map may not turn the shading normal below the surface.
    if (std::isfinite(n.x) && glm::dot(n, si.ng) > 1e-3f) f = Frame::fromNormalTangent(n, f.t);
  }
  if (rot != 0) {
    float c = std::cos(rot), s = std::sin(rot);
    f = Frame::fromNormalTangent(f.n, c * f.t + s * f.b);
  }
  *frame = f;
  return b;
}

void Scene::frameCamera() {
  Vec3 c = bounds_.valid() ? bounds_.centre() : Vec3(0);
  float r = bounds_.valid() ? std::max(0.5f * bounds_.diagonal(), 1e-3f) : 1.0f;
  camera.yfov = glm::radians(45.0f);
  float dist = r / std::sin(0.5f * camera.yfov);
  camera.cameraToWorld = Mat4(1.0f);
  camera.cameraToWorld[3] = Vec4(c + Vec3(0, 0, dist), 1.0f);  // looks down -Z at the centre
}

}  // namespace vslcuts
