/* kernels/bsdf_gltf.cl — the glTF 2.0 metallic-roughness BRDF (specification, Appendix B), with
 * optional multiple-scattering energy compensation.
 *
 * Off (flags without CLPT_RENDER_ENERGY_COMPENSATION): exactly the specification's formula,
 *   f = (1 − metallic)·(1 − F_d(V·H))·baseColor/π                      (diffuse, Lambert)
 *     + F(V·H)·Vis·D                                                    (specular, GGX)
 *   F   = F0 + (1 − F0)(1 − |V·H|)^5,  F0 = mix(0.04, baseColor, metallic)   (Schlick)
 *   F_d = the same with F0 = 0.04 (the dielectric layer's Fresnel weighting the diffuse base)
 *   D   = α² / (π ((N·H)²(α² − 1) + 1)²),  α = roughness²
 *   Vis = G2 / (4 |N·L| |N·V|), height-correlated Smith.
 * It is reciprocal, and not energy conserving: a white metal loses what single-scattering GGX
 * loses, the light the microsurface shadows after one reflection (1 − E1(μo): 69 % at roughness 1
 * and normal incidence), and for a white dielectric the diffuse base's (1 − F_d(V·H)) weight, taken
 * at the half vector of each wi, is not what the specular layer leaves: it reflects 0.97 at
 * roughness 1, and gains energy at grazing view at low roughness (1.59 at 85°, roughness 0).
 * (tests/unit/test_bsdf.cpp, WhiteFurnaceWithAndWithoutCompensation; tests/bench/RESULTS.md.)
 *
 * On (the default): the same two layers, each made energy conserving with the albedo tables that
 * the build generates (host/tools/gen_ms_tables.cpp → generated/ms_tables.h; μ = cos θ):
 *   specular: F·Vis·D is scaled per layer by Turquin 2019 ("Practical multiple scattering
 *     compensation for microfacet models"): 1 + F0 (1/E1(μo) − 1), E1 the F = 1 directional
 *     albedo. With F0 = 1 the lobe's albedo is then exactly 1 at every angle and roughness; with
 *     colour, the extra energy is F0-tinted (multiple bounces saturate a metal's colour). The
 *     metal layer uses F0 = baseColor, the dielectric layer F0 = 0.04:
 *       spec = Vis·D·[(1 − m)·F_d(V·H)·(1 + 0.04 k) + m·F_b(V·H)·(1 + baseColor·k)],
 *       k = 1/E1(μo) − 1, F_b = Schlick with F0 = baseColor;
 *   diffuse: the base receives only what the dielectric layer does not reflect,
 *       (1 − m)·baseColor/π · (1 − Es(μo))(1 − Es(μi)) / (1 − EsAvg),
 *     Es the (compensated) albedo of the F0 = 0.04 layer and EsAvg its cosine-weighted average
 *     (of the same interpolant, so the normalisation is exact): ∫ diffuse cos dωi =
 *     (1 − m)·baseColor·(1 − Es(μo)), and a white dielectric reflects exactly Es + (1 − Es) = 1.
 *     This factor is symmetric in (μo, μi), so the diffuse term stays reciprocal.
 * Why Turquin's scaling rather than Kulla & Conty 2017's separate lobe
 * (1 − E(μo))(1 − E(μi)) / (π (1 − E_avg)): the scaled lobe has the single-scattering lobe's
 * shape, so the visible-normal sampler stays an exact, low-variance sampler for it and costs one
 * table lookup. Kulla-Conty's lobe is diffuse-shaped and must be sampled by the cosine lobe, whose
 * weight (1 − E(μi)) / (1 − E_avg) is heavy-tailed at low roughness, where 1 − E_avg → 0 and the
 * loss sits at grazing μi (fireflies on near-mirror metals); its reciprocity is not needed by a
 * path tracer that always evaluates f(wo = towards the camera, wi). The price: the specular term
 * with compensation is reciprocal only up to the factor T(μo)/T(μi) (tests/unit/test_bsdf.cpp
 * checks that identity). Cycles' Principled BSDF, the reference renderer here, also scales by
 * albedo tables.
 *
 * KHR_materials_ior and KHR_materials_specular (CLPT_HAS_SPECULAR; without it the code above, with
 * its constants, is what compiles): the dielectric layer's Fresnel becomes, per the extensions,
 *   F_d = s·(F0 + (1 − F0)(1 − |V·H|)^5),  F0 = min(((ior − 1)/(ior + 1))²·specularColor, 1),
 *   s = specular (specularFactor × texture A; it is the layer's F90 and scales its F0), and the
 *   diffuse base is weighted by 1 − max3(F_d) (the extension's "max_value"; Schlick's F is
 *   increasing in F0, so max3(F_d) = s·Schlick(max3(F0))). Material.specular holds the factors
 *   (host/scene/pack.cpp), material.cl multiplies the textures in (CLPT_HAS_SPECULAR_TEXTURES).
 * Compensation stays exact for any F0: the layer is scaled by 1 + F0·k as above (per channel),
 * its compensated albedo s·Es(F0, μ) is a quadratic in F0, evaluated from the F0 = 0 and 1/2
 * tables (Lagrange through 0, 1/2, 1; the generator explains it), and the base is weighted by
 *   (1 − s·Es(F0m, μo))(1 − s·Es(F0m, μi)) / (1 − s·EsAvg(F0m)),  F0m = max3(F0),
 * so a dielectric with a grey F0 and white base reflects exactly s·Es + (1 − s·Es) = 1, and a
 * coloured F0 reflects ≤ 1 in every channel.
 *
 * Contract (one place, DESIGN.md): bsdf_eval returns f·|N·L| and the pdf of bsdf_sample choosing
 * that direction (solid angle); bsdf_sample returns the direction, its pdf and the weight
 * f·|N·L|/pdf. Both work in world space around the shading normal n, which the caller has turned to
 * the side of wo. Directions below the surface (N·L ≤ 0) have f = 0: the BRDF only reflects.
 * `flags` are the render settings (CLPT_RENDER_*, RenderParams.flags).
 *
 * Sampling: a mixture of GGX visible normals (Heitz 2018, "Sampling the GGX Distribution of Visible
 * Normals") and cosine-weighted diffuse, chosen by an estimate of each lobe's albedo (with
 * compensation, the tables' albedos); the pdf is the mixture's, so the weight is the one-sample
 * balance-heuristic estimator of both lobes. Compensation adds no lobe of a new shape, so these two
 * keep covering f wherever it is > 0.
 *
 * Effectively smooth (roughness² < CLPT_SMOOTH_ALPHA, where α would otherwise be clamped): the GGX
 * lobe there is a spike (D up to ~3e5) that light sampling can only hit by chance, so next-event
 * estimation of a small or delta light through it is unbiased but has enormous variance
 * (fireflies). As pbrt-v4, Cycles and Mitsuba do, the specular layer (metal and dielectric) then
 * is a delta lobe, an ideal mirror:
 *   eval returns the diffuse base alone (the continuous part), weighted as above, the tables read
 *     at their roughness-0 row (the mirror's); its pdf is (1 − p_spec)·cos/π;
 *   sample picks the mirror direction with probability p_spec, weight = the specular layer's
 *     albedo at μo over p_spec, pdf 0 and `delta` set (BsdfSample); else the cosine lobe.
 *   The layer's albedo, V·H = μo for the mirror: off, Schlick's F(μo) of each layer (the α → 0
 *   limit of F·Vis·D); on, the dielectric layer's Es(μo) of the tables (so a white dielectric still
 *   reflects Es + (1 − Es) = 1) and the metal layer's F_b(μo)·E1(μo)·(1 + baseColor·k), which is
 *   1 for F0 = 1 (k = 1/E1 − 1 as above, E1 ≈ 1 at this row but for grazing μo). */
