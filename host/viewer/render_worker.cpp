// host/viewer — the render worker thread (render_worker.h).
#include "viewer/render_worker.h"

#include <algorithm>
#include <cstring>
#include <cstdio>
#include <cstdlib>

namespace clpt_view {
namespace {

// Batches aim at this wall time (render + read-back): short enough that the image updates ~20
// times a second, long enough that launches stay efficient. The first batch after a change is one
// sample, so an input shows as soon as one sample and one read-back allow.
constexpr double kTargetBatchSeconds = 0.05;
constexpr uint32_t kMaxBatch = 4096;

bool same_camera(const clpt_camera& a, const clpt_camera& b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_sun(const clpt_sun& a, const clpt_sun& b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_env(const clpt_environment& a, const clpt_environment& b) {
  return a.strength == b.strength && a.rotation_deg == b.rotation_deg && a.uniform_sampling == b.uniform_sampling;
}
bool same_image(const clpt_image_settings& a, const clpt_image_settings& b) {
  return a.exposure_ev == b.exposure_ev && a.tonemap == b.tonemap && a.transparent == b.transparent;
}

// Whether b differs from a in a field that resets the film. The camera and sun count only when both
// refer to the same scene (a state posted before the UI saw a new scene keeps the new scene's).
bool film_differs(const RenderState& a, const RenderState& b) {
  const bool same_scene = a.scene_serial == b.scene_serial;
  return !same_scene || (same_scene && !same_camera(a.camera, b.camera)) ||
         (same_scene && b.has_sun && a.has_sun && !same_sun(a.sun, b.sun)) || a.width != b.width ||
         a.height != b.height || a.max_depth != b.max_depth ||
         std::memcmp(a.background, b.background, sizeof a.background) != 0 ||
         (a.has_sun && b.has_sun && a.sun_angle_deg != b.sun_angle_deg) || !same_env(a.env, b.env) ||
         a.flags != b.flags;
}

bool any_differs(const RenderState& a, const RenderState& b) {
  return film_differs(a, b) || !same_image(a.image, b.image) || a.paused != b.paused ||
         a.spp_limit != b.spp_limit || a.scene_serial != b.scene_serial;
}

std::string base_name(const std::string& path) {
  size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

SceneDesc RenderWorker::describe(clpt_scene scene, clpt_renderer renderer, const std::string& name,
                                 uint64_t serial) {
  SceneDesc d;
  d.serial = serial;
  d.name = name;
  for (uint32_t i = 0; i < clpt_scene_camera_count(scene); ++i) {
    clpt_camera c{};
    if (clpt_scene_get_camera(scene, i, &c) == CLPT_OK) d.cameras.push_back(c);
  }
  clpt_scene_info info{};
  if (clpt_scene_get_info(scene, &info) == CLPT_OK) {
    std::copy(info.bounds_min, info.bounds_min + 3, d.bounds_min);
    std::copy(info.bounds_max, info.bounds_max + 3, d.bounds_max);
    d.triangles = info.triangle_count;
  }
  d.has_sun = clpt_renderer_get_sun(renderer, &d.sun) == CLPT_OK;
  return d;
}

RenderWorker::RenderWorker(clpt_context ctx, clpt_scene scene, clpt_renderer renderer,
                           uint32_t device_index, const clpt_renderer_settings& settings,
                           const RenderState& state, const SceneDesc& desc, const std::string& hdri,
                           std::function<void()> wake)
    : ctx_(ctx), scene_(scene), renderer_(renderer), settings_(settings), applied_(state),
      seen_(state), wanted_(state), desc_(desc), wake_(std::move(wake)) {
  settings_.flags = state.flags;
  hdri_ = hdri;
  status_.hdri = hdri;
  status_.hdri_warnings = hdri.empty() ? "" : clpt_renderer_environment_warnings(renderer_);
  note_kernel(renderer_);
  status_.device_index = device_index;
  clpt_device_info di{};
  if (clpt_device_get_info(ctx_, device_index, &di) == CLPT_OK) status_.device = di.name;
  status_.renderers_created = 1;
  const char* trace = std::getenv("CLPT_VIEW_TRACE");
  trace_ = trace && *trace && std::strcmp(trace, "0") != 0;
  clpt_render_stats rs{};
  if (clpt_renderer_get_stats(renderer_, &rs) == CLPT_OK) {
    status_.kernel_build_seconds = rs.kernel_build_seconds;
    status_.kernel_from_cache = rs.kernel_from_cache != 0;
  }
  thread_ = std::thread(&RenderWorker::run, this);
}

bool RenderWorker::stop() {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  const bool in_batch = in_batch_.load();
  {
    // Stops the batch in flight after its current launch (launches are tens of ms).
    std::lock_guard<std::mutex> lk(active_mutex_);
    if (renderer_) clpt_renderer_cancel(renderer_);
  }
  if (thread_.joinable()) thread_.join();
  return in_batch;
}

RenderWorker::~RenderWorker() {
  stop();
  clpt_renderer_release(renderer_);
  clpt_scene_release(scene_);
  clpt_context_release(ctx_);
}

uint64_t RenderWorker::post(const RenderState& state) {
  bool film = false;
  uint64_t generation = 0;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    film = film_differs(wanted_, state);
    wanted_ = state;
    if (film) ++generation_;
    generation = generation_;
  }
  cv_.notify_all();
  if (film) {
    std::lock_guard<std::mutex> lk(active_mutex_);
    if (renderer_) clpt_renderer_cancel(renderer_);
  }
  return generation;
}

uint64_t RenderWorker::reset() {
  uint64_t generation = 0;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    reset_ = true;
    generation = ++generation_;
  }
  cv_.notify_all();
  return generation;
}

void RenderWorker::load(const std::string& path) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    loads_.push_back(path);
  }
  cv_.notify_all();
}

void RenderWorker::switch_device(uint32_t device_index) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    device_request_ = device_index;
  }
  cv_.notify_all();
}

