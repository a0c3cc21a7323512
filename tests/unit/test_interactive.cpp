// The C API's interactive changes (what `clpt view` uses): the scene's camera list, and camera,
// film size, max depth, background and sun set on a live renderer. Each setter must clear the film
// and give exactly the film a fresh renderer with that setting renders (one sample per launch, so
// both sum in the same order); bad arguments must change nothing.
#include <cmath>
#include <cstring>
#include <vector>

#include "gltf_builder.h"
#include "test_util.h"

namespace {

clpt_test::ApiFixture& fixture() { return clpt_test::api_fixture(); }
#define REQUIRE_DEVICE() CLPT_REQUIRE_API_DEVICE()

clpt_scene load_default() {
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_default(fixture().ctx, &s), CLPT_OK) << clpt_context_last_error(fixture().ctx);
  return s;
}

clpt_scene load_json(const std::string& json) {
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_memory(fixture().ctx, json.data(), json.size(), nullptr, "test", &s), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  return s;
}

clpt_renderer make_renderer(clpt_scene scene, uint32_t w, uint32_t h, uint32_t max_depth = 16,
                            float background = 0.0f) {
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = w;
  rs.height = h;
  rs.max_depth = max_depth;
  rs.samples_per_launch = 1;
  rs.background[0] = rs.background[1] = rs.background[2] = background;
  clpt_renderer r = nullptr;
  EXPECT_EQ(clpt_renderer_create(fixture().ctx, scene, fixture().device, &rs, &r), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  return r;
}

std::vector<float> film(clpt_renderer r, uint32_t spp) {
  EXPECT_EQ(clpt_renderer_render(r, spp), CLPT_OK) << clpt_renderer_last_error(r);
  uint32_t w = 0, h = 0;
  EXPECT_EQ(clpt_renderer_get_size(r, &w, &h), CLPT_OK);
  std::vector<float> sums(size_t(w) * h * 4);
  std::vector<uint32_t> counts(size_t(w) * h);
  EXPECT_EQ(clpt_renderer_read_sums(r, sums.data(), counts.data(), counts.size()), CLPT_OK);
  for (uint32_t c : counts) EXPECT_EQ(c, spp);
  return sums;
}

uint32_t samples(clpt_renderer r) {
  uint32_t n = 0;
  EXPECT_EQ(clpt_renderer_sample_count(r, &n), CLPT_OK);
  return n;
}

// Two camera nodes, one the child of the other, and a third root: pre-order is 0, 1, 2.
const char* const kThreeCameras = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,2]}],
 "nodes":[{"camera":0,"translation":[0,0,5],"children":[1]},{"camera":1,"translation":[1,0,0]},
          {"camera":0,"translation":[0,2,0]}],
 "cameras":[{"type":"perspective","perspective":{"yfov":0.5,"znear":0.1}},
            {"type":"orthographic","orthographic":{"xmag":2,"ymag":1.5,"znear":0.1,"zfar":10}}]})";

TEST(SceneCameras, EveryCameraNodeInPreOrder) {
  clpt_scene s = load_json(kThreeCameras);
  ASSERT_NE(s, nullptr);
  ASSERT_EQ(clpt_scene_camera_count(s), 3u);
  clpt_camera c[3];
  for (uint32_t i = 0; i < 3; ++i) ASSERT_EQ(clpt_scene_get_camera(s, i, &c[i]), CLPT_OK);
  EXPECT_EQ(c[0].projection, CLPT_PROJECTION_PERSPECTIVE);
  EXPECT_FLOAT_EQ(c[0].yfov, 0.5f);
  EXPECT_FLOAT_EQ(c[0].position[2], 5.0f);
  EXPECT_EQ(c[1].projection, CLPT_PROJECTION_ORTHOGRAPHIC);
  EXPECT_FLOAT_EQ(c[1].ymag, 1.5f);
  EXPECT_FLOAT_EQ(c[1].position[0], 1.0f);  // the child inherits the parent's translation
  EXPECT_FLOAT_EQ(c[1].position[2], 5.0f);
  EXPECT_FLOAT_EQ(c[2].position[1], 2.0f);
  EXPECT_FLOAT_EQ(c[0].forward[2], -1.0f);  // glTF cameras look down −Z
  clpt_camera out;
  EXPECT_EQ(clpt_scene_get_camera(s, 3, &out), CLPT_ERROR_INVALID_ARGUMENT);
  clpt_scene_info info;
  ASSERT_EQ(clpt_scene_get_info(s, &info), CLPT_OK);
  EXPECT_EQ(info.has_camera, 1u);
  clpt_scene_release(s);
}

