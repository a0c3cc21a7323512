/*
 * kernels/intersect.cl — ray/BVH traversal and the watertight ray–triangle test.
 *
 * The host reference (host/bvh/traverse.cpp) performs the same float operations in the same order,
 * so the two report the same hit: same triangle, bit-identical t, u, v. Change one, change the other.
 * That needs, from the program build: no -cl-fast-relaxed-math / -cl-finite-math-only (the slab test
 * and the NaN guards rely on IEEE NaN/Inf), no -cl-mad-enable, and -cl-fp32-correctly-rounded-divide-sqrt
 * (the host divides exactly; OpenCL's default division may be off by 2.5 ulp). Contraction of a·b + c
 * into fma is switched off inside each function below: a fused edge function rounds differently for
 * the two triangles sharing an edge, and the test is only watertight when it rounds the same.
 *
 * Interface (private structs; float3 is fine here, never in kernels/shared/):
 *   intersect_triangle(ray, tri, hit): tri is a private copy; hit->t is read as the current tmax.
 *   intersect_closest(nodes, tris, ray, hit): sets hit->t = ray->tmax first; hit->triangle is
 *     CLPT_INVALID_INDEX when nothing is hit in (tmin, tmax).
 *   intersect_any(nodes, tris, ray): true when any triangle is hit in (tmin, tmax).
 * Barycentrics: u weighs v1, v weighs v2; the hit point is (1 − u − v)·v0 + u·v1 + v·v2.
 * Rays with a non-finite origin or direction, a zero direction or !(tmin < tmax) hit nothing.
 * Rays whose origin lies more than 4096 scene extents from the root box, or whose direction has a
 * component beyond 2^64, are first moved / rescaled (clpt_reorigin, issue #7); no other ray is.
 *
 * Stack: a far child is pushed only when the near one is an inner node, so the traversal holds at
 * most Bvh::depth entries (host/bvh/bvh.h); the host passes -DCLPT_BVH_STACK_SIZE=<≥ max(depth, 1)>.
 *
 * Hit filter (alpha-tested, stochastically transparent and single-sided materials): an includer that
 * defines CLPT_HIT_FILTER first declares a type HitFilter and
 *   bool clpt_hit_filter(const HitFilter* f, const TriangleGeom* tri, uint index, float3 dir,
 *                        float t, float u, float v)
 * (kernels/material.cl). intersect_closest / intersect_any then take a `const HitFilter*` last and
 * ask it about every candidate that passes the triangle test; a rejected candidate neither counts
 * nor shortens the ray. Without CLPT_HIT_FILTER the code below is the unfiltered traversal.
 */
#ifndef CLPT_INTERSECT_CL
#define CLPT_INTERSECT_CL

#include "shared/layout.h"

#ifndef CLPT_BVH_STACK_SIZE
#define CLPT_BVH_STACK_SIZE 64
#endif

/* The kernels' read-only scene arguments are declared `__global const T* CLPT_RESTRICT`. Empty by
 * default; -DCLPT_RESTRICT=restrict promises the compiler that nothing the kernel writes aliases
 * them (then NVIDIA may load them through the read-only cache and move loads past stores). Opt-in
 * until measured on the GPU (tests/bench/RESULTS.md). */
#ifndef CLPT_RESTRICT
#define CLPT_RESTRICT
#endif

/* ---- Traversal variants (issue #3): opt-in -D options for A/B benchmarks, none by default ----
 * Without any of them the traversal below is exactly the default one (the host twin's). With them
 * the closest hit is the same (t, triangle) except where two triangles tie at exactly the same t
 * (the first visited wins); clpt_trace_bench --variants checks that on every ray.
 *   CLPT_TRAV_STACK_LOCAL  the stack lives in a __local array the kernel declares (OpenCL allows
 *                          __local only at kernel scope): intersect_closest / intersect_any take a
 *                          `__local uint* stack` last, the work-item's first entry, entries
 *                          CLPT_TRAV_WG apart (interleaved, so a wavefront's pushes hit distinct banks).
 *   CLPT_TRAV_STACK_TNEAR  the private stack holds (child index, count, entry t) instead of a slot: a
 *                          pop compares the stored entry t with the current hit (the same decision
 *                          as re-testing the box: tn does not depend on the hit) without re-reading
 *                          the node. Not with CLPT_TRAV_STACK_LOCAL.
 *   CLPT_TRAV_ORDER_DIR    near child by the ray direction (the child whose box centre lies further
 *                          back along d first) instead of by entry distance.
 *   CLPT_TRAV_WHILE_WHILE  Aila & Laine's while-while loop (below), with its own t-near stack.
 *   CLPT_BVH_WIDE_BITLOOP  (wide BVH) clpt_wide_cull walks the passing children's bit mask instead of
 *                          an 8-entry private array; the same decisions.
 *   CLPT_TRI_SELECT        the triangle test permutes the vertices to (kx, ky, kz) by selects instead
 *                          of shuffle with a runtime mask: the same values, so the same hits. */
/* The BVH layout: binary (BvhNode, the default) or the compressed 8-wide one (WideBvhNode,
 * -DCLPT_BVH_WIDE; host/bvh/wide_bvh.h). Kernels take `__global const ClptNode*`. */
#ifdef CLPT_BVH_WIDE
typedef WideBvhNode ClptNode;
#if defined(CLPT_TRAV_STACK_LOCAL) || defined(CLPT_TRAV_STACK_TNEAR) || defined(CLPT_TRAV_ORDER_DIR)
#error "the traversal variants CLPT_TRAV_STACK_LOCAL/TNEAR/ORDER_DIR are for the binary BVH"
#endif
#else
typedef BvhNode ClptNode;
#endif

#if defined(CLPT_TRAV_WHILE_WHILE) && (defined(CLPT_TRAV_STACK_LOCAL) || defined(CLPT_TRAV_STACK_TNEAR) || \
                                      defined(CLPT_TRAV_ORDER_DIR) || defined(CLPT_BVH_WIDE))
