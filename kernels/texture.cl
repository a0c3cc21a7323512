/* kernels/texture.cl — glTF texture sampling: wrap modes per axis, nearest or bilinear taps within a
 * mip level, nearest or linear blending between levels, texels decoded by role.
 *
 * Texels are stored as the file has them (RGBA8 in one uint, RGBA16 in two; layout.h, Texture).
 * Each tap is decoded before filtering, so filtering happens on linear values: colour references
 * (baseColor, emissive) decode R, G, B with the exact sRGB curve — a 256-entry table for 8-bit
 * texels (kernels/srgb_table.h), the formula for 16-bit — and A linearly; data references
 * (metallicRoughness, normal) decode all four channels linearly. One image can serve both roles.
 *
 * Level of detail: the caller passes lod = log2 of the ray cone's footprint in UV units (see
 * kernels/material.cl); this adds the texture's 0.5·log2(width·height), so lod ≤ 0 means
 * magnification (magFilter) and lod > 0 minification (minFilter, over the mip chain when the
 * sampler's minFilter has a mipmap mode or is unspecified). */
#ifndef CLPT_TEXTURE_CL
#define CLPT_TEXTURE_CL

#include "common.h"
#include "srgb_table.h"

typedef struct TextureSet {
  __global const Texture* textures;
  __global const TextureLevel* levels;
  __global const uint* texels;
} TextureSet;

float srgb_to_linear(float c) {
  return c <= 0.04045f ? c * (1.0f / 12.92f) : powr((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}

/* An integer texel coordinate wrapped into [0, n). The coordinates come from wrap_coord (below),
 * so they lie within one texel of one period (REPEAT: [−1, n], MIRRORED_REPEAT: [−1, 2n]) and a
 * compare replaces the integer division of a general modulo. */
int wrap_texel(int i, int n, uint mode) {
  if (mode == CLPT_WRAP_CLAMP) return clamp(i, 0, n - 1);
  if (mode == CLPT_WRAP_MIRROR) {
    const int period = 2 * n;
    const int m = i < 0 ? i + period : (i >= period ? i - period : i);
    return m < n ? m : period - 1 - m;
  }
  return i < 0 ? i + n : (i >= n ? i - n : i);
}

/* A UV coordinate reduced to one or two periods before it is scaled to texels, so huge or
 * non-finite UVs still give valid integer coordinates. */
float wrap_coord(float u, uint mode) {
  if (!isfinite(u)) return 0.0f;
  if (mode == CLPT_WRAP_CLAMP) return clamp(u, -1.0f, 2.0f);
  if (mode == CLPT_WRAP_MIRROR) return u - 2.0f * floor(0.5f * u); /* [0, 2): one mirror period */
  return u - floor(u);
}

float4 texel_fetch(const TextureSet* ts, TextureLevel lv, bool wide, int x, int y, bool srgb) {
  const uint i = (uint)y * lv.width + (uint)x;
  if (wide) {
    const uint2 p = vload2(i, ts->texels + lv.offset);
    float4 c = (float4)((float)(p.x & 0xffffu), (float)(p.x >> 16), (float)(p.y & 0xffffu),
                        (float)(p.y >> 16)) * (1.0f / 65535.0f);
    if (srgb) c = (float4)(srgb_to_linear(c.x), srgb_to_linear(c.y), srgb_to_linear(c.z), c.w);
    return c;
  }
  const uint p = ts->texels[lv.offset + i];
  const float a = (float)(p >> 24) * (1.0f / 255.0f);
  if (srgb)
    return (float4)(CLPT_SRGB_TO_LINEAR[p & 0xffu], CLPT_SRGB_TO_LINEAR[(p >> 8) & 0xffu],
                    CLPT_SRGB_TO_LINEAR[(p >> 16) & 0xffu], a);
  return (float4)((float)(p & 0xffu), (float)((p >> 8) & 0xffu), (float)((p >> 16) & 0xffu),
                  (float)(p >> 24)) * (1.0f / 255.0f);
}

/* One level, nearest texel or bilinear over the four nearest texel centres. */
float4 texture_sample_level(const TextureSet* ts, uint level, uint flags, float2 uv, bool nearest,
                            bool srgb) {
  const TextureLevel lv = ts->levels[level];
  const uint ws = (flags >> CLPT_TEXTURE_WRAP_S_SHIFT) & 3u;
  const uint wt = (flags >> CLPT_TEXTURE_WRAP_T_SHIFT) & 3u;
  const bool wide = (flags & CLPT_TEXTURE_RGBA16) != 0u;
  const int w = (int)lv.width, h = (int)lv.height;
  const float u = wrap_coord(uv.x, ws) * (float)w;
  const float v = wrap_coord(uv.y, wt) * (float)h;
  if (nearest) {
    return texel_fetch(ts, lv, wide, wrap_texel((int)floor(u), w, ws), wrap_texel((int)floor(v), h, wt),
                       srgb);
  }
  const float fx = u - 0.5f, fy = v - 0.5f;
  const float x0f = floor(fx), y0f = floor(fy);
  const float ax = fx - x0f, ay = fy - y0f;
  const int x0 = wrap_texel((int)x0f, w, ws), x1 = wrap_texel((int)x0f + 1, w, ws);
  const int y0 = wrap_texel((int)y0f, h, wt), y1 = wrap_texel((int)y0f + 1, h, wt);
  const float4 t00 = texel_fetch(ts, lv, wide, x0, y0, srgb);
  const float4 t10 = texel_fetch(ts, lv, wide, x1, y0, srgb);
  const float4 t01 = texel_fetch(ts, lv, wide, x0, y1, srgb);
  const float4 t11 = texel_fetch(ts, lv, wide, x1, y1, srgb);
  return mix(mix(t00, t10, ax), mix(t01, t11, ax), ay);
}

/* Texture `index` at uv; lod as in the header comment. */
float4 texture_sample(const TextureSet* ts, uint index, float2 uv, float lod, bool srgb) {
  const Texture t = ts->textures[index];
  const uint mip = (t.flags >> CLPT_TEXTURE_MIP_SHIFT) & 3u;
  const float lambda = lod + t.lod_bias;
  if (!(lambda > 0.0f)) /* magnification (NaN too) */
    return texture_sample_level(ts, t.first_level, t.flags, uv, (t.flags & CLPT_TEXTURE_MAG_NEAREST) != 0u,
                                srgb);
  const bool nearest = (t.flags & CLPT_TEXTURE_MIN_NEAREST) != 0u;
  if (mip == CLPT_MIP_NONE || t.level_count == 1u)
    return texture_sample_level(ts, t.first_level, t.flags, uv, nearest, srgb);
  const float top = (float)(t.level_count - 1u);
  const float l = fmin(lambda, top);
  if (mip == CLPT_MIP_NEAREST)
    return texture_sample_level(ts, t.first_level + (uint)(l + 0.5f), t.flags, uv, nearest, srgb);
  const uint l0 = (uint)l;
  const float f = l - (float)l0;
  float4 c = texture_sample_level(ts, t.first_level + l0, t.flags, uv, nearest, srgb);
  if (f > 0.0f && l0 + 1u < t.level_count)
    c = mix(c, texture_sample_level(ts, t.first_level + l0 + 1u, t.flags, uv, nearest, srgb), f);
  return c;
}

#endif /* CLPT_TEXTURE_CL */
