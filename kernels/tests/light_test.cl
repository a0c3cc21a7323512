/* kernels/tests/light_test.cl — calls the light sampling routines on host-chosen inputs for the
 * statistical tests of tests/unit/test_lights.cpp: the environment map's sampler and pdf, the sun
 * cone, emissive-triangle sampling (as a solid-angle density), and the BSDF's f·cos for the
 * analytic render tests. Uniform numbers come from a local hash, independent of sampler.h. */
#include "bsdf_gltf.cl"
#include "light_emissive.cl"
#include "light_env.cl"
#include "light_sun.cl"

uint lt_hash(uint x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

float lt_uniform(uint seed, uint i, uint d) {
  return (float)(lt_hash(lt_hash(seed ^ lt_hash(i)) + d * 0x9e3779b9u) >> 8) * (1.0f / 16777216.0f);
}

EnvLight lt_env(__global const float4* texels, __global const float* cdf, uint width, uint height,
                float cos_r, float sin_r, uint sampling) {
  EnvLight e;
  e.texels = texels;
  e.cdf = cdf;
  e.width = width;
  e.height = height;
  e.cos_r = cos_r;
  e.sin_r = sin_r;
  e.strength = 1.0f;
  e.sampling = sampling;
  return e;
}

/* dir_pdf[i] = (direction, pdf) of sample i, pdf 0 when env_sample returned false; radiance[i] = its
 * radiance (rgb) and, in w, env_pdf evaluated for the returned direction. */
__kernel void env_sample_test(__global const float4* texels, __global const float* cdf, uint width,
                              uint height, float cos_r, float sin_r, uint sampling, uint seed,
                              __global float4* dir_pdf, __global float4* radiance) {
  uint i = (uint)get_global_id(0);
  EnvLight e = lt_env(texels, cdf, width, height, cos_r, sin_r, sampling);
  float3 d, le;
  float pdf = 0.0f;
  if (env_sample(&e, lt_uniform(seed, i, 0u), lt_uniform(seed, i, 1u), &d, &le, &pdf)) {
    dir_pdf[i] = (float4)(d, pdf);
    radiance[i] = (float4)(le, env_pdf(&e, d));
  } else {
    dir_pdf[i] = (float4)(0.0f);
    radiance[i] = (float4)(0.0f);
  }
}

/* out[i] = (radiance rgb, pdf) for the world direction dirs[i]. */
__kernel void env_eval_test(__global const float4* texels, __global const float* cdf, uint width,
                            uint height, float cos_r, float sin_r, uint sampling,
                            __global const float4* dirs, __global float4* out) {
  uint i = (uint)get_global_id(0);
  EnvLight e = lt_env(texels, cdf, width, height, cos_r, sin_r, sampling);
  float3 d = normalize(xyz(dirs[i]));
  out[i] = (float4)(env_radiance(&e, d), env_pdf(&e, d));
}

__kernel void sun_cone_test(float4 axis, float omc, uint seed, __global float4* out) {
  uint i = (uint)get_global_id(0);
  float3 a = normalize(xyz(axis));
  float3 w = sun_sample_cone(a, omc, lt_uniform(seed, i, 0u), lt_uniform(seed, i, 1u));
  out[i] = (float4)(w, sun_cone_contains(a, omc, w) ? 1.0f : 0.0f);
}

/* out[i] = (direction from ref to the sampled point, solid-angle pdf), pdf 0 for no sample. */
__kernel void emissive_sample_test(__global const EmissiveTriangle* emitters, uint count,
                                   __global const TriangleGeom* tris,
                                   __global const TriangleShade* shade,
                                   __global const Material* materials, float total_power,
                                   float4 ref, uint seed, __global float4* out) {
  uint i = (uint)get_global_id(0);
  LightSample ls;
  float3 r = xyz(ref);
  out[i] = (float4)(0.0f);
  if (!sample_emissive(emitters, count, tris, shade, materials, total_power, r,
                       lt_uniform(seed, i, 0u), lt_uniform(seed, i, 1u), lt_uniform(seed, i, 2u), &ls))
    return;
  float3 to = ls.position - r;
  float d2 = dot(to, to);
  float3 w = to / sqrt(d2);
  float cos_l = fabs(dot(ls.normal, w));
  if (cos_l > 0.0f) out[i] = (float4)(w, ls.pdf_area * d2 / cos_l);
}

/* out[i] = (f·cos rgb, pdf) of the BSDF for (wo[i], wi[i]) around the normal n. */
__kernel void bsdf_eval_pairs(__global const Material* material, uint flags, float4 n,
                              __global const float4* wo, __global const float4* wi,
                              __global float4* out) {
  uint i = (uint)get_global_id(0);
  Material m = material[0];
  float pdf = 0.0f;
  float3 f = gltf_bsdf_eval(&m, flags, normalize(xyz(n)), normalize(xyz(wo[i])), normalize(xyz(wi[i])), &pdf);
  out[i] = (float4)(f, pdf);
}
