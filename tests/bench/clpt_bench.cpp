// clpt_bench — throughput benchmarks through the C API (plus the film module to read references).
//
//   clpt_bench [--device D] [--shared DIR] [--seconds S] [--only NAME]
//
// Sections: kernel build (cold / cached), samples per second (Cornell box 512², DamagedHelmet
// 512²), BVH build rate and device memory per triangle (DamagedHelmetGrid), Cornell box error
// against the Mitsuba 3 reference, the sampler (Sobol vs independent relMSE at equal spp), kernel
// specialisation (features) and the BVH layouts (layout: binary vs compressed 8-wide). Scenes from
// ../shared are skipped when absent.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../gltf_builder.h"
#include "../png_util.h"
#include "clpt/clpt.h"
#include "film/film.h"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Options {
  std::string device = "";
  std::string shared = CLPT_SHARED_DIR_DEFAULT;
  double seconds = 5.0;
  std::string only;
  std::string stack_variants;  // --only stack: comma-separated keys, "" = all
  std::string feature_scenes;  // --only features: comma-separated substrings of the scene paths, "" = all
};

bool exists(const std::string& p) { return access(p.c_str(), R_OK) == 0; }

std::string make_temp_dir() {
  char tmpl[] = "/tmp/clpt-bench-XXXXXX";
  const char* d = mkdtemp(tmpl);
  return d ? d : "";
}

clpt_context context(const std::string& cache_dir) {
  clpt_context_options o;
  clpt_context_options_default(&o);
  o.cache_dir = cache_dir.c_str();
  clpt_context ctx = nullptr;
  if (clpt_context_create(&o, &ctx) != CLPT_OK) {
    std::fprintf(stderr, "cannot create a context\n");
    std::exit(1);
  }
  return ctx;
}

clpt_scene load(clpt_context ctx, const std::string& path) {
  clpt_scene s = nullptr;
  clpt_status st = path.empty() ? clpt_scene_load_default(ctx, &s) : clpt_scene_load_file(ctx, path.c_str(), &s);
  if (st != CLPT_OK) {
    std::fprintf(stderr, "load failed: %s\n", clpt_context_last_error(ctx));
    std::exit(1);
  }
  return s;
}

clpt_renderer renderer(clpt_context ctx, clpt_scene s, int32_t dev, uint32_t w, uint32_t h, uint32_t depth,
                       uint32_t seed = 0) {
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = w;
  rs.height = h;
  rs.max_depth = depth;
  rs.seed = seed;
  clpt_renderer r = nullptr;
  if (clpt_renderer_create(ctx, s, dev, &rs, &r) != CLPT_OK) {
    std::fprintf(stderr, "renderer failed: %s\n", clpt_context_last_error(ctx));
    std::exit(1);
  }
  return r;
}

// Renders for about `seconds` after a warm-up; returns samples (pixel samples) per second.
double samples_per_second(clpt_renderer r, uint32_t w, uint32_t h, double seconds, uint32_t* spp_out) {
  clpt_renderer_render(r, 2);  // warm-up: first launches, adaptive launch size
  uint32_t before = 0, after = 0;
  clpt_renderer_sample_count(r, &before);
  auto t0 = Clock::now();
  uint32_t batch = 1;
  while (since(t0) < seconds) {
    auto b0 = Clock::now();
    if (clpt_renderer_render(r, batch) != CLPT_OK) {
      std::fprintf(stderr, "render failed: %s\n", clpt_renderer_last_error(r));
      std::exit(1);
    }
    if (since(b0) < 0.5) batch *= 2;
  }
  double dt = since(t0);
  clpt_renderer_sample_count(r, &after);
  *spp_out = after - before;
  return double(after - before) * w * h / dt;
}

// Samples/s of n renderers that stay alive and take turns, `rounds` rounds of `seconds` each; the
// best round of each counts, so other load on the machine biases none of them.
std::vector<double> best_rates(const clpt_renderer* r, size_t n, uint32_t w, uint32_t h, int rounds, double seconds) {
  std::vector<double> rate(n, 0.0);
  for (int round = 0; round < rounds; ++round)
    for (size_t k = 0; k < n; ++k) {
      uint32_t spp = 0;
      rate[k] = std::max(rate[k], samples_per_second(r[k], w, h, seconds, &spp));
    }
  return rate;
}

// A table's name for a scene ("" = the built-in Cornell box); lit: " + courtyard.hdr" after a file's.
std::string scene_label(const std::string& path, bool lit) {
  if (path.empty()) return "Cornell box (built in)";
  return path.substr(path.find_last_of('/') + 1) + (lit ? " + courtyard.hdr" : "");
}

void section(const char* title) { std::printf("\n## %s\n\n", title); }

// ---- Environment lighting: DamagedHelmet under the courtyard HDRI vs Cycles ----
// Importance sampling of the map (luminance × sin θ, MIS with the BSDF) against uniform sphere
// sampling (MIS too), at equal samples, 256², max depth 65 (Cycles' 64 bounces), the scene's sun on
// (the reference's meta.json: directional lights as delta lights). relMSE over pixels and channels
// of (t − r)² / (r² + 0.01) with the brightest 0.1 % of reference pixels (sub-pixel sun glints on
// metal, references/README.md) masked.
void env_section(clpt_context ctx, uint32_t dev, const std::string& shared) {
  section("Environment map: DamagedHelmet under courtyard (strength 1) vs Cycles 2048 spp, 256x256");
  const std::string scene = shared + "/scenes/DamagedHelmet/DamagedHelmet.cam.gltf";
  const std::string ref_path = shared + "/references/DamagedHelmet/cycles_hdri-courtyard_2048spp.exr";
  std::string map = shared + "/scenes/HDRI/courtyard.exr";
  if (!exists(scene) || !exists(ref_path) || !exists(map)) {
    std::printf("skipped: scene, reference or map not found under %s\n", shared.c_str());
    return;
  }
  const clpt::Image ref = clpt::load_exr(ref_path);
  const size_t pixels = size_t(ref.width) * ref.height;
  std::vector<float> lum(pixels);
  for (size_t i = 0; i < pixels; ++i)
    lum[i] = 0.2126f * ref.rgba[4 * i] + 0.7152f * ref.rgba[4 * i + 1] + 0.0722f * ref.rgba[4 * i + 2];
  std::vector<float> sorted = lum;
  std::sort(sorted.begin(), sorted.end());
  const float cut = sorted[size_t(0.999 * double(pixels - 1))];
  clpt_scene s = load(ctx, scene);
  for (int uniform = 0; uniform < 2; ++uniform) {
    clpt_renderer r = renderer(ctx, s, int32_t(dev), ref.width, ref.height, 65, 1);
    if (clpt_renderer_set_environment_map(r, map.c_str()) != CLPT_OK) {
      // tinyexr reads no DWAB: fall back to the map's Radiance copy (8-bit mantissas).
      std::printf("(%s)\n", clpt_renderer_last_error(r));
      map = shared + "/scenes/HDRI/courtyard.hdr";
      if (clpt_renderer_set_environment_map(r, map.c_str()) != CLPT_OK) {
        std::printf("skipped: %s\n", clpt_renderer_last_error(r));
        clpt_renderer_release(r);
        break;
      }
      std::printf("(map: %s)\n\n", map.c_str());
    }
    if (uniform == 0)
      std::printf("| sampling | spp | seconds | relMSE (brightest 0.1 %% masked) | mean ratio R, G, B (masked) |\n"
                  "|---|---:|---:|---:|---|\n");
    clpt_environment env;
    clpt_environment_default(&env);
    env.uniform_sampling = uniform;
    clpt_renderer_set_environment(r, &env);
    clpt_renderer_render(r, 1);  // warm-up: kernel build, first launch
    clpt_renderer_reset(r);
    std::vector<float> img(pixels * 4);
    uint32_t total = 0;
    double secs = 0.0;
    for (uint32_t target = 4; target <= 64; target *= 4) {
      auto t0 = Clock::now();
      clpt_renderer_render(r, target - total);
      secs += since(t0);
      total = target;
      clpt_renderer_read_linear(r, img.data(), img.size());
      double e = 0.0, sum[3] = {0, 0, 0}, rsum[3] = {0, 0, 0};
      size_t n = 0;
      for (size_t i = 0; i < pixels; ++i) {
        if (lum[i] > cut) continue;
        for (int c = 0; c < 3; ++c) {
          const double t = img[4 * i + c], rv = ref.rgba[4 * i + c];
          e += (t - rv) * (t - rv) / (rv * rv + 1e-2);
          sum[c] += t;
          rsum[c] += rv;
        }
        ++n;
      }
      std::printf("| %s | %u | %.2f | %.3e | %.3f, %.3f, %.3f |\n", uniform ? "uniform sphere" : "importance (luminance x sin)",
                  total, secs, e / (3.0 * double(n)), sum[0] / rsum[0], sum[1] / rsum[1], sum[2] / rsum[2]);
    }
    clpt_renderer_release(r);
  }
  clpt_scene_release(s);
}

