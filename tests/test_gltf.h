// One glTF builder for the tests: a glTF 2.0 document (nlohmann::json) and the bytes of its one
// buffer, grown by helpers that return the index of what they add, and written as .gltf with the
// buffer embedded (base64 data URI), as .gltf beside an external .bin (whole, truncated or
// missing), or as .glb bytes; or loaded directly.
//
// The document stays open: a test may change `doc` (or `bin`) after building, e.g. to corrupt a
// field, and the writers write what is there. The buffer's entry, buffers[0] with its byteLength,
// is kept equal to bin's size by bytes() (so a test that changes byteLength does so after adding
// its last bytes); the writers only add its uri.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <vector>

#include "core/log.h"
#include "core/math.h"
#include "scene/scene.h"

namespace vslcuts::test {

class GltfBuilder {
 public:
  using json = nlohmann::json;
  // glTF's componentType and bufferView target codes.
  static constexpr int kUnsignedByte = 5121, kUnsignedShort = 5123, kUnsignedInt = 5125, kFloat = 5126;
  static constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

  // asset (version 2.0), scene 0 with no nodes yet; nothing else until a helper adds it.
  GltfBuilder();

  json doc;
  std::string bin;

  // --- The buffer ---------------------------------------------------------------------------
  // Appends n bytes at the next multiple of `align` (zero padding); returns their offset.
  size_t bytes(const void* data, size_t n, size_t align = 4);
  template <class T>
  size_t bytes(const std::vector<T>& v, size_t align = 4) {
    static_assert(std::is_trivially_copyable<T>::value, "plain data");
    return bytes(v.data(), v.size() * sizeof(T), align);
  }
  // A bufferView of buffer 0; stride and target are left out when 0.
  int bufferView(size_t offset, size_t length, int stride = 0, int target = 0);
  int accessor(const json& a);
  // `a` with the per-component "min" and "max" of the points (x, y, z triples): min and max
  // start at +inf and -inf and take std::min / std::max, so a NaN coordinate is skipped and an
  // all-NaN component gives infinities (which JSON writes as null).
  static json withMinMax(json a, const float* xyz, size_t points);
  static json withMinMax(json a, const std::vector<Vec3>& p) {
    return withMinMax(a, p.empty() ? nullptr : &p[0].x, p.size());
  }

  // Tightly packed accessors on a bufferView of their own (4-byte aligned). vec3 writes min and
  // max (glTF requires them on POSITION) unless minMax is false.
  int vec3(const std::vector<Vec3>& v, bool minMax = true);
  int vec2(const std::vector<Vec2>& v);
  // Index accessors: UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT by the element type.
  int indices(const std::vector<uint8_t>& ix) { return indexAccessor(bytes(ix), ix.size(), 1, kUnsignedByte); }
  int indices(const std::vector<uint16_t>& ix) { return indexAccessor(bytes(ix), ix.size(), 2, kUnsignedShort); }
  int indices(const std::vector<uint32_t>& ix) { return indexAccessor(bytes(ix), ix.size(), 4, kUnsignedInt); }

  // --- The document ---------------------------------------------------------------------------
  int material(const json& m);
  // A primitive: POSITION, and indices and material unless negative.
  static json primitive(int position, int indices = -1, int material = -1);
  // A mesh of one primitive, or of the primitives of an array.
  int mesh(const json& primitive);
  int meshOf(const json& primitives, const std::string& name = "");
  // A node; a root node is listed in scene 0.
  int node(const json& n, bool root = true);
  // A mesh of one indexed quad (triangles a b c and a c d, UNSIGNED_INT indices) under a root
  // node: positions and indices on bufferViews of their own. Returns the node.
  int quad(const std::array<Vec3, 4>& corners, int material);
  int quad(const float (&xyz)[12], int material);
  // A perspective camera (aspectRatio left out when 0); returns its index in "cameras".
  int perspectiveCamera(double yfov, double znear, double aspectRatio = 0);
  // A KHR_lights_punctual light (the extension is declared used); returns its index.
  int punctualLight(const json& light);
  // A root node holding the punctual light at `translation`.
  int lightNode(int light, const Vec3& translation);
  // Declares an extension in extensionsUsed (once).
  void useExtension(const std::string& name);
  int image(const std::string& uri);
  int sampler(const json& s);
  int texture(int source, int sampler = -1);

  // --- Writers --------------------------------------------------------------------------------
  // The .gltf text with the buffer as a base64 data URI (indent as json::dump's).
  std::string text(int indent = -1) const;
  // Writes text(indent) to tempPath(name); returns the path.
  std::string writeEmbedded(const std::string& name, int indent = 1) const;
  // Writes the .gltf to tempPath(name) with the buffer's uri NAME.bin, and beside it the first
  // binBytes bytes of the buffer (all by default) unless writeBin is false; returns the path.
  std::string writeExternal(const std::string& name, bool writeBin = true, size_t binBytes = std::string::npos) const;
  // Binary glTF: the 12-byte header, the JSON chunk (doc, the buffer without a uri) padded with
  // spaces, and the BIN chunk padded with zeros when there is a buffer.
  std::string glbBytes() const;
  // A GLB of this JSON text and these buffer bytes (no BIN chunk when `binChunk` is empty).
  static std::string glb(std::string jsonText, std::string binChunk = "");

  // Loads text() through loadGltfFromString (no folder: data URIs only). The first form sets
  // log.quiet (the tests read log.warnings); the second uses a quiet, silent log.
  std::unique_ptr<Scene> load(Log& log, const LoadOptions& options = {}, const std::string& name = "test.gltf") const;
  std::unique_ptr<Scene> load(const LoadOptions& options = {}) const;

 private:
  int indexAccessor(size_t offset, size_t count, size_t elementBytes, int componentType);
  int append(const char* array, const json& v);
};

// A w x h PNG (3 or 4 channels, rows top to bottom) as a data URI for an image's uri.
std::string pngDataUri(int w, int h, const unsigned char* px, int channels = 3);

}  // namespace vslcuts::test
