/* kernels/tests/layout_query.cl — writes the device compiler's sizeof/offsetof of every shared
 * struct, so tests/unit/test_layout.cpp can compare them with the host's. The order of the values
 * is the order of CLPT_LAYOUT_FIELDS in the test. */
#include "shared/layout.h"

#define OFFSET(var, field) ((uint)((__private char*)&(var).field - (__private char*)&(var)))

__kernel void layout_query(__global uint* out) {
  if (get_global_id(0) != 0) return;
  uint i = 0;
  BvhChild bc;
  out[i++] = sizeof(BvhChild);
  out[i++] = OFFSET(bc, index);
  out[i++] = OFFSET(bc, max_x);
  out[i++] = OFFSET(bc, count);
  BvhNode bn;
  out[i++] = sizeof(BvhNode);
  out[i++] = OFFSET(bn, child[1]);
  TriangleGeom tg;
  out[i++] = sizeof(TriangleGeom);
  out[i++] = OFFSET(tg, v1);
  out[i++] = OFFSET(tg, v2);
  TriangleShade ts;
  out[i++] = sizeof(TriangleShade);
  out[i++] = OFFSET(ts, i2);
  out[i++] = OFFSET(ts, material);
  TextureRef tr;
  out[i++] = sizeof(TextureRef);
  out[i++] = OFFSET(tr, m01);
  out[i++] = OFFSET(tr, m02);
  out[i++] = OFFSET(tr, texture);
  out[i++] = OFFSET(tr, m10);
  out[i++] = OFFSET(tr, m11);
  out[i++] = OFFSET(tr, m12);
  out[i++] = OFFSET(tr, texcoord);
  Material m;
  out[i++] = sizeof(Material);
  out[i++] = OFFSET(m, emission);
  out[i++] = OFFSET(m, metallic);
  out[i++] = OFFSET(m, roughness);
  out[i++] = OFFSET(m, flags);
  out[i++] = OFFSET(m, alpha_cutoff);
  out[i++] = OFFSET(m, normal_scale);
  out[i++] = OFFSET(m, base_color_texture);
  out[i++] = OFFSET(m, metallic_roughness_texture);
  out[i++] = OFFSET(m, normal_texture);
  out[i++] = OFFSET(m, emissive_texture);
  Texture tx;
  out[i++] = sizeof(Texture);
  out[i++] = OFFSET(tx, level_count);
  out[i++] = OFFSET(tx, flags);
  out[i++] = OFFSET(tx, lod_bias);
  TextureLevel tl;
  out[i++] = sizeof(TextureLevel);
  out[i++] = OFFSET(tl, width);
  out[i++] = OFFSET(tl, height);
  EmissiveTriangle et;
  out[i++] = sizeof(EmissiveTriangle);
  out[i++] = OFFSET(et, threshold);
  out[i++] = OFFSET(et, alias);
  out[i++] = OFFSET(et, pmf);
  Camera c;
  out[i++] = sizeof(Camera);
  out[i++] = OFFSET(c, forward);
  out[i++] = OFFSET(c, up);
  out[i++] = OFFSET(c, tan_half_fov_y);
  out[i++] = OFFSET(c, aspect);
  out[i++] = OFFSET(c, projection);
  RenderParams p;
  out[i++] = sizeof(RenderParams);
  out[i++] = OFFSET(p, sun_direction);
  out[i++] = OFFSET(p, sun_radiance);
  out[i++] = OFFSET(p, background);
  out[i++] = OFFSET(p, width);
  out[i++] = OFFSET(p, height);
  out[i++] = OFFSET(p, sample_begin);
  out[i++] = OFFSET(p, sample_count);
  out[i++] = OFFSET(p, seed);
  out[i++] = OFFSET(p, max_depth);
  out[i++] = OFFSET(p, triangle_count);
  out[i++] = OFFSET(p, emissive_count);
  out[i++] = OFFSET(p, emissive_total_power);
  out[i++] = OFFSET(p, row_begin);
  RayRecord rr;
  out[i++] = sizeof(RayRecord);
  out[i++] = OFFSET(rr, direction);
  HitRecord hr;
  out[i++] = sizeof(HitRecord);
  out[i++] = OFFSET(hr, u);
  out[i++] = OFFSET(hr, v);
  out[i++] = OFFSET(hr, triangle);
  out[i++] = 0xC1A0C1A0u; /* end marker: the host checks the count */
}