#ifndef CLPT_BSDF_GLTF_CL
#define CLPT_BSDF_GLTF_CL

#include "common.h"
#include "generated/ms_tables.h"

#if defined(CLPT_HAS_SPECULAR_TEXTURES) && !defined(CLPT_HAS_SPECULAR)
#define CLPT_HAS_SPECULAR /* a texture varies the layer: the general code */
#endif

/* Below this α the GGX lobe is numerically a mirror: keep α² representable and D finite. */
#define CLPT_MIN_ALPHA 1.0e-3f
/* Effectively smooth: a material with roughness² below this has a delta specular lobe (header).
 * The same value as the clamp: a lobe is a delta lobe exactly where α would be clamped. */
#define CLPT_SMOOTH_ALPHA CLPT_MIN_ALPHA

typedef struct BsdfSample {
  float3 wi;     /* sampled direction (unit, world) */
  float3 weight; /* f·|N·L| / pdf; for a delta lobe, its reflectance over the lobe's probability */
  float pdf;     /* solid-angle pdf of wi (0 for a delta lobe: no density to MIS with) */
  bool delta;    /* wi came from a delta lobe (a mirror): eval does not contain it */
} BsdfSample;

/* Whether the material's specular layer is a delta lobe. */
bool gltf_is_smooth(float roughness) { return roughness * roughness < CLPT_SMOOTH_ALPHA; }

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

