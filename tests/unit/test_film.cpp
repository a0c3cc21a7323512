// Tests of host/film: the sRGB curve, tonemap curves, 8-bit quantization, the film mean, and PNG /
// EXR / PFM files written, read back by an independent decoder (stb_image, tinyexr's own loader,
// raw bytes) and by our readers, plus the shared reference EXRs.
#include <gtest/gtest.h>

#if __has_include(<stb_image.h>)
#include <stb_image.h>
#else
#include <stb/stb_image.h>
#endif
#include <tinyexr.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "film/film.h"

namespace {

namespace fs = std::filesystem;
using clpt::Image;

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string output_path(const std::string& name) {
  const fs::path dir = fs::path(CLPT_TEST_OUTPUT_DIR) / "film";
  fs::create_directories(dir);
  return (dir / name).string();
}

std::vector<unsigned char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in),
                                    std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

clpt_image_settings settings_of(float ev, clpt_tonemap curve, int transparent) {
  clpt_image_settings s;
  s.exposure_ev = ev;
  s.tonemap = curve;
  s.transparent = transparent;
  return s;
}

// A w × h image of arbitrary floats in [lo, hi) in every channel, alpha included.
Image random_image(uint32_t w, uint32_t h, uint32_t seed, float lo = -0.5f, float hi = 20.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(lo, hi);
  Image img;
  img.width = w;
  img.height = h;
  img.rgba.resize(4 * static_cast<size_t>(w) * h);
  for (float& v : img.rgba) v = dist(rng);
  return img;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

float float_from_bits(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Runs f, expects a clpt::Error with that status; returns its message.
template <class F>
std::string expect_error(clpt_status status, F&& f) {
  try {
    f();
  } catch (const clpt::Error& e) {
    EXPECT_EQ(e.status(), status) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no clpt::Error thrown";
  return {};
}

// The definition of an 8-bit colour code, from the public functions.
uint8_t code8(float linear, float ev, clpt_tonemap curve) {
  return static_cast<uint8_t>(std::lround(
      255.0 * static_cast<double>(clpt::srgb_encode(clpt::tonemap_value(linear, ev, curve)))));
}

// ---- sRGB ----

TEST(FilmSrgb, KnownPoints) {
  EXPECT_EQ(clpt::srgb_encode(0.0f), 0.0f);
  EXPECT_EQ(clpt::srgb_encode(1.0f), 1.0f);
  EXPECT_EQ(clpt::srgb_decode(0.0f), 0.0f);
  EXPECT_EQ(clpt::srgb_decode(1.0f), 1.0f);
  EXPECT_NEAR(clpt::srgb_encode(0.5f), 0.735357f, 1e-6f);
  EXPECT_NEAR(clpt::srgb_decode(0.735357f), 0.5f, 1e-6f);
  EXPECT_NEAR(clpt::srgb_encode(0.18f), 0.461356f, 1e-6f);
  // The linear segment.
  EXPECT_FLOAT_EQ(clpt::srgb_encode(0.001f), 0.01292f);
  EXPECT_FLOAT_EQ(clpt::srgb_decode(0.02f), 0.02f / 12.92f);
  // Outside [0,1] and NaN: clamped.
  EXPECT_EQ(clpt::srgb_encode(-1.0f), 0.0f);
  EXPECT_EQ(clpt::srgb_encode(2.0f), 1.0f);
  EXPECT_EQ(clpt::srgb_encode(kNaN), 0.0f);
  EXPECT_EQ(clpt::srgb_decode(kNaN), 0.0f);
}

TEST(FilmSrgb, ContinuousAtTheKnee) {
  const float knee = 0.0031308f;
  const float below = std::nextafter(knee, 0.0f), above = std::nextafter(knee, 1.0f);
  EXPECT_NEAR(clpt::srgb_encode(knee), 0.04045f, 1e-6f);
  // The standard's rounded constants leave a step of about -2.9e-8 at the knee (12.92 · 0.0031308 =
  // 0.040449936, the power segment gives 0.040449907 there): continuous to 1e-7, not monotone.
  EXPECT_NEAR(clpt::srgb_encode(below), clpt::srgb_encode(above), 1e-7f);
  const float eknee = 0.04045f;
  EXPECT_NEAR(clpt::srgb_decode(std::nextafter(eknee, 0.0f)),
              clpt::srgb_decode(std::nextafter(eknee, 1.0f)), 1e-7f);
}

TEST(FilmSrgb, RoundTripAndMonotone) {
  float previous = -1.0f;
  for (int i = 0; i <= 100000; ++i) {
    const float x = static_cast<float>(i) / 100000.0f;
    const float e = clpt::srgb_encode(x);
    EXPECT_NEAR(clpt::srgb_decode(e), x, 1e-6f) << x;
    EXPECT_NEAR(clpt::srgb_encode(clpt::srgb_decode(x)), x, 1e-6f) << x;
    ASSERT_GE(e, previous) << x;
    previous = e;
  }
}

// ---- Tonemap curves ----

TEST(FilmTonemap, Curves) {
  using clpt::tonemap_value;
  EXPECT_FLOAT_EQ(tonemap_value(0.25f, 0.0f, CLPT_TONEMAP_CLAMP), 0.25f);
  EXPECT_FLOAT_EQ(tonemap_value(3.0f, 0.0f, CLPT_TONEMAP_CLAMP), 1.0f);
  EXPECT_FLOAT_EQ(tonemap_value(1.0f, 0.0f, CLPT_TONEMAP_REINHARD), 0.5f);
  EXPECT_FLOAT_EQ(tonemap_value(3.0f, 0.0f, CLPT_TONEMAP_REINHARD), 0.75f);
  // ACES fit: (x(2.51x + 0.03)) / (x(2.43x + 0.59) + 0.14).
  EXPECT_NEAR(tonemap_value(1.0f, 0.0f, CLPT_TONEMAP_ACES), 2.54 / 3.16, 1e-6);
  EXPECT_NEAR(tonemap_value(0.18f, 0.0f, CLPT_TONEMAP_ACES),
              0.18 * (2.51 * 0.18 + 0.03) / (0.18 * (2.43 * 0.18 + 0.59) + 0.14), 1e-6);
  EXPECT_FLOAT_EQ(tonemap_value(100.0f, 0.0f, CLPT_TONEMAP_ACES), 1.0f);  // the fit exceeds 1 there
  // Exposure: ×2^ev before the curve.
  EXPECT_FLOAT_EQ(tonemap_value(0.125f, 2.0f, CLPT_TONEMAP_CLAMP), 0.5f);
  EXPECT_FLOAT_EQ(tonemap_value(2.0f, -1.0f, CLPT_TONEMAP_REINHARD), 0.5f);
  EXPECT_FLOAT_EQ(tonemap_value(1.0f, -1.5f, CLPT_TONEMAP_CLAMP),
                  static_cast<float>(std::exp2(-1.5)));
}

TEST(FilmTonemap, BadValuesAndRange) {
  for (clpt_tonemap curve : {CLPT_TONEMAP_CLAMP, CLPT_TONEMAP_REINHARD, CLPT_TONEMAP_ACES}) {
    EXPECT_EQ(clpt::tonemap_value(kNaN, 0.0f, curve), 0.0f);
    EXPECT_EQ(clpt::tonemap_value(-1.0f, 0.0f, curve), 0.0f);
    EXPECT_EQ(clpt::tonemap_value(-kInf, 0.0f, curve), 0.0f);
    EXPECT_EQ(clpt::tonemap_value(0.0f, 0.0f, curve), 0.0f);
    EXPECT_EQ(clpt::tonemap_value(kInf, 0.0f, curve), 1.0f);
    EXPECT_EQ(clpt::tonemap_value(std::numeric_limits<float>::max(), 0.0f, curve), 1.0f);
    EXPECT_EQ(clpt::tonemap_value(1e30f, 200.0f, curve), 1.0f);  // overflow of x·2^ev
    EXPECT_EQ(clpt::tonemap_value(1.0f, kNaN, curve), 0.0f);
    float previous = 0.0f;
    for (int i = 0; i <= 20000; ++i) {
      const float x = static_cast<float>(i) * 1e-3f;
      const float t = clpt::tonemap_value(x, 0.5f, curve);
      ASSERT_GE(t, 0.0f);
      ASSERT_LE(t, 1.0f);
      ASSERT_GE(t, previous) << "curve " << curve << " not monotone at " << x;
      previous = t;
    }
  }
}

// ---- Film mean ----

TEST(FilmResolve, ResolveMeans) {
  const float sums[] = {2, 4, 6, 8, /**/ 1, 1, 1, 1, /**/ 3, 0, -3, 0.5f};
  const uint32_t counts[] = {2, 0, 4};
  const Image img = clpt::resolve_film(3, 1, sums, counts);
  EXPECT_EQ(img.width, 3u);
  EXPECT_EQ(img.height, 1u);
  const std::vector<float> expected = {1, 2, 3, 4, 0, 0, 0, 0, 0.75f, 0, -0.75f, 0.125f};
  EXPECT_EQ(img.rgba, expected);
  EXPECT_EQ(clpt::resolve_film(0, 0, nullptr, nullptr).rgba.size(), 0u);
  expect_error(CLPT_ERROR_INVALID_ARGUMENT, [] { clpt::resolve_film(1, 1, nullptr, nullptr); });
}

// ---- 8-bit ----

TEST(FilmRgba8, SmallImage) {
  Image img;
  img.width = 3;
  img.height = 2;
  // clang-format off
  img.rgba = {0.0f, 0.5f, 1.0f, 1.0f,      0.18f, 2.0f, -1.0f, 0.5f,   kNaN, kInf, 0.002f, 0.25f,
              0.04f, 0.7f, 0.999f, 0.0f,   1.0f, 1.0f, 1.0f, kNaN,     0.3f, 0.3f, 0.3f, 2.0f};
  std::vector<uint8_t> out(24);
  clpt::tonemap_rgba8(img, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 1), out.data());
  // 255 · srgb_encode: 0.5 → 187.5 → 188; 0.18 → 117.6 → 118; 0.002 → 6.59 → 7; 0.04 → 56.3 → 56;
  // 0.7 → 217.8 → 218; 0.999 → 254.9 → 255; 0.3 → 148.9 → 149. NaN, negative → 0; 2, inf → 255.
  // Alpha: 0.5 → 127.5 → 128, 0.25 → 63.75 → 64, NaN → 0, 2 → 255.
  const std::vector<uint8_t> expected = {0,  188, 255, 255, 118, 255, 0,   128, 0,   255, 7,   64,
                                         56, 218, 255, 0,   255, 255, 255, 0,   149, 149, 149, 255};
  // clang-format on
  EXPECT_EQ(out, expected);

  clpt::tonemap_rgba8(img, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0), out.data());
  for (size_t i = 3; i < out.size(); i += 4)
    EXPECT_EQ(out[i], 255) << "opaque alpha, pixel " << i / 4;

  // Reinhard at +1 ev: 0.5 → 1 → 0.5 → 188.
  clpt::tonemap_rgba8(img, settings_of(1.0f, CLPT_TONEMAP_REINHARD, 0), out.data());
  EXPECT_EQ(out[1], 188);
  EXPECT_EQ(out[2], code8(1.0f, 1.0f, CLPT_TONEMAP_REINHARD));
}

// Every colour code equals round(255 · srgb_encode(tonemap_value(c))): at each code boundary (found
// here by bisection from the public functions), on the float just below it, and on a sweep of
// floats.
TEST(FilmRgba8, MatchesDefinitionExactly) {
  std::vector<float> values;
  for (int k = 1; k <= 255; ++k) {
    uint32_t lo = 0, hi = 0x3F800000u;
    while (lo < hi) {
      const uint32_t mid = lo + (hi - lo) / 2;
      if (code8(float_from_bits(mid), 0.0f, CLPT_TONEMAP_CLAMP) >= k)
        hi = mid;
      else
        lo = mid + 1;
    }
    values.push_back(float_from_bits(lo));
    values.push_back(float_from_bits(lo - 1));
    values.push_back(float_from_bits(lo + 1));
  }
  for (uint32_t bits = 0; bits <= 0x3F800000u + 4096u; bits += 509)
    values.push_back(float_from_bits(bits));
  while (values.size() % 3) values.push_back(0.5f);

  Image img;
  img.width = static_cast<uint32_t>(values.size() / 3);
  img.height = 1;
  for (size_t i = 0; i < values.size(); i += 3)
    img.rgba.insert(img.rgba.end(), {values[i], values[i + 1], values[i + 2], 1.0f});
  std::vector<uint8_t> out(4 * static_cast<size_t>(img.width));
  for (const auto& s :
       {settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0), settings_of(1.3f, CLPT_TONEMAP_ACES, 0),
        settings_of(-0.7f, CLPT_TONEMAP_REINHARD, 0)}) {
    clpt::tonemap_rgba8(img, s, out.data());
    size_t mismatches = 0;
    for (size_t i = 0; i < values.size(); ++i) {
      const uint8_t want = code8(values[i], s.exposure_ev, s.tonemap);
      const uint8_t got = out[4 * (i / 3) + i % 3];
      if (got != want && mismatches++ < 10)
        ADD_FAILURE() << "value " << values[i] << " curve " << s.tonemap << ": got " << int(got)
                      << ", expected " << int(want);
    }
    EXPECT_EQ(mismatches, 0u);
  }
}

