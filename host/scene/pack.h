// host/scene/pack — a loaded Scene + its BVH turned into the flat device arrays of the shared
// layout (kernels/shared/layout.h), plus the SceneFeatures that select the kernel's -D options.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "bvh/wide_bvh.h"
#include "scene/scene.h"
#include "shared/layout.h"

namespace clpt {

// Which BVH a renderer traverses. Auto: the compressed 8-wide BVH on CPU devices, the binary one on
// GPUs (measured: on PoCL the wide one renders 1.5-1.6x the samples/s on the DamagedHelmet scenes,
// on an H100 the binary one traces 1.4x the incoherent rays; tests/bench/RESULTS.md).
enum class BvhLayout { Auto, Binary, Wide };

struct PackedScene;
// Whether a renderer on a device of this type traverses the wide BVH (never when none was built).
bool use_wide_bvh(BvhLayout layout, bool wide_built, bool gpu);
bool use_wide_bvh(const PackedScene& packed, bool gpu);

struct PackedScene {
  std::vector<BvhNode> nodes;
  // The compressed 8-wide BVH over the same triangles (empty unless PackOptions::wide_bvh), and which
  // of the two a renderer traverses (use_wide_bvh): -DCLPT_BVH_WIDE with a stack of wide_depth + 1.
  std::vector<WideBvhNode> wide_nodes;
  uint32_t wide_depth = 0;
  BvhLayout bvh_layout = BvhLayout::Auto;
  std::vector<TriangleGeom> triangles;      // leaf order
  std::vector<TriangleShade> shading;       // leaf order
  // Per-vertex arrays (layout.h describes the encodings); each empty when the scene lacks it.
  std::vector<uint32_t> normals;            // octahedral, 1 uint a vertex
  std::vector<uint32_t> tangents;           // octahedral + sign, 1 uint a vertex (normal maps)
  std::vector<float> texcoords[2];          // 2 floats a vertex (TEXCOORD_0 / _1, textures)
  std::vector<uint32_t> colors;             // RGBA unorm16, 2 uints a vertex (COLOR_0)
  std::vector<Material> materials;
  std::vector<Texture> textures;            // the textures used materials sample
  std::vector<TextureLevel> texture_levels;
  std::vector<uint32_t> texels;             // every level of every image, see Texture
  std::vector<EmissiveTriangle> emitters;   // alias table over emissive triangles
  std::vector<PunctualLight> punctual_lights;  // point/spot lights with their alias table (by power)
  float emissive_total_power = 0.0f;        // Σ luminance(emission) × area
  uint32_t features = 0;                    // CLPT_FEATURE_* bits
  uint32_t bvh_depth = 0;
  double bvh_build_seconds = 0.0;
  double bvh_sah_cost = 0.0;
};

struct PackOptions {
  // Every feature bit on and every per-vertex array present (defaults where the scene has none):
  // the "all features" kernel that specialisation is measured against (clpt_bench). The
  // environment variable CLPT_ALL_FEATURES=1 turns it on for scenes loaded through the C API.
  bool all_features = false;
  // Mip levels stored per image (1 = level 0 only). The kernel chooses among them by ray cones.
  uint32_t max_mip_levels = 32;
  // Also build the compressed 8-wide BVH (host/bvh/wide_bvh.h), so renderers may traverse it, and
  // which layout they use. The environment variable CLPT_BVH (binary | wide; unset: auto) sets both
  // for scenes loaded through the C API: binary builds no wide BVH.
  bool wide_bvh = true;
  BvhLayout bvh_layout = BvhLayout::Auto;
  uint32_t wide_children = 8;  // build_wide_bvh's max_children (A/B runs; renderers use 8)
  WideCollapse wide_collapse = WideCollapse::Sah;  // build_wide_bvh's (env CLPT_BVH_COLLAPSE=greedy|sah)
};

// PackOptions{} with all_features from the environment (CLPT_ALL_FEATURES).
PackOptions default_pack_options();

// BvhBuildSettings{} with optimize_passes from the environment (CLPT_BVH_OPTIMIZE=N: N passes of
// subtree reinsertion after the build, optimize_bvh).
BvhBuildSettings default_bvh_settings();

// Builds the BVH and packs. Throws CLPT_ERROR_INVALID_SCENE for sizes the layout cannot index.
PackedScene pack_scene(const Scene& scene, const BvhBuildSettings& settings = default_bvh_settings(),
                       const PackOptions& options = default_pack_options());

// Octahedral encodings of layout.h (exposed for tests): a unit vector in 2 × 16-bit snorm, and a
// tangent (unit xyz, sign w) in 16 + 15 bits plus the sign bit.
uint32_t encode_normal_oct(const glm::vec3& n);
glm::vec3 decode_normal_oct(uint32_t v);
uint32_t encode_tangent_oct(const glm::vec4& t);
glm::vec4 decode_tangent_oct(uint32_t v);

// Walker/Vose alias table for weights (≥ 0, not all 0): fills threshold/alias/pmf of `entries`
// (whose `triangle` fields the caller sets). Exposed for tests.
void build_alias_table(const std::vector<double>& weights, std::vector<EmissiveTriangle>* entries);

// Point/spot lights in the device layout, lights of zero power dropped, with the alias table ∝
// luminance(intensity) × the solid angle each lights (4π, or 2π (1 − cos outer) for a spot).
std::vector<PunctualLight> pack_punctual_lights(const std::vector<ScenePunctualLight>& lights);

// The -D options for the scene's features, e.g. "-DCLPT_HAS_SUN -DCLPT_HAS_EMISSIVE". Textures,
// normal maps, vertex colours, alpha MASK / BLEND, single-sided materials and the second UV set
// each have their own (CLPT_HAS_TEXTURES, …, see layout.h's CLPT_FEATURE_* bits).
std::string feature_defines(uint32_t features);

}  // namespace clpt
