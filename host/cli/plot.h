// host/cli — a small log–log line plot written as a PNG (stb_image_write), for `clpt bench`: decade
// grid and ticks, axis labels and a legend in a built-in 5×7 bitmap font (upper case, digits and
// a few signs; lower-case letters are drawn as capitals).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace clpt_cli {

struct PlotCurve {
  std::string label;
  std::vector<double> x, y;  // points with x <= 0 or y <= 0 are left out
  uint32_t colour = 0;       // 0xRRGGBB
  int marker = 0;            // 0 square, 1 triangle, 2 cross, 3 diamond
  bool dashed = false;
};

struct PlotSpec {
  std::string title, x_label, y_label;
  std::vector<double> h_lines;  // horizontal reference lines (e.g. target errors), drawn dotted
  std::vector<PlotCurve> curves;
  int width = 1000, height = 640;
};

// Writes the plot; false (with *error set) when the file cannot be written or there is no point.
bool write_loglog_png(const std::string& path, const PlotSpec& spec, std::string* error);

// A colour of a small palette of well-separated hues, by index.
uint32_t plot_palette(size_t index);

}  // namespace clpt_cli
