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

#include "../gltf_builder.h"
#include "../gltf_material_ext.h"
#include "../test_util.h"
#include "../zstats.h"
#include "core/error.h"
#include "film/error_estimate.h"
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

clpt_image_settings settings_of(float ev, clpt_tonemap curve, int transparent,
                                int premultiplied = 0) {
  clpt_image_settings s{};
  s.premultiplied = premultiplied;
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
  clpt::tonemap_rgba8(img, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0), out.data());
  // Opaque: the colour as it is, alpha 255.
  // 255 · srgb_encode: 0.5 → 187.5 → 188; 0.18 → 117.6 → 118; 0.002 → 6.59 → 7; 0.04 → 56.3 → 56;
  // 0.7 → 217.8 → 218; 0.999 → 254.9 → 255; 0.3 → 148.9 → 149. NaN, negative → 0; 2, inf → 255.
  const std::vector<uint8_t> opaque = {0,  188, 255, 255, 118, 255, 0,   255, 0,   255, 7,   255,
                                       56, 218, 255, 255, 255, 255, 255, 255, 149, 149, 149, 255};
  // clang-format on
  EXPECT_EQ(out, opaque);

  // Transparent, straight alpha: the colour divided by alpha (clamped to ≤ 1) before the curve;
  // alpha 0.5 → 127.5 → 128, 0.25 → 63.75 → 64, 2 → 255; alpha 0 or NaN → all 0.
  clpt::tonemap_rgba8(img, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 1), out.data());
  const std::vector<uint8_t> straight = {
      0, 188, 255, 255,                                                    // alpha 1
      code8(0.36f, 0.0f, CLPT_TONEMAP_CLAMP), 255, 0, 128,                 // 0.18 / 0.5
      0, 255, code8(0.008f, 0.0f, CLPT_TONEMAP_CLAMP), 64,                 // 0.002 / 0.25
      0, 0, 0, 0,   0, 0, 0, 0,                                            // alpha 0, NaN
      149, 149, 149, 255};                                                 // alpha 2 → 1
  EXPECT_EQ(out, straight);
  EXPECT_EQ(straight[4], 162);  // 255 · srgb_encode(0.36) = 161.7

  // Premultiplied: the straight code's encoded value × alpha.
  clpt::tonemap_rgba8(img, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 1, 1), out.data());
  EXPECT_EQ(out[4], std::lround(255.0 * 0.5 * clpt::srgb_encode(0.36f)));  // 80.7 → 81
  EXPECT_EQ(out[5], 128);
  EXPECT_EQ(out[7], 128);
  EXPECT_EQ(out[10], std::lround(255.0 * 0.25 * clpt::srgb_encode(0.008f)));
  EXPECT_EQ(out[1], 188);  // alpha 1: as straight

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
    clpt::tonemap_rgba8(img, settings_of(0.0f, static_cast<clpt_tonemap>(4), 0),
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
    clpt::save_image(p, small, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 1));
    EXPECT_TRUE(same_bits(clpt::load_exr(p).rgba, small.rgba)) << w;
    // An opaque image (not transparent): the colour bit for bit, alpha 1.
    clpt::save_image(p, small, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 0));
    const Image opaque = clpt::load_exr(p);
    for (size_t i = 0; i < small.rgba.size(); ++i)
      EXPECT_EQ(opaque.rgba[i], i % 4 == 3 ? 1.0f : small.rgba[i]) << w << " float " << i;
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

// ---- AgX, ACES, the colour path ----