// ---- Texture filtering: a checkerboard plane seen at grazing angles ----
// An emissive checker (256² texels, 8-texel checks, 0 / 1 after sRGB decoding) on a 40 × 40 plane
// with 10 UV periods, camera 1 above it looking down 0.2 rad; max depth 0 shows the emission
// alone, so the only error left is that of the pixel integral of the texture. minFilter LINEAR
// (no mipmap mode) turns mip mapping off; no minFilter is trilinear.
std::string checker_plane(bool mips) {
  const int n = 256, check = 8;
  std::vector<uint8_t> px(size_t(n) * n * 3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      for (int c = 0; c < 3; ++c) px[(size_t(y) * n + x) * 3 + c] = ((x / check + y / check) % 2) ? 255 : 0;
  clpt_test::GltfBuilder b;
  b.image_uris.push_back(clpt_test::data_uri("image/png", clpt_test::encode_png8(n, n, 3, px)));
  b.samplers.push_back(mips ? "{}" : "{\"minFilter\":9729}");
  b.textures.push_back({0, 0});
  clpt_test::GltfMaterial m;
  m.base[0] = m.base[1] = m.base[2] = 0.0f;
  m.emissive[0] = m.emissive[1] = m.emissive[2] = 1.0f;
  m.emissive_texture = 0;
  b.materials.push_back(m);
  clpt_test::GltfMesh plane;
  const float h = 20.0f, periods = 10.0f;
  plane.positions = {-h, 0, h, h, 0, h, h, 0, -h, -h, 0, -h};
  plane.normals = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
  plane.uvs = {0, periods, periods, periods, periods, 0, 0, 0};
  plane.indices = {0, 1, 2, 0, 2, 3};
  b.meshes.push_back(plane);
  b.camera = true;
  b.cam_pos[0] = 0.3f, b.cam_pos[1] = 1.0f, b.cam_pos[2] = 19.0f;
  b.cam_rot_x = -0.2f;
  b.cam_yfov = 0.8f;
  return b.json();
}

clpt_scene load_json(clpt_context ctx, const std::string& js, const char* name) {
  clpt_scene s = nullptr;
  if (clpt_scene_load_memory(ctx, js.data(), js.size(), nullptr, name, &s) != CLPT_OK) {
    std::fprintf(stderr, "load failed: %s\n", clpt_context_last_error(ctx));
    std::exit(1);
  }
  return s;
}

std::vector<float> render_linear(clpt_context ctx, clpt_scene s, int32_t dev, uint32_t w, uint32_t h,
                                 uint32_t depth, uint32_t spp, uint32_t seed, double* seconds = nullptr) {
  clpt_renderer r = renderer(ctx, s, dev, w, h, depth, seed);
  auto t0 = Clock::now();
  clpt_renderer_render(r, spp);
  if (seconds) *seconds = since(t0);
  std::vector<float> img(size_t(w) * h * 4);
  clpt_renderer_read_linear(r, img.data(), img.size());
  clpt_renderer_release(r);
  return img;
}

// relMSE, the mean over RGB of (x − r)² / (r² + 0.01), over the pixels of two RGBA images that
// keep(pixel) accepts.
template <typename Keep>
double rel_mse_where(const float* x, const float* ref, size_t pixels, Keep keep) {
  double e = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < pixels; ++i) {
    if (!keep(i)) continue;
    for (int c = 0; c < 3; ++c) {
      const double d = double(x[4 * i + c]) - ref[4 * i + c];
      e += d * d / (double(ref[4 * i + c]) * ref[4 * i + c] + 1e-2);
    }
    n += 3;
  }
  return e / double(n);
}

double rel_mse(const std::vector<float>& x, const std::vector<float>& ref) {
  return rel_mse_where(x.data(), ref.data(), x.size() / 4, [](size_t) { return true; });
}

// Per-pixel luminance of an RGBA reference, and the luminance above which its brightest 0.1 % lie
// (sub-pixel sun glints, left out of the comparison: ../shared/references/README.md); INFINITY
// when nothing is left out.
std::vector<float> luminance(const float* rgba, size_t pixels) {
  std::vector<float> lum(pixels);
  for (size_t i = 0; i < pixels; ++i) lum[i] = 0.2126f * rgba[4 * i] + 0.7152f * rgba[4 * i + 1] + 0.0722f * rgba[4 * i + 2];
  return lum;
}
float brightest_cut(std::vector<float> lum, bool leave_out) {
  if (!leave_out) return INFINITY;
  std::sort(lum.begin(), lum.end());
  return lum[size_t(0.999 * double(lum.size() - 1))];
}

// The render times at which a progressive render's error first reaches 1e-2 and 1e-3, log–log
// interpolated between the checkpoints around each target; -1 until reached.
struct TimeToError {
  double t_at[2] = {-1.0, -1.0};
  double prev_e = 0.0, prev_t = 0.0;
  void add(double e, double secs, uint32_t spp) {
    const double targets[2] = {1e-2, 1e-3};
    for (int j = 0; j < 2; ++j)
      if (t_at[j] < 0.0 && e <= targets[j] && spp > 1) {
        const double f = prev_e > e ? std::log(prev_e / targets[j]) / std::log(prev_e / e) : 1.0;
        const double lt = std::log(std::max(prev_t, 1e-9));
        t_at[j] = std::exp(lt + f * (std::log(secs) - lt));
      }
    prev_e = e;
    prev_t = secs;
  }
  bool done() const { return t_at[1] >= 0.0; }
};


// ---- Path tracing (issue #3): samples/s at 1920×1080, max depth 8, and time to a target error ----
// Scenes: the Cornell box (built in) and DamagedHelmet under courtyard (its sun on). Samples/s for
// the default settings (Sobol, energy compensation) and with each turned off. Time to relMSE 1e-2
// and 1e-3 at 512²: against a converged render of the same scene by clpt itself (another seed,
// `ref_spp` samples; its own noise, estimated from the error at low spp × n / ref_spp, is
// subtracted); agreement with independent renderers is measured separately (`--only error`, the
// reference tests). relMSE = mean over pixels and channels of (t − r)² / (r² + 0.01), the
// brightest 0.1 % of reference pixels (sub-pixel sun glints) masked for the helmet.
struct PtScene {
  const char* name;
  std::string path;  // "" = default scene
  std::string hdri;  // "" = none
};

