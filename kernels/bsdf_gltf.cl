/* kernels/bsdf_gltf.cl — the glTF 2.0 metallic-roughness BRDF (specification, Appendix B).
 *
 *   f = (1 − metallic)·(1 − F_d(V·H))·baseColor/π                      (diffuse, Lambert)
 *     + F(V·H)·Vis·D                                                    (specular, GGX)
 *   F   = F0 + (1 − F0)(1 − |V·H|)^5,  F0 = mix(0.04, baseColor, metallic)   (Schlick)
 *   F_d = the same with F0 = 0.04 (the dielectric layer's Fresnel weighting the diffuse base)
 *   D   = α² / (π ((N·H)²(α² − 1) + 1)²),  α = roughness²
 *   Vis = G2 / (4 |N·L| |N·V|), height-correlated Smith.
 *
 * Contract (one place, DESIGN.md): bsdf_eval returns f·|N·L| and the pdf of bsdf_sample choosing
 * that direction (solid angle); bsdf_sample returns the direction, its pdf and the weight
 * f·|N·L|/pdf. Both work in world space around the shading normal n, which the caller has turned to
 * the side of wo. Directions below the surface (N·L ≤ 0) have f = 0: the BRDF only reflects.
 * `flags` are the render settings (CLPT_RENDER_*, RenderParams.flags).
 *
 * Sampling: a mixture of GGX visible normals (Heitz 2018, "Sampling the GGX Distribution of Visible
 * Normals") and cosine-weighted diffuse, chosen by an estimate of each lobe's albedo; the pdf is the
 * mixture's, so the weight is the one-sample balance-heuristic estimator of both lobes. */
#ifndef CLPT_BSDF_GLTF_CL
#define CLPT_BSDF_GLTF_CL

#include "common.h"

/* Below this α the GGX lobe is numerically a mirror: keep α² representable and D finite. */
#define CLPT_MIN_ALPHA 1.0e-3f

typedef struct BsdfSample {
  float3 wi;     /* sampled direction (unit, world) */
  float3 weight; /* f·|N·L| / pdf */
  float pdf;     /* solid-angle pdf of wi; 0 = no sample */
} BsdfSample;

float gltf_alpha(float roughness) { return fmax(roughness * roughness, CLPT_MIN_ALPHA); }

float schlick_weight(float cos_theta) {
  float m = clamp(1.0f - cos_theta, 0.0f, 1.0f);
  float m2 = m * m;
  return m2 * m2 * m;
}

float ggx_d(float n_dot_h, float alpha) {
  float a2 = alpha * alpha;
  float d = n_dot_h * n_dot_h * (a2 - 1.0f) + 1.0f;
  return a2 / (CLPT_PI * d * d);
}

/* Smith Λ-based G1 for GGX, written as 2 cosθ / (cosθ + sqrt(α² + (1 − α²) cos²θ)). */
float ggx_g1(float n_dot_v, float alpha) {
  float a2 = alpha * alpha;
  return 2.0f * n_dot_v / (n_dot_v + sqrt(a2 + (1.0f - a2) * n_dot_v * n_dot_v));
}

/* Height-correlated Smith visibility G2 / (4 N·L N·V). */
float ggx_vis(float n_dot_l, float n_dot_v, float alpha) {
  float a2 = alpha * alpha;
  float gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0f - a2) + a2);
  float gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0f - a2) + a2);
  return 0.5f / (gv + gl);
}

/* Probability of sampling the specular lobe: its Fresnel weight at the view angle against the
 * diffuse albedo. When the diffuse lobe is exactly zero (metal, or black base) it is never chosen;
 * otherwise both lobes keep at least 10 % so neither lobe's support is missed. */
float gltf_specular_probability(const Material* m, float n_dot_v) {
  float3 base = xyz(m->base_color);
  float3 f0 = mix((float3)(0.04f), base, m->metallic);
  float fw = schlick_weight(n_dot_v);
  float ws = luminance(f0 + (1.0f - f0) * fw);
  float wd = (1.0f - m->metallic) * luminance(base) * (1.0f - (0.04f + 0.96f * fw));
  if (wd <= 0.0f) return 1.0f;
  return clamp(ws / (ws + wd), 0.1f, 0.9f);
}

