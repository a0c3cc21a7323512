#include "render/aov.h"

#include <algorithm>
#include <cstring>

namespace clpt {
namespace {

// AOV samples are one ray each: a launch of this many samples over the whole film stays short.
constexpr uint32_t kSamplesPerLaunch = 8;

}  // namespace

AovPass::AovPass(Renderer& renderer, const KernelSources& sources) : r_(renderer) {
  const std::string source = sources.preprocess("aov.cl");
  ProgramBuildInfo info;
  program_ = build_program(r_.queue_->context(), r_.queue_->device(), source,
                           r_.stats_.build_options, r_.config_.cache_dir, sources, &info);
  cl_int err = CL_SUCCESS;
  kernel_ = clCreateKernel(program_, "aov", &err);
  check_cl(err, "clCreateKernel", "creating kernel 'aov'");
  params_buf_ = DeviceBuffer(r_.queue_->context(), CL_MEM_READ_ONLY, sizeof(RenderParams), nullptr,
                             "AOV parameters");
  clear();
}

AovPass::~AovPass() {
  if (r_.queue_) clFinish(r_.queue_->queue());
  if (kernel_) clReleaseKernel(kernel_);
  if (program_) clReleaseProgram(program_);
}

bool AovPass::view_changed() const {
  const RenderParams& p = r_.params_;
  return width_ != r_.width() || height_ != r_.height() ||
         std::memcmp(&view_.camera, &p.camera, sizeof p.camera) != 0 || view_.seed != p.seed ||
         view_.flags != p.flags;
}

void AovPass::clear() {
  const size_t pixels = size_t(r_.width()) * r_.height();
  if (width_ != r_.width() || height_ != r_.height() || sum_albedo_.get() == nullptr) {
    sum_albedo_ = DeviceBuffer(r_.queue_->context(), CL_MEM_READ_WRITE, pixels * sizeof(clpt_float4),
                               nullptr, "AOV albedo sums");
    sum_normal_ = DeviceBuffer(r_.queue_->context(), CL_MEM_READ_WRITE, pixels * sizeof(clpt_float4),
                               nullptr, "AOV normal and depth sums");
  }
  const float zero4[4] = {0, 0, 0, 0};
  for (const DeviceBuffer* b : {&sum_albedo_, &sum_normal_})
    check_cl(clEnqueueFillBuffer(r_.queue_->queue(), b->get(), zero4, sizeof zero4, 0, b->bytes(), 0,
                                 nullptr, nullptr),
             "clEnqueueFillBuffer", "clearing the AOV sums");
  view_ = r_.params_;
  width_ = r_.width();
  height_ = r_.height();
  samples_ = 0;
}

void AovPass::render(uint32_t samples) {
  if (view_changed()) clear();
  cl_command_queue q = r_.queue_->queue();
  while (samples_ < samples) {
    RenderParams p = r_.params_;
    p.sample_begin = samples_;
    p.sample_count = std::min(kSamplesPerLaunch, samples - samples_);
    p.row_begin = 0;
    check_cl(clEnqueueWriteBuffer(q, params_buf_.get(), CL_TRUE, 0, sizeof p, &p, 0, nullptr, nullptr),
             "clEnqueueWriteBuffer", "writing AOV parameters");
    set_kernel_args(kernel_, "aov", params_buf_.get(), r_.nodes_.get(), r_.tris_.get(),
                    r_.shade_.get(), r_.normals_.get(), r_.tangents_.get(), r_.uv_[0].get(),
                    r_.uv_[1].get(), r_.colors_.get(), r_.materials_.get(), r_.textures_.get(),
                    r_.texture_levels_.get(), r_.texels_.get(), sum_albedo_.get(),
                    sum_normal_.get());
    size_t global[2] = {width_, height_};
    check_cl(clEnqueueNDRangeKernel(q, kernel_, 2, nullptr, global, nullptr, 0, nullptr, nullptr),
             "clEnqueueNDRangeKernel", "launching the AOV kernel");
    check_cl(clFinish(q), "clFinish", "rendering AOVs");
    samples_ += p.sample_count;
  }
}

void AovPass::read(std::vector<float>* albedo, std::vector<float>* normal,
                   std::vector<float>* depth) const {
  const size_t pixels = size_t(width_) * height_;
  std::vector<clpt_float4> a(pixels), b(pixels);
  cl_command_queue q = r_.queue_->queue();
  check_cl(clEnqueueReadBuffer(q, sum_albedo_.get(), CL_TRUE, 0, pixels * sizeof(clpt_float4),
                               a.data(), 0, nullptr, nullptr),
           "clEnqueueReadBuffer", "reading the AOV albedo sums");
  check_cl(clEnqueueReadBuffer(q, sum_normal_.get(), CL_TRUE, 0, pixels * sizeof(clpt_float4),
                               b.data(), 0, nullptr, nullptr),
           "clEnqueueReadBuffer", "reading the AOV normal sums");
  const double inv = samples_ ? 1.0 / samples_ : 0.0;
  if (albedo) albedo->resize(3 * pixels);
  if (normal) normal->resize(3 * pixels);
  if (depth) depth->resize(pixels);
  for (size_t i = 0; i < pixels; ++i) {
    if (albedo) {
      (*albedo)[3 * i + 0] = float(a[i].x * inv);
      (*albedo)[3 * i + 1] = float(a[i].y * inv);
      (*albedo)[3 * i + 2] = float(a[i].z * inv);
    }
    if (normal) {
      (*normal)[3 * i + 0] = float(b[i].x * inv);
      (*normal)[3 * i + 1] = float(b[i].y * inv);
      (*normal)[3 * i + 2] = float(b[i].z * inv);
    }
    if (depth) (*depth)[i] = a[i].w > 0.0f ? float(double(b[i].w) / a[i].w) : 0.0f;
  }
}

}  // namespace clpt
