// libFuzzer target: the EXR reader (environment maps, `vslcuts compare`) on arbitrary bytes,
// through a file as the renderer reads it. Any input must end in an image or an InputError.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/error.h"
#include "image/image.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/vslcuts_fuzz_exr_" + std::to_string(getpid()) + ".exr";
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    vslcuts::readExr(path);
  } catch (const vslcuts::InputError&) {
  }
  return 0;
}