/* f·|N·L| and the sampling pdf for wi. */
float3 gltf_bsdf_eval(const Material* m, uint flags, float3 n, float3 wo, float3 wi, float* pdf) {
  *pdf = 0.0f;
  float n_dot_v = dot(n, wo);
  float n_dot_l = dot(n, wi);
  if (n_dot_v <= 0.0f || n_dot_l <= 0.0f) return (float3)(0.0f);
  float3 h = wo + wi;
  float h_len = length(h);
  if (!(h_len > 0.0f)) return (float3)(0.0f);
  h /= h_len;
  float n_dot_h = clamp(dot(n, h), 0.0f, 1.0f);
  float v_dot_h = clamp(dot(wo, h), 0.0f, 1.0f);

  float alpha = gltf_alpha(m->roughness);
  float3 base = xyz(m->base_color);
  float3 f0 = mix((float3)(0.04f), base, m->metallic);
  float fw = schlick_weight(v_dot_h);
  float3 fresnel = f0 + (1.0f - f0) * fw;
  float d = ggx_d(n_dot_h, alpha);
  float3 specular = fresnel * (ggx_vis(n_dot_l, n_dot_v, alpha) * d);
  float3 diffuse = ((1.0f - m->metallic) * (1.0f - (0.04f + 0.96f * fw)) * CLPT_INV_PI) * base;

  float p_spec = gltf_specular_probability(m, n_dot_v);
  float pdf_spec = d * ggx_g1(n_dot_v, alpha) / (4.0f * n_dot_v);
  float pdf_diff = n_dot_l * CLPT_INV_PI;
  *pdf = p_spec * pdf_spec + (1.0f - p_spec) * pdf_diff;
  return (specular + diffuse) * n_dot_l;
}

/* Heitz 2018: a visible normal for view direction v (local frame, v.z > 0). */
float3 ggx_sample_visible_normal(float3 v, float alpha, float u0, float u1) {
  float3 vh = normalize((float3)(alpha * v.x, alpha * v.y, v.z));
  float lensq = vh.x * vh.x + vh.y * vh.y;
  float3 t1 = lensq > 0.0f ? (float3)(-vh.y, vh.x, 0.0f) * rsqrt(lensq) : (float3)(1.0f, 0.0f, 0.0f);
  float3 t2 = cross(vh, t1);
  float r = sqrt(u0);
  float phi = 2.0f * CLPT_PI * u1;
  float p1 = r * cos(phi);
  float p2 = r * sin(phi);
  float s = 0.5f * (1.0f + vh.z);
  p2 = (1.0f - s) * sqrt(fmax(0.0f, 1.0f - p1 * p1)) + s * p2;
  float3 nh = p1 * t1 + p2 * t2 + sqrt(fmax(0.0f, 1.0f - p1 * p1 - p2 * p2)) * vh;
  return normalize((float3)(alpha * nh.x, alpha * nh.y, fmax(0.0f, nh.z)));
}

/* Draws wi from the mixture with three uniform numbers. Returns false (pdf 0) when the sampled
 * direction is below the surface or carries nothing. */
bool gltf_bsdf_sample(const Material* m, uint flags, float3 n, float3 wo, float u_lobe, float u0, float u1,
                             BsdfSample* s) {
  s->pdf = 0.0f;
  s->weight = (float3)(0.0f);
  float n_dot_v = dot(n, wo);
  if (n_dot_v <= 0.0f) return false;
  float3 t, b;
  make_basis(n, &t, &b);
  float p_spec = gltf_specular_probability(m, n_dot_v);
  float3 wi;
  if (u_lobe < p_spec) {
    float3 v = to_local(wo, t, b, n);
    float3 h = ggx_sample_visible_normal(v, gltf_alpha(m->roughness), u0, u1);
    float3 l = 2.0f * dot(v, h) * h - v;
    wi = from_local(l, t, b, n);
  } else {
    /* Cosine-weighted hemisphere by concentric-free polar mapping (pdf cosθ/π). */
    float r = sqrt(u0);
    float phi = 2.0f * CLPT_PI * u1;
    float3 l = (float3)(r * cos(phi), r * sin(phi), sqrt(fmax(0.0f, 1.0f - u0)));
    wi = from_local(l, t, b, n);
  }
  wi = normalize(wi);
  float pdf;
  float3 f_cos = gltf_bsdf_eval(m, flags, n, wo, wi, &pdf);
  if (!(pdf > 0.0f)) return false;
  s->wi = wi;
  s->pdf = pdf;
  s->weight = f_cos / pdf;
  return true;
}

#endif /* CLPT_BSDF_GLTF_CL */
