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
  const std::string& file;  // Scene::name, the prefix of every message
};

// Message "<file>: <what>: <problem>" thrown as clpt::Error.
[[noreturn]] void fail_at(const Context& ctx, clpt_status status, const std::string& what,
                          const std::string& problem);

// "mesh 3 'Helmet'" / "mesh 3" when unnamed; the same for nodes, materials, ….
std::string describe(const char* kind, int index, const std::string& name);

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

// Reads a SCALAR index accessor of unsigned byte/short/int components.
std::vector<uint32_t> read_indices(const Context& ctx, int accessor, const std::string& what);

// Number of elements of an accessor (validates the index only).
size_t accessor_count(const Context& ctx, int accessor, const std::string& what);

// ---- Materials, cameras, lights (gltf_properties.cpp) ----

// All materials of the file in file order, validated (factor ranges, finite values).
std::vector<SceneMaterial> convert_materials(const Context& ctx);

// The glTF default material (spec §3.9.2 defaults, single-sided), used by primitives without one.
SceneMaterial default_material();

// Camera `camera_index` seen through node `node` with world transform `world`.
SceneCamera convert_camera(const Context& ctx, int camera_index, int node, const glm::dmat4& world);

// The KHR_lights_punctual light a node references, or -1.
int node_light(const Context& ctx, int node);

// Sun from directional light `light` on node `node` with world transform `world`.
SceneSun convert_sun(const Context& ctx, int light, int node, const glm::dmat4& world);

// ---- Geometry (gltf_geometry.cpp) ----

// Flattens the default scene of the model into `scene` (geometry, camera, sun, bounds).
void build_scene(const Context& ctx, Scene& scene);

}  // namespace clpt::gltf_detail
