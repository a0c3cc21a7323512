// The compressed 8-wide BVH (host/bvh/wide_bvh.h): build invariants (every triangle once, decoded
// child boxes containing their subtrees, slot encoding, depth = the stack bound), the binary BVH
// still valid after the shared re-ordering, and the host wide traversal against brute force
// (bit-identical t) on generated meshes, far origins and hostile rays included.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "bvh/bvh.h"
#include "bvh/wide_bvh.h"

namespace {

using clpt::Aabb;
using clpt::Bvh;
using clpt::HostHit;
using clpt::HostRay;
using clpt::WideBvh;
using Tris = std::vector<TriangleGeom>;

clpt_float4 f4(glm::vec3 p) { return clpt_float4{p.x, p.y, p.z, 0.0f}; }
glm::vec3 v3(const clpt_float4& p) { return {p.x, p.y, p.z}; }

// A closed UV sphere with shared vertices (every shared edge bit-identical in both triangles).
Tris uv_sphere(glm::vec3 c, float r, int rings, int segments) {
  std::vector<glm::vec3> v;
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const float th = 3.14159265f * float(i) / float(rings), ph = 6.2831853f * float(j) / float(segments);
      const float st = (i == 0 || i == rings) ? 0.0f : std::sin(th);  // poles exactly one point
      const float ct = i == 0 ? 1.0f : (i == rings ? -1.0f : std::cos(th));
      v.push_back(c + r * glm::vec3(st * std::cos(ph), ct, st * std::sin(ph)));
    }
  Tris t;
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const int a = i * segments + j, b = i * segments + (j + 1) % segments, cc = a + segments,
                d = b + segments;
      if (i > 0) t.push_back({f4(v[size_t(a)]), f4(v[size_t(b)]), f4(v[size_t(d)])});
      if (i < rings - 1) t.push_back({f4(v[size_t(a)]), f4(v[size_t(d)]), f4(v[size_t(cc)])});
    }
  return t;
}

// Random triangles in a box, some of them degenerate (zero area, slivers) or axis-flat.
Tris soup(size_t n, uint32_t seed, glm::vec3 offset = glm::vec3(0.0f), float scale = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Tris t;
  for (size_t i = 0; i < n; ++i) {
    glm::vec3 a(u(rng), u(rng), u(rng)), b = a + 0.1f * glm::vec3(u(rng), u(rng), u(rng)),
        c = a + 0.1f * glm::vec3(u(rng), u(rng), u(rng));
    if (i % 17 == 0) c = b;                 // zero area
    if (i % 13 == 0) b.y = c.y = a.y;       // flat in y
    if (i % 29 == 0) c = a + 1e-7f * (b - a);  // sliver
    t.push_back({f4(offset + scale * a), f4(offset + scale * b), f4(offset + scale * c)});
  }
  return t;
}

std::vector<Aabb> bounds_of(const Tris& t) {
  std::vector<Aabb> b(t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    b[i].min = glm::min(v3(t[i].v0), glm::min(v3(t[i].v1), v3(t[i].v2)));
    b[i].max = glm::max(v3(t[i].v0), glm::max(v3(t[i].v1), v3(t[i].v2)));
  }
  return b;
}

struct Built {
  Bvh bvh;
  WideBvh wide;
  Tris tris;  // in the (shared) leaf order
};

Built build(const Tris& original, const clpt::BvhBuildSettings& settings = {}, uint32_t max_children = 8,
            clpt::WideCollapse collapse = clpt::WideCollapse::Sah) {
  Built b;
  const std::vector<Aabb> bounds = bounds_of(original);
  b.bvh = clpt::build_bvh(bounds, settings);
  b.wide = clpt::build_wide_bvh(&b.bvh, bounds, max_children, collapse);
  for (uint32_t i : b.wide.triangle_order) b.tris.push_back(original[i]);
  return b;
}

uint32_t meta_of(const WideBvhNode& n, uint32_t s) { return ((s < 4 ? n.meta_lo : n.meta_hi) >> (8 * (s & 3))) & 0xffu; }

bool contains(const Aabb& outer, const Aabb& inner) {
  return outer.min.x <= inner.min.x && outer.min.y <= inner.min.y && outer.min.z <= inner.min.z &&
         outer.max.x >= inner.max.x && outer.max.y >= inner.max.y && outer.max.z >= inner.max.z;
}

