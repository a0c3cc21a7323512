// The glTF loader (host/scene): small documents assembled here in memory (JSON with a base64 data:
// URI, or GLB bytes) check geometry, transforms, normals, camera, sun and materials numerically;
// broken documents check that each failure has the right status and names the file and field.
// The shared test scenes are checked against the counts in scenes/INDEX.md when present.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "png_util.h"
#include "scene/scene.h"

namespace {

using clpt::Scene;

// ---- A tiny glTF assembler: one buffer, hand-written JSON pieces ----

std::string list(const std::vector<std::string>& items) {
  std::string s;
  for (size_t i = 0; i < items.size(); ++i) s += (i ? "," : "") + items[i];
  return s;
}

std::string base64(const std::vector<uint8_t>& d) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string s;
  for (size_t i = 0; i < d.size(); i += 3) {
    const uint32_t v = uint32_t(d[i]) << 16 | (i + 1 < d.size() ? uint32_t(d[i + 1]) << 8 : 0u) |
                       (i + 2 < d.size() ? uint32_t(d[i + 2]) : 0u);
    s += t[(v >> 18) & 63];
    s += t[(v >> 12) & 63];
    s += i + 1 < d.size() ? t[(v >> 6) & 63] : '=';
    s += i + 2 < d.size() ? t[v & 63] : '=';
  }
  return s;
}

struct Doc {
  std::vector<uint8_t> bin;
  std::vector<std::string> views, accessors, meshes, nodes, materials, cameras, lights;
  std::vector<int> roots;
  std::string top;  // extra top-level members, each starting with ','

  int view(const void* data, size_t bytes, int stride = 0) {
    const size_t off = bin.size();
    bin.resize(off + bytes);
    std::memcpy(bin.data() + off, data, bytes);
    while (bin.size() % 4) bin.push_back(0);
    views.push_back("{\"buffer\":0,\"byteOffset\":" + std::to_string(off) + ",\"byteLength\":" +
                    std::to_string(bytes) +
                    (stride ? ",\"byteStride\":" + std::to_string(stride) : "") + "}");
    return int(views.size()) - 1;
  }
  int accessor(int view_index, int component, size_t count, const char* type, size_t offset = 0,
               const std::string& extra = "") {
    accessors.push_back("{\"bufferView\":" + std::to_string(view_index) + ",\"byteOffset\":" +
                        std::to_string(offset) + ",\"componentType\":" + std::to_string(component) +
                        ",\"count\":" + std::to_string(count) + ",\"type\":\"" + type + "\"" +
                        extra + "}");
    return int(accessors.size()) - 1;
  }
  int vec3(const std::vector<float>& xyz) {
    return accessor(view(xyz.data(), xyz.size() * 4), 5126, xyz.size() / 3, "VEC3");
  }
  int indices(const std::vector<uint32_t>& idx, int component = 5125) {
    std::vector<uint8_t> raw;
    for (uint32_t i : idx) {
      const size_t size = component == 5121 ? 1 : component == 5123 ? 2 : 4;
      for (size_t b = 0; b < size; ++b) raw.push_back(uint8_t(i >> (8 * b)));
    }
    return accessor(view(raw.data(), raw.size()), component, idx.size(), "SCALAR");
  }
  // A primitive's JSON; -1 leaves the member out.
  static std::string prim(int pos, int nrm = -1, int idx = -1, int mode = -1, int material = -1) {
    std::string s = "{\"attributes\":{\"POSITION\":" + std::to_string(pos);
    if (nrm >= 0) s += ",\"NORMAL\":" + std::to_string(nrm);
    s += "}";
    if (idx >= 0) s += ",\"indices\":" + std::to_string(idx);
    if (mode >= 0) s += ",\"mode\":" + std::to_string(mode);
    if (material >= 0) s += ",\"material\":" + std::to_string(material);
    return s + "}";
  }
  int mesh(const std::vector<std::string>& prims, const std::string& name = "") {
    meshes.push_back("{" + (name.empty() ? "" : "\"name\":\"" + name + "\",") +
                     "\"primitives\":[" + list(prims) + "]}");
    return int(meshes.size()) - 1;
  }
  int node(const std::string& body, bool root = true) {
    nodes.push_back("{" + body + "}");
    if (root) roots.push_back(int(nodes.size()) - 1);
    return int(nodes.size()) - 1;
  }

  std::string json(bool glb = false) const {
    std::vector<std::string> r;
    for (int i : roots) r.push_back(std::to_string(i));
    std::string s = "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[" +
                    list(r) + "]}],\"nodes\":[" + list(nodes) + "]";
    if (!meshes.empty()) s += ",\"meshes\":[" + list(meshes) + "]";
    if (!materials.empty()) s += ",\"materials\":[" + list(materials) + "]";
    if (!cameras.empty()) s += ",\"cameras\":[" + list(cameras) + "]";
    if (!lights.empty())
      s += ",\"extensionsUsed\":[\"KHR_lights_punctual\"],"
           "\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[" + list(lights) + "]}}";
    if (!accessors.empty()) s += ",\"accessors\":[" + list(accessors) + "]";
    if (!views.empty()) s += ",\"bufferViews\":[" + list(views) + "]";
    if (!bin.empty())
      s += ",\"buffers\":[{\"byteLength\":" + std::to_string(bin.size()) +
           (glb ? "" : ",\"uri\":\"data:application/octet-stream;base64," + base64(bin) + "\"") +
           "}]";
    return s + top + "}";
  }

  std::vector<uint8_t> glb() const {
    std::string js = json(true);
    while (js.size() % 4) js += ' ';
    std::vector<uint8_t> chunk = bin;
    while (chunk.size() % 4) chunk.push_back(0);
    std::vector<uint8_t> out;
    auto u32 = [&](uint32_t v) {
      for (int b = 0; b < 4; ++b) out.push_back(uint8_t(v >> (8 * b)));
    };
    const uint32_t total = 12 + 8 + uint32_t(js.size()) + (chunk.empty() ? 0 : 8 + uint32_t(chunk.size()));
    u32(0x46546C67u);  // "glTF"
    u32(2);
    u32(total);
    u32(uint32_t(js.size()));
    u32(0x4E4F534Au);  // "JSON"
    out.insert(out.end(), js.begin(), js.end());
    if (!chunk.empty()) {
      u32(uint32_t(chunk.size()));
      u32(0x004E4942u);  // "BIN\0"
      out.insert(out.end(), chunk.begin(), chunk.end());
    }
    return out;
  }
};

