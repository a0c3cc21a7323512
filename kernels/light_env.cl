/* kernels/light_env.cl — an equirectangular environment map (HDRI) as a light.
 *
 * Orientation (../shared/scenes/INDEX.md, matches Cycles): a unit direction (x, y, z) of the map's
 * frame looks up u = 0.5 + atan2(z, x) / 2π, v = 0.5 + asin(y) / π, image row from the top
 * t·height with t = 1 − v = acos(y) / π. So the image centre is seen along +X, u = 0.75 along +Z,
 * the top row along +Y. The map's frame is the world turned by RenderParams' rotation R about +Y,
 * right-handed (counter-clockwise seen from above): a feature of the map seen along +X at R = 0 is
 * seen along (cos R, 0, −sin R) after the turn. Texels are bilinearly filtered (u wraps, t clamps).
 *
 * Importance sampling: a piecewise-constant density over texels ∝ luminance × sin θ (host-built
 * marginal/conditional CDFs, host/scene/environment.cpp), inverted with binary searches, so sample
 * dimensions map monotonically to the sphere (a low-discrepancy sequence keeps its strata). Per
 * unit solid angle: pdf_ω = pdf_uv / (2π² sin θ) with θ = π t. The bilinear radiance does not match
 * the piecewise-constant density exactly; that costs variance, not bias, because MIS and the
 * estimator use the density the samples were drawn from. CLPT_ENV_SAMPLING_UNIFORM samples the
 * sphere uniformly instead (the baseline for comparisons). */
#ifndef CLPT_LIGHT_ENV_CL
#define CLPT_LIGHT_ENV_CL

#include "common.h"

typedef struct EnvLight {
  __global const float4* texels; /* rgb radiance, w: pdf per unit (u, t) of the texel */
  __global const float* cdf;     /* marginal (height + 1), then height conditionals (width + 1) */
  uint width, height;
  float cos_r, sin_r; /* rotation of the map about +Y */
  float strength;
  uint sampling;      /* CLPT_ENV_SAMPLING_* */
} EnvLight;

EnvLight env_light(__constant const RenderParams* p, __global const float4* texels,
                   __global const float* cdf) {
  EnvLight e;
  e.texels = texels;
  e.cdf = cdf;
  e.width = p->env_width;
  e.height = p->env_height;
  e.cos_r = p->env_cos_rotation;
  e.sin_r = p->env_sin_rotation;
  e.strength = p->env_strength;
  e.sampling = p->env_sampling;
  return e;
}

/* World → map frame (turn by −R about +Y) and back (by +R). */
float3 env_to_map(const EnvLight* e, float3 d) {
  return (float3)(d.x * e->cos_r - d.z * e->sin_r, d.y, d.x * e->sin_r + d.z * e->cos_r);
}
float3 env_to_world(const EnvLight* e, float3 d) {
  return (float3)(d.x * e->cos_r + d.z * e->sin_r, d.y, -d.x * e->sin_r + d.z * e->cos_r);
}

/* Map-frame unit direction → (u, t) in [0, 1]², t from the top. */
float2 env_uv(float3 d) {
  float u = 0.5f + atan2(d.z, d.x) * (0.5f * CLPT_INV_PI);
  float t = acos(clamp(d.y, -1.0f, 1.0f)) * CLPT_INV_PI;
  return (float2)(u - floor(u), t);
}

float3 env_direction(float u, float t, float* sin_theta) {
  float theta = CLPT_PI * t;
  float phi = 2.0f * CLPT_PI * (u - 0.5f);
  float st = sin(theta);
  *sin_theta = st;
  return (float3)(st * cos(phi), cos(theta), st * sin(phi));
}

