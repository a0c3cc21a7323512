/* kernels/integrator.cl — the path tracer: one work-item per pixel, `sample_count` samples per
 * launch, sums added into the film.
 *
 * Per path vertex: emission found by the ray (MIS-weighted against light sampling), next-event
 * estimation with one shadow ray per light type — the sun (a delta light, or a cone with MIS:
 * light_sun.cl), emissive triangles (power-weighted, MIS: light_emissive.cl), the environment map
 * (importance-sampled, MIS: light_env.cl), one point/spot light chosen by power (delta:
 * light_punctual.cl) — then BSDF sampling for the next direction and Russian roulette. Every
 * vertex draws the same sample dimensions in the same order, whatever lights the scene has (a
 * low-discrepancy sampler needs that). `max_depth` counts the scattering vertices whose
 * lighting is computed: 0 shows emitters seen directly, 1 is direct lighting, and so on.
 * Rays that escape see the environment map (else the constant `background`) and the sun's disc.
 *
 * Features absent from a scene are compiled out by the host's -D options (CLPT_HAS_SUN,
 * CLPT_HAS_EMISSIVE, CLPT_HAS_ENVIRONMENT, CLPT_HAS_PUNCTUAL, CLPT_HAS_VERTEX_NORMALS, and the
 * material features of kernels/material.cl:
 * textures, normal maps, vertex colours, alpha MASK / BLEND, single-sided); settings users change
 * live in RenderParams. Paths carry a ray cone for the texture LOD (kernels/material.cl). */
#include "common.h"
#include "sampler.h"
#include "material.cl" /* before intersect.cl: it may define the hit filter */
#include "intersect.cl"
#include "camera.cl"
#include "bsdf_gltf.cl"
#include "light_emissive.cl"
#include "light_env.cl"
#include "light_punctual.cl"
#include "light_sun.cl"

#ifdef CLPT_HIT_FILTER
#define CLPT_TRACE_FILTER , &filter
#else
#define CLPT_TRACE_FILTER
#endif

/* Power heuristic (β = 2) weight of a strategy with pdf a against one with pdf b. */
float mis_power(float a, float b) {
  float a2 = a * a;
  float b2 = b * b;
  return a2 > 0.0f ? a2 / (a2 + b2) : 0.0f;
}

/* A ray leaving the surface point p (rounding bound err, geometric normal ng) in direction dir:
 * the origin is moved off the surface by the error bound (kernels/common.h). */
Ray spawn_ray(float3 p, float3 err, float3 ng, float3 dir, float tmax) {
  Ray r;
  r.origin = offset_ray_origin_bound(p, dot(dir, ng) > 0.0f ? ng : -ng, err);
  r.direction = dir;
  r.tmin = 0.0f;
  r.tmax = tmax;
  return r;
}

/* The light buffers a path samples. */
typedef struct Lights {
  __global const EmissiveTriangle* emitters;
  __global const PunctualLight* punctual;
  EnvLight env;
} Lights;

/* Radiance that a ray escaping along unit `dir` finds: the environment (else the constant
 * background) and the sun's disc, each MIS-weighted against its light sampling when the ray was
 * BSDF-sampled with density bsdf_pdf (0: a camera ray or a delta lobe, weight 1). */
float3 escaped_radiance(__constant const RenderParams* params, const Lights* lights, float3 dir,
                        float bsdf_pdf) {
  float3 le;
#ifdef CLPT_HAS_ENVIRONMENT
  if (lights->env.width > 0u) {
    le = env_radiance(&lights->env, dir);
    if (bsdf_pdf > 0.0f) le *= mis_power(bsdf_pdf, env_pdf(&lights->env, dir));
  } else {
    le = xyz(params->background);
  }
#else
  (void)lights;
  le = xyz(params->background);
#endif
#ifdef CLPT_HAS_SUN
  const float omc = params->sun_one_minus_cos;
  if (omc > 0.0f && sun_cone_contains(xyz(params->sun_direction), omc, dir)) {
    float3 ls = sun_disc_radiance(xyz(params->sun_radiance), omc);
    if (bsdf_pdf > 0.0f) ls *= mis_power(bsdf_pdf, sun_cone_pdf(omc));
    le += ls;
  }
#endif
  return le;
}