// Walks the wide tree: every decoded child box contains all triangles below it; returns the triangle
// count of the subtree and checks that each triangle is referenced exactly once.
uint32_t check_subtree(const Built& b, uint32_t node, uint32_t level, std::vector<int>* seen, uint32_t* max_level) {
  const WideBvhNode& n = b.wide.nodes[node];
  *max_level = std::max(*max_level, level);
  const uint32_t imask = n.exps_imask >> 24;
  uint32_t total = 0, inner_seen = 0;
  for (uint32_t s = 0; s < 8; ++s) {
    const uint32_t m = meta_of(n, s);
    Aabb box;
    EXPECT_EQ(clpt::wide_child_box(n, s, &box), m != 0);
    if (m == 0) {
      EXPECT_FALSE(imask & (1u << s)) << "empty slot marked inner";
      continue;
    }
    const uint32_t low = m & 0x1fu;
    if (low >= 24) {
      EXPECT_EQ(low, 24u + s);
      EXPECT_EQ(m >> 5, 1u);
      EXPECT_TRUE(imask & (1u << s));
      const uint32_t child = n.child_base + uint32_t(__builtin_popcount(imask & ((1u << s) - 1u)));
      EXPECT_EQ(child, n.child_base + inner_seen);
      ++inner_seen;
      EXPECT_LT(child, b.wide.nodes.size());
      if (child >= b.wide.nodes.size()) continue;
      // The child's own children all lie in this box.
      const WideBvhNode& c = b.wide.nodes[child];
      for (uint32_t cs = 0; cs < 8; ++cs) {
        Aabb cb;
        if (clpt::wide_child_box(c, cs, &cb) && (meta_of(c, cs) & 0x1fu) < 24) {
          const uint32_t cm = meta_of(c, cs), count = uint32_t(__builtin_popcount(cm >> 5));
          for (uint32_t k = 0; k < count; ++k) {
            const Aabb tb = bounds_of({b.tris[c.triangle_base + (cm & 0x1fu) + k]})[0];
            EXPECT_TRUE(contains(box, tb)) << "a triangle two levels down lies outside its ancestor's box";
          }
        }
      }
      total += check_subtree(b, child, level + 1, seen, max_level);
    } else {
      EXPECT_FALSE(imask & (1u << s)) << "leaf slot marked inner";
      const uint32_t unary = m >> 5;
      EXPECT_TRUE(unary == 1 || unary == 3 || unary == 7) << "triangle count not unary: " << unary;
      const uint32_t count = uint32_t(__builtin_popcount(unary));
      EXPECT_LE(low + count, 24u);
      for (uint32_t k = 0; k < count; ++k) {
        const uint32_t t = n.triangle_base + low + k;
        EXPECT_LT(t, b.tris.size());
        if (t >= b.tris.size()) continue;
        ++(*seen)[t];
        const Aabb tb = bounds_of({b.tris[t]})[0];
        EXPECT_TRUE(contains(box, tb)) << "triangle " << t << " outside its decoded leaf box";
      }
      total += count;
    }
  }
  return total;
}

// The greedy collapse never makes the tree deeper than the binary one. The SAH collapse (the
// default) and nodes capped below 8 children (max_children) may give a binary leaf a wide node of
// its own (a wrapped leaf) where an 8-wide greedy node would hold it: at most one level deeper,
// since wrapped leaves are leaves.
void check_invariants(const Built& b, bool greedy = false) {
  ASSERT_GE(b.wide.nodes.size(), 2u);
  // A permutation of the original triangles.
  std::vector<uint32_t> order = b.wide.triangle_order;
  std::sort(order.begin(), order.end());
  for (uint32_t i = 0; i < order.size(); ++i) ASSERT_EQ(order[i], i);
  EXPECT_EQ(b.bvh.triangle_order, b.wide.triangle_order);
  std::vector<int> seen(b.tris.size(), 0);
  uint32_t max_level = 0;
  const uint32_t total = check_subtree(b, 1, 0, &seen, &max_level);
  EXPECT_EQ(total, b.tris.size());
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], 1) << "triangle " << i;
  EXPECT_EQ(max_level, b.wide.depth);
  EXPECT_LE(b.wide.depth, std::max(b.bvh.depth, 1u) + (greedy ? 0u : 1u))
      << (greedy ? "the greedy collapse never deepens the tree" : "only wrapped leaves add a level");
}

