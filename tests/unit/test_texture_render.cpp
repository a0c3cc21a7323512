// Textures and materials as the renderer shows them (C API, suite device): small renders of a quad
// filling the view, compared with what the glTF specification says each pixel must be.
//  - Emission-only renders (max depth 0) see factor × emissive texture exactly, so texel values,
//    sRGB decoding, NEAREST / LINEAR, wrap modes, KHR_texture_transform and the second UV set are
//    checked per pixel against a host-side reference sampler.
//  - Equivalences under the same sample streams: a texture (or COLOR_0, or a normal map) that
//    encodes a constant must render as the factor (or vertex normal) it encodes.
//  - Visibility: MASK cut-outs, BLEND coverage (statistically), single-sided quads from behind,
//    for camera and shadow rays alike.
//  - The shared scenes render with their textures, close to the Cycles references.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>

#include "film/film.h"
#include "gltf_builder.h"
#include "png_util.h"
#include "scene/mipmap.h"
#include "test_util.h"

namespace {

using clpt_test::GltfBuilder;
using clpt_test::GltfMaterial;
using clpt_test::GltfMesh;

clpt_test::ApiFixture& fixture() { return clpt_test::api_fixture(); }
#define REQUIRE_DEVICE() CLPT_REQUIRE_API_DEVICE()

// ---- The test view: camera at (0, 0, 3) looking down −Z, yfov 0.7, a quad z = 0 filling it ----
constexpr uint32_t kSize = 32;
constexpr float kYfov = 0.7f, kHalf = 1.5f;  // the quad spans [−1.5, 1.5]²
const float kTan = std::tan(0.5f * kYfov);

// World point (x, y) on the quad seen at film position (fx, fy) in pixels.
glm::vec2 world_at(float fx, float fy) {
  return {(2.0f * fx / kSize - 1.0f) * kTan * 3.0f, (1.0f - 2.0f * fy / kSize) * kTan * 3.0f};
}

// The quad's UVs: u from u0 (left) to u1 (right), v from v0 (top) to v1 (bottom).
struct UvRange {
  float u0 = 0, u1 = 1, v0 = 0, v1 = 1;
  glm::vec2 at(const glm::vec2& p) const {
    return {u0 + (u1 - u0) * (p.x + kHalf) / (2 * kHalf), v0 + (v1 - v0) * (kHalf - p.y) / (2 * kHalf)};
  }
};

GltfMesh view_quad(const UvRange& r, uint32_t material = 0, bool facing_camera = true) {
  GltfMesh m;
  const float h = kHalf;
  m.positions = {-h, -h, 0, h, -h, 0, h, h, 0, -h, h, 0};
  m.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  m.uvs = {r.u0, r.v1, r.u1, r.v1, r.u1, r.v0, r.u0, r.v0};
  m.indices = facing_camera ? std::vector<uint32_t>{0, 1, 2, 0, 2, 3} : std::vector<uint32_t>{0, 2, 1, 0, 3, 2};
  if (!facing_camera)
    for (size_t i = 2; i < m.normals.size(); i += 3) m.normals[i] = -1.0f;
  m.material = material;
  return m;
}

GltfBuilder view_scene() {
  GltfBuilder b;
  b.camera = true;
  b.cam_yfov = kYfov;
  return b;
}

// An 8-bit RGBA image, texel (x, y) = f(x, y) (4 values).
struct Image8 {
  int w = 0, h = 0;
  std::vector<uint8_t> rgba;
  std::string uri() const { return clpt_test::data_uri("image/png", clpt_test::encode_png8(w, h, 4, rgba)); }
};

Image8 make_image(int w, int h, const std::function<glm::u8vec4(int, int)>& f) {
  Image8 im{w, h, std::vector<uint8_t>(size_t(w) * h * 4)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const glm::u8vec4 c = f(x, y);
      for (int k = 0; k < 4; ++k) im.rgba[(size_t(y) * w + x) * 4 + k] = c[k];
    }
  return im;
}

// A 4×4 texture with distinct texels: R from x, G from y, B mixed.
Image8 distinct_4x4() {
  return make_image(4, 4, [](int x, int y) {
    return glm::u8vec4(uint8_t(20 + 70 * x), uint8_t(30 + 60 * y), uint8_t(40 + 13 * x + 29 * y), 255);
  });
}

// While alive, scenes load with CLPT_ALL_FEATURES=1 (host/scene/pack.h): every kernel feature on.
// The equivalence tests use it so that the renders they compare run the same kernel (the same
// sample streams) whatever features each scene has, and the tests build one program instead of
// one per feature set.
struct AllFeatures {
  AllFeatures() { setenv("CLPT_ALL_FEATURES", "1", 1); }
  ~AllFeatures() { unsetenv("CLPT_ALL_FEATURES"); }
};

clpt_scene load_scene(const GltfBuilder& b) {
  const std::string js = b.json();
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_memory(fixture().ctx, js.data(), js.size(), nullptr, "textured", &s), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  return s;
}

// Mean RGBA per pixel (alpha = coverage).
std::vector<float> render(const GltfBuilder& b, uint32_t spp, uint32_t max_depth, float background = 0.0f,
                          uint32_t seed = 1, uint32_t size = kSize) {
  clpt_scene s = load_scene(b);
  if (!s) return {};
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = size;
  rs.seed = seed;
  rs.max_depth = max_depth;
  rs.background[0] = rs.background[1] = rs.background[2] = background;
  clpt_renderer r = nullptr;
  EXPECT_EQ(clpt_renderer_create(fixture().ctx, s, fixture().device, &rs, &r), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  std::vector<float> mean;
  if (r) {
    EXPECT_EQ(clpt_renderer_render(r, spp), CLPT_OK) << clpt_renderer_last_error(r);
    std::vector<float> sums(size_t(size) * size * 4);
    std::vector<uint32_t> counts(size_t(size) * size);
    EXPECT_EQ(clpt_renderer_read_sums(r, sums.data(), counts.data(), counts.size()), CLPT_OK);
    mean.resize(sums.size());
    for (size_t i = 0; i < sums.size(); ++i) mean[i] = counts[i / 4] ? sums[i] / counts[i / 4] : 0.0f;
    clpt_renderer_release(r);
  }
  clpt_scene_release(s);
  return mean;
}

float srgb(uint8_t c) { return float(clpt::srgb_to_linear(c / 255.0)); }

// ---- A host reference sampler for the emission-only checks ----
enum Wrap { kRepeat, kClamp, kMirror };
int wrap(int i, int n, Wrap m) {
  if (m == kClamp) return std::clamp(i, 0, n - 1);
  if (m == kMirror) {
    int p = ((i % (2 * n)) + 2 * n) % (2 * n);
    return p < n ? p : 2 * n - 1 - p;
  }
  return ((i % n) + n) % n;
}

glm::vec3 texel(const Image8& im, int x, int y) {
  const uint8_t* p = &im.rgba[(size_t(y) * im.w + x) * 4];
  return {srgb(p[0]), srgb(p[1]), srgb(p[2])};
}

glm::vec3 sample_nearest(const Image8& im, glm::vec2 uv, Wrap ws, Wrap wt) {
  return texel(im, wrap(int(std::floor(uv.x * im.w)), im.w, ws), wrap(int(std::floor(uv.y * im.h)), im.h, wt));
}

glm::vec3 sample_linear(const Image8& im, glm::vec2 uv, Wrap ws, Wrap wt) {
  const float fx = uv.x * im.w - 0.5f, fy = uv.y * im.h - 0.5f;
  const int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
  const float ax = fx - x0, ay = fy - y0;
  auto t = [&](int x, int y) { return texel(im, wrap(x, im.w, ws), wrap(y, im.h, wt)); };
  return glm::mix(glm::mix(t(x0, y0), t(x0 + 1, y0), ax), glm::mix(t(x0, y0 + 1), t(x0 + 1, y0 + 1), ax), ay);
}

// Compares every pixel whose whole footprint maps into one texel (nearest) or one bilinear cell
// (linear: the box average of a bilinear function is its value at the box centre) with the host
// sampler at the pixel centre. Nearest pixels are constant, so exact; linear ones are estimated
// from `spp` jittered samples, so they get a tolerance from the spread of the function over the
// pixel. Returns the number of pixels compared.
int compare_emission(const std::vector<float>& img, const Image8& im, bool linear, Wrap ws, Wrap wt,
                     const std::function<glm::vec2(glm::vec2)>& uv_of_world, float scale = 1.0f,
                     uint32_t spp = 1) {
  int compared = 0;
  for (uint32_t py = 0; py < kSize; ++py)
    for (uint32_t px = 0; px < kSize; ++px) {
      // The cell of each footprint corner (slightly inside, so a shared edge does not count).
      auto cell = [&](float fx, float fy) {
        glm::vec2 uv = uv_of_world(world_at(fx, fy));
        const float off = linear ? 0.5f : 0.0f;
        return glm::ivec2(int(std::floor(uv.x * im.w - off)), int(std::floor(uv.y * im.h - off)));
      };
      const float e = 0.02f;
      const glm::ivec2 c0 = cell(px + e, py + e);
      if (cell(px + 1 - e, py + e) != c0 || cell(px + e, py + 1 - e) != c0 || cell(px + 1 - e, py + 1 - e) != c0)
        continue;
      const glm::vec2 uv = uv_of_world(world_at(px + 0.5f, py + 0.5f));
      const glm::vec3 want = scale * (linear ? sample_linear(im, uv, ws, wt) : sample_nearest(im, uv, ws, wt));
      glm::vec3 lo = want, hi = want;
      if (linear)
        for (int k = 0; k < 4; ++k) {
          const glm::vec3 v = scale * sample_linear(im, uv_of_world(world_at(px + float(k % 2), py + float(k / 2))), ws, wt);
          lo = glm::min(lo, v), hi = glm::max(hi, v);
        }
      // 4 σ of the mean of `spp` uniform samples over a range r: σ ≤ r / sqrt(12 spp).
      const glm::vec3 noise = (hi - lo) * (4.0f / std::sqrt(12.0f * float(spp)));
      const float* got = &img[(size_t(py) * kSize + px) * 4];
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(got[c], want[c], 2e-3f * (want[c] + 0.01f) + noise[c])
            << "pixel " << px << "," << py << " channel " << c << " uv " << uv.x << "," << uv.y;
      ++compared;
    }
  return compared;
}

// An emission-only scene: black base, emissive factor `scale`, texture 0 = `im` with `sampler`.
GltfBuilder emissive_scene(const Image8& im, const std::string& sampler, const UvRange& r,
                           const std::string& info = "", float scale = 1.0f) {
  GltfBuilder b = view_scene();
  b.image_uris.push_back(im.uri());
  b.samplers.push_back(sampler);
  b.textures.push_back({0, 0});
  GltfMaterial m;
  m.base[0] = m.base[1] = m.base[2] = 0.0f;
  m.emissive[0] = m.emissive[1] = m.emissive[2] = 1.0f;
  m.emissive_strength = scale;
  m.emissive_texture = 0;
  m.emissive_info = info;
  b.materials.push_back(m);
  b.meshes.push_back(view_quad(r));
  return b;
}

constexpr const char* kNearest = "{\"magFilter\":9728,\"minFilter\":9728}";
constexpr const char* kLinear = "{\"magFilter\":9729,\"minFilter\":9729}";

// ---- Texels, sRGB, filters ----

TEST(TexturedRender, CheckerShowsItsTexelsAfterSrgbDecoding) {
  REQUIRE_DEVICE();
  const Image8 im = distinct_4x4();
  const UvRange r;
  const std::vector<float> img = render(emissive_scene(im, kNearest, r, "", 2.0f), 4, 0);
  ASSERT_FALSE(img.empty());
  const int n = compare_emission(img, im, false, kRepeat, kRepeat, [&](glm::vec2 p) { return r.at(p); }, 2.0f);
  EXPECT_GT(n, 500) << "most pixels lie inside one texel";
}

// The renderer's stats count the texture memory on the device: at least the 4×4 RGBA8 texels of a
// textured scene, nothing for the untextured default scene.
TEST(TexturedRender, StatsCountTheTextureBytes) {
  REQUIRE_DEVICE();
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = 8;
  clpt_scene textured = load_scene(emissive_scene(distinct_4x4(), kNearest, UvRange(), "", 2.0f));
  clpt_scene plain = nullptr;
  ASSERT_NE(textured, nullptr);
  ASSERT_EQ(clpt_scene_load_default(fixture().ctx, &plain), CLPT_OK);
  for (clpt_scene s : {textured, plain}) {
    clpt_renderer r = nullptr;
    ASSERT_EQ(clpt_renderer_create(fixture().ctx, s, fixture().device, &rs, &r), CLPT_OK)
        << clpt_context_last_error(fixture().ctx);
    clpt_render_stats st;
    ASSERT_EQ(clpt_renderer_get_stats(r, &st), CLPT_OK);
    if (s == textured) EXPECT_GE(st.device_bytes_textures, 4u * 4u * 4u);
    else EXPECT_EQ(st.device_bytes_textures, 0u);
    EXPECT_GT(st.device_bytes_bvh, 0u);
    clpt_renderer_release(r);
  }
  clpt_scene_release(textured);
  clpt_scene_release(plain);
}

TEST(TexturedRender, LinearFilteringBlendsDecodedTexels) {
  REQUIRE_DEVICE();
  const Image8 im = distinct_4x4();
  const UvRange r;
  const std::vector<float> img = render(emissive_scene(im, kLinear, r), 16, 0);
  ASSERT_FALSE(img.empty());
  const int n = compare_emission(img, im, true, kRepeat, kRepeat, [&](glm::vec2 p) { return r.at(p); }, 1.0f, 16);
  EXPECT_GT(n, 500);
  // Between two texels of values 0 and 255 the bilinear middle is 0.5 after decoding (decoding
  // after filtering would give srgb(127.5) = 0.21).
  const Image8 two = make_image(2, 1, [](int x, int) { return glm::u8vec4(x ? 255 : 0, 0, 0, 255); });
  const UvRange half{0.25f, 0.75f, 0.0f, 1.0f};  // texel centres at the quad's edges
  const std::vector<float> mid = render(emissive_scene(two, "{\"wrapS\":33071}", half), 4, 0);
  ASSERT_FALSE(mid.empty());
  const float centre = 0.5f * (mid[(16 * kSize + 15) * 4] + mid[(16 * kSize + 16) * 4]);
  EXPECT_NEAR(centre, 0.5f, 0.02f);
}

TEST(TexturedRender, SixteenBitTexelsDecodeWithTheFormula) {
  REQUIRE_DEVICE();
  const std::vector<uint16_t> px = {1000, 30000, 65535};
  GltfBuilder b = emissive_scene(distinct_4x4(), kNearest, UvRange{});
  b.image_uris[0] = clpt_test::data_uri("image/png", clpt_test::encode_png16(1, 1, 3, px));
  const std::vector<float> img = render(b, 2, 0);
  ASSERT_FALSE(img.empty());
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(img[(5 * kSize + 7) * 4 + size_t(c)], clpt::srgb_to_linear(px[size_t(c)] / 65535.0), 2e-5);
}

// ---- Wrap modes, texture transform, second UV set ----

TEST(TexturedRender, WrapModesRepeatMirrorClamp) {
  REQUIRE_DEVICE();
  const Image8 im = distinct_4x4();
  const UvRange wide{-1.0f, 2.0f, -1.0f, 2.0f};  // three periods each way
  auto uv = [&](glm::vec2 p) { return wide.at(p); };
  struct Case {
    const char* sampler;
    Wrap s, t;
  } cases[] = {{"{\"magFilter\":9728,\"wrapS\":33648,\"wrapT\":33071}", kMirror, kClamp},
               {"{\"magFilter\":9728}", kRepeat, kRepeat},
               {"{\"magFilter\":9728,\"wrapS\":33071,\"wrapT\":33648}", kClamp, kMirror}};
  for (const Case& c : cases) {
    const std::vector<float> img = render(emissive_scene(im, c.sampler, wide), 2, 0);
    ASSERT_FALSE(img.empty());
    EXPECT_GT(compare_emission(img, im, false, c.s, c.t, uv), 300) << c.sampler;
  }
  // Mirroring in one sentence: half a texel left of u = 1 (x = 0.5) looks like half a texel right.
  const std::vector<float> img = render(emissive_scene(im, cases[0].sampler, wide), 2, 0);
  auto column = [](float x) { return uint32_t((x / (kTan * 3.0f) + 1.0f) * 0.5f * kSize); };
  const uint32_t left = column(0.375f), right = column(0.625f);
  ASSERT_LT(left, right);
  for (uint32_t y = 2; y < kSize; y += 5)
    EXPECT_EQ(img[(y * kSize + left) * 4], img[(y * kSize + right) * 4]) << y;
}

TEST(TexturedRender, TextureTransformMovesTheChecker) {
  REQUIRE_DEVICE();
  const Image8 im = distinct_4x4();
  const UvRange r;
  // KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) uv, R = [[c, s], [−s, c]].
  const float off[2] = {0.25f, 0.1f}, rot = 0.5f, sc[2] = {1.5f, 0.75f};
  const std::string info = ",\"extensions\":{\"KHR_texture_transform\":{\"offset\":[0.25,0.1],"
                           "\"rotation\":0.5,\"scale\":[1.5,0.75]}}";
  GltfBuilder b = emissive_scene(im, kNearest, r, info);
  b.extensions_used.push_back("KHR_texture_transform");
  const std::vector<float> img = render(b, 2, 0);
  ASSERT_FALSE(img.empty());
  auto uv = [&](glm::vec2 p) {
    const glm::vec2 t = r.at(p);
    const float c = std::cos(rot), s = std::sin(rot);
    return glm::vec2(c * sc[0] * t.x + s * sc[1] * t.y + off[0], -s * sc[0] * t.x + c * sc[1] * t.y + off[1]);
  };
  EXPECT_GT(compare_emission(img, im, false, kRepeat, kRepeat, uv), 300);
  // The plain offset by one texel moves the checker by a quarter of the quad.
  GltfBuilder shifted = emissive_scene(im, kNearest, r, ",\"extensions\":{\"KHR_texture_transform\":{\"offset\":[0.25,0]}}");
  const std::vector<float> a = render(shifted, 2, 0);
  EXPECT_GT(compare_emission(a, im, false, kRepeat, kRepeat,
                             [&](glm::vec2 p) { return r.at(p) + glm::vec2(0.25f, 0.0f); }),
            500);
}

TEST(TexturedRender, SecondUvSetThroughTexCoord) {
  REQUIRE_DEVICE();
  const Image8 im = distinct_4x4();
  const UvRange r, flipped{1.0f, 0.0f, 1.0f, 0.0f};
  GltfBuilder b = emissive_scene(im, kNearest, r, ",\"texCoord\":1");
  const GltfMesh q1 = view_quad(flipped);
  b.meshes[0].uvs1 = q1.uvs;
  const std::vector<float> img = render(b, 2, 0);
  ASSERT_FALSE(img.empty());
  EXPECT_GT(compare_emission(img, im, false, kRepeat, kRepeat, [&](glm::vec2 p) { return flipped.at(p); }), 500);
}

// ---- Mip maps: a minified checker averages in linear light ----

TEST(TexturedRender, MipMapsAverageMinifiedCheckerInLinearLight) {
  REQUIRE_DEVICE();
  // 64² texels of 1-texel checks (0 / 255) repeated 16 times across the quad: about 32 texels a
  // pixel. With mip maps every pixel is close to the linear average 0.5; without (minFilter
  // LINEAR) single samples alias between 0 and 1.
  const Image8 im = make_image(64, 64, [](int x, int y) {
    const uint8_t v = ((x + y) % 2) ? 255 : 0;
    return glm::u8vec4(v, v, v, 255);
  });
  const UvRange r{0.0f, 16.0f, 0.0f, 16.0f};
  double spread[2] = {0.0, 0.0};
  for (int mips = 0; mips < 2; ++mips) {
    const std::vector<float> img = render(emissive_scene(im, mips ? "{}" : "{\"minFilter\":9729}", r), 1, 0);
    ASSERT_FALSE(img.empty());
    for (size_t p = 0; p < kSize * kSize; ++p) spread[mips] = std::max(spread[mips], double(std::fabs(img[p * 4] - 0.5f)));
  }
  EXPECT_LT(spread[1], 0.05) << "mip mapped: every pixel near the linear mean";
  EXPECT_GT(spread[0], 0.3) << "without mip maps one sample a pixel aliases";
}

// ---- Material inputs as equivalences ----

// A lit diffuse-and-glossy quad: sun at 0.5 rad, grey sky, two bounces.
GltfBuilder lit_scene(const GltfMaterial& m, const GltfMesh& q) {
  GltfBuilder b = view_scene();
  b.sun = true;
  b.sun_rot_x = 0.5f;
  b.sun_intensity = 2.0f;
  b.materials.push_back(m);
  b.meshes.push_back(q);
  return b;
}

void expect_same_image(const std::vector<float>& a, const std::vector<float>& b, float rel, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  ASSERT_FALSE(a.empty()) << what;
  int bad = 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::fabs(a[i] - b[i]) > rel * (std::fabs(b[i]) + 1e-3f) && bad++ < 5)
      ADD_FAILURE() << what << ": pixel " << i / 4 << " channel " << i % 4 << ": " << a[i] << " vs " << b[i];
}

TEST(TexturedRender, TexturesAndColor0MultiplyTheFactors) {
  REQUIRE_DEVICE();
  const AllFeatures all;
  const UvRange r;
  // Reference: factors only.
  GltfMaterial plain;
  plain.base[0] = srgb(200) * 0.5f, plain.base[1] = srgb(100) * 0.5f, plain.base[2] = srgb(50) * 0.5f;
  plain.metallic = 0.4f * 1.0f;
  plain.roughness = 0.8f * (128.0f / 255.0f);
  const std::vector<float> want = render(lit_scene(plain, view_quad(r)), 4, 2, 0.3f);

  // baseColor = factor × texture (sRGB); metallic × B, roughness × G (linear).
  GltfBuilder tex;
  GltfMaterial m;
  m.base[0] = m.base[1] = m.base[2] = 0.5f;
  m.metallic = 0.4f;
  m.roughness = 0.8f;
  m.base_texture = 0;
  m.mr_texture = 1;
  tex = lit_scene(m, view_quad(r));
  tex.image_uris.push_back(make_image(1, 1, [](int, int) { return glm::u8vec4(200, 100, 50, 255); }).uri());
  tex.image_uris.push_back(make_image(1, 1, [](int, int) { return glm::u8vec4(7, 128, 255, 255); }).uri());
  tex.textures = {{0, -1}, {1, -1}};
  expect_same_image(render(tex, 4, 2, 0.3f), want, 2e-3f, "base colour and metallicRoughness textures");

  // One image in both roles: decoded from sRGB as base colour, linearly as metallicRoughness.
  GltfMaterial both_plain = plain;
  both_plain.base[0] = srgb(200) * 0.5f, both_plain.base[1] = srgb(128) * 0.5f, both_plain.base[2] = srgb(255) * 0.5f;
  GltfBuilder both = tex;
  both.materials[0].mr_texture = 0;
  both.image_uris[0] = make_image(1, 1, [](int, int) { return glm::u8vec4(200, 128, 255, 255); }).uri();
  expect_same_image(render(both, 4, 2, 0.3f), render(lit_scene(both_plain, view_quad(r)), 4, 2, 0.3f), 2e-3f,
                    "one image as colour and as data");

  // COLOR_0 (linear) multiplies the base colour.
  GltfMaterial half = plain;
  half.base[0] = half.base[1] = half.base[2] = 1.0f;
  GltfMesh q = view_quad(r);
  for (int v = 0; v < 4; ++v) q.colors.insert(q.colors.end(), {plain.base[0], plain.base[1], plain.base[2], 1.0f});
  expect_same_image(render(lit_scene(half, q), 4, 2, 0.3f), want, 2e-3f, "COLOR_0");
}

TEST(TexturedRender, NormalMapTiltsTheShadingLikeTheNormalItEncodes) {
  REQUIRE_DEVICE();
  const AllFeatures all;
  const UvRange r;
  for (float scale : {1.0f, 0.5f}) {
    // The normal map's constant texel encodes n = normalize(0.35, 0.3, 1) in tangent space; with
    // TANGENT +X and the bitangent +Y (the image's up) that is the same world vector.
    const glm::vec3 n = glm::normalize(glm::vec3(0.35f, 0.3f, 1.0f));
    const glm::u8vec4 c(uint8_t(std::lround((n.x * 0.5f + 0.5f) * 255)), uint8_t(std::lround((n.y * 0.5f + 0.5f) * 255)),
                        uint8_t(std::lround((n.z * 0.5f + 0.5f) * 255)), 255);
    const glm::vec3 decoded = glm::vec3(c) / 255.0f * 2.0f - 1.0f;
    const glm::vec3 want_n = glm::normalize(decoded * glm::vec3(scale, scale, 1.0f));
    GltfMaterial m;
    m.roughness = 0.6f;
    GltfMesh tilted = view_quad(r);
    for (size_t i = 0; i < tilted.normals.size(); i += 3)
      tilted.normals[i] = want_n.x, tilted.normals[i + 1] = want_n.y, tilted.normals[i + 2] = want_n.z;
    const std::vector<float> want = render(lit_scene(m, tilted), 4, 1);

    GltfMaterial mapped = m;
    mapped.normal_texture = 0;
    mapped.normal_scale = scale;
    for (int generated = 0; generated < 2; ++generated) {
      GltfMesh q = view_quad(r);
      if (!generated)
        for (int v = 0; v < 4; ++v) q.tangents.insert(q.tangents.end(), {1, 0, 0, 1});
      GltfBuilder b = lit_scene(mapped, q);
      b.image_uris.push_back(make_image(1, 1, [&](int, int) { return c; }).uri());
      b.textures.push_back({0, -1});
      expect_same_image(render(b, 4, 1), want, 5e-3f, generated ? "normal map, generated tangents" : "normal map, TANGENT");
    }
    // And it does tilt: the flat quad renders differently.
    const std::vector<float> flat = render(lit_scene(m, view_quad(r)), 4, 1);
    EXPECT_GT(std::fabs(flat[(16 * kSize + 16) * 4] - want[(16 * kSize + 16) * 4]), 0.01f * want[(16 * kSize + 16) * 4]);
  }
}

// ---- Alpha and sidedness ----

float mean_alpha(const std::vector<float>& img) {
  double a = 0.0;
  for (size_t p = 0; p < img.size() / 4; ++p) a += img[p * 4 + 3];
  return float(a / double(img.size() / 4));
}

TEST(TexturedRender, MaskCutsOutWhereAlphaIsBelowTheCutoff) {
  REQUIRE_DEVICE();
  const UvRange r;
  // Texture alpha: left half 0, right half 255 → the background (0.25) shows on the left.
  const Image8 im = make_image(2, 1, [](int x, int) { return glm::u8vec4(255, 255, 255, x ? 255 : 0); });
  GltfBuilder b = emissive_scene(im, kNearest, r);
  b.materials[0].alpha_mode = "MASK";
  b.materials[0].base_texture = 0;
  const std::vector<float> img = render(b, 4, 0, 0.25f);
  ASSERT_FALSE(img.empty());
  for (uint32_t y = 0; y < kSize; y += 3) {
    const float* left = &img[(y * kSize + 4) * 4];
    const float* right = &img[(y * kSize + kSize - 5) * 4];
    EXPECT_EQ(left[3], 0.0f) << y;
    EXPECT_NEAR(left[0], 0.25f, 1e-6f) << y;
    EXPECT_EQ(right[3], 1.0f) << y;
    EXPECT_NEAR(right[0], 1.0f, 1e-5f) << y;
  }
  // The factor's alpha against the cutoff: 0.4 < 0.5 invisible, 0.6 visible; cutoff 0.3 shows 0.4.
  for (float a : {0.4f, 0.6f}) {
    GltfBuilder f = emissive_scene(im, kNearest, r);
    f.materials[0].alpha_mode = "MASK";
    f.materials[0].base[3] = a;
    EXPECT_EQ(mean_alpha(render(f, 2, 0)), a > 0.5f ? 1.0f : 0.0f) << a;
    f.materials[0].alpha_cutoff = 0.3f;
    EXPECT_EQ(mean_alpha(render(f, 2, 0)), 1.0f) << a;
  }
}

TEST(TexturedRender, BlendAtHalfAlphaCoversHalf) {
  REQUIRE_DEVICE();
  const UvRange r;
  GltfBuilder b = emissive_scene(distinct_4x4(), kNearest, r);
  b.materials[0].alpha_mode = "BLEND";
  b.materials[0].base[3] = 0.5f;
  const std::vector<float> img = render(b, 16, 0, 0.0f);
  ASSERT_FALSE(img.empty());
  // 32² pixels × 16 samples, each kept with probability 0.5: σ of the mean = 0.5 / 128.
  EXPECT_NEAR(mean_alpha(img), 0.5f, 5.0f * 0.5f / 128.0f);
  // Alpha 0.25 through the texture's alpha channel.
  const Image8 quarter = make_image(1, 1, [](int, int) { return glm::u8vec4(255, 255, 255, 64); });
  GltfBuilder t = emissive_scene(quarter, kNearest, r);
  t.materials[0].alpha_mode = "BLEND";
  t.materials[0].base_texture = 0;
  EXPECT_NEAR(mean_alpha(render(t, 16, 0, 0.0f)), 64.0f / 255.0f, 5.0f * 0.5f / 128.0f);
}

TEST(TexturedRender, SingleSidedQuadIsInvisibleFromBehind) {
  REQUIRE_DEVICE();
  const UvRange r;
  for (int double_sided = 0; double_sided < 2; ++double_sided) {
    GltfBuilder b = emissive_scene(distinct_4x4(), kNearest, r);
    b.meshes[0] = view_quad(r, 0, false);  // its front faces away from the camera
    b.materials[0].double_sided = double_sided != 0;
    b.materials[0].emissive[0] = 0.0f;  // no emission: only coverage matters
    EXPECT_EQ(mean_alpha(render(b, 2, 0)), double_sided ? 1.0f : 0.0f) << double_sided;
    // Seen from the front it is visible either way.
    b.meshes[0] = view_quad(r, 0, true);
    EXPECT_EQ(mean_alpha(render(b, 2, 0)), 1.0f) << double_sided;
  }
}

// A floor (y = −1, facing up) under a sun from straight above, an occluder quad at y = 0 between
// them, the camera between the two looking down at the floor; returns the mean floor radiance in
// the image centre. Shadow rays run from the floor up: they see the occluder's front when it faces
// the floor and its back when it faces the sun.
float shadowed_floor(const GltfMaterial& occluder, bool occluder_faces_floor, bool with_occluder) {
  GltfBuilder b;
  b.camera = true;
  b.cam_pos[0] = 0.0f, b.cam_pos[1] = -0.5f, b.cam_pos[2] = 0.0f;
  b.cam_rot_x = -1.5707963f;  // looking straight down
  b.cam_yfov = 0.5f;
  b.sun = true;
  b.sun_rot_x = -1.5707963f;  // light travels −Y
  b.sun_intensity = 1.0f;
  GltfMaterial floor_m;
  b.materials.push_back(floor_m);
  b.materials.push_back(occluder);
  GltfMesh floor_q;
  floor_q.positions = {-5, -1, 5, 5, -1, 5, 5, -1, -5, -5, -1, -5};
  floor_q.normals = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
  floor_q.indices = {0, 1, 2, 0, 2, 3};
  b.meshes.push_back(floor_q);
  if (with_occluder) {
    GltfMesh occ = floor_q;
    for (size_t i = 1; i < occ.positions.size(); i += 3) occ.positions[i] = 0.0f;
    if (occluder_faces_floor) {
      occ.indices = {0, 2, 1, 0, 3, 2};
      for (size_t i = 1; i < occ.normals.size(); i += 3) occ.normals[i] = -1.0f;
    }
    occ.uvs = {0, 1, 1, 1, 1, 0, 0, 0};
    occ.material = 1;
    b.meshes.push_back(occ);
  }
  const std::vector<float> img = render(b, 16, 1);
  double sum = 0.0;
  for (uint32_t y = 8; y < 24; ++y)
    for (uint32_t x = 8; x < 24; ++x) sum += img[(y * kSize + x) * 4 + 1];
  return float(sum / 256.0);
}

TEST(TexturedRender, ShadowRaysHonourSidednessMaskAndBlend) {
  REQUIRE_DEVICE();
  const AllFeatures all;
  GltfMaterial occ;
  const float lit = shadowed_floor(occ, true, false);
  ASSERT_GT(lit, 0.01f);
  // Double-sided opaque occluder: full shadow either way round.
  EXPECT_EQ(shadowed_floor(occ, true, true), 0.0f);
  EXPECT_EQ(shadowed_floor(occ, false, true), 0.0f);
  // Single-sided: a shadow ray that meets its back passes (the same rule as for camera and BSDF
  // rays, so light sampling and BSDF sampling agree on what is visible).
  occ.double_sided = false;
  EXPECT_EQ(shadowed_floor(occ, true, true), 0.0f);
  EXPECT_NEAR(shadowed_floor(occ, false, true), lit, 1e-4f * lit);
  // MASK below the cutoff: no shadow. BLEND at alpha 0.5: half the shadow rays pass.
  occ.double_sided = true;
  occ.alpha_mode = "MASK";
  occ.base[3] = 0.2f;
  EXPECT_NEAR(shadowed_floor(occ, true, true), lit, 1e-4f * lit);
  occ.alpha_mode = "BLEND";
  occ.base[3] = 0.5f;
  EXPECT_NEAR(shadowed_floor(occ, true, true) / lit, 0.5f, 0.05f);
}

// ---- The shared scenes ----

// Renders a shared scene at 64² (each pixel = a 4×4 block of the 256² Cycles reference, box
// filters both) and compares block means, leaving out the brightest 1 % (sub-pixel sun highlights
// dominate the energy, see references/README.md).
struct SharedResult {
  double ratio = 0.0;    // mean of ours / mean of the reference over the compared pixels
  double rel_mse = 0.0;  // over the compared pixels
  bool finite = true;
};

SharedResult compare_shared(const std::string& scene_file, const std::string& reference, uint32_t spp) {
  SharedResult out;
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_file(fixture().ctx, scene_file.c_str(), &s), CLPT_OK) << clpt_context_last_error(fixture().ctx);
  if (!s) return out;
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = 64;
  rs.max_depth = 65;
  clpt_renderer r = nullptr;
  EXPECT_EQ(clpt_renderer_create(fixture().ctx, s, fixture().device, &rs, &r), CLPT_OK);
  std::vector<float> img(64 * 64 * 4);
  if (r) {
    EXPECT_EQ(clpt_renderer_render(r, spp), CLPT_OK);
    clpt_renderer_read_linear(r, img.data(), img.size());
    clpt_renderer_release(r);
  }
  clpt_scene_release(s);
  for (float v : img) out.finite = out.finite && std::isfinite(v);
  if (reference.empty() || !clpt_test::file_exists(reference)) return out;
  const clpt::Image ref = clpt::load_exr(reference);
  EXPECT_EQ(ref.width, 256u);
  std::vector<float> down(64 * 64 * 3, 0.0f), lum(64 * 64, 0.0f);
  for (uint32_t y = 0; y < 256; ++y)
    for (uint32_t x = 0; x < 256; ++x)
      for (int c = 0; c < 3; ++c) down[((y / 4) * 64 + x / 4) * 3 + c] += ref.rgba[(y * 256 + x) * 4 + c] / 16.0f;
  for (size_t p = 0; p < lum.size(); ++p) {
    lum[p] = down[p * 3] + down[p * 3 + 1] + down[p * 3 + 2];
    lum[p] = std::max(lum[p], img[p * 4] + img[p * 4 + 1] + img[p * 4 + 2]);
  }
  std::vector<float> sorted = lum;
  std::sort(sorted.begin(), sorted.end());
  const float cut = sorted[sorted.size() * 99 / 100];
  double a = 0.0, b = 0.0, e = 0.0;
  size_t n = 0;
  for (size_t p = 0; p < lum.size(); ++p) {
    if (lum[p] >= cut) continue;
    for (int c = 0; c < 3; ++c) {
      const double x = img[p * 4 + size_t(c)], y = down[p * 3 + size_t(c)];
      a += x;
      b += y;
      e += (x - y) * (x - y) / (y * y + 1e-2);
      ++n;
    }
  }
  out.ratio = a / b;
  out.rel_mse = e / double(n);
  return out;
}

