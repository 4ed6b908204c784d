// Light tree structure, conservative cut bounds (randomized, against the exact contribution of
// every light of random clusters) and the cut's error guarantee against brute force.
#include "manylight/lightcut.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <functional>
#include <memory>

#include "core/sampling.h"
#include "image/metrics.h"
#include "integrator/methods.h"
#include "integrator/render.h"
#include "integrator/run_report.h"
#include "manylight/emitter_samples.h"
#include "manylight/group_cut.h"
#include "manylight/vsl.h"
#include "scene/builtin.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

ReflectionBsdf randomBsdf(Rng& rng) {
  float u = rng.uniform();
  float a = 0.02f + 0.6f * rng.uniform(), b = 0.02f + 0.6f * rng.uniform();
  if (u < 0.3f) return ReflectionBsdf::lambert(Spectrum(rng.uniform(), rng.uniform(), rng.uniform()));
  if (u < 0.5f) return ReflectionBsdf::metalRough(Spectrum(0.9f), 1.0f, a, a, Spectrum(0.04f), 1.0f);
  if (u < 0.65f) return ReflectionBsdf::metalRough(Spectrum(0.5f, 0.4f, 0.3f), 0.0f, a, b, Spectrum(0.04f), 1.0f);
  // A thin wall's transmission as the many-light methods see it: the mirrored half, Fresnel
  // T (1 - F), with F90 = 1 or (KHR_materials_specular 0.5) F90 = 0.5.
  if (u < 0.75f)
    return SurfaceBsdf::gltf(Spectrum(0.9f, 0.7f, 0.5f), 0.0f, a, b, Spectrum(u < 0.7f ? 0.04f : 0.02f),
                             u < 0.7f ? 1.0f : 0.5f, 1.0f)
        .transmissionMirrored();
  return ReflectionBsdf::ward(Spectrum(0.1f), Spectrum(0.6f), a, b);
}

Vec3 randomDir(Rng& rng) { return sampleUniformSphere(Vec2(rng.uniform(), rng.uniform())); }

// One of the six axis directions, as the walls, floors and ceilings of real rooms face.
Vec3 axisDir(Rng& rng) {
  Vec3 w(0);
  w[std::min(int(3 * rng.uniform()), 2)] = rng.uniform() < 0.5f ? -1.0f : 1.0f;
  return w;
}

Vec3 randomUpper(Rng& rng) {
  Vec3 w = sampleCosineHemisphere(Vec2(rng.uniform(), rng.uniform()));
  w.z = std::max(w.z, 0.02f);
  return glm::normalize(w);
}

// A random cluster: lights in a box of size `extent` around `centre`, normals within a cone.
// A room-like cluster has every normal an axis direction or its exact opposite (a floor and a
// ceiling, two opposite walls): the cones' degenerate case.
std::vector<VirtualLight> randomCluster(Rng& rng, int n, const Vec3& centre, float extent, float rMin, float rMax,
                                        bool room = false) {
  Vec3 axis = randomDir(rng);
  float spread = rng.uniform() * 2.0f;
  Vec3 roomAxis(0, 0, 1), roomOther(0, 0, 1);
  if (room) roomAxis = axisDir(rng), roomOther = rng.uniform() < 0.5f ? -roomAxis : axisDir(rng);
  std::vector<VirtualLight> ls(n);
  for (VirtualLight& l : ls) {
    l.p = centre + extent * (Vec3(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5f);
    Vec3 nrm = room ? (rng.uniform() < 0.5f ? roomAxis : roomOther) : glm::normalize(axis + spread * randomDir(rng));
    l.frame = Frame::fromNormal(nrm);
    l.ng = nrm;
    l.wIn = randomUpper(rng);
    l.bsdf = randomBsdf(rng);
    l.flux = Spectrum(rng.uniform() + 0.01f, rng.uniform() + 0.01f, rng.uniform() + 0.01f);
    l.radius = rMin + (rMax - rMin) * rng.uniform();
    l.depth = 1;
  }
  return ls;
}

// The exact VSL contribution by dense quadrature of the cone integral (no visibility).
Spectrum vslQuadrature(const VirtualLight& l, const Vec3& x, const Frame& fx, const ReflectionBsdf& bx, const Vec3& wo,
                       int n) {
  VslCone cone = vslCone(x, fx.n, l.p, l.radius);
  Frame cf = Frame::fromNormal(cone.axis);
  double thetaMax = cone.inside ? kPi / 2 : std::asin(std::min(1.0, cone.sinMax));
  glm::dvec3 sum(0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double th = (i + 0.5) * thetaMax / n, ph = (j + 0.5) * 2 * kPi / n;
      Vec3 w =
          cf.toWorld(Vec3(float(std::sin(th) * std::cos(ph)), float(std::sin(th) * std::sin(ph)), float(std::cos(th))));
      Vec3 wx = fx.toLocal(w), wl = l.frame.toLocal(-w);
      if (wx.z <= 0 || wl.z <= 0) continue;
      sum += glm::dvec3(bx.eval(wo, wx) * l.bsdf.eval(l.wIn, wl) * (wx.z * wl.z)) * std::sin(th);
    }
  double dOmega = (thetaMax / n) * (2 * kPi / n);
  return l.flux * Spectrum(sum * dOmega / (kPi * double(l.radius) * l.radius));
}

// Quadrature points per axis for vslQuadrature to resolve the sharper of two lobes: a midpoint
// rule of 64 x 64 steps by 5 degrees in phi, which a lobe of alpha 0.02 falls between (one Ward
// lobe of alpha 0.07 x 0.02 came out 1.5x its converged value there).
int quadratureSize(const ReflectionBsdf& a, const ReflectionBsdf& b) {
  auto sharpness = [](const ReflectionBsdf& f) {
    return f.model == BsdfModel::Diffuse ? 1.0f : std::min(f.alphaX, f.alphaY);
  };
  // About 6 steps across the lobe's width alpha (in radians), 64 to 256.
  return std::clamp(16 * int(0.4f / std::min(sharpness(a), sharpness(b))), 64, 256);
}

// The lights under a node reference (stored, rebuilt or a light).
void collectLights(const LightTree& t, int32_t ref, std::vector<uint32_t>& out) {
  if (LightTree::isLeaf(ref)) {
    out.push_back(t.lightOf(ref));
    return;
  }
  LightTreeNode n = t.nodeFor(ref);
  collectLights(t, n.child[0], out);
  collectLights(t, n.child[1], out);
}

// Every node reference of a tree: its stored and rebuilt inner nodes and its lights (whose
// bounds as a node of their own the group cut uses against sets of receivers).
std::vector<int32_t> allRefs(const LightTree& t) { return t.allRefs(); }

// Shading points of random camera rays through a 64x64 image that have a non-delta lobe facing
// the camera: at most `count` of `tries` rays.
struct TestPoint {
  SurfaceInteraction si;
  Frame frame;
  ReflectionBsdf bsdf;
  Vec3 wo;
};
std::vector<TestPoint> randomShadingPoints(const Scene& scene, Rng& rng, int tries, int count) {
  std::vector<TestPoint> out;
  for (int k = 0; k < tries && int(out.size()) < count; ++k) {
    Ray r = scene.camera.generateRay(64 * rng.uniform(), 64 * rng.uniform(), 64, 64);
    TestPoint sp;
    if (!scene.intersect(r, &sp.si)) continue;
    sp.bsdf = scene.bsdf(sp.si, &sp.frame).reflection();
    sp.wo = sp.frame.toLocal(-r.d);
    if (sp.wo.z > 0 && sp.bsdf.hasNonDelta()) out.push_back(sp);
  }
  return out;
}

}  // namespace

TEST(Bounds, BoxCosineIsAnUpperBound) {
  Rng rng(11, 3);
  for (int k = 0; k < 20000; ++k) {
    Box3 b;
    Vec3 c = 3.0f * randomDir(rng) * rng.uniform();
    b.extend(c);
    b.extend(c + Vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0f);
    Vec3 x(0), axis = randomDir(rng);
    float ub = boxCosineBound(b, x, axis), ubT = boxCosineBoundToward(b, x, axis);
    for (int s = 0; s < 8; ++s) {
      Vec3 p = glm::mix(b.lo, b.hi, Vec3(rng.uniform(), rng.uniform(), rng.uniform()));
      Vec3 v = p - x;
      float l = glm::length(v);
      if (l == 0) continue;
      ASSERT_GE(ub + 1e-5f, glm::dot(v / l, axis));
      ASSERT_GE(ubT + 1e-5f, glm::dot(-v / l, axis));
    }
  }
}

