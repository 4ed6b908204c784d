#include "scene/lights.h"

#include "scene/scene.h"

namespace vslcuts {

float LightSet::spotFalloff(const PunctualLight& l, float cosAngle) {
  // glTF's recommended smooth falloff: quadratic in the cosine between outer and inner cone.
  if (cosAngle >= l.cosInner) return 1;
  if (cosAngle <= l.cosOuter) return 0;
  float t = (cosAngle - l.cosOuter) / std::max(l.cosInner - l.cosOuter, 1e-6f);
  return t * t;
}

void LightSet::build(const Scene& scene) {
  size_t nt = scene.mesh.triMaterial.size();
  triLight.assign(nt, -1);
  emissiveTris.clear();
  power.clear();
  for (uint32_t t = 0; t < nt; ++t) {
    const Material& m = scene.materials[scene.mesh.triMaterial[t]];
    if (!m.isEmissive()) continue;
    Spectrum le = m.emission;
    if (m.emissiveTex >= 0) le *= Spectrum(scene.textures[m.emissiveTex].average());
    // Power of a Lambertian emitter: pi * A * Le per emitting side.
    double p = kPi * double(scene.triangleArea(t)) * luminance(le) * (m.doubleSided ? 2 : 1);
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
      case LightType::Point: p *= 4 * kPi; break;
      case LightType::Spot: p *= 2 * kPi * (1 - 0.5 * (l.cosInner + l.cosOuter)); break;
      case LightType::Directional: p *= kPi * radius * radius; break;
      default: break;
    }
    power.push_back(std::max(p, 0.0));
  }
  distribution = Distribution1D(power);
}

Spectrum LightSet::emitted(const Scene& scene, uint32_t tri, const Vec2& uv, bool frontFace) const {
  const Material& m = scene.materials[scene.mesh.triMaterial[tri]];
  if (!frontFace && !m.doubleSided) return Spectrum(0);
  return evalEmission(m, scene.textures, uv);
}

bool LightSet::choose(float u, size_t* i, float* pmf) const {
  if (distribution.empty()) return false;
  *i = distribution.sample(u);
  *pmf = distribution.pmf(*i);
  return *pmf > 0;
}

bool LightSet::sample(const Scene& scene, const Vec3& ref, float uLight, const Vec2& u,
                      LightSample* ls) const {
  size_t i;
  float pl;
  if (!choose(uLight, &i, &pl)) return false;
  if (i < emissiveTris.size()) {
    uint32_t tri = emissiveTris[i];
    Vec2 uv;
    Vec3 p = scene.pointOnTriangle(tri, sampleUniformTriangle(u), &uv);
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
    ls->pdf = pl / scene.triangleArea(tri) * d2 / absCos;  // area -> solid angle
    ls->delta = false;
    ls->p = p;
    ls->n = cosL > 0 ? n : -n;
    return std::isfinite(ls->pdf);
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

float LightSet::pdfArea(const Scene& scene, uint32_t tri, const Vec3& ref, const Vec3& pl,
                        const Vec3& nl) const {
  int32_t li = triLight[tri];
  if (li < 0) return 0;
  Vec3 d = pl - ref;
  float d2 = glm::dot(d, d);
  float absCos = std::abs(glm::dot(nl, d)) / std::sqrt(d2);
  if (absCos == 0) return 0;
  return distribution.pmf(size_t(li)) / scene.triangleArea(tri) * d2 / absCos;
}

bool LightSet::sampleEmission(const Scene& scene, float uLight, const Vec2& uPos, const Vec2& uDir,
                              EmissionSample* es) const {
  size_t i;
  float pl;
  if (!choose(uLight, &i, &pl)) return false;
  if (i < emissiveTris.size()) {
    uint32_t tri = emissiveTris[i];
    Vec2 uv;
    es->p = scene.pointOnTriangle(tri, sampleUniformTriangle(uPos), &uv);
    Vec3 n = scene.triangleNormal(tri);
    const Material& m = scene.materials[scene.mesh.triMaterial[tri]];
    Vec2 ud = uDir;
    float sideScale = 1;
    if (m.doubleSided) {  // pick a side, each with probability 1/2
      sideScale = 2;
      if (ud.x < 0.5f) {
        ud.x *= 2;
      } else {
        ud.x = (ud.x - 0.5f) * 2;
        n = -n;
      }
    }
    Vec3 local = sampleCosineHemisphere(ud);
    es->d = Frame::fromNormal(n).toWorld(local);
    es->n = n;
    // Le cos / (pl * 1/A * cos/pi * 1/sides) = Le pi A sides / pl.
    es->weight = evalEmission(m, scene.textures, uv) * (kPi * scene.triangleArea(tri) * sideScale / pl);
    return local.z > 0;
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
