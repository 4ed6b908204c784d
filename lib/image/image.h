// Float images, OpenEXR output/input with AOV layers and metadata, tone-mapped PNG previews.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/math.h"

namespace vslcuts {

struct Image {
  int width = 0, height = 0, channels = 3;
  std::vector<float> data;  // row-major, row 0 = top

  Image() = default;
  Image(int w, int h, int c = 3) : width(w), height(h), channels(c), data(size_t(w) * h * c, 0.0f) {}
  float* at(int x, int y) { return &data[(size_t(y) * width + x) * channels]; }
  const float* at(int x, int y) const { return &data[(size_t(y) * width + x) * channels]; }
  Spectrum rgb(int x, int y) const {
    const float* p = at(x, y);
    return channels >= 3 ? Spectrum(p[0], p[1], p[2]) : Spectrum(p[0]);
  }
  double meanLuminance() const;
};

// A named layer of an EXR file: "" for the main RGB, else e.g. "albedo" (RGB), "normal" (XYZ),
// "depth" (Z), "cutsize" (Y).
struct ExrLayer {
  std::string name;
  std::vector<std::string> channelNames;  // e.g. {"R","G","B"}
  const Image* image = nullptr;
};

// Throws InputError naming `path` when no file can be created beside it (a missing or read-only
// folder), so that a render finds out before it starts, not after.
void checkWritable(const std::string& path);
// Writes float32 channels; string attributes go into the header (e.g. the render parameters).
// Written to a temporary file beside `path` and renamed over it (also the PNG below).
void writeExr(const std::string& path, const std::vector<ExrLayer>& layers,
              const std::map<std::string, std::string>& attributes = {});
// A layer read back from an EXR: its name ("albedo") and channels ("R", "G", "B").
struct ExrReadLayer {
  std::string name;
  std::vector<std::string> channelNames;
  Image image;
};
// Reads the main RGB (or Y) of an EXR file; throws InputError naming the file. With `layers`,
// also every other layer (channels named LAYER.C; R,G,B and X,Y,Z in that order, others sorted).
Image readExr(const std::string& path, std::map<std::string, std::string>* attributes = nullptr,
              std::vector<ExrReadLayer>* layers = nullptr);
// Exposure (stops) + sRGB transfer, 8-bit PNG.
void writePngPreview(const std::string& path, const Image& img, float exposureStops = 0.0f);

}  // namespace vslcuts
