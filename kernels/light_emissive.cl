/* kernels/light_emissive.cl — emissive triangles as lights: power-weighted choice of a triangle
 * from an alias table (O(1)), then a direction uniform in the solid angle the triangle subtends
 * (Arvo 1995, "Stratified Sampling of Spherical Triangles") — 16× to >1000× less variance than a
 * uniform point on it near and far from the light (tests/bench/RESULTS.md, clpt_emitter_bench) —
 * or, for triangles that subtend less than CLPT_EMITTER_MIN_SOLID_ANGLE (where float32 Arvo loses
 * precision and the gain is small), a uniform point on it. Both pdfs are per solid angle in the
 * end; emissive_pdf_solid_angle() gives the integrator the same one for MIS when a BSDF ray hits an
 * emitter.
 *
 * Power of a triangle = luminance(emission) × area, so the area pdf of a point on emitter i is
 *   pmf(i) / area(i) = luminance(emission_i) / total_power,
 * which the integrator can evaluate from the material alone when a BSDF ray hits an emitter (MIS).
 * Emission is one-sided (front = counter-clockwise winding, as glTF) unless the material is
 * double-sided. */
#ifndef CLPT_LIGHT_EMISSIVE_CL
#define CLPT_LIGHT_EMISSIVE_CL

#include "common.h"

typedef struct LightSample {
  float3 position; /* point on the light */
  float3 position_error; /* per-axis rounding bound of position (kernels/common.h) */
  float3 normal;   /* geometric normal of the light at that point (unit, front side) */
  float3 radiance; /* emitted radiance towards the shading point (0 if it sees the back) */
  float pdf_area;  /* pdf of the point per unit area */
  uint triangle;   /* the emitter and the point's barycentrics (u of v1, v of v2), for textures */
  float u, v;
} LightSample;

/* Area pdf of the emitter point, the same expression the sampler uses (for MIS on BSDF hits). */
float emissive_pdf_area(const Material* m, float total_power) {
  return m->emission.w / total_power;
}

#define CLPT_EMITTER_MIN_SOLID_ANGLE 0.2f

/* Solid angle of the triangle (v0, v1, v2) seen from p (Van Oosterom & Strackee 1983). */
float triangle_solid_angle(float3 p, float3 v0, float3 v1, float3 v2) {
  const float3 a = normalize(v0 - p), b = normalize(v1 - p), c = normalize(v2 - p);
  const float num = fabs(dot(a, cross(b, c)));
  const float den = 1.0f + dot(a, b) + dot(b, c) + dot(c, a);
  return 2.0f * atan2(num, den); /* num ≥ 0: in [0, 2π] */
}

/* Interior angle of a spherical triangle at vertex x (between the great circles to y and z). */
float spherical_vertex_angle(float3 x, float3 y, float3 z) {
  return acos(clamp(dot(normalize(cross(x, y)), normalize(cross(x, z))), -1.0f, 1.0f));
}

/* A direction uniform in the spherical triangle (A, B, C) of area omega (unit vectors): Arvo's
 * inversion — u1 fixes the sub-triangle A B C' of area u1·omega (C' on arc AC), u2 a point on arc
 * B C'. */
float3 sample_spherical_triangle(float3 A, float3 B, float3 C, float omega, float u1, float u2) {
  const float alpha = spherical_vertex_angle(A, B, C);
  const float cos_c = dot(A, B);
  const float area = u1 * omega;
  const float s = sin(area - alpha), t = cos(area - alpha);
  const float u = t - cos(alpha);
  const float v = s + sin(alpha) * cos_c;
  const float den = (v * s + u * t) * sin(alpha);
  float q = den != 0.0f ? ((v * t - u * s) * cos(alpha) - v) / den : 1.0f;
  q = clamp(q, -1.0f, 1.0f);
  const float3 Cp = q * A + sqrt(fmax(0.0f, 1.0f - q * q)) * normalize(C - dot(C, A) * A);
  const float z = 1.0f - u2 * (1.0f - dot(Cp, B));
  return z * B + sqrt(fmax(0.0f, 1.0f - z * z)) * normalize(Cp - dot(Cp, B) * B);
}

/* Whether the sampler takes the triangle by solid angle from p (then *omega is its solid angle):
 * only where it subtends at least CLPT_EMITTER_MIN_SOLID_ANGLE. A cheap estimate first (area / d²
 * to the centroid, ≈ Ω / cos for a far triangle) skips the exact Ω for far emitters, where area
 * sampling is as good and cheaper. The sampler and the MIS pdf make the same decision, so the
 * estimator stays unbiased whichever strategy a triangle gets. */
bool emitter_use_solid_angle(float3 p, float3 v0, float3 v1, float3 v2, float area, float* omega) {
  const float3 c = (v0 + v1 + v2) * (1.0f / 3.0f) - p;
  const float d2 = dot(c, c);
  if (!(area >= 0.1f * CLPT_EMITTER_MIN_SOLID_ANGLE * d2)) return false;
  *omega = triangle_solid_angle(p, v0, v1, v2);
  return *omega >= CLPT_EMITTER_MIN_SOLID_ANGLE && isfinite(*omega);
}