TEST(FilmRgba8, RejectsBadInput) {
  Image img = random_image(2, 2, 1);
  std::vector<uint8_t> out(16);
  expect_error(CLPT_ERROR_INVALID_ARGUMENT, [&] {
    clpt::tonemap_rgba8(img, settings_of(0.0f, static_cast<clpt_tonemap>(3), 0),
                        out.data());  // no such curve
  });
  expect_error(CLPT_ERROR_INVALID_ARGUMENT, [&] {
    clpt::tonemap_rgba8(img, settings_of(kNaN, CLPT_TONEMAP_CLAMP, 0), out.data());
  });
  img.rgba.pop_back();
  expect_error(CLPT_ERROR_INVALID_ARGUMENT, [&] {
    clpt::tonemap_rgba8(img, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0), out.data());
  });
}

// ---- PNG ----

TEST(FilmPng, WriteThenReadBackExactBytes) {
  const Image img = random_image(37, 23, 2, -0.2f, 1.5f);
  const clpt_image_settings s = settings_of(-0.5f, CLPT_TONEMAP_ACES, 1);
  std::vector<uint8_t> expected(4 * 37 * 23);
  clpt::tonemap_rgba8(img, s, expected.data());

  const std::string path = output_path("roundtrip.png");
  clpt::save_png(path, img, s);
  int w = 0, h = 0, comp = 0;
  stbi_set_flip_vertically_on_load(0);
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &comp, 4);
  ASSERT_NE(data, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, 37);
  EXPECT_EQ(h, 23);
  EXPECT_EQ(comp, 4);
  const std::vector<uint8_t> got(data, data + 4 * 37 * 23);
  stbi_image_free(data);
  EXPECT_EQ(got, expected);

  // save_image dispatches by extension, case-insensitively.
  const std::string upper = output_path("roundtrip_upper.PNG");
  clpt::save_image(upper, img, s);
  EXPECT_EQ(read_bytes(upper), read_bytes(path));
}

