// The suite's environment defaults, set before main() in every test program that links
// clpt_test_util: the device (CLPT_TEST_DEVICE), kernels built with -Werror (CLPT_KERNEL_WERROR),
// clpt's kernel cache shared by all tests (CLPT_TEST_CACHE_DIR) and PoCL's own cache, both under
// the build folder. The environment wins where it sets one. (ctest's ENVIRONMENT property cannot
// carry them to tests found by gtest_discover_tests: CMake passes only a list's first element.)
#include <cstdlib>

namespace {

const bool kSuiteEnvironment = [] {
  setenv("CLPT_TEST_DEVICE", CLPT_TEST_DEFAULT_DEVICE, 0);
  setenv("CLPT_KERNEL_WERROR", "1", 0);
  setenv("CLPT_TEST_CACHE_DIR", CLPT_TEST_DEFAULT_CACHE "/clpt", 0);
  setenv("XDG_CACHE_HOME", CLPT_TEST_DEFAULT_CACHE "/xdg", 0);
  setenv("POCL_CACHE_DIR", CLPT_TEST_DEFAULT_CACHE "/pocl", 0);
  return true;
}();

}  // namespace

#if defined(__SANITIZE_ADDRESS__)
// Under AddressSanitizer (CLPT_SANITIZE): LeakSanitizer would report allocations inside PoCL and
// LLVM that clpt does not own. Read by the sanitizer before main(), so not an environment variable.
extern "C" const char* __asan_default_options() { return "detect_leaks=0"; }
#endif
