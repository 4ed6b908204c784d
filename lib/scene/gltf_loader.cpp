// glTF to Scene: the scene graph (nodes, cameras, punctual lights) and the checks on the whole scene.
#include <algorithm>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "scene/gltf_loader_internal.h"

namespace vslcuts::gltf {

namespace {

const std::set<std::string> kSupportedExtensions = {"KHR_lights_punctual",        "KHR_materials_emissive_strength",
                                                    "KHR_materials_ior",          "KHR_materials_specular",
                                                    "KHR_materials_anisotropy",   "KHR_texture_transform",
                                                    "KHR_materials_transmission", "KHR_materials_volume"};

glm::dmat4 nodeMatrix(const tg::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (n.translation.size() == 3) t[3] = glm::dvec4(n.translation[0], n.translation[1], n.translation[2], 1);
  if (n.rotation.size() == 4) {
    glm::dquat q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);  // glTF: x y z w
    r = glm::mat4_cast(glm::normalize(q));
  }
  if (n.scale.size() == 3) s = glm::scale(glm::dmat4(1.0), glm::dvec3(n.scale[0], n.scale[1], n.scale[2]));
  return t * r * s;
}

}  // namespace

void Loader::loadCamera(int ci, const glm::dmat4& xf) {
  if (scene_->hasCamera) return;  // the first perspective camera in traversal order wins
  if (ci < 0 || ci >= int(m_.cameras.size())) fail("camera " + std::to_string(ci) + " does not exist");
  const tg::Camera& c = m_.cameras[ci];
  if (c.type != "perspective") {
    warnOnce("camera " + std::to_string(ci) + " is " + c.type + "; only perspective cameras are used");
    return;
  }
  if (!(c.perspective.yfov > 0 && c.perspective.yfov < kPi))
    fail("camera " + std::to_string(ci) + ": yfov must be in (0, pi)");
  Camera cam;
  cam.yfov = float(c.perspective.yfov);
  cam.aspectRatio = float(c.perspective.aspectRatio);
  // Remove scale from the node transform: a camera is a rigid frame.
  glm::dmat4 m = xf;
  for (int i = 0; i < 3; ++i) {
    glm::dvec3 col(m[i]);
    double l = glm::length(col);
    if (!(l > 0)) fail("camera " + std::to_string(ci) + ": singular node transform");
    m[i] = glm::dvec4(col / l, 0.0);
  }
  cam.cameraToWorld = Mat4(m);
  scene_->camera = cam;
  scene_->hasCamera = true;
}

void Loader::loadLight(int li, const glm::dmat4& xf) {
  if (li < 0 || li >= int(m_.lights.size()))
    fail("KHR_lights_punctual light " + std::to_string(li) + " does not exist");
  const tg::Light& l = m_.lights[li];
  PunctualLight pl;
  Spectrum color(1);
  if (l.color.size() >= 3) color = Spectrum(l.color[0], l.color[1], l.color[2]);
  pl.intensity = color * float(l.intensity);
  pl.position = Vec3(xf * glm::dvec4(0, 0, 0, 1));
  pl.direction = Vec3(glm::normalize(glm::dvec3(xf * glm::dvec4(0, 0, -1, 0))));
  if (l.type == "point") {
    pl.type = LightType::Point;
  } else if (l.type == "spot") {
    pl.type = LightType::Spot;
    pl.cosInner = float(std::cos(l.spot.innerConeAngle));
    pl.cosOuter = float(std::cos(l.spot.outerConeAngle));
  } else if (l.type == "directional") {
    pl.type = LightType::Directional;
  } else {
    fail("light " + std::to_string(li) + ": unknown type '" + l.type + "'");
  }
  if (l.range > 0) warnOnce("KHR_lights_punctual range is ignored (inverse-square falloff is kept)");
  if (!isFinite(pl.intensity) || !isFinite(pl.position) || !isFinite(pl.direction))
    fail("light " + std::to_string(li) + ": non-finite colour, intensity or transform");
  scene_->lights.punctual.push_back(pl);
}

void Loader::loadNode(int ni, const glm::dmat4& parent, int depth) {
  if (ni < 0 || ni >= int(m_.nodes.size())) fail("node " + std::to_string(ni) + " does not exist");
  if (depth > 256) fail("node hierarchy deeper than 256 levels (a cycle?)");
  constexpr size_t kMaxNodeInstances = size_t(1) << 20;
  if (++nodeInstances_ > kMaxNodeInstances)
    fail("the node graph expands to more than " + std::to_string(kMaxNodeInstances) +
         " node instances (nodes listed as children of several parents, or twice; refused)");
  const tg::Node& n = m_.nodes[ni];
  glm::dmat4 xf = parent * nodeMatrix(n);
  if (n.skin >= 0) warnOnce("skins are not supported; meshes are rendered in bind pose");
  if (n.mesh >= 0) loadMesh(n.mesh, xf);
  if (n.camera >= 0) loadCamera(n.camera, xf);
  auto it = n.extensions.find("KHR_lights_punctual");
  if (it != n.extensions.end() && it->second.Has("light")) loadLight(it->second.Get("light").GetNumberAsInt(), xf);
  for (int c : n.children) loadNode(c, xf, depth + 1);
}