// ---- EXR ----

Image awkward_image() {
  Image img = random_image(41, 35, 3, -10.0f, 1e4f);  // 35 rows: more than two 16-line ZIP blocks
  img.rgba[0] = 0.0f;
  img.rgba[1] = -0.0f;
  img.rgba[2] = std::numeric_limits<float>::denorm_min();
  img.rgba[3] = kInf;
  img.rgba[4] = -kInf;
  img.rgba[5] = kNaN;
  img.rgba[6] = std::numeric_limits<float>::max();
  img.rgba[7] = 0.5f;
  return img;
}

TEST(FilmExr, RoundTripBitExact) {
  const Image img = awkward_image();
  const std::string path = output_path("roundtrip.exr");
  clpt::save_exr(path, img);
  const Image back = clpt::load_exr(path);
  EXPECT_EQ(back.width, img.width);
  EXPECT_EQ(back.height, img.height);
  EXPECT_TRUE(same_bits(back.rgba, img.rgba));

  // A 1 × 1 and a single-row image.
  for (uint32_t w : {1u, 300u}) {
    const Image small = random_image(w, 1, 4);
    const std::string p = output_path("small.exr");
    clpt::save_image(p, small, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0));
    EXPECT_TRUE(same_bits(clpt::load_exr(p).rgba, small.rgba)) << w;
  }
}

