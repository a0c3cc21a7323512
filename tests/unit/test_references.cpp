// Render regression tests against references made by independent renderers.
//
// 1. Mitsuba 3 (tests/data/references/, made by tests/reference/make_test_scenes.py --references
//    with the glTF BRDF written as a Mitsuba BSDF in Python): clpt renders each committed scene at
//    the reference's size and settings (read from its meta.json) in B independent batches, and
//    every pixel is compared with the reference's mean and variance of the mean by Welch's t-test
//    (Mitsuba's test_renders.py method with both variances), Šidák-corrected α = 0.01; the image
//    passes when ≥ 99.75 % of its pixels pass. A failure writes clpt's image, the reference and a
//    false-colour error image under CLPT_TEST_OUTPUT_DIR/references/. A negative control (every
//    albedo × 1.05) must fail, so the passes have power.
// 2. Blender Cycles (../shared/references, skipped when absent): relative MSE with a stated bound,
//    where the material models differ (Cycles' Principled BSDF) or are exactly Lambert.
// flags = 0 throughout (clpt's single-scattering BRDF, no energy compensation), the default sampler.
#include <chrono>
#include <cmath>
#include <numeric>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "film/film.h"
#include "test_util.h"
#include "zstats.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kData = std::string(CLPT_SOURCE_DIR) + "/tests/data";

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// What clpt renders for a reference: scene, size and settings as the reference's meta.json says.
struct RenderSetup {
  std::string scene_path;
  std::string scene_json;  // non-empty: load this document instead (base dir = the scene's folder)
  uint32_t width = 64, height = 64, max_depth = 16, flags = 0;
  float background[3] = {0, 0, 0};
  std::string hdri;
  float hdri_strength = 1.0f, hdri_rotation = 0.0f;
};

struct Reference {
  json meta;
  clpt_test::BatchImage image;
  RenderSetup setup;
};

// Loads tests/data/references/<name>.{exr,var.exr,meta.json}. A missing or broken reference is a
// failure, never a pass.
bool load_reference(const std::string& name, Reference* ref) {
  const std::string stem = kData + "/references/" + name;
  std::string text = read_text(stem + ".meta.json");
  if (text.empty()) {
    ADD_FAILURE() << stem << ".meta.json: missing (regenerate with tests/reference/make_test_scenes.py --references)";
    return false;
  }
  try {
    ref->meta = json::parse(text);
    const json& m = ref->meta;
    RenderSetup& s = ref->setup;
    s.scene_path = (fs::path(kData) / "references" / m.at("scene").get<std::string>()).lexically_normal().string();
    s.width = m.at("width");
    s.height = m.at("height");
    s.max_depth = m.at("clpt_max_depth");
    for (int c = 0; c < 3; ++c) s.background[c] = m.at("background").at(c);
    if (m.at("transparent").get<bool>()) s.flags |= CLPT_RENDER_TRANSPARENT;
    if (!m.at("hdri").is_null())
      s.hdri = (fs::path(s.scene_path).parent_path() / m.at("hdri").get<std::string>()).string();
    s.hdri_strength = m.at("hdri_strength");
    s.hdri_rotation = m.at("hdri_rotation_deg");
    if (m.at("energy_compensation").get<bool>() || m.at("lambert").get<bool>()) {
      ADD_FAILURE() << stem << ".meta.json: the reference is not of clpt's single-scattering glTF BRDF";
      return false;
    }
    clpt::Image mean = clpt::load_exr(stem + ".exr");
    clpt::Image var = clpt::load_exr(stem + ".var.exr");
    if (mean.width != s.width || mean.height != s.height || var.width != s.width || var.height != s.height) {
      ADD_FAILURE() << stem << ": image size differs from meta.json's " << s.width << "x" << s.height;
      return false;
    }
    ref->image.batches = m.at("passes");
    ref->image.mean.assign(mean.rgba.begin(), mean.rgba.end());
    ref->image.var_of_mean.assign(var.rgba.begin(), var.rgba.end());
  } catch (const std::exception& e) {
    ADD_FAILURE() << stem << ": " << e.what();
    return false;
  }
  return true;
}

