// Several devices and partial renders (issue 9): two PoCL "devices" (sub-devices of the CPU when
// the driver can split it, else the same device in two contexts) render one image together; the
// merged film equals the one-device film of the same sample indices; a device that fails mid-render
// loses no sample; split-and-merge through partial files is bit-identical to the whole.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "film/partial.h"
#include "render/multi_renderer.h"
#include "scene/pack.h"
#include "scene/scene.h"
#include "test_util.h"
#include "zstats.h"

namespace {

using clpt::MultiRenderer;
using clpt::Renderer;

constexpr uint32_t kSize = 32;

// The scene, kernel sources and two device entries, made once per process.
struct TestSetup {
  bool ok = false;
  std::string skip;
  clpt::DeviceEntry device;
  std::vector<clpt::DeviceEntry> pair;  // the two "devices"
  bool sub_devices = false;
  std::vector<cl_device_id> subs;
  clpt::Scene scene;
  clpt::PackedScene packed;
  std::unique_ptr<clpt::KernelSources> sources;

  TestSetup() {
    if (!clpt_test::internal_test_device(&device)) {
      skip = "no OpenCL device '" + clpt_test::device_spec() + "'";
      return;
    }
    scene = clpt::load_default_scene();
    packed = clpt::pack_scene(scene);
    sources = std::make_unique<clpt::KernelSources>(clpt::KernelSources::embedded());
    // PoCL's CPU device splits equally (clinfo: "Supported partition types: equally").
    cl_device_partition_property props[] = {CL_DEVICE_PARTITION_EQUALLY, 1, 0};
    cl_uint n = 0;
    if (device.info.compute_units >= 2 &&
        clCreateSubDevices(device.device, props, 0, nullptr, &n) == CL_SUCCESS && n >= 2) {
      subs.resize(n);
      if (clCreateSubDevices(device.device, props, n, subs.data(), nullptr) == CL_SUCCESS) {
        for (int k = 0; k < 2; ++k) {
          clpt::DeviceEntry e = device;
          e.device = subs[k];
          e.info.compute_units = 1;
          pair.push_back(e);
        }
        sub_devices = true;
      }
    }
    if (!sub_devices) pair = {device, device};
    ok = true;
  }
  ~TestSetup() {
    for (cl_device_id d : subs) clReleaseDevice(d);
  }
};

TestSetup& setup() {
  static TestSetup s;
  return s;
}

#define REQUIRE_SETUP() \
  if (!setup().ok) GTEST_SKIP() << setup().skip

clpt::RendererConfig config(uint32_t samples_per_launch, uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION) {
  clpt::RendererConfig c;
  c.flags = flags;
  c.width = c.height = kSize;
  c.max_depth = 6;
  c.seed = 11;
  c.samples_per_launch = samples_per_launch;
  c.cache_dir = clpt_test::cache_dir();
  c.kernel_werror = true;
  return c;
}

std::unique_ptr<MultiRenderer> make_multi(uint32_t samples_per_launch,
                                          uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION) {
  TestSetup& s = setup();
  return std::make_unique<MultiRenderer>(s.pair, *s.sources, s.scene, s.packed,
                                         config(samples_per_launch, flags));
}

struct Film {
  std::vector<float> sums;
  std::vector<uint32_t> counts;
};

Film read(const Renderer& r) {
  Film f;
  f.sums.resize(4 * kSize * kSize);
  f.counts.resize(kSize * kSize);
  r.read_film(f.sums.data(), f.counts.data());
  return f;
}

// The one-device film of sample indices [begin, begin + n).
Film single_film(uint32_t begin, uint32_t n, uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION) {
  TestSetup& s = setup();
  Renderer r(s.device, *s.sources, s.scene, s.packed, config(0, flags));
  std::atomic<bool> cancel{false};
  EXPECT_TRUE(r.render_range(begin, n, cancel));
  return read(r);
}

// Same sample indices, other grouping of launches and devices: the sums agree up to float
// rounding of a different addition order (≤ n · 2^-24 relative); a missing, repeated or wrong
// sample index changes a pixel by its sample noise, far more.
void expect_same_samples(const Film& a, const Film& b, uint32_t n) {
  ASSERT_EQ(a.sums.size(), b.sums.size());
  size_t bad_counts = 0, bad_sums = 0;
  double worst = 0.0;
  for (size_t i = 0; i < a.counts.size(); ++i) bad_counts += a.counts[i] != n || b.counts[i] != n;
  for (size_t i = 0; i < a.sums.size(); ++i) {
    const double d = std::fabs(double(a.sums[i]) - b.sums[i]);
    const double tol = 1e-5 * std::max(std::fabs(a.sums[i]), std::fabs(b.sums[i])) + 1e-6;
    worst = std::max(worst, d / tol);
    bad_sums += d > tol;
  }
  EXPECT_EQ(bad_counts, 0u) << "pixels whose count is not " << n;
  EXPECT_EQ(bad_sums, 0u) << "film values that differ beyond rounding (worst " << worst << " × tolerance)";
}

// ---- Two devices, one image ----

// A sample that takes longer than the target launch time is rendered in row bands (a display
// GPU's watchdog; issue #3): with a target of 1 ns every pass after the first is one launch a row.
// The film must equal the one-launch-a-pass film bit for bit (the same samples, added in the same
// order per pixel).
TEST(Renderer, RowBandsGiveTheSameFilm) {
  REQUIRE_SETUP();
  TestSetup& s = setup();
  constexpr uint32_t kSpp = 5;
  const std::atomic<bool> kNeverCancel{false};
  clpt::RendererConfig whole = config(1);
  Renderer a(s.device, *s.sources, s.scene, s.packed, whole);
  a.render(kSpp, kNeverCancel);
  clpt::RendererConfig banded = config(0);
  banded.target_launch_seconds = 1e-9;
  Renderer b(s.device, *s.sources, s.scene, s.packed, banded);
  b.render(kSpp, kNeverCancel);
  EXPECT_EQ(a.stats().launches, uint64_t(kSpp));
  // The first pass (which pays for the driver's first-launch compile) sizes nothing; the second
  // measures a sample over the target, so the remaining passes are one launch a row.
  EXPECT_EQ(b.stats().launches, uint64_t(2 + (kSpp - 2) * whole.height)) << "one launch a row after the second pass";
  const Film fa = read(a), fb = read(b);
  EXPECT_EQ(0, std::memcmp(fa.sums.data(), fb.sums.data(), fa.sums.size() * sizeof(float)));
  EXPECT_EQ(fa.counts, fb.counts);
}

// The t-near stack and the while-while traversal (binary BVH: kernels/intersect.cl,
// CLPT_TRAV_STACK_TNEAR, CLPT_TRAV_WHILE_WHILE) find the same closest hits as the slot stack but for
// exact ties in t between triangles (a quad's diagonal), where the other triangle of the same flat,
// same-material quad may win: the films agree to float rounding in every pixel.
TEST(Renderer, TraversalVariantsGiveTheSameFilm) {
  REQUIRE_SETUP();
  TestSetup& s = setup();
  clpt::PackedScene binary = s.packed;
  binary.bvh_layout = clpt::BvhLayout::Binary;
  constexpr uint32_t kSpp = 4;
  const std::atomic<bool> kNeverCancel{false};
  clpt::RendererConfig slot = config(2);
  slot.trav_stack = clpt::TravStack::Slot;
  Renderer a(s.device, *s.sources, s.scene, binary, slot);
  a.render(kSpp, kNeverCancel);
  ASSERT_EQ(a.trav_stack(), clpt::TravStack::Slot);
  const Film fa = read(a);
  const struct {
    clpt::TravStack stack;
    const char* option;
  } variants[] = {{clpt::TravStack::TNear, "-DCLPT_TRAV_STACK_TNEAR"},
                  {clpt::TravStack::WhileWhile, "-DCLPT_TRAV_WHILE_WHILE"}};
  for (const auto& v : variants) {
    clpt::RendererConfig cfg = config(2);
    cfg.trav_stack = v.stack;
    Renderer b(s.device, *s.sources, s.scene, binary, cfg);
    ASSERT_EQ(b.trav_stack(), v.stack);
    EXPECT_NE(b.stats().build_options.find(v.option), std::string::npos);
    b.render(kSpp, kNeverCancel);
    const Film fb = read(b);
    EXPECT_EQ(fa.counts, fb.counts);
    size_t differ = 0;
    double worst = 0.0;
    for (size_t i = 0; i < fa.sums.size(); ++i) {
      const double d = std::fabs(double(fa.sums[i]) - fb.sums[i]) / (std::fabs(double(fa.sums[i])) + 1e-6);
      differ += fa.sums[i] != fb.sums[i];
      worst = std::max(worst, d);
    }
    std::printf("  %s: %zu of %zu film values differ, largest relative difference %.2e\n", v.option, differ,
                fa.sums.size(), worst);
    EXPECT_LT(worst, 1e-4) << v.option;
    // With the wide BVH the option is ignored (its traversal has no such stack).
    clpt::PackedScene wide = s.packed;
    wide.bvh_layout = clpt::BvhLayout::Wide;
    if (!wide.wide_nodes.empty()) {
      Renderer c(s.device, *s.sources, s.scene, wide, cfg);
      EXPECT_EQ(c.trav_stack(), clpt::TravStack::Slot);
    }
  }
}

// A configured work-group shape pads the launch to whole groups in both directions, in row bands
// too; the kernel skips the padding, so the film is the same bit for bit as with 64×1.
TEST(Renderer, WorkGroupShapeGivesTheSameFilm) {
  REQUIRE_SETUP();
  TestSetup& s = setup();
  constexpr uint32_t kSpp = 3;
  const std::atomic<bool> kNeverCancel{false};
  clpt::RendererConfig base = config(1);
  Renderer a(s.device, *s.sources, s.scene, s.packed, base);
  a.render(kSpp, kNeverCancel);
  const Film fa = read(a);
  clpt::RendererConfig tiles = config(1);
  tiles.work_group[0] = 5;  // neither divides the 32² film
  tiles.work_group[1] = 3;
  Renderer b(s.device, *s.sources, s.scene, s.packed, tiles);
  b.render(kSpp, kNeverCancel);
  clpt::RendererConfig banded = tiles;
  banded.samples_per_launch = 0;
  banded.target_launch_seconds = 1e-9;  // one row a launch after the second pass
  Renderer c(s.device, *s.sources, s.scene, s.packed, banded);
  c.render(kSpp, kNeverCancel);
  EXPECT_GT(c.stats().launches, uint64_t(kSpp));
  const Film fb = read(b), fc = read(c);
  EXPECT_EQ(0, std::memcmp(fa.sums.data(), fb.sums.data(), fa.sums.size() * sizeof(float)));
  EXPECT_EQ(fa.counts, fb.counts);
  EXPECT_EQ(0, std::memcmp(fa.sums.data(), fc.sums.data(), fa.sums.size() * sizeof(float)));
  EXPECT_EQ(fa.counts, fc.counts);
  // The driver's choice of shape (the GPU default is 8x8) and a malformed value.
  setenv("CLPT_PT_WORKGROUP", "driver", 1);
  Renderer d(s.device, *s.sources, s.scene, s.packed, base);
  d.render(kSpp, kNeverCancel);
  const Film fd = read(d);
  EXPECT_EQ(0, std::memcmp(fa.sums.data(), fd.sums.data(), fa.sums.size() * sizeof(float)));
  EXPECT_EQ(fa.counts, fd.counts);
  setenv("CLPT_PT_WORKGROUP", "8by8", 1);
  EXPECT_THROW(Renderer(s.device, *s.sources, s.scene, s.packed, base), clpt::Error);
  unsetenv("CLPT_PT_WORKGROUP");
  clpt::RendererConfig bad = config(1);
  bad.work_group[0] = 64;
  bad.work_group[1] = 32;  // 2048 work-items
  EXPECT_THROW(Renderer(s.device, *s.sources, s.scene, s.packed, bad), clpt::Error);
}

// The wavefront path tracer (kernels/wavefront.cl, one kernel per stage) traces the megakernel's
// paths: the same sample dimensions and the same radiance terms in the same order, so the films
// agree up to the rounding of contracted multiply-adds. A lit sun in the closed box queues shadow
// rays that are all occluded: a shadow stage that failed to clear their contributions would
// brighten the film. Chunks of a few paths give the same film bit for bit, row bands too, and so
// does finishing the paths in the tail kernel (all of them, or none).
TEST(Renderer, WavefrontMatchesTheMegakernel) {
  REQUIRE_SETUP();
  TestSetup& s = setup();
  constexpr uint32_t kSpp = 4;
  const std::atomic<bool> kNeverCancel{false};
  clpt::PackedScene binary = s.packed;
  binary.bvh_layout = clpt::BvhLayout::Binary;
  auto render = [&](int wavefront, bool banded, bool while_while = false) {
    clpt::RendererConfig c = config(2, CLPT_RENDER_ENERGY_COMPENSATION | CLPT_RENDER_SUN);
    c.wavefront = wavefront;
    if (banded) {
      c.samples_per_launch = 0;
      c.target_launch_seconds = 1e-9;  // one row a launch after the first pass
    }
    if (while_while) c.trav_stack = clpt::TravStack::WhileWhile;  // the GPU default
    Renderer r(s.device, *s.sources, s.scene, while_while ? binary : s.packed, c);
    r.set_sun(glm::vec3(0.3f, 1.0f, 0.2f), glm::vec3(5.0f));
    EXPECT_TRUE(r.render(kSpp, kNeverCancel));
    EXPECT_EQ(r.stats().nonfinite_samples, 0u);
    return read(r);
  };
  const Film mega = render(0, false);
  const Film wave = render(1, false);
  expect_same_samples(mega, wave, kSpp);
  double sum_mega = 0.0, sum_wave = 0.0;
  for (size_t i = 0; i < mega.sums.size(); ++i) sum_mega += mega.sums[i], sum_wave += wave.sums[i];
  EXPECT_GT(sum_mega, 0.0);
  EXPECT_NEAR(sum_wave / sum_mega, 1.0, 1e-4);
  setenv("CLPT_PT_WAVEFRONT_PATHS", "7", 1);  // chunks of 3 pixels at 2 spp a launch
  const Film chunked = render(1, false);
  const Film chunked_bands = render(1, true);
  setenv("CLPT_PT_WAVEFRONT_PATHS", "0", 1);
  EXPECT_THROW(render(1, false), clpt::Error);
  unsetenv("CLPT_PT_WAVEFRONT_PATHS");
  EXPECT_EQ(0, std::memcmp(wave.sums.data(), chunked.sums.data(), wave.sums.size() * sizeof(float)));
  EXPECT_EQ(wave.counts, chunked.counts);
  // Adaptive launches group the samples differently (1 spp a launch at first): equal up to rounding.
  expect_same_samples(wave, chunked_bands, kSpp);
  // Pixels in 5×5 tiles (CLPT_PT_WAVEFRONT_TILE): 32 = 6·5 + 2, so a narrower tile at the right
  // edge and a lower last strip. One chunk, chunks of two strips (700 paths: 350 pixels, cut to
  // 320) ending in a 2-row chunk, and 3-pixel chunks (row by row then): the same samples, added
  // in the same order, so the same film bit for bit. One row a launch: equal up to rounding.
  setenv("CLPT_PT_WAVEFRONT_TILE", "5", 1);
  const Film tiled = render(1, false);
  setenv("CLPT_PT_WAVEFRONT_PATHS", "700", 1);
  const Film tiled_strips = render(1, false);
  setenv("CLPT_PT_WAVEFRONT_PATHS", "7", 1);
  const Film tiled_small = render(1, false);
  unsetenv("CLPT_PT_WAVEFRONT_PATHS");
  const Film tiled_bands = render(1, true);
  setenv("CLPT_PT_WAVEFRONT_TILE", "65", 1);
  EXPECT_THROW(render(1, false), clpt::Error);
  unsetenv("CLPT_PT_WAVEFRONT_TILE");
  for (const Film* f : {&tiled, &tiled_strips, &tiled_small}) {
    EXPECT_EQ(0, std::memcmp(wave.sums.data(), f->sums.data(), wave.sums.size() * sizeof(float)));
    EXPECT_EQ(wave.counts, f->counts);
  }
  expect_same_samples(wave, tiled_bands, kSpp);
  // Work-groups of 7 (CLPT_PT_WAVEFRONT_GROUP): the queues fill in another order, each path is the
  // same, and the film is the same bit for bit. Sizes outside 1…1024 are rejected.
  setenv("CLPT_PT_WAVEFRONT_GROUP", "7", 1);
  const Film grouped = render(1, false);
  setenv("CLPT_PT_WAVEFRONT_GROUP", "0", 1);
  EXPECT_THROW(render(1, false), clpt::Error);
  setenv("CLPT_PT_WAVEFRONT_GROUP", "1025", 1);
  EXPECT_THROW(render(1, false), clpt::Error);
  unsetenv("CLPT_PT_WAVEFRONT_GROUP");
  EXPECT_EQ(0, std::memcmp(wave.sums.data(), grouped.sums.data(), wave.sums.size() * sizeof(float)));
  EXPECT_EQ(wave.counts, grouped.counts);
  // The six kernels as six programs built on six threads (CLPT_PT_WAVEFRONT_BUILD=split): the same
  // film bit for bit; a build error in them is an error, not a crash.
  setenv("CLPT_PT_WAVEFRONT_BUILD", "split", 1);
  const Film split = render(1, false);
  setenv("CLPT_KERNEL_OPTIONS", "-DCLPT_RESTRICT=not_a_qualifier", 1);
  EXPECT_THROW(render(1, false), clpt::Error);
  unsetenv("CLPT_KERNEL_OPTIONS");
  setenv("CLPT_PT_WAVEFRONT_BUILD", "parallel", 1);
  EXPECT_THROW(render(1, false), clpt::Error);
  unsetenv("CLPT_PT_WAVEFRONT_BUILD");
  EXPECT_EQ(0, std::memcmp(wave.sums.data(), split.sums.data(), wave.sums.size() * sizeof(float)));
  EXPECT_EQ(wave.counts, split.counts);
  // The read-only scene arguments declared restrict (-DCLPT_RESTRICT=restrict, built with -Werror
  // here): nothing aliases them, so both integrators give the same film bit for bit.
  setenv("CLPT_KERNEL_OPTIONS", "-DCLPT_RESTRICT=restrict", 1);
  const Film wave_restrict = render(1, false);
  const Film mega_restrict = render(0, false);
  unsetenv("CLPT_KERNEL_OPTIONS");
  EXPECT_EQ(0, std::memcmp(wave.sums.data(), wave_restrict.sums.data(), wave.sums.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(mega.sums.data(), mega_restrict.sums.data(), mega.sums.size() * sizeof(float)));
  // The tail kernel (wf_finish) finishing every path, and never: the same paths.
  setenv("CLPT_PT_WAVEFRONT_TAIL", "1000000", 1);
  const Film finished = render(1, false);
  setenv("CLPT_PT_WAVEFRONT_TAIL", "0", 1);
  const Film staged = render(1, false);
  setenv("CLPT_PT_WAVEFRONT_TAIL", "-1", 1);
  EXPECT_THROW(render(1, false), clpt::Error);
  unsetenv("CLPT_PT_WAVEFRONT_TAIL");
  expect_same_samples(mega, finished, kSpp);
  expect_same_samples(mega, staged, kSpp);
  // The single kernel's lights in one rolled loop (-DCLPT_NEE_LOOP, built with -Werror here).
  setenv("CLPT_PT_NEE_LOOP", "1", 1);
  {
    clpt::RendererConfig c = config(2, CLPT_RENDER_ENERGY_COMPENSATION | CLPT_RENDER_SUN);
    Renderer r(s.device, *s.sources, s.scene, s.packed, c);
    EXPECT_NE(r.stats().build_options.find("-DCLPT_NEE_LOOP"), std::string::npos);
  }
  const Film looped = render(0, false);
  unsetenv("CLPT_PT_NEE_LOOP");
  expect_same_samples(mega, looped, kSpp);
  // The binary BVH with the while-while traversal (the GPU's defaults) in both integrators.
  expect_same_samples(render(0, false, true), render(1, false, true), kSpp);
}

TEST(MultiDevice, MergedFilmEqualsOneDeviceFilm) {
  REQUIRE_SETUP();
  auto m = make_multi(0);  // adaptive, guided batches
  std::atomic<bool> cancel{false};
  ASSERT_TRUE(m->render(12, cancel));  // two calls: the second continues at index 12
  ASSERT_TRUE(m->render(20, cancel));
  EXPECT_EQ(m->sample_count(), 32u);
  EXPECT_EQ(m->next_sample(), 32u);
  const auto& s0 = m->share(0);
  const auto& s1 = m->share(1);
  EXPECT_EQ(s0.samples + s1.samples, 32u);
  EXPECT_GT(s0.batches + s1.batches, 2u);
  EXPECT_FALSE(s0.failed || s1.failed);
  std::printf("  %s: devices %s; samples %llu + %llu, busy %.3f + %.3f s\n",
              setup().sub_devices ? "sub-devices" : "one device twice", s0.name.c_str(),
              (unsigned long long)s0.samples, (unsigned long long)s1.samples, s0.busy_seconds,
              s1.busy_seconds);
  expect_same_samples(read(*m), single_film(0, 32), 32);
}

// Equal in distribution to a one-device image of other sample indices: per-pixel Welch test on
// 24 batches each, with the independent sampler so that batches of consecutive indices are
// independent (Sobol blocks are stratified, which makes batch variances too small).
TEST(MultiDevice, ZTestAgainstOneDeviceOtherSamples) {
  REQUIRE_SETUP();
  const uint32_t flags = CLPT_RENDER_ENERGY_COMPENSATION | CLPT_RENDER_INDEPENDENT_SAMPLER;
  auto m = make_multi(0, flags);
  std::atomic<bool> cancel{false};
  std::vector<std::vector<float>> ma, sa;
  auto mean = [](const Film& f) {
    std::vector<float> v(f.sums.size());
    for (size_t i = 0; i < v.size(); ++i) v[i] = f.sums[i] / float(std::max(1u, f.counts[i / 4]));
    return v;
  };
  TestSetup& s = setup();
  Renderer one(s.device, *s.sources, s.scene, s.packed, config(0, flags));
  for (uint32_t b = 0; b < 24; ++b) {
    m->reset();
    m->set_next_sample(8 * b);
    ASSERT_TRUE(m->render(8, cancel));
    ma.push_back(mean(read(*m)));
    one.reset();
    ASSERT_TRUE(one.render_range(1000 + 8 * b, 8, cancel));
    sa.push_back(mean(read(one)));
  }
  const auto r = clpt_test::z_test(clpt_test::batch_statistics(ma), clpt_test::batch_statistics(sa));
  EXPECT_EQ(r.failed, 0u) << "pixels failing the Welch test (min p " << r.min_p << ")";
  EXPECT_GT(r.tested, kSize * kSize / 2);
}

// ---- Failures ----

TEST(MultiDevice, FailedDeviceLosesNoSamples) {
  REQUIRE_SETUP();
  auto m = make_multi(2);
  m->set_fault_hook([](size_t device, uint64_t batch, bool after) {
    if (device == 1 && batch == 2 && !after) clpt::fail(CLPT_ERROR_DEVICE, "injected launch failure");
  });
  std::atomic<bool> cancel{false};
  ASSERT_TRUE(m->render(24, cancel));
  const auto& s1 = m->share(1);
  EXPECT_TRUE(s1.failed);
  EXPECT_NE(s1.error.find(s1.name), std::string::npos) << s1.error;
  EXPECT_NE(s1.error.find("injected launch failure"), std::string::npos) << s1.error;
  EXPECT_EQ(s1.samples, 4u) << "its two finished batches stay in the film";
  EXPECT_EQ(m->share(0).samples + s1.samples, 24u);
  expect_same_samples(read(*m), single_film(0, 24), 24);
  // The failed device stays out; the next render is the other device's.
  ASSERT_TRUE(m->render(8, cancel));
  EXPECT_EQ(m->sample_count(), 32u);
  EXPECT_EQ(m->share(1).samples, 4u);
}

// A slow device next to a fast one (device 1 waits 200 ms before each batch; device 0 renders a
// sample of this film in milliseconds) takes only batches it finishes before the two together would
// finish what is left (multi_renderer.cpp, MultiRenderer::work): once both rates are known, a call of
// 4 samples is the fast device's alone, where the previous rule gave the slow one a sample of every
// call and each call waited 200 ms for it. No sample may be lost or doubled by that: the film equals
// the one-device film of the same indices.
TEST(MultiDevice, SlowDeviceLeavesTheEndToTheFastOne) {
  REQUIRE_SETUP();
  auto m = make_multi(0);
  m->set_fault_hook([](size_t device, uint64_t, bool after) {
    if (device == 1 && !after) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  });
  std::atomic<bool> cancel{false};
  const auto t0 = std::chrono::steady_clock::now();
  for (int call = 0; call < 6; ++call) ASSERT_TRUE(m->render(4, cancel));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& s0 = m->share(0);
  const auto& s1 = m->share(1);
  EXPECT_FALSE(s0.failed || s1.failed);
  EXPECT_EQ(s0.samples + s1.samples, 24u);
  EXPECT_LE(s1.batches, 2u) << "the slow device kept taking batches it could not finish in time";
  std::printf("  fast device: %llu samples, busy %.3f s; slow device: %llu samples in %llu batches; wall %.3f s\n",
              (unsigned long long)s0.samples, s0.busy_seconds, (unsigned long long)s1.samples,
              (unsigned long long)s1.batches, wall);
  expect_same_samples(read(*m), single_film(0, 24), 24);
}

TEST(MultiDevice, FailureAfterLaunchDiscardsThatFilm) {
  REQUIRE_SETUP();
  auto m = make_multi(2);
  // Device 0's film gets batch 1 but the batch counts as failed: its film no longer matches its
  // finished batches, so it is discarded and all of them are rendered again by device 1.
  m->set_fault_hook([](size_t device, uint64_t batch, bool after) {
    if (device == 0 && batch == 1 && after) clpt::fail(CLPT_ERROR_DEVICE, "injected after launch");
  });
  std::atomic<bool> cancel{false};
  ASSERT_TRUE(m->render(24, cancel));
  EXPECT_TRUE(m->share(0).failed);
  EXPECT_EQ(m->share(0).samples, 0u);
  EXPECT_EQ(m->share(1).samples, 24u);
  expect_same_samples(read(*m), single_film(0, 24), 24);
}

TEST(MultiDevice, EveryDeviceFailingIsAnError) {
  REQUIRE_SETUP();
  auto m = make_multi(2);
  m->set_fault_hook([](size_t, uint64_t, bool after) {
    if (!after) clpt::fail(CLPT_ERROR_DEVICE, "injected");
  });
  std::atomic<bool> cancel{false};
  try {
    m->render(8, cancel);
    FAIL() << "render succeeded with every device failing";
  } catch (const clpt::Error& e) {
    EXPECT_EQ(e.status(), CLPT_ERROR_DEVICE);
    const std::string msg = e.what();
    EXPECT_NE(msg.find("every device failed"), std::string::npos) << msg;
    EXPECT_NE(msg.find(m->share(0).name), std::string::npos) << msg;
    EXPECT_NE(msg.find(m->share(1).name), std::string::npos) << msg;
  }
}

TEST(MultiDevice, CancelKeepsAContiguousRange) {
  REQUIRE_SETUP();
  auto m = make_multi(1);
  std::atomic<bool> cancel{false};
  m->set_fault_hook([&](size_t, uint64_t batch, bool after) {
    if (after && batch == 2) cancel.store(true);
  });
  EXPECT_FALSE(m->render(1000, cancel));
  const uint32_t n = m->sample_count();
  EXPECT_GE(n, 3u);
  EXPECT_LT(n, 1000u);
  EXPECT_EQ(m->next_sample(), n);
  const auto ranges = m->film_ranges();
  ASSERT_EQ(ranges.size(), 1u);
  EXPECT_EQ(ranges[0].first, 0u);
  EXPECT_EQ(ranges[0].second, n);
  const Film f = read(*m);
  for (uint32_t c : f.counts) ASSERT_EQ(c, n);
}

// ---- The C API: a multi-device handle is an ordinary renderer ----

TEST(MultiDevice, CApiHandle) {
  CLPT_REQUIRE_API_DEVICE();
  clpt_context ctx = clpt_test::api_fixture().ctx;
  const uint32_t dev[2] = {uint32_t(clpt_test::api_fixture().device), uint32_t(clpt_test::api_fixture().device)};
  clpt_scene scene = nullptr;
  ASSERT_EQ(clpt_scene_load_default(ctx, &scene), CLPT_OK);
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = kSize;
  clpt_renderer r = nullptr;
  EXPECT_EQ(clpt_renderer_create_multi(ctx, scene, dev, 0, &rs, &r), CLPT_ERROR_INVALID_ARGUMENT);
  const uint32_t bad[2] = {dev[0], 999};
  EXPECT_EQ(clpt_renderer_create_multi(ctx, scene, bad, 2, &rs, &r), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(clpt_context_last_error(ctx)).find("999"), std::string::npos);
  ASSERT_EQ(clpt_renderer_create_multi(ctx, scene, dev, 2, &rs, &r), CLPT_OK) << clpt_context_last_error(ctx);
  uint32_t n = 0;
  ASSERT_EQ(clpt_renderer_device_count(r, &n), CLPT_OK);
  EXPECT_EQ(n, 2u);
  clpt_camera cam;
  ASSERT_EQ(clpt_renderer_get_camera(r, &cam), CLPT_OK);
  cam.position[2] += 0.1f;
  ASSERT_EQ(clpt_renderer_set_camera(r, &cam), CLPT_OK);  // forwarded to both devices
  ASSERT_EQ(clpt_renderer_render(r, 8), CLPT_OK) << clpt_renderer_last_error(r);
  uint32_t spp = 0;
  clpt_renderer_sample_count(r, &spp);
  EXPECT_EQ(spp, 8u);
  uint64_t total = 0;
  for (uint32_t d = 0; d < n; ++d) {
    clpt_device_stats ds;
    ASSERT_EQ(clpt_renderer_get_device_stats(r, d, &ds), CLPT_OK);
    total += ds.samples;
    EXPECT_EQ(ds.failed, 0);
    EXPECT_EQ(ds.device_index, dev[0]);
  }
  EXPECT_EQ(total, 8u);
  clpt_device_stats ds;
  EXPECT_EQ(clpt_renderer_get_device_stats(r, 2, &ds), CLPT_ERROR_INVALID_ARGUMENT);
  std::vector<float> rgba(4 * kSize * kSize);
  EXPECT_EQ(clpt_renderer_read_linear(r, rgba.data(), rgba.size()), CLPT_OK);
  double relmse = 0;
  EXPECT_EQ(clpt_renderer_estimate_error(r, &relmse), CLPT_OK);
  clpt_renderer_release(r);
  clpt_scene_release(scene);
}

// With GPUs, a CPU device of a multi-device renderer leaves a compute unit per GPU to the GPUs'
// drivers (api_multi.cpp); CLPT_MULTI_CPU_RESERVE sets how many. Here (no GPU needed) it is set to
// 1: each CPU entry becomes a sub-device of all units but one, named so, and renders.
TEST(MultiDevice, CpuReserveMakesASubDevice) {
  CLPT_REQUIRE_API_DEVICE();
  clpt_context ctx = clpt_test::api_fixture().ctx;
  clpt_device_info di{};
  ASSERT_EQ(clpt_device_get_info(ctx, clpt_test::api_fixture().device, &di), CLPT_OK);
  if (di.type != CLPT_DEVICE_CPU || di.compute_units < 2) GTEST_SKIP() << "needs a CPU device of 2+ compute units";
  const uint32_t dev[2] = {uint32_t(clpt_test::api_fixture().device), uint32_t(clpt_test::api_fixture().device)};
  clpt_scene scene = nullptr;
  ASSERT_EQ(clpt_scene_load_default(ctx, &scene), CLPT_OK);
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = kSize;
  clpt_renderer r = nullptr;
  setenv("CLPT_MULTI_CPU_RESERVE", "1", 1);
  const clpt_status st = clpt_renderer_create_multi(ctx, scene, dev, 2, &rs, &r);
  unsetenv("CLPT_MULTI_CPU_RESERVE");
  ASSERT_EQ(st, CLPT_OK) << clpt_context_last_error(ctx);
  ASSERT_EQ(clpt_renderer_render(r, 4), CLPT_OK) << clpt_renderer_last_error(r);
  const std::string part = std::to_string(di.compute_units - 1) + " of " + std::to_string(di.compute_units) + " compute units";
  for (uint32_t d = 0; d < 2; ++d) {
    clpt_device_stats ds;
    ASSERT_EQ(clpt_renderer_get_device_stats(r, d, &ds), CLPT_OK);
    EXPECT_NE(std::string(ds.name).find(part), std::string::npos) << ds.name;
    EXPECT_EQ(ds.failed, 0);
  }
  uint32_t spp = 0;
  clpt_renderer_sample_count(r, &spp);
  EXPECT_EQ(spp, 4u);
  clpt_renderer_release(r);
  setenv("CLPT_MULTI_CPU_RESERVE", "x", 1);
  EXPECT_EQ(clpt_renderer_create_multi(ctx, scene, dev, 2, &rs, &r), CLPT_ERROR_INVALID_ARGUMENT);
  unsetenv("CLPT_MULTI_CPU_RESERVE");
  EXPECT_NE(std::string(clpt_context_last_error(ctx)).find("CLPT_MULTI_CPU_RESERVE"), std::string::npos);
  clpt_scene_release(scene);
}

// ---- Partial files ----

struct Parts {
  clpt_context ctx = nullptr;
  clpt_scene scene = nullptr;
  clpt_renderer_settings rs;
  Parts() {
    ctx = clpt_test::api_fixture().ctx;
    EXPECT_EQ(clpt_scene_load_default(ctx, &scene), CLPT_OK);
    clpt_renderer_settings_default(&rs);
    rs.width = rs.height = kSize;
    rs.samples_per_launch = 4;
    rs.seed = 5;
  }
  ~Parts() { clpt_scene_release(scene); }
  clpt_renderer make() {
    clpt_renderer r = nullptr;
    EXPECT_EQ(clpt_renderer_create(ctx, scene, clpt_test::api_fixture().device, &rs, &r), CLPT_OK);
    return r;
  }
  // Renders [begin, end) and writes it as a partial; returns the path.
  std::string part(const std::string& name, uint32_t begin, uint32_t end) {
    clpt_renderer r = make();
    EXPECT_EQ(clpt_renderer_set_next_sample(r, begin), CLPT_OK);
    EXPECT_EQ(clpt_renderer_render(r, end - begin), CLPT_OK);
    const std::string path = clpt_test::output_dir() + "/multi_" + name + ".part.exr";
    EXPECT_EQ(clpt_renderer_save_partial(r, scene, "default scene", path.c_str()), CLPT_OK)
        << clpt_renderer_last_error(r);
    clpt_renderer_release(r);
    return path;
  }
};

TEST(PartialFiles, SplitAndMergeIsBitIdentical) {
  CLPT_REQUIRE_API_DEVICE();
  Parts p;
  // The whole: launches [0,4) [4,8) [8,12) [12,16), the film ((S0 + S1) + S2) + S3.
  clpt_renderer whole = p.make();
  ASSERT_EQ(clpt_renderer_render(whole, 16), CLPT_OK);
  std::vector<float> sums(4 * kSize * kSize);
  std::vector<uint32_t> counts(kSize * kSize);
  ASSERT_EQ(clpt_renderer_read_sums(whole, sums.data(), counts.data(), counts.size()), CLPT_OK);
  clpt_renderer_release(whole);
  // Parts: [0,8) (two launches, S0 + S1), then one launch each: the merge adds in index order
  // from zero, ((0 + (S0 + S1)) + S2) + S3, the same additions.
  const std::string a = p.part("a", 0, 8), b = p.part("b", 8, 12), c = p.part("c", 12, 16);
  const std::string out = clpt_test::output_dir() + "/multi_merged.part.exr";
  const char* paths[3] = {c.c_str(), a.c_str(), b.c_str()};  // any order
  clpt_merge_result mr;
  ASSERT_EQ(clpt_partials_merge(p.ctx, paths, 3, out.c_str(), nullptr, &mr), CLPT_OK)
      << clpt_context_last_error(p.ctx);
  EXPECT_EQ(mr.samples, 16u);
  EXPECT_EQ(mr.warning_count, 0u) << mr.warnings;
  const clpt::PartialFilm merged = clpt::load_partial(out);
  ASSERT_EQ(merged.sums.size(), sums.size());
  EXPECT_EQ(std::memcmp(merged.sums.data(), sums.data(), 4 * sums.size()), 0) << "sums not bit-identical";
  EXPECT_EQ(merged.counts, counts);
  ASSERT_EQ(merged.samples.size(), 1u);
  EXPECT_EQ(merged.samples[0].begin, 0u);
  EXPECT_EQ(merged.samples[0].end, 16u);
  EXPECT_EQ(merged.seed, 5u);
  // And to an image file: the mean of those sums.
  const std::string png = clpt_test::output_dir() + "/multi_merged.exr";
  ASSERT_EQ(clpt_partials_merge(p.ctx, paths, 3, png.c_str(), nullptr, nullptr), CLPT_OK);
}

TEST(PartialFiles, OverlapIsAnErrorNamingTheFiles) {
  CLPT_REQUIRE_API_DEVICE();
  Parts p;
  const std::string a = p.part("ov_a", 0, 8), b = p.part("ov_b", 4, 12), c = p.part("ov_c", 16, 20);
  const std::string out = clpt_test::output_dir() + "/multi_overlap.png";
  const char* both[2] = {a.c_str(), b.c_str()};
  EXPECT_EQ(clpt_partials_merge(p.ctx, both, 2, out.c_str(), nullptr, nullptr), CLPT_ERROR_INVALID_ARGUMENT);
  const std::string msg = clpt_context_last_error(p.ctx);
  EXPECT_NE(msg.find("multi_ov_a.part.exr"), std::string::npos) << msg;
  EXPECT_NE(msg.find("multi_ov_b.part.exr"), std::string::npos) << msg;
  EXPECT_NE(msg.find("overlap"), std::string::npos) << msg;
  const char* same[2] = {a.c_str(), a.c_str()};
  EXPECT_EQ(clpt_partials_merge(p.ctx, same, 2, out.c_str(), nullptr, nullptr), CLPT_ERROR_INVALID_ARGUMENT);
  // A gap is only a warning.
  const char* gap[2] = {c.c_str(), a.c_str()};
  clpt_merge_result mr;
  ASSERT_EQ(clpt_partials_merge(p.ctx, gap, 2, out.c_str(), nullptr, &mr), CLPT_OK) << clpt_context_last_error(p.ctx);
  EXPECT_EQ(mr.samples, 12u);
  EXPECT_EQ(mr.warning_count, 1u);
  EXPECT_NE(std::string(mr.warnings).find("8-16"), std::string::npos) << mr.warnings;
  // Another seed is another image.
  p.rs.seed = 6;
  const std::string d = p.part("ov_d", 8, 12);
  const char* seeds[2] = {a.c_str(), d.c_str()};
  EXPECT_EQ(clpt_partials_merge(p.ctx, seeds, 2, out.c_str(), nullptr, nullptr), CLPT_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(clpt_context_last_error(p.ctx)).find("seed"), std::string::npos);
}

TEST(PartialFiles, BadFilesAreErrorsNamingTheFile) {
  CLPT_REQUIRE_API_DEVICE();
  Parts p;
  // An ordinary EXR is no partial render.
  clpt_renderer r = p.make();
  ASSERT_EQ(clpt_renderer_render(r, 4), CLPT_OK);
  const std::string exr = clpt_test::output_dir() + "/multi_plain.exr";
  ASSERT_EQ(clpt_renderer_save(r, exr.c_str(), nullptr), CLPT_OK);
  clpt_renderer_release(r);
  try {
    clpt::load_partial(exr);
    FAIL() << "an image EXR loaded as a partial";
  } catch (const clpt::Error& e) {
    EXPECT_EQ(e.status(), CLPT_ERROR_PARSE);
    EXPECT_NE(std::string(e.what()).find("multi_plain.exr"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("clptVersion"), std::string::npos) << e.what();
  }
  const std::string missing = clpt_test::output_dir() + "/multi_no_such.part.exr";
  try {
    clpt::load_partial(missing);
    FAIL();
  } catch (const clpt::Error& e) {
    EXPECT_EQ(e.status(), CLPT_ERROR_IO);
  }
  EXPECT_THROW(clpt::parse_ranges("0-4,3-8", "t"), clpt::Error);
  EXPECT_THROW(clpt::parse_ranges("8-4", "t"), clpt::Error);
  EXPECT_EQ(clpt::format_ranges(clpt::parse_ranges("0-64,128-192", "t")), "0-64,128-192");
}

}  // namespace