TEST(SceneCameras, DefaultCameraWhenTheFileHasNone) {
  clpt_test::GltfBuilder b;
  b.meshes.push_back({{0, 0, 0, 1, 0, 0, 0, 1, 0}, {}, {}, {}, {}, 4, {}, {0, 1, 2}, 0});
  b.materials.push_back({});
  clpt_scene s = load_json(b.json());
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(clpt_scene_camera_count(s), 1u);
  clpt_camera c;
  EXPECT_EQ(clpt_scene_get_camera(s, 0, &c), CLPT_OK);
  EXPECT_GT(c.yfov, 0.0f);
  clpt_scene_release(s);
}

TEST(Interactive, SetCameraResetsAndMatchesAFreshRenderer) {
  REQUIRE_DEVICE();
  clpt_scene s = load_default();
  clpt_renderer a = make_renderer(s, 24, 18), b = make_renderer(s, 24, 18);
  ASSERT_TRUE(a && b);
  clpt_camera original, moved, got;
  ASSERT_EQ(clpt_renderer_get_camera(a, &original), CLPT_OK);
  clpt_camera from_scene;
  ASSERT_EQ(clpt_scene_get_camera(s, 0, &from_scene), CLPT_OK);
  EXPECT_EQ(std::memcmp(&original, &from_scene, sizeof original), 0);
  const std::vector<float> original_film = film(a, 2);
  moved = original;
  moved.position[0] += 0.1f;
  moved.yfov *= 0.8f;
  ASSERT_EQ(clpt_renderer_set_camera(a, &moved), CLPT_OK) << clpt_renderer_last_error(a);
  EXPECT_EQ(samples(a), 0u);
  ASSERT_EQ(clpt_renderer_get_camera(a, &got), CLPT_OK);
  EXPECT_FLOAT_EQ(got.position[0], moved.position[0]);
  EXPECT_NE(film(a, 2), original_film);
  // Back to the scene's (axis-aligned) camera: the very film a fresh renderer makes.
  ASSERT_EQ(clpt_renderer_set_camera(a, &original), CLPT_OK);
  EXPECT_EQ(film(a, 3), film(b, 3));
  clpt_renderer_release(a);
  clpt_renderer_release(b);
  clpt_scene_release(s);
}

