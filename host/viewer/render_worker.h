// host/viewer — the render worker: a thread that owns the context, the scene and the renderer
// (the C API allows one thread per renderer and context), renders short batches, and hands
// tonemapped RGBA8 images to the UI thread. The UI posts the state it wants rendered; the worker
// applies what changed between batches (C API setters, which never rebuild the kernel).
#pragma once
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "clpt/clpt.h"

namespace clpt_view {

using Clock = std::chrono::steady_clock;

// Everything the UI wants rendered. Fields marked (film) reset the accumulation when they change.
struct RenderState {
  uint64_t scene_serial = 0;        // the scene the camera and sun refer to
  clpt_camera camera{};             // (film)
  uint32_t width = 0, height = 0;   // (film) film size
  uint32_t max_depth = 16;          // (film)
  float background[3] = {0, 0, 0};  // (film)
  bool has_sun = false;
  clpt_sun sun{};                   // (film) only when has_sun
  float sun_angle_deg = 0.0f;       // (film) the sun's angular diameter (scenes with a sun)
  clpt_environment env{1.0f, 0.0f, 0};  // (film) HDRI strength, rotation, sampling
  uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION;  // (film) CLPT_RENDER_*: the C API takes them
                                    // at renderer creation only, so a change recreates the renderer
  clpt_image_settings image{};      // read side: re-reads the film, no reset
  bool paused = false;
  uint32_t spp_limit = 0;           // 0 = no limit
};

// A loaded scene as the UI sees it.
struct SceneDesc {
  uint64_t serial = 0;
  std::string name;                 // file name or "Cornell box (built in)"
  std::vector<clpt_camera> cameras;
  bool has_sun = false;
  clpt_sun sun{};
  float bounds_min[3] = {0, 0, 0}, bounds_max[3] = {0, 0, 0};
  uint64_t triangles = 0;
};

// One tonemapped image of the film.
struct Frame {
  std::vector<uint8_t> rgba;        // width × height × 4, row 0 at the top
  uint32_t width = 0, height = 0;
  uint32_t samples = 0;
  uint64_t generation = 0;          // the RenderState generation it shows
  Clock::time_point ready;          // when the worker published it
};

// What the worker reports besides images.
struct WorkerStatus {
  std::string device;               // name of the device rendering now
  uint32_t device_index = 0;
  std::string busy;                 // "loading …", "building the kernel for …" or ""
  std::string error;                // the last failure ("" after a success), e.g. a bad drop
  std::string notice;               // the last success message ("saved …")
  double samples_per_second = 0.0;  // per pixel, smoothed over recent batches
  uint32_t samples = 0;             // in the film now
  uint32_t batch_samples = 0;       // samples of the last batch
  double batch_seconds = 0.0;       // wall time of the last batch (render + read-back)
  uint32_t renderers_created = 0;   // each one builds (or loads from the cache) a kernel
  double kernel_build_seconds = 0;  // of the renderer in use
  bool kernel_from_cache = false;
  uint32_t kernel_builds = 0;       // kernels obtained (compiled or from the cache) since start:
                                    // one per renderer, plus one when an HDRI is first added/removed
  std::string hdri;                 // the environment map in use ("" none)
  std::string hdri_warnings;        // of that map ('\n'-separated)
  bool idle = false;                // paused, at the sample limit, or nothing to render
};

class RenderWorker {
 public:
  // Takes ownership of ctx, scene and renderer (created by the caller on this thread before; the
  // worker's thread uses them from now on). `settings` are those the renderer was created with
  // (reused for device switches and scene loads). `wake` is called (from the worker thread) after
  // each published frame or status change: glfwPostEmptyEvent, which is thread-safe.
  // `hdri` is the environment map already set on the renderer ("" none).
  RenderWorker(clpt_context ctx, clpt_scene scene, clpt_renderer renderer, uint32_t device_index,
               const clpt_renderer_settings& settings, const RenderState& state,
               const SceneDesc& desc, const std::string& hdri, std::function<void()> wake);
  ~RenderWorker();  // stop(), then releases the renderer, the scene and the context
  // Cancels the batch in flight (it ends after its current launch) and joins the thread. Returns
  // whether a batch was in flight. Idempotent.
  bool stop();
  RenderWorker(const RenderWorker&) = delete;
  RenderWorker& operator=(const RenderWorker&) = delete;

