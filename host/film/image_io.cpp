// host/film/image_io.cpp — image files: PNG (stb_image_write), EXR (tinyexr), PFM (by hand). The
// encoders work in memory and this file does the file IO, so every failure names the path and the
// system's reason, and a failed write leaves no partial file behind.
#include <stb_image_write.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

#include "core/error.h"
#include "film/exr_util.h"
#include "film/film.h"

namespace clpt {
namespace {

// ---- Files ----
std::string system_reason(int err) { return std::generic_category().message(err); }

// Width × height, checked against the rgba size; writers refuse empty images (no format has them).
size_t checked_pixels_for_write(const std::string& path, const Image& image) {
  if (image.width == 0 || image.height == 0)
    fail(CLPT_ERROR_INVALID_ARGUMENT, path + ": cannot write an empty image (" +
                                          std::to_string(image.width) + " x " +
                                          std::to_string(image.height) + ")");
  if (image.width > static_cast<uint32_t>(std::numeric_limits<int>::max() / 4) ||
      image.height > static_cast<uint32_t>(std::numeric_limits<int>::max()))
    fail(CLPT_ERROR_INVALID_ARGUMENT, path + ": image too large to write");
  const size_t n = static_cast<size_t>(image.width) * image.height;
  if (image.rgba.size() != 4 * n)
    fail(CLPT_ERROR_INVALID_ARGUMENT, path + ": image has " + std::to_string(image.rgba.size()) +
                                          " floats, expected " + std::to_string(4 * n));
  return n;
}

// ---- Little/big-endian float32 ----
void put_f32_le(unsigned char* p, float v) {
  uint32_t u;
  std::memcpy(&u, &v, 4);
  p[0] = static_cast<unsigned char>(u);
  p[1] = static_cast<unsigned char>(u >> 8);
  p[2] = static_cast<unsigned char>(u >> 16);
  p[3] = static_cast<unsigned char>(u >> 24);
}

float get_f32(const unsigned char* p, bool little_endian) {
  const uint32_t b0 = p[0], b1 = p[1], b2 = p[2], b3 = p[3];
  const uint32_t u =
      little_endian ? (b0 | b1 << 8 | b2 << 16 | b3 << 24) : (b3 | b2 << 8 | b1 << 16 | b0 << 24);
  float v;
  std::memcpy(&v, &u, 4);
  return v;
}

// ---- tinyexr helpers ----
struct ExrImageOwner {
  EXRImage* image;
  ~ExrImageOwner() { FreeEXRImage(image); }
};

// One channel's sample as float (the loader asked tinyexr for float in place of half).
float exr_sample(const unsigned char* plane, int pixel_type, size_t index) {
  if (pixel_type == TINYEXR_PIXELTYPE_UINT) {
    uint32_t u;
    std::memcpy(&u, plane + 4 * index, 4);
    return static_cast<float>(u);
  }
  float v;
  std::memcpy(&v, plane + 4 * index, 4);
  return v;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// ---- PFM header tokens ----
bool is_pfm_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

std::string pfm_token(const std::vector<unsigned char>& bytes, size_t& pos) {
  while (pos < bytes.size() && is_pfm_space(bytes[pos])) ++pos;
  const size_t start = pos;
  while (pos < bytes.size() && !is_pfm_space(bytes[pos]) && pos - start < 64) ++pos;
  return std::string(bytes.begin() + static_cast<std::ptrdiff_t>(start),
                     bytes.begin() + static_cast<std::ptrdiff_t>(pos));
}

// A header token for an error message: bytes outside printable ASCII become '?'.
std::string printable(std::string s) {
  for (char& c : s)
    if (c < 0x20 || c > 0x7e) c = '?';
  return s;
}

uint32_t pfm_dimension(const std::string& path, const std::string& token, const char* what) {
  uint32_t v = 0;
  const char* const end = token.data() + token.size();
  const std::from_chars_result parsed = std::from_chars(token.data(), end, v);
  if (parsed.ec != std::errc() || parsed.ptr != end || v == 0)
    fail(CLPT_ERROR_PARSE,
         path + ": PFM " + what + " '" + printable(token) + "' is not a positive integer");
  return v;
}

}  // namespace

// ---- Files (film.h) ----
std::vector<unsigned char> read_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) fail(CLPT_ERROR_IO, path + ": cannot open: " + system_reason(errno));
  std::vector<unsigned char> bytes;
  unsigned char chunk[1 << 16];
  size_t got = 0;
  while ((got = std::fread(chunk, 1, sizeof chunk, f)) > 0)
    bytes.insert(bytes.end(), chunk, chunk + got);
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) fail(CLPT_ERROR_IO, path + ": read failed: " + system_reason(err));
  return bytes;
}

