#include "study/stability.h"

#include <dirent.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "integrator/methods.h"
#include "integrator/render.h"
#include "scene/gltf_loader.h"

namespace vslcuts {

namespace {

struct Variant {
  std::string name;
  MethodParams mp;
  double lo, hi;  // expected-bias envelope of mean / reference
};

// The envelopes state what each method may do to the energy at a few hundred lights:
// clamped VPLs only remove light (diffuse emission removes the glossy part too); unclamped
// VPLs and tiny spheres are unbiased but heavy-tailed at low light counts; VSLs at the default
// radius blur (at a few hundred lights the radii reach the r_max clamp, larger than the 0.2 m
// grazing corridor, which then loses about a third of its light); huge spheres (x inside most of them, light leaking
// past horizons) may move energy either way but must stay bounded. Each envelope is widened by the 99.9% band of the
// image mean's pixel noise (two renders over the light set), since the paths through sharp lobes are traced at a few
// samples per pixel.
std::vector<Variant> variants(size_t lights, float diag) {
  std::vector<Variant> v;
  auto mk = [&](const std::string& name, const std::string& method, double lo, double hi) {
    Variant x;
    x.name = name;
    x.mp.method = method;
    x.mp.trace.count = lights;
    x.lo = lo, x.hi = hi;
    return x;
  };
  // Every registered method at its defaults, with its light kind's envelope; then the variants.
  for (const MethodInfo& m : methods()) {
    if (!m.kind)
      v.push_back(mk(m.name, m.name, 0, 0));
    else
      v.push_back(mk(m.name == m.kind->name ? m.kind->stableName : m.name, m.name, m.kind->stableLo, m.kind->stableHi));
  }
  Variant u = mk("vpl unclamped", "vpl", 0.4, 2.5);
  u.mp.many.vpl.clampMode = ClampMode::None;
  u.mp.many.vpl.diffuseEmission = false;
  v.push_back(u);
  Variant tiny = mk("vsl tiny radii", "vsl", 0.4, 2.5);
  tiny.mp.radius.rMin = tiny.mp.radius.rMax = 1e-6f * diag;
  v.push_back(tiny);
  Variant huge = mk("vsl huge radii", "vsl", 0.05, 3.0);
  huge.mp.radius.rMin = huge.mp.radius.rMax = 0.5f * diag;
  v.push_back(huge);
  return v;
}

}  // namespace

std::vector<std::string> stiffScenes(const std::string& dataDir) {
  std::vector<std::string> out;
  std::string dir = dataDir + "/stiff";
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d)) {
      std::string n = e->d_name;
      if (n.size() > 5 && n.substr(n.size() - 5) == ".gltf") out.push_back(dir + "/" + n);
    }
    closedir(d);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<StabilityRow> runStability(const StabilityParams& p, Log& log) {
  std::vector<StabilityRow> rows;
  for (const std::string& path : p.scenes) {
    auto scene = loadGltf(path, log);
    float leMax = 0, rhoMax = 0;
    for (const Material& m : scene->materials) {
      leMax = std::max(leMax, maxComponent(m.emission));
      rhoMax = std::max(rhoMax, std::max(maxComponent(m.baseColor), maxComponent(m.wardRhoD + m.wardRhoS)));
    }
    rhoMax = std::min(rhoMax, 0.99f);
    double bound = 100.0 * leMax / (1.0 - rhoMax);
    RenderParams rp;
    rp.width = rp.height = p.size;
    rp.threads = p.threads;
    rp.quiet = true;
    rp.spp = p.refSpp;
    rp.seed = 99;
    RenderOutput ref = render(*scene, PathTracer(PathParams{}), rp);
    double refMean = ref.color.meanLuminance();
    // Standard error of the mean of per-pixel differences of two independent path-traced images
    // (differences remove the image's own structure; pixels are independent).
    auto diffSe = [](const Image& a, const Image& b) {
      double s = 0, s2 = 0;
      int n = a.width * a.height;
      for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
          double v = luminance(a.rgb(x, y)) - luminance(b.rgb(x, y));
          s += v, s2 += v * v;
        }
      double m = s / n;
      return std::sqrt(std::max(0.0, s2 / n - m * m) / (n - 1));
    };
    for (const Variant& v : variants(p.lights, scene->bounds().diagonal())) {
      StabilityRow row;
      row.scene = path.substr(path.find_last_of('/') + 1);
      row.variant = v.name;
      row.bound = bound;
      row.refMean = refMean;
      auto t0 = std::chrono::steady_clock::now();
      MethodParams mp = v.mp;
      mp.width = mp.height = p.size;
      mp.trace.seed = 7;
      mp.trace.threads = p.threads;
      auto integ = makeIntegrator(*scene, mp, nullptr);
      const bool manyLight = methodInfo(v.mp.method).kind != nullptr;
      rp.spp = manyLight ? p.spp : p.spp * 4;
      rp.seed = 5;
      RenderOutput out = render(*scene, *integ, rp);
      // A many-light image renders twice over its light set: the pixel noise of the mean (the
      // paths through sharp lobes are path-traced, at few samples) widens the bias envelope.
      double noiseBand = 0;
      if (manyLight) {
        rp.seed = 6;
        RenderOutput second = render(*scene, *integ, rp);
        if (refMean > 0) noiseBand = 3.29 * diffSe(out.color, second.color) / 2 / refMean;  // 99.9%, mean of two
        for (size_t i = 0; i < out.color.data.size(); ++i)
          out.color.data[i] = 0.5f * (out.color.data[i] + second.color.data[i]);
        out.stats.nonFinite += second.stats.nonFinite;
      }
      row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      row.nonFinite = out.stats.nonFinite;
      bool finite = true;
      for (float x : out.color.data) {
        finite = finite && std::isfinite(x);
        row.maxPixel = std::max(row.maxPixel, double(x));
      }
      row.mean = out.color.meanLuminance();
      row.ratio = refMean > 0 ? row.mean / refMean : 0;
      if (!methodInfo(v.mp.method).kind) {
        double z = 3.29, se = diffSe(out.color, ref.color);
        row.lo = refMean > 0 ? (refMean - z * se) / refMean : 0;
        row.hi = refMean > 0 ? (refMean + z * se) / refMean : 0;
      } else {
        row.lo = v.lo - noiseBand, row.hi = v.hi + noiseBand;
      }
      if (row.nonFinite > 0 || !finite)
        row.why = std::to_string(row.nonFinite) + " non-finite samples";
      else if (row.maxPixel > bound)
        row.why = "max pixel above the blow-up bound";
      else if (refMean > 0 && (row.ratio < row.lo || row.ratio > row.hi))
        row.why = "energy outside the envelope";
      row.pass = row.why.empty();
      rows.push_back(row);
    }
  }
  return rows;
}

}  // namespace vslcuts
