// Builds small glTF 2.0 documents in memory for tests: meshes from positions/normals/indices (and
// optionally UVs, COLOR_0, TANGENT) with one material each, materials with textures (images as
// data: URIs, samplers, KHR_texture_transform), a perspective camera, an optional directional
// light. The buffer is inlined as a base64 data: URI, so the document is self-contained.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

namespace clpt_test {

struct GltfMaterial {
  float base[4] = {1, 1, 1, 1};
  float metallic = 0.0f, roughness = 1.0f;
  float emissive[3] = {0, 0, 0};
  float emissive_strength = 1.0f;
  bool double_sided = true;
  std::string alpha_mode;        // "" = not written (OPAQUE)
  float alpha_cutoff = -1.0f;    // < 0 = not written (0.5)
  // Textures: index into GltfBuilder::textures, -1 = none. *_info is extra JSON members of the
  // textureInfo object, e.g. ",\"texCoord\":1" or a KHR_texture_transform extension.
  int base_texture = -1, mr_texture = -1, normal_texture = -1, emissive_texture = -1,
      occlusion_texture = -1;
  std::string base_info, mr_info, normal_info, emissive_info;
  float normal_scale = 1.0f;
};

struct GltfMesh {
  std::vector<float> positions;  // xyz…
  std::vector<float> normals;    // xyz… (may be empty)
  std::vector<float> uvs, uvs1;  // TEXCOORD_0 / _1: uv… (may be empty)
  std::vector<float> colors;     // COLOR_0 (may be empty), color_comps floats a vertex
  int color_comps = 4;
  std::vector<float> tangents;   // TANGENT xyzw… (may be empty)
  std::vector<uint32_t> indices;
  uint32_t material = 0;
};

struct GltfTexture {
  int image = 0;
  int sampler = -1;
};

class GltfBuilder {
 public:
  std::vector<GltfMesh> meshes;
  std::vector<GltfMaterial> materials;
  std::vector<std::string> image_uris;  // data: URIs or file names
  std::vector<GltfTexture> textures;
  std::vector<std::string> samplers;    // JSON objects, e.g. {"wrapS":33071}
  std::vector<std::string> extensions_used;
  bool camera = false;
  float cam_pos[3] = {0, 0, 3}, cam_yfov = 0.7f;  // looks down −Z
  float cam_rot_x = 0.0f;  // rotation about +X (radians) of the camera node (positive: looks up)
  bool sun = false;
  float sun_rot_x = 0.0f;  // rotation about +X (radians) of the light node; the light travels −Z
  float sun_intensity = 1.0f;

