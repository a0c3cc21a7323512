// host/api — several devices and partial renders (clpt.h, "Several devices and partial renders").
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "api/internal.h"
#include "clpt/clpt.h"
#include "core/error.h"
#include "film/film.h"
#include "film/partial.h"
#include "render/multi_renderer.h"

namespace {
using clpt_api::guarded;

std::string hex64(uint64_t v) {
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// FNV-1a over the bytes of the packed scene's arrays (what the kernel sees): equal scenes of one
// clpt build hash equal.
struct SceneHasher {
  uint64_t h = 14695981039346656037ull;
  void bytes(const void* data, size_t size) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 1099511628211ull;
    const uint64_t n = size;  // the length too, so that arrays cannot trade bytes
    for (int k = 0; k < 8; ++k) h = (h ^ ((n >> (8 * k)) & 0xff)) * 1099511628211ull;
  }
  template <typename T>
  void vec(const std::vector<T>& v) {
    bytes(v.data(), v.size() * sizeof(T));
  }
};

std::string scene_hash(const clpt::PackedScene& p) {
  SceneHasher s;
  s.vec(p.nodes);
  s.vec(p.wide_nodes);
  s.vec(p.triangles);
  s.vec(p.shading);
  s.vec(p.normals);
  s.vec(p.tangents);
  s.vec(p.texcoords[0]);
  s.vec(p.texcoords[1]);
  s.vec(p.colors);
  s.vec(p.materials);
  s.vec(p.textures);
  s.vec(p.texture_levels);
  s.vec(p.texels);
  s.vec(p.emitters);
  s.vec(p.punctual_lights);
  s.bytes(&p.emissive_total_power, sizeof p.emissive_total_power);
  s.bytes(&p.features, sizeof p.features);
  return hex64(s.h);
}

// OpenCL sub-devices made for one renderer, released when it is gone.
struct SubDevices {
  std::vector<cl_device_id> ids;
  ~SubDevices() {
    for (cl_device_id d : ids) clReleaseDevice(d);
  }
};

// A GPU's driver needs a host thread to launch its kernels: with GPUs and a CPU device together,
// the CPU device gets a sub-device of all its compute units but one per GPU, else its work-items
// (one thread per core) starve that thread and the GPU idles between launches (measured: H100 +
// PoCL on 16 cores rendered less than the H100 alone, the GPU busy 87 % of the time).
// CLPT_MULTI_CPU_RESERVE=N leaves N compute units instead (0: the whole CPU device), with or
// without GPUs.
void reserve_cores_for_gpus(std::vector<clpt::DeviceEntry>* devices, std::vector<std::string>* names,
                            SubDevices* held) {
  const auto gpus = std::count_if(devices->begin(), devices->end(),
                                  [](const clpt::DeviceEntry& d) { return d.info.type == CLPT_DEVICE_GPU; });
  uint32_t reserve = static_cast<uint32_t>(gpus);
  if (const char* v = std::getenv("CLPT_MULTI_CPU_RESERVE"); v && *v) {
    char* end = nullptr;
    const unsigned long n = std::strtoul(v, &end, 10);
    CLPT_REQUIRE(end && *end == 0 && n <= 1024, std::string("CLPT_MULTI_CPU_RESERVE=") + v + ": expected 0…1024");
    reserve = static_cast<uint32_t>(n);
  }
  if (reserve == 0) return;
  for (size_t i = 0; i < devices->size(); ++i) {
    clpt::DeviceEntry& d = (*devices)[i];
    if (d.info.type != CLPT_DEVICE_CPU || d.info.compute_units <= reserve) continue;
    const cl_device_partition_property props[] = {CL_DEVICE_PARTITION_EQUALLY,
                                                  cl_device_partition_property(d.info.compute_units - reserve), 0};
    cl_uint n = 0;
    // A sub-device of compute_units − reserve units (EQUALLY makes as many of that size as fit,
    // several only when reserve ≥ units / 2: the first is kept).
    if (clCreateSubDevices(d.device, props, 0, nullptr, &n) != CL_SUCCESS || n == 0) continue;
    std::vector<cl_device_id> subs(n);
    if (clCreateSubDevices(d.device, props, n, subs.data(), nullptr) != CL_SUCCESS) continue;
    for (cl_uint k = 1; k < n; ++k) clReleaseDevice(subs[k]);
    held->ids.push_back(subs[0]);
    const uint32_t all = d.info.compute_units;
    d.device = subs[0];
    d.info.compute_units = all - reserve;
    (*names)[i] += ", " + std::to_string(all - reserve) + " of " + std::to_string(all) + " compute units";
  }
}

bool ends_with(std::string s, const std::string& tail) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

extern "C" {

clpt_status clpt_renderer_create_multi(clpt_context ctx, clpt_scene scene, const uint32_t* device_indices,
                                       uint32_t count, const clpt_renderer_settings* settings,
                                       clpt_renderer* out) {
  if (out) *out = nullptr;
  if (!ctx) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&ctx->last_error, [&] {
    CLPT_REQUIRE(out, "out is NULL");
    CLPT_REQUIRE(scene, "scene is NULL");
    CLPT_REQUIRE(device_indices && count > 0, "no devices given (device_indices is NULL or count is 0)");
    CLPT_REQUIRE(count <= 64, "more than 64 devices given");
    std::vector<clpt::DeviceEntry> devices;
    std::vector<std::string> names;
    for (uint32_t i = 0; i < count; ++i) {
      const uint32_t index = device_indices[i];
      CLPT_REQUIRE(index < ctx->devices.size(), "device index " + std::to_string(index) + " out of range (" +
                                                    std::to_string(ctx->devices.size()) + " devices)");
      // A device given again gets its own context, told apart as "#2", "#3", ...
      const auto again = std::count(device_indices, device_indices + i, index);
      devices.push_back(ctx->devices[index]);
      names.push_back("device " + std::to_string(index) + (again ? " #" + std::to_string(again + 1) : "") +
                      " (" + ctx->devices[index].info.name + ")");
    }
    auto held = std::make_shared<SubDevices>();
    if (count > 1) reserve_cores_for_gpus(&devices, &names, held.get());
    const clpt::RendererConfig cfg = clpt_api::renderer_config(ctx, settings);
    auto r = std::make_unique<clpt_renderer_t>();
    r->devices_held = held;
    r->renderer = std::make_unique<clpt::MultiRenderer>(devices, *ctx->sources, scene->scene,
                                                        scene->packed, cfg, names);
    clpt_api::init_renderer_handle(*r, ctx, scene);
    *out = r.release();
  });
}

clpt_status clpt_renderer_device_count(clpt_renderer r, uint32_t* count) {
  if (!r || !count) return CLPT_ERROR_INVALID_ARGUMENT;
  const auto* multi = dynamic_cast<const clpt::MultiRenderer*>(r->renderer.get());
  *count = multi ? static_cast<uint32_t>(multi->device_count()) : 1u;
  return CLPT_OK;
}

clpt_status clpt_renderer_get_device_stats(clpt_renderer r, uint32_t device, clpt_device_stats* stats) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(stats, "stats is NULL");
    *stats = clpt_device_stats{};
    const auto* multi = dynamic_cast<const clpt::MultiRenderer*>(r->renderer.get());
    clpt::DeviceShare share;
    if (multi) {
      share = multi->share(device);
    } else {
      CLPT_REQUIRE(device == 0, "device " + std::to_string(device) + " out of range (1 device)");
      const clpt::RendererStats& s = r->renderer->stats();
      share.name = r->renderer->device().info.name;
      share.samples = r->renderer->sample_count();
      share.samples_rendered = share.samples;  // (since the last clear: the renderer keeps no more)
      share.batches = s.launches;
      share.busy_seconds = s.render_seconds;
    }
    // The context index is in the name ("device K (NAME)"); an ordinary renderer's is not kept.
    unsigned idx = 0;
    stats->device_index = std::sscanf(share.name.c_str(), "device %u", &idx) == 1 ? idx : 0u;
    stats->failed = share.failed ? 1 : 0;
    stats->samples = share.samples;
    stats->samples_rendered = share.samples_rendered;
    stats->batches = share.batches;
    stats->busy_seconds = share.busy_seconds;
    std::snprintf(stats->name, sizeof stats->name, "%s", share.name.c_str());
    std::snprintf(stats->error, sizeof stats->error, "%s", share.error.c_str());
  });
}

