#include "scene/emitter_tree.h"

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <atomic>
#include <cmath>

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

// The angle between unit vectors, accurate near 0 and pi (acos of a dot product loses ~3e-4
// rad next to 1 in float).
inline float angleBetween(const Vec3& u, const Vec3& v) {
  return 2 * std::atan2(glm::length(u - v), glm::length(u + v));
}

// Cone of directions (axis, half-angle) and the smallest cone holding two of them.
struct Cone {
  Vec3 w{0, 0, 1};
  float theta = 0;  // half-angle, in [0, pi]
};
Cone coneUnion(const Cone& a, const Cone& b) {
  if (a.theta >= kPi || b.theta >= kPi) return Cone{a.w, kPi};
  if (a.w == b.w) return a.theta >= b.theta ? a : b;
  float d = angleBetween(a.w, b.w);
  if (std::min(d + b.theta, kPi) <= a.theta) return a;
  if (std::min(d + a.theta, kPi) <= b.theta) return b;
  float theta = 0.5f * (a.theta + d + b.theta);
  if (theta >= kPi) return Cone{a.w, kPi};
  // Rotate a's axis towards b's by theta - theta_a, in the plane of the two axes.
  Vec3 perp = b.w - a.w * glm::dot(a.w, b.w);
  float pl = glm::length(perp);
  if (!(pl > 1e-7f)) return Cone{a.w, kPi};  // opposite axes
  float r = theta - a.theta;
  Vec3 w = glm::normalize(a.w * std::cos(r) + perp / pl * std::sin(r));
  // Float slack: widen a little so both inputs stay inside.
  return Cone{w, std::min(kPi, theta + 1e-5f)};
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
struct Cluster {
  Vec3 c;
  float r2;
  Vec3 w;
  float phi, cosO, cosE;
  bool twoSided;
};

inline float clusterImportance(const Cluster& b, const Vec3& p, const Vec3& n) {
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
  if (d2 <= r2) return b.phi / std::max(r2, 1e-30f);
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
  return imp;
}

}  // namespace

float emitterImportance(const EmitterBounds& b, const Vec3& p, const Vec3& n) {
  Vec3 half = 0.5f * (b.box.hi - b.box.lo);
  return clusterImportance(Cluster{b.box.centre(), glm::dot(half, half), b.w, b.phi, b.cosO, b.cosE, b.twoSided}, p, n);
}

struct EmitterTree::Prim {
  EmitterBounds b;
  Vec3 c;  // centroid
  uint32_t id;
};

namespace {

// The bounds of a set of prims: the union box, the summed power and a cone around the mean
// normal holding every prim's cone (two passes: the axis, then the widest angle from it).
template <typename P>
EmitterBounds boundsOf(const P* prims, size_t count) {
  EmitterBounds out;
  out.cosE = 1;
  Vec3 wsum(0);
  double phi = 0;
  for (size_t i = 0; i < count; ++i) {
    const EmitterBounds& b = prims[i].b;
    out.box.extend(b.box);
    phi += b.phi;
    wsum += b.w;
    out.cosE = std::min(out.cosE, b.cosE);
    out.twoSided = out.twoSided || b.twoSided;
  }
  out.phi = float(phi);
  float len = glm::length(wsum);
  if (!(len > 1e-4f * float(count))) {  // normals cancel out: every direction
    out.w = Vec3(0, 0, 1);
    out.cosO = -1;
    return out;
  }
  out.w = wsum / len;
  // The widest normal, found by its dot product (cheap) and measured accurately once.
  float minDot = 2, theta = 0;
  Vec3 widest = out.w;
  for (size_t i = 0; i < count; ++i) {
    const EmitterBounds& b = prims[i].b;
    float dt = glm::dot(out.w, b.w);
    if (b.cosO >= 1) {  // a single normal: only the angle to it
      if (dt < minDot) minDot = dt, widest = b.w;
    } else {
      theta = std::max(theta, angleBetween(out.w, b.w) + safeAcos(b.cosO));
    }
  }
  // 2e-6: the float rounding of the dot product that picked the widest (a normal within that of
  // it may be wider by that much).
  theta = std::max(theta, angleBetween(out.w, widest) + 2e-6f);
  out.cosO = theta >= kPi ? -1.0f : std::cos(std::min(kPi, theta + 1e-5f));
  return out;
}

}  // namespace