// AgX: black stays black, middle grey lands on the sigmoid's pivot (display 0.5, decoded to
// linear), greys stay grey, bright values approach white, saturated colours desaturate towards
// white (the "path to white"), and the sigmoid follows the published AgX base curve (the 6th-order
// polynomial fit of it) within 0.005 in display terms.
TEST(FilmTonemap, AgxKnownValues) {
  using clpt::tonemap_value;
  EXPECT_EQ(tonemap_value(0.0f, 0.0f, CLPT_TONEMAP_AGX), 0.0f);
  EXPECT_NEAR(tonemap_value(0.18f, 0.0f, CLPT_TONEMAP_AGX), clpt::srgb_decode(0.5f), 1e-6);
  EXPECT_NEAR(tonemap_value(0.09f, 1.0f, CLPT_TONEMAP_AGX), clpt::srgb_decode(0.5f), 1e-6);  // exposure
  EXPECT_GT(tonemap_value(1e4f, 0.0f, CLPT_TONEMAP_AGX), 0.999f);
  auto poly = [](double x) {
    return ((((((15.5 * x - 40.14) * x + 31.96) * x - 6.868) * x + 0.4298) * x + 0.1191) * x) - 0.00232;
  };
  for (int i = 1; i <= 100; ++i) {
    const double x = i / 100.0;  // log encoding: 16.5 stops from 2^-10 · 0.18
    const float linear = static_cast<float>(0.18 * std::exp2(x * 16.5 - 10.0));
    const double display = clpt::srgb_encode(tonemap_value(linear, 0.0f, CLPT_TONEMAP_AGX));
    EXPECT_NEAR(display, poly(x), 0.005) << "x " << x;
  }
  float grey[3] = {0.3f, 0.3f, 0.3f}, out[3];
  clpt::tonemap_rgb(grey, 0.0f, CLPT_TONEMAP_AGX, out);
  EXPECT_NEAR(out[0], out[1], 1e-6f);
  EXPECT_NEAR(out[1], out[2], 1e-6f);
  float red[3] = {4.0f, 0.0f, 0.0f};
  clpt::tonemap_rgb(red, 0.0f, CLPT_TONEMAP_AGX, out);
  EXPECT_GT(out[0], out[1]);
  EXPECT_NEAR(out[1], out[2], 0.05f);
  float red_bright[3] = {4000.0f, 0.0f, 0.0f}, out_bright[3];
  clpt::tonemap_rgb(red_bright, 0.0f, CLPT_TONEMAP_AGX, out_bright);
  EXPECT_GT(out_bright[1], out[1] + 0.2f) << "a very bright red must move towards white";
  for (float v : out_bright) EXPECT_LE(v, 1.0f);
  // Other curves: tonemap_rgb is tonemap_value per channel.
  float c[3] = {0.2f, 1.7f, 5.0f};
  for (clpt_tonemap curve : {CLPT_TONEMAP_CLAMP, CLPT_TONEMAP_REINHARD, CLPT_TONEMAP_ACES}) {
    clpt::tonemap_rgb(c, 0.5f, curve, out);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(out[k], clpt::tonemap_value(c[k], 0.5f, curve));
  }
  // Monotone and in [0, 1] along grey; NaN and negatives are 0.
  float previous = 0.0f;
  for (int i = 0; i <= 4000; ++i) {
    const float t = tonemap_value(i * 5e-3f, 0.0f, CLPT_TONEMAP_AGX);
    ASSERT_GE(t, previous) << i;
    ASSERT_LE(t, 1.0f);
    previous = t;
  }
  EXPECT_EQ(tonemap_value(kNaN, 0.0f, CLPT_TONEMAP_AGX), 0.0f);
  EXPECT_EQ(tonemap_value(-1.0f, 0.0f, CLPT_TONEMAP_AGX), 0.0f);
  EXPECT_GT(tonemap_value(kInf, 0.0f, CLPT_TONEMAP_AGX), 0.999f);
  clpt_tonemap t;
  EXPECT_EQ(clpt_tonemap_from_name("AgX", &t), CLPT_OK);
  EXPECT_EQ(t, CLPT_TONEMAP_AGX);
  EXPECT_EQ(clpt_tonemap_from_name("linear", &t), CLPT_OK);
  EXPECT_EQ(t, CLPT_TONEMAP_CLAMP);
}

// ---- Alpha ----