// A random unit direction within angle gamma of unit axis c (every fourth one on the boundary).
Vec3 inCap(Rng& rng, const Vec3& c, float gamma, bool boundary) {
  // By angle, not by cosine: 1 - cos(gamma) is lost in float for tiny caps.
  Frame f = Frame::fromNormal(c);
  float th = boundary ? gamma : gamma * std::sqrt(rng.uniform()), phi = 2 * kPi * rng.uniform();
  float s = std::sin(th);
  return glm::normalize(f.toWorld(Vec3(s * std::cos(phi), s * std::sin(phi), std::cos(th))));
}

// stretchedCapMin never exceeds P(h) = h^T diag(1/ax^2, 1/ay^2, 1) h inside its cap, including
// alphas of 1 and above; and it is not trivial: for narrow caps away from the normal it is
// within 10% of the smallest sampled P.
TEST(Bounds, StretchedCapMinIsALowerBound) {
  Rng rng(21, 1);
  const float alphas[] = {0.02f, 0.1f, 0.4f, 0.9f, 1.0f, 1.5f};
  int tight = 0, narrow = 0;
  for (int k = 0; k < 20000; ++k) {
    float ax = alphas[k % 6], ay = alphas[(k / 6) % 6];
    Vec3 c = randomDir(rng);
    float gamma = (k % 3 == 0 ? 0.05f : 1.5f) * rng.uniform();
    float lb = stretchedCapMin(c, gamma, ax, ay);
    double minP = kInf;
    for (int s = 0; s < 64; ++s) {
      Vec3 h = inCap(rng, c, gamma, s % 4 == 0);
      double p = sqr(h.x / ax) + sqr(h.y / ay) + double(h.z) * h.z;
      minP = std::min(minP, p);
      ASSERT_LE(lb, p * (1 + 1e-3)) << "alphas " << ax << " " << ay << " gamma " << gamma;
    }
    if (gamma < 0.05f && ax < 1 && ay < 1 && std::abs(c.z) < 0.9f) {
      ++narrow;
      tight += lb >= 0.9 * minP;
    }
  }
  EXPECT_GT(narrow, 500);
  EXPECT_GE(tight, narrow * 95 / 100);
}

// BoxView's half-angle bounds against sampled box points: the smallest angle from an axis to
// the box, less a cone half-angle beta, is never under-estimated by more than rounding, the
// largest angle plus beta never over-estimated, including axes within 1e-3 rad of the box
// (where float acos loses digits); for tiny far boxes the bound is within 1e-4 rad of the truth.
TEST(Bounds, BoxViewAngleBoundsHold) {
  Rng rng(23, 1);
  int tightChecked = 0;
  for (int k = 0; k < 20000; ++k) {
    bool tiny = k % 2 == 0;
    Vec3 c = (1.0f + 4.0f * rng.uniform()) * randomDir(rng);
    Box3 b;
    b.extend(c);
    b.extend(c + Vec3(rng.uniform(), rng.uniform(), rng.uniform()) * (tiny ? 1e-4f : 1.0f));
    Vec3 x(0);
    BoxView v = BoxView::of(b, x);
    Vec3 towardBox = glm::normalize(0.5f * (b.lo + b.hi) - x);
    // Axes near the box direction (1e-3 rad off) and random ones; half of them "toward".
    Vec3 axis = k % 4 < 2 ? glm::normalize(towardBox + 1e-3f * randomDir(rng)) : randomDir(rng);
    bool toward = k % 3 == 0;
    if (toward) axis = -axis;
    float beta = k % 5 == 0 ? 0.3f * rng.uniform() : 0.0f;
    DirCone cone{axis, std::cos(beta), beta, std::sin(beta)};
    HalfAngle lo = v.halfMinAngle(cone, toward);
    float cosHi = v.cosHalfMaxAngle(cone, toward);
    double minTrue = kPi, maxTrue = 0;
    for (int s = 0; s < 32; ++s) {
      Vec3 p = glm::mix(b.lo, b.hi, Vec3(rng.uniform(), rng.uniform(), rng.uniform()));
      glm::dvec3 w = glm::normalize(glm::dvec3(toward ? x - p : p - x));
      double ang = std::atan2(glm::length(glm::cross(w, glm::dvec3(axis))), glm::dot(w, glm::dvec3(axis)));
      minTrue = std::min(minTrue, ang);
      maxTrue = std::max(maxTrue, ang);
    }
    double deltaTrue = std::max(0.0, minTrue - beta);
    ASSERT_LE(lo.t, sqr(std::tan(0.5 * deltaTrue)) * (1 + 1e-5) + 1e-14)
        << k << " beta " << beta << " min " << minTrue << " gamma " << v.gamma() << " A "
        << std::acos(double(glm::dot(axis, v.dir))) << " toward " << toward;
    if (maxTrue + beta < kPi) {
      ASSERT_LE(cosHi, std::cos(0.5 * (maxTrue + beta)) + 1e-6) << k;
    }
    if (tiny && !v.inside) {
      ++tightChecked;
      double deltaBound = 2 * std::atan(std::sqrt(double(lo.t)));
      EXPECT_NEAR(deltaBound, deltaTrue, 1e-4) << k << " toward " << toward << " beta " << beta << " true " << deltaTrue
                                               << " gamma " << v.gamma() << " bound " << deltaBound << " lo.t " << lo.t;
    }
  }
  EXPECT_GT(tightChecked, 5000);
}

// Every half vector normalize(wo + wi) for wi in the cone lies in halfVectorCone's cone.
TEST(Bounds, HalfVectorConeContainsHalfVectors) {
  Rng rng(22, 1);
  int used = 0;
  for (int k = 0; k < 20000; ++k) {
    Vec3 wo = randomDir(rng), a = randomDir(rng);
    float gamma = 0.6f * rng.uniform();
    Vec3 axis;
    float half;
    if (!halfVectorCone(wo, a, gamma, &axis, &half)) continue;
    ++used;
    for (int s = 0; s < 16; ++s) {
      Vec3 h = glm::normalize(wo + inCap(rng, a, gamma, s % 2 == 0));
      ASSERT_GE(glm::dot(h, axis), std::cos(half) - 1e-5f);
    }
  }
  EXPECT_GT(used, 5000);
}

TEST(Bounds, MergedConesContainBoth) {
  Rng rng(12, 3);
  for (int k = 0; k < 20000; ++k) {
    // Random axes, axis directions, and (one in four) b's axis exactly opposite a's.
    Vec3 wa = k % 3 == 0 ? axisDir(rng) : randomDir(rng);
    Vec3 wb = k % 4 == 0 ? -wa : (k % 3 == 0 ? axisDir(rng) : randomDir(rng));
    DirCone a{wa, k % 5 == 0 ? 1.0f : 1 - 2 * rng.uniform()}, b{wb, k % 7 == 0 ? 1.0f : 1 - 2 * rng.uniform()};
    DirCone m = merge(a, b);
    for (const DirCone& c : {a, b}) {
      // A direction on the boundary of c must be inside m.
      Vec3 w = inCap(rng, c.axis, safeAcos(c.cosTheta), true);
      ASSERT_GE(glm::dot(w, m.axis), m.cosTheta - 1e-4f) << k;
    }
  }
}

// The regression of opposite axes (a floor's and a ceiling's normals): the union of +y and -y
// once came out as +y with half-angle pi/2, which excludes -y. Every pair of axis directions,
// as single directions and as narrow cones: both inside, and no wider than the tight answer
// (half the angle between the axes plus the half-angles).
TEST(Bounds, AxisAlignedAndOppositeConesMerge) {
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      for (float half : {0.0f, 0.01f, 0.3f}) {
        Vec3 wa(0), wb(0);
        wa[i % 3] = i < 3 ? 1.0f : -1.0f;
        wb[j % 3] = j < 3 ? 1.0f : -1.0f;
        DirCone a = DirCone::withAngle(wa, half), b = DirCone::withAngle(wb, half);
        DirCone m = merge(a, b);
        for (const DirCone& c : {a, b})
          EXPECT_LE(angleBetween(c.axis, m.axis) + c.angle(), m.angle() + 1e-5f)
              << "axes " << i << " " << j << " half-angle " << half;
        float tight = std::min(kPi, 0.5f * angleBetween(wa, wb) + half);
        EXPECT_LE(m.angle(), tight + 1e-3f) << "axes " << i << " " << j << " half-angle " << half;
      }
}

