#include "scene/pack.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <thread>

#include "core/error.h"
#include "scene/mipmap.h"

namespace clpt {
namespace {

float luminance(const glm::vec3& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

clpt_float4 f4(const glm::vec3& v, float w = 0.0f) { return clpt_float4{v.x, v.y, v.z, w}; }

// ---- Octahedral unit vectors (Cigolle et al. 2014, "A Survey of Efficient Representations for
// Independent Unit Vectors"): project onto the octahedron |x| + |y| + |z| = 1, fold the lower half
// over, quantise x and y. The rounding that decodes closest to the input is kept (of the four
// floor/ceil combinations), which halves the worst error of plain rounding. ----

glm::vec2 oct_project(const glm::vec3& n) {
  const float l1 = std::fabs(n.x) + std::fabs(n.y) + std::fabs(n.z);
  glm::vec2 p = l1 > 0.0f ? glm::vec2(n.x, n.y) / l1 : glm::vec2(0.0f);
  if (n.z < 0.0f) {
    const glm::vec2 s(p.x >= 0.0f ? 1.0f : -1.0f, p.y >= 0.0f ? 1.0f : -1.0f);
    p = (1.0f - glm::vec2(std::fabs(p.y), std::fabs(p.x))) * s;
  }
  return p;
}

glm::vec3 oct_unfold(float x, float y) {
  glm::vec3 v(x, y, 1.0f - std::fabs(x) - std::fabs(y));
  const float t = std::max(-v.z, 0.0f);
  v.x += v.x >= 0.0f ? -t : t;
  v.y += v.y >= 0.0f ? -t : t;
  return glm::normalize(v);
}

// Best (qx, qy) with |q| ≤ max per axis for unit n. The candidates are compared by distance in
// double precision: a float dot product near 1 cannot tell them apart.
void oct_quantize(const glm::vec3& n, int max_x, int max_y, int* qx, int* qy) {
  const glm::vec2 p = oct_project(n);
  const float fx = std::floor(p.x * float(max_x)), fy = std::floor(p.y * float(max_y));
  double best = 1e30;
  for (int dx = 0; dx < 2; ++dx)
    for (int dy = 0; dy < 2; ++dy) {
      const int x = std::clamp(int(fx) + dx, -max_x, max_x), y = std::clamp(int(fy) + dy, -max_y, max_y);
      const glm::dvec3 d = glm::dvec3(oct_unfold(float(x) / float(max_x), float(y) / float(max_y))) - glm::dvec3(n);
      const double e = glm::dot(d, d);
      if (e < best) best = e, *qx = x, *qy = y;
    }
}

uint32_t pack_unorm16(float a, float b) {
  auto q = [](float v) { return uint32_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 65535.0f)); };
  return q(a) | q(b) << 16;
}

}  // namespace

uint32_t encode_normal_oct(const glm::vec3& n) {
  int x = 0, y = 0;
  oct_quantize(n, 32767, 32767, &x, &y);
  return (uint32_t(x) & 0xffffu) | (uint32_t(y) & 0xffffu) << 16;
}

glm::vec3 decode_normal_oct(uint32_t v) {
  const float x = float(int16_t(v & 0xffffu)) / 32767.0f, y = float(int16_t(v >> 16)) / 32767.0f;
  return oct_unfold(std::max(x, -1.0f), std::max(y, -1.0f));
}

uint32_t encode_tangent_oct(const glm::vec4& t) {
  int x = 0, y = 0;
  oct_quantize(glm::vec3(t), 32767, 16383, &x, &y);
  return (uint32_t(x) & 0xffffu) | (uint32_t(y) & 0x7fffu) << 16 | (t.w < 0.0f ? 0x80000000u : 0u);
}

glm::vec4 decode_tangent_oct(uint32_t v) {
  const float x = float(int16_t(v & 0xffffu)) / 32767.0f;
  const float y = float(int32_t(v << 1) >> 17) / 16383.0f;
  return glm::vec4(oct_unfold(std::max(x, -1.0f), std::max(y, -1.0f)), (v >> 31) ? -1.0f : 1.0f);
}