Scene load(const std::string& json, const std::string& name = "test.gltf") {
  return clpt::load_gltf_memory(json.data(), json.size(), "", name);
}

// Loads and expects a clpt::Error; returns it for the caller to inspect.
clpt::Error load_error(const std::string& json, const std::string& name = "test.gltf") {
  try {
    load(json, name);
  } catch (const clpt::Error& e) {
    return e;
  }
  ADD_FAILURE() << "loading succeeded, an error was expected";
  return clpt::Error(CLPT_OK, "");
}

#define EXPECT_ERROR(err, status_, ...)                                         \
  do {                                                                         \
    EXPECT_EQ((err).status(), status_) << (err).what(); \
    for (const char* part : {__VA_ARGS__})                                     \
      EXPECT_NE(std::string((err).what()).find(part), std::string::npos)       \
          << "message lacks \"" << part << "\": " << (err).what();             \
  } while (0)

void expect_vec(const glm::vec3& a, const glm::vec3& b, float tol = 1e-5f) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

glm::vec3 face_normal(const Scene& s, size_t t) {
  const glm::uvec3 tri = s.triangles[t];
  const glm::vec3 a = s.positions[tri.x], b = s.positions[tri.y], c = s.positions[tri.z];
  return glm::normalize(glm::cross(b - a, c - a));
}

// A unit quad in the z = 0 plane, counter-clockwise seen from +Z.
const std::vector<float> kQuad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
const std::vector<float> kQuadNormals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
const std::vector<uint32_t> kQuadIndices = {0, 1, 2, 0, 2, 3};

// The quad as a primitive. Accessors are added in a fixed order (positions, normals, indices):
// argument evaluation order is unspecified, so tests never build accessors inside one call.
std::string quad_prim(Doc& d, bool normals = true, int index_component = 5125) {
  const int pos = d.vec3(kQuad);
  const int nrm = normals ? d.vec3(kQuadNormals) : -1;
  const int idx = d.indices(kQuadIndices, index_component);
  return Doc::prim(pos, nrm, idx);
}

std::string shared_path(const std::string& rel) { return std::string(CLPT_SHARED_DIR) + "/" + rel; }
bool exists(const std::string& p) { return std::filesystem::exists(p); }

// ---- Geometry ----

TEST(Loader, IndexedTriangles) {
  Doc d;
  d.mesh({quad_prim(d, true, 5123)});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 2u);
  EXPECT_EQ(s.positions.size(), 4u);
  ASSERT_EQ(s.normals.size(), s.positions.size());
  EXPECT_EQ(s.triangles[1], glm::uvec3(0, 2, 3));
  ASSERT_EQ(s.materials.size(), 1u);  // the default material, appended once
  EXPECT_EQ(s.materials[0].metallic, 1.0f);
  EXPECT_EQ(s.materials[0].roughness, 1.0f);
  EXPECT_FALSE(s.materials[0].double_sided);
  EXPECT_EQ(s.triangle_materials, (std::vector<uint32_t>{0, 0}));
  expect_vec(s.bounds_min, {0, 0, 0});
  expect_vec(s.bounds_max, {1, 1, 0});
  EXPECT_TRUE(s.warnings.empty());
}

TEST(Loader, NonIndexedTriangles) {
  Doc d;
  const std::vector<float> p = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0};
  d.mesh({Doc::prim(d.vec3(p))});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 2u);
  for (size_t t = 0; t < 2; ++t) expect_vec(face_normal(s, t), {0, 0, 1});
}

TEST(Loader, IndexComponentTypes) {
  for (int component : {5121, 5123, 5125}) {
    Doc d;
    d.mesh({quad_prim(d, true, component)});
    d.node("\"mesh\":0");
    const Scene s = load(d.json());
    ASSERT_EQ(s.triangles.size(), 2u) << component;
    EXPECT_EQ(s.triangles[0], glm::uvec3(0, 1, 2)) << component;
    EXPECT_EQ(s.triangles[1], glm::uvec3(0, 2, 3)) << component;
  }
}

TEST(Loader, StripAndFanKeepWinding) {
  // Strip: a ladder up the y axis; fan: around the origin. All faces must face +Z.
  const std::vector<float> strip = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 2, 0, 1, 2, 0};
  const std::vector<float> fan = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 1, 0};
  Doc d;
  d.mesh({Doc::prim(d.vec3(strip), -1, -1, 5)});
  const int fan_pos = d.vec3(fan);
  d.mesh({Doc::prim(fan_pos, -1, d.indices({0, 1, 2, 3, 4}, 5123), 6)});
  d.node("\"mesh\":0");
  d.node("\"mesh\":1");
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 4u + 3u);
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    expect_vec(face_normal(s, t), {0, 0, 1});
    for (int k = 0; k < 3; ++k) expect_vec(s.normals[s.triangles[t][k]], {0, 0, 1});
  }
  // The fan's triangles all share its first vertex.
  for (size_t t = 4; t < 7; ++t) expect_vec(s.positions[s.triangles[t].z], {0, 0, 0});
}

TEST(Loader, InterleavedByteStride) {
  // position (12 bytes) + normal (12 bytes) per vertex, one buffer view with byteStride 24.
  std::vector<float> inter;
  for (int v = 0; v < 4; ++v) {
    inter.insert(inter.end(), kQuad.begin() + 3 * v, kQuad.begin() + 3 * v + 3);
    inter.insert(inter.end(), {0.0f, 0.6f, 0.8f});
  }
  Doc d;
  const int view = d.view(inter.data(), inter.size() * 4, 24);
  const int pos = d.accessor(view, 5126, 4, "VEC3", 0);
  const int nrm = d.accessor(view, 5126, 4, "VEC3", 12);
  d.mesh({Doc::prim(pos, nrm, d.indices(kQuadIndices))});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  ASSERT_EQ(s.positions.size(), 4u);
  for (int v = 0; v < 4; ++v) {
    expect_vec(s.positions[size_t(v)], {kQuad[3 * v], kQuad[3 * v + 1], kQuad[3 * v + 2]});
    expect_vec(s.normals[size_t(v)], {0.0f, 0.6f, 0.8f});
  }
}

