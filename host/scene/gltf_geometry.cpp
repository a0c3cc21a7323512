// host/scene — flattens a glTF node hierarchy into world-space triangles. Each mesh is decoded once
// (local space, validated) and then instanced under every node that references it, so a grid of 64
// helmets validates one helmet.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "scene/gltf_detail.h"

namespace clpt::gltf_detail {
namespace {

constexpr uint64_t kMaxTriangles = uint64_t(1) << 31;   // the device layout indexes with int/uint
constexpr uint64_t kMaxVertices = std::numeric_limits<uint32_t>::max();

struct Instance {
  int node;
  glm::dmat4 world;
};

// A primitive in local space: what the file says, validated, assembled into a triangle list.
struct LocalPrimitive {
  bool surface = false;               // false: skipped (points, lines, no POSITION)
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;     // empty when the file has no NORMAL
  std::vector<glm::vec2> texcoords[2];  // empty unless the scene samples that UV set and the file has it
  std::vector<glm::vec4> colors;      // COLOR_0 (RGBA in [0, 1]) or empty
  std::vector<glm::vec4> tangents;    // file TANGENT or generated; only for normal-mapped materials
  std::vector<glm::uvec3> triangles;  // indices into positions, all in range
  uint32_t material = 0;              // index into Scene::materials
};

bool finite3(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// Every element finite, else an error naming the accessor and the first bad element.
void check_finite(const Context& ctx, const std::vector<glm::vec3>& v, const std::string& what) {
  for (size_t i = 0; i < v.size(); ++i)
    if (!finite3(glm::dvec3(v[i])))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "element " + std::to_string(i) + " is NaN or infinite");
}

// The same for flat float data of `comps` components per element.
void check_finite(const Context& ctx, const std::vector<float>& v, int comps, const std::string& what) {
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "element " + std::to_string(i / size_t(comps)) + " is NaN or infinite");
}

// Any unit vector perpendicular to unit n (Duff et al. 2017).
glm::dvec3 perpendicular(const glm::dvec3& n) {
  const double sign = n.z >= 0.0 ? 1.0 : -1.0;
  const double a = -1.0 / (sign + n.z);
  return {1.0 + sign * n.x * n.x * a, sign * n.x * n.y * a, -sign * n.x};
}

// A local tangent (xyz, w) moved to world space by m3 and made perpendicular to the world normal
// n (unit); a mirroring transform flips the bitangent sign (cross(N', T') = −M·cross(N, T)).
glm::vec4 world_tangent(const glm::dmat3& m3, double det, const glm::vec4& t, const glm::dvec3& n) {
  glm::dvec3 wt = m3 * glm::dvec3(t);
  wt -= n * glm::dot(n, wt);
  const double len = glm::length(wt);
  wt = len > 1e-12 && std::isfinite(len) ? wt / len : perpendicular(n);
  return glm::vec4(glm::vec3(wt), det < 0.0 ? -t.w : t.w);
}

bool uses_uv_set(const SceneMaterial& m, uint32_t set) {
  for (const SceneTextureRef* r : {&m.base_color_texture, &m.metallic_roughness_texture, &m.normal_texture,
                                   &m.emissive_texture, &m.specular_texture, &m.specular_color_texture})
    if (r->valid() && r->texcoord == set) return true;
  return false;
}

// Triangles of a strip or fan as the spec orders them (§3.7.2.1), so both keep the winding of
// their first triangle: strip i is (v_i, v_{i+1+i%2}, v_{i+2-i%2}), fan i is (v_{i+1}, v_{i+2}, v_0).
std::vector<glm::uvec3> assemble(int mode, const std::vector<uint32_t>& idx) {
  std::vector<glm::uvec3> tris;
  const size_t n = idx.size();
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    tris.reserve(n / 3);
    for (size_t i = 0; i + 2 < n; i += 3) tris.emplace_back(idx[i], idx[i + 1], idx[i + 2]);
  } else if (n >= 3) {
    tris.reserve(n - 2);
    for (size_t i = 0; i + 2 < n; ++i) {
      if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        const size_t odd = i % 2;
        tris.emplace_back(idx[i], idx[i + 1 + odd], idx[i + 2 - odd]);
      } else {
        tris.emplace_back(idx[i + 1], idx[i + 2], idx[0]);
      }
    }
  }
  return tris;
}

