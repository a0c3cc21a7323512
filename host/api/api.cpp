// host/api — the C API (clpt.h) over the stages: each entry point catches clpt::Error (and any
// other exception) and turns it into a clpt_status plus the handle's last-error message.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <string>

#include "api/internal.h"
#include "clpt/clpt.h"
#include "core/error.h"
#include "device/device.h"
#include "film/film.h"
#include "render/renderer.h"
#include "scene/pack.h"
#include "scene/scene.h"

namespace {
using clpt_api::guarded;

bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v && *v && std::strcmp(v, "0") != 0;
}

clpt_status make_scene(clpt_context ctx, clpt_scene* out, clpt::Scene (*load)(const void*), const void* arg) {
  if (out) *out = nullptr;
  if (!ctx) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&ctx->last_error, [&] {
    CLPT_REQUIRE(out, "out is NULL");
    auto s = std::make_unique<clpt_scene_t>();
    s->scene = load(arg);
    s->packed = clpt::pack_scene(s->scene);
    *out = s.release();
  });
}

}  // namespace

extern "C" {

const char* clpt_status_name(clpt_status status) {
  switch (status) {
    case CLPT_OK: return "CLPT_OK";
    case CLPT_ERROR_INVALID_ARGUMENT: return "CLPT_ERROR_INVALID_ARGUMENT";
    case CLPT_ERROR_IO: return "CLPT_ERROR_IO";
    case CLPT_ERROR_PARSE: return "CLPT_ERROR_PARSE";
    case CLPT_ERROR_UNSUPPORTED: return "CLPT_ERROR_UNSUPPORTED";
    case CLPT_ERROR_INVALID_SCENE: return "CLPT_ERROR_INVALID_SCENE";
    case CLPT_ERROR_NO_DEVICE: return "CLPT_ERROR_NO_DEVICE";
    case CLPT_ERROR_DEVICE: return "CLPT_ERROR_DEVICE";
    case CLPT_ERROR_BUILD: return "CLPT_ERROR_BUILD";
    case CLPT_ERROR_OUT_OF_MEMORY: return "CLPT_ERROR_OUT_OF_MEMORY";
    case CLPT_ERROR_CANCELLED: return "CLPT_ERROR_CANCELLED";
    case CLPT_ERROR_INTERNAL: return "CLPT_ERROR_INTERNAL";
  }
  return "CLPT_ERROR_UNKNOWN";
}

const char* clpt_version(void) { return "0.1.0"; }

// ---- Context ----
void clpt_context_options_default(clpt_context_options* options) {
  if (options) *options = clpt_context_options{nullptr, nullptr, 0, 0};
}

clpt_status clpt_context_create(const clpt_context_options* options, clpt_context* out) {
  if (!out) return CLPT_ERROR_INVALID_ARGUMENT;
  *out = nullptr;
  clpt_context_options opts;
  clpt_context_options_default(&opts);
  if (options) opts = *options;
  std::string error;
  auto ctx = std::make_unique<clpt_context_t>();
  clpt_status st = guarded(&error, [&] {
    ctx->devices = clpt::enumerate_devices();
    const char* kdir = opts.kernel_dir ? opts.kernel_dir : std::getenv("CLPT_KERNEL_DIR");
#ifdef CLPT_KERNEL_DIR_DEFAULT
    if (!kdir) kdir = CLPT_KERNEL_DIR_DEFAULT;
#endif
    ctx->sources = std::make_unique<clpt::KernelSources>(
        kdir && *kdir ? clpt::KernelSources::from_directory(kdir) : clpt::KernelSources::embedded());
    ctx->cache_dir = opts.cache_dir ? opts.cache_dir : clpt::default_cache_dir();
    ctx->kernel_werror = opts.kernel_werror != 0 || env_flag("CLPT_KERNEL_WERROR");
    ctx->load_options.allow_outside_uris = opts.allow_outside_uris != 0;
  });
  if (st == CLPT_OK) *out = ctx.release();
  return st;
}

void clpt_context_release(clpt_context ctx) { delete ctx; }

const char* clpt_context_last_error(clpt_context ctx) {
  return ctx ? ctx->last_error.c_str() : "NULL context";
}

// ---- Devices ----
clpt_status clpt_device_count(clpt_context ctx, uint32_t* count) {
  if (!ctx) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&ctx->last_error, [&] {
    CLPT_REQUIRE(count, "count is NULL");
    *count = static_cast<uint32_t>(ctx->devices.size());
  });
}