/* ---- One path vertex, in pieces that trace_path and the wavefront kernels (wavefront.cl) share ----
 * Every piece that adds light returns its term instead of adding it, so both integrators add the
 * same terms in the same order. */

/* The surface where `ray` hit (ray cone width cone_w there) and its material, textures read. */
Material material_at(const SceneBuffers* scene, const Ray* ray, const Hit* hit, float cone_w, SurfaceHit* sh) {
  *sh = surface_at(scene, hit->triangle, hit->u, hit->v, ray->direction, cone_w);
  Material mat = scene->materials[sh->material];
  material_evaluate(scene, sh, &mat);
  return mat;
}

/* Emission found by a ray that hit an emissive surface, MIS-weighted against the emitter sampler
 * when the ray was BSDF-sampled (prev_bsdf_pdf > 0). */
#ifdef CLPT_HAS_EMISSIVE
float3 emission_found(__constant const RenderParams* params, __global const TriangleGeom* tris,
                      const Material* mat, const SurfaceHit* sh, float3 wo, const Ray* ray,
                      const Hit* hit, float prev_bsdf_pdf) {
  float3 le = emitted_radiance(mat, sh->geometric_normal, wo);
  float weight = 1.0f;
  if (prev_bsdf_pdf > 0.0f) {
    float cos_l = fabs(dot(sh->geometric_normal, wo));
    /* The emitter sampler's pdf for this point, seen from the previous vertex. */
    float pdf_light = emissive_pdf_solid_angle(mat, params->emissive_total_power, tris, hit->triangle,
                                               ray->origin, hit->t, cos_l);
    weight = mis_power(prev_bsdf_pdf, pdf_light);
  }
  return le * weight;
}
#endif

/* Shade on the side the ray came from (surfaces are treated as two-sided for reflection); a
 * shading normal that hides wo (interpolation on silhouettes, normal maps) would make the BRDF
 * black, so the geometric normal replaces it. */
void shading_side(const SurfaceHit* sh, float3 wo, float3* ng, float3* ns) {
  *ng = sh->geometric_normal;
  *ns = sh->shading_normal;
  if (dot(*ng, wo) < 0.0f) {
    *ng = -*ng;
    *ns = -*ns;
  }
  if (dot(*ns, wo) <= 0.0f) *ns = *ng;
}

/* Every light's sample numbers, drawn whether or not the scene has the light (fixed dimensions per
 * vertex). Two-dimensional samples come from one Sobol pair each (sampler_next_2d starts at an
 * even dimension); the 1D choices are paired too: punctual light with emitter pick, BSDF lobe with
 * Russian roulette. Numbers of lights a kernel variant lacks are skipped, not computed. */
typedef struct LightNumbers {
  float2 sun, env;
  float2 picks; /* x: the punctual light, y: the emissive triangle */
} LightNumbers;

LightNumbers light_numbers(Sampler* smp) {
  LightNumbers n;
#ifdef CLPT_HAS_SUN
  n.sun = sampler_next_2d(smp);
#else
  sampler_skip_2d(smp);
  n.sun = (float2)(0.0f);
#endif
#ifdef CLPT_HAS_ENVIRONMENT
  n.env = sampler_next_2d(smp);
#else
  sampler_skip_2d(smp);
  n.env = (float2)(0.0f);
#endif
#if defined(CLPT_HAS_EMISSIVE) || defined(CLPT_HAS_PUNCTUAL)
  n.picks = sampler_next_2d(smp);
#else
  sampler_skip_2d(smp);
  n.picks = (float2)(0.0f);
#endif
  return n;
}

/* The emissive triangle's point (drawn after the other lights' shadow rays). */
float2 emitter_numbers(Sampler* smp) {
#ifdef CLPT_HAS_EMISSIVE
  return sampler_next_2d(smp);
#else
  sampler_skip_2d(smp);
  return (float2)(0.0f);
#endif
}

/* ---- Next-event estimation, one light type each ----
 * A light's sample (nee_sample_*, nee_sample for light k) is a direction, the radiance arriving
 * along it, its pdf and the shadow ray; nee_evaluate weighs it by the BSDF (and MIS) into the term
 * the shadow ray adds when unoccluded (throughput included). The integrators loop over the four
 * lights, unrolled (each light's code specialised) unless -DCLPT_NEE_LOOP (env CLPT_PT_NEE_LOOP=1)
 * keeps the loop rolled: one BSDF evaluation and one shadow traversal in the code, not four. */
