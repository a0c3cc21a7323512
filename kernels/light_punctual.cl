/* kernels/light_punctual.cl — KHR_lights_punctual point and spot lights: delta lights, sampled only
 * by next-event estimation (no BSDF ray can hit a point, so no MIS).
 *
 * One light per shading point is chosen from an alias table ∝ its power (luminance × the solid angle
 * it lights: 4π for a point, 2π (1 − cos outer) for a spot), and its contribution divided by that
 * probability. Radiance units: the glTF intensity (candela) is used as-is as W/sr, so a surface at
 * distance d facing the light receives I / d². Spot falloff and range window follow the
 * extension's recommended formulas (layout.h, PunctualLight). */
#ifndef CLPT_LIGHT_PUNCTUAL_CL
#define CLPT_LIGHT_PUNCTUAL_CL

#include "common.h"

typedef struct PunctualSample {
  float3 position; /* the light's position */
  float3 radiance; /* I·falloff·window / d² / pmf: the incident "radiance × solid angle" towards the
                      shading point, already divided by the choice probability */
} PunctualSample;

/* Spot falloff × range window × 1/d² of light l seen from `ref` (d = |ref − position| > 0). */
float punctual_attenuation(const PunctualLight* l, float3 ref) {
  float3 to_ref = ref - xyz(l->position);
  float d2 = dot(to_ref, to_ref);
  if (!(d2 > 0.0f)) return 0.0f;
  float d = sqrt(d2);
  float cd = dot(xyz(l->direction), to_ref / d);
  float spot = clamp(cd * l->angle_scale + l->angle_offset, 0.0f, 1.0f);
  float range = l->position.w;
  float window = 1.0f;
  if (range > 0.0f) {
    float q = d / range;
    q = q * q;
    window = clamp(1.0f - q * q, 0.0f, 1.0f);
  }
  return spot * spot * window / d2;
}

bool sample_punctual(__global const PunctualLight* lights, uint count, float3 ref, float u_pick,
                     PunctualSample* out) {
  float scaled = u_pick * (float)count;
  uint column = min((uint)scaled, count - 1u);
  float remainder = scaled - (float)column;
  uint chosen = remainder < lights[column].threshold ? column : lights[column].alias;
  PunctualLight l = lights[chosen];
  float pmf = l.intensity.w;
  float att = punctual_attenuation(&l, ref);
  if (!(pmf > 0.0f) || !(att > 0.0f)) return false;
  out->position = xyz(l.position);
  out->radiance = xyz(l.intensity) * (att / pmf);
  return true;
}

#endif /* CLPT_LIGHT_PUNCTUAL_CL */