TEST(Interactive, BadCamerasChangeNothing) {
  REQUIRE_DEVICE();
  clpt_scene s = load_default();
  clpt_renderer r = make_renderer(s, 8, 8);
  ASSERT_TRUE(r);
  ASSERT_EQ(clpt_renderer_render(r, 1), CLPT_OK);
  clpt_camera good;
  ASSERT_EQ(clpt_renderer_get_camera(r, &good), CLPT_OK);
  std::vector<clpt_camera> bad(5, good);
  bad[0].position[1] = NAN;
  bad[1].forward[0] = bad[1].forward[1] = bad[1].forward[2] = 0.0f;
  std::memcpy(bad[2].up, bad[2].forward, sizeof bad[2].up);  // up parallel to forward
  bad[3].yfov = 3.2f;
  bad[4].projection = CLPT_PROJECTION_ORTHOGRAPHIC;
  bad[4].ymag = 0.0f;
  for (const clpt_camera& c : bad) {
    EXPECT_EQ(clpt_renderer_set_camera(r, &c), CLPT_ERROR_INVALID_ARGUMENT);
    EXPECT_STRNE(clpt_renderer_last_error(r), "");
  }
  EXPECT_EQ(clpt_renderer_set_camera(r, nullptr), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(samples(r), 1u);
  clpt_camera now;
  ASSERT_EQ(clpt_renderer_get_camera(r, &now), CLPT_OK);
  EXPECT_EQ(std::memcmp(&now, &good, sizeof now), 0);
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

TEST(Interactive, ResizeMatchesAFreshRendererOfThatSize) {
  REQUIRE_DEVICE();
  clpt_scene s = load_default();
  clpt_renderer a = make_renderer(s, 16, 16), b = make_renderer(s, 30, 20);
  ASSERT_TRUE(a && b);
  ASSERT_EQ(clpt_renderer_render(a, 2), CLPT_OK);
  ASSERT_EQ(clpt_renderer_resize(a, 30, 20), CLPT_OK) << clpt_renderer_last_error(a);
  uint32_t w = 0, h = 0;
  ASSERT_EQ(clpt_renderer_get_size(a, &w, &h), CLPT_OK);
  EXPECT_EQ(w, 30u);
  EXPECT_EQ(h, 20u);
  EXPECT_EQ(samples(a), 0u);
  EXPECT_EQ(film(a, 2), film(b, 2));  // the camera took the new aspect ratio
  // A bad size keeps the film, its size and its samples.
  EXPECT_EQ(clpt_renderer_resize(a, 0, 20), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(clpt_renderer_resize(a, 40000, 20), CLPT_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(clpt_renderer_get_size(a, &w, &h), CLPT_OK);
  EXPECT_EQ(w, 30u);
  EXPECT_EQ(samples(a), 2u);
  // Many resizes: each replaces the film (RAII buffers; a leak would show under ASan/LSan).
  for (uint32_t i = 1; i <= 20; ++i) ASSERT_EQ(clpt_renderer_resize(a, 8 + i, 4 + i), CLPT_OK);
  EXPECT_EQ(film(a, 1).size(), size_t(28) * 24 * 4);
  clpt_renderer_release(a);
  clpt_renderer_release(b);
  clpt_scene_release(s);
}

TEST(Interactive, MaxDepthAndBackgroundMatchFreshRenderers) {
  REQUIRE_DEVICE();
  clpt_scene s = load_default();
  clpt_renderer a = make_renderer(s, 16, 12);
  clpt_renderer depth1 = make_renderer(s, 16, 12, 1), bg = make_renderer(s, 16, 12, 1, 0.5f);
  ASSERT_TRUE(a && depth1 && bg);
  ASSERT_EQ(clpt_renderer_render(a, 1), CLPT_OK);
  ASSERT_EQ(clpt_renderer_set_max_depth(a, 1), CLPT_OK);
  EXPECT_EQ(samples(a), 0u);
  EXPECT_EQ(film(a, 2), film(depth1, 2));
  const float half[3] = {0.5f, 0.5f, 0.5f};
  ASSERT_EQ(clpt_renderer_set_background(a, half), CLPT_OK);
  EXPECT_EQ(film(a, 2), film(bg, 2));
  const float negative[3] = {0.5f, -1.0f, 0.5f};
  EXPECT_EQ(clpt_renderer_set_background(a, negative), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(clpt_renderer_set_max_depth(a, 5000), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(samples(a), 2u);
  clpt_renderer_release(a);
  clpt_renderer_release(depth1);
  clpt_renderer_release(bg);
  clpt_scene_release(s);
}

TEST(Interactive, SunOnlyWhereTheKernelHasOne) {
  REQUIRE_DEVICE();
  clpt_scene cornell = load_default();
  clpt_renderer r = make_renderer(cornell, 8, 8);
  ASSERT_TRUE(r);
  clpt_sun sun{};
  EXPECT_EQ(clpt_renderer_get_sun(r, &sun), CLPT_ERROR_UNSUPPORTED);
  sun.direction[1] = 1.0f;
  EXPECT_EQ(clpt_renderer_set_sun(r, &sun), CLPT_ERROR_UNSUPPORTED);
  clpt_renderer_release(r);
  clpt_scene_release(cornell);

  // A floor under a sun: moving the sun to the horizon darkens it; switching it off blackens it.
  clpt_test::GltfBuilder b;
  b.meshes.push_back({{-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1}, {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0}, {}, {}, {}, 4, {},
                      {0, 2, 1, 0, 3, 2}, 0});
  b.materials.push_back({});
  b.camera = true;
  b.cam_pos[1] = 2.0f;
  b.cam_rot_x = -0.6f;  // looking down at the floor's centre
  b.sun = true;
  b.sun_rot_x = -1.5707963f;  // light travelling down: the sun straight overhead
  b.sun_intensity = 2.0f;
  clpt_scene s = load_json(b.json());
  ASSERT_NE(s, nullptr);
  r = make_renderer(s, 8, 8, 1);
  ASSERT_TRUE(r);
  ASSERT_EQ(clpt_renderer_get_sun(r, &sun), CLPT_OK) << clpt_renderer_last_error(r);
  EXPECT_NEAR(sun.direction[1], 1.0f, 1e-5f);
  EXPECT_NEAR(sun.irradiance[0], 2.0f, 1e-5f);
  auto mean = [&](const std::vector<float>& f) {
    double m = 0;
    for (size_t i = 0; i < f.size(); i += 4) m += f[i];
    return m / (f.size() / 4);
  };
  const double overhead = mean(film(r, 2));
  EXPECT_GT(overhead, 0.0);
  clpt_sun low = sun;
  low.direction[0] = 1.0f;
  low.direction[1] = 0.2f;  // normalised by the API
  ASSERT_EQ(clpt_renderer_set_sun(r, &low), CLPT_OK);
  EXPECT_EQ(samples(r), 0u);
  ASSERT_EQ(clpt_renderer_get_sun(r, &sun), CLPT_OK);
  EXPECT_NEAR(std::sqrt(sun.direction[0] * sun.direction[0] + sun.direction[1] * sun.direction[1]), 1.0, 1e-5);
  const double grazing = mean(film(r, 2));
  EXPECT_LT(grazing, 0.5 * overhead);
  clpt_sun off = low;
  off.irradiance[0] = off.irradiance[1] = off.irradiance[2] = 0.0f;
  ASSERT_EQ(clpt_renderer_set_sun(r, &off), CLPT_OK);
  EXPECT_EQ(mean(film(r, 1)), 0.0);
  clpt_sun bad = low;
  bad.irradiance[2] = -1.0f;
  EXPECT_EQ(clpt_renderer_set_sun(r, &bad), CLPT_ERROR_INVALID_ARGUMENT);
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

}  // namespace

// CLPT_RENDER_SUN gives a scene without a directional light a sun: dark at first (the image is the
// sunless one), lit once clpt_renderer_set_sun gives it irradiance, without another kernel build.
TEST(Interactive, SunFlagAddsASunToASceneWithout) {
  REQUIRE_DEVICE();
  clpt_test::GltfBuilder b;
  b.meshes.push_back({{-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1}, {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0}, {}, {}, {}, 4, {},
                      {0, 2, 1, 0, 3, 2}, 0});
  b.materials.push_back({});
  b.camera = true;
  b.cam_pos[1] = 2.0f;
  b.cam_rot_x = -0.6f;
  clpt_scene s = load_json(b.json());
  ASSERT_NE(s, nullptr);
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = 8;
  rs.flags |= CLPT_RENDER_SUN;
  clpt_renderer r = nullptr;
  ASSERT_EQ(clpt_renderer_create(fixture().ctx, s, fixture().device, &rs, &r), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  clpt_sun sun{};
  ASSERT_EQ(clpt_renderer_get_sun(r, &sun), CLPT_OK) << "the flag gives the renderer a sun";
  EXPECT_EQ(sun.irradiance[0], 0.0f) << "which starts dark";
  std::vector<float> img(8 * 8 * 4);
  auto mean = [&] {
    EXPECT_EQ(clpt_renderer_render(r, 4), CLPT_OK) << clpt_renderer_last_error(r);
    EXPECT_EQ(clpt_renderer_read_linear(r, img.data(), img.size()), CLPT_OK);
    // Over the pixels the floor covers entirely (the view also sees past its edges).
    double m = 0.0;
    int n = 0;
    for (size_t i = 0; i < img.size(); i += 4)
      if (img[i + 3] == 1.0f) m += img[i], ++n;
    EXPECT_GT(n, 8);
    return n ? m / n : 0.0;
  };
  EXPECT_EQ(mean(), 0.0) << "no light yet: black";
  clpt_render_stats st0;
  clpt_renderer_get_stats(r, &st0);
  sun.direction[0] = 0.0f, sun.direction[1] = 1.0f, sun.direction[2] = 0.0f;
  sun.irradiance[0] = sun.irradiance[1] = sun.irradiance[2] = 2.0f;
  ASSERT_EQ(clpt_renderer_set_sun(r, &sun), CLPT_OK) << clpt_renderer_last_error(r);
  // A white Lambertian floor under a sun straight overhead: radiance E/π · albedo (1 … 0.8 for
  // the glTF default material's dielectric layer; rough, so close to Lambert).
  const double lit = mean();
  EXPECT_GT(lit, 0.4);
  EXPECT_LT(lit, 2.0 / 3.14159265 + 1e-3);
  clpt_render_stats st1;
  clpt_renderer_get_stats(r, &st1);
  EXPECT_STREQ(st0.build_options, st1.build_options) << "lighting the sun must not rebuild the kernel";
  clpt_renderer_release(r);
  clpt_scene_release(s);
}
