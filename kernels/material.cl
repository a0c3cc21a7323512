/* kernels/material.cl — what a hit looks like: the surface at a hit (position, normals, UVs,
 * tangent, vertex colour, texture LOD), the glTF material evaluated there (factors × textures ×
 * COLOR_0, normal map), and the hit filter that alpha MASK / BLEND and single-sided materials need
 * inside the traversal.
 *
 * Texture level of detail by ray cones (Akenine-Möller et al., "Texture Level of Detail Strategies
 * for Real-Time Ray Tracing", Ray Tracing Gems 2019, ch. 20): a path carries a cone of width w and
 * spread angle β; camera rays start with w = 0 and β = the pixel's angle (orthographic: w = the
 * pixel's size, β = 0), at a hit at distance t the width is w + β·t, and
 *   lod = log2(w / |n·d|) + 0.5·log2(uv area / world area of the triangle)
 * is the footprint in UV units (texture.cl adds log2 of the texture size). The camera's cone is
 * the pixel's footprint scaled by CLPT_RAY_CONE_SCALE = 1/8: a path tracer integrates the pixel
 * with many jittered samples, so the texture filter only needs one sample's share of the pixel
 * (pbrt scales ray differentials by max(1/8, 1/√spp) for the same reason). A full-pixel cone
 * filters twice — pixel box ⊗ texture footprint — and blurs visibly (measured in
 * tests/bench/RESULTS.md: 1/8 keeps most of the aliasing reduction at 16 spp and no visible bias
 * at 256 spp). Each scattering event
 * widens the cone by a fixed spread from the BSDF lobe, β += 2α (α = roughness², GGX), in place of
 * the paper's curvature term: a mirror keeps the footprint sharp, a rough or diffuse bounce blurs
 * (which only ever reads coarser mips for indirect light).
 *
 * Features (-D, host/scene/pack.cpp): CLPT_HAS_TEXTURES, CLPT_HAS_TEXCOORD_1, CLPT_HAS_NORMAL_MAPS,
 * CLPT_HAS_VERTEX_COLORS, CLPT_HAS_ALPHA_MASK, CLPT_HAS_ALPHA_BLEND, CLPT_HAS_SINGLE_SIDED,
 * CLPT_HAS_SPECULAR_TEXTURES; code for an absent feature is not compiled. */
#ifndef CLPT_MATERIAL_CL
#define CLPT_MATERIAL_CL

#include "common.h"
#include "sampler.h"
#include "texture.cl"

#if defined(CLPT_HAS_ALPHA_MASK) || defined(CLPT_HAS_ALPHA_BLEND)
#define CLPT_HAS_ALPHA
#endif
#ifndef CLPT_RAY_CONE_SCALE
#define CLPT_RAY_CONE_SCALE 0.125f
#endif
#if defined(CLPT_HAS_ALPHA) || defined(CLPT_HAS_SINGLE_SIDED)
/* intersect.cl calls clpt_hit_filter (below) for every candidate hit. */
#define CLPT_HIT_FILTER
#endif

/* The scene's buffers, as the kernel received them. Absent arrays are placeholders never read. */
typedef struct SceneBuffers {
  __global const TriangleGeom* tris;
  __global const TriangleShade* shade;
  __global const uint* normals;   /* octahedral */
  __global const uint* tangents;  /* octahedral + sign bit */
  __global const float2* uv0;
  __global const float2* uv1;
  __global const uint2* colors;   /* RGBA unorm16 */
  __global const Material* materials;
  TextureSet tex;
} SceneBuffers;

SceneBuffers scene_buffers(__global const TriangleGeom* tris, __global const TriangleShade* shade,
                           __global const uint* normals, __global const uint* tangents,
                           __global const float2* uv0, __global const float2* uv1,
                           __global const uint2* colors, __global const Material* materials,
                           __global const Texture* textures, __global const TextureLevel* levels,
                           __global const uint* texels) {
  SceneBuffers s;
  s.tris = tris;
  s.shade = shade;
  s.normals = normals;
  s.tangents = tangents;
  s.uv0 = uv0;
  s.uv1 = uv1;
  s.colors = colors;
  s.materials = materials;
  s.tex.textures = textures;
  s.tex.levels = levels;
  s.tex.texels = texels;
  return s;
}