uint64_t RenderWorker::set_environment_map(const std::string& path) {
  uint64_t generation = 0;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    env_maps_.push_back(path);
    generation = ++generation_;
  }
  cv_.notify_all();
  std::lock_guard<std::mutex> lk(active_mutex_);
  if (renderer_) clpt_renderer_cancel(renderer_);
  return generation;
}

void RenderWorker::save(const std::string& path) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    saves_.push_back(path);
  }
  cv_.notify_all();
}

bool RenderWorker::busy() {
  std::lock_guard<std::mutex> lk(mutex_);
  return loading_ || !loads_.empty() || !env_maps_.empty() || device_request_ >= 0 ||
         desc_.serial > taken_serial_;
}

bool RenderWorker::take_frame(Frame* frame) {
  std::lock_guard<std::mutex> lk(mutex_);
  if (!ready_fresh_) return false;
  std::swap(*frame, ready_);  // the old front buffer comes back as the next ready_ storage
  ready_fresh_ = false;
  return true;
}

WorkerStatus RenderWorker::status() {
  std::lock_guard<std::mutex> lk(mutex_);
  return status_;
}

bool RenderWorker::take_scene(uint64_t serial, SceneDesc* desc) {
  std::lock_guard<std::mutex> lk(mutex_);
  if (desc_.serial <= serial) return false;
  *desc = desc_;
  taken_serial_ = desc_.serial;
  return true;
}

std::vector<std::string> RenderWorker::take_errors() {
  std::vector<std::string> out;
  std::lock_guard<std::mutex> lk(mutex_);
  out.swap(errors_);
  return out;
}

void RenderWorker::set_error(const std::string& e) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    status_.error = e;
    status_.busy.clear();
    if (errors_.size() < 64) errors_.push_back(e);
  }
  wake_();
}

void RenderWorker::set_busy(const std::string& what) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    status_.busy = what;
  }
  wake_();
}