TEST(Loader, QuantizedAndSparsePositions) {
  // KHR_mesh_quantization: normalized unsigned shorts; 65535 → 1. Then a sparse accessor moves
  // vertex 2 of a float accessor.
  const std::vector<uint16_t> q = {0, 0, 0, 65535, 0, 0, 65535, 65535, 0, 0, 65535, 0};
  Doc d;
  d.top = ",\"extensionsRequired\":[\"KHR_mesh_quantization\"],"
          "\"extensionsUsed\":[\"KHR_mesh_quantization\"]";
  const int qpos = d.accessor(d.view(q.data(), q.size() * 2), 5123, 4, "VEC3", 0,
                              ",\"normalized\":true");
  const int qidx = d.indices(kQuadIndices);
  d.mesh({Doc::prim(qpos, -1, qidx)});
  const std::vector<uint32_t> sparse_idx = {2};
  const std::vector<float> sparse_val = {5, 6, 0};
  const int iv = d.view(sparse_idx.data(), 4), vv = d.view(sparse_val.data(), 12);
  const int base = d.view(kQuad.data(), kQuad.size() * 4);
  const int spos = d.accessor(base, 5126, 4, "VEC3", 0,
                              ",\"sparse\":{\"count\":1,\"indices\":{\"bufferView\":" +
                                  std::to_string(iv) + ",\"componentType\":5125},\"values\":{"
                                  "\"bufferView\":" + std::to_string(vv) + "}}");
  const int tri = d.indices({0, 1, 2});
  d.mesh({Doc::prim(spos, -1, tri)});
  d.node("\"mesh\":0");
  d.node("\"mesh\":1");
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 3u);
  expect_vec(s.positions[s.triangles[0].z], {1, 1, 0});
  expect_vec(s.bounds_max, {5, 6, 0});
  expect_vec(s.positions[s.triangles[2].z], {5, 6, 0});
}

TEST(Loader, TrsAndMatrixHierarchy) {
  // Parent: T(1,2,3) · R(90° about Z) · S(2); child: matrix = translation (1,0,0), column-major.
  Doc d;
  const std::vector<float> p = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  d.mesh({Doc::prim(d.vec3(p))});
  const float h = std::sqrt(0.5f);
  std::ostringstream parent;
  parent.precision(9);
  parent << "\"translation\":[1,2,3],\"rotation\":[0,0," << h << "," << h
         << "],\"scale\":[2,2,2],\"children\":[1]";
  d.node(parent.str());
  d.node("\"mesh\":0,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0, 1,0,0,1]", false);
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 1u);
  // (1,0,0) → child (2,0,0) → scale (4,0,0) → rotate (0,4,0) → translate (1,6,3); and so on.
  expect_vec(s.positions[s.triangles[0].x], {1, 6, 3}, 1e-4f);
  expect_vec(s.positions[s.triangles[0].y], {-1, 4, 3}, 1e-4f);
  expect_vec(s.positions[s.triangles[0].z], {1, 4, 5}, 1e-4f);
}

TEST(Loader, MeshInstancedTwice) {
  Doc d;
  d.mesh({quad_prim(d)});
  d.node("\"mesh\":0");
  d.node("\"mesh\":0,\"translation\":[0,0,5]");
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 4u);
  EXPECT_EQ(s.positions.size(), 8u);
  expect_vec(s.bounds_max, {1, 1, 5});
}

TEST(Loader, NegativeScaleFlipsWinding) {
  for (bool with_normals : {true, false}) {
    Doc d;
    d.mesh({quad_prim(d, with_normals)});
    d.node("\"mesh\":0,\"scale\":[-1,1,1]");
    const Scene s = load(d.json());
    ASSERT_EQ(s.triangles.size(), 2u);
    for (size_t t = 0; t < 2; ++t) {
      // Mirroring in x keeps the outward normal +Z; without the flip the face would point −Z.
      expect_vec(face_normal(s, t), {0, 0, 1});
      for (int k = 0; k < 3; ++k) expect_vec(s.normals[s.triangles[t][k]], {0, 0, 1});
    }
    expect_vec(s.bounds_min, {-1, 0, 0});
  }
}

TEST(Loader, SingularTransformGivesFlatNormalsOrDegenerates) {
  // scale z = 0 keeps the z = 0 quad intact (no inverse-transpose: flat normals instead of NaN);
  // scale y = 0 collapses it to a line: both triangles are dropped as degenerate.
  Doc d;
  d.mesh({quad_prim(d)});
  d.node("\"mesh\":0,\"scale\":[1,1,0]");
  d.node("\"mesh\":0,\"scale\":[1,0,1]");
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 2u);
  EXPECT_EQ(s.degenerate_triangles, 2u);
  for (size_t t = 0; t < 2; ++t)
    for (int k = 0; k < 3; ++k) expect_vec(s.normals[s.triangles[t][k]], {0, 0, 1});
}

TEST(Loader, FlatNormalsWhenNormalMissing) {
  // A tetrahedron corner: three faces sharing the apex, no NORMAL → unwelded, one normal per face.
  const std::vector<float> p = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  Doc d;
  const int pos = d.vec3(p);
  d.mesh({Doc::prim(pos, -1, d.indices({0, 2, 1, 0, 1, 3, 0, 3, 2}))});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  ASSERT_EQ(s.triangles.size(), 3u);
  EXPECT_EQ(s.positions.size(), 9u);
  ASSERT_EQ(s.normals.size(), 9u);
  const glm::vec3 expected[3] = {{0, 0, -1}, {0, -1, 0}, {-1, 0, 0}};
  for (size_t t = 0; t < 3; ++t) {
    expect_vec(face_normal(s, t), expected[t]);
    for (int k = 0; k < 3; ++k) expect_vec(s.normals[s.triangles[t][k]], expected[t]);
  }
}

TEST(Loader, ZeroNormalReplacedByFaceNormal) {
  Doc d;
  std::vector<float> n = kQuadNormals;
  n[3 * 1 + 2] = 0.0f;  // vertex 1: (0,0,0)
  const int pos = d.vec3(kQuad), nrm = d.vec3(n);
  d.mesh({Doc::prim(pos, nrm, d.indices(kQuadIndices))});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  expect_vec(s.normals[1], {0, 0, 1});
}

TEST(Loader, DegenerateTriangleDropped) {
  const std::vector<float> p = {0, 0, 0, 1, 0, 0, 1, 1, 0, 2, 0, 0};
  Doc d;
  // Triangle 1 is collinear, triangle 2 repeats a vertex.
  const int pos = d.vec3(p);
  d.mesh({Doc::prim(pos, -1, d.indices({0, 1, 2, 0, 1, 3, 2, 2, 1}))});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  EXPECT_EQ(s.triangles.size(), 1u);
  EXPECT_EQ(s.degenerate_triangles, 2u);
  EXPECT_EQ(s.triangle_materials.size(), 1u);
}