/* ---- Albedo tables (generated/ms_tables.h) ---- */

/* Bilinear lookup of a CLPT_MS_TABLE_SIZE² table: rows roughness (0…1), columns sqrt(cos θ)
 * (0…1), the generator's grid. fmax/fmin also turn a NaN input into 0. */
float ms_table(__constant const float* table, float cos_theta, float roughness) {
  const int n = CLPT_MS_TABLE_SIZE;
  float x = sqrt(fmin(fmax(cos_theta, 0.0f), 1.0f)) * (float)(n - 1);
  float y = fmin(fmax(roughness, 0.0f), 1.0f) * (float)(n - 1);
  int i = min((int)x, n - 2);
  int j = min((int)y, n - 2);
  float tx = x - (float)i;
  float ty = y - (float)j;
  __constant const float* r0 = table + j * n + i;
  __constant const float* r1 = r0 + n;
  return mix(mix(r0[0], r0[1], tx), mix(r1[0], r1[1], tx), ty);
}

/* Linear lookup of a per-roughness table. */
float ms_row(__constant const float* table, float roughness) {
  const int n = CLPT_MS_TABLE_SIZE;
  float y = fmin(fmax(roughness, 0.0f), 1.0f) * (float)(n - 1);
  int j = min((int)y, n - 2);
  return mix(table[j], table[j + 1], y - (float)j);
}

/* Single-scattering albedo of the GGX lobe with F = 1. */
float ms_e1(float cos_theta, float roughness) { return ms_table(clpt_ms_e1, cos_theta, roughness); }

/* Compensated albedo of the F0 = 0.04 specular layer, and its cosine-weighted average. */
float ms_espec(float cos_theta, float roughness) {
  return ms_table(clpt_ms_espec, cos_theta, roughness);
}
float ms_espec_avg(float roughness) { return ms_row(clpt_ms_espec_avg, roughness); }

#ifdef CLPT_HAS_SPECULAR
/* Any F0 (KHR_materials_ior / _specular): Es(F0) = L0(F0)·Es0 + Lh(F0)·Esh + L1(F0), the Lagrange
 * weights of F0 = 0, 1/2, 1 (host/tools/gen_ms_tables.cpp), applied alike to the directional
 * albedos and to their averages. */
float ms_espec0(float cos_theta, float roughness) { return ms_table(clpt_ms_espec0, cos_theta, roughness); }
float ms_espech(float cos_theta, float roughness) { return ms_table(clpt_ms_espech, cos_theta, roughness); }
float ms_espec0_avg(float roughness) { return ms_row(clpt_ms_espec0_avg, roughness); }
float ms_espech_avg(float roughness) { return ms_row(clpt_ms_espech_avg, roughness); }

/* (L0, Lh, L1) at F0 = f. */
float3 ms_f0_weights(float f) {
  return (float3)((2.0f * f - 1.0f) * (f - 1.0f), 4.0f * f * (1.0f - f), f * (2.0f * f - 1.0f));
}

/* Es from the weights w of one F0 and the two tables' values (or averages) e0, eh. */
float ms_espec_mix(float3 w, float e0, float eh) { return w.x * e0 + w.y * eh + w.z; }

/* Es per channel of an rgb F0. */
float3 ms_espec_rgb(float3 f, float e0, float eh) {
  return (2.0f * f - 1.0f) * (f - 1.0f) * e0 + 4.0f * f * (1.0f - f) * eh + f * (2.0f * f - 1.0f);
}
#endif

/* ---- Per-(material, wo) setup shared by eval and sample ---- */

