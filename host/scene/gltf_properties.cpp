// host/scene — glTF materials, cameras and KHR_lights_punctual lights → Scene types. Values outside
// the ranges the spec allows are errors, not clamped: a roughness of 7 or a NaN colour means the
// exporter is broken, and a silently "fixed" value would render something nobody asked for.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "scene/gltf_detail.h"

namespace clpt::gltf_detail {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

void check_unit(const Context& ctx, const std::string& what, const std::string& field, double v) {
  if (!(v >= 0.0 && v <= 1.0))  // false for NaN too
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, field + " " + number(v) + " is outside [0, 1]");
}

void check_non_negative(const Context& ctx, const std::string& what, const std::string& field,
                        double v) {
  if (!(v >= 0.0 && std::isfinite(v)))
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            field + " " + number(v) + " is not a finite number >= 0");
}

// A unit vector from a transformed direction, or an error naming the node when the transform
// collapses or overflows it.
glm::dvec3 unit_direction(const Context& ctx, const glm::dvec3& v, int node, const char* purpose) {
  const double len = glm::length(v);
  if (!(len > 0.0) || !std::isfinite(len))
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE,
            describe("node", node, ctx.model.nodes[size_t(node)].name),
            std::string("world transform is degenerate for its ") + purpose);
  return v / len;
}

// A number member of a material extension, or `fallback` when absent; `field` names it.
double ext_number(const Context& ctx, const std::string& what, const tinygltf::Value& ext, const char* key,
                  const std::string& field, double fallback) {
  if (!ext.Has(key)) return fallback;
  const tinygltf::Value& v = ext.Get(key);
  if (!v.IsNumber()) fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, field + " is not a number");
  return v.GetNumberAsDouble();
}

// A textureInfo inside a material extension (tinygltf leaves extension members as JSON values):
// index, texCoord and the textureInfo's own extensions (KHR_texture_transform), checked as the
// core textures are by convert_texture_ref. `field` names it, e.g.
// "extensions.KHR_materials_specular.specularTexture".
SceneTextureRef ext_texture_ref(const Context& ctx, const std::string& what, const tinygltf::Value& ext,
                                const char* key, const std::string& field, std::vector<std::string>& warnings) {
  if (!ext.Has(key)) return SceneTextureRef{};
  const tinygltf::Value& info = ext.Get(key);
  if (!info.IsObject() || !info.Has("index"))
    fail_at(ctx, CLPT_ERROR_PARSE, what, field + " is not a textureInfo object with an index");
  // Range-checked as doubles first: casting an out-of-range double to int is undefined.
  auto whole = [&](const char* member) {
    const tinygltf::Value& v = info.Get(member);
    const double d = v.IsNumber() ? v.GetNumberAsDouble() : std::nan("");
    if (!(d >= 0.0 && d < 1e9 && d == std::floor(d)))
      fail_at(ctx, CLPT_ERROR_PARSE, what, field + "." + member + " is not an index >= 0");
    return int(d);
  };
  const int index = whole("index");
  const int texcoord = info.Has("texCoord") ? whole("texCoord") : 0;
  tinygltf::ExtensionMap extensions;
  if (info.Has("extensions") && info.Get("extensions").IsObject()) {
    const tinygltf::Value& e = info.Get("extensions");
    for (const std::string& k : e.Keys()) extensions[k] = e.Get(k);
  }
  return convert_texture_ref(ctx, what, field, index, texcoord, extensions, warnings);
}

