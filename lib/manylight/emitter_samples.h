// Direct light through the cut (`--direct cut`, as Lightcuts does): the scene's emitters become
// lights of the same set as the virtual lights, in one tree, so one cut and one Weber threshold
// cover the pixel's direct and indirect light.
//
// Emissive triangles: `count` samples drawn by the triangles' own power (punctual lights and the
// environment are not in that distribution), stratified over its CDF, a uniform
// point on the chosen triangle (and a side of a double-sided one). Sample k from triangle t
// (probability p_t among the triangles, area A_t, radiance Le at the point, s sides) has a Lambertian emission lobe
// of albedo 1 and flux Phi = pi Le A_t s / (count p_t): its VPL contribution Phi (1/pi) cos_l G
// f_x cos_x is then the area estimator of direct light, Le A_t s cos_l G f_x cos_x / (count p_t),
// unbiased over the sample set. Each sample has depth 0 (a light of depth j serves x at depth k
// when j + k <= max-depth) and, for the VSL kind, a sphere of the area it stands for, r =
// sqrt(A_t / (pi max(1, count p_t))) clamped to [rMin, rMax]: its cone integral spreads the
// sample over about that area, so a glossy receiver reflects a patch, not a dot.
//
// Punctual lights are themselves (exact, no sampling): a point light of intensity I is a light of
// flux pi I with a Lambertian lobe of albedo 1 whose normal cone is the whole sphere (the tree
// then bounds its emission by lum(I)); a spot light the same with the cone of its outer angle; a
// directional light of irradiance E flux pi E at a far stand-in point (virtual_light.h). With
// `--direct-env cut` the environment becomes `count` directional lights drawn by its own sampling density from a
// randomly shifted Hammersley set (stratified in both dimensions): direction w_k with irradiance L(w_k) / (count
// pdf(w_k)), so their sum f_x cos_x is the importance-sampled estimator of the environment's direct light. All have
// radius 0 (points, also for the VSL kind: a point light is a point) and depth 0.
#pragma once

#include <vector>

#include "manylight/light_kind.h"
#include "manylight/virtual_light.h"
#include "scene/scene.h"

namespace vslcuts {

// The sample count of `--direct-samples 0`: one per emissive triangle, at least 4096.
size_t defaultEmitterSamples(const Scene& scene);
// The environment's directional lights with `--direct-samples 0`.
constexpr size_t kDefaultEnvironmentSamples = 4096;

// Appends the triangle samples to `out`; returns how many. rMax = 0 gives point samples; the
// area-derived radius is multiplied by `shrink` (a progressive iteration's radius schedule)
// before the clamp to [rMin, rMax].
size_t appendEmitterSamples(const Scene& scene, size_t count, uint64_t seed, float rMin, float rMax,
                            std::vector<VirtualLight>& out, float shrink = 1.0f);
// Appends the punctual lights (point, spot, directional); returns how many.
size_t appendPunctualLights(const Scene& scene, std::vector<VirtualLight>& out);
// Appends `count` directional samples of the environment (none without one); returns how many.
size_t appendEnvironmentSamples(const Scene& scene, size_t count, uint64_t seed, std::vector<VirtualLight>& out);

// The contribution of a Point, Spot or Directional light at x before visibility (exact).
Spectrum emitterContribution(const VirtualLight& l, const ShadingPoint& x);

}  // namespace vslcuts