typedef struct NeeSample {
  float3 wi;       /* unit direction towards the light */
  float3 le;       /* radiance arriving along wi (a delta light: its irradiance-like term) */
  float pdf_light; /* solid-angle density; 0 for a delta light (no MIS) */
  Ray shadow;
} NeeSample;

bool nee_evaluate(__constant const RenderParams* params, const Material* mat, float3 ns, float3 wo,
                  float3 throughput, const NeeSample* s, float3* term) {
  float pdf_bsdf;
  float3 f_cos = gltf_bsdf_eval(mat, params->flags, ns, wo, s->wi, &pdf_bsdf);
  if (!(max_component(f_cos) > 0.0f)) return false;
  *term = s->pdf_light > 0.0f ? throughput * f_cos * s->le * (mis_power(s->pdf_light, pdf_bsdf) / s->pdf_light)
                              : throughput * f_cos * s->le;
  return true;
}

/* The sun: a delta light (NEE only) or a cone (NEE + MIS against BSDF rays). A dark sun (the
 * viewer's "Add a sun" before it is turned up) traces no shadow ray. */
#ifdef CLPT_HAS_SUN
bool nee_sample_sun(__constant const RenderParams* params, const SurfaceHit* sh, float3 ng, float2 u,
                    NeeSample* s) {
  const float omc = params->sun_one_minus_cos;
  const float3 axis = xyz(params->sun_direction);
  s->wi = omc > 0.0f ? sun_sample_cone(axis, omc, u.x, u.y) : axis;
  if (!(dot(ng, s->wi) > 0.0f && max_component(xyz(params->sun_radiance)) > 0.0f)) return false;
  s->le = omc > 0.0f ? sun_disc_radiance(xyz(params->sun_radiance), omc) : xyz(params->sun_radiance);
  s->pdf_light = omc > 0.0f ? sun_cone_pdf(omc) : 0.0f;
  s->shadow = spawn_ray(sh->position, sh->position_error, ng, s->wi, INFINITY);
  return true;
}
#endif

/* The environment map: importance-sampled, MIS against BSDF rays. */
#ifdef CLPT_HAS_ENVIRONMENT
bool nee_sample_env(const Lights* lights, const SurfaceHit* sh, float3 ng, float2 u, NeeSample* s) {
  if (!(lights->env.width > 0u && env_sample(&lights->env, u.x, u.y, &s->wi, &s->le, &s->pdf_light) &&
        dot(ng, s->wi) > 0.0f && max_component(s->le) > 0.0f))
    return false;
  s->shadow = spawn_ray(sh->position, sh->position_error, ng, s->wi, INFINITY);
  return true;
}
#endif

/* Point and spot lights: one chosen by power, delta (NEE only). The shadow ray ends at the light
 * (t = 1 along the unnormalised direction). */
#ifdef CLPT_HAS_PUNCTUAL
bool nee_sample_punctual(__constant const RenderParams* params, const Lights* lights, const SurfaceHit* sh,
                         float3 ng, float u, NeeSample* s) {
  if (params->punctual_count == 0u) return false;
  PunctualSample ps;
  if (!sample_punctual(lights->punctual, params->punctual_count, sh->position, u, &ps)) return false;
  s->wi = normalize(ps.position - sh->position);
  if (!(dot(ng, s->wi) > 0.0f)) return false;
  s->le = ps.radiance;
  s->pdf_light = 0.0f;
  s->shadow = spawn_ray(sh->position, sh->position_error, ng, s->wi, 1.0f);
  s->shadow.direction = ps.position - s->shadow.origin;
  return true;
}
#endif

/* Emissive triangles: power-weighted pick, then a point (light_emissive.cl), MIS against BSDF
 * rays. The emission texture and coverage are read at the light point with the cone `here`. The
 * shadow ray ends at the light point moved off the light towards us, so it can neither stop short
 * of the light nor hit the light itself. */
