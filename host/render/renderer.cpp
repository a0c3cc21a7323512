#include "render/renderer.h"

#include <algorithm>
#include <cerrno>
#include <climits>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <initializer_list>
#include <thread>

namespace clpt {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

clpt_float4 f4(const glm::vec3& v, float w = 0.0f) { return clpt_float4{v.x, v.y, v.z, w}; }

template <typename T>
DeviceBuffer upload(cl_context ctx, const std::vector<T>& data, const char* what) {
  return DeviceBuffer(ctx, CL_MEM_READ_ONLY | (data.empty() ? 0 : CL_MEM_COPY_HOST_PTR),
                      data.size() * sizeof(T), data.empty() ? nullptr : data.data(), what);
}

// Launches are kept short: GPUs have display watchdogs and the viewer needs frequent results.
constexpr double kTargetLaunchSecondsGpu = 0.03;
constexpr double kTargetLaunchSecondsCpu = 0.25;
constexpr size_t kCpuWorkGroupWidth = 64;
// The GPU defaults (Auto traversal, unset work-group), from the H100 measurements in
// tests/bench/RESULTS.md (clpt_bench --only stack, seventh session): the while-while traversal in
// 8x8 work-groups renders 1.63x the t-near stack in the driver's work-groups.
constexpr TravStack kGpuTravStack = TravStack::WhileWhile;
constexpr uint32_t kGpuWorkGroup[2] = {8, 8};
// Paths in flight per chunk (192 bytes of state and 4 × 48 bytes of shadow rays each, structure of
// arrays): an eighth of the device's memory, between 2^16 and 2^22 paths (1.5 GiB); bigger waves
// spread the per-bounce launches and the host's read of the queue counts over more paths.
// CLPT_PT_WAVEFRONT_PATHS overrides it (tests use small chunks).
constexpr size_t kWavefrontPathsMin = size_t(1) << 16, kWavefrontPathsMax = size_t(1) << 22;
constexpr size_t kWavefrontPathBytes = 192;
constexpr size_t kWavefrontShadowBytes = 48;
constexpr size_t kWavefrontGroup = 64;  // the wavefront kernels' work-group size (CLPT_PT_WAVEFRONT_GROUP)

// An environment variable's value if it is one of `choices` (else an error; unset: nullptr).
const char* env_choice(const char* name, std::initializer_list<const char*> choices) {
  const char* v = std::getenv(name);
  if (!v || !*v) return nullptr;
  std::string expected;
  for (const char* c : choices) {
    if (std::strcmp(v, c) == 0) return c;
    expected += (expected.empty() ? "" : " | ") + std::string(c);
  }
  fail(CLPT_ERROR_INVALID_ARGUMENT, std::string(name) + "=" + v + ": expected " + expected);
}

// An integer environment variable in [lo, hi], or `fallback` when unset; any other value is an
// error naming the variable and `expected`.
long long env_integer(const char* name, long long lo, long long hi, long long fallback, const char* expected) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v, &end, 10);
  if (!end || *end || errno != 0 || x < lo || x > hi)
    fail(CLPT_ERROR_INVALID_ARGUMENT, std::string(name) + "=" + v + ": expected " + expected);
  return x;
}

// FNV-1a, 64 bit: a stable hash of bytes (settings_hash; the same on every host).
uint64_t fnv1a(const void* data, size_t size, uint64_t h = 14695981039346656037ull) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

}  // namespace

Camera make_camera(const SceneCamera& c, uint32_t width, uint32_t height) {
  Camera cam{};
  glm::vec3 forward = glm::normalize(c.forward);
  glm::vec3 right = glm::normalize(glm::cross(forward, c.up));
  glm::vec3 up = glm::cross(right, forward);
  // Thin lens in the spare w components (layout.h): position.w = lens radius, forward.w = focus distance.
  const bool lens = c.projection == Projection::Perspective && c.lens_radius > 0.0f && c.focus_distance > 0.0f;
  cam.position = f4(c.position, lens ? c.lens_radius : 0.0f);
  cam.forward = f4(forward, lens ? c.focus_distance : 0.0f);
  cam.right = f4(right);
  cam.up = f4(up);
  cam.aspect = static_cast<float>(width) / static_cast<float>(height);
  if (c.projection == Projection::Orthographic) {
    cam.projection = CLPT_CAMERA_ORTHOGRAPHIC;
    cam.tan_half_fov_y = c.ymag;
  } else {
    cam.projection = CLPT_CAMERA_PERSPECTIVE;
    cam.tan_half_fov_y = std::tan(0.5f * c.yfov);
  }
  return cam;
}

std::string Renderer::build_options(uint32_t feature_bits, uint32_t bvh_depth, bool werror, bool wide,
                                    TravStack stack) {
  // The traversal stack holds at most one entry per inner level below the root (bvh.h, wide_bvh.h).
  std::string opts = "-cl-std=CL1.2 -DCLPT_BVH_STACK_SIZE=" + std::to_string(bvh_depth + 1);
  if (wide) opts += " -DCLPT_BVH_WIDE";
  else if (stack == TravStack::TNear) opts += " -DCLPT_TRAV_STACK_TNEAR";
  else if (stack == TravStack::WhileWhile) opts += " -DCLPT_TRAV_WHILE_WHILE";
  std::string features = feature_defines(feature_bits);
  if (!features.empty()) opts += " " + features;
  if (werror) opts += " -Werror";
  return opts;
}

