// Host reference traversal: the watertight triangle test, the ray–box test and the stack traversal,
// written operation for operation like kernels/intersect.cl so host and device report the same hit
// (same triangle, bit-identical t, u, v). Change one, change the other.
//
// What "the same" needs from both compilers: IEEE float32 with denormals, no contraction of a·b + c
// into fma (an fma rounds once where the kernel rounds twice, and the edge functions below are only
// watertight when a shared edge is computed with the same roundings from both triangles), and
// correctly rounded division (the device program is built with -cl-fp32-correctly-rounded-divide-sqrt).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <utility>
#include <vector>

#include "bvh/bvh.h"
#include "bvh/wide_bvh.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

namespace clpt {
namespace {

constexpr float kInf = INFINITY;
// Ize 2013 ("Robust BVH ray traversal"): the far slab distance grown by 2·γ(3) = 3 ulp of 1 keeps the
// rounded box test conservative.
constexpr float kSlabSlack = 3.0f * 0x1p-23f;
// Boxes are culled against the current hit and tmin with a wider relative margin (2^-16): a
// triangle's t is the depth of a point of the triangle computed with rounding, which can lie a few
// ulp outside the box's slab interval. Culling such a box would make the result depend on the visit
// order (a BVH and brute force could then disagree); the margin costs a handful of box visits.
constexpr float kCullSlack = 0x1p-16f;

// Per-ray constants of the watertight test (Woop, Benthin & Wald 2013) and of the box test.
struct RayPre {
  float org[3];
  float inv[3];    // 1 / direction: ±inf for a zero component (handled by the slab test)
  bool neg[3];     // inv < 0: the near slab plane is the box max
  int kx, ky, kz;  // kz: dominant axis of the direction; kx, ky swapped when dir[kz] < 0 (winding)
  float sx, sy, sz;
  float tmin;      // triangle acceptance: tmin < t < current t
  float tmin_box;  // tmin lowered by the cull margin
};

// Rays the traversal refuses outright (no hit, no work): non-finite origin or direction, a zero
// direction, or an empty interval (!(tmin < tmax), NaN included). The triangle test alone rejects
// these too (through NaN), but up front they cost nothing and never walk the tree.
bool ray_valid(const HostRay& r) {
  bool finite = std::isfinite(r.origin.x) && std::isfinite(r.origin.y) && std::isfinite(r.origin.z) &&
                std::isfinite(r.direction.x) && std::isfinite(r.direction.y) && std::isfinite(r.direction.z);
  bool nonzero = r.direction.x != 0.0f || r.direction.y != 0.0f || r.direction.z != 0.0f;
  return finite && nonzero && r.tmin < r.tmax;
}

RayPre setup(const HostRay& ray) {
  RayPre r;
  const float d[3] = {ray.direction.x, ray.direction.y, ray.direction.z};
  r.org[0] = ray.origin.x, r.org[1] = ray.origin.y, r.org[2] = ray.origin.z;
  for (int a = 0; a < 3; ++a) {
    r.inv[a] = 1.0f / d[a];
    r.neg[a] = r.inv[a] < 0.0f;
  }
  // Dominant axis; ties go to the lower axis (the kernel uses the same rule).
  const float ax = std::fabs(d[0]), ay = std::fabs(d[1]), az = std::fabs(d[2]);
  r.kz = ax >= ay ? (ax >= az ? 0 : 2) : (ay >= az ? 1 : 2);
  r.kx = r.kz == 2 ? 0 : r.kz + 1;
  r.ky = r.kx == 2 ? 0 : r.kx + 1;
  if (d[r.kz] < 0.0f) std::swap(r.kx, r.ky);
  r.sx = d[r.kx] / d[r.kz];
  r.sy = d[r.ky] / d[r.kz];
  r.sz = 1.0f / d[r.kz];
  r.tmin = ray.tmin;
  r.tmin_box = ray.tmin - std::fabs(ray.tmin) * kCullSlack;
  return r;
}

// a·b − c·d with the exact sign (Kahan's algorithm with fma; exactly 0 when a·b == c·d). The
// paper recomputes in double instead; fma needs no fp64 on the device and is correctly rounded on
// both sides. Only used when the float result is 0, the one case where float loses the sign.
inline float diff_of_products(float a, float b, float c, float d) {
  float w = c * d;
  float e = std::fma(-c, d, w);
  float f = std::fma(a, b, -w);
  return f + e;
}

// The watertight test. Accepts both windings. On a hit with tmin < t < tmax, writes t and the
// barycentrics: u = V/det is the weight of v1, v = W/det the weight of v2 (U/det that of v0), i.e.
// the hit point is (1 − u − v)·v0 + u·v1 + v·v2.
inline bool triangle(const RayPre& r, const TriangleGeom& tri, float tmax, HostHit* hit) {
  // Vertices relative to the origin, components read in the permuted order (kx, ky, kz): the same
  // subtractions the kernel does on whole float4s before its shuffle. memcpy: a float view of the
  // struct without stepping across its members.
  float p[12];
  static_assert(sizeof(TriangleGeom) == sizeof(p), "three float4 vertices");
  std::memcpy(p, &tri, sizeof(p));
  const int kx = r.kx, ky = r.ky, kz = r.kz;
  const float a_x = p[kx] - r.org[kx], a_y = p[ky] - r.org[ky], a_z = p[kz] - r.org[kz];
  const float b_x = p[4 + kx] - r.org[kx], b_y = p[4 + ky] - r.org[ky], b_z = p[4 + kz] - r.org[kz];
  const float c_x = p[8 + kx] - r.org[kx], c_y = p[8 + ky] - r.org[ky], c_z = p[8 + kz] - r.org[kz];
  // Shear so that the ray runs along +z.
  const float ax = a_x - r.sx * a_z, ay = a_y - r.sy * a_z;
  const float bx = b_x - r.sx * b_z, by = b_y - r.sy * b_z;
  const float cx = c_x - r.sx * c_z, cy = c_y - r.sy * c_z;
  // Scaled barycentrics (edge functions); U belongs to v0, V to v1, W to v2.
  float u = cx * by - cy * bx;
  float v = ax * cy - ay * cx;
  // Early out: two non-zero edge functions already carry their exact signs (see below).
  if ((u < 0.0f && v > 0.0f) || (u > 0.0f && v < 0.0f)) return false;
  float w = bx * ay - by * ax;
  // A float difference of two rounded products has the exact product difference's sign or is 0
  // (rounding is monotonic); only a 0 needs the exact recomputation.
  if (u == 0.0f || v == 0.0f || w == 0.0f) {
    u = diff_of_products(cx, by, cy, bx);
    v = diff_of_products(ax, cy, ay, cx);
    w = diff_of_products(bx, ay, by, ax);
  }
  // Same signs (zero counts as either): inside for either winding. Written so NaN fails.
  if (!((u >= 0.0f && v >= 0.0f && w >= 0.0f) || (u <= 0.0f && v <= 0.0f && w <= 0.0f))) return false;
  const float det = u + v + w;
  if (det == 0.0f) return false;  // ray in the triangle's plane (or a degenerate triangle)
  const float az = r.sz * a_z, bz = r.sz * b_z, cz = r.sz * c_z;
  const float t_scaled = u * az + v * bz + w * cz;
  // The paper compares t_scaled against tmax·det with the sign of det folded in, to avoid the
  // division. Those rounded products can disagree with the final t by an ulp, and then which of two
  // nearly equal hits wins depends on the visit order; comparing the final t (written so NaN fails)
  // makes closest hit the exact minimum of the computed t's, whatever the order.
  const float rcp = 1.0f / det;
  const float t = t_scaled * rcp;
  if (!(t > r.tmin && t < tmax)) return false;
  // Conservative t (pbrt-v4 6.8.4), the kernel's operations: a t within its rounding bound of 0
  // may belong to a ray starting on the triangle, so it is no hit.
  {
    const float g2 = (2.0f * 0x1p-24f) / (1.0f - 2.0f * 0x1p-24f);
    const float g3 = (3.0f * 0x1p-24f) / (1.0f - 3.0f * 0x1p-24f);
    const float g5 = (5.0f * 0x1p-24f) / (1.0f - 5.0f * 0x1p-24f);
    const float max_zt = std::fmax(std::fabs(az), std::fmax(std::fabs(bz), std::fabs(cz)));
    const float max_xt = std::fmax(std::fabs(ax), std::fmax(std::fabs(bx), std::fabs(cx)));
    const float max_yt = std::fmax(std::fabs(ay), std::fmax(std::fabs(by), std::fabs(cy)));
    // The shear works on the unscaled z (kernel comment).
    const float max_zr = std::fmax(std::fabs(a_z), std::fmax(std::fabs(b_z), std::fabs(c_z)));
    const float delta_z = g3 * max_zt;
    const float delta_x = g5 * (max_xt + max_zr);
    const float delta_y = g5 * (max_yt + max_zr);
    const float delta_e = 2.0f * (g2 * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    const float max_e = std::fmax(std::fabs(u), std::fmax(std::fabs(v), std::fabs(w)));
    const float delta_t = 3.0f * (g3 * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * std::fabs(rcp);
    if (!(t > delta_t)) return false;
    hit->t_error = delta_t;
  }
  hit->t = t;
  hit->u = v * rcp;
  hit->v = w * rcp;
  return true;
}

// Slab test of one child box against [tmin, tbest]. The near plane per axis is chosen by the sign of
// 1/d, so the only NaN is 0·inf: a zero direction component with the origin exactly on that slab
// plane, i.e. a ray in the box's boundary plane, which counts as inside. The accumulators drop NaN
// (x > acc ? x : acc keeps acc), which is exactly that.
inline bool box(const RayPre& r, const BvhChild& c, float tbest, float* tnear) {
  const float lo[3] = {c.min_x, c.min_y, c.min_z};
  const float hi[3] = {c.max_x, c.max_y, c.max_z};
  float tn = r.tmin_box;
  float tf = kInf;
  for (int i = 0; i < 3; ++i) {
    const float n = ((r.neg[i] ? hi[i] : lo[i]) - r.org[i]) * r.inv[i];
    const float f = ((r.neg[i] ? lo[i] : hi[i]) - r.org[i]) * r.inv[i];
    tn = n > tn ? n : tn;
    tf = f < tf ? f : tf;
  }
  tf = tf + std::fabs(tf) * kSlabSlack;
  const float tb = tbest + std::fabs(tbest) * kCullSlack;
  tf = tb < tf ? tb : tf;
  *tnear = tn;
  // tn = +Inf: every slab distance overflowed (an origin near FLT_MAX, a denormal direction). No
  // triangle can be accepted at t = +Inf, so such a box is missed instead of visited.
  return tn <= tf && tn < kInf;
}

// ---- Far origins (issue #7; the kernel's clpt_reorigin, which explains it) ----
// An origin more than kFarRatio extents (L-inf) from the scene box is moved along the ray to just
// before it, in steps that each gain ~2^20, before the traversal; the traversal runs from there in
// (tmin - shift, tmax - shift) and adds shift back to t. Directions with max |d| > 2^64 are first
// scaled by 2^-64 (t by 2^64, both exact), which keeps 1/d and the t's out of the denormals.
constexpr float kFarRatio = 4096.0f;
constexpr int kFarSteps = 16;

float box_distance(const float p[3], const float lo[3], const float hi[3]) {
  float m = 0.0f;
  for (int i = 0; i < 3; ++i) m = std::fmax(m, std::fmax(std::fmax(lo[i] - p[i], p[i] - hi[i]), 0.0f));
  return m;
}

// False when a far ray misses the box [lo, hi] (the scene's); otherwise *ray is the ray to traverse,
// and its hit at t is at (*shift + t) · *scale on the caller's ray (shift 0 and scale 1 for every
// ray that starts within kFarRatio extents and has max |d| <= 2^64).
bool reorigin(const float lo[3], const float hi[3], HostRay* ray, float* shift, float* scale) {
  *shift = 0.0f;
  *scale = 1.0f;
  if (std::fmax(std::fabs(ray->direction.x), std::fmax(std::fabs(ray->direction.y), std::fabs(ray->direction.z))) >
      0x1p64f) {
    ray->direction = ray->direction * 0x1p-64f;
    ray->tmin = ray->tmin * 0x1p64f;
    ray->tmax = ray->tmax * 0x1p64f;
    *scale = 0x1p-64f;
  }
  const float extent = std::fmax(hi[0] - lo[0], std::fmax(hi[1] - lo[1], hi[2] - lo[2]));
  float o[3] = {ray->origin.x, ray->origin.y, ray->origin.z};
  if (!(box_distance(o, lo, hi) > kFarRatio * extent)) return true;
  const float d[3] = {ray->direction.x, ray->direction.y, ray->direction.z};
  const float dmax = std::fmax(std::fabs(d[0]), std::fmax(std::fabs(d[1]), std::fabs(d[2])));
  const float tmin = ray->tmin, tmax = ray->tmax;
  BvhChild root{};
  root.min_x = lo[0], root.min_y = lo[1], root.min_z = lo[2];
  root.max_x = hi[0], root.max_y = hi[1], root.max_z = hi[2];
  float s = 0.0f;
  for (int k = 0; k < kFarSteps; ++k) {
    const RayPre r = setup(*ray);
    float tn;
    if (!box(r, root, ray->tmax, &tn)) return false;
    const float step = tn - std::fmax(std::fabs(tn) * 0x1p-20f, extent / dmax);
    if (!std::isfinite(step)) return false;
    for (int i = 0; i < 3; ++i) o[i] = std::fma(step, d[i], o[i]);
    ray->origin = glm::vec3(o[0], o[1], o[2]);
    s = s + step;
    ray->tmin = tmin - s;
    ray->tmax = tmax - s;
    if (!(box_distance(o, lo, hi) > 4.0f * extent)) break;
  }
  *shift = s;
  return !std::isinf(o[0]) && !std::isinf(o[1]) && !std::isinf(o[2]) && ray->tmin < ray->tmax;
}

// The root box: the union of node 0's children (false when it has none).
bool root_box(const Bvh& bvh, float lo[3], float hi[3]) {
  bool any = false;
  for (const BvhChild& c : bvh.nodes[0].child) {
    if (c.index == CLPT_INVALID_INDEX) continue;
    const float clo[3] = {c.min_x, c.min_y, c.min_z}, chi[3] = {c.max_x, c.max_y, c.max_z};
    for (int i = 0; i < 3; ++i) {
      lo[i] = any ? std::fmin(lo[i], clo[i]) : clo[i];
      hi[i] = any ? std::fmax(hi[i], chi[i]) : chi[i];
    }
    any = true;
  }
  return any;
}

// Nearest child first with an explicit stack of child slots (node·2 + child). Leaf children are
// intersected when their parent is visited; a far child is pushed only when the near one is an
// inner node, so a visit at inner level L (root 0) holds at most L entries and a push happens only
// towards level ≤ depth: the stack never exceeds bvh.depth entries (bvh.h).
template <bool kAny>
bool traverse_from(const Bvh& bvh, const std::vector<TriangleGeom>& tris, const HostRay& ray, HostHit* hit,
                   TraversalStats* stats) {
  const RayPre r = setup(ray);

  constexpr uint32_t kLocal = 128;
  uint32_t local[kLocal];
  std::vector<uint32_t> heap;
  const uint32_t capacity = bvh_stack_size(bvh);
  uint32_t* stack = local;
  if (capacity > kLocal) heap.resize(capacity), stack = heap.data();
  uint32_t sp = 0;

  const BvhNode* nodes = bvh.nodes.data();
  bool found = false;
  // Intersects a leaf's triangles; for any-hit, true at the first hit.
  auto leaf = [&](const BvhChild& c) {
    assert(c.index + c.count <= tris.size());
    if (stats) stats->triangles += c.count;
    for (uint32_t i = c.index; i < c.index + c.count; ++i) {
      if (triangle(r, tris[i], hit->t, hit)) {
        hit->triangle = i;
        found = true;
        if (kAny) return true;
      }
    }
    return false;
  };

  uint32_t node = 0;
  for (;;) {
    // ---- Inner node: both boxes, nearer first ----
    const BvhNode& nd = nodes[node];
    if (stats) ++stats->nodes;
    float t0 = 0.0f, t1 = 0.0f;
    const bool h0 = nd.child[0].index != CLPT_INVALID_INDEX && box(r, nd.child[0], hit->t, &t0);
    const bool h1 = nd.child[1].index != CLPT_INVALID_INDEX && box(r, nd.child[1], hit->t, &t1);
    const int first = h0 && h1 ? (t1 < t0 ? 1 : 0) : (h0 ? 0 : (h1 ? 1 : -1));
    const int second = h0 && h1 ? 1 - first : -1;
    uint32_t next = CLPT_INVALID_INDEX;
    if (first >= 0) {
      const BvhChild& a = nd.child[first];
      if (a.count > 0) {
        if (leaf(a)) return true;
        if (second >= 0) {
          const BvhChild& b = nd.child[second];
          float tb;
          if (box(r, b, hit->t, &tb)) {  // again: the near leaf may have shortened the ray
            if (b.count > 0) {
              if (leaf(b)) return true;
            } else {
              next = b.index;
            }
          }
        }
      } else {
        next = a.index;
        if (second >= 0) {
          assert(sp < capacity && "BVH traversal stack overflow: bvh.depth is wrong");
          if (sp < capacity) stack[sp++] = node * 2u + static_cast<uint32_t>(second);
        }
      }
    }
    // ---- Nothing to descend into: pop, re-testing the box against the shortened ray ----
    while (next == CLPT_INVALID_INDEX) {
      if (sp == 0) return found;
      const uint32_t slot = stack[--sp];
      const BvhChild& c = nodes[slot >> 1].child[slot & 1u];
      float tc;
      if (!box(r, c, hit->t, &tc)) continue;
      if (c.count > 0) {
        if (leaf(c)) return true;
      } else {
        next = c.index;
      }
    }
    assert(next < bvh.nodes.size());
    node = next;
  }
}

// A hit found on the moved / rescaled ray of reorigin, back on the caller's ray: t = (shift + t) · scale
// (as the kernel does), the error bound grown by the rounding of the sum (an ulp of each term).
void back_to_ray(HostHit* hit, bool found, float shift, float scale, float tmax) {
  if (shift == 0.0f && scale == 1.0f) return;
  if (!found) {
    hit->t = tmax;
    return;
  }
  const float sum = shift + hit->t;
  hit->t_error = (hit->t_error + 0x1p-23f * std::fabs(shift) + 0x1p-23f * std::fabs(sum)) * scale;
  hit->t = sum * scale;
}

template <bool kAny>
bool traverse(const Bvh& bvh, const std::vector<TriangleGeom>& tris, const HostRay& ray, HostHit* hit,
              TraversalStats* stats) {
  hit->t = ray.tmax;
  hit->u = hit->v = 0.0f;
  hit->triangle = CLPT_INVALID_INDEX;
  if (!ray_valid(ray) || bvh.nodes.empty()) return false;
  HostRay local = ray;
  float shift = 0.0f, scale = 1.0f, lo[3], hi[3];
  if (root_box(bvh, lo, hi) && !reorigin(lo, hi, &local, &shift, &scale)) return false;
  hit->t = local.tmax;
  const bool found = traverse_from<kAny>(bvh, tris, local, hit, stats);
  back_to_ray(hit, found, shift, scale, ray.tmax);
  return found;
}

// ---- The compressed 8-wide BVH (wide_bvh.h; the kernel's CLPT_BVH_WIDE traversal) ----
// A node visit tests the 8 child boxes (decoded p + q·2^e, then box()), collects the inner children
// it hits as bits at i ^ octant and the leaf triangles it hits as bits at their offsets, tests those
// triangles, and descends into the inner child of highest bit; the rest of that group is pushed as
// (child base, bits, imask). Each descent pushes at most one group, so the stack holds at most
// bvh.depth entries.
template <bool kAny>
bool traverse_wide_from(const WideBvh& bvh, const std::vector<TriangleGeom>& tris, const HostRay& ray,
                        HostHit* hit, TraversalStats* stats) {
  const RayPre r = setup(ray);
  const uint32_t oct = (ray.direction.x < 0.0f ? 4u : 0u) | (ray.direction.y < 0.0f ? 2u : 0u) |
                       (ray.direction.z < 0.0f ? 1u : 0u);
  struct Group {
    uint32_t base, hits, imask;
  };
  std::vector<Group> stack;
  stack.reserve(bvh.depth + 1);
  bool found = false;
  Group g{1u, 1u << oct, 1u};  // the root as the only child of a pseudo-node
  for (;;) {
    uint32_t tri_base = 0, tri_hits = 0;
    if (g.hits != 0) {
      const uint32_t k = 31u - uint32_t(__builtin_clz(g.hits));
      g.hits &= ~(1u << k);
      const uint32_t s = k ^ oct;
      const uint32_t node = g.base + uint32_t(__builtin_popcount(g.imask & ((1u << s) - 1u)));
      if (g.hits != 0) {
        assert(stack.size() < std::max(bvh.depth, 1u) && "wide BVH stack overflow: bvh.depth is wrong");
        stack.push_back(g);
      }
      assert(node < bvh.nodes.size());
      const WideBvhNode& n = bvh.nodes[node];
      if (stats) ++stats->nodes;
      uint32_t hits = 0;
      for (uint32_t i = 0; i < 8; ++i) {
        Aabb b;
        if (!wide_child_box(n, i, &b)) continue;
        BvhChild c{};
        c.min_x = b.min.x, c.min_y = b.min.y, c.min_z = b.min.z;
        c.max_x = b.max.x, c.max_y = b.max.y, c.max_z = b.max.z;
        float tn;
        if (!box(r, c, hit->t, &tn)) continue;
        const uint32_t meta = ((i < 4 ? n.meta_lo : n.meta_hi) >> (8 * (i & 3))) & 0xffu;
        if ((meta & 0x1fu) >= 24u) hits |= 1u << (i ^ oct);
        else tri_hits |= (meta >> 5) << (meta & 0x1fu);
      }
      g = Group{n.child_base, hits, n.exps_imask >> 24};
      tri_base = n.triangle_base;
    } else {
      if (stack.empty()) return found;
      g = stack.back();
      stack.pop_back();
      continue;
    }
    while (tri_hits != 0) {
      const uint32_t j = 31u - uint32_t(__builtin_clz(tri_hits));
      tri_hits &= ~(1u << j);
      const uint32_t i = tri_base + j;
      assert(i < tris.size());
      if (stats) ++stats->triangles;
      if (triangle(r, tris[i], hit->t, hit)) {
        hit->triangle = i;
        found = true;
        if (kAny) return true;
      }
    }
  }
}

template <bool kAny>
bool traverse_wide(const WideBvh& bvh, const std::vector<TriangleGeom>& tris, const HostRay& ray, HostHit* hit,
                   TraversalStats* stats) {
  hit->t = ray.tmax;
  hit->u = hit->v = 0.0f;
  hit->triangle = CLPT_INVALID_INDEX;
  if (!ray_valid(ray) || bvh.nodes.size() < 2) return false;
  HostRay local = ray;
  float shift = 0.0f, scale = 1.0f;
  const WideBvhNode& h = bvh.nodes[0];
  float lo[3] = {h.px, h.py, h.pz}, hi[3];
  std::memcpy(&hi[0], &h.child_base, 4);
  std::memcpy(&hi[1], &h.triangle_base, 4);
  std::memcpy(&hi[2], &h.meta_lo, 4);
  if (lo[0] <= hi[0] && !reorigin(lo, hi, &local, &shift, &scale)) return false;
  hit->t = local.tmax;
  const bool found = traverse_wide_from<kAny>(bvh, tris, local, hit, stats);
  back_to_ray(hit, found, shift, scale, ray.tmax);
  return found;
}

}  // namespace

HostHit intersect_closest_wide(const WideBvh& bvh, const std::vector<TriangleGeom>& triangles, const HostRay& ray,
                               TraversalStats* stats) {
  HostHit hit;
  traverse_wide<false>(bvh, triangles, ray, &hit, stats);
  return hit;
}

bool intersect_any_wide(const WideBvh& bvh, const std::vector<TriangleGeom>& triangles, const HostRay& ray,
                        TraversalStats* stats) {
  HostHit hit;
  return traverse_wide<true>(bvh, triangles, ray, &hit, stats);
}

bool intersect_triangle(const HostRay& ray, const TriangleGeom& tri, HostHit* hit) {
  if (!ray_valid(ray)) return false;
  return triangle(setup(ray), tri, hit->t, hit);
}

HostHit intersect_closest(const Bvh& bvh, const std::vector<TriangleGeom>& triangles, const HostRay& ray,
                          TraversalStats* stats) {
  HostHit hit;
  traverse<false>(bvh, triangles, ray, &hit, stats);
  return hit;
}

bool intersect_any(const Bvh& bvh, const std::vector<TriangleGeom>& triangles, const HostRay& ray,
                   TraversalStats* stats) {
  HostHit hit;
  return traverse<true>(bvh, triangles, ray, &hit, stats);
}

HostHit intersect_brute_force(const std::vector<TriangleGeom>& triangles, const HostRay& ray) {
  HostHit hit;
  hit.t = ray.tmax;
  if (!ray_valid(ray)) return hit;
  // The same far-origin step as the traversal, from the triangles' box (the BVH's root box when
  // the BVH is built over the triangles' own bounds), so the two stay bit-identical for far rays.
  float lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
  for (const TriangleGeom& t : triangles)
    for (const clpt_float4& v : {t.v0, t.v1, t.v2}) {
      const float p[3] = {v.x, v.y, v.z};
      for (int i = 0; i < 3; ++i) lo[i] = std::fmin(lo[i], p[i]), hi[i] = std::fmax(hi[i], p[i]);
    }
  HostRay local = ray;
  float shift = 0.0f, scale = 1.0f;
  if (!triangles.empty() && !reorigin(lo, hi, &local, &shift, &scale)) return hit;
  hit.t = local.tmax;
  const RayPre r = setup(local);
  bool found = false;
  for (uint32_t i = 0; i < triangles.size(); ++i) {
    if (triangle(r, triangles[i], hit.t, &hit)) hit.triangle = i, found = true;
  }
  back_to_ray(&hit, found, shift, scale, ray.tmax);
  return hit;
}

}  // namespace clpt
