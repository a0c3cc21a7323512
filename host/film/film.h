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
// For AgX, which mixes channels, this is its response to a grey (r = g = b = linear).
float tonemap_value(float linear, float exposure_ev, clpt_tonemap curve);
// The same for a colour (what the 8-bit output uses): linear RGB → tonemapped linear RGB in [0,1].
void tonemap_rgb(const float linear[3], float exposure_ev, clpt_tonemap curve, float out[3]);

// Mean of the film sums: rgba = sums / count per pixel (0 where count is 0). The colour of a
// transparent film is premultiplied by alpha (coverage).
Image resolve_film(uint32_t width, uint32_t height, const float* sums, const uint32_t* counts);

// Linear RGBA → 8-bit RGBA. Opaque (settings.transparent 0): per pixel round(255 ·
// srgb_encode(tonemap(c))), alpha 255. Transparent: the film's colour is premultiplied by coverage
// (escaped camera rays add nothing), so the curve is applied to the covered part's colour c / a
// (a = alpha clamped to ≤ 1); straight alpha (the PNG convention, default) stores
// round(255 · srgb_encode(tonemap(c / a))), premultiplied (settings.premultiplied) stores that
// encoded value × a; alpha = round(255 · a); pixels with a ≤ 0 (or NaN) are 0, 0, 0, 0.
// Throws CLPT_ERROR_INVALID_ARGUMENT for a size mismatch, an unknown curve, a non-finite exposure.
void tonemap_rgba8(const Image& image, const clpt_image_settings& settings, uint8_t* out);

// Writers. Throw clpt::Error(CLPT_ERROR_IO, "<path>: <reason>") when the file cannot be written (a
// failed write leaves no partial file), CLPT_ERROR_INVALID_ARGUMENT for an empty image or one whose
// rgba size is not width × height × 4.
// PNG: tonemap_rgba8's bytes, 8-bit RGBA. EXR: scanlines, ZIP, float32 channels "A", "B", "G", "R"
// (and the layers' "name.channel"s; the channel list sorted by name, as OpenEXR requires), the
// values bit for bit; OpenEXR reads RGB as premultiplied by A, which the film's colour is (escaped
// camera rays of a transparent film add nothing). PFM: no alpha.
void save_png(const std::string& path, const Image& image, const clpt_image_settings& settings);
void save_exr(const std::string& path, const Image& image);  // RGBA float32, linear
// An extra EXR layer (AOV): channels named name.channels[c] ("albedo.R"), data interleaved,
// channels.size() floats a pixel, rows as the image.
struct ImageLayer {
  std::string name;
  std::vector<std::string> channels;
  std::vector<float> data;
};
void save_exr(const std::string& path, const Image& image, const std::vector<ImageLayer>& layers);
void save_pfm(const std::string& path, const Image& image);  // RGB float32, little endian ("PF", scale -1)
// Straight ↔ premultiplied colour (premultiply clamps alpha to [0, 1]; unpremultiply leaves colour
// with alpha ≥ 1 as is and makes colour with alpha ≤ 0 zero).
void premultiply(Image& image);
void unpremultiply(Image& image);
// By extension (.png / .exr / .pfm, case-insensitive); other extensions → CLPT_ERROR_INVALID_ARGUMENT.
// EXR: the image as given (premultiplied film colour, alpha = coverage) when settings.transparent,
// else alpha 1 (the background is part of the colour, so the image is opaque).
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

// Whole-file I/O for the film's formats: errors name the file (CLPT_ERROR_IO); a failed write
// removes the partial file.
std::vector<unsigned char> read_file(const std::string& path);
void write_file(const std::string& path, const void* data, size_t size);

}  // namespace clpt
