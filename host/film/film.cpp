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

// ---- Tonemap curves on the exposed value s (> 0, maybe +inf); each tends to 1 ----
double apply_curve(double s, clpt_tonemap curve) {
  if (std::isinf(s)) return 1.0;
  switch (curve) {
    case CLPT_TONEMAP_REINHARD:
      return s / (1.0 + s);
    case CLPT_TONEMAP_ACES:  // Narkowicz 2015; exceeds 1 above s ≈ 7.25, hence the clamp
      return std::min((s * (2.51 * s + 0.03)) / (s * (2.43 * s + 0.59) + 0.14), 1.0);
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
         curve == CLPT_TONEMAP_ACES;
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
    out[0] = encode8(tonemap_scaled(in[0], scale, settings.tonemap));
    out[1] = encode8(tonemap_scaled(in[1], scale, settings.tonemap));
    out[2] = encode8(tonemap_scaled(in[2], scale, settings.tonemap));
    out[3] = settings.transparent ? alpha8(in[3]) : 255;
  }
}

}  // namespace clpt
