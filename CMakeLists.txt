cmake_minimum_required(VERSION 3.25)
project(clpt VERSION 0.1.0 LANGUAGES C CXX)

# ---- Options ----
option(CLPT_WERROR "Treat host compiler warnings as errors" OFF)
option(CLPT_BUILD_TESTS "Build the test suite" ON)
option(CLPT_BUILD_BENCH "Build the benchmarks (tests/bench)" ON)
option(CLPT_BUILD_VIEWER "Build the GLFW viewer if GLFW is found" ON)
option(CLPT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
set(CLPT_KERNEL_DIR_DEFAULT "" CACHE PATH
    "Developer option: a kernels/ directory compiled in as the default kernel source directory \
(instead of the embedded copies); $CLPT_KERNEL_DIR overrides it at run time")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

add_library(clpt_warnings INTERFACE)
target_compile_options(clpt_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-missing-field-initializers)
if(CLPT_WERROR)
  target_compile_options(clpt_warnings INTERFACE -Werror)
endif()
if(CLPT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- Dependencies: Debian 12 packages only ----
set(CL_TARGET_OPENCL_VERSION 120)
find_package(OpenCL REQUIRED)          # ocl-icd-opencl-dev + opencl-c-headers
find_package(glm REQUIRED)             # libglm-dev
find_package(nlohmann_json REQUIRED)   # nlohmann-json3-dev (tinygltf's JSON)
find_package(TinyGLTF REQUIRED)        # libtinygltf-dev
find_package(tinyexr REQUIRED)         # libtinyexr-dev
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)  # libstb-dev

add_subdirectory(host)

if(CLPT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
