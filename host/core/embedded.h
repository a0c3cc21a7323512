// Files embedded into the binary at build time by cmake/embed_files.cmake.
#pragma once
#include <cstddef>

namespace clpt {

struct EmbeddedFile {
  const char* name;  // path relative to the embedded root, e.g. "shared/layout.h"
  const char* data;  // file bytes (NUL-terminated for convenience; size excludes the NUL)
  size_t size;
};

extern const EmbeddedFile kEmbeddedKernels[];  // kernels/**.cl, kernels/**.h
extern const size_t kEmbeddedKernels_count;
extern const EmbeddedFile kEmbeddedData[];     // host/data/* (the default scene)
extern const size_t kEmbeddedData_count;

}  // namespace clpt