  std::string json() const {
    view_n_ = 0;
    std::vector<uint8_t> buf;
    std::ostringstream acc, views, meshes_js, nodes, scene_nodes;
    int acc_n = 0, node_n = 0;
    auto add_view = [&](const void* data, size_t bytes, int target) {
      size_t off = buf.size();
      buf.resize(off + bytes);
      std::memcpy(buf.data() + off, data, bytes);
      while (buf.size() % 4) buf.push_back(0);
      views << (views.tellp() > 0 ? "," : "") << "{\"buffer\":0,\"byteOffset\":" << off
            << ",\"byteLength\":" << bytes << ",\"target\":" << target << "}";
      return view_n_++;
    };
    for (size_t m = 0; m < meshes.size(); ++m) {
      const GltfMesh& me = meshes[m];
      float mn[3] = {1e30f, 1e30f, 1e30f}, mx[3] = {-1e30f, -1e30f, -1e30f};
      for (size_t i = 0; i < me.positions.size(); ++i) {
        mn[i % 3] = std::fmin(mn[i % 3], me.positions[i]);
        mx[i % 3] = std::fmax(mx[i % 3], me.positions[i]);
      }
      int pv = add_view(me.positions.data(), me.positions.size() * 4, 34962);
      acc << (acc_n ? "," : "") << "{\"bufferView\":" << pv << ",\"componentType\":5126,\"count\":"
          << me.positions.size() / 3 << ",\"type\":\"VEC3\",\"min\":[" << mn[0] << "," << mn[1] << ","
          << mn[2] << "],\"max\":[" << mx[0] << "," << mx[1] << "," << mx[2] << "]}";
      int pa = acc_n++, na = -1;
      if (!me.normals.empty()) {
        int nv = add_view(me.normals.data(), me.normals.size() * 4, 34962);
        acc << ",{\"bufferView\":" << nv << ",\"componentType\":5126,\"count\":" << me.normals.size() / 3
            << ",\"type\":\"VEC3\"}";
        na = acc_n++;
      }
      auto float_attr = [&](const std::vector<float>& v, int comps) {
        if (v.empty()) return -1;
        int view = add_view(v.data(), v.size() * 4, 34962);
        acc << ",{\"bufferView\":" << view << ",\"componentType\":5126,\"count\":" << v.size() / size_t(comps)
            << ",\"type\":\"" << (comps == 2 ? "VEC2" : comps == 3 ? "VEC3" : "VEC4") << "\"}";
        return acc_n++;
      };
      const int uva = float_attr(me.uvs, 2), uv1a = float_attr(me.uvs1, 2);
      const int ca = float_attr(me.colors, me.color_comps), ta = float_attr(me.tangents, 4);
      int iv = add_view(me.indices.data(), me.indices.size() * 4, 34963);
      acc << ",{\"bufferView\":" << iv << ",\"componentType\":5125,\"count\":" << me.indices.size()
          << ",\"type\":\"SCALAR\"}";
      int ia = acc_n++;
      meshes_js << (m ? "," : "") << "{\"primitives\":[{\"attributes\":{\"POSITION\":" << pa;
      if (na >= 0) meshes_js << ",\"NORMAL\":" << na;
      if (uva >= 0) meshes_js << ",\"TEXCOORD_0\":" << uva;
      if (uv1a >= 0) meshes_js << ",\"TEXCOORD_1\":" << uv1a;
      if (ca >= 0) meshes_js << ",\"COLOR_0\":" << ca;
      if (ta >= 0) meshes_js << ",\"TANGENT\":" << ta;
      meshes_js << "},\"indices\":" << ia << ",\"material\":" << me.material << "}]}";
      nodes << (node_n ? "," : "") << "{\"mesh\":" << m << "}";
      scene_nodes << (node_n ? "," : "") << node_n;
      ++node_n;
    }
    if (camera) {
      const float cs = std::sin(0.5f * cam_rot_x), cc = std::cos(0.5f * cam_rot_x);
      nodes << (node_n ? "," : "") << "{\"camera\":0,\"rotation\":[" << cs << ",0,0," << cc
            << "],\"translation\":[" << cam_pos[0] << "," << cam_pos[1] << "," << cam_pos[2] << "]}";
      scene_nodes << (node_n ? "," : "") << node_n;
      ++node_n;
    }
    if (sun) {
      float s = std::sin(0.5f * sun_rot_x), c = std::cos(0.5f * sun_rot_x);
      nodes << (node_n ? "," : "") << "{\"rotation\":[" << s << ",0,0," << c
            << "],\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}}";
      scene_nodes << (node_n ? "," : "") << node_n;
      ++node_n;
    }
    std::ostringstream mats;
    for (size_t i = 0; i < materials.size(); ++i) {
      const GltfMaterial& g = materials[i];
      auto tex = [](const char* name, int index, const std::string& info) {
        return index < 0 ? std::string()
                         : ",\"" + std::string(name) + "\":{\"index\":" + std::to_string(index) + info + "}";
      };
      mats << (i ? "," : "") << "{\"doubleSided\":" << (g.double_sided ? "true" : "false");
      if (!g.alpha_mode.empty()) mats << ",\"alphaMode\":\"" << g.alpha_mode << "\"";
      if (g.alpha_cutoff >= 0.0f) mats << ",\"alphaCutoff\":" << g.alpha_cutoff;
      mats << tex("normalTexture", g.normal_texture,
                  g.normal_info + ",\"scale\":" + std::to_string(g.normal_scale))
           << tex("emissiveTexture", g.emissive_texture, g.emissive_info)
           << tex("occlusionTexture", g.occlusion_texture, "")
           << ",\"pbrMetallicRoughness\":{\"baseColorFactor\":[" << g.base[0] << "," << g.base[1] << ","
           << g.base[2] << "," << g.base[3] << "],\"metallicFactor\":" << g.metallic
           << ",\"roughnessFactor\":" << g.roughness << tex("baseColorTexture", g.base_texture, g.base_info)
           << tex("metallicRoughnessTexture", g.mr_texture, g.mr_info) << "},\"emissiveFactor\":[" << g.emissive[0] << ","
           << g.emissive[1] << "," << g.emissive[2] << "],\"extensions\":{\"KHR_materials_emissive_strength\":"
           << "{\"emissiveStrength\":" << g.emissive_strength << "}}}";
    }
    std::ostringstream js;
    js.precision(9);
    std::string ext_used;
    for (const std::string& e : extensions_used) ext_used += ",\"" + e + "\"";
    js << "{\"asset\":{\"version\":\"2.0\"},\"extensionsUsed\":[\"KHR_materials_emissive_strength\""
       << (sun ? ",\"KHR_lights_punctual\"" : "") << ext_used << "],\"scene\":0,\"scenes\":[{\"nodes\":["
       << scene_nodes.str() << "]}],\"nodes\":[" << nodes.str() << "],\"meshes\":[" << meshes_js.str()
       << "],\"materials\":[" << mats.str() << "],\"accessors\":[" << acc.str() << "],\"bufferViews\":["
       << views.str() << "],\"buffers\":[{\"byteLength\":" << buf.size()
       << ",\"uri\":\"data:application/octet-stream;base64," << base64(buf) << "\"}]";
    if (!image_uris.empty()) {
      js << ",\"images\":[";
      for (size_t i = 0; i < image_uris.size(); ++i) js << (i ? "," : "") << "{\"uri\":\"" << image_uris[i] << "\"}";
      js << "]";
    }
    if (!textures.empty()) {
      js << ",\"textures\":[";
      for (size_t i = 0; i < textures.size(); ++i) {
        js << (i ? "," : "") << "{\"source\":" << textures[i].image;
        if (textures[i].sampler >= 0) js << ",\"sampler\":" << textures[i].sampler;
        js << "}";
      }
      js << "]";
    }
    if (!samplers.empty()) {
      js << ",\"samplers\":[";
      for (size_t i = 0; i < samplers.size(); ++i) js << (i ? "," : "") << samplers[i];
      js << "]";
    }
    if (camera)
      js << ",\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":" << cam_yfov
         << ",\"znear\":0.01}}]";
    if (sun)
      js << ",\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":\"directional\",\"intensity\":"
         << sun_intensity << "}]}}";
    js << "}";
    return js.str();
  }

