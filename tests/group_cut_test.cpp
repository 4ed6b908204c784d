// Cuts shared by groups of receivers: the merged receiver bound, zero error and bounded error
// against brute force, renders with fewer rays for any thread count.
#include "manylight/group_cut.h"

#include <gtest/gtest.h>

#include "integrator/methods.h"
#include "integrator/render.h"
#include "integrator/run_report.h"
#include "light_tree_test_util.h"
#include "manylight/lightcut.h"
#include "manylight/vsl.h"
#include "scene/builtin.h"

using namespace vslcuts;

using test::allRefs;
using test::collectLights;
using test::holds;
using test::randomBsdf;
using test::randomCluster;
using test::randomDir;
using test::randomUpper;
using test::TestPoint;
using test::vslQuadrature;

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
