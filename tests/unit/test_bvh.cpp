// BVH build invariants and SAH quality, the host traversal against brute force (bit-identical
// closest hits), hostile rays, watertightness on closed meshes, the kernel against the host
// reference, and the build rate. Meshes are generated here (no loader needed).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <iostream>
#include <iterator>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bvh/bvh.h"
#include "test_util.h"

namespace {

using clpt::Aabb;
using clpt::Bvh;
using clpt::BvhBuildSettings;
using clpt::HostHit;
using clpt::HostRay;
using Tris = std::vector<TriangleGeom>;
constexpr uint32_t kNone = CLPT_INVALID_INDEX;
constexpr float kInf = INFINITY;

// ---- Meshes ----
clpt_float4 f4(glm::vec3 p) { return clpt_float4{p.x, p.y, p.z, 0.0f}; }
glm::vec3 v3(const clpt_float4& p) { return {p.x, p.y, p.z}; }

struct Mesh {
  std::vector<glm::vec3> v;
  std::vector<glm::uvec3> f;
  Tris tris() const {
    Tris t;
    for (auto i : f) t.push_back({f4(v[i.x]), f4(v[i.y]), f4(v[i.z])});
    return t;
  }
};

// Closed, with every shared vertex stored once (so shared edges are bit-identical in both triangles).
Mesh icosphere(int levels, float radius, glm::vec3 center) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  Mesh m;
  m.v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
         {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  m.f = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
         {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
         {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& p : m.v) p = glm::normalize(p);
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto split = [&](uint32_t a, uint32_t b) {
      auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.v.push_back(glm::normalize(m.v[a] + m.v[b]));
      return mid[key] = static_cast<uint32_t>(m.v.size() - 1);
    };
    std::vector<glm::uvec3> next;
    for (auto f : m.f) {
      uint32_t a = split(f.x, f.y), b = split(f.y, f.z), c = split(f.z, f.x);
      next.insert(next.end(), {{f.x, a, c}, {f.y, b, a}, {f.z, c, b}, {a, b, c}});
    }
    m.f = next;
  }
  for (auto& p : m.v) p = center + radius * p;
  return m;
}

// nx·ny quads in the z = 0 plane over [0,1]², two triangles each.
Mesh grid(int nx, int ny) {
  Mesh m;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.v.push_back({float(i) / nx, float(j) / ny, 0.0f});
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      uint32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      m.f.push_back({a, b, d});
      m.f.push_back({a, d, c});
    }
  }
  return m;
}

// Triangles with random vertices around random centres in [0,1]³ (long, thin and crossing).
Tris soup(int n, float size, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Tris t;
  for (int i = 0; i < n; ++i) {
    glm::vec3 c(u(rng), u(rng), u(rng));
    auto p = [&] { return f4(c + size * (glm::vec3(u(rng), u(rng), u(rng)) - 0.5f)); };
    t.push_back({p(), p(), p()});
  }
  return t;
}

// 90 % of the triangles packed near the origin, 10 % spread over a 100× larger cube.
Tris skewed(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Tris t;
  for (int i = 0; i < n; ++i) {
    float scale = i % 10 == 0 ? 100.0f : 1.0f;
    glm::vec3 c = scale * glm::vec3(u(rng), u(rng), u(rng));
    auto p = [&] { return f4(c + 0.02f * glm::vec3(u(rng), u(rng), u(rng))); };
    t.push_back({p(), p(), p()});
  }
  return t;
}

// Triangles whose boxes all share one centre: copies of one triangle and of its mirror images.
Tris coincident(int n) {
  Tris t;
  for (int i = 0; i < n; ++i) {
    float s = i % 2 ? 1.0f : -1.0f;
    t.push_back({f4({0.5f - 0.5f * s, 0, 0.5f}), f4({0.5f + 0.5f * s, 1, 0.5f}),
                 f4({0.5f, 0.5f, i % 3 ? 0.0f : 1.0f})});
  }
  return t;
}

std::vector<Aabb> bounds_of(const Tris& tris) {
  std::vector<Aabb> b;
  b.reserve(tris.size());
  for (const auto& t : tris) {
    glm::vec3 a = v3(t.v0), c = v3(t.v1), d = v3(t.v2);
    b.push_back({glm::min(a, glm::min(c, d)), glm::max(a, glm::max(c, d))});
  }
  return b;
}

Tris leaf_order(const Tris& tris, const Bvh& bvh) {
  Tris r;
  for (uint32_t i : bvh.triangle_order) r.push_back(tris[i]);
  return r;
}

// ---- Invariants ----
Aabb box_of(const BvhChild& c) { return {{c.min_x, c.min_y, c.min_z}, {c.max_x, c.max_y, c.max_z}}; }
bool is_empty(const BvhChild& c) { return c.index == kNone && c.count == 0; }
bool inside(const Aabb& in, const Aabb& out) {
  return glm::all(glm::greaterThanEqual(in.min, out.min)) && glm::all(glm::lessThanEqual(in.max, out.max));
}
bool valid_box(const Aabb& b) { return glm::all(glm::lessThanEqual(b.min, b.max)); }
double half_area(const Aabb& b) {
  glm::dvec3 e = glm::max(glm::dvec3(b.max) - glm::dvec3(b.min), glm::dvec3(0.0));
  return e.x * e.y + e.y * e.z + e.z * e.x;
}

struct TreeStats {
  uint32_t max_inner_level = 0;
  uint32_t stack_need = 0;  // worst case over all box-test outcomes of the traversal's push rule
  uint32_t leaves = 0;
  double sah = 0.0;  // un-normalised
};