// The same for narrow cones of nearly parallel axes (1e-3 rad and below), measured by angle:
// their float cosines are 1, so the merge must work with angles to stay conservative.
TEST(Bounds, NarrowMergedConesContainBoth) {
  Rng rng(24, 1);
  for (int k = 0; k < 20000; ++k) {
    Vec3 base = randomDir(rng);
    DirCone a = DirCone::of(glm::normalize(base + 1e-3f * randomDir(rng)));
    DirCone b = DirCone::of(glm::normalize(base + 1e-3f * randomDir(rng)));
    if (k % 2) a = merge(a, DirCone::of(glm::normalize(base + 1e-3f * randomDir(rng))));
    DirCone m = merge(a, b);
    for (const DirCone& c : {a, b}) {
      Vec3 w = inCap(rng, c.axis, c.angle(), true);
      ASSERT_LE(angleBetween(w, m.axis), m.angle() + 2e-6f) << k;
    }
  }
}

// One randomized population of (cluster node, shading point) pairs: random clusters, shading
// points outside, inside the box, inside spheres and grazing, random materials (sharp, grazing,
// anisotropic, Ward and GGX, metal and dielectric). `visit` gets each node's bound terms and the
// summed exact luminance of its lights (VSL: dense quadrature of the cone integral).
struct BoundCase {
  NodeBoundTerms terms;
  double exact;
  bool insideBox, anisotropicReceiver;
};
void forEachBoundCase(int trials, uint64_t seed, const std::function<void(const BoundCase&)>& visit,
                      int* insideSphere = nullptr) {
  Rng rng(seed, 5);
  // After the `trials` random ones, a third as many of room-like clusters.
  for (int trial = 0; trial < trials + trials / 3; ++trial) {
    bool spherical = trial % 2 == 1, room = trial >= trials;
    std::vector<VirtualLight> ls;
    Vec3 x(0), wo;
    Frame fx;
    ReflectionBsdf bx;
    if (!room && trial % 8 == 3) {
      // Where the sphere's albedo terms are tight: spheres of radius h/2 at height h over x
      // (cones of 30 degrees), facing x; either a sharp mirror-like receiver under Lambertian
      // lights (rho_x M_l binds) or a Lambertian receiver under sharp lights aimed at it
      // (rho_l M_x binds).
      bool sharpReceiver = (trial / 8) % 2 == 0;
      float h = 0.5f + 1.5f * rng.uniform();
      fx = Frame::fromNormal(Vec3(0, 0, 1));
      wo = Vec3(0, 0, 1);
      ReflectionBsdf sharp = ReflectionBsdf::metalRough(Spectrum(1.0f), 1.0f, 0.05f, 0.05f, Spectrum(0.04f), 1.0f);
      bx = sharpReceiver ? sharp : ReflectionBsdf::lambert(Spectrum(0.7f));
      ls.resize(8);
      for (VirtualLight& l : ls) {
        l.p = Vec3(0.01f * h * (rng.uniform() - 0.5f), 0.01f * h * (rng.uniform() - 0.5f), h);
        l.frame = Frame::fromNormal(Vec3(0, 0, -1));
        l.ng = l.frame.n;
        l.wIn = Vec3(0, 0, 1);
        l.bsdf = sharpReceiver ? ReflectionBsdf::lambert(Spectrum(0.8f)) : sharp;
        l.flux = Spectrum(0.5f + rng.uniform());
        l.radius = 0.5f * h;
        l.depth = 1;
      }
    } else {
      float extent = 0.05f + rng.uniform();
      Vec3 centre = Vec3(0, 0, 0.2f + 2.0f * rng.uniform()) + 0.5f * randomDir(rng);
      ls = randomCluster(rng, 8, centre, extent, 0.01f, spherical ? 0.4f : 0.0f, room);
      if (trial % 5 == 0) x = ls[0].p + Vec3(0.3f * ls[0].radius);  // near / inside a sphere
      if (trial % 7 == 0) x = centre;                               // inside the box
      fx = Frame::fromNormal(trial % 3 == 0 ? glm::normalize(Vec3(1, 0, 0.05f)) : randomUpper(rng));
      wo = randomUpper(rng);
      bx = randomBsdf(rng);
    }
    // Every node stored, stored above rebuilt subtrees of up to 4, or all rebuilt (8 lights).
    const int rebuiltSubtreeLights[] = {1, 4, kDefaultRebuiltSubtreeLights};
    LightTree tree(ls, 5.0f, uint64_t(trial), LightTreeBuild::TopDown, rebuiltSubtreeLights[(trial / 2) % 3]);
    CutPoint pt{x, fx, wo, &bx};
    ReceiverBound rb = receiverBound(pt);
    std::vector<float> exact(ls.size());
    for (size_t i = 0; i < ls.size(); ++i)
      exact[i] = luminance(spherical ? vslQuadrature(ls[i], x, fx, bx, wo, quadratureSize(ls[i].bsdf, bx))
                                     : vplContribution(ls[i], x, fx, bx, wo));
    for (int32_t ref : allRefs(tree)) {
      std::vector<uint32_t> members;
      collectLights(tree, ref, members);
      double sum = 0;
      for (uint32_t m : members) sum += exact[m];
      LightTreeNode node = tree.nodeFor(ref);
      visit(BoundCase{nodeBoundTerms(node, rb), sum, node.box.distance2(x) == 0, rb.anisotropic});
    }
    if (insideSphere)
      for (const VirtualLight& l : ls)
        if (glm::length(l.p - x) < l.radius && spherical) ++*insideSphere;
  }
}

// The population of forEachBoundCase(1200, 13) that the bound tests share, computed once.
struct BoundPopulation {
  std::vector<BoundCase> cases;
  int insideSphere = 0;
};
const BoundPopulation& boundPopulation() {
  static const BoundPopulation pop = [] {
    BoundPopulation p;
    forEachBoundCase(
        1200, 13, [&](const BoundCase& c) { p.cases.push_back(c); }, &p.insideSphere);
    return p;
  }();
  return pop;
}

bool holds(float bound, double exact) { return double(bound) * (1 + 1e-3) + 1e-12 >= exact; }

// Every node's bound is at least the summed exact luminance of its lights.
TEST(Bounds, NodeBoundsAreConservative) {
  int checked = 0, insideBox = 0, aniso = 0;
  const BoundPopulation& pop = boundPopulation();
  for (const BoundCase& c : pop.cases) {
    ASSERT_TRUE(holds(c.terms.combine(), c.exact)) << "bound " << c.terms.combine() << " exact " << c.exact;
    insideBox += c.insideBox;
    aniso += c.anisotropicReceiver;
    ++checked;
  }
  const int insideSphere = pop.insideSphere;
  EXPECT_GT(checked, 12000);
  EXPECT_GT(insideBox, 10);
  EXPECT_GT(insideSphere, 3);
  EXPECT_GT(aniso, 2000);
}

// The bounds are not loose by construction: scaling any one factor down by 20% breaks the bound
// for some node of the same population (m, g and e in the product term; the receiver albedo and
// the area-weighted emission in the second sphere term; the area-weighted light albedo in the
// third), and so does scaling m on anisotropic receivers alone (the two-alpha bound).
TEST(Bounds, EveryFactorIsNeeded) {
  const char* names[] = {
      "m", "g", "e", "rhoX", "eArea", "albedoArea", "m (anisotropic receivers)", "the normals' diffuse joint"};
  const std::vector<BoundCase>& cases = boundPopulation().cases;
  for (int f = 0; f < 8; ++f) {
    int broken = 0;
    for (const BoundCase& c : cases) {
      if (f == 6 && !c.anisotropicReceiver) continue;
      NodeBoundTerms t = c.terms;
      float* factor[] = {&t.mD, &t.g, &t.eD, &t.rhoX, &t.eArea, &t.albedoArea, &t.mD, &t.jointDD};
      *factor[f] *= 0.8f;
      if (f == 0 || f == 6) t.mG *= 0.8f;  // m = mD + mG
      if (f == 2) t.eG *= 0.8f;            // e = eD + eG
      if (!holds(t.combine(), c.exact)) ++broken;
    }
    EXPECT_GT(broken, 0) << "scaling " << names[f] << " by 0.8 never breaks the bound";
  }
}

