// host/viewer — the sun as a user edits it (yaw, pitch, intensity, colour temperature) and as the
// C API takes it (a direction towards the sun and an RGB irradiance).
#pragma once
#include "clpt/clpt.h"

namespace clpt_view {

struct SunEdit {
  float yaw_deg = 0.0f;          // azimuth about +Y, 0 = the sun towards +Z, 90 = towards +X
  float pitch_deg = 45.0f;       // elevation above the horizon (the XZ plane)
  float intensity = 1.0f;        // luminance of the irradiance (lux-like units)
  bool use_temperature = false;  // colour from temperature_k, else the scene's own colour
  float temperature_k = 5800.0f;
  float colour[3] = {1, 1, 1};   // the scene's colour, normalised to luminance 1
};

SunEdit sun_edit_from(const clpt_sun& sun);
clpt_sun sun_from_edit(const SunEdit& edit);

// Linear sRGB colour of a black body at `kelvin` (1000 … 40000 K), normalised to luminance 1:
// the Planckian locus by Kim et al.'s cubic fits in CIE 1931 xy, then XYZ → linear sRGB.
void blackbody_rgb(float kelvin, float rgb[3]);

}  // namespace clpt_view