bool use_wide_bvh(BvhLayout layout, bool wide_built, bool gpu) {
  if (!wide_built || layout == BvhLayout::Binary) return false;
  return layout == BvhLayout::Wide || !gpu;
}

bool use_wide_bvh(const PackedScene& packed, bool gpu) {
  return use_wide_bvh(packed.bvh_layout, !packed.wide_nodes.empty(), gpu);
}

PackOptions default_pack_options() {
  PackOptions o;
  const char* v = std::getenv("CLPT_ALL_FEATURES");
  o.all_features = v && *v && std::strcmp(v, "0") != 0;
  const char* b = std::getenv("CLPT_BVH");
  const bool binary = b && std::strcmp(b, "binary") == 0, wide = b && std::strcmp(b, "wide") == 0;
  o.wide_bvh = !binary;
  o.bvh_layout = binary ? BvhLayout::Binary : (wide ? BvhLayout::Wide : BvhLayout::Auto);
  const char* c = std::getenv("CLPT_BVH_COLLAPSE");
  if (c && std::strcmp(c, "sah") == 0) o.wide_collapse = WideCollapse::Sah;
  else if (c && std::strcmp(c, "greedy") == 0) o.wide_collapse = WideCollapse::Greedy;
  return o;
}

BvhBuildSettings default_bvh_settings() {
  BvhBuildSettings s;
  if (const char* v = std::getenv("CLPT_BVH_OPTIMIZE"); v && *v) s.optimize_passes = uint32_t(std::max(0, std::atoi(v)));
  return s;
}

namespace {

// Walker/Vose alias table over `weights` into any entry type with threshold, alias and a pmf
// (stored by set_pmf).
template <typename Entry, typename SetPmf>
void build_alias_entries(const std::vector<double>& weights, std::vector<Entry>* entries, SetPmf set_pmf) {
  const size_t n = weights.size();
  double total = 0.0;
  for (double w : weights) total += w;
  if (n == 0 || !(total > 0.0)) fail(CLPT_ERROR_INTERNAL, "alias table over zero total weight");
  // Vose's method: scaled probabilities split into small (< 1) and large (≥ 1) work lists.
  std::vector<double> scaled(n);
  std::vector<uint32_t> small, large;
  for (size_t i = 0; i < n; ++i) {
    scaled[i] = weights[i] * static_cast<double>(n) / total;
    (scaled[i] < 1.0 ? small : large).push_back(static_cast<uint32_t>(i));
    set_pmf(&(*entries)[i], static_cast<float>(weights[i] / total));
  }
  while (!small.empty() && !large.empty()) {
    uint32_t s = small.back();
    small.pop_back();
    uint32_t l = large.back();
    (*entries)[s].threshold = static_cast<float>(scaled[s]);
    (*entries)[s].alias = l;
    scaled[l] = (scaled[l] + scaled[s]) - 1.0;
    if (scaled[l] < 1.0) {
      large.pop_back();
      small.push_back(l);
    }
  }
  // What is left has probability 1 up to rounding.
  for (uint32_t i : large) (*entries)[i].threshold = 1.0f, (*entries)[i].alias = i;
  for (uint32_t i : small) (*entries)[i].threshold = 1.0f, (*entries)[i].alias = i;
}

}  // namespace

void build_alias_table(const std::vector<double>& weights, std::vector<EmissiveTriangle>* entries) {
  build_alias_entries(weights, entries, [](EmissiveTriangle* e, float pmf) { e->pmf = pmf; });
}