 private:
  mutable int view_n_ = 0;
  static std::string base64(const std::vector<uint8_t>& d) {
    static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string s;
    for (size_t i = 0; i < d.size(); i += 3) {
      uint32_t v = d[i] << 16 | (i + 1 < d.size() ? d[i + 1] << 8 : 0) | (i + 2 < d.size() ? d[i + 2] : 0);
      s += t[(v >> 18) & 63];
      s += t[(v >> 12) & 63];
      s += i + 1 < d.size() ? t[(v >> 6) & 63] : '=';
      s += i + 2 < d.size() ? t[v & 63] : '=';
    }
    return s;
  }
};

// A UV sphere of radius r at c with smooth normals.
inline GltfMesh uv_sphere(float cx, float cy, float cz, float r, int rings, int segments, uint32_t material) {
  GltfMesh m;
  m.material = material;
  for (int i = 0; i <= rings; ++i) {
    float th = 3.14159265f * i / rings;
    for (int j = 0; j <= segments; ++j) {
      float ph = 2 * 3.14159265f * j / segments;
      float n[3] = {std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)};
      m.positions.insert(m.positions.end(), {cx + r * n[0], cy + r * n[1], cz + r * n[2]});
      m.normals.insert(m.normals.end(), {n[0], n[1], n[2]});
    }
  }
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      uint32_t a = i * (segments + 1) + j, b = a + segments + 1;
      if (i != 0) m.indices.insert(m.indices.end(), {a, a + 1, b});
      if (i != rings - 1) m.indices.insert(m.indices.end(), {a + 1, b + 1, b});
    }
  return m;
}

}  // namespace clpt_test
