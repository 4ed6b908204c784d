#include "test_gltf.h"

#include <stb_image_write.h>

#include <algorithm>
#include <cstring>

#include "scene/gltf_loader.h"
#include "test_util.h"

namespace vslcuts::test {

using json = nlohmann::json;

GltfBuilder::GltfBuilder() {
  doc = {{"asset", {{"version", "2.0"}, {"generator", "vslcuts tests"}}},
         {"scene", 0},
         {"scenes", json::array({{{"nodes", json::array()}}})}};
}

size_t GltfBuilder::bytes(const void* data, size_t n, size_t align) {
  while (align > 1 && bin.size() % align) bin.push_back('\0');
  size_t offset = bin.size();
  bin.append(static_cast<const char*>(data), n);
  if (!doc.contains("buffers")) doc["buffers"] = json::array({json::object()});
  doc["buffers"][0]["byteLength"] = bin.size();
  return offset;
}

int GltfBuilder::append(const char* array, const json& v) {
  json& a = doc[array];
  if (!a.is_array()) a = json::array();
  a.push_back(v);
  return int(a.size()) - 1;
}

int GltfBuilder::bufferView(size_t offset, size_t length, int stride, int target) {
  json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", length}};
  if (stride) v["byteStride"] = stride;
  if (target) v["target"] = target;
  return append("bufferViews", v);
}

int GltfBuilder::accessor(const json& a) { return append("accessors", a); }

json GltfBuilder::withMinMax(json a, const float* xyz, size_t points) {
  float lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
  for (size_t i = 0; i < 3 * points; ++i) {
    lo[i % 3] = std::min(lo[i % 3], xyz[i]);
    hi[i % 3] = std::max(hi[i % 3], xyz[i]);
  }
  a["min"] = {lo[0], lo[1], lo[2]};
  a["max"] = {hi[0], hi[1], hi[2]};
  return a;
}

int GltfBuilder::vec3(const std::vector<Vec3>& v, bool minMax) {
  size_t offset = bytes(v);
  int view = bufferView(offset, v.size() * sizeof(Vec3));
  json a = {{"bufferView", view}, {"componentType", kFloat}, {"count", v.size()}, {"type", "VEC3"}};
  return accessor(minMax ? withMinMax(a, v) : a);
}

int GltfBuilder::vec2(const std::vector<Vec2>& v) {
  size_t offset = bytes(v);
  int view = bufferView(offset, v.size() * sizeof(Vec2));
  return accessor({{"bufferView", view}, {"componentType", kFloat}, {"count", v.size()}, {"type", "VEC2"}});
}

int GltfBuilder::indexAccessor(size_t offset, size_t count, size_t elementBytes, int componentType) {
  int view = bufferView(offset, count * elementBytes);
  return accessor({{"bufferView", view}, {"componentType", componentType}, {"count", count}, {"type", "SCALAR"}});
}

int GltfBuilder::material(const json& m) { return append("materials", m); }

json GltfBuilder::primitive(int position, int indices, int material) {
  json p = {{"attributes", {{"POSITION", position}}}};
  if (indices >= 0) p["indices"] = indices;
  if (material >= 0) p["material"] = material;
  return p;
}

int GltfBuilder::mesh(const json& primitive) { return meshOf(json::array({primitive})); }

int GltfBuilder::meshOf(const json& primitives, const std::string& name) {
  json m = {{"primitives", primitives}};
  if (!name.empty()) m["name"] = name;
  return append("meshes", m);
}

int GltfBuilder::node(const json& n, bool root) {
  int i = append("nodes", n);
  if (root) doc["scenes"][0]["nodes"].push_back(i);
  return i;
}

int GltfBuilder::quad(const std::array<Vec3, 4>& c, int material) {
  int pos = vec3({c[0], c[1], c[2], c[3]});
  int idx = indices(std::vector<uint32_t>{0, 1, 2, 0, 2, 3});
  return node({{"mesh", mesh(primitive(pos, idx, material))}});
}

int GltfBuilder::quad(const float (&xyz)[12], int material) {
  std::array<Vec3, 4> c;
  for (int k = 0; k < 4; ++k) c[size_t(k)] = Vec3(xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
  return quad(c, material);
}

int GltfBuilder::perspectiveCamera(double yfov, double znear, double aspectRatio) {
  json p = {{"yfov", yfov}, {"znear", znear}};
  if (aspectRatio > 0) p["aspectRatio"] = aspectRatio;
  return append("cameras", {{"type", "perspective"}, {"perspective", p}});
}

int GltfBuilder::punctualLight(const json& light) {
  useExtension("KHR_lights_punctual");
  json& lights = doc["extensions"]["KHR_lights_punctual"]["lights"];
  if (!lights.is_array()) lights = json::array();
  lights.push_back(light);
  return int(lights.size()) - 1;
}

int GltfBuilder::lightNode(int light, const Vec3& t) {
  return node({{"translation", {t.x, t.y, t.z}}, {"extensions", {{"KHR_lights_punctual", {{"light", light}}}}}});
}

void GltfBuilder::useExtension(const std::string& name) {
  json& used = doc["extensionsUsed"];
  if (!used.is_array()) used = json::array();
  if (std::find(used.begin(), used.end(), name) == used.end()) used.push_back(name);
}

int GltfBuilder::image(const std::string& uri) { return append("images", {{"uri", uri}}); }

int GltfBuilder::sampler(const json& s) { return append("samplers", s); }

int GltfBuilder::texture(int source, int samplerIndex) {
  json t = {{"source", source}};
  if (samplerIndex >= 0) t["sampler"] = samplerIndex;
  return append("textures", t);
}

std::string GltfBuilder::text(int indent) const {
  json d = doc;
  if (d.contains("buffers")) d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
  return d.dump(indent);
}

std::string GltfBuilder::writeEmbedded(const std::string& name, int indent) const {
  std::string path = tempPath(name);
  writeFile(path, text(indent));
  return path;
}

std::string GltfBuilder::writeExternal(const std::string& name, bool writeBin, size_t binBytes) const {
  std::string binName = name.substr(0, name.rfind('.')) + ".bin";
  json d = doc;
  d["buffers"][0]["uri"] = binName;
  std::string path = tempPath(name);
  writeFile(path, d.dump(1));
  if (writeBin) writeFile(tempPath(binName), bin.substr(0, binBytes));
  return path;
}

std::string GltfBuilder::glb(std::string js, std::string b) {
  while (js.size() % 4) js += ' ';
  while (b.size() % 4) b += '\0';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  size_t total = 12 + 8 + js.size() + (b.empty() ? 0 : 8 + b.size());
  std::string out = "glTF" + u32(2) + u32(uint32_t(total));
  out += u32(uint32_t(js.size())) + u32(0x4E4F534Au) + js;                // "JSON"
  if (!b.empty()) out += u32(uint32_t(b.size())) + u32(0x004E4942u) + b;  // "BIN\0"
  return out;
}

std::string GltfBuilder::glbBytes() const { return glb(doc.dump(), bin); }

std::unique_ptr<Scene> GltfBuilder::load(Log& log, const LoadOptions& options, const std::string& name) const {
  log.quiet = true;
  return loadGltfFromString(text(), name, "", log, options);
}

std::unique_ptr<Scene> GltfBuilder::load(const LoadOptions& options) const {
  Log log;
  log.silent = true;
  return load(log, options);
}

std::string pngDataUri(int w, int h, const unsigned char* px, int channels) {
  std::string png;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<char*>(data), size_t(size));
  };
  if (!stbi_write_png_to_func(sink, &png, w, h, channels, px, w * channels)) return "";
  return "data:image/png;base64," + base64(png);
}

}  // namespace vslcuts::test
