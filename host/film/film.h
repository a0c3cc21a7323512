// host/film — turning the film's sums into images: mean, tonemap (exposure, named curve, exact sRGB)
// and files (PNG 8-bit RGBA, EXR linear float RGBA, PFM linear float RGB bottom row first).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "clpt/clpt.h"

namespace clpt {

// Linear float RGBA image, row 0 at the top, 4 floats per pixel.
struct Image {
  uint32_t width = 0, height = 0;
  std::vector<float> rgba;
};

// Exact sRGB transfer function (IEC 61966-2-1), linear [0,1] → encoded [0,1], and its inverse.
float srgb_encode(float linear);
float srgb_decode(float encoded);

// Applies exposure (×2^ev) and the curve to one linear value (≥ 0; NaN/negative → 0), result in [0,1].
float tonemap_value(float linear, float exposure_ev, clpt_tonemap curve);

// Mean of the film sums: rgba = sums / count per pixel (0 where count is 0).
Image resolve_film(uint32_t width, uint32_t height, const float* sums, const uint32_t* counts);

// Linear RGBA → 8-bit RGBA: tonemap_value then srgb_encode per colour channel, round to nearest;
// alpha = coverage when settings.transparent, else 255.
void tonemap_rgba8(const Image& image, const clpt_image_settings& settings, uint8_t* out);

// Writers. Throw clpt::Error(CLPT_ERROR_IO) naming the path on failure.
void save_png(const std::string& path, const Image& image, const clpt_image_settings& settings);
void save_exr(const std::string& path, const Image& image);  // RGBA float32, linear
void save_pfm(const std::string& path, const Image& image);  // RGB float32, little endian ("PF", scale -1)
// By extension (.png / .exr / .pfm, case-insensitive); other extensions → CLPT_ERROR_INVALID_ARGUMENT.
void save_image(const std::string& path, const Image& image, const clpt_image_settings& settings);

// Readers (tests, references, merging). RGB files get alpha 1. Throw clpt::Error naming the path.
Image load_exr(const std::string& path);
Image load_pfm(const std::string& path);

}  // namespace clpt