// Checks the structure and returns what the BVH claims about itself, recomputed.
TreeStats check_tree(const Bvh& bvh, const std::vector<Aabb>& bounds, const BvhBuildSettings& s) {
  TreeStats st;
  const uint32_t n = static_cast<uint32_t>(bounds.size());
  EXPECT_FALSE(bvh.nodes.empty());
  if (bvh.nodes.empty()) return st;
  EXPECT_EQ(bvh.triangle_order.size(), n);
  std::vector<uint32_t> seen_tri(n, 0), seen_node(bvh.nodes.size(), 0);
  const uint32_t hard = std::max(s.max_leaf_size, s.max_leaf_size_hard);
  // Returns the worst stack need below node (the traversal pushes the far child only when the near
  // one is an inner node: need(X) = max over inner children c of need(c) + [other child non-empty]).
  std::function<uint32_t(uint32_t, uint32_t, const Aabb*)> walk = [&](uint32_t node, uint32_t level,
                                                                      const Aabb* parent) -> uint32_t {
    EXPECT_LT(node, bvh.nodes.size());
    if (node >= bvh.nodes.size()) return 0;
    EXPECT_EQ(seen_node[node]++, 0u) << "node " << node << " reached twice";
    st.max_inner_level = std::max(st.max_inner_level, level);
    uint32_t need = 0;
    for (int k = 0; k < 2; ++k) {
      const BvhChild& c = bvh.nodes[node].child[k];
      const BvhChild& other = bvh.nodes[node].child[1 - k];
      Aabb box = box_of(c);
      if (is_empty(c)) {
        EXPECT_GE(c.min_x, 1e29f) << "empty child box must be inverted";
        EXPECT_LE(c.max_x, -1e29f);
        continue;
      }
      if (parent && valid_box(box)) {
        EXPECT_TRUE(inside(box, *parent)) << "child box outside parent, node " << node;
      }
      if (c.count > 0) {
        st.leaves++;
        EXPECT_LE(c.count, hard);
        EXPECT_LE(uint64_t(c.index) + c.count, n);
        for (uint32_t i = c.index; i < c.index + c.count && i < n; ++i) {
          seen_tri[i]++;
          const Aabb& tb = bounds[bvh.triangle_order[i]];
          bool nan = glm::any(glm::isnan(tb.min)) || glm::any(glm::isnan(tb.max));
          if (!nan && valid_box(tb)) {
            EXPECT_TRUE(inside(tb, box)) << "triangle box outside its leaf";
          }
        }
        st.sah += s.triangle_cost * c.count * half_area(box);
      } else {
        st.sah += s.traversal_cost * half_area(box);
        uint32_t below = walk(c.index, level + 1, &box);
        need = std::max(need, below + (is_empty(other) ? 0u : 1u));
      }
    }
    return need;
  };
  st.stack_need = walk(0, 0, nullptr);
  for (uint32_t i = 0; i < n; ++i) EXPECT_EQ(seen_tri[i], 1u) << "triangle slot " << i;
  for (size_t i = 0; i < bvh.nodes.size(); ++i) EXPECT_EQ(seen_node[i], 1u) << "node " << i << " unreachable";
  std::vector<uint32_t> order = bvh.triangle_order;
  std::sort(order.begin(), order.end());
  for (uint32_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i) << "triangle_order is not a permutation";

  EXPECT_EQ(bvh.leaf_count, st.leaves);
  EXPECT_EQ(bvh.depth, st.max_inner_level);
  EXPECT_LE(st.stack_need, bvh.depth) << "the traversal could need more stack than depth";
  EXPECT_LE(st.stack_need, clpt::bvh_stack_size(bvh));
  Aabb root;
  for (const auto& c : bvh.nodes[0].child) {
    if (!is_empty(c))
      root.min = glm::min(root.min, box_of(c).min), root.max = glm::max(root.max, box_of(c).max);
  }
  double a = half_area(root);
  if (n > 0 && a > 0.0 && std::isfinite(a)) {
    double sah = (s.traversal_cost * a + st.sah) / a;  // node 0 counts as visited
    EXPECT_NEAR(bvh.sah_cost, sah, 1e-4 * sah);
  }
  return st;
}

// ---- Rays ----
// Origins around the mesh; half the rays aimed at a random point of a random triangle (so small and
// sparse meshes get hits), the rest at random points of the bounds or anywhere, some with zero
// direction components, finite segments and non-zero tmin.
std::vector<HostRay> random_rays(const Tris& tris, int count, uint32_t seed) {
  Aabb all;
  for (const auto& b : bounds_of(tris))
    all.min = glm::min(all.min, b.min), all.max = glm::max(all.max, b.max);
  glm::vec3 c = 0.5f * (all.min + all.max);
  float r = std::max(0.5f * glm::length(all.max - all.min), 1e-3f);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.0f, 1.0f);
  std::uniform_int_distribution<size_t> pick(0, tris.empty() ? 0 : tris.size() - 1);
  std::vector<HostRay> rays;
  for (int i = 0; i < count; ++i) {
    HostRay ray;
    ray.origin = c + 1.5f * r * glm::vec3(u(rng), u(rng), u(rng));
    glm::vec3 target = all.min + (all.max - all.min) * glm::vec3(u01(rng), u01(rng), u01(rng));
    if (i % 2 == 0 && !tris.empty()) {
      const TriangleGeom& t = tris[pick(rng)];
      float b1 = u01(rng), b2 = u01(rng);
      if (b1 + b2 > 1.0f) b1 = 1.0f - b1, b2 = 1.0f - b2;
      target = v3(t.v0) + b1 * (v3(t.v1) - v3(t.v0)) + b2 * (v3(t.v2) - v3(t.v0));
    }
    ray.direction = target - ray.origin;
    if (i % 5 == 1) ray.direction = glm::vec3(u(rng), u(rng), u(rng));  // anywhere
    if (i % 7 == 2) ray.direction[i % 3] = 0.0f;                        // parallel to a slab
    if (i % 13 == 3) ray.direction = glm::vec3(0.0f), ray.direction[i % 3] = u(rng) < 0 ? -1.0f : 1.0f;
    if (i % 4 == 0) ray.tmax = u01(rng) * 2.0f;  // a finite segment (any-hit means something)
    if (i % 9 == 0) ray.tmin = 0.3f * u01(rng);
    rays.push_back(ray);
  }
  return rays;
}