std::unique_ptr<Scene> Loader::build() {
  scene_ = std::make_unique<Scene>();
  scene_->name = file_;
  for (const std::string& ext : m_.extensionsRequired)
    if (!kSupportedExtensions.count(ext))
      warnOnce("required extension " + ext + " is not supported; the image may be wrong");
  for (const std::string& ext : m_.extensionsUsed)
    if (!kSupportedExtensions.count(ext) &&
        std::find(m_.extensionsRequired.begin(), m_.extensionsRequired.end(), ext) == m_.extensionsRequired.end())
      warnOnce("extension " + ext + " is not supported; ignored");
  if (!m_.animations.empty()) warnOnce("animations are ignored");
  loadMaterials();
  int sceneIndex = m_.defaultScene >= 0 ? m_.defaultScene : 0;
  if (m_.scenes.empty()) {
    // No scene list: every root node (one that no node names as a child).
    std::vector<bool> child(m_.nodes.size(), false);
    for (const auto& n : m_.nodes)
      for (int c : n.children)
        if (c >= 0 && c < int(child.size())) child[c] = true;
    for (size_t i = 0; i < m_.nodes.size(); ++i)
      if (!child[i]) loadNode(int(i), glm::dmat4(1.0), 0);
  } else {
    if (sceneIndex >= int(m_.scenes.size())) fail("default scene " + std::to_string(sceneIndex) + " does not exist");
    for (int n : m_.scenes[sceneIndex].nodes) loadNode(n, glm::dmat4(1.0), 0);
  }
  const SceneStats& st = scene_->stats;
  if (st.skippedNonFinite > 0)
    log_.warn(file_ + ": " + std::to_string(st.skippedNonFinite) + " triangles with NaN/Inf vertices skipped");
  if (st.skippedDegenerate > 0)
    log_.warn(file_ + ": " + std::to_string(st.skippedDegenerate) + " degenerate (zero-area) triangles skipped");
  if (scene_->mesh.indices.empty() && scene_->lights.punctual.empty()) fail("no renderable triangles");
  // Embree asserts (and aborts) on rays whose origin or extent reaches ~1.8e18; refuse geometry,
  // lights and cameras beyond kMaxCoordinate, well inside what it traces.
  constexpr float kMaxCoordinate = 1e16f;
  auto tooFar = [&](const Vec3& p) { return !(maxComponent(glm::abs(p)) <= kMaxCoordinate); };
  for (uint32_t i : scene_->mesh.indices)
    if (tooFar(scene_->mesh.positions[i]))
      fail("a vertex lies beyond +-1e16 from the origin, where rays cannot be traced");
  for (const PunctualLight& l : scene_->lights.punctual)
    if (tooFar(l.position)) fail("a light lies beyond +-1e16 from the origin, where rays cannot be traced");
  if (scene_->hasCamera && tooFar(Vec3(scene_->camera.cameraToWorld[3])))
    fail("the camera lies beyond +-1e16 from the origin, where rays cannot be traced");
  scene_->lights.envL = glm::max(options_.envColor, Spectrum(0));
  scene_->lights.envMap = options_.envMap;
  scene_->lights.samplerChoice = options_.lightSampler;
  if (options_.solidAngleMin >= 0) scene_->lights.solidAngleMin = options_.solidAngleMin;
  scene_->commit();
  // Lights that emit nothing (zero or negative intensity, a spot with a closed cone) are no light.
  if (scene_->lights.empty() || !(scene_->lights.totalPower() > 0)) {
    if (!options_.defaultLight)
      fail(
          "the scene has no light sources (no emissive material with non-zero emission on any "
          "triangle and no KHR_lights_punctual light with positive power); the image would be black");
    scene_->lights.envL = Spectrum(1);
    scene_->lights.build(*scene_);
    log_.warn(file_ +
              ": the scene has no light sources; lit by a uniform white environment (radiance 1). "
              "--env-color R,G,B sets another, --no-default-light makes this an error");
  }
  return std::move(scene_);
}

}  // namespace vslcuts::gltf
