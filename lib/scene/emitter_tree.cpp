#include "scene/emitter_tree.h"

#include <emmintrin.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include "core/cone.h"
#include "core/large_array.h"

namespace vslcuts {

namespace {

constexpr uint32_t kLeaf = 0x80000000u;
constexpr uint64_t kNoTrail = ~uint64_t(0);

// Octahedral unit-vector code, 16 bits per coordinate.
inline uint16_t quant16(float x) { return uint16_t(std::lround((std::clamp(x, -1.0f, 1.0f) + 1) * 0.5f * 65535)); }
inline float dequant16(uint16_t q) { return float(q) / 65535 * 2 - 1; }
uint32_t encodeOct(Vec3 v) {
  v /= std::abs(v.x) + std::abs(v.y) + std::abs(v.z);
  float x = v.x, y = v.y;
  if (v.z < 0) {
    x = (1 - std::abs(v.y)) * (v.x >= 0 ? 1.0f : -1.0f);
    y = (1 - std::abs(v.x)) * (v.y >= 0 ? 1.0f : -1.0f);
  }
  return uint32_t(quant16(x)) | uint32_t(quant16(y)) << 16;
}
inline Vec3 decodeOct(uint32_t code) {
  Vec3 v(dequant16(uint16_t(code & 0xffff)), dequant16(uint16_t(code >> 16)), 0);
  v.z = 1 - std::abs(v.x) - std::abs(v.y);
  if (v.z < 0) {
    float x = v.x;
    v.x = (1 - std::abs(v.y)) * (x >= 0 ? 1.0f : -1.0f);
    v.y = (1 - std::abs(x)) * (v.y >= 0 ? 1.0f : -1.0f);
  }
  return v * (1 / std::sqrt(glm::dot(v, v)));
}

// A cosine in [-1, 1] in `bits` bits, rounded down (the decoded cone is never narrower); the
// decode subtracts a float rounding margin.
uint16_t quantCos(float c, int bits) {
  double levels = double((1u << bits) - 1);
  return uint16_t(std::floor((std::clamp(double(c), -1.0, 1.0) + 1) * 0.5 * levels));
}
inline float dequantCos(uint16_t q, int bits) {
  const float scale = 2.0f / float((1u << bits) - 1);
  return std::max(-1.0f, float(q) * scale - 1 - 1e-6f);
}

// Conty & Kulla's orientation measure: the integral over directions of the emission weight
// cos(max(0, theta - theta_o)) within theta_w = theta_o + theta_e of the axis (derivation in
// docs/emitter_tree.md). Cone-shaped clusters of small measure are cheap to sample.
float orientationMeasure(float thetaO, float thetaE) {
  float thetaW = std::min(thetaO + thetaE, kPi);
  if (thetaO == 0) return 0.5f * kPi * (1 - std::cos(2 * thetaW));  // one normal: pi sin^2 theta_w
  float so = std::sin(thetaO), co = std::cos(thetaO);
  // Lambertian emitters (theta_e = pi/2): cos(2 theta_w - theta_o) is -cos theta_o below
  // theta_o = pi/2 and cos theta_o above, so one sine and cosine do.
  if (thetaE == 0.5f * kPi)
    return thetaO <= 0.5f * kPi ? 2 * kPi * (1 - co) + 0.5f * kPi * (kPi * so + 2 * co)
                                : 2 * kPi * (1 - co) + kPi * (kPi - thetaO) * so;
  return 2 * kPi * (1 - co) + 0.5f * kPi * (2 * (thetaW - thetaO) * so - std::cos(2 * thetaW - thetaO) + co);
}

float surfaceArea(const Box3& b) {
  Vec3 d = b.hi - b.lo;
  return 2 * (d.x * d.y + d.y * d.z + d.z * d.x);
}

}  // namespace

namespace {

// A cluster as the importance needs it: the bounding sphere of its box, power and cones.
struct ImportanceBounds {
  Vec3 c;
  float r2;
  Vec3 w;
  float phi, cosO, cosE;
  bool twoSided;
};

// Importances are capped: a receiver at coincident point lights (r = 0, d = 0) would otherwise
// give inf, and inf / inf a NaN choice probability. Four capped values still sum finitely.
constexpr float kMaxImportance = 1e30f;

inline float boundsImportance(const ImportanceBounds& b, const Vec3& p, const Vec3& n) {
  if (!(b.phi > 0)) return 0;
  const Vec3& c = b.c;
  const float r2 = b.r2;
  Vec3 d = p - c;
  float d2 = glm::dot(d, d);
  // Distance falloff 1 / (d^2 + r^2), d from the centre, r the bounding radius: the irradiance
  // on the axis of a uniform Lambertian disc of radius r and power phi is phi / (pi (d^2 + r^2)),
  // so a cluster is weighed as the disc it spreads its power over. A receiver inside the
  // bounding sphere is taken to be at the disc's centre, phi / r^2 (its lateral offset says
  // little about a flat cluster it lies under), and every direction is possible: no cone test.
  if (d2 <= r2) return std::min(b.phi / std::max(r2, 1e-30f), kMaxImportance);
  // The box seen from p lies within theta_b of the direction to its centre. Sines are taken
  // only where a clamped subtraction needs them (most nodes skip them: cheap traversal).
  float invD = 1 / std::sqrt(d2);
  float sinB2 = r2 * invD * invD, cosB = safeSqrt(1 - sinB2);
  Vec3 wi = d * invD;  // from the cluster towards p
  float cosW = glm::dot(b.w, wi);
  if (b.twoSided) cosW = std::abs(cosW);
  // theta' = max(0, theta_w - theta_o - theta_b): the smallest angle between an emitter normal
  // and a direction from the cluster to p, by two clamped angle subtractions on (cos, sin).
  const float cosO = b.cosO;
  float cosX = 1, sinX = 0;
  if (cosW < cosO) {
    float sinW = safeSqrt(1 - cosW * cosW), sinO = safeSqrt(1 - cosO * cosO);
    cosX = cosW * cosO + sinW * sinO, sinX = sinW * cosO - cosW * sinO;
  }
  float sinB = -1;
  float cosP = 1;
  if (cosX < cosB) sinB = std::sqrt(sinB2), cosP = cosX * cosB + sinX * sinB;
  if (cosP <= b.cosE) return 0;  // p lies outside every emission cone
  float imp = b.phi * cosP / (d2 + r2);
  if (n != Vec3(0)) {
    // The receiver's cosine, bounded the same way: theta_i' = max(0, theta_i - theta_b) where
    // theta_i is the angle between n and the direction from p to the centre. Light from below
    // the surface is never used (next-event estimation rejects it), hence one-sided.
    float cosI = -glm::dot(wi, n);
    float cosIp = 1;
    if (cosI < cosB) {
      if (sinB < 0) sinB = std::sqrt(sinB2);
      cosIp = cosI * cosB + safeSqrt(1 - cosI * cosI) * sinB;
    }
    if (cosIp <= 0) return 0;
    imp *= cosIp;
  }
  return std::min(imp, kMaxImportance);
}

}  // namespace

float emitterImportance(const EmitterBounds& b, const Vec3& p, const Vec3& n) {
  Vec3 half = 0.5f * (b.box.hi - b.box.lo);
  return boundsImportance(
      ImportanceBounds{b.box.centre(), glm::dot(half, half), b.w, b.phi, b.cosO, b.cosE, b.twoSided}, p, n);
}

struct EmitterTree::Prim {
  EmitterBounds b;
  Vec3 c;  // centroid
  uint32_t id;
};

EmitterTree::Node EmitterTree::encode(const EmitterBounds& b) const {
  Node nd{};
  for (int a = 0; a < 3; ++a) {
    double ext = rootExtent_[a];
    if (ext > 0) {
      double lo = (double(b.box.lo[a]) - rootLo_[a]) / ext * 65535,
             hi = (double(b.box.hi[a]) - rootLo_[a]) / ext * 65535;
      nd.qlo[a] = uint16_t(std::clamp(std::floor(lo) - 1, 0.0, 65535.0));
      nd.qhi[a] = uint16_t(std::clamp(std::ceil(hi) + 1, 0.0, 65535.0));
    } else {
      nd.qlo[a] = 0, nd.qhi[a] = 0;
    }
  }
  // The axis's code is off by up to ~4e-5 rad: widen theta_o by the actual error, bounded
  // without trigonometry: angle <= (pi/2) sin(angle) = (pi/2) |u x v| for angles up to pi/2.
  nd.octW = encodeOct(b.w);
  float err = 0.5f * kPi * glm::length(glm::cross(decodeOct(nd.octW), glm::normalize(b.w))) + 1e-5f;
  float cosO = b.cosO <= -1 ? -1.0f : std::cos(std::min(kPi, safeAcos(b.cosO) + err));
  nd.qCosO = uint16_t(quantCos(cosO, 15) | (b.twoSided ? 0x8000 : 0));
  nd.qCosE = quantCos(b.cosE, 16);
  nd.phi = b.phi;
  return nd;
}

EmitterBounds EmitterTree::decode(const Node& nd) const {
  EmitterBounds b;
  for (int a = 0; a < 3; ++a) {
    b.box.lo[a] = rootLo_[a] + rootExtent_[a] * (float(nd.qlo[a]) / 65535);
    b.box.hi[a] = rootLo_[a] + rootExtent_[a] * (float(nd.qhi[a]) / 65535);
  }
  b.w = decodeOct(nd.octW);
  b.phi = nd.phi;
  b.cosO = dequantCos(nd.qCosO & 0x7fff, 15);
  b.cosE = dequantCos(nd.qCosE, 16);
  b.twoSided = (nd.qCosO & 0x8000) != 0;
  return b;
}

namespace {
inline __m128 sel(__m128 mask, __m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)); }
inline __m128 u16x4(const uint16_t* q) {
  __m128i v = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(q));
  return _mm_cvtepi32_ps(_mm_unpacklo_epi16(v, _mm_setzero_si128()));
}
inline __m128 sqrt0(__m128 x) { return _mm_sqrt_ps(_mm_max_ps(x, _mm_setzero_ps())); }
}  // namespace

