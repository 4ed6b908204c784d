#include "manylight/emitter_samples.h"

#include <algorithm>
#include <cmath>

#include "core/rng.h"

namespace vslcuts {

size_t defaultEmitterSamples(const Scene& scene) { return std::max<size_t>(4096, scene.lights.emissiveTris.size()); }

size_t appendEmitterSamples(const Scene& scene, size_t count, uint64_t seed, float rMin, float rMax,
                            std::vector<VirtualLight>& out, float shrink) {
  const LightSet& ls = scene.lights;
  if (ls.emissiveTris.empty() || count == 0) return 0;
  // The triangles' own power distribution: stratifying over the CDF of every light would spend
  // the samples that land on punctual lights (which enter the tree as themselves), so a scene
  // whose point lights carry most of the power kept almost none of its triangle samples.
  const Distribution1D tris(
      std::vector<double>(ls.power.begin(), ls.power.begin() + ptrdiff_t(ls.emissiveTris.size())));
  if (tris.empty()) return 0;
  size_t added = 0;
  out.reserve(out.size() + count);
  for (size_t k = 0; k < count; ++k) {
    Rng rng = Rng::forKey(seed ^ 0x6469726563745f73ULL, k);
    float uLight = float((double(k) + rng.uniform()) / double(count));
    const size_t i = tris.sample(std::min(uLight, 0.99999994f));
    const float pl = tris.pmf(i);
    float u0 = rng.uniform(), u1 = rng.uniform(), us = rng.uniform();
    AreaPoint a = ls.sampleAreaPoint(scene, i, Vec2(u0, u1), us);
    if (isBlack(a.Le) || !(pl > 0)) continue;
    VirtualLight l;
    l.p = a.p;
    l.frame = Frame::fromNormal(a.n);
    l.wIn = Vec3(0, 0, 1);
    l.bsdf = ReflectionBsdf::lambert(Spectrum(1));
    l.flux = a.Le * float(kPi * double(a.area) * a.sides / (double(count) * pl));
    l.ng = a.n;
    l.depth = 0;
    if (rMax > 0) {
      double expected = std::max(1.0, double(count) * pl);
      l.radius = std::clamp(shrink * float(std::sqrt(double(a.area) / (kPi * expected))), rMin, rMax);
    }
    out.push_back(l);
    ++added;
  }
  return added;
}

namespace {
// A light whose emission is not a BSDF's: the Lambertian lobe of albedo 1 only sets the tree's
// emission bound (flux / pi per unit cosine), which the normal cone of its kind then widens.
VirtualLight emitterLight(EmitterKind kind, const Vec3& p, const Vec3& n, const Spectrum& flux) {
  VirtualLight l;
  l.p = p;
  l.frame = Frame::fromNormal(n);
  l.wIn = Vec3(0, 0, 1);
  l.bsdf = ReflectionBsdf::lambert(Spectrum(1));
  l.flux = flux;
  l.ng = Vec3(0);  // shadow rays end at the light itself
  l.depth = 0;
  l.emitter = kind;
  return l;
}

Vec3 farStandIn(const Scene& scene, const Vec3& dir) {
  const Box3& b = scene.bounds();
  return 0.5f * (b.lo + b.hi) - dir * farLightDistance(b.diagonal());
}
}  // namespace

size_t appendPunctualLights(const Scene& scene, std::vector<VirtualLight>& out) {
  size_t added = 0;
  for (const PunctualLight& pl : scene.lights.punctual) {
    if (isBlack(pl.intensity)) continue;
    Spectrum flux = pl.intensity * float(kPi);
    if (pl.type == LightType::Directional) {
      out.push_back(emitterLight(EmitterKind::Directional, farStandIn(scene, pl.direction), pl.direction, flux));
    } else if (pl.type == LightType::Spot) {
      VirtualLight l = emitterLight(EmitterKind::Spot, pl.position, pl.direction, flux);
      l.wIn = Vec3(pl.cosInner, pl.cosOuter, 0);
      out.push_back(l);
    } else {
      out.push_back(emitterLight(EmitterKind::Point, pl.position, Vec3(0, 0, 1), flux));
    }
    ++added;
  }
  return added;
}

size_t appendEnvironmentSamples(const Scene& scene, size_t count, uint64_t seed, std::vector<VirtualLight>& out) {
  const LightSet& ls = scene.lights;
  if (!ls.hasEnv() || count == 0) return 0;
  size_t added = 0;
  out.reserve(out.size() + count);
  // A shifted Hammersley set: (k + jitter) / N in one dimension, the base-2 radical inverse of k
  // plus one random shift (mod 1) per set in the other. Point k is uniform within its stratum of
  // the first dimension and, by the shift, uniform in the second, independently: the N points
  // together integrate the square exactly in expectation (an unbiased estimator), stratified in
  // both dimensions.
  const double shift = Rng::forKey(seed ^ 0x656e765f73686674ULL, 0).uniform();
  for (size_t k = 0; k < count; ++k) {
    Rng rng = Rng::forKey(seed ^ 0x656e765f73616d70ULL, k);
    double r = radicalInverse2(uint32_t(k)) + shift;
    float ux = std::min(float(r - std::floor(r)), 0.99999994f);
    float uy = std::min(float((double(k) + rng.uniform()) / double(count)), 0.99999994f);
    float pdf;
    Vec3 w = ls.sampleEnvDirection(Vec2(ux, uy), &pdf);
    if (!(pdf > 0)) continue;
    Spectrum E = ls.envRadiance(w) / (float(count) * pdf);
    if (isBlack(E) || !std::isfinite(luminance(E))) continue;
    // Light arriving from w shines along -w.
    out.push_back(emitterLight(EmitterKind::Directional, farStandIn(scene, -w), -w, E * float(kPi)));
    ++added;
  }
  return added;
}

Spectrum emitterContribution(const VirtualLight& l, const ShadingPoint& x) {
  const float invPi = float(1 / kPi);
  if (l.emitter == EmitterKind::Directional) {
    Vec3 wx = x.frame.toLocal(-l.frame.n);
    if (wx.z <= 0) return Spectrum(0);
    return l.flux * x.bsdf.eval(x.wo, wx) * (invPi * wx.z);
  }
  glm::dvec3 dd = glm::dvec3(l.p) - glm::dvec3(x.si.p);
  double d2 = glm::dot(dd, dd);
  if (!(d2 > 0)) return Spectrum(0);
  Vec3 w = Vec3(dd / std::sqrt(d2));
  Vec3 wx = x.frame.toLocal(w);
  if (wx.z <= 0) return Spectrum(0);
  float fall = l.emitter == EmitterKind::Spot ? spotFalloff(l.wIn.x, l.wIn.y, glm::dot(-w, l.frame.n)) : 1.0f;
  if (!(fall > 0)) return Spectrum(0);
  return l.flux * x.bsdf.eval(x.wo, wx) * float(invPi * fall * wx.z / d2);
}

}  // namespace vslcuts