EmitterTree::Node EmitterTree::encode(const EmitterBounds& b) const {
  Node nd{};
  for (int a = 0; a < 3; ++a) {
    double ext = rootExtent_[a];
    if (ext > 0) {
      double lo = (double(b.box.lo[a]) - rootLo_[a]) / ext * 65535, hi = (double(b.box.hi[a]) - rootLo_[a]) / ext * 65535;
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

EmitterBounds EmitterTree::nodeBounds(size_t i) const {
  const Node& nd = nodes_[i];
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

__attribute__((always_inline)) inline float EmitterTree::importance(const Node& nd, const Vec3& p,
                                                                    const Vec3& n) const {
  // Decode only what the importance reads: the box's centre and half-diagonal, the axis and the
  // two cosines (the same values nodeBounds() gives, up to float rounding of the box).
  Vec3 qlo(nd.qlo[0], nd.qlo[1], nd.qlo[2]), qhi(nd.qhi[0], nd.qhi[1], nd.qhi[2]);
  Vec3 half = (qhi - qlo) * boxHalfStep_;
  Cluster cl{rootLo_ + (qlo + qhi) * boxHalfStep_, glm::dot(half, half), decodeOct(nd.octW), nd.phi,
             dequantCos(nd.qCosO & 0x7fff, 15), dequantCos(nd.qCosE, 16), (nd.qCosO & 0x8000) != 0};
  return clusterImportance(cl, p, n);
}

void EmitterTree::build(const std::vector<EmitterBounds>& lights) {
  nodes_.clear();
  trail_.assign(lights.size(), kNoTrail);
  lightCount_ = 0;
  depth_ = 0;
  std::vector<Prim> prims;
  prims.reserve(lights.size());
  Box3 root;
  for (size_t i = 0; i < lights.size(); ++i) {
    const EmitterBounds& b = lights[i];
    if (!(b.phi > 0) || !b.box.valid()) continue;
    prims.push_back(Prim{b, b.box.centre(), uint32_t(i)});
    root.extend(b.box);
  }
  lightCount_ = prims.size();
  if (prims.empty()) return;
  rootLo_ = root.lo;
  rootExtent_ = root.hi - root.lo;
  boxHalfStep_ = rootExtent_ * (0.5f / 65535);
  nodes_.resize(2 * prims.size() - 1);
  // Leaves deeper than 63 would overflow a path; below capDepth_ splits are balanced, so no
  // leaf lies deeper than capDepth_ + ceil(log2 n) <= 62.
  int logn = 0;
  while ((size_t(1) << logn) < prims.size()) ++logn;
  capDepth_ = std::max(0, 62 - logn);
  std::atomic<int> maxDepth{0};
  depthOut_ = &maxDepth;
  buildRange(prims.data(), prims.size(), 0, 0, 0);
  depth_ = maxDepth.load();
  depthOut_ = nullptr;
}

void EmitterTree::buildRange(Prim* prims, size_t count, uint32_t nodeIndex, int depth, uint64_t trail) {
  if (count == 1) {
    nodes_[nodeIndex] = encode(prims[0].b);
    nodes_[nodeIndex].child = kLeaf | prims[0].id;
    trail_[prims[0].id] = trail;
    int d = depthOut_->load(std::memory_order_relaxed);
    while (depth > d && !depthOut_->compare_exchange_weak(d, depth)) {
    }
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
    Cone cone;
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
        b.cone.w = l > 0 ? b.wsum / l : Vec3(0, 0, 1);
        b.cone.theta = l > 1e-4f * float(b.count) ? std::min(kPi, safeAcos(l / float(b.count)) + b.theta) : kPi;
      }
    auto sideCost = [](const Box3& box, double phi, const Cone& cone, float cosE) {
      return phi * orientationMeasure(cone.theta, safeAcos(cosE)) * surfaceArea(box);
    };
    for (int a = 0; a < 3; ++a) {
      if (!(cext[a] > 0)) continue;
      // Costs of the left side [0, s] and the right side [s + 1, 11] for each split s.
      double left[kBuckets - 1];
      {
        Box3 box;
        double phi = 0;
        Cone cone{Vec3(0, 0, 1), -1};
        float cosE = 1;
        for (int s = 0; s < kBuckets - 1; ++s) {
          const Bucket& b = bk[a][s];
          if (b.count) {
            box.extend(b.box), phi += b.phi, cosE = std::min(cosE, b.cosE);
            cone = cone.theta < 0 ? b.cone : coneUnion(cone, b.cone);
          }
          left[s] = phi > 0 ? sideCost(box, phi, cone, cosE) : 0;
        }
      }
      Box3 box;
      double phi = 0;
      Cone cone{Vec3(0, 0, 1), -1};
      float cosE = 1;
      size_t rightCount = 0;
      for (int s = kBuckets - 2; s >= 0; --s) {
        const Bucket& b = bk[a][s + 1];
        if (b.count) {
          box.extend(b.box), phi += b.phi, cosE = std::min(cosE, b.cosE), rightCount += b.count;
          cone = cone.theta < 0 ? b.cone : coneUnion(cone, b.cone);
        }
        if (rightCount == 0 || rightCount == count) continue;
        double cost = (left[s] + (phi > 0 ? sideCost(box, phi, cone, cosE) : 0)) * (maxExt / std::max(ext[a], 1e-30f));
        if (cost < bestCost) bestCost = float(cost), bestAxis = a, bestSplit = s;
      }
    }
  };
  // Nodes of a few lights (three quarters of all nodes) are split at the median of their widest
  // centroid axis: binning them would cost more than it could gain.
  if (depth < capDepth_ && count > 4) evaluateSplits();
  size_t mid;
  if (bestAxis >= 0) {
    int a = bestAxis;
    Prim* m = std::partition(prims, prims + count, [&](const Prim& p) { return bucketOf(p, a) <= bestSplit; });
    mid = size_t(m - prims);
  } else {
    mid = 0;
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
  uint64_t bit = depth < 64 ? uint64_t(1) << depth : 0;
  auto goLeft = [&] { buildRange(prims, mid, nodeIndex + 1, depth + 1, trail); };
  auto goRight = [&] { buildRange(prims + mid, count - mid, second, depth + 1, trail | bit); };
  if (count > 8192) {
    tbb::parallel_invoke(goLeft, goRight);
  } else {
    goLeft();
    goRight();
  }
}

bool EmitterTree::sample(const Vec3& p, const Vec3& n, double u, uint32_t* light, float* pmf) const {
  if (nodes_.empty()) return false;
  size_t i = 0;
  double pr = 1;
  while (!(nodes_[i].child & kLeaf)) {
    size_t c0 = i + 1, c1 = nodes_[i].child;
    // The far grandchildren are the likely cache misses of the next step: ask for them now.
    if (!(nodes_[c0].child & kLeaf)) __builtin_prefetch(&nodes_[nodes_[c0].child]);
    if (!(nodes_[c1].child & kLeaf)) __builtin_prefetch(&nodes_[nodes_[c1].child]);
    float a = importance(nodes_[c0], p, n), b = importance(nodes_[c1], p, n);
    if (!(a + b > 0)) return false;
    double p0 = double(a) / (double(a) + double(b));
    if (u < p0) {
      u /= p0, pr *= p0, i = c0;
    } else {
      u = (u - p0) / (1 - p0), pr *= 1 - p0, i = c1;
    }
    u = std::min(u, 1 - 0x1p-53);
  }
  *light = nodes_[i].child & ~kLeaf;
  *pmf = float(pr);
  return pr > 0;
}

float EmitterTree::pmf(const Vec3& p, const Vec3& n, uint32_t light) const {
  if (light >= trail_.size() || trail_[light] == kNoTrail) return 0;
  uint64_t t = trail_[light];
  size_t i = 0;
  double pr = 1;
  for (int depth = 0; !(nodes_[i].child & kLeaf); ++depth) {
    size_t c0 = i + 1, c1 = nodes_[i].child;
    // The far grandchildren are the likely cache misses of the next step: ask for them now.
    if (!(nodes_[c0].child & kLeaf)) __builtin_prefetch(&nodes_[nodes_[c0].child]);
    if (!(nodes_[c1].child & kLeaf)) __builtin_prefetch(&nodes_[nodes_[c1].child]);
    float a = importance(nodes_[c0], p, n), b = importance(nodes_[c1], p, n);
    if (!(a + b > 0)) return 0;
    double p0 = double(a) / (double(a) + double(b));
    if (t >> depth & 1) pr *= 1 - p0, i = c1;
    else pr *= p0, i = c0;
  }
  return float(pr);
}

}  // namespace vslcuts
