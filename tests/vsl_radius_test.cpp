// The VSL radii: k-nearest-neighbour distances (duplicates, degenerate and small sets) and the
// radius clamped to its range.
#include "manylight/vsl_radius.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "manylight/knn.h"

using namespace vslcuts;

TEST(Knn, DistancesDuplicatesAndDegenerateSets) {
  std::vector<Vec3> line;
  for (int i = 0; i < 50; ++i) line.push_back(Vec3(float(i), 0, 0));  // all on a line
  std::vector<float> d = kthNeighbourDistances(line, 2);
  EXPECT_FLOAT_EQ(d[0], 2.0f);   // end point: neighbours at 1 and 2
  EXPECT_FLOAT_EQ(d[25], 1.0f);  // interior: 1, 1
  std::vector<Vec3> dup(20, Vec3(1, 2, 3));
  for (float v : kthNeighbourDistances(dup, 5)) EXPECT_EQ(v, 0.0f);
  EXPECT_TRUE(std::isinf(kthNeighbourDistances({Vec3(0)}, 8)[0]));  // a single light
  std::vector<float> few = kthNeighbourDistances({Vec3(0), Vec3(3, 4, 0)}, 8);
  EXPECT_FLOAT_EQ(few[0], 5.0f);  // fewer than k others: the farthest one
}

TEST(VslRadius, ClampedToTheRange) {
  std::vector<VirtualLight> ls(3);
  ls[0].p = ls[1].p = Vec3(0);  // duplicates: 0 -> rMin
  ls[2].p = Vec3(100, 0, 0);    // isolated -> rMax
  VslRadiusParams p;
  p.k = 1;
  p.rMin = 0.01f;
  p.rMax = 0.5f;
  RadiusStats st = assignVslRadii(ls, p, 10.0f);
  EXPECT_FLOAT_EQ(ls[0].radius, 0.01f);
  EXPECT_FLOAT_EQ(ls[2].radius, 0.5f);
  EXPECT_FLOAT_EQ(st.max, 0.5f);
}
