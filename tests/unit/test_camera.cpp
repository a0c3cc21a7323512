// Cameras: every camera of the file by index and name, and the thin lens.
//  - Camera names and order: the glTF camera's name, else its node's, in scene-graph pre-order.
//  - Thin lens focused on an emissive checker plane: every pixel's rays meet the plane in the same
//    footprint as the pinhole's, so the expected image is the pinhole's (per-pixel Welch t-test,
//    Šidák-corrected); focused elsewhere, the same light is spread (mean unchanged within 1 %) and the
//    checker's contrast drops.
//  - Bad lens parameters are refused naming the field.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "clpt/clpt.h"
#include "gltf_builder.h"
#include "png_util.h"
#include "test_util.h"
#include "zstats.h"

namespace {

using clpt_test::api_fixture;

clpt_scene load_json(const std::string& js, const char* name) {
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_memory(api_fixture().ctx, js.data(), js.size(), nullptr, name, &s), CLPT_OK)
      << clpt_context_last_error(api_fixture().ctx);
  return s;
}

// An emissive checker (64² texels, 8-texel checks, nearest filtering) on the z = 0 plane, 4 × 4
// units, seen from (0, 0, 3) looking down −Z with yfov 0.5 (the view covers ±0.76: the plane and the
// blur stay inside it).
std::string checker_scene() {
  const int n = 64, check = 8;
  std::vector<uint8_t> px(size_t(n) * n * 3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      for (int c = 0; c < 3; ++c) px[(size_t(y) * n + x) * 3 + c] = ((x / check + y / check) % 2) ? 255 : 0;
  clpt_test::GltfBuilder b;
  b.image_uris.push_back(clpt_test::data_uri("image/png", clpt_test::encode_png8(n, n, 3, px)));
  b.samplers.push_back("{\"magFilter\":9728,\"minFilter\":9728}");
  b.textures.push_back({0, 0});
  clpt_test::GltfMaterial m;
  m.base[0] = m.base[1] = m.base[2] = 0.0f;
  m.emissive[0] = m.emissive[1] = m.emissive[2] = 1.0f;
  m.emissive_texture = 0;
  b.materials.push_back(m);
  clpt_test::GltfMesh plane;
  const float h = 2.0f;
  plane.positions = {-h, -h, 0, h, -h, 0, h, h, 0, -h, h, 0};
  plane.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  plane.uvs = {0, 2, 2, 2, 2, 0, 0, 0};  // 2 texture periods across the plane
  plane.indices = {0, 1, 2, 0, 2, 3};
  b.meshes.push_back(plane);
  b.camera = true;
  b.cam_pos[0] = 0.0f, b.cam_pos[1] = 0.0f, b.cam_pos[2] = 3.0f;
  b.cam_yfov = 0.5f;
  return b.json();
}

// `batches` independent batches of `spp` samples (seeds 100, 101, …): the mean image of each.
std::vector<std::vector<float>> render_batches(clpt_scene s, const clpt_camera& cam, uint32_t size,
                                               uint32_t spp, int batches) {
  std::vector<std::vector<float>> out;
  for (int k = 0; k < batches; ++k) {
    clpt_renderer_settings rs;
    clpt_renderer_settings_default(&rs);
    rs.width = rs.height = size;
    rs.max_depth = 0;  // emission seen directly
    rs.seed = 100u + uint32_t(k);
    clpt_renderer r = nullptr;
    EXPECT_EQ(clpt_renderer_create(api_fixture().ctx, s, api_fixture().device, &rs, &r), CLPT_OK)
        << clpt_context_last_error(api_fixture().ctx);
    if (!r) return out;
    EXPECT_EQ(clpt_renderer_set_camera(r, &cam), CLPT_OK) << clpt_renderer_last_error(r);
    EXPECT_EQ(clpt_renderer_render(r, spp), CLPT_OK) << clpt_renderer_last_error(r);
    std::vector<float> img(size_t(size) * size * 4);
    EXPECT_EQ(clpt_renderer_read_linear(r, img.data(), img.size()), CLPT_OK);
    out.push_back(std::move(img));
    clpt_renderer_release(r);
  }
  return out;
}

double mean_red(const std::vector<double>& img) {
  double s = 0.0;
  for (size_t i = 0; i < img.size(); i += 4) s += img[i];
  return s / double(img.size() / 4);
}

double contrast_red(const std::vector<double>& img) {
  const double m = mean_red(img);
  double v = 0.0;
  for (size_t i = 0; i < img.size(); i += 4) v += (img[i] - m) * (img[i] - m);
  return std::sqrt(v / double(img.size() / 4));
}

TEST(Camera, NamesAndOrderOfEveryCamera) {
  nlohmann::json doc = nlohmann::json::parse(checker_scene());
  doc["cameras"][0]["name"] = "wide";
  doc["cameras"].push_back({{"type", "orthographic"},
                            {"orthographic", {{"xmag", 1.0}, {"ymag", 0.75}, {"znear", 0.01}, {"zfar", 10.0}}}});
  doc["nodes"].push_back({{"name", "top view"}, {"camera", 1}, {"translation", {0.0, 5.0, 0.0}},
                          {"rotation", {-0.70710678, 0.0, 0.0, 0.70710678}}});
  doc["scenes"][0]["nodes"].push_back(doc["nodes"].size() - 1);
  const std::string js = doc.dump();
  clpt_scene s = load_json(js, "two_cameras.gltf");
  ASSERT_NE(s, nullptr);
  ASSERT_EQ(clpt_scene_camera_count(s), 2u);
  EXPECT_STREQ(clpt_scene_camera_name(s, 0), "wide");
  EXPECT_STREQ(clpt_scene_camera_name(s, 1), "top view");  // unnamed camera: its node's name
  EXPECT_EQ(clpt_scene_camera_name(s, 2), nullptr);
  clpt_camera c1;
  ASSERT_EQ(clpt_scene_get_camera(s, 1, &c1), CLPT_OK);
  EXPECT_EQ(c1.projection, CLPT_PROJECTION_ORTHOGRAPHIC);
  EXPECT_FLOAT_EQ(c1.ymag, 0.75f);
  EXPECT_NEAR(c1.forward[1], -1.0f, 1e-5f);  // looks straight down
  EXPECT_NEAR(c1.position[1], 5.0f, 1e-5f);
  EXPECT_EQ(c1.lens_radius, 0.0f);
  clpt_scene_release(s);
}

TEST(Camera, ThinLensInFocusMatchesThePinholeAndBlursElsewhere) {
  CLPT_REQUIRE_API_DEVICE();
  clpt_scene s = load_json(checker_scene(), "checker.gltf");
  ASSERT_NE(s, nullptr);
  clpt_camera pinhole;
  ASSERT_EQ(clpt_scene_get_camera(s, 0, &pinhole), CLPT_OK);
  clpt_camera focused = pinhole, blurred = pinhole;
  focused.lens_radius = 0.15f;
  focused.focus_distance = 3.0f;  // the plane
  blurred.lens_radius = 0.15f;
  blurred.focus_distance = 1.0f;
  const uint32_t size = 32, spp = 16;
  const int batches = 12;
  const clpt_test::BatchImage a = clpt_test::batch_statistics(render_batches(s, pinhole, size, spp, batches));
  const clpt_test::BatchImage b = clpt_test::batch_statistics(render_batches(s, focused, size, spp, batches));
  const clpt_test::BatchImage c = clpt_test::batch_statistics(render_batches(s, blurred, size, spp, batches));
  const clpt_test::ZTestResult z = clpt_test::z_test(a, b, 0.01);
  EXPECT_EQ(z.failed, 0u) << "in focus, the thin lens must give the pinhole image (min p " << z.min_p << ")";
  // The blur: at 1 unit from the lens the lens radius 0.15 maps to a circle of confusion of radius
  // 0.15·(3 − 1)/1 = 0.3 on the plane, larger than a check (0.25): contrast drops a lot.
  const double ca = contrast_red(a.mean), cc = contrast_red(c.mean);
  EXPECT_LT(cc, 0.5 * ca) << "out of focus the checker must blur (contrast " << cc << " vs " << ca << ")";
  EXPECT_NEAR(mean_red(c.mean) / mean_red(a.mean), 1.0, 0.01) << "blur moves light, it must not add or remove it";
  // The negative control: the blurred image fails the same test against the pinhole.
  const clpt_test::ZTestResult zc = clpt_test::z_test(a, c, 0.01);
  EXPECT_GT(zc.failed, size * size / 4) << "the test must see the blur";
  clpt_scene_release(s);
}

TEST(Camera, BadLensParametersAreRefused) {
  CLPT_REQUIRE_API_DEVICE();
  clpt_scene s = load_json(checker_scene(), "checker.gltf");
  ASSERT_NE(s, nullptr);
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = 8;
  clpt_renderer r = nullptr;
  ASSERT_EQ(clpt_renderer_create(api_fixture().ctx, s, api_fixture().device, &rs, &r), CLPT_OK);
  clpt_camera cam;
  clpt_scene_get_camera(s, 0, &cam);
  cam.lens_radius = -1.0f;
  EXPECT_EQ(clpt_renderer_set_camera(r, &cam), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(clpt_renderer_last_error(r)).find("lens_radius"), std::string::npos);
  cam.lens_radius = 0.1f;
  cam.focus_distance = 0.0f;
  EXPECT_EQ(clpt_renderer_set_camera(r, &cam), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(clpt_renderer_last_error(r)).find("focus_distance"), std::string::npos);
  cam.focus_distance = NAN;
  EXPECT_EQ(clpt_renderer_set_camera(r, &cam), CLPT_ERROR_INVALID_ARGUMENT);
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

}  // namespace
