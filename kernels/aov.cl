/* kernels/aov.cl — first-hit AOVs (arbitrary output variables) for denoisers and compositing: per
 * pixel the albedo, the shading normal and the depth of the first surface a camera ray sees, summed
 * over samples like the film (host/render/aov.cpp divides).
 *
 * The camera ray is the integrator's: the same sub-pixel jitter (dimensions 0 and 1 of the same
 * sample stream) and, in scenes with alpha-masked / blended or single-sided materials, the same hit
 * filter seeded from dimension 2 as kernels/integrator.cl seeds its first ray, so the AOVs see the
 * surfaces the path tracer sees, through the same stochastic BLEND decisions.
 *
 * Definitions (per sample; misses add nothing but the sample count):
 *  - albedo: the surface's reflectance as Open Image Denoise asks for it — for layered materials the
 *    layers' albedos blended: glTF's dielectric is a specular layer (reflectance 0.04 at normal
 *    incidence) over the diffuse base colour, a metal reflects its base colour, so
 *    albedo = mix(0.04 + 0.96·base, base, metallic), base = baseColorFactor × texture × COLOR_0;
 *    with KHR_materials_ior / _specular the dielectric's s·F0 + (1 − s·max(F0))·base;
 *  - normal: the world-space shading normal (normal map applied), turned to the side the ray came
 *    from;
 *  - depth: the distance along the camera ray from the eye (perspective) or the image plane
 *    (orthographic), in scene units (not z along the view axis).
 * Sums: aov_albedo = (albedo rgb, hit count), aov_normal = (normal xyz, depth); the host divides
 * albedo and normal by the sample count (misses count as 0, like alpha) and depth by the hits. */
#include "common.h"
#include "sampler.h"
#include "material.cl" /* before intersect.cl: it may define the hit filter */
#include "intersect.cl"
#include "camera.cl"

#ifdef CLPT_HIT_FILTER
#define CLPT_AOV_FILTER , &filter
#else
#define CLPT_AOV_FILTER
#endif

__kernel void aov(__constant const RenderParams* params, __global const ClptNode* nodes,
                  __global const TriangleGeom* tris, __global const TriangleShade* shade,
                  __global const uint* normals, __global const uint* tangents,
                  __global const float2* uv0, __global const float2* uv1,
                  __global const uint2* colors, __global const Material* materials,
                  __global const Texture* textures, __global const TextureLevel* texture_levels,
                  __global const uint* texels, __global float4* aov_albedo,
                  __global float4* aov_normal) {
  const uint px = (uint)get_global_id(0);
  const uint py = params->row_begin + (uint)get_global_id(1);
  if (px >= params->width || py >= params->height) return;
  SceneBuffers scene = scene_buffers(tris, shade, normals, tangents, uv0, uv1, colors, materials, textures,
                                     texture_levels, texels);
  const uint pixel = py * params->width + px;
  const RayCone cone = camera_cone(&params->camera, params->height);
  float4 sum_albedo = (float4)(0.0f);
  float4 sum_normal = (float4)(0.0f);
  for (uint i = 0; i < params->sample_count; ++i) {
    Sampler smp = sampler_start(params->seed, pixel, params->sample_begin + i, params->flags);
    const float jx = sampler_next(&smp);
    const float jy = sampler_next(&smp);
    /* As kernels/integrator.cl: the lens pair, then the first hit filter's seed. */
    float2 u_lens = (float2)(0.0f);
    if (camera_has_lens(&params->camera)) u_lens = sampler_next_2d(&smp);
    else sampler_skip_2d(&smp);
    Ray ray = camera_ray(&params->camera, px, py, params->width, params->height, jx, jy, u_lens);
#ifdef CLPT_HIT_FILTER
    HitFilter filter;
    filter.scene = &scene;
    const uint seed_hit = (uint)(sampler_next(&smp) * 16777216.0f);
    filter.seed = hash_u32(seed_hit + 0x7f4a7c15u);
    filter.cone = cone;
#endif
    Hit hit;
    if (!intersect_closest(nodes, tris, &ray, &hit CLPT_AOV_FILTER)) continue;
    SurfaceHit sh = surface_at(&scene, hit.triangle, hit.u, hit.v, ray.direction,
                               cone.width + cone.spread * hit.t);
    Material mat = scene.materials[sh.material];
    material_evaluate(&scene, &sh, &mat);
    const float3 base = clamp(xyz(mat.base_color), 0.0f, 1.0f);
#ifdef CLPT_HAS_SPECULAR
    /* KHR_materials_ior / _specular: the dielectric layer's F0 and weight s (kernels/bsdf_gltf.cl). */
    const float3 f0 = fmin(xyz(mat.specular), (float3)(1.0f));
    const float s_layer = clamp(mat.specular.w, 0.0f, 1.0f);
    const float3 dielectric = s_layer * f0 + (1.0f - s_layer * fmax(f0.x, fmax(f0.y, f0.z))) * base;
#else
    const float3 dielectric = 0.04f + 0.96f * base;
#endif
    const float3 albedo = mix(dielectric, base, clamp(mat.metallic, 0.0f, 1.0f));
    float3 n = sh.shading_normal;
    if (dot(sh.geometric_normal, ray.direction) > 0.0f) n = -n;
    if (!all_finite(albedo) || !all_finite(n) || !isfinite(hit.t)) continue;
    sum_albedo += (float4)(albedo, 1.0f);
    sum_normal += (float4)(n, hit.t);
  }
  aov_albedo[pixel] += sum_albedo;
  aov_normal[pixel] += sum_normal;
}