Renderer::Renderer(const DeviceEntry& device, const KernelSources& sources, const Scene& scene,
                   const PackedScene& packed, const RendererConfig& config)
    : config_(config) {
  if (config.width == 0 || config.height == 0 || config.width > 32768 || config.height > 32768) {
    fail(CLPT_ERROR_INVALID_ARGUMENT, "film size " + std::to_string(config.width) + "x" +
                                          std::to_string(config.height) +
                                          " is outside 1…32768 pixels per side");
  }
  queue_ = std::make_unique<DeviceQueue>(device);
  cl_context ctx = queue_->context();
  sources_ = &sources;
  const bool gpu = device.info.type == CLPT_DEVICE_GPU;
  wide_bvh_ = use_wide_bvh(packed, gpu);
  bvh_depth_ = wide_bvh_ ? packed.wide_depth : packed.bvh_depth;
  resolve_kernel_variant(gpu);

  // ---- Program ----
  // CLPT_RENDER_SUN: sun code for a scene without a directional light (the sun starts dark).
  build_kernel(packed.features | ((config.flags & CLPT_RENDER_SUN) ? CLPT_FEATURE_SUN : 0u));

  // ---- Scene upload ----
  auto t0 = Clock::now();
  nodes_ = wide_bvh_ ? upload(ctx, packed.wide_nodes, "wide BVH nodes") : upload(ctx, packed.nodes, "BVH nodes");
  tris_ = upload(ctx, packed.triangles, "triangle positions");
  shade_ = upload(ctx, packed.shading, "triangle shading data");
  normals_ = upload(ctx, packed.normals, "vertex normals");
  tangents_ = upload(ctx, packed.tangents, "vertex tangents");
  uv_[0] = upload(ctx, packed.texcoords[0], "texture coordinates (TEXCOORD_0)");
  uv_[1] = upload(ctx, packed.texcoords[1], "texture coordinates (TEXCOORD_1)");
  colors_ = upload(ctx, packed.colors, "vertex colours");
  materials_ = upload(ctx, packed.materials, "materials");
  textures_ = upload(ctx, packed.textures, "textures");
  texture_levels_ = upload(ctx, packed.texture_levels, "texture mip levels");
  texels_ = upload(ctx, packed.texels, "texels");
  emitters_ = upload(ctx, packed.emitters, "emissive triangles");
  punctual_ = upload(ctx, packed.punctual_lights, "punctual lights");
  env_texels_ = upload(ctx, std::vector<clpt_float4>(), "environment map");
  env_cdf_ = upload(ctx, std::vector<float>(), "environment map distribution");
  size_t pixels = static_cast<size_t>(config.width) * config.height;
  film_sum_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, pixels * sizeof(clpt_float4), nullptr, "film sums");
  film_count_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, pixels * sizeof(uint32_t), nullptr, "film counts");
  nonfinite_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, sizeof(uint32_t), nullptr, "non-finite sample counter");
  params_buf_ = DeviceBuffer(ctx, CL_MEM_READ_ONLY, sizeof(RenderParams), nullptr, "render parameters");
  reset();  // clears the film; also forces the lazy allocations now, so OOM shows up here
  check_cl(clFinish(queue_->queue()), "clFinish", "uploading the scene");
  stats_.upload_seconds = seconds_since(t0);
  stats_.bytes_bvh = nodes_.bytes();
  stats_.bytes_geometry = tris_.bytes();
  stats_.bytes_shading = shade_.bytes() + normals_.bytes() + tangents_.bytes() + uv_[0].bytes() +
                         uv_[1].bytes() + colors_.bytes() + materials_.bytes() + emitters_.bytes() +
                         punctual_.bytes();
  stats_.bytes_textures = textures_.bytes() + texture_levels_.bytes() + texels_.bytes();
  stats_.bytes_film = film_sum_.bytes() + film_count_.bytes();

  // ---- Parameters that stay for the renderer's life ----
  params_.camera = make_camera(scene.camera, config.width, config.height);
  params_.sun_direction = f4(scene.sun.direction);
  params_.sun_radiance = f4((packed.features & CLPT_FEATURE_SUN) ? scene.sun.irradiance : glm::vec3(0.0f));
  params_.background = f4(config.background);
  params_.width = config.width;
  params_.height = config.height;
  params_.seed = config.seed;
  params_.max_depth = config.max_depth;
  params_.flags = config.flags;
  params_.triangle_count = static_cast<uint32_t>(packed.triangles.size());
  params_.emissive_count = static_cast<uint32_t>(packed.emitters.size());
  params_.emissive_total_power = packed.emissive_total_power;
  params_.punctual_count = static_cast<uint32_t>(packed.punctual_lights.size());
  params_.env_cos_rotation = 1.0f;
  params_.env_sin_rotation = 0.0f;
  params_.env_strength = 1.0f;
  params_.env_sampling = CLPT_ENV_SAMPLING_IMPORTANCE;
  spp_per_launch_ = config.samples_per_launch ? config.samples_per_launch : 1;
}

