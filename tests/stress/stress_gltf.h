// glTF 2.0 documents for the stress renders, written in memory: meshes (positions, optional normals
// and UVs, indices), materials with every factor, an optional 2×2 base-colour texture, a camera
// node (translation + rotation, any yfov) and an optional directional light. Numbers are written
// with 17 significant digits, so a camera 1e7 units away is where the test put it (the shared
// tests/gltf_builder.h writes 6, too few for the scale sweep); the buffer is a base64 data: URI.
// The room of the scale sweep (a Cornell-like box) is built here too.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "stress_util.h"

namespace stress {

struct GltfMaterial {
  float base[4] = {0.73f, 0.73f, 0.73f, 1.0f};
  float metallic = 0.0f, roughness = 1.0f;
  float emissive[3] = {0, 0, 0};
  double emissive_strength = 1.0;
  bool double_sided = true;
  bool base_texture = false;  // sample the document's 2×2 texture (TEXCOORD_0)
};

struct GltfMesh {
  std::vector<float> positions;  // xyz…
  std::vector<float> normals;    // xyz… (empty: none; any values, the loader must cope)
  std::vector<float> uvs;        // uv… (empty: none)
  std::vector<uint32_t> indices;
  uint32_t material = 0;
};

struct GltfDoc {
  std::vector<GltfMesh> meshes;
  std::vector<GltfMaterial> materials;
  bool camera = true;
  double cam_pos[3] = {0, 0, 3};
  double cam_rot[4] = {0, 0, 0, 1};  // quaternion x, y, z, w; identity looks down −Z
  double yfov = 0.8;
  bool sun = false;
  double sun_rot[4] = {0, 0, 0, 1};  // the light travels along the node's −Z
  double sun_intensity = 1.0;

  std::string json() const;
};

namespace detail {

inline std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
inline std::string numf(float v) {  // floats: 9 digits round-trip exactly (accessor min/max)
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", double(v));
  return b;
}

inline std::string base64(const std::vector<uint8_t>& d) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string s;
  for (size_t i = 0; i < d.size(); i += 3) {
    uint32_t v = uint32_t(d[i]) << 16 | (i + 1 < d.size() ? uint32_t(d[i + 1]) << 8 : 0u) |
                 (i + 2 < d.size() ? uint32_t(d[i + 2]) : 0u);
    s += t[(v >> 18) & 63];
    s += t[(v >> 12) & 63];
    s += i + 1 < d.size() ? t[(v >> 6) & 63] : '=';
    s += i + 2 < d.size() ? t[v & 63] : '=';
  }
  return s;
}

inline uint32_t crc32(const uint8_t* p, size_t n, uint32_t c = 0xffffffffu) {
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c;
}

// A 2×2 RGBA8 PNG (zlib "stored" blocks: no compressor needed).
inline std::vector<uint8_t> tiny_png() {
  const uint8_t texels[2][8] = {{255, 255, 255, 255, 200, 40, 40, 255}, {40, 200, 40, 255, 40, 40, 200, 255}};
  std::vector<uint8_t> raw;
  for (const auto& row : texels) {
    raw.push_back(0);  // filter: none
    raw.insert(raw.end(), row, row + 8);
  }
  std::vector<uint8_t> z = {0x78, 0x01, 0x01, uint8_t(raw.size()), uint8_t(raw.size() >> 8), uint8_t(~raw.size()),
                            uint8_t(~raw.size() >> 8)};
  z.insert(z.end(), raw.begin(), raw.end());
  uint32_t a = 1, b = 0;
  for (uint8_t c : raw) a = (a + c) % 65521u, b = (b + a) % 65521u;
  const uint32_t adler = b << 16 | a;
  for (int s = 24; s >= 0; s -= 8) z.push_back(uint8_t(adler >> s));
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto chunk = [&](const char* type, const std::vector<uint8_t>& data) {
    for (int s = 24; s >= 0; s -= 8) png.push_back(uint8_t(data.size() >> s));
    std::vector<uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    png.insert(png.end(), body.begin(), body.end());
    const uint32_t crc = ~crc32(body.data(), body.size());
    for (int s = 24; s >= 0; s -= 8) png.push_back(uint8_t(crc >> s));
  };
  chunk("IHDR", {0, 0, 0, 2, 0, 0, 0, 2, 8, 6, 0, 0, 0});
  chunk("IDAT", z);
  chunk("IEND", {});
  return png;
}

}  // namespace detail

