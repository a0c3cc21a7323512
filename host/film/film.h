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

// Linear RGBA → 8-bit RGBA: per colour channel round(255 · srgb_encode(tonemap_value(c))); alpha =
// round(255 · clamp(a, 0, 1)) when settings.transparent, else 255. `out` holds width × height × 4.
// Colour is straight, never multiplied or divided by alpha: the film's RGB is the mean over all
// camera samples, misses included (they see the background: black unless an environment light), so
// over a black background it is in effect premultiplied by coverage, and a compositor that reads the
// PNG as straight alpha (as PNG defines it) darkens partly covered edge pixels. Dividing by alpha
// would amplify edge noise and has no meaning after a nonlinear curve, so the film does not do it.
// Throws CLPT_ERROR_INVALID_ARGUMENT for a size mismatch, an unknown curve, a non-finite exposure.
void tonemap_rgba8(const Image& image, const clpt_image_settings& settings, uint8_t* out);

// Writers. Throw clpt::Error(CLPT_ERROR_IO, "<path>: <reason>") when the file cannot be written (a
// failed write leaves no partial file), CLPT_ERROR_INVALID_ARGUMENT for an empty image or one whose
// rgba size is not width × height × 4.
// PNG: tonemap_rgba8's bytes, 8-bit RGBA. EXR: scanlines, ZIP, float32 channels "A", "B", "G", "R"
// (the channel list sorted by name, as OpenEXR requires), the values bit for bit; OpenEXR reads RGB
// as premultiplied by A, which a black background already gives (see tonemap_rgba8). PFM: no alpha.
void save_png(const std::string& path, const Image& image, const clpt_image_settings& settings);
void save_exr(const std::string& path, const Image& image);  // RGBA float32, linear
void save_pfm(const std::string& path, const Image& image);  // RGB float32, little endian ("PF", scale -1)
// By extension (.png / .exr / .pfm, case-insensitive); other extensions → CLPT_ERROR_INVALID_ARGUMENT.
void save_image(const std::string& path, const Image& image, const clpt_image_settings& settings);

// Readers (tests, references, merging). RGB files get alpha 1. Throw clpt::Error naming the path:
// CLPT_ERROR_IO (cannot read), CLPT_ERROR_PARSE (malformed, truncated, no colour channels),
// CLPT_ERROR_UNSUPPORTED (multi-part, deep or subsampled EXR).
// EXR: the channels named exactly "R", "G", "B" (or "Y", grey) and "A" of a scanline or tiled file
// (level 0), half and uint converted to float; channels of layers ("diffuse.R") are ignored. The
// image is the data window.
// PFM: "PF" (RGB) or "Pf" (grey); the scale's sign gives the byte order, its magnitude is ignored.
Image load_exr(const std::string& path);
Image load_pfm(const std::string& path);

}  // namespace clpt