  // Posts the state to render. Returns its generation: a new one when a (film) field changed.
  // A change cancels the batch in flight (after its current launch) so it shows sooner.
  uint64_t post(const RenderState& state);
  uint64_t reset();                           // clears the film; returns the new generation
  void load(const std::string& path);         // load a scene; on failure the old one stays
  void switch_device(uint32_t device_index);  // same scene and state on another device
  void save(const std::string& path);         // .png / .exr / .pfm of the film as it is
  // Loads an environment map (.hdr / .exr; "" removes it). On failure the previous environment
  // stays and the error shows. Returns the new generation (the film restarts).
  uint64_t set_environment_map(const std::string& path);

  // Whether a scene load, HDRI load or device switch is queued or under way, or a loaded scene not
  // yet taken.
  bool busy();
  // Moves the newest frame into *frame if there is one the UI has not taken; returns whether.
  bool take_frame(Frame* frame);
  WorkerStatus status();
  // The errors reported since the last call, oldest first (for --log; status() has the last one).
  std::vector<std::string> take_errors();
  // The newest scene description if its serial is newer than `serial`.
  bool take_scene(uint64_t serial, SceneDesc* desc);

  // The description of a scene and the renderer made for it (cameras, sun, bounds).
  static SceneDesc describe(clpt_scene scene, clpt_renderer renderer, const std::string& name,
                            uint64_t serial);

 private:
  void run();
  void apply(const RenderState& want, bool force);
  void load_scene(const std::string& path);
  bool switch_to(uint32_t device_index);
  void load_environment(const std::string& path);
  void change_flags(uint32_t flags);
  bool replace_renderer(clpt_scene scene, uint32_t device_index, std::string* error, std::string* warning);
  void note_kernel(clpt_renderer r);  // counts a kernel build if r's program is a new one
  void publish(uint64_t generation);
  void save_all(const std::vector<std::string>& paths);
  bool can_render() const;
  void set_error(const std::string& e);
  void set_busy(const std::string& what);

  // ---- Owned by the worker thread ----
  clpt_context ctx_;
  clpt_scene scene_;
  clpt_renderer renderer_;  // also read by post()/~ under active_mutex_ for cancel
  clpt_renderer_settings settings_;
  RenderState applied_;              // what the renderer has
  RenderState seen_;                 // the last posted state the worker acted on
  uint64_t applied_generation_ = 0;
  uint32_t film_samples_ = 0;
  uint32_t batch_ = 1;               // samples in the next batch (adapted to kTargetBatchSeconds)
  bool render_failed_ = false;       // a launch failed: wait for a change instead of retrying
  std::string hdri_;                 // the environment map set on renderer_ ("" none)
  std::string kernel_options_;       // the program of renderer_ as note_kernel() last saw it
  double kernel_seconds_ = -1.0;
  bool trace_ = false;               // $CLPT_VIEW_TRACE: one line per batch on stderr
  std::atomic<bool> in_batch_{false};
  std::vector<uint8_t> back_;

  // ---- Shared, under mutex_ ----
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  RenderState wanted_;
  uint64_t generation_ = 0;
  bool reset_ = false;
  std::vector<std::string> loads_, saves_, env_maps_;
  int64_t device_request_ = -1;
  bool loading_ = false;             // a load or device switch is under way
  uint64_t taken_serial_ = 0;        // the newest scene the UI has taken
  Frame ready_;
  bool ready_fresh_ = false;
  WorkerStatus status_;
  std::vector<std::string> errors_;  // since the last take_errors(), at most a few dozen
  SceneDesc desc_;

  std::mutex active_mutex_;  // guards renderer_ against release while post() cancels it
  std::function<void()> wake_;
  std::thread thread_;
};

}  // namespace clpt_view