typedef struct GltfLobes {
  float3 base;
  float metallic;
  float roughness; /* the tables' row: 0 for a smooth material (its lobe is the mirror) */
  float alpha;
  bool smooth;     /* gltf_is_smooth: the specular layer is a delta lobe */
  float n_dot_v;
  bool compensate; /* CLPT_RENDER_ENERGY_COMPENSATION */
  float k;         /* compensation: 1/E1(μo) − 1 (Turquin's specular scaling is 1 + F0·k) */
  float es_o;      /* compensation: Es(μo) */
  float diffuse_norm; /* compensation: (1 − Es(μo)) / (1 − EsAvg) */
  float p_spec;    /* probability of sampling the visible-normal lobe */
#ifdef CLPT_HAS_SPECULAR
  float3 f0;       /* dielectric layer: Schlick F0 = min(F0(ior)·specularColor, 1) */
  float specular;  /* dielectric layer: its F90, the scale of its F (KHR_materials_specular) */
  float f0_max;    /* max3(f0): the base gets what the strongest channel leaves */
  float3 w_max;    /* compensation: Lagrange weights of f0_max (ms_f0_weights) */
  float es_layer;  /* compensation: luminance of the layer's albedo s·Es(F0, μo) (sampling) */
#endif
} GltfLobes;

/* Probability of sampling the specular lobe: its albedo against the diffuse albedo at the view
 * angle. When the diffuse lobe is exactly zero (metal, or black base) it is never chosen;
 * otherwise both lobes keep at least 10 % so neither lobe's support is missed. Off: Schlick's
 * Fresnel at N·V estimates both albedos. On: the tables give the dielectric layer's albedo Es(μo)
 * and the diffuse base's (1 − Es(μo))·baseColor exactly; the metal layer is estimated by F(N·V)
 * (its compensated albedo is F0 at F0 = 1, a little above F(N·V) otherwise). */
float gltf_specular_probability(const GltfLobes* l) {
  float3 base = l->base;
  float fw = schlick_weight(l->n_dot_v);
  float ws, wd;
#ifdef CLPT_HAS_SPECULAR
  /* The same estimates with the material's layer (es_o is s·Es(F0m, μo) here). A layer that
   * reflects nothing (specular 0) on a dielectric leaves the cosine lobe alone, which covers the
   * whole hemisphere. */
  if (l->compensate) {
    float metal = luminance(base + (1.0f - base) * fw);
    ws = (1.0f - l->metallic) * l->es_layer + l->metallic * metal;
    wd = (1.0f - l->metallic) * luminance(base) * (1.0f - l->es_o);
  } else {
    float s = l->specular;
    float3 f0 = mix(s * l->f0, base, l->metallic);
    float f90 = mix(s, 1.0f, l->metallic);
    ws = luminance(f0 + (f90 - f0) * fw);
    wd = (1.0f - l->metallic) * luminance(base) * (1.0f - s * (l->f0_max + (1.0f - l->f0_max) * fw));
  }
  if (wd <= 0.0f) return 1.0f;
  if (ws <= 0.0f) return 0.0f;
  return clamp(ws / (ws + wd), 0.1f, 0.9f);
#else
  if (l->compensate) {
    float metal = luminance(base + (1.0f - base) * fw);
    ws = (1.0f - l->metallic) * l->es_o + l->metallic * metal;
    wd = (1.0f - l->metallic) * luminance(base) * (1.0f - l->es_o);
  } else {
    float3 f0 = mix((float3)(0.04f), base, l->metallic);
    ws = luminance(f0 + (1.0f - f0) * fw);
    wd = (1.0f - l->metallic) * luminance(base) * (1.0f - (0.04f + 0.96f * fw));
  }
  if (wd <= 0.0f) return 1.0f;
  return clamp(ws / (ws + wd), 0.1f, 0.9f);
#endif
}

