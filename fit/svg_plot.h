// Minimal SVG line plots for the report (cut-plane comparisons, thesis figure 4-11).
#pragma once

#include <string>
#include <vector>

namespace pdeface::fit {

struct PlotSeries {
  std::string label;
  std::string colour;  // CSS colour
  std::vector<double> x, y;
  bool markers = true;
};

// A self-contained SVG document (width x height pixels) with axes, ticks, a legend and the
// series drawn as polylines. Numbers are printed with fixed precision, so equal input gives
// equal bytes.
std::string svg_line_plot(const std::string& title, const std::string& x_label, const std::string& y_label,
                          const std::vector<PlotSeries>& series, int width = 640, int height = 400);

}  // namespace pdeface::fit