// Brute force is the slow half of these tests (rays × triangles); it runs on all cores.
std::vector<HostHit> brute_force_all(const Tris& tris, const std::vector<HostRay>& rays) {
  std::vector<HostHit> out(rays.size());
  unsigned threads = std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < threads; ++k) {
    pool.emplace_back([&, k] {
      for (size_t i = k; i < rays.size(); i += threads) out[i] = clpt::intersect_brute_force(tris, rays[i]);
    });
  }
  for (auto& t : pool) t.join();
  return out;
}

// Closest hit and any hit through the BVH against brute force over the leaf-ordered triangles.
void expect_matches_brute_force(const Bvh& bvh, const Tris& tris, const std::vector<HostRay>& rays,
                                const char* what) {
  const std::vector<HostHit> brute = brute_force_all(tris, rays);
  int hits = 0, ties = 0, bad = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const HostRay& r = rays[i];
    const HostHit h = clpt::intersect_closest(bvh, tris, r);
    const HostHit& b = brute[i];
    hits += b.triangle != kNone;
    bool ok = std::memcmp(&h.t, &b.t, sizeof(float)) == 0;
    if (ok && h.triangle != b.triangle) {
      // A tie: two triangles at exactly the same t (shared edges, duplicates). Both must be hits.
      HostHit alone;
      alone.t = r.tmax;
      ok = h.triangle != kNone && b.triangle != kNone &&
           clpt::intersect_triangle(r, tris[h.triangle], &alone) && alone.t == h.t;
      ties++;
    } else if (ok && h.triangle != kNone) {
      ok = h.u == b.u && h.v == b.v;
    }
    bool any = clpt::intersect_any(bvh, tris, r);
    ok = ok && any == (b.triangle != kNone);
    if (!ok && bad++ < 5) {
      ADD_FAILURE() << what << " ray " << i << ": bvh t=" << h.t << " tri=" << h.triangle << " any=" << any
                    << ", brute force t=" << b.t << " tri=" << b.triangle;
    }
  }
  EXPECT_EQ(bad, 0) << what;
  EXPECT_GT(hits, int(rays.size() / 5)) << what << ": too few rays hit to test anything";
  std::cout << "[ " << what << " ] " << rays.size() << " rays, " << hits << " hits, " << ties << " ties\n";
}

void build_check_and_trace(const Tris& tris, const char* what, int ray_count = 10000,
                           const BvhBuildSettings& s = {}) {
  auto bounds = bounds_of(tris);
  Bvh bvh = clpt::build_bvh(bounds, s);
  check_tree(bvh, bounds, s);
  expect_matches_brute_force(bvh, leaf_order(tris, bvh), random_rays(tris, ray_count, 17), what);
}

// ---- Build ----
TEST(BvhBuild, NoTrianglesGiveRootWithTwoEmptyChildren) {
  Bvh bvh = clpt::build_bvh({});
  ASSERT_EQ(bvh.nodes.size(), 1u);
  for (const auto& c : bvh.nodes[0].child) {
    EXPECT_TRUE(is_empty(c));
    EXPECT_GT(c.min_x, c.max_x);
  }
  EXPECT_EQ(bvh.depth, 0u);
  EXPECT_EQ(bvh.leaf_count, 0u);
  EXPECT_EQ(clpt::bvh_stack_size(bvh), 1u);
  HostRay r{{0, 0, -1}, {0, 0, 1}};
  EXPECT_EQ(clpt::intersect_closest(bvh, {}, r).triangle, kNone);
  EXPECT_FALSE(clpt::intersect_any(bvh, {}, r));
}

TEST(BvhBuild, FewTrianglesMakeOneLeafInChildZero) {
  for (int n : {1, 2, 4}) {
    Tris tris = soup(n, 0.3f, 5);
    auto bounds = bounds_of(tris);
    Bvh bvh = clpt::build_bvh(bounds);
    ASSERT_EQ(bvh.nodes.size(), 1u) << n;
    EXPECT_EQ(bvh.nodes[0].child[0].count, uint32_t(n));
    EXPECT_EQ(bvh.nodes[0].child[0].index, 0u);
    EXPECT_TRUE(is_empty(bvh.nodes[0].child[1]));
    EXPECT_EQ(bvh.depth, 0u);
    check_tree(bvh, bounds, {});
  }
}

TEST(BvhBuild, SmallCountsTraceLikeBruteForce) {
  for (int n : {1, 2, 5, 17, 100}) build_check_and_trace(soup(n, 0.4f, 11 + n), "soup small");
}

TEST(BvhBuild, InvariantsOnGeneratedMeshes) {
  const BvhBuildSettings s;
  for (const Tris& t : {soup(5000, 0.05f, 1), soup(3000, 0.6f, 2), icosphere(4, 1.0f, {0, 0, 0}).tris(),
                        grid(100, 50).tris(), coincident(1000), skewed(4000, 3)}) {
    auto bounds = bounds_of(t);
    Bvh bvh = clpt::build_bvh(bounds, s);
    TreeStats st = check_tree(bvh, bounds, s);
    EXPECT_GT(st.leaves, t.size() / s.max_leaf_size_hard);
  }
}

TEST(BvhBuild, SettingsAreHonoured) {
  Tris t = soup(2000, 0.05f, 4);
  auto bounds = bounds_of(t);
  BvhBuildSettings s;
  s.bin_count = 32;
  s.max_leaf_size = 1;
  s.max_leaf_size_hard = 1;
  Bvh bvh = clpt::build_bvh(bounds, s);
  check_tree(bvh, bounds, s);
  EXPECT_EQ(bvh.leaf_count, t.size());  // distinct centroids: every triangle its own leaf
  s = BvhBuildSettings();
  s.max_depth = 3;  // below level 3 only object-median splits
  bvh = clpt::build_bvh(bounds, s);
  TreeStats st = check_tree(bvh, bounds, s);
  EXPECT_LE(st.max_inner_level, 3u + 10u);  // 2000 / 2^10 < 4
}

