// Rendering through the C API on the suite's device: determinism, sample ranges that split and
// merge, an analytic furnace scene, and convergence ∝ 1/spp on the Cornell box.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <thread>

#include "gltf_builder.h"
#include "test_util.h"

namespace {

clpt_test::ApiFixture& fixture() { return clpt_test::api_fixture(); }
#define REQUIRE_DEVICE() CLPT_REQUIRE_API_DEVICE()

clpt_scene default_scene() {
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_default(fixture().ctx, &s), CLPT_OK) << clpt_context_last_error(fixture().ctx);
  return s;
}

struct Film {
  uint32_t width = 0, height = 0;
  std::vector<float> sums;
  std::vector<uint32_t> counts;
  std::vector<float> mean() const {
    std::vector<float> m(sums.size());
    for (size_t i = 0; i < sums.size(); ++i) m[i] = counts[i / 4] ? sums[i] / counts[i / 4] : 0.0f;
    return m;
  }
};

Film render(clpt_scene scene, uint32_t w, uint32_t h, uint32_t spp, uint32_t seed,
            uint32_t samples_per_launch = 0, uint32_t max_depth = 16, float background = 0.0f,
            std::vector<uint32_t> batches = {}, uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION) {
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.flags = flags;
  rs.width = w;
  rs.height = h;
  rs.seed = seed;
  rs.samples_per_launch = samples_per_launch;
  rs.max_depth = max_depth;
  rs.background[0] = rs.background[1] = rs.background[2] = background;
  clpt_renderer r = nullptr;
  Film f;
  EXPECT_EQ(clpt_renderer_create(fixture().ctx, scene, fixture().device, &rs, &r), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  if (!r) return f;
  if (batches.empty()) batches.push_back(spp);
  for (uint32_t b : batches) EXPECT_EQ(clpt_renderer_render(r, b), CLPT_OK) << clpt_renderer_last_error(r);
  // Zero tolerance (#7): no sample of any render test may come out NaN or Inf.
  clpt_render_stats st;
  EXPECT_EQ(clpt_renderer_get_stats(r, &st), CLPT_OK);
  EXPECT_EQ(st.nonfinite_samples, 0u) << "samples dropped as NaN/Inf";
  EXPECT_GE(st.launches, 1u);
  EXPECT_GE(st.max_launch_seconds, 0.0);
  EXPECT_LE(st.max_launch_seconds, st.render_seconds) << "one launch cannot outlast all of them";
  if (st.launches == 1) {
    EXPECT_EQ(st.max_launch_seconds, 0.0) << "the first pass is not counted";
  }
  f.width = w;
  f.height = h;
  f.sums.resize(size_t(w) * h * 4);
  f.counts.resize(size_t(w) * h);
  EXPECT_EQ(clpt_renderer_read_sums(r, f.sums.data(), f.counts.data(), size_t(w) * h), CLPT_OK);
  clpt_renderer_release(r);
  return f;
}

// Relative MSE over RGB: mean of (x − ref)² / (ref² + 1e-2), the usual definition (the epsilon
// keeps black reference pixels from dominating).
double rel_mse(const std::vector<float>& x, const std::vector<float>& ref) {
  double s = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (i % 4 == 3) continue;
    double d = double(x[i]) - ref[i];
    s += d * d / (double(ref[i]) * ref[i] + 1e-2);
    ++n;
  }
  return s / n;
}

TEST(Render, DefaultSceneIsFiniteAndLit) {
  REQUIRE_DEVICE();
  clpt_scene s = default_scene();
  Film f = render(s, 48, 48, 8, 1);
  ASSERT_FALSE(f.sums.empty());
  double mean = 0.0;
  for (size_t i = 0; i < f.sums.size(); ++i) {
    ASSERT_TRUE(std::isfinite(f.sums[i])) << "non-finite film value at " << i;
    ASSERT_GE(f.sums[i], 0.0f);
    if (i % 4 != 3) mean += f.sums[i];
  }
  for (uint32_t c : f.counts) ASSERT_EQ(c, 8u);
  mean /= 3.0 * 48 * 48 * 8;
  EXPECT_GT(mean, 0.05) << "the Cornell box should be lit by its ceiling light";
  // Every camera ray of the closed box hits geometry: alpha = 1 in the middle of the image.
  size_t centre = (24 * 48 + 24) * 4 + 3;
  EXPECT_EQ(f.sums[centre], 8.0f);
  clpt_scene_release(s);
}