clpt_status clpt_device_get_info(clpt_context ctx, uint32_t index, clpt_device_info* info) {
  if (!ctx) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&ctx->last_error, [&] {
    CLPT_REQUIRE(info, "info is NULL");
    CLPT_REQUIRE(index < ctx->devices.size(), "device index " + std::to_string(index) +
                                                  " out of range (" + std::to_string(ctx->devices.size()) +
                                                  " devices)");
    *info = ctx->devices[index].info;
  });
}

clpt_status clpt_device_select(clpt_context ctx, const char* spec, uint32_t* index) {
  if (!ctx) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&ctx->last_error, [&] {
    CLPT_REQUIRE(index, "index is NULL");
    *index = clpt::select_device(ctx->devices, spec ? spec : "");
  });
}

// ---- Scenes ----
clpt_status clpt_scene_load_file(clpt_context ctx, const char* path, clpt_scene* out) {
  if (!path) {
    if (ctx) ctx->last_error = "path is NULL";
    return CLPT_ERROR_INVALID_ARGUMENT;
  }
  struct Args {
    const char* path;
    clpt::LoadOptions options;
  } args{path, ctx ? ctx->load_options : clpt::LoadOptions{}};
  return make_scene(ctx, out,
                    [](const void* p) {
                      const Args* a = static_cast<const Args*>(p);
                      return clpt::load_gltf_file(a->path, a->options);
                    },
                    &args);
}

clpt_status clpt_scene_load_memory(clpt_context ctx, const void* data, size_t size,
                                   const char* base_dir, const char* name, clpt_scene* out) {
  struct Args {
    const void* data;
    size_t size;
    const char* base_dir;
    const char* name;
    clpt::LoadOptions options;
  } args{data, size, base_dir, name, ctx ? ctx->load_options : clpt::LoadOptions{}};
  if (!data || size == 0) {
    if (ctx) ctx->last_error = "scene data is empty";
    return CLPT_ERROR_INVALID_ARGUMENT;
  }
  return make_scene(ctx, out,
                    [](const void* p) {
                      const Args* a = static_cast<const Args*>(p);
                      return clpt::load_gltf_memory(a->data, a->size, a->base_dir ? a->base_dir : "",
                                                    a->name ? a->name : "scene in memory", a->options);
                    },
                    &args);
}

clpt_status clpt_scene_load_default(clpt_context ctx, clpt_scene* out) {
  return make_scene(ctx, out, [](const void*) { return clpt::load_default_scene(); }, nullptr);
}

clpt_status clpt_scene_get_info(clpt_scene scene, clpt_scene_info* info) {
  if (!scene || !info) return CLPT_ERROR_INVALID_ARGUMENT;
  const clpt::Scene& s = scene->scene;
  const clpt::PackedScene& p = scene->packed;
  *info = clpt_scene_info{};
  info->triangle_count = s.triangles.size();
  info->degenerate_triangles = s.degenerate_triangles;
  info->vertex_count = s.positions.size();
  info->material_count = static_cast<uint32_t>(s.materials.size());
  info->emissive_triangle_count = static_cast<uint32_t>(p.emitters.size());
  info->has_camera = s.has_camera ? 1 : 0;
  info->has_sun = s.has_sun ? 1 : 0;
  info->bvh_node_count = static_cast<uint32_t>(p.nodes.size());
  info->bvh_depth = p.bvh_depth;
  info->wide_bvh_node_count = static_cast<uint32_t>(p.wide_nodes.size());
  info->wide_bvh_depth = p.wide_depth;
  info->bvh_layout = p.bvh_layout == clpt::BvhLayout::Binary ? 2u : (p.bvh_layout == clpt::BvhLayout::Wide ? 8u : 0u);
  info->bvh_build_seconds = p.bvh_build_seconds;
  info->bvh_sah_cost = p.bvh_sah_cost;
  for (int k = 0; k < 3; ++k) {
    info->bounds_min[k] = s.bounds_min[k];
    info->bounds_max[k] = s.bounds_max[k];
  }
  return CLPT_OK;
}

uint32_t clpt_scene_warning_count(clpt_scene scene) {
  return scene ? static_cast<uint32_t>(scene->scene.warnings.size()) : 0u;
}

const char* clpt_scene_warning(clpt_scene scene, uint32_t index) {
  if (!scene || index >= scene->scene.warnings.size()) return nullptr;
  return scene->scene.warnings[index].c_str();
}

void clpt_scene_release(clpt_scene scene) { delete scene; }

// ---- Renderers ----
void clpt_renderer_settings_default(clpt_renderer_settings* s) {
  if (s) *s = clpt_renderer_settings{512, 512, 16, 0, {0.0f, 0.0f, 0.0f}, 0, CLPT_RENDER_ENERGY_COMPENSATION};
}

