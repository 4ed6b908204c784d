#include "image/image.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStdIO.h>
#include <ImfStringAttribute.h>
#include <ImfVersion.h>
#include <ImfXdr.h>
#include <stb_image_write.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <thread>

#include "core/color.h"
#include "core/error.h"

namespace vslcuts {

double Image::meanLuminance() const {
  double s = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) s += luminance(rgb(x, y));
  return width * height > 0 ? s / (double(width) * height) : 0.0;
}

namespace {
// Outputs are written beside their final path and renamed over it, so an interrupted or failed
// write never destroys the previous file and two writers never interleave.
std::string tempSibling(const std::string& path) {
  return path + ".tmp." + std::to_string(::getpid()) + "." +
         std::to_string(std::hash<std::thread::id>()(std::this_thread::get_id()) % 100000);
}
void commitFile(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw InputError(path, "cannot write the file (" + why + ")");
  }
}
}  // namespace

void checkWritable(const std::string& path) {
  std::string tmp = tempSibling(path);
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw InputError(path, std::string("cannot write here (") + std::strerror(errno) + ")");
  std::fclose(f);
  std::remove(tmp.c_str());
}

void writeExr(const std::string& path, const std::vector<ExrLayer>& layers,
              const std::map<std::string, std::string>& attributes) {
  if (layers.empty() || !layers[0].image) throw Error("writeExr: no image");
  int w = layers[0].image->width, h = layers[0].image->height;
  try {
    Imf::Header header(w, h);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const auto& [k, v] : attributes) header.insert(k, Imf::StringAttribute(v));
    Imf::FrameBuffer fb;
    for (const ExrLayer& l : layers) {
      const Image& img = *l.image;
      if (img.width != w || img.height != h) throw Error("writeExr: layer sizes differ");
      for (size_t c = 0; c < l.channelNames.size(); ++c) {
        std::string name = l.name.empty() ? l.channelNames[c] : l.name + "." + l.channelNames[c];
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));
        fb.insert(name, Imf::Slice(Imf::FLOAT, (char*)(img.data.data() + c), sizeof(float) * img.channels,
                                   sizeof(float) * img.channels * w));
      }
    }
    std::string tmp = tempSibling(path);
    try {
      Imf::OutputFile file(tmp.c_str(), header);
      file.setFrameBuffer(fb);
      file.writePixels(h);
    } catch (...) {
      std::remove(tmp.c_str());
      throw;
    }
    commitFile(tmp, path);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, std::string("cannot write EXR: ") + e.what());
  }
}

