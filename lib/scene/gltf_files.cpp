// glTF file access: the sandboxed file callbacks, the JSON nesting check, the deferred image
// decoding, and loadGltf / loadGltfFromString.
#include <limits.h>
#include <stb_image.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "scene/gltf_loader.h"
#include "scene/gltf_loader_internal.h"
#include "scene/gltf_schema.h"

namespace vslcuts {

namespace {

using gltf::Loader;
namespace tg = tinygltf;

// External buffers and images are read only from inside the scene's folder (after resolving
// symlinks) and only when they are regular files: a scene cannot make the renderer read other
// files, and a FIFO or a device is never opened. No shell expansion of paths (tinygltf's default
// uses wordexp).
struct SceneFolderFs {
  std::string root;      // resolved folder of the scene file; "" allows no external file
  std::string mainFile;  // the scene file itself, which tinygltf reads through the same callback
  bool allowOutside = false;
};
bool fsExists(const std::string& path, void*) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}
std::string fsExpand(const std::string& path, void*) { return path; }
bool fsWrite(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  *err = "writing is not supported";
  return false;
}
bool fsRead(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  const auto* fs = static_cast<const SceneFolderFs*>(user);
  if (path != fs->mainFile) {
    char resolved[PATH_MAX];
    struct stat st;
    if (!::realpath(path.c_str(), resolved) || ::stat(resolved, &st) != 0) {
      *err = "cannot be found";
      return false;
    }
    if (!S_ISREG(st.st_mode)) {
      *err = "is not a regular file (refused)";
      return false;
    }
    std::string real = resolved;
    if (!fs->allowOutside && (fs->root.empty() || real.compare(0, fs->root.size() + 1, fs->root + "/") != 0)) {
      *err = "is outside the scene's folder (refused; --allow-outside-paths allows it)";
      return false;
    }
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    *err = "cannot be opened";
    return false;
  }
  out->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return true;
}
tg::FsCallbacks sandboxedFs(SceneFolderFs* fs) { return tg::FsCallbacks{fsExists, fsExpand, fsRead, fsWrite, fs}; }

std::string resolvedFolder(const std::string& dir) {
  char resolved[PATH_MAX];
  return ::realpath(dir.empty() ? "." : dir.c_str(), resolved) ? std::string(resolved) : std::string();
}

// tinygltf converts JSON recursively: a file nesting arrays or objects thousands of levels deep
// overflows the stack. The nesting is measured first with nlohmann's SAX parser (iterative).
constexpr int kMaxJsonDepth = 256;
struct DepthProbe : nlohmann::json_sax<nlohmann::json> {
  int depth = 0, deepest = 0;
  bool push() {
    deepest = std::max(deepest, ++depth);
    return depth <= kMaxJsonDepth;  // false stops the parse
  }
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return push(); }
  bool key(string_t&) override { return true; }
  bool end_object() override { return --depth, true; }
  bool start_array(std::size_t) override { return push(); }
  bool end_array() override { return --depth, true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }
};

// Throws when the JSON nests deeper than kMaxJsonDepth (syntax errors are left to tinygltf).
void checkJsonDepth(const char* begin, const char* end, const std::string& name) {
  DepthProbe probe;
  nlohmann::json::sax_parse(begin, end, &probe, nlohmann::json::input_format_t::json, false);
  if (probe.deepest > kMaxJsonDepth)
    throw InputError(name, "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels (refused)");
}

// Images are not decoded while tinygltf parses (one after the other): the callback keeps each
// image's encoded bytes, and decode() decodes them all in parallel afterwards, as tinygltf's own
// loader would (stb_image, expanded to RGBA, 16-bit PNGs kept at 16 bits).
struct DeferredImages {
  std::vector<std::vector<unsigned char>> encoded;
  static bool keep(tg::Image* image, const int index, std::string*, std::string*, int, int, const unsigned char* bytes,
                   int size, void* user) {
    auto* d = static_cast<DeferredImages*>(user);
    if (index < 0) return false;
    if (size_t(index) >= d->encoded.size()) d->encoded.resize(size_t(index) + 1);
    d->encoded[size_t(index)].assign(bytes, bytes + std::max(size, 0));
    image->as_is = false;
    return true;
  }
  // Headers first: an image above maxPixels is refused before it is decoded (a small PNG can
  // claim 16384^2 pixels).
  void decode(tg::Model& model, const std::string& name, uint64_t maxPixels) {
    tbb::parallel_for(size_t(0), std::min(encoded.size(), model.images.size()), [&](size_t i) {
      const std::vector<unsigned char>& e = encoded[i];
      if (e.empty()) return;
      tg::Image& img = model.images[i];
      int w = 0, h = 0, comp = 0, n = int(e.size());
      if (stbi_info_from_memory(e.data(), n, &w, &h, &comp) && uint64_t(w) * uint64_t(h) > maxPixels)
        throw InputError(name, "image " + std::to_string(i) + " is " + std::to_string(w) + " x " + std::to_string(h) +
                                   " = " + std::to_string(uint64_t(w) * uint64_t(h)) +
                                   " pixels, more than --max-texture-pixels " + std::to_string(maxPixels) +
                                   " (raise it to load this image)");
      if (stbi_is_16_bit_from_memory(e.data(), n)) {
        if (stbi_us* px = stbi_load_16_from_memory(e.data(), n, &w, &h, &comp, 4)) {
          img.image.assign(reinterpret_cast<unsigned char*>(px),
                           reinterpret_cast<unsigned char*>(px) + size_t(w) * h * 8);
          img.bits = 16;
          img.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
          stbi_image_free(px);
        }
      } else if (stbi_uc* px = stbi_load_from_memory(e.data(), n, &w, &h, &comp, 4)) {
        img.image.assign(px, px + size_t(w) * h * 4);
        img.bits = 8;
        img.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
        stbi_image_free(px);
      }
      if (!img.image.empty()) img.width = w, img.height = h, img.component = 4;
    });
    encoded.clear();
  }
};