// boundsImportance() for the four children of a group at once, branch-free: every lane takes
// both sides of each clamped subtraction and a mask picks one (lanes of empty children or
// receivers inside a bounding sphere compute garbage that the masks discard).
void EmitterTree::importance4(const Group& g, const Vec3& p, const Vec3& n, float out[4]) const {
  const __m128 one = _mm_set1_ps(1), zero = _mm_setzero_ps();
  __m128 r2 = zero, d2 = zero, d[3];
  for (int a = 0; a < 3; ++a) {
    __m128 lo = u16x4(g.qlo[a]), hi = u16x4(g.qhi[a]), step = _mm_set1_ps(boxHalfStep_[a]);
    __m128 c = _mm_add_ps(_mm_set1_ps(rootLo_[a]), _mm_mul_ps(_mm_add_ps(lo, hi), step));
    __m128 h = _mm_mul_ps(_mm_sub_ps(hi, lo), step);
    r2 = _mm_add_ps(r2, _mm_mul_ps(h, h));
    d[a] = _mm_sub_ps(_mm_set1_ps(p[a]), c);
    d2 = _mm_add_ps(d2, _mm_mul_ps(d[a], d[a]));
  }
  const __m128 phi = _mm_load_ps(g.phi);
  const __m128 inside = _mm_cmple_ps(d2, r2);
  const __m128 invD = _mm_div_ps(one, _mm_sqrt_ps(d2));
  const __m128 sinB2 = _mm_mul_ps(r2, _mm_mul_ps(invD, invD));
  const __m128 cosB = sqrt0(_mm_sub_ps(one, sinB2)), sinB = _mm_sqrt_ps(_mm_min_ps(sinB2, one));
  __m128 wi[3];
  for (int a = 0; a < 3; ++a) wi[a] = _mm_mul_ps(d[a], invD);
  // The axes: octahedral decode and normalisation.
  const __m128i code = _mm_load_si128(reinterpret_cast<const __m128i*>(g.octW));
  const __m128 qs = _mm_set1_ps(2.0f / 65535);
  __m128 ox = _mm_sub_ps(_mm_mul_ps(_mm_cvtepi32_ps(_mm_and_si128(code, _mm_set1_epi32(0xffff))), qs), one);
  __m128 oy = _mm_sub_ps(_mm_mul_ps(_mm_cvtepi32_ps(_mm_srli_epi32(code, 16)), qs), one);
  const __m128 signBit = _mm_set1_ps(-0.0f);
  const __m128 ax = _mm_andnot_ps(signBit, ox), ay = _mm_andnot_ps(signBit, oy);
  __m128 oz = _mm_sub_ps(_mm_sub_ps(one, ax), ay);
  const __m128 fold = _mm_cmplt_ps(oz, zero);
  __m128 fx = _mm_mul_ps(_mm_sub_ps(one, ay), _mm_or_ps(_mm_and_ps(ox, signBit), one));
  __m128 fy = _mm_mul_ps(_mm_sub_ps(one, ax), _mm_or_ps(_mm_and_ps(oy, signBit), one));
  ox = sel(fold, fx, ox), oy = sel(fold, fy, oy);
  const __m128 inv =
      _mm_div_ps(one, _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(ox, ox), _mm_mul_ps(oy, oy)), _mm_mul_ps(oz, oz))));
  __m128 cosW =
      _mm_mul_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(ox, wi[0]), _mm_mul_ps(oy, wi[1])), _mm_mul_ps(oz, wi[2])), inv);
  // Cosines and the two-sided flag.
  const __m128i qo =
      _mm_unpacklo_epi16(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(g.qCosO)), _mm_setzero_si128());
  const __m128 twoSided =
      _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(qo, _mm_set1_epi32(0x8000)), _mm_set1_epi32(0x8000)));
  cosW = sel(twoSided, _mm_andnot_ps(signBit, cosW), cosW);
  const __m128 minus1 = _mm_set1_ps(-1), eps = _mm_set1_ps(1 + 1e-6f);
  const __m128 cosO = _mm_max_ps(
      minus1,
      _mm_sub_ps(_mm_mul_ps(_mm_cvtepi32_ps(_mm_and_si128(qo, _mm_set1_epi32(0x7fff))), _mm_set1_ps(2.0f / 32767)),
                 eps));
  const __m128 cosE = _mm_max_ps(minus1, _mm_sub_ps(_mm_mul_ps(u16x4(g.qCosE), qs), eps));
  // theta' = max(0, theta_w - theta_o - theta_b).
  const __m128 sinW = sqrt0(_mm_sub_ps(one, _mm_mul_ps(cosW, cosW))),
               sinO = sqrt0(_mm_sub_ps(one, _mm_mul_ps(cosO, cosO)));
  const __m128 c1 = _mm_cmplt_ps(cosW, cosO);
  const __m128 cosX = sel(c1, _mm_add_ps(_mm_mul_ps(cosW, cosO), _mm_mul_ps(sinW, sinO)), one);
  const __m128 sinX = sel(c1, _mm_sub_ps(_mm_mul_ps(sinW, cosO), _mm_mul_ps(cosW, sinO)), zero);
  const __m128 cosP = sel(_mm_cmplt_ps(cosX, cosB), _mm_add_ps(_mm_mul_ps(cosX, cosB), _mm_mul_ps(sinX, sinB)), one);
  __m128 alive = _mm_cmpgt_ps(cosP, cosE);
  __m128 imp = _mm_div_ps(_mm_mul_ps(phi, cosP), _mm_add_ps(d2, r2));
  if (n != Vec3(0)) {
    const __m128 cosI = _mm_sub_ps(
        zero, _mm_add_ps(_mm_add_ps(_mm_mul_ps(wi[0], _mm_set1_ps(n.x)), _mm_mul_ps(wi[1], _mm_set1_ps(n.y))),
                         _mm_mul_ps(wi[2], _mm_set1_ps(n.z))));
    const __m128 sinI = sqrt0(_mm_sub_ps(one, _mm_mul_ps(cosI, cosI)));
    const __m128 cosIp = sel(_mm_cmplt_ps(cosI, cosB), _mm_add_ps(_mm_mul_ps(cosI, cosB), _mm_mul_ps(sinI, sinB)), one);
    alive = _mm_and_ps(alive, _mm_cmpgt_ps(cosIp, zero));
    imp = _mm_mul_ps(imp, cosIp);
  }
  __m128 res = _mm_and_ps(alive, imp);
  res = sel(inside, _mm_div_ps(phi, _mm_max_ps(r2, _mm_set1_ps(1e-30f))), res);
  res = _mm_min_ps(_mm_and_ps(_mm_cmpgt_ps(phi, zero), res), _mm_set1_ps(kMaxImportance));
  _mm_storeu_ps(out, res);
}