void write_file(const std::string& path, const void* data, size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr)
    fail(CLPT_ERROR_IO, path + ": cannot open for writing: " + system_reason(errno));
  bool ok = std::fwrite(data, 1, size, f) == size;
  int err = errno;
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    err = errno;
  }
  if (!ok) {
    std::remove(path.c_str());
    fail(CLPT_ERROR_IO, path + ": write failed: " + system_reason(err));
  }
}

std::string take_exr_error(const char* err, int code) {
  std::string msg = err ? err : "tinyexr error " + std::to_string(code);
  if (err) FreeEXRErrorMessage(err);
  while (!msg.empty() && std::isspace(static_cast<unsigned char>(msg.back()))) msg.pop_back();
  return msg;
}

void save_exr_file(const std::string& path, const EXRImage& exr, const EXRHeader& header) {
  unsigned char* memory = nullptr;
  const char* err = nullptr;
  const size_t size = SaveEXRImageToMemory(&exr, &header, &memory, &err);
  if (size == 0 || memory == nullptr) {
    std::free(memory);
    fail(CLPT_ERROR_IO, path + ": EXR encoding failed: " + take_exr_error(err, 0));
  }
  try {
    write_file(path, memory, size);
  } catch (...) {
    std::free(memory);
    throw;
  }
  std::free(memory);
}


// ---- Writers ----

void save_png(const std::string& path, const Image& image, const clpt_image_settings& settings) {
  const size_t n = checked_pixels_for_write(path, image);
  std::vector<uint8_t> rgba8(4 * n);
  tonemap_rgba8(image, settings, rgba8.data());
  std::vector<unsigned char> png;
  auto append = [](void* context, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(context);
    const auto* bytes = static_cast<const unsigned char*>(data);
    out->insert(out->end(), bytes, bytes + size);
  };
  const int w = static_cast<int>(image.width), h = static_cast<int>(image.height);
  if (stbi_write_png_to_func(append, &png, w, h, 4, rgba8.data(), 4 * w) == 0 || png.empty())
    fail(CLPT_ERROR_IO, path + ": PNG encoding failed");
  write_file(path, png.data(), png.size());
}

void save_exr(const std::string& path, const Image& image) { save_exr(path, image, {}); }