void Renderer::resolve_kernel_variant(bool gpu) {
  // Auto: what the benchmarks measured faster on each kind of device (tests/bench/RESULTS.md).
  TravStack stack = config_.trav_stack;
  if (stack == TravStack::Auto) {
    const char* v = env_choice("CLPT_TRAV_STACK", {"slot", "tnear", "whilewhile"});
    stack = !v ? (gpu ? kGpuTravStack : TravStack::Slot)
               : std::strcmp(v, "tnear") == 0     ? TravStack::TNear
               : std::strcmp(v, "whilewhile") == 0 ? TravStack::WhileWhile
                                                   : TravStack::Slot;
  }
  stack_ = wide_bvh_ ? TravStack::Slot : stack;
  uint32_t wg[2] = {config_.work_group[0], config_.work_group[1]};
  std::string source = "render work-group " + std::to_string(wg[0]) + "x" + std::to_string(wg[1]);
  bool driver = false;
  if (wg[0] == 0 && wg[1] == 0) {
    if (const char* v = std::getenv("CLPT_PT_WORKGROUP"); v && *v) {
      unsigned w = 0, h = 0;
      char tail = 0;
      if (std::strcmp(v, "driver") == 0) driver = true;
      else if (std::sscanf(v, "%ux%u%c", &w, &h, &tail) == 2) wg[0] = w, wg[1] = h;
      else wg[0] = wg[1] = ~0u;  // rejected below
      source = std::string("CLPT_PT_WORKGROUP=") + v;
    }
  }
  const bool unset = wg[0] == 0 && wg[1] == 0;
  if (!unset && (wg[0] == 0 || wg[1] == 0 || uint64_t(wg[0]) * wg[1] > 1024))
    fail(CLPT_ERROR_INVALID_ARGUMENT,
         source + ": expected WxH with W, H ≥ 1 and W·H ≤ 1024, or driver");
  // Unset: 8×8 on GPUs; on CPUs a fixed 64×1 (see launch). "driver": the driver's choice.
  if (unset && !driver) {
    wg[0] = gpu ? kGpuWorkGroup[0] : uint32_t(kCpuWorkGroupWidth);
    wg[1] = gpu ? kGpuWorkGroup[1] : 1;
  }
  work_group_default_ = unset && !driver;
  work_group_source_ = source;
  work_group_[0] = wg[0];
  work_group_[1] = wg[1];
  if (config_.wavefront >= 0) {
    wavefront_ = config_.wavefront != 0;
  } else {
    // Unset: the wavefront on GPUs (an H100 renders 1.36-1.78x the single kernel's samples/s with
    // it, tests/bench/RESULTS.md), the single kernel on CPUs (PoCL: 0.71-0.86x with the wavefront).
    const char* v = env_choice("CLPT_PT_WAVEFRONT", {"0", "1"});
    wavefront_ = v ? v[0] == '1' : gpu;
  }
  // CLPT_PT_NEE_LOOP=1: the single kernel's four lights in one rolled loop (-DCLPT_NEE_LOOP,
  // kernels/integrator.cl): one BSDF evaluation and one shadow traversal in the code, not four.
  const char* nee = env_choice("CLPT_PT_NEE_LOOP", {"0", "1"});
  nee_loop_ = nee && nee[0] == '1';
  if (!wavefront_) return;
  // The wavefront's paths in flight per chunk (CLPT_PT_WAVEFRONT_PATHS overrides the device's).
  const clpt_device_info& info = queue_->device().info;
  const uint64_t by_memory = info.global_memory_bytes / 8 / (kWavefrontPathBytes + 4 * kWavefrontShadowBytes);
  wf_capacity_limit_ = size_t(std::clamp<uint64_t>(by_memory, kWavefrontPathsMin, kWavefrontPathsMax));
  wf_capacity_limit_ = size_t(env_integer("CLPT_PT_WAVEFRONT_PATHS", 1, 1ll << 26, (long long)wf_capacity_limit_,
                                          "1…67108864"));
  // CLPT_PT_WAVEFRONT_BUILD=split: the six kernels built as six programs at once (build_kernel).
  const char* build = env_choice("CLPT_PT_WAVEFRONT_BUILD", {"one", "split"});
  wf_split_build_ = build && std::strcmp(build, "split") == 0;
  // CLPT_PT_WAVEFRONT_GROUP=N: the wavefront kernels' work-group size (0: 64 or the kernel's limit).
  wf_group_size_ = size_t(env_integer("CLPT_PT_WAVEFRONT_GROUP", 1, 1024, 0, "1…1024"));
  // CLPT_PT_WAVEFRONT_TILE=T: each chunk's pixels in tiles of T×T (wf_band_pixel), so that a
  // work-group's paths start from neighbouring pixels in both directions; unset or 0: row by row.
  wf_tile_ = uint32_t(env_integer("CLPT_PT_WAVEFRONT_TILE", 0, 64, 0, "0…64"));
  // The tail: once no more than this many paths are left, one launch finishes them (wf_finish).
  // CLPT_PT_WAVEFRONT_TAIL=N sets it (0: every bounce a stage of its own); -1: 1/16 of a chunk.
  wf_tail_ = env_integer("CLPT_PT_WAVEFRONT_TAIL", 0, LLONG_MAX, -1, "a path count ≥ 0");
}