clpt_renderer pt_renderer(clpt_context ctx, clpt_scene s, uint32_t dev, const PtScene& sc, uint32_t w,
                          uint32_t h, uint32_t depth, uint32_t seed, uint32_t flags) {
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = w;
  rs.height = h;
  rs.max_depth = depth;
  rs.seed = seed;
  rs.flags = flags;
  clpt_renderer r = nullptr;
  if (clpt_renderer_create(ctx, s, int32_t(dev), &rs, &r) != CLPT_OK) {
    std::fprintf(stderr, "renderer failed: %s\n", clpt_context_last_error(ctx));
    std::exit(1);
  }
  if (!sc.hdri.empty() && clpt_renderer_set_environment_map(r, sc.hdri.c_str()) != CLPT_OK) {
    std::fprintf(stderr, "environment map failed: %s\n", clpt_renderer_last_error(r));
    std::exit(1);
  }
  return r;
}

void pt_section(clpt_context ctx, uint32_t dev, const std::string& shared, double seconds, uint32_t ref_spp) {
  std::vector<PtScene> scenes = {{"Cornell box", "", ""}};
  const std::string helmet = shared + "/scenes/DamagedHelmet/DamagedHelmet.cam.gltf";
  const std::string hdri = shared + "/scenes/HDRI/courtyard.hdr";  // tinyexr reads no DWAB (.exr)
  if (exists(helmet) && exists(hdri)) scenes.push_back({"DamagedHelmet + courtyard.hdr", helmet, hdri});
  else std::printf("(DamagedHelmet or courtyard.hdr not under %s: Cornell box only)\n", shared.c_str());

  section("Path tracing: samples/s at 1920x1080, max depth 8");
  std::printf("| scene | settings | Msamples/s | ratio to default | spp in the run |\n|---|---|---:|---:|---:|\n");
  const struct {
    const char* name;
    uint32_t flags;
  } settings[] = {{"default (Sobol, energy compensation)", CLPT_RENDER_ENERGY_COMPENSATION},
                  {"independent sampler", CLPT_RENDER_ENERGY_COMPENSATION | CLPT_RENDER_INDEPENDENT_SAMPLER},
                  {"no energy compensation", 0u}};
  for (const PtScene& sc : scenes) {
    clpt_scene s = load(ctx, sc.path);
    double base = 0.0;
    for (const auto& st : settings) {
      clpt_renderer r = pt_renderer(ctx, s, dev, sc, 1920, 1080, 8, 0, st.flags);
      uint32_t spp = 0;
      const double sps = samples_per_second(r, 1920, 1080, seconds, &spp);
      if (base == 0.0) base = sps;
      std::printf("| %s | %s | %.1f | %.2f | %u |\n", sc.name, st.name, sps / 1e6, sps / base, spp);
      clpt_renderer_release(r);
    }
    clpt_scene_release(s);
  }

  section("Path tracing: time to relMSE 1e-2 and 1e-3 at 512x512 (max depth 8)");
  std::printf("reference: the same scene by clpt, seed 1000, %u spp; its noise subtracted.\n\n", ref_spp);
  std::printf("| scene | settings | spp | render s | relMSE (ref. noise subtracted) |\n|---|---|---:|---:|---:|\n");
  std::vector<std::string> summary;
  for (const PtScene& sc : scenes) {
    clpt_scene s = load(ctx, sc.path);
    const uint32_t w = 512, h = 512;
    std::vector<float> ref(size_t(w) * h * 4);
    {
      clpt_renderer r = pt_renderer(ctx, s, dev, sc, w, h, 8, 1000, CLPT_RENDER_ENERGY_COMPENSATION);
      clpt_renderer_render(r, ref_spp);
      clpt_renderer_read_linear(r, ref.data(), ref.size());
      clpt_renderer_release(r);
    }
    const size_t pixels = size_t(w) * h;
    const std::vector<float> lum = luminance(ref.data(), pixels);
    const float cut = brightest_cut(lum, !sc.path.empty());
    for (int k = 0; k < 2; ++k) {
      const uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION | (k ? CLPT_RENDER_INDEPENDENT_SAMPLER : 0u);
      clpt_renderer r = pt_renderer(ctx, s, dev, sc, w, h, 8, 0, flags);
      clpt_renderer_render(r, 1);  // warm-up: kernel build, first launch, launch size
      clpt_renderer_reset(r);
      std::vector<float> img(pixels * 4);
      double secs = 0.0, ref_noise = -1.0;
      uint32_t total = 0;
      TimeToError tte;
      for (uint32_t target = 1; target <= ref_spp / 4; target *= 2) {
        auto t0 = Clock::now();
        clpt_renderer_render(r, target - total);
        secs += since(t0);
        total = target;
        clpt_renderer_read_linear(r, img.data(), img.size());
        const double e = rel_mse_where(img.data(), ref.data(), pixels, [&](size_t i) { return lum[i] <= cut; });
        // Error ≈ σ²/n + σ²/ref_spp: at 4 spp the reference's share is 4/ref_spp of the total.
        if (ref_noise < 0.0 && total >= 4) ref_noise = e * double(total) / double(ref_spp);
        const double corrected = e - std::max(0.0, ref_noise);
        std::printf("| %s | %s | %u | %.3f | %.3e |\n", sc.name, k ? "independent" : "Sobol", total, secs, corrected);
        tte.add(corrected, secs, total);
        if (tte.done()) break;
      }
      const double* t_at = tte.t_at;
      char line[256];
      std::snprintf(line, sizeof(line), "| %s | %s | %s | %s |", sc.name, k ? "independent" : "Sobol",
                    t_at[0] >= 0 ? (std::to_string(t_at[0]).substr(0, 6) + " s").c_str() : "not reached",
                    t_at[1] >= 0 ? (std::to_string(t_at[1]).substr(0, 6) + " s").c_str() : "not reached");
      summary.push_back(line);
      clpt_renderer_release(r);
    }
    clpt_scene_release(s);
  }
  std::printf("\n| scene | sampler | time to relMSE 1e-2 | time to 1e-3 |\n|---|---|---:|---:|\n");
  for (const std::string& l : summary) std::printf("%s\n", l.c_str());
}