clpt_status clpt_renderer_create(clpt_context ctx, clpt_scene scene, int32_t device_index,
                                 const clpt_renderer_settings* settings, clpt_renderer* out) {
  if (out) *out = nullptr;
  if (!ctx) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&ctx->last_error, [&] {
    CLPT_REQUIRE(out, "out is NULL");
    CLPT_REQUIRE(scene, "scene is NULL");
    uint32_t index = device_index < 0 ? clpt::select_device(ctx->devices, "")
                                      : static_cast<uint32_t>(device_index);
    CLPT_REQUIRE(index < ctx->devices.size(),
                 "device index " + std::to_string(device_index) + " out of range (" +
                     std::to_string(ctx->devices.size()) + " devices)");
    const clpt::RendererConfig cfg = clpt_api::renderer_config(ctx, settings);
    auto r = std::make_unique<clpt_renderer_t>();
    r->renderer = std::make_unique<clpt::Renderer>(ctx->devices[index], *ctx->sources, scene->scene,
                                                   scene->packed, cfg);
    clpt_api::init_renderer_handle(*r, ctx, scene);
    *out = r.release();
  });
}

void clpt_renderer_release(clpt_renderer r) { delete r; }

const char* clpt_renderer_last_error(clpt_renderer r) {
  return r ? r->last_error.c_str() : "NULL renderer";
}

clpt_status clpt_renderer_render(clpt_renderer r, uint32_t samples) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  r->cancel.store(false);
  bool finished = true;
  clpt_status st = guarded(&r->last_error, [&] { finished = r->renderer->render(samples, r->cancel); });
  if (st == CLPT_OK && !finished) {
    r->last_error = "cancelled after " + std::to_string(r->renderer->sample_count()) + " samples";
    return CLPT_ERROR_CANCELLED;
  }
  return st;
}

void clpt_renderer_cancel(clpt_renderer r) {
  if (r) r->cancel.store(true);
}

clpt_status clpt_renderer_reset(clpt_renderer r) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] { r->renderer->reset(); });
}

clpt_status clpt_renderer_sample_count(clpt_renderer r, uint32_t* samples) {
  if (!r || !samples) return CLPT_ERROR_INVALID_ARGUMENT;
  *samples = r->renderer->sample_count();
  return CLPT_OK;
}

clpt_status clpt_renderer_get_stats(clpt_renderer r, clpt_render_stats* stats) {
  if (!r || !stats) return CLPT_ERROR_INVALID_ARGUMENT;
  const clpt::RendererStats& s = r->renderer->stats();
  *stats = clpt_render_stats{};
  stats->kernel_build_seconds = s.kernel_build_seconds;
  stats->kernel_from_cache = s.kernel_from_cache ? 1 : 0;
  stats->upload_seconds = s.upload_seconds;
  stats->render_seconds = s.render_seconds;
  stats->device_bytes_bvh = s.bytes_bvh;
  stats->device_bytes_geometry = s.bytes_geometry;
  stats->device_bytes_shading = s.bytes_shading;
  stats->device_bytes_film = s.bytes_film;
  stats->device_bytes_textures = s.bytes_textures;
  stats->launches = s.launches;
  stats->max_launch_seconds = s.max_launch_seconds;
  std::snprintf(stats->build_options, sizeof(stats->build_options), "%s", s.build_options.c_str());
  stats->nonfinite_samples = s.nonfinite_samples;
  return CLPT_OK;
}

// ---- Images ----
void clpt_image_settings_default(clpt_image_settings* s) {
  if (s) *s = clpt_image_settings{0.0f, CLPT_TONEMAP_CLAMP, 0, 0};
}

clpt_status clpt_tonemap_from_name(const char* name, clpt_tonemap* out) {
  if (!name || !out) return CLPT_ERROR_INVALID_ARGUMENT;
  std::string n(name);
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n == "clamp" || n == "linear" || n == "none") *out = CLPT_TONEMAP_CLAMP;
  else if (n == "reinhard") *out = CLPT_TONEMAP_REINHARD;
  else if (n == "aces") *out = CLPT_TONEMAP_ACES;
  else if (n == "agx") *out = CLPT_TONEMAP_AGX;
  else return CLPT_ERROR_INVALID_ARGUMENT;
  return CLPT_OK;
}

}  // extern "C"