inline std::string GltfDoc::json() const {
  using detail::num;
  std::vector<uint8_t> buf;
  std::string views, accessors, meshes_js, nodes, scene_nodes;
  int view_n = 0, acc_n = 0, node_n = 0;
  auto add_view = [&](const void* data, size_t bytes, int target) {
    const size_t off = buf.size();
    buf.resize(off + bytes);
    if (bytes) std::memcpy(buf.data() + off, data, bytes);
    while (buf.size() % 4) buf.push_back(0);
    views += std::string(view_n ? "," : "") + "{\"buffer\":0,\"byteOffset\":" + std::to_string(off) +
             ",\"byteLength\":" + std::to_string(bytes) + (target ? ",\"target\":" + std::to_string(target) : "") + "}";
    return view_n++;
  };
  auto add_accessor = [&](int view, int component, size_t count, const char* type, const std::string& extra) {
    accessors += std::string(acc_n ? "," : "") + "{\"bufferView\":" + std::to_string(view) +
                 ",\"componentType\":" + std::to_string(component) + ",\"count\":" + std::to_string(count) +
                 ",\"type\":\"" + type + "\"" + extra + "}";
    return acc_n++;
  };
  for (size_t m = 0; m < meshes.size(); ++m) {
    const GltfMesh& me = meshes[m];
    float mn[3] = {INFINITY, INFINITY, INFINITY}, mx[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < me.positions.size(); ++i) {
      if (!std::isfinite(me.positions[i])) continue;  // JSON has no Inf/NaN; the loader must find it
      mn[i % 3] = std::fmin(mn[i % 3], me.positions[i]);
      mx[i % 3] = std::fmax(mx[i % 3], me.positions[i]);
    }
    std::string bounds = ",\"min\":[" + detail::numf(mn[0]) + "," + detail::numf(mn[1]) + "," + detail::numf(mn[2]) +
                         "],\"max\":[" + detail::numf(mx[0]) + "," + detail::numf(mx[1]) + "," + detail::numf(mx[2]) + "]";
    int pa = add_accessor(add_view(me.positions.data(), me.positions.size() * 4, 34962), 5126, me.positions.size() / 3,
                          "VEC3", bounds);
    std::string attrs = "\"POSITION\":" + std::to_string(pa);
    if (!me.normals.empty())
      attrs += ",\"NORMAL\":" + std::to_string(add_accessor(add_view(me.normals.data(), me.normals.size() * 4, 34962),
                                                            5126, me.normals.size() / 3, "VEC3", ""));
    if (!me.uvs.empty())
      attrs += ",\"TEXCOORD_0\":" + std::to_string(add_accessor(add_view(me.uvs.data(), me.uvs.size() * 4, 34962),
                                                                5126, me.uvs.size() / 2, "VEC2", ""));
    int ia = add_accessor(add_view(me.indices.data(), me.indices.size() * 4, 34963), 5125, me.indices.size(), "SCALAR", "");
    meshes_js += std::string(m ? "," : "") + "{\"primitives\":[{\"attributes\":{" + attrs +
                 "},\"indices\":" + std::to_string(ia) + ",\"material\":" + std::to_string(me.material) + "}]}";
    nodes += std::string(node_n ? "," : "") + "{\"mesh\":" + std::to_string(m) + "}";
    scene_nodes += std::string(node_n ? "," : "") + std::to_string(node_n);
    ++node_n;
  }
  bool textured = false;
  for (const GltfMaterial& g : materials) textured = textured || g.base_texture;
  std::string images;
  if (textured) {
    std::vector<uint8_t> png = detail::tiny_png();
    int v = add_view(png.data(), png.size(), 0);
    images = ",\"images\":[{\"bufferView\":" + std::to_string(v) +
             ",\"mimeType\":\"image/png\"}],\"textures\":[{\"source\":0}]";
  }
  if (camera) {
    nodes += std::string(node_n ? "," : "") + "{\"camera\":0,\"translation\":[" + num(cam_pos[0]) + "," +
             num(cam_pos[1]) + "," + num(cam_pos[2]) + "],\"rotation\":[" + num(cam_rot[0]) + "," + num(cam_rot[1]) +
             "," + num(cam_rot[2]) + "," + num(cam_rot[3]) + "]}";
    scene_nodes += std::string(node_n ? "," : "") + std::to_string(node_n);
    ++node_n;
  }
  if (sun) {
    nodes += std::string(node_n ? "," : "") + "{\"rotation\":[" + num(sun_rot[0]) + "," + num(sun_rot[1]) + "," +
             num(sun_rot[2]) + "," + num(sun_rot[3]) + "],\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}}";
    scene_nodes += std::string(node_n ? "," : "") + std::to_string(node_n);
    ++node_n;
  }
  std::string mats;
  for (size_t i = 0; i < materials.size(); ++i) {
    const GltfMaterial& g = materials[i];
    mats += std::string(i ? "," : "") + "{\"doubleSided\":" + (g.double_sided ? "true" : "false") +
            ",\"pbrMetallicRoughness\":{\"baseColorFactor\":[" + num(g.base[0]) + "," + num(g.base[1]) + "," +
            num(g.base[2]) + "," + num(g.base[3]) + "],\"metallicFactor\":" + num(g.metallic) +
            ",\"roughnessFactor\":" + num(g.roughness) + (g.base_texture ? ",\"baseColorTexture\":{\"index\":0}" : "") +
            "},\"emissiveFactor\":[" + num(g.emissive[0]) + "," + num(g.emissive[1]) + "," + num(g.emissive[2]) +
            "],\"extensions\":{\"KHR_materials_emissive_strength\":{\"emissiveStrength\":" + num(g.emissive_strength) +
            "}}}";
  }
  std::string js = "{\"asset\":{\"version\":\"2.0\"},\"extensionsUsed\":[\"KHR_materials_emissive_strength\"";
  js += std::string(sun ? ",\"KHR_lights_punctual\"" : "") + "],\"scene\":0,\"scenes\":[{\"nodes\":[" + scene_nodes +
        "]}],\"nodes\":[" + nodes + "],\"meshes\":[" + meshes_js + "],\"materials\":[" + mats + "],\"accessors\":[" +
        accessors + "],\"bufferViews\":[" + views + "]" + images + ",\"buffers\":[{\"byteLength\":" +
        std::to_string(buf.size()) + ",\"uri\":\"data:application/octet-stream;base64," + detail::base64(buf) + "\"}]";
  if (camera)
    js += ",\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":" + num(yfov) + ",\"znear\":" +
          num(1e-6) + "}}]";
  if (sun)
    js += ",\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":\"directional\",\"intensity\":" +
          num(sun_intensity) + "}]}}";
  return js + "}";
}