TEST(FilmExr, ChannelListAsReadersExpect) {
  const Image img = awkward_image();
  const std::string path = output_path("channels.exr");
  clpt::save_exr(path, img);

  EXRVersion version;
  ASSERT_EQ(ParseEXRVersionFromFile(&version, path.c_str()), TINYEXR_SUCCESS);
  EXRHeader header;
  InitEXRHeader(&header);
  const char* err = nullptr;
  ASSERT_EQ(ParseEXRHeaderFromFile(&header, &version, path.c_str(), &err), TINYEXR_SUCCESS);
  ASSERT_EQ(header.num_channels, 4);
  const char* names[] = {"A", "B", "G", "R"};
  for (int c = 0; c < 4; ++c) {
    EXPECT_STREQ(header.channels[c].name, names[c]);
    EXPECT_EQ(header.pixel_types[c], TINYEXR_PIXELTYPE_FLOAT);
  }
  EXPECT_EQ(header.tiled, 0);
  EXPECT_EQ(header.line_order, 0);  // increasing y: row 0 is the top
  FreeEXRHeader(&header);

  // tinyexr's own RGBA loader maps the channels by name: it must see our R, G, B, A.
  float* rgba = nullptr;
  int w = 0, h = 0;
  ASSERT_EQ(LoadEXR(&rgba, &w, &h, path.c_str(), &err), TINYEXR_SUCCESS);
  ASSERT_EQ(w, 41);
  ASSERT_EQ(h, 35);
  const std::vector<float> theirs(rgba, rgba + 4 * 41 * 35);
  std::free(rgba);
  EXPECT_TRUE(same_bits(theirs, img.rgba));
}