TEST(FilmAlpha, PremultipliedStraightRoundTrip) {
  Image img = random_image(32, 8, 5, 0.0f, 10.0f);
  for (size_t i = 3; i < img.rgba.size(); i += 4) img.rgba[i] = float((i / 4) % 11) / 10.0f;  // 0 … 1
  Image straight = img;
  clpt::premultiply(img);
  for (size_t i = 0; i < img.rgba.size(); i += 4)
    for (int c = 0; c < 3; ++c)
      EXPECT_FLOAT_EQ(img.rgba[i + c], straight.rgba[i + c] * straight.rgba[i + 3]);
  clpt::unpremultiply(img);
  for (size_t i = 0; i < img.rgba.size(); i += 4) {
    for (int c = 0; c < 3; ++c) {
      if (straight.rgba[i + 3] > 0.0f)
        EXPECT_NEAR(img.rgba[i + c], straight.rgba[i + c], 1e-5f * straight.rgba[i + c]) << i;
      else
        EXPECT_EQ(img.rgba[i + c], 0.0f) << "alpha 0 has no colour";
    }
    EXPECT_EQ(img.rgba[i + 3], straight.rgba[i + 3]);
  }
  // 8-bit: a premultiplied film pixel of alpha a gives the straight code of its colour / a.
  Image px;
  px.width = px.height = 1;
  px.rgba = {0.1f, 0.2f, 0.3f, 0.25f};
  uint8_t out[4];
  clpt::tonemap_rgba8(px, settings_of(0.0f, CLPT_TONEMAP_CLAMP, 1), out);
  EXPECT_EQ(out[0], code8(0.4f, 0.0f, CLPT_TONEMAP_CLAMP));
  EXPECT_EQ(out[1], code8(0.8f, 0.0f, CLPT_TONEMAP_CLAMP));
  EXPECT_EQ(out[2], 255);
  EXPECT_EQ(out[3], 64);
}

// ---- EXR layers (AOVs) ----

TEST(FilmExr, AovLayers) {
  const Image img = random_image(7, 5, 8);
  std::vector<clpt::ImageLayer> layers = {{"albedo", {"R", "G", "B"}, {}},
                                          {"normal", {"X", "Y", "Z"}, {}},
                                          {"depth", {"Z"}, {}}};
  for (auto& l : layers) l.data = random_image(7, 5, 9 + uint32_t(l.channels.size())).rgba;
  for (auto& l : layers) l.data.resize(l.channels.size() * 35);
  const std::string path = output_path("layers.exr");
  clpt::save_exr(path, img, layers);
  EXPECT_TRUE(same_bits(clpt::load_exr(path).rgba, img.rgba)) << "the RGBA part is unchanged";
  EXRVersion version;
  ASSERT_EQ(ParseEXRVersionFromFile(&version, path.c_str()), TINYEXR_SUCCESS);
  EXRHeader header;
  InitEXRHeader(&header);
  const char* err = nullptr;
  ASSERT_EQ(ParseEXRHeaderFromFile(&header, &version, path.c_str(), &err), TINYEXR_SUCCESS);
  std::vector<std::string> names;
  for (int c = 0; c < header.num_channels; ++c) names.push_back(header.channels[c].name);
  const std::vector<std::string> expected = {"A", "B", "G", "R", "albedo.B", "albedo.G", "albedo.R",
                                             "depth.Z", "normal.X", "normal.Y", "normal.Z"};
  EXPECT_EQ(names, expected);
  EXRImage exr;
  InitEXRImage(&exr);
  ASSERT_EQ(LoadEXRImageFromFile(&exr, &header, path.c_str(), &err), TINYEXR_SUCCESS);
  auto channel = [&](const std::string& n) {
    const int c = int(std::find(names.begin(), names.end(), n) - names.begin());
    return reinterpret_cast<const float*>(exr.images[c]);
  };
  for (size_t i = 0; i < 35; ++i) {
    EXPECT_EQ(channel("albedo.G")[i], layers[0].data[3 * i + 1]);
    EXPECT_EQ(channel("normal.Z")[i], layers[1].data[3 * i + 2]);
    EXPECT_EQ(channel("depth.Z")[i], layers[2].data[i]);
  }
  FreeEXRImage(&exr);
  FreeEXRHeader(&header);
  layers[2].data.pop_back();
  expect_error(CLPT_ERROR_INVALID_ARGUMENT, [&] { clpt::save_exr(path, img, layers); });
}

// ---- Renders: transparent film, AOVs, the error estimate ----

// Two quads facing the camera (at z = 3, looking down −Z, yfov 0.7): a metal one at z = 0 on the
// left and a dielectric one at z = −1 on the right, lit only by the constant background.
constexpr float kQuadZ[2] = {0.0f, -1.0f};
constexpr float kQuadX[2][2] = {{-0.9f, -0.1f}, {0.1f, 0.9f}};
constexpr float kQuadY[2] = {-0.5f, 0.5f};
constexpr float kBase[2][3] = {{0.8f, 0.4f, 0.2f}, {0.3f, 0.6f, 0.9f}};