class Builder {
 public:
  Builder(const Context& ctx, Scene& scene) : ctx_(ctx), scene_(scene) {}

  void build() {
    scene_.materials = convert_materials(ctx_, scene_.warnings);
    file_materials_ = uint32_t(scene_.materials.size());
    scene_.textures = convert_textures(ctx_);
    for (const SceneMaterial& m : scene_.materials) {
      for (uint32_t k = 0; k < 2; ++k) need_uv_[k] = need_uv_[k] || uses_uv_set(m, k);
      if (m.occlusion_texture.valid()) ++occlusion_materials_;
    }
    decode_used_images(ctx_, scene_);
    mesh_cache_.resize(ctx_.model.meshes.size());

    const std::vector<Instance> instances = traverse(scene_roots());
    collect_camera_and_lights(instances);
    emit_geometry(instances);
    finish();
  }

 private:
  // ---- Node hierarchy ----

  bool m_scenes_empty() const { return ctx_.model.scenes.empty(); }

  std::vector<int> scene_roots() const {
    const tinygltf::Model& m = ctx_.model;
    if (m.defaultScene >= 0 && size_t(m.defaultScene) >= m.scenes.size())
      fail_at(ctx_, CLPT_ERROR_PARSE, "scene",
              "default scene " + std::to_string(m.defaultScene) + " does not exist");
    if (!m.scenes.empty()) return m.scenes[size_t(std::max(m.defaultScene, 0))].nodes;
    // No scenes: every node that is nobody's child is a root.
    std::vector<char> is_child(m.nodes.size(), 0);
    for (const tinygltf::Node& n : m.nodes)
      for (int c : n.children)
        if (c >= 0 && size_t(c) < m.nodes.size()) is_child[size_t(c)] = 1;
    std::vector<int> roots;
    for (size_t i = 0; i < m.nodes.size(); ++i)
      if (!is_child[i]) roots.push_back(int(i));
    return roots;
  }

  glm::dmat4 local_transform(int index) const {
    const tinygltf::Node& n = ctx_.model.nodes[size_t(index)];
    const std::string what = describe("node", index, n.name);
    auto check = [&](const std::vector<double>& v, size_t size, const char* field) {
      if (!v.empty() && v.size() != size)
        fail_at(ctx_, CLPT_ERROR_PARSE, what,
                std::string(field) + " must have " + std::to_string(size) + " numbers");
      for (double x : v)
        if (!std::isfinite(x))
          fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, what, std::string(field) + " is not finite");
    };
    check(n.matrix, 16, "matrix");
    check(n.translation, 3, "translation");
    check(n.rotation, 4, "rotation");
    check(n.scale, 3, "scale");
    if (!n.matrix.empty()) return glm::make_mat4(n.matrix.data());  // column-major, as glTF

