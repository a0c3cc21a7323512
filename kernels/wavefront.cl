/* kernels/wavefront.cl — the path tracer of integrator.cl split into kernels that each do one
 * stage for a whole wave of paths (Laine, Karras & Aila 2013, "Megakernels considered harmful"):
 *
 *   wf_generate    camera rays for the wave's paths (pixel-major: path p is sample p % n of the
 *                  chunk's pixel p / n, pixels row by row or in tiles), every path in the first queue;
 *   wf_extend      the closest hit of each queued path's ray;
 *   wf_shade       emission, next-event estimation (one shadow ray per light type, queued with its
 *                  contribution), BSDF sampling and Russian roulette; survivors go to the next queue;
 *   wf_shadow      each queued shadow ray: an occluded one's contribution is cleared;
 *   wf_accumulate  each pixel's paths, in sample order, into the film.
 *
 * The host (host/render/renderer.cpp, CLPT_PT_WAVEFRONT) runs extend, shade and shadow once per
 * bounce with launches sized by the queue counts, so no work-item waits for another's longer path.
 * Every path draws the same sample dimensions in the same order as trace_path and adds the same
 * terms to its radiance in the same order: the film equals the megakernel's up to the rounding of
 * contracted multiply-adds (tests/unit/test_multi_device.cpp). A shadow ray's contribution is added
 * when the path is next shaded, or at accumulation if the path ended, which is the order in which
 * trace_path adds it. The per-vertex pieces (emission, the four lights' next-event estimation, BSDF
 * continuation) are integrator.cl's, shared with trace_path; only the order of work differs. The
 * GPU default (on an H100 1.36-1.78x the single kernel's samples/s, tests/bench/RESULTS.md); CPUs
 * run the single kernel. */
#define CLPT_WAVEFRONT_PROGRAM /* integrator.cl's functions without its render kernel */
/* -DCLPT_WF_KERNEL=k builds kernel k alone (0 generate, 1 extend, 2 shade, 3 shadow, 4 accumulate,
 * 5 finish: the host's order), for CLPT_PT_WAVEFRONT_BUILD=split; without it, all six. */
#ifdef CLPT_WF_KERNEL
#define CLPT_WF_BUILDS(k) (CLPT_WF_KERNEL == (k))
#else
#define CLPT_WF_BUILDS(k) 1
#endif
#include "integrator.cl"

/* One path's state between stages: 12 fields of 16 bytes, stored field by field (structure of
 * arrays: field f of path p at f * stride + p, stride = the wave's capacity), so that neighbouring
 * work-items read neighbouring addresses. */
#define WF_ORIGIN 0u     /* xyz: the ray's origin; w: prev_bsdf_pdf */
#define WF_DIRECTION 1u  /* xyz: the ray's direction; w: the ray cone's width at the origin */
#define WF_THROUGHPUT 2u /* xyz; w: alpha */
#define WF_RADIANCE 3u   /* xyz; w: the ray cone's spread */
#define WF_HIT 4u        /* t, u, v, triangle (as float bits; CLPT_INVALID_INDEX: the ray escaped) */
#define WF_SAMPLER0 5u   /* Sampler key, index, dimension, independent (as float bits) */
#define WF_SAMPLER1 6u   /* Sampler shuffled, pair_seed; the vertex's shadow-ray seeds (sun, light) */
#define WF_MISC 7u       /* depth (as float bits), -, -, - */
#define WF_PENDING 8u    /* 8..11: next-event contributions waiting for their shadow rays: sun,
                          * environment, punctual, emissive (0 where none or occluded) */

typedef struct WfPath {
  __global float4* base;
  uint stride;
  uint p;
} WfPath;

#define WF_AT(path, field) ((path).base[(uint)(field) * (path).stride + (path).p])

/* One shadow ray: slot 4p + k belongs to path p's pending contribution k. Three fields, stored as
 * the paths are (stride 4 × the capacity): origin (xyz; w: tmax), direction (xyz; w: the hit
 * filter's seed as float bits), cone (width, spread at the shading point, -, -). */
