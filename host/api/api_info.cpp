// host/api — scene introspection for `clpt info SCENE`: features (the kernel's -D options) and the
// device memory of each buffer.
#include <cctype>
#include <string>
#include <vector>

#include "api/internal.h"

namespace {

// Feature names derived from the kernel options, so every feature the packer knows is listed:
// "-DCLPT_HAS_NORMAL_MAPS" → "normal_maps".
std::vector<std::string> feature_names(const clpt::PackedScene& p) {
  std::vector<std::string> out;
  const std::string defs = clpt::feature_defines(p.features);
  const std::string prefix = "-DCLPT_HAS_";
  size_t pos = 0;
  while ((pos = defs.find(prefix, pos)) != std::string::npos) {
    pos += prefix.size();
    size_t end = defs.find(' ', pos);
    if (end == std::string::npos) end = defs.size();
    std::string name = defs.substr(pos, end - pos);
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out.push_back(name);
    pos = end;
  }
  return out;
}

template <typename T>
uint64_t bytes_of(const std::vector<T>& v) {
  return static_cast<uint64_t>(v.size()) * sizeof(T);
}

}  // namespace

extern "C" {

uint32_t clpt_scene_feature_count(clpt_scene scene) {
  if (!scene) return 0u;
  if (scene->feature_names.empty()) scene->feature_names = feature_names(scene->packed);
  return static_cast<uint32_t>(scene->feature_names.size());
}

// The pointer stays valid while the scene lives (the features of a scene never change).
const char* clpt_scene_feature(clpt_scene scene, uint32_t index) {
  if (!scene) return nullptr;
  if (scene->feature_names.empty()) scene->feature_names = feature_names(scene->packed);
  return index < scene->feature_names.size() ? scene->feature_names[index].c_str() : nullptr;
}

clpt_status clpt_scene_get_memory(clpt_scene scene, clpt_scene_memory* m) {
  if (!scene || !m) return CLPT_ERROR_INVALID_ARGUMENT;
  const clpt::PackedScene& p = scene->packed;
  *m = clpt_scene_memory{};
  m->bvh = bytes_of(p.nodes) + bytes_of(p.wide_nodes);  // a renderer uploads one of them
  m->geometry = bytes_of(p.triangles);
  m->shading = bytes_of(p.shading) + bytes_of(p.normals) + bytes_of(p.tangents) +
               bytes_of(p.texcoords[0]) + bytes_of(p.texcoords[1]) + bytes_of(p.colors) +
               bytes_of(p.materials) + bytes_of(p.emitters);
  m->textures = bytes_of(p.textures) + bytes_of(p.texture_levels) + bytes_of(p.texels);
  m->texture_count = static_cast<uint32_t>(p.textures.size());
  uint32_t images = 0;
  for (const clpt::SceneImage& im : scene->scene.images) images += im.width > 0 ? 1u : 0u;
  m->image_count = images;
  m->camera_count = static_cast<uint32_t>(scene->scene.cameras.size());
  return CLPT_OK;
}

}  // extern "C"