TEST(BvhBuild, CoincidentCentroidsSplitByMedianDownToHardMax) {
  Tris t = coincident(1000);
  auto bounds = bounds_of(t);
  Bvh bvh = clpt::build_bvh(bounds);
  TreeStats st = check_tree(bvh, bounds, {});
  EXPECT_GE(st.leaves, 1000u / 16u);
  EXPECT_LE(bvh.depth, 7u);  // halving 1000 down to ≤ 16 takes 6 levels below the root
  build_check_and_trace(t, "coincident", 2000);
}

TEST(BvhBuild, NanAndInfiniteBoxesDoNotBreakTheBuild) {
  Tris t = soup(500, 0.05f, 9);
  auto bounds = bounds_of(t);
  const float nan = std::nanf("");
  for (size_t i = 0; i < bounds.size(); i += 7) bounds[i].min.y = nan;
  bounds[3] = Aabb{glm::vec3(nan), glm::vec3(nan)};
  bounds[5].max.x = kInf;
  bounds[6].min.z = -kInf;
  Bvh bvh = clpt::build_bvh(bounds);
  check_tree(bvh, bounds, {});
  std::vector<Aabb> all_nan(100, Aabb{glm::vec3(nan), glm::vec3(nan)});
  check_tree(clpt::build_bvh(all_nan), all_nan, {});
}

// Object median split, same leaf rule and cost formula: what SAH must beat on uneven input.
double median_sah(std::vector<Aabb> b, const BvhBuildSettings& s) {
  std::function<double(size_t, size_t, const Aabb&)> cost = [&](size_t lo, size_t hi, const Aabb& box) {
    if (hi - lo <= s.max_leaf_size) return s.triangle_cost * (hi - lo) * half_area(box);
    Aabb cb;
    for (size_t i = lo; i < hi; ++i) {
      glm::vec3 c = 0.5f * (b[i].min + b[i].max);
      cb.min = glm::min(cb.min, c), cb.max = glm::max(cb.max, c);
    }
    glm::vec3 e = cb.max - cb.min;
    int axis = e.x >= e.y && e.x >= e.z ? 0 : (e.y >= e.z ? 1 : 2);
    size_t mid = (lo + hi) / 2;
    std::nth_element(b.begin() + lo, b.begin() + mid, b.begin() + hi, [axis](const Aabb& p, const Aabb& q) {
      return p.min[axis] + p.max[axis] < q.min[axis] + q.max[axis];
    });
    Aabb l, r;
    for (size_t i = lo; i < mid; ++i) l.min = glm::min(l.min, b[i].min), l.max = glm::max(l.max, b[i].max);
    for (size_t i = mid; i < hi; ++i) r.min = glm::min(r.min, b[i].min), r.max = glm::max(r.max, b[i].max);
    return s.traversal_cost * half_area(box) + cost(lo, mid, l) + cost(mid, hi, r);
  };
  Aabb all;
  for (const auto& x : b) all.min = glm::min(all.min, x.min), all.max = glm::max(all.max, x.max);
  return cost(0, b.size(), all) / half_area(all);
}

TEST(BvhBuild, SahCostBeatsMedianSplitOnSkewedInput) {
  auto bounds = bounds_of(skewed(20000, 6));
  Bvh bvh = clpt::build_bvh(bounds);
  check_tree(bvh, bounds, {});
  double median = median_sah(bounds, {});
  std::cout << "[ skewed ] SAH cost " << bvh.sah_cost << ", object median " << median << "\n";
  EXPECT_LT(bvh.sah_cost, 0.8 * median);
}

// Soup with the boxes a loader can hand over: NaN, infinite, signed zeros, exact duplicates.
std::vector<Aabb> hostile_bounds(int n, uint32_t seed) {
  auto b = bounds_of(soup(n, 0.05f, seed));
  const float nan = std::nanf("");
  for (size_t i = 0; i < b.size(); ++i) {
    if (i % 7 == 0) b[i].min.y = nan;
    if (i % 11 == 0) b[i].max.x = kInf;
    if (i % 13 == 0) b[i].min.z = -kInf;
    if (i % 5 == 0) b[i].min.x = -0.0f, b[i].max.x = 0.0f;
    if (i % 17 == 0 && i > 0) b[i] = b[i - 1];
  }
  return b;
}

bool same_bvh(const Bvh& a, const Bvh& b) {
  return a.nodes.size() == b.nodes.size() && a.triangle_order == b.triangle_order && a.depth == b.depth &&
         a.leaf_count == b.leaf_count && std::memcmp(&a.sah_cost, &b.sah_cost, sizeof(double)) == 0 &&
         std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(BvhNode)) == 0;
}

// build_bvh runs AVX-512 kernels where the CPU has them; they do the portable path's float
// operations in the same order, so the trees are identical bit for bit. (Without AVX-512 both calls
// take the portable path and this checks determinism.) Sizes straddle the partition's 32-record
// blocks and its 96-record tail; every tree is also checked for the invariants.
TEST(BvhBuild, PortablePathBuildsTheSameTree) {
  std::vector<std::pair<std::string, std::vector<Aabb>>> inputs = {
      {"soup", bounds_of(soup(5000, 0.05f, 1))},
      {"icosphere", bounds_of(icosphere(4, 1.0f, {0, 0, 0}).tris())},
      {"grid", bounds_of(grid(100, 50).tris())},
      {"coincident", bounds_of(coincident(1000))},
      {"skewed", bounds_of(skewed(4000, 3))},
      {"hostile", hostile_bounds(3000, 4)},
      {"hostile small", hostile_bounds(40, 5)}};
  for (int n : {5, 16, 17, 31, 32, 33, 63, 64, 65, 95, 96, 97, 127, 129, 200, 1000, 8191, 8193}) {
    inputs.push_back({"soup " + std::to_string(n), bounds_of(soup(n, 0.1f, 100 + n))});
  }
  std::vector<BvhBuildSettings> settings(7);
  settings[6].optimize_passes = 3;
  settings[1].bin_count = 2;
  settings[2].bin_count = 64;
  settings[3].max_leaf_size = settings[3].max_leaf_size_hard = 1;
  settings[4].max_leaf_size = 2, settings[4].max_leaf_size_hard = 8;
  settings[5].max_depth = 3;
  for (const auto& [name, bounds] : inputs) {
    for (size_t k = 0; k < settings.size(); ++k) {
      const Bvh fast = clpt::build_bvh(bounds, settings[k]);
      const Bvh portable = clpt::build_bvh_portable(bounds, settings[k]);
      EXPECT_TRUE(same_bvh(fast, portable)) << name << ", settings " << k;
      check_tree(fast, bounds, settings[k]);
    }
  }
}