#error "CLPT_TRAV_WHILE_WHILE is a binary-BVH traversal with its own stack and order"
#endif
#if defined(CLPT_TRAV_STACK_LOCAL) && defined(CLPT_TRAV_STACK_TNEAR)
#error "CLPT_TRAV_STACK_LOCAL and CLPT_TRAV_STACK_TNEAR do not combine"
#endif
#ifdef CLPT_TRAV_STACK_LOCAL
#ifndef CLPT_TRAV_WG
#error "CLPT_TRAV_STACK_LOCAL needs CLPT_TRAV_WG (the work-group size)"
#endif
#define CLPT_STACK_PARAM , __local uint* stack_base
#define CLPT_STACK_ARG , stack_base
#define CLPT_STACK(i) stack_base[(i) * (uint)CLPT_TRAV_WG]
#else
#define CLPT_STACK_PARAM
#define CLPT_STACK_ARG
#define CLPT_STACK(i) stack[i]
#endif

#ifdef CLPT_HIT_FILTER
#define CLPT_FILTER_PARAM , const HitFilter* filter
#define CLPT_FILTER_ARG , filter
#define CLPT_LEAF_FILTER_PARAM , const HitFilter* filter, float3 filter_dir
#define CLPT_LEAF_FILTER_ARG , filter, ray->direction
#else
#define CLPT_FILTER_PARAM
#define CLPT_FILTER_ARG
#define CLPT_LEAF_FILTER_PARAM
#define CLPT_LEAF_FILTER_ARG
#endif

/* Ize 2013: the far slab distance grown by 2·γ(3) = 3 ulp of 1 keeps the rounded box test conservative. */
#define CLPT_SLAB_SLACK (3.0f * 0x1p-23f)
/* Culling against the current hit and tmin uses a wider margin: a triangle's computed t may lie a
 * few ulp outside its box's slab interval, and culling that box would make the result depend on the
 * visit order (host and device, BVH and brute force must agree). */
#define CLPT_CULL_SLACK 0x1p-16f

typedef struct Ray {
  float3 origin;
  float3 direction; /* need not be unit length; t is in units of it */
  float tmin;
  float tmax;
} Ray;

typedef struct Hit {
  float t;
  float u, v;    /* barycentrics of v1 and v2 */
  uint triangle; /* index into the triangle arrays (leaf order), CLPT_INVALID_INDEX if none */
#ifdef CLPT_TRAV_COUNT
  uint work;     /* nodes visited + triangles tested, counted as the host twin's TraversalStats */
#endif
} Hit;

/* CLPT_TRAV_COUNT (tests only): the traversal counts its work into Hit::work, so a test can check
 * that the device culls exactly as the host twin does (not only that it finds the same hits). */
#ifdef CLPT_TRAV_COUNT
#define CLPT_COUNT_WORK(h, n) ((h)->work += (n))
#else
#define CLPT_COUNT_WORK(h, n) ((void)0)
#endif

/* Per-ray constants of the watertight test (Woop, Benthin & Wald 2013) and of the box test. */
typedef struct RayPre {
  float4 org;    /* w = 0 */
  float3 inv;    /* 1 / direction: ±inf for a zero component */
  int3 neg;      /* -1 where inv < 0: the near slab plane is the box max */
  uint4 perm;    /* (kx, ky, kz, 3): kz the dominant axis, kx/ky swapped when dir[kz] < 0 */
  float sx, sy, sz;
  float tmin;     /* triangle acceptance: tmin < t < current t */
  float tmin_box; /* tmin lowered by the cull margin */
} RayPre;

float clpt_axis(float3 v, uint k) { return k == 0u ? v.x : (k == 1u ? v.y : v.z); }

bool clpt_ray_valid(const Ray* r) {
  const bool finite = isfinite(r->origin.x) && isfinite(r->origin.y) && isfinite(r->origin.z) &&
                      isfinite(r->direction.x) && isfinite(r->direction.y) && isfinite(r->direction.z);
  const bool nonzero = r->direction.x != 0.0f || r->direction.y != 0.0f || r->direction.z != 0.0f;
  return finite && nonzero && r->tmin < r->tmax;
}

RayPre clpt_ray_setup(const Ray* ray) {
#pragma OPENCL FP_CONTRACT OFF
  RayPre r;
  const float3 d = ray->direction;
  r.org = (float4)(ray->origin, 0.0f);
  r.inv = (float3)(1.0f / d.x, 1.0f / d.y, 1.0f / d.z);
  r.neg = isless(r.inv, (float3)(0.0f));
  /* Dominant axis; ties go to the lower axis (as on the host). */
  const float ax = fabs(d.x), ay = fabs(d.y), az = fabs(d.z);
  const uint kz = ax >= ay ? (ax >= az ? 0u : 2u) : (ay >= az ? 1u : 2u);
  uint kx = kz == 2u ? 0u : kz + 1u;
  uint ky = kx == 2u ? 0u : kx + 1u;
  if (clpt_axis(d, kz) < 0.0f) {
    const uint t = kx;
    kx = ky;
    ky = t;
  }
  r.perm = (uint4)(kx, ky, kz, 3u);
  const float dz = clpt_axis(d, kz);
  r.sx = clpt_axis(d, kx) / dz;
  r.sy = clpt_axis(d, ky) / dz;
  r.sz = 1.0f / dz;
  r.tmin = ray->tmin;
  r.tmin_box = ray->tmin - fabs(ray->tmin) * CLPT_CULL_SLACK;
  return r;
}

/* a·b − c·d with the exact sign (Kahan's algorithm; exactly 0 when a·b == c·d). The paper falls back
 * to double; fma needs no fp64 and is correctly rounded on every device and on the host. */
float clpt_diff_of_products(float a, float b, float c, float d) {
#pragma OPENCL FP_CONTRACT OFF
  const float w = c * d;
  const float e = fma(-c, d, w);
  const float f = fma(a, b, -w);
  return f + e;
}