#ifdef CLPT_HAS_EMISSIVE
bool nee_sample_emissive(__constant const RenderParams* params, const SceneBuffers* scene, const Lights* lights,
                         const SurfaceHit* sh, float3 ng, RayCone here, float u_pick, float2 u, NeeSample* s) {
  if (params->emissive_count == 0u) return false;
  LightSample ls;
  if (!(sample_emissive(lights->emitters, params->emissive_count, scene->tris, scene->shade, scene->materials,
                        params->emissive_total_power, sh->position, u_pick, u.x, u.y, &ls) &&
        max_component(ls.radiance) > 0.0f))
    return false;
  float3 to_light = ls.position - sh->position;
  float dist2 = dot(to_light, to_light);
  float dist = sqrt(dist2);
  float3 wi = to_light / dist;
#if defined(CLPT_HAS_TEXTURES) || defined(CLPT_HAS_ALPHA)
  {
    const float light_w = here.width + here.spread * dist;
#ifdef CLPT_HAS_TEXTURES
    __global const Material* lm = scene->materials + scene->shade[ls.triangle].material;
    const TextureRef er = lm->emissive_texture;
    if (er.texture != CLPT_INVALID_INDEX) {
      const SurfaceHit lh = surface_at(scene, ls.triangle, ls.u, ls.v, wi, light_w);
      ls.radiance *= xyz(surface_texture(scene, &lh, &er, true));
    }
#endif
#ifdef CLPT_HAS_ALPHA
    ls.radiance *= material_coverage(scene, ls.triangle, ls.u, ls.v, wi, light_w);
#endif
  }
#else
  (void)here;
#endif
  float cos_l = fabs(dot(ls.normal, wi));
  if (!(dot(ng, wi) > 0.0f && cos_l > 0.0f && dist > 0.0f && max_component(ls.radiance) > 0.0f)) return false;
  s->wi = wi;
  s->le = ls.radiance;
  s->pdf_light = ls.pdf_area * dist2 / cos_l;
  float3 light_point = offset_ray_origin_bound(ls.position, dot(ls.normal, wi) < 0.0f ? ls.normal : -ls.normal,
                                              ls.position_error);
  s->shadow = spawn_ray(sh->position, sh->position_error, ng, wi, 1.0f);
  s->shadow.direction = light_point - s->shadow.origin;
  return true;
}
#endif

/* Light k's sample (0 sun, 1 environment, 2 punctual, 3 emissive; light types the kernel variant
 * lacks give none). */
bool nee_sample(uint k, __constant const RenderParams* params, const SceneBuffers* scene,
                const Lights* lights, const SurfaceHit* sh, float3 ng, RayCone here, LightNumbers un,
                float2 u_em, NeeSample* s) {
  (void)params;
  (void)scene;
  (void)lights;
  (void)sh;
  (void)ng;
  (void)here;
  (void)un;
  (void)u_em;
  (void)s;
  switch (k) {
#ifdef CLPT_HAS_SUN
    case 0u: return nee_sample_sun(params, sh, ng, un.sun, s);
#endif
#ifdef CLPT_HAS_ENVIRONMENT
    case 1u: return nee_sample_env(lights, sh, ng, un.env, s);
#endif
#ifdef CLPT_HAS_PUNCTUAL
    case 2u: return nee_sample_punctual(params, lights, sh, ng, un.picks.x, s);
#endif
#ifdef CLPT_HAS_EMISSIVE
    case 3u: return nee_sample_emissive(params, scene, lights, sh, ng, here, un.picks.y, u_em, s);
#endif
    default: return false;
  }
}

/* The hit filter's (alpha blend) seed for light k's shadow ray, from the vertex's two seeds. */
uint shadow_seed(uint k, uint seed_sun, uint seed_light) {
  return k == 0u   ? hash_u32(seed_sun + 0x2545f491u)
         : k == 1u ? hash_u32(seed_sun + 0x68bc21ebu)
         : k == 2u ? hash_u32(seed_light + 0x5bd1e995u)
                   : hash_u32(seed_light + 0x1b873593u);
}

/* Continue the path: BSDF sampling, then Russian roulette from depth 2 (unbiased: survivors are
 * reweighted). False when the path ends; else the next ray, with the throughput, the pdf for MIS
 * on what the ray finds and the ray cone updated. */
