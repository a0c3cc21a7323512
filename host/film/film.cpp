// host/film/film.cpp — the film's numbers: the mean of the sums, exposure and tonemap curves, the
// exact sRGB transfer function and 8-bit quantization. Files are in image_io.cpp.
#include "film/film.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "core/error.h"

namespace clpt {
namespace {

// ---- sRGB (IEC 61966-2-1), in double so the float results are correctly rounded ----
constexpr double kSrgbLinearKnee = 0.0031308;  // linear value where the curve leaves the line
constexpr double kSrgbEncodedKnee = 0.04045;   // encoded value where the inverse leaves it

double srgb_encode_d(double x) {
  if (!(x > 0.0)) return 0.0;  // NaN and negatives too
  if (x >= 1.0) return 1.0;
  if (x <= kSrgbLinearKnee) return 12.92 * x;
  return 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}

double srgb_decode_d(double v) {
  if (!(v > 0.0)) return 0.0;
  if (v >= 1.0) return 1.0;
  if (v <= kSrgbEncodedKnee) return v / 12.92;
  return std::pow((v + 0.055) / 1.055, 2.4);
}

// ---- AgX (Troy Sobotka), base look ----
// 1. Inset: a matrix that pulls the Rec.709 primaries towards white (the published AgX "inset"
//    values, rows renormalised here to sum to 1 so that greys stay grey exactly).
// 2. Log2 encoding of each channel from −10 EV to +6.5 EV around middle grey 0.18, to [0, 1].
// 3. Sigmoid: two power-law limbs meeting at the pivot (x_p = 10/16.5, the encoded 0.18, y_p = 0.5)
//    with slope 2 there, y = y_p ± s·t / (1 + (s·t / a)^p)^(1/p) (t = |x − x_p|, p = 3), a chosen
//    per limb in closed form so that the curve ends exactly at (0, 0) and (1, 1). The parameters
//    were re-fitted to the published AgX base curve (its 6th-order polynomial fit): max deviation
//    0.004 over [0, 1]. The output is display-encoded (sRGB), so it is decoded to linear here and
//    the film's sRGB encoding gives it back.
// 4. Outset: the inverse of the inset, in linear light, restoring the primaries' saturation.
constexpr double kAgxMinEv = -10.0, kAgxMaxEv = 6.5, kAgxGrey = 0.18;
constexpr double kAgxPivotX = -kAgxMinEv / (kAgxMaxEv - kAgxMinEv), kAgxPivotY = 0.5;
constexpr double kAgxSlope = 2.0, kAgxPower = 3.0;

struct AgxMatrices {
  double inset[3][3], outset[3][3];
  double toe_scale, shoulder_scale;  // a of each limb
  AgxMatrices() {
    static const double published[3][3] = {{0.842479062253094, 0.0784335999999992, 0.0792237451477643},
                                           {0.0423282422610123, 0.878468636469772, 0.0791661274605434},
                                           {0.0423756549057051, 0.0784336, 0.879142973793104}};
    for (int r = 0; r < 3; ++r) {
      const double sum = published[r][0] + published[r][1] + published[r][2];
      for (int c = 0; c < 3; ++c) inset[r][c] = published[r][c] / sum;
    }
    const double(&m)[3][3] = inset;
    const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {  // adjugate / determinant
        const int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
        outset[r][c] = (m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]) / det;
      }
    // Limb scale: s·d / (1 + (s·d / a)^p)^(1/p) = h at the limb's end (d = its x extent, h = its y
    // extent) gives a = s·d / ((s·d / h)^p − 1)^(1/p).
    auto scale = [](double d, double h) {
      const double u = kAgxSlope * d;
      return u / std::pow(std::pow(u / h, kAgxPower) - 1.0, 1.0 / kAgxPower);
    };
    toe_scale = scale(kAgxPivotX, kAgxPivotY);
    shoulder_scale = scale(1.0 - kAgxPivotX, 1.0 - kAgxPivotY);
  }
};

const AgxMatrices& agx() {
  static const AgxMatrices m;
  return m;
}

double agx_sigmoid(double x) {
  const bool shoulder = x >= kAgxPivotX;
  const double t = kAgxSlope * std::fabs(x - kAgxPivotX);
  const double a = shoulder ? agx().shoulder_scale : agx().toe_scale;
  const double v = t / std::pow(1.0 + std::pow(t / a, kAgxPower), 1.0 / kAgxPower);
  return std::clamp(shoulder ? kAgxPivotY + v : kAgxPivotY - v, 0.0, 1.0);
}

// Exposed linear RGB (each ≥ 0, maybe +inf) → linear display RGB in [0, 1].
void agx_rgb(const double in[3], double out[3]) {
  const AgxMatrices& m = agx();
  double lin[3];
  for (int r = 0; r < 3; ++r) {
    double v = 0.0;
    for (int c = 0; c < 3; ++c) v += m.inset[r][c] * (std::isinf(in[c]) ? 1e300 : in[c]);
    const double ev = v > 0.0 ? std::log2(v / kAgxGrey) : kAgxMinEv;
    const double x = std::clamp((ev - kAgxMinEv) / (kAgxMaxEv - kAgxMinEv), 0.0, 1.0);
    lin[r] = srgb_decode_d(agx_sigmoid(x));
  }
  for (int r = 0; r < 3; ++r)
    out[r] = std::clamp(m.outset[r][0] * lin[0] + m.outset[r][1] * lin[1] + m.outset[r][2] * lin[2],
                        0.0, 1.0);
}

// ---- Tonemap curves on the exposed value s (> 0, maybe +inf); each tends to 1 ----
double apply_curve(double s, clpt_tonemap curve) {
  if (std::isinf(s)) return 1.0;
  switch (curve) {
    case CLPT_TONEMAP_REINHARD:
      return s / (1.0 + s);
    case CLPT_TONEMAP_ACES:  // Narkowicz 2015; exceeds 1 above s ≈ 7.25, hence the clamp
      return std::min((s * (2.51 * s + 0.03)) / (s * (2.43 * s + 0.59) + 0.14), 1.0);
    case CLPT_TONEMAP_AGX: {  // a grey of value s (AgX maps greys to greys)
      const double grey[3] = {s, s, s};
      double out[3];
      agx_rgb(grey, out);
      return out[0];
    }
    case CLPT_TONEMAP_CLAMP:
    default:  // an unknown curve falls back to clamp here; tonemap_rgba8 rejects it
      return std::min(s, 1.0);
  }
}

// tonemap_value with 2^ev already computed: the per-pixel loop and tonemap_value share this, so
// both give the same float for the same input.
float tonemap_scaled(float linear, double scale, clpt_tonemap curve) {
  if (!(linear > 0.0f)) return 0.0f;  // NaN, negative, zero
  const double s = static_cast<double>(linear) * scale;
  if (!(s > 0.0)) return 0.0f;  // underflow, scale 0 (ev = -inf) or NaN
  return static_cast<float>(apply_curve(s, curve));
}

// Read as an int: a C caller may pass any number in the enum, and C++ may not load an out-of-range
// value as clpt_tonemap.
int curve_number(const clpt_tonemap& curve) {
  int v = 0;
  static_assert(sizeof curve == sizeof v, "clpt_tonemap is int-sized");
  std::memcpy(&v, &curve, sizeof v);
  return v;
}

bool is_known_curve(int curve) {
  return curve == CLPT_TONEMAP_CLAMP || curve == CLPT_TONEMAP_REINHARD ||
         curve == CLPT_TONEMAP_ACES || curve == CLPT_TONEMAP_AGX;
}

// One pixel's colour through exposure and the curve, each result in [0, 1]. Per channel for every
// curve but AgX, which mixes channels.
void tonemap_scaled_rgb(const float* in, double scale, clpt_tonemap curve, float* out) {
  if (curve != CLPT_TONEMAP_AGX) {
    for (int c = 0; c < 3; ++c) out[c] = tonemap_scaled(in[c], scale, curve);
    return;
  }
  double s[3];
  for (int c = 0; c < 3; ++c) {
    const double v = in[c] > 0.0f ? static_cast<double>(in[c]) * scale : 0.0;  // NaN → 0
    s[c] = v > 0.0 ? v : 0.0;
  }
  double o[3];
  agx_rgb(s, o);
  for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(o[c]);
}

// ---- 8-bit quantization ----
// The definition: round(255 · srgb_encode(t)) for a tonemapped t in [0,1].
uint8_t encode8_direct(float t) {
  return static_cast<uint8_t>(std::lround(255.0 * static_cast<double>(srgb_encode(t))));
}

float float_from_bits(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// The same function by table. first_[k - 1] is the smallest float t with encode8_direct(t) ≥ k,
// found by bisection over float bit patterns (which order non-negative floats by value), so code(t)
// is the number of boundaries ≤ t. To find it in one step, bucket_[b] holds the code at the start
// of bucket b = (bits of t) >> 16, a 1/128-octave slice of the floats; a bucket holds at most one
// boundary (the code rises by < 0.9 across one; the constructor checks), so one branchless compare
// finishes. A few ns per channel instead of a pow(), which matters when the viewer tonemaps every
// frame. Exact because encode8_direct is monotone: srgb_encode itself steps down by 2.9e-8 at the
// knee (the standard's rounded constants), but there 255 · srgb_encode ≈ 10.3, far from a rounding
// boundary. test_film checks every boundary.
class Srgb8Table {
 public:
  Srgb8Table() {
    for (int k = 1; k <= 255; ++k) {
      uint32_t lo = 0, hi = kOneBits;  // encode8_direct(1) = 255 ≥ k
      while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (encode8_direct(float_from_bits(mid)) >= k)
          hi = mid;
        else
          lo = mid + 1;
      }
      first_[static_cast<size_t>(k - 1)] = float_from_bits(lo);
    }
    first_[255] = std::numeric_limits<float>::infinity();  // sentinel: no code above 255
    uint32_t code = 0;
    for (uint32_t b = 0; b < kBuckets; ++b) {
      const float start = float_from_bits(b << kBucketShift);
      while (start >= first_[code]) ++code;
      bucket_[b] = static_cast<uint8_t>(code);
      if (b > 0 && code > bucket_[b - 1] + 1u)
        fail(CLPT_ERROR_INTERNAL, "sRGB table: two code boundaries in one bucket");
    }
  }
  // t in [0, 1], as tonemap_scaled returns.
  uint8_t operator()(float t) const {
    uint32_t bits;
    std::memcpy(&bits, &t, sizeof bits);
    const uint8_t code = bucket_[bits >> kBucketShift];
    return static_cast<uint8_t>(code + (t >= first_[code]));
  }

 private:
  static constexpr uint32_t kOneBits = 0x3F800000u;  // 1.0f
  static constexpr uint32_t kBucketShift = 16;
  static constexpr uint32_t kBuckets = (kOneBits >> kBucketShift) + 1;
  std::array<float, 256> first_{};
  std::array<uint8_t, kBuckets> bucket_{};
};

const Srgb8Table& srgb8_table() {
  static const Srgb8Table table;  // built once, thread-safe, immutable
  return table;
}

uint8_t alpha8(float a) {
  if (!(a > 0.0f)) return 0;  // NaN too
  if (a >= 1.0f) return 255;
  return static_cast<uint8_t>(std::lround(255.0 * static_cast<double>(a)));
}

size_t checked_pixel_count(uint32_t width, uint32_t height, const char* what) {
  const uint64_t n = static_cast<uint64_t>(width) * height;
  if (n > std::numeric_limits<size_t>::max() / (4 * sizeof(float)))
    fail(CLPT_ERROR_INVALID_ARGUMENT, std::string(what) + ": image too large (" +
                                          std::to_string(width) + " x " + std::to_string(height) +
                                          ")");
  return static_cast<size_t>(n);
}

}  // namespace