// The bounds through the normals' gap, alone: with every other way to the bound taken out, the
// node bound g x normalJoint (every lobe, two branches) and the product with jointDD in place of
// mD eD still cover every node of the population, and both bind (are below the rest) on a
// share of it. normalJoint is a sum of two branches, each a bound of the directions on its
// side, so it is up to 2x its larger branch by construction: it must be within 2.5x of the
// exact sum somewhere (scaling it by 0.4 breaks it), which shows it is not loose beyond that.
TEST(Bounds, FacingBoundsHoldAloneAndBind) {
  int withNormalJoint = 0, normalBinds = 0, ddBinds = 0, normalTight = 0;
  for (const BoundCase& c : boundPopulation().cases) {
    const NodeBoundTerms& t = c.terms;
    float product = t.g * (t.mD + t.mG) * (t.eD + t.eG);
    if (t.normalJoint < kInf) {
      ++withNormalJoint;
      ASSERT_TRUE(holds(t.g * t.normalJoint, c.exact))
          << "normal joint " << t.g * t.normalJoint << " exact " << c.exact;
      normalBinds += t.g * t.normalJoint < product;
      normalTight += !holds(0.4f * t.g * t.normalJoint, c.exact);
    }
    if (t.jointDD < kInf) {
      float dd = t.g * (t.jointDD + t.mD * t.eG + t.mG * (t.eD + t.eG));
      ASSERT_TRUE(holds(dd, c.exact)) << "diffuse joint " << dd << " exact " << c.exact;
      ddBinds += dd < product;
    }
  }
  EXPECT_GT(withNormalJoint, 2000);
  EXPECT_GT(normalBinds, 100);
  EXPECT_GT(ddBinds, 1000);
  EXPECT_GT(normalTight, 0);
}

// facingGap: for random cones and directions w, angle(w, cone a) + angle(-w, cone b) is at least
// the gap (each angle to the nearest direction of its cone); and it is tight: for directions on
// the great circle between the axes, the sum is within 1e-3 rad of it.
TEST(Bounds, FacingGapIsALowerBound) {
  Rng rng(31, 2);
  int tight = 0, positive = 0;
  for (int k = 0; k < 20000; ++k) {
    float ba = k % 3 == 0 ? 0.0f : 0.8f * rng.uniform(), bb = k % 5 == 0 ? 0.0f : 0.8f * rng.uniform();
    DirCone a{randomDir(rng), std::cos(ba), ba, std::sin(ba)}, b{randomDir(rng), std::cos(bb), bb, std::sin(bb)};
    if (k % 4 == 0) b.axis = glm::normalize(-a.axis + 0.05f * randomDir(rng));  // nearly facing away
    float gap = facingGap(a, b);
    if (gap <= 0) continue;
    ++positive;
    auto coneAngle = [](const Vec3& w, const DirCone& c) {
      return std::max(0.0f, angleBetween(w, c.axis) - c.angle());
    };
    for (int s = 0; s < 16; ++s) {
      Vec3 w = randomDir(rng);
      ASSERT_GE(coneAngle(w, a) + coneAngle(-w, b), gap - 1e-5f) << k;
    }
    // On the arc from a's axis to -b's axis the sum is angle(a, -b) less both half-angles.
    Vec3 w = glm::normalize(glm::mix(a.axis, -b.axis, rng.uniform()));
    tight += std::abs(coneAngle(w, a) + coneAngle(-w, b) - gap) < 1e-3f;
  }
  EXPECT_GT(positive, 6000);
  EXPECT_GT(tight, positive / 4);
}