EmitterBounds EmitterTree::childBounds(size_t gi, int k) const {
  const Group& g = groups_[gi];
  Node nd{};
  for (int a = 0; a < 3; ++a) nd.qlo[a] = g.qlo[a][k], nd.qhi[a] = g.qhi[a][k];
  nd.octW = g.octW[k], nd.phi = g.phi[k], nd.qCosO = g.qCosO[k], nd.qCosE = g.qCosE[k];
  return decode(nd);
}
int64_t EmitterTree::childLight(size_t g, int k) const {
  uint32_t c = groups_[g].child[k];
  return groups_[g].phi[k] > 0 && (c & kLeaf) ? int64_t(c & ~kLeaf) : -1;
}
int64_t EmitterTree::childNode(size_t g, int k) const {
  uint32_t c = groups_[g].child[k];
  return groups_[g].phi[k] > 0 && !(c & kLeaf) ? int64_t(c) : -1;
}
float EmitterTree::childImportance(size_t g, int k, const Vec3& p, const Vec3& n) const {
  float imp[4];
  importance4(groups_[g], p, n, imp);
  return imp[k];
}

// Group of binary node b's children and grandchildren (a leaf child stays one child), filled
// depth first; paths get 2 bits per level.
uint32_t EmitterTree::collapse(size_t b, size_t lights, int depth, uint64_t trail, std::vector<Group>& out,
                               int* maxDepth) {
  uint32_t gi = uint32_t(out.size());
  out.emplace_back();
  // Start from b's two children and open inner ones, shallowest (then most powerful) first,
  // until there are four: every inner child left is then at least two binary levels below b
  // (or b's children are both leaves), so 4-wide depth <= binary depth / 2 and paths fit in 64
  // bits; nodes are fuller than opening each child once (fewer bytes per light). A binary
  // node x with m leaves has its second child at x + 2 m_first: the leaf counts follow.
  size_t slot[4], count[4];
  int slotDepth[4];
  int m = 0;
  auto open = [&](size_t x, size_t lx, int d, int k) {
    size_t first = (nodes_[x].child - x) / 2;
    slot[k] = x + 1, count[k] = first, slotDepth[k] = d;
    slot[m] = nodes_[x].child, count[m] = lx - first, slotDepth[m++] = d;
  };
  m = 1;
  open(b, lights, 1, 0);
  while (m < 4) {
    int best = -1;
    for (int k = 0; k < m; ++k) {
      if (nodes_[slot[k]].child & kLeaf) continue;
      if (best < 0 || slotDepth[k] < slotDepth[best] ||
          (slotDepth[k] == slotDepth[best] && nodes_[slot[k]].phi > nodes_[slot[best]].phi))
        best = k;
    }
    if (best < 0) break;
    open(slot[best], count[best], slotDepth[best] + 1, best);
  }
  {
    Group& g = out[gi];
    std::memset(&g, 0, sizeof g);
    for (int k = 0; k < m; ++k) {
      const Node& nd = nodes_[slot[k]];
      for (int a = 0; a < 3; ++a) g.qlo[a][k] = nd.qlo[a], g.qhi[a][k] = nd.qhi[a];
      g.octW[k] = nd.octW, g.phi[k] = nd.phi, g.qCosO[k] = nd.qCosO, g.qCosE[k] = nd.qCosE;
    }
  }
  // Inner children, depth first, one after the other (in place: no subtree is copied).
  for (int k = 0; k < m; ++k) {
    const Node& nd = nodes_[slot[k]];
    uint64_t t = trail | uint64_t(k) << (2 * depth);
    uint32_t child;
    if (nd.child & kLeaf) {
      child = nd.child;
      trail_[nd.child & ~kLeaf] = t;
      *maxDepth = std::max(*maxDepth, depth + 1);
    } else {
      child = collapse(slot[k], count[k], depth + 1, t, out, maxDepth);
    }
    out[gi].child[k] = child;  // (after the recursion: out may have moved)
  }
  return gi;
}

