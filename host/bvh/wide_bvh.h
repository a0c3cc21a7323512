// host/bvh/wide_bvh — the compressed 8-wide BVH (Ylitie, Karras & Laine 2017) of layout.h's
// WideBvhNode, collapsed from the binary BVH, with a host traversal for tests.
#pragma once
#include <cstdint>
#include <vector>

#include "bvh/bvh.h"

namespace clpt {

struct WideBvh {
  std::vector<WideBvhNode> nodes;        // node 0 is the root
  std::vector<uint32_t> triangle_order;  // wide leaf order → original triangle index
  // Inner levels below the root, as Bvh::depth: the traversal's stack holds at most this many
  // entries (kernels/intersect.cl), so CLPT_BVH_STACK_SIZE ≥ max(depth, 1).
  uint32_t depth = 0;
  uint32_t leaf_count = 0;  // leaf slots (1–3 triangles each)
};

// Collapses `bvh` (built by build_bvh over `triangle_bounds`, original triangle order) into wide
// nodes, greedily: a node starts from a binary node's children and repeatedly opens the inner child
// of largest surface area while the result fits in 8 slots. A binary leaf becomes ceil(count / 3)
// leaf slots with their own (tighter) boxes; a leaf that does not fit a node's free slots gets a wide
// node of its own. Slots are assigned by direction octant (nearest first, see layout.h).
// Every node's leaf triangles must be contiguous, so the wide BVH re-orders the triangles; `bvh`'s
// leaf indices and triangle_order are rewritten to the same order, so that both BVHs index the same
// triangle arrays (binary leaves stay contiguous: each lies in one wide node). Binary leaves may
// hold at most 24 triangles (BvhBuildSettings::max_leaf_size_hard ≤ 24); more throws
// std::invalid_argument.
// max_children (2…8) caps a node's occupied slots, for A/B runs of narrower nodes in the same
// encoding (a traversal that skips empty slots then tests fewer boxes per visit); a binary leaf that
// needs more slots than that still gets a node of its own, with up to 8.
// collapse: Greedy (above), or Sah (the default): which binary descendants become a node's slots is chosen by
// dynamic programming over the binary tree to minimise the wide tree's SAH cost (Ylitie, Karras &
// Laine 2017, section 3: C = Σ A(node)·c_node over wide nodes + Σ A(leaf)·c_tri·triangles, with
// c_node = 1, c_tri = 0.3), binary leaves kept whole as in the greedy collapse.
enum class WideCollapse { Greedy, Sah };
WideBvh build_wide_bvh(Bvh* bvh, const std::vector<Aabb>& triangle_bounds, uint32_t max_children = 8,
                       WideCollapse collapse = WideCollapse::Sah);

// Child `slot`'s box decoded exactly as the kernel decodes it (p + q·2^e in float), false for an
// empty slot. Exposed for tests (the decoded box must contain the subtree).
bool wide_child_box(const WideBvhNode& node, uint32_t slot, Aabb* box);

// Host reference traversal of the wide BVH (tests), triangles in the wide leaf order: the closest
// hit is the smallest t of any triangle, as intersect_closest's (bit-identical t; an exact tie in t
// may go to another triangle). `stats` counts wide nodes visited and triangles tested.
HostHit intersect_closest_wide(const WideBvh& bvh, const std::vector<TriangleGeom>& triangles,
                               const HostRay& ray, TraversalStats* stats = nullptr);
bool intersect_any_wide(const WideBvh& bvh, const std::vector<TriangleGeom>& triangles, const HostRay& ray,
                        TraversalStats* stats = nullptr);

}  // namespace clpt
