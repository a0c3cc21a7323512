// host/film — partial renders: the film (sums and counts) of some sample indices of an image, in a
// file that carries what the image is, so that parts rendered anywhere merge into the image of
// all their samples (clpt render --partial, clpt merge; README "Render farms and several devices").
//
// File: OpenEXR, one part, scanlines, ZIP (lossless). Channels A, B, G, R: float32 sums (radiance
// RGB, alpha = coverage) — sums, not means; "count": uint32 samples a pixel. Header attributes
// (type string, so exrheader shows them): clptVersion, clptScene (the scene as the user named it),
// clptSceneHash (of the packed scene), clptSettingsHash (Renderer::settings_hash), clptSeed,
// clptMaxDepth, clptFlags, clptSamples (the indices held: half-open ranges "0-64,128-192"),
// clptSamplesPerLaunch (0 = adaptive), clptDevice (informational).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace clpt {

struct SampleRange {
  uint32_t begin = 0, end = 0;  // indices [begin, end)
};

struct PartialFilm {
  uint32_t width = 0, height = 0;
  std::vector<float> sums;       // 4 floats a pixel, row 0 at the top
  std::vector<uint32_t> counts;  // samples a pixel
  std::vector<SampleRange> samples;  // sorted, disjoint, not touching
  uint32_t seed = 0, max_depth = 0, flags = 0;
  uint32_t samples_per_launch = 0;
  std::string version, scene, scene_hash, settings_hash, device;
};

// Writes `film`. Throws CLPT_ERROR_INVALID_ARGUMENT for an inconsistent film (sizes, ranges),
// CLPT_ERROR_IO naming the path when it cannot be written.
void save_partial(const std::string& path, const PartialFilm& film);

// Reads a file save_partial wrote. Throws clpt::Error naming the path and what is wrong:
// CLPT_ERROR_IO (cannot read), CLPT_ERROR_PARSE (not EXR, no or bad clpt attribute, missing
// channel, half-float sums, counts that disagree with clptSamples, non-finite sums).
PartialFilm load_partial(const std::string& path);

// Adds parts (names[i] names parts[i] in messages). Checks they are one image: same size, seed,
// depth, flags, scene hash and settings hash, else CLPT_ERROR_INVALID_ARGUMENT naming both files
// and the field; sample ranges must be disjoint, else CLPT_ERROR_INVALID_ARGUMENT naming the two
// files and the indices. Gaps between the ranges (indices in no part) are allowed: one warning each.
// The sums are added in the order of the parts' first sample index, starting from zero:
// ((0 + P1) + P2) + …, so the result is bit-identical to a film that had those per-part sums added
// in that order (see README for when that equals a one-device render).
PartialFilm merge_partials(const std::vector<PartialFilm>& parts, const std::vector<std::string>& names,
                           std::vector<std::string>* warnings);

// "0-64,128-192" ↔ ranges; parse throws CLPT_ERROR_PARSE ("what" names the source in the message).
std::string format_ranges(const std::vector<SampleRange>& ranges);
std::vector<SampleRange> parse_ranges(const std::string& text, const std::string& what);
uint64_t range_samples(const std::vector<SampleRange>& ranges);

}  // namespace clpt
