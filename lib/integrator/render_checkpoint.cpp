// The checkpoint format of render() and renderIterations() (render_detail.h).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "integrator/render_detail.h"

namespace vslcuts::render_detail {

// Checkpoint format 2: magic, then (identity length, identity, width, height, aovs, samples
// done, non-finite count, the per-pixel sums) and an FNV-1a 64 checksum of all of that, so a
// truncated, tampered or bit-flipped file is refused rather than resumed.
constexpr char kMagic[8] = {'V', 'S', 'L', 'C', 'K', 'P', 'T', '2'};
constexpr int32_t kMaxCheckpointSpp = 1 << 24;  // the --spp limit

struct Fnv1a {
  uint64_t h = 0xcbf29ce484222325ULL;
  void add(const void* data, size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ULL;
  }
};

void writeCheckpoint(const RenderParams& p, const Accumulators& acc, int done, uint64_t nonFinite) {
  std::string tmp = p.checkpointPath + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw InputError(p.checkpointPath, "cannot write the checkpoint");
    f.write(kMagic, 8);
    Fnv1a sum;
    auto out = [&](const void* data, size_t n) {
      f.write(static_cast<const char*>(data), std::streamsize(n));
      sum.add(data, n);
    };
    auto put = [&](const auto& v) { out(&v, sizeof v); };
    auto blob = [&](const auto& v) { out(v.data(), v.size() * sizeof(v[0])); };
    put(uint64_t(p.identity.size()));
    out(p.identity.data(), p.identity.size());
    put(int32_t(p.width)), put(int32_t(p.height)), put(uint8_t(p.aovs)), put(int32_t(done));
    put(nonFinite);
    blob(acc.color);
    if (p.aovs) {
      blob(acc.normal), blob(acc.albedoDepth);
      for (const auto& e : acc.extra) blob(e);
    }
    uint64_t h = sum.h;
    f.write(reinterpret_cast<const char*>(&h), sizeof h);
    if (!f) throw InputError(p.checkpointPath, "cannot write the checkpoint (disk full?)");
  }
  // Atomic replace: an interruption while writing never leaves a half checkpoint.
  if (std::rename(tmp.c_str(), p.checkpointPath.c_str()) != 0)
    throw InputError(p.checkpointPath, "cannot replace the checkpoint");
}

int readCheckpoint(const RenderParams& p, Accumulators& acc, uint64_t* nonFinite) {
  std::ifstream f(p.checkpointPath, std::ios::binary);
  if (!f) return 0;
  char magic[8];
  if (!f.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0)
    throw InputError(p.checkpointPath, "not a vslcuts checkpoint (or one of an older format)");
  Fnv1a sum;
  auto in = [&](void* data, size_t n) {
    if (!f.read(static_cast<char*>(data), std::streamsize(n))) return false;
    sum.add(data, n);
    return true;
  };
  auto get = [&](auto& v) { return in(&v, sizeof v); };
  auto blob = [&](auto& v) { return in(v.data(), v.size() * sizeof(v[0])); };
  uint64_t idLen = 0;
  if (!get(idLen) || idLen > (1u << 20)) throw InputError(p.checkpointPath, "not a vslcuts checkpoint");
  std::string id(idLen, '\0');
  int32_t w = 0, h = 0, done = 0;
  uint8_t aovs = 0;
  if (!in(&id[0], idLen) || !get(w) || !get(h) || !get(aovs) || !get(done) || !get(*nonFinite))
    throw InputError(p.checkpointPath, "truncated checkpoint");
  if (id != p.identity || w != p.width || h != p.height || bool(aovs) != p.aovs)
    throw InputError(p.checkpointPath,
                     "was made by a different render (scene, method, parameters, size or "
                     "--aovs differ); remove it or choose another --checkpoint");
  bool ok = blob(acc.color);
  if (p.aovs) {
    ok = ok && blob(acc.normal) && blob(acc.albedoDepth);
    for (auto& e : acc.extra) ok = ok && blob(e);
  }
  uint64_t stored = 0;
  if (!ok || !f.read(reinterpret_cast<char*>(&stored), sizeof stored))
    throw InputError(p.checkpointPath, "truncated checkpoint");
  if (stored != sum.h) throw InputError(p.checkpointPath, "damaged checkpoint (checksum mismatch)");
  if (done < 1 || done > kMaxCheckpointSpp)
    throw InputError(p.checkpointPath, "damaged checkpoint (" + std::to_string(done) + " samples done)");
  if (*nonFinite > uint64_t(done) * uint64_t(w) * uint64_t(h))
    throw InputError(p.checkpointPath, "damaged checkpoint (more rejected samples than samples)");
  for (const glm::dvec3& c : acc.color)
    if (!(c.x >= 0 && c.y >= 0 && c.z >= 0 && std::isfinite(c.x + c.y + c.z)))
      throw InputError(p.checkpointPath, "damaged checkpoint (a pixel sum is negative or not finite)");
  return done;
}
}  // namespace vslcuts::render_detail
