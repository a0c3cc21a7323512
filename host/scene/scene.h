// host/scene — a glTF scene flattened to world-space triangles, materials, camera and sun.
// Loaded and validated here (tinygltf); the BVH is built over it (host/bvh) and it is packed into
// the shared device layout by pack.h.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace clpt {

// A decoded image: RGBA texels as the file stores them (8 or 16 bits per channel, not yet sRGB- or
// otherwise decoded), top row first. Grey and grey+alpha images are expanded to RGBA.
struct SceneImage {
  std::string name;             // "images[2] 'albedo.png'" (for messages)
  uint32_t width = 0, height = 0;
  uint32_t bits = 8;            // 8 or 16
  std::vector<uint8_t> texels8;    // width × height × 4 when bits == 8
  std::vector<uint16_t> texels16;  // width × height × 4 when bits == 16
};

enum class Wrap { Repeat, ClampToEdge, MirroredRepeat };
enum class Filter { Nearest, Linear };
enum class MipFilter { None, Nearest, Linear };  // minFilter without / with a mipmap mode

// A glTF texture: an image and a sampler. Defaults are what clpt does when the file gives no
// sampler or no filter: REPEAT, bilinear magnification, trilinear minification.
struct SceneTexture {
  uint32_t image = 0;           // index into Scene::images
  Wrap wrap_s = Wrap::Repeat, wrap_t = Wrap::Repeat;
  Filter mag_filter = Filter::Linear;
  Filter min_filter = Filter::Linear;     // within a mip level
  MipFilter mip_filter = MipFilter::Linear;
};

// A material's reference to a texture (glTF textureInfo) with KHR_texture_transform.
struct SceneTextureRef {
  int32_t texture = -1;         // index into Scene::textures, -1 = none
  uint32_t texcoord = 0;        // UV set (after the extension's texCoord override)
  glm::vec2 offset{0.0f};       // KHR_texture_transform
  float rotation = 0.0f;        // radians
  glm::vec2 scale{1.0f};
  bool valid() const { return texture >= 0; }
  // Rows of the 2×3 matrix T·R·S the extension defines: uv' = M · (u, v, 1).
  glm::vec3 row0() const;
  glm::vec3 row1() const;
};

enum class AlphaMode { Opaque, Mask, Blend };

struct SceneMaterial {
  std::string name;
  glm::vec4 base_color{1.0f};   // linear RGBA baseColorFactor
  glm::vec3 emission{0.0f};     // emissiveFactor × KHR_materials_emissive_strength
  float metallic = 1.0f;        // glTF defaults: metallic 1, roughness 1
  float roughness = 1.0f;
  bool double_sided = false;
  AlphaMode alpha_mode = AlphaMode::Opaque;
  float alpha_cutoff = 0.5f;    // MASK only
  SceneTextureRef base_color_texture;         // sRGB; alpha in A
  SceneTextureRef metallic_roughness_texture; // linear; B = metallic, G = roughness
  SceneTextureRef normal_texture;             // linear, tangent space
  float normal_scale = 1.0f;
  SceneTextureRef emissive_texture;           // sRGB
  // The dielectric layer (KHR_materials_ior, KHR_materials_specular; kernels/bsdf_gltf.cl).
  float ior = 1.5f;                           // 0 (specular-glossiness mode: F0 = 1) or >= 1
  float specular = 1.0f;                      // specularFactor, [0, 1]
  glm::vec3 specular_color{1.0f};             // specularColorFactor, linear, >= 0 (may exceed 1)
  SceneTextureRef specular_texture;           // linear; A = specular
  SceneTextureRef specular_color_texture;     // sRGB; RGB = specular colour
  // Parsed and validated but not applied (path tracing computes occlusion itself) and not
  // decoded unless another slot uses the same image.
  SceneTextureRef occlusion_texture;
  float occlusion_strength = 1.0f;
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
  // Thin lens (perspective only; not in glTF, set by the user): lens radius and the distance of the
  // plane in focus along `forward`, scene units. lens_radius 0 = pinhole.
  float lens_radius = 0.0f;
  float focus_distance = 0.0f;
  std::string name;          // the glTF camera's name, else its node's ("" if neither has one)
};

