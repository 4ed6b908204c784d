// Log-log line plots written as SVG and as PNG (own rasteriser: no plotting library needed).
#pragma once

#include <string>
#include <vector>

namespace vslcuts {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // positive values; drawn sorted by x
};

struct PlotSpec {
  std::string title, xLabel, yLabel;
  int width = 720, height = 480;
};

void writeLogLogSvg(const std::string& path, const PlotSpec& spec, const std::vector<PlotSeries>& series);
void writeLogLogPng(const std::string& path, const PlotSpec& spec, const std::vector<PlotSeries>& series);

}  // namespace vslcuts
