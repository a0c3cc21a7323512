// host/render — one scene on one device: upload, kernel specialisation, progressive sample launches
// into a film of sums, read-back.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "device/device.h"
#include "scene/environment.h"
#include "scene/pack.h"
#include "scene/scene.h"

namespace clpt {

// The binary BVH's traversal (env CLPT_TRAV_STACK = slot | tnear | whilewhile overrides Auto): a
// stack of node slots (the box is re-tested at a pop), of (child, count, entry t)
// (CLPT_TRAV_STACK_TNEAR), or Aila & Laine's while-while loop with such a stack
// (CLPT_TRAV_WHILE_WHILE); kernels/intersect.cl. Ignored with the wide BVH.
enum class TravStack { Auto, Slot, TNear, WhileWhile };

struct RendererConfig {
  uint32_t width = 512, height = 512;
  uint32_t max_depth = 16;
  uint32_t seed = 0;
  glm::vec3 background{0.0f};
  uint32_t samples_per_launch = 0;  // 0: adaptive (launches of ~tens of ms)
  double target_launch_seconds = 0.0;  // adaptive launches aim at this; 0: 0.03 s on GPUs, 0.25 s on CPUs
  uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION;  // CLPT_RENDER_* (kernels/shared/layout.h)
  std::string cache_dir;            // "" = no program cache
  bool kernel_werror = false;
  TravStack trav_stack = TravStack::Auto;
  // The render kernel's work-group shape (pixels × rows); {0, 0}: env CLPT_PT_WORKGROUP=WxH (or
  // =driver, the driver's choice) if set, else 8×8 on GPUs and 64×1 on CPUs (renderer.cpp).
  uint32_t work_group[2] = {0, 0};
  // The wavefront path tracer (kernels/wavefront.cl: one kernel per stage, queues between them)
  // instead of the single kernel of kernels/integrator.cl; -1: env CLPT_PT_WAVEFRONT=1|0, else on
  // GPUs and off on CPUs.
  int wavefront = -1;
};

struct RendererStats {
  double kernel_build_seconds = 0.0;
  bool kernel_from_cache = false;
  double upload_seconds = 0.0;
  double render_seconds = 0.0;
  uint64_t bytes_bvh = 0, bytes_geometry = 0, bytes_shading = 0, bytes_film = 0;
  uint64_t bytes_textures = 0;  // texels (all mip levels) and texture descriptors; not in shading
  std::string build_options;
  uint64_t launches = 0;  // kernel launches of render() so far
  // The longest launch after the renderer's first pass (which also pays for the driver's first
  // launch): a band of a pass; with the wavefront, a band's whole sequence of stage kernels, so an
  // upper bound on any one kernel's run time (what a display GPU's watchdog limits).
  double max_launch_seconds = 0.0;
  // Samples whose radiance came out NaN or Inf, dropped (as black) by the kernel, since the film
  // was last cleared. Zero in every test: tests/unit/test_render.cpp and the stress suite assert it.
  uint64_t nonfinite_samples = 0;
};

// The functions marked virtual are those MultiRenderer (host/render/multi_renderer.h) overrides to
// deal samples to several devices: it is a Renderer whose own (base) part is its first device, so
// every client of a Renderer (the C API, AovPass) drives several devices unchanged.
class Renderer {
 public:
  Renderer(const DeviceEntry& device, const KernelSources& sources, const Scene& scene,
           const PackedScene& packed, const RendererConfig& config);
  virtual ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders `samples` more samples per pixel, sample indices next_sample() … + samples − 1.
  // Returns false if `cancel` became true (the film then holds the whole passes that finished).
  // Throws CLPT_ERROR_INVALID_ARGUMENT when the indices would reach 2^32 − 1.
  virtual bool render(uint32_t samples, const std::atomic<bool>& cancel);
  // Sample indices [begin, begin + count): set_next_sample(begin), then render(count).
  bool render_range(uint32_t begin, uint32_t count, const std::atomic<bool>& cancel);
  // Clears the film; the next sample index goes back to 0.
  virtual void reset();

