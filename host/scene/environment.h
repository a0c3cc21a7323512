// host/scene/environment — an equirectangular HDRI (Radiance .hdr or OpenEXR .exr) as a light:
// loading, validation and the importance-sampling distribution the kernel inverts
// (kernels/light_env.cl describes the orientation convention and the sampling).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "shared/layout.h"

namespace clpt {

struct Environment {
  std::string name;                  // the file (for messages)
  uint32_t width = 0, height = 0;
  // Device form (layout.h): rgb linear radiance, w = sampling density per unit (u, t) of the texel;
  // top row first.
  std::vector<clpt_float4> texels;
  // Marginal CDF over rows (height + 1 values), then one conditional CDF per row (width + 1 each).
  std::vector<float> cdf;
  uint64_t replaced_texels = 0;      // NaN, ±Inf or negative components set to 0 (see warnings)
  std::vector<std::string> warnings;
};

// Largest map accepted: 32768 texels a side and 2^27 texels in all (2 GiB of device texels).
constexpr uint32_t kMaxEnvironmentSide = 32768;
constexpr uint64_t kMaxEnvironmentTexels = uint64_t(1) << 27;

// Loads an equirectangular map, told apart by content: Radiance RGBE ("#?" header, stb_image) or
// OpenEXR (tinyexr via host/film, channels R, G, B or Y). Throws clpt::Error naming the file:
// CLPT_ERROR_IO (missing, unreadable), CLPT_ERROR_PARSE (neither format, truncated, corrupt),
// CLPT_ERROR_INVALID_SCENE (a side of 0 or above kMaxEnvironmentSide, too many texels).
// Non-finite or negative components are replaced by 0 and counted in `replaced_texels` with a
// warning: one bad texel of a photographed map should not stop a render, and no value of it could
// be trusted.
Environment load_environment(const std::string& path);

// The same from linear RGB floats in memory (width × height × 3, top row first); `name` is used
// in messages. Validates sizes (CLPT_ERROR_INVALID_SCENE) and replaces bad values as above.
Environment make_environment(uint32_t width, uint32_t height, const std::vector<float>& rgb,
                             const std::string& name);

// Host reference of the kernel's mapping (exposed for tests): map-frame unit direction for
// (u, t) in [0, 1]² (t from the top) and back.
glm::dvec3 environment_direction(double u, double t);
glm::dvec2 environment_uv(const glm::dvec3& direction);

}  // namespace clpt