typedef struct RayCone {
  float width;  /* at the ray's origin */
  float spread; /* angle, radians */
} RayCone;

/* The ray cone of a camera ray: the pixel's footprint times CLPT_RAY_CONE_SCALE (the footprint of
 * one of many jittered samples, below). */
RayCone camera_cone(__constant const Camera* cam, uint height) {
  RayCone c;
  if (cam->projection == CLPT_CAMERA_ORTHOGRAPHIC) {
    c.width = CLPT_RAY_CONE_SCALE * 2.0f * cam->tan_half_fov_y / (float)height;
    c.spread = 0.0f;
  } else {
    c.width = 0.0f;
    c.spread = CLPT_RAY_CONE_SCALE * atan(2.0f * cam->tan_half_fov_y / (float)height);
  }
  return c;
}


/* ---- Compact vertex attributes (encodings: kernels/shared/layout.h) ---- */
float3 oct_unfold(float x, float y) {
  float3 v = (float3)(x, y, 1.0f - fabs(x) - fabs(y));
  const float t = fmax(-v.z, 0.0f);
  v.x += v.x >= 0.0f ? -t : t;
  v.y += v.y >= 0.0f ? -t : t;
  return normalize(v);
}

float3 decode_normal(uint p) {
  return oct_unfold(fmax((float)(short)(p & 0xffffu) * (1.0f / 32767.0f), -1.0f),
                    fmax((float)(short)(p >> 16) * (1.0f / 32767.0f), -1.0f));
}

/* xyz unit tangent, w = ±1. */
float4 decode_tangent(uint p) {
  const float3 t = oct_unfold(fmax((float)(short)(p & 0xffffu) * (1.0f / 32767.0f), -1.0f),
                              fmax((float)(as_int(p << 1) >> 17) * (1.0f / 16383.0f), -1.0f));
  return (float4)(t, (p >> 31) != 0u ? -1.0f : 1.0f);
}

float4 decode_color(uint2 p) {
  return (float4)((float)(p.x & 0xffffu), (float)(p.x >> 16), (float)(p.y & 0xffffu), (float)(p.y >> 16)) *
         (1.0f / 65535.0f);
}

typedef struct SurfaceHit {
  float3 position;
  float3 position_error;   /* per-axis bound of the position's rounding (kernels/common.h) */
  float3 geometric_normal; /* unit, front side (counter-clockwise winding) */
  float3 shading_normal;   /* unit, same side as geometric_normal */
  uint material;
#ifdef CLPT_HAS_TEXTURES
  float2 uv0;
  float lod0; /* texture-independent LOD of UV set 0 (see the header) */
#ifdef CLPT_HAS_TEXCOORD_1
  float2 uv1;
  float lod1;
#endif
#endif
#ifdef CLPT_HAS_NORMAL_MAPS
  float4 tangent; /* interpolated (not normalised) xyz, w = ±1 */
#endif
#ifdef CLPT_HAS_VERTEX_COLORS
  float4 color;
#endif
} SurfaceHit;

/* LOD of one UV set on a triangle of (doubled) world area `area2`, for a cone of width `w` meeting
 * it at |cos| = `cos_d`. -inf for w = 0 (a pinhole's primary ray at the eye): magnification. */
float uv_lod(float2 t0, float2 t1, float2 t2, float area2, float w, float cos_d) {
  const float2 a = t1 - t0, b = t2 - t0;
  const float uv_area2 = fabs(a.x * b.y - a.y * b.x);
  return log2(w / fmax(cos_d, 1.0e-4f)) + 0.5f * log2(uv_area2 / area2);
}

