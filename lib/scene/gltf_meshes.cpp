// glTF meshes: each triangle primitive's attributes, indices and material into the scene's mesh.
#include <cstdint>

#include "scene/gltf_loader_internal.h"

namespace vslcuts::gltf {

namespace {

// The primitive's vertices, transformed by xf, appended to `out` (normals and tangents
// normalised; those of zero or non-finite length are zero and the normal marked missing).
void appendVertices(TriangleMesh& out, const PrimitiveAttributes& at, const glm::dmat4& xf) {
  glm::dmat3 nxf = glm::transpose(glm::inverse(glm::dmat3(xf)));
  const std::vector<double>&pos = at.pos, &nrm = at.nrm, &uv = at.uv, &uv1 = at.uv1, &tan = at.tan;
  for (size_t v = 0; v < at.vertices; ++v) {
    glm::dvec4 p = xf * glm::dvec4(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2], 1.0);
    out.positions.push_back(Vec3(p));
    bool hasN = false;
    Vec3 n(0);
    if (!nrm.empty()) {
      glm::dvec3 nn = nxf * glm::dvec3(nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]);
      double l = glm::length(nn);
      if (l > 0 && std::isfinite(l)) {
        n = Vec3(nn / l);
        hasN = true;
      }
    }
    out.normals.push_back(n);
    out.vertexHasNormal.push_back(hasN);
    out.uvs.push_back(uv.empty() ? Vec2(0) : Vec2(uv[2 * v], uv[2 * v + 1]));
    out.uvs1.push_back(uv1.empty() ? Vec2(0) : Vec2(uv1[2 * v], uv1[2 * v + 1]));
    Vec4 t(0);
    if (!tan.empty()) {
      glm::dvec3 tt = glm::dmat3(xf) * glm::dvec3(tan[4 * v], tan[4 * v + 1], tan[4 * v + 2]);
      double l = glm::length(tt);
      if (l > 0 && std::isfinite(l)) t = Vec4(Vec3(tt / l), tan[4 * v + 3] < 0 ? -1.0f : 1.0f);
    }
    out.tangents.push_back(t);
  }
}

// The triangles of `idx` (vertices from `base`; wound the other way when `flip`) appended to
// `out`, those with NaN/Inf or degenerate vertices skipped and counted in `stats`. With
// `tangents`, each kept triangle adds its +u tangent to its vertices' (normalizeTangents).
void appendTriangles(TriangleMesh& out, SceneStats& stats, const std::vector<uint32_t>& idx, uint32_t base,
                     int material, bool flip, bool tangents) {
  for (size_t t = 0; t + 2 < idx.size(); t += 3) {
    uint32_t a = idx[t], b = idx[t + 1], c = idx[t + 2];
    if (flip) std::swap(b, c);
    const Vec3 &pa = out.positions[base + a], &pb = out.positions[base + b], &pc = out.positions[base + c];
    if (!isFinite(pa) || !isFinite(pb) || !isFinite(pc)) {
      ++stats.skippedNonFinite;
      continue;
    }
    Vec3 e1 = pb - pa, e2 = pc - pa;
    Vec3 cr = glm::cross(e1, e2);
    float area2 = glm::length(cr);
    // Degenerate: zero area relative to its edge lengths (collinear or repeated vertices).
    if (!(area2 > 1e-12f * std::max(glm::dot(e1, e1), glm::dot(e2, e2)))) {
      ++stats.skippedDegenerate;
      continue;
    }
    out.indices.insert(out.indices.end(), {base + a, base + b, base + c});
    out.triMaterial.push_back(material);
    if (tangents) {
      // Tangent along +u from the triangle's uv parameterisation, accumulated per vertex.
      Vec2 du1 = out.uvs[base + b] - out.uvs[base + a], du2 = out.uvs[base + c] - out.uvs[base + a];
      float det = du1.x * du2.y - du2.x * du1.y;
      if (std::abs(det) > 1e-20f) {
        Vec3 tg = (e1 * du2.y - e2 * du1.y) / det;
        float sign = glm::dot(glm::cross(cr, tg), (e2 * du1.x - e1 * du2.x) / det) < 0 ? -1.f : 1.f;
        for (uint32_t k : {a, b, c}) {
          Vec4& T = out.tangents[base + k];
          T = Vec4(Vec3(T) + tg, sign);
        }
      }
    }
  }
}