#ifdef CLPT_TRI_SELECT
/* shuffle(v, perm) for perm.w == 3 by selects (w is not used): the same values, without a
 * runtime-indexed vector, which a GPU compiler may lower to a trip through memory. */
float4 clpt_permute(float4 v, uint4 p) {
  return (float4)(clpt_axis(v.xyz, p.x), clpt_axis(v.xyz, p.y), clpt_axis(v.xyz, p.z), v.w);
}
#endif

/* The watertight test, both windings. On a hit with tmin < t < tmax writes t, u, v. */
bool clpt_triangle(const RayPre* r, const TriangleGeom* tri, float tmax, Hit* hit) {
#pragma OPENCL FP_CONTRACT OFF
  /* Vertices relative to the origin, permuted to (kx, ky, kz). */
#ifdef CLPT_TRI_SELECT
  const float4 a = clpt_permute(tri->v0 - r->org, r->perm);
  const float4 b = clpt_permute(tri->v1 - r->org, r->perm);
  const float4 c = clpt_permute(tri->v2 - r->org, r->perm);
#else
  const float4 a = shuffle(tri->v0 - r->org, r->perm);
  const float4 b = shuffle(tri->v1 - r->org, r->perm);
  const float4 c = shuffle(tri->v2 - r->org, r->perm);
#endif
  /* Shear so that the ray runs along +z. */
  const float ax = a.x - r->sx * a.z, ay = a.y - r->sy * a.z;
  const float bx = b.x - r->sx * b.z, by = b.y - r->sy * b.z;
  const float cx = c.x - r->sx * c.z, cy = c.y - r->sy * c.z;
  /* Scaled barycentrics (edge functions): U belongs to v0, V to v1, W to v2. */
  float u = cx * by - cy * bx;
  float v = ax * cy - ay * cx;
  /* Early out: two non-zero edge functions already carry their exact signs (see below). */
  if ((u < 0.0f && v > 0.0f) || (u > 0.0f && v < 0.0f)) return false;
  float w = bx * ay - by * ax;
  /* A float difference of two rounded products has the exact difference's sign or is 0 (rounding
   * is monotonic); only a 0 needs the exact recomputation. */
  if (u == 0.0f || v == 0.0f || w == 0.0f) {
    u = clpt_diff_of_products(cx, by, cy, bx);
    v = clpt_diff_of_products(ax, cy, ay, cx);
    w = clpt_diff_of_products(bx, ay, by, ax);
  }
  /* Same signs (zero counts as either): inside for either winding. Written so NaN fails. */
  if (!((u >= 0.0f && v >= 0.0f && w >= 0.0f) || (u <= 0.0f && v <= 0.0f && w <= 0.0f))) return false;
  const float det = u + v + w;
  if (det == 0.0f) return false;
  const float az = r->sz * a.z, bz = r->sz * b.z, cz = r->sz * c.z;
  const float t_scaled = u * az + v * bz + w * cz;
  /* The final t is compared (not t_scaled against tmax·det): the rounded products can disagree
   * with t by an ulp, and closest hit must be the exact minimum of the computed t's. */
  const float rcp = 1.0f / det;
  const float t = t_scaled * rcp;
  if (!(t > r->tmin && t < tmax)) return false;
  /* Conservative t (pbrt-v4, Pharr et al., 4th ed., 6.8.4): a computed t within its own rounding
   * bound of 0 may belong to a ray that starts on the triangle (a spawned ray offset by the error
   * bound of its origin, kernels/common.h): no hit. The bounds follow the operations above. */
  {
    const float g2 = (2.0f * 0x1p-24f) / (1.0f - 2.0f * 0x1p-24f);
    const float g3 = (3.0f * 0x1p-24f) / (1.0f - 3.0f * 0x1p-24f);
    const float g5 = (5.0f * 0x1p-24f) / (1.0f - 5.0f * 0x1p-24f);
    const float max_zt = fmax(fabs(az), fmax(fabs(bz), fabs(cz)));
    const float max_xt = fmax(fabs(ax), fmax(fabs(bx), fabs(cx)));
    const float max_yt = fmax(fabs(ay), fmax(fabs(by), fabs(cy)));
    /* The shear x − sx·z (|sx| ≤ 1) works on the unscaled z: its error scales with that z, not
     * with the z scaled to t units (they differ for rays whose direction is not unit length). */
    const float max_zr = fmax(fabs(a.z), fmax(fabs(b.z), fabs(c.z)));
    const float delta_z = g3 * max_zt;
    const float delta_x = g5 * (max_xt + max_zr);
    const float delta_y = g5 * (max_yt + max_zr);
    const float delta_e = 2.0f * (g2 * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    const float max_e = fmax(fabs(u), fmax(fabs(v), fabs(w)));
    const float delta_t = 3.0f * (g3 * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * fabs(rcp);
    if (!(t > delta_t)) return false;
  }
  hit->t = t;
  hit->u = v * rcp;
  hit->v = w * rcp;
  return true;
}

bool intersect_triangle(const Ray* ray, const TriangleGeom* tri, Hit* hit) {
  if (!clpt_ray_valid(ray)) return false;
  const RayPre r = clpt_ray_setup(ray);
  return clpt_triangle(&r, tri, hit->t, hit);
}

/* Slab test of one child box (lo.xyz, hi.xyz) against [tmin, tbest]. The near plane per axis is
 * chosen by the sign of 1/d, so the only NaN is 0·inf: a zero direction component with the origin
 * exactly on that slab plane, a ray in the box's boundary plane, which counts as inside. The
 * accumulators drop NaN (x > acc ? x : acc keeps acc), which is exactly that. */
bool clpt_box(const RayPre* r, float4 lo, float4 hi, float tbest, float* tnear) {
#pragma OPENCL FP_CONTRACT OFF
  const float3 np = select(lo.xyz, hi.xyz, r->neg);
  const float3 fp = select(hi.xyz, lo.xyz, r->neg);
  const float3 n = (np - r->org.xyz) * r->inv;
  const float3 f = (fp - r->org.xyz) * r->inv;
  float tn = r->tmin_box;
  tn = n.x > tn ? n.x : tn;
  tn = n.y > tn ? n.y : tn;
  tn = n.z > tn ? n.z : tn;
  float tf = INFINITY;
  tf = f.x < tf ? f.x : tf;
  tf = f.y < tf ? f.y : tf;
  tf = f.z < tf ? f.z : tf;
  tf = tf + fabs(tf) * CLPT_SLAB_SLACK;
  const float tb = tbest + fabs(tbest) * CLPT_CULL_SLACK;
  tf = tb < tf ? tb : tf;
  *tnear = tn;
  /* tn = +Inf: every slab distance overflowed (an origin near FLT_MAX, a denormal direction). No
   * triangle can be accepted at t = +Inf, so such a box is missed instead of visited. */
  return tn <= tf && tn < INFINITY;
}

/* ---- Far origins (issue #7) ----
 * An origin more than CLPT_FAR_RATIO scene extents (L-inf) from the root box makes every slab distance
 * round to nearly the same t, so no box is culled and the traversal walks the tree (an origin 1e30
 * away cost 70x a normal ray). Such a ray is first moved along itself to just before the root box:
 * origin' = fma(s, d, origin) (one rounding, so origin' lies on the ray to within its own ulp), with
 * s the box entry minus a back-off of max(2^-20 |entry|, extent / max|d|): more than the entry's
 * rounding error, so origin' is before the box and no hit is lost. Each step gains a factor ~2^20;
 * it repeats until origin' is within 4 extents. The traversal then runs from origin' in
 * (tmin - shift, tmax - shift) and adds shift back to t. Rays that start closer (every normal ray)
 * are left exactly as they are; a far ray that misses the root box is done.
 * Huge directions (max |d| > 2^64) are first scaled by 2^-64 (t by 2^64; both exact): otherwise 1/d
 * and the t's are denormal, which costs a CPU several times a normal ray (and loses precision). */
#define CLPT_FAR_RATIO 4096.0f
#define CLPT_FAR_STEPS 16

/* L-inf distance from p to the box [lo, hi]; 0 inside. */
float clpt_box_distance(float3 p, float3 lo, float3 hi) {
#pragma OPENCL FP_CONTRACT OFF
  const float3 d = fmax(fmax(lo - p, p - hi), (float3)(0.0f));
  return fmax(d.x, fmax(d.y, d.z));
}

/* False when a far ray misses the scene; otherwise *ray is the ray to traverse, and a hit at t on it
 * is at (*shift + t) · *scale on the caller's ray. */
bool clpt_reorigin(__global const ClptNode* nodes, Ray* ray, float* shift, float* scale) {
#pragma OPENCL FP_CONTRACT OFF
  *shift = 0.0f;
  *scale = 1.0f;
  {
    const float3 ad = fabs(ray->direction);
    if (fmax(ad.x, fmax(ad.y, ad.z)) > 0x1p64f) {
      ray->direction = ray->direction * 0x1p-64f;
      ray->tmin = ray->tmin * 0x1p64f;
      ray->tmax = ray->tmax * 0x1p64f;
      *scale = 0x1p-64f;
    }
  }
#ifdef CLPT_BVH_WIDE
  /* Node 0 is the exact scene box (layout.h). */
  __global const float4* n4 = (__global const float4*)nodes;
  const float4 h0 = n4[0], h1 = n4[1];
  const float3 lo = h0.xyz, hi = h1.xyz;
  if (!(lo.x <= hi.x)) return true;
#else
  __global const float4* n4 = (__global const float4*)nodes;
  const float4 lo0 = n4[0], hi0 = n4[1], lo1 = n4[2], hi1 = n4[3];
  const bool v0 = as_uint(lo0.w) != CLPT_INVALID_INDEX, v1 = as_uint(lo1.w) != CLPT_INVALID_INDEX;
  if (!v0 && !v1) return true;
  const float3 lo = v0 && v1 ? fmin(lo0.xyz, lo1.xyz) : (v0 ? lo0.xyz : lo1.xyz);
  const float3 hi = v0 && v1 ? fmax(hi0.xyz, hi1.xyz) : (v0 ? hi0.xyz : hi1.xyz);
#endif
  const float3 ext = hi - lo;
  const float extent = fmax(ext.x, fmax(ext.y, ext.z));
  if (!(clpt_box_distance(ray->origin, lo, hi) > CLPT_FAR_RATIO * extent)) return true;
  const float3 ad = fabs(ray->direction);
  const float dmax = fmax(ad.x, fmax(ad.y, ad.z));
  const float tmin = ray->tmin, tmax = ray->tmax;
  float s = 0.0f;
  for (int k = 0; k < CLPT_FAR_STEPS; ++k) {
    const RayPre r = clpt_ray_setup(ray);
    float tn;
    if (!clpt_box(&r, (float4)(lo, 0.0f), (float4)(hi, 0.0f), ray->tmax, &tn)) return false;
    const float step = tn - fmax(fabs(tn) * 0x1p-20f, extent / dmax);
    if (!isfinite(step)) return false;
    ray->origin = fma((float3)(step), ray->direction, ray->origin);
    s = s + step;
    ray->tmin = tmin - s;
    ray->tmax = tmax - s;
    if (!(clpt_box_distance(ray->origin, lo, hi) > 4.0f * extent)) break;
  }
  *shift = s;
  return !isinf(ray->origin.x) && !isinf(ray->origin.y) && !isinf(ray->origin.z) && ray->tmin < ray->tmax;
}

/* Intersects triangles [first, first + count); true when an any-hit query may stop. */
bool clpt_leaf(__global const TriangleGeom* tris, const RayPre* r, uint first, uint count, bool any,
               Hit* hit, bool* found CLPT_LEAF_FILTER_PARAM) {
  CLPT_COUNT_WORK(hit, count);
  for (uint i = first; i < first + count; ++i) {
    const TriangleGeom tri = tris[i];
#ifdef CLPT_HIT_FILTER
    Hit cand = *hit;
    if (clpt_triangle(r, &tri, hit->t, &cand) &&
        clpt_hit_filter(filter, &tri, i, filter_dir, cand.t, cand.u, cand.v)) {
      *hit = cand;
#else
    if (clpt_triangle(r, &tri, hit->t, hit)) {
#endif
      hit->triangle = i;
      *found = true;
      if (any) return true;
    }
  }
  return false;
}

#if !defined(CLPT_BVH_WIDE) && defined(CLPT_TRAV_WHILE_WHILE)
/* While-while traversal (Aila & Laine 2009, without the warp vote OpenCL C 1.2 lacks): an inner loop
 * visits nodes and pops the stack until it holds a leaf, then the leaf is intersected, so the lanes
 * of a SIMD group more often run node visits together and leaf tests together. The stack holds
 * (child index, count, entry t) for inner and leaf children; a pop culls by the stored entry t as
 * CLPT_TRAV_STACK_TNEAR does. The near child is taken first, except that an inner near child with a
 * leaf far child tests the leaf first (the closest hit is the same up to exact ties in t). */
bool clpt_traverse_from(__global const BvhNode* nodes, __global const TriangleGeom* tris, const Ray* ray,
                        Hit* hit, bool any CLPT_FILTER_PARAM) {
  const RayPre r = clpt_ray_setup(ray);
  uint stack_index[CLPT_BVH_STACK_SIZE + 1], stack_count[CLPT_BVH_STACK_SIZE + 1];
  float stack_t[CLPT_BVH_STACK_SIZE + 1];
  uint sp = 0u;
  bool found = false;
  uint node = 0u;
  for (;;) {
    uint leaf_first = 0u, leaf_count = 0u;
    while (leaf_count == 0u) {
      if (node == CLPT_INVALID_INDEX) {
        if (sp == 0u) break;
        --sp;
        const float tb = hit->t + fabs(hit->t) * CLPT_CULL_SLACK;
        if (!(stack_t[sp] <= tb)) continue;
        if (stack_count[sp] > 0u) {
          leaf_first = stack_index[sp];
          leaf_count = stack_count[sp];
        } else {
          node = stack_index[sp];
        }
        continue;
      }
      CLPT_COUNT_WORK(hit, 1u);
      __global const float4* n4 = (__global const float4*)(nodes + node);
      const float4 lo0 = n4[0], hi0 = n4[1], lo1 = n4[2], hi1 = n4[3];
      float t0 = 0.0f, t1 = 0.0f;
      const bool h0 = as_uint(lo0.w) != CLPT_INVALID_INDEX && clpt_box(&r, lo0, hi0, hit->t, &t0);
      const bool h1 = as_uint(lo1.w) != CLPT_INVALID_INDEX && clpt_box(&r, lo1, hi1, hit->t, &t1);
      node = CLPT_INVALID_INDEX;
      const bool swap = h0 && h1 && t1 < t0;
      for (uint k = 0u; k < 2u; ++k) {
        const bool one = (k == 0u) == swap;
        if (!(one ? h1 : h0)) continue;
        const uint cindex = as_uint(one ? lo1.w : lo0.w), ccount = as_uint(one ? hi1.w : hi0.w);
        const float ct = one ? t1 : t0;
        if (ccount > 0u && leaf_count == 0u) {
          leaf_first = cindex;
          leaf_count = ccount;
        } else if (ccount == 0u && node == CLPT_INVALID_INDEX) {
          node = cindex;
        } else if (sp < (uint)CLPT_BVH_STACK_SIZE + 1u) {
          stack_index[sp] = cindex;
          stack_count[sp] = ccount;
          stack_t[sp++] = ct;
        }
      }
    }
    if (leaf_count == 0u) return found;
    if (clpt_leaf(tris, &r, leaf_first, leaf_count, any, hit, &found CLPT_LEAF_FILTER_ARG)) return true;
  }
}
#elif !defined(CLPT_BVH_WIDE)
/* Nearest child first, with an explicit stack of child slots (node·2 + child). Leaf children are
 * intersected when their parent is visited; a far child is pushed only when the near one is an inner
 * node (see the stack bound above). Popped slots are re-tested against the shortened ray. Nodes are
 * read as four float4 (min + index, max + count per child) so each child costs two 16-byte fetches. */
bool clpt_traverse_from(__global const BvhNode* nodes, __global const TriangleGeom* tris, const Ray* ray,
                        Hit* hit, bool any CLPT_FILTER_PARAM CLPT_STACK_PARAM) {
  const RayPre r = clpt_ray_setup(ray);
#ifdef CLPT_TRAV_STACK_TNEAR
  uint stack_index[CLPT_BVH_STACK_SIZE], stack_count[CLPT_BVH_STACK_SIZE];
  float stack_t[CLPT_BVH_STACK_SIZE];
#elif !defined(CLPT_TRAV_STACK_LOCAL)
  uint stack[CLPT_BVH_STACK_SIZE];
#endif
  uint sp = 0u;
  bool found = false;
  uint node = 0u;
  for (;;) {
    /* ---- Inner node: both boxes, nearer first ---- */
    CLPT_COUNT_WORK(hit, 1u);
    __global const float4* n4 = (__global const float4*)(nodes + node);
    const float4 lo0 = n4[0], hi0 = n4[1], lo1 = n4[2], hi1 = n4[3];
    float t0 = 0.0f, t1 = 0.0f;
    const bool h0 = as_uint(lo0.w) != CLPT_INVALID_INDEX && clpt_box(&r, lo0, hi0, hit->t, &t0);
    const bool h1 = as_uint(lo1.w) != CLPT_INVALID_INDEX && clpt_box(&r, lo1, hi1, hit->t, &t1);
#ifdef CLPT_TRAV_ORDER_DIR
    const float3 dc = (lo1.xyz + hi1.xyz) - (lo0.xyz + hi0.xyz);
    const bool one_first = dc.x * ray->direction.x + dc.y * ray->direction.y + dc.z * ray->direction.z < 0.0f;
    const int first = h0 && h1 ? (one_first ? 1 : 0) : (h0 ? 0 : (h1 ? 1 : -1));
#else
    const int first = h0 && h1 ? (t1 < t0 ? 1 : 0) : (h0 ? 0 : (h1 ? 1 : -1));
#endif
    const int second = h0 && h1 ? 1 - first : -1;
    uint next = CLPT_INVALID_INDEX;
    if (first >= 0) {
      const float4 alo = first == 0 ? lo0 : lo1, ahi = first == 0 ? hi0 : hi1;
      const uint acount = as_uint(ahi.w);
      if (acount > 0u) {
        if (clpt_leaf(tris, &r, as_uint(alo.w), acount, any, hit, &found CLPT_LEAF_FILTER_ARG)) return true;
        if (second >= 0) {
          const float4 blo = second == 0 ? lo0 : lo1, bhi = second == 0 ? hi0 : hi1;
          float tb;
          if (clpt_box(&r, blo, bhi, hit->t, &tb)) { /* again: the near leaf may have shortened the ray */
            const uint bcount = as_uint(bhi.w);
            if (bcount > 0u) {
              if (clpt_leaf(tris, &r, as_uint(blo.w), bcount, any, hit, &found CLPT_LEAF_FILTER_ARG)) return true;
            } else {
              next = as_uint(blo.w);
            }
          }
        }
      } else {
        next = as_uint(alo.w);
        if (second >= 0) {
          /* Never overflows for a stack of ≥ depth entries; if it did, dropping the entry (a missed
           * subtree) is better than writing past the array. */
#ifdef CLPT_TRAV_STACK_TNEAR
          if (sp < (uint)CLPT_BVH_STACK_SIZE) {
            const bool s1 = second == 1;
            stack_index[sp] = as_uint(s1 ? lo1.w : lo0.w);
            stack_count[sp] = as_uint(s1 ? hi1.w : hi0.w);
            stack_t[sp++] = s1 ? t1 : t0;
          }
#else
          if (sp < (uint)CLPT_BVH_STACK_SIZE) CLPT_STACK(sp++) = node * 2u + (uint)second;
#endif
        }
      }
    }
    /* ---- Nothing to descend into: pop, re-testing the box against the shortened ray ---- */
    while (next == CLPT_INVALID_INDEX) {
      if (sp == 0u) return found;
#ifdef CLPT_TRAV_STACK_TNEAR
      --sp;
      /* clpt_box's decision for this box: tn <= tf held at the push, and only tbest changed. */
      const float tb = hit->t + fabs(hit->t) * CLPT_CULL_SLACK;
      if (!(stack_t[sp] <= tb)) continue;
      const uint ccount = stack_count[sp], cindex = stack_index[sp];
#else
      const uint slot = CLPT_STACK(--sp);
      __global const float4* c4 = (__global const float4*)(nodes + (slot >> 1)) + 2u * (slot & 1u);
      const float4 clo = c4[0], chi = c4[1];
      float tc;
      if (!clpt_box(&r, clo, chi, hit->t, &tc)) continue;
      const uint ccount = as_uint(chi.w), cindex = as_uint(clo.w);
#endif
      if (ccount > 0u) {
        if (clpt_leaf(tris, &r, cindex, ccount, any, hit, &found CLPT_LEAF_FILTER_ARG)) return true;
      } else {
        next = cindex;
      }
    }
    node = next;
  }
}
#endif /* !CLPT_BVH_WIDE */

#ifdef CLPT_BVH_WIDE
/* ---- The compressed 8-wide BVH (Ylitie, Karras & Laine 2017; layout.h's WideBvhNode) ----
 * A node visit decodes and tests its 8 child boxes (p + q·2^e: the product is exact, the sum rounds
 * once, as on the host; then the binary traversal's clpt_box, so the culling is as conservative),
 * collects the inner children it hits as bits at slot ^ octant and the leaf triangles it hits as bits
 * at their offsets, tests those triangles at once, and descends into the inner child of the highest
 * bit, pushing the rest of that group as (child base, bits | imask << 8). Each descent pushes at most
 * one group, so the stack holds at most the wide BVH's depth entries (host/bvh/wide_bvh.h). */
uint clpt_byte(uint lo, uint hi, uint i) { return ((i < 4u ? lo : hi) >> (8u * (i & 3u))) & 0xffu; }

/* The 8 children's box decisions from their near (n*) and far (f*) slab distances, as clpt_box
 * decides one box: fmax / fmin drop a NaN operand exactly as its `x > acc ? x : acc` accumulators
 * do. The last step is not fmin: tf is NaN where a zero direction component puts the box behind
 * the origin (-inf + inf from the slack), and must stay NaN so that the box is culled, as
 * clpt_box's `tb < tf ? tb : tf` keeps it; fmin would drop it for tb and visit every such box (rays
 * along an axis, a sun at the zenith, cost 100x more on PoCL before). Inner children that pass set
 * bit slot ^ oct of *hits, leaf triangles their bits of *tri_hits (meta bytes meta_lo, meta_hi). */
void clpt_wide_cull(const RayPre* r, float tbest, float8 nx, float8 ny, float8 nz, float8 fx, float8 fy,
                    float8 fz, uint meta_lo, uint meta_hi, uint oct, uint* hits, uint* tri_hits) {
#pragma OPENCL FP_CONTRACT OFF
  const float8 tn = fmax(nz, fmax(ny, fmax(nx, (float8)(r->tmin_box))));
  float8 tf = fmin(fz, fmin(fy, fmin(fx, (float8)(INFINITY))));
  tf = tf + fabs(tf) * CLPT_SLAB_SLACK;
  const float tb = tbest + fabs(tbest) * CLPT_CULL_SLACK;
  tf = select(tf, (float8)(tb), isless((float8)(tb), tf));
  const int8 in = isless(tn, (float8)(INFINITY)) & islessequal(tn, tf) &
                  convert_int8(as_uchar8((uint2)(meta_lo, meta_hi)) != (uchar8)(0));
#ifdef CLPT_BVH_WIDE_BITLOOP
  /* Opt-in A/B variant: the passing children as a bit mask, visited by a loop over its set bits
   * (no private array, no branch per empty child). The same bits result. */
  const int8 b = in & (int8)(1, 2, 4, 8, 16, 32, 64, 128);
  uint m = (uint)(b.s0 | b.s1 | b.s2 | b.s3 | b.s4 | b.s5 | b.s6 | b.s7);
  while (m != 0u) {
    const uint i = 31u - clz(m & (0u - m));
    m &= m - 1u;
    const uint meta = clpt_byte(meta_lo, meta_hi, i);
    if ((meta & 0x1fu) >= 24u) *hits |= 1u << (i ^ oct);
    else *tri_hits |= (meta >> 5) << (meta & 0x1fu);
  }
#else
  int lane[8];
  vstore8(in, 0, lane);
#pragma unroll
  for (uint i = 0u; i < 8u; ++i) {
    if (!lane[i]) continue;
    const uint meta = clpt_byte(meta_lo, meta_hi, i);
    if ((meta & 0x1fu) >= 24u) *hits |= 1u << (i ^ oct);
    else *tri_hits |= (meta >> 5) << (meta & 0x1fu);
  }
#endif
}

bool clpt_traverse_from(__global const ClptNode* nodes, __global const TriangleGeom* tris, const Ray* ray,
                        Hit* hit, bool any CLPT_FILTER_PARAM CLPT_STACK_PARAM) {
#pragma OPENCL FP_CONTRACT OFF
  const RayPre r = clpt_ray_setup(ray);
  const uint oct = (ray->direction.x < 0.0f ? 4u : 0u) | (ray->direction.y < 0.0f ? 2u : 0u) |
                   (ray->direction.z < 0.0f ? 1u : 0u);
  uint2 stack[CLPT_BVH_STACK_SIZE];
  uint sp = 0u;
  bool found = false;
  /* The current group: the root as the only (inner, slot 0) child of a pseudo-node. */
  uint g_base = 1u, g_hits = 1u << oct, g_imask = 1u;
  for (;;) {
    uint tri_base = 0u, tri_hits = 0u;
    if (g_hits != 0u) {
      const uint k = 31u - clz(g_hits);
      g_hits &= ~(1u << k);
      const uint slot = k ^ oct;
      const uint node = g_base + popcount(g_imask & ((1u << slot) - 1u));
      /* Never overflows for a stack of ≥ depth entries; if it did, dropping the group (missed
       * subtrees) is better than writing past the array. */
      if (g_hits != 0u && sp < (uint)CLPT_BVH_STACK_SIZE) stack[sp++] = (uint2)(g_base, g_hits | g_imask << 8);
      CLPT_COUNT_WORK(hit, 1u);
      __global const uint4* n4 = (__global const uint4*)(nodes + node);
      const uint4 w0 = n4[0], w1 = n4[1], w2 = n4[2], w3 = n4[3], w4 = n4[4];
      const float3 p = (float3)(as_float(w0.x), as_float(w0.y), as_float(w0.z));
      const float3 scale = (float3)(as_float((w0.w & 0xffu) << 23), as_float(((w0.w >> 8) & 0xffu) << 23),
                                    as_float(((w0.w >> 16) & 0xffu) << 23));
      uint hits = 0u;
#if defined(CLPT_BVH_WIDE_RAYSPACE)
      /* Ray-space decode (Ylitie et al. 2017, opt-in A/B variant): a child plane's slab distance is
       * one fma, q·(s/d) + (p − o)/d, instead of decoding the plane and then (plane − o)/d. It is
       * not the exact decode's number, so each axis gets an error bound e (per node, for every q ≤ 255):
       * the planes fl(p + q·s) the build made conservative differ from p + q·s by ≤ ε|p + q·s|, and
       * the fma path rounds at most 4 times relative to |(p − o)/d| + |q·s/d|; with ε = 2^-24,
       * e = ε·(|p| + 255 s)·|1/d| + 4.01ε·(|a| + 255 |b|). Near distances are lowered and far ones
       * raised by e, so the test is conservative, then clpt_wide_cull as in the exact path.
       * A zero direction component takes a huge finite 1/d (2^64, its sign): the infinite one would
       * give inf − inf = NaN in the fma. Closest hits stay brute force's; the work (boxes kept) is at
       * least the exact decode's, so this variant is outside the host twin's work equality. */
      {
        const float3 inv = select(r.inv, copysign((float3)(0x1p64f), r.inv), isinf(r.inv));
        const float3 a = (p - r.org.xyz) * inv;
        const float3 b = scale * inv;
        const float3 e = 0x1p-24f * (fabs(p) + 255.0f * scale) * fabs(inv) +
                         (4.01f * 0x1p-24f) * (fabs(a) + 255.0f * fabs(b));
        const float8 tlx = fma(convert_float8(as_uchar8(w2.xy)), (float8)(b.x), (float8)(a.x));
        const float8 tly = fma(convert_float8(as_uchar8(w2.zw)), (float8)(b.y), (float8)(a.y));
        const float8 tlz = fma(convert_float8(as_uchar8(w3.xy)), (float8)(b.z), (float8)(a.z));
        const float8 thx = fma(convert_float8(as_uchar8(w3.zw)), (float8)(b.x), (float8)(a.x));
        const float8 thy = fma(convert_float8(as_uchar8(w4.xy)), (float8)(b.y), (float8)(a.y));
        const float8 thz = fma(convert_float8(as_uchar8(w4.zw)), (float8)(b.z), (float8)(a.z));
        /* inv < 0: the max plane is the near one. */
        const float8 nx = (r.neg.x ? thx : tlx) - e.x, fx = (r.neg.x ? tlx : thx) + e.x;
        const float8 ny = (r.neg.y ? thy : tly) - e.y, fy = (r.neg.y ? tly : thy) + e.y;
        const float8 nz = (r.neg.z ? thz : tlz) - e.z, fz = (r.neg.z ? tlz : thz) + e.z;
        clpt_wide_cull(&r, hit->t, nx, ny, nz, fx, fy, fz, w1.z, w1.w, oct, &hits, &tri_hits);
      }
#elif defined(CLPT_BVH_WIDE_SCALAR)
      /* One child at a time (the A/B baseline of the float8 version below). */
#pragma unroll
      for (uint i = 0u; i < 8u; ++i) {
        const uint meta = clpt_byte(w1.z, w1.w, i);
        if (meta == 0u) continue;
        const float3 qlo = (float3)((float)clpt_byte(w2.x, w2.y, i), (float)clpt_byte(w2.z, w2.w, i),
                                    (float)clpt_byte(w3.x, w3.y, i));
        const float3 qhi = (float3)((float)clpt_byte(w3.z, w3.w, i), (float)clpt_byte(w4.x, w4.y, i),
                                    (float)clpt_byte(w4.z, w4.w, i));
        const float3 lo = p + qlo * scale, hi = p + qhi * scale;
        float tn;
        if (!clpt_box(&r, (float4)(lo, 0.0f), (float4)(hi, 0.0f), hit->t, &tn)) continue;
        if ((meta & 0x1fu) >= 24u) hits |= 1u << (i ^ oct);
        else tri_hits |= (meta >> 5) << (meta & 0x1fu);
      }
#else
      /* All 8 children at once in float8 (SIMD lanes on a CPU; a GPU runs the same scalar work as a
       * loop): the same operations as clpt_box per lane, so every lane decides as clpt_box would. */
      {
        const float8 lx = p.x + convert_float8(as_uchar8(w2.xy)) * scale.x;
        const float8 ly = p.y + convert_float8(as_uchar8(w2.zw)) * scale.y;
        const float8 lz = p.z + convert_float8(as_uchar8(w3.xy)) * scale.z;
        const float8 hx = p.x + convert_float8(as_uchar8(w3.zw)) * scale.x;
        const float8 hy = p.y + convert_float8(as_uchar8(w4.xy)) * scale.y;
        const float8 hz = p.z + convert_float8(as_uchar8(w4.zw)) * scale.z;
        const float8 nx = ((r.neg.x ? hx : lx) - r.org.x) * r.inv.x;
        const float8 ny = ((r.neg.y ? hy : ly) - r.org.y) * r.inv.y;
        const float8 nz = ((r.neg.z ? hz : lz) - r.org.z) * r.inv.z;
        const float8 fx = ((r.neg.x ? lx : hx) - r.org.x) * r.inv.x;
        const float8 fy = ((r.neg.y ? ly : hy) - r.org.y) * r.inv.y;
        const float8 fz = ((r.neg.z ? lz : hz) - r.org.z) * r.inv.z;
        clpt_wide_cull(&r, hit->t, nx, ny, nz, fx, fy, fz, w1.z, w1.w, oct, &hits, &tri_hits);
      }
#endif
      g_base = w1.x;
      g_hits = hits;
      g_imask = w0.w >> 24;
      tri_base = w1.y;
    } else {
      if (sp == 0u) return found;
      const uint2 e = stack[--sp];
      g_base = e.x;
      g_hits = e.y & 0xffu;
      g_imask = e.y >> 8;
      continue;
    }
    while (tri_hits != 0u) {
      const uint j = 31u - clz(tri_hits);
      tri_hits &= ~(1u << j);
      if (clpt_leaf(tris, &r, tri_base + j, 1u, any, hit, &found CLPT_LEAF_FILTER_ARG)) return true;
    }
  }
}
#endif /* CLPT_BVH_WIDE */

bool clpt_traverse(__global const ClptNode* nodes, __global const TriangleGeom* tris, const Ray* ray,
                   Hit* hit, bool any CLPT_FILTER_PARAM CLPT_STACK_PARAM) {
  hit->t = ray->tmax;
  hit->u = 0.0f;
  hit->v = 0.0f;
  hit->triangle = CLPT_INVALID_INDEX;
#ifdef CLPT_TRAV_COUNT
  hit->work = 0u;
#endif
  if (!clpt_ray_valid(ray)) return false;
  Ray moved = *ray;
  float shift, scale;
  if (!clpt_reorigin(nodes, &moved, &shift, &scale)) return false;
  hit->t = moved.tmax;
  const bool found = clpt_traverse_from(nodes, tris, &moved, hit, any CLPT_FILTER_ARG CLPT_STACK_ARG);
  if (shift != 0.0f || scale != 1.0f) hit->t = found ? (shift + hit->t) * scale : ray->tmax; /* back to its own t */
  return found;
}

bool intersect_closest(__global const ClptNode* nodes, __global const TriangleGeom* tris, const Ray* ray,
                       Hit* hit CLPT_FILTER_PARAM CLPT_STACK_PARAM) {
  return clpt_traverse(nodes, tris, ray, hit, false CLPT_FILTER_ARG CLPT_STACK_ARG);
}

bool intersect_any(__global const ClptNode* nodes, __global const TriangleGeom* tris,
                   const Ray* ray CLPT_FILTER_PARAM CLPT_STACK_PARAM) {
  Hit hit;
  return clpt_traverse(nodes, tris, ray, &hit, true CLPT_FILTER_ARG CLPT_STACK_ARG);
}

#endif /* CLPT_INTERSECT_CL */