/* ---- Surface reconstruction ----
 * The surface at barycentrics (u, v) of triangle `tri`, seen along unit direction `dir` by a ray
 * cone of width `cone_w` there. */
SurfaceHit surface_at(const SceneBuffers* s, uint tri, float u, float v, float3 dir, float cone_w) {
  const TriangleGeom g = s->tris[tri];
  const TriangleShade sd = s->shade[tri];
  const float3 v0 = xyz(g.v0), v1 = xyz(g.v1), v2 = xyz(g.v2);
  const float w = 1.0f - u - v;
  SurfaceHit sh;
  /* Barycentric reconstruction keeps the point on the triangle's plane (o + t·d does not). */
  sh.position = w * v0 + u * v1 + v * v2;
  sh.position_error = triangle_point_error(v0, v1, v2, w, u, v);
  const float3 c = cross(v1 - v0, v2 - v0);
  const float area2 = length(c);
  sh.geometric_normal = c / area2;
  sh.shading_normal = sh.geometric_normal;
  sh.material = sd.material;
#ifdef CLPT_HAS_VERTEX_NORMALS
  {
    float3 ns = w * decode_normal(s->normals[sd.i0]) + u * decode_normal(s->normals[sd.i1]) +
                v * decode_normal(s->normals[sd.i2]);
    const float ns_len = length(ns);
    if (ns_len > 0.0f && isfinite(ns_len)) {
      ns /= ns_len;
      sh.shading_normal = dot(ns, sh.geometric_normal) < 0.0f ? -ns : ns;
    }
  }
#endif
#ifdef CLPT_HAS_TEXTURES
  {
    const float cos_d = fabs(dot(sh.geometric_normal, dir));
    const float2 t0 = s->uv0[sd.i0], t1 = s->uv0[sd.i1], t2 = s->uv0[sd.i2];
    sh.uv0 = w * t0 + u * t1 + v * t2;
    sh.lod0 = uv_lod(t0, t1, t2, area2, cone_w, cos_d);
#ifdef CLPT_HAS_TEXCOORD_1
    const float2 q0 = s->uv1[sd.i0], q1 = s->uv1[sd.i1], q2 = s->uv1[sd.i2];
    sh.uv1 = w * q0 + u * q1 + v * q2;
    sh.lod1 = uv_lod(q0, q1, q2, area2, cone_w, cos_d);
#endif
  }
#else
  (void)dir;
  (void)cone_w;
#endif
#ifdef CLPT_HAS_NORMAL_MAPS
  {
    const float4 a = decode_tangent(s->tangents[sd.i0]), b = decode_tangent(s->tangents[sd.i1]),
                 d = decode_tangent(s->tangents[sd.i2]);
    sh.tangent = w * a + u * b + v * d;
    sh.tangent.w = sh.tangent.w < 0.0f ? -1.0f : 1.0f;
  }
#endif
#ifdef CLPT_HAS_VERTEX_COLORS
  sh.color = w * decode_color(s->colors[sd.i0]) + u * decode_color(s->colors[sd.i1]) +
             v * decode_color(s->colors[sd.i2]);
#endif
  return sh;
}

#ifdef CLPT_HAS_TEXTURES
/* Texture reference r at a UV (before its KHR_texture_transform) with its set's LOD. */
float4 texture_ref_sample(const TextureSet* ts, const TextureRef* r, float2 uv, float lod, bool srgb) {
  const float2 t = (float2)(r->m00 * uv.x + r->m01 * uv.y + r->m02, r->m10 * uv.x + r->m11 * uv.y + r->m12);
  /* The transform scales UV areas by |det|: the footprint in the texture follows. */
  const float det = fabs(r->m00 * r->m11 - r->m01 * r->m10);
  return texture_sample(ts, r->texture, t, lod + 0.5f * log2(det), srgb);
}