// ---- Subtree reinsertion (optimize_bvh) ----
// The moved tree is a valid BVH (check_tree recomputes its SAH cost, depth and leaf count), keeps the
// builder's leaves, costs no more than the built one and traces exactly like brute force.
TEST(BvhOptimize, KeepsTheTreeValidAndNeverRaisesTheCost) {
  const std::vector<std::pair<const char*, Tris>> meshes = {
      {"soup", soup(5000, 0.05f, 1)},          {"large soup", soup(3000, 0.6f, 2)},
      {"icosphere", icosphere(4, 1.0f, {0, 0, 0}).tris()}, {"grid", grid(100, 50).tris()},
      {"coincident", coincident(1000)},        {"skewed", skewed(4000, 3)}};
  BvhBuildSettings s;
  int lowered = 0;
  for (const auto& [name, t] : meshes) {
    auto bounds = bounds_of(t);
    s.optimize_passes = 0;
    const Bvh built = clpt::build_bvh(bounds, s);
    s.optimize_passes = 8;
    const Bvh moved = clpt::build_bvh(bounds, s);
    check_tree(moved, bounds, s);
    EXPECT_EQ(moved.leaf_count, built.leaf_count) << name;
    EXPECT_LE(moved.sah_cost, built.sah_cost * (1.0 + 1e-9)) << name;
    lowered += moved.sah_cost < built.sah_cost * 0.999;
    std::cout << "[ " << name << " ] SAH cost " << built.sah_cost << " -> " << moved.sah_cost << ", depth "
              << built.depth << " -> " << moved.depth << "\n";
    expect_matches_brute_force(moved, leaf_order(t, moved), random_rays(t, 3000, 23), name);
  }
  EXPECT_GE(lowered, 3) << "the moves lowered the cost on too few meshes";
}

// A poor tree gets much better: object-median splits below the root (max_depth 0) are what the
// SAH builder avoids, and moving subtrees recovers a large part of the difference.
TEST(BvhOptimize, RepairsAPoorTree) {
  const Tris t = skewed(4000, 7);
  auto bounds = bounds_of(t);
  BvhBuildSettings s;
  const double sah_built = clpt::build_bvh(bounds, s).sah_cost;
  s.max_depth = 0;
  const Bvh median = clpt::build_bvh(bounds, s);
  s.optimize_passes = 50;
  s.max_depth = 64;  // the moves may deepen the tree up to the usual limit
  Bvh moved = median;
  clpt::optimize_bvh(&moved, s);
  check_tree(moved, bounds, s);
  std::cout << "[ median splits ] SAH cost " << median.sah_cost << " -> " << moved.sah_cost << " (binned SAH build "
            << sah_built << ")\n";
  ASSERT_GT(median.sah_cost, 1.2 * sah_built) << "the median tree is not poor enough to test anything";
  EXPECT_LT(moved.sah_cost, median.sah_cost - 0.4 * (median.sah_cost - sah_built));  // 57 % when written
  expect_matches_brute_force(moved, leaf_order(t, moved), random_rays(t, 3000, 29), "repaired");
  // Pass by pass the cost only falls, also where a moved subtree held the root's box up (the
  // skewed mesh's far triangles, mixed into the median tree's subtrees).
  double last = median.sah_cost;
  for (uint32_t passes = 1; passes <= 5; ++passes) {
    s.optimize_passes = passes;
    Bvh b = median;
    clpt::optimize_bvh(&b, s);
    EXPECT_LE(b.sah_cost, last * (1.0 + 1e-9)) << passes << " passes";
    last = b.sah_cost;
  }
}

// Nothing to move (no leaves, one leaf) and hostile bounds (NaN, infinite) leave the tree as built.
TEST(BvhOptimize, LeavesDegenerateAndHostileTreesAsBuilt) {
  BvhBuildSettings plain, opt;
  opt.optimize_passes = 4;
  std::vector<std::vector<Aabb>> inputs = {{}, bounds_of(soup(1, 0.3f, 5)), bounds_of(soup(3, 0.3f, 5))};
  std::vector<Aabb> hostile = bounds_of(soup(500, 0.05f, 9));
  hostile[3].min.y = std::nanf("");
  hostile[5].max.x = kInf;
  inputs.push_back(hostile);
  for (const auto& b : inputs) {
    const Bvh a = clpt::build_bvh(b, plain), c = clpt::build_bvh(b, opt);
    EXPECT_TRUE(same_bvh(a, c)) << b.size() << " triangles";
    check_tree(c, b, opt);
  }
}