TEST(Loader, PointsAndLinesSkippedWithWarning) {
  Doc d;
  const int pos = d.vec3(kQuad);
  const int idx = d.indices(kQuadIndices);
  d.mesh({Doc::prim(pos, -1, -1, 0), Doc::prim(pos, -1, -1, 1), Doc::prim(pos, -1, idx)});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  EXPECT_EQ(s.triangles.size(), 2u);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("2 point/line"), std::string::npos) << s.warnings[0];
}

TEST(Loader, GlbMatchesJson) {
  Doc d;
  d.mesh({quad_prim(d)});
  d.node("\"mesh\":0,\"translation\":[0,1,0]");
  const std::vector<uint8_t> glb = d.glb();
  const Scene a = clpt::load_gltf_memory(glb.data(), glb.size(), "", "test.glb");
  const Scene b = load(d.json());
  ASSERT_EQ(a.triangles.size(), 2u);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.positions, b.positions);
}

// ---- Camera, sun, materials ----

TEST(Loader, CameraFromNode) {
  Doc d;
  d.mesh({quad_prim(d, false)});
  d.node("\"mesh\":0");
  d.cameras.push_back(
      "{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.5,\"aspectRatio\":1.5,\"znear\":0.1}}");
  // A scaled parent: the camera basis must stay unit. Child rotated 90° about +Y looks down −X.
  const float h = std::sqrt(0.5f);
  std::ostringstream child;
  child.precision(9);
  child << "\"camera\":0,\"translation\":[1,2,3],\"rotation\":[0," << h << ",0," << h << "]";
  d.node("\"scale\":[3,3,3],\"children\":[2]");
  d.node(child.str(), false);
  const Scene s = load(d.json());
  ASSERT_TRUE(s.has_camera);
  expect_vec(s.camera.position, {3, 6, 9}, 1e-5f);
  expect_vec(s.camera.forward, {-1, 0, 0});
  expect_vec(s.camera.up, {0, 1, 0});
  EXPECT_EQ(s.camera.projection, clpt::Projection::Perspective);
  EXPECT_FLOAT_EQ(s.camera.yfov, 0.5f);
  EXPECT_FLOAT_EQ(s.camera.aspect_ratio, 1.5f);
}

TEST(Loader, OrthographicCamera) {
  Doc d;
  d.mesh({quad_prim(d, false)});
  d.node("\"mesh\":0");
  d.cameras.push_back("{\"type\":\"orthographic\",\"orthographic\":{\"xmag\":4,\"ymag\":2,"
                      "\"znear\":0.1,\"zfar\":10}}");
  d.node("\"camera\":0");
  const Scene s = load(d.json());
  ASSERT_TRUE(s.has_camera);
  EXPECT_EQ(s.camera.projection, clpt::Projection::Orthographic);
  EXPECT_FLOAT_EQ(s.camera.ymag, 2.0f);
}

TEST(Loader, DefaultCameraFramesBounds) {
  Doc d;
  d.mesh({quad_prim(d, false)});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  EXPECT_FALSE(s.has_camera);
  const glm::vec3 centre(0.5f, 0.5f, 0.0f);
  const glm::vec3 to_centre = centre - s.camera.position;
  expect_vec(glm::normalize(to_centre), s.camera.forward);
  EXPECT_NEAR(glm::length(s.camera.forward), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(s.camera.forward, s.camera.up), 0.0f, 1e-6f);
  EXPECT_GT(s.camera.position.z, centre.z);  // from +Z …
  EXPECT_GT(s.camera.position.y, centre.y);  // … slightly above
  EXPECT_NEAR(s.camera.yfov, 40.0f * 3.14159265f / 180.0f, 1e-6f);
  // The bounding sphere (radius half-diagonal × 1.05) is tangent to the view cone.
  const float radius = 0.5f * std::sqrt(2.0f) * 1.05f;
  EXPECT_NEAR(glm::length(to_centre), radius / std::sin(0.5f * s.camera.yfov), 1e-4f);
}

TEST(Loader, SunFromDirectionalLight) {
  Doc d;
  d.mesh({quad_prim(d, false)});
  d.node("\"mesh\":0");
  d.lights.push_back("{\"type\":\"directional\",\"color\":[0.5,1,1],\"intensity\":4}");
  d.lights.push_back("{\"type\":\"point\"}");
  // −90° about X: local −Z (travel direction) becomes −Y, so the sun is straight up.
  const float h = std::sqrt(0.5f);
  std::ostringstream sun;
  sun.precision(9);
  sun << "\"rotation\":[" << -h << ",0,0," << h << "],\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}";
  d.node(sun.str());
  d.node("\"extensions\":{\"KHR_lights_punctual\":{\"light\":1}}");
  const Scene s = load(d.json());
  ASSERT_TRUE(s.has_sun);
  expect_vec(s.sun.direction, {0, 1, 0});
  expect_vec(s.sun.irradiance, {2, 4, 4});
  // The point light is loaded as a punctual light (no longer skipped with a warning).
  EXPECT_TRUE(s.warnings.empty());
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_FALSE(s.lights[0].spot);
}

TEST(Loader, MaterialsAndEmissiveStrength) {
  Doc d;
  d.materials.push_back(
      "{\"name\":\"lamp\",\"doubleSided\":true,\"pbrMetallicRoughness\":{\"baseColorFactor\":"
      "[0.5,0.25,1,1],\"metallicFactor\":0,\"roughnessFactor\":0.3},\"emissiveFactor\":[1,0.5,0.25],"
      "\"extensions\":{\"KHR_materials_emissive_strength\":{\"emissiveStrength\":10}}}");
  d.materials.push_back("{\"emissiveFactor\":[0.5,0.5,0.5]}");
  const int pos = d.vec3(kQuad);
  const int first = d.indices({0, 1, 2}), second = d.indices({0, 2, 3});
  d.mesh({Doc::prim(pos, -1, first, -1, 0), Doc::prim(pos, -1, second, -1, 1),
          Doc::prim(pos, -1, second)});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  ASSERT_EQ(s.materials.size(), 3u);  // two from the file + the default
  const clpt::SceneMaterial& m = s.materials[0];
  EXPECT_EQ(m.name, "lamp");
  expect_vec(m.emission, {10, 5, 2.5});
  expect_vec(glm::vec3(m.base_color), {0.5, 0.25, 1});
  EXPECT_FLOAT_EQ(m.metallic, 0.0f);
  EXPECT_FLOAT_EQ(m.roughness, 0.3f);
  EXPECT_TRUE(m.double_sided);
  expect_vec(s.materials[1].emission, {0.5, 0.5, 0.5});  // strength defaults to 1
  EXPECT_EQ(s.triangle_materials, (std::vector<uint32_t>{0, 1, 2}));
}