/* Bilinear lookup at (u, t): texel centres at ((x + ½)/width, (y + ½)/height). */
float3 env_lookup(const EnvLight* e, float2 uv) {
  float fx = uv.x * (float)e->width - 0.5f;
  float fy = uv.y * (float)e->height - 0.5f;
  float x0f = floor(fx), y0f = floor(fy);
  float ax = fx - x0f, ay = fy - y0f;
  int w = (int)e->width, h = (int)e->height;
  int x0 = (int)x0f % w;
  if (x0 < 0) x0 += w;
  int x1 = x0 + 1 == w ? 0 : x0 + 1;
  int y0 = clamp((int)y0f, 0, h - 1);
  int y1 = clamp((int)y0f + 1, 0, h - 1);
  float3 a = xyz(e->texels[y0 * w + x0]), b = xyz(e->texels[y0 * w + x1]);
  float3 c = xyz(e->texels[y1 * w + x0]), d = xyz(e->texels[y1 * w + x1]);
  return mix(mix(a, b, ax), mix(c, d, ax), ay);
}

/* Radiance arriving from world direction `dir` (unit). */
float3 env_radiance(const EnvLight* e, float3 dir) {
  return e->strength * env_lookup(e, env_uv(env_to_map(e, dir)));
}

/* Solid-angle pdf with which env_sample draws the world direction `dir`. */
float env_pdf(const EnvLight* e, float3 dir) {
  if (e->sampling == CLPT_ENV_SAMPLING_UNIFORM) return 0.25f * CLPT_INV_PI;
  float3 d = env_to_map(e, dir);
  float2 uv = env_uv(d);
  float sin_theta = sqrt(fmax(0.0f, 1.0f - d.y * d.y));
  if (!(sin_theta > 0.0f)) return 0.0f;
  uint x = min((uint)(uv.x * (float)e->width), e->width - 1u);
  uint y = min((uint)(uv.y * (float)e->height), e->height - 1u);
  return e->texels[y * e->width + x].w / (2.0f * CLPT_PI * CLPT_PI * sin_theta);
}

/* Largest i in [0, n) with cdf[i] <= u, for a CDF of n + 1 entries (cdf[0] = 0, cdf[n] = 1). */
uint env_find_interval(__global const float* cdf, uint n, float u) {
  uint lo = 0u, hi = n; /* invariant: cdf[lo] <= u < cdf[hi] (cdf[n] = 1 > u) */
  while (hi - lo > 1u) {
    uint mid = (lo + hi) >> 1;
    if (cdf[mid] <= u) lo = mid;
    else hi = mid;
  }
  return lo;
}

/* Draws a world direction; returns false if the sample carries nothing. *radiance is the map's
 * radiance there (× strength), *pdf its solid-angle density. */
bool env_sample(const EnvLight* e, float u0, float u1, float3* dir, float3* radiance, float* pdf) {
  float3 d;
  if (e->sampling == CLPT_ENV_SAMPLING_UNIFORM) {
    float z = 1.0f - 2.0f * u0;
    float r = sqrt(fmax(0.0f, 1.0f - z * z));
    float phi = 2.0f * CLPT_PI * u1;
    d = (float3)(r * cos(phi), z, r * sin(phi));
    *pdf = 0.25f * CLPT_INV_PI;
    *dir = d;
    *radiance = env_radiance(e, d);
    return true;
  }
  __global const float* marginal = e->cdf;
  uint y = env_find_interval(marginal, e->height, u0);
  float m0 = marginal[y], m1 = marginal[y + 1u];
  float dy = (u0 - m0) / (m1 - m0);
  __global const float* cond = e->cdf + (e->height + 1u) + y * (e->width + 1u);
  uint x = env_find_interval(cond, e->width, u1);
  float c0 = cond[x], c1 = cond[x + 1u];
  float dx = (u1 - c0) / (c1 - c0);
  float u = ((float)x + clamp(dx, 0.0f, 1.0f)) / (float)e->width;
  float t = ((float)y + clamp(dy, 0.0f, 1.0f)) / (float)e->height;
  float sin_theta;
  float3 map_dir = env_direction(u, t, &sin_theta);
  float pdf_uv = e->texels[y * e->width + x].w;
  if (!(sin_theta > 0.0f) || !(pdf_uv > 0.0f)) return false;
  *pdf = pdf_uv / (2.0f * CLPT_PI * CLPT_PI * sin_theta);
  *dir = env_to_world(e, map_dir);
  *radiance = e->strength * env_lookup(e, (float2)(u, t));
  return true;
}

#endif /* CLPT_LIGHT_ENV_CL */
