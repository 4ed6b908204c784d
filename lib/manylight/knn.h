// k-nearest-neighbour distances over 3D points with FLANN (an exact single k-d tree), queried
// in batches on oneTBB.
#pragma once

#include <vector>

#include "core/math.h"

namespace vslcuts {

// For every point, the distance to its k-th nearest other point (duplicates count, so a point
// with k duplicates gets 0). With fewer than k + 1 points, the farthest other point is used; a
// single point gets +inf.
std::vector<float> kthNeighbourDistances(const std::vector<Vec3>& points, int k, int threads = 0);

}  // namespace vslcuts