// ---- Texture coordinates, colours, tangents ----

// A document with one 1×1 image and texture; `material` JSON is the file's only material.
void add_texture(Doc& d, const std::string& material) {
  const std::vector<uint8_t> px = {128, 128, 255};
  d.top += ",\"images\":[{\"uri\":\"" + clpt_test::data_uri("image/png", clpt_test::encode_png8(1, 1, 3, px)) +
           "\"}],\"textures\":[{\"source\":0}]";
  d.materials.push_back(material);
}

// The quad with extra attributes (JSON members after NORMAL, e.g. ",\"TEXCOORD_0\":3").
std::string quad_prim_with(Doc& d, const std::string& attributes, int material = 0) {
  const int pos = d.vec3(kQuad), nrm = d.vec3(kQuadNormals), idx = d.indices(kQuadIndices);
  return "{\"attributes\":{\"POSITION\":" + std::to_string(pos) + ",\"NORMAL\":" + std::to_string(nrm) +
         attributes + "},\"indices\":" + std::to_string(idx) + ",\"material\":" + std::to_string(material) + "}";
}

TEST(Loader, TexcoordsFloatAndNormalizedIntegers) {
  // The same UVs as float, normalized unsigned byte and normalized unsigned short; the material
  // samples set 0 and set 1, so both are loaded.
  const std::vector<float> uvf = {0, 1, 1, 1, 1, 0, 0, 0.5f};
  const std::vector<uint8_t> uvb = {0, 255, 255, 255, 255, 0, 0, 51};
  const std::vector<uint16_t> uvs = {0, 65535, 65535, 65535, 65535, 0, 0, 13107};
  const std::vector<float> expect = {0, 1, 1, 1, 1, 0, 0, 0.2f};
  for (int variant = 0; variant < 3; ++variant) {
    Doc d;
    add_texture(d, "{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0},"
                   "\"metallicRoughnessTexture\":{\"index\":0,\"texCoord\":1}}}");
    int uv0 = -1;
    if (variant == 0) uv0 = d.accessor(d.view(uvf.data(), 32), 5126, 4, "VEC2");
    if (variant == 1) uv0 = d.accessor(d.view(uvb.data(), 8), 5121, 4, "VEC2", 0, ",\"normalized\":true");
    if (variant == 2) uv0 = d.accessor(d.view(uvs.data(), 16), 5123, 4, "VEC2", 0, ",\"normalized\":true");
    const int uv1 = d.accessor(d.view(uvf.data(), 32), 5126, 4, "VEC2");
    d.mesh({quad_prim_with(d, ",\"TEXCOORD_0\":" + std::to_string(uv0) + ",\"TEXCOORD_1\":" + std::to_string(uv1))});
    d.node("\"mesh\":0");
    const Scene s = load(d.json());
    ASSERT_EQ(s.texcoords[0].size(), 4u) << variant;
    ASSERT_EQ(s.texcoords[1].size(), 4u) << variant;
    for (size_t v = 0; v < 4; ++v) {
      EXPECT_NEAR(s.texcoords[0][v].x, variant == 0 ? uvf[2 * v] : expect[2 * v], 1e-6f) << variant;
      EXPECT_NEAR(s.texcoords[0][v].y, variant == 0 ? uvf[2 * v + 1] : expect[2 * v + 1], 1e-6f) << variant;
      EXPECT_EQ(s.texcoords[1][v], glm::vec2(uvf[2 * v], uvf[2 * v + 1]));
    }
  }
}

TEST(Loader, TexcoordsLoadedOnlyWhenATextureUsesThem) {
  const std::vector<float> uvf = {0, 1, 1, 1, 1, 0, 0, 0};
  Doc d;
  d.materials.push_back("{}");
  const int uv = d.accessor(d.view(uvf.data(), 32), 5126, 4, "VEC2");
  d.mesh({quad_prim_with(d, ",\"TEXCOORD_0\":" + std::to_string(uv))});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  EXPECT_TRUE(s.texcoords[0].empty());
  EXPECT_TRUE(s.tangents.empty());
  EXPECT_TRUE(s.colors.empty());
}

TEST(Loader, TextureWithoutUvsWarns) {
  Doc d;
  add_texture(d, "{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}");
  d.mesh({quad_prim(d)});
  d.mesh({quad_prim(d)});
  d.meshes[0].insert(d.meshes[0].find("\"indices\""), "\"material\":0,");
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  ASSERT_EQ(s.texcoords[0].size(), 4u);
  EXPECT_EQ(s.texcoords[0][2], glm::vec2(0.0f));
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("TEXCOORD_0"), std::string::npos) << s.warnings[0];
}

TEST(Loader, ColorsVec3Vec4FloatAndNormalized) {
  const std::vector<float> c3 = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0.5f, 0.5f, 0.5f};
  const std::vector<uint8_t> c4b = {255, 0, 0, 255, 0, 255, 0, 128, 0, 0, 255, 0, 51, 51, 51, 255};
  const std::vector<uint16_t> c4s = {65535, 0, 0, 65535, 0, 65535, 0, 32768, 0, 0, 65535, 0,
                                     13107, 13107, 13107, 65535};
  const std::vector<float> c4f_bad = {1, 0, 0, 1, 0, 1, 0, 0.5f, 0, 0, 2, 0, 0.2f, 0.2f, 0.2f, 1};
  for (int variant = 0; variant < 4; ++variant) {
    Doc d;
    d.materials.push_back("{}");
    int c = -1;
    if (variant == 0) c = d.accessor(d.view(c3.data(), 48), 5126, 4, "VEC3");
    if (variant == 1) c = d.accessor(d.view(c4b.data(), 16), 5121, 4, "VEC4", 0, ",\"normalized\":true");
    if (variant == 2) c = d.accessor(d.view(c4s.data(), 32), 5123, 4, "VEC4", 0, ",\"normalized\":true");
    if (variant == 3) c = d.accessor(d.view(c4f_bad.data(), 64), 5126, 4, "VEC4");
    d.mesh({quad_prim_with(d, ",\"COLOR_0\":" + std::to_string(c))});
    d.node("\"mesh\":0");
    const Scene s = load(d.json());
    ASSERT_EQ(s.colors.size(), 4u) << variant;
    EXPECT_EQ(s.colors[0], glm::vec4(1, 0, 0, 1)) << variant;
    if (variant == 0) {
      EXPECT_EQ(s.colors[3], glm::vec4(0.5f, 0.5f, 0.5f, 1.0f));  // VEC3: alpha 1
    } else {
      EXPECT_NEAR(s.colors[1].w, 0.5f, 2e-3f) << variant;
      EXPECT_NEAR(s.colors[3].x, 0.2f, 1e-6f) << variant;
      EXPECT_EQ(s.colors[2], glm::vec4(0, 0, 1, 0)) << variant;  // float 2 is clamped to 1
    }
  }
}