// Reference greedy top-down SAH builds over all the triangles at once (one small subtree): the
// candidates are the planes between distinct centroids (exact) or only the bin boundaries of each
// node's 16-bin centroid grid (binned), costs and termination in float as the builder computes them.
double greedy_sah(const std::vector<Aabb>& b, const BvhBuildSettings& s, bool binned) {
  auto box_of_set = [&](const std::vector<uint32_t>& set) {
    Aabb r;
    for (uint32_t i : set) r.min = glm::min(r.min, b[i].min), r.max = glm::max(r.max, b[i].max);
    return r;
  };
  auto area = [](const Aabb& a) {
    const glm::vec3 e = glm::max(a.max - a.min, glm::vec3(0.0f));
    return e.x * e.y + e.y * e.z + e.z * e.x;
  };
  double sah = 0.0;
  std::function<void(const std::vector<uint32_t>&)> node = [&](const std::vector<uint32_t>& set) {
    const uint32_t n = static_cast<uint32_t>(set.size());
    const Aabb box = box_of_set(set);
    if (n <= s.max_leaf_size) {
      sah += s.triangle_cost * n * double(area(box));
      return;
    }
    float best = kInf;
    std::vector<uint32_t> best_left;
    for (int a = 0; a < 3; ++a) {
      auto c = [&](uint32_t i) { return b[i].min[a] + b[i].max[a]; };
      std::vector<uint32_t> q = set;
      std::sort(q.begin(), q.end(), [&](uint32_t x, uint32_t y) { return c(x) < c(y); });
      const float lo = c(q.front()), e = c(q.back()) - lo, scale = 16.0f / e;
      auto bin = [&](uint32_t i) { return std::min(15, int(std::max((c(i) - lo) * scale, 0.0f))); };
      for (uint32_t k = 1; k < n; ++k) {
        if (!(c(q[k - 1]) < c(q[k])) || (binned && !(bin(q[k - 1]) < bin(q[k])))) continue;
        const std::vector<uint32_t> l(q.begin(), q.begin() + k), r(q.begin() + k, q.end());
        const float cost = area(box_of_set(l)) * float(k) + area(box_of_set(r)) * (float(n) - float(k));
        if (cost < best) best = cost, best_left = l;
      }
    }
    const float a = area(box);
    if (n <= s.max_leaf_size_hard && !(s.traversal_cost * a + s.triangle_cost * best < s.triangle_cost * float(n) * a)) {
      sah += s.triangle_cost * n * double(a);
      return;
    }
    sah += s.traversal_cost * double(a);
    std::vector<uint32_t> right;
    std::sort(best_left.begin(), best_left.end());
    std::set_difference(set.begin(), set.end(), best_left.begin(), best_left.end(), std::back_inserter(right));
    node(best_left);
    node(right);
  };
  std::vector<uint32_t> all(b.size());
  for (uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  node(all);
  return sah / area(box_of_set(all));
}

// Small subtrees are built from an exact sweep and from emulated binning wherever the two greedy
// choices differ, keeping the cheaper: never worse than either greedy build.
TEST(BvhBuild, SmallSubtreesAreNoWorseThanGreedyExactOrBinned) {
  std::mt19937 rng(77);
  int better_than_binned = 0, better_than_exact = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 9 + trial % 8;  // 9..16: one small subtree with a split at its root
    const auto bounds = bounds_of(soup(n, 0.3f, rng()));
    const BvhBuildSettings s;
    const Bvh bvh = clpt::build_bvh(bounds, s);
    check_tree(bvh, bounds, s);
    if (bvh.leaf_count == 1) continue;  // the root stayed a leaf (counted differently)
    const double exact = greedy_sah(bounds, s, false), binned = greedy_sah(bounds, s, true);
    EXPECT_LE(bvh.sah_cost, exact * (1 + 1e-6)) << "trial " << trial;
    EXPECT_LE(bvh.sah_cost, binned * (1 + 1e-6)) << "trial " << trial;
    better_than_binned += bvh.sah_cost < binned * (1 - 1e-6);
    better_than_exact += bvh.sah_cost < exact * (1 - 1e-6);
  }
  std::cout << "[ small subtrees ] of 300: " << better_than_binned << " cheaper than greedy binning, "
            << better_than_exact << " cheaper than the greedy exact sweep\n";
  EXPECT_GT(better_than_binned, 0) << "the exact sweep should improve on binning somewhere";
}

// ---- Triangle test ----
TEST(BvhTriangle, BarycentricsWindingAndOpenInterval) {
  TriangleGeom tri{f4({0, 0, 0}), f4({1, 0, 0}), f4({0, 1, 0})};
  HostRay r{{0.25f, 0.5f, 1.0f}, {0, 0, -1}};
  HostHit h;
  h.t = r.tmax;
  ASSERT_TRUE(clpt::intersect_triangle(r, tri, &h));
  EXPECT_EQ(h.t, 1.0f);
  EXPECT_EQ(h.u, 0.25f) << "u is the weight of v1";
  EXPECT_EQ(h.v, 0.5f) << "v is the weight of v2";
  TriangleGeom flipped{tri.v0, tri.v2, tri.v1};  // other winding: still hit, weights follow vertices
  h.t = r.tmax;
  ASSERT_TRUE(clpt::intersect_triangle(r, flipped, &h));
  EXPECT_EQ(h.u, 0.5f);
  EXPECT_EQ(h.v, 0.25f);
  HostRay below = r;
  below.direction = {0, 0, 1};
  h.t = below.tmax;
  EXPECT_FALSE(clpt::intersect_triangle(below, tri, &h)) << "behind the origin";
  for (float tmin : {0.0f, 1.0f}) {
    HostRay seg = r;
    seg.tmin = tmin;
    h.t = 1.0f;  // hit->t is the current tmax: t < tmax is strict
    EXPECT_FALSE(clpt::intersect_triangle(seg, tri, &h));
  }
  HostRay from_one = r;
  from_one.tmin = 1.0f;
  h.t = 2.0f;
  EXPECT_FALSE(clpt::intersect_triangle(from_one, tri, &h)) << "tmin < t is strict";
  h.t = std::nextafter(1.0f, 2.0f);
  EXPECT_TRUE(clpt::intersect_triangle(r, tri, &h));
  HostRay parallel{{0.25f, 0.25f, 0.0f}, {1, 0, 0}};
  h.t = parallel.tmax;
  EXPECT_FALSE(clpt::intersect_triangle(parallel, tri, &h)) << "ray in the triangle's plane";
}

// ---- Traversal ----
TEST(BvhTraverse, ClosestAndAnyHitMatchBruteForce) {
  build_check_and_trace(soup(10000, 0.08f, 21), "soup 10k");
  build_check_and_trace(soup(2000, 0.8f, 22), "soup of long triangles");
  build_check_and_trace(icosphere(4, 1.0f, {0.1f, -0.2f, 0.3f}).tris(), "icosphere 5k");
  build_check_and_trace(grid(224, 224).tris(), "grid 100k");
  build_check_and_trace(skewed(10000, 23), "skewed 10k");
  build_check_and_trace(icosphere(3, 0.01f, {1000.0f, -500.0f, 250.0f}).tris(), "small sphere far away");
}

