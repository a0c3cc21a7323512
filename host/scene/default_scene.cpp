// host/scene — the built-in Cornell box and the camera used when a file has none.
#include <cmath>
#include <cstring>

#include "core/embedded.h"
#include "core/error.h"
#include "scene/scene.h"

namespace clpt {

Scene load_default_scene() {
  for (size_t i = 0; i < kEmbeddedData_count; ++i) {
    const EmbeddedFile& f = kEmbeddedData[i];
    if (std::strcmp(f.name, "cornell_box.gltf") == 0)
      return load_gltf_memory(f.data, f.size, "", "default scene (Cornell box)");
  }
  fail(CLPT_ERROR_INTERNAL, "the embedded default scene cornell_box.gltf is missing from the build");
}

SceneCamera default_camera(const glm::vec3& bounds_min, const glm::vec3& bounds_max) {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kYfov = 40.0 * kPi / 180.0;
  constexpr double kPitch = 10.0 * kPi / 180.0;  // slightly above: floors and tops stay visible

  const glm::dvec3 lo(bounds_min), hi(bounds_max);
  const glm::dvec3 centre = 0.5 * (lo + hi);
  // The same framing as the reference cameras of the shared test scenes (scenes/INDEX.md): the
  // bounding sphere of radius half-diagonal × 1.05 touches the edges of the vertical field of view.
  double radius = 0.5 * glm::length(hi - lo) * 1.05;
  if (!(radius > 0.0) || !std::isfinite(radius)) radius = 1.0;  // empty or single-point scene
  const double distance = radius / std::sin(0.5 * kYfov);

  const glm::dvec3 towards_camera(0.0, std::sin(kPitch), std::cos(kPitch));  // +Z, pitched up
  const glm::dvec3 forward = -towards_camera;
  const glm::dvec3 right = glm::normalize(glm::cross(forward, glm::dvec3(0.0, 1.0, 0.0)));

  SceneCamera cam;
  cam.position = glm::vec3(centre + distance * towards_camera);
  cam.forward = glm::vec3(forward);
  cam.up = glm::vec3(glm::cross(right, forward));
  cam.projection = Projection::Perspective;
  cam.yfov = float(kYfov);
  cam.aspect_ratio = 0.0f;
  return cam;
}

}  // namespace clpt