/* Solid-angle pdf of emitter point x on triangle `tri` (material m) seen from p along a unit
 * direction at distance dist with |cos| cos_l at the light: the sampler's, for MIS. */
float emissive_pdf_solid_angle(const Material* m, float total_power, __global const TriangleGeom* tris,
                               uint tri, float3 p, float dist, float cos_l) {
  const TriangleGeom g = tris[tri];
  const float3 v0 = xyz(g.v0), v1 = xyz(g.v1), v2 = xyz(g.v2);
  const float pdf_area = emissive_pdf_area(m, total_power);
  const float area = 0.5f * length(cross(v1 - v0, v2 - v0));
  float omega = 0.0f;
  if (emitter_use_solid_angle(p, v0, v1, v2, area, &omega)) return pdf_area * area / omega;
  return cos_l > 0.0f ? pdf_area * dist * dist / cos_l : 0.0f;
}

/* Emitted radiance leaving a point of an emissive surface towards direction w (unit), given the
 * surface's geometric (front) normal. */
float3 emitted_radiance(const Material* m, float3 geometric_normal, float3 w) {
  bool front = dot(geometric_normal, w) > 0.0f;
  if (front || (m->flags & CLPT_MATERIAL_DOUBLE_SIDED)) return xyz(m->emission);
  return (float3)(0.0f);
}

bool sample_emissive(__global const EmissiveTriangle* emitters, uint emitter_count,
                     __global const TriangleGeom* tris, __global const TriangleShade* shade,
                     __global const Material* materials, float total_power, float3 ref_point,
                     float u_pick, float u0, float u1, LightSample* out) {
  /* Alias table: one uniform number picks a column and decides keep/alias. */
  float scaled = u_pick * (float)emitter_count;
  uint column = min((uint)scaled, emitter_count - 1u);
  float remainder = scaled - (float)column;
  EmissiveTriangle e = emitters[column];
  uint chosen = remainder < e.threshold ? column : e.alias;
  uint tri_index = emitters[chosen].triangle;

  TriangleGeom g = tris[tri_index];
  float3 v0 = xyz(g.v0), v1 = xyz(g.v1), v2 = xyz(g.v2);
  float3 n = cross(v1 - v0, v2 - v0);
  float n_len = length(n);
  if (!(n_len > 0.0f)) return false;
  n /= n_len;
  Material m = materials[shade[tri_index].material];
  const float pdf_area = emissive_pdf_area(&m, total_power);
  float omega = 0.0f;
  const bool by_solid_angle = emitter_use_solid_angle(ref_point, v0, v1, v2, 0.5f * n_len, &omega);
  float b0, b1, b2;
  if (by_solid_angle) {
    /* A direction uniform in the triangle's solid angle, then where it meets the triangle. */
    const float3 w = sample_spherical_triangle(normalize(v0 - ref_point), normalize(v1 - ref_point),
                                               normalize(v2 - ref_point), omega, u0, u1);
    const float wn = dot(w, n);
    if (wn == 0.0f) return false;
    const float t = dot(v0 - ref_point, n) / wn;
    if (!(t > 0.0f)) return false;
    const float3 x = ref_point + t * w;
    /* Barycentrics of x (clamped onto the triangle against rounding). */
    const float3 e1 = v1 - v0, e2 = v2 - v0, d = x - v0;
    const float d00 = dot(e1, e1), d01 = dot(e1, e2), d11 = dot(e2, e2);
    const float d20 = dot(d, e1), d21 = dot(d, e2);
    const float denom = d00 * d11 - d01 * d01;
    if (!(denom > 0.0f)) return false;
    b1 = clamp((d11 * d20 - d01 * d21) / denom, 0.0f, 1.0f);
    b2 = clamp((d00 * d21 - d01 * d20) / denom, 0.0f, 1.0f - b1);
    b0 = 1.0f - b1 - b2;
  } else {
    /* Uniform point on the triangle (square-root parameterisation). */
    const float su = sqrt(u0);
    b0 = 1.0f - su;
    b1 = u1 * su;
    b2 = 1.0f - b0 - b1;
  }
  /* The point rebuilt from barycentrics (its rounding bound is then the one of common.h). */
  const float3 p = b0 * v0 + b1 * v1 + b2 * v2;
  out->position = p;
  out->position_error = triangle_point_error(v0, v1, v2, b0, b1, b2);
  out->normal = n;
  out->radiance = emitted_radiance(&m, n, ref_point - p);
  out->triangle = tri_index;
  out->u = b1;
  out->v = b2;
  if (by_solid_angle) {
    /* pdf per solid angle pmf/Ω, written as the area pdf the caller converts (× dist² / cos). */
    const float3 to = p - ref_point;
    const float dist2 = dot(to, to);
    const float cos_l = fabs(dot(n, to)) * rsqrt(dist2);
    const float area = 0.5f * n_len;
    out->pdf_area = dist2 > 0.0f ? pdf_area * area / omega * cos_l / dist2 : 0.0f;
  } else {
    out->pdf_area = pdf_area;
  }
  return out->pdf_area > 0.0f;
}

#endif /* CLPT_LIGHT_EMISSIVE_CL */