std::vector<PunctualLight> pack_punctual_lights(const std::vector<ScenePunctualLight>& lights) {
  std::vector<PunctualLight> out;
  std::vector<double> power;
  constexpr double kPi = 3.14159265358979323846;
  for (const ScenePunctualLight& l : lights) {
    PunctualLight d{};
    d.position = f4(l.position, l.range);
    d.direction = f4(glm::normalize(l.direction));
    d.intensity = f4(l.intensity);
    double solid_angle = 4.0 * kPi;
    if (l.spot) {
      const double ci = std::cos(double(l.inner_cone)), co = std::cos(double(l.outer_cone));
      d.angle_scale = float(1.0 / std::max(1e-3, ci - co));
      d.angle_offset = float(-co * double(d.angle_scale));
      solid_angle = 2.0 * kPi * (1.0 - co);
    } else {
      d.angle_scale = 0.0f;
      d.angle_offset = 1.0f;
    }
    const double p = double(luminance(l.intensity)) * solid_angle;
    if (!(p > 0.0) || !std::isfinite(p)) continue;  // a black light lights nothing
    out.push_back(d);
    power.push_back(p);
  }
  if (!out.empty())
    build_alias_entries(power, &out, [](PunctualLight* e, float pmf) { e->intensity.w = pmf; });
  return out;
}

std::string feature_defines(uint32_t features) {
  static const struct {
    uint32_t bit;
    const char* define;
  } kDefines[] = {
      {CLPT_FEATURE_EMISSIVE_TRIANGLES, "CLPT_HAS_EMISSIVE"},
      {CLPT_FEATURE_SUN, "CLPT_HAS_SUN"},
      {CLPT_FEATURE_VERTEX_NORMALS, "CLPT_HAS_VERTEX_NORMALS"},
      {CLPT_FEATURE_TEXTURES, "CLPT_HAS_TEXTURES"},
      {CLPT_FEATURE_NORMAL_MAPS, "CLPT_HAS_NORMAL_MAPS"},
      {CLPT_FEATURE_VERTEX_COLORS, "CLPT_HAS_VERTEX_COLORS"},
      {CLPT_FEATURE_ALPHA_MASK, "CLPT_HAS_ALPHA_MASK"},
      {CLPT_FEATURE_ALPHA_BLEND, "CLPT_HAS_ALPHA_BLEND"},
      {CLPT_FEATURE_SINGLE_SIDED, "CLPT_HAS_SINGLE_SIDED"},
      {CLPT_FEATURE_TEXCOORD_1, "CLPT_HAS_TEXCOORD_1"},
      {CLPT_FEATURE_ENVIRONMENT, "CLPT_HAS_ENVIRONMENT"},
      {CLPT_FEATURE_PUNCTUAL, "CLPT_HAS_PUNCTUAL"},
      {CLPT_FEATURE_SPECULAR, "CLPT_HAS_SPECULAR"},
      {CLPT_FEATURE_SPECULAR_TEXTURES, "CLPT_HAS_SPECULAR_TEXTURES"},
  };
  std::string d;
  for (const auto& f : kDefines)
    if (features & f.bit) d += std::string(" -D") + f.define;
  return d.empty() ? d : d.substr(1);
}

