// The real emitters: emissive triangles (area lights) and KHR_lights_punctual point, spot and
// directional lights. Next-event estimation chooses one in proportion to its power, or, with
// many emitters, by a light tree that weighs each by its bound at the receiver (EmitterTree);
// light tracing always chooses by power.
//
// Units: area lights emit radiance Le in W/(m^2 sr); point and spot lights have radiant intensity
// I = color * intensity in W/sr; a directional light gives irradiance E = color * intensity in
// W/m^2 at normal incidence. No photometric conversion is applied.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/math.h"
#include "core/sampling.h"
#include "material/texture.h"
#include "scene/emitter_tree.h"
#include "scene/environment.h"

namespace vslcuts {

class Scene;

enum class LightType : uint8_t { Area, Point, Spot, Directional };

struct PunctualLight {
  LightType type = LightType::Point;
  Vec3 position{0};
  Vec3 direction{0, 0, -1};  // where the light shines (spot, directional)
  Spectrum intensity{0};     // W/sr (point, spot) or W/m^2 (directional)
  float cosInner = 1, cosOuter = 0;
};

// The spot cone's falloff at cosAngle from its axis: 1 inside the inner cone, 0 outside the outer.
float spotFalloff(float cosInner, float cosOuter, float cosAngle);

struct LightSample {
  Vec3 wi;         // from the reference point towards the light (unit)
  float dist = 0;  // distance to the light point (infinite for directional)
  Spectrum L{0};   // radiance (area) or intensity / d^2 (punctual) arriving at the point
  float pdf = 0;   // solid angle (area) or discrete probability (delta lights)
  bool delta = false;
  Vec3 p, n;              // point and normal on the light (n = 0 for punctual)
  bool infinite = false;  // the environment: visibility is a ray to infinity along wi
};

// A ray leaving an emitter, for particle tracing: weight = emitted radiance (or intensity)
// times cosine over the joint density of light choice, position and direction.
struct EmissionSample {
  Vec3 p, n;           // origin and surface normal (n = 0 for punctual lights)
  Vec3 d;              // unit direction
  Spectrum weight{0};  // flux carried by this sample, W
};

// A uniform point on emissive triangle `tri`, on one of its emitting sides.
struct AreaPoint {
  Vec3 p, n;  // point and the emitting side's normal
  TexCoords uv;
  Spectrum Le{0};   // radiance leaving that side
  float area = 0;   // of the triangle
  float sides = 1;  // 2 for a double-sided emitter (a side was chosen with probability 1/2)
};

// How next-event estimation picks a light: by power alone, or by the emitter tree (auto: a pilot
// at the camera's points decides, with two or more emitters that are not infinitely far).
enum class LightSamplerKind : uint8_t { Auto, Power, Tree };
constexpr size_t kAutoTreeEmitters = 8;
const char* lightSamplerName(LightSamplerKind k);

class LightSet {
 public:
  // Chosen before Scene::commit; the sampler in use and why once built.
  LightSamplerKind samplerChoice = LightSamplerKind::Auto;
  // sample() draws a point of an emitting triangle uniformly in the solid angle it subtends at
  // the receiver (a spherical triangle) where its area over the squared distance to its
  // centroid is at least solidAngleMin (and the solid angle at most kMaxSphericalArea), else
  // uniformly in its area; infinity: always by area. The default is measured
  // (docs/benchmarks/sampling.md): below it the densities are nearly the same, and the
  // spherical triangle costs about a shadow ray.
  float solidAngleMin = kDefaultSolidAngleMin;
  static constexpr float kDefaultSolidAngleMin = 0.3f;
  static constexpr double kMaxSphericalArea = 6.22;
  // Whether sample() and pdfArea() take emitting triangle tri by solid angle from ref, and then
  // its spherical triangle.
  bool sphericalFor(const Scene& scene, uint32_t tri, const Vec3& ref, SphericalTriangle* st) const;
  bool useTree = false;
  std::string samplerReason;
  double treeSeconds = 0;  // build time of the emitter tree
  EmitterTree tree;        // over area, point and spot lights (global light indices)
  // Infinitely far lights (directional lights, the environment) are not in the tree: with the
  // tree sampler one of them is chosen with probability pInfinite, then by power among them.
  std::vector<uint32_t> infinite;
  Distribution1D infiniteDist;
  float pInfinite = 0;