std::string two_quads() {
  clpt_test::GltfBuilder b;
  for (int q = 0; q < 2; ++q) {
    clpt_test::GltfMaterial m;
    for (int c = 0; c < 3; ++c) m.base[c] = kBase[q][c];
    m.metallic = q == 0 ? 1.0f : 0.0f;
    m.roughness = q == 0 ? 0.4f : 1.0f;
    b.materials.push_back(m);
    clpt_test::GltfMesh mesh;
    const float x0 = kQuadX[q][0], x1 = kQuadX[q][1], y0 = kQuadY[0], y1 = kQuadY[1], z = kQuadZ[q];
    mesh.positions = {x0, y0, z, x1, y0, z, x1, y1, z, x0, y1, z};
    mesh.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
    mesh.indices = {0, 1, 2, 0, 2, 3};
    mesh.material = uint32_t(q);
    b.meshes.push_back(mesh);
  }
  b.camera = true;
  return b.json();
}

// Which quad covers the whole pixel (all four corners' rays hit it), or -1; and which pixels no
// quad touches (-2). Camera as in two_quads, film w × h.
int pixel_cover(uint32_t px, uint32_t py, uint32_t w, uint32_t h) {
  const double t = std::tan(0.35);
  int inside[2] = {0, 0}, touching = 0;
  for (int k = 0; k < 4; ++k) {
    const double sx = (2.0 * (px + (k & 1)) / w - 1.0) * t * w / h, sy = (1.0 - 2.0 * (py + (k >> 1)) / h) * t;
    for (int q = 0; q < 2; ++q) {
      const double d = 3.0 - kQuadZ[q], x = sx * d, y = sy * d;
      const bool in = x > kQuadX[q][0] && x < kQuadX[q][1] && y > kQuadY[0] && y < kQuadY[1];
      const double m = 0.02;  // a margin for "not touching"
      touching += x > kQuadX[q][0] - m && x < kQuadX[q][1] + m && y > kQuadY[0] - m && y < kQuadY[1] + m;
      inside[q] += in;
    }
  }
  if (inside[0] == 4) return 0;
  if (inside[1] == 4) return 1;
  return touching == 0 ? -2 : -1;
}

struct RenderFixture : ::testing::Test {
  void SetUp() override { CLPT_REQUIRE_API_DEVICE(); }
  static clpt_scene load(const std::string& js, const char* name) {
    clpt_scene s = nullptr;
    EXPECT_EQ(clpt_scene_load_memory(clpt_test::api_fixture().ctx, js.data(), js.size(), nullptr, name, &s),
              CLPT_OK)
        << clpt_context_last_error(clpt_test::api_fixture().ctx);
    return s;
  }
  static clpt_renderer make(clpt_scene s, uint32_t w, uint32_t h, uint32_t flags, uint32_t seed,
                            float background = 0.0f) {
    clpt_renderer_settings rs;
    clpt_renderer_settings_default(&rs);
    rs.width = w;
    rs.height = h;
    rs.seed = seed;
    rs.max_depth = 4;
    rs.flags = flags;
    rs.background[0] = rs.background[1] = rs.background[2] = background;
    clpt_renderer r = nullptr;
    EXPECT_EQ(clpt_renderer_create(clpt_test::api_fixture().ctx, s, clpt_test::api_fixture().device, &rs, &r),
              CLPT_OK)
        << clpt_context_last_error(clpt_test::api_fixture().ctx);
    return r;
  }
  static std::vector<float> linear(clpt_renderer r, uint32_t w, uint32_t h) {
    std::vector<float> v(size_t(w) * h * 4);
    EXPECT_EQ(clpt_renderer_read_linear(r, v.data(), v.size()), CLPT_OK);
    return v;
  }
};