Image readExr(const std::string& path, std::map<std::string, std::string>* attributes,
              std::vector<ExrReadLayer>* layers) {
  {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path, "cannot open the file");
  }
  try {
    // The header's attribute list, walked by hand first: each is name\0 type\0 int32 size and
    // `size` bytes, and OpenEXR allocates `size` before reading it (a mutated 1 KB file made it
    // take 2 GB). Every size must fit in what is left of the file.
    {
      // The first 16 MiB hold any sane header; attributes are checked against the whole file.
      std::ifstream f(path, std::ios::binary | std::ios::ate);
      const uint64_t fileSize = uint64_t(std::max<std::streamoff>(0, f.tellg()));
      std::string bytes(size_t(std::min<uint64_t>(fileSize, uint64_t(16) << 20)), '\0');
      f.seekg(0);
      f.read(&bytes[0], std::streamsize(bytes.size()));
      size_t at = 8;  // magic, version
      auto cstr = [&](size_t* pos) {
        size_t end = bytes.find('\0', *pos);
        if (end == std::string::npos || end - *pos > 255) return false;
        *pos = end + 1;
        return true;
      };
      for (int n = 0;; ++n) {
        if (at >= bytes.size() || n > 10000) throw InputError(path, "truncated OpenEXR header");
        if (bytes[at] == '\0') break;  // end of the (first part's) header
        if (!cstr(&at) || !cstr(&at) || at + 4 > bytes.size()) throw InputError(path, "damaged OpenEXR header");
        int32_t size;
        std::memcpy(&size, &bytes[at], 4);
        at += 4;
        if (size < 0 || uint64_t(size) > fileSize - at)
          throw InputError(
              path, "OpenEXR header attribute of " + std::to_string(size) + " bytes runs past the end of the file");
        at += size_t(size);
        if (at >= bytes.size() && bytes.size() < fileSize) break;  // beyond the first 16 MiB: left to OpenEXR
      }
    }
    // The header alone next: Imf::InputFile allocates its line-offset table from the data
    // window while it opens the file, before anything can be checked.
    Imath::Box2i dw;
    uint64_t channels = 0;
    {
      Imf::StdIFStream is(path.c_str());
      int magic = 0, version = 0;
      Imf::Xdr::read<Imf::StreamIO>(is, magic);
      Imf::Xdr::read<Imf::StreamIO>(is, version);
      if (magic != Imf::MAGIC) throw InputError(path, "not an OpenEXR file (bad magic number)");
      Imf::Header probe;
      probe.readFrom(is, version);
      dw = probe.dataWindow();
      for (auto it = probe.channels().begin(); it != probe.channels().end(); ++it) ++channels;
    }
    // The data window sizes the allocation: check it against the file before allocating. No
    // EXR compression packs a half-float channel sample into less than 1/1000 of a byte (ZIP's
    // deflate tops out near 1:1032), so a window far beyond that is a damaged or hostile header.
    int64_t w64 = int64_t(dw.max.x) - dw.min.x + 1, h64 = int64_t(dw.max.y) - dw.min.y + 1;
    uint64_t fileBytes = 0;
    {
      std::ifstream f(path, std::ios::binary | std::ios::ate);
      fileBytes = uint64_t(std::max<std::streamoff>(0, f.tellg()));
    }
    // (Every channel counts: OpenEXR decodes all of them, wanted or not.)
    if (w64 <= 0 || h64 <= 0 || uint64_t(w64) * uint64_t(h64) > (uint64_t(1) << 28) || channels > 1024 ||
        uint64_t(w64) * uint64_t(h64) * std::max<uint64_t>(channels, 1) * 2 > fileBytes * 1100)
      throw InputError(path, "data window " + std::to_string(w64) + " x " + std::to_string(h64) + " with " +
                                 std::to_string(channels) + " channels is implausible for a file of " +
                                 std::to_string(fileBytes) + " bytes (refused)");
    int w = int(w64), h = int(h64);
    Imf::InputFile file(path.c_str());
    const Imf::Header& hd = file.header();
    if (hd.dataWindow() != dw) throw InputError(path, "inconsistent data window");
    bool rgb = hd.channels().findChannel("R") && hd.channels().findChannel("G") && hd.channels().findChannel("B");
    bool y = hd.channels().findChannel("Y");
    if (!rgb && !y) throw InputError(path, "no R,G,B or Y channels");
    Image img(w, h, rgb ? 3 : 1);
    Imf::FrameBuffer fb;
    // Slice::Make places pixel (min.x, min.y) of the window at our first pixel (a base pointer
    // computed here would point outside the array: undefined behaviour, found by fuzz_exr).
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < img.channels; ++c)
      fb.insert(rgb ? names[c] : "Y",
                Imf::Slice::Make(Imf::FLOAT, img.data.data() + c, dw, sizeof(float) * img.channels,
                                 sizeof(float) * img.channels * size_t(w)));
    // The other layers: channels "LAYER.C", grouped by LAYER, read in the same pass.
    if (layers) {
      layers->clear();
      std::map<std::string, std::vector<std::string>> byLayer;
      for (auto it = hd.channels().begin(); it != hd.channels().end(); ++it) {
        const std::string name = it.name();
        const size_t dot = name.rfind('.');
        if (dot != std::string::npos && dot > 0 && dot + 1 < name.size())
          byLayer[name.substr(0, dot)].push_back(name.substr(dot + 1));
      }
      for (auto& [name, ch] : byLayer) {
        auto order = [](const std::string& c) {
          static const char* known[] = {"R", "G", "B", "X", "Y", "Z"};
          for (int k = 0; k < 6; ++k)
            if (c == known[k]) return k;
          return 6;
        };
        std::sort(ch.begin(), ch.end(), [&](const std::string& a, const std::string& b) {
          return order(a) != order(b) ? order(a) < order(b) : a < b;
        });
        layers->push_back({name, ch, Image(w, h, int(ch.size()))});
      }
      for (ExrReadLayer& l : *layers)
        for (size_t c = 0; c < l.channelNames.size(); ++c)
          fb.insert(l.name + "." + l.channelNames[c],
                    Imf::Slice::Make(Imf::FLOAT, l.image.data.data() + c, dw, sizeof(float) * l.image.channels,
                                     sizeof(float) * l.image.channels * size_t(w)));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    if (attributes)
      for (auto it = hd.begin(); it != hd.end(); ++it)
        if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) (*attributes)[it.name()] = s->value();
    return img;
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, std::string("not a readable OpenEXR file: ") + e.what());
  }
}

void writePngPreview(const std::string& path, const Image& img, float exposureStops) {
  float scale = std::exp2(exposureStops);
  std::vector<unsigned char> px(size_t(img.width) * img.height * 3);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      Spectrum c = img.rgb(x, y) * scale;
      for (int k = 0; k < 3; ++k) {
        float v = std::isfinite(c[k]) ? linearToSrgb(c[k]) : 0.0f;
        px[(size_t(y) * img.width + x) * 3 + k] = (unsigned char)std::lround(v * 255.0f);
      }
    }
  std::string tmp = tempSibling(path);
  if (!stbi_write_png(tmp.c_str(), img.width, img.height, 3, px.data(), img.width * 3)) {
    std::remove(tmp.c_str());
    throw InputError(path, "cannot write PNG");
  }
  commitFile(tmp, path);
}

}  // namespace vslcuts
