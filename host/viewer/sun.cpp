// host/viewer — sun editing (sun.h).
#include "viewer/sun.h"

#include <algorithm>
#include <cmath>

namespace clpt_view {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kDeg = kPi / 180.0f;

float luminance(const float c[3]) { return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2]; }

}  // namespace

void blackbody_rgb(float kelvin, float rgb[3]) {
  const double t = std::clamp(double(kelvin), 1667.0, 25000.0);  // the range of the fits
  const double t2 = t * t, t3 = t2 * t;
  // Kim, Kim, Lee, Kim, Lee (2002), "Design of advanced color temperature control system for
  // HDTV applications": x(T) and y(x) of the Planckian locus.
  const double x = t <= 4000.0 ? -0.2661239e9 / t3 - 0.2343589e6 / t2 + 0.8776956e3 / t + 0.179910
                               : -3.0258469e9 / t3 + 2.1070379e6 / t2 + 0.2226347e3 / t + 0.240390;
  const double x2 = x * x, x3 = x2 * x;
  const double y = t <= 2222.0   ? -1.1063814 * x3 - 1.34811020 * x2 + 2.18555832 * x - 0.20219683
                   : t <= 4000.0 ? -0.9549476 * x3 - 1.37418593 * x2 + 2.09137015 * x - 0.16748867
                                 : 3.0817580 * x3 - 5.87338670 * x2 + 3.75112997 * x - 0.37001483;
  // xyY with Y = 1 → XYZ → linear sRGB (IEC 61966-2-1 matrix, D65 white).
  const double X = x / y, Y = 1.0, Z = (1.0 - x - y) / y;
  double r = 3.2404542 * X - 1.5371385 * Y - 0.4985314 * Z;
  double g = -0.9692660 * X + 1.8760108 * Y + 0.0415560 * Z;
  double b = 0.0556434 * X - 0.2040259 * Y + 1.0572252 * Z;
  r = std::max(r, 0.0);  // low temperatures lie outside the sRGB gamut (no blue)
  g = std::max(g, 0.0);
  b = std::max(b, 0.0);
  rgb[0] = float(r);
  rgb[1] = float(g);
  rgb[2] = float(b);
  const float l = luminance(rgb);
  for (int k = 0; k < 3; ++k) rgb[k] = l > 0 ? rgb[k] / l : 1.0f;
}

SunEdit sun_edit_from(const clpt_sun& sun) {
  SunEdit e;
  const float* d = sun.direction;
  const float len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (len > 0) {
    e.pitch_deg = std::asin(std::clamp(d[1] / len, -1.0f, 1.0f)) / kDeg;
    e.yaw_deg = std::atan2(d[0], d[2]) / kDeg;
  }
  e.intensity = luminance(sun.irradiance);
  for (int k = 0; k < 3; ++k) e.colour[k] = e.intensity > 0 ? sun.irradiance[k] / e.intensity : 1.0f;
  return e;
}

clpt_sun sun_from_edit(const SunEdit& e) {
  clpt_sun s{};
  const float yaw = e.yaw_deg * kDeg, pitch = e.pitch_deg * kDeg;
  s.direction[0] = std::cos(pitch) * std::sin(yaw);
  s.direction[1] = std::sin(pitch);
  s.direction[2] = std::cos(pitch) * std::cos(yaw);
  float colour[3] = {e.colour[0], e.colour[1], e.colour[2]};
  if (e.use_temperature) blackbody_rgb(e.temperature_k, colour);
  for (int k = 0; k < 3; ++k) s.irradiance[k] = std::max(0.0f, e.intensity) * colour[k];
  return s;
}

}  // namespace clpt_view
