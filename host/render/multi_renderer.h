// host/render — one image on several devices at once (issue 9): a Renderer per device (its own
// context, queue, program, scene buffers and film), one host thread per device while rendering,
// sample batches dealt dynamically, the films merged by adding sums and counts.
//
// Why it works: a sample is a pure function of (pixel, sample index, dimension) (kernels/sampler.h)
// and a film holds sums, so any split of the sample indices over devices adds up to the image of
// all of them. What is bit-identical and what is only equal in distribution: README.md, "Render
// farms and several devices".
#pragma once
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "render/renderer.h"

namespace clpt {

// The load balance of one device: what it rendered and how long it was busy.
struct DeviceShare {
  std::string name;               // "device 1 (NVIDIA H100 80GB HBM3)": as in messages
  uint64_t samples = 0;           // samples per pixel of the film that came from this device
  uint64_t samples_rendered = 0;  // every sample it finished since creation (busy_seconds' work)
  uint64_t batches = 0;           // batches (one launch each) since creation
  double busy_seconds = 0.0;      // in its launches (enqueue to clFinish), since creation
  bool failed = false;            // a launch failed: it takes no more batches
  std::string error;              // the failure, starting with `name`
};

// A Renderer (the C API and AovPass use it as one) whose base part is the first device; the
// functions Renderer marks virtual are overridden to act on every device.
//
// Dealing: render(n) hands out the sample indices [next_sample(), next_sample() + n) in batches
// of one launch each from a shared atomic cursor. A device's batch is its Renderer's launch size
// (launches of ~30 ms on GPUs, ~250 ms on CPUs, adapted to the measured time per sample), capped
// at its fair share of what is left (its rate / the sum of the rates), so a fast GPU and a slow CPU
// finish together. With a fixed config.samples_per_launch every batch is exactly that size (the
// last one excepted), which keeps launches aligned for bit-identical merges.
//
// Failures: a launch that throws marks its device failed (DeviceShare::error names it) and gives
// its batch back to the pool, which the other devices drain before they stop. The failed device's
// film is kept when it can still be read and holds exactly its finished batches, else discarded
// and all its batches are dealt again: no sample is lost and none counted twice. If every device
// has failed, render() throws the first error. Failed devices stay out until the renderer is
// released.
//
// Cancel: as for Renderer: each device finishes its launch in flight (and the pool's given-back
// batches are still drained), so the film holds the contiguous indices [first, next_sample()).
class MultiRenderer : public Renderer {
 public:
  // One Renderer per entry of `devices` (an entry may repeat: the same device in two contexts),
  // the first built first (it is this object's base part), the others in parallel. `names` (may
  // be empty) labels the devices in messages and stats; default "device K (NAME)" with K the
  // position in `devices`. Throws the first failure, its message starting with the label.
  MultiRenderer(const std::vector<DeviceEntry>& devices, const KernelSources& sources,
                const Scene& scene, const PackedScene& packed, const RendererConfig& config,
                const std::vector<std::string>& names = {});
  ~MultiRenderer() override;

  bool render(uint32_t samples, const std::atomic<bool>& cancel) override;
  void reset() override;
  uint32_t sample_count() const override { return samples_total_; }
  uint32_t next_sample() const override { return next_; }
  void set_next_sample(uint32_t index) override { next_ = index; }
  std::vector<std::pair<uint32_t, uint32_t>> film_ranges() const override { return ranges_; }
  // Summed over devices: launches; render_seconds is the wall time of render() calls; build and
  // upload times are the slowest device's; bytes are one device's.
  const RendererStats& stats() const override;
  // Sums and counts added over the devices, in device order.
  void read_film(float* sums, uint32_t* counts) const override;

  void set_camera(const SceneCamera& camera) override;
  void set_max_depth(uint32_t max_depth) override;
  void set_background(const glm::vec3& radiance) override;
  void set_sun(const glm::vec3& direction, const glm::vec3& irradiance) override;
  void set_sun_angular_radius(double radians) override;
  void set_environment(const Environment* env) override;
  void set_environment_params(float strength, double rotation_radians, uint32_t sampling) override;
  void resize(uint32_t width, uint32_t height) override;

  size_t device_count() const { return devices_.size(); }
  const DeviceShare& share(size_t device) const;

  // Test hook: called on the device's thread before each launch (after_launch false) and after it
  // finished (true); `batch` counts that device's batches from 0. A clpt::Error it throws is
  // handled as a failure of that launch (after the launch: a film that holds a batch it should
  // not, which the count check then discards).
  using FaultHook = std::function<void(size_t device, uint64_t batch, bool after_launch)>;
  void set_fault_hook(FaultHook hook) { fault_hook_ = std::move(hook); }

 private:
  struct Device;
  struct Deal;
  void work(size_t device, Deal& deal, const std::atomic<bool>& cancel);
  void fail_device(Device& dev, uint32_t begin, uint32_t count, const std::string& what, Deal& deal);
  // Applies `f` (a qualified Renderer:: call) to every device that has not failed; a failure after
  // the first device leaves them disagreeing, which render() and read_film() then refuse.
  template <typename F>
  void for_each_device(const char* what, F&& f);
  void check_consistent(const char* doing) const;

  std::vector<std::unique_ptr<Device>> devices_;
  uint32_t next_ = 0;           // the next sample index to deal
  uint32_t samples_total_ = 0;  // samples per pixel in the merged film
  std::vector<std::pair<uint32_t, uint32_t>> ranges_;  // film_ranges()
  bool consistent_ = true;
  std::string inconsistent_;    // what failed, while !consistent_
  double wall_seconds_ = 0.0;
  mutable RendererStats merged_stats_;
  FaultHook fault_hook_;
};

}  // namespace clpt