void gltf_lobes_setup(const Material* m, uint flags, float n_dot_v, GltfLobes* l) {
  l->base = xyz(m->base_color);
  l->metallic = m->metallic;
  l->smooth = gltf_is_smooth(m->roughness);
  l->roughness = l->smooth ? 0.0f : m->roughness;
  l->alpha = gltf_alpha(m->roughness);
  l->n_dot_v = n_dot_v;
  l->compensate = (flags & CLPT_RENDER_ENERGY_COMPENSATION) != 0u;
  l->k = 0.0f;
  l->es_o = 0.0f;
  l->diffuse_norm = 0.0f;
#ifdef CLPT_HAS_SPECULAR
  l->f0 = fmin(xyz(m->specular), 1.0f);
  l->specular = m->specular.w;
  l->f0_max = max_component(l->f0);
  l->w_max = ms_f0_weights(l->f0_max);
  l->es_layer = 0.0f;
  if (l->compensate) {
    l->k = 1.0f / ms_e1(n_dot_v, l->roughness) - 1.0f;
    const float e0 = ms_espec0(n_dot_v, l->roughness), eh = ms_espech(n_dot_v, l->roughness);
    l->es_o = l->specular * ms_espec_mix(l->w_max, e0, eh);
    l->es_layer = l->specular * luminance(ms_espec_rgb(l->f0, e0, eh));
    const float avg = l->specular * ms_espec_mix(l->w_max, ms_espec0_avg(l->roughness), ms_espech_avg(l->roughness));
    /* s·F0m → 1 reflects everything (EsAvg → 1, Es(μo) → 1): no base left, and no 0/0. */
    l->diffuse_norm = avg < 1.0f - 1.0e-4f ? (1.0f - l->es_o) / (1.0f - avg) : 0.0f;
  }
#else
  if (l->compensate) {
    l->k = 1.0f / ms_e1(n_dot_v, l->roughness) - 1.0f;
    l->es_o = ms_espec(n_dot_v, l->roughness);
    l->diffuse_norm = (1.0f - l->es_o) / (1.0f - ms_espec_avg(l->roughness));
  }
#endif
  l->p_spec = gltf_specular_probability(l);
}

/* f·|N·L| and the sampling pdf for wi, given the setup for wo. */
float3 gltf_lobes_eval(const GltfLobes* l, float3 n, float3 wo, float3 wi, float* pdf) {
  *pdf = 0.0f;
  float n_dot_v = l->n_dot_v;
  float n_dot_l = dot(n, wi);
  if (n_dot_v <= 0.0f || n_dot_l <= 0.0f) return (float3)(0.0f);
  float3 h = wo + wi;
  float h_len = length(h);
  if (!(h_len > 0.0f)) return (float3)(0.0f);
  h /= h_len;
  float n_dot_h = clamp(dot(n, h), 0.0f, 1.0f);
  float v_dot_h = clamp(dot(wo, h), 0.0f, 1.0f);

  float alpha = l->alpha;
  float3 base = l->base;
  float metallic = l->metallic;
  float fw = schlick_weight(v_dot_h);
  float d = ggx_d(n_dot_h, alpha);
  float ss = ggx_vis(n_dot_l, n_dot_v, alpha) * d;
  float3 specular, diffuse;
#ifdef CLPT_HAS_SPECULAR
  if (l->compensate) {
    float3 f0 = l->f0;
    float3 f_d = l->specular * (f0 + (1.0f - f0) * fw);
    float3 f_b = base + (1.0f - base) * fw;
    specular = ss * ((1.0f - metallic) * f_d * (1.0f + f0 * l->k) + metallic * f_b * (1.0f + base * l->k));
    float es_i = l->specular *
                 ms_espec_mix(l->w_max, ms_espec0(n_dot_l, l->roughness), ms_espech(n_dot_l, l->roughness));
    float weight = l->diffuse_norm * (1.0f - es_i);
    diffuse = ((1.0f - metallic) * weight * CLPT_INV_PI) * base;
  } else {
    float s = l->specular;
    float3 f0 = mix(s * l->f0, base, metallic);
    float3 f90 = (float3)(mix(s, 1.0f, metallic));
    specular = (f0 + (f90 - f0) * fw) * ss;
    float f_max = s * (l->f0_max + (1.0f - l->f0_max) * fw);
    diffuse = ((1.0f - metallic) * (1.0f - f_max) * CLPT_INV_PI) * base;
  }
#else
  if (l->compensate) {
    float f_d = 0.04f + 0.96f * fw;
    float3 f_b = base + (1.0f - base) * fw;
    specular = ss * ((1.0f - metallic) * f_d * (1.0f + 0.04f * l->k) +
                     metallic * f_b * (1.0f + base * l->k));
    float weight = l->diffuse_norm * (1.0f - ms_espec(n_dot_l, l->roughness));
    diffuse = ((1.0f - metallic) * weight * CLPT_INV_PI) * base;
  } else {
    float3 f0 = mix((float3)(0.04f), base, metallic);
    specular = (f0 + (1.0f - f0) * fw) * ss;
    diffuse = ((1.0f - metallic) * (1.0f - (0.04f + 0.96f * fw)) * CLPT_INV_PI) * base;
  }
#endif

  float p_spec = l->p_spec;
  float pdf_diff = n_dot_l * CLPT_INV_PI;
  if (l->smooth) {
    /* The delta lobe has no value at any direction eval is asked about: the continuous part. */
    *pdf = (1.0f - p_spec) * pdf_diff;
    return diffuse * n_dot_l;
  }
  float pdf_spec = d * ggx_g1(n_dot_v, alpha) / (4.0f * n_dot_v);
  *pdf = p_spec * pdf_spec + (1.0f - p_spec) * pdf_diff;
  return (specular + diffuse) * n_dot_l;
}

