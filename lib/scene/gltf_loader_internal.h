// The glTF loader's internals, shared by its parts: gltf_loader.cpp (the scene graph),
// gltf_accessors.cpp, gltf_materials.cpp, gltf_meshes.cpp and gltf_files.cpp (file access).
#pragma once

#include <tiny_gltf.h>

#include <cstdint>
#include <glm/glm.hpp>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/log.h"
#include "scene/scene.h"

namespace vslcuts::gltf {

namespace tg = tinygltf;

// A primitive's vertex attributes as its accessors hold them (empty when absent), `vertices` of each.
struct PrimitiveAttributes {
  std::vector<double> pos, nrm, uv, uv1, tan;
  size_t vertices = 0;
};

class Loader {
 public:
  Loader(const tg::Model& model, const std::string& file, Log& log, const LoadOptions& options)
      : m_(model), file_(file), log_(log), options_(options) {}

  std::unique_ptr<Scene> build();

 private:
  const tg::Model& m_;
  std::string file_;
  Log& log_;
  LoadOptions options_;
  std::unique_ptr<Scene> scene_;
  std::map<int, int> textureIndex_;  // glTF texture -> Scene texture (per colour space)
  std::map<int, int> imageTexture_;  // glTF image -> the Scene texture holding its texels (per colour space)
  std::set<std::string> warned_;
  size_t nodeInstances_ = 0;  // nodes visited: a DAG of nodes listing children twice grows 2^depth

  [[noreturn]] void fail(const std::string& what) const { throw InputError(file_, what); }
  void warnOnce(const std::string& what) {
    if (warned_.insert(what).second) log_.warn(file_ + ": " + what);
  }

  // Reads accessor `index` as doubles, `comps` per element, checking every byte range.
  std::vector<double> readAccessor(int index, const std::string& what, int* compsOut) const;
  void loadMaterials();
  int loadTexture(int gltfTexture, bool srgb, const std::string& slot);
  // A texture slot (TextureInfo or NormalTextureInfo): the texture, its texCoord and its
  // KHR_texture_transform.
  template <class Info>
  TextureRef loadTextureRef(const Info& info, bool srgb, const std::string& slot);
  bool usesTexCoord1_ = false;
  void loadNode(int node, const glm::dmat4& parent, int depth);
  void loadMesh(int mesh, const glm::dmat4& xf);
  void loadPrimitive(const tg::Primitive& prim, const std::string& label, const glm::dmat4& xf);
  PrimitiveAttributes readAttributes(const tg::Primitive& prim, const std::string& label) const;
  std::vector<uint32_t> readIndices(const tg::Primitive& prim, size_t vertices, const std::string& label) const;
  // The primitive's material (the default one when it names none), warning when it reads a
  // TEXCOORD_1 the primitive lacks.
  int primitiveMaterial(const tg::Primitive& prim, const std::string& label, bool hasTexCoord1);
  void loadCamera(int camera, const glm::dmat4& xf);
  void loadLight(int light, const glm::dmat4& xf);
};

}  // namespace vslcuts::gltf
