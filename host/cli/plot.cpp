// host/cli/plot.cpp — see plot.h.
#include "plot.h"

#include <stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace clpt_cli {
namespace {

// ---- The 5×7 font: 7 rows a glyph, bit 4 = the leftmost column ----
struct Glyph {
  char c;
  uint8_t rows[7];
};
const Glyph kFont[] = {
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}}, {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}}, {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}}, {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}}, {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}}, {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {'A', {0x0E, 0x11, 0x11, 0x11, 0x1F, 0x11, 0x11}}, {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
    {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}}, {'D', {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C}},
    {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}}, {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
    {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}}, {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}}, {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
    {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}}, {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
    {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}}, {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
    {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
    {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}}, {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
    {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}}, {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
    {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}}, {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
    {'Y', {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04}}, {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
    {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C}}, {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}},
    {'+', {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00}}, {'/', {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00}},
    {':', {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00}}, {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}},
    {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}}, {'_', {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F}},
    {'=', {0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00}}, {',', {0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08}},
    {'%', {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03}}, {'^', {0x04, 0x0A, 0x11, 0x00, 0x00, 0x00, 0x00}},
    {'*', {0x00, 0x0A, 0x04, 0x1F, 0x04, 0x0A, 0x00}}, {'#', {0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A}},
};

const uint8_t* glyph(char c) {
  if (c >= 'a' && c <= 'z') c = char(c - 'a' + 'A');
  for (const Glyph& g : kFont)
    if (g.c == c) return g.rows;
  return nullptr;  // space and anything unknown: blank
}

class Canvas {
 public:
  Canvas(int w, int h) : w_(w), h_(h), px_(size_t(w) * h * 3, 255) {}
  void set(int x, int y, uint32_t c) {
    if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
    uint8_t* p = &px_[(size_t(y) * w_ + x) * 3];
    p[0] = uint8_t(c >> 16), p[1] = uint8_t(c >> 8), p[2] = uint8_t(c);
  }
  void dot(int x, int y, uint32_t c, int r) {
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) set(x + dx, y + dy, c);
  }
  // A line of thickness 2r+1; dashed: 8 pixels on, 6 off; dotted: 2 on, 4 off.
  void line(double x0, double y0, double x1, double y1, uint32_t c, int r = 0, int pattern = 0) {
    const double len = std::hypot(x1 - x0, y1 - y0);
    const int steps = std::max(1, int(std::ceil(len)));
    for (int i = 0; i <= steps; ++i) {
      const int phase = i % 14, dphase = i % 6;
      if (pattern == 1 && phase >= 8) continue;
      if (pattern == 2 && dphase >= 2) continue;
      const double t = double(i) / steps;
      dot(int(std::lround(x0 + t * (x1 - x0))), int(std::lround(y0 + t * (y1 - y0))), c, r);
    }
  }
  void text(int x, int y, const std::string& s, uint32_t c, int scale = 2) {
    for (char ch : s) {
      if (const uint8_t* g = glyph(ch))
        for (int row = 0; row < 7; ++row)
          for (int col = 0; col < 5; ++col)
            if (g[row] & (0x10 >> col))
              for (int sy = 0; sy < scale; ++sy)
                for (int sx = 0; sx < scale; ++sx) set(x + col * scale + sx, y + row * scale + sy, c);
      x += 6 * scale;
    }
  }
  // Text turned 90° counter-clockwise (reads bottom to top), starting at (x, y) = its bottom left.
  void text_up(int x, int y, const std::string& s, uint32_t c, int scale = 2) {
    for (char ch : s) {
      if (const uint8_t* g = glyph(ch))
        for (int row = 0; row < 7; ++row)
          for (int col = 0; col < 5; ++col)
            if (g[row] & (0x10 >> col))
              for (int sy = 0; sy < scale; ++sy)
                for (int sx = 0; sx < scale; ++sx) set(x + row * scale + sx, y - col * scale - sy, c);
      y -= 6 * scale;
    }
  }
  void marker(int x, int y, int kind, uint32_t c) {
    const int r = 4;
    switch (kind % 4) {
      case 0:
        for (int d = -r; d <= r; ++d) set(x + d, y - r, c), set(x + d, y + r, c), set(x - r, y + d, c), set(x + r, y + d, c);
        dot(x, y, c, 1);
        break;
      case 1:
        line(x - r, y + r, x + r, y + r, c);
        line(x - r, y + r, x, y - r, c);
        line(x + r, y + r, x, y - r, c);
        break;
      case 2:
        line(x - r, y - r, x + r, y + r, c, 1);
        line(x - r, y + r, x + r, y - r, c, 1);
        break;
      default:
        line(x - r, y, x, y - r, c), line(x, y - r, x + r, y, c), line(x + r, y, x, y + r, c), line(x, y + r, x - r, y, c);
        break;
    }
  }
  const uint8_t* data() const { return px_.data(); }

 private:
  int w_, h_;
  std::vector<uint8_t> px_;
};

std::string decade_label(int e) {
  if (e == 0) return "1";
  if (e == 1) return "10";
  if (e == 2) return "100";
  if (e == 3) return "1000";
  return "1E" + std::to_string(e);
}

}  // namespace