TEST(FilmExr, RgbFileGetsAlphaOne) {
  const Image img = random_image(20, 18, 5);
  std::vector<float> rgb;
  for (size_t i = 0; i < img.rgba.size(); i += 4)
    rgb.insert(rgb.end(), {img.rgba[i], img.rgba[i + 1], img.rgba[i + 2]});
  const std::string path = output_path("rgb.exr");
  const char* err = nullptr;
  ASSERT_EQ(SaveEXR(rgb.data(), 20, 18, 3, 0, path.c_str(), &err), TINYEXR_SUCCESS);
  const Image back = clpt::load_exr(path);
  ASSERT_EQ(back.rgba.size(), img.rgba.size());
  for (size_t i = 0; i < back.rgba.size(); ++i) {
    const float want = i % 4 == 3 ? 1.0f : img.rgba[i];
    ASSERT_EQ(back.rgba[i], want) << "float " << i;
  }
}

TEST(FilmExr, HalfFileReadAsFloat) {
  // Values that half represents exactly survive a half-precision file unchanged.
  const std::vector<float> rgba = {0.5f, 0.25f, 2.0f,   1.0f,     1024.0f,        -3.0f,
                                   0.0f, 0.75f, 0.125f, 65504.0f, 1.0f / 1024.0f, 0.0f,
                                   7.0f, 6.0f,  5.0f,   1.0f};
  const std::string path = output_path("half.exr");
  const char* err = nullptr;
  ASSERT_EQ(SaveEXR(rgba.data(), 2, 2, 4, 1, path.c_str(), &err), TINYEXR_SUCCESS);
  EXPECT_EQ(clpt::load_exr(path).rgba, rgba);
}

