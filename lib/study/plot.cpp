#include "study/plot.h"

#include <stb_easy_font.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>

#include "core/color.h"
#include "core/error.h"
#include "image/image.h"

namespace vslcuts {

namespace {

const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

struct Frame2 {
  double x0, x1, y0, y1;  // log10 ranges
  int left = 80, right = 160, top = 40, bottom = 60, w, h;
  double px(double x) const { return left + (std::log10(x) - x0) / (x1 - x0) * (w - left - right); }
  double py(double y) const { return h - bottom - (std::log10(y) - y0) / (y1 - y0) * (h - top - bottom); }
};

Frame2 frameFor(const PlotSpec& spec, const std::vector<PlotSeries>& series) {
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (const PlotSeries& s : series)
    for (size_t i = 0; i < s.x.size(); ++i)
      if (s.x[i] > 0 && s.y[i] > 0) {
        xmin = std::min(xmin, s.x[i]), xmax = std::max(xmax, s.x[i]);
        ymin = std::min(ymin, s.y[i]), ymax = std::max(ymax, s.y[i]);
      }
  if (!std::isfinite(xmin)) xmin = 1, xmax = 10, ymin = 1, ymax = 10;
  Frame2 f;
  // Room for the longest legend label (stb_easy_font: about 6 px a character, drawn at 1.6x).
  size_t longest = 0;
  for (const PlotSeries& s : series) longest = std::max(longest, s.label.size());
  f.right = std::max(f.right, 52 + int(10 * longest));
  f.x0 = std::floor(std::log10(xmin)), f.x1 = std::ceil(std::log10(xmax));
  f.y0 = std::floor(std::log10(ymin)), f.y1 = std::ceil(std::log10(ymax));
  if (f.x1 <= f.x0) f.x1 = f.x0 + 1;
  if (f.y1 <= f.y0) f.y1 = f.y0 + 1;
  f.w = spec.width, f.h = spec.height;
  return f;
}

std::vector<size_t> order(const PlotSeries& s) {
  std::vector<size_t> idx(s.x.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return s.x[a] < s.x[b]; });
  idx.erase(std::remove_if(idx.begin(), idx.end(), [&](size_t i) { return !(s.x[i] > 0 && s.y[i] > 0); }), idx.end());
  return idx;
}

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

// A tiny raster canvas for the PNG version.
struct Canvas {
  Image img;
  explicit Canvas(int w, int h) : img(w, h, 3) { std::fill(img.data.begin(), img.data.end(), 1.0f); }
  void plot(int x, int y, const Spectrum& c, float a) {
    if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
    float* p = img.at(x, y);
    for (int k = 0; k < 3; ++k) p[k] = p[k] * (1 - a) + c[k] * a;
  }
  void line(double x0, double y0, double x1, double y1, const Spectrum& c, float width) {
    double len = std::hypot(x1 - x0, y1 - y0);
    int steps = std::max(1, int(len * 2));
    for (int i = 0; i <= steps; ++i) {
      double t = double(i) / steps, x = x0 + t * (x1 - x0), y = y0 + t * (y1 - y0);
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          double d = std::hypot(dx + 0.5 - (x - std::floor(x)), dy + 0.5 - (y - std::floor(y)));
          float a = float(std::clamp(width * 0.5 + 0.5 - d, 0.0, 1.0));
          if (a > 0) plot(int(std::floor(x)) + dx, int(std::floor(y)) + dy, c, a);
        }
    }
  }
  // Text with stb_easy_font's quads (Debian's libstb), scaled; align: 0 left, 1 centre, 2 right.
  void text(double x, double y, const std::string& str, float scale, int align, const Spectrum& c) {
    static thread_local char buf[64 * 1024];
    std::string s = str;
    float w = float(stb_easy_font_width(&s[0])) * scale;
    double ox = align == 1 ? x - 0.5 * w : align == 2 ? x - w : x;
    int quads = stb_easy_font_print(0, 0, &s[0], nullptr, buf, sizeof buf);
    for (int q = 0; q < quads; ++q) {
      const float* v0 = reinterpret_cast<const float*>(buf + q * 64);
      const float* v2 = reinterpret_cast<const float*>(buf + q * 64 + 32);
      int x0 = int(std::floor(ox + v0[0] * scale)), y0 = int(std::floor(y + v0[1] * scale));
      int x1 = int(std::ceil(ox + v2[0] * scale)), y1 = int(std::ceil(y + v2[1] * scale));
      for (int yy = y0; yy < y1; ++yy)
        for (int xx = x0; xx < x1; ++xx) plot(xx, yy, c, 1.0f);
    }
  }
  void disc(double x, double y, double r, const Spectrum& c) {
    for (int dy = -int(r) - 1; dy <= int(r) + 1; ++dy)
      for (int dx = -int(r) - 1; dx <= int(r) + 1; ++dx) {
        float a = float(std::clamp(r + 0.5 - std::hypot(double(dx), double(dy)), 0.0, 1.0));
        plot(int(x) + dx, int(y) + dy, c, a);
      }
  }
};

Spectrum hexColour(const char* hex) {
  unsigned v = 0;
  std::sscanf(hex + 1, "%x", &v);
  return Spectrum(srgbToLinear(((v >> 16) & 255) / 255.0f), srgbToLinear(((v >> 8) & 255) / 255.0f),
                  srgbToLinear((v & 255) / 255.0f));
}

}  // namespace