TEST(Loader, AttributeErrorsNameTheAccessor) {
  const std::vector<float> uv3 = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  Doc d;
  add_texture(d, "{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}");
  const int bad = d.accessor(d.view(uv3.data(), 48), 5126, 4, "VEC3");
  d.mesh({quad_prim_with(d, ",\"TEXCOORD_0\":" + std::to_string(bad))});
  d.node("\"mesh\":0");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_INVALID_SCENE, "meshes[0].primitives[0].attributes.TEXCOORD_0", "VEC3 is not a valid type");

  const std::vector<float> nan_uv = {0, 0, 1, 0, std::nanf(""), 1, 0, 1};
  Doc d2;
  add_texture(d2, "{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}");
  const int nuv = d2.accessor(d2.view(nan_uv.data(), 32), 5126, 4, "VEC2");
  d2.mesh({quad_prim_with(d2, ",\"TEXCOORD_0\":" + std::to_string(nuv))});
  d2.node("\"mesh\":0");
  const clpt::Error e2 = load_error(d2.json());
  EXPECT_ERROR(e2, CLPT_ERROR_INVALID_SCENE, "TEXCOORD_0", "element 2 is NaN");
}

const char* kNormalMapped = "{\"normalTexture\":{\"index\":0}}";

TEST(Loader, TangentsFromTheFileFollowTheTransform) {
  // TANGENT +X with w = −1; a second instance mirrored in x flips both the direction and w.
  const std::vector<float> uvf = {0, 1, 1, 1, 1, 0, 0, 0};
  const std::vector<float> tan = {1, 0, 0, -1, 1, 0, 0, -1, 1, 0, 0, -1, 2, 0, 0, -1};  // not unit
  Doc d;
  add_texture(d, kNormalMapped);
  const int uv = d.accessor(d.view(uvf.data(), 32), 5126, 4, "VEC2");
  const int t = d.accessor(d.view(tan.data(), 64), 5126, 4, "VEC4");
  d.mesh({quad_prim_with(d, ",\"TEXCOORD_0\":" + std::to_string(uv) + ",\"TANGENT\":" + std::to_string(t))});
  d.node("\"mesh\":0");
  d.node("\"mesh\":0,\"scale\":[-1,1,1]");
  const Scene s = load(d.json());
  ASSERT_EQ(s.tangents.size(), 8u);
  EXPECT_EQ(s.generated_tangents, 0u);
  for (size_t v = 0; v < 4; ++v) {
    expect_vec(glm::vec3(s.tangents[v]), {1, 0, 0});
    EXPECT_EQ(s.tangents[v].w, -1.0f);
    expect_vec(glm::vec3(s.tangents[4 + v]), {-1, 0, 0});
    EXPECT_EQ(s.tangents[4 + v].w, 1.0f);
  }
}

TEST(Loader, TangentsGeneratedFromUvs) {
  // Standard layout (u right, v down the image = −y): T = +X, w = +1. Mirrored in u: T = −X and
  // w = −1, so the bitangent cross(N, T)·w is still the image's up (+Y).
  for (int mirrored = 0; mirrored < 2; ++mirrored) {
    const std::vector<float> uvf = mirrored ? std::vector<float>{1, 1, 0, 1, 0, 0, 1, 0}
                                            : std::vector<float>{0, 1, 1, 1, 1, 0, 0, 0};
    Doc d;
    add_texture(d, kNormalMapped);
    const int uv = d.accessor(d.view(uvf.data(), 32), 5126, 4, "VEC2");
    d.mesh({quad_prim_with(d, ",\"TEXCOORD_0\":" + std::to_string(uv))});
    d.node("\"mesh\":0");
    const Scene s = load(d.json());
    ASSERT_EQ(s.tangents.size(), 4u);
    EXPECT_EQ(s.generated_tangents, 4u);
    for (const glm::vec4& t : s.tangents) {
      expect_vec(glm::vec3(t), {mirrored ? -1.0f : 1.0f, 0, 0});
      EXPECT_EQ(t.w, mirrored ? -1.0f : 1.0f);
      const glm::vec3 b = glm::cross(glm::vec3(0, 0, 1), glm::vec3(t)) * t.w;
      expect_vec(b, {0, 1, 0});
    }
  }
}

TEST(Loader, GeneratedTangentsSplitMirroredSeamsAndSurviveDegenerateUvs) {
  // Two quads side by side sharing the edge x = 1: the right one's UVs mirror the left's.
  const std::vector<float> pos = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 0, 0, 2, 1, 0};
  const std::vector<float> nrm = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  const std::vector<float> uvf = {0, 1, 1, 1, 1, 0, 0, 0, 0, 1, 0, 0};
  const std::vector<uint32_t> idx = {0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2};
  Doc d;
  add_texture(d, kNormalMapped);
  const int p = d.vec3(pos), n = d.vec3(nrm);
  const int uv = d.accessor(d.view(uvf.data(), uvf.size() * 4), 5126, 6, "VEC2");
  const int ix = d.indices(idx);
  d.mesh({"{\"attributes\":{\"POSITION\":" + std::to_string(p) + ",\"NORMAL\":" + std::to_string(n) +
          ",\"TEXCOORD_0\":" + std::to_string(uv) + "},\"indices\":" + std::to_string(ix) + ",\"material\":0}"});
  d.node("\"mesh\":0");
  const Scene s = load(d.json());
  ASSERT_EQ(s.positions.size(), 8u) << "the two seam vertices are split";
  ASSERT_EQ(s.triangles.size(), 4u);
  for (size_t t = 0; t < 4; ++t) {
    const float want = t < 2 ? 1.0f : -1.0f;
    for (int k = 0; k < 3; ++k) {
      const glm::vec4 tan = s.tangents[s.triangles[t][k]];
      EXPECT_EQ(tan.w, want) << t;
      expect_vec(glm::vec3(tan), {want, 0, 0});
    }
  }
  // All-zero UVs: no UV frame anywhere; tangents are still unit and perpendicular to the normal.
  const std::vector<float> zero(8, 0.0f);
  Doc z;
  add_texture(z, kNormalMapped);
  const int zuv = z.accessor(z.view(zero.data(), 32), 5126, 4, "VEC2");
  z.mesh({quad_prim_with(z, ",\"TEXCOORD_0\":" + std::to_string(zuv))});
  z.node("\"mesh\":0");
  const Scene sz = load(z.json());
  ASSERT_EQ(sz.tangents.size(), 4u);
  for (const glm::vec4& t : sz.tangents) {
    EXPECT_NEAR(glm::length(glm::vec3(t)), 1.0f, 1e-5f);
    EXPECT_NEAR(t.z, 0.0f, 1e-5f);
  }
}

