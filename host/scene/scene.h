// host/scene — a glTF scene flattened to world-space triangles, materials, camera and sun.
// Loaded and validated here (tinygltf); the BVH is built over it (host/bvh) and it is packed into
// the shared device layout by pack.h.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace clpt {

struct SceneMaterial {
  std::string name;
  glm::vec4 base_color{1.0f};   // linear RGBA baseColorFactor
  glm::vec3 emission{0.0f};     // emissiveFactor × KHR_materials_emissive_strength
  float metallic = 1.0f;        // glTF defaults: metallic 1, roughness 1
  float roughness = 1.0f;
  bool double_sided = false;
};

enum class Projection { Perspective, Orthographic };

struct SceneCamera {
  glm::vec3 position{0.0f};
  glm::vec3 forward{0.0f, 0.0f, -1.0f};  // unit; glTF cameras look down their local −Z
  glm::vec3 up{0.0f, 1.0f, 0.0f};        // unit, orthogonal to forward
  Projection projection = Projection::Perspective;
  float yfov = 0.8f;         // radians (perspective)
  float ymag = 1.0f;         // half height of the view volume (orthographic)
  float aspect_ratio = 0.0f; // from the file; 0 = unspecified. The renderer uses the film's aspect.
};

struct SceneSun {
  glm::vec3 direction{0.0f, 1.0f, 0.0f};  // unit vector TOWARDS the sun (opposite to light travel)
  glm::vec3 irradiance{0.0f};             // colour × intensity (lux), on a surface facing the sun
};

struct Scene {
  std::string name;                       // file name (for messages)
  // Vertices, world space. Triangles index them. normals is empty or has one entry per position.
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;         // unit; flat normals generated for meshes without NORMAL
  std::vector<glm::uvec3> triangles;      // vertex indices
  std::vector<uint32_t> triangle_materials;  // one per triangle, index into materials
  std::vector<SceneMaterial> materials;   // never empty when there are triangles (default material)
  bool has_camera = false;                // camera came from the file
  SceneCamera camera;                     // else a default camera framing the bounds
  bool has_sun = false;
  SceneSun sun;
  uint64_t degenerate_triangles = 0;      // zero-area triangles dropped while loading
  std::vector<std::string> warnings;      // things skipped (non-surface primitives, …)
  glm::vec3 bounds_min{0.0f}, bounds_max{0.0f};  // of all positions
};

// Loads .gltf / .glb from a file. Throws clpt::Error naming the file and the field on bad input:
// CLPT_ERROR_IO (missing/unreadable), CLPT_ERROR_PARSE (malformed, truncated),
// CLPT_ERROR_UNSUPPORTED (extensionsRequired clpt lacks), CLPT_ERROR_INVALID_SCENE (NaN/Inf data,
// out-of-range indices, absurd sizes).
Scene load_gltf_file(const std::string& path);

// Same from memory (glTF JSON or GLB, told apart by the "glTF" magic). base_dir may be empty.
Scene load_gltf_memory(const void* data, size_t size, const std::string& base_dir,
                       const std::string& name);

// The built-in default scene: the Cornell box (host/data/cornell_box.gltf, embedded).
Scene load_default_scene();

// A camera looking at the centre of the bounds from +Z (slightly above), far enough that the
// bounding sphere fills the vertical field of view.
SceneCamera default_camera(const glm::vec3& bounds_min, const glm::vec3& bounds_max);

}  // namespace clpt