void writeLogLogSvg(const std::string& path, const PlotSpec& spec, const std::vector<PlotSeries>& series) {
  Frame2 f = frameFor(spec, series);
  std::ofstream o(path);
  if (!o) throw InputError(path, "cannot write the plot");
  char buf[512];
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << f.w << "' height='" << f.h
    << "' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n";
  for (double e = f.x0; e <= f.x1 + 1e-9; e += 1) {
    double x = f.px(std::pow(10.0, e));
    std::snprintf(buf, sizeof buf,
                  "<line x1='%.1f' y1='%d' x2='%.1f' y2='%d' stroke='#ddd'/><text x='%.1f' y='%d' "
                  "text-anchor='middle'>1e%g</text>\n",
                  x, f.top, x, f.h - f.bottom, x, f.h - f.bottom + 16, e);
    o << buf;
  }
  for (double e = f.y0; e <= f.y1 + 1e-9; e += 1) {
    double y = f.py(std::pow(10.0, e));
    std::snprintf(buf, sizeof buf,
                  "<line x1='%d' y1='%.1f' x2='%d' y2='%.1f' stroke='#ddd'/><text x='%d' y='%.1f' "
                  "text-anchor='end'>1e%g</text>\n",
                  f.left, y, f.w - f.right, y, f.left - 6, y + 4, e);
    o << buf;
  }
  std::snprintf(buf, sizeof buf, "<rect x='%d' y='%d' width='%d' height='%d' fill='none' stroke='black'/>\n", f.left,
                f.top, f.w - f.left - f.right, f.h - f.top - f.bottom);
  o << buf;
  o << "<text x='" << (f.left + (f.w - f.right)) / 2 << "' y='" << f.h - 20 << "' text-anchor='middle'>"
    << escape(spec.xLabel) << "</text>\n<text x='18' y='" << f.h / 2 << "' transform='rotate(-90 18 " << f.h / 2
    << ")' text-anchor='middle'>" << escape(spec.yLabel) << "</text>\n<text x='" << f.w / 2
    << "' y='24' text-anchor='middle' font-size='15'>" << escape(spec.title) << "</text>\n";
  for (size_t si = 0; si < series.size(); ++si) {
    const PlotSeries& s = series[si];
    const char* col = kColours[si % 8];
    std::vector<size_t> idx = order(s);
    o << "<polyline fill='none' stroke='" << col << "' stroke-width='2' points='";
    for (size_t i : idx) {
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", f.px(s.x[i]), f.py(s.y[i]));
      o << buf;
    }
    o << "'/>\n";
    for (size_t i : idx) {
      std::snprintf(buf, sizeof buf, "<circle cx='%.1f' cy='%.1f' r='3.5' fill='%s'/>\n", f.px(s.x[i]), f.py(s.y[i]),
                    col);
      o << buf;
    }
    int ly = f.top + 10 + int(si) * 20;
    std::snprintf(buf, sizeof buf,
                  "<line x1='%d' y1='%d' x2='%d' y2='%d' stroke='%s' stroke-width='2'/><text x='%d' y='%d'>",
                  f.w - f.right + 12, ly, f.w - f.right + 36, ly, col, f.w - f.right + 42, ly + 4);
    o << buf << escape(s.label) << "</text>\n";
  }
  o << "</svg>\n";
}

void writeLogLogPng(const std::string& path, const PlotSpec& spec, const std::vector<PlotSeries>& series) {
  Frame2 f = frameFor(spec, series);
  Canvas c(f.w, f.h);
  Spectrum grid(0.75f), black(0.0f);
  for (double e = f.x0; e <= f.x1 + 1e-9; e += 1)
    c.line(f.px(std::pow(10.0, e)), f.top, f.px(std::pow(10.0, e)), f.h - f.bottom, grid, 1);
  for (double e = f.y0; e <= f.y1 + 1e-9; e += 1)
    c.line(f.left, f.py(std::pow(10.0, e)), f.w - f.right, f.py(std::pow(10.0, e)), grid, 1);
  c.line(f.left, f.top, f.w - f.right, f.top, black, 1);
  c.line(f.left, f.h - f.bottom, f.w - f.right, f.h - f.bottom, black, 1);
  c.line(f.left, f.top, f.left, f.h - f.bottom, black, 1);
  c.line(f.w - f.right, f.top, f.w - f.right, f.h - f.bottom, black, 1);
  for (size_t si = 0; si < series.size(); ++si) {
    const PlotSeries& s = series[si];
    Spectrum col = hexColour(kColours[si % 8]);
    std::vector<size_t> idx = order(s);
    for (size_t k = 0; k + 1 < idx.size(); ++k)
      c.line(f.px(s.x[idx[k]]), f.py(s.y[idx[k]]), f.px(s.x[idx[k + 1]]), f.py(s.y[idx[k + 1]]), col, 2);
    for (size_t i : idx) c.disc(f.px(s.x[i]), f.py(s.y[i]), 3.5, col);
    int ly = f.top + 10 + int(si) * 20;
    c.line(f.w - f.right + 12, ly, f.w - f.right + 36, ly, col, 3);
    c.text(f.w - f.right + 42, ly - 6, s.label, 1.6f, 0, black);
  }
  char lab[32];
  for (double e = f.x0; e <= f.x1 + 1e-9; e += 1) {
    std::snprintf(lab, sizeof lab, "1e%g", e);
    c.text(f.px(std::pow(10.0, e)), f.h - f.bottom + 8, lab, 1.6f, 1, black);
  }
  for (double e = f.y0; e <= f.y1 + 1e-9; e += 1) {
    std::snprintf(lab, sizeof lab, "1e%g", e);
    c.text(f.left - 6, f.py(std::pow(10.0, e)) - 6, lab, 1.6f, 2, black);
  }
  c.text(0.5 * (f.left + f.w - f.right), f.h - 28, spec.xLabel, 1.8f, 1, black);
  c.text(8, f.top - 22, spec.yLabel, 1.8f, 0, black);
  c.text(0.5 * f.w, 8, spec.title, 2.0f, 1, black);
  writePngPreview(path, c.img);
}

}  // namespace vslcuts