// The accumulated tangents of vertices [base, base + n) normalised (zero where they cancel).
void normalizeTangents(TriangleMesh& out, uint32_t base, size_t n) {
  for (size_t v = 0; v < n; ++v) {
    Vec4& T = out.tangents[base + v];
    float l = glm::length(Vec3(T));
    T = l > 0 ? Vec4(Vec3(T) / l, T.w) : Vec4(0);
  }
}

// Drops the vertices of [base, base + n) that no triangle from index `firstIndex` on uses
// (those of skipped NaN/Inf or degenerate triangles) so that they cannot reach the scene
// bounds, the default camera framing or Embree.
void dropUnusedVertices(TriangleMesh& out, uint32_t base, size_t n, size_t firstIndex) {
  std::vector<uint32_t> remap(n, UINT32_MAX);
  for (size_t i = firstIndex; i < out.indices.size(); ++i) remap[out.indices[i] - base] = 0;
  uint32_t next = base;
  for (size_t v = 0; v < n; ++v) {
    if (remap[v] == UINT32_MAX) continue;
    remap[v] = next;
    out.positions[next] = out.positions[base + v];
    out.normals[next] = out.normals[base + v];
    out.vertexHasNormal[next] = out.vertexHasNormal[base + v];
    out.uvs[next] = out.uvs[base + v];
    out.uvs1[next] = out.uvs1[base + v];
    out.tangents[next] = out.tangents[base + v];
    ++next;
  }
  out.positions.resize(next);
  out.normals.resize(next);
  out.vertexHasNormal.resize(next);
  out.uvs.resize(next);
  out.uvs1.resize(next);
  out.tangents.resize(next);
  for (size_t i = firstIndex; i < out.indices.size(); ++i) out.indices[i] = remap[out.indices[i] - base];
}

}  // namespace