std::vector<HostRay> rays_for(const Tris& t, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (const TriangleGeom& g : t)
    for (auto v : {g.v0, g.v1, g.v2}) lo = glm::min(lo, v3(v)), hi = glm::max(hi, v3(v));
  const glm::vec3 ext = hi - lo;
  std::vector<HostRay> rays;
  for (size_t i = 0; i < n; ++i) {
    HostRay r;
    r.origin = lo - 0.25f * ext + 1.5f * ext * glm::vec3(u(rng), u(rng), u(rng));
    if (i % 2 == 0 && !t.empty()) {
      const TriangleGeom& g = t[rng() % t.size()];
      float a = u(rng), b = u(rng);
      if (a + b > 1.0f) a = 1.0f - a, b = 1.0f - b;
      const glm::vec3 p = v3(g.v0) + a * (v3(g.v1) - v3(g.v0)) + b * (v3(g.v2) - v3(g.v0));
      r.direction = p - r.origin;
    } else {
      r.direction = glm::vec3(u(rng), u(rng), u(rng)) * 2.0f - 1.0f;
    }
    if (i % 7 == 3) r.tmax = 0.5f * glm::length(ext);
    if (i % 11 == 5) r.tmin = 0.1f * glm::length(ext);
    if (i % 101 == 7) r.origin = r.origin + 1e9f * glm::normalize(-r.direction);  // far origin
    rays.push_back(r);
  }
  const float nan = std::nanf(""), inf = INFINITY;
  for (glm::vec3 d : {glm::vec3(nan), glm::vec3(0.0f), glm::vec3(inf, 1, 0), glm::vec3(1e30f, 1e-30f, 0)}) {
    HostRay r;
    r.origin = lo;
    r.direction = d;
    rays.push_back(r);
  }
  return rays;
}

// Closest hits (t bit for bit, triangle up to exact ties) and any-hit of the wide traversal against
// brute force and the re-ordered binary BVH.
// expect_hits: the ray set should hit often and rarely tie (false for tiny or collapsed meshes).
void check_traversal(const Built& b, size_t n, uint32_t seed, bool expect_hits = true) {
  size_t hits = 0, ties = 0;
  clpt::TraversalStats ws, bs;
  for (const HostRay& r : rays_for(b.tris, n, seed)) {
    const HostHit ref = clpt::intersect_brute_force(b.tris, r);
    const HostHit bin = clpt::intersect_closest(b.bvh, b.tris, r, &bs);
    const HostHit w = clpt::intersect_closest_wide(b.wide, b.tris, r, &ws);
    ASSERT_EQ(w.triangle != CLPT_INVALID_INDEX, ref.triangle != CLPT_INVALID_INDEX);
    ASSERT_EQ(bin.triangle != CLPT_INVALID_INDEX, ref.triangle != CLPT_INVALID_INDEX) << "binary BVH after re-ordering";
    EXPECT_EQ(clpt::intersect_any_wide(b.wide, b.tris, r), ref.triangle != CLPT_INVALID_INDEX);
    if (ref.triangle == CLPT_INVALID_INDEX) continue;
    ++hits;
    ASSERT_EQ(std::memcmp(&w.t, &ref.t, 4), 0) << "t " << w.t << " vs brute force " << ref.t;
    ASSERT_EQ(std::memcmp(&bin.t, &ref.t, 4), 0);
    if (w.triangle != ref.triangle) ++ties;
  }
  if (expect_hits) {
    EXPECT_GT(hits, n / 4);
    EXPECT_LT(ties, n / 50);
  }
  std::printf("%zu triangles: wide %zu nodes depth %u, binary %zu nodes depth %u; per ray: wide %.2f nodes %.2f "
              "triangles, binary %.2f nodes %.2f triangles\n",
              b.tris.size(), b.wide.nodes.size(), b.wide.depth, b.bvh.nodes.size(), b.bvh.depth,
              double(ws.nodes) / double(n), double(ws.triangles) / double(n), double(bs.nodes) / double(n),
              double(bs.triangles) / double(n));
}