namespace {

clpt::Image resolve(clpt_renderer r) {
  const clpt::Renderer& ren = *r->renderer;
  size_t pixels = static_cast<size_t>(ren.width()) * ren.height();
  std::vector<float> sums(pixels * 4);
  std::vector<uint32_t> counts(pixels);
  ren.read_film(sums.data(), counts.data());
  return clpt::resolve_film(ren.width(), ren.height(), sums.data(), counts.data());
}

clpt_image_settings settings_or_default(const clpt_image_settings* s) {
  clpt_image_settings d;
  clpt_image_settings_default(&d);
  return s ? *s : d;
}

}  // namespace

extern "C" {

clpt_status clpt_renderer_read_linear(clpt_renderer r, float* rgba, size_t count) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    size_t need = static_cast<size_t>(r->renderer->width()) * r->renderer->height() * 4;
    CLPT_REQUIRE(rgba && count >= need, "buffer of " + std::to_string(count) + " floats, need " +
                                            std::to_string(need));
    clpt::Image img = resolve(r);
    std::copy(img.rgba.begin(), img.rgba.end(), rgba);
  });
}

clpt_status clpt_renderer_read_sums(clpt_renderer r, float* sums, uint32_t* counts, size_t pixel_count) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    size_t need = static_cast<size_t>(r->renderer->width()) * r->renderer->height();
    CLPT_REQUIRE(pixel_count >= need, "buffer of " + std::to_string(pixel_count) + " pixels, need " +
                                          std::to_string(need));
    r->renderer->read_film(sums, counts);
  });
}

clpt_status clpt_renderer_read_rgba8(clpt_renderer r, const clpt_image_settings* settings,
                                     uint8_t* rgba, size_t size) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    size_t need = static_cast<size_t>(r->renderer->width()) * r->renderer->height() * 4;
    CLPT_REQUIRE(rgba && size >= need, "buffer of " + std::to_string(size) + " bytes, need " +
                                           std::to_string(need));
    clpt::tonemap_rgba8(resolve(r), settings_or_default(settings), rgba);
  });
}

clpt_status clpt_renderer_save(clpt_renderer r, const char* path, const clpt_image_settings* settings) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(path && *path, "output path is empty");
    clpt::save_image(path, resolve(r), settings_or_default(settings));
  });
}

}  // extern "C"

// ---- Cameras and interactive changes ----
namespace {

bool finite3(const float v[3]) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

glm::vec3 vec3_of(const float v[3]) { return glm::vec3(v[0], v[1], v[2]); }

void store3(const glm::vec3& v, float out[3]) {
  out[0] = v.x;
  out[1] = v.y;
  out[2] = v.z;
}

clpt_camera to_api(const clpt::SceneCamera& c) {
  clpt_camera out{};
  store3(c.position, out.position);
  store3(c.forward, out.forward);
  store3(c.up, out.up);
  out.projection = c.projection == clpt::Projection::Orthographic ? CLPT_PROJECTION_ORTHOGRAPHIC
                                                                 : CLPT_PROJECTION_PERSPECTIVE;
  out.yfov = c.yfov;
  out.ymag = c.ymag;
  out.lens_radius = c.lens_radius;
  out.focus_distance = c.focus_distance;
  return out;
}

// Validates and converts; throws CLPT_ERROR_INVALID_ARGUMENT naming the bad field.
clpt::SceneCamera from_api(const clpt_camera& c) {
  CLPT_REQUIRE(finite3(c.position) && finite3(c.forward) && finite3(c.up),
               "camera position, forward and up must be finite");
  const glm::vec3 forward = vec3_of(c.forward);
  CLPT_REQUIRE(glm::length(forward) > 1e-20f, "camera forward vector is zero");
  const glm::vec3 f = glm::normalize(forward);
  const glm::vec3 up = vec3_of(c.up);
  const glm::vec3 side = glm::cross(f, up);
  CLPT_REQUIRE(glm::length(side) > 1e-6f * std::max(glm::length(up), 1e-30f),
               "camera up vector is zero or parallel to forward");
  clpt::SceneCamera out;
  CLPT_REQUIRE(std::isfinite(c.lens_radius) && c.lens_radius >= 0.0f,
               "camera lens_radius must be finite and >= 0");
  CLPT_REQUIRE(c.lens_radius == 0.0f || (std::isfinite(c.focus_distance) && c.focus_distance > 0.0f),
               "camera focus_distance must be finite and > 0 when lens_radius > 0");
  out.lens_radius = c.lens_radius;
  out.focus_distance = c.lens_radius > 0.0f ? c.focus_distance : 0.0f;
  out.position = vec3_of(c.position);
  out.forward = f;
  out.up = glm::normalize(glm::cross(glm::normalize(side), f));
  if (c.projection == CLPT_PROJECTION_ORTHOGRAPHIC) {
    CLPT_REQUIRE(std::isfinite(c.ymag) && c.ymag > 0.0f, "camera ymag must be finite and > 0");
    out.projection = clpt::Projection::Orthographic;
    out.ymag = c.ymag;
  } else {
    CLPT_REQUIRE(c.projection == CLPT_PROJECTION_PERSPECTIVE, "unknown camera projection");
    CLPT_REQUIRE(c.yfov > 0.0f && c.yfov < 3.14159265f, "camera yfov must be in (0, pi) radians");
    out.projection = clpt::Projection::Perspective;
    out.yfov = c.yfov;
  }
  return out;
}

}  // namespace