struct SceneSun {
  glm::vec3 direction{0.0f, 1.0f, 0.0f};  // unit vector TOWARDS the sun (opposite to light travel)
  glm::vec3 irradiance{0.0f};             // colour × intensity (lux), on a surface facing the sun
};

// A KHR_lights_punctual point or spot light in world space. Intensity is the file's candela used
// as-is as radiant intensity (W/sr, the film's radiance units × sr), as the sun's lux are used as
// irradiance; `range` is the spec's smooth cutoff distance (0 = none).
struct ScenePunctualLight {
  bool spot = false;
  glm::vec3 position{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  // unit; the spot's axis, the direction light travels
  glm::vec3 intensity{0.0f};              // colour × intensity (W/sr)
  float range = 0.0f;
  float inner_cone = 0.0f, outer_cone = 0.7853981634f;  // radians (spot; glTF defaults 0, π/4)
};

struct Scene {
  std::string name;                       // file name (for messages)
  // Vertices, world space. Triangles index them. normals is empty or has one entry per position.
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;         // unit; flat normals generated for meshes without NORMAL
  // Further per-vertex attributes: each empty, or one entry per position. Loaded only when used:
  // texcoords[k] when some material of the scene samples a texture with UV set k, tangents when
  // some material has a normal map, colors when some primitive has COLOR_0. Vertices of primitives
  // that lack one get (0, 0) / an arbitrary unit tangent / white.
  std::vector<glm::vec2> texcoords[2];    // TEXCOORD_0, TEXCOORD_1
  std::vector<glm::vec4> tangents;        // world space: xyz unit, w = ±1 bitangent sign
  std::vector<glm::vec4> colors;          // COLOR_0, linear RGBA in [0, 1]
  std::vector<glm::uvec3> triangles;      // vertex indices
  std::vector<uint32_t> triangle_materials;  // one per triangle, index into materials
  std::vector<SceneMaterial> materials;   // never empty when there are triangles (default material)
  std::vector<SceneTexture> textures;     // all textures of the file (file order)
  std::vector<SceneImage> images;         // file order; only images a rendered slot uses are decoded
                                          // (the others have width 0)
  uint64_t generated_tangents = 0;        // vertices whose tangent was generated from UVs
  bool has_camera = false;                // camera came from the file
  SceneCamera camera;                     // else a default camera framing the bounds
  std::vector<SceneCamera> cameras;       // every camera node, pre-order; cameras[0] == camera
  bool has_sun = false;
  SceneSun sun;
  std::vector<ScenePunctualLight> lights; // point and spot lights (KHR_lights_punctual)
  uint64_t degenerate_triangles = 0;      // zero-area triangles dropped while loading
  std::vector<std::string> warnings;      // things skipped (non-surface primitives, …)
  glm::vec3 bounds_min{0.0f}, bounds_max{0.0f};  // of all positions
};

// How a scene file may reach outside itself.
struct LoadOptions {
  // External buffers and images must lie inside the scene file's folder (after resolving "." and
  // ".."; the folder of a scene loaded from memory is base_dir, or the working directory when it is
  // empty). A URI that leaves it (`../../etc/passwd`, an absolute path) fails the load unless this is
  // set. Only regular files are ever read (never devices or FIFOs).
  bool allow_outside_uris = false;
};

// Loads .gltf / .glb from a file. Throws clpt::Error naming the file and the field on bad input:
// CLPT_ERROR_IO (missing/unreadable), CLPT_ERROR_PARSE (malformed, truncated),
// CLPT_ERROR_UNSUPPORTED (extensionsRequired clpt lacks), CLPT_ERROR_INVALID_SCENE (NaN/Inf data,
// out-of-range indices, absurd sizes).
Scene load_gltf_file(const std::string& path, const LoadOptions& options = LoadOptions{});

// Same from memory (glTF JSON or GLB, told apart by the "glTF" magic). base_dir may be empty.
Scene load_gltf_memory(const void* data, size_t size, const std::string& base_dir,
                       const std::string& name, const LoadOptions& options = LoadOptions{});

// The built-in default scene: the Cornell box (host/data/cornell_box.gltf, embedded).
Scene load_default_scene();

// A camera looking at the centre of the bounds from +Z (slightly above), far enough that the
// bounding sphere fills the vertical field of view.
SceneCamera default_camera(const glm::vec3& bounds_min, const glm::vec3& bounds_max);

}  // namespace clpt