clpt_scene load_scene(const RenderSetup& s) {
  clpt_context ctx = clpt_test::api_fixture().ctx;
  clpt_scene scene = nullptr;
  clpt_status st;
  if (s.scene_json.empty()) {
    st = clpt_scene_load_file(ctx, s.scene_path.c_str(), &scene);
  } else {
    const std::string dir = fs::path(s.scene_path).parent_path().string();
    st = clpt_scene_load_memory(ctx, s.scene_json.data(), s.scene_json.size(), dir.c_str(),
                                s.scene_path.c_str(), &scene);
  }
  EXPECT_EQ(st, CLPT_OK) << clpt_context_last_error(ctx);
  return scene;
}

// `batches` independent renders (seeds seed0, seed0 + 1, …) of `spp` samples each: their means.
std::vector<std::vector<float>> render_batches(clpt_scene scene, const RenderSetup& s, uint32_t spp, int batches,
                                               uint32_t seed0) {
  std::vector<std::vector<float>> out;
  clpt_context ctx = clpt_test::api_fixture().ctx;
  // Where the time goes (printed once per call): creating renderers, rendering, reading, releasing.
  using clock = std::chrono::steady_clock;
  double phase[4] = {0, 0, 0, 0};
  auto lap = [t = clock::now()](double* acc) mutable {
    const clock::time_point now = clock::now();
    *acc += std::chrono::duration<double>(now - t).count();
    t = now;
  };
  for (int k = 0; k < batches; ++k) {
    clpt_renderer_settings rs;
    clpt_renderer_settings_default(&rs);
    rs.width = s.width;
    rs.height = s.height;
    rs.max_depth = s.max_depth;
    rs.seed = seed0 + uint32_t(k);
    rs.flags = s.flags;
    for (int c = 0; c < 3; ++c) rs.background[c] = s.background[c];
    clpt_renderer r = nullptr;
    EXPECT_EQ(clpt_renderer_create(ctx, scene, clpt_test::api_fixture().device, &rs, &r), CLPT_OK)
        << clpt_context_last_error(ctx);
    if (!r) return {};
    if (!s.hdri.empty()) {
      EXPECT_EQ(clpt_renderer_set_environment_map(r, s.hdri.c_str()), CLPT_OK) << clpt_renderer_last_error(r);
      clpt_environment env;
      clpt_environment_default(&env);
      env.strength = s.hdri_strength;
      env.rotation_deg = s.hdri_rotation;
      EXPECT_EQ(clpt_renderer_set_environment(r, &env), CLPT_OK) << clpt_renderer_last_error(r);
    }
    lap(&phase[0]);
    EXPECT_EQ(clpt_renderer_render(r, spp), CLPT_OK) << clpt_renderer_last_error(r);
    lap(&phase[1]);
    std::vector<float> img(size_t(s.width) * s.height * 4);
    EXPECT_EQ(clpt_renderer_read_linear(r, img.data(), img.size()), CLPT_OK) << clpt_renderer_last_error(r);
    lap(&phase[2]);
    clpt_renderer_release(r);
    lap(&phase[3]);
    out.push_back(std::move(img));
  }
  std::printf("  %d renders of %u spp at %ux%u: create %.3f s, render %.3f s, read %.3f s, release %.3f s\n", batches,
              spp, s.width, s.height, phase[0], phase[1], phase[2], phase[3]);
  return out;
}

// clpt's image, the reference and a false-colour error image: red where clpt is brighter, blue
// where darker (|t| / 5 at full intensity), failing pixels white.
void write_failure_images(const std::string& name, const RenderSetup& s, const clpt_test::BatchImage& clpt_img,
                          const clpt_test::BatchImage& ref, const clpt_test::ZTestResult& z) {
  const fs::path dir = fs::path(clpt_test::output_dir()) / "references";
  std::error_code ec;
  fs::create_directories(dir, ec);
  auto to_image = [&](const std::vector<double>& v) {
    clpt::Image im;
    im.width = s.width;
    im.height = s.height;
    im.rgba.assign(v.begin(), v.end());
    return im;
  };
  clpt::Image err;
  err.width = s.width;
  err.height = s.height;
  err.rgba.assign(size_t(s.width) * s.height * 4, 1.0f);
  for (size_t p = 0; p < z.pixel_t.size(); ++p) {
    float t = std::fmin(std::fabs(z.pixel_t[p]) / 5.0f, 1.0f);
    float* px = &err.rgba[p * 4];
    if (z.pixel_failed[p]) {
      px[0] = px[1] = px[2] = 1.0f;
    } else {
      px[0] = z.pixel_t[p] > 0 ? t : 0.0f;
      px[1] = 0.0f;
      px[2] = z.pixel_t[p] < 0 ? t : 0.0f;
    }
  }
  clpt_image_settings is;
  clpt_image_settings_default(&is);
  try {
    clpt::save_exr((dir / (name + "_clpt.exr")).string(), to_image(clpt_img.mean));
    clpt::save_exr((dir / (name + "_reference.exr")).string(), to_image(ref.mean));
    clpt::save_png((dir / (name + "_error.png")).string(), err, is);
    std::printf("wrote %s/%s_{clpt.exr,reference.exr,error.png}\n", dir.string().c_str(), name.c_str());
  } catch (const std::exception& e) {
    ADD_FAILURE() << "cannot write the failure images: " << e.what();
  }
}