namespace {

// ---- Textures: the textures that used materials sample, their images' mip chains ----

struct TexturePacking {
  std::vector<uint32_t> device_index;  // scene texture → device texture (UINT32_MAX: unused)
};

uint32_t wrap_bits(Wrap w) {
  return w == Wrap::ClampToEdge ? CLPT_WRAP_CLAMP : w == Wrap::MirroredRepeat ? CLPT_WRAP_MIRROR : CLPT_WRAP_REPEAT;
}

TexturePacking pack_textures(const Scene& scene, const std::vector<char>& used_materials,
                             const PackOptions& options, PackedScene* out) {
  TexturePacking tp;
  tp.device_index.assign(scene.textures.size(), UINT32_MAX);
  // Roles per image: colour (sRGB) and/or data (linear).
  std::vector<uint8_t> roles(scene.images.size(), 0);  // bit 0 colour, bit 1 data
  std::vector<uint32_t> used_textures;
  auto use = [&](const SceneTextureRef& r, bool colour) {
    if (!r.valid()) return;
    const SceneTexture& t = scene.textures[size_t(r.texture)];
    if (t.image >= scene.images.size() || scene.images[t.image].width == 0)
      fail(CLPT_ERROR_INTERNAL, scene.name + ": texture " + std::to_string(r.texture) + " was not decoded");
    roles[t.image] |= colour ? 1 : 2;
    if (tp.device_index[size_t(r.texture)] == UINT32_MAX) {
      tp.device_index[size_t(r.texture)] = uint32_t(used_textures.size());
      used_textures.push_back(uint32_t(r.texture));
    }
  };
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    if (!used_materials[i]) continue;
    const SceneMaterial& m = scene.materials[i];
    use(m.base_color_texture, true);
    use(m.metallic_roughness_texture, false);
    use(m.normal_texture, false);
    use(m.emissive_texture, true);
    use(m.specular_texture, false);
    use(m.specular_color_texture, true);
  }
  // Mip chains of the used images, built in parallel, then concatenated in image order.
  std::vector<uint32_t> images;
  for (size_t i = 0; i < roles.size(); ++i)
    if (roles[i]) images.push_back(uint32_t(i));
  std::vector<std::vector<uint32_t>> texels(images.size());
  std::vector<std::vector<TextureLevel>> levels(images.size());
  {
    std::vector<std::thread> pool;
    const size_t threads =
        std::min<size_t>(images.size(), std::max(1u, std::min(8u, std::thread::hardware_concurrency())));
    std::vector<std::string> errors(threads);
    auto work = [&](size_t w) {
      try {
        for (size_t k = w; k < images.size(); k += threads) {
          const SceneImage& img = scene.images[images[k]];
          append_mip_chain(img, roles[images[k]] == 1, options.max_mip_levels, &texels[k], &levels[k]);
        }
      } catch (const std::bad_alloc&) {
        errors[w] = "out of memory building mip levels";
      }
    };
    for (size_t w = 1; w < threads; ++w) pool.emplace_back(work, w);
    if (threads > 0) work(0);
    for (std::thread& t : pool) t.join();
    for (const std::string& e : errors)
      if (!e.empty()) fail(CLPT_ERROR_OUT_OF_MEMORY, scene.name + ": " + e);
  }
  std::vector<uint32_t> first_level(scene.images.size(), 0), level_count(scene.images.size(), 0);
  uint64_t total = 0;
  for (const auto& t : texels) total += t.size();
  if (total > std::numeric_limits<uint32_t>::max())
    fail(CLPT_ERROR_INVALID_SCENE, scene.name + ": textures need " + std::to_string(total * 4) +
                                       " bytes, more than the device layout indexes (16 GiB)");
  out->texels.reserve(size_t(total));
  for (size_t k = 0; k < images.size(); ++k) {
    const uint32_t base = uint32_t(out->texels.size());
    first_level[images[k]] = uint32_t(out->texture_levels.size());
    level_count[images[k]] = uint32_t(levels[k].size());
    for (TextureLevel l : levels[k]) {
      l.offset += base;
      out->texture_levels.push_back(l);
    }
    out->texels.insert(out->texels.end(), texels[k].begin(), texels[k].end());
    std::vector<uint32_t>().swap(texels[k]);
  }
  for (uint32_t t : used_textures) {
    const SceneTexture& st = scene.textures[t];
    const SceneImage& img = scene.images[st.image];
    Texture d{};
    d.first_level = first_level[st.image];
    d.level_count = level_count[st.image];
    d.flags = (img.bits == 16 ? CLPT_TEXTURE_RGBA16 : 0u) | wrap_bits(st.wrap_s) << CLPT_TEXTURE_WRAP_S_SHIFT |
              wrap_bits(st.wrap_t) << CLPT_TEXTURE_WRAP_T_SHIFT |
              (st.mag_filter == Filter::Nearest ? CLPT_TEXTURE_MAG_NEAREST : 0u) |
              (st.min_filter == Filter::Nearest ? CLPT_TEXTURE_MIN_NEAREST : 0u) |
              (st.mip_filter == MipFilter::None      ? CLPT_MIP_NONE
               : st.mip_filter == MipFilter::Nearest ? CLPT_MIP_NEAREST
                                                     : CLPT_MIP_LINEAR)
                  << CLPT_TEXTURE_MIP_SHIFT;
    d.lod_bias = 0.5f * std::log2(float(img.width) * float(img.height));
    out->textures.push_back(d);
  }
  return tp;
}

