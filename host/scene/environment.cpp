// host/scene/environment — equirectangular HDRI loading and its sampling distribution.
#include "scene/environment.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <system_error>

#include <stb/stb_image.h>

#include "core/error.h"
#include "film/film.h"

namespace clpt {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<unsigned char> read_bytes(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f)
    fail(CLPT_ERROR_IO, path + ": cannot open environment map: " + std::generic_category().message(errno));
  std::vector<unsigned char> bytes;
  unsigned char buf[1 << 16];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) bytes.insert(bytes.end(), buf, buf + n);
  const bool bad = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (bad) fail(CLPT_ERROR_IO, path + ": cannot read environment map: " + std::generic_category().message(err));
  return bytes;
}

void check_size(const std::string& name, uint64_t w, uint64_t h) {
  if (w == 0 || h == 0 || w > kMaxEnvironmentSide || h > kMaxEnvironmentSide || w * h > kMaxEnvironmentTexels)
    fail(CLPT_ERROR_INVALID_SCENE, name + ": environment map of " + std::to_string(w) + " x " +
                                       std::to_string(h) + " texels is outside 1…" +
                                       std::to_string(kMaxEnvironmentSide) + " a side / " +
                                       std::to_string(kMaxEnvironmentTexels) + " texels");
}

double luminance(double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }

// Marginal/conditional CDFs ∝ luminance × sin θ and each texel's density per unit (u, t), the
// latter computed from the stored float CDFs so it is exactly the density the kernel samples.
void build_distribution(Environment* env) {
  const uint32_t w = env->width, h = env->height;
  env->cdf.assign(size_t(h + 1) + size_t(h) * (w + 1), 0.0f);
  float* marginal = env->cdf.data();
  std::vector<double> row_sum(h, 0.0);
  std::vector<double> prefix(w + 1);
  for (uint32_t y = 0; y < h; ++y) {
    const double sin_theta = std::sin(kPi * (y + 0.5) / h);
    float* cond = env->cdf.data() + (h + 1) + size_t(y) * (w + 1);
    prefix[0] = 0.0;
    for (uint32_t x = 0; x < w; ++x) {
      const clpt_float4& t = env->texels[size_t(y) * w + x];
      prefix[x + 1] = prefix[x] + luminance(t.x, t.y, t.z) * sin_theta;
    }
    row_sum[y] = prefix[w];
    for (uint32_t x = 0; x <= w; ++x)
      cond[x] = row_sum[y] > 0.0 ? float(prefix[x] / row_sum[y]) : float(double(x) / w);
    cond[w] = 1.0f;
  }
  double total = 0.0;
  for (double r : row_sum) total += r;
  double acc = 0.0;
  marginal[0] = 0.0f;
  for (uint32_t y = 0; y < h; ++y) {
    acc += row_sum[y];
    marginal[y + 1] = total > 0.0 ? float(acc / total) : float(double(y + 1) / h);
  }
  marginal[h] = 1.0f;
  for (uint32_t y = 0; y < h; ++y) {
    const float* cond = env->cdf.data() + (h + 1) + size_t(y) * (w + 1);
    const double py = (double(marginal[y + 1]) - double(marginal[y])) * h;
    for (uint32_t x = 0; x < w; ++x)
      env->texels[size_t(y) * w + x].w = float(py * (double(cond[x + 1]) - double(cond[x])) * w);
  }
}

}  // namespace