// ---- Geometry helpers (unit-scale, double; `place` maps into the world) ----
struct Transform {
  double scale = 1.0;
  glm::dvec3 offset{0.0};
  glm::vec3 apply(const glm::dvec3& x) const { return glm::vec3(scale * x + offset); }
};

inline void push_vertex(GltfMesh* m, const Transform& tr, const glm::dvec3& p) {
  glm::vec3 w = tr.apply(p);
  m->positions.insert(m->positions.end(), {w.x, w.y, w.z});
}

// A quad a, b, c, d (counter-clockwise seen from its front) as two triangles.
inline void push_quad(GltfMesh* m, const Transform& tr, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                      const glm::dvec3& d) {
  uint32_t base = uint32_t(m->positions.size() / 3);
  for (const glm::dvec3& p : {a, b, c, d}) push_vertex(m, tr, p);
  m->indices.insert(m->indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

// The closed UV sphere of stress_util.h, with smooth (unit) normals.
inline GltfMesh sphere_mesh(const Transform& tr, const glm::dvec3& centre, double radius, int rings, int segments,
                            uint32_t material) {
  MeshD s = uv_sphere(rings, segments);
  GltfMesh m;
  m.material = material;
  for (const glm::dvec3& p : s.p) {
    push_vertex(&m, tr, centre + radius * p);
    m.normals.insert(m.normals.end(), {float(p.x), float(p.y), float(p.z)});
  }
  for (const glm::uvec3& t : s.tri) m.indices.insert(m.indices.end(), {t.x, t.y, t.z});
  return m;
}

// A box (flat shaded: no NORMAL) of half size h, rotated by `angle` about +Y, centred at c.
inline GltfMesh box_mesh(const Transform& tr, const glm::dvec3& c, double h, double angle, uint32_t material) {
  MeshD cb = cube();
  GltfMesh m;
  m.material = material;
  const double co = std::cos(angle), si = std::sin(angle);
  for (const glm::dvec3& p : cb.p) push_vertex(&m, tr, c + h * glm::dvec3(co * p.x + si * p.z, p.y, -si * p.x + co * p.z));
  for (const glm::uvec3& t : cb.tri) m.indices.insert(m.indices.end(), {t.x, t.y, t.z});
  return m;
}

// The scale sweep's room: a closed box [-1, 1]³ (white floor, ceiling, back and front walls, red
// left, green right), a ceiling light (0.7 × 0.7, facing down, 2 cm below the ceiling), a glossy
// sphere hovering 2 cm above the floor and a flat-shaded box standing on it; the camera inside near
// the front wall. Every position and the camera are scale·x + offset.
inline GltfDoc room(const Transform& tr) {
  GltfDoc doc;
  doc.materials.resize(6);
  doc.materials[1].base[0] = 0.65f, doc.materials[1].base[1] = 0.05f, doc.materials[1].base[2] = 0.05f;
  doc.materials[2].base[0] = 0.12f, doc.materials[2].base[1] = 0.45f, doc.materials[2].base[2] = 0.15f;
  GltfMaterial& light = doc.materials[3];
  light.base[0] = light.base[1] = light.base[2] = 0.0f;
  light.emissive[0] = 1.0f, light.emissive[1] = 0.85f, light.emissive[2] = 0.6f;
  light.emissive_strength = 12.0;
  light.double_sided = false;
  doc.materials[4].roughness = 0.25f;  // the sphere: glossy plastic
  GltfMesh white, red, green, lamp;
  white.material = 0, red.material = 1, green.material = 2, lamp.material = 3;
  using V = glm::dvec3;
  push_quad(&white, tr, V(-1, -1, -1), V(1, -1, -1), V(1, -1, 1), V(-1, -1, 1));   // floor
  push_quad(&white, tr, V(-1, 1, -1), V(-1, 1, 1), V(1, 1, 1), V(1, 1, -1));       // ceiling
  push_quad(&white, tr, V(-1, -1, -1), V(-1, 1, -1), V(1, 1, -1), V(1, -1, -1));   // back
  push_quad(&white, tr, V(-1, -1, 1), V(1, -1, 1), V(1, 1, 1), V(-1, 1, 1));       // front
  push_quad(&red, tr, V(-1, -1, -1), V(-1, -1, 1), V(-1, 1, 1), V(-1, 1, -1));     // left
  push_quad(&green, tr, V(1, -1, -1), V(1, 1, -1), V(1, 1, 1), V(1, -1, 1));       // right
  push_quad(&lamp, tr, V(-0.35, 0.98, -0.35), V(0.35, 0.98, -0.35), V(0.35, 0.98, 0.35), V(-0.35, 0.98, 0.35));
  doc.meshes = {white, red, green, lamp};
  doc.meshes.push_back(sphere_mesh(tr, V(-0.35, -0.6, -0.3), 0.38, 24, 48, 4));
  doc.meshes.push_back(box_mesh(tr, V(0.4, -0.75, 0.1), 0.25, 0.35, 5));
  const glm::dvec3 cam = tr.scale * V(0, 0, 0.9) + tr.offset;
  doc.cam_pos[0] = cam.x, doc.cam_pos[1] = cam.y, doc.cam_pos[2] = cam.z;
  doc.yfov = 1.1;
  return doc;
}

}  // namespace stress