float4 surface_texture(const SceneBuffers* s, const SurfaceHit* sh, const TextureRef* r, bool srgb) {
#ifdef CLPT_HAS_TEXCOORD_1
  if (r->texcoord == 1u) return texture_ref_sample(&s->tex, r, sh->uv1, sh->lod1, srgb);
#endif
  return texture_ref_sample(&s->tex, r, sh->uv0, sh->lod0, srgb);
}
#endif

/* ---- Material evaluation ----
 * The factors of *mat (a private copy of the surface's material) become the values at the hit:
 * baseColor × texture (sRGB) × COLOR_0, metallic × B and roughness × G of the metallicRoughness
 * texture, emission × emissive texture (sRGB), the dielectric layer's specular × A of the
 * specularTexture and its F0 × RGB of the specularColorTexture (sRGB); the normal map replaces
 * sh->shading_normal. */
void material_evaluate(const SceneBuffers* s, SurfaceHit* sh, Material* mat) {
#ifdef CLPT_HAS_VERTEX_COLORS
  mat->base_color *= sh->color;
#endif
#ifdef CLPT_HAS_TEXTURES
  __global const Material* gm = s->materials + sh->material;
  TextureRef r = gm->base_color_texture;
  if (r.texture != CLPT_INVALID_INDEX) mat->base_color *= surface_texture(s, sh, &r, true);
  r = gm->metallic_roughness_texture;
  if (r.texture != CLPT_INVALID_INDEX) {
    const float4 mr = surface_texture(s, sh, &r, false);
    mat->metallic *= mr.z;
    mat->roughness *= mr.y;
  }
  r = gm->emissive_texture;
  if (r.texture != CLPT_INVALID_INDEX) {
    const float4 e = surface_texture(s, sh, &r, true);
    mat->emission = (float4)(xyz(mat->emission) * xyz(e), mat->emission.w);
  }
#ifdef CLPT_HAS_SPECULAR_TEXTURES
  r = gm->specular_texture;
  if (r.texture != CLPT_INVALID_INDEX) mat->specular.w *= surface_texture(s, sh, &r, false).w;
  r = gm->specular_color_texture;
  if (r.texture != CLPT_INVALID_INDEX) {
    const float4 c = surface_texture(s, sh, &r, true);
    mat->specular = (float4)(xyz(mat->specular) * xyz(c), mat->specular.w);
  }
#endif
#ifdef CLPT_HAS_NORMAL_MAPS
  r = gm->normal_texture;
  if (r.texture != CLPT_INVALID_INDEX) {
    /* Tangent space (+X along the tangent, +Y along the bitangent cross(N, T)·w = the image's up,
     * +Z along the normal): n = (2c − 1)·(scale, scale, 1), then to world space. */
    const float3 c = xyz(surface_texture(s, sh, &r, false));
    const float3 m = (2.0f * c - 1.0f) * (float3)(mat->normal_scale, mat->normal_scale, 1.0f);
    const float3 n = sh->shading_normal;
    float3 t = xyz(sh->tangent);
    t -= n * dot(n, t);
    const float t_len = length(t);
    if (t_len > 0.0f && isfinite(t_len)) {
      t /= t_len;
      const float3 b = sh->tangent.w * cross(n, t);
      const float3 mapped = m.x * t + m.y * b + m.z * n;
      const float m_len = length(mapped);
      if (m_len > 0.0f && isfinite(m_len)) sh->shading_normal = mapped / m_len;
    }
  }
#endif
#else
  (void)s;
#endif
}

#ifdef CLPT_HAS_ALPHA
/* Alpha of material gm at barycentrics (u, v) of triangle `tri` (factor × texture A × COLOR_0 A),
 * the texture read at the LOD of a cone of width cone_w seen along unit `dir`. */
