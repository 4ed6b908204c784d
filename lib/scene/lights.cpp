#include "scene/lights.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "core/error.h"
#include "core/rng.h"
#include "image/metrics.h"
#include "scene/direct_light.h"
#include "scene/scene.h"

namespace vslcuts {

float spotFalloff(float cosInner, float cosOuter, float cosAngle) {
  // glTF's recommended smooth falloff: quadratic in the cosine between outer and inner cone.
  if (cosAngle >= cosInner) return 1;
  if (cosAngle <= cosOuter) return 0;
  float t = (cosAngle - cosOuter) / std::max(cosInner - cosOuter, 1e-6f);
  return t * t;
}

float LightSet::spotFalloff(const PunctualLight& l, float cosAngle) {
  return vslcuts::spotFalloff(l.cosInner, l.cosOuter, cosAngle);
}

namespace {

// Emitted luminance of a textured emissive triangle: the average over the texels whose centres
// it covers (bilinear lookups at texel centres return the texels; a triangle smaller than a
// texel takes its centroid and corners) and the maximum over every texel a lookup on it can
// read. A zero maximum means no emission anywhere on the triangle.
struct TexturedEmission {
  double average = 0, maximum = 0;
};

TexturedEmission texturedEmission(const Scene& scene, uint32_t t, const Material& m, const Texture& tex,
                                  double textureMax) {
  TexturedEmission out;
  const uint32_t* idx = &scene.mesh.indices[3 * size_t(t)];
  const int W = tex.width(), H = tex.height();
  // Texel coordinates as Texture::sample uses them: texel i's centre is at x = i.
  glm::dvec2 q[3];
  const TextureRef& ref = m.emissiveTex;
  const std::vector<Vec2>& uvs = ref.texCoord == 1 ? scene.mesh.uvs1 : scene.mesh.uvs;
  for (int k = 0; k < 3; ++k) {
    TexCoords tc;
    tc.set[ref.texCoord] = uvs[idx[k]];
    Vec2 uv = ref.uv(tc);  // the texture transform is affine: corners map to corners
    q[k] = glm::dvec2(double(uv.x) * W - 0.5, double(uv.y) * H - 0.5);
  }
  double scale = luminance(m.emission);
  auto lumAt = [&](int i, int j) {
    const Vec4 v = tex.texel(i, j);
    return scale * luminance(Spectrum(v.x, v.y, v.z));
  };
  auto sampled = [&] {  // centroid and corners
    double s = 0;
    for (Vec2 b : {Vec2(1 / 3.0f, 1 / 3.0f), Vec2(1, 0), Vec2(0, 1), Vec2(0, 0)}) {
      TexCoords uv;
      scene.pointOnTriangle(t, b, &uv);
      s += luminance(evalEmission(m, scene.textures, uv));
    }
    return s / 4;
  };
  double x0 = std::min({q[0].x, q[1].x, q[2].x}), x1 = std::max({q[0].x, q[1].x, q[2].x});
  double y0 = std::min({q[0].y, q[1].y, q[2].y}), y1 = std::max({q[0].y, q[1].y, q[2].y});
  bool finite = std::isfinite(x0) && std::isfinite(x1) && std::isfinite(y0) && std::isfinite(y1);
  // A triangle spanning the whole texture (or absurd uvs) reaches every texel: the texture's
  // maximum, and the average from lookups (corners and centroid, plus a barycentric grid).
  if (!finite || x1 - x0 + 3 >= W || y1 - y0 + 3 >= H) {
    out.maximum = scale * textureMax;
    double s = 0;
    int n = 0;
    for (int a = 0; a < 16; ++a)
      for (int b = 0; a + b < 16; ++b, ++n) {
        TexCoords uv;
        scene.pointOnTriangle(t, Vec2((a + 1 / 3.0f) / 16.0f, (b + 1 / 3.0f) / 16.0f), &uv);
        s += luminance(evalEmission(m, scene.textures, uv));
      }
    out.average = s / n;
    return out;
  }
  // Bilinear lookups at x read texels floor(x) and floor(x) + 1 (nearest ones floor(x + 0.5)).
  int i0 = int(std::floor(x0)), i1 = int(std::floor(x1)) + 1;
  int j0 = int(std::floor(y0)), j1 = int(std::floor(y1)) + 1;
  // Edge functions for the covered-centre test (either winding).
  auto edge = [](const glm::dvec2& a, const glm::dvec2& b, double x, double y) {
    return (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
  };
  double area = edge(q[0], q[1], q[2].x, q[2].y);
  double sum = 0;
  size_t covered = 0;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      double v = lumAt(i, j);
      out.maximum = std::max(out.maximum, v);
      if (area == 0) continue;
      double e0 = edge(q[1], q[2], i, j) / area, e1 = edge(q[2], q[0], i, j) / area, e2 = edge(q[0], q[1], i, j) / area;
      if (e0 >= 0 && e1 >= 0 && e2 >= 0) sum += v, ++covered;
    }
  out.average = covered > 0 ? sum / double(covered) : sampled();
  return out;
}

}  // namespace

void LightSet::build(const Scene& scene) {
  size_t nt = scene.mesh.triMaterial.size();
  triLight.assign(nt, -1);
  emissiveTris.clear();
  power.clear();
  droppedBlack = 0;
  // Each emissive texture's largest texel luminance, once.
  std::vector<double> texMax(scene.textures.size(), -1.0);
  for (uint32_t t = 0; t < nt; ++t) {
    const Material& m = scene.materials[scene.mesh.triMaterial[t]];
    if (!m.isEmissive()) continue;
    double lum = luminance(m.emission);
    const int ti = m.emissiveTex.index;
    if (ti >= 0 && scene.textures[ti].texelCount() > 0) {
      const Texture& tex = scene.textures[ti];
      double& tm = texMax[ti];
      if (tm < 0) {
        tm = 0;
        for (size_t k = 0; k < tex.texelCount(); ++k) {
          Vec4 v = tex.at(k);
          tm = std::max(tm, double(luminance(Spectrum(v.x, v.y, v.z))));
        }
      }
      TexturedEmission te = texturedEmission(scene, t, m, tex, tm);
      if (!(te.maximum > 0)) {  // black everywhere on this triangle: not a light
        ++droppedBlack;
        continue;
      }
      // Light choice follows the covered texels' emission; a floor of 1% of the brightest
      // reachable texel keeps every triangle that emits anywhere samplable (any positive
      // choice probability where there is emission keeps next-event estimation and light
      // tracing unbiased).
      lum = std::max(te.average, 0.01 * te.maximum);
    }
    // Power of a Lambertian emitter: pi * A * Le per emitting side.
    double p = kPi * double(scene.triangleArea(t)) * lum * (m.doubleSided ? 2 : 1);
    if (std::isinf(p))
      throw InputError(scene.name, "emissive triangle " + std::to_string(t) +
                                       " has an infinite power (its area x radiance overflows)");
    if (!(p > 0)) continue;
    triLight[t] = int32_t(emissiveTris.size());
    emissiveTris.push_back(t);
    power.push_back(p);
  }
  const Box3& b = scene.bounds();
  float radius = 0.5f * std::max(b.diagonal(), 1e-6f);
  for (const PunctualLight& l : punctual) {
    double p = luminance(l.intensity);
    switch (l.type) {
      case LightType::Point:
        p *= 4 * kPi;
        break;
      case LightType::Spot:
        p *= 2 * kPi * (1 - 0.5 * (l.cosInner + l.cosOuter));
        break;
      case LightType::Directional:
        p *= kPi * radius * radius;
        break;
      default:
        break;
    }
    if (!std::isfinite(p))
      throw InputError(scene.name, "a punctual light has an infinite power (its intensity overflows over the scene)");
    power.push_back(std::max(p, 0.0));
  }
  // The environment's flux into the bounding sphere of radius R: L x pi x 4 pi R^2, which is also
  // the expected weight of its emission samples (sampleEmission), so particles carry ~equal flux.
  if (hasEnv())
    power.push_back(kPi * double(radius) * radius * (envMap ? envMap->integral() : 4 * kPi * luminance(envL)));
  if (!power.empty() && !std::isfinite(power.back()))
    throw InputError(scene.name, "the environment's power over the scene is infinite");
  distribution = Distribution1D(power);
  buildSampler(scene);
}

const char* lightSamplerName(LightSamplerKind k) {
  switch (k) {
    case LightSamplerKind::Power:
      return "power";
    case LightSamplerKind::Tree:
      return "tree";
    default:
      return "auto";
  }
}

void LightSet::buildSampler(const Scene& scene) {
  auto t0 = std::chrono::steady_clock::now();
  // The finite emitters' bounds for the tree, in the global light order; infinite ones aside.
  infinite.clear();
  std::vector<EmitterBounds> eb(count());
  std::vector<double> infPower;
  size_t finite = 0;
  for (size_t i = 0; i < emissiveTris.size(); ++i) {
    uint32_t t = emissiveTris[i];
    const uint32_t* idx = &scene.mesh.indices[3 * size_t(t)];
    EmitterBounds& b = eb[i];
    for (int k = 0; k < 3; ++k) b.box.extend(scene.mesh.positions[idx[k]]);
    b.w = scene.triangleNormal(t);
    b.phi = float(power[i]);
    b.cosO = 1;  // one normal
    b.cosE = 0;  // Lambertian: emission up to 90 degrees from it
    b.twoSided = scene.materials[scene.mesh.triMaterial[t]].doubleSided;
    finite += power[i] > 0;
  }
  for (size_t k = 0; k < punctual.size(); ++k) {
    const PunctualLight& l = punctual[k];
    size_t i = emissiveTris.size() + k;
    if (l.type == LightType::Directional) {
      infinite.push_back(uint32_t(i));
      infPower.push_back(power[i]);
      continue;
    }
    EmitterBounds& b = eb[i];
    b.box.extend(l.position);
    b.phi = float(power[i]);
    if (l.type == LightType::Spot) {
      // Full intensity within the inner cone (theta_o), falling to zero at the outer one.
      b.w = l.direction;
      b.cosO = l.cosInner;
      b.cosE = std::cos(std::max(
          0.0f, std::acos(std::clamp(l.cosOuter, -1.0f, 1.0f)) - std::acos(std::clamp(l.cosInner, -1.0f, 1.0f))));
    } else {
      b.cosO = -1;  // every direction
      b.cosE = 0;
    }
    finite += power[i] > 0;
  }
  if (hasEnv()) {
    infinite.push_back(uint32_t(count() - 1));
    infPower.push_back(power.back());
  }
  infiniteDist = Distribution1D(infPower);
  char why[160];
  switch (samplerChoice) {
    case LightSamplerKind::Power:
      useTree = false;
      samplerReason = "--light-sampler power";
      break;
    case LightSamplerKind::Tree:
      useTree = true;
      samplerReason = "--light-sampler tree";
      break;
    default:
      // Both samplers are built, and a pilot at the camera's points decides (pilotSampler).
      useTree = finite >= 2;
      std::snprintf(why, sizeof why, "auto: %zu finite emitter%s", finite, finite == 1 ? "" : "s");
      samplerReason = why;
  }
  tree = EmitterTree();
  if (useTree) {
    for (uint32_t i : infinite) eb[i].phi = 0;  // not in the tree
    tree.build(eb);
    // Infinitely far lights take a share like one more tree: 1 / (1 + 1) with one of them.
    size_t ni = infiniteDist.empty() ? 0 : infinite.size();
    pInfinite = ni == 0 ? 0.0f : tree.empty() ? 1.0f : float(ni) / float(ni + 1);
  }
  treeSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (samplerChoice == LightSamplerKind::Auto && useTree) pilotSampler(scene, finite);
}

// --light-sampler auto: at kPilotPoints x kPilotPoints points of the image, kPilotSamples camera
// samples each (jittered in a pixel of a nominal image kPilotPixels wide), the emission seen
// plus the path tracer's direct-light estimator (a light sample and a BSDF sample, MIS-weighted:
// direct_light.h) at the primary hit and at the vertex one BSDF sample further, the same random
// numbers with both samplers. The figure of merit is what relMSE at equal time measures:
// relative variance x cost. The relative variance sums over the points the estimator's variance
// over (mean^2 + 0.01), relMSE's weight (image/metrics.cpp). The cost is the rays traced, plus
// kPilotLevelCost of a ray per 4-wide tree level that the tree's light choices and pmfs visited
// (counted, EmitterTree::countLevels). kPilotLevelCost is fitted to the path tracer's time with
// either sampler at equal samples on seven scenes (docs/benchmarks/feature_pairs.md):
// 0.19-0.29, median 0.21. A cost model rather than a clock keeps the choice, and so the image,
// the same on every run.
void LightSet::pilotSampler(const Scene& scene, size_t finite) {
  constexpr int kPilotPoints = 16, kPilotSamples = 16;
  double var[2] = {0, 0};
  double relVar[2] = {0, 0};
  double total[2] = {0, 0};  // the points' mean estimates summed, per sampler
  int points = 0;
  RayCounters counters[2];
  uint64_t levels = 0;  // 4-wide tree levels visited by the tree's light choices and pmfs
  const float aspect = scene.camera.aspectRatio > 0 ? scene.camera.aspectRatio : 1.0f;
  const int w = aspect >= 1 ? kPilotPoints : std::max(1, int(kPilotPoints * aspect));
  const int h = aspect >= 1 ? std::max(1, int(kPilotPoints / aspect)) : kPilotPoints;
  // Each point is a pixel of a nominal image kPilotPixels wide, sampled as a render samples
  // it: the jitter's variance (an emitter's edge, say) is the same for both samplers and
  // dilutes what the light choice changes, as it does in the image.
  constexpr int kPilotPixels = 256;
  const int nw = kPilotPixels * w / std::max(w, h), nh = kPilotPixels * h / std::max(w, h);
  for (int py = 0; py < h; ++py)
    for (int px = 0; px < w; ++px) {
      Rng rng = Rng::forKey(0x70696c6f74ULL, uint64_t(py) * 4096 + uint64_t(px));
      const float cx = std::floor((px + 0.5f) * float(nw) / float(w)),
                  cy = std::floor((py + 0.5f) * float(nh) / float(h));
      double sum[2] = {0, 0}, sum2[2] = {0, 0};
      bool lit = false;
      for (int k = 0; k < kPilotSamples; ++k) {
        const Rng start = rng;
        for (int t = 0; t < 2; ++t) {
          useTree = t == 1;
          EmitterTree::countLevels(t == 1 ? &levels : nullptr);
          rng = start;  // the same random numbers for both
          ++counters[t].cameraRays;
          SurfaceInteraction si;
          Ray ray = scene.camera.generateRay(cx + rng.uniform(), cy + rng.uniform(), nw, nh);
          double e = 0;
          if (scene.intersect(ray, &si)) {
            if (si.tri < triLight.size() && triLight[si.tri] >= 0)
              e += luminance(emitted(scene, si.tri, si.uv, si.frontFace));
            Frame frame;
            SurfaceBsdf bsdf = scene.bsdf(si, &frame);
            const Vec3 wo = frame.toLocal(-ray.d);
            if (wo.z > 0 && bsdf.hasNonDelta()) {
              lit = true;
              // Direct light at x, and one bounce: the light that a BSDF sample finds at the
              // next vertex through that vertex's direct light (the part of a path's variance
              // the light choice does not change dilutes the part it does).
              e += luminance(directLighting(scene, si, bsdf, frame, wo, rng, counters[t]));
              BsdfSample bs;
              const float uc = rng.uniform();
              const Vec2 ub(rng.uniform(), rng.uniform());
              if (bsdf.sample(wo, uc, ub, &bs) && !bs.delta) {
                const Vec3 wi = frame.toWorld(bs.wi);
                SurfaceInteraction y;
                ++counters[t].bounceRays;
                if (scene.intersect(Ray{offsetRayOrigin(si.p, si.ng, wi), wi, kInf}, &y)) {
                  Frame fy;
                  SurfaceBsdf by = scene.bsdf(y, &fy);
                  const Vec3 woy = fy.toLocal(-wi);
                  if (woy.z > 0 && by.hasNonDelta()) {
                    e += luminance(bs.weight * directLighting(scene, y, by, fy, woy, rng, counters[t]));
                  }
                }
              }
            }
          }
          if (!std::isfinite(e)) e = 0;
          sum[t] += e, sum2[t] += e * e;
        }
      }
      if (!lit) continue;  // no direct light estimated there
      const double pooled = (sum[0] + sum[1]) / (2 * kPilotSamples);
      for (int t = 0; t < 2; ++t) {
        double m = sum[t] / kPilotSamples;
        double v = std::max(0.0, sum2[t] / kPilotSamples - m * m) * kPilotSamples / (kPilotSamples - 1);
        var[t] += v;
        relVar[t] += v / (pooled * pooled + kRelMseEpsilon);
        total[t] += m;
      }
      ++points;
    }
  EmitterTree::countLevels(nullptr);
  // Cost per sample in rays: those traced, and for the tree the 4-wide levels its light
  // choices and pmfs visited.
  auto rays = [&](int t) {
    return double(counters[t].cameraRays + counters[t].shadowRays + counters[t].bounceRays) +
           (t == 1 ? kPilotLevelCost * double(levels) : 0.0);
  };
  pilotPower = relVar[0] * rays(0);
  pilotTree = relVar[1] * rays(1);
  // Both samplers estimate the same light, so a sampler whose total falls well short of the
  // other's missed rare bright samples, and its sample variance says nothing of its variance:
  // on a street of 10^4 spot lights, power sampling picked no light near the camera in the
  // pilot's 7,500 choices (variance 0, and 674x the tree's error at equal time). Short means
  // below the other's total by 3.29 standard errors of the difference (99.9%, one-sided; the
  // shared random numbers correlate the two, which only widens it) and by a tenth of it. The
  // standard errors come from the points' variances: var[t] / kPilotSamples per point.
  const double se = std::sqrt((var[0] + var[1]) / kPilotSamples);
  auto shortOf = [&](int t) { return total[1 - t] - total[t] > std::max(3.29 * se, 0.1 * total[1 - t]); };
  const int missed = shortOf(0) ? 0 : shortOf(1) ? 1 : -1;
  // No light reached a camera point (or the camera sees nothing): the pilot cannot tell, and
  // the count decides (the tree above kAutoTreeEmitters, where it scales).
  const bool told = pilotPower > 0 || pilotTree > 0;
  useTree = missed >= 0 ? missed == 0 : told ? pilotTree < pilotPower : finite > kAutoTreeEmitters;
  char why[260];
  if (missed >= 0)
    std::snprintf(
        why, sizeof why,
        "auto: %zu finite emitters; pilot at %d camera points: %s sampling found %.3g of the %.3g that %s found",
        finite, points, missed == 0 ? "power" : "tree", total[missed], total[1 - missed],
        missed == 0 ? "tree" : "power");
  else if (told)
    std::snprintf(
        why, sizeof why,
        "auto: %zu finite emitters; pilot at %d camera points: relative variance x cost %.3g (power), %.3g (tree)",
        finite, points, pilotPower, pilotTree);
  else
    std::snprintf(why, sizeof why,
                  "auto: %zu finite emitters (%s than %zu); the pilot's %d camera points see no direct light", finite,
                  useTree ? "more" : "no more", kAutoTreeEmitters, points);
  samplerReason = why;
}

bool LightSet::chooseFor(const Vec3& ref, const Vec3& refN, float u, size_t* i, float* pmf) const {
  if (!useTree) return choose(u, i, pmf);
  double ud = u;
  if (ud < pInfinite) {
    size_t k = infiniteDist.sample(float(ud / pInfinite));
    *i = infinite[k];
    *pmf = pInfinite * infiniteDist.pmf(k);
    return *pmf > 0;
  }
  uint32_t li;
  float pt;
  if (!tree.sample(ref, refN, pInfinite > 0 ? (ud - pInfinite) / (1 - pInfinite) : ud, &li, &pt)) return false;
  *i = li;
  *pmf = (1 - pInfinite) * pt;
  return *pmf > 0;
}

float LightSet::pmfFor(const Vec3& ref, const Vec3& refN, size_t i) const {
  if (!useTree) return distribution.empty() ? 0.0f : distribution.pmf(i);
  for (size_t k = 0; k < infinite.size(); ++k)
    if (infinite[k] == i) return pInfinite * infiniteDist.pmf(k);
  return (1 - pInfinite) * tree.pmf(ref, refN, uint32_t(i));
}

Spectrum LightSet::emitted(const Scene& scene, uint32_t tri, const TexCoords& uv, bool frontFace) const {
  const Material& m = scene.materials[scene.mesh.triMaterial[tri]];
  if (!frontFace && !m.doubleSided) return Spectrum(0);
  return evalEmission(m, scene.textures, uv);
}

float LightSet::pdfEnv(const Vec3& dir) const {
  if (!hasEnv() || distribution.empty()) return 0;
  // The environment is infinite: its choice does not depend on the receiver.
  float pmf = pmfFor(Vec3(0), Vec3(0), emissiveTris.size() + punctual.size());
  return pmf * envDirectionPdf(dir);
}

Vec3 LightSet::sampleEnvDirection(const Vec2& u, float* pdf) const {
  if (envMap) return envMap->sample(u, pdf);
  *pdf = uniformSpherePdf();
  return sampleUniformSphere(u);
}

bool LightSet::choose(float u, size_t* i, float* pmf) const {
  if (distribution.empty()) return false;
  *i = distribution.sample(u);
  *pmf = distribution.pmf(*i);
  return *pmf > 0;
}

bool LightSet::sphericalFor(const Scene& scene, uint32_t tri, const Vec3& ref, SphericalTriangle* st) const {
  if (!(solidAngleMin < kInf)) return false;
  const uint32_t* idx = &scene.mesh.indices[3 * size_t(tri)];
  const glm::dvec3 r(ref), a = glm::dvec3(scene.mesh.positions[idx[0]]) - r,
                           b = glm::dvec3(scene.mesh.positions[idx[1]]) - r,
                           c = glm::dvec3(scene.mesh.positions[idx[2]]) - r;
  // The cheap test first: area over squared distance to the centroid (the solid angle of a
  // triangle facing the receiver), no transcendental function.
  const glm::dvec3 m = (a + b + c) / 3.0;
  const double area2 = glm::dot(glm::cross(b - a, c - a), glm::cross(b - a, c - a));  // (2 area)^2
  const double d2 = glm::dot(m, m);
  if (area2 < 4 * double(solidAngleMin) * double(solidAngleMin) * d2 * d2) return false;
  *st = sphericalTriangle(a, b, c);
  return st->area > 0 && st->area <= kMaxSphericalArea;
}

namespace {
// Where the ray from o along w meets triangle tri's plane, as the barycentrics pointOnTriangle
// takes (the weights of its first two vertices), clamped onto the triangle against rounding
// (Moller and Trumbore 1997); false when w runs along the plane.
bool rayTriangleBarycentrics(const Scene& scene, uint32_t tri, const Vec3& o, const Vec3& w, Vec2* b) {
  const uint32_t* idx = &scene.mesh.indices[3 * size_t(tri)];
  const glm::dvec3 v0(scene.mesh.positions[idx[0]]), e1 = glm::dvec3(scene.mesh.positions[idx[1]]) - v0,
                                                     e2 = glm::dvec3(scene.mesh.positions[idx[2]]) - v0, d(w);
  const glm::dvec3 pv = glm::cross(d, e2);
  const double det = glm::dot(e1, pv);
  if (!(std::abs(det) > 0)) return false;
  const glm::dvec3 tv = glm::dvec3(o) - v0, qv = glm::cross(tv, e1);
  double b1 = std::clamp(glm::dot(tv, pv) / det, 0.0, 1.0), b2 = std::clamp(glm::dot(d, qv) / det, 0.0, 1.0);
  if (b1 + b2 > 1) {
    const double s = b1 + b2;
    b1 /= s;
    b2 /= s;
  }
  *b = Vec2(float(1 - b1 - b2), float(b1));
  return true;
}
}  // namespace

bool LightSet::sample(const Scene& scene, const Vec3& ref, const Vec3& refN, float uLight, const Vec2& u,
                      LightSample* ls) const {
  size_t i;
  float pl;
  if (!chooseFor(ref, refN, uLight, &i, &pl)) return false;
  if (i < emissiveTris.size()) {
    uint32_t tri = emissiveTris[i];
    TexCoords uv;
    SphericalTriangle st;
    const bool spherical = sphericalFor(scene, tri, ref, &st);
    Vec2 b;
    if (!spherical)
      b = sampleUniformTriangle(u);
    else if (!rayTriangleBarycentrics(scene, tri, ref, sampleSphericalTriangle(st, u), &b))
      return false;
    Vec3 p = scene.pointOnTriangle(tri, b, &uv);
    Vec3 n = scene.triangleNormal(tri);
    Vec3 d = p - ref;
    float d2 = glm::dot(d, d);
    if (!(d2 > 0)) return false;
    float dist = std::sqrt(d2);
    Vec3 wi = d / dist;
    float cosL = -glm::dot(n, wi);  // > 0 when ref sees the front side
    Spectrum le = emitted(scene, tri, uv, cosL > 0);
    float absCos = std::abs(cosL);
    if (absCos == 0 || isBlack(le)) return false;
    ls->wi = wi;
    ls->dist = dist;
    ls->L = le;
    // Solid-angle densities: the spherical triangle's uniform one, or the area's converted.
    ls->pdf = spherical ? float(pl / st.area) : pl / scene.triangleArea(tri) * d2 / absCos;
    ls->delta = false;
    ls->p = p;
    ls->n = cosL > 0 ? n : -n;
    return std::isfinite(ls->pdf);
  }
  if (i == emissiveTris.size() + punctual.size()) {  // the environment
    float pdfDir;
    Vec3 w = sampleEnvDirection(u, &pdfDir);
    if (!(pdfDir > 0)) return false;
    ls->wi = w;
    ls->dist = kInf;
    ls->L = envRadiance(w);
    ls->pdf = pl * pdfDir;
    ls->delta = false;
    ls->infinite = true;
    ls->p = ref + w * (2 * scene.bounds().diagonal() + 1);
    ls->n = -w;
    return true;
  }
  const PunctualLight& l = punctual[i - emissiveTris.size()];
  ls->delta = true;
  ls->pdf = pl;
  ls->n = Vec3(0);
  if (l.type == LightType::Directional) {
    ls->wi = -l.direction;
    ls->dist = kInf;
    ls->L = l.intensity;
    ls->p = ref + ls->wi * (2 * scene.bounds().diagonal() + 1);
    return true;
  }
  Vec3 d = l.position - ref;
  float d2 = glm::dot(d, d);
  if (!(d2 > 0)) return false;
  ls->dist = std::sqrt(d2);
  ls->wi = d / ls->dist;
  ls->p = l.position;
  float fall = l.type == LightType::Spot ? spotFalloff(l, glm::dot(-ls->wi, l.direction)) : 1.0f;
  ls->L = l.intensity * (fall / d2);
  return fall > 0;
}

float LightSet::pdfArea(const Scene& scene, uint32_t tri, const Vec3& ref, const Vec3& refN, const Vec3& pl,
                        const Vec3& nl) const {
  int32_t li = triLight[tri];
  if (li < 0) return 0;
  SphericalTriangle st;
  if (sphericalFor(scene, tri, ref, &st)) return float(pmfFor(ref, refN, size_t(li)) / st.area);
  Vec3 d = pl - ref;
  float d2 = glm::dot(d, d);
  float absCos = std::abs(glm::dot(nl, d)) / std::sqrt(d2);
  if (absCos == 0) return 0;
  return pmfFor(ref, refN, size_t(li)) / scene.triangleArea(tri) * d2 / absCos;
}

AreaPoint LightSet::sampleAreaPoint(const Scene& scene, size_t i, const Vec2& uPos, float uSide) const {
  uint32_t tri = emissiveTris[i];
  const Material& m = scene.materials[scene.mesh.triMaterial[tri]];
  AreaPoint a;
  a.p = scene.pointOnTriangle(tri, sampleUniformTriangle(uPos), &a.uv);
  a.n = scene.triangleNormal(tri);
  if (m.doubleSided) {  // a side, each with probability 1/2
    a.sides = 2;
    if (uSide >= 0.5f) a.n = -a.n;
  }
  a.area = scene.triangleArea(tri);
  a.Le = evalEmission(m, scene.textures, a.uv);
  return a;
}

bool LightSet::sampleEmission(const Scene& scene, float uLight, const Vec2& uPos, const Vec2& uDir,
                              EmissionSample* es) const {
  size_t i;
  float pl;
  if (!choose(uLight, &i, &pl)) return false;
  if (i < emissiveTris.size()) {
    AreaPoint a = sampleAreaPoint(scene, i, uPos, uDir.x);
    Vec2 ud = uDir;
    if (a.sides > 1) ud.x = ud.x < 0.5f ? ud.x * 2 : (ud.x - 0.5f) * 2;  // reused for the direction
    Vec3 local = sampleCosineHemisphere(ud);
    es->p = a.p;
    es->d = Frame::fromNormal(a.n).toWorld(local);
    es->n = a.n;
    // Le cos / (pl * 1/A * cos/pi * 1/sides) = Le pi A sides / pl.
    es->weight = a.Le * (kPi * a.area * a.sides / pl);
    return local.z > 0;
  }
  if (i == emissiveTris.size() + punctual.size()) {
    // The environment: light arriving from direction w (uniform on the sphere) enters through a
    // disc of the scene's bounding radius perpendicular to w: weight = L 4 pi (pi R^2) / pl.
    const Box3& b = scene.bounds();
    float radius = 0.5f * std::max(b.diagonal(), 1e-6f);
    float pdfDir;
    Vec3 w = sampleEnvDirection(uDir, &pdfDir);
    if (!(pdfDir > 0)) return false;
    Frame f = Frame::fromNormal(w);
    Vec2 d = sampleConcentricDisk(uPos) * radius;
    es->n = Vec3(0);
    es->d = -w;
    es->p = b.centre() + w * (radius * 1.01f) + f.t * d.x + f.b * d.y;
    es->weight = envRadiance(w) * (kPi * radius * radius / (pdfDir * pl));
    return true;
  }
  const PunctualLight& l = punctual[i - emissiveTris.size()];
  es->n = Vec3(0);
  if (l.type == LightType::Directional) {
    // A disc of the scene's bounding radius, perpendicular to the light, outside the scene.
    const Box3& b = scene.bounds();
    float radius = 0.5f * std::max(b.diagonal(), 1e-6f);
    Frame f = Frame::fromNormal(l.direction);
    Vec2 d = sampleConcentricDisk(uPos) * radius;
    es->p = b.centre() - l.direction * (radius * 1.01f) + f.t * d.x + f.b * d.y;
    es->d = l.direction;
    es->weight = l.intensity * (kPi * radius * radius / pl);
    return true;
  }
  es->p = l.position;
  if (l.type == LightType::Point) {
    es->d = sampleUniformSphere(uDir);
    es->weight = l.intensity * (4 * kPi / pl);
    return true;
  }
  // Spot: uniform in the outer cone, weighted by the falloff.
  float omc = 1 - l.cosOuter;
  Vec3 local = sampleUniformCone(uDir, omc);
  es->d = Frame::fromNormal(l.direction).toWorld(local);
  float fall = spotFalloff(l, local.z);
  es->weight = l.intensity * (fall * 2 * kPi * omc / pl);
  return fall > 0;
}

}  // namespace vslcuts