TEST(WideBvh, EmptyAndTinyScenes) {
  for (size_t n : {0u, 1u, 2u, 3u, 4u, 5u, 9u, 25u}) {
    Built b = build(soup(n, 3));
    check_invariants(b);
    check_traversal(b, 400, 11, n > 20);
    if (n == 0) {
      EXPECT_EQ(b.wide.nodes[1].meta_lo | b.wide.nodes[1].meta_hi, 0u);
      HostRay r;
      r.origin = glm::vec3(0.0f);
      r.direction = glm::vec3(0, 0, 1);
      EXPECT_EQ(clpt::intersect_closest_wide(b.wide, b.tris, r).triangle, CLPT_INVALID_INDEX);
    }
  }
}

TEST(WideBvh, InvariantsAndTraversalOnSpheresAndSoup) {
  Tris spheres = uv_sphere(glm::vec3(0.0f), 1.0f, 24, 48);
  for (const TriangleGeom& t : uv_sphere(glm::vec3(1.5f, 0.3f, -0.2f), 0.6f, 16, 32)) spheres.push_back(t);
  Built a = build(spheres);
  check_invariants(a);
  check_traversal(a, 20000, 1);
  Built s = build(soup(5000, 7));
  check_invariants(s);
  check_traversal(s, 20000, 2);
}

// The wide tree collapsed from a binary tree whose subtrees were moved (optimize_bvh) holds the same
// invariants and traces exactly.
TEST(WideBvh, CollapsesAnOptimisedBinaryTree) {
  clpt::BvhBuildSettings s;
  s.max_leaf_size_hard = 24;
  s.optimize_passes = 4;
  Built b = build(soup(5000, 11), s);
  check_invariants(b);
  check_traversal(b, 20000, 3);
}

// Narrower nodes in the same encoding (max_children, for A/B runs): every node but a wrapped leaf's
// holds at most that many occupied slots, the invariants hold and the traversal is still exact.
TEST(WideBvh, MaxChildrenCapsTheOccupiedSlots) {
  Tris spheres = uv_sphere(glm::vec3(0.0f), 1.0f, 24, 48);
  for (const TriangleGeom& t : soup(3000, 5)) spheres.push_back(t);
  for (uint32_t k : {2u, 4u, 6u}) {
    Built b = build(spheres, {}, k);
    check_invariants(b);
    check_traversal(b, 5000, 3);
    size_t over = 0, inner_nodes = 0;
    for (size_t i = 1; i < b.wide.nodes.size(); ++i) {
      const WideBvhNode& n = b.wide.nodes[i];
      uint32_t occupied = 0, inner = 0;
      for (uint32_t s = 0; s < 8; ++s) occupied += meta_of(n, s) != 0;
      inner = uint32_t(__builtin_popcount(n.exps_imask >> 24));
      inner_nodes += inner > 0;
      // A node with an inner child came from a binary inner node: capped. Leaf-only nodes may be
      // wrapped leaves (up to 8 slots).
      over += inner > 0 && occupied > k;
    }
    EXPECT_EQ(over, 0u) << "nodes with an inner child and more than " << k << " occupied slots";
    EXPECT_GT(inner_nodes, 0u);
  }
  Tris one = soup(10, 1);
  const std::vector<Aabb> bounds = bounds_of(one);
  Bvh bvh = clpt::build_bvh(bounds);
  EXPECT_THROW(clpt::build_wide_bvh(&bvh, bounds, 1), std::invalid_argument);
  EXPECT_THROW(clpt::build_wide_bvh(&bvh, bounds, 9), std::invalid_argument);
}

float half_area_of(const Aabb& b) {
  const glm::vec3 e = glm::max(b.max - b.min, glm::vec3(0.0f));
  return e.x * e.y + e.y * e.z + e.z * e.x;
}

