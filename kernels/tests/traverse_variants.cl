/*
 * kernels/tests/traverse_variants.cl — the traversal kernels of traverse_test.cl with the launch-side
 * variants of issue #3, for clpt_trace_bench's A/B runs. Without any option these kernels do what
 * traverse_test.cl's do (one work-item per ray); the extra `counter` argument is then unused.
 *   CLPT_TRAV_PERSISTENT   persistent threads (Aila & Laine 2009): the host launches a fixed number
 *                          of work-groups; each work-item takes the next CLPT_TRAV_BATCH rays from the
 *                          global atomic `counter` (0 at launch) until none are left.
 *   CLPT_TRAV_STACK_LOCAL  the traversal stack in __local memory (kernels/intersect.cl); needs
 *                          CLPT_TRAV_WG, the work-group size the host launches with.
 * The traversal-side options (CLPT_TRAV_STACK_TNEAR, CLPT_TRAV_ORDER_DIR) act in intersect.cl.
 */
#include "intersect.cl"

#ifndef CLPT_TRAV_BATCH
#define CLPT_TRAV_BATCH 1
#endif

#ifdef CLPT_TRAV_WG
#define CLPT_TRAV_WG_ATTR __attribute__((reqd_work_group_size(CLPT_TRAV_WG, 1, 1)))
#else
#define CLPT_TRAV_WG_ATTR
#endif

#ifdef CLPT_TRAV_STACK_LOCAL
/* Interleaved: entry k of work-item l at [k · CLPT_TRAV_WG + l]. */
#define CLPT_TRAV_STACK_DECL                                           \
  __local uint stack_mem[CLPT_BVH_STACK_SIZE * CLPT_TRAV_WG];          \
  __local uint* const stack_base = stack_mem + get_local_id(0);
#else
#define CLPT_TRAV_STACK_DECL
#endif

Ray clpt_variant_ray(const RayRecord rec) {
  Ray ray;
  ray.origin = rec.origin.xyz;
  ray.direction = rec.direction.xyz;
  ray.tmin = rec.origin.w;
  ray.tmax = rec.direction.w;
  return ray;
}

void clpt_variant_closest(__global const ClptNode* nodes, __global const TriangleGeom* tris,
                          __global const RayRecord* rays, __global HitRecord* hits, uint i CLPT_STACK_PARAM) {
  const Ray ray = clpt_variant_ray(rays[i]);
  Hit hit;
  intersect_closest(nodes, tris, &ray, &hit CLPT_STACK_ARG);
  HitRecord out;
  out.t = hit.t;
  out.u = hit.u;
  out.v = hit.v;
  out.triangle = hit.triangle;
  hits[i] = out;
}

void clpt_variant_any(__global const ClptNode* nodes, __global const TriangleGeom* tris,
                      __global const RayRecord* rays, __global uint* occluded, uint i CLPT_STACK_PARAM) {
  const Ray ray = clpt_variant_ray(rays[i]);
  occluded[i] = intersect_any(nodes, tris, &ray CLPT_STACK_ARG) ? 1u : 0u;
}

#ifdef CLPT_TRAV_PERSISTENT
/* Rays [first, first + CLPT_TRAV_BATCH) ∩ [0, count) per fetch; stops when the counter passes count. */
#define CLPT_TRAV_LOOP(call)                                                 \
  for (;;) {                                                                 \
    const uint first = atomic_add(counter, (uint)CLPT_TRAV_BATCH);          \
    if (first >= count) return;                                              \
    const uint last = min(first + (uint)CLPT_TRAV_BATCH, count);             \
    for (uint i = first; i < last; ++i) call;                                \
  }
#else
#define CLPT_TRAV_LOOP(call)                 \
  {                                          \
    (void)counter;                           \
    const uint i = (uint)get_global_id(0);   \
    if (i >= count) return;                  \
    call;                                    \
  }
#endif

__kernel CLPT_TRAV_WG_ATTR void trace_closest(__global const ClptNode* nodes, __global const TriangleGeom* tris,
                                              __global const RayRecord* rays, __global HitRecord* hits, uint count,
                                              volatile __global uint* counter) {
  CLPT_TRAV_STACK_DECL
  CLPT_TRAV_LOOP(clpt_variant_closest(nodes, tris, rays, hits, i CLPT_STACK_ARG))
}

__kernel CLPT_TRAV_WG_ATTR void trace_any(__global const ClptNode* nodes, __global const TriangleGeom* tris,
                                          __global const RayRecord* rays, __global uint* occluded, uint count,
                                          volatile __global uint* counter) {
  CLPT_TRAV_STACK_DECL
  CLPT_TRAV_LOOP(clpt_variant_any(nodes, tris, rays, occluded, i CLPT_STACK_ARG))
}
