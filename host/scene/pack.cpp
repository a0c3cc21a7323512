#include "scene/pack.h"

#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace clpt {
namespace {

float luminance(const glm::vec3& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

clpt_float4 f4(const glm::vec3& v, float w = 0.0f) { return clpt_float4{v.x, v.y, v.z, w}; }

}  // namespace

void build_alias_table(const std::vector<double>& weights, std::vector<EmissiveTriangle>* entries) {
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
    (*entries)[i].pmf = static_cast<float>(weights[i] / total);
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

std::string feature_defines(uint32_t features) {
  std::string d;
  if (features & CLPT_FEATURE_EMISSIVE_TRIANGLES) d += " -DCLPT_HAS_EMISSIVE";
  if (features & CLPT_FEATURE_SUN) d += " -DCLPT_HAS_SUN";
  if (features & CLPT_FEATURE_VERTEX_NORMALS) d += " -DCLPT_HAS_VERTEX_NORMALS";
  return d.empty() ? d : d.substr(1);
}

PackedScene pack_scene(const Scene& scene, const BvhBuildSettings& settings) {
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
  Bvh bvh = build_bvh(bounds, settings);
  out.bvh_build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.nodes = std::move(bvh.nodes);
  out.bvh_depth = bvh.depth;
  out.bvh_sah_cost = bvh.sah_cost;

  // ---- Materials ----
  out.materials.reserve(scene.materials.size());
  for (const SceneMaterial& m : scene.materials) {
    Material d{};
    d.base_color = clpt_float4{m.base_color.x, m.base_color.y, m.base_color.z, m.base_color.w};
    d.emission = f4(m.emission, luminance(m.emission));
    d.metallic = m.metallic;
    d.roughness = m.roughness;
    d.flags = (m.double_sided ? CLPT_MATERIAL_DOUBLE_SIDED : 0u) |
              (d.emission.w > 0.0f ? CLPT_MATERIAL_EMISSIVE : 0u);
    out.materials.push_back(d);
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

  // ---- Vertices ----
  if (!scene.normals.empty()) {
    out.vertices.resize(scene.normals.size());
    for (size_t i = 0; i < scene.normals.size(); ++i) out.vertices[i].normal = f4(scene.normals[i]);
    out.features |= CLPT_FEATURE_VERTEX_NORMALS;
  }

  if (scene.has_sun && luminance(scene.sun.irradiance) > 0.0f) out.features |= CLPT_FEATURE_SUN;
  return out;
}

}  // namespace clpt