// ---- Errors ----

TEST(LoaderErrors, MissingFile) {
  const std::string path = std::string(CLPT_TEST_OUTPUT_DIR) + "/no_such_scene.gltf";
  try {
    clpt::load_gltf_file(path);
    FAIL() << "expected an error";
  } catch (const clpt::Error& e) {
    EXPECT_ERROR(e, CLPT_ERROR_IO, path.c_str());
  }
}

TEST(LoaderErrors, MissingExternalBuffer) {
  const std::string json =
      "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":48,\"uri\":\"gone.bin\"}]}";
  std::filesystem::create_directories(CLPT_TEST_OUTPUT_DIR);
  const std::string path = std::string(CLPT_TEST_OUTPUT_DIR) + "/missing_buffer.gltf";
  std::ofstream(path) << json;
  try {
    clpt::load_gltf_file(path);
    FAIL() << "expected an error";
  } catch (const clpt::Error& e) {
    EXPECT_ERROR(e, CLPT_ERROR_IO, "missing_buffer.gltf", "gone.bin");
  }
}

TEST(LoaderErrors, TruncatedGlb) {
  Doc d;
  d.mesh({quad_prim(d)});
  d.node("\"mesh\":0");
  const std::vector<uint8_t> glb = d.glb();
  std::filesystem::create_directories(CLPT_TEST_OUTPUT_DIR);
  const std::string path = std::string(CLPT_TEST_OUTPUT_DIR) + "/truncated_quad.glb";
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(glb.data()),
                                              std::streamsize(glb.size() / 2));
  try {
    clpt::load_gltf_file(path);
    FAIL() << "expected an error";
  } catch (const clpt::Error& e) {
    EXPECT_ERROR(e, CLPT_ERROR_PARSE, "truncated_quad.glb");
  }
}

TEST(LoaderErrors, MalformedJson) {
  const clpt::Error e = load_error("{\"asset\":{\"version\":\"2.0\"}, nodes: [", "broken.gltf");
  EXPECT_ERROR(e, CLPT_ERROR_PARSE, "broken.gltf");
}

TEST(LoaderErrors, UnsupportedRequiredExtension) {
  Doc d;
  d.top = ",\"extensionsUsed\":[\"KHR_draco_mesh_compression\"],"
          "\"extensionsRequired\":[\"KHR_draco_mesh_compression\"]";
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_UNSUPPORTED, "test.gltf", "KHR_draco_mesh_compression");
}

TEST(LoaderErrors, NanPosition) {
  Doc d;
  std::vector<float> p = kQuad;
  p[3 * 2 + 1] = std::nanf("");
  d.mesh({Doc::prim(d.vec3(p))}, "Helmet");
  d.node("\"mesh\":0");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_INVALID_SCENE, "test.gltf", "meshes[0].primitives[0].attributes.POSITION = accessors[0]", "mesh 'Helmet'",
               "element 2");
}

TEST(LoaderErrors, IndexOutOfRange) {
  Doc d;
  const int pos = d.vec3(kQuad);
  d.mesh({Doc::prim(pos, -1, d.indices({0, 1, 4}))});
  d.node("\"mesh\":0");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_INVALID_SCENE, "meshes[0].primitives[0].indices = accessors[1]", "index 4", "4 vertices");
}

TEST(LoaderErrors, AccessorPastBufferView) {
  Doc d;
  const int view = d.view(kQuad.data(), kQuad.size() * 4);
  d.mesh({Doc::prim(d.accessor(view, 5126, 5, "VEC3"))});  // 5 × 12 bytes in a 48-byte view
  d.node("\"mesh\":0");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_INVALID_SCENE, "accessors[0]", "bufferViews[0]");
}

TEST(LoaderErrors, BufferViewPastBuffer) {
  Doc d;
  d.vec3(kQuad);
  d.views[0] = "{\"buffer\":0,\"byteOffset\":8,\"byteLength\":48}";
  d.mesh({Doc::prim(0)});
  d.node("\"mesh\":0");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_INVALID_SCENE, "bufferViews[0]", "exceeds buffers[0]");
}

TEST(LoaderErrors, UnsupportedComponentType) {
  Doc d;
  const std::vector<uint32_t> p(12, 1);
  d.mesh({Doc::prim(d.accessor(d.view(p.data(), 48), 5125, 4, "VEC3"))}, "Helmet");
  d.node("\"mesh\":0");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_INVALID_SCENE, "meshes[0].primitives[0].attributes.POSITION = accessors[0] (mesh 'Helmet')",
               "component type 5125");
}

TEST(LoaderErrors, NodeCycle) {
  Doc d;
  d.node("\"name\":\"a\",\"children\":[1]");
  d.node("\"name\":\"b\",\"children\":[0]", false);
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_PARSE, "nodes[0] 'a'", "cycle");
}

TEST(LoaderErrors, MaterialFactorOutOfRange) {
  Doc d;
  d.materials.push_back("{\"name\":\"shiny\",\"pbrMetallicRoughness\":{\"roughnessFactor\":2}}");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_INVALID_SCENE, "materials[0] 'shiny'", "roughnessFactor");
}

TEST(LoaderErrors, DanglingMeshReference) {
  Doc d;
  d.node("\"mesh\":3");
  const clpt::Error e = load_error(d.json());
  EXPECT_ERROR(e, CLPT_ERROR_PARSE, "nodes[0]", "meshes[3]");
}

// ---- Robustness: corrupted files fail with a clpt::Error or load a consistent scene ----