void save_exr(const std::string& path, const Image& image, const std::vector<ImageLayer>& layers) {
  const size_t n = checked_pixels_for_write(path, image);
  // Every channel: its name, the floats it comes from and their stride. OpenEXR requires the
  // channel list sorted by name ("A" < "B" < "G" < "R" < "albedo.B" < …, byte order).
  struct Source {
    std::string name;
    const float* data;
    size_t stride;
  };
  std::vector<Source> sources = {{"A", image.rgba.data() + 3, 4},
                                 {"B", image.rgba.data() + 2, 4},
                                 {"G", image.rgba.data() + 1, 4},
                                 {"R", image.rgba.data() + 0, 4}};
  for (const ImageLayer& layer : layers) {
    const size_t k = layer.channels.size();
    if (layer.name.empty() || k == 0 || layer.data.size() != k * n)
      fail(CLPT_ERROR_INVALID_ARGUMENT, path + ": EXR layer '" + layer.name + "' has " +
                                            std::to_string(layer.data.size()) + " floats for " +
                                            std::to_string(k) + " channels of " +
                                            std::to_string(n) + " pixels");
    for (size_t c = 0; c < k; ++c)
      sources.push_back({layer.name + "." + layer.channels[c], layer.data.data() + c, k});
  }
  std::sort(sources.begin(), sources.end(),
            [](const Source& x, const Source& y) { return x.name < y.name; });
  const size_t count = sources.size();
  for (const Source& src : sources)
    if (src.name.size() >= 255)
      fail(CLPT_ERROR_INVALID_ARGUMENT, path + ": EXR channel name '" + src.name + "' too long");
  for (size_t c = 1; c < count; ++c)
    if (sources[c].name == sources[c - 1].name)
      fail(CLPT_ERROR_INVALID_ARGUMENT, path + ": EXR channel '" + sources[c].name + "' twice");
  std::vector<float> planes(count * n);
  std::vector<unsigned char*> plane_ptrs(count);
  std::vector<EXRChannelInfo> channels(count);
  std::vector<int> pixel_types(count, TINYEXR_PIXELTYPE_FLOAT), requested_types(count, TINYEXR_PIXELTYPE_FLOAT);
  for (size_t c = 0; c < count; ++c) {
    float* plane = planes.data() + c * n;
    for (size_t i = 0; i < n; ++i) plane[i] = sources[c].data[sources[c].stride * i];
    plane_ptrs[c] = reinterpret_cast<unsigned char*>(plane);
    std::memset(&channels[c], 0, sizeof channels[c]);
    std::memcpy(channels[c].name, sources[c].name.c_str(), sources[c].name.size() + 1);
    channels[c].pixel_type = TINYEXR_PIXELTYPE_FLOAT;
    channels[c].x_sampling = channels[c].y_sampling = 1;
  }

  // The header points at the arrays above, so it is not given to FreeEXRHeader.
  EXRHeader header;
  InitEXRHeader(&header);
  header.num_channels = static_cast<int>(count);
  header.channels = channels.data();
  header.pixel_types = pixel_types.data();
  header.requested_pixel_types = requested_types.data();
  header.compression_type = TINYEXR_COMPRESSIONTYPE_ZIP;  // lossless
  EXRImage exr;
  InitEXRImage(&exr);
  exr.num_channels = static_cast<int>(count);
  exr.images = plane_ptrs.data();
  exr.width = static_cast<int>(image.width);
  exr.height = static_cast<int>(image.height);

  save_exr_file(path, exr, header);
}

void save_pfm(const std::string& path, const Image& image) {
  const size_t n = checked_pixels_for_write(path, image);
  const std::string head =
      "PF\n" + std::to_string(image.width) + " " + std::to_string(image.height) + "\n-1.0\n";
  std::vector<unsigned char> bytes(head.size() + 12 * n);
  std::memcpy(bytes.data(), head.data(), head.size());
  unsigned char* p = bytes.data() + head.size();
  for (uint32_t y = image.height; y-- > 0;) {  // PFM stores the bottom row first
    const float* row = image.rgba.data() + 4 * static_cast<size_t>(y) * image.width;
    for (uint32_t x = 0; x < image.width; ++x, p += 12) {
      put_f32_le(p, row[4 * x + 0]);
      put_f32_le(p + 4, row[4 * x + 1]);
      put_f32_le(p + 8, row[4 * x + 2]);
    }
  }
  write_file(path, bytes.data(), bytes.size());
}

void save_image(const std::string& path, const Image& image, const clpt_image_settings& settings) {
  const size_t slash = path.find_last_of("/\\");
  const size_t dot = path.find_last_of('.');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
  const std::string ext = has_ext ? lower(path.substr(dot)) : std::string();
  if (ext == ".png") return save_png(path, image, settings);
  if (ext == ".exr") {
    if (settings.transparent) return save_exr(path, image);
    Image opaque = image;  // the background is in the colour: alpha 1 (OpenEXR: premultiplied)
    for (size_t i = 3; i < opaque.rgba.size(); i += 4) opaque.rgba[i] = 1.0f;
    return save_exr(path, opaque);
  }
  if (ext == ".pfm") return save_pfm(path, image);
  fail(CLPT_ERROR_INVALID_ARGUMENT,
       path + ": " +
           (has_ext ? "unknown image extension '" + path.substr(dot) + "'" : "no file extension") +
           " (expected .png, .exr or .pfm)");
}

