/* kernels/tests/bsdf_test.cl — calls the glTF BSDF on host-chosen inputs for the statistical tests
 * (tests/unit/test_bsdf.cpp): sampling with hashed uniform numbers, and evaluation on given
 * directions. The shading normal is +Z. */
#include "bsdf_gltf.cl"
#include "sampler.h"

__kernel void bsdf_sample_test(__global const Material* material, float4 wo, uint seed,
                               __global float4* wi_pdf, __global float4* weight) {
  uint i = (uint)get_global_id(0);
  Material m = material[0];
  Sampler s = sampler_start(seed, i, 0u, CLPT_RENDER_INDEPENDENT_SAMPLER);
  float u_lobe = sampler_next(&s);
  float u0 = sampler_next(&s);
  float u1 = sampler_next(&s);
  BsdfSample bs;
  float3 n = (float3)(0.0f, 0.0f, 1.0f);
  if (gltf_bsdf_sample(&m, 0u, n, normalize(xyz(wo)), u_lobe, u0, u1, &bs)) {
    wi_pdf[i] = (float4)(bs.wi, bs.pdf);
    weight[i] = (float4)(bs.weight, 0.0f);
  } else {
    wi_pdf[i] = (float4)(0.0f);
    weight[i] = (float4)(0.0f);
  }
}

__kernel void bsdf_eval_test(__global const Material* material, float4 wo, __global const float4* wi,
                             __global float4* f_pdf) {
  uint i = (uint)get_global_id(0);
  Material m = material[0];
  float pdf;
  float3 n = (float3)(0.0f, 0.0f, 1.0f);
  float3 f = gltf_bsdf_eval(&m, 0u, n, normalize(xyz(wo)), normalize(xyz(wi[i])), &pdf);
  f_pdf[i] = (float4)(f, pdf);
}
