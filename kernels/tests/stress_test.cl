/*
 * kernels/tests/stress_test.cl — the device side of the stress suite (tests/stress/, issue #7).
 *
 * trace_closest / trace_any (traverse_test.cl) for the watertightness and hostile-ray cases, and
 * spawn_trace for the self-intersection case: it traces a primary ray, rebuilds the surface at its
 * closest hit exactly as the renderer does (kernels/material.cl surface_at: the point from the
 * barycentrics, the geometric normal cross / length, turned towards the incoming ray as
 * integrator.cl's trace_path does; integrator.cl spawn_ray: offset_ray_origin_bound of
 * kernels/common.h towards the side the new ray leaves to, tmin 0), spawns one secondary ray and traces it. The
 * host then counts secondary rays that hit the triangle (or the surface) they left.
 * Keep the reconstruction in step with the integrator's: it is what the test is about.
 *
 * Built like the renderer's program (-cl-std=CL1.2 -DCLPT_BVH_STACK_SIZE=…, default FP contraction,
 * no -cl-fp32-correctly-rounded-divide-sqrt), so the numbers are the renderer's.
 */
#include "common.h"
#include "traverse_test.cl"

/* spawn[i].x (as uint bits, low byte) selects how the secondary ray leaves; n is the geometric normal turned
 * towards the side the primary ray came from, (t, b, n) the frame make_basis(n) builds. */
#define STRESS_SPAWN_MIRROR 0u    /* mirror reflection of the primary direction about n */
#define STRESS_SPAWN_THROUGH 1u   /* the primary direction: through the surface to its far side */
#define STRESS_SPAWN_LOCAL 2u     /* direction spawn[i].yzw in the frame (t, b, n): z > 0 reflects,
                                     z < 0 transmits; z = cos 89.9° is a grazing shadow ray */
#define STRESS_SPAWN_POINT 3u     /* a shadow ray to the point p + spawn[i].yzw (frame (t, b, n)) with
                                     tmax 1, as the integrator's shadow rays towards emitters */

/* Ored into the mode: spawn with the ulp-based offset_ray_origin the renderer used before its
 * error-bound offset (tests/stress/test_self_intersection.cpp, BigTrianglesNearTheOrigin), so the
 * two are measured on the same rays. */
#define STRESS_SPAWN_PREVIOUS 0x100u

HitRecord stress_hit_record(const Hit* h) {
  HitRecord r;
  r.t = h->t;
  r.u = h->u;
  r.v = h->v;
  r.triangle = h->triangle;
  return r;
}

/* primary_hits[i]: closest hit of rays[i]. When it hits, secondary_rays[i] is the spawned ray
 * (origin.w = tmin, direction.w = tmax) and secondary_hits[i] its closest hit; otherwise both are
 * zero with triangle CLPT_INVALID_INDEX. */
__kernel void spawn_trace(__global const ClptNode* nodes, __global const TriangleGeom* tris,
                          __global const RayRecord* rays, __global const float4* spawn,
                          __global HitRecord* primary_hits, __global RayRecord* secondary_rays,
                          __global HitRecord* secondary_hits, uint count) {
  const uint i = (uint)get_global_id(0);
  if (i >= count) return;
  const Ray ray = clpt_ray_from_record(rays[i]);
  Hit hit;
  intersect_closest(nodes, tris, &ray, &hit);
  primary_hits[i] = stress_hit_record(&hit);

  RayRecord out_ray;
  out_ray.origin = (float4)(0.0f);
  out_ray.direction = (float4)(0.0f);
  Hit second;
  second.t = 0.0f;
  second.u = 0.0f;
  second.v = 0.0f;
  second.triangle = CLPT_INVALID_INDEX;
  if (hit.triangle != CLPT_INVALID_INDEX) {
    /* ---- The surface at the hit: material.cl's surface_at (position, geometric normal) ---- */
    const TriangleGeom g = tris[hit.triangle];
    const float3 v0 = xyz(g.v0), v1 = xyz(g.v1), v2 = xyz(g.v2);
    const float w = 1.0f - hit.u - hit.v;
    const float3 p = w * v0 + hit.u * v1 + hit.v * v2;
    const float3 c = cross(v1 - v0, v2 - v0);
    float3 ng = c / length(c);
    const float3 wo = -ray.direction;
    if (dot(ng, wo) < 0.0f) ng = -ng;

    /* ---- The new direction ---- */
    const float4 s = spawn[i];
    const uint mode = as_uint(s.x) & 0xffu;
    const bool previous = (as_uint(s.x) & STRESS_SPAWN_PREVIOUS) != 0u;
    float3 t, b;
    make_basis(ng, &t, &b);
    const float3 d = normalize(ray.direction);
    float3 dir = d;
    if (mode == STRESS_SPAWN_MIRROR) dir = d - 2.0f * dot(d, ng) * ng;
    if (mode == STRESS_SPAWN_LOCAL || mode == STRESS_SPAWN_POINT) dir = from_local(s.yzw, t, b, ng);

    /* ---- integrator.cl's spawn_ray ---- */
    Ray r2;
    const float3 side = dot(dir, ng) > 0.0f ? ng : -ng;
    r2.origin = previous ? offset_ray_origin(p, side)
                         : offset_ray_origin_bound(p, side, triangle_point_error(v0, v1, v2, w, hit.u, hit.v));
    r2.direction = dir;
    r2.tmin = 0.0f;
    r2.tmax = INFINITY;
    if (mode == STRESS_SPAWN_POINT) {
      r2.direction = (p + dir) - r2.origin;
      r2.tmax = 1.0f;
    }
    intersect_closest(nodes, tris, &r2, &second);
    out_ray.origin = (float4)(r2.origin, r2.tmin);
    out_ray.direction = (float4)(r2.direction, r2.tmax);
  }
  secondary_rays[i] = out_ray;
  secondary_hits[i] = stress_hit_record(&second);
}