  // Samples per pixel in the film (what render() added since the film was cleared).
  virtual uint32_t sample_count() const { return samples_; }
  // The sample index the next render() starts at: 0 after a clear, then advanced by render().
  // Setting it does not touch the film, so ranges rendered one after another add up (partial
  // renders of one image: clpt render --samples-from).
  virtual uint32_t next_sample() const { return next_sample_; }
  virtual void set_next_sample(uint32_t index) { next_sample_ = index; }
  // The sample indices the film holds: ranges [first, second) in the order rendered (a range
  // continued by the next render() is extended).
  virtual std::vector<std::pair<uint32_t, uint32_t>> film_ranges() const { return ranges_; }
  // Samples per pixel of the next launch (fixed by config.samples_per_launch, else adaptive).
  uint32_t launch_samples() const { return spp_per_launch_; }
  uint32_t width() const { return config_.width; }
  uint32_t config_flags() const { return config_.flags; }  // CLPT_RENDER_* it was created with
  uint32_t height() const { return config_.height; }
  const RendererConfig& config() const { return config_; }
  const DeviceEntry& device() const { return queue_->device(); }
  virtual const RendererStats& stats() const { return stats_; }
  // A hash of everything but the sample range that decides the image (the launch parameters:
  // camera, size, seed, depth, flags, lights, background; the environment map's texels and the
  // kernel's feature bits): equal hashes, equal images. For checking partial renders before they
  // are merged.
  uint64_t settings_hash() const;

  // The raw film: sums (4 floats a pixel) and counts; either may be null.
  virtual void read_film(float* sums, uint32_t* counts) const;

  // The options the render kernel is built with (features, stack size, …). wide: the compressed
  // 8-wide BVH (-DCLPT_BVH_WIDE), bvh_depth then being its depth.
  // stack: the binary traversal's (TNear: CLPT_TRAV_STACK_TNEAR, WhileWhile: CLPT_TRAV_WHILE_WHILE).
  static std::string build_options(uint32_t features, uint32_t bvh_depth, bool werror, bool wide = false,
                                   TravStack stack = TravStack::Slot);
  // The traversal this renderer's kernel uses (Auto resolved for its device; Slot with the wide BVH).
  TravStack trav_stack() const { return stack_; }

 private:
  friend class AovPass;  // host/render/aov.h: first-hit AOVs from the renderer's scene buffers
  void launch(uint32_t sample_begin, uint32_t sample_count, uint32_t row_begin, uint32_t rows);
  void build_kernel(uint32_t features);  // (re)builds kernel_ (or wf_kernels_) for these features
  void resolve_kernel_variant(bool gpu);  // stack_, work_group_, wavefront_ from config and env
  // launch() for the wavefront kernels: the paths of the band in chunks of at most wf_capacity_.
  void launch_wavefront(uint32_t rows);

