/* kernels/light_sun.cl — the sun (a KHR_lights_punctual directional light) as a cone of directions.
 *
 * RenderParams.sun_radiance is the irradiance E on a surface facing the sun (the glTF intensity in
 * lux used as-is, × colour). With angular radius α > 0 (sun_one_minus_cos = 1 − cos α, computed in
 * double on the host so it keeps its precision at 0.27°) the sun is a disc of uniform radiance
 *   L = E / (π sin²α),
 * so a facing surface receives exactly E (∫cone L cos θ dω = L π sin²α); directions are sampled
 * uniformly in the cone's solid angle Ω = 2π (1 − cos α), and BSDF rays that escape inside the cone
 * find L (both MIS-weighted). α = 0 is the delta sun: sampled only by next-event estimation. */
#ifndef CLPT_LIGHT_SUN_CL
#define CLPT_LIGHT_SUN_CL

#include "common.h"

/* Radiance of the sun disc (rgb), for a cone with 1 − cos α = omc > 0. */
float3 sun_disc_radiance(float3 irradiance, float omc) {
  return irradiance / (CLPT_PI * omc * (2.0f - omc));
}

/* Solid-angle pdf of sun_sample_cone (uniform over the cone). */
float sun_cone_pdf(float omc) { return 1.0f / (2.0f * CLPT_PI * omc); }

/* Whether unit direction w lies inside the cone around the unit axis: 1 − cos = |w − axis|² / 2,
 * which keeps its precision where 1 − dot(w, axis) would cancel. */
bool sun_cone_contains(float3 axis, float omc, float3 w) {
  float3 d = w - axis;
  return 0.5f * dot(d, d) <= omc;
}

/* A direction uniform in the cone of 1 − cos α = omc around the unit axis. */
float3 sun_sample_cone(float3 axis, float omc, float u0, float u1) {
  float one_minus_cos = u0 * omc;
  float cos_t = 1.0f - one_minus_cos;
  float sin_t = sqrt(fmax(0.0f, one_minus_cos * (2.0f - one_minus_cos)));
  float phi = 2.0f * CLPT_PI * u1;
  float3 t, b;
  make_basis(axis, &t, &b);
  return normalize(sin_t * cos(phi) * t + sin_t * sin(phi) * b + cos_t * axis);
}

#endif /* CLPT_LIGHT_SUN_CL */