// maskingFactor bounds G2(wo, wi) / G1(wo) for GGX over incident directions at least theta
// from the normal (given as cos theta) (anisotropic alphas, any azimuth), is 0 below the horizon, and is tight: at
// theta along the smaller alpha's axis with the largest Lambda(wo) it is the ratio itself.
TEST(Bounds, MaskingFactorBoundsTheShadowing) {
  Rng rng(32, 3);
  int tight = 0;
  for (int k = 0; k < 20000; ++k) {
    float ax = 0.01f + 0.99f * rng.uniform(), ay = k % 2 ? ax : 0.01f + 0.99f * rng.uniform();
    GgxDistribution d{ax, ay};
    Vec3 wo = randomUpper(rng);
    GlossyLobe g;
    g.ggxNorm = 1, g.ggxAlpha = std::max(ax, ay);
    g.ggxLambdaMax = d.lambda(wo), g.ggxAlphaMin = std::min(ax, ay);
    float theta = 0.5f * kPi * rng.uniform();
    float bound = maskingFactor(g, std::cos(theta));
    for (int s = 0; s < 8; ++s) {
      float th = theta + (0.5f * kPi - theta) * rng.uniform(), ph = 2 * kPi * rng.uniform();
      Vec3 wi(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
      if (wi.z <= 0) continue;
      ASSERT_LE(d.G2(wo, wi) / d.G1(wo), bound * (1 + 1e-4f) + 1e-7f) << k;
    }
    // Along the smaller alpha's axis at exactly theta: the bound's own configuration.
    Vec3 wi = ax <= ay ? Vec3(std::sin(theta), 0, std::cos(theta)) : Vec3(0, std::sin(theta), std::cos(theta));
    if (wi.z > 1e-3f && d.G2(wo, wi) / d.G1(wo) > 0.8f * bound + 1e-6f) ++tight;
  }
  EXPECT_GT(tight, 15000);
  GlossyLobe g;
  g.ggxNorm = 1, g.ggxAlpha = 0.3f, g.ggxLambdaMax = 0.1f, g.ggxAlphaMin = 0.3f;
  EXPECT_EQ(maskingFactor(g, 0.0f), 0.0f);
  EXPECT_EQ(maskingFactor(g, -0.4f), 0.0f);
  EXPECT_EQ(maskingFactor(g, 1.0f), 1.0f);
}

// The scene's emitters as tree lights (--direct cut): point lights (normal cone the whole
// sphere), spot lights (the cone of their outer angle) and directional lights (a stand-in 10^3
// diagonals away in a box of half a diagonal, weighed by R^2) mixed with surface lights, VPL and
// VSL trees, receivers anywhere in the scene's box: every node's bound is at least the summed
// exact contribution of its lights (emitterContribution for the emitters). And the leaves are
// tight where nothing is lost to a cone: a point light or a spot (inside its inner cone) at a
// Lambertian receiver is bounded to rounding, a directional light within 1%.
TEST(Bounds, EmitterLightBoundsAreConservativeAndLeavesTight) {
  const Vec3 half(1.5f);  // the scene box [-1.5, 1.5]^3, centre 0
  const float diag = 2 * glm::length(half), far = farLightDistance(diag);
  Rng rng(2026, 11);
  int checked = 0, withDirectional = 0, pointLeaves = 0, farLeaves = 0;
  for (int trial = 0; trial < 600; ++trial) {
    bool spherical = trial % 2 == 1;
    std::vector<VirtualLight> ls;
    if (trial % 3 != 0)
      ls = randomCluster(rng, 4, Vec3(0.5f * rng.uniform()), 0.2f + rng.uniform(), 0.01f, spherical ? 0.3f : 0.0f);
    for (int k = 0; k < 6; ++k) {
      VirtualLight l;
      float u = rng.uniform();
      l.emitter = u < 0.35f ? EmitterKind::Point : u < 0.7f ? EmitterKind::Spot : EmitterKind::Directional;
      Vec3 n = randomDir(rng);
      l.frame = Frame::fromNormal(n);
      l.wIn = Vec3(0, 0, 1);
      l.bsdf = ReflectionBsdf::lambert(Spectrum(1));
      l.flux = Spectrum(rng.uniform() + 0.01f, rng.uniform() + 0.01f, rng.uniform() + 0.01f) * float(kPi);
      l.ng = Vec3(0);
      l.p = (2.0f * Vec3(rng.uniform(), rng.uniform(), rng.uniform()) - 1.0f) * half;
      if (l.emitter == EmitterKind::Spot) {
        float outer = 0.1f + 1.4f * rng.uniform();
        l.wIn = Vec3(std::cos(outer * rng.uniform()), std::cos(outer), 0);
      } else if (l.emitter == EmitterKind::Directional) {
        l.p = -n * far;
      }
      ls.push_back(l);
    }
    const int rebuiltSubtreeLights[] = {1, 4, kDefaultRebuiltSubtreeLights};  // stored, mixed, mostly rebuilt
    LightTree tree(ls, diag, uint64_t(trial), LightTreeBuild::TopDown, rebuiltSubtreeLights[(trial / 2) % 3]);
    ShadingPoint x;
    x.si.p = (2.0f * Vec3(rng.uniform(), rng.uniform(), rng.uniform()) - 1.0f) * half;
    x.frame = Frame::fromNormal(randomDir(rng));
    x.wo = randomUpper(rng);
    x.bsdf = trial % 4 == 0 ? ReflectionBsdf::lambert(Spectrum(0.8f)) : randomBsdf(rng);
    CutPoint pt{x.si.p, x.frame, x.wo, &x.bsdf};
    ReceiverBound rb = receiverBound(pt);
    std::vector<double> exact(ls.size());
    for (size_t i = 0; i < ls.size(); ++i) {
      const VirtualLight& l = ls[i];
      exact[i] = luminance(l.emitter != EmitterKind::Surface ? emitterContribution(l, x)
                           : spherical                       ? vslQuadrature(l, x.si.p, x.frame, x.bsdf, x.wo, 64)
                                                             : vplContribution(l, x.si.p, x.frame, x.bsdf, x.wo));
    }
    for (int32_t ref : allRefs(tree)) {
      std::vector<uint32_t> members;
      collectLights(tree, ref, members);
      double sum = 0;
      bool far = false;
      for (uint32_t m : members) sum += exact[m], far |= ls[m].emitter == EmitterKind::Directional;
      float b = nodeBound(tree.nodeFor(ref), rb);
      ASSERT_TRUE(holds(b, sum)) << "trial " << trial << " node " << ref << " bound " << b << " exact " << sum;
      ++checked;
      withDirectional += far && sum > 0;
      const VirtualLight& l = ls[tree.rep(ref)];
      // Tight leaves: a Lambertian receiver facing the light (cos_x > 0.2), a spot inside its
      // inner cone.
      if (!LightTree::isLeaf(ref) || !(trial % 4 == 0) || l.emitter == EmitterKind::Surface || !(sum > 0)) continue;
      Vec3 toLight = l.emitter == EmitterKind::Directional ? -l.frame.n : glm::normalize(l.p - x.si.p);
      if (glm::dot(toLight, x.frame.n) < 0.2f) continue;
      if (l.emitter == EmitterKind::Spot && glm::dot(-toLight, l.frame.n) < l.wIn.x) continue;
      if (l.emitter == EmitterKind::Directional) {
        EXPECT_LT(b, 1.01 * sum) << "directional leaf, trial " << trial;
        ++farLeaves;
      } else {
        EXPECT_LT(b, 1.001 * sum) << "punctual leaf, trial " << trial;
        ++pointLeaves;
      }
    }
  }
  EXPECT_GT(checked, 5000);
  EXPECT_GT(withDirectional, 1000);
  EXPECT_GT(pointLeaves, 20);
  EXPECT_GT(farLeaves, 10);
}

TEST(LightTree, StructureForSmallAndDegenerateSets) {
  Rng rng(14, 1);
  for (int n : {1, 2, 3, 17, 1000})
    for (LightTreeBuild build : {LightTreeBuild::TopDown, LightTreeBuild::Agglomerative}) {
      for (bool coincident : {false, true}) {
        std::vector<VirtualLight> ls = randomCluster(rng, n, Vec3(0), 1.0f, 0.01f, 0.1f);
        if (coincident)
          for (VirtualLight& l : ls) l.p = Vec3(0.5f);
        for (int rebuiltSubtreeLights : {1, 4, kDefaultRebuiltSubtreeLights, kMaxRebuiltSubtreeLights}) {
          LightTree t(ls, 2.0f, 1, build, rebuiltSubtreeLights);
          const int kept = build == LightTreeBuild::TopDown ? rebuiltSubtreeLights : 1;
          ASSERT_EQ(t.rebuiltSubtreeLights(), kept);
          if (kept == 1) {
            ASSERT_EQ(t.nodes().size(), size_t(n - 1));  // the leaves are the lights
          } else {
            // Stored: only the nodes above more than rebuiltSubtreeLights lights.
            ASSERT_EQ(t.nodes().empty(), n <= kept);
            ASSERT_LT(t.nodes().size(), size_t(std::max(n - 1, 1)));
          }
          ASSERT_EQ(t.allRefs().size(), size_t(2 * n - 1));  // a full binary tree over the lights
          ASSERT_EQ(LightTree::isLeaf(t.root()), n == 1);
          std::vector<uint32_t> members;
          collectLights(t, t.root(), members);
          ASSERT_EQ(members.size(), size_t(n));
          std::sort(members.begin(), members.end());
          for (int i = 0; i < n; ++i) ASSERT_EQ(members[i], uint32_t(i));  // every light once
          double lum = 0;
          for (const VirtualLight& l : ls) lum += luminance(l.flux);
          EXPECT_NEAR(t.lum(t.root()), lum, 1e-3 * lum);
          LightTreeNode root = t.nodeFor(t.root());
          for (const VirtualLight& l : ls) {
            EXPECT_EQ(root.box.distance2(l.p), 0.0f);
            EXPECT_GE(glm::dot(l.frame.n, root.normals.axis), root.normals.cosTheta - 1e-4f);
          }
          if (build == LightTreeBuild::TopDown) {
            EXPECT_LE(t.stats().depth, size_t(64 + 2 + 2 * std::log2(double(n) + 1)));
          }
          // Every node, stored or rebuilt, holds its lights and its children's: boxes, weights,
          // and a representative among its lights.
          for (int32_t ref : t.allRefs()) {
            if (LightTree::isLeaf(ref)) continue;
            LightTreeNode nd = t.nodeFor(ref);
            std::vector<uint32_t> under;
            collectLights(t, ref, under);
            double sum = 0;
            for (uint32_t i : under) {
              sum += luminance(ls[i].flux);
              ASSERT_EQ(nd.box.distance2(ls[i].p), 0.0f);
              ASSERT_GE(glm::dot(ls[i].frame.n, nd.normals.axis), std::cos(nd.normals.angle()) - 1e-5f);
            }
            ASSERT_NEAR(nd.lum, sum, 1e-4 * sum + 1e-12);
            ASSERT_NEAR(t.lum(ref), sum, 1e-4 * sum + 1e-12);
            ASSERT_NE(std::find(under.begin(), under.end(), nd.rep), under.end());
            ASSERT_EQ(nd.rep, t.rep(ref));
            // The per-thread cache of rebuilt nodes gives the node itself.
            LightTreeNode scratch;
            const LightTreeNode& c = t.cached(ref, scratch);
            ASSERT_EQ(std::memcmp(&c, &nd, sizeof nd), 0);
          }
        }
      }
    }
}

// The lights put in leaf order: every node keeps its bounds and its representative's record, a
// subtree's lights are its leaf positions, and the cache of rebuilt nodes does not serve the
// nodes of the tree before the reordering.
TEST(LightTree, ReorderingTheLightsKeepsEveryNode) {
  Rng rng(16, 1);
  for (int n : {2, 9, 300}) {
    std::vector<VirtualLight> ls = randomCluster(rng, n, Vec3(0), 1.0f, 0.01f, 0.1f);
    std::vector<VirtualLight> moved = ls;
    LightTree a(ls, 2.0f, 3), b(moved, 2.0f, 3);
    std::vector<int32_t> refs = a.allRefs();
    std::vector<LightTreeNode> before;
    LightTreeNode scratch;
    for (int32_t r : refs) before.push_back(b.cached(r, scratch));  // fills b's cache
    b.reorderLights(moved);
    ASSERT_EQ(b.allRefs(), refs);
    for (size_t k = 0; k < refs.size(); ++k) {
      LightTreeNode na = a.nodeFor(refs[k]), nb = b.cached(refs[k], scratch);
      ASSERT_EQ(na.box.lo, nb.box.lo);
      ASSERT_EQ(na.box.hi, nb.box.hi);
      ASSERT_EQ(na.lum, nb.lum);
      ASSERT_EQ(before[k].lum, nb.lum);
      ASSERT_EQ(ls[na.rep].p, moved[nb.rep].p);  // the same light, now at its leaf position
      ASSERT_EQ(ls[na.rep].flux, moved[nb.rep].flux);
      std::vector<uint32_t> la, lb;
      collectLights(a, refs[k], la);
      collectLights(b, refs[k], lb);
      ASSERT_EQ(la.size(), lb.size());
      for (size_t j = 0; j < la.size(); ++j) {
        ASSERT_EQ(ls[la[j]].p, moved[lb[j]].p);
        if (j > 0) {
          ASSERT_EQ(lb[j], lb[j - 1] + 1);  // contiguous
        }
      }
    }
  }
}

TEST(LightTree, AMillionLights) {
  Rng rng(15, 1);
  std::vector<VirtualLight> ls = randomCluster(rng, 1000000, Vec3(0), 10.0f, 0.01f, 0.1f);
  LightTree t(ls, 17.0f, 2);
  EXPECT_LE(t.nodes().size(), 2 * ls.size() / size_t(kDefaultRebuiltSubtreeLights + 1));
  EXPECT_LE(t.stats().depth, size_t(64 + 2 + 2 * std::log2(1e6)));
  std::printf("[   INFO   ] 1e6 lights: build %.2f s, depth %zu, %zu bytes/node, %.0f bytes/light\n", t.stats().seconds,
              t.stats().depth, LightTree::bytesPerNode(), LightTree::bytesPerLight());
}

// The top-down build splits large subtrees across threads: the tree (every stored node's bounds,
// children and representative, the leaf order) is the same with one thread and with two.
TEST(LightTree, SameTreeForAnyThreadCount) {
  Rng rng(21, 1);
  std::vector<VirtualLight> ls = randomCluster(rng, 200000, Vec3(0), 10.0f, 0.01f, 0.1f);
  auto buildWith = [&](int threads) {
    tbb::task_arena arena(threads);
    std::unique_ptr<LightTree> t;
    arena.execute([&] { t = std::make_unique<LightTree>(ls, 17.0f, 2); });
    return t;
  };
  auto one = buildWith(1), two = buildWith(2);
  ASSERT_EQ(one->nodes().size(), two->nodes().size());
  ASSERT_GT(one->nodes().size(), 1000u);
  EXPECT_EQ(one->root(), two->root());
  EXPECT_EQ(one->stats().depth, two->stats().depth);
  size_t differ = 0;
  for (size_t i = 0; i < one->nodes().size(); ++i) {
    const LightTreeNode &a = one->nodes()[i], &b = two->nodes()[i];
    differ += a.child[0] != b.child[0] || a.child[1] != b.child[1] || a.rep != b.rep || a.repLum != b.repLum ||
              a.lum != b.lum || a.box.lo != b.box.lo || a.box.hi != b.box.hi || a.rMin != b.rMin || a.rMax != b.rMax;
  }
  EXPECT_EQ(differ, 0u);
  for (size_t p = 0; p < ls.size(); ++p) ASSERT_EQ(one->lightAt(p), two->lightAt(p)) << p;
}

// The cut guarantee: with every unrefined node's error at most its bound and the refinement
// stopping when the largest bound is below error x total, |cut - brute force| is at most the sum
// of the cut's bounds; with error 0 the cut reaches the leaves and equals brute force.
TEST(Lightcut, ErrorIsWithinTheBoundsAndZeroErrorIsBruteForce) {
  Log log;
  log.quiet = true;
  for (const char* sceneName : {"cornell_box", "cornell_glossy"}) {
    auto scene = loadBuiltinScene(sceneName, log);
    for (bool spherical : {false, true}) {
      MethodParams mp;
      mp.method = spherical ? "vsl" : "vpl";
      mp.trace.count = 1500;
      mp.many.vpl.clampMode = ClampMode::None;
      mp.many.vpl.diffuseEmission = false;
      LightTraceParams tp;
      tp.count = 1500;
      VirtualLightSet set = traceVirtualLights(*scene, tp);
      if (spherical) assignVslRadii(set.lights, VslRadiusParams{}, scene->bounds().diagonal());
      LightTree tree(set.lights, scene->bounds().diagonal(), 5,
                     spherical ? LightTreeBuild::Agglomerative : LightTreeBuild::TopDown);
      Rng rng(16, 1);
      std::vector<TestPoint> pts = randomShadingPoints(*scene, rng, 400, 60);
      for (const TestPoint& sp : pts) {
        const SurfaceInteraction& si = sp.si;
        const Frame& fr = sp.frame;
        const ReflectionBsdf& bsdf = sp.bsdf;
        const Vec3& wo = sp.wo;
        // Deterministic per-light values (VSL: the quadrature), visibility included.
        std::vector<Spectrum> value(set.lights.size());
        double brute = 0;
        for (size_t i = 0; i < set.lights.size(); ++i) {
          const VirtualLight& l = set.lights[i];
          Spectrum c = spherical ? vslQuadrature(l, si.p, fr, bsdf, wo, 24) : vplContribution(l, si.p, fr, bsdf, wo);
          if (!isBlack(c) && !scene->visible(si.p, si.ng, l.p, l.ng)) c = Spectrum(0);
          value[i] = c;
          brute += luminance(c);
        }
        auto eval = [&](uint32_t i) { return value[i]; };
        CutPoint pt{si.p, fr, wo, &bsdf};
        CutStats cs;
        CutParams cp;
        cp.maxCut = 1 << 30;
        Spectrum cut = evaluateCut(tree, pt, cp, eval, rng, cs);
        // Guaranteed: |error| <= cut size x error x total (each unrefined bound <= error x total).
        double total = luminance(cut);
        EXPECT_LE(std::abs(total - brute), double(cs.cutNodes) * cp.error * total + 1e-6 * brute + 1e-12)
            << sceneName << (spherical ? " vsl" : " vpl");
        CutParams zero = cp;
        zero.error = 0;
        CutStats zs;
        Spectrum all = evaluateCut(tree, pt, zero, eval, rng, zs);
        EXPECT_NEAR(luminance(all), brute, 1e-4 * brute + 1e-9);
        EXPECT_LE(zs.cutNodes, set.lights.size());  // zero-bound nodes (no light reaches x) stay
      }
      EXPECT_GE(pts.size(), 40u);
    }
  }
}

// Image level: the cut images' mean stays within the cut error threshold of brute force on the
// same light set (same seed); per pixel the guarantee is the test above.
TEST(Lightcut, ImagesMatchBruteForceOnTheMean) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_box", log);
  for (const char* m : {"vpl", "vsl"}) {
    double means[2];
    for (int cuts = 0; cuts < 2; ++cuts) {
      MethodParams mp;
      mp.method = std::string(m) + (cuts ? "-cuts" : "");
      mp.trace.count = 2000;
      mp.trace.seed = 4;
      nlohmann::json st;
      auto integ = makeIntegrator(*scene, mp, &st);
      if (cuts) {
        EXPECT_TRUE(st.contains("tree"));
      }
      RenderParams rp;
      rp.width = rp.height = 24;
      rp.spp = 1;
      rp.seed = 3;
      rp.quiet = true;
      RenderOutput out = render(*scene, *integ, rp);
      EXPECT_EQ(out.stats.nonFinite, 0u);
      means[cuts] = out.color.meanLuminance();
      if (cuts) {
        EXPECT_LT(out.stats.rays.shadowRays, uint64_t(24 * 24 * 2000 / 2)) << m;
      }
    }
    EXPECT_NEAR(means[1], means[0], CutParams{}.error * means[0]) << m;
  }
}