  RendererConfig config_;
  std::unique_ptr<DeviceQueue> queue_;
  cl_kernel kernel_ = nullptr;
  RenderParams params_{};
  DeviceBuffer params_buf_, nodes_, tris_, shade_, normals_, tangents_, uv_[2], colors_, materials_;
  DeviceBuffer textures_, texture_levels_, texels_, emitters_;
  DeviceBuffer punctual_, env_texels_, env_cdf_;  // lights (issue #5); env_* placeholders without a map
  const KernelSources* sources_ = nullptr;       // the context's, which outlives the renderer
  uint32_t features_ = 0;                        // the kernel's CLPT_FEATURE_* bits
  uint32_t bvh_depth_ = 0;  // of the BVH the kernel traverses
  bool wide_bvh_ = false;   // traverses PackedScene::wide_nodes (CLPT_BVH_WIDE): use_wide_bvh
  TravStack stack_ = TravStack::Slot;  // resolved: never Auto
  size_t work_group_[2] = {0, 0};     // {0, 0}: the driver's choice
  bool work_group_default_ = false;   // work_group_ is the device default, not configured
  std::string work_group_source_;     // where a configured shape came from (for errors)
  bool wavefront_ = false;
  bool nee_loop_ = false;  // -DCLPT_NEE_LOOP (env CLPT_PT_NEE_LOOP=1)
  // The wavefront kernels (generate, extend, shade, shadow, accumulate, finish) and their buffers: path
  // states, shadow rays, two path queues, the shadow queue, the queue counts. Allocated at the first
  // wavefront launch for wf_capacity_ paths.
  cl_kernel wf_kernels_[6] = {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  size_t wf_group_[6] = {64, 64, 64, 64, 64, 64};  // each kernel's work-group size (build_kernel)
  bool wf_split_build_ = false;  // CLPT_PT_WAVEFRONT_BUILD=split: one program per wavefront kernel
  size_t wf_group_size_ = 0;                       // CLPT_PT_WAVEFRONT_GROUP; 0: 64 or the kernel's limit
  DeviceBuffer wf_paths_, wf_shadows_, wf_queue_[2], wf_shadow_queue_, wf_counts_;
  size_t wf_capacity_ = 0;        // allocated paths
  size_t wf_capacity_limit_ = 0;  // paths per chunk at most (resolve_kernel_variant)
  long long wf_tail_ = -1;        // CLPT_PT_WAVEFRONT_TAIL; -1: 1/16 of a chunk
  uint32_t wf_tile_ = 0;          // CLPT_PT_WAVEFRONT_TILE; 0: pixels row by row
  DeviceBuffer film_sum_, film_count_;
  DeviceBuffer nonfinite_;  // one uint: samples the kernel dropped as non-finite since the last reset
  uint32_t samples_ = 0;
  uint32_t next_sample_ = 0;
  std::vector<std::pair<uint32_t, uint32_t>> ranges_;  // film_ranges()
  uint32_t spp_per_launch_ = 1;
  // Rows per launch when one sample of the whole image takes longer than the target launch time
  // (a large film on a slow device, a display GPU's watchdog): a pass is then several launches of
  // row bands. 0: the whole image in one launch.
  uint32_t rows_per_launch_ = 0;
  RendererStats stats_;

  // ---- Interactive changes (clpt view, issue 8) ----
  // Each changes launch parameters (or reallocates the film) and clears the film; none rebuilds
  // the kernel. Arguments are validated by the caller (host/api), except the film size.
 public:
  virtual void set_camera(const SceneCamera& camera);
  virtual void set_max_depth(uint32_t max_depth);
  virtual void set_background(const glm::vec3& radiance);
  virtual void set_sun(const glm::vec3& direction, const glm::vec3& irradiance);  // kernel must have the sun
  // Angular radius of the sun in radians, [0, π/2): 0 is the delta sun.
  virtual void set_sun_angular_radius(double radians);
  // The environment map (null: none, escaped rays see `background`). Uploads the map; rebuilds
  // the kernel when its presence changes (CLPT_FEATURE_ENVIRONMENT). On failure nothing changes.
  virtual void set_environment(const Environment* env);
  bool has_environment() const { return params_.env_width > 0; }
  // Strength (radiance multiplier), rotation about +Y (radians, light_env.cl gives the sense) and
  // CLPT_ENV_SAMPLING_*: launch parameters.
  virtual void set_environment_params(float strength, double rotation_radians, uint32_t sampling);
  float environment_strength() const { return params_.env_strength; }
  double environment_rotation() const { return env_rotation_; }
  uint32_t environment_sampling() const { return params_.env_sampling; }
  const std::string& environment_name() const { return env_name_; }
  const std::vector<std::string>& environment_warnings() const { return env_warnings_; }
  double sun_angular_radius() const { return sun_radius_; }

 private:
  double env_rotation_ = 0.0;  // radians
  double sun_radius_ = 0.0;    // radians
  std::string env_name_;
  std::vector<std::string> env_warnings_;
  uint64_t env_hash_ = 0;  // of the map's texels (settings_hash); 0 without a map

 public:
  // New film of width × height (1…32768 a side). On failure (e.g. out of device memory) the old
  // film, its size and its samples are kept.
  virtual void resize(uint32_t width, uint32_t height);
};

// The device camera for a scene camera and film size.
Camera make_camera(const SceneCamera& camera, uint32_t width, uint32_t height);

}  // namespace clpt
