// host/film/partial.cpp — partial-render files (partial.h): an EXR of sums and counts with the
// image's identity in string attributes, and the checked merge of several.
#include "film/partial.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <system_error>

#include "core/error.h"
#include "film/exr_util.h"
#include "film/film.h"

namespace clpt {
namespace {

uint32_t parse_u32(const std::string& text, const std::string& what) {
  uint32_t v = 0;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (text.empty() || r.ec != std::errc() || r.ptr != end)
    fail(CLPT_ERROR_PARSE, what + " '" + text + "' is not an integer 0…4294967295");
  return v;
}

}  // namespace

// ---- Sample ranges ----

std::string format_ranges(const std::vector<SampleRange>& ranges) {
  std::string s;
  for (const SampleRange& r : ranges)
    s += (s.empty() ? "" : ",") + std::to_string(r.begin) + "-" + std::to_string(r.end);
  return s;
}

std::vector<SampleRange> parse_ranges(const std::string& text, const std::string& what) {
  std::vector<SampleRange> out;
  if (text.empty()) return out;
  size_t b = 0;
  while (b <= text.size()) {
    const size_t e = std::min(text.find(',', b), text.size());
    const std::string item = text.substr(b, e - b);
    const size_t dash = item.find('-');
    if (dash == std::string::npos) fail(CLPT_ERROR_PARSE, what + ": range '" + item + "' is not BEGIN-END");
    SampleRange r{parse_u32(item.substr(0, dash), what + ": range start"),
                  parse_u32(item.substr(dash + 1), what + ": range end")};
    if (r.end <= r.begin) fail(CLPT_ERROR_PARSE, what + ": range '" + item + "' is empty or reversed");
    if (!out.empty() && r.begin <= out.back().end)
      fail(CLPT_ERROR_PARSE, what + ": ranges '" + text + "' are not sorted and disjoint");
    out.push_back(r);
    b = e + 1;
  }
  return out;
}

uint64_t range_samples(const std::vector<SampleRange>& ranges) {
  uint64_t n = 0;
  for (const SampleRange& r : ranges) n += r.end - r.begin;
  return n;
}

// ---- Writing ----

void save_partial(const std::string& path, const PartialFilm& film) {
  const size_t n = size_t(film.width) * film.height;
  if (film.width == 0 || film.height == 0 || film.width > 32768 || film.height > 32768 ||
      film.sums.size() != 4 * n || film.counts.size() != n)
    fail(CLPT_ERROR_INVALID_ARGUMENT, path + ": partial film of " + std::to_string(film.width) + "x" +
                                          std::to_string(film.height) + " with " +
                                          std::to_string(film.sums.size()) + " sums and " +
                                          std::to_string(film.counts.size()) + " counts");
  parse_ranges(format_ranges(film.samples), path + ": sample ranges");  // sorted and disjoint
  // ---- Channels, sorted by name as OpenEXR requires: A B G R count ----
  const char* names[5] = {"A", "B", "G", "R", "count"};
  const int rgba_index[4] = {3, 2, 1, 0};
  std::vector<float> planes(4 * n);
  std::vector<uint32_t> count_plane(film.counts);
  std::vector<unsigned char*> ptrs(5);
  for (int c = 0; c < 4; ++c) {
    float* plane = planes.data() + c * n;
    for (size_t i = 0; i < n; ++i) plane[i] = film.sums[4 * i + rgba_index[c]];
    ptrs[c] = reinterpret_cast<unsigned char*>(plane);
  }
  ptrs[4] = reinterpret_cast<unsigned char*>(count_plane.data());
  std::vector<EXRChannelInfo> channels(5);
  std::vector<int> types(5, TINYEXR_PIXELTYPE_FLOAT);
  types[4] = TINYEXR_PIXELTYPE_UINT;
  for (int c = 0; c < 5; ++c) {
    std::memset(&channels[c], 0, sizeof channels[c]);
    std::snprintf(channels[c].name, sizeof channels[c].name, "%s", names[c]);
    channels[c].pixel_type = types[c];
    channels[c].x_sampling = channels[c].y_sampling = 1;
  }
  // ---- Attributes ----
  const std::vector<std::pair<std::string, std::string>> attrs = {
      {"clptVersion", film.version},
      {"clptScene", film.scene},
      {"clptSceneHash", film.scene_hash},
      {"clptSettingsHash", film.settings_hash},
      {"clptSeed", std::to_string(film.seed)},
      {"clptMaxDepth", std::to_string(film.max_depth)},
      {"clptFlags", std::to_string(film.flags)},
      {"clptSamples", format_ranges(film.samples)},
      {"clptSamplesPerLaunch", std::to_string(film.samples_per_launch)},
      {"clptDevice", film.device}};
  std::vector<EXRAttribute> custom(attrs.size());
  for (size_t a = 0; a < attrs.size(); ++a) {
    std::memset(&custom[a], 0, sizeof custom[a]);
    std::snprintf(custom[a].name, sizeof custom[a].name, "%s", attrs[a].first.c_str());
    std::snprintf(custom[a].type, sizeof custom[a].type, "string");
    // A string attribute is its bytes without a terminator; tinyexr only reads value.
    custom[a].value = reinterpret_cast<unsigned char*>(const_cast<char*>(attrs[a].second.data()));
    custom[a].size = static_cast<int>(attrs[a].second.size());
  }
  EXRHeader header;  // points at the arrays above: not given to FreeEXRHeader
  InitEXRHeader(&header);
  header.num_channels = 5;
  header.channels = channels.data();
  header.pixel_types = types.data();
  header.requested_pixel_types = types.data();
  header.compression_type = TINYEXR_COMPRESSIONTYPE_ZIP;
  header.num_custom_attributes = static_cast<int>(custom.size());
  header.custom_attributes = custom.data();
  EXRImage exr;
  InitEXRImage(&exr);
  exr.num_channels = 5;
  exr.images = ptrs.data();
  exr.width = static_cast<int>(film.width);
  exr.height = static_cast<int>(film.height);
  save_exr_file(path, exr, header);
}

// ---- Reading ----

PartialFilm load_partial(const std::string& path) {
  const std::vector<unsigned char> bytes = read_file(path);
  EXRVersion version;
  if (ParseEXRVersionFromMemory(&version, bytes.data(), bytes.size()) != TINYEXR_SUCCESS)
    fail(CLPT_ERROR_PARSE, path + ": not an OpenEXR file (a partial render is one)");
  if (version.multipart || version.non_image || version.tiled)
    fail(CLPT_ERROR_PARSE, path + ": multi-part, deep or tiled EXR: not a clpt partial render");
  ExrHeaderOwner owner;
  EXRHeader& header = owner.header;
  const char* err = nullptr;
  int ret = ParseEXRHeaderFromMemory(&header, &version, bytes.data(), bytes.size(), &err);
  if (ret != TINYEXR_SUCCESS) fail(CLPT_ERROR_PARSE, path + ": bad EXR header: " + take_exr_error(err, ret));

  // ---- Attributes ----
  std::map<std::string, std::string> attrs;
  for (int a = 0; a < header.num_custom_attributes; ++a) {
    const EXRAttribute& at = header.custom_attributes[a];
    if (std::strcmp(at.type, "string") == 0 && at.value && at.size >= 0)
      attrs[at.name] = std::string(reinterpret_cast<const char*>(at.value), size_t(at.size));
  }
  auto attr = [&](const char* name) -> const std::string& {
    auto it = attrs.find(name);
    if (it == attrs.end())
      fail(CLPT_ERROR_PARSE, path + ": no '" + name + "' attribute: not a clpt partial render "
                                                      "(clpt render --partial writes them)");
    return it->second;
  };
  PartialFilm film;
  film.version = attr("clptVersion");
  film.scene = attr("clptScene");
  film.scene_hash = attr("clptSceneHash");
  film.settings_hash = attr("clptSettingsHash");
  film.seed = parse_u32(attr("clptSeed"), path + ": clptSeed");
  film.max_depth = parse_u32(attr("clptMaxDepth"), path + ": clptMaxDepth");
  film.flags = parse_u32(attr("clptFlags"), path + ": clptFlags");
  film.samples = parse_ranges(attr("clptSamples"), path + ": clptSamples");
  film.samples_per_launch = parse_u32(attr("clptSamplesPerLaunch"), path + ": clptSamplesPerLaunch");
  film.device = attr("clptDevice");

  // ---- Channels: float R G B A, uint count ----
  int idx[5] = {-1, -1, -1, -1, -1};  // R G B A count
  const char* want[5] = {"R", "G", "B", "A", "count"};
  for (int c = 0; c < header.num_channels; ++c)
    for (int k = 0; k < 5; ++k)
      if (std::strcmp(header.channels[c].name, want[k]) == 0) idx[k] = c;
  for (int k = 0; k < 5; ++k) {
    if (idx[k] < 0) fail(CLPT_ERROR_PARSE, path + ": no '" + want[k] + "' channel");
    const int type = header.pixel_types[idx[k]];
    const int need = k == 4 ? TINYEXR_PIXELTYPE_UINT : TINYEXR_PIXELTYPE_FLOAT;
    if (type != need)
      fail(CLPT_ERROR_PARSE, path + ": channel '" + want[k] + "' is not " +
                                 (k == 4 ? "uint32" : "float32") + " (sums are never stored as half)");
    if (header.channels[idx[k]].x_sampling != 1 || header.channels[idx[k]].y_sampling != 1)
      fail(CLPT_ERROR_PARSE, path + ": channel '" + want[k] + "' is subsampled");
  }
  EXRImage exr;
  InitEXRImage(&exr);
  ret = LoadEXRImageFromMemory(&exr, &header, bytes.data(), bytes.size(), &err);
  if (ret != TINYEXR_SUCCESS) fail(CLPT_ERROR_PARSE, path + ": " + take_exr_error(err, ret));
  struct ImageOwner {
    EXRImage* image;
    ~ImageOwner() { FreeEXRImage(image); }
  } image_owner{&exr};
  if (exr.width <= 0 || exr.height <= 0 || exr.width > 32768 || exr.height > 32768 || !exr.images)
    fail(CLPT_ERROR_PARSE, path + ": data window of " + std::to_string(exr.width) + "x" +
                               std::to_string(exr.height) + " pixels");
  film.width = uint32_t(exr.width);
  film.height = uint32_t(exr.height);
  const size_t n = size_t(film.width) * film.height;
  film.sums.resize(4 * n);
  film.counts.resize(n);
  for (int k = 0; k < 4; ++k) {
    const unsigned char* plane = exr.images[idx[k]];
    for (size_t i = 0; i < n; ++i) std::memcpy(&film.sums[4 * i + k], plane + 4 * i, 4);
  }
  std::memcpy(film.counts.data(), exr.images[idx[4]], 4 * n);
  const uint64_t expect = range_samples(film.samples);
  for (size_t i = 0; i < n; ++i) {
    if (film.counts[i] != expect)
      fail(CLPT_ERROR_PARSE, path + ": pixel (" + std::to_string(i % film.width) + ", " +
                                 std::to_string(i / film.width) + ") has " + std::to_string(film.counts[i]) +
                                 " samples, clptSamples '" + format_ranges(film.samples) + "' says " +
                                 std::to_string(expect));
    for (int k = 0; k < 4; ++k)
      if (!std::isfinite(film.sums[4 * i + k]))
        fail(CLPT_ERROR_PARSE, path + ": pixel (" + std::to_string(i % film.width) + ", " +
                                   std::to_string(i / film.width) + ") has a non-finite sum");
  }
  return film;
}

// ---- Merging ----

PartialFilm merge_partials(const std::vector<PartialFilm>& parts, const std::vector<std::string>& names,
                           std::vector<std::string>* warnings) {
  if (parts.empty()) fail(CLPT_ERROR_INVALID_ARGUMENT, "no partial renders to merge");
  auto name = [&](size_t i) { return i < names.size() ? names[i] : "part " + std::to_string(i + 1); };
  // ---- One image? ----
  const PartialFilm& a = parts[0];
  for (size_t i = 1; i < parts.size(); ++i) {
    const PartialFilm& b = parts[i];
    auto differ = [&](const std::string& field, const std::string& va, const std::string& vb) {
      if (va != vb)
        fail(CLPT_ERROR_INVALID_ARGUMENT, name(i) + ": " + field + " " + vb + " differs from " +
                                              name(0) + "'s " + va + ": not parts of one image");
    };
    differ("size", std::to_string(a.width) + "x" + std::to_string(a.height),
           std::to_string(b.width) + "x" + std::to_string(b.height));
    differ("seed", std::to_string(a.seed), std::to_string(b.seed));
    differ("max depth", std::to_string(a.max_depth), std::to_string(b.max_depth));
    differ("flags", std::to_string(a.flags), std::to_string(b.flags));
    differ("scene hash (clptSceneHash: another scene or another version of it)", a.scene_hash, b.scene_hash);
    differ("settings hash (clptSettingsHash: camera, lights, background or environment differ)",
           a.settings_hash, b.settings_hash);
    if (warnings && a.scene != b.scene)
      warnings->push_back(name(i) + ": scene '" + b.scene + "' is named differently from " + name(0) +
                          "'s '" + a.scene + "' (same content)");
  }
  // ---- Disjoint sample ranges; the order of addition ----
  struct Item {
    SampleRange r;
    size_t part;
  };
  std::vector<Item> items;
  for (size_t i = 0; i < parts.size(); ++i)
    for (const SampleRange& r : parts[i].samples) items.push_back({r, i});
  std::sort(items.begin(), items.end(), [](const Item& x, const Item& y) { return x.r.begin < y.r.begin; });
  PartialFilm out = a;
  out.samples.clear();
  for (size_t k = 0; k < items.size(); ++k) {
    if (k > 0 && items[k].r.begin < items[k - 1].r.end) {
      const Item& p = items[k - 1];
      const Item& q = items[k];
      fail(CLPT_ERROR_INVALID_ARGUMENT,
           name(p.part) + " (samples " + format_ranges({p.r}) + ") and " + name(q.part) + " (samples " +
               format_ranges({q.r}) + ") overlap at samples " + std::to_string(q.r.begin) + "-" +
               std::to_string(std::min(p.r.end, q.r.end)) + ": those would count twice");
    }
    if (!out.samples.empty() && out.samples.back().end == items[k].r.begin) {
      out.samples.back().end = items[k].r.end;
    } else {
      if (warnings && !out.samples.empty())
        warnings->push_back("samples " + std::to_string(out.samples.back().end) + "-" +
                            std::to_string(items[k].r.begin) + " are in no part (a gap: the image is "
                            "still unbiased, with fewer samples)");
      out.samples.push_back(items[k].r);
    }
  }
  if (range_samples(out.samples) > UINT32_MAX)
    fail(CLPT_ERROR_INVALID_ARGUMENT, "the parts hold more than 2^32 - 1 samples a pixel");
  // Parts in order of their first sample; ties cannot happen (disjoint, non-empty ranges), and a
  // part without samples adds zeros.
  std::vector<size_t> order(parts.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto first = [&](size_t i) { return parts[i].samples.empty() ? UINT32_MAX : parts[i].samples[0].begin; };
  std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return first(x) < first(y); });
  std::fill(out.sums.begin(), out.sums.end(), 0.0f);
  std::fill(out.counts.begin(), out.counts.end(), 0u);
  for (size_t i : order) {
    const PartialFilm& p = parts[i];
    if (p.sums.size() != out.sums.size() || p.counts.size() != out.counts.size())
      fail(CLPT_ERROR_INVALID_ARGUMENT, name(i) + ": film arrays do not match its size");
    for (size_t k = 0; k < out.sums.size(); ++k) out.sums[k] += p.sums[k];
    for (size_t k = 0; k < out.counts.size(); ++k) out.counts[k] += p.counts[k];
  }
  std::string devices;
  for (size_t i : order)
    if (devices.find(parts[i].device) == std::string::npos)
      devices += (devices.empty() ? "" : "; ") + parts[i].device;
  out.device = devices;
  for (size_t i = 1; i < parts.size(); ++i)
    if (parts[i].samples_per_launch != a.samples_per_launch) out.samples_per_launch = 0;
  return out;
}

}  // namespace clpt
