// Direct light through the cut (`--direct cut`, as Lightcuts does): the scene's emissive
// triangles become point samples that join the virtual lights in one tree, so one cut and one
// Weber threshold cover the pixel's direct and indirect light.
//
// `count` samples are drawn by power, stratified over the power CDF, a uniform point on the
// chosen triangle (and a side of a double-sided one). Sample k from triangle t (probability p_t,
// area A_t, radiance Le at the point, s sides) has a Lambertian emission lobe of albedo 1 and
// flux Phi = pi Le A_t s / (count p_t): its VPL contribution Phi (1/pi) cos_l G f_x cos_x is then
// the area estimator of direct light, Le A_t s cos_l G f_x cos_x / (count p_t), unbiased over the
// sample set. Each sample has depth 0 (a light of depth j serves x at depth k when j + k <=
// max-depth) and, for the VSL kind, a sphere of the area it stands for, r = sqrt(A_t / (pi
// max(1, count p_t))) clamped to [rMin, rMax]: its cone integral spreads the sample over about
// that area, so a glossy receiver reflects a patch, not a dot.
#pragma once

#include <vector>

#include "manylight/virtual_light.h"
#include "scene/scene.h"

namespace vslcuts {

// The sample count of `--direct-samples 0`: one per emissive triangle, at least 4096.
size_t defaultEmitterSamples(const Scene& scene);

// Appends the samples to `out`; returns how many. rMax = 0 gives point samples (radius 0).
size_t appendEmitterSamples(const Scene& scene, size_t count, uint64_t seed, float rMin, float rMax,
                            std::vector<VirtualLight>& out);

}  // namespace vslcuts
