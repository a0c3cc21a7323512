/* kernels/camera.cl — primary rays: a pinhole (or orthographic) camera with a box pixel filter
 * (uniform sub-pixel jitter). Row 0 is the top of the image. */
#ifndef CLPT_CAMERA_CL
#define CLPT_CAMERA_CL

#include "common.h"
#include "intersect.cl"

Ray camera_ray(__constant const Camera* cam, uint px, uint py, uint width, uint height, float jx,
               float jy) {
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
  }
  ray.tmin = 0.0f;
  ray.tmax = INFINITY;
  return ray;
}

#endif /* CLPT_CAMERA_CL */
