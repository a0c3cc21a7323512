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
  // Passes of SAH-lowering subtree reinsertion after the build (optimize_bvh); 0: none.
  uint32_t optimize_passes = 0;
};

struct Bvh {
  std::vector<BvhNode> nodes;            // node 0 is the root (see layout.h for the encoding)
  std::vector<uint32_t> triangle_order;  // leaf order → original triangle index
  // Inner-node levels below the root: the largest number of parent→child steps from node 0 to any
  // inner node (0 when node 0 is the only node: no triangles, or a single leaf). The traversal
  // (traverse.cpp, kernels/intersect.cl) pushes a far child only when descending to an inner node,
  // so its stack never holds more than `depth` entries; bvh_stack_size() is that bound, at least 1.
  uint32_t depth = 0;
  // SAH cost normalised by the root box area A: Σ_inner traversal_cost·A(node)/A + Σ_leaves
  // triangle_cost·count·A(leaf)/A, node 0 counted as an inner node (it is always visited).
  double sah_cost = 0.0;
  uint32_t leaf_count = 0;
};

// Entries the traversal stack needs: the kernel's CLPT_BVH_STACK_SIZE must be at least this.
inline uint32_t bvh_stack_size(const Bvh& bvh) { return bvh.depth > 0 ? bvh.depth : 1; }

// Builds over triangle boxes (one per triangle, fewer than 2^31). Single-threaded. Never fails: zero
// triangles gives one root with two empty children; up to max_leaf_size triangles one leaf in
// child[0] of node 0 (child[1] empty). bin_count is clamped to [2, 64], max_leaf_size_hard to at least
// max_leaf_size. max_depth counts inner levels like `depth`: nodes below it split at the object
// median, so `depth` can exceed max_depth by about log2(N / max_leaf_size). A box with a NaN is
// treated as empty (it bounds nothing and its centroid counts as the origin).
Bvh build_bvh(const std::vector<Aabb>& triangle_bounds, const BvhBuildSettings& settings = {});

// build_bvh on its portable code path only (no ISA-specific kernels, which build_bvh picks at run
// time where the CPU has them). The result is bit-identical on every machine; tests compare them.
Bvh build_bvh_portable(const std::vector<Aabb>& triangle_bounds, const BvhBuildSettings& settings = {});

// Lowers the SAH cost of a built tree by moving subtrees (after Bittner, Hapala & Havran 2013):
// up to settings.optimize_passes passes, each moving the subtrees whose removal gains most to where
// they add least box area. The leaves (their triangles, counts and boxes) are kept; the nodes and
// triangle_order are rewritten in depth-first order and depth, leaf_count and sah_cost recomputed.
// The cost never rises. A tree with fewer than two leaves or with NaN or infinite boxes, or one the
// moves would make deeper than both its own depth and settings.max_depth, is left as it was.
// build_bvh and build_bvh_portable call it.
void optimize_bvh(Bvh* bvh, const BvhBuildSettings& settings);

// ---- Host reference traversal (tests) ----
struct HostRay {
  glm::vec3 origin;
  glm::vec3 direction;
  float tmin = 0.0f;
  float tmax = 3.4e38f;
};

// The host form of a RayRecord (layout.h: origin.w = tmin, direction.w = tmax), as the trace
// kernels read it.
inline HostRay host_ray(const RayRecord& r) {
  HostRay h;
  h.origin = glm::vec3(r.origin.x, r.origin.y, r.origin.z);
  h.direction = glm::vec3(r.direction.x, r.direction.y, r.direction.z);
  h.tmin = r.origin.w;
  h.tmax = r.direction.w;
  return h;
}

struct HostHit {
  float t = 0.0f;
  float u = 0.0f, v = 0.0f;              // barycentrics of v1 and v2
  uint32_t triangle = CLPT_INVALID_INDEX; // index into `triangles` (leaf order)
  // A bound on |t − the exact t| of this computed t (pbrt-v4's δt, the conservative-t test's, plus
  // the rounding of the far-origin / huge-direction step back to the caller's ray): another
  // implementation's t for the same hit, rounded differently, lies within twice this of t.
  float t_error = 0.0f;
};

// Watertight ray–triangle test (Woop, Benthin & Wald 2013), float32, the same operations as the
// kernel. Returns true and fills hit when tmin < t < hit->t (hit->t is read as the current tmax).
// Both windings hit; u weighs v1 and v weighs v2: the point is (1 − u − v)·v0 + u·v1 + v·v2.
// Rays with a non-finite origin or direction, a zero direction or !(tmin < tmax) hit nothing, here
// and in the functions below.
bool intersect_triangle(const HostRay& ray, const TriangleGeom& tri, HostHit* hit);

// Closest hit / any hit through the BVH; triangles in leaf order. The closest hit is the smallest
// t of any triangle (bit-identical to brute force and to kernels/intersect.cl); among triangles at
// exactly that t the first visited wins. No hit: triangle = CLPT_INVALID_INDEX, t = ray.tmax.
// `stats`, when given, counts the inner nodes visited and the triangles tested (the kernel's
// traversal makes the same visits: its box and triangle tests are the same operations).
struct TraversalStats {
  uint64_t nodes = 0, triangles = 0;
};
HostHit intersect_closest(const Bvh& bvh, const std::vector<TriangleGeom>& triangles,
                          const HostRay& ray, TraversalStats* stats = nullptr);
bool intersect_any(const Bvh& bvh, const std::vector<TriangleGeom>& triangles, const HostRay& ray,
                   TraversalStats* stats = nullptr);

// Brute force over all triangles (the reference the BVH is tested against).
HostHit intersect_brute_force(const std::vector<TriangleGeom>& triangles, const HostRay& ray);

}  // namespace clpt
