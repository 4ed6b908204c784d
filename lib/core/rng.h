// Deterministic random numbers: PCG32 streams keyed by (seed, pixel, sample), so an image depends
// only on the seed and never on how work was split between threads.
#pragma once

#include <cstdint>

namespace vslcuts {

inline uint64_t mixBits(uint64_t v) {  // SplitMix64 finaliser
  v ^= v >> 30;
  v *= 0xbf58476d1ce4e5b9ULL;
  v ^= v >> 27;
  v *= 0x94d049bb133111ebULL;
  v ^= v >> 31;
  return v;
}

inline uint64_t hashCombine(uint64_t a, uint64_t b) { return mixBits(a ^ (mixBits(b) + 0x9e3779b97f4a7c15ULL)); }

// PCG32 (O'Neill 2014), XSH RR output.
class Rng {
 public:
  Rng() { seed(0, 0); }
  // A raw PCG32 stream: streams of related `seq` values (1 and 3, 0 and 2^62) are strongly
  // correlated, a property of PCG32's increments. Independent streams come from forKey, which
  // hashes its key.
  Rng(uint64_t seq, uint64_t offset) { seed(seq, offset); }
  // A stream per (a, b, c) key, e.g. (user seed, pixel index, sample index).
  static Rng forKey(uint64_t a, uint64_t b, uint64_t c = 0) {
    uint64_t h = hashCombine(hashCombine(a, b), c);
    return Rng(h, mixBits(h + 1));
  }
  void seed(uint64_t seq, uint64_t offset) {
    state_ = 0;
    inc_ = (seq << 1u) | 1u;
    nextU32();
    state_ += offset;
    nextU32();
  }
  uint32_t nextU32() {
    uint64_t old = state_;
    state_ = old * 0x5851f42d4c957f2dULL + inc_;
    uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = uint32_t(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((~rot + 1u) & 31));
  }
  // Uniform in [0, 1): 24 random mantissa bits, never rounds up to 1.
  float uniform() { return float(nextU32() >> 8) * 0x1p-24f; }
  double uniformDouble() { return double((uint64_t(nextU32()) << 21) ^ nextU32()) * 0x1p-53; }

 private:
  uint64_t state_ = 0, inc_ = 1;
};

}  // namespace vslcuts
