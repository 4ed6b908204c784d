// Matrix row-column sampling (Hasan, Pellacini, Bala 2007; with VSLs in Hasan et al. 2009):
// --method vpl-mrcs, vsl-mrcs.
//
// 1. Rows: `rows` pixels, one per cell of a jittered grid over the image; each pixel's camera
//    ray is followed through delta bounces to its shading points, and every light is evaluated
//    there with visibility (the beta-weighted luminance summed over the points): the reduced
//    matrix, one column of `rows` values per light.
// 2. Clusters (mrcsCluster): the columns of non-zero norm are clustered into their share of
//    `clusters` groups: 2/3 of them by sampling (centres drawn in proportion to the norm,
//    every column joins the centre that adds the least cost), the rest by splitting the
//    costliest cluster along a random projection at the cost-minimising point. The cost of a
//    cluster is sum_{i,j in C} |r_i| |r_j| |r_i/|r_i| - r_j/|r_j||^2 / 2 = (sum |r_i|)^2 - |sum r_i|^2.
//    The lights whose columns are zero (they light none of the rows, zero_columns) still light
//    other pixels: they get clusters in proportion to their share of the power, runs of equal
//    power along a Morton order of their positions.
// 3. Render: per cluster one representative drawn with probability |r_j| / sum_C |r_i| (an
//    unseen cluster: power_j / sum_C power_i), weighted by the inverse (a single light: weight
//    1), so the image is unbiased over the choice for every pixel, and progressive iterations
//    (new lights, new choices) converge to the light set's image; each pixel evaluates the
//    representatives with visibility. Near field: the members of a cluster within `near_field`
//    times its spread of a point are evaluated themselves there, and the representative stands
//    for the rest (still unbiased; a representative's pair is no longer evaluated next to it).
//    With clusters >= the light count every light is its own cluster: brute force.
//
// | parameter | default | meaning                                       |
// |-----------|---------|-----------------------------------------------|
// | rows      | 300     | sampled pixels (rows of the reduced matrix)   |
// | clusters  | 1000    | light clusters (columns rendered per pixel)   |
// | seed      | 0       | added to the render seed for the choices      |
// | nearField | 1       | near radius in cluster spreads (0: none)      |
#pragma once

#include <vector>

#include "manylight/gatherer.h"

namespace vslcuts {

struct MrcsParams {
  int rows = 300;
  int clusters = 1000;
  uint64_t seed = 0;
  // Members within nearField x their cluster's spread of a shading point are evaluated
  // themselves and the representative stands for the rest (gather_mrcs.cpp); 0: the
  // representative alone, as in the paper.
  float nearField = 1.0f;
  // VSLs: beyond the near field a representative's sphere grows by the cluster's spread
  // (shrunk with sphereShrink, a progressive iteration's radius factor, set by the method).
  // Only with a near field: without one a grown sphere would light the points next to it too,
  // where it loses light below their horizon, so nearField 0 keeps the own spheres.
  bool clusterSpheres = true;
  float sphereShrink = 1.0f;
};

// A clustering of the columns of a reduced matrix and one representative per cluster.
struct MrcsClustering {
  struct LightCluster {
    std::vector<uint32_t> members;
    uint32_t representative = 0;
    double weight = 1;  // sum of the members' norms / the representative's (1 for a single light)
    double cost = 0;
    bool unseen = false;  // of zero columns, chosen by power
  };
  std::vector<LightCluster> clusters;  // rendered clusters, the unseen ones last
  size_t zeroColumns = 0;              // lights of zero reduced norm
  size_t unseenClusters = 0;           // clusters of those lights
};

// `columns` is column-major: column j (light j) is columns[j * rows .. (j + 1) * rows);
// `position` and `power` (the luminance of the flux) are the lights'. With clusters >= the
// column count every column is its own cluster (weight 1, zero or not).
MrcsClustering mrcsCluster(const std::vector<float>& columns, size_t rows, size_t clusters, uint64_t seed,
                           const std::vector<Vec3>& position, const std::vector<double>& power);

std::unique_ptr<Gatherer> makeMrcsGatherer(const MrcsParams& p);

}  // namespace vslcuts