// The transparent film: where no quad is, alpha 0 and no colour (the opaque render shows the
// background there); on the quads alpha 1 and the colour of the opaque render (the background
// still lights them): Welch's t-test per pixel over 8 batches each (tests/zstats.h).
TEST_F(RenderFixture, TransparentFilm) {
  constexpr uint32_t W = 32, H = 24, kBatches = 8, kSpp = 8;
  clpt_scene s = load(two_quads(), "two quads");
  std::vector<std::vector<float>> batches[2];
  for (int transparent = 0; transparent < 2; ++transparent)
    for (uint32_t b = 0; b < kBatches; ++b) {
      clpt_renderer r = make(s, W, H,
                             CLPT_RENDER_ENERGY_COMPENSATION | (transparent ? CLPT_RENDER_TRANSPARENT : 0u),
                             100 * transparent + b, 2.0f);
      ASSERT_EQ(clpt_renderer_render(r, kSpp), CLPT_OK);
      batches[transparent].push_back(linear(r, W, H));
      clpt_renderer_release(r);
    }
  // Only fully covered pixels take part in the t-test; the rest must match exactly.
  std::vector<std::vector<float>> covered[2];
  size_t n_covered = 0, n_empty = 0;
  for (int t = 0; t < 2; ++t)
    for (const auto& img : batches[t]) {
      std::vector<float> c;
      for (uint32_t py = 0; py < H; ++py)
        for (uint32_t px = 0; px < W; ++px) {
          const int cover = pixel_cover(px, py, W, H);
          const float* p = &img[4 * (size_t(py) * W + px)];
          if (cover >= 0) {
            c.insert(c.end(), p, p + 4);
            EXPECT_EQ(p[3], 1.0f) << "covered pixel " << px << "," << py;
          } else if (cover == -2) {
            for (int k = 0; k < 3; ++k) EXPECT_EQ(p[k], t ? 0.0f : 2.0f) << px << "," << py;
            EXPECT_EQ(p[3], 0.0f) << "empty pixel " << px << "," << py;
          }
          if (t == 0 && &img == &batches[0][0]) n_covered += cover >= 0, n_empty += cover == -2;
        }
      covered[t].push_back(c);
    }
  EXPECT_GT(n_covered, 100u);
  EXPECT_GT(n_empty, 100u);
  const clpt_test::ZTestResult z =
      clpt_test::z_test(clpt_test::batch_statistics(covered[1]), clpt_test::batch_statistics(covered[0]));
  EXPECT_EQ(z.failed, 0u) << "covered pixels differ between the transparent and opaque films (min p "
                          << z.min_p << ")";
  EXPECT_GT(z.tested, 100u);
  clpt_scene_release(s);
}