// Counts a kernel build when the program of `r` is not the one seen last: its build options
// (the scene's and the HDRI's features) or its build time (a measured wall time, new for each build
// or cache load) changed. So the count shows that strength, rotation and sun angle rebuild nothing.
void RenderWorker::note_kernel(clpt_renderer r) {
  clpt_render_stats rs{};
  if (clpt_renderer_get_stats(r, &rs) != CLPT_OK) return;
  if (rs.build_options == kernel_options_ && rs.kernel_build_seconds == kernel_seconds_) return;
  kernel_options_ = rs.build_options;
  kernel_seconds_ = rs.kernel_build_seconds;
  std::lock_guard<std::mutex> lk(mutex_);
  status_.kernel_builds++;
  status_.kernel_build_seconds = rs.kernel_build_seconds;
  status_.kernel_from_cache = rs.kernel_from_cache != 0;
}

// Creates a renderer for `scene` on `device_index` with the applied film size, settings and
// environment (map, strength, rotation, sun angle) and makes it the active one. On failure the old
// renderer stays and *error says why. *warning is set when the HDRI could not be set again (the
// file changed or went away): the new renderer then renders without it.
bool RenderWorker::replace_renderer(clpt_scene scene, uint32_t device_index, std::string* error,
                                    std::string* warning) {
  clpt_renderer_settings s = settings_;
  s.width = applied_.width;
  s.height = applied_.height;
  s.max_depth = applied_.max_depth;
  std::copy(applied_.background, applied_.background + 3, s.background);
  clpt_renderer fresh = nullptr;
  if (clpt_renderer_create(ctx_, scene, static_cast<int32_t>(device_index), &s, &fresh) != CLPT_OK) {
    *error = clpt_context_last_error(ctx_);
    return false;
  }
  note_kernel(fresh);
  // The API takes the map by path only, so a new renderer reads the file again (and rebuilds its
  // kernel with the HDRI code: two programs, both cached after the first time).
  std::string hdri_warnings;
  if (!hdri_.empty()) {
    if (clpt_renderer_set_environment_map(fresh, hdri_.c_str()) == CLPT_OK) {
      note_kernel(fresh);
      hdri_warnings = clpt_renderer_environment_warnings(fresh);
    } else {
      *warning = "the HDRI could not be set again: " + std::string(clpt_renderer_last_error(fresh)) +
                 " (rendering without it)";
      hdri_.clear();
    }
  }
  clpt_renderer_set_environment(fresh, &applied_.env);
  clpt_renderer_set_sun_angle(fresh, applied_.sun_angle_deg);  // fails (harmlessly) without a sun
  clpt_renderer old = nullptr;
  {
    std::lock_guard<std::mutex> lk(active_mutex_);
    old = renderer_;
    renderer_ = fresh;
  }
  clpt_renderer_release(old);
  clpt_device_info di{};
  clpt_device_get_info(ctx_, device_index, &di);
  std::lock_guard<std::mutex> lk(mutex_);
  status_.device_index = device_index;
  status_.device = di.name;
  status_.renderers_created++;
  status_.hdri = hdri_;
  status_.hdri_warnings = hdri_warnings;
  return true;
}