float material_alpha(const SceneBuffers* s, __global const Material* gm, uint tri, float u, float v,
                     float3 dir, float cone_w) {
  float a = gm->base_color.w;
#if defined(CLPT_HAS_TEXTURES) || defined(CLPT_HAS_VERTEX_COLORS)
  const TextureRef r = gm->base_color_texture;
#ifdef CLPT_HAS_TEXTURES
  const bool textured = r.texture != CLPT_INVALID_INDEX;
#else
  const bool textured = false;
#endif
#ifdef CLPT_HAS_VERTEX_COLORS
  const bool coloured = true;
#else
  const bool coloured = false;
#endif
  if (textured || coloured) {
    const SurfaceHit sh = surface_at(s, tri, u, v, dir, cone_w);
#ifdef CLPT_HAS_VERTEX_COLORS
    a *= sh.color.w;
#endif
#ifdef CLPT_HAS_TEXTURES
    if (textured) a *= surface_texture(s, &sh, &r, false).w;
#endif
  }
#else
  (void)s;
  (void)tri;
  (void)u;
  (void)v;
  (void)dir;
  (void)cone_w;
#endif
  return a;
}

/* Whether a BLEND surface keeps a hit: with probability alpha, decided by a hash of the ray's seed
 * and the triangle, so one ray decides once per triangle and every decision is reproducible. */
float blend_uniform(uint seed, uint tri) {
  return (float)(hash_u32(seed ^ hash_u32(tri * 0x9e3779b9u + 0x632be5abu)) >> 8) * (1.0f / 16777216.0f);
}

/* Coverage of the emitter point (u, v) of `tri` for light sampling: the probability that a ray
 * would have kept a hit there (MASK: 0 or 1, BLEND: alpha). */
float material_coverage(const SceneBuffers* s, uint tri, float u, float v, float3 dir, float cone_w) {
  __global const Material* gm = s->materials + s->shade[tri].material;
  const uint flags = gm->flags;
  if (!(flags & (CLPT_MATERIAL_ALPHA_MASK | CLPT_MATERIAL_ALPHA_BLEND))) return 1.0f;
  const float a = material_alpha(s, gm, tri, u, v, dir, cone_w);
  if (flags & CLPT_MATERIAL_ALPHA_MASK) return a >= gm->alpha_cutoff ? 1.0f : 0.0f;
  return clamp(a, 0.0f, 1.0f);
}
#endif

#ifdef CLPT_HIT_FILTER
/* ---- The hit filter (the contract is in intersect.cl) ---- */
typedef struct HitFilter {
  const SceneBuffers* scene;
  uint seed;   /* per ray, from the sampler (BLEND decisions) */
  RayCone cone; /* at the ray's origin (LOD of the alpha texture) */
} HitFilter;

bool clpt_hit_filter(const HitFilter* f, const TriangleGeom* tri, uint index, float3 dir, float t,
                     float u, float v) {
  const SceneBuffers* s = f->scene;
  __global const Material* gm = s->materials + s->shade[index].material;
  const uint flags = gm->flags;
#ifdef CLPT_HAS_SINGLE_SIDED
  if (!(flags & CLPT_MATERIAL_DOUBLE_SIDED)) {
    /* Seen from behind (the ray runs along the counter-clockwise normal): invisible. */
    const float3 n = cross(xyz(tri->v1) - xyz(tri->v0), xyz(tri->v2) - xyz(tri->v0));
    if (dot(n, dir) > 0.0f) return false;
  }
#else
  (void)tri;
#endif
#ifdef CLPT_HAS_ALPHA
  if (flags & (CLPT_MATERIAL_ALPHA_MASK | CLPT_MATERIAL_ALPHA_BLEND)) {
    const float len = length(dir);
    const float a = material_alpha(s, gm, index, u, v, dir / len, f->cone.width + f->cone.spread * t * len);
    if (flags & CLPT_MATERIAL_ALPHA_MASK) return a >= gm->alpha_cutoff;
    return blend_uniform(f->seed, index) < a;
  }
#else
  (void)t;
  (void)u;
  (void)v;
  (void)f;
#endif
  (void)flags;
  return true;
}
#endif

#endif /* CLPT_MATERIAL_CL */