// Renders and Z-tests; returns the result (pass_fraction) for the caller to judge.
clpt_test::ZTestResult run_ztest(const std::string& name, const Reference& ref, const RenderSetup& setup, uint32_t spp,
                                 int batches, bool write_on_failure = true) {
  clpt_test::ZTestResult z;
  clpt_scene scene = load_scene(setup);
  if (!scene) return z;
  auto b = render_batches(scene, setup, spp / uint32_t(batches), batches, 1000);
  clpt_scene_release(scene);
  if (int(b.size()) != batches) return z;
  clpt_test::BatchImage img = clpt_test::batch_statistics(b);
  clpt_test::floor_variance(&img, ref.image, ref.meta.value("spp", 1), spp);
  const int channels = (setup.flags & CLPT_RENDER_TRANSPARENT) ? 4 : 3;  // alpha = coverage too
  z = clpt_test::z_test(img, ref.image, 0.01, channels);
  double mc[3] = {0, 0, 0}, mr[3] = {0, 0, 0};
  for (size_t i = 0; i < img.mean.size(); i += 4)
    for (int c = 0; c < 3; ++c) mc[c] += img.mean[i + c], mr[c] += ref.image.mean[i + c];
  std::printf("%s: %ux%u, clpt %u spp (%d batches) vs Mitsuba %d spp: pixels %zu, tested %zu, failed %zu, "
              "pass %.4f, min p %.3g; mean ratio clpt/ref %.4f %.4f %.4f\n",
              name.c_str(), setup.width, setup.height, spp, batches, ref.meta.value("spp", 0), z.pixel_t.size(),
              z.tested, z.failed, z.pass_fraction, z.min_p, mc[0] / mr[0], mc[1] / mr[1], mc[2] / mr[2]);
  for (size_t p = 0, shown = 0; p < z.pixel_failed.size() && shown < 8; ++p)
    if (z.pixel_failed[p] && write_on_failure) {
      const size_t i = p * 4;
      std::printf("  failed pixel (%zu, %zu): t %.2f, clpt %.4g %.4g %.4g, reference %.4g %.4g %.4g\n", p % setup.width,
                  p / setup.width, z.pixel_t[p], img.mean[i], img.mean[i + 1], img.mean[i + 2], ref.image.mean[i],
                  ref.image.mean[i + 1], ref.image.mean[i + 2]);
      ++shown;
    }
  if (write_on_failure && (z.pass_fraction < 0.9975 || std::getenv("CLPT_TEST_WRITE_IMAGES")))
    write_failure_images(name, setup, img, ref.image, z);
  return z;
}

// clpt samples per pixel for each reference (64 × 64): enough for power, a few seconds each on PoCL.
void check_reference(const std::string& name, uint32_t spp, int batches = 64) {
  Reference ref;
  if (!load_reference(name, &ref)) return;
  clpt_test::ZTestResult z = run_ztest(name, ref, ref.setup, spp, batches);
  EXPECT_GE(z.pass_fraction, 0.9975) << name << ": clpt differs from the Mitsuba reference (images under "
                                     << clpt_test::output_dir() << "/references)";
  EXPECT_GT(z.tested, z.pixel_t.size() / 4) << name << ": a good part of the pixels should have variance";
}

TEST(References, CornellBoxAgreesWithMitsuba) {
  CLPT_REQUIRE_API_DEVICE();
  check_reference("cornell_box", 1024);
}

TEST(References, MetallicRoughnessSpheresAgreeWithMitsuba) {
  CLPT_REQUIRE_API_DEVICE();
  check_reference("mr_spheres", 256);
}

TEST(References, TexturedNormalMappedAgreesWithMitsuba) {
  CLPT_REQUIRE_API_DEVICE();
  check_reference("textured_normal", 256);
}

