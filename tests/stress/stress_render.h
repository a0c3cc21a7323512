// Renders for the stress suite through the public C API (clpt_scene_load_memory,
// clpt_renderer_*), one context per process, on the suite's device.
#pragma once
#include <cmath>
#include <string>
#include <vector>

#include "clpt/clpt.h"
#include "stress_util.h"
#include "test_util.h"

namespace stress {

struct Api {
  clpt_context ctx = nullptr;
  int32_t device = -1;
  Api() {
    ctx = clpt_test::make_context();
    device = ctx ? clpt_test::test_device_index(ctx) : -1;
  }
  ~Api() { clpt_context_release(ctx); }
  static Api& get() {
    static Api a;
    return a;
  }
};

#define STRESS_REQUIRE_API()                                                                             \
  if (::stress::Api::get().device < 0) GTEST_SKIP() << "no OpenCL device matches '" << clpt_test::device_spec() << "'"

struct Film {
  uint32_t width = 0, height = 0, spp = 0;
  std::vector<float> sums;      // radiance sum rgb, alpha sum per pixel
  std::vector<uint32_t> counts;
  std::string error;            // non-empty: loading or rendering failed, the API's message
  size_t non_finite = 0;        // film values that are NaN or ±Inf
  size_t negative = 0;          // radiance or alpha sums below 0
  size_t wrong_counts = 0;      // pixels whose sample count is not spp
  uint64_t dropped = 0;         // samples the kernel dropped as NaN/Inf (clpt_render_stats)
  double seconds = 0.0;         // device time of the render (clpt_render_stats)
  std::vector<float> mean() const {
    std::vector<float> m(sums.size());
    for (size_t i = 0; i < sums.size(); ++i) m[i] = counts[i / 4] ? sums[i] / float(counts[i / 4]) : 0.0f;
    return m;
  }
  double mean_radiance() const {
    double s = 0.0;
    for (size_t i = 0; i < sums.size(); ++i)
      if (i % 4 != 3) s += sums[i];
    return sums.empty() ? 0.0 : s / (3.0 * double(width) * height * spp);
  }
  bool clean() const {
    return error.empty() && non_finite == 0 && negative == 0 && wrong_counts == 0 && dropped == 0;
  }
};

// Loads `json` and renders spp samples per pixel; film statistics filled in. Every film value is
// read back with clpt_renderer_read_sums, so a NaN or Inf anywhere shows.
inline Film render_json(const std::string& json, const std::string& name, uint32_t w, uint32_t h, uint32_t spp,
                        uint32_t seed = 1, uint32_t max_depth = 16, float background = 0.0f) {
  Api& api = Api::get();
  Film f;
  clpt_scene scene = nullptr;
  if (clpt_scene_load_memory(api.ctx, json.data(), json.size(), nullptr, name.c_str(), &scene) != CLPT_OK) {
    f.error = std::string("load: ") + clpt_context_last_error(api.ctx);
    return f;
  }
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = w;
  rs.height = h;
  rs.seed = seed;
  rs.max_depth = max_depth;
  rs.background[0] = rs.background[1] = rs.background[2] = background;
  clpt_renderer r = nullptr;
  if (clpt_renderer_create(api.ctx, scene, api.device, &rs, &r) != CLPT_OK) {
    f.error = std::string("renderer: ") + clpt_context_last_error(api.ctx);
    clpt_scene_release(scene);
    return f;
  }
  if (clpt_renderer_render(r, spp) != CLPT_OK) {
    f.error = std::string("render: ") + clpt_renderer_last_error(r);
  } else {
    f.width = w, f.height = h, f.spp = spp;
    f.sums.resize(size_t(w) * h * 4);
    f.counts.resize(size_t(w) * h);
    if (clpt_renderer_read_sums(r, f.sums.data(), f.counts.data(), size_t(w) * h) != CLPT_OK)
      f.error = std::string("read: ") + clpt_renderer_last_error(r);
    for (size_t i = 0; i < f.sums.size(); ++i) {
      f.non_finite += !std::isfinite(f.sums[i]);
      f.negative += f.sums[i] < 0.0f;
    }
    for (uint32_t c : f.counts) f.wrong_counts += c != spp;
    clpt_render_stats st;
    if (clpt_renderer_get_stats(r, &st) == CLPT_OK) {
      f.seconds = st.render_seconds;
      f.dropped = st.nonfinite_samples;
    }
    totals().paths += uint64_t(w) * h * spp;
  }
  clpt_renderer_release(r);
  clpt_scene_release(scene);
  return f;
}

// Relative MSE over RGB as tests/unit/test_render.cpp defines it: mean of (x − ref)² / (ref² + 1e-2).
inline double rel_mse(const std::vector<float>& x, const std::vector<float>& ref) {
  double s = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < x.size() && i < ref.size(); ++i) {
    if (i % 4 == 3) continue;
    const double d = double(x[i]) - ref[i];
    s += d * d / (double(ref[i]) * ref[i] + 1e-2);
    ++n;
  }
  return n ? s / double(n) : 0.0;
}

}  // namespace stress