TEST(Render, SameSeedSameImageOtherSeedOtherImage) {
  REQUIRE_DEVICE();
  clpt_scene s = default_scene();
  Film a = render(s, 32, 32, 4, 3, 2);
  Film b = render(s, 32, 32, 4, 3, 2);
  Film c = render(s, 32, 32, 4, 4, 2);
  EXPECT_EQ(a.sums, b.sums);
  EXPECT_NE(a.sums, c.sums);
  clpt_scene_release(s);
}

// Samples are a function of (pixel, sample index, dimension): splitting the range over calls and
// launches changes only the order of float additions.
TEST(Render, SampleRangesSplitAndMerge) {
  REQUIRE_DEVICE();
  clpt_scene s = default_scene();
  Film whole = render(s, 32, 32, 8, 5, 4);
  Film split_calls = render(s, 32, 32, 8, 5, 4, 16, 0.0f, {4, 4});
  Film one_launch = render(s, 32, 32, 8, 5, 8);
  Film one_per_launch = render(s, 32, 32, 8, 5, 1, 16, 0.0f, {3, 5});
  EXPECT_EQ(whole.counts, split_calls.counts);
  EXPECT_EQ(whole.sums, split_calls.sums) << "the same launches, whether in one call or two";
  for (size_t i = 0; i < whole.sums.size(); ++i) {
    ASSERT_NEAR(one_per_launch.sums[i], whole.sums[i], 1e-4f * (1.0f + std::fabs(whole.sums[i]))) << i;
    ASSERT_NEAR(one_launch.sums[i], whole.sums[i], 1e-4f * (1.0f + std::fabs(whole.sums[i]))) << i;
  }
  clpt_scene_release(s);
}