TEST(References, SunOnlyAgreesWithMitsuba) {
  CLPT_REQUIRE_API_DEVICE();
  check_reference("sun_only", 256);
}

TEST(References, HdriOnlyAgreesWithMitsuba) {
  CLPT_REQUIRE_API_DEVICE();
  check_reference("hdri_only", 256);
}

TEST(References, TransparentFilmAgreesWithMitsuba) {
  CLPT_REQUIRE_API_DEVICE();
  check_reference("transparent", 256);
}

// Negative control: the same test must see every albedo 5 % brighter in the Cornell box (the scene
// is committed as tests/data/cornell_box.glb, identical to the built-in host/data/cornell_box.gltf,
// whose JSON form is edited here).
TEST(References, DetectsAlbedoTimesOnePointZeroFive) {
  CLPT_REQUIRE_API_DEVICE();
  Reference ref;
  if (!load_reference("cornell_box", &ref)) return;
  json doc = json::parse(read_text(std::string(CLPT_SOURCE_DIR) + "/host/data/cornell_box.gltf"));
  for (auto& m : doc["materials"]) {
    auto& f = m["pbrMetallicRoughness"]["baseColorFactor"];
    for (int c = 0; c < 3; ++c) f[c] = f[c].get<double>() * 1.05;
  }
  RenderSetup s = ref.setup;
  s.scene_json = doc.dump();
  clpt_test::ZTestResult z = run_ztest("cornell_box_albedo_x1.05", ref, s, 1024, 64, false);
  EXPECT_LT(z.pass_fraction, 0.99) << "albedo x 1.05 went unnoticed: the Z-test has no power";
}

// ---- Cycles (../shared/references): relative MSE where the material models differ ----

double rel_mse(const std::vector<float>& t, const clpt::Image& r, int block) {
  // mean over pixels and RGB of (t − r)² / (r² + 0.01), of block × block means
  const uint32_t w = r.width / block, h = r.height / block;
  double sum = 0;
  for (uint32_t by = 0; by < h; ++by)
    for (uint32_t bx = 0; bx < w; ++bx)
      for (int c = 0; c < 3; ++c) {
        double st = 0, sr = 0;
        for (int y = 0; y < block; ++y)
          for (int x = 0; x < block; ++x) {
            size_t i = (size_t(by * block + y) * r.width + bx * block + x) * 4 + c;
            st += t[i];
            sr += r.rgba[i];
          }
        st /= block * block;
        sr /= block * block;
        sum += (st - sr) * (st - sr) / (sr * sr + 0.01);
      }
  return sum / (double(w) * h * 3);
}

struct CyclesCase {
  const char* scene;      // under ../shared/scenes
  const char* reference;  // under ../shared/references
  uint32_t max_depth, spp, flags;
};

// relMSE and 8×8-block relMSE of clpt (256 × 256) against a Cycles image.
void cycles_rel_mse(const CyclesCase& c, double* rel, double* rel_blk8, double* mean_ratio = nullptr) {
  *rel = *rel_blk8 = -1;
  const std::string scene_path = clpt_test::shared_dir() + "/scenes/" + c.scene;
  const std::string ref_path = clpt_test::shared_dir() + "/references/" + c.reference;
  clpt::Image ref = clpt::load_exr(ref_path);
  RenderSetup s;
  s.scene_path = scene_path;
  s.width = ref.width;
  s.height = ref.height;
  s.max_depth = c.max_depth;
  s.flags = c.flags;
  clpt_scene scene = load_scene(s);
  if (!scene) return;
  auto b = render_batches(scene, s, c.spp, 1, 7);
  clpt_scene_release(scene);
  if (b.empty()) return;
  *rel = rel_mse(b[0], ref, 1);
  *rel_blk8 = rel_mse(b[0], ref, 8);
  double st[3] = {0, 0, 0}, sr[3] = {0, 0, 0};  // whole-image means per channel
  for (size_t i = 0; i < ref.rgba.size(); ++i)
    if (i % 4 != 3) st[i % 4] += b[0][i], sr[i % 4] += ref.rgba[i];
  if (mean_ratio)
    for (int k = 0; k < 3; ++k) mean_ratio[k] = sr[k] > 0 ? st[k] / sr[k] : 0.0;
  std::printf("%s vs %s: clpt %u spp, relMSE %.3e, 8x8-block relMSE %.3e, mean ratio %.4f %.4f %.4f\n", c.scene,
              c.reference, c.spp, *rel, *rel_blk8, st[0] / sr[0], st[1] / sr[1], st[2] / sr[2]);
}

