// host/scene — internals of the glTF loader, shared by its .cpp files (not part of the contract in
// scene.h). tiny_gltf.h is only included here and in the loader's sources, so the rest of clpt never
// sees tinygltf's types.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <tiny_gltf.h>

#include "core/error.h"
#include "scene/scene.h"

namespace clpt::gltf_detail {

// What every reader needs to name the failing field: the model and the file's name.
struct Context {
  const tinygltf::Model& model;
  const std::string& file;      // Scene::name, the prefix of every message
  const std::string& base_dir;  // folder of external buffers and images ("" = none)
};

// Message "<file>: <what>: <problem>" thrown as clpt::Error.
[[noreturn]] void fail_at(const Context& ctx, clpt_status status, const std::string& what,
                          const std::string& problem);

// "mesh 3 'Helmet'" / "mesh 3" when unnamed; the same for nodes, materials, ….
std::string describe(const char* kind, int index, const std::string& name);

// "%20" and friends decoded, as in URIs (RFC 3986); anything malformed is kept as it is.
std::string percent_decode(const std::string& s);

// ---- Accessors (gltf_accessor.cpp) ----

// Component types an attribute accepts; KHR_mesh_quantization widens POSITION and NORMAL beyond
// float. One bit per (componentType, normalized) pair.
enum ComponentMask : uint32_t {
  kFloat = 1u << 0,
  kInt8Norm = 1u << 1,
  kInt8 = 1u << 2,
  kUint8Norm = 1u << 3,
  kUint8 = 1u << 4,
  kInt16Norm = 1u << 5,
  kInt16 = 1u << 6,
  kUint16Norm = 1u << 7,
  kUint16 = 1u << 8,
};
constexpr uint32_t kPositionComponents =
    kFloat | kInt8Norm | kInt8 | kUint8Norm | kUint8 | kInt16Norm | kInt16 | kUint16Norm | kUint16;
constexpr uint32_t kNormalComponents = kFloat | kInt8Norm | kInt16Norm;
constexpr uint32_t kTangentComponents = kFloat | kInt8Norm | kInt16Norm;
// TEXCOORD_n: float or normalized unsigned byte/short (core glTF); KHR_mesh_quantization adds the
// signed normalized and the plain integer types.
constexpr uint32_t kTexcoordComponents =
    kFloat | kUint8Norm | kUint16Norm | kInt8Norm | kInt8 | kUint8 | kInt16Norm | kInt16 | kUint16;
constexpr uint32_t kColorComponents = kFloat | kUint8Norm | kUint16Norm;

// Accessor types as a bit mask for read_floats: bit n = n components (SCALAR = 1, VEC2 … VEC4).
constexpr uint32_t kVec2 = 1u << 2, kVec3 = 1u << 3, kVec4 = 1u << 4;

// The largest accessor clpt reads (elements). Larger counts are rejected before anything is
// allocated, so a forged count cannot make the loader allocate terabytes.
constexpr size_t kMaxAccessorCount = size_t(1) << 31;

// Reads a VEC3 attribute accessor (with sparse substitution) as floats. `semantic` ("POSITION")
// picks the message; `allowed` the accepted component types. `what` names the accessor's use,
// e.g. "accessor 3 (POSITION of mesh 0 'Helmet' primitive 0)". Checks every byte it reads lies
// inside its buffer view and the view inside its buffer; the values are returned unchecked
// (the caller tests them for NaN/Inf, naming the element).
std::vector<glm::vec3> read_vec3(const Context& ctx, int accessor, const char* semantic,
                                 uint32_t allowed, const std::string& what);

// Reads a SCALAR/VECn attribute accessor as floats (normalized integers mapped per the spec), with
// sparse substitution: count × *components values. `allowed_types` is a kVec* mask.
std::vector<float> read_floats(const Context& ctx, int accessor, const char* semantic,
                               uint32_t allowed_types, uint32_t allowed, const std::string& what,
                               int* components);

// Reads a SCALAR index accessor of unsigned byte/short/int components.
std::vector<uint32_t> read_indices(const Context& ctx, int accessor, const std::string& what);

// Number of elements of an accessor (validates the index only).
size_t accessor_count(const Context& ctx, int accessor, const std::string& what);

// ---- Materials, cameras, lights (gltf_properties.cpp) ----

// All materials of the file in file order, validated (factor ranges, finite values).
// Texture references are validated against the file's textures; warnings go to `warnings`.
std::vector<SceneMaterial> convert_materials(const Context& ctx, std::vector<std::string>& warnings);

// The glTF default material (spec §3.9.2 defaults, single-sided), used by primitives without one.
SceneMaterial default_material();

// Camera `camera_index` seen through node `node` with world transform `world`.
SceneCamera convert_camera(const Context& ctx, int camera_index, int node, const glm::dmat4& world);

// The KHR_lights_punctual light a node references, or -1.
int node_light(const Context& ctx, int node);

// Sun from directional light `light` on node `node` with world transform `world`.
SceneSun convert_sun(const Context& ctx, int light, int node, const glm::dmat4& world);

// Point or spot light `light` on node `node` with world transform `world` (validated: colour,
// intensity, range, cone angles).
ScenePunctualLight convert_punctual_light(const Context& ctx, int light, int node, const glm::dmat4& world);

// ---- Textures and images (gltf_textures.cpp) ----

// Scene::textures from the file's textures and samplers (sources and samplers validated).
std::vector<SceneTexture> convert_textures(const Context& ctx);

// A material's textureInfo (index, texCoord, KHR_texture_transform); `field` names it in messages,
// e.g. "pbrMetallicRoughness.baseColorTexture". Warnings (unsupported texCoord) go to `warnings`.
SceneTextureRef convert_texture_ref(const Context& ctx, const std::string& material_what,
                                    const std::string& field, int index, int texcoord,
                                    const tinygltf::ExtensionMap& extensions,
                                    std::vector<std::string>& warnings);

// Decodes (in parallel) every image that a rendered texture slot of `scene.materials` uses into
// scene.images; the others stay undecoded (width 0). Errors name the image and its JSON path.
void decode_used_images(const Context& ctx, Scene& scene);

// The tinygltf image callback clpt installs: keeps the encoded bytes (decoded later, above).
bool keep_encoded_image(tinygltf::Image* image, const int index, std::string* err, std::string* warn,
                        int req_width, int req_height, const unsigned char* bytes, int size,
                        void* user);

// ---- Tangents (tangents.cpp) ----

// Per-vertex tangents (xyz unit, w = ±1) of an indexed triangle mesh from its UVs, MikkTSpace
// style: per-triangle dP/du and the image-up direction −dP/dv, angle-weighted per vertex,
// Gram-Schmidt against the vertex normal, handedness from the bitangent. Vertices shared by
// triangles of opposite handedness (mirrored UV seams) are split: the new vertices are appended
// (their source vertex in *split_from) and `triangles` is remapped. `normals` may be empty (face
// normals are used). Vertices without usable UV derivatives get any tangent perpendicular to the
// normal. Returns the tangents of all (old + new) vertices.
std::vector<glm::vec4> generate_tangents(const std::vector<glm::vec3>& positions,
                                         const std::vector<glm::vec3>& normals,
                                         const std::vector<glm::vec2>& uvs,
                                         std::vector<glm::uvec3>& triangles,
                                         std::vector<uint32_t>* split_from);

// ---- Geometry (gltf_geometry.cpp) ----

// Flattens the default scene of the model into `scene` (geometry, camera, sun, bounds).
void build_scene(const Context& ctx, Scene& scene);

}  // namespace clpt::gltf_detail