// White furnace for a mirror: a convex, perfectly reflecting (metallic 1, base colour 1,
// roughness 0) sphere under a uniform environment of radiance 1 reflects exactly 1 everywhere.
// Flat-shaded (no NORMAL), so every facet is a true mirror: with interpolated normals a reflection
// near the silhouette can point below the facet and is lost, as in any renderer.
TEST(Render, MirrorSphereFurnace) {
  REQUIRE_DEVICE();
  clpt_test::GltfBuilder b;
  clpt_test::GltfMaterial m;
  m.metallic = 1.0f;
  m.roughness = 0.0f;
  b.materials.push_back(m);
  b.meshes.push_back(clpt_test::uv_sphere(0, 0, 0, 1, 48, 96, 0));
  b.meshes.back().normals.clear();
  b.camera = true;
  std::string js = b.json();
  clpt_scene s = nullptr;
  ASSERT_EQ(clpt_scene_load_memory(fixture().ctx, js.data(), js.size(), nullptr, "furnace", &s), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  Film f = render(s, 32, 32, 16, 9, 0, 16, 1.0f);
  std::vector<float> mean = f.mean();
  // Silhouette pixels (partly covered) see the facets at grazing angles, where the GGX lobe of
  // roughness 0 (α = 1e-3) loses some samples below the facet and the energy compensation
  // (on by default) scales the others up: exact in expectation, a little noise per pixel.
  double worst = 0.0, worst_silhouette = 0.0;
  int hits = 0;
  for (size_t p = 0; p < mean.size() / 4; ++p) {
    hits += mean[p * 4 + 3] > 0.5f;
    const bool inside = mean[p * 4 + 3] == 1.0f;
    for (int c = 0; c < 3; ++c) {
      const double e = std::fabs(mean[p * 4 + c] - 1.0);
      (inside ? worst : worst_silhouette) = std::max(inside ? worst : worst_silhouette, e);
    }
  }
  EXPECT_GT(hits, 200) << "the sphere should cover much of the image";
  EXPECT_LT(worst, 2e-3) << "a mirror furnace must return the environment's radiance";
  EXPECT_LT(worst_silhouette, 5e-3) << "a mirror furnace must return the environment's radiance";
  clpt_scene_release(s);
}

// relMSE against a converged render of the same scene falls as 1/spp with independent samples:
// the log-log slope over 4…256 spp is −1 ± 0.15 (DESIGN: error-vs-samples slopes). The
// low-discrepancy sampler (the default) must do at least as well (slope ≤ −0.9: no bias floor) and
// may do better (measured −1.16), with a lower error at 256 spp. The reference uses another seed,
// so its own noise (~1/8192 spp) is a floor well below the 256-spp error.
double log_log_slope(const std::vector<double>& xs, const std::vector<double>& ys) {
  double mx = std::accumulate(xs.begin(), xs.end(), 0.0) / xs.size();
  double my = std::accumulate(ys.begin(), ys.end(), 0.0) / ys.size();
  double sxy = 0.0, sxx = 0.0;
  for (size_t i = 0; i < xs.size(); ++i) {
    sxy += (xs[i] - mx) * (ys[i] - my);
    sxx += (xs[i] - mx) * (xs[i] - mx);
  }
  return sxy / sxx;
}

TEST(Render, CornellBoxConvergesAsOneOverSpp) {
  REQUIRE_DEVICE();
  clpt_scene s = default_scene();
  const uint32_t w = 40, h = 40;
  Film ref = render(s, w, h, 8192, 1000);
  std::vector<float> ref_mean = ref.mean();
  double slope[2] = {0, 0}, last[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    const uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION | (k ? CLPT_RENDER_INDEPENDENT_SAMPLER : 0u);
    std::vector<double> xs, ys;
    for (uint32_t spp = 4; spp <= 256; spp *= 2) {
      // Average the error over a few seeds so each point's estimate is itself precise.
      double e = 0.0;
      const int seeds = 4;
      for (int j = 0; j < seeds; ++j)
        e += rel_mse(render(s, w, h, spp, 10 + j, 0, 16, 0.0f, {}, flags).mean(), ref_mean);
      e /= seeds;
      xs.push_back(std::log(double(spp)));
      ys.push_back(std::log(e));
      std::printf("%s spp %4u  relMSE %.4e\n", k ? "independent" : "sobol", spp, e);
    }
    slope[k] = log_log_slope(xs, ys);
    last[k] = std::exp(ys.back());
    std::printf("%s: log-log slope %.3f\n", k ? "independent" : "sobol", slope[k]);
  }
  RecordProperty("slope_sobol", std::to_string(slope[0]));
  RecordProperty("slope_independent", std::to_string(slope[1]));
  EXPECT_NEAR(slope[1], -1.0, 0.15) << "independent samples";
  EXPECT_LE(slope[0], -0.9) << "the low-discrepancy sampler must not level off";
  EXPECT_GE(slope[0], -1.6) << "implausibly fast: check the reference";
  EXPECT_LT(last[0], last[1]) << "at 256 spp the low-discrepancy sampler must beat independent samples";
  clpt_scene_release(s);
}

TEST(Render, CancelFromAnotherThreadKeepsWholePasses) {
  REQUIRE_DEVICE();
  clpt_scene s = default_scene();
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = 32;
  clpt_renderer r = nullptr;
  ASSERT_EQ(clpt_renderer_create(fixture().ctx, s, fixture().device, &rs, &r), CLPT_OK);
  std::thread stopper([r] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    clpt_renderer_cancel(r);
  });
  clpt_status st = clpt_renderer_render(r, 100000000u);
  stopper.join();
  EXPECT_EQ(st, CLPT_ERROR_CANCELLED);
  uint32_t spp = 0;
  clpt_renderer_sample_count(r, &spp);
  EXPECT_GT(spp, 0u);
  std::vector<uint32_t> counts(32 * 32);
  ASSERT_EQ(clpt_renderer_read_sums(r, nullptr, counts.data(), counts.size()), CLPT_OK);
  for (uint32_t c : counts) ASSERT_EQ(c, spp) << "every pixel holds the same whole passes";
  // A later call renders again (the cancel request does not stick).
  EXPECT_EQ(clpt_renderer_render(r, 1), CLPT_OK);
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

TEST(Api, ErrorsNameTheProblem) {
  clpt_context ctx = fixture().ctx;
  ASSERT_NE(ctx, nullptr);
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_file(ctx, "no/such/file.glb", &s), CLPT_ERROR_IO);
  EXPECT_EQ(s, nullptr);
  EXPECT_NE(std::string(clpt_context_last_error(ctx)).find("no/such/file.glb"), std::string::npos)
      << clpt_context_last_error(ctx);
  const char junk[] = "{ this is not json";
  EXPECT_EQ(clpt_scene_load_memory(ctx, junk, sizeof(junk) - 1, nullptr, "junk.gltf", &s), CLPT_ERROR_PARSE);
  EXPECT_NE(std::string(clpt_context_last_error(ctx)).find("junk.gltf"), std::string::npos);
  EXPECT_EQ(clpt_scene_load_file(ctx, nullptr, &s), CLPT_ERROR_INVALID_ARGUMENT);
  uint32_t idx = 0;
  EXPECT_EQ(clpt_device_select(ctx, "no-such-device-anywhere", &idx), CLPT_ERROR_NO_DEVICE);
  EXPECT_STRNE(clpt_status_name(CLPT_ERROR_BUILD), "");
  clpt_tonemap t;
  EXPECT_EQ(clpt_tonemap_from_name("aces", &t), CLPT_OK);
  EXPECT_EQ(t, CLPT_TONEMAP_ACES);
  EXPECT_EQ(clpt_tonemap_from_name("sepia", &t), CLPT_ERROR_INVALID_ARGUMENT);
}

