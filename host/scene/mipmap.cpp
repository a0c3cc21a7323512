#include "scene/mipmap.h"

#include <algorithm>
#include <cmath>

namespace clpt {
namespace {

// One level as floats, 4 channels a texel.
struct FloatLevel {
  uint32_t width = 0, height = 0;
  std::vector<float> rgba;
};

// Box weights of a 1-D reduction from n to m (m = max(1, n/2)) samples: destination j covers the
// source interval [j·n/m, (j+1)·n/m); each source sample weighs the length it overlaps, divided by
// n/m. Returned as (first source, weights) per destination.
struct Taps {
  std::vector<uint32_t> first;
  std::vector<std::vector<float>> weights;
};

Taps box_taps(uint32_t n, uint32_t m) {
  Taps t;
  const double scale = double(n) / double(m);
  for (uint32_t j = 0; j < m; ++j) {
    const double lo = j * scale, hi = (j + 1) * scale;
    const uint32_t first = uint32_t(std::floor(lo));
    const uint32_t last = std::min(n - 1, uint32_t(std::ceil(hi)) - 1);
    std::vector<float> w;
    for (uint32_t i = first; i <= last; ++i) {
      const double overlap = std::min(hi, double(i + 1)) - std::max(lo, double(i));
      w.push_back(float(std::max(0.0, overlap) / scale));
    }
    t.first.push_back(first);
    t.weights.push_back(std::move(w));
  }
  return t;
}

FloatLevel reduce(const FloatLevel& src) {
  FloatLevel dst;
  dst.width = std::max(1u, src.width / 2);
  dst.height = std::max(1u, src.height / 2);
  if (src.width % 2 == 0 && src.height % 2 == 0) {
    // The common case: each texel averages a 2×2 block.
    dst.rgba.resize(size_t(dst.width) * dst.height * 4);
    for (uint32_t y = 0; y < dst.height; ++y) {
      const float* r0 = &src.rgba[size_t(2 * y) * src.width * 4];
      const float* r1 = r0 + size_t(src.width) * 4;
      float* out = &dst.rgba[size_t(y) * dst.width * 4];
      for (uint32_t x = 0; x < dst.width; ++x)
        for (int c = 0; c < 4; ++c) {
          const size_t i = size_t(x) * 8 + size_t(c);
          out[size_t(x) * 4 + size_t(c)] = 0.25f * ((r0[i] + r0[i + 4]) + (r1[i] + r1[i + 4]));
        }
    }
    return dst;
  }
  const Taps tx = box_taps(src.width, dst.width), ty = box_taps(src.height, dst.height);
  // Horizontal pass (src.height rows of dst.width), then vertical.
  std::vector<float> tmp(size_t(dst.width) * src.height * 4, 0.0f);
  for (uint32_t y = 0; y < src.height; ++y)
    for (uint32_t x = 0; x < dst.width; ++x) {
      float acc[4] = {0, 0, 0, 0};
      const std::vector<float>& w = tx.weights[x];
      for (size_t k = 0; k < w.size(); ++k) {
        const float* p = &src.rgba[(size_t(y) * src.width + tx.first[x] + k) * 4];
        for (int c = 0; c < 4; ++c) acc[c] += w[k] * p[c];
      }
      std::copy(acc, acc + 4, &tmp[(size_t(y) * dst.width + x) * 4]);
    }
  dst.rgba.assign(size_t(dst.width) * dst.height * 4, 0.0f);
  for (uint32_t y = 0; y < dst.height; ++y) {
    const std::vector<float>& w = ty.weights[y];
    for (size_t k = 0; k < w.size(); ++k) {
      const float* row = &tmp[size_t(ty.first[y] + k) * dst.width * 4];
      float* out = &dst.rgba[size_t(y) * dst.width * 4];
      for (size_t i = 0; i < size_t(dst.width) * 4; ++i) out[i] += w[k] * row[i];
    }
  }
  return dst;
}

uint32_t quantize(float v, uint32_t max) {
  const float q = std::round(std::clamp(v, 0.0f, 1.0f) * float(max));
  return uint32_t(q);
}

// The 8-bit sRGB code of a linear value, rounded in the encoded domain like
// round(linear_to_srgb(v) · 255), without a pow: codes are counted against the 255 decoded
// midpoints (k + 0.5) / 255.
struct SrgbEncoder8 {
  float thresholds[255];
  SrgbEncoder8() {
    for (int k = 0; k < 255; ++k) thresholds[k] = float(srgb_to_linear((k + 0.5) / 255.0));
  }
  uint32_t operator()(float v) const {
    return uint32_t(std::upper_bound(thresholds, thresholds + 255, v) - thresholds);
  }
};

// Stores a float level (in the filtering domain) in the image's format.
void store(const FloatLevel& l, uint32_t bits, bool srgb, std::vector<uint32_t>* texels) {
  static const SrgbEncoder8 encode8;
  const uint32_t max = bits == 16 ? 65535u : 255u;
  const size_t n = size_t(l.width) * l.height;
  for (size_t i = 0; i < n; ++i) {
    uint32_t q[4];
    for (int c = 0; c < 4; ++c) {
      const float v = l.rgba[i * 4 + size_t(c)];
      if (srgb && c < 3)
        q[c] = bits == 16 ? quantize(float(linear_to_srgb(std::clamp(double(v), 0.0, 1.0))), max) : encode8(v);
      else
        q[c] = quantize(v, max);
    }
    if (bits == 16) {
      texels->push_back(q[0] | q[1] << 16);
      texels->push_back(q[2] | q[3] << 16);
    } else {
      texels->push_back(q[0] | q[1] << 8 | q[2] << 16 | q[3] << 24);
    }
  }
}

}  // namespace

double srgb_to_linear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

double linear_to_srgb(double l) {
  return l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1.0 / 2.4) - 0.055;
}