float srgb_encode(float linear) { return static_cast<float>(srgb_encode_d(linear)); }
float srgb_decode(float encoded) { return static_cast<float>(srgb_decode_d(encoded)); }

float tonemap_value(float linear, float exposure_ev, clpt_tonemap curve) {
  return tonemap_scaled(linear, std::exp2(static_cast<double>(exposure_ev)), curve);
}

Image resolve_film(uint32_t width, uint32_t height, const float* sums, const uint32_t* counts) {
  const size_t n = checked_pixel_count(width, height, "resolve_film");
  if (n > 0 && (sums == nullptr || counts == nullptr))
    fail(CLPT_ERROR_INVALID_ARGUMENT, "resolve_film: sums and counts must not be NULL");
  Image image;
  image.width = width;
  image.height = height;
  image.rgba.assign(4 * n, 0.0f);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t count = counts[i];
    if (count == 0) continue;
    for (size_t c = 0; c < 4; ++c)
      image.rgba[4 * i + c] =
          static_cast<float>(static_cast<double>(sums[4 * i + c]) / static_cast<double>(count));
  }
  return image;
}

void tonemap_rgba8(const Image& image, const clpt_image_settings& settings, uint8_t* out) {
  const size_t n = checked_pixel_count(image.width, image.height, "tonemap_rgba8");
  if (image.rgba.size() != 4 * n)
    fail(CLPT_ERROR_INVALID_ARGUMENT,
         "tonemap_rgba8: image has " + std::to_string(image.rgba.size()) + " floats, expected " +
             std::to_string(4 * n) + " for " + std::to_string(image.width) + " x " +
             std::to_string(image.height) + " RGBA");
  const int curve = curve_number(settings.tonemap);
  if (!is_known_curve(curve))
    fail(CLPT_ERROR_INVALID_ARGUMENT,
         "tonemap_rgba8: unknown tonemap curve " + std::to_string(curve));
  if (!std::isfinite(settings.exposure_ev))
    fail(CLPT_ERROR_INVALID_ARGUMENT, "tonemap_rgba8: exposure_ev must be finite");
  if (n == 0) return;
  if (out == nullptr) fail(CLPT_ERROR_INVALID_ARGUMENT, "tonemap_rgba8: output must not be NULL");

  const Srgb8Table& encode8 = srgb8_table();
  const double scale = std::exp2(static_cast<double>(settings.exposure_ev));
  const float* in = image.rgba.data();
  for (size_t i = 0; i < n; ++i, in += 4, out += 4) {
    float t[3];
    if (!settings.transparent) {
      tonemap_scaled_rgb(in, scale, settings.tonemap, t);
      for (int c = 0; c < 3; ++c) out[c] = encode8(t[c]);
      out[3] = 255;
      continue;
    }
    // Transparent: the film colour is premultiplied by coverage; the curve sees the colour of the
    // covered part (colour / alpha), then the alpha mode decides.
    const float a = in[3] >= 1.0f ? 1.0f : in[3];
    if (!(a > 0.0f)) {  // nothing covered (NaN too)
      out[0] = out[1] = out[2] = out[3] = 0;
      continue;
    }
    const float straight[3] = {in[0] / a, in[1] / a, in[2] / a};
    tonemap_scaled_rgb(straight, scale, settings.tonemap, t);
    if (settings.premultiplied) {
      for (int c = 0; c < 3; ++c)
        out[c] = static_cast<uint8_t>(
            std::lround(255.0 * static_cast<double>(a) * static_cast<double>(srgb_encode(t[c]))));
    } else {
      for (int c = 0; c < 3; ++c) out[c] = encode8(t[c]);
    }
    out[3] = alpha8(a);
  }
}

void tonemap_rgb(const float linear[3], float exposure_ev, clpt_tonemap curve, float out[3]) {
  tonemap_scaled_rgb(linear, std::exp2(static_cast<double>(exposure_ev)), curve, out);
}

void unpremultiply(Image& image) {
  for (size_t i = 0; i + 3 < image.rgba.size(); i += 4) {
    const float a = image.rgba[i + 3];
    for (size_t c = 0; c < 3; ++c)
      image.rgba[i + c] = a > 0.0f ? (a >= 1.0f ? image.rgba[i + c] : image.rgba[i + c] / a) : 0.0f;
  }
}

void premultiply(Image& image) {
  for (size_t i = 0; i + 3 < image.rgba.size(); i += 4) {
    const float a = image.rgba[i + 3] > 0.0f ? std::min(image.rgba[i + 3], 1.0f) : 0.0f;
    for (size_t c = 0; c < 3; ++c) image.rgba[i + c] *= a;
  }
}

}  // namespace clpt