// The albedo AOV follows KHR_materials_ior / _specular: the dielectric quad with ior 2 (F0 = 1/9),
// specularFactor 0.5 and specularColorFactor (1, 0.5, 0.25) has albedo s·F0 + (1 − s·max F0)·base.
TEST_F(RenderFixture, AovAlbedoFollowsIorAndSpecular) {
  constexpr uint32_t W = 32, H = 24;
  const std::string js = clpt_test::with_material_extensions(
      two_quads(), 1,
      "\"KHR_materials_ior\":{\"ior\":2.0},\"KHR_materials_specular\":{\"specularFactor\":0.5,"
      "\"specularColorFactor\":[1.0,0.5,0.25]}");
  clpt_scene s = load(js, "two quads, ior and specular");
  clpt_renderer r = make(s, W, H, CLPT_RENDER_ENERGY_COMPENSATION, 3);
  ASSERT_EQ(clpt_renderer_render_aovs(r, 4), CLPT_OK) << clpt_renderer_last_error(r);
  std::vector<float> albedo(3 * W * H);
  ASSERT_EQ(clpt_renderer_read_aov(r, CLPT_AOV_ALBEDO, albedo.data(), albedo.size()), CLPT_OK);
  const double f0 = 1.0 / 9.0, colour[3] = {1.0, 0.5, 0.25}, sf = 0.5;
  int checked = 0;
  for (uint32_t py = 0; py < H; ++py)
    for (uint32_t px = 0; px < W; ++px) {
      if (pixel_cover(px, py, W, H) != 1) continue;
      for (int c = 0; c < 3; ++c) {
        const double want = sf * f0 * colour[c] + (1.0 - sf * f0) * kBase[1][c];
        EXPECT_NEAR(albedo[3 * (size_t(py) * W + px) + c], want, 1e-5) << px << "," << py << " channel " << c;
      }
      ++checked;
    }
  EXPECT_GT(checked, 30);
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

// AOVs of the two quads: albedo = the OIDN-style blend of the base colour (metal: the base colour;
// dielectric: 0.04 + 0.96 · base), normal +Z, depth = distance along the pixel's ray to the plane;
// pixels without a quad are 0.
TEST_F(RenderFixture, AovsOfKnownPlanes) {
  constexpr uint32_t W = 32, H = 24;
  clpt_scene s = load(two_quads(), "two quads");
  clpt_renderer r = make(s, W, H, CLPT_RENDER_ENERGY_COMPENSATION, 3);
  ASSERT_EQ(clpt_renderer_read_aov(r, CLPT_AOV_ALBEDO, nullptr, 0), CLPT_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(clpt_renderer_render_aovs(r, 16), CLPT_OK) << clpt_renderer_last_error(r);
  std::vector<float> albedo(3 * W * H), normal(3 * W * H), depth(W * H);
  ASSERT_EQ(clpt_renderer_read_aov(r, CLPT_AOV_ALBEDO, albedo.data(), albedo.size()), CLPT_OK);
  ASSERT_EQ(clpt_renderer_read_aov(r, CLPT_AOV_NORMAL, normal.data(), normal.size()), CLPT_OK);
  ASSERT_EQ(clpt_renderer_read_aov(r, CLPT_AOV_DEPTH, depth.data(), depth.size()), CLPT_OK);
  EXPECT_EQ(clpt_renderer_read_aov(r, CLPT_AOV_DEPTH, depth.data(), depth.size() - 1), CLPT_ERROR_INVALID_ARGUMENT);
  const double t = std::tan(0.35);
  int checked[2] = {0, 0};
  for (uint32_t py = 0; py < H; ++py)
    for (uint32_t px = 0; px < W; ++px) {
      const size_t i = size_t(py) * W + px;
      const int q = pixel_cover(px, py, W, H);
      if (q == -1) continue;
      for (int c = 0; c < 3; ++c) {
        const float want = q < 0 ? 0.0f : q == 0 ? kBase[0][c] : 0.04f + 0.96f * kBase[1][c];
        EXPECT_NEAR(albedo[3 * i + c], want, 1e-5f) << "albedo " << px << "," << py;
        EXPECT_NEAR(normal[3 * i + c], q < 0 ? 0.0f : (c == 2 ? 1.0f : 0.0f), 1e-5f) << px << "," << py;
      }
      if (q < 0) {
        EXPECT_EQ(depth[i], 0.0f);
        continue;
      }
      const double sx = (2.0 * (px + 0.5) / W - 1.0) * t * W / H, sy = (1.0 - 2.0 * (py + 0.5) / H) * t;
      const double want = (3.0 - kQuadZ[q]) * std::sqrt(sx * sx + sy * sy + 1.0);
      EXPECT_NEAR(depth[i], want, 2e-3 * want) << "depth " << px << "," << py;
      ++checked[q];
    }
  EXPECT_GT(checked[0], 30);
  EXPECT_GT(checked[1], 30);
  // More samples keep the ones there; a changed camera starts over (still the same values here).
  EXPECT_EQ(clpt_renderer_render_aovs(r, 24), CLPT_OK);
  clpt_camera cam;
  clpt_renderer_get_camera(r, &cam);
  cam.position[0] += 0.01f;
  ASSERT_EQ(clpt_renderer_set_camera(r, &cam), CLPT_OK);
  EXPECT_EQ(clpt_renderer_render_aovs(r, 4), CLPT_OK);
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

// The error estimate against the true relMSE: the Cornell box at 24 × 24, a reference of 1024 spp
// (its own noise, 1/16 of the test images', is taken out), test images of 64 spp rendered in 8
// batches with an estimate after each; estimate and truth summed over 4 seeds (one 24 × 24 estimate
// alone scatters by ±25 %: fireflies). Independent sampler: within a factor 1.5 either way
// (measured 0.79 here; fireflies bias the estimate low, error_estimate.h). Sobol: the estimate is
// high (the halves are less well stratified than the whole; measured 1.1–3.2, mean 1.9, for single
// seeds), so it must be within [1/1.5, 3.5] of the truth.
TEST_F(RenderFixture, ErrorEstimateMatchesTrueError) {
  constexpr uint32_t W = 24, H = 24, kRef = 1024, kSpp = 64, kSeeds = 4;
  clpt_scene s = nullptr;
  ASSERT_EQ(clpt_scene_load_default(clpt_test::api_fixture().ctx, &s), CLPT_OK);
  for (uint32_t flags : {CLPT_RENDER_INDEPENDENT_SAMPLER, 0u}) {
    clpt_renderer ref = make(s, W, H, CLPT_RENDER_ENERGY_COMPENSATION | flags, 77);
    ASSERT_EQ(clpt_renderer_render(ref, kRef), CLPT_OK);
    const std::vector<float> reference = linear(ref, W, H);
    clpt_renderer_release(ref);
    double est_sum = 0.0, truth_sum = 0.0;
    for (uint32_t seed = 5; seed < 5 + kSeeds; ++seed) {
      clpt_renderer r = make(s, W, H, CLPT_RENDER_ENERGY_COMPENSATION | flags, seed);
      double est = 0.0;
      EXPECT_EQ(clpt_renderer_estimate_error(r, &est), CLPT_OK);
      EXPECT_TRUE(std::isinf(est)) << "no samples yet";
      for (uint32_t b = 0; b < 8; ++b) {
        ASSERT_EQ(clpt_renderer_render(r, kSpp / 8), CLPT_OK);
        ASSERT_EQ(clpt_renderer_estimate_error(r, &est), CLPT_OK);
        if (b == 0) {
          EXPECT_TRUE(std::isinf(est)) << "one half is empty after one batch";
        }
      }
      const std::vector<float> img = linear(r, W, H);
      double e = 0.0;
      for (size_t i = 0; i < img.size(); ++i) {
        if (i % 4 == 3) continue;
        const double d = double(img[i]) - reference[i];
        e += d * d / (double(reference[i]) * reference[i] + 0.01);
      }
      e /= 3.0 * W * H;
      est_sum += est;
      truth_sum += e / (1.0 + double(kSpp) / kRef);  // E[e] = noise · (1 + kSpp/kRef), independent
      if (seed == 5) {
        // A reset starts the halves over.
        ASSERT_EQ(clpt_renderer_reset(r), CLPT_OK);
        ASSERT_EQ(clpt_renderer_render(r, 4), CLPT_OK);
        ASSERT_EQ(clpt_renderer_estimate_error(r, &est), CLPT_OK);
        EXPECT_TRUE(std::isinf(est)) << "after a reset";
      }
      clpt_renderer_release(r);
    }
    const double ratio = est_sum / truth_sum;
    RecordProperty(flags ? "independent_ratio" : "sobol_ratio", std::to_string(ratio));
    EXPECT_GT(ratio, 1.0 / 1.5) << (flags ? "independent" : "sobol") << ": estimate "
                                << est_sum / kSeeds << " vs true " << truth_sum / kSeeds;
    EXPECT_LT(ratio, flags ? 1.5 : 3.5) << (flags ? "independent" : "sobol") << ": estimate "
                                        << est_sum / kSeeds << " vs true " << truth_sum / kSeeds;
  }
  clpt_scene_release(s);
}

// The estimator itself on synthetic films: two halves of known variance.
TEST(FilmErrorEstimate, SyntheticHalves) {
  constexpr uint32_t W = 64, H = 64;
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double mu = 0.5, sigma = 0.2;
  std::vector<float> sums(4 * W * H, 0.0f);
  std::vector<uint32_t> counts(W * H, 0);
  clpt::ErrorHalves h;
  h.add(W, H, sums.data(), counts.data());
  EXPECT_TRUE(std::isinf(h.relmse()));
  uint32_t n = 0;
  for (uint32_t batch : {4u, 4u, 8u, 8u}) {
    for (size_t p = 0; p < W * H; ++p) {
      for (uint32_t k = 0; k < batch; ++k)
        for (int c = 0; c < 3; ++c) sums[4 * p + c] += float(mu + sigma * noise(rng));
      counts[p] += batch;
    }
    n += batch;
    h.add(W, H, sums.data(), counts.data());
  }
  EXPECT_EQ(h.half_samples(0), 12u);
  EXPECT_EQ(h.half_samples(1), 12u);
  const double truth = sigma * sigma / n / (mu * mu + 0.01);
  EXPECT_NEAR(h.relmse() / truth, 1.0, 0.05);  // 12288 terms: ~1.3 % standard error
  std::fill(counts.begin(), counts.end(), 1u);  // the film went back: start over
  h.add(W, H, sums.data(), counts.data());
  EXPECT_TRUE(std::isinf(h.relmse()));
}

}  // namespace
