// host/render — first-hit AOVs (albedo, shading normal, depth) of a Renderer's scene and camera, for
// denoisers and compositing (kernels/aov.cl defines each). A second kernel over the renderer's
// scene buffers, with its own sums on the device; the camera rays are the path tracer's (same
// jitter, same alpha decisions), so the AOVs line up with the image.
#pragma once
#include <cstdint>
#include <vector>

#include "render/renderer.h"

namespace clpt {

class AovPass {
 public:
  // Builds kernels/aov.cl with the renderer's build options (its kernel cache applies).
  AovPass(Renderer& renderer, const KernelSources& sources);
  ~AovPass();
  AovPass(const AovPass&) = delete;
  AovPass& operator=(const AovPass&) = delete;

  // Makes the AOV sums hold at least `samples` samples per pixel of the renderer's current view
  // (camera, film size, seed, flags): a changed view clears them first, samples already there are
  // kept. Sample indices start at 0, like the film's.
  void render(uint32_t samples);
  uint32_t sample_count() const { return samples_; }

  // Means over the samples so far, row 0 at the top; any may be null. albedo and normal: 3 floats a
  // pixel (misses count as 0, so a half-covered pixel's albedo is half); depth: 1 float a pixel,
  // the mean over the samples that hit (0 where none did).
  void read(std::vector<float>* albedo, std::vector<float>* normal, std::vector<float>* depth) const;

 private:
  bool view_changed() const;
  void clear();

  Renderer& r_;
  cl_program program_ = nullptr;
  cl_kernel kernel_ = nullptr;
  DeviceBuffer params_buf_, sum_albedo_, sum_normal_;
  RenderParams view_{};  // the renderer's parameters the sums were made with
  uint32_t width_ = 0, height_ = 0, samples_ = 0;
};

}  // namespace clpt