void EmitterTree::build(const std::vector<EmitterBounds>& lights) {
  nodes_.reset();
  trail32_.clear();
  trail_.assign(lights.size(), kNoTrail);
  lightCount_ = 0;
  depth_ = 0;
  LargeArray<Prim> primStore(lights.size());
  size_t np = 0;
  Box3 root;
  for (size_t i = 0; i < lights.size(); ++i) {
    const EmitterBounds& b = lights[i];
    if (!(b.phi > 0) || !b.box.valid()) continue;
    primStore[np++] = Prim{b, b.box.centre(), uint32_t(i)};
    root.extend(b.box);
  }
  lightCount_ = np;
  if (np == 0) return;
  Prim* prims = primStore.data();
  rootLo_ = root.lo;
  rootExtent_ = root.hi - root.lo;
  boxHalfStep_ = rootExtent_ * (0.5f / 65535);
  nodes_.reset(2 * np - 1);  // uninitialised: every node is written once
  // Leaves deeper than 63 would overflow a path; below capDepth_ splits are balanced, so no
  // leaf lies deeper than capDepth_ + ceil(log2 n) <= 62.
  int logn = 0;
  while ((size_t(1) << logn) < np) ++logn;
  capDepth_ = std::max(0, 62 - logn);
  buildRange(prims, np, 0, 0);
  // The 4-wide tree; the binary one is dropped.
  groups_.clear();
  if (np == 1) {
    single_ = prims[0].id;
    trail_[single_] = 0;
  } else {
    groups_.reserve(np / 2 + 1);
    collapse(0, np, 0, 0, groups_, &depth_);
    groups_.shrink_to_fit();
  }
  if (depth_ <= 16) {  // paths of at most 32 bits: keep them in 4 bytes
    trail32_.resize(trail_.size());
    for (size_t i = 0; i < trail_.size(); ++i) trail32_[i] = trail_[i] == kNoTrail ? ~0u : uint32_t(trail_[i]);
    std::vector<uint64_t>().swap(trail_);
  }
  nodes_.reset();
}

