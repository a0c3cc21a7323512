/* kernels/light_emissive.cl — emissive triangles as lights: power-weighted choice of a triangle
 * from an alias table (O(1)), then a uniform point on it; the pdf is converted to solid angle.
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
  /* Uniform point on the triangle (square-root parameterisation). */
  float su = sqrt(u0);
  float b0 = 1.0f - su;
  float b1 = u1 * su;
  float3 p = b0 * v0 + b1 * v1 + (1.0f - b0 - b1) * v2;
  float3 n = cross(v1 - v0, v2 - v0);
  float n_len = length(n);
  if (!(n_len > 0.0f)) return false;
  n /= n_len;

  Material m = materials[shade[tri_index].material];
  out->position = p;
  out->position_error = triangle_point_error(v0, v1, v2, b0, b1, 1.0f - b0 - b1);
  out->normal = n;
  out->radiance = emitted_radiance(&m, n, ref_point - p);
  out->pdf_area = emissive_pdf_area(&m, total_power);
  out->triangle = tri_index;
  out->u = b1;
  out->v = 1.0f - b0 - b1;
  return out->pdf_area > 0.0f;
}

#endif /* CLPT_LIGHT_EMISSIVE_CL */
