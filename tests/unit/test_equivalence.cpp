// The same image on every device: renders of the same scene on device A (CLPT_TEST_DEVICE) and
// device B (CLPT_TEST_DEVICE_B, default the same device) must agree per pixel by a Welch t-test
// with Šidák-corrected significance; ≥ 99.75 % of pixels must pass. In CI both are PoCL with
// different launch splits; on the GPU machine A is NVIDIA and B PoCL (tests/gpu/run.sh).
// Also a negative control: a slightly brighter light must be detected as different.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "gltf_builder.h"
#include "test_util.h"
#include "zstats.h"

namespace {

struct Devices {
  clpt_context ctx = nullptr;
  int32_t a = -1, b = -1;
  Devices() {
    ctx = clpt_test::make_context();
    if (!ctx) return;
    a = clpt_test::test_device_index(ctx);
    uint32_t idx = 0;
    std::string spec_b = clpt_test::env_or("CLPT_TEST_DEVICE_B", clpt_test::device_spec().c_str());
    if (clpt_device_select(ctx, spec_b.c_str(), &idx) == CLPT_OK) b = int32_t(idx);
  }
  ~Devices() { clpt_context_release(ctx); }
};

Devices& devices() {
  static Devices d;
  return d;
}

// B batches, batch k rendered with seed `seed0 + k` and `spp` samples; each batch's mean image.
std::vector<std::vector<float>> render_batches(clpt_scene scene, int32_t device, uint32_t w, uint32_t h,
                                               uint32_t spp, int batches, uint32_t seed0,
                                               uint32_t samples_per_launch) {
  std::vector<std::vector<float>> out;
  for (int k = 0; k < batches; ++k) {
    clpt_renderer_settings rs;
    clpt_renderer_settings_default(&rs);
    rs.width = w;
    rs.height = h;
    rs.seed = seed0 + uint32_t(k);
    rs.samples_per_launch = samples_per_launch;
    clpt_renderer r = nullptr;
    EXPECT_EQ(clpt_renderer_create(devices().ctx, scene, device, &rs, &r), CLPT_OK)
        << clpt_context_last_error(devices().ctx);
    if (!r) return out;
    EXPECT_EQ(clpt_renderer_render(r, spp), CLPT_OK) << clpt_renderer_last_error(r);
    std::vector<float> img(size_t(w) * h * 4);
    EXPECT_EQ(clpt_renderer_read_linear(r, img.data(), img.size()), CLPT_OK);
    out.push_back(std::move(img));
    clpt_renderer_release(r);
  }
  return out;
}

clpt_test::ZTestResult compare(clpt_scene sa, clpt_scene sb, uint32_t seed_b0) {
  const uint32_t w = 24, h = 24, spp = 16;
  const int batches = 48;
  auto a = clpt_test::batch_statistics(render_batches(sa, devices().a, w, h, spp, batches, 100, 1));
  auto b = clpt_test::batch_statistics(render_batches(sb, devices().b, w, h, spp, batches, seed_b0, 0));
  clpt_test::ZTestResult r = clpt_test::z_test(a, b);
  std::printf("pixels %zu, tested %zu, failed %zu, pass %.4f, min p %.3g\n", size_t(w) * h, r.tested, r.failed,
              r.pass_fraction, r.min_p);
  return r;
}

std::string sun_scene_json(float light_scale) {
  clpt_test::GltfBuilder b;
  clpt_test::GltfMaterial rough_metal, plastic, floor, lamp;
  rough_metal.base[0] = 0.9f, rough_metal.base[1] = 0.6f, rough_metal.base[2] = 0.3f;
  rough_metal.metallic = 1.0f, rough_metal.roughness = 0.35f;
  plastic.base[0] = 0.2f, plastic.base[1] = 0.5f, plastic.base[2] = 0.8f, plastic.roughness = 0.5f;
  floor.base[0] = floor.base[1] = floor.base[2] = 0.7f;
  lamp.base[0] = lamp.base[1] = lamp.base[2] = 0.0f;
  lamp.emissive[0] = lamp.emissive[1] = lamp.emissive[2] = 1.0f;
  lamp.emissive_strength = 8.0f * light_scale;
  b.materials = {rough_metal, plastic, floor, lamp};
  b.meshes.push_back(clpt_test::uv_sphere(-0.6f, 0.0f, 0.0f, 0.5f, 16, 32, 0));
  b.meshes.push_back(clpt_test::uv_sphere(0.6f, 0.0f, 0.0f, 0.5f, 16, 32, 1));
  clpt_test::GltfMesh ground;
  ground.positions = {-3, -0.5f, -3, 3, -0.5f, -3, 3, -0.5f, 3, -3, -0.5f, 3};
  ground.normals = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
  ground.indices = {0, 2, 1, 0, 3, 2};
  ground.material = 2;
  b.meshes.push_back(ground);
  clpt_test::GltfMesh quad;  // a small emissive quad above, facing down
  quad.positions = {-0.4f, 1.5f, -0.4f, 0.4f, 1.5f, -0.4f, 0.4f, 1.5f, 0.4f, -0.4f, 1.5f, 0.4f};
  quad.normals = {0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0};
  quad.indices = {0, 1, 2, 0, 2, 3};
  quad.material = 3;
  b.meshes.push_back(quad);
  b.camera = true;
  b.cam_pos[1] = 0.4f;
  b.sun = true;
  b.sun_rot_x = -0.9f;
  b.sun_intensity = 2.0f * light_scale;
  return b.json();
}

clpt_scene load_json(const std::string& js) {
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_memory(devices().ctx, js.data(), js.size(), nullptr, "equivalence scene", &s), CLPT_OK)
      << clpt_context_last_error(devices().ctx);
  return s;
}

