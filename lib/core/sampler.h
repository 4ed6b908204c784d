// The sample values of a camera path: independent (the path's PCG stream) or Owen-scrambled
// Sobol points, one randomisation per pixel and dimension (--sampler).
//
// The Sobol design is pbrt-v4's padded one (PaddedSobolSampler) made progressive: every 2D
// request of a path takes Sobol's first two dimensions, every 1D request the first, each with
// a scramble of its own (a hash of the seed, the pixel and the dimension), at an index that is
// the pixel's sample index shuffled by a nested permutation of its own. Sobol's first two
// dimensions form a (0,2)-sequence: every aligned block of 2^k indices is a (0,k,2)-net, one
// point in each elementary interval of area 2^-k. The index shuffle maps aligned blocks to
// aligned blocks, and Owen scrambling keeps nets, so a pixel's first 2^k samples (and every
// later block of 2^k) stay a net in each dimension pair, while the pairing between dimensions
// is random (Burley 2020, "Practical Hash-based Owen Scrambling", JCGT 9(4)). Unlike pbrt's
// ZSobolSampler nothing depends on a sample count fixed in advance, so time budgets,
// progressive iterations and checkpoints continue the sequence; what ZSobol adds (blue noise
// between pixels) does not change a pixel's error.
#pragma once

#include <cstdint>
#include <string>

#include "core/math.h"
#include "core/rng.h"

namespace vslcuts {

enum class SamplerKind { Independent, Sobol };
inline const char* samplerName(SamplerKind k) { return k == SamplerKind::Sobol ? "sobol" : "independent"; }
// "sobol" or "independent" (the front ends check the name first).
inline SamplerKind samplerFromName(const std::string& name) {
  return name == "sobol" ? SamplerKind::Sobol : SamplerKind::Independent;
}

namespace sobol {

inline uint32_t reverseBits(uint32_t v) {
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
  v = ((v >> 8) & 0x00ff00ffu) | ((v & 0x00ff00ffu) << 8);
  return (v >> 16) | (v << 16);
}

// Sobol's dimension 0 at index i as a 32-bit fraction: van der Corput's radical inverse.
inline uint32_t dimension0(uint32_t i) { return reverseBits(i); }
// Dimension 1: the primitive polynomial x + 1, whose direction numbers are v_1 = 2^31 and
// v_k = v_{k-1} xor (v_{k-1} >> 1) (its generator matrix is Pascal's triangle mod 2).
inline uint32_t dimension1(uint32_t i) {
  uint32_t r = 0;
  for (uint32_t v = 0x80000000u; i; i >>= 1, v ^= v >> 1)
    if (i & 1) r ^= v;
  return r;
}

// A bijection of 32-bit words in which output bit k depends on input bits 0..k only (products
// with even constants, xor, an addition and a product with an odd number all carry upwards):
// Laine and Karras' hash, with the constants of Burley 2020.
inline uint32_t laineKarras(uint32_t x, uint32_t seed) {
  x ^= x * 0x3d20adeau;
  x += seed;
  x *= (seed >> 16) | 1u;
  x ^= x * 0x05526c56u;
  x ^= x * 0x53a22864u;
  return x;
}
// Owen's nested scramble of a fraction: each digit flipped by a hash of the digits above it
// (laineKarras on the reversed bits), which keeps every elementary interval's point count.
inline uint32_t owenScramble(uint32_t v, uint32_t seed) { return reverseBits(laineKarras(reverseBits(v), seed)); }
// The same nested permutation on an index read from its most significant bit: a bijection that
// maps each aligned block of 2^k indices onto an aligned block of 2^k.
inline uint32_t shuffleIndex(uint32_t i, uint32_t seed) { return owenScramble(i, seed); }

inline float toUnit(uint32_t v) { return float(v >> 8) * 0x1p-24f; }  // [0, 1), 24 bits as Rng::uniform

}  // namespace sobol

// One camera path's sample values. Independent: each value is the stream's next, in the order
// the path asks (so a path with this sampler draws exactly what it drew from its Rng).
// Sobol: value j of dimension d of sample `index` of the pixel keyed `pixelKey`; a path sets
// the dimension where each of its parts begins (setDimension), so that a dimension keeps one
// purpose across the pixel's samples (the camera's jitter, the first bounce's light choice...).
class Sampler {
 public:
  explicit Sampler(Rng& rng) : rng_(&rng) {}
  Sampler(Rng& rng, uint64_t pixelKey, uint32_t index) : rng_(&rng), key_(pixelKey), index_(index), sobol_(true) {}

  Rng& rng() { return *rng_; }
  void setDimension(uint32_t d) { dim_ = d; }

  float get1D() {
    if (!sobol_) return rng_->uniform();
    const uint64_t h = hashCombine(key_, dim_);
    dim_ += 1;
    const uint32_t i = sobol::shuffleIndex(index_, uint32_t(h >> 32));
    return sobol::toUnit(sobol::owenScramble(sobol::dimension0(i), uint32_t(h)));
  }
  Vec2 get2D() {
    if (!sobol_) return Vec2(rng_->uniform(), rng_->uniform());
    const uint64_t h = hashCombine(key_, dim_), h2 = mixBits(h);
    dim_ += 2;
    const uint32_t i = sobol::shuffleIndex(index_, uint32_t(h >> 32));
    return Vec2(sobol::toUnit(sobol::owenScramble(sobol::dimension0(i), uint32_t(h))),
                sobol::toUnit(sobol::owenScramble(sobol::dimension1(i), uint32_t(h2))));
  }

 private:
  Rng* rng_;
  uint64_t key_ = 0;
  uint32_t index_ = 0, dim_ = 0;
  bool sobol_ = false;
};

}  // namespace vslcuts