// Applies the fields of `want` that differ from applied_ (all of them with force) through the C
// API's setters. A failing setter leaves that field as it was and reports the error.
void RenderWorker::apply(const RenderState& want, bool force) {
  std::string error;
  auto check = [&](clpt_status st, const char* what) {
    if (st == CLPT_OK) return true;
    error = std::string(what) + ": " + clpt_renderer_last_error(renderer_);
    return false;
  };
  const bool same_scene = want.scene_serial == applied_.scene_serial;
  if (same_scene && (force || !same_camera(want.camera, applied_.camera))) {
    if (check(clpt_renderer_set_camera(renderer_, &want.camera), "camera")) applied_.camera = want.camera;
  }
  if (force || want.width != applied_.width || want.height != applied_.height) {
    if (check(clpt_renderer_resize(renderer_, want.width, want.height), "resize")) {
      applied_.width = want.width;
      applied_.height = want.height;
    }
  }
  if (force || want.max_depth != applied_.max_depth) {
    if (check(clpt_renderer_set_max_depth(renderer_, want.max_depth), "max depth"))
      applied_.max_depth = want.max_depth;
  }
  if (force || std::memcmp(want.background, applied_.background, sizeof want.background) != 0) {
    if (check(clpt_renderer_set_background(renderer_, want.background), "background"))
      std::copy(want.background, want.background + 3, applied_.background);
  }
  if (same_scene && applied_.has_sun && want.has_sun && (force || !same_sun(want.sun, applied_.sun))) {
    if (check(clpt_renderer_set_sun(renderer_, &want.sun), "sun")) applied_.sun = want.sun;
  }
  // Strength, rotation and sun angle are launch parameters: note_kernel() below sees no new program.
  if (force || !same_env(want.env, applied_.env)) {
    if (check(clpt_renderer_set_environment(renderer_, &want.env), "HDRI")) applied_.env = want.env;
  }
  if (!applied_.has_sun) {
    applied_.sun_angle_deg = want.sun_angle_deg;  // kept for a scene with a sun
  } else if (force || want.sun_angle_deg != applied_.sun_angle_deg) {
    if (check(clpt_renderer_set_sun_angle(renderer_, want.sun_angle_deg), "sun angle"))
      applied_.sun_angle_deg = want.sun_angle_deg;
  }
  note_kernel(renderer_);
  applied_.image = want.image;
  applied_.paused = want.paused;
  applied_.spp_limit = want.spp_limit;
  if (!error.empty()) set_error(error);
}

void RenderWorker::load_scene(const std::string& path) {
  set_busy("loading " + base_name(path) + " …");
  clpt_scene scene = nullptr;
  if (clpt_scene_load_file(ctx_, path.c_str(), &scene) != CLPT_OK) {
    set_error(std::string("cannot load: ") + clpt_context_last_error(ctx_) + " (kept the previous scene)");
    return;
  }
  set_busy("building the kernel for " + base_name(path) + " …");
  uint32_t device = 0;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    device = status_.device_index;
  }
  std::string error, warning;
  if (!replace_renderer(scene, device, &error, &warning)) {
    clpt_scene_release(scene);
    set_error("cannot render " + base_name(path) + ": " + error + " (kept the previous scene)");
    return;
  }
  clpt_scene_release(scene_);
  scene_ = scene;
  // The new renderer starts with the new scene's camera 0 and sun; film size, depth and background
  // are those applied (replace_renderer created it with them).
  applied_.scene_serial++;
  clpt_renderer_get_camera(renderer_, &applied_.camera);
  applied_.has_sun = clpt_renderer_get_sun(renderer_, &applied_.sun) == CLPT_OK;
  SceneDesc desc = describe(scene_, renderer_, base_name(path), applied_.scene_serial);
  {
    std::lock_guard<std::mutex> lk(mutex_);
    desc_ = std::move(desc);
    status_.busy.clear();
    status_.error.clear();
    status_.notice = "loaded " + path;
  }
  render_failed_ = false;
  batch_ = 1;
  if (!warning.empty()) set_error(warning);
  wake_();
}

bool RenderWorker::switch_to(uint32_t device_index) {
  clpt_device_info di{};
  clpt_device_get_info(ctx_, device_index, &di);
  set_busy(std::string("building the kernel for ") + di.name + " …");
  std::string error, warning;
  if (!replace_renderer(scene_, device_index, &error, &warning)) {
    set_error(std::string("cannot switch to ") + di.name + ": " + error);
    return false;
  }
  apply(applied_, true);  // the new renderer gets the camera, sun and settings in use
  {
    std::lock_guard<std::mutex> lk(mutex_);
    status_.busy.clear();
    status_.notice = std::string("rendering on ") + di.name;
  }
  render_failed_ = false;
  batch_ = 1;
  if (!warning.empty()) set_error(warning);
  wake_();
  return true;
}