clpt_status clpt_renderer_set_next_sample(clpt_renderer r, uint32_t index) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] { r->renderer->set_next_sample(index); });
}

clpt_status clpt_renderer_get_next_sample(clpt_renderer r, uint32_t* index) {
  if (!r || !index) return CLPT_ERROR_INVALID_ARGUMENT;
  *index = r->renderer->next_sample();
  return CLPT_OK;
}

clpt_status clpt_renderer_save_partial(clpt_renderer r, clpt_scene scene, const char* scene_name,
                                       const char* path) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(scene, "scene is NULL (its hash identifies the image)");
    CLPT_REQUIRE(path && *path, "output path is empty");
    const clpt::Renderer& ren = *r->renderer;
    clpt::PartialFilm film;
    film.width = ren.width();
    film.height = ren.height();
    const size_t pixels = size_t(film.width) * film.height;
    film.sums.resize(4 * pixels);
    film.counts.resize(pixels);
    ren.read_film(film.sums.data(), film.counts.data());
    // The indices the film holds, sorted, touching ranges joined; overlaps (indices rendered
    // twice into one film) cannot be a part of an image.
    auto ranges = ren.film_ranges();
    std::sort(ranges.begin(), ranges.end());
    for (const auto& [b, e] : ranges) {
      CLPT_REQUIRE(film.samples.empty() || b >= film.samples.back().end,
                   "the film holds samples " + std::to_string(b) + "-" +
                       std::to_string(std::min(e, film.samples.back().end)) +
                       " twice: it is not a part of one image");
      if (!film.samples.empty() && film.samples.back().end == b) film.samples.back().end = e;
      else film.samples.push_back({b, e});
    }
    const uint32_t n = ren.sample_count();
    CLPT_REQUIRE(clpt::range_samples(film.samples) == n,
                 "the film's sample ranges disagree with its " + std::to_string(n) + " samples");
    for (size_t i = 0; i < pixels; ++i)
      CLPT_REQUIRE(film.counts[i] == n, "the film's counts disagree with its " + std::to_string(n) +
                                            " samples (pixel " + std::to_string(i) + ")");
    const clpt::RendererConfig& cfg = ren.config();
    film.seed = cfg.seed;
    film.max_depth = cfg.max_depth;
    film.flags = cfg.flags;
    film.samples_per_launch = cfg.samples_per_launch;
    film.version = clpt_version();
    film.scene = scene_name ? scene_name : "";
    film.scene_hash = scene_hash(scene->packed);
    film.settings_hash = hex64(ren.settings_hash());
    const auto* multi = dynamic_cast<const clpt::MultiRenderer*>(&ren);
    if (multi) {
      for (size_t d = 0; d < multi->device_count(); ++d)
        film.device += (d ? "; " : "") + multi->share(d).name;
    } else {
      film.device = ren.device().info.name;
    }
    clpt::save_partial(path, film);
  });
}

