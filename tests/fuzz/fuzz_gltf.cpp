// libFuzzer target: the glTF loader on arbitrary JSON text (a .gltf file's content; buffers and
// images only as data URIs, since the sandbox has no folder). Any input must end in a scene or
// an InputError, never a crash, a sanitizer report, a hang or a runaway allocation.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/log.h"
#include "scene/gltf_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vslcuts::Log log;
  log.quiet = true;
  vslcuts::LoadOptions options;
  options.defaultLight = true;
  options.maxTexturePixels = uint64_t(1) << 20;  // keep each run small
  try {
    vslcuts::loadGltfFromString(std::string(reinterpret_cast<const char*>(data), size), "fuzz.gltf", "", log, options);
  } catch (const vslcuts::InputError&) {
  }
  return 0;
}