#define REQUIRE_SHARED(path)                                                                         \
  if (!clpt_test::file_exists(clpt_test::shared_dir() + "/" + path))                                \
  GTEST_SKIP() << clpt_test::shared_dir() << "/" << path << " is absent (the project's shared data)"

// Lambert reference, clpt's glTF BRDF at roughness 1 / metallic 0: they differ by the material
// alone. Mitsuba with this BRDF against Mitsuba with Lambert on the same scene (tests/bench/
// RESULTS.md, "Issue #6"): mean ratio 0.991 / 0.995 / 1.004 (R, G, B), relMSE of 8 × 8 block means
// 3.3e-4. Bounds: per pixel, clpt's noise at 32 spp (measured 2.8e-3 at 64 spp, ∝ 1/spp: 5.5e-3)
// + Cycles' (2.4e-5) + the material term (4.6e-4) ≈ 6e-3, bound 1.2e-2 (2×); of 8 × 8 block means
// noise ≈ 9e-5 + material 3.3e-4 ≈ 4.3e-4 (measured 3.7e-4 at 64 spp), bound 8e-4 (≈ 2×): a further
// uniform 3 % error would add ≈ 7e-4 and fail it.
TEST(CyclesReferences, CornellBoxPureDiffuseRelMse) {
  CLPT_REQUIRE_API_DEVICE();
  REQUIRE_SHARED("references/CornellBox/cycles_purediffuse_4096spp.exr");
  double rel, blk;
  cycles_rel_mse({"CornellBox/CornellBox.gltf", "CornellBox/cycles_purediffuse_4096spp.exr", 65, 32, 0}, &rel, &blk);
  EXPECT_GE(rel, 0.0);
  EXPECT_LT(rel, 1.2e-2);
  EXPECT_LT(blk, 8e-4);
}

// Textured glTF scenes against Cycles' Principled BSDF (Blender's glTF importer), lit by the scenes'
// delta sun, energy compensation on (Cycles' multiscatter GGX), 32 spp. Two checks:
//  - the whole-image mean per channel within 3 % of Cycles (measured on PoCL: WaterBottle 0.998 …
//    0.999, Suzanne 0.989 … 1.001, RoughnessSpheresGrid 1.001; at 256 spp 0.995 … 1.016,
//    tests/bench/RESULTS.md). Not for DamagedHelmet: 61 % of its energy is in sub-pixel sun glints
//    (0.1 % of the pixels), which 32 spp has not found yet (0.83 … 0.87 here, 1.000 … 1.009 at 256 spp);
//  - the relMSE of 8 × 8 block means (noise averaged out; what is left is the material difference)
//    below about 2× its measured value: 9.5e-6, 3.7e-5, 1.75e-4, 7.9e-4. With the (r² + 0.01)
//    denominator dark images weigh little: a uniform brightness error of 3 %, 7 %, 4.5 % and 17 %
//    respectively would reach the bound on its own (sensitivity Σ b²/(b² + 0.01) of each reference).
struct CyclesBound {
  CyclesCase c;
  const char* ref_file;  // for REQUIRE_SHARED
  double block_bound;
  double mean_tolerance;  // 0: not checked
};

void PrintTo(const CyclesBound& b, std::ostream* os) { *os << b.c.scene; }

class CyclesTextured : public ::testing::TestWithParam<CyclesBound> {};