glm::dvec3 environment_direction(double u, double t) {
  const double theta = kPi * t, phi = 2.0 * kPi * (u - 0.5);
  return glm::dvec3(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
}

glm::dvec2 environment_uv(const glm::dvec3& d) {
  double u = 0.5 + std::atan2(d.z, d.x) / (2.0 * kPi);
  u -= std::floor(u);
  return glm::dvec2(u, std::acos(std::clamp(d.y, -1.0, 1.0)) / kPi);
}

Environment make_environment(uint32_t width, uint32_t height, const std::vector<float>& rgb,
                             const std::string& name) {
  check_size(name, width, height);
  if (rgb.size() != size_t(width) * height * 3)
    fail(CLPT_ERROR_INTERNAL, name + ": environment texel count does not match its size");
  Environment env;
  env.name = name;
  env.width = width;
  env.height = height;
  env.texels.resize(size_t(width) * height);
  for (size_t i = 0; i < env.texels.size(); ++i) {
    float c[3];
    bool replaced = false;
    for (int k = 0; k < 3; ++k) {
      c[k] = rgb[3 * i + size_t(k)];
      if (!(c[k] >= 0.0f) || !std::isfinite(c[k])) c[k] = 0.0f, replaced = true;
    }
    env.replaced_texels += replaced ? 1 : 0;
    env.texels[i] = clpt_float4{c[0], c[1], c[2], 0.0f};
  }
  if (env.replaced_texels > 0)
    env.warnings.push_back(name + ": " + std::to_string(env.replaced_texels) +
                           " texel(s) with NaN, infinite or negative values set to black");
  if (width != 2 * height)
    env.warnings.push_back(name + ": " + std::to_string(width) + " x " + std::to_string(height) +
                           " is not 2:1; used as an equirectangular map all the same");
  build_distribution(&env);
  return env;
}

Environment load_environment(const std::string& path) {
  const std::vector<unsigned char> bytes = read_bytes(path);
  const bool exr = bytes.size() >= 4 && bytes[0] == 0x76 && bytes[1] == 0x2f && bytes[2] == 0x31 && bytes[3] == 0x01;
  const bool hdr = bytes.size() >= 2 && bytes[0] == '#' && bytes[1] == '?';
  std::vector<float> rgb;
  uint32_t w = 0, h = 0;
  if (exr) {
    Image img;
    try {
      img = load_exr(path);  // errors name the path
    } catch (const Error& e) {
      // tinyexr reads no DWAA/DWAB (nor B44) compression, which HDRI sites use a lot.
      const std::string m = e.what();
      if (m.find("compression") == std::string::npos) throw;
      fail(e.status(), m + " (tinyexr reads uncompressed, RLE, ZIP, PIZ and PXR24 EXR files, not DWAA/DWAB or "
                           "B44: convert the map, or use a Radiance .hdr copy)");
    }
    check_size(path, img.width, img.height);
    w = img.width, h = img.height;
    rgb.resize(size_t(w) * h * 3);
    for (size_t i = 0; i < size_t(w) * h; ++i)
      for (int k = 0; k < 3; ++k) rgb[3 * i + size_t(k)] = img.rgba[4 * i + size_t(k)];
  } else if (hdr) {
    if (bytes.size() > size_t(INT32_MAX)) fail(CLPT_ERROR_INVALID_SCENE, path + ": file too large");
    const int len = int(bytes.size());
    int iw = 0, ih = 0, comps = 0;
    if (!stbi_info_from_memory(bytes.data(), len, &iw, &ih, &comps) || !stbi_is_hdr_from_memory(bytes.data(), len))
      fail(CLPT_ERROR_PARSE, path + ": not a readable Radiance .hdr file: " +
                                 (stbi_failure_reason() ? stbi_failure_reason() : "bad header"));
    check_size(path, uint64_t(std::max(iw, 0)), uint64_t(std::max(ih, 0)));
    float* px = stbi_loadf_from_memory(bytes.data(), len, &iw, &ih, &comps, 3);
    if (!px)
      fail(CLPT_ERROR_PARSE, path + ": cannot decode Radiance .hdr: " +
                                 (stbi_failure_reason() ? stbi_failure_reason() : "unknown error"));
    w = uint32_t(iw), h = uint32_t(ih);
    rgb.assign(px, px + size_t(w) * h * 3);
    stbi_image_free(px);
  } else {
    fail(CLPT_ERROR_PARSE, path + ": not an environment map (expected a Radiance .hdr or an OpenEXR .exr file)");
  }
  return make_environment(w, h, rgb, path);
}

}  // namespace clpt
