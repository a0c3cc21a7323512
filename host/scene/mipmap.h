// host/scene/mipmap — an image's mip chain for the device texel buffer, and the exact sRGB curve.
//
// Levels are box-filtered from the level above with exact fractional coverage (odd sizes
// included: level l + 1 is max(1, ⌊w/2⌋) × max(1, ⌊h/2⌋) and each of its texels averages the source
// area it covers), computed in float from the float level above (no re-quantisation between
// levels), stored in the image's own format (8 or 16 bit). Colour-only images (used only as
// baseColor / emissive) are filtered in linear light: decoded from sRGB, averaged, re-encoded;
// data images and images used in both roles are filtered on their stored values.
#pragma once
#include <cstdint>
#include <vector>

#include "scene/scene.h"
#include "shared/layout.h"

namespace clpt {

// The sRGB transfer function (IEC 61966-2-1), exactly: encoded [0, 1] → linear [0, 1] and back.
double srgb_to_linear(double c);
double linear_to_srgb(double l);

// Appends the mip chain of `image` to `texels` (RGBA8: one uint a texel; RGBA16: two) and its
// levels to `levels` (offsets into `texels`). `max_levels` 1 stores level 0 only.
void append_mip_chain(const SceneImage& image, bool srgb_domain, uint32_t max_levels,
                      std::vector<uint32_t>* texels, std::vector<TextureLevel>* levels);

// Number of levels of a full chain down to 1×1.
uint32_t mip_level_count(uint32_t width, uint32_t height);

// Mean luminance (Rec. 709 weights) of the image's colour decoded from sRGB: the average emission
// of an emissive texture, for power-weighted light sampling.
double mean_srgb_luminance(const SceneImage& image);

}  // namespace clpt
