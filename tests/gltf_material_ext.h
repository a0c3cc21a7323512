// Material extensions for documents of tests/gltf_builder.h, which writes every material's
// "extensions" object with KHR_materials_emissive_strength only: members are added to that object
// after the builder has written the document (KHR_materials_ior, KHR_materials_specular, …).
#pragma once
#include <cstddef>
#include <string>

namespace clpt_test {

// `js` with `members` (e.g. "\"KHR_materials_ior\":{\"ior\":1.33}") added to the extensions object
// of material `index`.
inline std::string with_material_extensions(std::string js, size_t index, const std::string& members) {
  const std::string key = "\"extensions\":{\"KHR_materials_emissive_strength\"";
  size_t at = std::string::npos;
  for (size_t i = 0; i <= index; ++i) {
    at = js.find(key, at == std::string::npos ? 0 : at + 1);
    if (at == std::string::npos) return js;  // no such material: the test's own mistake shows
  }
  js.insert(at + std::string("\"extensions\":{").size(), members + ",");
  return js;
}

}  // namespace clpt_test