bool continue_path(__constant const RenderParams* params, const Material* mat, const SurfaceHit* sh,
                   float3 ng, float3 ns, float3 wo, uint depth, float cone_w, float2 u_lobe_rr,
                   float2 u_dir, float3* throughput, float* prev_bsdf_pdf, RayCone* cone, Ray* ray) {
  BsdfSample bs;
  if (!gltf_bsdf_sample(mat, params->flags, ns, wo, u_lobe_rr.x, u_dir.x, u_dir.y, &bs)) return false;
  if (dot(bs.wi, ng) <= 0.0f) return false; /* below the geometric surface: no reflection */
  *throughput *= bs.weight;
  /* A delta lobe (a smooth material's mirror) is invisible to light sampling, so what its ray
   * finds takes the full contribution: pdf 0, as for a camera ray. */
  *prev_bsdf_pdf = bs.delta ? 0.0f : bs.pdf;
  /* The cone continues from here, widened by the lobe (kernels/material.cl); a mirror keeps its
   * spread. */
  cone->width = cone_w;
  cone->spread += bs.delta ? 0.0f : 2.0f * gltf_alpha(mat->roughness);
  if (depth >= 2u) {
    float survive = fmin(max_component(*throughput), 0.95f);
    if (!(u_lobe_rr.y < survive)) return false;
    *throughput /= survive;
  }
  *ray = spawn_ray(sh->position, sh->position_error, ng, bs.wi, INFINITY);
  return true;
}

/* ---- One path ---- */
float4 trace_path(__constant const RenderParams* params, __global const ClptNode* nodes,
                  const SceneBuffers* scene, const Lights* lights, uint px, uint py,
                  uint sample_index) {
  __global const TriangleGeom* tris = scene->tris;
  Sampler smp = sampler_start(params->seed, py * params->width + px, sample_index, params->flags);
  float jx = sampler_next(&smp);
  float jy = sampler_next(&smp);
  /* The lens pair (dimensions 2, 3) is drawn only for a thin-lens camera, skipped otherwise. */
  float2 u_lens = (float2)(0.0f);
  if (camera_has_lens(&params->camera)) u_lens = sampler_next_2d(&smp);
  else sampler_skip_2d(&smp);
  Ray ray = camera_ray(&params->camera, px, py, params->width, params->height, jx, jy, u_lens);
  RayCone cone = camera_cone(&params->camera, params->height);
#ifdef CLPT_HIT_FILTER
  HitFilter filter;
  filter.scene = scene;
#endif

  float3 radiance = (float3)(0.0f);
  float3 throughput = (float3)(1.0f);
  float alpha = 0.0f;
  float prev_bsdf_pdf = 0.0f; /* 0: the previous vertex was the camera or a delta lobe (no MIS on
                               * emission) */

  for (uint depth = 0;; ++depth) {
    Hit hit;
#ifdef CLPT_HIT_FILTER
    /* One seed for each ray this vertex may trace (always drawn, so the dimensions that follow
     * do not depend on which rays were traced); only blended surfaces use them. */
#ifdef CLPT_HAS_ALPHA_BLEND
    const uint seed_hit = (uint)(sampler_next(&smp) * 16777216.0f);
    const uint seed_sun = (uint)(sampler_next(&smp) * 16777216.0f);
    const uint seed_light = (uint)(sampler_next(&smp) * 16777216.0f);
#else
    sampler_skip(&smp, 3u);
    const uint seed_hit = 0u, seed_sun = 0u, seed_light = 0u;
#endif
    (void)seed_sun;
    (void)seed_light;
    filter.seed = hash_u32(seed_hit + 0x7f4a7c15u);
    filter.cone = cone;
#endif
    if (!intersect_closest(nodes, tris, &ray, &hit CLPT_TRACE_FILTER)) {
      /* A transparent film shows no environment where camera rays escape (alpha 0 there); the
       * environment still lights everything the camera sees. */
      if (depth > 0u || !(params->flags & CLPT_RENDER_TRANSPARENT))
        radiance += throughput * escaped_radiance(params, lights, ray.direction, prev_bsdf_pdf);
      break;
    }
    if (depth == 0) alpha = 1.0f;

    /* ---- Surface and material at the hit ---- */
    const float cone_w = cone.width + cone.spread * hit.t; /* camera and BSDF rays are unit */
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
    /* Shadow rays start with the cone at this point. */
    RayCone here;
    here.width = cone_w;
    here.spread = cone.spread;
    /* Every light's numbers first (the emitter's are drawn last, so each light keeps its
     * dimensions), then one shadow ray per light that contributes. */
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
      if (!nee_sample(k, params, scene, lights, &sh, ng, here, un, u_em, &s) ||
          !nee_evaluate(params, &mat, ns, wo, throughput, &s, &term))
        continue;
#ifdef CLPT_HIT_FILTER
      filter.seed = shadow_seed(k, seed_sun, seed_light);
      filter.cone = here;
#endif
      if (!intersect_any(nodes, tris, &s.shadow CLPT_TRACE_FILTER)) radiance += term;
    }

    /* ---- Continue the path: BSDF sampling and Russian roulette ---- */
    const float2 u_lobe_rr = sampler_next_2d(&smp);
    const float2 u_dir = sampler_next_2d(&smp);
    if (!continue_path(params, &mat, &sh, ng, ns, wo, depth, cone_w, u_lobe_rr, u_dir, &throughput,
                       &prev_bsdf_pdf, &cone, &ray))
      break;
  }

  /* A non-finite sample is dropped by the kernel (below), which counts it. */
  return (float4)(radiance, alpha);
}