void EmitterTree::buildRange(Prim* prims, size_t count, uint32_t nodeIndex, int depth) {
  if (count == 1) {
    nodes_[nodeIndex] = encode(prims[0].b);
    nodes_[nodeIndex].child = kLeaf | prims[0].id;
    return;
  }
  // Pass 1: the node's box, power, normal sum and spread, and the box of the centroids.
  EmitterBounds all;
  all.cosE = 1;
  Box3 cbox;
  Vec3 wsum(0);
  double phiSum = 0;
  for (size_t i = 0; i < count; ++i) {
    const EmitterBounds& b = prims[i].b;
    all.box.extend(b.box);
    cbox.extend(prims[i].c);
    phiSum += b.phi;
    wsum += b.w;
    all.cosE = std::min(all.cosE, b.cosE);
    all.twoSided = all.twoSided || b.twoSided;
  }
  all.phi = float(phiSum);
  const float wlen = glm::length(wsum);
  const bool fullSphere = !(wlen > 1e-4f * float(count));  // normals cancel out
  all.w = fullSphere ? Vec3(0, 0, 1) : wsum / wlen;
  Vec3 cext = cbox.hi - cbox.lo;
  Vec3 ext = all.box.hi - all.box.lo;
  float maxExt = std::max({ext.x, ext.y, ext.z});

  // Binned split: 12 buckets of centroids along each axis; cost of a side = power x
  // orientation measure x surface area (Conty & Kulla 2018, eq. 11), times the box's aspect
  // along the axis so that thin splits are not preferred.
  constexpr int kBuckets = 12;
  struct Bucket {
    Box3 box;
    double phi = 0;
    Vec3 wsum{0};
    float cosE = 1;
    size_t count = 0;
    float theta = 0;  // widest cone of normals of a prim in the bucket
    DirCone cone;
  };
  float bscale[3], blo[3];
  for (int a = 0; a < 3; ++a) bscale[a] = cext[a] > 0 ? kBuckets / cext[a] : 0, blo[a] = cbox.lo[a];
  auto bucketOf = [&](const Prim& p, int a) { return std::clamp(int((p.c[a] - blo[a]) * bscale[a]), 0, kBuckets - 1); };
  // Pass 2: the node cone's widest single normal (least dot product with the axis; its angle is
  // then measured accurately) and the widest cone of normals.
  if (fullSphere) {
    all.cosO = -1;
  } else {
    float minDot = 2, thetaCones = 0;
    Vec3 widest = all.w;
    for (size_t i = 0; i < count; ++i) {
      const EmitterBounds& b = prims[i].b;
      float dt = glm::dot(all.w, b.w);
      if (b.cosO >= 1) {
        if (dt < minDot) minDot = dt, widest = b.w;
      } else {
        thetaCones = std::max(thetaCones, angleBetween(all.w, b.w) + safeAcos(b.cosO));
      }
    }
    // 2e-6: the float rounding of the dot product that picked the widest.
    float theta = std::max(thetaCones, angleBetween(all.w, widest) + 2e-6f);
    all.cosO = theta >= kPi ? -1.0f : std::cos(std::min(kPi, theta + 1e-5f));
  }

  float bestCost = kInf;
  int bestAxis = -1, bestSplit = 0;
  // Pass 3 (and 4): the buckets of all three axes, then the split costs.
  auto evaluateSplits = [&] {
    Bucket bk[3][kBuckets];
    for (size_t i = 0; i < count; ++i) {
      const EmitterBounds& b = prims[i].b;
      for (int a = 0; a < 3; ++a) {
        Bucket& k = bk[a][bucketOf(prims[i], a)];
        k.box.extend(b.box);
        k.phi += b.phi;
        k.wsum += b.w;
        k.cosE = std::min(k.cosE, b.cosE);
        if (b.cosO < 1) k.theta = std::max(k.theta, safeAcos(b.cosO));
        ++k.count;
      }
    }
    // The buckets' cones only steer the split (the node's own cone is exact, above), so they are
    // estimated from the normal sums without another pass: the spread of n unit normals whose
    // sum has length R is taken as acos(R / n) (0 when they agree), widened by the widest cone
    // of normals among them (point and spot lights).
    for (int a = 0; a < 3; ++a)
      for (Bucket& b : bk[a]) {
        if (!b.count) continue;
        float l = glm::length(b.wsum);
        b.cone = DirCone::withAngle(l > 0 ? b.wsum / l : Vec3(0, 0, 1),
                                    l > 1e-4f * float(b.count) ? safeAcos(l / float(b.count)) + b.theta : kPi);
      }
    auto sideCost = [](const Box3& box, double phi, const DirCone& cone, float cosE) {
      return phi * orientationMeasure(cone.angle(), safeAcos(cosE)) * surfaceArea(box);
    };
    for (int a = 0; a < 3; ++a) {
      if (!(cext[a] > 0)) continue;
      // Costs of the left side [0, s] and the right side [s + 1, 11] for each split s.
      double left[kBuckets - 1];
      {
        Box3 box;
        double phi = 0;
        DirCone cone;
        float cosE = 1;
        bool any = false;
        for (int s = 0; s < kBuckets - 1; ++s) {
          const Bucket& b = bk[a][s];
          if (b.count) {
            cone = any ? merge(cone, b.cone) : b.cone, any = true;
            box.extend(b.box), phi += b.phi, cosE = std::min(cosE, b.cosE);
          }
          left[s] = phi > 0 ? sideCost(box, phi, cone, cosE) : 0;
        }
      }
      Box3 box;
      double phi = 0;
      DirCone cone;
      float cosE = 1;
      size_t rightCount = 0;
      for (int s = kBuckets - 2; s >= 0; --s) {
        const Bucket& b = bk[a][s + 1];
        if (b.count) {
          cone = rightCount == 0 ? b.cone : merge(cone, b.cone);
          box.extend(b.box), phi += b.phi, cosE = std::min(cosE, b.cosE), rightCount += b.count;
        }
        if (rightCount == 0 || rightCount == count) continue;
        double cost = (left[s] + (phi > 0 ? sideCost(box, phi, cone, cosE) : 0)) * (maxExt / std::max(ext[a], 1e-30f));
        if (cost < bestCost) bestCost = float(cost), bestAxis = a, bestSplit = s;
      }
    }
  };
  // Nodes of at most 16 lights (over nine tenths of the inner nodes) skip the binned costs, whose
  // fixed part (36 buckets, 66 cone unions and orientation measures, each with trigonometry)
  // dominated the build: every split of the centroids sorted along each axis is costed exactly by
  // power x surface area (a few lights that close share their orientation): the same relMSE as
  // the binned cost, in two thirds of the build time (docs/benchmarks/emitters.md).
  size_t mid = 0;
  if (depth < capDepth_ && count > 16) {
    evaluateSplits();
    if (bestAxis >= 0) {
      int a = bestAxis;
      Prim* m = std::partition(prims, prims + count, [&](const Prim& p) { return bucketOf(p, a) <= bestSplit; });
      mid = size_t(m - prims);
    }
  } else if (depth < capDepth_ && count > 4) {
    uint8_t order[3][16];
    double bestSmall = kInf;
    size_t bestImbalance = count;  // equal costs (collinear point lights: area 0) go to the balanced split
    for (int a = 0; a < 3; ++a) {
      if (!(cext[a] > 0)) continue;
      uint8_t* o = order[a];
      for (size_t i = 0; i < count; ++i) o[i] = uint8_t(i);
      std::sort(o, o + count, [&](uint8_t x, uint8_t y) {
        return prims[x].c[a] < prims[y].c[a] || (prims[x].c[a] == prims[y].c[a] && prims[x].id < prims[y].id);
      });
      double right[16];
      Box3 box;
      double phi = 0;
      for (size_t i = count; i-- > 1;) {
        box.extend(prims[o[i]].b.box), phi += prims[o[i]].b.phi;
        right[i] = phi * surfaceArea(box);
      }
      box = Box3();
      phi = 0;
      for (size_t i = 0; i + 1 < count; ++i) {  // left: o[0..i], right: o[i+1..]
        box.extend(prims[o[i]].b.box), phi += prims[o[i]].b.phi;
        double cost = (phi * surfaceArea(box) + right[i + 1]) * (maxExt / std::max(ext[a], 1e-30f));
        size_t imbalance = size_t(std::abs(2 * int(i + 1) - int(count)));
        if (cost < bestSmall || (cost == bestSmall && imbalance < bestImbalance))
          bestSmall = cost, bestImbalance = imbalance, bestAxis = a, bestSplit = int(i + 1);
      }
    }
    if (bestAxis >= 0) {
      // Reorder the prims by the chosen axis's order (at most 16 of them).
      Prim tmp[16];
      for (size_t i = 0; i < count; ++i) tmp[i] = prims[order[bestAxis][i]];
      std::copy(tmp, tmp + count, prims);
      mid = size_t(bestSplit);
    }
  }
  if (mid == 0 || mid == count) {
    // No useful split (coincident centroids, or the depth cap): halve along the widest centroid
    // axis, which keeps the tree balanced.
    int a = cext.x >= cext.y && cext.x >= cext.z ? 0 : (cext.y >= cext.z ? 1 : 2);
    mid = count / 2;
    std::nth_element(prims, prims + mid, prims + count, [a](const Prim& x, const Prim& y) {
      return x.c[a] < y.c[a] || (x.c[a] == y.c[a] && x.id < y.id);
    });
  }
  Node& nd = nodes_[nodeIndex];
  nd = encode(all);
  uint32_t second = nodeIndex + uint32_t(2 * mid);  // the first subtree holds 2 mid - 1 nodes
  nd.child = second;
  auto goLeft = [&] { buildRange(prims, mid, nodeIndex + 1, depth + 1); };
  auto goRight = [&] { buildRange(prims + mid, count - mid, second, depth + 1); };
  if (count > 8192) {
    tbb::parallel_invoke(goLeft, goRight);
  } else {
    goLeft();
    goRight();
  }
}