void Renderer::build_kernel(uint32_t features) {
  const DeviceEntry& device = queue_->device();
  const std::string source = sources_->preprocess(wavefront_ ? "wavefront.cl" : "integrator.cl");
  const std::string options = build_options(features, bvh_depth_, config_.kernel_werror, wide_bvh_, stack_) +
                              (nee_loop_ ? " -DCLPT_NEE_LOOP" : "");
  // One program; or (CLPT_PT_WAVEFRONT_BUILD=split) each wavefront kernel a program of its own
  // (-DCLPT_WF_KERNEL=k), the six built at once on six threads, so that a driver that compiles one
  // program on one core takes about as long as the largest kernel. The kernels keep their programs
  // alive, so the programs are released once the kernels exist.
  static const char* const names[6] = {"wf_generate", "wf_extend", "wf_shade", "wf_shadow", "wf_accumulate", "wf_finish"};
  const int program_count = wavefront_ && wf_split_build_ ? 6 : 1;
  cl_program programs[6] = {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  ProgramBuildInfo infos[6];
  std::exception_ptr failures[6];
  auto build = [&](int k) {
    try {
      programs[k] = build_program(queue_->context(), device, source,
                                  program_count > 1 ? options + " -DCLPT_WF_KERNEL=" + std::to_string(k) : options,
                                  config_.cache_dir, *sources_, &infos[k]);
    } catch (...) {
      failures[k] = std::current_exception();
    }
  };
  const auto start = std::chrono::steady_clock::now();
  if (program_count == 1) {
    build(0);
  } else {
    std::vector<std::thread> threads;
    try {
      for (int k = 0; k < program_count; ++k) threads.emplace_back(build, k);
    } catch (...) {  // no thread could be started: the rest here, one after another
      for (int k = int(threads.size()); k < program_count; ++k) build(k);
    }
    for (std::thread& t : threads) t.join();
  }
  ProgramBuildInfo info = infos[0];
  info.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (int k = 1; k < program_count; ++k) info.from_cache = info.from_cache && infos[k].from_cache;
  cl_int err = CL_SUCCESS;
  cl_kernel kernel = nullptr;
  cl_kernel wf[6] = {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  std::exception_ptr failure;
  for (int k = 0; k < program_count && !failure; ++k) failure = failures[k];
  if (!failure) {
    // The wavefront program has no "render" kernel (wavefront.cl leaves it out: less to compile).
    if (!wavefront_) kernel = clCreateKernel(programs[0], "render", &err);
    for (int k = 0; wavefront_ && k < 6 && err == CL_SUCCESS; ++k)
      wf[k] = clCreateKernel(programs[program_count > 1 ? k : 0], names[k], &err);
  }
  for (cl_program p : programs)
    if (p) clReleaseProgram(p);
  // Each wavefront kernel's work-group size: CLPT_PT_WAVEFRONT_GROUP (resolve_kernel_variant), else
  // 64, or fewer where the kernel allows fewer work-items per group (many registers); a configured
  // size over that limit is an error. Any size works: the kernels reserve queue slots per group.
  size_t wf_group[6] = {0, 0, 0, 0, 0, 0};
  size_t wf_max_items = 0;
  const char* call = "clCreateKernel";
  const char* what = wavefront_ ? "creating the wavefront kernels" : "creating kernel 'render'";
  if (err == CL_SUCCESS) call = "clGetKernelWorkGroupInfo", what = "querying the wavefront kernels' work-group sizes";
  for (int k = 0; k < 6 && wf[k] && err == CL_SUCCESS; ++k) {
    err = clGetKernelWorkGroupInfo(wf[k], device.device, CL_KERNEL_WORK_GROUP_SIZE, sizeof(wf_max_items), &wf_max_items,
                                   nullptr);
    if (err == CL_SUCCESS && wf_group_size_ > wf_max_items) err = CL_INVALID_WORK_GROUP_SIZE;
    wf_group[k] = wf_group_size_ ? wf_group_size_ : std::min<size_t>(kWavefrontGroup, wf_max_items);
  }
  if (failure || err != CL_SUCCESS) {
    if (kernel) clReleaseKernel(kernel);
    for (cl_kernel w : wf)
      if (w) clReleaseKernel(w);
    if (failure) std::rethrow_exception(failure);
    if (err == CL_INVALID_WORK_GROUP_SIZE)
      fail(CLPT_ERROR_INVALID_ARGUMENT, "CLPT_PT_WAVEFRONT_GROUP=" + std::to_string(wf_group_size_) +
                                            ": a wavefront kernel allows at most " + std::to_string(wf_max_items) +
                                            " work-items per group on " + device.info.name);
    check_cl(err, call, what);
  }
  if (kernel_) clReleaseKernel(kernel_);
  for (cl_kernel& w : wf_kernels_)
    if (w) clReleaseKernel(w), w = nullptr;
  kernel_ = kernel;
  for (int k = 0; k < 6; ++k) wf_kernels_[k] = wf[k], wf_group_[k] = wf_group[k];
  // A kernel that needs many registers may allow fewer work-items per group than the shape asks:
  // the default shape then falls back to the driver's choice; a configured one is an error.
  if (kernel_ && work_group_[0] != 0) {
    size_t max_items = 0;
    check_cl(clGetKernelWorkGroupInfo(kernel_, device.device, CL_KERNEL_WORK_GROUP_SIZE, sizeof(max_items),
                                      &max_items, nullptr),
             "clGetKernelWorkGroupInfo", "querying the render kernel's work-group size");
    if (work_group_[0] * work_group_[1] > max_items) {
      if (!work_group_default_)
        fail(CLPT_ERROR_INVALID_ARGUMENT, work_group_source_ + ": the render kernel allows at most " +
                                              std::to_string(max_items) + " work-items per group on " +
                                              device.info.name);
      work_group_[0] = work_group_[1] = 0;
    }
  }
  features_ = features;
  stats_.build_options = options;
  stats_.kernel_build_seconds = info.seconds;
  stats_.kernel_from_cache = info.from_cache;
}

Renderer::~Renderer() {
  if (queue_) clFinish(queue_->queue());
  for (cl_kernel w : wf_kernels_)
    if (w) clReleaseKernel(w);
  if (kernel_) clReleaseKernel(kernel_);
}

void Renderer::reset() {
  float zero4[4] = {0, 0, 0, 0};
  uint32_t zero = 0;
  // clEnqueueFillBuffer is OpenCL 1.2: one call per buffer, no host staging.
  check_cl(clEnqueueFillBuffer(queue_->queue(), film_sum_.get(), zero4, sizeof(zero4), 0,
                               film_sum_.bytes(), 0, nullptr, nullptr),
           "clEnqueueFillBuffer", "clearing the film sums");
  check_cl(clEnqueueFillBuffer(queue_->queue(), film_count_.get(), &zero, sizeof(zero), 0,
                               film_count_.bytes(), 0, nullptr, nullptr),
           "clEnqueueFillBuffer", "clearing the film counts");
  check_cl(clEnqueueFillBuffer(queue_->queue(), nonfinite_.get(), &zero, sizeof(zero), 0, sizeof(zero), 0,
                               nullptr, nullptr),
           "clEnqueueFillBuffer", "clearing the non-finite sample counter");
  stats_.nonfinite_samples = 0;
  samples_ = 0;
  next_sample_ = 0;
  ranges_.clear();
}

void Renderer::launch(uint32_t sample_begin, uint32_t sample_count, uint32_t row_begin, uint32_t rows) {
  params_.sample_begin = sample_begin;
  params_.sample_count = sample_count;
  params_.row_begin = row_begin;
  params_.row_count = rows;
  cl_command_queue q = queue_->queue();
  // Blocking write: params_ is reused by the next launch.
  check_cl(clEnqueueWriteBuffer(q, params_buf_.get(), CL_TRUE, 0, sizeof(RenderParams), &params_, 0,
                                nullptr, nullptr),
           "clEnqueueWriteBuffer", "writing render parameters");
  if (wavefront_) {
    launch_wavefront(rows);
    return;
  }
  set_kernel_args(kernel_, "render", params_buf_.get(), nodes_.get(), tris_.get(), shade_.get(),
                  normals_.get(), tangents_.get(), uv_[0].get(), uv_[1].get(), colors_.get(),
                  materials_.get(), textures_.get(), texture_levels_.get(), texels_.get(),
                  emitters_.get(), punctual_.get(), env_texels_.get(), env_cdf_.get(),
                  film_sum_.get(), film_count_.get(), nonfinite_.get());
  // On a CPU a fixed work-group shape (the kernel skips the padding): PoCL compiles a kernel per
  // work-group size at its first launch, and letting it choose from the global size made every new
  // row-band height a compile of ~0.5 s inside the timed render. GPUs: 8x8 unless a shape is
  // configured (CLPT_PT_WORKGROUP=driver: the driver's choice). A fixed shape pads the global size to whole groups; the kernel skips the
  // padding.
  const size_t local[2] = {work_group_[0], work_group_[1]};
  const bool fixed = local[0] != 0;
  size_t global[2] = {config_.width, rows};
  if (fixed)
    for (int k = 0; k < 2; ++k) global[k] = (global[k] + local[k] - 1) / local[k] * local[k];
  check_cl(clEnqueueNDRangeKernel(q, kernel_, 2, nullptr, global, fixed ? local : nullptr, 0, nullptr, nullptr),
           "clEnqueueNDRangeKernel", "launching the render kernel");
}

namespace {
// The wavefront's one-dimensional launches: count work-items in groups of `local`.
void enqueue_1d(cl_command_queue q, cl_kernel k, size_t count, size_t local, const char* what) {
  const size_t global = (count + local - 1) / local * local;
  check_cl(clEnqueueNDRangeKernel(q, k, 1, nullptr, &global, &local, 0, nullptr, nullptr),
           "clEnqueueNDRangeKernel", what);
}
}  // namespace

void Renderer::launch_wavefront(uint32_t rows) {
  cl_context ctx = queue_->context();
  cl_command_queue q = queue_->queue();
  const size_t n = params_.sample_count;
  const size_t band_pixels = size_t(config_.width) * rows;
  const size_t cap = wf_capacity_limit_;
  const long long tail = wf_tail_;
  // Whole pixels per chunk (the accumulation adds a pixel's samples in order); at least one.
  size_t chunk_pixels = std::min(band_pixels, std::max<size_t>(1, cap / n));
  // Pixels in tiles (CLPT_PT_WAVEFRONT_TILE, kernels/wavefront.cl wf_band_pixel) need chunks of
  // whole strips of tile rows (the band's last chunk then holds whole rows); else row by row.
  cl_uint tile = 0;
  if (wf_tile_ > 1) {
    const size_t strip = size_t(wf_tile_) * config_.width;
    if (chunk_pixels >= strip) chunk_pixels = chunk_pixels / strip * strip;
    if (chunk_pixels >= strip || chunk_pixels == band_pixels) tile = cl_uint(wf_tile_);
  }
  const size_t need = chunk_pixels * n;
  if (need > wf_capacity_) {
    wf_paths_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, need * kWavefrontPathBytes, nullptr, "wavefront path states");
    wf_shadows_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, 4 * need * kWavefrontShadowBytes, nullptr, "wavefront shadow rays");
    for (DeviceBuffer& b : wf_queue_)
      b = DeviceBuffer(ctx, CL_MEM_READ_WRITE, need * sizeof(uint32_t), nullptr, "wavefront path queue");
    wf_shadow_queue_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, 4 * need * sizeof(uint32_t), nullptr, "wavefront shadow queue");
    wf_counts_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, 2 * sizeof(uint32_t), nullptr, "wavefront queue counts");
    wf_capacity_ = need;
  }
  cl_kernel generate = wf_kernels_[0], extend = wf_kernels_[1], shade = wf_kernels_[2],
            shadow = wf_kernels_[3], accumulate = wf_kernels_[4], finish = wf_kernels_[5];
  const cl_mem paths = wf_paths_.get(), shadows = wf_shadows_.get(), squeue = wf_shadow_queue_.get(),
               counts = wf_counts_.get();
  const cl_uint stride = cl_uint(wf_capacity_);  // the kernels' structure-of-arrays stride
  // Every kernel's first arguments: the scene (WF_SCENE_PARAMS), the path states and their stride.
  for (int k = 0; k < 6; ++k)
    set_kernel_args_at(wf_kernels_[k], "wavefront", 0, params_buf_.get(), nodes_.get(), tris_.get(), shade_.get(),
                       normals_.get(), tangents_.get(), uv_[0].get(), uv_[1].get(), colors_.get(),
                       materials_.get(), textures_.get(), texture_levels_.get(), texels_.get(), emitters_.get(),
                       punctual_.get(), env_texels_.get(), env_cdf_.get(), paths, stride);
  set_kernel_args_at(shadow, "wf_shadow", 19, shadows, squeue);
  set_kernel_args_at(accumulate, "wf_accumulate", 21, film_sum_.get(), film_count_.get(), nonfinite_.get(), tile);
  set_kernel_args_at(generate, "wf_generate", 23, tile);
  set_kernel_args_at(shade, "wf_shade", 22, shadows, squeue, counts);
  set_kernel_args_at(finish, "wf_finish", 21, shadows);
  for (size_t begin = 0; begin < band_pixels; begin += chunk_pixels) {
    const cl_uint pixel_begin = cl_uint(begin);
    const cl_uint pixels = cl_uint(std::min(chunk_pixels, band_pixels - begin));
    cl_uint count = cl_uint(pixels * n);
    int in = 0;
    cl_mem queue_in = wf_queue_[0].get();
    set_kernel_args_at(generate, "wf_generate", 19, queue_in, pixel_begin, count, pixels);
    enqueue_1d(q, generate, count, wf_group_[0], "launching wf_generate");
    // Bounces until no path is left: max_depth + 1 vertices at most (the last one only shades emission).
    const cl_uint tail_paths = cl_uint(tail >= 0 ? std::min<long long>(tail, count) : count / 16);
    while (count > 0) {
      queue_in = wf_queue_[in].get();
      if (count <= tail_paths) {
        set_kernel_args_at(finish, "wf_finish", 19, queue_in, count);
        enqueue_1d(q, finish, count, wf_group_[5], "launching wf_finish");
        break;
      }
      cl_mem queue_out = wf_queue_[1 - in].get();
      static const cl_uint zero2[2] = {0, 0};
      check_cl(clEnqueueWriteBuffer(q, counts, CL_FALSE, 0, sizeof(zero2), zero2, 0, nullptr, nullptr),
               "clEnqueueWriteBuffer", "clearing the wavefront queue counts");
      set_kernel_args_at(extend, "wf_extend", 19, queue_in, count);
      enqueue_1d(q, extend, count, wf_group_[1], "launching wf_extend");
      set_kernel_args_at(shade, "wf_shade", 19, queue_in, count, queue_out);
      enqueue_1d(q, shade, count, wf_group_[2], "launching wf_shade");
      cl_uint c[2] = {0, 0};
      check_cl(clEnqueueReadBuffer(q, counts, CL_TRUE, 0, sizeof(c), c, 0, nullptr, nullptr),
               "clEnqueueReadBuffer", "reading the wavefront queue counts");
      if (c[1] > 0) {
        set_kernel_args_at(shadow, "wf_shadow", 21, c[1]);
        enqueue_1d(q, shadow, c[1], wf_group_[3], "launching wf_shadow");
      }
      count = c[0];
      in = 1 - in;
    }
    set_kernel_args_at(accumulate, "wf_accumulate", 19, pixel_begin, pixels);
    enqueue_1d(q, accumulate, pixels, wf_group_[4], "launching wf_accumulate");
  }
}

