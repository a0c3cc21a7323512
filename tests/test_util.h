// Shared helpers for the test suite: the device the suite runs on (CLPT_TEST_DEVICE, default the
// CPU), a kernel cache shared by all tests (CLPT_TEST_CACHE_DIR), paths to test data.
#pragma once
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "clpt/clpt.h"
#include "device/device.h"

namespace clpt_test {

inline std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v && *v ? v : fallback;
}

inline std::string device_spec() { return env_or("CLPT_TEST_DEVICE", "cpu"); }
inline std::string cache_dir() { return env_or("CLPT_TEST_CACHE_DIR", ""); }
inline std::string shared_dir() { return CLPT_SHARED_DIR; }
inline std::string output_dir() { return CLPT_TEST_OUTPUT_DIR; }

inline bool file_exists(const std::string& path) { return std::ifstream(path).good(); }

// A context using the suite's cache; fails the test if it cannot be made.
inline clpt_context make_context() {
  clpt_context_options o;
  clpt_context_options_default(&o);
  std::string dir = cache_dir();
  o.cache_dir = dir.c_str();
  o.kernel_werror = 1;
  clpt_context ctx = nullptr;
  EXPECT_EQ(clpt_context_create(&o, &ctx), CLPT_OK);
  return ctx;
}

// The index of the suite's device in ctx, or -1 (and the caller skips) when there is none.
inline int32_t test_device_index(clpt_context ctx) {
  uint32_t idx = 0;
  if (clpt_device_select(ctx, device_spec().c_str(), &idx) != CLPT_OK) return -1;
  return static_cast<int32_t>(idx);
}

// The C API side shared by the render tests: one context and the suite's device per test process.
struct ApiFixture {
  clpt_context ctx = nullptr;
  int32_t device = -1;
  ApiFixture() {
    ctx = make_context();
    device = ctx ? test_device_index(ctx) : -1;
  }
  ~ApiFixture() { clpt_context_release(ctx); }
};

inline ApiFixture& api_fixture() {
  static ApiFixture f;
  return f;
}

#define CLPT_REQUIRE_API_DEVICE()        \
  if (clpt_test::api_fixture().device < 0) \
  GTEST_SKIP() << "no OpenCL device matches '" << clpt_test::device_spec() << "'"

// Internal-API side: the suite's device entry (skips the calling test when there is none).
inline bool internal_test_device(clpt::DeviceEntry* out) {
  auto devices = clpt::enumerate_devices();
  if (devices.empty()) return false;
  try {
    *out = devices[clpt::select_device(devices, device_spec())];
    return true;
  } catch (const clpt::Error&) {
    return false;
  }
}

// Builds a kernel file from the embedded sources with the suite's cache and -Werror.
inline cl_program build_test_program(const clpt::DeviceQueue& q, const std::string& root,
                                     const std::string& extra_options = "") {
  clpt::KernelSources sources = clpt::KernelSources::embedded();
  std::string src = sources.preprocess(root);
  clpt::ProgramBuildInfo info;
  return clpt::build_program(q.context(), q.device(), src, "-cl-std=CL1.2 -Werror " + extra_options,
                             cache_dir(), sources, &info);
}

}  // namespace clpt_test