TEST(BvhTraverse, HostileRaysTerminateWithoutHit) {
  Tris tris = icosphere(3, 1.0f, {0, 0, 0}).tris();
  auto bounds = bounds_of(tris);
  Bvh bvh = clpt::build_bvh(bounds);
  tris = leaf_order(tris, bvh);
  const float nan = std::nanf("");
  const glm::vec3 o(0.1f, 0.2f, -3.0f), d(0.0f, 0.0f, 1.0f);
  std::vector<HostRay> rays = {{glm::vec3(nan), d}, {{nan, 0, -3}, d},    {o, glm::vec3(nan)},
                               {o, {0, nan, 1}},    {o, {0, 0, kInf}},    {o, {kInf, -kInf, kInf}},
                               {o, {0, 0, -kInf}},  {o, glm::vec3(0.0f)}, {glm::vec3(kInf), d},
                               {{0, 0, -kInf}, d},  {o, d, nan, 10.0f},   {o, d, 0.0f, nan},
                               {o, d, 5.0f, 1.0f},  {o, d, 2.0f, 2.0f}};
  for (size_t i = 0; i < rays.size(); ++i) {
    EXPECT_EQ(clpt::intersect_closest(bvh, tris, rays[i]).triangle, kNone) << "ray " << i;
    EXPECT_FALSE(clpt::intersect_any(bvh, tris, rays[i])) << "ray " << i;
    EXPECT_EQ(clpt::intersect_brute_force(tris, rays[i]).triangle, kNone) << "ray " << i;
    int hits = 0;
    for (const auto& t : tris) {
      HostHit h;
      h.t = rays[i].tmax;
      hits += clpt::intersect_triangle(rays[i], t, &h);
    }
    EXPECT_EQ(hits, 0) << "ray " << i;
  }
  // A denormal direction is legal but extreme: it must terminate, whatever it hits.
  (void)clpt::intersect_closest(bvh, tris, {o, {0, 0, 1e-40f}});
}

// Rays from inside a closed mesh, aimed exactly at its vertices and at points of its edges, never
// escape: the edge functions of a shared edge are computed the same way from both triangles.
void expect_watertight(const Mesh& m, glm::vec3 center, float inner_radius, const char* what) {
  Tris tris = m.tris();
  auto bounds = bounds_of(tris);
  Bvh bvh = clpt::build_bvh(bounds);
  tris = leaf_order(tris, bvh);
  std::vector<glm::vec3> targets = m.v;
  for (auto f : m.f) {
    for (int e = 0; e < 3; ++e) {
      glm::vec3 a = m.v[f[e]], b = m.v[f[(e + 1) % 3]];
      for (float s : {0.5f, 0.125f, 0.3f}) targets.push_back(a + s * (b - a));
    }
  }
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int misses = 0, brute_misses = 0;
  for (size_t i = 0; i < targets.size(); ++i) {
    glm::vec3 o = i % 4 == 0 ? center : center + inner_radius * glm::vec3(u(rng), u(rng), u(rng));
    HostRay r{o, targets[i] - o};
    if (clpt::intersect_closest(bvh, tris, r).triangle == kNone || !clpt::intersect_any(bvh, tris, r))
      misses++;
    if (i % 16 == 0 && clpt::intersect_brute_force(tris, r).triangle == kNone) brute_misses++;
  }
  EXPECT_EQ(misses, 0) << what << ": rays leaked out of " << targets.size();
  EXPECT_EQ(brute_misses, 0) << what;
}

TEST(BvhTraverse, WatertightOnClosedSpheres) {
  expect_watertight(icosphere(4, 1.0f, {0.1f, 0.2f, 0.3f}), {0.1f, 0.2f, 0.3f}, 0.5f, "unit sphere");
  expect_watertight(icosphere(3, 0.25f, {1000.0f, -500.0f, 250.0f}), {1000.0f, -500.0f, 250.0f}, 0.1f,
                    "sphere far from the origin");
}

TEST(BvhTraverse, RaysThroughGridVerticesAndEdgesHit) {
  Mesh m = grid(64, 64);
  Tris tris = m.tris();
  auto bounds = bounds_of(tris);
  Bvh bvh = clpt::build_bvh(bounds);
  tris = leaf_order(tris, bvh);
  int misses = 0, count = 0;
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int j = 1; j < 64; ++j) {
    for (int i = 1; i < 64; ++i) {
      for (glm::vec3 target :
           {glm::vec3(i / 64.0f, j / 64.0f, 0.0f), glm::vec3((i + 0.5f) / 64.0f, j / 64.0f, 0.0f),
            glm::vec3((i + 0.5f) / 64.0f, (j + 0.5f) / 64.0f, 0.0f)}) {
        glm::vec3 o(u(rng), u(rng), 0.5f + u(rng) * u(rng));
        if (count % 5 == 0) o = glm::vec3(target.x, target.y, 1.0f);  // straight down: zero x, y direction
        HostRay r{o, target - o};
        misses += clpt::intersect_closest(bvh, tris, r).triangle == kNone;
        count++;
      }
    }
  }
  EXPECT_EQ(misses, 0) << "of " << count;
}