/* A non-finite sample would poison the pixel's sum forever: it is dropped (counted as black, alpha
 * kept) and counted, so the stats and the test suite see every one. */
float4 finite_sample(float4 v, uint* nonfinite) {
  if (all_finite(xyz(v))) return v;
  ++*nonfinite;
  return (float4)(0.0f, 0.0f, 0.0f, isfinite(v.w) ? v.w : 0.0f);
}

#ifndef CLPT_WAVEFRONT_PROGRAM /* kernels/wavefront.cl includes this file for its functions only */
/* ---- Kernel: a band of rows (row_begin, row_count), every pixel `sample_count` samples ----
 * One work-item per pixel, tracing its samples one path after another. (A persistent schedule with
 * path regeneration, lanes dealing out pixels and starting a new path as soon as one ends, was
 * measured on the H100 at 0.79-0.97x of this one and removed: tests/bench/RESULTS.md.) */
__kernel void render(__constant const RenderParams* params, __global const ClptNode* CLPT_RESTRICT nodes,
                     __global const TriangleGeom* CLPT_RESTRICT tris,
                     __global const TriangleShade* CLPT_RESTRICT shade,
                     __global const uint* CLPT_RESTRICT normals, __global const uint* CLPT_RESTRICT tangents,
                     __global const float2* CLPT_RESTRICT uv0, __global const float2* CLPT_RESTRICT uv1,
                     __global const uint2* CLPT_RESTRICT colors, __global const Material* CLPT_RESTRICT materials,
                     __global const Texture* CLPT_RESTRICT textures,
                     __global const TextureLevel* CLPT_RESTRICT texture_levels,
                     __global const uint* CLPT_RESTRICT texels, __global const EmissiveTriangle* CLPT_RESTRICT emitters,
                     __global const PunctualLight* CLPT_RESTRICT punctual,
                     __global const float4* CLPT_RESTRICT env_texels, __global const float* CLPT_RESTRICT env_cdf,
                     __global float4* film_sum, __global uint* film_count, __global uint* nonfinite_count) {
  const uint px = (uint)get_global_id(0);
  const uint py = params->row_begin + (uint)get_global_id(1);
  /* The launch may be padded to whole work-groups in both directions; the band ends inside the film. */
  if (px >= params->width || (uint)get_global_id(1) >= params->row_count) return;
  SceneBuffers scene = scene_buffers(tris, shade, normals, tangents, uv0, uv1, colors, materials, textures,
                                     texture_levels, texels);
  Lights lights;
  lights.emitters = emitters;
  lights.punctual = punctual;
  lights.env = env_light(params, env_texels, env_cdf);
  float4 sum = (float4)(0.0f);
  uint nonfinite = 0u;
  for (uint i = 0; i < params->sample_count; ++i)
    sum += finite_sample(trace_path(params, nodes, &scene, &lights, px, py, params->sample_begin + i), &nonfinite);
  const uint pixel = py * params->width + px;
  film_sum[pixel] += sum;
  film_count[pixel] += params->sample_count;
  if (nonfinite != 0u) atomic_add(nonfinite_count, nonfinite);
}
#endif /* CLPT_WAVEFRONT_PROGRAM */