extern "C" {

uint32_t clpt_scene_camera_count(clpt_scene scene) {
  if (!scene) return 0u;
  return std::max<uint32_t>(1u, static_cast<uint32_t>(scene->scene.cameras.size()));
}

clpt_status clpt_scene_get_camera(clpt_scene scene, uint32_t index, clpt_camera* camera) {
  if (!scene || !camera || index >= clpt_scene_camera_count(scene)) return CLPT_ERROR_INVALID_ARGUMENT;
  const clpt::Scene& s = scene->scene;
  *camera = to_api(s.cameras.empty() ? s.camera : s.cameras[index]);
  return CLPT_OK;
}

const char* clpt_scene_camera_name(clpt_scene scene, uint32_t index) {
  if (!scene) return nullptr;
  const clpt::Scene& s = scene->scene;
  if (s.cameras.empty()) return index == 0 ? s.camera.name.c_str() : nullptr;
  return index < s.cameras.size() ? s.cameras[index].name.c_str() : nullptr;
}

clpt_status clpt_renderer_get_camera(clpt_renderer r, clpt_camera* camera) {
  if (!r || !camera) return CLPT_ERROR_INVALID_ARGUMENT;
  *camera = to_api(r->camera);
  return CLPT_OK;
}

clpt_status clpt_renderer_set_camera(clpt_renderer r, const clpt_camera* camera) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(camera, "camera is NULL");
    clpt::SceneCamera c = from_api(*camera);
    r->renderer->set_camera(c);
    r->camera = c;
  });
}

clpt_status clpt_renderer_get_size(clpt_renderer r, uint32_t* width, uint32_t* height) {
  if (!r || !width || !height) return CLPT_ERROR_INVALID_ARGUMENT;
  *width = r->renderer->width();
  *height = r->renderer->height();
  return CLPT_OK;
}

clpt_status clpt_renderer_resize(clpt_renderer r, uint32_t width, uint32_t height) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] { r->renderer->resize(width, height); });
}

clpt_status clpt_renderer_set_max_depth(clpt_renderer r, uint32_t max_depth) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(max_depth <= 1024, "max depth " + std::to_string(max_depth) + " is above 1024");
    r->renderer->set_max_depth(max_depth);
  });
}

clpt_status clpt_renderer_set_background(clpt_renderer r, const float rgb[3]) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(rgb && finite3(rgb) && rgb[0] >= 0 && rgb[1] >= 0 && rgb[2] >= 0,
                 "background must be three finite values >= 0");
    r->renderer->set_background(vec3_of(rgb));
  });
}

clpt_status clpt_renderer_get_sun(clpt_renderer r, clpt_sun* sun) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(sun, "sun is NULL");
    if (!r->has_sun) clpt::fail(CLPT_ERROR_UNSUPPORTED, "the scene has no sun (no directional light)");
    store3(r->sun.direction, sun->direction);
    store3(r->sun.irradiance, sun->irradiance);
  });
}

clpt_status clpt_renderer_set_sun(clpt_renderer r, const clpt_sun* sun) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(sun, "sun is NULL");
    if (!r->has_sun)
      clpt::fail(CLPT_ERROR_UNSUPPORTED,
                 "the scene has no sun (no directional light), so its kernel has no sun code");
    CLPT_REQUIRE(finite3(sun->direction) && glm::length(vec3_of(sun->direction)) > 1e-20f,
                 "sun direction must be finite and non-zero");
    CLPT_REQUIRE(finite3(sun->irradiance) && sun->irradiance[0] >= 0 && sun->irradiance[1] >= 0 &&
                     sun->irradiance[2] >= 0,
                 "sun irradiance must be three finite values >= 0");
    clpt::SceneSun s;
    s.direction = glm::normalize(vec3_of(sun->direction));
    s.irradiance = vec3_of(sun->irradiance);
    r->renderer->set_sun(s.direction, s.irradiance);
    r->sun = s;
  });
}

}  // extern "C"