// ---- Readers ----

Image load_exr(const std::string& path) {
  const std::vector<unsigned char> bytes = read_file(path);
  EXRVersion version;
  int ret = ParseEXRVersionFromMemory(&version, bytes.data(), bytes.size());
  if (ret != TINYEXR_SUCCESS) fail(CLPT_ERROR_PARSE, path + ": not an OpenEXR file");
  if (version.multipart || version.non_image)
    fail(CLPT_ERROR_UNSUPPORTED, path + ": multi-part and deep EXR files are not supported");

  ExrHeaderOwner owner;
  EXRHeader& header = owner.header;
  const char* err = nullptr;
  ret = ParseEXRHeaderFromMemory(&header, &version, bytes.data(), bytes.size(), &err);
  if (ret != TINYEXR_SUCCESS)
    fail(CLPT_ERROR_PARSE, path + ": bad EXR header: " + take_exr_error(err, ret));

  // ---- Pick channels by exact name ----
  int idx_r = -1, idx_g = -1, idx_b = -1, idx_y = -1, idx_a = -1;
  std::string names;
  for (int c = 0; c < header.num_channels; ++c) {
    const std::string name = header.channels[c].name;
    names += (c ? ", " : "") + name;
    if (name == "R") idx_r = c;
    if (name == "G") idx_g = c;
    if (name == "B") idx_b = c;
    if (name == "Y") idx_y = c;
    if (name == "A") idx_a = c;
    if (header.channels[c].x_sampling != 1 || header.channels[c].y_sampling != 1)
      fail(CLPT_ERROR_UNSUPPORTED, path + ": subsampled EXR channel '" + name + "'");
    if (header.pixel_types[c] == TINYEXR_PIXELTYPE_HALF)
      header.requested_pixel_types[c] = TINYEXR_PIXELTYPE_FLOAT;
  }
  const bool rgb = idx_r >= 0 && idx_g >= 0 && idx_b >= 0;
  if (!rgb && idx_y < 0)
    fail(CLPT_ERROR_PARSE, path + ": no R, G, B (or Y) channels (channels: " + names + ")");
  const int src[4] = {rgb ? idx_r : idx_y, rgb ? idx_g : idx_y, rgb ? idx_b : idx_y, idx_a};

  // ---- Decode ----
  EXRImage exr;
  InitEXRImage(&exr);
  ret = LoadEXRImageFromMemory(&exr, &header, bytes.data(), bytes.size(), &err);
  if (ret != TINYEXR_SUCCESS) fail(CLPT_ERROR_PARSE, path + ": " + take_exr_error(err, ret));
  ExrImageOwner image_owner{&exr};
  if (exr.width <= 0 || exr.height <= 0) fail(CLPT_ERROR_PARSE, path + ": empty EXR data window");

  Image image;
  image.width = static_cast<uint32_t>(exr.width);
  image.height = static_cast<uint32_t>(exr.height);
  const size_t width = image.width;
  image.rgba.assign(4 * width * image.height, 1.0f);  // alpha 1 where there is no A
  // Copies a block of samples (a scanline image, or one tile) into the image at (x0, y0).
  auto copy_block = [&](unsigned char* const* planes, size_t stride, size_t x0, size_t y0,
                        size_t bw, size_t bh) {
    for (size_t c = 0; c < 4; ++c) {
      if (src[c] < 0) continue;
      const unsigned char* plane = planes[src[c]];
      const int type = header.requested_pixel_types[src[c]];
      for (size_t y = 0; y < bh; ++y)
        for (size_t x = 0; x < bw; ++x)
          image.rgba[4 * ((y0 + y) * width + x0 + x) + c] = exr_sample(plane, type, y * stride + x);
    }
  };
  if (header.tiled) {
    if (exr.tiles == nullptr || header.tile_size_x <= 0 || header.tile_size_y <= 0)
      fail(CLPT_ERROR_PARSE, path + ": tiled EXR without tiles");
    const size_t tw = static_cast<size_t>(header.tile_size_x),
                 th = static_cast<size_t>(header.tile_size_y);
    for (int t = 0; t < exr.num_tiles; ++t) {
      const EXRTile& tile = exr.tiles[t];
      const size_t x0 = static_cast<size_t>(tile.offset_x) * tw,
                   y0 = static_cast<size_t>(tile.offset_y) * th;
      if (tile.offset_x < 0 || tile.offset_y < 0 || tile.width < 0 || tile.height < 0 ||
          static_cast<size_t>(tile.width) > tw || static_cast<size_t>(tile.height) > th ||
          x0 + static_cast<size_t>(tile.width) > width ||
          y0 + static_cast<size_t>(tile.height) > image.height)
        fail(CLPT_ERROR_PARSE, path + ": EXR tile outside the data window");
      copy_block(tile.images, tw, x0, y0, static_cast<size_t>(tile.width),
                 static_cast<size_t>(tile.height));
    }
  } else {
    if (exr.images == nullptr) fail(CLPT_ERROR_PARSE, path + ": EXR without scanlines");
    copy_block(exr.images, width, 0, 0, width, image.height);
  }
  return image;
}