TEST_P(CyclesTextured, MeanAndBlockRelMseWithinTheMaterialDifference) {
  CLPT_REQUIRE_API_DEVICE();
  const CyclesBound& b = GetParam();
  REQUIRE_SHARED(std::string("references/") + b.ref_file);
  REQUIRE_SHARED(std::string("scenes/") + b.c.scene);
  double rel, blk, ratio[3] = {0, 0, 0};
  cycles_rel_mse(b.c, &rel, &blk, ratio);
  EXPECT_GE(rel, 0.0);
  EXPECT_LT(blk, b.block_bound) << b.c.scene << ": per-pixel relMSE " << rel;
  if (b.mean_tolerance > 0) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ratio[k], 1.0, b.mean_tolerance) << b.c.scene << " channel " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Scenes, CyclesTextured,
    ::testing::Values(
        CyclesBound{{"WaterBottle/PF_WaterBottle_MR.cam.gltf", "WaterBottle/cycles_2048spp.exr", 65, 32,
                     CLPT_RENDER_ENERGY_COMPENSATION},
                    "WaterBottle/cycles_2048spp.exr", 2e-5, 0.03},
        CyclesBound{{"Suzanne/Suzanne.cam.gltf", "Suzanne/cycles_2048spp.exr", 65, 32, CLPT_RENDER_ENERGY_COMPENSATION},
                    "Suzanne/cycles_2048spp.exr", 7.5e-5, 0.03},
        CyclesBound{{"RoughnessSpheresGrid/PBR_RoughnessLevels_Grid.cam.gltf", "RoughnessSpheresGrid/cycles_2048spp.exr",
                     65, 32, CLPT_RENDER_ENERGY_COMPENSATION},
                    "RoughnessSpheresGrid/cycles_2048spp.exr", 3.5e-4, 0.03},
        CyclesBound{{"DamagedHelmet/DamagedHelmet.cam.gltf", "DamagedHelmet/cycles_2048spp.exr", 65, 32,
                     CLPT_RENDER_ENERGY_COMPENSATION},
                    "DamagedHelmet/cycles_2048spp.exr", 1.6e-3, 0.0}),
    [](const ::testing::TestParamInfo<CyclesBound>& p) {
      std::string n = p.param.c.scene;
      return n.substr(0, n.find('/'));
    });

}  // namespace

namespace {

// Convergence (#6 item 4, the cheap end): for every committed reference, relMSE against it falls
// as 1/spp — no bias floor — from 4 to 128 spp with independent samples (the theory's −1; the
// default Sobol sampler is steeper, see tests/unit/test_render.cpp). The reference's own noise
// (its var_of_mean, in the same relMSE units) is subtracted; 8 seeds a point.
double convergence_slope(const std::string& name, std::string* table) {
  Reference ref;
  if (!load_reference(name, &ref)) return 0.0;
  RenderSetup s = ref.setup;
  s.flags |= CLPT_RENDER_INDEPENDENT_SAMPLER;
  clpt_scene scene = load_scene(s);
  if (!scene) return 0.0;
  double ref_noise = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < ref.image.mean.size(); ++i) {
    if (i % 4 == 3) continue;
    const double r = ref.image.mean[i];
    ref_noise += ref.image.var_of_mean[i] / (r * r + 1e-2);
    ++n;
  }
  ref_noise /= double(n);
  std::vector<double> xs, ys;
  for (uint32_t spp = 4; spp <= 128; spp *= 2) {
    const std::vector<std::vector<float>> imgs = render_batches(scene, s, spp, 8, 7000);
    double e = 0.0;
    for (const std::vector<float>& img : imgs) {
      double ei = 0.0;
      for (size_t i = 0; i < img.size(); ++i) {
        if (i % 4 == 3) continue;
        const double r = ref.image.mean[i], d = img[i] - r;
        ei += d * d / (r * r + 1e-2);
      }
      e += ei / double(n);
    }
    e = e / double(imgs.size()) - ref_noise;
    xs.push_back(std::log(double(spp)));
    ys.push_back(std::log(std::max(e, 1e-30)));
    *table += " " + std::to_string(spp) + ":" + std::to_string(e).substr(0, 9);
  }
  clpt_scene_release(scene);
  const double mx = std::accumulate(xs.begin(), xs.end(), 0.0) / double(xs.size());
  const double my = std::accumulate(ys.begin(), ys.end(), 0.0) / double(ys.size());
  double sxy = 0.0, sxx = 0.0;
  for (size_t i = 0; i < xs.size(); ++i) {
    sxy += (xs[i] - mx) * (ys[i] - my);
    sxx += (xs[i] - mx) * (xs[i] - mx);
  }
  return sxy / sxx;
}

TEST(References, EveryReferenceConvergesAsOneOverSpp) {
  CLPT_REQUIRE_API_DEVICE();
  for (const char* name : {"cornell_box", "mr_spheres", "textured_normal", "sun_only", "hdri_only", "transparent"}) {
    std::string table;
    const double slope = convergence_slope(name, &table);
    std::printf("%s: slope %.3f (relMSE:%s)\n", name, slope, table.c_str());
    RecordProperty(std::string("slope_") + name, std::to_string(slope));
    EXPECT_NEAR(slope, -1.0, 0.15) << name << ": a flatter slope is a bias floor against the reference";
  }
}

}  // namespace
