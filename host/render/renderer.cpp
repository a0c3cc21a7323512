#include "render/renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>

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

}  // namespace

Camera make_camera(const SceneCamera& c, uint32_t width, uint32_t height) {
  Camera cam{};
  glm::vec3 forward = glm::normalize(c.forward);
  glm::vec3 right = glm::normalize(glm::cross(forward, c.up));
  glm::vec3 up = glm::cross(right, forward);
  cam.position = f4(c.position);
  cam.forward = f4(forward);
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

std::string Renderer::build_options(const PackedScene& packed, bool werror) {
  // The traversal stack holds at most one entry per inner level below the root (bvh.h).
  std::string opts = "-cl-std=CL1.2 -DCLPT_BVH_STACK_SIZE=" + std::to_string(packed.bvh_depth + 1);
  std::string features = feature_defines(packed.features);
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

  // ---- Program ----
  std::string source = sources.preprocess("integrator.cl");
  stats_.build_options = build_options(packed, config.kernel_werror);
  ProgramBuildInfo info;
  program_ = build_program(ctx, device, source, stats_.build_options, config.cache_dir, sources, &info);
  stats_.kernel_build_seconds = info.seconds;
  stats_.kernel_from_cache = info.from_cache;
  cl_int err = CL_SUCCESS;
  kernel_ = clCreateKernel(program_, "render", &err);
  check_cl(err, "clCreateKernel", "creating kernel 'render'");

  // ---- Scene upload ----
  auto t0 = Clock::now();
  nodes_ = upload(ctx, packed.nodes, "BVH nodes");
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
  size_t pixels = static_cast<size_t>(config.width) * config.height;
  film_sum_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, pixels * sizeof(clpt_float4), nullptr, "film sums");
  film_count_ = DeviceBuffer(ctx, CL_MEM_READ_WRITE, pixels * sizeof(uint32_t), nullptr, "film counts");
  params_buf_ = DeviceBuffer(ctx, CL_MEM_READ_ONLY, sizeof(RenderParams), nullptr, "render parameters");
  reset();  // clears the film; also forces the lazy allocations now, so OOM shows up here
  check_cl(clFinish(queue_->queue()), "clFinish", "uploading the scene");
  stats_.upload_seconds = seconds_since(t0);
  stats_.bytes_bvh = nodes_.bytes();
  stats_.bytes_geometry = tris_.bytes();
  stats_.bytes_shading = shade_.bytes() + normals_.bytes() + tangents_.bytes() + uv_[0].bytes() +
                         uv_[1].bytes() + colors_.bytes() + materials_.bytes() + emitters_.bytes();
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
  spp_per_launch_ = config.samples_per_launch ? config.samples_per_launch : 1;
}

Renderer::~Renderer() {
  if (queue_) clFinish(queue_->queue());
  if (kernel_) clReleaseKernel(kernel_);
  if (program_) clReleaseProgram(program_);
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
  samples_ = 0;
}

void Renderer::launch(uint32_t sample_begin, uint32_t sample_count, uint32_t row_begin, uint32_t rows) {
  params_.sample_begin = sample_begin;
  params_.sample_count = sample_count;
  params_.row_begin = row_begin;
  cl_command_queue q = queue_->queue();
  // Blocking write: params_ is reused by the next launch.
  check_cl(clEnqueueWriteBuffer(q, params_buf_.get(), CL_TRUE, 0, sizeof(RenderParams), &params_, 0,
                                nullptr, nullptr),
           "clEnqueueWriteBuffer", "writing render parameters");
  set_kernel_args(kernel_, "render", params_buf_.get(), nodes_.get(), tris_.get(), shade_.get(),
                  normals_.get(), tangents_.get(), uv_[0].get(), uv_[1].get(), colors_.get(),
                  materials_.get(), textures_.get(), texture_levels_.get(), texels_.get(),
                  emitters_.get(), film_sum_.get(), film_count_.get());
  size_t global[2] = {config_.width, rows};
  check_cl(clEnqueueNDRangeKernel(q, kernel_, 2, nullptr, global, nullptr, 0, nullptr, nullptr),
           "clEnqueueNDRangeKernel", "launching the render kernel");
}

bool Renderer::render(uint32_t samples, const std::atomic<bool>& cancel) {
  const bool gpu = queue_->device().info.type == CLPT_DEVICE_GPU;
  const double target = gpu ? kTargetLaunchSecondsGpu : kTargetLaunchSecondsCpu;
  uint32_t done = 0;
  while (done < samples) {
    if (cancel.load()) return false;
    uint32_t n = std::min(spp_per_launch_, samples - done);
    auto t0 = Clock::now();
    launch(samples_, n, 0, config_.height);
    check_cl(clFinish(queue_->queue()), "clFinish", "rendering samples");
    double dt = seconds_since(t0);
    stats_.render_seconds += dt;
    samples_ += n;
    done += n;
    if (config_.samples_per_launch == 0 && n == spp_per_launch_) {
      // Aim the next launch at the target duration; grow at most 2× a step.
      double per_sample = dt / n;
      double want = per_sample > 0.0 ? target / per_sample : 2.0 * n;
      spp_per_launch_ = static_cast<uint32_t>(std::clamp(want, 1.0, 2.0 * n));
    }
  }
  return true;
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
  samples_ = 0;
  if (config_.samples_per_launch == 0) {
    // Keep launches near their target duration: time per sample scales with the pixel count.
    double scaled = double(spp_per_launch_) * double(old_pixels) / double(pixels);
    spp_per_launch_ = static_cast<uint32_t>(std::clamp(scaled, 1.0, 65536.0));
  }
}

}  // namespace clpt
