// host/api — AOVs and the error estimate of a renderer (clpt.h, "AOVs and the error estimate").
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "api/internal.h"
#include "clpt/clpt.h"
#include "core/error.h"
#include "film/film.h"

namespace {
using clpt_api::guarded;

clpt::AovPass& aov_pass(clpt_renderer r) {
  if (!r->aov) {
    CLPT_REQUIRE(r->sources, "renderer has no kernel sources");
    r->aov = std::make_unique<clpt::AovPass>(*r->renderer, *r->sources);
  }
  return *r->aov;
}

std::string aov_name(clpt_aov aov) {
  switch (aov) {
    case CLPT_AOV_ALBEDO: return "albedo";
    case CLPT_AOV_NORMAL: return "normal";
    case CLPT_AOV_DEPTH: return "depth";
  }
  return "?";
}

// "out/x.png" + "albedo" → "out/x.albedo.png".
std::string beside(const std::string& path, const std::string& what) {
  const size_t slash = path.find_last_of("/\\");
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + "." + what;
  return path.substr(0, dot) + "." + what + path.substr(dot);
}

// An AOV as an RGBA image for the PNG / PFM writers (alpha 1).
clpt::Image aov_image(uint32_t w, uint32_t h, const std::vector<float>& v, clpt_aov aov) {
  clpt::Image img;
  img.width = w;
  img.height = h;
  const size_t n = size_t(w) * h;
  img.rgba.assign(4 * n, 1.0f);
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < 3; ++c)
      img.rgba[4 * i + c] = aov == CLPT_AOV_DEPTH ? v[i] : v[3 * i + c];
  return img;
}

}  // namespace

extern "C" {

clpt_status clpt_renderer_render_aovs(clpt_renderer r, uint32_t samples) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(samples > 0, "AOV samples must be at least 1");
    aov_pass(r).render(samples);
  });
}

clpt_status clpt_renderer_read_aov(clpt_renderer r, clpt_aov aov, float* out, size_t count) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    const int which = static_cast<int>(aov);
    CLPT_REQUIRE(which >= 0 && which <= 2, "unknown AOV " + std::to_string(which));
    CLPT_REQUIRE(r->aov && r->aov->sample_count() > 0,
                 "no AOV samples: call clpt_renderer_render_aovs first");
    const size_t pixels = size_t(r->renderer->width()) * r->renderer->height();
    const size_t need = pixels * (aov == CLPT_AOV_DEPTH ? 1 : 3);
    CLPT_REQUIRE(out && count >= need,
                 "buffer of " + std::to_string(count) + " floats, need " + std::to_string(need));
    std::vector<float> v;
    r->aov->read(aov == CLPT_AOV_ALBEDO ? &v : nullptr, aov == CLPT_AOV_NORMAL ? &v : nullptr,
                 aov == CLPT_AOV_DEPTH ? &v : nullptr);
    CLPT_REQUIRE(v.size() == need, "AOV film size differs from the renderer's: render AOVs again");
    std::copy(v.begin(), v.end(), out);
  });
}

clpt_status clpt_renderer_save_with_aovs(clpt_renderer r, const char* path,
                                         const clpt_image_settings* settings, uint32_t aovs,
                                         uint32_t aov_samples) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  clpt_status st = clpt_renderer_save(r, path, settings);
  if (st != CLPT_OK || aovs == 0) return st;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE((aovs & ~7u) == 0, "unknown bits in the AOV mask");
    CLPT_REQUIRE(aov_samples > 0, "AOV samples must be at least 1");
    clpt::AovPass& pass = aov_pass(r);
    pass.render(aov_samples);
    const uint32_t w = r->renderer->width(), h = r->renderer->height();
    std::vector<float> v[3];
    pass.read((aovs & CLPT_AOV_BIT(CLPT_AOV_ALBEDO)) ? &v[0] : nullptr,
              (aovs & CLPT_AOV_BIT(CLPT_AOV_NORMAL)) ? &v[1] : nullptr,
              (aovs & CLPT_AOV_BIT(CLPT_AOV_DEPTH)) ? &v[2] : nullptr);
    const std::string p = path;
    const size_t dot = p.find_last_of('.');
    std::string ext = dot == std::string::npos ? std::string() : p.substr(dot);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".exr") {
      // Rewrite the file with the layers: the image as clpt_renderer_save wrote it.
      const size_t pixels = size_t(w) * h;
      std::vector<float> sums(4 * pixels);
      std::vector<uint32_t> counts(pixels);
      r->renderer->read_film(sums.data(), counts.data());
      clpt::Image img = clpt::resolve_film(w, h, sums.data(), counts.data());
      clpt_image_settings s;
      clpt_image_settings_default(&s);
      if (settings) s = *settings;
      if (!s.transparent)
        for (size_t i = 3; i < img.rgba.size(); i += 4) img.rgba[i] = 1.0f;
      std::vector<clpt::ImageLayer> layers;
      if (!v[0].empty()) layers.push_back({"albedo", {"R", "G", "B"}, v[0]});
      if (!v[1].empty()) layers.push_back({"normal", {"X", "Y", "Z"}, v[1]});
      if (!v[2].empty()) layers.push_back({"depth", {"Z"}, v[2]});
      clpt::save_exr(path, img, layers);
      return;
    }
    for (int k = 0; k < 3; ++k) {
      if (v[k].empty()) continue;
      const clpt_aov aov = static_cast<clpt_aov>(k);
      clpt::Image img = aov_image(w, h, v[k], aov);
      const std::string out = beside(path, aov_name(aov));
      if (ext != ".png") {
        clpt::save_image(out, img, clpt_image_settings{0.0f, CLPT_TONEMAP_CLAMP, 0, 0});
        continue;
      }
      // PNG: albedo sRGB-encoded (a colour); normal n·0.5 + 0.5 and depth / max as linear codes.
      if (aov == CLPT_AOV_NORMAL) {
        for (size_t i = 0; i < img.rgba.size(); ++i)
          if (i % 4 != 3) img.rgba[i] = clpt::srgb_decode(0.5f * img.rgba[i] + 0.5f);
      } else if (aov == CLPT_AOV_DEPTH) {
        float max_depth = 0.0f;
        for (float d : v[k]) max_depth = std::max(max_depth, std::isfinite(d) ? d : 0.0f);
        for (size_t i = 0; i < img.rgba.size(); ++i)
          if (i % 4 != 3)
            img.rgba[i] = clpt::srgb_decode(max_depth > 0.0f ? img.rgba[i] / max_depth : 0.0f);
      }
      clpt::save_png(out, img, clpt_image_settings{0.0f, CLPT_TONEMAP_CLAMP, 0, 0});
    }
  });
}

clpt_status clpt_renderer_estimate_error(clpt_renderer r, double* relmse) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(relmse, "relmse is NULL");
    const uint32_t w = r->renderer->width(), h = r->renderer->height();
    const size_t pixels = size_t(w) * h;
    std::vector<float> sums(4 * pixels);
    std::vector<uint32_t> counts(pixels);
    r->renderer->read_film(sums.data(), counts.data());
    r->error.add(w, h, sums.data(), counts.data());
    *relmse = r->error.relmse();
  });
}

}  // extern "C"