  std::vector<uint32_t> emissiveTris;
  std::vector<PunctualLight> punctual;
  std::vector<int32_t> triLight;  // per scene triangle: index into emissiveTris or -1
  std::vector<double> power;      // per light (area triangles first, then punctual), W (luminance)
  Distribution1D distribution;
  size_t droppedBlack = 0;  // emissive-material triangles whose texture is black all over them
  // The environment around the scene: an image (envMap) or, without one, a uniform radiance
  // envL (W/(m^2 sr), 0: none). It is the last light of the distribution.
  Spectrum envL{0};
  std::shared_ptr<const EnvironmentMap> envMap;
  bool hasEnv() const { return envMap != nullptr || maxComponent(envL) > 0; }
  Spectrum envRadiance(const Vec3& dir) const { return envMap ? envMap->radiance(dir) : envL; }
  // A direction of the environment for u in [0,1)^2 by its own density (the map's, or uniform
  // on the sphere), and that solid-angle density (0 where the map is black).
  Vec3 sampleEnvDirection(const Vec2& u, float* pdf) const;
  float envDirectionPdf(const Vec3& dir) const { return envMap ? envMap->pdf(dir) : uniformSpherePdf(); }
  // Solid-angle density with which sample() picks direction dir of the environment (the same
  // for every receiver with either sampler).
  float pdfEnv(const Vec3& dir) const;

  void build(const Scene& scene);
  void buildSampler(const Scene& scene);  // the tree or not, from samplerChoice (part of build)
  // Auto with two or more finite emitters: both samplers tried at the camera's points, the one
  // with the lower variance x cost kept (lights.cpp); its figures, for the plan.
  void pilotSampler(const Scene& scene, size_t finite);
  // The pilot's cost of the tree, in rays per 4-wide level that its choices and pmfs visit.
  static constexpr double kPilotLevelCost = 0.2;
  double pilotPower = 0, pilotTree = 0;
  bool empty() const { return emissiveTris.empty() && punctual.empty() && !hasEnv(); }
  size_t count() const { return emissiveTris.size() + punctual.size() + (hasEnv() ? 1 : 0); }
  double totalPower() const { return distribution.total(); }

  // A light sample for the receiver at ref with geometric normal refN (on the side light may
  // arrive from; 0 for a point in space).
  bool sample(const Scene& scene, const Vec3& ref, const Vec3& refN, float uLight, const Vec2& u,
              LightSample* ls) const;
  // Solid-angle density with which sample() picks point pl (normal nl) on triangle tri for the
  // same receiver (ref, refN).
  float pdfArea(const Scene& scene, uint32_t tri, const Vec3& ref, const Vec3& refN, const Vec3& pl,
                const Vec3& nl) const;
  // The light choice of sample(): index and probability for the receiver (ref, refN).
  bool chooseFor(const Vec3& ref, const Vec3& refN, float u, size_t* index, float* pmf) const;
  float pmfFor(const Vec3& ref, const Vec3& refN, size_t index) const;
  // Emitted radiance leaving triangle tri at uv towards a viewer on the front (or back) side.
  Spectrum emitted(const Scene& scene, uint32_t tri, const TexCoords& uv, bool frontFace) const;
  static float spotFalloff(const PunctualLight& l, float cosAngle);
  // Power-proportional choice of a light (index and probability); false when there is none.
  bool choose(float u, size_t* index, float* pmf) const;
  // Emissive triangle i (index into emissiveTris): a uniform point (uPos) and, when double
  // sided, a side (uSide < 1/2: the front).
  AreaPoint sampleAreaPoint(const Scene& scene, size_t i, const Vec2& uPos, float uSide) const;
  // Power-proportional light choice, uniform position, cosine (area) or uniform (point, spot
  // cone) direction; directional lights start on a disc covering the scene.
  bool sampleEmission(const Scene& scene, float uLight, const Vec2& uPos, const Vec2& uDir, EmissionSample* es) const;
};

}  // namespace vslcuts