// KHR_materials_ior and KHR_materials_specular: the dielectric layer's Fresnel (the kernel's
// formula is in kernels/bsdf_gltf.cl, the packing of F0 in host/scene/pack.cpp).
void convert_dielectric(const Context& ctx, const std::string& what, const tinygltf::Material& src,
                        SceneMaterial& m, std::vector<std::string>& warnings) {
  const auto ior_ext = src.extensions.find("KHR_materials_ior");
  if (ior_ext != src.extensions.end()) {
    const std::string field = "extensions.KHR_materials_ior.ior";
    const double ior = ext_number(ctx, what, ior_ext->second, "ior", field, 1.5);
    // The schema: 0 (the specular-glossiness compatibility mode, an infinite IOR) or >= 1.
    if (!((ior == 0.0 || ior >= 1.0) && std::isfinite(ior)))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              field + " " + number(ior) + " is neither 0 nor a finite number >= 1");
    m.ior = float(ior);
  }
  const auto spec_ext = src.extensions.find("KHR_materials_specular");
  if (spec_ext == src.extensions.end()) return;
  const tinygltf::Value& e = spec_ext->second;
  const std::string prefix = "extensions.KHR_materials_specular.";
  const double specular = ext_number(ctx, what, e, "specularFactor", prefix + "specularFactor", 1.0);
  check_unit(ctx, what, prefix + "specularFactor", specular);
  m.specular = float(specular);
  if (e.Has("specularColorFactor")) {
    const tinygltf::Value& c = e.Get("specularColorFactor");
    if (!c.IsArray() || c.ArrayLen() != 3)
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, prefix + "specularColorFactor must have 3 components");
    for (int k = 0; k < 3; ++k) {
      const std::string field = prefix + "specularColorFactor[" + std::to_string(k) + "]";
      const tinygltf::Value& v = c.Get(k);
      if (!v.IsNumber()) fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, field + " is not a number");
      // No upper bound (the schema's): F0 may exceed the IOR's; the kernel clamps F0 to 1.
      check_non_negative(ctx, what, field, v.GetNumberAsDouble());
      if (!(v.GetNumberAsDouble() < 1e30))
        fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, field + " " + number(v.GetNumberAsDouble()) + " is too large");
      m.specular_color[k] = float(v.GetNumberAsDouble());
    }
  }
  m.specular_texture = ext_texture_ref(ctx, what, e, "specularTexture", prefix + "specularTexture", warnings);
  m.specular_color_texture =
      ext_texture_ref(ctx, what, e, "specularColorTexture", prefix + "specularColorTexture", warnings);
}

}  // namespace

SceneMaterial default_material() {
  SceneMaterial m;
  m.name = "default";
  return m;  // SceneMaterial's initialisers are the glTF defaults
}

std::vector<SceneMaterial> convert_materials(const Context& ctx, std::vector<std::string>& warnings) {
  std::vector<SceneMaterial> out;
  out.reserve(ctx.model.materials.size());
  for (size_t i = 0; i < ctx.model.materials.size(); ++i) {
    const tinygltf::Material& src = ctx.model.materials[i];
    const std::string what = describe("material", int(i), src.name);
    SceneMaterial m;
    m.name = src.name.empty() ? "material " + std::to_string(i) : src.name;

    const auto& pbr = src.pbrMetallicRoughness;
    if (!pbr.baseColorFactor.empty()) {
      if (pbr.baseColorFactor.size() != 4)
        fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "baseColorFactor must have 4 components");
      for (int c = 0; c < 4; ++c) {
        check_unit(ctx, what, "baseColorFactor[" + std::to_string(c) + "]",
                   pbr.baseColorFactor[size_t(c)]);
        m.base_color[c] = float(pbr.baseColorFactor[size_t(c)]);
      }
    }
    check_unit(ctx, what, "metallicFactor", pbr.metallicFactor);
    check_unit(ctx, what, "roughnessFactor", pbr.roughnessFactor);
    m.metallic = float(pbr.metallicFactor);
    m.roughness = float(pbr.roughnessFactor);

    glm::dvec3 emissive(0.0);
    if (!src.emissiveFactor.empty()) {
      if (src.emissiveFactor.size() != 3)
        fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "emissiveFactor must have 3 components");
      for (int c = 0; c < 3; ++c) {
        check_unit(ctx, what, "emissiveFactor[" + std::to_string(c) + "]",
                   src.emissiveFactor[size_t(c)]);
        emissive[c] = src.emissiveFactor[size_t(c)];
      }
    }
    double strength = 1.0;
    const auto ext = src.extensions.find("KHR_materials_emissive_strength");
    if (ext != src.extensions.end() && ext->second.Has("emissiveStrength")) {
      const tinygltf::Value& v = ext->second.Get("emissiveStrength");
      if (!v.IsNumber())
        fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
                "KHR_materials_emissive_strength.emissiveStrength is not a number");
      strength = v.GetNumberAsDouble();
      check_non_negative(ctx, what, "KHR_materials_emissive_strength.emissiveStrength", strength);
    }
    m.emission = glm::vec3(emissive * strength);
    m.double_sided = src.doubleSided;

    if (src.alphaMode.empty() || src.alphaMode == "OPAQUE") {
      m.alpha_mode = AlphaMode::Opaque;
    } else if (src.alphaMode == "MASK") {
      m.alpha_mode = AlphaMode::Mask;
    } else if (src.alphaMode == "BLEND") {
      m.alpha_mode = AlphaMode::Blend;
    } else {
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "alphaMode '" + src.alphaMode + "' is not OPAQUE, MASK or BLEND");
    }
    check_non_negative(ctx, what, "alphaCutoff", src.alphaCutoff);
    m.alpha_cutoff = float(src.alphaCutoff);

    // Texture references (KHR_texture_transform included).
    auto ref = [&](const char* field, int index, int texcoord, const tinygltf::ExtensionMap& exts) {
      return convert_texture_ref(ctx, what, field, index, texcoord, exts, warnings);
    };
    m.base_color_texture = ref("pbrMetallicRoughness.baseColorTexture", pbr.baseColorTexture.index,
                               pbr.baseColorTexture.texCoord, pbr.baseColorTexture.extensions);
    m.metallic_roughness_texture =
        ref("pbrMetallicRoughness.metallicRoughnessTexture", pbr.metallicRoughnessTexture.index,
            pbr.metallicRoughnessTexture.texCoord, pbr.metallicRoughnessTexture.extensions);
    m.normal_texture = ref("normalTexture", src.normalTexture.index, src.normalTexture.texCoord,
                           src.normalTexture.extensions);
    if (!std::isfinite(src.normalTexture.scale))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "normalTexture.scale is not finite");
    m.normal_scale = float(src.normalTexture.scale);
    m.emissive_texture = ref("emissiveTexture", src.emissiveTexture.index,
                             src.emissiveTexture.texCoord, src.emissiveTexture.extensions);
    m.occlusion_texture = ref("occlusionTexture", src.occlusionTexture.index,
                              src.occlusionTexture.texCoord, src.occlusionTexture.extensions);
    check_unit(ctx, what, "occlusionTexture.strength", src.occlusionTexture.strength);
    m.occlusion_strength = float(src.occlusionTexture.strength);
    convert_dielectric(ctx, what, src, m, warnings);
    out.push_back(std::move(m));
  }
  return out;
}