#define WF_SHADOW_ORIGIN 0u
#define WF_SHADOW_DIRECTION 1u
#define WF_SHADOW_CONE 2u

#define WF_SCENE_PARAMS                                                                           \
  __constant const RenderParams *params, __global const ClptNode *CLPT_RESTRICT nodes,            \
      __global const TriangleGeom *CLPT_RESTRICT tris,                                            \
      __global const TriangleShade *CLPT_RESTRICT shade,                                          \
      __global const uint *CLPT_RESTRICT normals, __global const uint *CLPT_RESTRICT tangents,    \
      __global const float2 *CLPT_RESTRICT uv0, __global const float2 *CLPT_RESTRICT uv1,         \
      __global const uint2 *CLPT_RESTRICT colors, __global const Material *CLPT_RESTRICT materials, \
      __global const Texture *CLPT_RESTRICT textures,                                             \
      __global const TextureLevel *CLPT_RESTRICT texture_levels,                                  \
      __global const uint *CLPT_RESTRICT texels, __global const EmissiveTriangle *CLPT_RESTRICT emitters, \
      __global const PunctualLight *CLPT_RESTRICT punctual,                                       \
      __global const float4 *CLPT_RESTRICT env_texels, __global const float *CLPT_RESTRICT env_cdf

#define WF_SCENE_SETUP                                                                             \
  SceneBuffers scene = scene_buffers(tris, shade, normals, tangents, uv0, uv1, colors, materials,  \
                                     textures, texture_levels, texels);                            \
  Lights lights;                                                                                   \
  lights.emitters = emitters;                                                                      \
  lights.punctual = punctual;                                                                      \
  lights.env = env_light(params, env_texels, env_cdf);                                             \
  (void)scene;                                                                                     \
  (void)lights

Sampler wf_load_sampler(WfPath p) {
  Sampler s;
  const uint4 a = as_uint4(WF_AT(p, WF_SAMPLER0)), b = as_uint4(WF_AT(p, WF_SAMPLER1));
  s.key = a.x;
  s.index = a.y;
  s.dimension = a.z;
  s.independent = a.w;
  s.shuffled = b.x;
  s.pair_seed = b.y;
  return s;
}

void wf_store_sampler(WfPath p, const Sampler* s, uint seed_sun, uint seed_light) {
  WF_AT(p, WF_SAMPLER0) = as_float4((uint4)(s->key, s->index, s->dimension, s->independent));
  WF_AT(p, WF_SAMPLER1) = as_float4((uint4)(s->shuffled, s->pair_seed, seed_sun, seed_light));
}

WfPath wf_path(__global float4* base, uint stride, uint p) {
  WfPath r;
  r.base = base;
  r.stride = stride;
  r.p = p;
  return r;
}

/* The band pixel of the chunk's q-th pixel. tile ≤ 1: row-major, pixel_begin + q. tile > 1: in
 * tiles of tile × tile pixels (narrower at the right edge), left to right, in strips of tile rows
 * (the last one lower), so that a work-group's paths start from neighbouring pixels in both
 * directions; the host then gives whole rows (pixel_begin and pixel_count multiples of the width)
 * from a row that starts a strip. Either way a bijection of [0, pixel_count) onto the chunk. */
uint wf_band_pixel(uint width, uint pixel_begin, uint pixel_count, uint tile, uint q) {
  if (tile <= 1u) return pixel_begin + q;
  const uint rows = pixel_count / width;
  const uint strip = q / (tile * width);
  const uint h = min(tile, rows - strip * tile); /* this strip's rows */
  uint o = q - strip * tile * width;
  const uint across = width / tile; /* whole tiles across the strip */
  uint x, y;
  if (o < across * tile * h) {
    const uint t = o / (tile * h);
    const uint r = o - t * tile * h;
    x = t * tile + r % tile;
    y = r / tile;
  } else {
    const uint rest = width - across * tile; /* the narrower tile at the right edge */
    o -= across * tile * h;
    x = across * tile + o % rest;
    y = o / rest;
  }
  return pixel_begin + (strip * tile + y) * width + x;
}