TextureRef texture_ref(const SceneTextureRef& r, const TexturePacking& tp) {
  TextureRef d{};
  d.texture = CLPT_INVALID_INDEX;
  d.m00 = 1.0f, d.m11 = 1.0f;
  if (!r.valid()) return d;
  const glm::vec3 a = r.row0(), b = r.row1();
  d.m00 = a.x, d.m01 = a.y, d.m02 = a.z;
  d.m10 = b.x, d.m11 = b.y, d.m12 = b.z;
  d.texture = tp.device_index[size_t(r.texture)];
  d.texcoord = r.texcoord;
  return d;
}

// The dielectric layer of a material (Material.specular): F0 from the IOR,
// ((ior − 1)/(ior + 1))² (ior 0, the specular-glossiness mode of KHR_materials_ior: the limit of
// an infinite IOR, 1), times specularColorFactor; w the specularFactor. In double, so that the
// default ior 1.5 gives exactly the float 0.04f the default kernel uses.
clpt_float4 dielectric_layer(const SceneMaterial& m) {
  const double ior = m.ior;
  const double r = ior == 0.0 ? 1.0 : (ior - 1.0) / (ior + 1.0);
  const double f0 = r * r;
  return clpt_float4{float(f0 * m.specular_color.x), float(f0 * m.specular_color.y),
                     float(f0 * m.specular_color.z), m.specular};
}

}  // namespace