clpt_status clpt_partials_merge(clpt_context ctx, const char* const* paths, uint32_t count,
                                const char* output, const clpt_image_settings* settings,
                                clpt_merge_result* result) {
  if (!ctx) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&ctx->last_error, [&] {
    CLPT_REQUIRE(paths && count > 0, "no partial renders given");
    CLPT_REQUIRE(output && *output, "output path is empty");
    std::vector<clpt::PartialFilm> parts;
    std::vector<std::string> names;
    for (uint32_t i = 0; i < count; ++i) {
      CLPT_REQUIRE(paths[i] && *paths[i], "partial render path " + std::to_string(i) + " is empty");
      names.push_back(paths[i]);
      parts.push_back(clpt::load_partial(paths[i]));
    }
    std::vector<std::string> warnings;
    const clpt::PartialFilm merged = clpt::merge_partials(parts, names, &warnings);
    if (ends_with(output, ".part.exr")) {
      clpt::save_partial(output, merged);
    } else {
      clpt_image_settings s;
      clpt_image_settings_default(&s);
      if (settings) s = *settings;
      s.transparent = (merged.flags & CLPT_RENDER_TRANSPARENT) ? 1 : 0;
      clpt::save_image(output, clpt::resolve_film(merged.width, merged.height, merged.sums.data(),
                                                  merged.counts.data()),
                       s);
    }
    if (result) {
      *result = clpt_merge_result{};
      result->width = merged.width;
      result->height = merged.height;
      result->samples = clpt::range_samples(merged.samples);
      if (!merged.samples.empty()) {
        result->sample_begin = merged.samples.front().begin;
        result->sample_end = merged.samples.back().end;
      }
      result->warning_count = static_cast<uint32_t>(warnings.size());
      std::string text;
      for (const std::string& w : warnings) text += w + "\n";
      std::snprintf(result->warnings, sizeof result->warnings, "%s", text.c_str());
    }
  });
}

}  // extern "C"