// The wide tree's SAH cost from its decoded boxes, with the collapse's constants: each inner slot
// (a node visit) costs its box's area, each leaf slot 0.3 × its triangles × its box's area.
double wide_sah_cost(const WideBvh& w) {
  double cost = 0.0;
  for (size_t i = 1; i < w.nodes.size(); ++i) {
    const WideBvhNode& n = w.nodes[i];
    for (uint32_t s = 0; s < 8; ++s) {
      const uint32_t m = meta_of(n, s);
      Aabb box;
      if (m == 0 || !clpt::wide_child_box(n, s, &box)) continue;
      if (n.exps_imask >> 24 & (1u << s)) cost += half_area_of(box);
      else cost += 0.3 * half_area_of(box) * __builtin_popcount(m >> 5);
    }
  }
  return cost;
}

// The SAH-optimal collapse (WideCollapse::Sah): the same invariants and exact traversal as the
// greedy one, a wide tree of no higher SAH cost, and no more node visits per ray on these scenes.
TEST(WideBvh, SahCollapseIsExactAndNoCostlier) {
  Tris spheres = uv_sphere(glm::vec3(0.0f), 1.0f, 24, 48);
  for (const TriangleGeom& t : uv_sphere(glm::vec3(1.5f, 0.3f, -0.2f), 0.6f, 16, 32)) spheres.push_back(t);
  for (const Tris& tris : {spheres, soup(5000, 7)}) {
    Built g = build(tris, {}, 8, clpt::WideCollapse::Greedy);
    Built s = build(tris, {}, 8, clpt::WideCollapse::Sah);
    check_invariants(g, true);
    check_traversal(g, 4000, 4);
    check_invariants(s);
    check_traversal(s, 4000, 4);
    const double cg = wide_sah_cost(g.wide), cs = wide_sah_cost(s.wide);
    clpt::TraversalStats wg, ws;
    const std::vector<HostRay> rays = rays_for(tris, 20000, 5);  // one ray set for both trees
    for (const HostRay& r : rays) clpt::intersect_closest_wide(g.wide, g.tris, r, &wg);
    for (const HostRay& r : rays) clpt::intersect_closest_wide(s.wide, s.tris, r, &ws);
    std::printf("%zu triangles: SAH cost greedy %.1f, SAH collapse %.1f; nodes %zu / %zu; node visits per ray %.3f / %.3f\n",
                tris.size(), cg, cs, g.wide.nodes.size(), s.wide.nodes.size(), double(wg.nodes) / 20000.0,
                double(ws.nodes) / 20000.0);
    EXPECT_LE(cs, cg * 1.0001);
    EXPECT_LE(ws.nodes, wg.nodes);
  }
}

TEST(WideBvh, LargeLeavesAreSplitOrWrapped) {
  // Leaves of up to 24 triangles: split into slots of ≤ 3, and nodes of their own where they do not fit.
  clpt::BvhBuildSettings big;
  big.max_leaf_size = 16;
  big.max_leaf_size_hard = 24;
  big.triangle_cost = 0.05f;  // the SAH then prefers big leaves
  Built b = build(soup(3000, 5), big);
  uint32_t max_leaf = 0;
  for (const BvhNode& n : b.bvh.nodes)
    for (const BvhChild& c : n.child) max_leaf = std::max(max_leaf, c.index == CLPT_INVALID_INDEX ? 0u : c.count);
  EXPECT_GT(max_leaf, 12u) << "the test needs leaves that cannot share a node";
  check_invariants(b);
  check_traversal(b, 10000, 3);
  clpt::BvhBuildSettings too_big = big;
  too_big.max_leaf_size = too_big.max_leaf_size_hard = 32;
  too_big.triangle_cost = 0.001f;
  const Tris t = soup(200, 9);
  Bvh bvh = clpt::build_bvh(bounds_of(t), too_big);
  EXPECT_THROW(clpt::build_wide_bvh(&bvh, bounds_of(t)), std::invalid_argument);
}

TEST(WideBvh, FarFromTheOriginAndAtExtremeScales) {
  // Quantization is conservative in float arithmetic wherever the grid origin is. Where the offset
  // dwarfs the size (1e7 units off at size 1e-4, below float's ulp there) the triangles collapse
  // and tie; the hits must still be brute force's.
  for (float off : {0.0f, 1e3f, 1e7f})
    for (float scale : {1e-4f, 1.0f, 1e6f}) {
      Built b = build(soup(800, 13, glm::vec3(off, -off, 0.5f * off), scale));
      check_invariants(b);
      check_traversal(b, 3000, 4, off == 0.0f || (scale >= 1.0f && off <= 1e3f));
    }
}

