/* kernels/common.h — small math shared by the kernel stages. */
#ifndef CLPT_COMMON_H
#define CLPT_COMMON_H

#include "shared/layout.h"

#define CLPT_PI 3.14159265358979323846f
#define CLPT_INV_PI 0.31830988618379067154f

float3 xyz(float4 v) { return (float3)(v.x, v.y, v.z); }

float luminance(float3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

float max_component(float3 c) { return fmax(c.x, fmax(c.y, c.z)); }

bool all_finite(float3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

/* Orthonormal basis around a unit vector n (Duff et al. 2017, "Building an Orthonormal Basis,
 * Revisited"): branch-free and continuous except at n.z = 0's sign flip. */
void make_basis(float3 n, float3* t, float3* b) {
  float sign = n.z >= 0.0f ? 1.0f : -1.0f;
  float a = -1.0f / (sign + n.z);
  float c = n.x * n.y * a;
  *t = (float3)(1.0f + sign * n.x * n.x * a, sign * c, -sign * n.x);
  *b = (float3)(c, sign + n.y * n.y * a, -n.y);
}

float3 to_local(float3 v, float3 t, float3 b, float3 n) {
  return (float3)(dot(v, t), dot(v, b), dot(v, n));
}

float3 from_local(float3 v, float3 t, float3 b, float3 n) { return v.x * t + v.y * b + v.z * n; }

/* Ray origin offset off a surface (Wächter & Binder, Ray Tracing Gems ch. 6, "A Fast and Robust
 * Method for Avoiding Self-Intersection"): move p along the geometric normal n by a number of ulps
 * proportional to its magnitude (integer steps on the float bits), and by a fixed small distance
 * near the origin where ulps are tiny. n must point to the side the new ray leaves towards. */
#define CLPT_OFFSET_ORIGIN (1.0f / 32.0f)
#define CLPT_OFFSET_FLOAT_SCALE (1.0f / 65536.0f)
#define CLPT_OFFSET_INT_SCALE 256.0f

float offset_component(float p, float n) {
  int of_i = (int)(CLPT_OFFSET_INT_SCALE * n);
  float p_i = as_float(as_int(p) + (p < 0.0f ? -of_i : of_i));
  return fabs(p) < CLPT_OFFSET_ORIGIN ? p + CLPT_OFFSET_FLOAT_SCALE * n : p_i;
}

float3 offset_ray_origin(float3 p, float3 n) {
  return (float3)(offset_component(p.x, n.x), offset_component(p.y, n.y),
                  offset_component(p.z, n.z));
}

/* The renderer's offset (pbrt-v4's, Pharr et al., "Physically Based Rendering" 4th ed., 6.8.6): a
 * point rebuilt from barycentrics, b0·v0 + b1·v1 + b2·v2 in float, is off the true triangle by at
 * most γ7·Σ|b_i·v_i| per axis — a bound that grows with the vertices' magnitude, not the point's, so
 * it holds for large triangles seen near their centre or near the origin, where the ulp-based
 * offset above falls short (tests/stress: BigTiltedQuadNearTheOrigin) or is far too large (tiny
 * scenes). The triangle test's conservative t (kernels/intersect.cl) is its other half. */
float3 triangle_point_error(float3 v0, float3 v1, float3 v2, float b0, float b1, float b2) {
  const float gamma7 = (7.0f * 0x1p-24f) / (1.0f - 7.0f * 0x1p-24f);
  return gamma7 * (fabs(b0 * v0) + fabs(b1 * v1) + fabs(b2 * v2));
}

/* Moves p along n (the side the new ray leaves to) by the error bound projected on n, then one
 * float further per coordinate, so the origin is strictly on that side of the true surface. On an
 * axis-aligned plane through 0 the bound along n is exactly 0 and the one-float step a denormal,
 * which devices that flush denormals turn back into 0; a floor of 1e-3 of the other axes' bound
 * keeps the offset a normal float there, far below any real feature. */
float3 offset_ray_origin_bound(float3 p, float3 n, float3 err) {
  const float d = fmax(dot(fabs(n), err), 1e-3f * (err.x + err.y + err.z));
  float3 o = p + d * n;
  o.x = n.x > 0.0f ? nextafter(o.x, INFINITY) : (n.x < 0.0f ? nextafter(o.x, -INFINITY) : o.x);
  o.y = n.y > 0.0f ? nextafter(o.y, INFINITY) : (n.y < 0.0f ? nextafter(o.y, -INFINITY) : o.y);
  o.z = n.z > 0.0f ? nextafter(o.z, INFINITY) : (n.z < 0.0f ? nextafter(o.z, -INFINITY) : o.z);
  return o;
}

#endif /* CLPT_COMMON_H */