#if CLPT_WF_BUILDS(0)
/* The chunk's path p: sample p % sample_count of the chunk's pixel p / sample_count (wf_band_pixel). */
__kernel void wf_generate(WF_SCENE_PARAMS, __global float4* paths, uint stride, __global uint* queue,
                          uint pixel_begin, uint path_count, uint pixel_count, uint tile) {
  const uint p = (uint)get_global_id(0);
  if (p >= path_count) return;
  WF_SCENE_SETUP;
  const uint band_pixel = wf_band_pixel(params->width, pixel_begin, pixel_count, tile, p / params->sample_count);
  const uint px = band_pixel % params->width;
  const uint py = params->row_begin + band_pixel / params->width;
  Sampler smp = sampler_start(params->seed, py * params->width + px,
                              params->sample_begin + p % params->sample_count, params->flags);
  float jx = sampler_next(&smp);
  float jy = sampler_next(&smp);
  float2 u_lens = (float2)(0.0f);
  if (camera_has_lens(&params->camera)) u_lens = sampler_next_2d(&smp);
  else sampler_skip_2d(&smp);
  Ray ray = camera_ray(&params->camera, px, py, params->width, params->height, jx, jy, u_lens);
  RayCone cone = camera_cone(&params->camera, params->height);
  const WfPath path = wf_path(paths, stride, p);
  WF_AT(path, WF_ORIGIN) = (float4)(ray.origin, 0.0f);
  WF_AT(path, WF_DIRECTION) = (float4)(ray.direction, cone.width);
  WF_AT(path, WF_THROUGHPUT) = (float4)(1.0f, 1.0f, 1.0f, 0.0f);
  WF_AT(path, WF_RADIANCE) = (float4)(0.0f, 0.0f, 0.0f, cone.spread);
  wf_store_sampler(path, &smp, 0u, 0u);
  WF_AT(path, WF_MISC) = as_float4((uint4)(0u));
  for (uint k = 0; k < 4u; ++k) WF_AT(path, WF_PENDING + k) = (float4)(0.0f);
  queue[p] = p;
}
#endif

/* The closest hit of a path's ray (its vertex's hit-filter seeds drawn first, as trace_path). */
void wf_extend_path(__global const ClptNode* nodes, const SceneBuffers* scene, WfPath path) {
  __global const TriangleGeom* tris = scene->tris;
  const float4 d4 = WF_AT(path, WF_DIRECTION);
  Ray ray;
  ray.origin = xyz(WF_AT(path, WF_ORIGIN));
  ray.direction = xyz(d4);
  ray.tmin = 0.0f;
  ray.tmax = INFINITY;
  uint seed_sun = 0u, seed_light = 0u;
  Hit hit;
#ifdef CLPT_HIT_FILTER
  Sampler smp = wf_load_sampler(path);
  HitFilter filter;
  filter.scene = scene;
#ifdef CLPT_HAS_ALPHA_BLEND
  const uint seed_hit = (uint)(sampler_next(&smp) * 16777216.0f);
  seed_sun = (uint)(sampler_next(&smp) * 16777216.0f);
  seed_light = (uint)(sampler_next(&smp) * 16777216.0f);
#else
  sampler_skip(&smp, 3u);
  const uint seed_hit = 0u;
#endif
  filter.seed = hash_u32(seed_hit + 0x7f4a7c15u);
  filter.cone.width = d4.w;
  filter.cone.spread = WF_AT(path, WF_RADIANCE).w;
  wf_store_sampler(path, &smp, seed_sun, seed_light);
#endif
  (void)seed_sun;
  (void)seed_light;
  if (!intersect_closest(nodes, tris, &ray, &hit CLPT_TRACE_FILTER)) hit.triangle = CLPT_INVALID_INDEX;
  WF_AT(path, WF_HIT) = (float4)(hit.t, hit.u, hit.v, as_float(hit.triangle));
}

#if CLPT_WF_BUILDS(1)
__kernel void wf_extend(WF_SCENE_PARAMS, __global float4* paths, uint stride,
                        __global const uint* queue, uint count) {
  const uint i = (uint)get_global_id(0);
  if (i >= count) return;
  WF_SCENE_SETUP;
  wf_extend_path(nodes, &scene, wf_path(paths, stride, queue[i]));
}
#endif

