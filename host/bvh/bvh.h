// host/bvh — binned-SAH BVH over triangle bounds, flattened into the shared layout (BvhNode), and a
// host reference traversal used by tests (closest hit, any hit) with the same watertight
// triangle test the kernels use (kernels/intersect.cl).
#pragma once
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "shared/layout.h"

namespace clpt {

struct Aabb {
  glm::vec3 min{1e30f};
  glm::vec3 max{-1e30f};
};

struct BvhBuildSettings {
  int bin_count = 16;            // SAH bins per axis over the centroid bounds (≥ 16 per DESIGN)
  float traversal_cost = 1.0f;   // cost of visiting an inner node, relative to one triangle test
  float triangle_cost = 1.0f;
  uint32_t max_leaf_size = 4;    // leaves are split down to this size…
  uint32_t max_leaf_size_hard = 16;  // …and may stay up to this size when the SAH says a split costs more
  uint32_t max_depth = 64;       // deeper than this, splits fall back to the object median
};

struct Bvh {
  std::vector<BvhNode> nodes;            // node 0 is the root (see layout.h for the encoding)
  std::vector<uint32_t> triangle_order;  // leaf order → original triangle index
  uint32_t depth = 0;                    // inner-node levels below the root (stack bound)
  double sah_cost = 0.0;                 // SAH cost of the tree, normalised by the root area
  uint32_t leaf_count = 0;
};

// Builds over triangle boxes (one per triangle). Single-threaded. Never fails: zero triangles gives
// one root with two empty children.
Bvh build_bvh(const std::vector<Aabb>& triangle_bounds, const BvhBuildSettings& settings = {});

// ---- Host reference traversal (tests) ----
struct HostRay {
  glm::vec3 origin;
  glm::vec3 direction;
  float tmin = 0.0f;
  float tmax = 3.4e38f;
};

struct HostHit {
  float t = 0.0f;
  float u = 0.0f, v = 0.0f;              // barycentrics of v1 and v2
  uint32_t triangle = CLPT_INVALID_INDEX; // index into `triangles` (leaf order)
};

// Watertight ray–triangle test (Woop, Benthin & Wald 2013), float32, the same operations as the
// kernel. Returns true and fills hit when tmin < t < hit->t (hit->t is read as the current tmax).
bool intersect_triangle(const HostRay& ray, const TriangleGeom& tri, HostHit* hit);

// Closest hit / any hit through the BVH; triangles in leaf order.
HostHit intersect_closest(const Bvh& bvh, const std::vector<TriangleGeom>& triangles,
                          const HostRay& ray);
bool intersect_any(const Bvh& bvh, const std::vector<TriangleGeom>& triangles, const HostRay& ray);

// Brute force over all triangles (the reference the BVH is tested against).
HostHit intersect_brute_force(const std::vector<TriangleGeom>& triangles, const HostRay& ray);

}  // namespace clpt