namespace {
thread_local uint64_t* tLevels = nullptr;
}

void EmitterTree::countLevels(uint64_t* counter) { tLevels = counter; }

bool EmitterTree::sample(const Vec3& p, const Vec3& n, double u, uint32_t* light, float* pmf) const {
  if (lightCount_ == 0) return false;
  if (groups_.empty()) {
    *light = single_;
    *pmf = 1;
    return true;
  }
  uint32_t gi = 0;
  double pr = 1;
  for (;;) {
    const Group& g = groups_[gi];
    float imp[4];
    importance4(g, p, n, imp);
    if (tLevels) ++*tLevels;
    double total = double(imp[0]) + double(imp[1]) + double(imp[2]) + double(imp[3]);
    if (!(total > 0)) return false;
    // The child whose share of the total covers u (the last one with any share if rounding
    // leaves u past them all).
    int k = 0, last = -1;
    double pk = 0;
    for (; k < 4; ++k) {
      if (!(imp[k] > 0)) continue;
      last = k;
      pk = double(imp[k]) / total;
      if (u < pk) break;
      u -= pk;
    }
    if (k == 4) k = last, pk = double(imp[k]) / total, u = pk * (1 - 0x1p-53);
    pr *= pk;
    u = std::min(u / pk, 1 - 0x1p-53);
    uint32_t c = g.child[k];
    if (c & kLeaf) {
      *light = c & ~kLeaf;
      *pmf = float(pr);
      return pr > 0;
    }
    __builtin_prefetch(&groups_[c]);
    gi = c;
  }
}

float EmitterTree::pmf(const Vec3& p, const Vec3& n, uint32_t light) const {
  uint64_t t;
  if (!trail32_.empty()) {
    if (light >= trail32_.size() || trail32_[light] == ~0u) return 0;
    t = trail32_[light];
  } else {
    if (light >= trail_.size() || trail_[light] == kNoTrail) return 0;
    t = trail_[light];
  }
  if (groups_.empty()) return light == single_ ? 1.0f : 0.0f;
  uint32_t gi = 0;
  double pr = 1;
  for (int depth = 0;; ++depth) {
    const Group& g = groups_[gi];
    float imp[4];
    importance4(g, p, n, imp);
    if (tLevels) ++*tLevels;
    double total = double(imp[0]) + double(imp[1]) + double(imp[2]) + double(imp[3]);
    int k = int(t >> (2 * depth) & 3);
    if (!(total > 0) || !(imp[k] > 0)) return 0;
    pr *= double(imp[k]) / total;
    uint32_t c = g.child[k];
    if (c & kLeaf) return float(pr);
    gi = c;
  }
}

}  // namespace vslcuts