TEST(LoaderRobustness, MutatedGlbNeverCrashes) {
  Doc d;
  d.materials.push_back("{\"pbrMetallicRoughness\":{\"roughnessFactor\":0.5}}");
  const int pos = d.vec3(kQuad), nrm = d.vec3(kQuadNormals), idx = d.indices(kQuadIndices, 5123);
  const std::vector<float> strip = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
  const int spos = d.vec3(strip);
  d.mesh({Doc::prim(pos, nrm, idx, 4, 0), Doc::prim(spos, -1, -1, 5)});
  d.cameras.push_back("{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.7,\"znear\":0.1}}");
  d.lights.push_back("{\"type\":\"directional\",\"intensity\":2}");
  d.node("\"mesh\":0,\"translation\":[1,2,3],\"children\":[1]");
  d.node("\"mesh\":0,\"scale\":[-1,1,1],\"camera\":0,"
         "\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}", false);
  const std::vector<uint8_t> glb = d.glb();
  const size_t json_end = 20 + (d.json(true).size() + 3) / 4 * 4;
  ASSERT_NO_THROW(clpt::load_gltf_memory(glb.data(), glb.size(), "", "fuzz.glb"));

  // Digits in the JSON become other digits (counts, offsets, indices, factors change but stay
  // JSON); bytes in the BIN chunk become anything (NaN, huge indices).
  // CLPT_LOADER_FUZZ_ITERATIONS / _SEED run a longer search (e.g. under ASan) without an edit.
  const char* env_iterations = std::getenv("CLPT_LOADER_FUZZ_ITERATIONS");
  const char* env_seed = std::getenv("CLPT_LOADER_FUZZ_SEED");
  const int iterations = env_iterations ? std::atoi(env_iterations) : 4000;
  std::mt19937 rng(env_seed ? uint32_t(std::strtoul(env_seed, nullptr, 10)) : 20240611u);
  int loaded = 0, rejected = 0;
  for (int iteration = 0; iteration < iterations; ++iteration) {
    std::vector<uint8_t> g = glb;
    const int edits = 1 + int(rng() % 3);
    for (int k = 0; k < edits; ++k) {
      size_t at = rng() % g.size();
      if (at < json_end) {
        while (at < json_end && !(g[at] >= '0' && g[at] <= '9')) ++at;
        if (at < json_end) g[at] = uint8_t('0' + rng() % 10);
      } else {
        g[at] = uint8_t(rng());
      }
    }
    try {
      const Scene s = clpt::load_gltf_memory(g.data(), g.size(), "", "fuzz.glb");
      ++loaded;
      ASSERT_EQ(s.normals.size(), s.positions.size());
      ASSERT_EQ(s.triangle_materials.size(), s.triangles.size());
      for (size_t t = 0; t < s.triangles.size(); ++t) {
        for (int c = 0; c < 3; ++c) ASSERT_LT(s.triangles[t][c], s.positions.size());
        ASSERT_LT(s.triangle_materials[t], s.materials.size());
      }
      for (size_t v = 0; v < s.positions.size(); ++v) {
        ASSERT_TRUE(std::isfinite(s.positions[v].x + s.positions[v].y + s.positions[v].z));
        ASSERT_NEAR(glm::length(s.normals[v]), 1.0f, 1e-4f);
      }
    } catch (const clpt::Error& e) {
      ++rejected;
      ASSERT_NE(std::string(e.what()).find("fuzz.glb"), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(loaded, 0);
  EXPECT_GT(rejected, 0);
}

// ---- The built-in and the shared scenes ----

TEST(LoaderScenes, DefaultScene) {
  const Scene s = clpt::load_default_scene();
  EXPECT_EQ(s.triangles.size(), 38u);
  EXPECT_TRUE(s.has_camera);
  EXPECT_EQ(s.materials.size(), 4u);
  EXPECT_EQ(s.degenerate_triangles, 0u);
  EXPECT_NE(s.name.find("Cornell"), std::string::npos);
}

TEST(LoaderScenes, CornellBox) {
  const std::string path = shared_path("scenes/CornellBox/CornellBox.gltf");
  if (!exists(path)) GTEST_SKIP() << path << " not found";
  const Scene s = clpt::load_gltf_file(path);
  EXPECT_EQ(s.triangles.size(), 38u);
  EXPECT_TRUE(s.has_camera);
  ASSERT_EQ(s.materials.size(), 4u);
  bool found = false;
  for (const clpt::SceneMaterial& m : s.materials)
    if (m.emission != glm::vec3(0.0f)) {
      expect_vec(m.emission, glm::vec3(17.0f) * glm::vec3(1.0f, 0.70588f, 0.23529f), 1e-3f);
      found = true;
    }
  EXPECT_TRUE(found);
  EXPECT_EQ(s.normals.size(), s.positions.size());
}

TEST(LoaderScenes, DamagedHelmetWithCameraAndSun) {
  const std::string path = shared_path("scenes/DamagedHelmet/DamagedHelmet.cam.gltf");
  if (!exists(path)) GTEST_SKIP() << path << " not found";
  const Scene s = clpt::load_gltf_file(path);
  EXPECT_EQ(s.triangles.size(), 15452u);
  EXPECT_TRUE(s.has_camera);
  ASSERT_TRUE(s.has_sun);
  expect_vec(s.sun.direction, glm::normalize(glm::vec3(0.4f, 1.0f, 0.6f)), 1e-4f);
  expect_vec(s.sun.irradiance, {3, 3, 3});
  // Textures: four images decoded (albedo, metalRoughness, emissive, normal); the occlusion image
  // is referenced but neither decoded nor applied, and the only warning says so.
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("occlusionTexture: not applied"), std::string::npos) << s.warnings[0];
  ASSERT_EQ(s.images.size(), 5u);
  size_t decoded = 0;
  for (const clpt::SceneImage& im : s.images) decoded += im.width == 2048;
  EXPECT_EQ(decoded, 4u);
  const clpt::SceneMaterial& m = s.materials[0];
  EXPECT_TRUE(m.base_color_texture.valid() && m.metallic_roughness_texture.valid() &&
              m.normal_texture.valid() && m.emissive_texture.valid() && m.occlusion_texture.valid());
  EXPECT_EQ(s.texcoords[0].size(), s.positions.size());
  // No TANGENT in the file: generated for every vertex (seams split).
  EXPECT_EQ(s.tangents.size(), s.positions.size());
  EXPECT_EQ(s.generated_tangents, s.positions.size());
}

TEST(LoaderScenes, DamagedHelmetGrid) {
  const std::string path = shared_path("scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf");
  if (!exists(path)) GTEST_SKIP() << path << " not found";
  const auto t0 = std::chrono::steady_clock::now();
  const Scene s = clpt::load_gltf_file(path);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("DamagedHelmetGrid: %zu triangles loaded in %.3f s\n", s.triangles.size(), seconds);
  EXPECT_EQ(s.triangles.size(), 988928u);
  EXPECT_TRUE(s.has_camera);
  EXPECT_EQ(s.normals.size(), s.positions.size());
}

}  // namespace
