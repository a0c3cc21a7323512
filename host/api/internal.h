// host/api/internal.h — the C API's handle types and helpers, shared by the files of host/api
// (api.cpp and the files that add entry points of one area).
#pragma once
#include <atomic>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "clpt/clpt.h"
#include "core/error.h"
#include "device/device.h"
#include "render/aov.h"
#include "film/error_estimate.h"
#include "render/renderer.h"
#include "scene/pack.h"
#include "scene/scene.h"

struct clpt_context_t {
  std::vector<clpt::DeviceEntry> devices;
  std::unique_ptr<clpt::KernelSources> sources;
  std::string cache_dir;
  bool kernel_werror = false;
  clpt::LoadOptions load_options;
  std::string last_error;
};

struct clpt_scene_t {
  clpt::Scene scene;
  clpt::PackedScene packed;
  std::vector<std::string> feature_names;  // filled by clpt_scene_feature_count/clpt_scene_feature
};

struct clpt_renderer_t {
  // What the renderer's devices need to outlive it (sub-devices made for it: api_multi.cpp).
  // Declared first, so destroyed after the renderer.
  std::shared_ptr<void> devices_held;
  std::unique_ptr<clpt::Renderer> renderer;  // a clpt::MultiRenderer for clpt_renderer_create_multi
  std::atomic<bool> cancel{false};
  std::string last_error;
  clpt::SceneCamera camera;  // as last set (the renderer keeps only the device form)
  bool has_sun = false;      // the kernel was built with sun code
  clpt::SceneSun sun;
  // ---- host/api/api_film.cpp: AOVs and the error estimate ----
  const clpt::KernelSources* sources = nullptr;  // the context's (it outlives its renderers)
  std::unique_ptr<clpt::AovPass> aov;            // made at the first AOV request
  clpt::ErrorHalves error;                       // the two half-films of the error estimate
};

namespace clpt_api {

// Runs f, converting exceptions into a status and a message stored in *error.
template <typename F>
inline clpt_status guarded(std::string* error, F&& f) {
  try {
    f();
    if (error) error->clear();
    return CLPT_OK;
  } catch (const clpt::Error& e) {
    if (error) *error = e.what();
    return e.status();
  } catch (const std::bad_alloc&) {
    if (error) *error = "out of host memory";
    return CLPT_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    if (error) *error = std::string("internal error: ") + e.what();
    return CLPT_ERROR_INTERNAL;
  } catch (...) {
    if (error) *error = "internal error: unknown exception";
    return CLPT_ERROR_INTERNAL;
  }
}

#define CLPT_REQUIRE(cond, msg) \
  do {                          \
    if (!(cond)) clpt::fail(CLPT_ERROR_INVALID_ARGUMENT, msg); \
  } while (0)

// Renderer settings (NULL: the defaults) as a RendererConfig with the context's cache and -Werror;
// unknown flag bits are CLPT_ERROR_INVALID_ARGUMENT. (clpt_renderer_create, _create_multi)
inline clpt::RendererConfig renderer_config(clpt_context ctx, const clpt_renderer_settings* settings) {
  clpt_renderer_settings s;
  clpt_renderer_settings_default(&s);
  if (settings) s = *settings;
  CLPT_REQUIRE((s.flags & ~(CLPT_RENDER_ENERGY_COMPENSATION | CLPT_RENDER_TRANSPARENT |
                           CLPT_RENDER_INDEPENDENT_SAMPLER | CLPT_RENDER_SUN)) == 0,
               "unknown bits in renderer settings flags");
  clpt::RendererConfig cfg;
  cfg.width = s.width;
  cfg.height = s.height;
  cfg.max_depth = s.max_depth;
  cfg.seed = s.seed;
  cfg.background = glm::vec3(s.background[0], s.background[1], s.background[2]);
  cfg.samples_per_launch = s.samples_per_launch;
  cfg.flags = s.flags;
  cfg.cache_dir = ctx->cache_dir;
  cfg.kernel_werror = ctx->kernel_werror;
  return cfg;
}

// The handle's copies of the scene's state (camera, sun) and the context's kernel sources.
inline void init_renderer_handle(clpt_renderer_t& r, clpt_context ctx, clpt_scene scene) {
  r.camera = scene->scene.camera;
  r.has_sun = (scene->packed.features & CLPT_FEATURE_SUN) != 0 ||
              (r.renderer && (r.renderer->config_flags() & CLPT_RENDER_SUN) != 0);
  r.sources = ctx->sources.get();
  r.sun = scene->scene.sun;
}

}  // namespace clpt_api
