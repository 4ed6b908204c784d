#include "study/study.h"

#include <dirent.h>
#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <atomic>
#include <functional>
#include <map>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "integrator/methods.h"
#include "integrator/progressive.h"
#include "integrator/render.h"
#include "integrator/run_report.h"
#include "scene/builtin.h"
#include "study/plot.h"

namespace vslcuts {

namespace {

void makeDir(const std::string& d) {
  if (mkdir(d.c_str(), 0755) != 0 && errno != EEXIST) throw InputError(d, "cannot create the folder");
}

bool exists(const std::string& p) {
  struct stat st;
  return stat(p.c_str(), &st) == 0;
}

// The same folder under any spelling (out, out/, ./out, a symlink): device and inode.
bool sameFolder(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  return stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

// relMSE of a method at time t by log-log interpolation between its runs; NaN outside its range.
double interpolate(const std::vector<std::pair<double, double>>& pts, double t) {
  for (size_t i = 0; i + 1 < pts.size(); ++i)
    if (pts[i].first <= t && t <= pts[i + 1].first) {
      double a = std::log(pts[i].first), b = std::log(pts[i + 1].first);
      double u = b > a ? (std::log(t) - a) / (b - a) : 0.0;
      return std::exp((1 - u) * std::log(pts[i].second) + u * std::log(pts[i + 1].second));
    }
  return NAN;
}

}  // namespace

double timeForError(std::vector<std::pair<double, double>> curve, double e, bool* extrapolated) {
  if (extrapolated) *extrapolated = false;
  if (curve.empty() || !(e > 0)) return NAN;
  std::sort(curve.begin(), curve.end());
  // The earliest run at or below e: the curve first reaches e there (a later, noisier run must
  // not make it look slower), between it and the run before it, which lies above e.
  for (size_t k = 0; k < curve.size(); ++k) {
    const double ek = curve[k].second;
    if (ek > e) continue;
    if (k == 0) {  // already below e at its first run: 1/t back from it
      if (extrapolated) *extrapolated = ek != e;
      return curve[0].first * ek / e;
    }
    const double e0 = curve[k - 1].second;  // > e >= ek
    const double u = (std::log(e) - std::log(e0)) / (std::log(ek) - std::log(e0));
    return std::exp((1 - u) * std::log(curve[k - 1].first) + u * std::log(curve[k].first));
  }
  // Never reached: 1/t on from its lowest error.
  size_t best = 0;
  for (size_t i = 1; i < curve.size(); ++i)
    if (curve[i].second < curve[best].second) best = i;
  if (extrapolated) *extrapolated = true;
  return curve[best].first * curve[best].second / e;
}

bool errorFallsWithTime(std::vector<std::pair<double, double>> curve) {
  std::sort(curve.begin(), curve.end());
  for (size_t i = 1; i < curve.size(); ++i)
    if (curve[i].second > curve[i - 1].second) return false;
  return true;
}

namespace {

std::string fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

void writeReport(const StudyParams& p, const StudyResult& r, const Image& ref) {
  std::ofstream h(p.outDir + "/index.html");
  if (!h) throw InputError(p.outDir + "/index.html", "cannot write the report");
  h << "<!DOCTYPE html><html><head><meta charset='utf-8'><title>vslcuts study</title><style>"
       "body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse}"
       "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}th{background:#eee}"
       "img.t{width:160px;image-rendering:pixelated}</style></head><body>\n";
  h << "<h1>Error against time</h1><p>Scene <code>" << p.scene << "</code>, reference <code>" << p.reference
    << "</code> (" << ref.width << "x" << ref.height << ", mean luminance " << fmt(ref.meanLuminance())
    << "). Times are wall-clock seconds including light generation, k-NN and tree builds.</p>\n";
  h << "<p><img src='relmse_vs_time.svg' alt='relMSE against time'></p>\n";
  if (!r.atTime.empty()) {
    // Every curve's relMSE at a few equal times (log-log interpolation between its runs; blank
    // outside them), the lowest in bold.
    h << "<h2>relMSE at equal time</h2><table><tr><th>time s</th>";
    for (const auto& [m, e] : r.atTime.front().second) h << "<th>" << m << "</th>";
    h << "<th>lowest</th></tr>\n";
    for (size_t k = 0; k < r.atTime.size(); ++k) {
      const auto& [t, row] = r.atTime[k];
      double best = INFINITY;
      for (const auto& [m, e] : row)
        if (std::isfinite(e)) best = std::min(best, e);
      h << "<tr><td>" << fmt(t) << "</td>";
      for (const auto& [m, e] : row)
        h << "<td>" << (!std::isfinite(e) ? std::string() : e == best ? "<b>" + fmt(e) + "</b>" : fmt(e)) << "</td>";
      h << "<td style='text-align:left'>" << r.bestAtTime[k].second << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  bool anyEqual = false;
  for (const StudyRun& run : r.runs) anyEqual = anyEqual || std::isfinite(run.ptSecondsAtEqualError);
  if (anyEqual) {
    h << "<h2>Against the path tracer at equal error</h2><p>The time at which the path tracer first reaches each "
         "run's relMSE: from its earliest run at or below it, log-log interpolated with the run before, or (*) "
         "extrapolated by 1/t (the line <i>pt, 1/t extrapolated</i> in the plot). Progressive runs are scored by "
         "their final image; their curves are in the plot.</p>";
    if (!r.ptErrorFalls)
      h << "<p><b>The path tracer's relMSE rises again with time</b> (fireflies in a later run): its earliest "
           "run at an error counts.</p>";
    h << "<table><tr><th>run</th><th>relMSE</th>"
         "<th>time s</th><th>path tracer s</th><th>x faster</th></tr>\n";
    for (const StudyRun& run : r.runs) {
      if (!std::isfinite(run.ptSecondsAtEqualError)) continue;
      h << "<tr><td style='text-align:left'>" << run.name << "</td><td>" << fmt(run.metrics.relMse) << "</td><td>"
        << fmt(run.seconds) << "</td><td>" << fmt(run.ptSecondsAtEqualError) << (run.ptExtrapolated ? " *" : "")
        << "</td><td>" << fmt(run.speedupVsPt()) << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  h << "<h2>Runs</h2><table><tr><th>run</th><th>time s</th><th>relMSE</th><th>RMSE</th><th>MARE</th><th>SSIM</th>"
       "<th>mean ratio</th><th>image</th><th>error map</th><th>warnings</th></tr>\n";
  h << "<tr><td>reference</td><td></td><td></td><td></td><td></td><td></td><td></td><td><img class='t' "
       "src='reference.png'></td><td></td><td></td></tr>\n";
  for (const StudyRun& run : r.runs) {
    h << "<tr><td style='text-align:left'>" << run.name << "</td><td>" << fmt(run.seconds) << "</td><td>"
      << fmt(run.metrics.relMse) << "</td><td>" << fmt(run.metrics.rmse) << "</td><td>" << fmt(run.metrics.mare)
      << "</td><td>" << fmt(run.metrics.ssim) << "</td><td>" << fmt(run.metrics.meanRatio) << "</td><td><img class='t' src='runs/"
      << run.name << ".png'></td><td><img class='t' src='runs/" << run.name << "_error.png'></td><td style='text-align:left'>";
    for (const std::string& w : run.warnings) h << w << "<br>";
    h << "</td></tr>\n";
  }
  h << "</table>\n";
  if (!r.skipped.empty()) {
    h << "<h2>Skipped</h2><ul>";
    for (const std::string& s : r.skipped) h << "<li>" << s << "</li>";
    h << "</ul>\n";
  }
  h << "<p>Error maps: |t - r| / (r + 0.01) of luminance, dark blue 0 to yellow 1 and above. Files: "
       "<a href='study.csv'>study.csv</a>, <a href='study.json'>study.json</a>, "
       "<a href='relmse_vs_time.png'>relmse_vs_time.png</a>.</p></body></html>\n";
}

}  // namespace

namespace {

// One cell of the grid, in the order the grid is listed (which fixes the outputs' order).
struct RunSpec {
  std::string name;
  MethodParams mp;
  RenderParams rp;
  bool progressive = false;  // iterations of new light sets for rp.timeBudget (a curve)
  // The plot's series: the method, and each swept option with more than one value ("vsl-cuts
  // stochastic", "vsl-mrcs c300").
  std::string curve;
};
struct Plan {
  std::vector<RunSpec> runs;
  std::vector<std::string> skipped;
};

Plan planStudy(const StudyParams& p, int width, int height) {
  Plan plan;
  auto known = [](const std::string& name) {
    for (const MethodOption* o : methodOptions())
      if (o->name == name) return true;
    return false;
  };
  for (const auto& [name, values] : p.sweeps) {
    if (!known(name)) throw InputError(name, "is not an option of any method");
    if (values.empty()) throw InputError(name, "sweeps no value");
  }
  for (const auto& kv : p.options)
    if (!known(kv.first)) throw InputError(kv.first, "is not an option of any method");
  for (const std::string& m : p.methods) {
    const MethodInfo& info = methodInfo(m);
    if (!info.kind) {
      for (double t : p.ptTimes) {
        RunSpec r;
        r.name = m + "_" + fmt(t) + "s";
        r.rp.timeBudget = t;
        r.rp.seed = p.seed;
        r.mp.method = m;
        plan.runs.push_back(r);
      }
      continue;
    }
    // The method's grid: every combination of its options' sweeps (the study's, else the rows'),
    // on the options given once.
    struct Cell {
      std::string suffix, curve;
      MethodParams mp;
    };
    Cell base{"", m, {}};
    base.mp.method = m;
    for (const MethodOption* o : info.options())
      if (auto it = p.options.find(o->name); it != p.options.end()) o->parse(base.mp, it->second);
    std::vector<Cell> cells = {base};
    for (const MethodOption* o : info.options()) {
      auto it = p.sweeps.find(o->name);
      const std::vector<std::string>& values = it != p.sweeps.end() ? it->second : o->sweep;
      if (values.empty()) continue;
      const bool flag = o->type == OptionType::Flag || o->type == OptionType::Boolean;
      std::vector<Cell> next;
      for (const Cell& c : cells)
        for (const std::string& v : values) {
          Cell d = c;
          o->parse(d.mp, v);
          d.suffix += flag ? (v == "true" ? "_" + o->tag : "") : "_" + o->tag + v;
          if (values.size() > 1) d.curve += flag ? (v == "true" ? " " + o->key() : "") : " " + o->tag + v;
          next.push_back(d);
        }
      cells = std::move(next);
    }
    for (size_t n : p.lights)
      for (const Cell& cell : cells)
        for (int spp : p.spps) {
          double pairs = double(width) * height * spp * double(n);
          std::string name = m + "_" + std::to_string(n) + cell.suffix +
                             (p.spps.size() > 1 ? "_" + std::to_string(spp) + "spp" : "");
          if (info.gatherer->name == "brute" && pairs > p.maxPairs) {
            plan.skipped.push_back(name + ": " + fmt(pairs) + " light-pixel pairs is over the brute-force limit " + fmt(p.maxPairs));
            continue;
          }
          RunSpec r;
          r.name = name;
          r.mp = cell.mp;
          r.curve = cell.curve;
          r.mp.method = m;
          r.mp.trace.count = n;
          r.mp.trace.seed = p.seed;
          r.rp.spp = spp;
          r.rp.seed = p.seed;
          plan.runs.push_back(r);
          if (p.progressiveTime > 0) {
            r.name = name + "_progressive_" + fmt(p.progressiveTime) + "s";
            r.progressive = true;
            setProgressive(r.mp, true);  // its defaults, as `render --time` on a many-light method
            r.rp.timeBudget = p.progressiveTime;
            r.rp.iterations = 0;
            plan.runs.push_back(r);
          }
        }
  }
  return plan;
}

// Renders one run (timed from the preparation on, in this process alone) and scores it.
StudyRun executeRun(const StudyParams& p, const Scene& scene, const Image& ref, RunSpec spec, Log& log, Image* color) {
  MethodParams& mp = spec.mp;
  RenderParams& rp = spec.rp;
  rp.width = ref.width, rp.height = ref.height, rp.threads = p.threads, rp.quiet = p.quiet;
  mp.width = ref.width, mp.height = ref.height, mp.quiet = p.quiet;
  mp.trace.threads = p.threads;
  auto t0 = std::chrono::steady_clock::now();
  nlohmann::json prep;
  std::unique_ptr<Integrator> integ;
  std::unique_ptr<ProgressiveSource> source;
  std::vector<std::pair<double, double>> iterationCurve;
  if (spec.progressive) {
    source = std::make_unique<ProgressiveSource>(scene, mp, p.radiusAlpha);
    rp.onIteration = [&](const Image& mean, IterationRecord& rec) {
      ImageMetrics m = compareImages(mean, ref);
      rec.relMse = m.relMse;
      rec.meanRatio = m.meanRatio;
      iterationCurve.push_back({rec.elapsed, std::max(m.relMse, 1e-12)});
    };
  } else {
    integ = makeIntegrator(scene, mp, &prep);
  }
  double prepSecs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  RenderOutput out = spec.progressive ? renderIterations(scene, *source, rp) : render(scene, *integ, rp);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (spec.progressive) prep = source->lastPrepare();
  const Integrator& used = spec.progressive ? *source->current() : *integ;
  StudyRun run;
  run.name = spec.name;
  run.method = mp.method;
  run.progressive = spec.progressive;
  run.iterationCurve = iterationCurve;
  // A curve per method over the light counts, and one per value of an option swept over
  // several (planStudy).
  run.curve = spec.curve.empty() ? mp.method : spec.curve;
  // A progressive run is a curve of its own (its iterations).
  if (spec.progressive) run.curve += " progressive " + std::to_string(mp.trace.count) + " lights";
  run.params = toJson(mp);
  if (spec.progressive) {
    run.params["progressive"] = true;
    run.params["radius_alpha"] = p.radiusAlpha;
    run.params["iterations"] = out.stats.iterations.size();
    run.params["spp_per_iteration"] = rp.spp;
  }
  run.params["spp"] = out.stats.spp;
  run.params["time_budget"] = rp.timeBudget;
  run.params["seed"] = rp.seed;
  run.seconds = secs;
  run.metrics = compareImages(out.color, ref);
  for (const std::string& w : prepareWarnings(prep)) {
    run.warnings.push_back(w);
    log.warn("study: " + spec.name + ": " + w);
  }
  if (out.stats.nonFinite > 0)
    run.warnings.push_back(std::to_string(out.stats.nonFinite) + " non-finite samples rejected");
  RunRecord rec;
  rec.scene = &scene;
  rec.integrator = &used;
  rec.params = run.params;
  rec.prepare = prep;
  rec.output = &out;
  rec.prepareSeconds = prepSecs;
  rec.warnings = run.warnings;
  run.stats = runJson(rec);
  log.info("study: " + spec.name + ": " + fmt(secs) + " s, relMSE " + fmt(run.metrics.relMse));
  *color = std::move(out.color);
  return run;
}

void writeRunImages(const StudyParams& p, const StudyRun& run, const Image& color, const Image& ref) {
  writeExr(p.outDir + "/runs/" + run.name + ".exr", {{"", {"R", "G", "B"}, &color}}, {{"vslcuts/params", run.params.dump()}});
  writePngPreview(p.outDir + "/runs/" + run.name + ".png", color);
  writePngPreview(p.outDir + "/runs/" + run.name + "_error.png", errorMap(color, ref));
}

nlohmann::json runToJson(const StudyRun& r) {
  nlohmann::json j = {{"name", r.name}, {"method", r.method}, {"curve", r.curve}, {"seconds", r.seconds},
                      {"params", r.params}, {"relmse", r.metrics.relMse}, {"rmse", r.metrics.rmse},
                      {"mare", r.metrics.mare}, {"ssim", r.metrics.ssim}, {"mean_ratio", r.metrics.meanRatio},
                      {"warnings", r.warnings}, {"stats", r.stats}, {"progressive", r.progressive}};
  if (r.progressive) j["iteration_curve"] = r.iterationCurve;
  if (std::isfinite(r.ptSecondsAtEqualError)) {
    j["pt_seconds_at_equal_error"] = r.ptSecondsAtEqualError;
    j["pt_equal_error_extrapolated"] = r.ptExtrapolated;
    if (std::isfinite(r.speedupVsPt())) j["speedup_vs_pt"] = r.speedupVsPt();
  }
  return j;
}

StudyRun runFromJson(const nlohmann::json& j) {
  StudyRun r;
  r.name = j.at("name").get<std::string>();
  r.method = j.at("method").get<std::string>();
  r.curve = j.at("curve").get<std::string>();
  r.seconds = j.at("seconds").get<double>();
  r.params = j.at("params");
  r.metrics.relMse = j.at("relmse").get<double>();
  r.metrics.rmse = j.at("rmse").get<double>();
  r.metrics.mare = j.at("mare").get<double>();
  r.metrics.ssim = j.at("ssim").get<double>();
  r.metrics.meanRatio = j.at("mean_ratio").get<double>();
  r.warnings = j.at("warnings").get<std::vector<std::string>>();
  r.stats = j.at("stats");
  r.progressive = j.value("progressive", false);
  if (r.progressive) r.iterationCurve = j.at("iteration_curve").get<std::vector<std::pair<double, double>>>();
  return r;
}

// Curves, plots, the equal-time table, CSV, JSON and the report from the finished runs.
void finishStudy(const StudyParams& p, StudyResult& result, const Image& ref) {
  std::map<std::string, std::vector<std::pair<double, double>>> curves;
  for (const StudyRun& r : result.runs) {
    if (r.progressive && !r.iterationCurve.empty())
      curves[r.curve] = r.iterationCurve;
    else
      curves[r.curve].push_back({r.seconds, std::max(r.metrics.relMse, 1e-12)});
  }
  std::vector<PlotSeries> series;
  double tMin = INFINITY, tMax = 0;
  for (auto& [m, pts] : curves) {
    std::sort(pts.begin(), pts.end());
    PlotSeries s;
    s.label = m;
    for (auto& [t, e] : pts) s.x.push_back(t), s.y.push_back(e), tMin = std::min(tMin, t), tMax = std::max(tMax, t);
    series.push_back(s);
  }
  // Against the path tracer at equal error (the study's headline ratio): its time for each other
  // run's relMSE, and in the plot the path tracer's 1/t line out to the runs past its grid.
  auto pt = curves.find("pt");
  if (pt != curves.end()) result.ptErrorFalls = errorFallsWithTime(pt->second);
  if (pt != curves.end()) {
    PlotSeries ext;
    ext.label = "pt, 1/t extrapolated";
    const auto& [tLast, eLast] = *std::min_element(pt->second.begin(), pt->second.end(),
                                                   [](const auto& a, const auto& b) { return a.second < b.second; });
    double eMin = eLast;
    for (StudyRun& r : result.runs) {
      if (r.curve == "pt") continue;
      r.ptSecondsAtEqualError = timeForError(pt->second, std::max(r.metrics.relMse, 1e-12), &r.ptExtrapolated);
      eMin = std::min(eMin, std::max(r.metrics.relMse, 1e-12));
    }
    if (eMin < eLast && eMin > 0) {
      ext.x = {tLast, tLast * eLast / eMin};
      ext.y = {eLast, eMin};
      series.push_back(ext);
    }
  }
  PlotSpec spec{"relMSE against time: " + p.scene, "wall time (s)", "relMSE", 720, 480};
  writeLogLogSvg(p.outDir + "/relmse_vs_time.svg", spec, series);
  writeLogLogPng(p.outDir + "/relmse_vs_time.png", spec, series);
  if (tMax > tMin)
    for (int k = 0; k <= 8; ++k) {
      double t = tMin * std::pow(tMax / tMin, k / 8.0);
      std::string best;
      double bestErr = INFINITY;
      int withData = 0;
      std::map<std::string, double> row;
      for (auto& [m, pts] : curves) {
        double e = interpolate(pts, t);
        row[m] = e;
        if (!std::isfinite(e)) continue;
        ++withData;
        if (e < bestErr) bestErr = e, best = m;
      }
      // Only times where at least two methods have runs on both sides say who is ahead.
      if (withData >= 2) {
        result.bestAtTime.push_back({t, best + " (relMSE " + fmt(bestErr) + ")"});
        result.atTime.push_back({t, row});
      }
    }

  std::ofstream csv(p.outDir + "/study.csv");
  if (!csv) throw InputError(p.outDir + "/study.csv", "cannot write");
  csv << "name,method,seconds,relmse,rmse,mare,ssim,mean_ratio,params\n";
  nlohmann::json js = {{"scene", p.scene}, {"reference", p.reference}, {"runs", nlohmann::json::array()},
                       {"skipped", result.skipped}};
  for (const StudyRun& r : result.runs) {
    std::string params = r.params.dump();
    std::string quoted;
    for (char c : params) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    csv << r.name << "," << r.method << "," << r.seconds << "," << r.metrics.relMse << "," << r.metrics.rmse << ","
        << r.metrics.mare << "," << r.metrics.ssim << "," << r.metrics.meanRatio << ",\"" << quoted << "\"\n";
    js["runs"].push_back(runToJson(r));
  }
  for (const auto& [t, m] : result.bestAtTime) js["best_at_time"].push_back({{"seconds", t}, {"best", m}});
  js["pt_error_falls_with_time"] = result.ptErrorFalls;
  std::ofstream(p.outDir + "/study.json") << js.dump(2) << "\n";
  writePngPreview(p.outDir + "/reference.png", ref);
  writeReport(p, result, ref);
}

std::string shardFile(const std::string& dir, int k, int n) {
  return dir + "/shard-" + std::to_string(k) + "-of-" + std::to_string(n) + ".json";
}

// Messages of a distributed study: a rank's finished run (its index, JSON and image; index -1 in
// its first request) and rank 0's answer (the next run's index, -1 for the end).
enum : int { kTagStudyDone = 7201, kTagStudyNext = 7202 };

void putImage(Packer& out, const Image& img) {
  out.put(int32_t(img.width)), out.put(int32_t(img.height)), out.put(int32_t(img.channels));
  out.putBytes(img.data.data(), img.data.size() * sizeof(float));
}
Image getImage(Unpacker& in) {
  int w = in.get<int32_t>(), h = in.get<int32_t>(), c = in.get<int32_t>();
  if (w < 0 || h < 0 || c < 1 || c > 4 || size_t(w) * size_t(h) > (size_t(1) << 30)) throw Error("malformed image message");
  Image img(w, h, c);
  in.getBytes(img.data.data(), img.data.size() * sizeof(float));
  return img;
}
void putString(Packer& out, const std::string& s) {
  out.put(uint64_t(s.size()));
  out.putBytes(s.data(), s.size());
}
std::string getString(Unpacker& in) {
  uint64_t n = in.get<uint64_t>();
  if (n > (uint64_t(1) << 31)) throw Error("malformed string message");
  std::string s(size_t(n), '\0');
  in.getBytes(&s[0], size_t(n));
  return s;
}

}  // namespace

StudyResult runStudy(const StudyParams& p, Log& log) {
  Cluster* c = p.cluster && p.cluster->size() > 1 ? p.cluster : nullptr;
  const bool lead = !c || c->rank() == 0;
  if (c && p.shards > 0) throw InputError("--shard", "is for job arrays without MPI; under mpirun the ranks share the grid");
  if (p.shards > 0 && (p.shard < 1 || p.shard > p.shards))
    throw InputError("--shard", std::to_string(p.shard) + "/" + std::to_string(p.shards) + " is not K/N with 1 <= K <= N");
  for (const std::string& m : p.methods) methodInfo(m);  // an unknown name fails before any run
  std::unique_ptr<Scene> scene;
  Image ref;
  // Rank 0 makes the folders and reads (or renders) the reference; every rank loads the scene.
  bool makeRef = false;
  onEveryRank(c, [&] {
    if (lead) {
      makeDir(p.outDir);
      makeDir(p.outDir + "/runs");
      if (!exists(p.reference)) {
        if (p.shards > 0)
          throw InputError(p.reference, "does not exist: make the reference once before the shards (a study without "
                                        "--shard, or vslcuts render --method pt), so that every shard scores against it");
        if (!(p.makeReference > 0))
          throw InputError(p.reference, "does not exist (render one with --method pt --time, or pass --make-reference SECONDS)");
        makeRef = true;
      }
    }
    scene = loadSceneArg(p.scene, log, p.load);
  });
  if (c) makeRef = c->broadcast(makeRef ? "1" : "0", 0) == "1";
  if (makeRef) {
    log.info("study: rendering the reference for " + fmt(p.makeReference) + " s");
    RenderParams rp;
    rp.width = p.width, rp.height = p.height, rp.timeBudget = p.makeReference, rp.seed = p.seed + 1000003,
    rp.threads = p.threads, rp.quiet = p.quiet, rp.cluster = c;  // every rank renders a share
    RenderOutput out = render(*scene, PathTracer(PathParams{}), rp);
    if (lead)
      writeExr(p.reference, {{"", {"R", "G", "B"}, &out.color}}, {{"vslcuts/params", "reference pt " + fmt(p.makeReference) + " s"}});
  }
  onEveryRank(c, [&] {
    if (lead) {
      ref = readExr(p.reference);
      if (size_t n = countNonFinite(ref)) throw InputError(p.reference, std::to_string(n) + " NaN/Inf pixels in the reference");
    }
  });
  if (c) {  // the reference travels with the job: the other ranks need not see its file
    Packer mine;
    if (lead) putImage(mine, ref);
    std::string bytes = c->broadcast(mine.bytes, 0);
    Unpacker in(bytes);
    if (!lead) ref = getImage(in);
  }

  Plan plan = planStudy(p, ref.width, ref.height);
  StudyResult result;
  result.skipped = plan.skipped;
  std::vector<StudyRun> runs(plan.runs.size());
  std::vector<uint8_t> have(plan.runs.size(), 0);  // not vector<bool>: two threads write it
  if (!c) {
    for (size_t i = 0; i < plan.runs.size(); ++i) {
      if (p.shards > 0 && int(i % size_t(p.shards)) != p.shard - 1) continue;
      Image color;
      runs[i] = executeRun(p, *scene, ref, plan.runs[i], log, &color);
      have[i] = true;
      writeRunImages(p, runs[i], color, ref);
    }
  } else {
    // One run per rank at a time, each timed on its own rank. Rank 0 runs its share on the main
    // thread; a serving thread hands the next index to whichever rank finishes, and keeps the
    // runs that come back (their images are written after rank 0's last run, outside any timing).
    std::atomic<size_t> next{0};
    std::vector<Image> images(plan.runs.size());
    if (lead) {
      std::string failure;
      std::thread server([&] {
        try {
          Backoff backoff;
          for (int ended = 0; ended < c->size() - 1;) {
            int src = c->probe(kTagStudyDone);
            if (src < 0) {
              backoff.pause();
              continue;
            }
            backoff.reset();
            std::string msg = c->recv(src, kTagStudyDone, "a rank's study run");
            Unpacker in(msg);
            int64_t idx = in.get<int64_t>();
            if (idx >= int64_t(plan.runs.size())) throw Error("malformed study message from rank " + std::to_string(src));
            if (idx >= 0) {
              runs[size_t(idx)] = runFromJson(nlohmann::json::parse(getString(in)));
              images[size_t(idx)] = getImage(in);
              have[size_t(idx)] = true;
            }
            size_t n = next.fetch_add(1);
            Packer answer;
            answer.put(int64_t(n < plan.runs.size() ? int64_t(n) : -1));
            if (n >= plan.runs.size()) ++ended;
            c->send(src, kTagStudyNext, answer.bytes);
          }
        } catch (const std::exception& e) {
          failure = e.what();
        }
      });
      try {
        for (size_t i; (i = next.fetch_add(1)) < plan.runs.size();) {
          runs[i] = executeRun(p, *scene, ref, plan.runs[i], log, &images[i]);
          have[i] = true;
        }
      } catch (const std::exception& e) {
        c->abort("study: " + std::string(e.what()), 1);  // the serving thread would wait for ever
      }
      server.join();
      if (!failure.empty()) c->abort("distributed study: " + failure, 1);
      for (size_t i = 0; i < plan.runs.size(); ++i) writeRunImages(p, runs[i], images[i], ref);
    } else {
      Log quietLog;
      quietLog.quiet = quietLog.silent = true;
      StudyParams quietParams = p;  // no progress bars but rank 0's
      quietParams.quiet = true;
      Packer first;
      first.put(int64_t(-1));
      c->send(0, kTagStudyDone, first.bytes);
      for (;;) {
        std::string msg = c->recv(0, kTagStudyNext, "the next study run from rank 0");
        Unpacker in(msg);
        int64_t idx = in.get<int64_t>();
        if (idx < 0) break;
        Image color;
        StudyRun run = executeRun(quietParams, *scene, ref, plan.runs[size_t(idx)], quietLog, &color);
        Packer done;
        done.put(idx);
        putString(done, runToJson(run).dump());
        putImage(done, color);
        c->send(0, kTagStudyDone, done.bytes);
      }
      return result;  // rank 0 writes everything
    }
  }
  for (size_t i = 0; i < runs.size(); ++i)
    if (have[i]) result.runs.push_back(runs[i]);
  if (p.shards > 0) {
    // A shard writes its runs (with their grid index) for `--merge`, not the study's summary.
    nlohmann::json js = {{"scene", p.scene}, {"reference", p.reference}, {"shard", p.shard}, {"shards", p.shards},
                         {"grid", plan.runs.size()}, {"skipped", plan.skipped}, {"runs", nlohmann::json::array()},
                         {"reference_size", {ref.width, ref.height}}, {"reference_mean", ref.meanLuminance()}};
    for (size_t i = 0; i < runs.size(); ++i)
      if (have[i]) {
        nlohmann::json r = runToJson(runs[i]);
        r["index"] = i;
        js["runs"].push_back(r);
      }
    std::ofstream f(shardFile(p.outDir, p.shard, p.shards));
    if (!(f << js.dump(2) << "\n")) throw InputError(shardFile(p.outDir, p.shard, p.shards), "cannot write");
    return result;
  }
  finishStudy(p, result, ref);
  return result;
}

StudyResult mergeStudies(const StudyParams& p, const std::vector<std::string>& dirs, Log& log) {
  if (dirs.empty()) throw InputError("--merge", "needs the folders of the shards");
  makeDir(p.outDir);
  makeDir(p.outDir + "/runs");
  std::map<int, nlohmann::json> shards;
  std::map<int, std::string> shardDir;
  int total = 0;
  size_t grid = 0;
  nlohmann::json first;
  for (const std::string& d : dirs) {
    DIR* dir = opendir(d.c_str());
    if (!dir) throw InputError(d, "cannot open the folder");
    std::vector<std::string> files;
    while (dirent* e = readdir(dir)) {
      std::string n = e->d_name;
      if (n.rfind("shard-", 0) == 0 && n.size() > 5 && n.substr(n.size() - 5) == ".json") files.push_back(n);
    }
    closedir(dir);
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) {
      std::string path = d + "/" + f;
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(std::ifstream(path));
        int k = j.at("shard").get<int>(), n = j.at("shards").get<int>();
        if (first.is_null()) {
          first = j;
          total = n;
          grid = j.at("grid").get<size_t>();
        }
        if (n != total || j.at("grid").get<size_t>() != grid || j.at("scene") != first.at("scene"))
          throw InputError(path, "belongs to another study (scene, grid or shard count differ from " + dirs.front() + ")");
        if (shards.count(k)) throw InputError(path, "shard " + std::to_string(k) + " is also in " + shardDir[k]);
        shards[k] = j;
        shardDir[k] = d;
      } catch (const nlohmann::json::exception& e) {
        throw InputError(path, std::string("not a study shard: ") + e.what());
      }
    }
  }
  if (shards.empty()) throw InputError(dirs.front(), "holds no shard-K-of-N.json (run `vslcuts study --shard K/N` first)");
  std::string missing;
  for (int k = 1; k <= total; ++k)
    if (!shards.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
  if (!missing.empty()) throw InputError(dirs.front(), "shards missing: " + missing + " of " + std::to_string(total));
  std::vector<StudyRun> runs(grid);
  std::vector<bool> have(grid, false);
  StudyResult result;
  for (const auto& [k, j] : shards) {
    if (k == 1) result.skipped = j.at("skipped").get<std::vector<std::string>>();
    for (const auto& r : j.at("runs")) {
      size_t i = r.at("index").get<size_t>();
      if (i >= grid || have[i]) throw InputError(shardDir[k], "shard " + std::to_string(k) + " has a run twice or out of the grid");
      runs[i] = runFromJson(r);
      have[i] = true;
      // The images stay where their shard wrote them unless the merge goes elsewhere.
      if (!sameFolder(shardDir[k], p.outDir))
        for (const char* ext : {".exr", ".png", "_error.png"}) {
          std::string from = shardDir[k] + "/runs/" + runs[i].name + ext, to = p.outDir + "/runs/" + runs[i].name + ext;
          std::ifstream src(from, std::ios::binary);
          if (!src) throw InputError(from, "is missing (shard " + std::to_string(k) + ")");
          std::ofstream dst(to, std::ios::binary);
          if (!(dst << src.rdbuf())) throw InputError(to, "cannot write");
        }
    }
  }
  for (size_t i = 0; i < grid; ++i) {
    if (!have[i]) throw InputError(dirs.front(), "the shards lack run " + std::to_string(i) + " of the grid");
    result.runs.push_back(runs[i]);
  }
  StudyParams q = p;
  q.scene = first.at("scene").get<std::string>();
  if (q.reference.empty()) q.reference = first.at("reference").get<std::string>();
  Image ref = readExr(q.reference);
  // Every shard was scored against this reference (its size and mean luminance, exactly).
  for (const auto& [k, j] : shards)
    if (j.value("reference_mean", -1.0) != ref.meanLuminance() ||
        j.value("reference_size", nlohmann::json()) != nlohmann::json{ref.width, ref.height})
      throw InputError(q.reference, "is not the reference shard " + std::to_string(k) + " was scored against (" +
                                        shardDir[k] + ")");
  finishStudy(q, result, ref);
  log.info("study: merged " + std::to_string(total) + " shards, " + std::to_string(grid) + " runs");
  return result;
}

}  // namespace vslcuts
