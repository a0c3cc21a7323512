# ctest runs everything on the PoCL CPU device unless CLPT_TEST_DEVICE says otherwise
# (e.g. CLPT_TEST_DEVICE=nvidia on the GPU machine). Kernel builds are shared between tests through
# clpt's binary cache and PoCL's own cache, both under the build folder.
find_package(GTest REQUIRED)
include(GoogleTest)

set(CLPT_TEST_DEVICE "cpu" CACHE STRING "Device spec the test suite renders on (clpt --device syntax)")
set(CLPT_TEST_CACHE_DIR ${CMAKE_BINARY_DIR}/test-cache)
set(CLPT_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "The project's shared data (scenes/, references/); tests that need it skip when it is absent")
set(CLPT_TEST_ENV
    "CLPT_TEST_DEVICE=${CLPT_TEST_DEVICE}"
    "CLPT_KERNEL_WERROR=1"
    "CLPT_TEST_CACHE_DIR=${CLPT_TEST_CACHE_DIR}/clpt"
    "XDG_CACHE_HOME=${CLPT_TEST_CACHE_DIR}/xdg"
    "POCL_CACHE_DIR=${CLPT_TEST_CACHE_DIR}/pocl")
if(CLPT_SANITIZE)
  # LeakSanitizer reports allocations inside PoCL/LLVM that clpt does not own.
  list(APPEND CLPT_TEST_ENV "ASAN_OPTIONS=detect_leaks=0")
endif()

add_library(clpt_test_util INTERFACE)
target_include_directories(clpt_test_util INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
# tests/test_env.cpp sets CLPT_TEST_ENV's values in each test program (the environment wins): ctest's
# ENVIRONMENT property keeps only a list's first element for tests found by gtest_discover_tests.
target_sources(clpt_test_util INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/test_env.cpp)
target_compile_definitions(clpt_test_util INTERFACE
    CLPT_TEST_DEFAULT_DEVICE="${CLPT_TEST_DEVICE}"
    CLPT_TEST_DEFAULT_CACHE="${CLPT_TEST_CACHE_DIR}"
    CLPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CLPT_SHARED_DIR="${CLPT_SHARED_DIR}"
    CLPT_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")

file(GLOB CLPT_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
foreach(src IN LISTS CLPT_UNIT_TESTS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE clpt_lib clpt_test_util clpt_warnings GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES ENVIRONMENT "CLPT_TEST_DEVICE=${CLPT_TEST_DEVICE}"
                       DISCOVERY_TIMEOUT 60)
endforeach()

# The render and texture tests once more with the other integrator: on the CPU (CI has no GPU) the
# GPUs' default, the wavefront (Wavefront.*, CLPT_PT_WAVEFRONT=1); on another device, e.g.
# CLPT_TEST_DEVICE=nvidia, the single kernel (SingleKernel.*, CLPT_PT_WAVEFRONT=0).
if(CLPT_TEST_DEVICE STREQUAL "cpu")
  set(CLPT_OTHER_INTEGRATOR "Wavefront." "CLPT_PT_WAVEFRONT=1")
else()
  set(CLPT_OTHER_INTEGRATOR "SingleKernel." "CLPT_PT_WAVEFRONT=0")
endif()
list(GET CLPT_OTHER_INTEGRATOR 0 prefix)
list(GET CLPT_OTHER_INTEGRATOR 1 env)
foreach(name test_render test_texture_render)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST TEST_PREFIX "${prefix}"
                       PROPERTIES ENVIRONMENT "${env}" DISCOVERY_TIMEOUT 60)
endforeach()

add_subdirectory(cli)
add_subdirectory(viewer)
add_subdirectory(stress)
if(CLPT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