TEST(FilmExr, TiledFile) {
  // A one-level tiled file of 8 × 8 tiles over 20 × 13 pixels (partial tiles at the right and
  // bottom), written with tinyexr's tile API; the reader must place every tile.
  const int w = 20, h = 13, ts = 8, tx = 3, ty = 2;
  const Image img = random_image(w, h, 6);
  std::vector<std::vector<float>> planes(static_cast<size_t>(tx * ty * 4));
  std::vector<std::vector<unsigned char*>> plane_ptrs(static_cast<size_t>(tx * ty));
  std::vector<EXRTile> tiles(static_cast<size_t>(tx * ty));
  const size_t src_of[4] = {3, 2, 1, 0};  // A B G R
  for (int t = 0; t < tx * ty; ++t) {
    EXRTile& tile = tiles[static_cast<size_t>(t)];
    std::memset(&tile, 0, sizeof tile);
    tile.offset_x = t % tx;
    tile.offset_y = t / tx;
    tile.width = std::min(ts, w - tile.offset_x * ts);
    tile.height = std::min(ts, h - tile.offset_y * ts);
    for (size_t c = 0; c < 4; ++c) {
      std::vector<float>& plane = planes[static_cast<size_t>(t) * 4 + c];
      plane.assign(static_cast<size_t>(ts * ts), 0.0f);
      for (int y = 0; y < tile.height; ++y)
        for (int x = 0; x < tile.width; ++x) {
          const size_t px =
              static_cast<size_t>((tile.offset_y * ts + y) * w + tile.offset_x * ts + x);
          plane[static_cast<size_t>(y * ts + x)] = img.rgba[4 * px + src_of[c]];
        }
      plane_ptrs[static_cast<size_t>(t)].push_back(reinterpret_cast<unsigned char*>(plane.data()));
    }
    tile.images = plane_ptrs[static_cast<size_t>(t)].data();
  }
  EXRChannelInfo channels[4];
  int types[4] = {TINYEXR_PIXELTYPE_FLOAT, TINYEXR_PIXELTYPE_FLOAT, TINYEXR_PIXELTYPE_FLOAT,
                  TINYEXR_PIXELTYPE_FLOAT};
  int requested[4] = {TINYEXR_PIXELTYPE_FLOAT, TINYEXR_PIXELTYPE_FLOAT, TINYEXR_PIXELTYPE_FLOAT,
                      TINYEXR_PIXELTYPE_FLOAT};
  const char* names[4] = {"A", "B", "G", "R"};
  for (int c = 0; c < 4; ++c) {
    std::memset(&channels[c], 0, sizeof channels[c]);
    std::strcpy(channels[c].name, names[c]);
  }
  EXRHeader header;
  InitEXRHeader(&header);
  header.num_channels = 4;
  header.channels = channels;
  header.pixel_types = types;
  header.requested_pixel_types = requested;
  header.compression_type = TINYEXR_COMPRESSIONTYPE_ZIP;
  header.tiled = 1;
  header.tile_size_x = ts;
  header.tile_size_y = ts;
  header.tile_level_mode = TINYEXR_TILE_ONE_LEVEL;
  header.data_window = {0, 0, w - 1, h - 1};  // tinyexr's tile writer counts tiles from this
  header.display_window = header.data_window;
  EXRImage exr;
  InitEXRImage(&exr);
  exr.num_channels = 4;
  exr.width = w;
  exr.height = h;
  exr.tiles = tiles.data();
  exr.num_tiles = tx * ty;
  const std::string path = output_path("tiled.exr");
  const char* err = nullptr;
  const int ret = SaveEXRImageToFile(&exr, &header, path.c_str(), &err);
  if (ret != TINYEXR_SUCCESS) {
    const std::string msg = err ? err : "";
    if (err) FreeEXRErrorMessage(err);
    GTEST_SKIP() << "tinyexr cannot write this tiled file here: " << msg;
  }
  EXRVersion version;
  ASSERT_EQ(ParseEXRVersionFromFile(&version, path.c_str()), TINYEXR_SUCCESS);
  ASSERT_EQ(version.tiled, 1);
  const Image back = clpt::load_exr(path);
  EXPECT_EQ(back.width, static_cast<uint32_t>(w));
  EXPECT_EQ(back.height, static_cast<uint32_t>(h));
  EXPECT_TRUE(same_bits(back.rgba, img.rgba));
}

TEST(FilmExr, Errors) {
  const std::string missing = output_path("does_not_exist.exr");
  fs::remove(missing);
  EXPECT_NE(expect_error(CLPT_ERROR_IO, [&] { clpt::load_exr(missing); }).find(missing),
            std::string::npos);
  const std::string junk = output_path("junk.exr");
  write_bytes(junk, "this is not an EXR file at all");
  EXPECT_NE(expect_error(CLPT_ERROR_PARSE, [&] { clpt::load_exr(junk); }).find(junk),
            std::string::npos);
  // Truncated: the first half of a real file.
  const std::string good = output_path("to_truncate.exr");
  clpt::save_exr(good, random_image(64, 64, 7));
  const std::vector<unsigned char> bytes = read_bytes(good);
  const std::string cut = output_path("truncated.exr");
  write_bytes(cut, std::string(bytes.begin(),
                               bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2)));
  expect_error(CLPT_ERROR_PARSE, [&] { clpt::load_exr(cut); });
}

// ---- PFM ----

TEST(FilmPfm, RoundTripAndBottomRowFirst) {
  Image img = awkward_image();
  const std::string path = output_path("roundtrip.pfm");
  clpt::save_pfm(path, img);

  const std::string head = "PF\n41 35\n-1.0\n";
  const std::vector<unsigned char> raw = read_bytes(path);
  ASSERT_EQ(raw.size(), head.size() + 41 * 35 * 12);
  EXPECT_EQ(std::string(raw.begin(), raw.begin() + static_cast<std::ptrdiff_t>(head.size())), head);
  // The first data row is the image's bottom row, little-endian RGB.
  for (uint32_t x = 0; x < 41; ++x)
    for (uint32_t c = 0; c < 3; ++c) {
      const unsigned char* p = raw.data() + head.size() + 12 * x + 4 * c;
      const uint32_t u =
          uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
      uint32_t want;
      std::memcpy(&want, &img.rgba[4 * (34 * 41 + x) + c], 4);
      ASSERT_EQ(u, want) << "x " << x << " channel " << c;
    }

  const Image back = clpt::load_pfm(path);
  EXPECT_EQ(back.width, 41u);
  EXPECT_EQ(back.height, 35u);
  for (size_t i = 3; i < img.rgba.size(); i += 4) img.rgba[i] = 1.0f;  // PFM has no alpha
  EXPECT_TRUE(same_bits(back.rgba, img.rgba));
}