/* Reflectance of a smooth material's delta lobe towards the mirror direction (V·H = N·V = μo):
 * the albedo of the specular layer at μo (header). */
float3 gltf_delta_reflectance(const GltfLobes* l) {
  float3 base = l->base;
  float metallic = l->metallic;
  float fw = schlick_weight(l->n_dot_v);
  float3 f_b = base + (1.0f - base) * fw;
  if (l->compensate) {
    /* E1·(1 + F0·k) = (1 + F0·k) / (1 + k), Turquin's compensated metal layer at this row. */
    float3 metal = f_b * (1.0f + base * l->k) / (1.0f + l->k);
#ifdef CLPT_HAS_SPECULAR
    const float e0 = ms_espec0(l->n_dot_v, l->roughness), eh = ms_espech(l->n_dot_v, l->roughness);
    float3 dielectric = l->specular * ms_espec_rgb(l->f0, e0, eh);
#else
    float3 dielectric = (float3)(l->es_o);
#endif
    return (1.0f - metallic) * dielectric + metallic * metal;
  }
#ifdef CLPT_HAS_SPECULAR
  float s = l->specular;
  float3 f0 = mix(s * l->f0, base, metallic);
  float3 f90 = (float3)(mix(s, 1.0f, metallic));
  return f0 + (f90 - f0) * fw;
#else
  return (1.0f - metallic) * (0.04f + 0.96f * fw) + metallic * f_b;
#endif
}

/* f·|N·L| and the sampling pdf for wi. */
float3 gltf_bsdf_eval(const Material* m, uint flags, float3 n, float3 wo, float3 wi, float* pdf) {
  *pdf = 0.0f;
  float n_dot_v = dot(n, wo);
  if (n_dot_v <= 0.0f || dot(n, wi) <= 0.0f) return (float3)(0.0f);
  GltfLobes l;
  gltf_lobes_setup(m, flags, n_dot_v, &l);
  return gltf_lobes_eval(&l, n, wo, wi, pdf);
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
 * direction is below the surface or carries nothing. A smooth material's delta lobe returns the
 * mirror direction with pdf 0 and `delta` set (the caller must not MIS-weight what it finds). */
bool gltf_bsdf_sample(const Material* m, uint flags, float3 n, float3 wo, float u_lobe, float u0, float u1,
                             BsdfSample* s) {
  s->pdf = 0.0f;
  s->weight = (float3)(0.0f);
  s->delta = false;
  float n_dot_v = dot(n, wo);
  if (n_dot_v <= 0.0f) return false;
  GltfLobes l;
  gltf_lobes_setup(m, flags, n_dot_v, &l);
  if (l.smooth && u_lobe < l.p_spec) {
    /* The delta lobe: the mirror direction, no density (pdf 0), its reflectance / p_spec. */
    s->wi = normalize(2.0f * n_dot_v * n - wo);
    s->weight = gltf_delta_reflectance(&l) / l.p_spec;
    s->delta = true;
    return true;
  }
  float3 t, b;
  make_basis(n, &t, &b);
  float3 wi;
  if (!l.smooth && u_lobe < l.p_spec) {
    float3 v = to_local(wo, t, b, n);
    float3 h = ggx_sample_visible_normal(v, l.alpha, u0, u1);
    float3 lv = 2.0f * dot(v, h) * h - v;
    wi = from_local(lv, t, b, n);
  } else {
    /* Cosine-weighted hemisphere by concentric-free polar mapping (pdf cosθ/π). */
    float r = sqrt(u0);
    float phi = 2.0f * CLPT_PI * u1;
    float3 lv = (float3)(r * cos(phi), r * sin(phi), sqrt(fmax(0.0f, 1.0f - u0)));
    wi = from_local(lv, t, b, n);
  }
  wi = normalize(wi);
  float pdf;
  float3 f_cos = gltf_lobes_eval(&l, n, wo, wi, &pdf);
  if (!(pdf > 0.0f)) return false;
  s->wi = wi;
  s->pdf = pdf;
  s->weight = f_cos / pdf;
  return true;
}

#endif /* CLPT_BSDF_GLTF_CL */