TEST(Api, RendererRejectsBadSettings) {
  REQUIRE_DEVICE();
  clpt_scene s = default_scene();
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = 0;
  clpt_renderer r = nullptr;
  EXPECT_EQ(clpt_renderer_create(fixture().ctx, s, fixture().device, &rs, &r), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(r, nullptr);
  EXPECT_NE(std::string(clpt_context_last_error(fixture().ctx)).find("film size"), std::string::npos);
  clpt_renderer_settings_default(&rs);
  EXPECT_EQ(clpt_renderer_create(fixture().ctx, s, 9999, &rs, &r), CLPT_ERROR_INVALID_ARGUMENT);
  clpt_scene_release(s);
}

// A quad of half-size `h` in the z = 0 plane facing +Z (the builder's camera looks at it).
clpt_test::GltfMesh z_quad(float h) {
  clpt_test::GltfMesh quad;
  quad.positions = {-h, -h, 0, h, -h, 0, h, h, 0, -h, h, 0};
  quad.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  quad.indices = {0, 1, 2, 0, 2, 3};
  return quad;
}

// A generated glTF document loaded from memory; nullptr (and a test failure) when it does not load.
clpt_scene load_json(const std::string& js, const char* name) {
  clpt_scene s = nullptr;
  EXPECT_EQ(clpt_scene_load_memory(fixture().ctx, js.data(), js.size(), nullptr, name, &s), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  return s;
}

}  // namespace

// The non-finite guard counts what it drops: an emitter of radiance 3e38 under a background of
// 1e38 — each is a finite float, but a path that sees the emitter and then the background sums to
// +Inf (one sample a pixel: sums of several such finite samples would overflow the film's float32
// sums themselves, which no physical radiance comes near). Those samples must be dropped (the film stays finite, every pixel keeps its sample count)
// and counted in clpt_render_stats.nonfinite_samples, so the suite's zero checks have teeth.
TEST(Render, NonFiniteSamplesAreDroppedAndCounted) {
  REQUIRE_DEVICE();
  clpt_test::GltfBuilder b;
  clpt_test::GltfMaterial m;
  m.emissive[0] = m.emissive[1] = m.emissive[2] = 1.0f;
  m.emissive_strength = 3e38f;
  b.materials.push_back(m);
  b.meshes.push_back(z_quad(1.0f));
  b.camera = true;
  clpt_scene s = load_json(b.json(), "overflow");
  ASSERT_NE(s, nullptr);
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = 16;
  rs.max_depth = 2;
  rs.background[0] = rs.background[1] = rs.background[2] = 1e38f;
  clpt_renderer r = nullptr;
  ASSERT_EQ(clpt_renderer_create(fixture().ctx, s, fixture().device, &rs, &r), CLPT_OK)
      << clpt_context_last_error(fixture().ctx);
  ASSERT_EQ(clpt_renderer_render(r, 1), CLPT_OK) << clpt_renderer_last_error(r);
  clpt_render_stats st;
  ASSERT_EQ(clpt_renderer_get_stats(r, &st), CLPT_OK);
  EXPECT_GT(st.nonfinite_samples, 16u) << "paths that overflow must be counted";
  EXPECT_LT(st.nonfinite_samples, 16u * 16u) << "only paths that saw the emitter overflow";
  std::vector<float> sums(16 * 16 * 4);
  std::vector<uint32_t> counts(16 * 16);
  ASSERT_EQ(clpt_renderer_read_sums(r, sums.data(), counts.data(), counts.size()), CLPT_OK);
  for (float v : sums) ASSERT_TRUE(std::isfinite(v)) << "a non-finite sample reached the film";
  for (uint32_t c : counts) ASSERT_EQ(c, 1u);
  ASSERT_EQ(clpt_renderer_reset(r), CLPT_OK);
  ASSERT_EQ(clpt_renderer_get_stats(r, &st), CLPT_OK);
  EXPECT_EQ(st.nonfinite_samples, 0u) << "the count belongs to the film";
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

// ---- Effectively smooth materials (roughness 0): the specular layer is a delta lobe ----

// A mirror (metallic 1, roughness 0, baseColor F0) filling the view under a uniform environment of
// radiance L reflects exactly F0·L at normal incidence, Schlick's F(μ)·L at the pixel's view angle
// μ (≤ 27° off-axis here; the tables' E1 at roughness 0 is 1 − 2e-5). A black dielectric mirror
// reflects its layer's F, F0 = 0.04. Every sample is the mirror direction, so every pixel is the
// value itself, not only the image mean, compensation on and off.
TEST(Render, SmoothMirrorReflectsEnvironmentTimesF0) {
  REQUIRE_DEVICE();
  const float f0[3] = {0.8f, 0.5f, 0.2f};
  const float radiance = 2.0f;
  struct Run {
    float metallic;
    uint32_t flags;
  };
  for (const Run& run : {Run{1.0f, CLPT_RENDER_ENERGY_COMPENSATION}, Run{1.0f, 0u}, Run{0.0f, CLPT_RENDER_ENERGY_COMPENSATION},
                         Run{0.0f, 0u}}) {
    clpt_test::GltfBuilder b;
    clpt_test::GltfMaterial m;
    for (int c = 0; c < 3; ++c) m.base[c] = run.metallic > 0.5f ? f0[c] : 0.0f;
    m.metallic = run.metallic;
    m.roughness = 0.0f;
    b.materials.push_back(m);
    b.meshes.push_back(z_quad(20.0f));
    b.camera = true;
    clpt_scene s = load_json(b.json(), "mirror");
    ASSERT_NE(s, nullptr);
    Film f = render(s, 32, 32, 8, 5, 0, 4, radiance, {}, run.flags);
    clpt_scene_release(s);
    ASSERT_FALSE(f.sums.empty());
    const std::vector<float> mean = f.mean();
    double worst = 0.0, sum[3] = {0, 0, 0};
    const double tan_half = std::tan(0.5 * 0.7);  // the builder's yfov
    for (size_t p = 0; p < mean.size() / 4; ++p)
      for (int c = 0; c < 3; ++c) {
        const double dx = tan_half * (2.0 * (p % f.width + 0.5) / f.width - 1.0);
        const double dy = tan_half * (2.0 * (p / f.width + 0.5) / f.height - 1.0);
        const double mu = 1.0 / std::sqrt(1.0 + dx * dx + dy * dy);
        const double f0c = run.metallic > 0.5f ? f0[c] : 0.04;
        const double expected = radiance * (f0c + (1.0 - f0c) * std::pow(1.0 - mu, 5.0));
        worst = std::max(worst, std::fabs(mean[4 * p + c] - expected) / expected);
        sum[c] += mean[4 * p + c];
      }
    const double n = double(mean.size() / 4);
    std::printf("mirror %s, compensation %s: mean (%.6f, %.6f, %.6f), worst pixel rel. error %.2e\n",
                run.metallic > 0.5f ? "metal" : "black dielectric", run.flags ? "on" : "off", sum[0] / n,
                sum[1] / n, sum[2] / n, worst);
    EXPECT_LT(worst, 3e-4) << "every pixel of the mirror is F(μ)·L";
  }
}

// A mirror sphere (metallic 1, roughness 0) on a white Lambertian floor under a delta sun: the
// paths floor → mirror → sun are no longer next-event estimated through a D ~ 3e5 spike (a
// delta light seen in a delta lobe has no measure), so the image has no fireflies: every pixel
// mean stays below the sun's irradiance E (what a white floor facing the sun reflects is E/π;
// multiple bounces add less than E·(1 − 1/π)), and two seeds give the same image within noise.
TEST(Render, SmoothMirrorUnderDeltaSunHasNoFireflies) {
  REQUIRE_DEVICE();
  clpt_test::GltfBuilder b;
  clpt_test::GltfMaterial floor_m, mirror;
  floor_m.base[0] = floor_m.base[1] = floor_m.base[2] = 1.0f;
  floor_m.roughness = 1.0f;
  mirror.base[0] = mirror.base[1] = mirror.base[2] = 0.95f;
  mirror.metallic = 1.0f;
  mirror.roughness = 0.0f;
  b.materials.push_back(floor_m);
  b.materials.push_back(mirror);
  clpt_test::GltfMesh floor;
  floor.positions = {-30, -1, -30, 30, -1, -30, 30, -1, 30, -30, -1, 30};
  floor.normals = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
  floor.indices = {0, 2, 1, 0, 3, 2};
  b.meshes.push_back(floor);
  b.meshes.push_back(clpt_test::uv_sphere(0, 0, 0, 1, 48, 96, 1));
  b.camera = true;
  b.cam_pos[1] = 0.5f;
  b.cam_pos[2] = 4.0f;
  b.sun = true;
  b.sun_rot_x = -1.0f;  // travels down and away from the camera
  const float irradiance = 3.0f;
  b.sun_intensity = irradiance;
  clpt_scene s = load_json(b.json(), "mirror_sun");
  ASSERT_NE(s, nullptr);
  const uint32_t w = 48, h = 48, spp = 16;
  Film a = render(s, w, h, spp, 1, 0, 8);
  Film c = render(s, w, h, spp, 2, 0, 8);
  clpt_scene_release(s);
  ASSERT_FALSE(a.sums.empty());
  ASSERT_FALSE(c.sums.empty());
  const std::vector<float> ma = a.mean(), mc = c.mean();
  double max_pixel = 0.0, sa = 0.0, sc = 0.0, d2 = 0.0;
  for (size_t i = 0; i < ma.size(); ++i) {
    if (i % 4 == 3) continue;
    max_pixel = std::max(max_pixel, double(std::max(ma[i], mc[i])));
    sa += ma[i];
    sc += mc[i];
    d2 += (double(ma[i]) - mc[i]) * (double(ma[i]) - mc[i]);
  }
  const double n = 3.0 * w * h;
  const double level = 0.5 * (sa + sc) / n, rms = std::sqrt(d2 / n);
  std::printf("mirror sphere under a delta sun (E %.1f): image mean %.4f / %.4f (seeds 1, 2), max pixel %.3f, "
              "rms difference between seeds %.4f (%.1f %% of the mean)\n",
              irradiance, sa / n, sc / n, max_pixel, rms, 100.0 * rms / level);
  EXPECT_GT(level, 0.05 * irradiance) << "the sun lights the floor";
  EXPECT_LT(max_pixel, irradiance) << "a firefly: a pixel brighter than the sun's irradiance";
  EXPECT_NEAR(sa / n, sc / n, 0.02 * level) << "two seeds disagree on the image mean";
  EXPECT_LT(rms, 0.25 * level) << "per-pixel noise between seeds at " << spp << " spp";
}