PackedScene pack_scene(const Scene& scene, const BvhBuildSettings& settings, const PackOptions& options) {
  const size_t tri_count = scene.triangles.size();
  if (tri_count >= static_cast<size_t>(std::numeric_limits<int32_t>::max()) ||
      scene.positions.size() >= static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    fail(CLPT_ERROR_INVALID_SCENE, scene.name + ": " + std::to_string(tri_count) +
                                       " triangles exceed what the device layout can index");
  }
  PackedScene out;

  // ---- BVH ----
  std::vector<Aabb> bounds(tri_count);
  for (size_t i = 0; i < tri_count; ++i) {
    const glm::uvec3& t = scene.triangles[i];
    const glm::vec3 &a = scene.positions[t.x], &b = scene.positions[t.y], &c = scene.positions[t.z];
    bounds[i].min = glm::min(a, glm::min(b, c));
    bounds[i].max = glm::max(a, glm::max(b, c));
  }
  auto t0 = std::chrono::steady_clock::now();
  BvhBuildSettings bvh_settings = settings;
  if (options.wide_bvh) bvh_settings.max_leaf_size_hard = std::min<uint32_t>(bvh_settings.max_leaf_size_hard, 24);
  Bvh bvh = build_bvh(bounds, bvh_settings);
  if (options.wide_bvh) {
    // Re-orders the triangles (and bvh's leaves with them) so both BVHs index one set of arrays.
    WideBvh wide = build_wide_bvh(&bvh, bounds, options.wide_children, options.wide_collapse);
    out.wide_nodes = std::move(wide.nodes);
    out.wide_depth = wide.depth;
  }
  out.bvh_layout = options.wide_bvh ? options.bvh_layout : BvhLayout::Binary;
  out.bvh_build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.nodes = std::move(bvh.nodes);
  out.bvh_depth = bvh.depth;
  out.bvh_sah_cost = bvh.sah_cost;

  // ---- Textures and materials ----
  std::vector<char> used_materials(scene.materials.size(), 0);
  for (uint32_t m : scene.triangle_materials) used_materials[m] = 1;
  const TexturePacking tp = pack_textures(scene, used_materials, options, &out);
  out.materials.reserve(scene.materials.size());
  bool textured = false, normal_mapped = false, second_uv = false;
  const clpt_float4 default_layer = dielectric_layer(SceneMaterial{});
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const SceneMaterial& m = scene.materials[i];
    Material d{};
    d.base_color = clpt_float4{m.base_color.x, m.base_color.y, m.base_color.z, m.base_color.w};
    // The sampling weight of an emitter: its factor's luminance, times the mean of its emissive
    // texture (so a mostly black emission map is not sampled as if it glowed everywhere).
    float weight = luminance(m.emission);
    if (m.emissive_texture.valid() && weight > 0.0f)
      weight = float(weight * mean_srgb_luminance(scene.images[scene.textures[size_t(m.emissive_texture.texture)].image]));
    d.emission = f4(m.emission, weight);
    d.metallic = m.metallic;
    d.roughness = m.roughness;
    d.alpha_cutoff = m.alpha_cutoff;
    d.normal_scale = m.normal_scale;
    d.flags = (m.double_sided ? CLPT_MATERIAL_DOUBLE_SIDED : 0u) |
              (d.emission.w > 0.0f ? CLPT_MATERIAL_EMISSIVE : 0u) |
              (m.alpha_mode == AlphaMode::Mask ? CLPT_MATERIAL_ALPHA_MASK : 0u) |
              (m.alpha_mode == AlphaMode::Blend ? CLPT_MATERIAL_ALPHA_BLEND : 0u);
    d.base_color_texture = texture_ref(m.base_color_texture, tp);
    d.metallic_roughness_texture = texture_ref(m.metallic_roughness_texture, tp);
    d.normal_texture = texture_ref(m.normal_texture, tp);
    d.emissive_texture = texture_ref(m.emissive_texture, tp);
    if (!scene.tangents.size()) d.normal_texture.texture = CLPT_INVALID_INDEX;  // no tangents, no map
    d.specular = dielectric_layer(m);
    d.specular_texture = texture_ref(m.specular_texture, tp);
    d.specular_color_texture = texture_ref(m.specular_color_texture, tp);
    out.materials.push_back(d);
    if (!used_materials[i]) continue;
    for (const TextureRef* r : {&d.base_color_texture, &d.metallic_roughness_texture, &d.normal_texture,
                                &d.emissive_texture, &d.specular_texture, &d.specular_color_texture})
      if (r->texture != CLPT_INVALID_INDEX) {
        textured = true;
        second_uv = second_uv || r->texcoord == 1;
      }
    // Only a layer that differs from the default (bit for bit, so ior 1.5 alone is the default)
    // needs the kernel's general dielectric code.
    if (std::memcmp(&d.specular, &default_layer, sizeof(d.specular)) != 0)
      out.features |= CLPT_FEATURE_SPECULAR;
    if (d.specular_texture.texture != CLPT_INVALID_INDEX || d.specular_color_texture.texture != CLPT_INVALID_INDEX)
      out.features |= CLPT_FEATURE_SPECULAR | CLPT_FEATURE_SPECULAR_TEXTURES;
    normal_mapped = normal_mapped || d.normal_texture.texture != CLPT_INVALID_INDEX;
    if (m.alpha_mode == AlphaMode::Mask) out.features |= CLPT_FEATURE_ALPHA_MASK;
    if (m.alpha_mode == AlphaMode::Blend) out.features |= CLPT_FEATURE_ALPHA_BLEND;
    if (!m.double_sided) out.features |= CLPT_FEATURE_SINGLE_SIDED;
  }

  // ---- Triangles in leaf order, emitters ----
  out.triangles.resize(tri_count);
  out.shading.resize(tri_count);
  std::vector<double> emitter_power;
  for (size_t leaf = 0; leaf < tri_count; ++leaf) {
    uint32_t src = bvh.triangle_order[leaf];
    const glm::uvec3& t = scene.triangles[src];
    const glm::vec3 &a = scene.positions[t.x], &b = scene.positions[t.y], &c = scene.positions[t.z];
    out.triangles[leaf] = TriangleGeom{f4(a), f4(b), f4(c)};
    uint32_t mat = scene.triangle_materials[src];
    out.shading[leaf] = TriangleShade{t.x, t.y, t.z, mat};
    const Material& m = out.materials[mat];
    if (m.flags & CLPT_MATERIAL_EMISSIVE) {
      glm::dvec3 e1 = glm::dvec3(b) - glm::dvec3(a), e2 = glm::dvec3(c) - glm::dvec3(a);
      double area = 0.5 * glm::length(glm::cross(e1, e2));
      double power = static_cast<double>(m.emission.w) * area;
      if (power > 0.0 && std::isfinite(power)) {
        EmissiveTriangle e{};
        e.triangle = static_cast<uint32_t>(leaf);
        out.emitters.push_back(e);
        emitter_power.push_back(power);
      }
    }
  }
  if (!out.emitters.empty()) {
    build_alias_table(emitter_power, &out.emitters);
    double total = 0.0;
    for (double p : emitter_power) total += p;
    out.emissive_total_power = static_cast<float>(total);
    out.features |= CLPT_FEATURE_EMISSIVE_TRIANGLES;
  }

  // ---- Per-vertex arrays: only those the kernel will read ----
  const size_t nv = scene.positions.size();
  const bool all = options.all_features;
  if (!scene.normals.empty() || all) {
    out.normals.resize(nv);
    for (size_t i = 0; i < nv; ++i)
      out.normals[i] = encode_normal_oct(scene.normals.empty() ? glm::vec3(0, 0, 1) : scene.normals[i]);
    out.features |= CLPT_FEATURE_VERTEX_NORMALS;
  }
  // The texture code always reads set 0 (zeros where no texture samples it); set 1 only with
  // CLPT_FEATURE_TEXCOORD_1. The loader provides every set a used material samples.
  for (int k = 0; k < 2; ++k) {
    const bool needed = k == 0 ? textured : second_uv;
    if (!(needed || all)) continue;
    out.texcoords[k].assign(2 * nv, 0.0f);
    if (!scene.texcoords[k].empty())
      std::memcpy(out.texcoords[k].data(), scene.texcoords[k].data(), 2 * nv * sizeof(float));
  }
  if (textured) out.features |= CLPT_FEATURE_TEXTURES;
  if (second_uv) out.features |= CLPT_FEATURE_TEXCOORD_1;
  if ((normal_mapped && !scene.tangents.empty()) || all) {
    out.tangents.resize(nv);
    for (size_t i = 0; i < nv; ++i)
      out.tangents[i] = encode_tangent_oct(scene.tangents.empty() ? glm::vec4(1, 0, 0, 1) : scene.tangents[i]);
    if (normal_mapped) out.features |= CLPT_FEATURE_NORMAL_MAPS;
  }
  if (!scene.colors.empty() || all) {
    out.colors.resize(2 * nv);
    for (size_t i = 0; i < nv; ++i) {
      const glm::vec4 c = scene.colors.empty() ? glm::vec4(1.0f) : scene.colors[i];
      out.colors[2 * i] = pack_unorm16(c.x, c.y);
      out.colors[2 * i + 1] = pack_unorm16(c.z, c.w);
    }
    out.features |= CLPT_FEATURE_VERTEX_COLORS;
  }
  if (all) out.features = CLPT_FEATURE_ALL;

  if (scene.has_sun && luminance(scene.sun.irradiance) > 0.0f) out.features |= CLPT_FEATURE_SUN;
  // The environment map is the renderer's (clpt_renderer_set_environment_map), not the scene's:
  // the renderer adds CLPT_FEATURE_ENVIRONMENT when it has one (the all-features kernel has it
  // always and falls back to `background` while no map is set).
  out.punctual_lights = pack_punctual_lights(scene.lights);
  if (!out.punctual_lights.empty()) out.features |= CLPT_FEATURE_PUNCTUAL;
  return out;
}

}  // namespace clpt
