// Conservative cut bounds: the box, cone and half-vector bounds, and every light tree node's
// bound against the exact contribution of every light of random clusters (randomized).
#include "manylight/bounds.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>

#include "light_tree_test_util.h"
#include "manylight/emitter_samples.h"
#include "manylight/lightcut.h"
#include "manylight/vsl.h"

using namespace vslcuts;

using test::allRefs;
using test::axisDir;
using test::collectLights;
using test::holds;
using test::randomBsdf;
using test::randomCluster;
using test::randomDir;
using test::randomUpper;
using test::vslQuadrature;

namespace {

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
