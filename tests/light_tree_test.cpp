// The light tree's structure: small and degenerate sets, reordering, a million lights, the same
// tree for any thread count.
#include "manylight/light_tree.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <memory>

#include "light_tree_test_util.h"

using namespace vslcuts;

using test::allRefs;
using test::collectLights;
using test::randomCluster;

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