SceneCamera convert_camera(const Context& ctx, int camera_index, int node,
                           const glm::dmat4& world) {
  const std::string node_what = describe("node", node, ctx.model.nodes[size_t(node)].name);
  if (camera_index < 0 || size_t(camera_index) >= ctx.model.cameras.size())
    fail_at(ctx, CLPT_ERROR_PARSE, node_what,
            "references camera " + std::to_string(camera_index) + ", which does not exist");
  const tinygltf::Camera& src = ctx.model.cameras[size_t(camera_index)];
  const std::string what = describe("camera", camera_index, src.name);

  SceneCamera cam;
  cam.name = !src.name.empty() ? src.name : ctx.model.nodes[size_t(node)].name;
  // glTF cameras look down local −Z with +Y up. Normalising and re-orthogonalising removes scale
  // (and the shear a non-uniformly scaled parent may add).
  const glm::dvec3 position(world * glm::dvec4(0.0, 0.0, 0.0, 1.0));
  const glm::dvec3 forward =
      unit_direction(ctx, glm::dvec3(world * glm::dvec4(0.0, 0.0, -1.0, 0.0)), node, "camera");
  const glm::dvec3 up_raw(world * glm::dvec4(0.0, 1.0, 0.0, 0.0));
  const glm::dvec3 up =
      unit_direction(ctx, up_raw - glm::dot(up_raw, forward) * forward, node, "camera");
  if (!std::isfinite(position.x) || !std::isfinite(position.y) || !std::isfinite(position.z))
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, node_what, "camera position is not finite");
  cam.position = glm::vec3(position);
  cam.forward = glm::vec3(forward);
  cam.up = glm::vec3(up);

  if (src.type == "perspective") {
    const double yfov = src.perspective.yfov;
    if (!(yfov > 0.0 && yfov < kPi))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "perspective.yfov " + number(yfov) + " is outside (0, pi)");
    const double aspect = src.perspective.aspectRatio;
    if (!(aspect >= 0.0 && std::isfinite(aspect)))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "perspective.aspectRatio " + number(aspect) + " is not a finite number > 0");
    cam.projection = Projection::Perspective;
    cam.yfov = float(yfov);
    cam.aspect_ratio = float(aspect);
  } else if (src.type == "orthographic") {
    // The spec forbids 0 and discourages negative magnifications; a negative one would only
    // mirror the image, so its magnitude is used.
    const double ymag = std::fabs(src.orthographic.ymag);
    if (!(ymag > 0.0 && std::isfinite(ymag)))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "orthographic.ymag " + number(src.orthographic.ymag) + " must be finite and non-zero");
    const double xmag = std::fabs(src.orthographic.xmag);
    cam.projection = Projection::Orthographic;
    cam.ymag = float(ymag);
    cam.aspect_ratio = (xmag > 0.0 && std::isfinite(xmag)) ? float(xmag / ymag) : 0.0f;
  } else {
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "unknown camera type '" + src.type + "'");
  }
  return cam;
}

