/* kernels/integrator.cl — the path tracer: one work-item per pixel, `sample_count` samples per
 * launch, sums added into the film.
 *
 * Per path vertex: emission found by the ray (MIS-weighted against light sampling), next-event
 * estimation of the sun (delta: no MIS) and of emissive triangles (power heuristic), BSDF sampling
 * for the next direction, Russian roulette. `max_depth` counts the scattering vertices whose
 * lighting is computed: 0 shows emitters seen directly, 1 is direct lighting, and so on.
 *
 * Features absent from a scene are compiled out by the host's -D options (CLPT_HAS_SUN,
 * CLPT_HAS_EMISSIVE, CLPT_HAS_VERTEX_NORMALS); settings users change live in RenderParams. */
#include "common.h"
#include "sampler.h"
#include "intersect.cl"
#include "camera.cl"
#include "bsdf_gltf.cl"
#include "light_emissive.cl"

/* Power heuristic (β = 2) weight of a strategy with pdf a against one with pdf b. */
float mis_power(float a, float b) {
  float a2 = a * a;
  float b2 = b * b;
  return a2 > 0.0f ? a2 / (a2 + b2) : 0.0f;
}

typedef struct SurfaceHit {
  float3 position;
  float3 geometric_normal; /* unit, front side (counter-clockwise winding) */
  float3 shading_normal;   /* unit, same side as geometric_normal */
  uint material;
} SurfaceHit;

/* ---- Surface reconstruction ---- */
SurfaceHit surface_at(__global const TriangleGeom* tris, __global const TriangleShade* shade,
                      __global const Vertex* vertices, const Hit* hit) {
  TriangleGeom g = tris[hit->triangle];
  TriangleShade s = shade[hit->triangle];
  float3 v0 = xyz(g.v0), v1 = xyz(g.v1), v2 = xyz(g.v2);
  float w = 1.0f - hit->u - hit->v;
  SurfaceHit sh;
  /* Barycentric reconstruction keeps the point on the triangle's plane (o + t·d does not). */
  sh.position = w * v0 + hit->u * v1 + hit->v * v2;
  sh.geometric_normal = normalize(cross(v1 - v0, v2 - v0));
  sh.shading_normal = sh.geometric_normal;
#ifdef CLPT_HAS_VERTEX_NORMALS
  float3 ns = w * xyz(vertices[s.i0].normal) + hit->u * xyz(vertices[s.i1].normal) +
              hit->v * xyz(vertices[s.i2].normal);
  float ns_len = length(ns);
  if (ns_len > 0.0f && isfinite(ns_len)) {
    ns /= ns_len;
    sh.shading_normal = dot(ns, sh.geometric_normal) < 0.0f ? -ns : ns;
  }
#else
  (void)vertices;
#endif
  sh.material = s.material;
  return sh;
}

Ray spawn_ray(float3 p, float3 ng, float3 dir, float tmax) {
  Ray r;
  r.origin = offset_ray_origin(p, dot(dir, ng) > 0.0f ? ng : -ng);
  r.direction = dir;
  r.tmin = 0.0f;
  r.tmax = tmax;
  return r;
}