/* A shadow ray for path slot `slot` with term c (added if the ray is unoccluded); its bit in *mask
 * queues it (wf_shade). */
void wf_queue_shadow(WfPath path, __global float4* shadows, uint slot, const Ray* r, uint seed,
                     RayCone cone, float3 c, uint* mask) {
  WF_AT(path, WF_PENDING + (slot & 3u)) = (float4)(c, 0.0f);
  const uint stride = 4u * path.stride;
  shadows[WF_SHADOW_ORIGIN * stride + slot] = (float4)(r->origin, r->tmax);
  shadows[WF_SHADOW_DIRECTION * stride + slot] = (float4)(r->direction, as_float(seed));
  shadows[WF_SHADOW_CONE * stride + slot] = (float4)(cone.width, cone.spread, 0.0f, 0.0f);
  *mask |= 1u << (slot & 3u);
}

/* One path's vertex: emission, the shadow rays (returned as a mask of the slots written), the next
 * ray (*alive: the path goes on). */
uint wf_shade_path(__constant const RenderParams* params, const SceneBuffers* scene, const Lights* lights,
                   WfPath path, __global float4* shadows, bool* alive_out) {
  __global const TriangleGeom* tris = scene->tris;
  (void)tris;
  const uint pid = path.p;
  uint mask = 0u;
  const float4 o4 = WF_AT(path, WF_ORIGIN), d4 = WF_AT(path, WF_DIRECTION);
  const float4 t4 = WF_AT(path, WF_THROUGHPUT), r4 = WF_AT(path, WF_RADIANCE);
  Ray ray;
  ray.origin = xyz(o4);
  ray.direction = xyz(d4);
  ray.tmin = 0.0f;
  ray.tmax = INFINITY;
  float prev_bsdf_pdf = o4.w;
  RayCone cone;
  cone.width = d4.w;
  cone.spread = r4.w;
  float3 throughput = xyz(t4);
  float alpha = t4.w;
  /* The previous vertex's unoccluded next-event terms, in trace_path's order. */
  float3 radiance = xyz(r4);
  for (uint k = 0; k < 4u; ++k) {
    radiance += xyz(WF_AT(path, WF_PENDING + k));
    WF_AT(path, WF_PENDING + k) = (float4)(0.0f);
  }
  const uint depth = as_uint(WF_AT(path, WF_MISC).x);
  Sampler smp = wf_load_sampler(path);
  const uint4 s1 = as_uint4(WF_AT(path, WF_SAMPLER1));
  const uint seed_sun = s1.z, seed_light = s1.w;
  (void)seed_sun;
  (void)seed_light;
  const float4 h4 = WF_AT(path, WF_HIT);
  Hit hit;
  hit.t = h4.x;
  hit.u = h4.y;
  hit.v = h4.z;
  hit.triangle = as_uint(h4.w);
  bool alive = false;
  const uint slot0 = 4u * pid;

  do {
    if (hit.triangle == CLPT_INVALID_INDEX) {
      if (depth > 0u || !(params->flags & CLPT_RENDER_TRANSPARENT))
        radiance += throughput * escaped_radiance(params, lights, ray.direction, prev_bsdf_pdf);
      break;
    }
    if (depth == 0) alpha = 1.0f;

    const float cone_w = cone.width + cone.spread * hit.t;
    SurfaceHit sh;
    Material mat = material_at(scene, &ray, &hit, cone_w, &sh);
    const float3 wo = -ray.direction;
#ifdef CLPT_HAS_EMISSIVE
    if (mat.flags & CLPT_MATERIAL_EMISSIVE)
      radiance += throughput * emission_found(params, tris, &mat, &sh, wo, &ray, &hit, prev_bsdf_pdf);
#endif
    if (depth >= params->max_depth) break;

    float3 ng, ns;
    shading_side(&sh, wo, &ng, &ns);
    RayCone here;
    here.width = cone_w;
    here.spread = cone.spread;
    /* Each light's shadow ray is queued with its term (wf_shadow clears an occluded one). */
    const LightNumbers un = light_numbers(&smp);
    const float2 u_em = emitter_numbers(&smp);
#ifdef CLPT_NEE_LOOP
#pragma unroll 1
#else
#pragma unroll
#endif
    for (uint k = 0; k < 4u; ++k) {
      NeeSample s;
      float3 term;
      if (nee_sample(k, params, scene, lights, &sh, ng, here, un, u_em, &s) &&
          nee_evaluate(params, &mat, ns, wo, throughput, &s, &term))
        wf_queue_shadow(path, shadows, slot0 + k, &s.shadow, shadow_seed(k, seed_sun, seed_light), here, term,
                        &mask);
    }

    const float2 u_lobe_rr = sampler_next_2d(&smp);
    const float2 u_dir = sampler_next_2d(&smp);
    alive = continue_path(params, &mat, &sh, ng, ns, wo, depth, cone_w, u_lobe_rr, u_dir, &throughput,
                          &prev_bsdf_pdf, &cone, &ray);
  } while (false);

  WF_AT(path, WF_RADIANCE) = (float4)(radiance, cone.spread);
  WF_AT(path, WF_THROUGHPUT) = (float4)(throughput, alpha);
  if (alive) {
    WF_AT(path, WF_ORIGIN) = (float4)(ray.origin, prev_bsdf_pdf);
    WF_AT(path, WF_DIRECTION) = (float4)(ray.direction, cone.width);
    WF_AT(path, WF_MISC) = as_float4((uint4)(depth + 1u, 0u, 0u, 0u));
    wf_store_sampler(path, &smp, seed_sun, seed_light);
  }
  *alive_out = alive;
  return mask;
}