uint32_t mip_level_count(uint32_t width, uint32_t height) {
  uint32_t levels = 1;
  while (width > 1 || height > 1) {
    width = std::max(1u, width / 2);
    height = std::max(1u, height / 2);
    ++levels;
  }
  return levels;
}

void append_mip_chain(const SceneImage& image, bool srgb_domain, uint32_t max_levels,
                      std::vector<uint32_t>* texels, std::vector<TextureLevel>* levels) {
  const uint32_t count = std::min(std::max(1u, max_levels), mip_level_count(image.width, image.height));
  const size_t n = size_t(image.width) * image.height;
  const bool wide = image.bits == 16;
  size_t total = n;
  for (uint32_t l = 1, w = image.width, h = image.height; l < count; ++l) {
    w = std::max(1u, w / 2), h = std::max(1u, h / 2);
    total += size_t(w) * h;
  }
  texels->reserve(texels->size() + total * (wide ? 2 : 1));
  // Level 0 is stored exactly as decoded.
  levels->push_back(TextureLevel{uint32_t(texels->size()), image.width, image.height, 0u});
  if (wide) {
    for (size_t i = 0; i < n; ++i) {
      const uint16_t* p = &image.texels16[i * 4];
      texels->push_back(uint32_t(p[0]) | uint32_t(p[1]) << 16);
      texels->push_back(uint32_t(p[2]) | uint32_t(p[3]) << 16);
    }
  } else {
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* p = &image.texels8[i * 4];
      texels->push_back(uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 |
                        uint32_t(p[3]) << 24);
    }
  }
  if (count == 1) return;

  // Stored values → the filtering domain, per channel (colour channels of colour images decoded
  // from sRGB, everything else scaled to [0, 1]).
  float lut8[2][256];
  for (int i = 0; i < 256; ++i) {
    lut8[0][i] = float(i / 255.0);
    lut8[1][i] = float(srgb_to_linear(i / 255.0));
  }
  auto value = [&](size_t i) {
    const bool colour = srgb_domain && (i % 4) < 3;
    if (!wide) return lut8[colour ? 1 : 0][image.texels8[i]];
    const double v = image.texels16[i] / 65535.0;
    return float(colour ? srgb_to_linear(v) : v);
  };
  FloatLevel cur;
  if (!wide && image.width % 2 == 0 && image.height % 2 == 0) {
    // Level 1 straight from the 8-bit texels (no float copy of level 0).
    cur.width = image.width / 2;
    cur.height = image.height / 2;
    cur.rgba.resize(size_t(cur.width) * cur.height * 4);
    for (uint32_t y = 0; y < cur.height; ++y) {
      const size_t r0 = size_t(2 * y) * image.width * 4, r1 = r0 + size_t(image.width) * 4;
      for (uint32_t x = 0; x < cur.width; ++x)
        for (size_t c = 0; c < 4; ++c) {
          const float* lut = lut8[srgb_domain && c < 3 ? 1 : 0];
          const size_t i = size_t(x) * 8 + c;
          cur.rgba[(size_t(y) * cur.width + x) * 4 + c] =
              0.25f * ((lut[image.texels8[r0 + i]] + lut[image.texels8[r0 + i + 4]]) +
                       (lut[image.texels8[r1 + i]] + lut[image.texels8[r1 + i + 4]]));
        }
    }
  } else {
    FloatLevel l0;
    l0.width = image.width;
    l0.height = image.height;
    l0.rgba.resize(n * 4);
    for (size_t i = 0; i < n * 4; ++i) l0.rgba[i] = value(i);
    cur = reduce(l0);
  }
  for (uint32_t l = 1; l < count; ++l) {
    if (l > 1) cur = reduce(cur);
    levels->push_back(TextureLevel{uint32_t(texels->size()), cur.width, cur.height, 0u});
    store(cur, image.bits, srgb_domain, texels);
  }
}

double mean_srgb_luminance(const SceneImage& image) {
  const size_t n = size_t(image.width) * image.height;
  if (n == 0) return 0.0;
  double lut[256];
  for (int i = 0; i < 256; ++i) lut[i] = srgb_to_linear(i / 255.0);
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) {
    double c[3];
    for (int k = 0; k < 3; ++k)
      c[k] = image.bits == 16 ? srgb_to_linear(image.texels16[i * 4 + size_t(k)] / 65535.0)
                              : lut[image.texels8[i * 4 + size_t(k)]];
    sum += 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
  }
  return sum / double(n);
}

}  // namespace clpt