uint32_t plot_palette(size_t index) {
  static const uint32_t kColours[] = {0x1f77b4, 0xd62728, 0x2ca02c, 0xff7f0e, 0x9467bd,
                                      0x8c564b, 0xe377c2, 0x17becf, 0xbcbd22, 0x7f7f7f};
  return kColours[index % (sizeof(kColours) / sizeof(kColours[0]))];
}

bool write_loglog_png(const std::string& path, const PlotSpec& spec, std::string* error) {
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (const PlotCurve& c : spec.curves)
    for (size_t i = 0; i < c.x.size() && i < c.y.size(); ++i)
      if (c.x[i] > 0 && c.y[i] > 0 && std::isfinite(c.x[i]) && std::isfinite(c.y[i])) {
        xmin = std::min(xmin, c.x[i]), xmax = std::max(xmax, c.x[i]);
        ymin = std::min(ymin, c.y[i]), ymax = std::max(ymax, c.y[i]);
      }
  if (!(xmin <= xmax)) {
    *error = path + ": nothing to plot (no positive, finite point)";
    return false;
  }
  for (double h : spec.h_lines)
    if (h > 0) ymin = std::min(ymin, h), ymax = std::max(ymax, h);
  // Whole decades around the data.
  const int ex0 = int(std::floor(std::log10(xmin))), ex1 = std::max(ex0 + 1, int(std::ceil(std::log10(xmax))));
  const int ey0 = int(std::floor(std::log10(ymin))), ey1 = std::max(ey0 + 1, int(std::ceil(std::log10(ymax))));
  const int W = spec.width, H = spec.height;
  const int left = 100, right = W - 300, top = 50, bottom = H - 70;
  auto px = [&](double x) { return left + (std::log10(x) - ex0) / (ex1 - ex0) * (right - left); };
  auto py = [&](double y) { return bottom - (std::log10(y) - ey0) / (ey1 - ey0) * (bottom - top); };
  Canvas cv(W, H);
  const uint32_t grid = 0xdddddd, axis = 0x000000;
  // ---- Grid, ticks and tick labels ----
  for (int e = ex0; e <= ex1; ++e) {
    const double x = px(std::pow(10.0, e));
    cv.line(x, top, x, bottom, grid);
    cv.line(x, bottom, x, bottom + 8, axis);
    const std::string l = decade_label(e);
    cv.text(int(x) - int(l.size()) * 6, bottom + 14, l, axis);
    if (e < ex1)
      for (int m = 2; m <= 9; ++m) cv.line(px(m * std::pow(10.0, e)), bottom, px(m * std::pow(10.0, e)), bottom + 4, axis);
  }
  for (int e = ey0; e <= ey1; ++e) {
    const double y = py(std::pow(10.0, e));
    cv.line(left, y, right, y, grid);
    cv.line(left - 8, y, left, y, axis);
    const std::string l = decade_label(e);
    cv.text(left - 12 - int(l.size()) * 12, int(y) - 7, l, axis);
    if (e < ey1)
      for (int m = 2; m <= 9; ++m) cv.line(left - 4, py(m * std::pow(10.0, e)), left, py(m * std::pow(10.0, e)), axis);
  }
  for (double h : spec.h_lines)
    if (h > 0) cv.line(left, py(h), right, py(h), 0x888888, 0, 2);
  cv.line(left, top, right, top, axis), cv.line(left, bottom, right, bottom, axis);
  cv.line(left, top, left, bottom, axis), cv.line(right, top, right, bottom, axis);
  // ---- Titles ----
  cv.text(left, 16, spec.title, axis);
  cv.text((left + right) / 2 - int(spec.x_label.size()) * 6, bottom + 40, spec.x_label, axis);
  cv.text_up(14, (top + bottom) / 2 + int(spec.y_label.size()) * 6, spec.y_label, axis);
  // ---- Curves and the legend ----
  int ly = top + 4;
  for (const PlotCurve& c : spec.curves) {
    bool have_prev = false;
    double x0 = 0, y0 = 0;
    for (size_t i = 0; i < c.x.size() && i < c.y.size(); ++i) {
      if (!(c.x[i] > 0 && c.y[i] > 0 && std::isfinite(c.x[i]) && std::isfinite(c.y[i]))) continue;
      const double x = px(c.x[i]), y = py(c.y[i]);
      if (have_prev) cv.line(x0, y0, x, y, c.colour, 1, c.dashed ? 1 : 0);
      cv.marker(int(std::lround(x)), int(std::lround(y)), c.marker, c.colour);
      x0 = x, y0 = y, have_prev = true;
    }
    cv.line(right + 14, ly + 7, right + 44, ly + 7, c.colour, 1, c.dashed ? 1 : 0);
    cv.marker(right + 29, ly + 7, c.marker, c.colour);
    std::string label = c.label.size() > 19 ? c.label.substr(0, 19) : c.label;
    cv.text(right + 52, ly, label, axis);
    ly += 22;
  }
  if (stbi_write_png(path.c_str(), W, H, 3, cv.data(), W * 3) == 0) {
    *error = path + ": cannot write the PNG";
    return false;
  }
  return true;
}

}  // namespace clpt_cli