    glm::dmat4 t(1.0);
    if (!n.translation.empty()) t = glm::translate(t, glm::make_vec3(n.translation.data()));
    if (!n.rotation.empty()) {
      // glTF stores x, y, z, w; glm::dquat's constructor takes w first.
      glm::dquat q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
      const double len = glm::length(q);
      if (!(len > 0.0)) fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, what, "rotation is a zero quaternion");
      t = t * glm::mat4_cast(q / len);  // exporters round; renormalising keeps the basis rigid
    }
    if (!n.scale.empty()) t = glm::scale(t, glm::make_vec3(n.scale.data()));
    return t;
  }

  // Pre-order walk (children in file order), so "the first camera" is the one met first. Explicit
  // stack: a chain of 100k nodes must not overflow the call stack. glTF nodes form disjoint strict
  // trees; a node met twice is an error, which also bounds the walk by the node count.
  std::vector<Instance> traverse(const std::vector<int>& roots) const {
    const auto& nodes = ctx_.model.nodes;
    enum : uint8_t { kUnseen, kOnPath, kDone };
    std::vector<uint8_t> state(nodes.size(), kUnseen);
    std::vector<Instance> out;
    struct Frame {
      int node;
      size_t next_child;
      glm::dmat4 world;
    };
    std::vector<Frame> stack;
    auto enter = [&](int node, const glm::dmat4& parent, const std::string& referrer) {
      if (node < 0 || size_t(node) >= nodes.size())
        fail_at(ctx_, CLPT_ERROR_PARSE, referrer,
                "references nodes[" + std::to_string(node) + "], which does not exist");
      const std::string what = describe("node", node, nodes[size_t(node)].name);
      if (state[size_t(node)] == kOnPath)
        fail_at(ctx_, CLPT_ERROR_PARSE, what, "is its own ancestor (cycle in the node hierarchy)");
      if (state[size_t(node)] == kDone)
        fail_at(ctx_, CLPT_ERROR_PARSE, what,
                "is reached twice in the scene (glTF nodes must form strict trees)");
      state[size_t(node)] = kOnPath;
      const glm::dmat4 world = parent * local_transform(node);
      out.push_back({node, world});
      stack.push_back({node, 0, world});
    };
    for (int root : roots) {
      enter(root, glm::dmat4(1.0),
            m_scenes_empty() ? std::string("root nodes")
                             : "scenes[" + std::to_string(std::max(ctx_.model.defaultScene, 0)) + "].nodes");
      while (!stack.empty()) {
        Frame& top = stack.back();
        const tinygltf::Node& n = nodes[size_t(top.node)];
        if (top.next_child < n.children.size()) {
          const int child = n.children[top.next_child++];
          // Copies: `top` dangles once enter() pushes.
          const glm::dmat4 parent_world = top.world;
          enter(child, parent_world, describe("node", top.node, n.name) + ".children");
        } else {
          state[size_t(top.node)] = kDone;
          stack.pop_back();
        }
      }
    }
    return out;
  }

  // ---- Camera and sun ----

  void collect_camera_and_lights(const std::vector<Instance>& instances) {
    size_t extra_suns = 0;
    for (const Instance& inst : instances) {
      const tinygltf::Node& n = ctx_.model.nodes[size_t(inst.node)];
      if (n.camera >= 0) {
        scene_.cameras.push_back(convert_camera(ctx_, n.camera, inst.node, inst.world));
        if (!scene_.has_camera) scene_.camera = scene_.cameras.back();
        scene_.has_camera = true;
      }
      const int light = node_light(ctx_, inst.node);
      if (light < 0) continue;
      const std::string& type = ctx_.model.lights[size_t(light)].type;
      if (type == "directional") {
        if (scene_.has_sun) {
          ++extra_suns;
        } else {
          scene_.sun = convert_sun(ctx_, light, inst.node, inst.world);
          scene_.has_sun = true;
        }
      } else {
        scene_.lights.push_back(convert_punctual_light(ctx_, light, inst.node, inst.world));
      }
    }
    if (extra_suns > 0)
      scene_.warnings.push_back(std::to_string(extra_suns) +
                                " further directional light(s) ignored: only the first is the sun");
  }

  // ---- Meshes ----

  const std::vector<LocalPrimitive>& mesh(int index) {
    std::unique_ptr<std::vector<LocalPrimitive>>& slot = mesh_cache_[size_t(index)];
    if (!slot) {
      slot = std::make_unique<std::vector<LocalPrimitive>>();
      const tinygltf::Mesh& m = ctx_.model.meshes[size_t(index)];
      if (m.primitives.empty())
        fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, describe("mesh", index, m.name),
                "primitives is empty (the specification requires at least one)");
      for (size_t p = 0; p < m.primitives.size(); ++p)
        slot->push_back(decode_primitive(index, int(p)));
    }
    return *slot;
  }

  LocalPrimitive decode_primitive(int mesh_index, int prim_index) {
    const tinygltf::Mesh& m = ctx_.model.meshes[size_t(mesh_index)];
    const tinygltf::Primitive& prim = m.primitives[size_t(prim_index)];
    const std::string path =
        "meshes[" + std::to_string(mesh_index) + "].primitives[" + std::to_string(prim_index) + "]";
    const std::string named = m.name.empty() ? "" : " (mesh '" + m.name + "')";
    const std::string where = path + named;
    LocalPrimitive lp;

    const int mode = prim.mode;  // tinygltf fills in the default, TRIANGLES
    if (mode < TINYGLTF_MODE_POINTS || mode > TINYGLTF_MODE_TRIANGLE_FAN)
      fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, where,
              "mode " + std::to_string(mode) + " is not a glTF primitive mode");
    if (mode < TINYGLTF_MODE_TRIANGLES) {
      static const char* const kNames[] = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP"};
      if (skipped_lines_++ == 0) first_skipped_ = where + " (" + kNames[mode] + ")";
      return lp;
    }
    const auto pos = prim.attributes.find("POSITION");
    if (pos == prim.attributes.end()) {
      scene_.warnings.push_back(where + ": no POSITION attribute, skipped");
      return lp;
    }
    if (!prim.targets.empty()) has_morph_targets_ = true;

    auto use = [&](const char* role, int accessor) {
      return path + (std::strcmp(role, "indices") == 0 ? ".indices" : std::string(".attributes.") + role) +
             " = accessors[" + std::to_string(accessor) + "]" + named;
    };
    const std::string pos_what = use("POSITION", pos->second);
    lp.positions = read_vec3(ctx_, pos->second, "POSITION", kPositionComponents, pos_what);
    check_finite(ctx_, lp.positions, pos_what);
    const size_t vertex_count = lp.positions.size();

    const auto nrm = prim.attributes.find("NORMAL");
    if (nrm != prim.attributes.end()) {
      const std::string what = use("NORMAL", nrm->second);
      lp.normals = read_vec3(ctx_, nrm->second, "NORMAL", kNormalComponents, what);
      check_finite(ctx_, lp.normals, what);
      if (lp.normals.size() != vertex_count)
        fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, what,
                "count " + std::to_string(lp.normals.size()) + " differs from POSITION's " +
                    std::to_string(vertex_count));
    }

    // ---- UVs, colours (read before the indices: their counts are checked the same way) ----
    auto check_count = [&](size_t count, const std::string& what) {
      if (count != vertex_count)
        fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, what,
                "count " + std::to_string(count) + " differs from POSITION's " +
                    std::to_string(vertex_count));
    };
    for (uint32_t k = 0; k < 2; ++k) {
      if (!need_uv_[k]) continue;
      const char* semantic = k == 0 ? "TEXCOORD_0" : "TEXCOORD_1";
      const auto uv = prim.attributes.find(semantic);
      if (uv == prim.attributes.end()) continue;
      const std::string what = use(semantic, uv->second);
      int comps = 0;
      const std::vector<float> flat =
          read_floats(ctx_, uv->second, semantic, kVec2, kTexcoordComponents, what, &comps);
      check_finite(ctx_, flat, comps, what);
      check_count(flat.size() / 2, what);
      lp.texcoords[k].resize(vertex_count);
      for (size_t i = 0; i < vertex_count; ++i) lp.texcoords[k][i] = {flat[2 * i], flat[2 * i + 1]};
    }
    const auto col = prim.attributes.find("COLOR_0");
    if (col != prim.attributes.end()) {
      const std::string what = use("COLOR_0", col->second);
      int comps = 0;
      const std::vector<float> flat =
          read_floats(ctx_, col->second, "COLOR_0", kVec3 | kVec4, kColorComponents, what, &comps);
      check_finite(ctx_, flat, comps, what);
      check_count(flat.size() / size_t(comps), what);
      lp.colors.resize(vertex_count);
      for (size_t i = 0; i < vertex_count; ++i) {
        glm::vec4 c(1.0f);
        for (int j = 0; j < comps; ++j) c[j] = flat[i * size_t(comps) + size_t(j)];
        // Colours are factors in [0, 1]; float data a little outside is clamped, not rejected.
        lp.colors[i] = glm::clamp(c, glm::vec4(0.0f), glm::vec4(1.0f));
      }
    }

    std::vector<uint32_t> indices;
    if (prim.indices >= 0) {
      const std::string what = use("indices", prim.indices);
      indices = read_indices(ctx_, prim.indices, what);
      for (size_t i = 0; i < indices.size(); ++i)
        if (indices[i] >= vertex_count)
          fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, what,
                  "index " + std::to_string(indices[i]) + " at position " + std::to_string(i) +
                      " is out of range (POSITION has " + std::to_string(vertex_count) +
                      " vertices)");
    } else {
      indices.resize(vertex_count);
      for (size_t i = 0; i < vertex_count; ++i) indices[i] = uint32_t(i);
    }
    if (mode == TINYGLTF_MODE_TRIANGLES && indices.size() % 3 != 0)
      scene_.warnings.push_back(where + ": " + std::to_string(indices.size()) +
                                " vertices is not a multiple of 3; the last " +
                                std::to_string(indices.size() % 3) + " ignored");
    lp.triangles = assemble(mode, indices);

    if (prim.material >= 0) {
      if (uint32_t(prim.material) >= file_materials_)
        fail_at(ctx_, CLPT_ERROR_PARSE, where,
                "references materials[" + std::to_string(prim.material) + "], which does not exist");
      lp.material = uint32_t(prim.material);
    } else {
      lp.material = default_material_index();
    }
    const SceneMaterial& mat = scene_.materials[lp.material];
    for (uint32_t k = 0; k < 2; ++k)
      if (uses_uv_set(mat, k) && lp.texcoords[k].empty()) {
        if (missing_uv_++ == 0)
          first_missing_uv_ = where + " (TEXCOORD_" + std::to_string(k) + ")";
        lp.texcoords[k].assign(vertex_count, glm::vec2(0.0f));
      }

    // ---- Tangents: for normal maps only; from the file, else generated from the UVs ----
    if (mat.normal_texture.valid()) {
      const auto tan = prim.attributes.find("TANGENT");
      if (tan != prim.attributes.end()) {
        const std::string what = use("TANGENT", tan->second);
        int comps = 0;
        const std::vector<float> flat =
            read_floats(ctx_, tan->second, "TANGENT", kVec4, kTangentComponents, what, &comps);
        check_finite(ctx_, flat, comps, what);
        check_count(flat.size() / 4, what);
        lp.tangents.resize(vertex_count);
        for (size_t i = 0; i < vertex_count; ++i) {
          glm::dvec3 t(flat[4 * i], flat[4 * i + 1], flat[4 * i + 2]);
          const double len = glm::length(t);
          // A zero tangent gets any direction; the kernel orthogonalises against the normal.
          t = len > 0.0 ? t / len : glm::dvec3(1.0, 0.0, 0.0);
          lp.tangents[i] = glm::vec4(glm::vec3(t), flat[4 * i + 3] < 0.0f ? -1.0f : 1.0f);
        }
      } else {
        std::vector<uint32_t> split_from;
        lp.tangents = generate_tangents(lp.positions, lp.normals,
                                        lp.texcoords[mat.normal_texture.texcoord], lp.triangles,
                                        &split_from);
        // Split vertices (mirrored UV seams) copy every other attribute of their source.
        for (uint32_t src : split_from) {
          lp.positions.push_back(lp.positions[src]);
          if (!lp.normals.empty()) lp.normals.push_back(lp.normals[src]);
          for (auto& uv : lp.texcoords)
            if (!uv.empty()) uv.push_back(uv[src]);
          if (!lp.colors.empty()) lp.colors.push_back(lp.colors[src]);
        }
        scene_.generated_tangents += lp.tangents.size();
      }
    }
    lp.surface = true;
    return lp;
  }

  uint32_t default_material_index() {
    if (default_material_ == UINT32_MAX) {
      default_material_ = uint32_t(scene_.materials.size());
      scene_.materials.push_back(default_material());
    }
    return default_material_;
  }

  // ---- World-space triangles ----

  void emit_geometry(const std::vector<Instance>& instances) {
    // Decode every referenced mesh first, so the limits are checked and the arrays reserved
    // before anything is appended.
    uint64_t triangles = 0, vertices = 0;
    for (const Instance& inst : instances) {
      const tinygltf::Node& n = ctx_.model.nodes[size_t(inst.node)];
      if (n.skin >= 0) has_skins_ = true;
      if (n.mesh < 0) continue;
      if (size_t(n.mesh) >= ctx_.model.meshes.size())
        fail_at(ctx_, CLPT_ERROR_PARSE, describe("node", inst.node, n.name),
                "references meshes[" + std::to_string(n.mesh) + "], which does not exist");
      for (const LocalPrimitive& lp : mesh(n.mesh)) {
        triangles += lp.triangles.size();
        vertices += lp.normals.empty() ? 3 * lp.triangles.size() : lp.positions.size();
        if (!lp.surface) continue;
        for (int k = 0; k < 2; ++k) has_uv_[k] = has_uv_[k] || !lp.texcoords[k].empty();
        has_colors_ = has_colors_ || !lp.colors.empty();
        has_tangents_ = has_tangents_ || !lp.tangents.empty();
      }
    }
    if (triangles > kMaxTriangles)
      fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, "scene",
              std::to_string(triangles) + " triangles exceed clpt's limit of 2^31");
    if (vertices > kMaxVertices)
      fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, "scene",
              std::to_string(vertices) + " vertices exceed clpt's limit of 2^32 - 1");
    scene_.positions.reserve(size_t(vertices));
    scene_.normals.reserve(size_t(vertices));
    for (int k = 0; k < 2; ++k)
      if (has_uv_[k]) scene_.texcoords[k].reserve(size_t(vertices));
    if (has_colors_) scene_.colors.reserve(size_t(vertices));
    if (has_tangents_) scene_.tangents.reserve(size_t(vertices));
    scene_.triangles.reserve(size_t(triangles));
    scene_.triangle_materials.reserve(size_t(triangles));

    for (const Instance& inst : instances) {
      const int mesh_index = ctx_.model.nodes[size_t(inst.node)].mesh;
      if (mesh_index < 0) continue;
      for (const LocalPrimitive& lp : mesh(mesh_index))
        if (lp.surface) emit(lp, inst);
    }
  }

  void emit(const LocalPrimitive& lp, const Instance& inst) {
    const glm::dmat3 m3(inst.world);
    const double det = glm::determinant(m3);
    // A mirroring transform reverses the winding; swapping two corners restores "counter-clockwise
    // seen from outside", so the geometric normal keeps agreeing with the shading normals.
    const bool flip = det < 0.0;
    // A singular transform has no inverse-transpose: such instances get flat normals, which are
    // exact for whatever survives of them (a flattened mesh is planar).
    const bool file_normals = !lp.normals.empty() && det != 0.0 && std::isfinite(det);
    // The pre-pass counted file-normal meshes as welded; a singular instance of one unwelds.
    const uint64_t added = file_normals ? lp.positions.size() : 3 * uint64_t(lp.triangles.size());
    if (scene_.positions.size() + added > kMaxVertices)
      fail_at(ctx_, CLPT_ERROR_INVALID_SCENE, "scene", "more vertices than clpt's limit of 2^32 - 1");

    world_.resize(lp.positions.size());
    for (size_t i = 0; i < lp.positions.size(); ++i) {
      const glm::dvec3 p(inst.world * glm::dvec4(glm::dvec3(lp.positions[i]), 1.0));
      world_[i] = glm::vec3(p);
      if (!finite3(glm::dvec3(world_[i])))
        fail_at(ctx_, CLPT_ERROR_INVALID_SCENE,
                describe("node", inst.node, ctx_.model.nodes[size_t(inst.node)].name),
                "world transform makes vertex " + std::to_string(i) + " non-finite");
    }

    // Area test on the stored float positions, in double: exactly what the renderer will see.
    auto face = [&](const glm::uvec3& t, glm::dvec3& cross_out) {
      const glm::dvec3 a(world_[t.x]), b(world_[t.y]), c(world_[t.z]);
      cross_out = glm::cross(b - a, c - a);
      const double len = glm::length(cross_out);
      return len > 0.0 && std::isfinite(len);
    };

    if (!file_normals) {
      // No NORMAL: unweld, each triangle its own three vertices carrying the face normal.
      for (glm::uvec3 t : lp.triangles) {
        if (flip) std::swap(t.y, t.z);
        glm::dvec3 cr;
        if (!face(t, cr)) {
          ++scene_.degenerate_triangles;
          continue;
        }
        const glm::vec3 n(glm::normalize(cr));
        const uint32_t base = uint32_t(scene_.positions.size());
        for (int k = 0; k < 3; ++k) {
          scene_.positions.push_back(world_[t[k]]);
          scene_.normals.push_back(n);
          append_attributes(lp, t[k], m3, det, glm::dvec3(n));
        }
        scene_.triangles.emplace_back(base, base + 1, base + 2);
        scene_.triangle_materials.push_back(lp.material);
      }
      return;
    }

    const glm::dmat3 normal_matrix = glm::transpose(glm::inverse(m3));
    const uint32_t base = uint32_t(scene_.positions.size());
    scene_.positions.insert(scene_.positions.end(), world_.begin(), world_.end());
    bool zero_normals = false;
    for (const glm::vec3& ln : lp.normals) {
      const glm::dvec3 n = normal_matrix * glm::dvec3(ln);
      const double len = glm::length(n);
      if (len > 0.0 && std::isfinite(len)) {
        scene_.normals.emplace_back(n / len);
      } else {
        scene_.normals.emplace_back(0.0f);  // replaced by the adjacent faces' normal below
        zero_normals = true;
      }
    }
    std::vector<glm::dvec3> replacement(zero_normals ? lp.normals.size() : 0, glm::dvec3(0.0));
    const bool attributes = has_uv_[0] || has_uv_[1] || has_colors_ || has_tangents_;
    for (glm::uvec3 t : lp.triangles) {
      if (flip) std::swap(t.y, t.z);
      glm::dvec3 cr;
      if (!face(t, cr)) {
        ++scene_.degenerate_triangles;
        continue;
      }
      scene_.triangles.emplace_back(t + base);
      scene_.triangle_materials.push_back(lp.material);
      if (zero_normals)
        for (int k = 0; k < 3; ++k)
          if (scene_.normals[base + t[k]] == glm::vec3(0.0f)) replacement[t[k]] += cr;
    }
    // A zero normal becomes its faces' area-weighted normal (for a vertex of one face: that face's
    // normal); a vertex no surviving face uses gets any unit vector, it is never shaded.
    for (size_t i = 0; i < replacement.size(); ++i) {
      glm::vec3& n = scene_.normals[base + i];
      if (n != glm::vec3(0.0f)) continue;
      const double len = glm::length(replacement[i]);
      n = len > 0.0 ? glm::vec3(replacement[i] / len) : glm::vec3(0.0f, 0.0f, 1.0f);
    }
    // Attributes after the normals are final: tangents are made perpendicular to them.
    if (attributes)
      for (size_t i = 0; i < lp.positions.size(); ++i)
        append_attributes(lp, uint32_t(i), m3, det, glm::dvec3(scene_.normals[base + i]));
  }

  // Appends vertex v of lp's UVs, colour and tangent (world space, perpendicular to the world
  // normal n) to the scene arrays the scene has, defaults where lp lacks one.
  void append_attributes(const LocalPrimitive& lp, uint32_t v, const glm::dmat3& m3, double det,
                         const glm::dvec3& n) {
    for (int k = 0; k < 2; ++k)
      if (has_uv_[k])
        scene_.texcoords[k].push_back(lp.texcoords[k].empty() ? glm::vec2(0.0f) : lp.texcoords[k][v]);
    if (has_colors_) scene_.colors.push_back(lp.colors.empty() ? glm::vec4(1.0f) : lp.colors[v]);
    if (has_tangents_) {
      scene_.tangents.push_back(lp.tangents.empty()
                                    ? glm::vec4(glm::vec3(perpendicular(n)), 1.0f)
                                    : world_tangent(m3, det, lp.tangents[v], n));
    }
  }

  // ---- Summary ----

  void finish() {
    if (skipped_lines_ > 0)
      scene_.warnings.push_back(std::to_string(skipped_lines_) +
                                " point/line primitive(s) skipped (only triangles are rendered), "
                                "first: " + first_skipped_);
    if (has_morph_targets_)
      scene_.warnings.push_back("morph targets ignored: meshes are rendered in their base shape");
    if (has_skins_)
      scene_.warnings.push_back("skins ignored: skinned meshes are rendered in their bind pose");
    if (scene_.triangles.empty()) scene_.warnings.push_back("the scene has no triangles");
    if (missing_uv_ > 0)
      scene_.warnings.push_back(std::to_string(missing_uv_) +
                                " textured primitive(s) lack the UV set their material samples "
                                "(UV (0, 0) used), first: " + first_missing_uv_);
    if (occlusion_materials_ > 0)
      scene_.warnings.push_back(std::to_string(occlusion_materials_) +
                                " material(s) have an occlusionTexture: not applied (the path "
                                "tracer computes occlusion itself)");

    if (!scene_.positions.empty()) {
      glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
      for (const glm::vec3& p : scene_.positions) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
      }
      scene_.bounds_min = lo;
      scene_.bounds_max = hi;
      warn_precision();
    }
    if (!scene_.has_camera) scene_.camera = default_camera(scene_.bounds_min, scene_.bounds_max);
  }

  // float32 limits (measured by the stress suite, tests/bench/RESULTS.md "Scale and precision"):
  // spawned rays start ~256 ulps of the hit point's coordinates off the surface (1/65536 below
  // 1/32), so detail smaller than ~2000 ulps of the largest coordinate — or than ~1.5e-3 units near
  // the origin — renders visibly wrong (light leaks through thin gaps, contact shadows shift). Fine
  // detail is judged by the 5th percentile of edge lengths over (a sample of) the triangles.
  void warn_precision() {
    const size_t n = scene_.triangles.size();
    if (n == 0) return;
    const size_t step = std::max<size_t>(1, n / 4096);
    std::vector<float> edges;
    for (size_t i = 0; i < n; i += step) {
      const glm::uvec3& t = scene_.triangles[i];
      const glm::vec3 a = scene_.positions[t.x], b = scene_.positions[t.y], c = scene_.positions[t.z];
      edges.push_back(std::min(glm::length(b - a), std::min(glm::length(c - b), glm::length(a - c))));
    }
    std::nth_element(edges.begin(), edges.begin() + edges.size() / 20, edges.end());
    const float detail = edges[edges.size() / 20];
    const glm::vec3 m = glm::max(glm::abs(scene_.bounds_min), glm::abs(scene_.bounds_max));
    const float coord = std::max(m.x, std::max(m.y, m.z));
    const float ulp = coord * 1.1920929e-7f;  // spacing of floats near the largest coordinate
    char buf[320];
    if (detail > 0.0f && detail < 2000.0f * ulp) {
      std::snprintf(buf, sizeof(buf),
                    "coordinates reach %.3g while fine detail is ~%.3g across: float32 resolves %.3g there "
                    "(%.0f ulps per detail; below ~2000 light can leak and shadows shift) - move the scene "
                    "nearer the origin",
                    double(coord), double(detail), double(ulp), double(detail / ulp));
      scene_.warnings.push_back(buf);
    } else if (detail > 0.0f && detail < 1.5e-3f && coord < 1.0f / 32.0f) {
      std::snprintf(buf, sizeof(buf),
                    "the scene is tiny (coordinates below %.3g, detail ~%.3g): ray offsets near the origin "
                    "(1.5e-5) are a visible share of it - scale the scene up (e.g. to metres)",
                    double(coord), double(detail));
      scene_.warnings.push_back(buf);
    }
  }

  const Context& ctx_;
  Scene& scene_;
  uint32_t file_materials_ = 0;
  uint32_t default_material_ = UINT32_MAX;
  std::vector<std::unique_ptr<std::vector<LocalPrimitive>>> mesh_cache_;
  std::vector<glm::vec3> world_;  // scratch: one primitive's world positions
  size_t skipped_lines_ = 0;
  std::string first_skipped_;
  bool has_morph_targets_ = false;
  bool has_skins_ = false;
  bool need_uv_[2] = {false, false};   // some material samples UV set k
  bool has_uv_[2] = {false, false};    // some emitted primitive has UV set k (scene arrays exist)
  bool has_colors_ = false, has_tangents_ = false;
  size_t missing_uv_ = 0;
  std::string first_missing_uv_;
  size_t occlusion_materials_ = 0;
};

}  // namespace

void build_scene(const Context& ctx, Scene& scene) { Builder(ctx, scene).build(); }

}  // namespace clpt::gltf_detail
