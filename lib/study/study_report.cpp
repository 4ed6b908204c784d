// The study's outputs: the error-against-time curves, the equal-time table, the CSV and JSON,
// the plots, the HTML report and each run's images and record.
#include <cmath>
#include <fstream>
#include <map>

#include "core/error.h"
#include "image/metrics.h"
#include "study/plot.h"
#include "study/study_internal.h"

namespace vslcuts {

namespace {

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

namespace study_detail {

std::string fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

namespace {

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
      << "</td><td>" << fmt(run.metrics.ssim) << "</td><td>" << fmt(run.metrics.meanRatio)
      << "</td><td><img class='t' src='runs/" << run.name << ".png'></td><td><img class='t' src='runs/" << run.name
      << "_error.png'></td><td style='text-align:left'>";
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

void writeRunImages(const StudyParams& p, const StudyRun& run, const Image& color, const Image& ref) {
  writeExr(p.outDir + "/runs/" + run.name + ".exr", {{"", {"R", "G", "B"}, &color}},
           {{"vslcuts/params", run.params.dump()}});
  writePngPreview(p.outDir + "/runs/" + run.name + ".png", color);
  writePngPreview(p.outDir + "/runs/" + run.name + "_error.png", errorMap(color, ref));
}

nlohmann::json runToJson(const StudyRun& r) {
  nlohmann::json j = {{"name", r.name},
                      {"method", r.method},
                      {"curve", r.curve},
                      {"seconds", r.seconds},
                      {"params", r.params},
                      {"relmse", r.metrics.relMse},
                      {"rmse", r.metrics.rmse},
                      {"mare", r.metrics.mare},
                      {"ssim", r.metrics.ssim},
                      {"mean_luminance_ratio", r.metrics.meanRatio},
                      {"warnings", r.warnings},
                      {"stats", r.stats},
                      {"progressive", r.progressive}};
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
  // "mean_ratio": the key of study folders written before the records shared one schema.
  r.metrics.meanRatio = j.contains("mean_luminance_ratio") ? j.at("mean_luminance_ratio").get<double>()
                                                           : j.at("mean_ratio").get<double>();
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
  csv << "name,method,seconds,relmse,rmse,mare,ssim,mean_luminance_ratio,params\n";
  nlohmann::json js = {
      {"scene", p.scene}, {"reference", p.reference}, {"runs", nlohmann::json::array()}, {"skipped", result.skipped}};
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

}  // namespace study_detail

}  // namespace vslcuts
