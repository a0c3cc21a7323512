#include "render/multi_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

namespace clpt {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// An error whose message already names its device (the constructor's handler passes it on).
struct NamedDeviceError : Error {
  using Error::Error;
};

std::string label(const std::vector<DeviceEntry>& devices, const std::vector<std::string>& names,
                  size_t i) {
  if (i < names.size() && !names[i].empty()) return names[i];
  if (i >= devices.size()) return "device " + std::to_string(i);
  return "device " + std::to_string(i) + " (" + devices[i].info.name + ")";
}

const DeviceEntry& first_device(const std::vector<DeviceEntry>& devices) {
  if (devices.empty()) fail(CLPT_ERROR_INVALID_ARGUMENT, "a multi-device renderer needs at least one device");
  return devices[0];
}

struct Range {
  uint32_t begin = 0, count = 0;
};

const std::atomic<bool> kNeverCancel{false};  // a claimed batch always finishes

}  // namespace

struct MultiRenderer::Device {
  Renderer* r = nullptr;                    // the MultiRenderer itself (device 0) or `owned`
  std::unique_ptr<Renderer> owned;
  std::unique_ptr<KernelSources> sources;   // a copy per thread: preprocess() is not thread-safe
  DeviceShare share;
  clpt_status status = CLPT_OK;             // of the failure
  std::vector<Range> done;                  // the indices its film holds (since the last clear)
  std::vector<float> kept_sums;             // its film, read after it failed (when it could be)
  std::vector<uint32_t> kept_counts;
  std::atomic<double> rate{0.0};            // samples per pixel per second, its last batch
  std::atomic<bool> down{false};            // share.failed, for the other devices' threads
};

// The pool of one render() call: fresh indices [cursor, end) taken by atomic increments, and the
// batches failed devices gave back, which are taken first.
struct MultiRenderer::Deal {
  std::atomic<uint64_t> cursor{0};
  uint64_t end = 0;
  std::mutex mutex;
  std::vector<Range> returned;

  bool take(uint32_t want, bool fresh, Range* out) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!returned.empty()) {
        Range r = returned.back();
        returned.pop_back();
        if (r.count > want) {
          returned.push_back({r.begin + want, r.count - want});
          r.count = want;
        }
        *out = r;
        return true;
      }
    }
    if (!fresh) return false;
    const uint64_t c = cursor.fetch_add(want);
    if (c >= end) return false;
    *out = {static_cast<uint32_t>(c), static_cast<uint32_t>(std::min<uint64_t>(want, end - c))};
    return true;
  }
  void give_back(Range r) {
    std::lock_guard<std::mutex> lock(mutex);
    returned.push_back(r);
  }
  bool pending() {
    std::lock_guard<std::mutex> lock(mutex);
    return !returned.empty();
  }
  uint64_t left() const {
    const uint64_t c = cursor.load();
    return c < end ? end - c : 0;
  }
};