void RenderWorker::load_environment(const std::string& path) {
  set_busy(path.empty() ? std::string("removing the HDRI …") : "loading the HDRI " + base_name(path) + " …");
  if (clpt_renderer_set_environment_map(renderer_, path.empty() ? nullptr : path.c_str()) != CLPT_OK) {
    set_error(std::string("cannot load the HDRI: ") + clpt_renderer_last_error(renderer_) +
              " (kept the previous environment)");
    return;
  }
  hdri_ = path;
  note_kernel(renderer_);  // the first map (or removing the last) rebuilds it with(out) HDRI code
  const std::string warnings = clpt_renderer_environment_warnings(renderer_);
  {
    std::lock_guard<std::mutex> lk(mutex_);
    status_.hdri = path;
    status_.hdri_warnings = warnings;
    status_.busy.clear();
    status_.error.clear();
    status_.notice = path.empty() ? std::string("removed the HDRI") : "HDRI " + path;
  }
  render_failed_ = false;
  batch_ = 1;
  wake_();
}

// The C API sets the flags (transparent film, energy compensation, sampler) at renderer creation
// only: a new renderer on the same device, with the scene, camera and environment in use. The
// kernel is the same program (the flags are launch parameters), so it comes from the cache.
void RenderWorker::change_flags(uint32_t flags) {
  const uint32_t old = settings_.flags;
  settings_.flags = flags;
  uint32_t device = 0;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    device = status_.device_index;
  }
  if (!switch_to(device)) settings_.flags = old;
  applied_.flags = flags;  // also on failure (the error shows): no retry before each batch
  // CLPT_RENDER_SUN gives a scene without a sun one (dark at first): the next apply() lights it
  // as the panel asks.
  applied_.has_sun = clpt_renderer_get_sun(renderer_, &applied_.sun) == CLPT_OK;
}

void RenderWorker::publish(uint64_t generation) {
  uint32_t w = 0, h = 0, samples = 0;
  clpt_renderer_get_size(renderer_, &w, &h);
  clpt_renderer_sample_count(renderer_, &samples);
  back_.resize(static_cast<size_t>(w) * h * 4);
  if (clpt_renderer_read_rgba8(renderer_, &applied_.image, back_.data(), back_.size()) != CLPT_OK) {
    set_error(std::string("read-back: ") + clpt_renderer_last_error(renderer_));
    render_failed_ = true;
    return;
  }
  {
    std::lock_guard<std::mutex> lk(mutex_);
    std::swap(ready_.rgba, back_);
    ready_.width = w;
    ready_.height = h;
    ready_.samples = samples;
    ready_.generation = generation;
    ready_.ready = Clock::now();
    ready_fresh_ = true;
    status_.samples = samples;
  }
  wake_();
}

void RenderWorker::save_all(const std::vector<std::string>& paths) {
  for (const std::string& path : paths) {
    if (clpt_renderer_save(renderer_, path.c_str(), &applied_.image) == CLPT_OK) {
      std::lock_guard<std::mutex> lk(mutex_);
      status_.notice = "saved " + path;
      status_.error.clear();
    } else {
      set_error("cannot save: " + std::string(clpt_renderer_last_error(renderer_)));
    }
  }
}

bool RenderWorker::can_render() const {
  return renderer_ && !render_failed_ && !applied_.paused &&
         (applied_.spp_limit == 0 || film_samples_ < applied_.spp_limit);
}

