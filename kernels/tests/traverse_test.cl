/*
 * kernels/tests/traverse_test.cl — traversal-only kernels for tests and benchmarks: one work-item per
 * ray, rays and hits in the shared RayRecord / HitRecord layout (origin.w = tmin, direction.w = tmax).
 * Built with the same options as the renderer (CLPT_BVH_STACK_SIZE from the BVH's depth).
 */
#include "intersect.cl"

Ray clpt_ray_from_record(const RayRecord rec) {
  Ray ray;
  ray.origin = rec.origin.xyz;
  ray.direction = rec.direction.xyz;
  ray.tmin = rec.origin.w;
  ray.tmax = rec.direction.w;
  return ray;
}

/* hits[i]: the closest hit of rays[i]; t = tmax and triangle = CLPT_INVALID_INDEX when none. */
__kernel void trace_closest(__global const ClptNode* CLPT_RESTRICT nodes, __global const TriangleGeom* CLPT_RESTRICT tris,
                            __global const RayRecord* CLPT_RESTRICT rays, __global HitRecord* hits, uint count) {
  const uint i = (uint)get_global_id(0);
  if (i >= count) return;
  const Ray ray = clpt_ray_from_record(rays[i]);
  Hit hit;
  intersect_closest(nodes, tris, &ray, &hit);
  HitRecord out;
  out.t = hit.t;
  out.u = hit.u;
  out.v = hit.v;
  out.triangle = hit.triangle;
  hits[i] = out;
}

/* occluded[i]: 1 when rays[i] hits anything in (tmin, tmax), else 0. */
__kernel void trace_any(__global const ClptNode* CLPT_RESTRICT nodes, __global const TriangleGeom* CLPT_RESTRICT tris,
                        __global const RayRecord* CLPT_RESTRICT rays, __global uint* occluded, uint count) {
  const uint i = (uint)get_global_id(0);
  if (i >= count) return;
  const Ray ray = clpt_ray_from_record(rays[i]);
  occluded[i] = intersect_any(nodes, tris, &ray) ? 1u : 0u;
}

#ifdef CLPT_TRAV_COUNT
/* The work of each ray's closest-hit and any-hit traversal (CLPT_TRAV_COUNT in intersect.cl). */
__kernel void trace_work(__global const ClptNode* nodes, __global const TriangleGeom* tris,
                         __global const RayRecord* rays, __global uint2* work, uint count) {
  const uint i = (uint)get_global_id(0);
  if (i >= count) return;
  const Ray ray = clpt_ray_from_record(rays[i]);
  Hit closest, any;
  clpt_traverse(nodes, tris, &ray, &closest, false);
  clpt_traverse(nodes, tris, &ray, &any, true);
  work[i] = (uint2)(closest.work, any.work);
}
#endif