// Zero-error cuts are brute force exactly, for VSLs too: a pair's random numbers are keyed by its
// shading point and light (GatherContext::pair), so the order in which the cut evaluates the
// pairs and the camera paths do not change them (MRCS: mrcs_test.cpp, AsManyClustersAsLights).
TEST(Lightcut, ZeroErrorImagesAreBruteForceExactly) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  for (const char* kind : {"vpl", "vsl"}) {
    MethodParams bf;
    bf.method = kind;
    bf.trace.count = 3000;
    bf.trace.seed = 5;
    bf.many.direct = DirectMode::Sample;
    Image ref = test::renderMethod(*scene, bf, 16, 2, 9).color;
    MethodParams cut = bf;
    cut.method = std::string(kind) + "-cuts";
    cut.many.cut.error = 0;
    cut.many.cut.maxCut = 1 << 24;
    cut.many.cut.floorFraction = 0;
    ImageMetrics m = compareImages(test::renderMethod(*scene, cut, 16, 2, 9).color, ref);
    EXPECT_LT(m.relMse, 1e-9) << cut.method;
    EXPECT_NEAR(m.meanRatio, 1.0, 1e-5) << cut.method;
  }
}

// Capped cuts keep the mean: on the lamp (a point light and an emissive bulb in a shade, where
// 4-sample groups leave nodes unresolved at --max-cut), one light set's cut capped at 30 nodes is
// set against its uncapped cut, for 6 seeds of camera samples. With the unresolved nodes' lights
// drawn per point (CutParams::sampleCapped) the ratio's mean is 1 within Student's t (99.9%, 5
// degrees of freedom) x its standard error + 3%; with the fixed
// representatives the error is the tree's and stays whatever the samples.
TEST(Lightcut, CappedCutsKeepTheMean) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("lamp_shade", log);
  auto meanOf = [&](int maxCut, bool draw, uint64_t seed) {
    MethodParams mp;
    mp.method = "vsl-cuts";
    mp.trace.count = 20000;
    mp.trace.seed = 1;  // one light set (one tree): its fixed representatives' error stays
    mp.many.direct = DirectMode::Cut;
    mp.many.cut.maxCut = maxCut;
    mp.many.cut.sampleCapped = draw;
    auto integ = makeIntegrator(*scene, mp, nullptr);
    RenderParams rp;
    rp.width = rp.height = 24;
    rp.spp = 4;
    rp.seed = seed;  // the camera samples
    rp.quiet = true;
    return render(*scene, *integ, rp).color.meanLuminance();
  };
  for (bool draw : {true, false}) {
    std::vector<double> ratios;
    for (uint64_t seed = 1; seed <= 6; ++seed) ratios.push_back(meanOf(30, draw, seed) / meanOf(1 << 24, draw, seed));
    const test::SeedStats st = test::meanAndError(ratios);
    double tol = 6.87 * st.se + 0.03;
    if (draw) {
      EXPECT_NEAR(st.mean, 1.0, tol) << "sd " << st.sd;
    } else {
      EXPECT_GT(std::abs(st.mean - 1.0), tol) << "fixed representatives: mean ratio " << st.mean << " sd " << st.sd;
    }
  }
}

