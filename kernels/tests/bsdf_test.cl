/* kernels/tests/bsdf_test.cl — calls the glTF BSDF on host-chosen inputs for the statistical tests
 * (tests/unit/test_bsdf.cpp): sampling with hashed uniform numbers, evaluation on given
 * directions, white-furnace sums, and lookups of the albedo tables. The shading normal is +Z;
 * `flags` are render flags (CLPT_RENDER_ENERGY_COMPENSATION). */
#include "bsdf_gltf.cl"
#include "sampler.h"

/* Samples: wi_pdf = (wi, pdf), weight = (weight, 1 if from a delta lobe else 0); zeros when none. */
__kernel void bsdf_sample_test(__global const Material* material, float4 wo, uint flags, uint seed,
                               __global float4* wi_pdf, __global float4* weight) {
  uint i = (uint)get_global_id(0);
  Material m = material[0];
  Sampler s = sampler_start(seed, i, 0u, CLPT_RENDER_INDEPENDENT_SAMPLER);
  float u_lobe = sampler_next(&s);
  float u0 = sampler_next(&s);
  float u1 = sampler_next(&s);
  BsdfSample bs;
  float3 n = (float3)(0.0f, 0.0f, 1.0f);
  if (gltf_bsdf_sample(&m, flags, n, normalize(xyz(wo)), u_lobe, u0, u1, &bs)) {
    wi_pdf[i] = (float4)(bs.wi, bs.pdf);
    weight[i] = (float4)(bs.weight, bs.delta ? 1.0f : 0.0f); /* w: 1 for a delta-lobe sample */
  } else {
    wi_pdf[i] = (float4)(0.0f);
    weight[i] = (float4)(0.0f);
  }
}

__kernel void bsdf_eval_test(__global const Material* material, float4 wo, uint flags,
                             __global const float4* wi, __global float4* f_pdf) {
  uint i = (uint)get_global_id(0);
  Material m = material[0];
  float pdf;
  float3 n = (float3)(0.0f, 0.0f, 1.0f);
  float3 f = gltf_bsdf_eval(&m, flags, n, normalize(xyz(wo)), normalize(xyz(wi[i])), &pdf);
  f_pdf[i] = (float4)(f, pdf);
}

/* Evaluation at pairs: pair[2i] = (wo, flags as w), pair[2i + 1] = wi; material[i]. */
__kernel void bsdf_eval_pairs_test(__global const Material* material, __global const float4* pair,
                                   __global float4* f_pdf) {
  uint i = (uint)get_global_id(0);
  Material m = material[i];
  float4 a = pair[2u * i];
  float pdf;
  float3 n = (float3)(0.0f, 0.0f, 1.0f);
  float3 f = gltf_bsdf_eval(&m, (uint)a.w, n, normalize(xyz(a)), normalize(xyz(pair[2u * i + 1u])), &pdf);
  f_pdf[i] = (float4)(f, pdf);
}

/* White furnace: work-item g of case c = g / per_case draws `count` samples of material[c] seen
 * from wo[c] (w: flags) and writes (Σ weight.x, Σ weight.z, samples drawn, 0). The numbers are
 * the renderer's Owen-scrambled Sobol points, the work-item index as the pixel: each work-item's
 * mean is an independent randomised quasi-Monte Carlo estimate, so the spread of the work-items'
 * means gives the estimate's standard error. */
__kernel void bsdf_furnace_test(__global const Material* material, __global const float4* wo,
                                uint per_case, uint count, uint seed, __global float4* sums) {
  uint g = (uint)get_global_id(0);
  uint c = g / per_case;
  Material m = material[c];
  float4 w4 = wo[c];
  float3 v = normalize(xyz(w4));
  uint flags = (uint)w4.w;
  float3 n = (float3)(0.0f, 0.0f, 1.0f);
  float sx = 0.0f, sz = 0.0f;
  for (uint k = 0u; k < count; ++k) {
    Sampler s = sampler_start(seed + c, g, k, 0u);
    float u_lobe = sampler_next(&s);
    float2 u = sampler_next_2d(&s);
    BsdfSample bs;
    if (gltf_bsdf_sample(&m, flags, n, v, u_lobe, u.x, u.y, &bs)) {
      sx += bs.weight.x;
      sz += bs.weight.z;
    }
  }
  sums[g] = (float4)(sx, sz, (float)count, 0.0f);
}

/* Table lookups at (cos θ, roughness) = query.xy: (E1, Es, EsAvg, 0), as the BSDF reads them. */
__kernel void ms_table_test(__global const float4* query, __global float4* out) {
  uint i = (uint)get_global_id(0);
  float4 q = query[i];
  out[i] = (float4)(ms_e1(q.x, q.y), ms_espec(q.x, q.y), ms_espec_avg(q.y), 0.0f);
}

#ifdef CLPT_HAS_SPECULAR
/* Any F0 (built with CLPT_HAS_SPECULAR): at (cos θ, roughness, F0) = query.xyz, the compensated
 * albedo of the dielectric layer Es(F0, μ) and its average EsAvg(F0) as the BSDF forms them from
 * the F0 = 0 and 1/2 tables, and E1: (Es, EsAvg, E1, 0). */
__kernel void ms_espec_f0_test(__global const float4* query, __global float4* out) {
  uint i = (uint)get_global_id(0);
  float4 q = query[i];
  float3 w = ms_f0_weights(q.z);
  out[i] = (float4)(ms_espec_mix(w, ms_espec0(q.x, q.y), ms_espech(q.x, q.y)),
                    ms_espec_mix(w, ms_espec0_avg(q.y), ms_espech_avg(q.y)), ms_e1(q.x, q.y), 0.0f);
}
#endif