MultiRenderer::MultiRenderer(const std::vector<DeviceEntry>& devices, const KernelSources& sources,
                             const Scene& scene, const PackedScene& packed,
                             const RendererConfig& config, const std::vector<std::string>& names) try
    : Renderer(first_device(devices), sources, scene, packed, config) {
  auto first = std::make_unique<Device>();
  first->r = this;
  first->share.name = label(devices, names, 0);
  devices_.push_back(std::move(first));
  // ---- The other devices, built in parallel (kernel compiles dominate) ----
  const size_t n = devices.size();
  std::vector<std::exception_ptr> errors(n);
  for (size_t i = 1; i < n; ++i) {
    auto d = std::make_unique<Device>();
    d->share.name = label(devices, names, i);
    d->sources = std::make_unique<KernelSources>(sources);
    devices_.push_back(std::move(d));
  }
  std::vector<std::thread> threads;
  for (size_t i = 1; i < n; ++i) {
    threads.emplace_back([&, i] {
      try {
        Device& d = *devices_[i];
        d.owned = std::make_unique<Renderer>(devices[i], *d.sources, scene, packed, config);
        d.r = d.owned.get();
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (size_t i = 1; i < n; ++i) {
    if (!errors[i]) continue;
    try {
      std::rethrow_exception(errors[i]);
    } catch (const Error& e) {
      throw NamedDeviceError(e.status(), devices_[i]->share.name + ": " + e.what());
    }
  }
} catch (const NamedDeviceError&) {
  throw;
} catch (const Error& e) {
  throw NamedDeviceError(e.status(), label(devices, names, 0) + ": " + e.what());
}

MultiRenderer::~MultiRenderer() = default;

const DeviceShare& MultiRenderer::share(size_t device) const {
  if (device >= devices_.size())
    fail(CLPT_ERROR_INVALID_ARGUMENT, "device " + std::to_string(device) + " out of range (" +
                                          std::to_string(devices_.size()) + " devices)");
  return devices_[device]->share;
}

void MultiRenderer::check_consistent(const char* doing) const {
  if (!consistent_)
    fail(CLPT_ERROR_DEVICE, std::string("cannot go on ") + doing + ": a change reached only some "
                            "devices (" + inconsistent_ + "); make the change again");
}

// ---- Rendering ----

bool MultiRenderer::render(uint32_t samples, const std::atomic<bool>& cancel) {
  check_consistent("rendering");
  if (uint64_t(next_) + samples > uint64_t(UINT32_MAX))
    fail(CLPT_ERROR_INVALID_ARGUMENT, "sample indices " + std::to_string(next_) + " + " +
                                          std::to_string(samples) + " reach 2^32 - 1");
  const uint32_t first = next_;
  const auto t0 = Clock::now();
  Deal deal;
  deal.cursor = next_;
  deal.end = uint64_t(next_) + samples;
  // Rounds of one thread per live device; another round only when a device failed after the
  // others had stopped, leaving batches in the pool.
  for (;;) {
    std::vector<std::thread> threads;
    for (size_t i = 0; i < devices_.size(); ++i)
      if (!devices_[i]->share.failed) threads.emplace_back([&, i] { work(i, deal, cancel); });
    for (std::thread& t : threads) t.join();
    const bool any_live = std::any_of(devices_.begin(), devices_.end(),
                                      [](const auto& d) { return !d->share.failed; });
    if (!any_live) break;
    if (!deal.pending() && (deal.left() == 0 || cancel.load())) break;
  }
  next_ = static_cast<uint32_t>(std::min(deal.cursor.load(), deal.end));
  if (next_ > first) {  // every batch below the cursor finished (given-back ones were drained)
    if (ranges_.empty() || ranges_.back().second != first) ranges_.emplace_back(first, first);
    ranges_.back().second = next_;
  }
  wall_seconds_ += seconds_since(t0);
  uint64_t total = 0;
  for (const auto& d : devices_) total += d->share.samples;
  samples_total_ = static_cast<uint32_t>(total);
  const auto live = std::find_if(devices_.begin(), devices_.end(),
                                 [](const auto& d) { return !d->share.failed; });
  if (live == devices_.end()) {
    std::string msg = "every device failed:";
    for (const auto& d : devices_) msg += " " + d->share.error + ";";
    msg.pop_back();
    fail(devices_[0]->status == CLPT_OK ? CLPT_ERROR_DEVICE : devices_[0]->status, msg);
  }
  return deal.left() == 0 && !deal.pending();
}

void MultiRenderer::work(size_t index, Deal& deal, const std::atomic<bool>& cancel) {
  Device& dev = *devices_[index];
  const bool fixed = config().samples_per_launch != 0;
  while (!dev.share.failed) {
    uint32_t want = std::max<uint32_t>(1, dev.r->launch_samples());
    if (!fixed) {
      // Guided: at most this device's share of what is left (by the rates of the last batches),
      // so that no device is left with a long batch while the others wait.
      double own = dev.rate.load(), all = 0.0;
      size_t live = 0;
      for (const auto& d : devices_)
        if (!d->down.load()) {
          all += d->rate.load();
          ++live;
        }
      const double share = own > 0.0 && all > 0.0 ? own / all : 1.0 / double(std::max<size_t>(live, 1));
      const double fair = double(deal.left()) * share;
      // A device that a faster one outpaces takes only batches it finishes before all devices
      // together would finish what is left (fair ≥ its batch): else the call would end waiting for
      // its last batch while the faster devices idle (measured: an H100 next to PoCL idled 13–37 %
      // of a --time render). It leaves the rest to them; the fastest device always takes, so the
      // pool empties (and render() starts another round if every device stopped at once).
      bool outpaced = false;
      if (own > 0.0)
        for (const auto& d : devices_)
          if (d.get() != &dev && !d->down.load() && d->rate.load() > own) outpaced = true;
      if (outpaced) {
        if (fair < 1.0) return;
        want = static_cast<uint32_t>(std::clamp(std::floor(fair), 1.0, double(want)));
      } else {
        want = static_cast<uint32_t>(std::clamp(std::ceil(fair), 1.0, double(want)));
      }
    }
    Range r;
    if (!deal.take(want, !cancel.load(), &r)) return;
    const auto t0 = Clock::now();
    const uint64_t batch = dev.share.batches;
    try {
      if (fault_hook_) fault_hook_(index, batch, false);
      dev.r->Renderer::set_next_sample(r.begin);  // qualified: device 0 is this object's base
      dev.r->Renderer::render(r.count, kNeverCancel);
      if (fault_hook_) fault_hook_(index, batch, true);
    } catch (const Error& e) {
      fail_device(dev, r.begin, r.count, e.what(), deal);
      dev.status = e.status();
      return;
    } catch (const std::exception& e) {
      fail_device(dev, r.begin, r.count, std::string("internal error: ") + e.what(), deal);
      dev.status = CLPT_ERROR_INTERNAL;
      return;
    }
    const double dt = seconds_since(t0);
    dev.share.busy_seconds += dt;
    ++dev.share.batches;
    dev.share.samples += r.count;
    dev.share.samples_rendered += r.count;
    if (!dev.done.empty() && dev.done.back().begin + dev.done.back().count == r.begin)
      dev.done.back().count += r.count;
    else
      dev.done.push_back(r);
    dev.rate.store(dt > 0.0 ? r.count / dt : 0.0);
  }
}

void MultiRenderer::fail_device(Device& dev, uint32_t begin, uint32_t count, const std::string& what,
                                Deal& deal) {
  dev.share.failed = true;
  dev.down.store(true);
  dev.share.error = dev.share.name + ": " + what;
  dev.rate.store(0.0);
  deal.give_back({begin, count});
  // Keep its film if it still reads back and holds exactly the batches that finished.
  bool kept = false;
  if (dev.share.samples > 0) {
    try {
      const size_t pixels = size_t(width()) * height();
      std::vector<float> sums(4 * pixels);
      std::vector<uint32_t> counts(pixels);
      dev.r->Renderer::read_film(sums.data(), counts.data());
      kept = std::all_of(counts.begin(), counts.end(),
                         [&](uint32_t c) { return c == dev.share.samples; });
      if (kept) {
        dev.kept_sums = std::move(sums);
        dev.kept_counts = std::move(counts);
      }
    } catch (const std::exception&) {
      kept = false;
    }
  }
  if (!kept) {
    for (const Range& r : dev.done) deal.give_back(r);
    dev.done.clear();
    dev.share.samples = 0;
  }
}

void MultiRenderer::read_film(float* sums, uint32_t* counts) const {
  check_consistent("reading the film");
  const size_t pixels = size_t(width()) * height();
  if (sums) std::fill(sums, sums + 4 * pixels, 0.0f);
  if (counts) std::fill(counts, counts + pixels, 0u);
  std::vector<float> s;
  std::vector<uint32_t> c;
  for (const auto& dp : devices_) {
    const Device& d = *dp;
    if (d.share.samples == 0) continue;  // nothing of it in the film
    const float* ds = d.kept_sums.data();
    const uint32_t* dc = d.kept_counts.data();
    if (!d.share.failed) {
      s.resize(sums ? 4 * pixels : 0);
      c.resize(counts ? pixels : 0);
      d.r->Renderer::read_film(sums ? s.data() : nullptr, counts ? c.data() : nullptr);
      ds = s.data();
      dc = c.data();
    }
    if (sums)
      for (size_t i = 0; i < 4 * pixels; ++i) sums[i] += ds[i];
    if (counts)
      for (size_t i = 0; i < pixels; ++i) counts[i] += dc[i];
  }
}

void MultiRenderer::reset() {
  for (const auto& dp : devices_) {
    Device& d = *dp;
    if (!d.share.failed) d.r->Renderer::reset();
    d.done.clear();
    d.share.samples = 0;
    d.kept_sums.clear();
    d.kept_counts.clear();
  }
  next_ = 0;
  samples_total_ = 0;
  ranges_.clear();
}

const RendererStats& MultiRenderer::stats() const {
  merged_stats_ = Renderer::stats();
  for (size_t i = 1; i < devices_.size(); ++i) {
    const RendererStats& s = devices_[i]->r->Renderer::stats();
    merged_stats_.kernel_build_seconds = std::max(merged_stats_.kernel_build_seconds, s.kernel_build_seconds);
    merged_stats_.kernel_from_cache = merged_stats_.kernel_from_cache && s.kernel_from_cache;
    merged_stats_.upload_seconds = std::max(merged_stats_.upload_seconds, s.upload_seconds);
    merged_stats_.launches += s.launches;
    merged_stats_.max_launch_seconds = std::max(merged_stats_.max_launch_seconds, s.max_launch_seconds);
    merged_stats_.nonfinite_samples += s.nonfinite_samples;
  }
  merged_stats_.render_seconds = wall_seconds_;
  return merged_stats_;
}

// ---- Interactive changes: every device ----

template <typename F>
void MultiRenderer::for_each_device(const char* what, F&& f) {
  bool changed = false;
  for (const auto& dp : devices_) {
    Device& d = *dp;
    if (d.share.failed) {
      // Device 0 still holds the parameters the getters (and AovPass) read: best effort.
      if (dp == devices_.front()) {
        try {
          f(*d.r);
        } catch (const std::exception&) {
        }
      }
      continue;
    }
    try {
      f(*d.r);
    } catch (const Error& e) {
      if (changed) {
        consistent_ = false;
        inconsistent_ = std::string(what) + " failed on " + d.share.name + ": " + e.what();
      }
      throw Error(e.status(), d.share.name + ": " + e.what());
    }
    changed = true;
  }
  consistent_ = true;
  reset();
}

void MultiRenderer::set_camera(const SceneCamera& camera) {
  for_each_device("changing the camera", [&](Renderer& r) { r.Renderer::set_camera(camera); });
}

void MultiRenderer::set_max_depth(uint32_t max_depth) {
  for_each_device("changing the depth", [&](Renderer& r) { r.Renderer::set_max_depth(max_depth); });
}

void MultiRenderer::set_background(const glm::vec3& radiance) {
  for_each_device("changing the background", [&](Renderer& r) { r.Renderer::set_background(radiance); });
}

void MultiRenderer::set_sun(const glm::vec3& direction, const glm::vec3& irradiance) {
  for_each_device("changing the sun", [&](Renderer& r) { r.Renderer::set_sun(direction, irradiance); });
}

void MultiRenderer::set_sun_angular_radius(double radians) {
  for_each_device("changing the sun's size",
                  [&](Renderer& r) { r.Renderer::set_sun_angular_radius(radians); });
}

void MultiRenderer::set_environment(const Environment* env) {
  for_each_device("changing the environment map", [&](Renderer& r) { r.Renderer::set_environment(env); });
}

void MultiRenderer::set_environment_params(float strength, double rotation_radians, uint32_t sampling) {
  for_each_device("changing the environment", [&](Renderer& r) {
    r.Renderer::set_environment_params(strength, rotation_radians, sampling);
  });
}

void MultiRenderer::resize(uint32_t width, uint32_t height) {
  if (devices_.front()->share.failed)
    fail(CLPT_ERROR_UNSUPPORTED, devices_.front()->share.name +
                                     " failed, and it holds the film size: make a new renderer");
  for_each_device("resizing the film", [&](Renderer& r) { r.Renderer::resize(width, height); });
}

}  // namespace clpt