TEST(Lightcut, FewLightsSkipTheTree) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_box", log);
  MethodParams mp;
  mp.method = "vpl-cuts";
  mp.trace.count = 5;
  nlohmann::json st;
  auto integ = makeIntegrator(*scene, mp, &st);
  ASSERT_TRUE(st.contains("tree"));
  EXPECT_TRUE(st["tree"].contains("skipped"));
}

// The Weber threshold covers the light already known at the point (direct light, emission): a
// larger known part can only shorten the cut, a huge one stops it at the nodes whose bound is finite; a cut stopped by
// --max-cut with a bound still above the threshold is counted as capped, one that ended by the
// threshold is not.
namespace {
// The Cornell box and 1,500 of its virtual lights.
struct CornellLights {
  std::unique_ptr<Scene> scene;
  VirtualLightSet set;
};
CornellLights cornellLights() {
  Log log;
  log.quiet = true;
  CornellLights c;
  c.scene = loadBuiltinScene("cornell_box", log);
  LightTraceParams tp;
  tp.count = 1500;
  c.set = traceVirtualLights(*c.scene, tp);
  return c;
}
}  // namespace

TEST(Lightcut, KnownLightRaisesTheThresholdAndCappedCutsAreCounted) {
  auto [scene, set] = cornellLights();
  LightTree tree(set.lights, scene->bounds().diagonal(), 5);
  Rng rng(17, 1);
  std::vector<TestPoint> pts = randomShadingPoints(*scene, rng, 200, 20);
  int shorter = 0;
  for (const TestPoint& sp : pts) {
    const SurfaceInteraction& si = sp.si;
    const Frame& fr = sp.frame;
    const ReflectionBsdf& bsdf = sp.bsdf;
    const Vec3& wo = sp.wo;
    auto eval = [&](uint32_t i) { return vplContribution(set.lights[i], si.p, fr, bsdf, wo); };
    CutPoint pt{si.p, fr, wo, &bsdf};
    CutParams cp;
    cp.maxCut = 1 << 30;
    CutStats s0, s1, s2, s3, s4;
    Spectrum c0 = evaluateCut(tree, pt, cp, eval, rng, s0, 0.0f);
    float total = luminance(c0);
    evaluateCut(tree, pt, cp, eval, rng, s1, total);
    evaluateCut(tree, pt, cp, eval, rng, s2, 1e9f * (total + 1.0f));
    evaluateCut(tree, pt, cp, eval, rng, s3, std::numeric_limits<float>::quiet_NaN());
    EXPECT_LE(s1.cutNodes, s0.cutNodes);
    // Only nodes with an infinite point-light bound (x inside their box) are still refined.
    EXPECT_LE(s2.cutNodes, s1.cutNodes);
    shorter += s2.cutNodes < s0.cutNodes;
    EXPECT_EQ(s3.cutNodes, s0.cutNodes);  // a non-finite known part is ignored
    EXPECT_EQ(s0.capped + s1.capped + s2.capped, 0u);
    CutParams small = cp;
    small.maxCut = 2;
    small.error = 0;
    evaluateCut(tree, pt, small, eval, rng, s4, 0.0f);
    EXPECT_EQ(s4.cutNodes, 2u);
    EXPECT_EQ(s4.capped, 1u);
  }
  EXPECT_GE(pts.size(), 10u);
  EXPECT_GE(shorter, int(pts.size()) / 2);
}

// The threshold floor: a point whose every light is occluded (all evaluations 0, bounds without
// visibility) refines every light whose bound is positive without it; with a floor F the cut ends once every bound is
// at most error x F, i.e. every node it refined had a bound above that, and those left are below
// it. Spherical (VSL) tree, so bounds are finite everywhere; also for a shared group cut.
TEST(Lightcut, ThresholdFloorEndsCutsInShadow) {
  auto [scene, set] = cornellLights();
  for (VirtualLight& l : set.lights) l.radius = 0.02f;
  LightTree tree(set.lights, scene->bounds().diagonal(), 5);
  Rng rng(18, 1);
  std::vector<TestPoint> pts = randomShadingPoints(*scene, rng, 100, 20);
  int ended = 0;
  for (const TestPoint& sp : pts) {
    CutPoint pt{sp.si.p, sp.frame, sp.wo, &sp.bsdf};
    auto dark = [&](uint32_t) { return Spectrum(0); };
    CutParams cp;
    cp.maxCut = 1 << 30;
    CutStats s0, s1;
    std::vector<std::pair<int32_t, float>> refined;
    EXPECT_EQ(luminance(evaluateCut(tree, pt, cp, dark, rng, s0, 0.0f)), 0.0f);
    // Pure Weber (threshold 0): every node with a positive bound is refined, down to the lights.
    EXPECT_GT(s0.cutNodes, set.lights.size() / 4);
    // A floor at the root's bound / 50: some nodes are refined, the cut ends well before the leaves.
    LightTreeNode scratch;
    float rootBound = nodeBound(tree.cached(tree.root(), scratch), receiverBound(pt));
    cp.floorLuminance = rootBound / (cp.error * 50);
    EXPECT_EQ(luminance(evaluateCut(tree, pt, cp, dark, rng, s1, 0.0f, &refined)), 0.0f);
    for (const auto& [node, bound] : refined) ASSERT_GT(bound, cp.error * cp.floorLuminance);
    EXPECT_LT(s1.cutNodes, s0.cutNodes);
    ended += s1.cutNodes < s0.cutNodes / 4;
    // A group of two points: the floor scales with their summed weight.
    std::vector<GatherPoint> gp = {{pt, Spectrum(1)}, {pt, Spectrum(1)}};
    CutStats g0, g1;
    CutParams gq = cp;
    gq.floorLuminance = 0;
    evaluateGroupCut(
        tree, gp, gq, [&](uint32_t, uint32_t) { return Spectrum(0); }, rng, g0, 0.0f);
    evaluateGroupCut(
        tree, gp, cp, [&](uint32_t, uint32_t) { return Spectrum(0); }, rng, g1, 0.0f);
    EXPECT_LT(g1.cutNodes, g0.cutNodes);
  }
  EXPECT_GE(pts.size(), 10u);
  EXPECT_GE(ended, int(pts.size()) / 2);
}