std::string be_float(float v) {
  uint32_t u;
  std::memcpy(&u, &v, 4);
  return {char(u >> 24), char(u >> 16), char(u >> 8), char(u)};
}

std::string le_float(float v) {
  uint32_t u;
  std::memcpy(&u, &v, 4);
  return {char(u), char(u >> 8), char(u >> 16), char(u >> 24)};
}

TEST(FilmPfm, GreyBigEndianAndScale) {
  // "Pf", 2 × 2, positive scale = big endian; rows bottom first: bottom (1, 2), top (3, 4).
  const std::string path = output_path("grey_be.pfm");
  write_bytes(path, "Pf\n2 2\n1.0\n" + be_float(1) + be_float(2) + be_float(3) + be_float(4));
  const Image grey = clpt::load_pfm(path);
  const std::vector<float> expected = {3, 3, 3, 1, 4, 4, 4, 1, 1, 1, 1, 1, 2, 2, 2, 1};
  EXPECT_EQ(grey.rgba, expected);

  // "PF" little endian with scale -2.5 and spaces for separators: the scale's magnitude is ignored.
  const std::string path2 = output_path("rgb_le.pfm");
  write_bytes(path2, "PF 1 1 -2.5\n" + le_float(0.5f) + le_float(-1.0f) + le_float(8.0f));
  EXPECT_EQ(clpt::load_pfm(path2).rgba, (std::vector<float>{0.5f, -1.0f, 8.0f, 1.0f}));

  // Big-endian RGB.
  const std::string path3 = output_path("rgb_be.pfm");
  write_bytes(path3, "PF\n1 2\n1\n" + be_float(1) + be_float(2) + be_float(3) + be_float(4) +
                         be_float(5) + be_float(6));
  EXPECT_EQ(clpt::load_pfm(path3).rgba, (std::vector<float>{4, 5, 6, 1, 1, 2, 3, 1}));
  write_bytes(path3, "PF\n1 1\n+1e0\n" + be_float(1) + be_float(2) + be_float(3));
  EXPECT_EQ(clpt::load_pfm(path3).rgba, (std::vector<float>{1, 2, 3, 1}));
  // CR LF line ends (some Windows writers).
  write_bytes(path3, "PF\r\n1 1\r\n-1.0\r\n" + le_float(1) + le_float(2) + le_float(3));
  EXPECT_EQ(clpt::load_pfm(path3).rgba, (std::vector<float>{1, 2, 3, 1}));
}

