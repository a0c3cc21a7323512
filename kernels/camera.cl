/* kernels/camera.cl — primary rays: a pinhole, thin-lens or orthographic camera with a box pixel
 * filter (uniform sub-pixel jitter). Row 0 is the top of the image.
 *
 * Thin lens (position.w = lens radius > 0, forward.w = focus distance f): the pinhole ray through
 * the pixel meets the plane in focus (distance f along forward) at p_f; the ray starts at a point of
 * the lens disc (uniform in area, concentric mapping of u_lens) and aims at p_f, so that plane is
 * sharp and everything else is blurred by the circle of confusion. */
#ifndef CLPT_CAMERA_CL
#define CLPT_CAMERA_CL

#include "common.h"
#include "intersect.cl"

/* Shirley–Chiu concentric map of [0,1)² onto the unit disc (uniform in area). */
float2 concentric_disc(float2 u) {
  const float a = 2.0f * u.x - 1.0f, b = 2.0f * u.y - 1.0f;
  if (a == 0.0f && b == 0.0f) return (float2)(0.0f);
  float r, phi;
  if (fabs(a) > fabs(b)) {
    r = a;
    phi = (CLPT_PI / 4.0f) * (b / a);
  } else {
    r = b;
    phi = (CLPT_PI / 2.0f) - (CLPT_PI / 4.0f) * (a / b);
  }
  return (float2)(r * cos(phi), r * sin(phi));
}

bool camera_has_lens(__constant const Camera* cam) {
  return cam->projection == CLPT_CAMERA_PERSPECTIVE && cam->position.w > 0.0f;
}

Ray camera_ray(__constant const Camera* cam, uint px, uint py, uint width, uint height, float jx,
               float jy, float2 u_lens) {
  float sx = (2.0f * ((float)px + jx) / (float)width - 1.0f) * cam->aspect * cam->tan_half_fov_y;
  float sy = (1.0f - 2.0f * ((float)py + jy) / (float)height) * cam->tan_half_fov_y;
  float3 right = xyz(cam->right);
  float3 up = xyz(cam->up);
  float3 forward = xyz(cam->forward);
  Ray ray;
  if (cam->projection == CLPT_CAMERA_ORTHOGRAPHIC) {
    ray.origin = xyz(cam->position) + sx * right + sy * up;
    ray.direction = forward;
  } else {
    ray.origin = xyz(cam->position);
    ray.direction = normalize(forward + sx * right + sy * up);
    if (camera_has_lens(cam)) {
      const float3 focus = ray.origin + ray.direction * (cam->forward.w / dot(ray.direction, forward));
      const float2 d = cam->position.w * concentric_disc(u_lens);
      ray.origin += d.x * right + d.y * up;
      ray.direction = normalize(focus - ray.origin);
    }
  }
  ray.tmin = 0.0f;
  ray.tmax = INFINITY;
  return ray;
}

#endif /* CLPT_CAMERA_CL */