bool Renderer::render(uint32_t samples, const std::atomic<bool>& cancel) {
  const bool gpu = queue_->device().info.type == CLPT_DEVICE_GPU;
  const double target = config_.target_launch_seconds > 0.0 ? config_.target_launch_seconds
                        : gpu                               ? kTargetLaunchSecondsGpu
                                                            : kTargetLaunchSecondsCpu;
  if (uint64_t(next_sample_) + samples > uint64_t(UINT32_MAX)) {
    fail(CLPT_ERROR_INVALID_ARGUMENT, "sample indices " + std::to_string(next_sample_) + " + " +
                                          std::to_string(samples) + " reach 2^32 - 1");
  }
  uint32_t done = 0;
  // The kernel's count of dropped non-finite samples, read once a call (4 bytes).
  auto read_nonfinite = [&] {
    uint32_t n = 0;
    check_cl(clEnqueueReadBuffer(queue_->queue(), nonfinite_.get(), CL_TRUE, 0, sizeof(n), &n, 0, nullptr, nullptr),
             "clEnqueueReadBuffer", "reading the non-finite sample counter");
    stats_.nonfinite_samples = n;
  };
  while (done < samples) {
    if (cancel.load()) {
      read_nonfinite();
      return false;
    }
    uint32_t n = std::min(spp_per_launch_, samples - done);
    // The renderer's first pass also pays for what the driver does at a kernel's first launch
    // (PoCL compiles then): it is not a measurement to size launches from.
    const bool first_pass = stats_.launches == 0;
    // One pass of n samples: the whole image, or row bands when a sample takes longer than the
    // target (cancellation waits for the pass, so the film always holds whole passes).
    const uint32_t height = config_.height;
    const uint32_t band = rows_per_launch_ ? std::min(rows_per_launch_, height) : height;
    double dt = 0.0, dt_band_max = 0.0;
    for (uint32_t row = 0; row < height; row += band) {
      auto t0 = Clock::now();
      launch(next_sample_, n, row, std::min(band, height - row));
      check_cl(clFinish(queue_->queue()), "clFinish", "rendering samples");
      const double dtb = seconds_since(t0);
      dt += dtb;
      dt_band_max = std::max(dt_band_max, dtb);
      ++stats_.launches;
      if (!first_pass) stats_.max_launch_seconds = std::max(stats_.max_launch_seconds, dtb);
    }
    stats_.render_seconds += dt;
    if (ranges_.empty() || ranges_.back().second != next_sample_)
      ranges_.emplace_back(next_sample_, next_sample_);
    ranges_.back().second += n;
    samples_ += n;
    next_sample_ += n;
    done += n;
    if (config_.samples_per_launch == 0 && n == spp_per_launch_ && !first_pass) {
      if (n == 1 && dt_band_max > target) {
        // One sample of a band is over the target: narrower bands (at least one row).
        const double rows = double(band) * target / dt_band_max;
        rows_per_launch_ = static_cast<uint32_t>(std::clamp(rows, 1.0, double(height)));
      } else if (band < height) {
        // Bands in use and under the target: widen them (at most 2× a step) before adding samples.
        const double rows = dt_band_max > 0.0 ? double(band) * target / dt_band_max : 2.0 * band;
        const uint32_t next = static_cast<uint32_t>(std::clamp(rows, 1.0, 2.0 * band));
        rows_per_launch_ = next >= height ? 0u : next;
      } else {
        // Aim the next launch at the target duration; grow at most 2× a step.
        double per_sample = dt / n;
        double want = per_sample > 0.0 ? target / per_sample : 2.0 * n;
        spp_per_launch_ = static_cast<uint32_t>(std::clamp(want, 1.0, 2.0 * n));
      }
    }
  }
  read_nonfinite();
  return true;
}

