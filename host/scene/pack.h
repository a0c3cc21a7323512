// host/scene/pack — a loaded Scene + its BVH turned into the flat device arrays of the shared
// layout (kernels/shared/layout.h), plus the SceneFeatures that select the kernel's -D options.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "scene/scene.h"
#include "shared/layout.h"

namespace clpt {

struct PackedScene {
  std::vector<BvhNode> nodes;
  std::vector<TriangleGeom> triangles;      // leaf order
  std::vector<TriangleShade> shading;       // leaf order
  std::vector<Vertex> vertices;             // empty when the scene has no vertex normals
  std::vector<Material> materials;
  std::vector<EmissiveTriangle> emitters;   // alias table over emissive triangles
  float emissive_total_power = 0.0f;        // Σ luminance(emission) × area
  uint32_t features = 0;                    // CLPT_FEATURE_* bits
  uint32_t bvh_depth = 0;
  double bvh_build_seconds = 0.0;
  double bvh_sah_cost = 0.0;
};

// Builds the BVH and packs. Throws CLPT_ERROR_INVALID_SCENE for sizes the layout cannot index.
PackedScene pack_scene(const Scene& scene, const BvhBuildSettings& settings = {});

// Walker/Vose alias table for weights (≥ 0, not all 0): fills threshold/alias/pmf of `entries`
// (whose `triangle` fields the caller sets). Exposed for tests.
void build_alias_table(const std::vector<double>& weights, std::vector<EmissiveTriangle>* entries);

// The -D options for the scene's features, e.g. "-DCLPT_HAS_SUN -DCLPT_HAS_EMISSIVE".
std::string feature_defines(uint32_t features);

}  // namespace clpt