void RenderWorker::run() {
  for (;;) {
    RenderState want;
    uint64_t generation = 0;
    bool reset = false;
    std::vector<std::string> loads, saves, env_maps;
    int64_t device = -1;
    {
      std::unique_lock<std::mutex> lk(mutex_);
      // Sleeps (no spinning) while paused, at the sample limit or failed, until the UI posts.
      cv_.wait(lk, [&] {
        return stop_ || reset_ || !loads_.empty() || !saves_.empty() || !env_maps_.empty() ||
               device_request_ >= 0 || any_differs(seen_, wanted_) || can_render();
      });
      if (stop_) {
        saves.swap(saves_);  // a save asked for just before closing still happens
        lk.unlock();
        save_all(saves);
        return;
      }
      want = wanted_;
      seen_ = want;
      generation = generation_;
      reset = reset_;
      reset_ = false;
      loads.swap(loads_);
      saves.swap(saves_);
      env_maps.swap(env_maps_);
      device = device_request_;
      device_request_ = -1;
      loading_ = !loads.empty() || !env_maps.empty() || device >= 0;
      status_.idle = false;
    }

    // ---- Commands, then the state ----
    for (const std::string& path : loads) load_scene(path);
    for (const std::string& path : env_maps) load_environment(path);
    if (device >= 0) switch_to(static_cast<uint32_t>(device));
    const bool recreate = want.flags != applied_.flags;
    if (recreate) change_flags(want.flags);
    if (loading_) {
      std::lock_guard<std::mutex> lk(mutex_);
      loading_ = false;
    }
    const bool film_change = film_differs(applied_, want) || reset;
    const bool image_change = !same_image(applied_.image, want.image);
    apply(want, false);
    if (reset) clpt_renderer_reset(renderer_);
    const bool commands = !loads.empty() || !env_maps.empty() || device >= 0 || recreate;
    if (film_change || commands) {
      render_failed_ = false;
      batch_ = 1;  // the first image after a change comes after one sample
    }
    const bool new_generation = generation != applied_generation_;
    applied_generation_ = generation;
    save_all(saves);
    clpt_renderer_sample_count(renderer_, &film_samples_);

    // ---- A batch ----
    if (can_render()) {
      uint32_t n = batch_;
      if (applied_.spp_limit) n = std::min(n, applied_.spp_limit - film_samples_);
      const Clock::time_point t0 = Clock::now();
      in_batch_.store(true);
      clpt_status st = clpt_renderer_render(renderer_, n);
      in_batch_.store(false);
      clpt_renderer_sample_count(renderer_, &film_samples_);
      if (st == CLPT_ERROR_CANCELLED) continue;  // a newer state (or stop) is waiting
      if (st != CLPT_OK) {
        set_error(std::string("render: ") + clpt_renderer_last_error(renderer_));
        render_failed_ = true;
        continue;
      }
      const double render_s = std::chrono::duration<double>(Clock::now() - t0).count();
      publish(generation);
      const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
      if (trace_)
        std::fprintf(stderr, "batch samples=%u generation=%llu render_ms=%.1f with_readback_ms=%.1f\n", n,
                     static_cast<unsigned long long>(generation), render_s * 1e3, dt * 1e3);
      {
        std::lock_guard<std::mutex> lk(mutex_);
        const double rate = n / std::max(dt, 1e-6);
        status_.samples_per_second = status_.samples_per_second > 0 && !new_generation
                                         ? 0.7 * status_.samples_per_second + 0.3 * rate
                                         : rate;
        status_.batch_samples = n;
        status_.batch_seconds = dt;
      }
      // The batch (render + read-back) aims at kTargetBatchSeconds, but at least half of it
      // renders: on a fast GPU with a large film the read-back (film sums to the host, tonemap)
      // costs more than a sample (H100, 1920x1080: ~60 ms against ~7 ms), and one-sample batches
      // would leave the device idle most of the time.
      const double readback_s = std::max(dt - render_s, 0.0);
      const double render_budget = std::max(kTargetBatchSeconds, 2.0 * readback_s) - readback_s;
      const double want_n = render_s > 0 ? n * render_budget / render_s : 2.0 * n;
      batch_ = static_cast<uint32_t>(std::clamp(want_n, 1.0, std::min(2.0 * n, double(kMaxBatch))));
    } else if (film_change || image_change || new_generation || commands) {
      publish(generation);  // paused or at the limit: show the change (e.g. a new exposure)
    }
    if (!can_render()) {
      std::lock_guard<std::mutex> lk(mutex_);
      status_.idle = true;
      status_.samples_per_second = 0.0;
    }
  }
}

}  // namespace clpt_view