#if CLPT_WF_BUILDS(2)
/* counts[0]: paths queued for the next bounce (queue_out); counts[1]: shadow rays queued. Each
 * work-group reserves its entries with one global atomic per queue (a single counter that every
 * work-item incremented would serialise the whole wave). */
__kernel void wf_shade(WF_SCENE_PARAMS, __global float4* paths, uint stride,
                       __global const uint* queue_in, uint count, __global uint* queue_out,
                       __global float4* shadows, __global uint* shadow_queue, __global uint* counts) {
  const uint i = (uint)get_global_id(0);
  const uint lid = (uint)get_local_id(0);
  __local uint group_count[2], group_base[2];
  if (lid == 0u) group_count[0] = group_count[1] = 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  bool alive = false;
  uint mask = 0u, pid = 0u;
  if (i < count) {
    WF_SCENE_SETUP;
    pid = queue_in[i];
    mask = wf_shade_path(params, &scene, &lights, wf_path(paths, stride, pid), shadows, &alive);
  }
  const uint shadow_count = popcount(mask);
  const uint my_path = alive ? atomic_inc(&group_count[0]) : 0u;
  uint my_shadow = shadow_count ? atomic_add(&group_count[1], shadow_count) : 0u;
  barrier(CLK_LOCAL_MEM_FENCE);
  if (lid == 0u) {
    group_base[0] = group_count[0] ? atomic_add(counts, group_count[0]) : 0u;
    group_base[1] = group_count[1] ? atomic_add(counts + 1, group_count[1]) : 0u;
  }
  barrier(CLK_LOCAL_MEM_FENCE);
  if (alive) queue_out[group_base[0] + my_path] = pid;
  for (uint k = 0; k < 4u; ++k)
    if (mask & (1u << k)) shadow_queue[group_base[1] + my_shadow++] = 4u * pid + k;
}
#endif