#define REQUIRE_DEVICES()                                                                          \
  if (devices().a < 0 || devices().b < 0) GTEST_SKIP() << "devices '" << clpt_test::device_spec() \
                                                        << "' / CLPT_TEST_DEVICE_B not available"

TEST(Equivalence, CornellBoxSameSeedsAgree) {
  REQUIRE_DEVICES();
  clpt_scene s = nullptr;
  ASSERT_EQ(clpt_scene_load_default(devices().ctx, &s), CLPT_OK);
  clpt_test::ZTestResult r = compare(s, s, 100);
  EXPECT_GE(r.pass_fraction, 0.9975);
  clpt_scene_release(s);
}

TEST(Equivalence, SunAndEmitterSceneIndependentSeedsAgree) {
  REQUIRE_DEVICES();
  clpt_scene s = load_json(sun_scene_json(1.0f));
  clpt_test::ZTestResult r = compare(s, s, 5000);
  EXPECT_GE(r.pass_fraction, 0.9975);
  EXPECT_GT(r.tested, 250u) << "most pixels should see the lit objects";
  clpt_scene_release(s);
}

// The compressed 8-wide BVH (CLPT_BVH=wide at load) renders the same image as the binary one
// (CLPT_BVH=binary): the
// traversal finds the same closest hits, but the triangles are re-ordered, so the emitter table and
// with it the light samples differ (independent seeds make that explicit).
clpt_scene load_json_with_bvh(const std::string& js, const char* bvh) {
  const char* old = std::getenv("CLPT_BVH");
  const std::string saved = old ? old : "";
  setenv("CLPT_BVH", bvh, 1);
  clpt_scene s = load_json(js);
  if (old) setenv("CLPT_BVH", saved.c_str(), 1);
  else unsetenv("CLPT_BVH");
  return s;
}

TEST(Equivalence, WideBvhAgreesWithBinary) {
  REQUIRE_DEVICES();
  clpt_scene binary = load_json_with_bvh(sun_scene_json(1.0f), "binary");
  clpt_scene wide = load_json_with_bvh(sun_scene_json(1.0f), "wide");
  clpt_scene_info bi{}, wi{};
  ASSERT_EQ(clpt_scene_get_info(binary, &bi), CLPT_OK);
  ASSERT_EQ(clpt_scene_get_info(wide, &wi), CLPT_OK);
  EXPECT_EQ(bi.bvh_layout, 2u);
  EXPECT_EQ(wi.bvh_layout, 8u);
  EXPECT_EQ(bi.wide_bvh_node_count, 0u);
  EXPECT_LT(wi.wide_bvh_depth, wi.bvh_depth) << "the wide BVH is the shallower one";
  clpt_test::ZTestResult r = compare(binary, wide, 5000);
  EXPECT_GE(r.pass_fraction, 0.9975);
  EXPECT_GT(r.tested, 250u);
  clpt_scene_release(binary);
  clpt_scene_release(wide);
}