// ---- Kernel against the host reference (PoCL unless CLPT_TEST_DEVICE says otherwise) ----
TEST(BvhKernel, TraceKernelsMatchHostBitForBit) {
  clpt::DeviceEntry dev;
  if (!clpt_test::internal_test_device(&dev))
    GTEST_SKIP() << "no OpenCL device '" << clpt_test::device_spec() << "'";
  cl_device_fp_config fp = 0;
  clGetDeviceInfo(dev.device, CL_DEVICE_SINGLE_FP_CONFIG, sizeof(fp), &fp, nullptr);
  if (!(fp & CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT)) GTEST_SKIP() << "device cannot divide correctly rounded";
  Tris tris = icosphere(4, 1.0f, {0.1f, 0.2f, 0.3f}).tris();
  Tris more = soup(3000, 0.1f, 31);
  tris.insert(tris.end(), more.begin(), more.end());
  auto bounds = bounds_of(tris);
  Bvh bvh = clpt::build_bvh(bounds);
  tris = leaf_order(tris, bvh);
  std::vector<HostRay> rays = random_rays(tris, 8000, 41);
  rays.push_back({glm::vec3(std::nanf("")), {0, 0, 1}});
  rays.push_back({{0, 0, 0}, glm::vec3(0.0f)});
  std::vector<RayRecord> records;
  for (const auto& r : rays) {
    records.push_back({{r.origin.x, r.origin.y, r.origin.z, r.tmin},
                       {r.direction.x, r.direction.y, r.direction.z, r.tmax}});
  }
  clpt::DeviceQueue q(dev);
  cl_program program =
      clpt_test::build_test_program(q, "tests/traverse_test.cl",
                                    "-cl-fp32-correctly-rounded-divide-sqrt -DCLPT_BVH_STACK_SIZE=" +
                                        std::to_string(clpt::bvh_stack_size(bvh)));
  cl_int err = CL_SUCCESS;
  cl_kernel closest = clCreateKernel(program, "trace_closest", &err);
  ASSERT_EQ(err, CL_SUCCESS);
  cl_kernel any = clCreateKernel(program, "trace_any", &err);
  ASSERT_EQ(err, CL_SUCCESS);
  const cl_uint n = static_cast<cl_uint>(records.size());
  const cl_mem_flags in = CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR;
  clpt::DeviceBuffer nodes(q.context(), in, bvh.nodes.size() * sizeof(BvhNode), bvh.nodes.data(),
                           "BVH nodes");
  clpt::DeviceBuffer geom(q.context(), in, tris.size() * sizeof(TriangleGeom), tris.data(), "triangles");
  clpt::DeviceBuffer ray_buf(q.context(), in, n * sizeof(RayRecord), records.data(), "rays");
  clpt::DeviceBuffer hit_buf(q.context(), CL_MEM_WRITE_ONLY, n * sizeof(HitRecord), nullptr, "hits");
  clpt::DeviceBuffer occ_buf(q.context(), CL_MEM_WRITE_ONLY, n * sizeof(cl_uint), nullptr, "occlusion");
  clpt::set_kernel_args(closest, "trace_closest", nodes.get(), geom.get(), ray_buf.get(), hit_buf.get(), n);
  clpt::set_kernel_args(any, "trace_any", nodes.get(), geom.get(), ray_buf.get(), occ_buf.get(), n);
  size_t global = n;
  ASSERT_EQ(clEnqueueNDRangeKernel(q.queue(), closest, 1, nullptr, &global, nullptr, 0, nullptr, nullptr),
            CL_SUCCESS);
  ASSERT_EQ(clEnqueueNDRangeKernel(q.queue(), any, 1, nullptr, &global, nullptr, 0, nullptr, nullptr),
            CL_SUCCESS);
  std::vector<HitRecord> hits(n);
  std::vector<cl_uint> occluded(n);
  ASSERT_EQ(clEnqueueReadBuffer(q.queue(), hit_buf.get(), CL_TRUE, 0, n * sizeof(HitRecord), hits.data(), 0,
                                nullptr, nullptr),
            CL_SUCCESS);
  ASSERT_EQ(clEnqueueReadBuffer(q.queue(), occ_buf.get(), CL_TRUE, 0, n * sizeof(cl_uint), occluded.data(), 0,
                                nullptr, nullptr),
            CL_SUCCESS);
  int bad = 0, hit_count = 0;
  for (cl_uint i = 0; i < n; ++i) {
    HostHit h = clpt::intersect_closest(bvh, tris, rays[i]);
    hit_count += h.triangle != kNone;
    bool same = std::memcmp(&h.t, &hits[i].t, 4) == 0 && std::memcmp(&h.u, &hits[i].u, 4) == 0 &&
                std::memcmp(&h.v, &hits[i].v, 4) == 0 && h.triangle == hits[i].triangle &&
                (occluded[i] != 0) == clpt::intersect_any(bvh, tris, rays[i]);
    if (!same && bad++ < 5) {
      ADD_FAILURE() << "ray " << i << ": host t=" << h.t << " tri=" << h.triangle
                    << ", device t=" << hits[i].t << " tri=" << hits[i].triangle
                    << " occluded=" << occluded[i];
    }
  }
  EXPECT_EQ(bad, 0);
  EXPECT_GT(hit_count, int(n / 10));
  clReleaseKernel(closest);
  clReleaseKernel(any);
  clReleaseProgram(program);
}

// ---- Build rate (reported, not asserted) ----
TEST(BvhBuild, BuildRateOnAMillionTriangles) {
  // A bumpy sphere tessellated row by row (a scanned mesh's kind of order), ~1 M triangles.
  const int rows = 500, cols = 1000;
  auto p = [&](int i, int j) {
    float th = 3.14159265f * i / rows, ph = 6.28318531f * j / cols;
    float r = 1.0f + 0.05f * std::sin(13.0f * th) * std::cos(7.0f * ph);
    return f4(r * glm::vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
  };
  Tris tris;
  tris.reserve(size_t(rows) * cols * 2);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      tris.push_back({p(i, j), p(i + 1, j), p(i + 1, j + 1)});
      tris.push_back({p(i, j), p(i + 1, j + 1), p(i, j + 1)});
    }
  }
  auto bounds = bounds_of(tris);
  double best = 1e30;
  Bvh bvh;
  for (int rep = 0; rep < 3; ++rep) {  // best of three: the machine is shared
    auto t0 = std::chrono::steady_clock::now();
    bvh = clpt::build_bvh(bounds);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  const double rate = bounds.size() / best / 1e6;
  check_tree(bvh, bounds, {});
  RecordProperty("triangles", std::to_string(bounds.size()));
  RecordProperty("build_mtris_per_s", std::to_string(rate));
  std::cout << "[ build ] " << bounds.size() << " triangles in " << best * 1e3 << " ms: " << rate
            << " Mtris/s (single thread), depth " << bvh.depth << ", " << bvh.leaf_count << " leaves, SAH "
            << bvh.sah_cost << "\n";
}

}  // namespace