/* ---- One path ---- */
float4 trace_path(__constant const RenderParams* params, __global const BvhNode* nodes,
                  __global const TriangleGeom* tris, __global const TriangleShade* shade,
                  __global const Vertex* vertices, __global const Material* materials,
                  __global const EmissiveTriangle* emitters, uint px, uint py, uint sample_index) {
  Sampler smp = sampler_start(params->seed, py * params->width + px, sample_index);
  float jx = sampler_next(&smp);
  float jy = sampler_next(&smp);
  Ray ray = camera_ray(&params->camera, px, py, params->width, params->height, jx, jy);

  float3 radiance = (float3)(0.0f);
  float3 throughput = (float3)(1.0f);
  float alpha = 0.0f;
  float prev_bsdf_pdf = 0.0f; /* 0: the previous vertex was the camera (no MIS on emission) */

  for (uint depth = 0;; ++depth) {
    Hit hit;
    if (!intersect_closest(nodes, tris, &ray, &hit)) {
      radiance += throughput * xyz(params->background);
      break;
    }
    if (depth == 0) alpha = 1.0f;

    SurfaceHit sh = surface_at(tris, shade, vertices, &hit);
    Material mat = materials[sh.material];
    float3 wo = -ray.direction;

    /* ---- Emission found by the ray ---- */
#ifdef CLPT_HAS_EMISSIVE
    if (mat.flags & CLPT_MATERIAL_EMISSIVE) {
      float3 le = emitted_radiance(&mat, sh.geometric_normal, wo);
      float weight = 1.0f;
      if (prev_bsdf_pdf > 0.0f) {
        float cos_l = fabs(dot(sh.geometric_normal, wo));
        float pdf_light = cos_l > 0.0f ? emissive_pdf_area(&mat, params->emissive_total_power) *
                                             hit.t * hit.t / cos_l
                                       : 0.0f;
        weight = mis_power(prev_bsdf_pdf, pdf_light);
      }
      radiance += throughput * le * weight;
    }
#endif
    if (depth >= params->max_depth) break;

    /* Shade on the side the ray came from (surfaces are treated as two-sided for reflection). */
    float3 ng = sh.geometric_normal;
    float3 ns = sh.shading_normal;
    if (dot(ng, wo) < 0.0f) {
      ng = -ng;
      ns = -ns;
    }
    /* A shading normal that hides wo (interpolation on silhouettes) would make the BRDF black. */
    if (dot(ns, wo) <= 0.0f) ns = ng;

    /* ---- Sun: a delta light, sampled only here ---- */
#ifdef CLPT_HAS_SUN
    {
      float3 wi = xyz(params->sun_direction);
      if (dot(ng, wi) > 0.0f) {
        float pdf;
        float3 f_cos = gltf_bsdf_eval(&mat, ns, wo, wi, &pdf);
        if (max_component(f_cos) > 0.0f) {
          Ray shadow = spawn_ray(sh.position, ng, wi, INFINITY);
          if (!intersect_any(nodes, tris, &shadow))
            radiance += throughput * f_cos * xyz(params->sun_radiance);
        }
      }
    }
#endif

    /* ---- Emissive triangles: next-event estimation with MIS ---- */
#ifdef CLPT_HAS_EMISSIVE
    {
      float u_pick = sampler_next(&smp);
      float u0 = sampler_next(&smp);
      float u1 = sampler_next(&smp);
      LightSample ls;
      if (sample_emissive(emitters, params->emissive_count, tris, shade, materials,
                          params->emissive_total_power, sh.position, u_pick, u0, u1, &ls) &&
          max_component(ls.radiance) > 0.0f) {
        float3 to_light = ls.position - sh.position;
        float dist2 = dot(to_light, to_light);
        float dist = sqrt(dist2);
        float3 wi = to_light / dist;
        float cos_l = fabs(dot(ls.normal, wi));
        if (dot(ng, wi) > 0.0f && cos_l > 0.0f && dist > 0.0f) {
          float pdf_bsdf;
          float3 f_cos = gltf_bsdf_eval(&mat, ns, wo, wi, &pdf_bsdf);
          if (max_component(f_cos) > 0.0f) {
            /* The shadow ray ends at the light point moved off the light towards us, so it can
             * neither stop short of the light nor hit the light itself. */
            float3 light_point = offset_ray_origin(ls.position, dot(ls.normal, wi) < 0.0f ? ls.normal : -ls.normal);
            Ray shadow = spawn_ray(sh.position, ng, wi, 1.0f);
            shadow.direction = light_point - shadow.origin;
            if (!intersect_any(nodes, tris, &shadow)) {
              float pdf_light = ls.pdf_area * dist2 / cos_l;
              radiance += throughput * f_cos * ls.radiance *
                          (mis_power(pdf_light, pdf_bsdf) / pdf_light);
            }
          }
        }
      }
    }
#endif

    /* ---- Continue the path: BSDF sampling ---- */
    float u_lobe = sampler_next(&smp);
    float u0 = sampler_next(&smp);
    float u1 = sampler_next(&smp);
    BsdfSample bs;
    if (!gltf_bsdf_sample(&mat, ns, wo, u_lobe, u0, u1, &bs)) break;
    if (dot(bs.wi, ng) <= 0.0f) break; /* below the geometric surface: no reflection */
    throughput *= bs.weight;
    prev_bsdf_pdf = bs.pdf;

    /* ---- Russian roulette (unbiased: survivors are reweighted) ---- */
    float u_rr = sampler_next(&smp);
    if (depth >= 2u) {
      float survive = fmin(max_component(throughput), 0.95f);
      if (!(u_rr < survive)) break;
      throughput /= survive;
    }
    ray = spawn_ray(sh.position, ng, bs.wi, INFINITY);
  }

  /* A non-finite sample would poison the pixel's sum forever: drop it (counted as black). */
  if (!all_finite(radiance)) radiance = (float3)(0.0f);
  return (float4)(radiance, alpha);
}

/* ---- Kernel: a tile of rows, every pixel `sample_count` samples ---- */
__kernel void render(__constant const RenderParams* params, __global const BvhNode* nodes,
                     __global const TriangleGeom* tris, __global const TriangleShade* shade,
                     __global const Vertex* vertices, __global const Material* materials,
                     __global const EmissiveTriangle* emitters, __global float4* film_sum,
                     __global uint* film_count) {
  uint px = (uint)get_global_id(0);
  uint py = params->row_begin + (uint)get_global_id(1);
  if (px >= params->width || py >= params->height) return;
  float4 sum = (float4)(0.0f);
  for (uint i = 0; i < params->sample_count; ++i)
    sum += trace_path(params, nodes, tris, shade, vertices, materials, emitters, px, py,
                      params->sample_begin + i);
  uint pixel = py * params->width + px;
  film_sum[pixel] += sum;
  film_count[pixel] += params->sample_count;
}