TEST(FilmPfm, Errors) {
  const std::string missing = output_path("does_not_exist.pfm");
  fs::remove(missing);
  EXPECT_NE(expect_error(CLPT_ERROR_IO, [&] { clpt::load_pfm(missing); }).find(missing),
            std::string::npos);
  const std::string path = output_path("bad.pfm");
  for (const std::string& bad :
       {std::string("P6\n1 1\n255\nxyz"), std::string("PF\n0 1\n-1.0\n"),
        std::string("PF\n-2 1\n-1.0\n"), std::string("PF\n2 x\n-1.0\n"),
        std::string("PF\n99999999999 1\n-1.0\n"),
        std::string("PF\n1 1\n-1,0\n") + le_float(1) + le_float(1) + le_float(1),
        std::string("PF\n1 1\n0\n") + le_float(1) + le_float(1) + le_float(1),
        std::string("PF\n1 1\nnan\n") + le_float(1) + le_float(1) + le_float(1),
        std::string("PF\n2 2\n-1.0\n") + le_float(1) + le_float(2), std::string("PF\n1 1\n-1.0")}) {
    write_bytes(path, bad);
    const std::string msg = expect_error(CLPT_ERROR_PARSE, [&] { clpt::load_pfm(path); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
  }
}

// ---- Writer errors ----

TEST(FilmFiles, UnwritablePathIsIoErrorNamingThePath) {
  const Image img = random_image(4, 4, 8);
  const clpt_image_settings s = settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0);
  const fs::path dir = fs::path(output_path("no_such_dir"));
  fs::remove_all(dir);
  for (const char* name : {"x.png", "x.exr", "x.pfm"}) {
    const std::string path = (dir / name).string();
    const std::string msg = expect_error(CLPT_ERROR_IO, [&] { clpt::save_image(path, img, s); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("No such file or directory"), std::string::npos) << msg;
  }
  // A directory where the file should be.
  const std::string is_dir = output_path("a_directory.png");
  fs::create_directories(is_dir);
  expect_error(CLPT_ERROR_IO, [&] { clpt::save_png(is_dir, img, s); });
}

TEST(FilmFiles, UnknownExtensionIsInvalidArgument) {
  const Image img = random_image(2, 2, 9);
  const clpt_image_settings s = settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0);
  const std::string bmp = output_path("image.bmp");
  std::string msg =
      expect_error(CLPT_ERROR_INVALID_ARGUMENT, [&] { clpt::save_image(bmp, img, s); });
  EXPECT_NE(msg.find(".bmp"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(bmp));
  msg = expect_error(CLPT_ERROR_INVALID_ARGUMENT,
                     [&] { clpt::save_image(output_path("noext"), img, s); });
  EXPECT_NE(msg.find("extension"), std::string::npos) << msg;
  // A dot in a directory name is not an extension.
  msg = expect_error(CLPT_ERROR_INVALID_ARGUMENT,
                     [&] { clpt::save_image(output_path("dir.png") + "/image", img, s); });
  EXPECT_NE(msg.find("no file extension"), std::string::npos) << msg;
}

TEST(FilmFiles, BadImagesAreInvalidArgument) {
  const clpt_image_settings s = settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0);
  Image empty;
  Image short_data = random_image(3, 3, 10);
  short_data.rgba.resize(20);
  for (const char* name : {"bad.png", "bad.exr", "bad.pfm"}) {
    const std::string path = output_path(name);
    expect_error(CLPT_ERROR_INVALID_ARGUMENT, [&] { clpt::save_image(path, empty, s); });
    expect_error(CLPT_ERROR_INVALID_ARGUMENT, [&] { clpt::save_image(path, short_data, s); });
  }
}

// ---- Shared references ----

// mean_rgb from a reference's .meta.json, by a plain search (no JSON library in the tests).
bool meta_mean_rgb(const std::string& json_path, double mean[3]) {
  std::ifstream in(json_path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t pos = text.find("\"mean_rgb\"");
  if (pos == std::string::npos || (pos = text.find('[', pos)) == std::string::npos) return false;
  const char* p = text.c_str() + pos + 1;
  for (int c = 0; c < 3; ++c) {
    char* end = nullptr;
    mean[c] = std::strtod(p, &end);
    if (end == p) return false;
    p = end;
    while (*p == ' ' || *p == '\n' || *p == '\r' || *p == '\t' || *p == ',') ++p;
  }
  return true;
}

void check_reference(const std::string& stem, float expected_alpha) {
  const std::string exr = std::string(CLPT_SHARED_DIR) + "/references/" + stem + ".exr";
  const std::string meta = std::string(CLPT_SHARED_DIR) + "/references/" + stem + ".meta.json";
  if (!fs::exists(exr)) GTEST_SKIP() << "reference not present: " << exr;
  double expected[3];
  ASSERT_TRUE(meta_mean_rgb(meta, expected)) << "no mean_rgb in " << meta;
  const Image img = clpt::load_exr(exr);
  ASSERT_EQ(img.width, 256u);
  ASSERT_EQ(img.height, 256u);
  double sum[3] = {0, 0, 0};
  size_t bad_alpha = 0;
  for (size_t i = 0; i < img.rgba.size(); i += 4) {
    for (int c = 0; c < 3; ++c) sum[c] += img.rgba[i + static_cast<size_t>(c)];
    bad_alpha += img.rgba[i + 3] != expected_alpha;
  }
  for (int c = 0; c < 3; ++c) {
    const double mean = sum[c] / (256.0 * 256.0);
    EXPECT_NEAR(mean / expected[c], 1.0, 1e-4)
        << stem << " channel " << c << ": " << mean << " vs " << expected[c];
  }
  EXPECT_EQ(bad_alpha, 0u);
}

TEST(FilmReferences, MitsubaCornellBoxRgb) { check_reference("CornellBox/mitsuba_16384spp", 1.0f); }
TEST(FilmReferences, CyclesCornellBoxRgba) {
  check_reference("CornellBox/cycles_purediffuse_4096spp", 1.0f);
}

}  // namespace