std::unique_ptr<Scene> finish(bool ok, tg::Model& model, const std::string& err, const std::string& warn,
                              const std::string& name, Log& log, DeferredImages& images, double parseSeconds,
                              const LoadOptions& options) {
  if (!ok) {
    std::string e = err.empty() ? "could not be parsed" : err;
    while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
    throw InputError(name, "not a valid glTF file: " + e);
  }
  if (!warn.empty()) {
    std::string w = warn;
    while (!w.empty() && w.back() == '\n') w.pop_back();
    log.warn(name + ": " + w);
  }
  auto t0 = std::chrono::steady_clock::now();
  images.decode(model, name, options.maxTexturePixels);
  auto t1 = std::chrono::steady_clock::now();
  std::unique_ptr<Scene> scene = Loader(model, name, log, options).build();
  SceneStats& st = scene->stats;
  st.timeParse = parseSeconds;
  st.timeImages = std::chrono::duration<double>(t1 - t0).count();
  // build() ends with the light set and the BVH, timed by Scene::commit.
  st.timeMeshes = std::max(
      0.0, std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() - st.timeLights - st.timeBvh);
  return scene;
}

}  // namespace

std::unique_ptr<Scene> loadGltf(const std::string& path, Log& log, const LoadOptions& options) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, "cannot open the file");
  char magic[4] = {0, 0, 0, 0};
  f.read(magic, 4);
  std::streamsize got = f.gcount();
  f.close();
  if (got == 0) throw InputError(path, "the file is empty");
  auto t0 = std::chrono::steady_clock::now();
  tg::TinyGLTF loader;
  DeferredImages images;
  loader.SetImageLoader(DeferredImages::keep, &images);
  size_t slash = path.find_last_of('/');
  SceneFolderFs sandbox{resolvedFolder(slash == std::string::npos ? "" : path.substr(0, slash)), path,
                        options.allowOutsidePaths};
  loader.SetFsCallbacks(sandboxedFs(&sandbox));
  tg::Model model;
  std::string err, warn;
  bool ok;
  if (got == 4 && std::memcmp(magic, "glTF", 4) == 0) {
    // tinygltf only says "Invalid glTF binary" for a file cut short: say that it is truncated.
    std::ifstream g(path, std::ios::binary | std::ios::ate);
    uint64_t size = uint64_t(g.tellg());
    uint32_t header[3] = {0, 0, 0};  // magic, version, total length (little-endian)
    g.seekg(0);
    g.read(reinterpret_cast<char*>(header), sizeof header);
    if (size < sizeof header)
      throw InputError(
          path, "truncated glTF binary: " + std::to_string(size) + " bytes, shorter than the 12-byte GLB header");
    if (header[1] != 2)
      throw InputError(path, "glTF binary version " + std::to_string(header[1]) + " is not supported (2 is)");
    if (header[2] > size)
      throw InputError(path, "truncated glTF binary: the header declares " + std::to_string(header[2]) +
                                 " bytes, the file has " + std::to_string(size));
    // The JSON chunk follows the header: length, type "JSON", then the text.
    uint32_t chunk[2] = {0, 0};
    g.seekg(12);
    if (g.read(reinterpret_cast<char*>(chunk), sizeof chunk) && chunk[0] <= size - 20) {
      std::string text(chunk[0], '\0');
      if (g.read(&text[0], std::streamsize(chunk[0]))) {
        checkJsonDepth(text.data(), text.data() + text.size(), path);
        checkGltfJsonTypes(text.data(), text.data() + text.size(), path);
      }
    }
    ok = loader.LoadBinaryFromFile(&model, &err, &warn, path);
  } else {
    std::ifstream g(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(g)), std::istreambuf_iterator<char>());
    checkJsonDepth(text.data(), text.data() + text.size(), path);
    checkGltfJsonTypes(text.data(), text.data() + text.size(), path);
    ok = loader.LoadASCIIFromFile(&model, &err, &warn, path);
  }
  return finish(ok, model, err, warn, path, log, images,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), options);
}

std::unique_ptr<Scene> loadGltfFromString(const std::string& json, const std::string& name, const std::string& baseDir,
                                          Log& log, const LoadOptions& options) {
  auto t0 = std::chrono::steady_clock::now();
  tg::TinyGLTF loader;
  DeferredImages images;
  loader.SetImageLoader(DeferredImages::keep, &images);
  SceneFolderFs sandbox{baseDir.empty() ? std::string() : resolvedFolder(baseDir), "", options.allowOutsidePaths};
  loader.SetFsCallbacks(sandboxedFs(&sandbox));
  tg::Model model;
  std::string err, warn;
  checkJsonDepth(json.data(), json.data() + json.size(), name);
  checkGltfJsonTypes(json.data(), json.data() + json.size(), name);
  bool ok = loader.LoadASCIIFromString(&model, &err, &warn, json.data(), unsigned(json.size()), baseDir);
  return finish(ok, model, err, warn, name, log, images,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), options);
}

}  // namespace vslcuts