TEST(WideBvh, WatertightAtSharedVerticesOfAClosedSphere) {
  // Rays from inside a closed sphere through each of its vertices (and the edges' midpoints) must hit
  // it: no leak between triangles.
  const Tris t = uv_sphere(glm::vec3(0.2f, -0.1f, 0.3f), 1.0f, 20, 40);
  Built b = build(t);
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  size_t leaks = 0, rays = 0;
  for (const TriangleGeom& g : b.tris)
    for (auto v : {g.v0, g.v1, g.v2})
      for (int k = 0; k < 4; ++k) {
        HostRay r;
        r.origin = glm::vec3(0.2f, -0.1f, 0.3f) + 0.5f * glm::vec3(u(rng), u(rng), u(rng));
        r.direction = (k == 3 ? 0.5f * (v3(g.v0) + v3(g.v1)) : v3(v)) - r.origin;
        ++rays;
        const bool wide_miss = clpt::intersect_closest_wide(b.wide, b.tris, r).triangle == CLPT_INVALID_INDEX;
        const bool brute_miss = clpt::intersect_brute_force(b.tris, r).triangle == CLPT_INVALID_INDEX;
        EXPECT_EQ(wide_miss, brute_miss);
        leaks += wide_miss;
      }
  EXPECT_EQ(leaks, 0u) << "of " << rays << " rays";
}

}  // namespace

// Rays along a coordinate axis (a sun at the zenith, an orthographic camera looking straight down)
// have ±inf reciprocals: they must cost about what any other ray costs, in the wide traversal as
// in the binary one (counted work: nodes + triangles visited).
TEST(WideBvh, AxisAlignedRaysCostWhatOtherRaysCost) {
  Built b = build(soup(20000, 5));
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const glm::vec3 dirs[] = {{0, 1, 0}, {0, -1, 0}, {1, 0, 0}, {0, 0, -1}, {0, 0.6f, 0.8f}};
  const glm::vec3 tilted = glm::normalize(glm::vec3(0.05f, 1.0f, 0.03f));
  for (bool any : {true, false}) {
    clpt::TraversalStats ref_w, ref_b;
    const int n = 2000;
    for (int i = 0; i < n; ++i) {
      HostRay r;
      r.origin = glm::vec3(u(rng), u(rng), u(rng));
      r.direction = tilted;
      if (any) {
        clpt::intersect_any_wide(b.wide, b.tris, r, &ref_w);
        clpt::intersect_any(b.bvh, b.tris, r, &ref_b);
      } else {
        clpt::intersect_closest_wide(b.wide, b.tris, r, &ref_w);
        clpt::intersect_closest(b.bvh, b.tris, r, &ref_b);
      }
    }
    for (const glm::vec3& d : dirs) {
      clpt::TraversalStats w, bin;
      for (int i = 0; i < n; ++i) {
        HostRay r;
        r.origin = glm::vec3(u(rng), u(rng), u(rng));
        r.direction = d;
        if (any) {
          const bool hw = clpt::intersect_any_wide(b.wide, b.tris, r, &w);
          EXPECT_EQ(hw, clpt::intersect_any(b.bvh, b.tris, r, &bin));
        } else {
          const HostHit hw = clpt::intersect_closest_wide(b.wide, b.tris, r, &w);
          const HostHit hb = clpt::intersect_closest(b.bvh, b.tris, r, &bin);
          EXPECT_EQ(hw.t, hb.t);
        }
      }
      const double cost_w = double(w.nodes + w.triangles) / double(ref_w.nodes + ref_w.triangles);
      const double cost_b = double(bin.nodes + bin.triangles) / double(ref_b.nodes + ref_b.triangles);
      std::printf("  %s, direction (%g, %g, %g): work / tilted ray's: wide %.2f, binary %.2f\n",
                  any ? "any hit" : "closest hit", d.x, d.y, d.z, cost_w, cost_b);
      EXPECT_LT(cost_w, 2.5) << "wide, direction (" << d.x << ", " << d.y << ", " << d.z << ")";
      EXPECT_LT(cost_b, 2.5) << "binary, direction (" << d.x << ", " << d.y << ", " << d.z << ")";
    }
  }
}