/* Shadow ray `slot` (4 × path + light): if occluded, its path's pending term is cleared. */
void wf_shadow_slot(__global const ClptNode* nodes, const SceneBuffers* scene, __global float4* paths,
                    uint stride, __global const float4* shadows, uint slot) {
  __global const TriangleGeom* tris = scene->tris;
  const uint shadow_stride = 4u * stride;
  const float4 o4 = shadows[WF_SHADOW_ORIGIN * shadow_stride + slot];
  const float4 d4 = shadows[WF_SHADOW_DIRECTION * shadow_stride + slot];
  const float4 c4 = shadows[WF_SHADOW_CONE * shadow_stride + slot];
  Ray r;
  r.origin = xyz(o4);
  r.direction = xyz(d4);
  r.tmin = 0.0f;
  r.tmax = o4.w;
#ifdef CLPT_HIT_FILTER
  HitFilter filter;
  filter.scene = scene;
  filter.seed = as_uint(d4.w);
  filter.cone.width = c4.x;
  filter.cone.spread = c4.y;
#else
  (void)c4;
#endif
  if (intersect_any(nodes, tris, &r CLPT_TRACE_FILTER))
    paths[(WF_PENDING + (slot & 3u)) * stride + (slot >> 2)] = (float4)(0.0f);
}

#if CLPT_WF_BUILDS(3)
__kernel void wf_shadow(WF_SCENE_PARAMS, __global float4* paths, uint stride,
                        __global const float4* shadows, __global const uint* shadow_queue, uint count) {
  const uint i = (uint)get_global_id(0);
  if (i >= count) return;
  WF_SCENE_SETUP;
  wf_shadow_slot(nodes, &scene, paths, stride, shadows, shadow_queue[i]);
}
#endif

#if CLPT_WF_BUILDS(5)
/* The tail of a wave: once few paths are left, each queued path is finished by one work-item
 * (extend, shade, its shadow rays, again), so the last bounces of the longest paths cost one
 * launch instead of a few each. The same steps in the same order as the stages: the same film. */
__kernel void wf_finish(WF_SCENE_PARAMS, __global float4* paths, uint stride,
                        __global const uint* queue, uint count, __global float4* shadows) {
  const uint i = (uint)get_global_id(0);
  if (i >= count) return;
  WF_SCENE_SETUP;
  const uint pid = queue[i];
  const WfPath path = wf_path(paths, stride, pid);
  for (bool alive = true; alive;) {
    wf_extend_path(nodes, &scene, path);
    const uint mask = wf_shade_path(params, &scene, &lights, path, shadows, &alive);
    for (uint k = 0; k < 4u; ++k)
      if (mask & (1u << k)) wf_shadow_slot(nodes, &scene, paths, stride, shadows, 4u * pid + k);
  }
}
#endif

#if CLPT_WF_BUILDS(4)
/* The chunk's pixels: each one's sample_count paths, in sample order, into the film. */
__kernel void wf_accumulate(WF_SCENE_PARAMS, __global float4* paths, uint stride, uint pixel_begin,
                            uint pixel_count, __global float4* film_sum, __global uint* film_count,
                            __global uint* nonfinite_count, uint tile) {
  const uint i = (uint)get_global_id(0);
  if (i >= pixel_count) return;
  (void)nodes;
  (void)tris;
  (void)shade;
  (void)normals;
  (void)tangents;
  (void)uv0;
  (void)uv1;
  (void)colors;
  (void)materials;
  (void)textures;
  (void)texture_levels;
  (void)texels;
  (void)emitters;
  (void)punctual;
  (void)env_texels;
  (void)env_cdf;
  const uint n = params->sample_count;
  float4 sum = (float4)(0.0f);
  uint nonfinite = 0u;
  for (uint s = 0; s < n; ++s) {
    const WfPath path = wf_path(paths, stride, i * n + s);
    float3 radiance = xyz(WF_AT(path, WF_RADIANCE));
    for (uint k = 0; k < 4u; ++k) radiance += xyz(WF_AT(path, WF_PENDING + k));
    sum += finite_sample((float4)(radiance, WF_AT(path, WF_THROUGHPUT).w), &nonfinite);
  }
  const uint band_pixel = wf_band_pixel(params->width, pixel_begin, pixel_count, tile, i);
  const uint pixel = (params->row_begin + band_pixel / params->width) * params->width + band_pixel % params->width;
  film_sum[pixel] += sum;
  film_count[pixel] += n;
  if (nonfinite != 0u) atomic_add(nonfinite_count, nonfinite);
}
#endif