PrimitiveAttributes Loader::readAttributes(const tg::Primitive& prim, const std::string& label) const {
  auto attr = [&](const char* n) {
    auto it = prim.attributes.find(n);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  PrimitiveAttributes at;
  int posAcc = attr("POSITION");
  if (posAcc < 0) fail(label + ": no POSITION attribute");
  int comps = 0;
  at.pos = readAccessor(posAcc, label + " POSITION", &comps);
  if (comps != 3) fail(label + ": POSITION must be VEC3");
  size_t nv = at.vertices = at.pos.size() / 3;
  if (attr("NORMAL") >= 0) {
    at.nrm = readAccessor(attr("NORMAL"), label + " NORMAL", &comps);
    if (comps != 3 || at.nrm.size() != at.pos.size()) fail(label + ": NORMAL must be VEC3 with one per vertex");
  }
  if (attr("TEXCOORD_0") >= 0) {
    at.uv = readAccessor(attr("TEXCOORD_0"), label + " TEXCOORD_0", &comps);
    if (comps != 2 || at.uv.size() != nv * 2) fail(label + ": TEXCOORD_0 must be VEC2 with one per vertex");
  }
  if (attr("TEXCOORD_1") >= 0) {
    at.uv1 = readAccessor(attr("TEXCOORD_1"), label + " TEXCOORD_1", &comps);
    if (comps != 2 || at.uv1.size() != nv * 2) fail(label + ": TEXCOORD_1 must be VEC2 with one per vertex");
  }
  if (attr("TANGENT") >= 0) {
    at.tan = readAccessor(attr("TANGENT"), label + " TANGENT", &comps);
    if (comps != 4 || at.tan.size() != nv * 4) fail(label + ": TANGENT must be VEC4 with one per vertex");
  }
  return at;
}

std::vector<uint32_t> Loader::readIndices(const tg::Primitive& prim, size_t nv, const std::string& label) const {
  std::vector<uint32_t> idx;
  if (prim.indices >= 0) {
    int comps = 0;
    std::vector<double> ix = readAccessor(prim.indices, label + " indices", &comps);
    const tg::Accessor& ia = m_.accessors[prim.indices];
    if (comps != 1 || ia.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
      fail(label + ": indices must be unsigned integer scalars");
    idx.reserve(ix.size());
    for (double d : ix) {
      if (d < 0 || d >= double(nv))
        fail(label + ": index " + std::to_string(int64_t(d)) + " out of range (" + std::to_string(nv) + " vertices)");
      idx.push_back(uint32_t(d));
    }
  } else {
    idx.resize(nv);
    for (size_t i = 0; i < nv; ++i) idx[i] = uint32_t(i);
  }
  return idx;
}

int Loader::primitiveMaterial(const tg::Primitive& prim, const std::string& label, bool hasTexCoord1) {
  int material = prim.material;
  if (material >= int(m_.materials.size())) fail(label + ": material " + std::to_string(material) + " does not exist");
  if (material < 0) material = int(scene_->materials.size()) - 1;  // the default material, loaded last
  if (!hasTexCoord1 && usesTexCoord1_) {
    const Material& mm = scene_->materials[material];
    for (const TextureRef* r : {&mm.baseColorTex, &mm.metallicRoughnessTex, &mm.normalTex, &mm.emissiveTex})
      if (r->valid() && r->texCoord == 1)
        warnOnce(label + ": its material reads TEXCOORD_1, which the primitive does not have; (0, 0) used");
  }
  return material;
}

void Loader::loadMesh(int meshIndex, const glm::dmat4& xf) {
  if (meshIndex < 0 || meshIndex >= int(m_.meshes.size()))
    fail("mesh " + std::to_string(meshIndex) + " does not exist");
  const tg::Mesh& mesh = m_.meshes[meshIndex];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi)
    loadPrimitive(mesh.primitives[pi], "mesh " + std::to_string(meshIndex) + " primitive " + std::to_string(pi), xf);
}

void Loader::loadPrimitive(const tg::Primitive& prim, const std::string& label, const glm::dmat4& xf) {
  if (prim.mode != TINYGLTF_MODE_TRIANGLES) {
    static const char* names[] = {"POINTS",    "LINES",          "LINE_LOOP",   "LINE_STRIP",
                                  "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"};
    std::string mode = prim.mode >= 0 && prim.mode <= 6 ? names[prim.mode] : std::to_string(prim.mode);
    warnOnce("primitive mode " + mode + " is not supported; such primitives are skipped");
    return;
  }
  if (!prim.targets.empty()) warnOnce("morph targets are not supported; base shape used");
  const PrimitiveAttributes at = readAttributes(prim, label);
  const std::vector<uint32_t> idx = readIndices(prim, at.vertices, label);
  if (idx.size() % 3 != 0) warnOnce(label + ": index count is not a multiple of 3; the rest is ignored");
  const int material = primitiveMaterial(prim, label, !at.uv1.empty());
  const Material& mat = scene_->materials[material];
  const bool anisotropic = mat.anisotropyStrength > 0 || mat.kind == Material::Kind::Ward;

  TriangleMesh& out = scene_->mesh;
  const uint32_t base = uint32_t(out.positions.size());
  appendVertices(out, at, xf);
  const bool needTangents = at.tan.empty() && (anisotropic || mat.normalTex.valid());
  if (needTangents && at.uv.empty())
    warnOnce(label +
             ": anisotropic or normal-mapped material without TANGENT or TEXCOORD_0; "
             "an arbitrary tangent frame is used");
  const size_t firstIndex = out.indices.size();
  const bool flip = glm::determinant(glm::dmat3(xf)) < 0;
  appendTriangles(out, scene_->stats, idx, base, material, flip, needTangents && !at.uv.empty());
  if (needTangents && !at.uv.empty()) normalizeTangents(out, base, at.vertices);
  dropUnusedVertices(out, base, at.vertices, firstIndex);
}

}  // namespace vslcuts::gltf