Image load_pfm(const std::string& path) {
  const std::vector<unsigned char> bytes = read_file(path);
  size_t pos = 0;
  const std::string magic = pfm_token(bytes, pos);
  if (magic != "PF" && magic != "Pf")
    fail(CLPT_ERROR_PARSE, path + ": not a PFM file (expected 'PF' or 'Pf')");
  const size_t channels = magic == "PF" ? 3 : 1;
  const uint32_t width = pfm_dimension(path, pfm_token(bytes, pos), "width");
  const uint32_t height = pfm_dimension(path, pfm_token(bytes, pos), "height");
  const std::string scale_token = pfm_token(bytes, pos);
  double scale = 0.0;  // from_chars: independent of the C locale's decimal point, unlike strtod
  const char* const token_end = scale_token.data() + scale_token.size();
  const char* const token_begin =
      scale_token.data() + (scale_token.size() > 1 && scale_token[0] == '+');
  const std::from_chars_result parsed = std::from_chars(token_begin, token_end, scale);
  if (parsed.ec != std::errc() || parsed.ptr != token_end || !std::isfinite(scale) || scale == 0.0)
    fail(CLPT_ERROR_PARSE,
         path + ": PFM scale '" + printable(scale_token) + "' is not a non-zero number");
  const bool little_endian = scale < 0.0;
  // Exactly one whitespace byte ends the header; a CR LF pair is taken as one when the data that
  // follows it is exactly the expected size.
  if (pos >= bytes.size() || !is_pfm_space(bytes[pos]))
    fail(CLPT_ERROR_PARSE, path + ": PFM header not followed by data");
  ++pos;
  const uint64_t n = static_cast<uint64_t>(width) * height;
  const uint64_t available = bytes.size() - pos;
  if (n > available / (4 * channels))
    fail(CLPT_ERROR_PARSE, path + ": PFM data truncated (" + std::to_string(available) +
                               " bytes for " + std::to_string(width) + " x " +
                               std::to_string(height) + " pixels)");
  if (bytes[pos - 1] == '\r' && bytes[pos] == '\n' && available - 1 == n * 4 * channels) ++pos;
  Image image;
  image.width = width;
  image.height = height;
  image.rgba.resize(4 * static_cast<size_t>(n));
  const unsigned char* p = bytes.data() + pos;
  for (uint32_t file_row = 0; file_row < height; ++file_row) {  // bottom row first
    float* row = image.rgba.data() + 4 * static_cast<size_t>(height - 1 - file_row) * width;
    for (uint32_t x = 0; x < width; ++x, p += 4 * channels) {
      for (size_t c = 0; c < 3; ++c)
        row[4 * x + c] = get_f32(p + 4 * (channels == 3 ? c : 0), little_endian);
      row[4 * x + 3] = 1.0f;
    }
  }
  return image;
}

}  // namespace clpt