int node_light(const Context& ctx, int node) {
  const tinygltf::Node& n = ctx.model.nodes[size_t(node)];
  const auto ext = n.extensions.find("KHR_lights_punctual");
  if (ext == n.extensions.end() || !ext->second.Has("light")) return -1;
  const tinygltf::Value& v = ext->second.Get("light");
  // Range-checked as a double first: casting an out-of-range double to int is undefined.
  const double index = v.IsNumber() ? v.GetNumberAsDouble() : -1.0;
  const bool valid = index >= 0.0 && index < double(ctx.model.lights.size()) &&
                     index == std::floor(index);
  const int light = valid ? int(index) : -1;
  if (!valid)
    fail_at(ctx, CLPT_ERROR_PARSE, describe("node", node, n.name),
            "KHR_lights_punctual.light does not name an existing light");
  return light;
}

namespace {

// colour × intensity of a light, validated (3 finite components >= 0, intensity finite >= 0).
glm::dvec3 light_color_intensity(const Context& ctx, const tinygltf::Light& src, const std::string& what) {
  glm::dvec3 color(1.0);
  if (!src.color.empty()) {
    if (src.color.size() != 3)
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "color must have 3 components");
    for (int c = 0; c < 3; ++c) {
      check_non_negative(ctx, what, "color[" + std::to_string(c) + "]", src.color[size_t(c)]);
      color[c] = src.color[size_t(c)];
    }
  }
  check_non_negative(ctx, what, "intensity", src.intensity);
  return color * src.intensity;
}

}  // namespace

ScenePunctualLight convert_punctual_light(const Context& ctx, int light, int node, const glm::dmat4& world) {
  const tinygltf::Light& src = ctx.model.lights[size_t(light)];
  const std::string what = describe("light", light, src.name);
  ScenePunctualLight out;
  out.intensity = glm::vec3(light_color_intensity(ctx, src, what));
  // The spec: range > 0 when given; undefined (tinygltf: 0) = infinite.
  if (!(src.range >= 0.0 && std::isfinite(src.range)))
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "range " + number(src.range) + " is not a finite number > 0");
  // A positive range below the smallest normal float must stay positive (0 means "no range"):
  // FLT_MIN lights nothing, as the tiny range does.
  out.range = src.range > 0.0 ? std::max(float(src.range), std::numeric_limits<float>::min()) : 0.0f;
  const glm::dvec3 position(world * glm::dvec4(0.0, 0.0, 0.0, 1.0));
  if (!std::isfinite(position.x) || !std::isfinite(position.y) || !std::isfinite(position.z))
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, describe("node", node, ctx.model.nodes[size_t(node)].name),
            "light position is not finite");
  out.position = glm::vec3(position);
  if (src.type == "spot") {
    out.spot = true;
    // The light travels along the node's local −Z.
    out.direction = glm::vec3(
        unit_direction(ctx, glm::dvec3(world * glm::dvec4(0.0, 0.0, -1.0, 0.0)), node, "light"));
    const double inner = src.spot.innerConeAngle, outer = src.spot.outerConeAngle;
    // Spec: 0 <= inner < outer <= π/2.
    if (!(outer > 0.0 && outer <= 0.5 * kPi + 1e-9))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "spot.outerConeAngle " + number(outer) + " is outside (0, pi/2]");
    if (!(inner >= 0.0 && inner < outer))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "spot.innerConeAngle " + number(inner) + " is outside [0, outerConeAngle)");
    out.inner_cone = float(inner);
    out.outer_cone = float(std::min(outer, 0.5 * kPi));
  } else if (src.type != "point") {
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "unknown light type '" + src.type + "'");
  }
  return out;
}

SceneSun convert_sun(const Context& ctx, int light, int node, const glm::dmat4& world) {
  const tinygltf::Light& src = ctx.model.lights[size_t(light)];
  const std::string what = describe("light", light, src.name);
  const glm::dvec3 color_intensity = light_color_intensity(ctx, src, what);

  SceneSun sun;
  // The light travels along the node's local −Z; the scene stores the direction towards the sun.
  sun.direction = glm::vec3(
      unit_direction(ctx, glm::dvec3(world * glm::dvec4(0.0, 0.0, 1.0, 0.0)), node, "light"));
  sun.irradiance = glm::vec3(color_intensity);
  return sun;
}

}  // namespace clpt::gltf_detail