// Issue #9: parts of one image rendered on different devices merge into that image. Batch k's
// sample indices [16k, 16k + 16) are split: device A renders the first 8, device B the last 8, and
// their raw sums and counts are added on the host (what `clpt merge` does with partial files). The
// merged batch means must agree with device A rendering other samples alone (Welch test per pixel,
// as above); on the GPU machine A is NVIDIA and B PoCL, so this is the cross-type merge.
// Independent sampling: consecutive batches of one low-discrepancy sequence are not independent.
TEST(Equivalence, PartsFromBothDevicesMergeIntoTheImage) {
  REQUIRE_DEVICES();
  clpt_scene s = load_json(sun_scene_json(1.0f));
  const uint32_t w = 24, h = 24, half = 8;
  const int batches = 48;
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = w;
  rs.height = h;
  rs.seed = 7;
  rs.flags |= CLPT_RENDER_INDEPENDENT_SAMPLER;
  clpt_renderer ra = nullptr, rb = nullptr;
  ASSERT_EQ(clpt_renderer_create(devices().ctx, s, devices().a, &rs, &ra), CLPT_OK)
      << clpt_context_last_error(devices().ctx);
  ASSERT_EQ(clpt_renderer_create(devices().ctx, s, devices().b, &rs, &rb), CLPT_OK)
      << clpt_context_last_error(devices().ctx);
  const size_t n = size_t(w) * h;
  std::vector<float> sa(4 * n), sb(4 * n);
  std::vector<uint32_t> ca(n), cb(n);
  std::vector<std::vector<float>> merged, alone;
  bool counts_ok = true;
  for (int k = 0; k < batches; ++k) {
    const uint32_t first = 16u * uint32_t(k);
    ASSERT_EQ(clpt_renderer_reset(ra), CLPT_OK);
    ASSERT_EQ(clpt_renderer_set_next_sample(ra, first), CLPT_OK);
    ASSERT_EQ(clpt_renderer_render(ra, half), CLPT_OK) << clpt_renderer_last_error(ra);
    ASSERT_EQ(clpt_renderer_read_sums(ra, sa.data(), ca.data(), n), CLPT_OK);
    ASSERT_EQ(clpt_renderer_reset(rb), CLPT_OK);
    ASSERT_EQ(clpt_renderer_set_next_sample(rb, first + half), CLPT_OK);
    ASSERT_EQ(clpt_renderer_render(rb, half), CLPT_OK) << clpt_renderer_last_error(rb);
    ASSERT_EQ(clpt_renderer_read_sums(rb, sb.data(), cb.data(), n), CLPT_OK);
    std::vector<float> mean(4 * n);
    for (size_t i = 0; i < n; ++i) {
      const uint32_t c = ca[i] + cb[i];
      counts_ok = counts_ok && c == 2 * half;
      for (int j = 0; j < 4; ++j) mean[4 * i + j] = (sa[4 * i + j] + sb[4 * i + j]) / float(c);
    }
    merged.push_back(std::move(mean));
    // Device A alone, 16 other samples (indices from 100000 on).
    ASSERT_EQ(clpt_renderer_reset(ra), CLPT_OK);
    ASSERT_EQ(clpt_renderer_set_next_sample(ra, 100000u + first), CLPT_OK);
    ASSERT_EQ(clpt_renderer_render(ra, 2 * half), CLPT_OK) << clpt_renderer_last_error(ra);
    std::vector<float> img(4 * n);
    ASSERT_EQ(clpt_renderer_read_linear(ra, img.data(), img.size()), CLPT_OK);
    alone.push_back(std::move(img));
  }
  EXPECT_TRUE(counts_ok) << "every merged pixel has both parts' samples";
  const clpt_test::ZTestResult r =
      clpt_test::z_test(clpt_test::batch_statistics(merged), clpt_test::batch_statistics(alone));
  std::printf("merged A+B vs A alone: pixels %zu, tested %zu, failed %zu, pass %.4f, min p %.3g\n", n, r.tested,
              r.failed, r.pass_fraction, r.min_p);
  EXPECT_GE(r.pass_fraction, 0.9975);
  EXPECT_GT(r.tested, 250u);
  clpt_renderer_release(ra);
  clpt_renderer_release(rb);
  clpt_scene_release(s);
}

// Negative control: the test must see a 10 % brighter light. Otherwise a pass above means nothing.
TEST(Equivalence, DetectsABrighterLight) {
  REQUIRE_DEVICES();
  clpt_scene s = load_json(sun_scene_json(1.0f));
  clpt_scene brighter = load_json(sun_scene_json(1.1f));
  clpt_test::ZTestResult r = compare(s, brighter, 5000);
  EXPECT_LT(r.pass_fraction, 0.9) << "a 10 % brighter light went unnoticed";
  clpt_scene_release(s);
  clpt_scene_release(brighter);
}

}  // namespace