// A merged receiver bound covers every receiver of the set: for random clusters and sets of 2-4
// nearby shading points (own normals, outgoing directions and materials), every node's bound
// for the set is at least each point's exact contribution of the node.
TEST(GroupCut, MergedReceiverBoundCoversEveryPoint) {
  Rng rng(31, 1);
  int checked = 0;
  for (int trial = 0; trial < 400; ++trial) {
    bool spherical = trial % 2 == 1;
    Vec3 centre = Vec3(0, 0, 0.3f + 2.0f * rng.uniform()) + 0.5f * randomDir(rng);
    std::vector<VirtualLight> ls =
        randomCluster(rng, 8, centre, 0.05f + rng.uniform(), 0.01f, spherical ? 0.4f : 0.0f, trial % 5 == 2);
    const int rebuiltSubtreeLights[] = {1, 4, kDefaultRebuiltSubtreeLights};  // stored, mixed, all rebuilt
    LightTree tree(ls, 5.0f, uint64_t(trial), LightTreeBuild::TopDown, rebuiltSubtreeLights[(trial / 2) % 3]);
    int np = 2 + trial % 3;
    std::vector<Frame> frames(np);
    std::vector<Vec3> xs(np), wos(np);
    std::vector<ReflectionBsdf> bsdfs(np);
    ReceiverBound rb;
    for (int j = 0; j < np; ++j) {
      xs[j] = 0.05f * Vec3(rng.uniform(), rng.uniform(), rng.uniform());
      // Random normals, nearly the same normal, or the two sides of a thin wall (+-z exactly).
      Vec3 n = trial % 4 == 0   ? randomUpper(rng)
               : trial % 4 == 1 ? Vec3(0, 0, j % 2 ? -1.0f : 1.0f)
                                : glm::normalize(Vec3(0.05f * randomDir(rng)) + Vec3(0, 0, 1));
      frames[j] = Frame::fromNormal(n);
      wos[j] = randomUpper(rng);
      bsdfs[j] = randomBsdf(rng);
      ReceiverBound one = receiverBound(CutPoint{xs[j], frames[j], wos[j], &bsdfs[j]});
      rb = j == 0 ? one : merge(rb, one);
    }
    for (int32_t ref : allRefs(tree)) {
      std::vector<uint32_t> members;
      collectLights(tree, ref, members);
      float b = nodeBound(tree.nodeFor(ref), rb);
      for (int j = 0; j < np; ++j) {
        double sum = 0;
        for (uint32_t m : members)
          sum += luminance(spherical ? vslQuadrature(ls[m], xs[j], frames[j], bsdfs[j], wos[j], 32)
                                     : vplContribution(ls[m], xs[j], frames[j], bsdfs[j], wos[j]));
        ASSERT_TRUE(holds(b, sum)) << "trial " << trial << " node " << ref << " point " << j;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 8000);
}

// The group cut on the Cornell scenes: with error 0 it equals the weighted sum of every light
// at every point (brute force), and otherwise its error is within its cut size x error x total;
// groups of 2-8 shading points of one pixel footprint, weights from 0.2 to 1.
TEST(GroupCut, ZeroErrorIsBruteForceAndTheErrorIsBounded) {
  Log log;
  log.quiet = true;
  for (const char* sceneName : {"cornell_box", "cornell_glossy"}) {
    auto scene = loadBuiltinScene(sceneName, log);
    for (bool spherical : {false, true}) {
      LightTraceParams tp;
      tp.count = 1500;
      VirtualLightSet set = traceVirtualLights(*scene, tp);
      if (spherical) assignVslRadii(set.lights, VslRadiusParams{}, scene->bounds().diagonal());
      LightTree tree(set.lights, scene->bounds().diagonal(), 5);
      Rng rng(32, spherical);
      int groups = 0;
      for (int k = 0; k < 60; ++k) {
        // Shading points of rays through one pixel of a 64x64 image.
        float px = 64 * rng.uniform(), py = 64 * rng.uniform();
        std::vector<TestPoint> sps;
        int want = 2 + k % 7;
        for (int t = 0; t < 4 * want && int(sps.size()) < want; ++t) {
          Ray r = scene->camera.generateRay(px + rng.uniform(), py + rng.uniform(), 64, 64);
          TestPoint sp;
          if (!scene->intersect(r, &sp.si)) continue;
          sp.bsdf = scene->bsdf(sp.si, &sp.frame).reflection();
          sp.wo = sp.frame.toLocal(-r.d);
          if (sp.wo.z > 0 && sp.bsdf.hasNonDelta()) sps.push_back(sp);
        }
        if (sps.size() < 2) continue;
        ++groups;
        std::vector<GatherPoint> pts;
        for (const TestPoint& sp : sps)
          pts.push_back({CutPoint{sp.si.p, sp.frame, sp.wo, &sp.bsdf}, Spectrum(0.2f + 0.8f * rng.uniform())});
        // Deterministic per-(light, point) values, visibility included.
        std::vector<std::vector<Spectrum>> value(sps.size(), std::vector<Spectrum>(set.lights.size()));
        double brute = 0;
        for (size_t j = 0; j < sps.size(); ++j)
          for (size_t i = 0; i < set.lights.size(); ++i) {
            const VirtualLight& l = set.lights[i];
            const TestPoint& sp = sps[j];
            Spectrum c = spherical ? vslQuadrature(l, sp.si.p, sp.frame, sp.bsdf, sp.wo, 12)
                                   : vplContribution(l, sp.si.p, sp.frame, sp.bsdf, sp.wo);
            if (!isBlack(c) && !scene->visible(sp.si.p, sp.si.ng, l.p, l.ng)) c = Spectrum(0);
            value[j][i] = c;
            brute += luminance(c * pts[j].weight);
          }
        auto eval = [&](uint32_t i, uint32_t j) { return value[j][i]; };
        CutParams cp;
        cp.maxCut = 1 << 30;
        CutStats cs;
        Spectrum cut = evaluateGroupCut(tree, pts, cp, eval, rng, cs, 0.0f);
        double total = luminance(cut);
        EXPECT_LE(std::abs(total - brute), double(cs.cutNodes) * cp.error * total + 1e-6 * brute + 1e-12)
            << sceneName << (spherical ? " vsl" : " vpl");
        EXPECT_LT(cs.evaluations, uint64_t(sps.size()) * set.lights.size());
        CutParams zero = cp;
        zero.error = 0;
        CutStats zs;
        Spectrum all = evaluateGroupCut(tree, pts, zero, eval, rng, zs, 0.0f);
        EXPECT_NEAR(luminance(all), brute, 1e-4 * brute + 1e-9);
      }
      EXPECT_GE(groups, 30);
    }
  }
}

// Rendering with shared cuts (4 spp, groups of 4): the image mean stays within the 2% cut
// threshold of brute force on the same lights, with well under the shadow rays of a cut per
// sample, and the image is the same bit for bit for 1 and 2 threads.
TEST(GroupCut, RendersMatchBruteForceWithFewerRaysForAnyThreadCount) {
  Log log;
  log.quiet = true;
  auto scene = loadBuiltinScene("cornell_glossy", log);
  for (const char* m : {"vpl", "vsl"}) {
    uint64_t sharedCuts = 0;
    auto run = [&](const std::string& method, int group, int threads) {
      MethodParams mp;
      mp.method = method;
      mp.trace.count = 2000;
      mp.trace.seed = 4;
      mp.many.cut.group = group;
      auto integ = makeIntegrator(*scene, mp, nullptr);
      RenderParams rp;
      rp.width = rp.height = 24;
      rp.spp = 4;
      rp.seed = 3;
      rp.quiet = true;
      rp.threads = threads;
      RenderOutput out = render(*scene, *integ, rp);
      if (group == 4 && threads == 1) sharedCuts = counterByName(*integ, out.stats.rays, "cuts");
      return out;
    };
    std::string cuts = std::string(m) + "-cuts";
    RenderOutput brute = run(m, 4, 0), shared = run(cuts, 4, 1), shared2 = run(cuts, 4, 2), single = run(cuts, 1, 0);
    EXPECT_NEAR(shared.color.meanLuminance(), brute.color.meanLuminance(),
                CutParams{}.error * brute.color.meanLuminance())
        << m;
    EXPECT_LT(double(shared.stats.rays.shadowRays), 0.6 * double(single.stats.rays.shadowRays)) << m;
    // One cut per pixel group (none where no sample meets a non-delta surface).
    EXPECT_LE(sharedCuts, uint64_t(24 * 24)) << m;
    EXPECT_GT(sharedCuts, uint64_t(24 * 24 * 9 / 10)) << m;
    ASSERT_EQ(shared.color.data.size(), shared2.color.data.size());
    size_t differ = 0;
    for (size_t i = 0; i < shared.color.data.size(); ++i) differ += shared.color.data[i] != shared2.color.data[i];
    EXPECT_EQ(differ, 0u) << m;
  }
}