bool Renderer::render_range(uint32_t begin, uint32_t count, const std::atomic<bool>& cancel) {
  set_next_sample(begin);
  return render(count, cancel);
}

uint64_t Renderer::settings_hash() const {
  RenderParams p = params_;
  p.sample_begin = p.sample_count = p.row_begin = p.row_count = 0;  // per launch, not per image
  uint64_t h = fnv1a(&p, sizeof(p));
  h = fnv1a(&env_hash_, sizeof(env_hash_), h);
  return fnv1a(&features_, sizeof(features_), h);  // the kernel's code (not -Werror)
}

void Renderer::read_film(float* sums, uint32_t* counts) const {
  cl_command_queue q = queue_->queue();
  if (sums) {
    check_cl(clEnqueueReadBuffer(q, film_sum_.get(), CL_TRUE, 0, film_sum_.bytes(), sums, 0,
                                 nullptr, nullptr),
             "clEnqueueReadBuffer", "reading the film sums");
  }
  if (counts) {
    check_cl(clEnqueueReadBuffer(q, film_count_.get(), CL_TRUE, 0, film_count_.bytes(), counts, 0,
                                 nullptr, nullptr),
             "clEnqueueReadBuffer", "reading the film counts");
  }
}

}  // namespace clpt

// ---- Interactive changes (clpt view, issue 8) ----
namespace clpt {

void Renderer::set_camera(const SceneCamera& camera) {
  params_.camera = make_camera(camera, config_.width, config_.height);
  reset();
}

void Renderer::set_max_depth(uint32_t max_depth) {
  config_.max_depth = max_depth;
  params_.max_depth = max_depth;
  reset();
}

void Renderer::set_background(const glm::vec3& radiance) {
  config_.background = radiance;
  params_.background = f4(radiance);
  reset();
}

void Renderer::set_sun(const glm::vec3& direction, const glm::vec3& irradiance) {
  params_.sun_direction = f4(glm::normalize(direction));
  params_.sun_radiance = f4(irradiance);
  reset();
}

void Renderer::set_sun_angular_radius(double radians) {
  // 1 − cos α = 2 sin²(α/2): exact in float even at the real sun's 0.27°.
  const double s = std::sin(0.5 * radians);
  params_.sun_one_minus_cos = static_cast<float>(2.0 * s * s);
  sun_radius_ = radians;
  reset();
}

void Renderer::set_environment(const Environment* env) {
  cl_context ctx = queue_->context();
  const uint32_t with_env = features_ | CLPT_FEATURE_ENVIRONMENT;
  const uint32_t without_env = (features_ & ~CLPT_FEATURE_ENVIRONMENT) |
                               (default_pack_options().all_features ? CLPT_FEATURE_ENVIRONMENT : 0u);
  if (!env) {
    if (features_ != without_env) build_kernel(without_env);
    env_texels_ = upload(ctx, std::vector<clpt_float4>(), "environment map");
    env_cdf_ = upload(ctx, std::vector<float>(), "environment map distribution");
    params_.env_width = params_.env_height = 0;
    env_name_.clear();
    env_warnings_.clear();
    env_hash_ = 0;
    reset();
    return;
  }
  // Upload first and build second: either failing leaves the renderer as it was.
  DeviceBuffer texels = upload(ctx, env->texels, "environment map");
  DeviceBuffer cdf = upload(ctx, env->cdf, "environment map distribution");
  check_cl(clFinish(queue_->queue()), "clFinish", "uploading the environment map");
  if (features_ != with_env) build_kernel(with_env);
  env_texels_ = std::move(texels);
  env_cdf_ = std::move(cdf);
  params_.env_width = env->width;
  params_.env_height = env->height;
  env_name_ = env->name;
  env_warnings_ = env->warnings;
  env_hash_ = fnv1a(env->texels.data(), env->texels.size() * sizeof(env->texels[0]),
                    fnv1a(&env->width, sizeof(env->width)));
  stats_.bytes_textures = textures_.bytes() + texture_levels_.bytes() + texels_.bytes() +
                          env_texels_.bytes() + env_cdf_.bytes();
  reset();
}

void Renderer::set_environment_params(float strength, double rotation_radians, uint32_t sampling) {
  params_.env_strength = strength;
  params_.env_cos_rotation = static_cast<float>(std::cos(rotation_radians));
  params_.env_sin_rotation = static_cast<float>(std::sin(rotation_radians));
  params_.env_sampling = sampling;
  env_rotation_ = rotation_radians;
  reset();
}

void Renderer::resize(uint32_t width, uint32_t height) {
  if (width == 0 || height == 0 || width > 32768 || height > 32768) {
    fail(CLPT_ERROR_INVALID_ARGUMENT, "film size " + std::to_string(width) + "x" +
                                          std::to_string(height) + " is outside 1…32768 pixels per side");
  }
  // The new film is allocated and cleared before the old one goes, so a failure keeps the old.
  cl_context ctx = queue_->context();
  const size_t pixels = static_cast<size_t>(width) * height;
  DeviceBuffer sum(ctx, CL_MEM_READ_WRITE, pixels * sizeof(clpt_float4), nullptr, "film sums");
  DeviceBuffer count(ctx, CL_MEM_READ_WRITE, pixels * sizeof(uint32_t), nullptr, "film counts");
  const float zero4[4] = {0, 0, 0, 0};
  const uint32_t zero = 0;
  check_cl(clEnqueueFillBuffer(queue_->queue(), sum.get(), zero4, sizeof(zero4), 0, sum.bytes(), 0,
                               nullptr, nullptr),
           "clEnqueueFillBuffer", "clearing the resized film sums");
  check_cl(clEnqueueFillBuffer(queue_->queue(), count.get(), &zero, sizeof(zero), 0, count.bytes(),
                               0, nullptr, nullptr),
           "clEnqueueFillBuffer", "clearing the resized film counts");
  check_cl(clEnqueueFillBuffer(queue_->queue(), nonfinite_.get(), &zero, sizeof(zero), 0, sizeof(zero), 0,
                               nullptr, nullptr),
           "clEnqueueFillBuffer", "clearing the non-finite sample counter");
  check_cl(clFinish(queue_->queue()), "clFinish", "allocating the resized film");
  const size_t old_pixels = static_cast<size_t>(config_.width) * config_.height;
  film_sum_ = std::move(sum);
  film_count_ = std::move(count);
  config_.width = width;
  config_.height = height;
  params_.width = width;
  params_.height = height;
  params_.camera.aspect = static_cast<float>(width) / static_cast<float>(height);
  stats_.bytes_film = film_sum_.bytes() + film_count_.bytes();
  stats_.nonfinite_samples = 0;
  samples_ = 0;
  next_sample_ = 0;
  ranges_.clear();
  if (config_.samples_per_launch == 0) {
    // Keep launches near their target duration: time per sample scales with the pixel count.
    double scaled = double(spp_per_launch_) * double(old_pixels) / double(pixels);
    spp_per_launch_ = static_cast<uint32_t>(std::clamp(scaled, 1.0, 65536.0));
    rows_per_launch_ = 0;  // measured again at the new size
  }
}

}  // namespace clpt