// ---- Light transport options (issue #5): relMSE against time, each option on and off ----
// Against the independent references of ../shared/references (256², 64 bounces = max depth 65):
// the Cornell box vs Mitsuba 3 (Lambert; the glTF BRDF at roughness 1 differs from Lambert by
// −0.9/−0.5/+0.4 % per channel, a floor near 3e-4) and DamagedHelmet under courtyard vs Cycles
// (Principled BSDF; the brightest 0.1 % of reference pixels masked; the map read from its .hdr copy
// since tinyexr reads no DWAB). Times are render seconds (kernel build excluded), progressive
// doubling of spp; the time to a target is interpolated log-log between checkpoints.
void options_section(clpt_context ctx, uint32_t dev, const std::string& shared, double max_seconds) {
  struct Case {
    const char* name;
    std::string scene, hdri, ref;
  };
  std::vector<Case> cases = {
      {"Cornell box vs Mitsuba", "", "", shared + "/references/CornellBox/mitsuba_16384spp.exr"},
      {"DamagedHelmet + courtyard vs Cycles", shared + "/scenes/DamagedHelmet/DamagedHelmet.cam.gltf",
       shared + "/scenes/HDRI/courtyard.hdr", shared + "/references/DamagedHelmet/cycles_hdri-courtyard_2048spp.exr"}};
  struct Option {
    const char* name;
    uint32_t flags;
    int uniform_env;
  };
  const Option options[] = {{"default (Sobol, compensation, env importance)", CLPT_RENDER_ENERGY_COMPENSATION, 0},
                            {"independent sampler", CLPT_RENDER_ENERGY_COMPENSATION | CLPT_RENDER_INDEPENDENT_SAMPLER, 0},
                            {"no energy compensation", 0u, 0},
                            {"uniform env sampling", CLPT_RENDER_ENERGY_COMPENSATION, 1}};
  section("Light transport options: relMSE against time vs independent references, 256x256, max depth 65");
  std::vector<std::string> summary;
  for (const Case& c : cases) {
    if (!exists(c.ref) || (!c.scene.empty() && !exists(c.scene)) || (!c.hdri.empty() && !exists(c.hdri))) {
      std::printf("%s: skipped (files not under %s)\n", c.name, shared.c_str());
      continue;
    }
    const clpt::Image ref = clpt::load_exr(c.ref);
    const size_t pixels = size_t(ref.width) * ref.height;
    const std::vector<float> lum = luminance(ref.rgba.data(), pixels);
    const float cut = brightest_cut(lum, !c.scene.empty());
    clpt_scene s = load(ctx, c.scene);
    std::printf("\n%s\n\n| option | spp | render s | relMSE |\n|---|---:|---:|---:|\n", c.name);
    for (const Option& op : options) {
      if (op.uniform_env && c.hdri.empty()) continue;
      PtScene sc{c.name, c.scene, c.hdri};
      clpt_renderer r = pt_renderer(ctx, s, dev, sc, ref.width, ref.height, 65, 1, op.flags);
      if (!c.hdri.empty()) {
        clpt_environment env;
        clpt_environment_default(&env);
        env.uniform_sampling = op.uniform_env;
        clpt_renderer_set_environment(r, &env);
      }
      clpt_renderer_render(r, 1);  // warm-up
      clpt_renderer_reset(r);
      std::vector<float> img(pixels * 4);
      double secs = 0.0, last_e = 0.0;
      uint32_t total = 0;
      TimeToError tte;
      for (uint32_t target = 1; target <= 4096 && secs < max_seconds; target *= 2) {
        auto t0 = Clock::now();
        clpt_renderer_render(r, target - total);
        secs += since(t0);
        total = target;
        clpt_renderer_read_linear(r, img.data(), img.size());
        const double e = rel_mse_where(img.data(), ref.rgba.data(), pixels, [&](size_t i) { return lum[i] <= cut; });
        last_e = e;
        std::printf("| %s | %u | %.2f | %.3e |\n", op.name, total, secs, e);
        tte.add(e, secs, total);
        if (tte.done()) break;
      }
      const double* t_at = tte.t_at;
      char line[320];
      auto fmt_t = [&](double t) {
        char b[64];
        if (t >= 0.0) std::snprintf(b, sizeof(b), "%.2f s", t);
        else std::snprintf(b, sizeof(b), "not reached (%.1e at %u spp)", last_e, total);
        return std::string(b);
      };
      std::snprintf(line, sizeof(line), "| %s | %s | %s | %s |", c.name, op.name, fmt_t(t_at[0]).c_str(),
                    fmt_t(t_at[1]).c_str());
      summary.push_back(line);
      clpt_renderer_release(r);
    }
    clpt_scene_release(s);
  }
  std::printf("\n| scene | option | time to relMSE 1e-2 | time to 1e-3 |\n|---|---|---:|---:|\n");
  for (const std::string& l : summary) std::printf("%s\n", l.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--device") o.device = next();
    else if (a == "--shared") o.shared = next();
    else if (a == "--seconds") o.seconds = std::atof(next().c_str());
    else if (a == "--only") o.only = next();
    else if (a == "--stack-variants") o.stack_variants = next();
    else if (a == "--feature-scenes") o.feature_scenes = next();
    else {
      std::fprintf(stderr, "usage: clpt_bench [--device D] [--shared DIR] [--seconds S] [--only NAME[,NAME...]] [--stack-variants KEY,...] [--feature-scenes TEXT,...]\n");
      return 2;
    }
  }
  // --only takes a comma-separated list of sections; "options", "pt" and "stack" run only when named.
  auto named = [&](const char* name) { return ("," + o.only + ",").find("," + std::string(name) + ",") != std::string::npos; };
  auto want = [&](const char* name) { return o.only.empty() || named(name); };

  std::string cache = make_temp_dir();
  clpt_context ctx = context(cache);
  uint32_t dev = 0;
  if (clpt_device_select(ctx, o.device.c_str(), &dev) != CLPT_OK) {
    std::fprintf(stderr, "%s\n", clpt_context_last_error(ctx));
    return 1;
  }
  clpt_device_info di;
  clpt_device_get_info(ctx, dev, &di);
  std::printf("# clpt_bench\n\ndevice: %s (%s, driver %s), %u compute units\n", di.name, di.platform, di.driver_version,
              di.compute_units);
  const std::string helmet = o.shared + "/scenes/DamagedHelmet/DamagedHelmet.cam.gltf";
  const std::string grid = o.shared + "/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf";
  const std::string hdr = o.shared + "/scenes/HDRI/courtyard.hdr";

  if (want("build")) {
    section("Kernel build: cold (empty clpt cache) and from clpt's binary cache");
    // PoCL compiles machine code lazily at the first launch of a work-group size, so the first
    // launch (1 sample at 64x64) is timed too: build + first launch is what a user waits for.
    // NVIDIA's driver keeps its own cache of compiled programs (~/.nv/ComputeCache): a truly cold
    // build there needs CUDA_CACHE_DISABLE=1 (tests/gpu/run.sh section "compile" sets it).
    auto env_or = [](const char* name) { return std::getenv(name) ? std::getenv(name) : "unset"; };
    std::printf("(CUDA_CACHE_DISABLE=%s, CLPT_PT_NEE_LOOP=%s, CLPT_KERNEL_OPTIONS=%s)\n\n", env_or("CUDA_CACHE_DISABLE"),
                env_or("CLPT_PT_NEE_LOOP"), env_or("CLPT_KERNEL_OPTIONS"));
    std::printf("| scene | kernel | case | build s | from cache | first launch s |\n|---|---|---|---:|---|---:|\n");
    std::vector<std::string> scenes = {""};
    if (exists(helmet)) scenes.push_back(helmet);
    for (const std::string& path : scenes) {
      clpt_scene s = load(ctx, path);
      const bool lit = !path.empty() && exists(hdr);
      // CLPT_BENCH_BUILD_KERNELS=mega: the single kernel only; =nosplit: not the six programs at
      // once (run.sh, to fit a call).
      const char* which = std::getenv("CLPT_BENCH_BUILD_KERNELS");
      const bool mega_only = which && std::strcmp(which, "mega") == 0;
      const bool no_split = which && std::strcmp(which, "nosplit") == 0;
      // The single kernel, the wavefront as one program, and as six built at once (split).
      for (const char* mode : {"0", "1", "split"}) {
        const char* wavefront = mode[0] == '0' ? "0" : "1";
        if (mega_only && wavefront[0] == '1') continue;
        if (no_split && std::strcmp(mode, "split") == 0) continue;
        setenv("CLPT_PT_WAVEFRONT", wavefront, 1);
        if (std::strcmp(mode, "split") == 0) setenv("CLPT_PT_WAVEFRONT_BUILD", "split", 1);
        else unsetenv("CLPT_PT_WAVEFRONT_BUILD");
        for (int k = 0; k < 2; ++k) {
          clpt_renderer r = renderer(ctx, s, int32_t(dev), 64, 64, 16);
          // The map adds the environment feature: the kernel is built again, and that build counts.
          if (lit) clpt_renderer_set_environment_map(r, hdr.c_str());
          clpt_render_stats st;
          clpt_renderer_get_stats(r, &st);
          auto t0 = Clock::now();
          clpt_renderer_render(r, 1);
          double first = since(t0);
          std::printf("| %s | %s | %s | %.3f | %s | %.3f |\n", scene_label(path, lit).c_str(),
                      std::strcmp(mode, "split") == 0 ? "wavefront, 6 programs at once"
                      : wavefront[0] == '1'            ? "wavefront"
                                                       : "megakernel",
                      k == 0 ? "cold" : "cached",
                      st.kernel_build_seconds, st.kernel_from_cache ? "yes" : "no", first);
          std::fflush(stdout);
          clpt_renderer_release(r);
        }
      }
      unsetenv("CLPT_PT_WAVEFRONT");
      unsetenv("CLPT_PT_WAVEFRONT_BUILD");
      clpt_scene_release(s);
    }
  }

  if (want("spp")) {
    // With each scene's host-to-device upload (BVH, geometry, shading data, textures; the
    // renderer's stats) and the device memory it takes.
    section("Path tracing throughput (max depth 16, 512x512) and scene upload");
    std::printf("| scene | triangles | upload s | device MiB | spp measured | Msamples/s |\n|---|---:|---:|---:|---:|---:|\n");
    std::vector<std::string> scenes = {""};
    for (const std::string& p : {helmet, grid}) {
      if (exists(p)) scenes.push_back(p);
      else std::printf("(%s skipped: not found)\n", p.c_str());
    }
    for (const std::string& path : scenes) {
      clpt_scene s = load(ctx, path);
      clpt_scene_info si;
      clpt_scene_get_info(s, &si);
      clpt_renderer r = renderer(ctx, s, int32_t(dev), 512, 512, 16);
      clpt_render_stats st;
      clpt_renderer_get_stats(r, &st);
      const double mib = double(st.device_bytes_bvh + st.device_bytes_geometry + st.device_bytes_shading +
                                st.device_bytes_textures + st.device_bytes_film) / (1024.0 * 1024.0);
      uint32_t spp = 0;
      double rate = samples_per_second(r, 512, 512, o.seconds, &spp);
      std::printf("| %s | %llu | %.4f | %.1f | %u | %.3f |\n",
                  path.empty() ? "Cornell box (built in)" : path.substr(path.find_last_of('/') + 1).c_str(),
                  (unsigned long long)si.triangle_count, st.upload_seconds, mib, spp, rate / 1e6);
      clpt_renderer_release(r);
      clpt_scene_release(s);
    }
  }

  if (want("bvh")) {
    section("BVH build and device memory (DamagedHelmetGrid)");
    if (!exists(grid)) {
      std::printf("skipped: %s not found\n", grid.c_str());
    } else {
      clpt_scene s = load(ctx, grid);
      clpt_scene_info si;
      clpt_scene_get_info(s, &si);
      std::printf("| triangles | BVH nodes | depth | SAH cost | build s | Mtris/s |\n|---:|---:|---:|---:|---:|---:|\n");
      std::printf("| %llu | %u | %u | %.2f | %.3f | %.2f |\n", (unsigned long long)si.triangle_count,
                  si.bvh_node_count, si.bvh_depth, si.bvh_sah_cost, si.bvh_build_seconds,
                  si.triangle_count / si.bvh_build_seconds / 1e6);
      clpt_renderer r = renderer(ctx, s, int32_t(dev), 64, 64, 16);
      clpt_render_stats st;
      clpt_renderer_get_stats(r, &st);
      double n = double(si.triangle_count);
      std::printf("\n| buffer | bytes | bytes/triangle |\n|---|---:|---:|\n");
      std::printf("| BVH nodes | %llu | %.1f |\n", (unsigned long long)st.device_bytes_bvh, st.device_bytes_bvh / n);
      std::printf("| triangle positions | %llu | %.1f |\n", (unsigned long long)st.device_bytes_geometry,
                  st.device_bytes_geometry / n);
      std::printf("| shading (indices, normals, materials, lights) | %llu | %.1f |\n",
                  (unsigned long long)st.device_bytes_shading, st.device_bytes_shading / n);
      double total = double(st.device_bytes_bvh + st.device_bytes_geometry + st.device_bytes_shading);
      std::printf("| total | %.0f | %.1f |\n", total, total / n);
      std::printf("\nupload %.3f s\n", st.upload_seconds);
      clpt_renderer_release(r);
      clpt_scene_release(s);
    }
  }

  if (want("launch")) {
    // Issue #3 item 5: every launch well under a display GPU's watchdog (about 2 s on Windows, 100 ms
    // the bound at 4K). The renderer sizes its launches from their measured time (0.03 s
    // on GPUs); this renders 3840x2160 for a while and reports the longest launch after the first
    // pass (clpt_render_stats.max_launch_seconds: with the wavefront a band's whole sequence of
    // stage kernels, so a bound on each of them).
    section("Launch length at 3840x2160 (display watchdogs)");
    if (di.type != CLPT_DEVICE_GPU) {
      std::printf("skipped: not a GPU\n");
    } else {
      std::printf("| scene | max depth | spp | launches | mean launch ms | longest launch ms | Msamples/s |\n"
                  "|---|---:|---:|---:|---:|---:|---:|\n");
      std::vector<std::string> scenes = {""};
      for (const std::string& p : {helmet, grid})
        if (exists(p)) scenes.push_back(p);
      for (const std::string& path : scenes) {
        clpt_scene s = load(ctx, path);
        const bool lit = path == helmet && exists(hdr);  // the helmet under the HDRI, as in pt
        for (uint32_t depth : {8u, 65u}) {
          clpt_renderer r = renderer(ctx, s, int32_t(dev), 3840, 2160, depth);
          if (lit) clpt_renderer_set_environment_map(r, hdr.c_str());
          uint32_t spp = 0;
          const double rate = samples_per_second(r, 3840, 2160, o.seconds / 3.0, &spp);
          clpt_render_stats st;
          clpt_renderer_get_stats(r, &st);
          std::printf("| %s | %u | %u | %llu | %.2f | %.2f | %.3f |\n", scene_label(path, lit).c_str(),
                      depth, spp, (unsigned long long)st.launches,
                      st.launches ? 1e3 * st.render_seconds / double(st.launches) : 0.0, 1e3 * st.max_launch_seconds,
                      rate / 1e6);
          clpt_renderer_release(r);
        }
        clpt_scene_release(s);
      }
    }
  }

  if (want("error")) {
    section("Cornell box vs Mitsuba 3 (16384 spp, Lambert), 256x256, max depth 65");
    const std::string ref_path = o.shared + "/references/CornellBox/mitsuba_16384spp.exr";
    if (!exists(ref_path)) {
      std::printf("skipped: %s not found\n", ref_path.c_str());
    } else {
      clpt::Image ref = clpt::load_exr(ref_path);
      clpt_scene s = load(ctx, "");
      clpt_renderer r = renderer(ctx, s, int32_t(dev), ref.width, ref.height, 65, 1);
      std::printf("| spp | seconds | relMSE | mean ratio R,G,B |\n|---:|---:|---:|---|\n");
      std::vector<float> img(size_t(ref.width) * ref.height * 4);
      uint32_t total = 0;
      double secs = 0.0;
      for (uint32_t target = 16; target <= 1024; target *= 4) {
        auto t0 = Clock::now();
        clpt_renderer_render(r, target - total);
        secs += since(t0);
        total = target;
        clpt_renderer_read_linear(r, img.data(), img.size());
        double e = 0.0, sum[3] = {0, 0, 0}, rsum[3] = {0, 0, 0};
        for (size_t i = 0; i < img.size(); ++i) {
          if (i % 4 == 3) continue;
          double d = img[i] - ref.rgba[i];
          e += d * d / (double(ref.rgba[i]) * ref.rgba[i] + 1e-2);
          sum[i % 4] += img[i];
          rsum[i % 4] += ref.rgba[i];
        }
        e /= 3.0 * ref.width * ref.height;
        std::printf("| %u | %.2f | %.3e | %.4f, %.4f, %.4f |\n", total, secs, e, sum[0] / rsum[0], sum[1] / rsum[1],
                    sum[2] / rsum[2]);
      }
      clpt_renderer_release(r);
      clpt_scene_release(s);
    }
  }
  if (want("sampler")) {
    // relMSE at equal spp, Owen-scrambled Sobol vs independent numbers, each against a converged
    // reference; one renderer per sampler, the spp counts reached progressively. DamagedHelmet:
    // the brightest 0.1 % of reference pixels (sub-pixel sun highlights, references/README.md)
    // are masked out of the mean. Samples/s: the time of the whole 256-spp render.
    section("Sampler: Owen-scrambled Sobol vs independent, relMSE at equal spp (256x256, max depth 65)");
    struct Case {
      const char* name;
      std::string scene, ref;
    };
    const std::vector<Case> cases = {
        {"Cornell box vs Mitsuba 16384 spp", "", o.shared + "/references/CornellBox/mitsuba_16384spp.exr"},
        {"DamagedHelmet vs Cycles 2048 spp (brightest 0.1 % masked)", helmet,
         o.shared + "/references/DamagedHelmet/cycles_2048spp.exr"}};
    std::printf("| scene | spp | relMSE sobol | relMSE independent | independent / sobol |\n"
                "|---|---:|---:|---:|---:|\n");
    std::vector<std::string> rates;
    for (const Case& c : cases) {
      if (!exists(c.ref) || (!c.scene.empty() && !exists(c.scene))) {
        std::printf("| %s | skipped: %s not found | | | |\n", c.name, c.ref.c_str());
        continue;
      }
      clpt::Image ref = clpt::load_exr(c.ref);
      const size_t n = size_t(ref.width) * ref.height;
      std::vector<uint8_t> mask(n, 1);
      if (!c.scene.empty()) {
        std::vector<float> lum(n);
        for (size_t i = 0; i < n; ++i)
          lum[i] = 0.2126f * ref.rgba[4 * i] + 0.7152f * ref.rgba[4 * i + 1] + 0.0722f * ref.rgba[4 * i + 2];
        std::vector<float> sorted = lum;
        const size_t k = n - n / 1000;
        std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
        for (size_t i = 0; i < n; ++i) mask[i] = lum[i] < sorted[k];
      }
      clpt_scene s = load(ctx, c.scene);
      double err[2][4] = {}, secs[2] = {0, 0};
      for (int independent = 0; independent < 2; ++independent) {
        clpt_renderer_settings rs;
        clpt_renderer_settings_default(&rs);
        rs.width = ref.width;
        rs.height = ref.height;
        rs.max_depth = 65;
        rs.seed = 1;
        if (independent) rs.flags |= CLPT_RENDER_INDEPENDENT_SAMPLER;
        clpt_renderer r = nullptr;
        if (clpt_renderer_create(ctx, s, int32_t(dev), &rs, &r) != CLPT_OK) {
          std::fprintf(stderr, "renderer failed: %s\n", clpt_context_last_error(ctx));
          return 1;
        }
        clpt_renderer_render(r, 1);  // build and first launch outside the timing
        clpt_renderer_reset(r);
        std::vector<float> img(4 * n);
        uint32_t total = 0;
        int row = 0;
        for (uint32_t target = 4; target <= 256; target *= 4, ++row) {
          auto t0 = Clock::now();
          clpt_renderer_render(r, target - total);
          secs[independent] += since(t0);
          total = target;
          clpt_renderer_read_linear(r, img.data(), img.size());
          err[independent][row] = rel_mse_where(img.data(), ref.rgba.data(), n, [&](size_t i) { return mask[i] != 0; });
        }
        clpt_renderer_release(r);
      }
      for (int row = 0; row < 4; ++row)
        std::printf("| %s | %u | %.3e | %.3e | %.2f |\n", c.name, 4u << (2 * row), err[0][row], err[1][row],
                    err[1][row] / err[0][row]);
      char line[256];
      std::snprintf(line, sizeof line, "| %s | %.3f | %.3f | %.3f |", c.name, 256.0 * n / secs[0] / 1e6,
                    256.0 * n / secs[1] / 1e6, secs[0] / secs[1]);
      rates.push_back(line);
      clpt_scene_release(s);
    }
    std::printf("\n| scene | Msamples/s sobol | Msamples/s independent | time sobol / independent |\n"
                "|---|---:|---:|---:|\n");
    for (const std::string& l : rates) std::printf("%s\n", l.c_str());
  }

  if (want("textures")) {
    section("Texture filtering: checkerboard plane at grazing angles, 64x64, emission only");
    // The reference integrates the pixel box over the unfiltered (bilinear, level 0) texture with
    // 1024 jittered samples; the test images have 16. relMSE is averaged over 4 seeds.
    clpt_scene no_mips = load_json(ctx, checker_plane(false), "checker (minFilter LINEAR)");
    clpt_scene mips = load_json(ctx, checker_plane(true), "checker (trilinear)");
    const std::vector<float> ref = render_linear(ctx, no_mips, int32_t(dev), 64, 64, 0, 1024, 999);
    const std::vector<float> ref_mips = render_linear(ctx, mips, int32_t(dev), 64, 64, 0, 1024, 998);
    // The same with another seed: the noise floor of the 1024-spp column.
    const std::vector<float> ref_again = render_linear(ctx, no_mips, int32_t(dev), 64, 64, 0, 1024, 997);
    std::printf("| filtering | relMSE 16 spp vs reference | relMSE 1024 spp vs reference (bias + noise) |\n"
                "|---|---:|---:|\n");
    for (int k = 0; k < 2; ++k) {
      clpt_scene s = k == 0 ? no_mips : mips;
      double e = 0.0;
      for (uint32_t seed = 1; seed <= 4; ++seed)
        e += rel_mse(render_linear(ctx, s, int32_t(dev), 64, 64, 0, 16, seed), ref) / 4.0;
      std::printf("| %s | %.3e | %.3e |\n", k == 0 ? "level 0 only (bilinear)" : "mip maps, ray cones (trilinear)", e,
                  rel_mse(k == 0 ? ref_again : ref_mips, ref));
    }
    clpt_scene_release(no_mips);
    clpt_scene_release(mips);
  }

  if (want("features")) {
    section("Kernel specialisation: scene features vs every feature on (256x256, max depth 16)");
    // CLPT_ALL_FEATURES=1 makes the packer set every feature bit and fill every per-vertex array
    // (host/scene/pack.h), i.e. the kernel a renderer without specialisation would run. Both
    // renderers stay alive and take turns, 5 rounds of seconds/2 each; the best round of each
    // counts, so other load on the machine biases neither side.
    // The last two columns say where a scene's wall time goes (the GPU runs have been cut by their
    // time limit before the last scenes): the kernel build and the whole row, load included.
    std::printf("| scene | kernel | Msamples/s (best of 5) | ratio | kernel build s | row wall s |\n"
                "|---|---|---:|---:|---:|---:|\n");
    std::vector<std::string> scenes = {""};
    for (const char* rel : {"DamagedHelmet/DamagedHelmet.cam.gltf", "CornellBox/CornellBox.gltf",
                            "WaterBottle/PF_WaterBottle_MR.cam.gltf", "Suzanne/Suzanne.cam.gltf",
                            "RoughnessSpheresGrid/PBR_RoughnessLevels_Grid.cam.gltf",
                            "MetalRoughSpheresGrid/PBR_RoughnessMetallicLevels.cam.gltf",
                            "DamagedHelmetGrid/DamagedHelmetGrid.gltf"}) {
      const std::string path = o.shared + "/scenes/" + rel;
      if (exists(path)) scenes.push_back(path);
    }
    // --feature-scenes: only the scenes whose path contains one of the texts ("cornell" is the
    // built-in box).
    if (!o.feature_scenes.empty()) {
      std::vector<std::string> kept;
      std::string list = o.feature_scenes + ",";
      for (const std::string& path : scenes)
        for (size_t b = 0, e; (e = list.find(',', b)) != std::string::npos; b = e + 1) {
          const std::string t = list.substr(b, e - b);
          if (!t.empty() && (path.empty() ? t == "cornell" : path.find(t) != std::string::npos)) {
            kept.push_back(path);
            break;
          }
        }
      scenes = kept;
    }
    for (const std::string& path : scenes) {
      const auto t_row = Clock::now();
      clpt_scene s[2];
      clpt_renderer r[2];
      double build_s[2] = {0.0, 0.0};
      for (int all = 0; all < 2; ++all) {
        if (all) setenv("CLPT_ALL_FEATURES", "1", 1);
        else unsetenv("CLPT_ALL_FEATURES");
        s[all] = load(ctx, path);
        r[all] = renderer(ctx, s[all], int32_t(dev), 256, 256, 16);
        clpt_render_stats st{};
        if (clpt_renderer_get_stats(r[all], &st) == CLPT_OK) build_s[all] = st.kernel_build_seconds;
      }
      unsetenv("CLPT_ALL_FEATURES");
      const std::vector<double> rate = best_rates(r, 2, 256, 256, 5, 0.5 * o.seconds);
      for (int all = 0; all < 2; ++all) {
        clpt_renderer_release(r[all]);
        clpt_scene_release(s[all]);
      }
      const double wall = since(t_row);
      const std::string name = scene_label(path, false);
      std::printf("| %s | specialised | %.3f | %.2f | %.2f | %.1f |\n", name.c_str(), rate[0] / 1e6,
                  rate[0] / rate[1], build_s[0], wall);
      std::printf("| %s | all features | %.3f | 1.00 | %.2f | |\n", name.c_str(), rate[1] / 1e6, build_s[1]);
      std::fflush(stdout);
    }
  }

  if (want("layout")) {
    // The BVH layouts (CLPT_BVH=binary / wide at load, host/scene/pack.h): path-tracing samples/s of
    // each, both renderers alive and taking turns, best of 5 rounds (as the features section).
    const bool gpu = di.type == CLPT_DEVICE_GPU;
    const uint32_t w = gpu ? 1920 : 256, h = gpu ? 1080 : 256;
    section(gpu ? "BVH layout: binary vs compressed 8-wide, path tracing 1920x1080, max depth 8"
                : "BVH layout: binary vs compressed 8-wide, path tracing 256x256, max depth 8");
    std::printf("| scene | BVH | depth | Msamples/s (best of 5) | wide / binary |\n|---|---|---:|---:|---:|\n");
    std::vector<std::string> scenes = {""};
    if (exists(helmet)) scenes.push_back(helmet);
    if (exists(grid)) scenes.push_back(grid);
    for (const std::string& path : scenes) {
      uint32_t depth[2] = {0, 0};
      clpt_scene s[2];
      clpt_renderer r[2];
      for (int wide = 0; wide < 2; ++wide) {
        setenv("CLPT_BVH", wide ? "wide" : "binary", 1);
        s[wide] = load(ctx, path);
        clpt_scene_info si{};
        clpt_scene_get_info(s[wide], &si);
        depth[wide] = wide ? si.wide_bvh_depth : si.bvh_depth;
        r[wide] = renderer(ctx, s[wide], int32_t(dev), w, h, 8);
        if (!path.empty() && exists(hdr)) clpt_renderer_set_environment_map(r[wide], hdr.c_str());
      }
      unsetenv("CLPT_BVH");
      const std::vector<double> rate = best_rates(r, 2, w, h, 5, 0.5 * o.seconds);
      for (int wide = 0; wide < 2; ++wide) {
        clpt_renderer_release(r[wide]);
        clpt_scene_release(s[wide]);
      }
      const std::string name = scene_label(path, exists(hdr));
      std::printf("| %s | binary | %u | %.3f | 1.00 |\n", name.c_str(), depth[0], rate[0] / 1e6);
      std::printf("| %s | wide | %u | %.3f | %.2f |\n", name.c_str(), depth[1], rate[1] / 1e6, rate[1] / rate[0]);
      std::fflush(stdout);
    }
  }

  if (named("stack")) {
    // The binary traversal's stack and the kernel's work-group shape (host/render/renderer.h:
    // CLPT_TRAV_STACK, CLPT_PT_WORKGROUP, read when a renderer is created): path-tracing samples/s
    // of each, all renderers alive and taking turns, best of 3 rounds. The binary BVH but for the
    // last rows (the wide BVH, the CPU default).
    const bool gpu = di.type == CLPT_DEVICE_GPU;
    const uint32_t w = gpu ? 1920 : 256, h = gpu ? 1080 : 256;
    section(gpu ? "Traversal and work-group shape in the path tracer, 1920x1080, max depth 8"
                : "Traversal and work-group shape in the path tracer, 256x256, max depth 8");
    struct Variant {
      const char* key;  // --stack-variants picks by these
      const char* name;
      const char* stack;
      const char* work_group;  // CLPT_PT_WORKGROUP, "" for the default, "wavefront" for CLPT_PT_WAVEFRONT=1
      const char* bvh;         // CLPT_BVH (wide-greedy: wide with CLPT_BVH_COLLAPSE=greedy)
      const char* options = "";  // CLPT_KERNEL_OPTIONS (NVIDIA's -cl-nv-*: on GPUs only)
      const char* env = "";      // one more setting, NAME=VALUE: a wavefront knob of kWavefrontKnobs
    };
    static const char* const kWavefrontKnobs[] = {"CLPT_PT_WAVEFRONT_TAIL", "CLPT_PT_WAVEFRONT_TILE",
                                                  "CLPT_PT_WAVEFRONT_GROUP"};
    const Variant all_variants[] = {
        {"slot", "slot stack, driver's groups", "slot", "driver", "binary"},
        {"tnear", "t-near stack, driver's groups", "tnear", "driver", "binary"},
        {"ww", "while-while, driver's groups", "whilewhile", "driver", "binary"},
        {"tnear8x8", "t-near stack, 8x8 groups", "tnear", "8x8", "binary"},
        {"ww8x8", "while-while, 8x8 groups", "whilewhile", "8x8", "binary"},
        {"ww8x4", "while-while, 8x4 groups", "whilewhile", "8x4", "binary"},
        {"ww16x8", "while-while, 16x8 groups", "whilewhile", "16x8", "binary"},
        {"ww16x16", "while-while, 16x16 groups", "whilewhile", "16x16", "binary"},
        {"ww4x4", "while-while, 4x4 groups", "whilewhile", "4x4", "binary"},
        {"default", "default (GPU: wavefront; CPU: single kernel, 64x1)", "", "", "binary"},
        {"wide8x8", "wide BVH, 8x8 groups", "slot", "8x8", "wide"},
        {"widegreedy", "wide BVH, 8x8 groups, greedy collapse", "slot", "8x8", "wide-greedy"},
        {"wf-ww", "wavefront, while-while", "whilewhile", "wavefront", "binary"},
        {"wf-tnear", "wavefront, t-near stack", "tnear", "wavefront", "binary"},
        {"wf-ww-notail", "wavefront, while-while, no tail kernel", "whilewhile", "wavefront", "binary", "",
         "CLPT_PT_WAVEFRONT_TAIL=0"},
        {"wf-wide", "wavefront, wide BVH", "slot", "wavefront", "wide"},
        {"ww8x8-loop", "while-while, 8x8 groups, lights in one loop", "whilewhile", "8x8", "binary",
         "-DCLPT_NEE_LOOP"},
        {"wide8x8-loop", "wide BVH, 8x8 groups, lights in one loop", "slot", "8x8", "wide", "-DCLPT_NEE_LOOP"},
        {"ww8x8-O1", "while-while, 8x8 groups, ptxas -O1", "whilewhile", "8x8", "binary", "-cl-nv-opt-level=1"},
        {"ww8x8-r64", "while-while, 8x8 groups, at most 64 registers", "whilewhile", "8x8", "binary",
         "-cl-nv-maxrregcount=64"},
        {"ww8x8-r96", "while-while, 8x8 groups, at most 96 registers", "whilewhile", "8x8", "binary",
         "-cl-nv-maxrregcount=96"},
        {"wf-ww-r64", "wavefront, while-while, at most 64 registers", "whilewhile", "wavefront", "binary",
         "-cl-nv-maxrregcount=64"},
        {"wf-ww-r96", "wavefront, while-while, at most 96 registers", "whilewhile", "wavefront", "binary",
         "-cl-nv-maxrregcount=96"},
        {"wf-ww-tile8", "wavefront, while-while, pixels in 8x8 tiles", "whilewhile", "wavefront", "binary", "",
         "CLPT_PT_WAVEFRONT_TILE=8"},
        {"wf-ww-tile4", "wavefront, while-while, pixels in 4x4 tiles", "whilewhile", "wavefront", "binary", "",
         "CLPT_PT_WAVEFRONT_TILE=4"},
        {"wf-ww-loop", "wavefront, while-while, lights in one loop", "whilewhile", "wavefront", "binary",
         "-DCLPT_NEE_LOOP"},
        {"wf-ww-restrict", "wavefront, while-while, restrict scene arguments", "whilewhile", "wavefront", "binary",
         "-DCLPT_RESTRICT=restrict"},
        {"ww8x8-restrict", "while-while, 8x8 groups, restrict scene arguments", "whilewhile", "8x8", "binary",
         "-DCLPT_RESTRICT=restrict"},
        {"wf-ww-g32", "wavefront, while-while, groups of 32", "whilewhile", "wavefront", "binary", "",
         "CLPT_PT_WAVEFRONT_GROUP=32"},
        {"wf-ww-g128", "wavefront, while-while, groups of 128", "whilewhile", "wavefront", "binary", "",
         "CLPT_PT_WAVEFRONT_GROUP=128"},
        {"wf-ww-g256", "wavefront, while-while, groups of 256", "whilewhile", "wavefront", "binary", "",
         "CLPT_PT_WAVEFRONT_GROUP=256"},
        {"wf-ww-r128", "wavefront, while-while, at most 128 registers", "whilewhile", "wavefront", "binary",
         "-cl-nv-maxrregcount=128"}};
    std::vector<Variant> variants;
    for (const Variant& v : all_variants)
      if ((gpu || std::strncmp(v.options, "-cl-nv", 6) != 0) && (o.stack_variants.empty() || ("," + o.stack_variants + ",").find("," + std::string(v.key) + ",") != std::string::npos))
        variants.push_back(v);
    if (variants.empty()) {
      std::fprintf(stderr, "--stack-variants %s: none of the keys is known\n", o.stack_variants.c_str());
      return 2;
    }
    const int kVariants = int(variants.size());
    std::printf("| scene | kernel | Msamples/s (best of 3) | ratio to the first row |\n|---|---|---:|---:|\n");
    std::vector<std::string> scenes = {""};
    if (exists(helmet)) scenes.push_back(helmet);
    if (exists(grid)) scenes.push_back(grid);
    for (const std::string& path : scenes) {
      // The layout is chosen when the scene is packed (CLPT_BVH, host/scene/pack.cpp): one scene each.
      setenv("CLPT_BVH", "binary", 1);
      clpt_scene s_binary = load(ctx, path);
      setenv("CLPT_BVH", "wide", 1);
      clpt_scene s_wide = load(ctx, path);
      setenv("CLPT_BVH_COLLAPSE", "greedy", 1);
      clpt_scene s_wide_greedy = load(ctx, path);
      unsetenv("CLPT_BVH_COLLAPSE");
      unsetenv("CLPT_BVH");
      std::vector<clpt_renderer> r(kVariants);
      for (int v = 0; v < kVariants; ++v) {
        const clpt_scene s = std::strcmp(variants[v].bvh, "wide") == 0       ? s_wide
                             : std::strcmp(variants[v].bvh, "wide-greedy") == 0 ? s_wide_greedy
                                                                              : s_binary;
        if (*variants[v].options) setenv("CLPT_KERNEL_OPTIONS", variants[v].options, 1);
        else unsetenv("CLPT_KERNEL_OPTIONS");
        if (*variants[v].stack) setenv("CLPT_TRAV_STACK", variants[v].stack, 1);
        else unsetenv("CLPT_TRAV_STACK");
        // "wavefront": the wavefront kernels (kernels/wavefront.cl), their own 1D launches.
        const bool wavefront = std::strcmp(variants[v].work_group, "wavefront") == 0;
        // "default": the renderer's own choice (the wavefront on GPUs, the single kernel on CPUs).
        if (std::strcmp(variants[v].key, "default") == 0) unsetenv("CLPT_PT_WAVEFRONT");
        else setenv("CLPT_PT_WAVEFRONT", wavefront ? "1" : "0", 1);
        for (const char* knob : kWavefrontKnobs) unsetenv(knob);
        if (const char* eq = std::strchr(variants[v].env, '='))
          setenv(std::string(variants[v].env, eq).c_str(), eq + 1, 1);
        if (*variants[v].work_group && !wavefront) setenv("CLPT_PT_WORKGROUP", variants[v].work_group, 1);
        else unsetenv("CLPT_PT_WORKGROUP");
        r[v] = renderer(ctx, s, int32_t(dev), w, h, 8);
        if (!path.empty() && exists(hdr)) clpt_renderer_set_environment_map(r[v], hdr.c_str());
      }
      unsetenv("CLPT_TRAV_STACK");
      unsetenv("CLPT_PT_WORKGROUP");
      unsetenv("CLPT_PT_WAVEFRONT");
      for (const char* knob : kWavefrontKnobs) unsetenv(knob);
      unsetenv("CLPT_KERNEL_OPTIONS");
      const std::vector<double> rate = best_rates(r.data(), kVariants, w, h, 3, 0.5 * o.seconds);
      const std::string name = scene_label(path, exists(hdr));
      for (int v = 0; v < kVariants; ++v) {
        std::printf("| %s | %s | %.3f | %.2f |\n", name.c_str(), variants[v].name, rate[v] / 1e6, rate[v] / rate[0]);
        clpt_renderer_release(r[v]);
      }
      clpt_scene_release(s_binary);
      clpt_scene_release(s_wide);
      clpt_scene_release(s_wide_greedy);
      std::fflush(stdout);
    }
  }

  if (want("env")) env_section(ctx, dev, o.shared);
  // Only on request: minutes on a CPU (a GPU does it in about a minute).
  if (named("options")) options_section(ctx, dev, o.shared, 20.0 * o.seconds);
  if (named("pt")) pt_section(ctx, dev, o.shared, o.seconds, di.type == CLPT_DEVICE_GPU ? 8192u : 256u);

  clpt_context_release(ctx);
  return 0;
}