TEST(TexturedRender, SharedScenesRenderWithTheirTextures) {
  REQUIRE_DEVICE();
  const std::string scenes = clpt_test::shared_dir() + "/scenes/", refs = clpt_test::shared_dir() + "/references/";
  if (!clpt_test::file_exists(scenes + "DamagedHelmet/DamagedHelmet.cam.gltf"))
    GTEST_SKIP() << "shared scenes not found under " << clpt_test::shared_dir();
  struct Case {
    const char* scene;
    const char* reference;  // "" = none
    double ratio_lo, ratio_hi, max_rel_mse;
  } cases[] = {
      // Tolerances hold the glTF BRDF vs Cycles' Principled BSDF differences measured at 256²
      // (tests/bench/RESULTS.md) plus 64-spp noise; a factor-only or wrongly decoded texture misses
      // them by far (the helmet rendered as a white blob was 3x too bright).
      {"DamagedHelmet/DamagedHelmet.cam.gltf", "DamagedHelmet/cycles_2048spp.exr", 0.90, 1.20, 0.05},
      {"WaterBottle/PF_WaterBottle_MR.cam.gltf", "WaterBottle/cycles_2048spp.exr", 0.95, 1.06, 0.01},
      {"Suzanne/Suzanne.cam.gltf", "Suzanne/cycles_2048spp.exr", 0.95, 1.08, 0.01},
      {"RoughnessSpheresGrid/PBR_RoughnessLevels_Grid.cam.gltf", "RoughnessSpheresGrid/cycles_2048spp.exr", 0.95,
       1.06, 0.01},
      {"MetalRoughSpheresGrid/PBR_RoughnessMetallicLevels.cam.gltf", "", 0, 0, 0},
  };
  for (const Case& c : cases) {
    if (!clpt_test::file_exists(scenes + c.scene)) {  // a partial copy of the shared folder
      std::printf("%-60s skipped: not found under %s\n", c.scene, scenes.c_str());
      continue;
    }
    const SharedResult r = compare_shared(scenes + c.scene, c.reference[0] ? refs + c.reference : "", c.reference[0] ? 32 : 4);
    EXPECT_TRUE(r.finite) << c.scene;
    std::printf("%-60s mean ratio %.4f  relMSE %.3e\n", c.scene, r.ratio, r.rel_mse);
    if (!c.reference[0] || !clpt_test::file_exists(refs + c.reference)) continue;
    EXPECT_GT(r.ratio, c.ratio_lo) << c.scene;
    EXPECT_LT(r.ratio, c.ratio_hi) << c.scene;
    EXPECT_LT(r.rel_mse, c.max_rel_mse) << c.scene;
  }
}

}  // namespace
