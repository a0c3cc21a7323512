// Degenerate input (issue #7): scenes that are valid glTF but numerically hostile, rendered through
// the C API. Every film value is read back (clpt_renderer_read_sums): no NaN, no Inf, no negative
// sum, every sample counted, no crash, no hang (ctest's TIMEOUT). Where a degenerate scene has a
// well-defined twin (unit normals for scaled ones, welded vertices for duplicated ones) the two
// renders, same seed, must agree; where light must arrive, the image must not be black (the kernel
// drops a non-finite sample as black, so an all-NaN render would otherwise pass as a dark one).
//
// Also here, below the renderer: the surface the integrator rebuilds at a hit (stress_test.cl's
// spawn_trace copies surface_at) on triangles whose float cross product underflows or overflows.
//
// Lights and environments of degenerate size (Degenerate.LightsAndEnvironmentsRenderCleanly):
// KHR_lights_punctual point and spot lights (zero size by definition) 1e-6 from a surface, on it,
// of zero intensity, of tiny range, with a hard or a 1e-6 rad cone; HDRIs all zero and of 1e6:1
// dynamic range; the sun of angular diameter 0 and of the largest one allowed; normal maps whose
// TANGENT is parallel to the normal, zero, or cancels under interpolation, and normal-map texels
// that put the shading normal on or below the surface. Where the answer is analytic (a Lambertian
// floor under the sun or a map: L = ρ/π · E) the film mean is checked against it. Found (fixed): a
// range below the smallest float was read as no range (PointLightOfRangeBelowFloatLightsNothing).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include "gltf_builder.h"
#include "png_util.h"
#include "scene/scene.h"
#include "stress_gltf.h"
#include "stress_render.h"
#include "stress_util.h"

namespace {

using stress::GltfDoc;
using stress::GltfMaterial;
using stress::GltfMesh;
using V = glm::dvec3;

stress::Transform unit() { return stress::Transform{}; }

struct Size {
  uint32_t w, h, spp;
};
Size degenerate_size() {
  return stress::long_mode() ? Size{64, 64, uint32_t(512 * stress::long_factor())} : Size{24, 24, 16};
}

struct Case {
  std::string name;
  std::function<GltfDoc()> make;
  bool lit = true;                          // light reaches the camera: the image must not be black
  std::function<GltfDoc()> twin = nullptr;  // a scene that must render the same (same seed)
};

// The room with its sphere replaced by `sphere` (mesh 4 of stress::room).
GltfDoc room_with_sphere(const GltfMesh& sphere) {
  GltfDoc d = stress::room(unit());
  d.meshes[4] = sphere;
  return d;
}
GltfMesh room_sphere() { return stress::sphere_mesh(unit(), V(-0.35, -0.6, -0.3), 0.38, 24, 48, 4); }

std::vector<Case> cases() {
  std::vector<Case> c;
  c.push_back({"reference room", [] { return stress::room(unit()); }});
  c.push_back({"zero-area and sliver triangles", [] {
                 GltfDoc d = stress::room(unit());
                 GltfMesh m;
                 m.material = 0;
                 stress::Transform tr;
                 // collinear; repeated index; one point; slivers 1e-7 and 1e-30 wide across the view
                 for (const V& p : {V(-0.5, 0, 0), V(0, 0, 0), V(0.5, 0, 0), V(0.2, 0.3, -0.5), V(0.2, 0.3, -0.5),
                                    V(0.4, 0.1, -0.5), V(-0.9, -0.2, -0.6), V(0.9, -0.2, -0.6),
                                    V(0.0, -0.2 + 1e-7, -0.6), V(-0.9, 0.4, -0.6), V(0.9, 0.4, -0.6),
                                    V(0.0, 0.4 + 1e-30, -0.6)})
                   stress::push_vertex(&m, tr, p);
                 m.indices = {0, 1, 2, 3, 4, 5, 3, 3, 3, 6, 7, 8, 9, 10, 11};
                 d.meshes.push_back(m);
                 // an emissive sliver: its power is tiny but its area pdf is huge
                 GltfMesh e;
                 e.material = 3;
                 for (const V& p : {V(-0.5, 0.9, 0.0), V(0.5, 0.9, 0.0), V(0.0, 0.9, 1e-6)}) stress::push_vertex(&e, tr, p);
                 e.indices = {0, 1, 2};
                 d.meshes.push_back(e);
                 return d;
               }});
  c.push_back({"duplicated vertices (unwelded sphere, every triangle twice)",
               [] {
                 GltfMesh s = room_sphere(), u;
                 u.material = s.material;
                 for (size_t i = 0; i < s.indices.size(); ++i) {
                   const uint32_t k = s.indices[i];
                   for (int a = 0; a < 3; ++a) {
                     u.positions.push_back(s.positions[3 * k + a]);
                     u.normals.push_back(s.normals[3 * k + a]);
                   }
                   u.indices.push_back(uint32_t(i));
                 }
                 const size_t n = u.indices.size();
                 for (size_t i = 0; i < n; ++i) u.indices.push_back(u.indices[i]);
                 return room_with_sphere(u);
               }});
  c.push_back({"coplanar overlapping faces", [] {
                 GltfDoc d = stress::room(unit());
                 GltfMesh m;
                 m.material = 1;  // red, exactly on the white floor and on half the back wall
                 stress::Transform tr;
                 stress::push_quad(&m, tr, V(-1, -1, -1), V(1, -1, -1), V(1, -1, 1), V(-1, -1, 1));
                 stress::push_quad(&m, tr, V(-1, -1, -1), V(0, -1, -1), V(0, 1, -1), V(-1, 1, -1));
                 d.meshes.push_back(m);
                 return d;
               }});
  c.push_back({"zero normals", [] {
                 GltfMesh s = room_sphere();
                 std::fill(s.normals.begin(), s.normals.end(), 0.0f);
                 return room_with_sphere(s);
               }});
  auto scaled_normals = [](float k) {
    return [k] {
      GltfMesh s = room_sphere();
      for (float& x : s.normals) x *= k;
      return room_with_sphere(s);
    };
  };
  c.push_back({"normals of length 1e-3", scaled_normals(1e-3f), true, [] { return stress::room(unit()); }});
  c.push_back({"normals of length 1e3", scaled_normals(1e3f), true, [] { return stress::room(unit()); }});
  c.push_back({"normals opposite to the faces", scaled_normals(-1.0f)});
  c.push_back({"UVs all equal (textured)", [] {
                 GltfDoc d = stress::room(unit());
                 d.materials[4].base_texture = true;
                 d.meshes[4].uvs.assign(d.meshes[4].positions.size() / 3 * 2, 0.5f);
                 return d;
               }});
  c.push_back({"roughness 0/1 × metallic 0/1 × baseColor 0/1", [] {
                 GltfDoc d = stress::room(unit());
                 d.meshes.resize(4);  // walls and light
                 for (int i = 0; i < 8; ++i) {
                   GltfMaterial m;
                   m.roughness = float(i & 1);
                   m.metallic = float((i >> 1) & 1);
                   const float b = float((i >> 2) & 1);
                   m.base[0] = m.base[1] = m.base[2] = b;
                   d.materials.push_back(m);
                   const V centre(-0.75 + 0.5 * (i % 4), -0.65 + 0.8 * (i / 4), -0.4);
                   d.meshes.push_back(stress::sphere_mesh(unit(), centre, 0.22, 16, 32, uint32_t(d.materials.size() - 1)));
                 }
                 return d;
               }});
  c.push_back({"emissive 1e6", [] {
                 GltfDoc d = stress::room(unit());
                 d.materials[3].emissive_strength = 1e6;
                 return d;
               }});
  c.push_back({"sun of zero intensity (room without its ceiling light)", [] {
                 GltfDoc d = stress::room(unit());
                 d.meshes.erase(d.meshes.begin() + 3);
                 d.sun = true;
                 d.sun_intensity = 0.0;
                 return d;
               },
               false});
  c.push_back({"sun of zero intensity beside the ceiling light", [] {
                 GltfDoc d = stress::room(unit());
                 d.sun = true;
                 d.sun_intensity = 0.0;
                 return d;
               }});
  c.push_back({"camera inside the sphere", [] {
                 GltfDoc d = stress::room(unit());
                 d.cam_pos[0] = -0.35, d.cam_pos[1] = -0.6, d.cam_pos[2] = -0.3;
                 return d;
               },
               false});
  c.push_back({"camera inside the box, on its face plane", [] {
                 GltfDoc d = stress::room(unit());
                 d.cam_pos[0] = 0.4, d.cam_pos[1] = -0.5, d.cam_pos[2] = 0.1;
                 return d;
               },
               false});
  c.push_back({"camera on the floor plane", [] {
                 GltfDoc d = stress::room(unit());
                 d.cam_pos[1] = -1.0;
                 return d;
               }});
  c.push_back({"yfov 1e-3 rad", [] {
                 GltfDoc d = stress::room(unit());
                 d.yfov = 1e-3;
                 return d;
               }});
  c.push_back({"yfov 179°", [] {
                 GltfDoc d = stress::room(unit());
                 d.yfov = 179.0 * 3.14159265358979323846 / 180.0;
                 return d;
               }});
  return c;
}

TEST(Degenerate, ScenesRenderCleanly) {
  STRESS_REQUIRE_API();
  const Size z = degenerate_size();
  std::printf("## Degenerate input (%ux%u, %u spp)\n\n", z.w, z.h, z.spp);
  stress::print_row({"case", "film", "mean radiance", "rel MSE vs twin", "render s"});
  stress::print_row({"---", "---", "---:", "---:", "---:"});
  for (const Case& c : cases()) {
    stress::Film f = stress::render_json(c.make().json(), c.name, z.w, z.h, z.spp);
    std::string film = f.clean() ? "clean" : (f.error.empty() ? "" : f.error) + " non-finite " +
                                                 std::to_string(f.non_finite) + " negative " +
                                                 std::to_string(f.negative) + " bad counts " +
                                                 std::to_string(f.wrong_counts) + " dropped NaN/Inf samples " +
                                                 std::to_string(f.dropped);
    EXPECT_TRUE(f.clean()) << c.name << ": " << film;
    if (c.lit) {
      EXPECT_GT(f.mean_radiance(), 1e-3) << c.name << ": light must reach the camera";
    }
    std::string twin = "—";
    if (c.twin && f.error.empty()) {
      stress::Film t = stress::render_json(c.twin().json(), c.name + " (twin)", z.w, z.h, z.spp);
      const double e = stress::rel_mse(f.mean(), t.mean());
      twin = stress::fmt("%.1e", e);
      EXPECT_LT(e, 1e-4) << c.name << ": must render like its twin";
    }
    stress::print_row({c.name, film, stress::fmt("%.4g", f.mean_radiance()), twin, stress::fmt("%.2f", f.seconds)});
  }
}

// ---- Lights and environments of degenerate size ----

constexpr double kPi = 3.14159265358979323846;

// What a case does to the renderer before it renders (an environment map, the sun's angle): "" or
// what failed.
using Setup = std::function<std::string(clpt_renderer)>;

// stress::render_json with a hook between clpt_renderer_create and clpt_renderer_render: the
// environment map and the sun's angle are renderer settings, not part of the glTF.
stress::Film render_with(const std::string& json, const std::string& name, const Size& z, const Setup& setup) {
  stress::Api& api = stress::Api::get();
  stress::Film f;
  clpt_scene scene = nullptr;
  if (clpt_scene_load_memory(api.ctx, json.data(), json.size(), nullptr, name.c_str(), &scene) != CLPT_OK) {
    f.error = std::string("load: ") + clpt_context_last_error(api.ctx);
    return f;
  }
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = z.w, rs.height = z.h, rs.seed = 1;
  clpt_renderer r = nullptr;
  if (clpt_renderer_create(api.ctx, scene, api.device, &rs, &r) != CLPT_OK) {
    f.error = std::string("renderer: ") + clpt_context_last_error(api.ctx);
    clpt_scene_release(scene);
    return f;
  }
  if (setup) f.error = setup(r);
  if (f.error.empty() && clpt_renderer_render(r, z.spp) != CLPT_OK)
    f.error = std::string("render: ") + clpt_renderer_last_error(r);
  if (f.error.empty()) {
    f.width = z.w, f.height = z.h, f.spp = z.spp;
    f.sums.resize(size_t(z.w) * z.h * 4);
    f.counts.resize(size_t(z.w) * z.h);
    if (clpt_renderer_read_sums(r, f.sums.data(), f.counts.data(), size_t(z.w) * z.h) != CLPT_OK)
      f.error = std::string("read: ") + clpt_renderer_last_error(r);
    for (float v : f.sums) {
      f.non_finite += !std::isfinite(v);
      f.negative += v < 0.0f;
    }
    for (uint32_t c : f.counts) f.wrong_counts += c != z.spp;
    clpt_render_stats st;
    if (clpt_renderer_get_stats(r, &st) == CLPT_OK) {
      f.seconds = st.render_seconds;
      f.dropped = st.nonfinite_samples;
    }
    stress::totals().paths += uint64_t(z.w) * z.h * z.spp;
  }
  clpt_renderer_release(r);
  clpt_scene_release(scene);
  return f;
}

// Largest radiance sum of the film (0: not a photon arrived).
double max_radiance(const stress::Film& f) {
  double m = 0.0;
  for (size_t i = 0; i < f.sums.size(); ++i)
    if (i % 4 != 3) m = std::fmax(m, double(f.sums[i]));
  return m;
}

// ---- Environment maps ----

// An equirectangular map in clpt.h's orientation (u = 0.5 + atan2(z, x)/2π, v = 0.5 + asin(y)/π,
// row (1 − v)·h from the top), grey texels.
struct EnvMap {
  uint32_t w = 64, h = 32;
  std::vector<float> grey;
  explicit EnvMap(float value) : grey(size_t(w) * h, value) {}
  // Radiance of direction (u, t) (t = θ/π from +Y) as the kernel filters it (light_env.cl: texel
  // centres at +½, bilinear, u wraps, t clamps).
  double radiance(double u, double t) const {
    const double fx = u * w - 0.5, fy = t * h - 0.5;
    const double x0 = std::floor(fx), y0 = std::floor(fy), ax = fx - x0, ay = fy - y0;
    auto at = [&](double x, double y) {
      const uint32_t xi = uint32_t((int64_t(x) % int64_t(w) + int64_t(w)) % int64_t(w));
      const uint32_t yi = uint32_t(std::clamp(int64_t(y), int64_t(0), int64_t(h) - 1));
      return double(grey[size_t(yi) * w + xi]);
    };
    return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) + ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
  }
  // E = ∫ L cos θ dω over the upper hemisphere: what a floor facing +Y receives (midpoint rule, 16
  // cells a texel side, so the filter's kinks at texel centres lie on cell edges).
  double floor_irradiance() const {
    const uint32_t nu = 16 * w, nt = 8 * h;  // t in [0, ½]
    double e = 0.0;
    for (uint32_t j = 0; j < nt; ++j) {
      const double t = (j + 0.5) / (16.0 * h), th = kPi * t;
      double ring = 0.0;
      for (uint32_t i = 0; i < nu; ++i) ring += radiance((i + 0.5) / nu, t);
      e += ring / nu * 2.0 * kPi * std::cos(th) * std::sin(th) * kPi / (16.0 * h);
    }
    return e;
  }
  // Written as a flat (not run-length encoded) Radiance RGBE file. Values m·2^e with m < 256 an
  // integer (1, 2^20, 0 here) are stored exactly: a texel decodes as byte · 2^(exponent − 136).
  std::string write(const std::string& name) const {
    const std::string dir = clpt_test::output_dir() + "/stress";
    std::filesystem::create_directories(dir);
    const std::string path = dir + "/" + name + ".hdr";
    std::ofstream f(path, std::ios::binary);
    f << "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y " << h << " +X " << w << "\n";
    for (float v : grey) {
      uint8_t px[4] = {0, 0, 0, 0};
      if (v > 0.0f) {
        int e = 0;
        (void)std::frexp(v, &e);  // v = f · 2^e, f in [0.5, 1)
        px[0] = px[1] = px[2] = uint8_t(std::ldexp(v, 8 - e));
        px[3] = uint8_t(e + 128);
      }
      f.write(reinterpret_cast<const char*>(px), 4);
    }
    return path;
  }
};

Setup with_map(const EnvMap& m, const std::string& name) {
  return [m, name](clpt_renderer r) -> std::string {
    const std::string path = m.write(name);
    if (clpt_renderer_set_environment_map(r, path.c_str()) != CLPT_OK)
      return std::string("environment: ") + clpt_renderer_last_error(r);
    return "";
  };
}

// ---- The Lambertian floor ----

constexpr float kFloorAlbedo = 0.8f;

// A floor y = 0 of ±50 (so it hides the lower hemisphere from itself), Lambertian (specular 0:
// KHR_materials_specular leaves the cosine lobe alone), seen from 1 above looking straight down
// (or `cam_rot_x` about +X). Tangents: TANGENT xyzw per vertex (4), or empty.
clpt_test::GltfBuilder floor_scene(float cam_rot_x = float(-0.5 * kPi)) {
  clpt_test::GltfBuilder b;
  clpt_test::GltfMaterial m;
  m.base[0] = m.base[1] = m.base[2] = kFloorAlbedo;
  b.materials.push_back(m);
  clpt_test::GltfMesh q;
  const float s = 50.0f;
  q.positions = {-s, 0, -s, s, 0, -s, s, 0, s, -s, 0, s};
  q.normals = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
  q.uvs = {0, 0, 1, 0, 1, 1, 0, 1};
  q.indices = {0, 2, 1, 0, 3, 2};
  b.meshes.push_back(q);
  b.camera = true;
  b.cam_pos[0] = 0.0f, b.cam_pos[1] = 1.0f, b.cam_pos[2] = 0.0f;
  b.cam_rot_x = cam_rot_x;
  b.cam_yfov = 0.5f;
  return b;
}

// The builder's JSON with every material made Lambertian (KHR_materials_specular, specular 0).
std::string lambertian(const clpt_test::GltfBuilder& b) {
  std::string js = b.json();
  auto replace_all = [&js](const std::string& from, const std::string& to) {
    size_t n = 0;
    for (size_t at = js.find(from); at != std::string::npos; at = js.find(from, at + to.size()), ++n)
      js.replace(at, from.size(), to);
    EXPECT_GT(n, 0u) << "gltf_builder.h no longer writes " << from;
  };
  replace_all("\"extensionsUsed\":[\"KHR_materials_emissive_strength\"",
              "\"extensionsUsed\":[\"KHR_materials_emissive_strength\",\"KHR_materials_specular\"");
  replace_all("\"extensions\":{\"KHR_materials_emissive_strength\":",
              "\"extensions\":{\"KHR_materials_specular\":{\"specularFactor\":0},\"KHR_materials_emissive_strength\":");
  return js;
}

// The floor under a sun whose node is turned by `rot_x` about +X (−π/2: at the zenith).
constexpr float kSunIrradiance = 2.0f;
clpt_test::GltfBuilder sunlit_floor(float rot_x) {
  clpt_test::GltfBuilder b = floor_scene();
  b.sun = true;
  b.sun_rot_x = rot_x;
  b.sun_intensity = kSunIrradiance;
  return b;
}
constexpr float kSunZenith = float(-0.5 * kPi), kSun30 = float(-kPi / 3.0);  // 0° and 30° from the zenith

Setup with_sun_angle(float diameter_deg) {
  return [diameter_deg](clpt_renderer r) -> std::string {
    if (clpt_renderer_set_sun_angle(r, diameter_deg) != CLPT_OK)
      return std::string("sun angle: ") + clpt_renderer_last_error(r);
    float got = -1.0f;
    clpt_renderer_get_sun_angle(r, &got);
    if (std::fabs(got - diameter_deg) > 1e-4f * (1.0f + diameter_deg))
      return "sun angle: set " + stress::fmt("%.9g", diameter_deg) + ", got " + stress::fmt("%.9g", got);
    return "";
  };
}

// The floor under the sun 30° from the zenith, normal-mapped by one texel `c` with TANGENT `t`
// (xyzw, the same at every vertex unless `t2` is given for vertices 2 and 3; empty: no TANGENT).
std::string normal_mapped_floor(const glm::u8vec3& c, const std::vector<float>& t, const std::vector<float>& t2 = {}) {
  clpt_test::GltfBuilder b = sunlit_floor(kSun30);
  b.materials[0].normal_texture = 0;
  b.image_uris.push_back(clpt_test::data_uri("image/png", clpt_test::encode_png8(1, 1, 3, {c.x, c.y, c.z})));
  b.textures.push_back({0, -1});
  for (int v = 0; v < 4; ++v) {
    const std::vector<float>& tv = v >= 2 && !t2.empty() ? t2 : t;
    b.meshes[0].tangents.insert(b.meshes[0].tangents.end(), tv.begin(), tv.end());
  }
  return lambertian(b);
}
const glm::u8vec3 kFlatTexel(128, 128, 255);  // (2c − 1) = (0.004, 0.004, 1): the normal itself
const glm::u8vec3 kTiltedTexel(168, 162, 243);  // ≈ normalize(0.35, 0.3, 1)

// ---- Punctual lights in the room ----

// The room without its ceiling light, lit by one KHR_lights_punctual light at `pos`: `light` is the
// light's JSON after its intensity (its type, range, cone). stress::GltfDoc writes a directional
// light only; its node gets a translation and its light another type here. Spots shine along the
// node's −Z, turned to −Y (down) or, `up`, to +Y.
std::string room_with_light(const V& pos, double intensity, const std::string& light, bool up = false) {
  GltfDoc d = stress::room(unit());
  d.meshes.erase(d.meshes.begin() + 3);
  d.sun = true;
  d.sun_intensity = intensity;
  d.sun_rot[0] = (up ? 1.0 : -1.0) * std::sqrt(0.5), d.sun_rot[3] = std::sqrt(0.5);
  std::string js = d.json();
  auto replace_once = [&js](const std::string& from, const std::string& to) {
    const size_t at = js.find(from);
    EXPECT_NE(at, std::string::npos) << "stress_gltf.h no longer writes " << from;
    if (at != std::string::npos) js.replace(at, from.size(), to);
  };
  using stress::detail::num;
  replace_once("{\"rotation\":[", "{\"translation\":[" + num(pos.x) + "," + num(pos.y) + "," + num(pos.z) + "],\"rotation\":[");
  replace_once("\"type\":\"directional\"", light);
  return js;
}
std::string spot(double inner, double outer) {
  return "\"type\":\"spot\",\"spot\":{\"innerConeAngle\":" + stress::detail::num(inner) +
         ",\"outerConeAngle\":" + stress::detail::num(outer) + "}";
}
const std::string kPoint = "\"type\":\"point\"";

struct LightCase {
  std::string name;
  std::function<std::string()> json;
  Setup setup = nullptr;
  bool lit = true;                          // light reaches the camera: the image must not be black
  double expect = -1.0;                     // ≥ 0: the analytic mean radiance …
  double tolerance = 0.0;                   // … within this relative error (0: exactly)
  std::function<std::string()> twin = nullptr;  // a scene that must render the same (same seed)
  Setup twin_setup = nullptr;
  double at_most = -1.0;                    // ≥ 0: no pixel's mean above this (Lambertian bound)
  uint32_t spp_factor = 1;                  // more samples where the expectation needs them
};

std::vector<LightCase> light_cases() {
  std::vector<LightCase> c;
  const double rho = kFloorAlbedo, e = kSunIrradiance;
  // ---- KHR_lights_punctual: zero size by definition ----
  const double floor_y = -1.0 + 1e-6;  // 1e-6 above the room's floor (8 float ulps at 1)
  c.push_back({"point 1e-6 above the floor", [=] { return room_with_light(V(0.1, floor_y, 0.2), 1.0, kPoint); }});
  c.push_back({"point on the floor plane", [] { return room_with_light(V(0.1, -1.0, 0.2), 1.0, kPoint); }});
  c.push_back({"point in a corner (on three faces)", [] { return room_with_light(V(-1, -1, -1), 1.0, kPoint); }});
  c.push_back({"point on the sphere's surface", [] {
                 return room_with_light(V(-0.35, -0.6 + 0.38, -0.3), 1.0, kPoint);
               }});
  {
    LightCase z{"point of intensity 0 (the only light)", [] { return room_with_light(V(0, 0, 0), 0.0, kPoint); }};
    z.lit = false, z.expect = 0.0;
    c.push_back(z);
  }
  {
    LightCase z{"point of range 1e-30, 1e-6 above the floor",
                [=] { return room_with_light(V(0.1, floor_y, 0.2), 1.0, kPoint + ",\"range\":1e-30"); }};
    z.lit = false, z.expect = 0.0;  // nothing lies within 1e-30 of it
    c.push_back(z);
  }
  {
    LightCase z{"point of range 1e-40 (a float denormal), 1e-6 above the floor",
                [=] { return room_with_light(V(0.1, floor_y, 0.2), 1.0, kPoint + ",\"range\":1e-40"); }};
    z.lit = false, z.expect = 0.0;
    c.push_back(z);
  }
  {
    LightCase z{"point of range 2e-6, 1e-6 above the floor",
                [=] { return room_with_light(V(0.1, floor_y, 0.2), 1.0, kPoint + ",\"range\":2e-6"); }};
    z.lit = false;
    c.push_back(z);
  }
  {
    LightCase z{"point of range 0 (read as no range)",
                [] { return room_with_light(V(0, 0, 0), 1.0, kPoint + ",\"range\":0"); }};
    z.twin = [] { return room_with_light(V(0, 0, 0), 1.0, kPoint); };
    c.push_back(z);
  }
  c.push_back({"spot, inner cone = outer − 1e-7 (hard edge)", [] {
                 return room_with_light(V(0, 0.9, 0), 2.0, spot(0.5 - 1e-7, 0.5));
               }});
  {
    LightCase z{"spot, outer cone 1e-6 rad", [] { return room_with_light(V(0, 0.9, 0), 2.0, spot(0.0, 1e-6)); }};
    z.lit = false;
    c.push_back(z);
  }
  c.push_back({"spot 1e-6 above the floor, shining up, cone π/2 (inner π/2 − 1e-7)", [=] {
                 return room_with_light(V(0.1, floor_y, 0.2), 1.0, spot(0.5 * kPi - 1e-7, 0.5 * kPi), true);
               }});
  {
    LightCase z{"spot 1e-6 above the floor, shining into it",
                [=] { return room_with_light(V(0.1, floor_y, 0.2), 1.0, spot(0.2, 0.3)); }};
    z.lit = false;
    c.push_back(z);
  }
  // ---- HDRI: all zero, and 1e6:1 ----
  {
    LightCase z{"HDRI all zero, floor and sky in view", [] { return lambertian(floor_scene(-0.2f)); },
                with_map(EnvMap(0.0f), "degenerate_zero")};
    z.lit = false, z.expect = 0.0;
    c.push_back(z);
  }
  const float bright = 1048576.0f;  // 2^20 on a map of 1: 1e6:1
  {
    // 2×2 texels (4 of 2048) 33° from the zenith hold 99.9 % of the floor's irradiance E:
    // L = ρ/π · E, E the bilinearly filtered map's integral.
    EnvMap m(1.0f);
    for (uint32_t y : {5u, 6u})
      for (uint32_t x : {10u, 11u}) m.grey[y * m.w + x] = bright;
    LightCase z{"HDRI 1e6:1, a 2×2-texel patch 33° from the zenith", [] { return lambertian(floor_scene()); },
                with_map(m, "degenerate_patch")};
    z.expect = rho / kPi * m.floor_irradiance(), z.tolerance = 0.03;
    c.push_back(z);
  }
  {
    EnvMap m(1.0f);
    m.grey[0] = bright;  // one texel of the top row, where sin θ (the sampling weight's) is smallest
    LightCase z{"HDRI 1e6:1, one texel at the zenith", [] { return lambertian(floor_scene()); },
                with_map(m, "degenerate_zenith")};
    // The bilinear filter spreads the texel's radiance into neighbours whose sampling density
    // (piecewise constant, ∝ their own luminance) is ~1e6 lower: rare huge samples. Measured mean
    // at 24×24: +18.8 % at 16 spp, −4.1 % at 256; at 64×64, 512 spp (long run) −0.9 %. Variance,
    // not bias: more samples and, at ctest size, a tolerance that covers the heavy tail.
    z.expect = rho / kPi * m.floor_irradiance(), z.spp_factor = 16;
    z.tolerance = stress::long_mode() ? 0.03 : 0.08;
    c.push_back(z);
  }
  {
    // Below the horizon the patch lights nothing: the importance sampler's picks of it are wasted,
    // the dim map alone lights the floor, L = ρ.
    EnvMap m(1.0f);
    for (uint32_t y : {25u, 26u})
      for (uint32_t x : {10u, 11u}) m.grey[y * m.w + x] = bright;
    LightCase z{"HDRI 1e6:1, the patch below the horizon", [] { return lambertian(floor_scene()); },
                with_map(m, "degenerate_below")};
    z.expect = rho, z.tolerance = 0.03;
    c.push_back(z);
  }
  // ---- The sun: angular diameter 0 (delta) and the largest allowed ----
  const float max_angle = std::nextafter(90.0f, 0.0f);
  {
    LightCase z{"sun of angle 0 at the zenith", [] { return lambertian(sunlit_floor(kSunZenith)); }, with_sun_angle(0.0f)};
    z.expect = rho * e / kPi, z.tolerance = 1e-3;
    c.push_back(z);
  }
  {
    LightCase z{"sun of angle 0, 30° from the zenith", [] { return lambertian(sunlit_floor(kSun30)); },
                with_sun_angle(0.0f)};
    z.expect = rho * e * std::cos(kPi / 6.0) / kPi, z.tolerance = 1e-3;
    c.push_back(z);
  }
  {
    // A 45° cone around the zenith stays above the horizon: the irradiance is the light's.
    LightCase z{"sun of angle 90⁻ (max) at the zenith", [] { return lambertian(sunlit_floor(kSunZenith)); },
                with_sun_angle(max_angle)};
    z.expect = rho * e / kPi, z.tolerance = 0.02;
    c.push_back(z);
  }
  c.push_back({"sun of angle 90⁻ on the horizon (half below the floor)", [] { return lambertian(sunlit_floor(0.0f)); },
               with_sun_angle(max_angle)});
  // ---- Normal maps with degenerate tangent frames (the sun 30° from the zenith, delta) ----
  const double facing = rho * e / kPi * 1.001;  // a Lambertian floor facing the sun: no pixel brighter
  auto unmapped = [] { return lambertian(sunlit_floor(kSun30)); };
  auto normal_case = [&](const std::string& name, const glm::u8vec3& tex, std::vector<float> t,
                         std::vector<float> t2 = {}) {
    LightCase z{name, [=] { return normal_mapped_floor(tex, t, t2); }};
    z.at_most = facing;
    return z;
  };
  {
    LightCase z = normal_case("normal map (flat texel), TANGENT parallel to the normal", kFlatTexel, {0, 1, 0, 1});
    z.twin = unmapped;
    c.push_back(z);
  }
  {
    LightCase z = normal_case("normal map (flat texel), TANGENT zero", kFlatTexel, {0, 0, 0, 1});
    z.twin = unmapped;
    c.push_back(z);
  }
  c.push_back(normal_case("normal map (tilted), TANGENT parallel to the normal", kTiltedTexel, {0, 1, 0, 1}));
  c.push_back(normal_case("normal map (tilted), TANGENT parallel, w = −1", kTiltedTexel, {0, -1, 0, -1}));
  c.push_back(normal_case("normal map (tilted), TANGENT zero", kTiltedTexel, {0, 0, 0, 1}));
  c.push_back(normal_case("normal map (tilted), TANGENT +X / −X (0 between)", kTiltedTexel, {1, 0, 0, 1},
                          {-1, 0, 0, 1}));
  {
    LightCase z = normal_case("normal map (tilted), TANGENT 1e-7 off the normal", kTiltedTexel, {1e-7f, 1, 0, 1});
    z.twin = [] { return normal_mapped_floor(kTiltedTexel, {1, 0, 0, 1}); };  // what is left of it: +X
    c.push_back(z);
  }
  c.push_back(normal_case("normal map texel in the surface plane (0, ½, ½)", glm::u8vec3(0, 128, 128), {1, 0, 0, 1}));
  c.push_back(normal_case("normal map texel into the surface (½, ½, 0)", glm::u8vec3(128, 128, 0), {1, 0, 0, 1}));
  return c;
}

TEST(Degenerate, LightsAndEnvironmentsRenderCleanly) {
  STRESS_REQUIRE_API();
  const Size z = degenerate_size();
  std::printf("## Degenerate lights and environments (%ux%u, %u spp)\n\n", z.w, z.h, z.spp);
  stress::print_row({"case", "film", "mean radiance", "expected", "rel MSE vs twin", "render s"});
  stress::print_row({"---", "---", "---:", "---:", "---:", "---:"});
  for (const LightCase& c : light_cases()) {
    const Size zc{z.w, z.h, z.spp * (stress::long_mode() ? 1 : c.spp_factor)};
    const stress::Film f = render_with(c.json(), c.name, zc, c.setup);
    const std::string film = f.clean() ? "clean" : (f.error.empty() ? "" : f.error) + " non-finite " +
                                                       std::to_string(f.non_finite) + " negative " +
                                                       std::to_string(f.negative) + " bad counts " +
                                                       std::to_string(f.wrong_counts) + " dropped NaN/Inf samples " +
                                                       std::to_string(f.dropped);
    EXPECT_TRUE(f.clean()) << c.name << ": " << film;
    const double mean = f.mean_radiance();
    if (c.lit) {
      EXPECT_GT(mean, 1e-3) << c.name << ": light must reach the camera";
    }
    std::string expected = "—";
    if (c.expect == 0.0 && f.error.empty()) {
      expected = "0 exactly";
      EXPECT_EQ(max_radiance(f), 0.0) << c.name << ": nothing may light the film";
    } else if (c.expect > 0.0 && f.error.empty()) {
      expected = stress::fmt("%.4g", c.expect) + " (" + stress::fmt("%+.2f %%", 100.0 * (mean / c.expect - 1.0)) + ")";
      EXPECT_NEAR(mean / c.expect, 1.0, c.tolerance) << c.name << ": mean " << mean << ", analytic " << c.expect;
    }
    if (c.at_most >= 0.0 && f.error.empty()) {
      const std::vector<float> m = f.mean();
      float brightest = 0.0f;
      for (size_t i = 0; i < m.size(); ++i)
        if (i % 4 != 3) brightest = std::fmax(brightest, m[i]);
      EXPECT_LE(brightest, c.at_most) << c.name << ": brighter than the floor facing the light";
    }
    std::string twin = "—";
    if (c.twin && f.error.empty()) {
      const stress::Film t = render_with(c.twin(), c.name + " (twin)", zc, c.twin_setup);
      EXPECT_TRUE(t.error.empty()) << c.name << " (twin): " << t.error;
      const double err = stress::rel_mse(f.mean(), t.mean());
      twin = stress::fmt("%.1e", err);
      EXPECT_LT(err, 1e-4) << c.name << ": must render like its twin";
    }
    stress::print_row({c.name, film, stress::fmt("%.4g", mean), expected, twin, stress::fmt("%.2f", f.seconds)});
  }
}

// A range below the smallest float (~1.4e-45) lights nothing by the spec (range > 0, the window
// is 0 beyond it), like range 1e-40 does (LightsAndEnvironmentsRenderCleanly). Found by this test:
// the loader stored float(1e-50) = 0, which pack.cpp and light_punctual.cl read as "no range" (the
// light lit the room); it now stores at least FLT_MIN for any positive range.
TEST(Degenerate, PointLightOfRangeBelowFloatLightsNothing) {
  STRESS_REQUIRE_API();
  const Size z = degenerate_size();
  const std::string js = room_with_light(V(0.1, -1.0 + 1e-6, 0.2), 1.0, kPoint + ",\"range\":1e-50");
  const stress::Film f = render_with(js, "range 1e-50", z, nullptr);
  EXPECT_TRUE(f.clean()) << f.error;
  EXPECT_EQ(max_radiance(f), 0.0) << "mean radiance " << f.mean_radiance();
}

// Invalid by the spec (KHR_lights_punctual: 0 ≤ inner < outer ≤ π/2, range > 0; the sun's angle in
// [0, 90)): refused with a message, not rendered.
TEST(Degenerate, InvalidLightParametersAreRejected) {
  STRESS_REQUIRE_API();
  stress::Api& api = stress::Api::get();
  for (const std::string& light : {spot(0.5, 0.5), spot(0.0, 0.0), spot(0.6, 0.5), spot(0.0, 2.0),
                                   kPoint + ",\"range\":-1"}) {
    const std::string js = room_with_light(V(0, 0, 0), 1.0, light);
    clpt_scene s = nullptr;
    EXPECT_EQ(clpt_scene_load_memory(api.ctx, js.data(), js.size(), nullptr, "bad light", &s), CLPT_ERROR_INVALID_SCENE)
        << light;
    EXPECT_NE(std::string(clpt_context_last_error(api.ctx)), "") << light;
    clpt_scene_release(s);
  }
  const std::string js = lambertian(sunlit_floor(kSunZenith));
  clpt_scene s = nullptr;
  ASSERT_EQ(clpt_scene_load_memory(api.ctx, js.data(), js.size(), nullptr, "sun", &s), CLPT_OK);
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = rs.height = 4;
  clpt_renderer r = nullptr;
  ASSERT_EQ(clpt_renderer_create(api.ctx, s, api.device, &rs, &r), CLPT_OK) << clpt_context_last_error(api.ctx);
  for (float bad : {90.0f, -1e-30f, std::nanf(""), INFINITY})
    EXPECT_EQ(clpt_renderer_set_sun_angle(r, bad), CLPT_ERROR_INVALID_ARGUMENT) << bad;
  EXPECT_EQ(clpt_renderer_set_sun_angle(r, std::nextafter(90.0f, 0.0f)), CLPT_OK) << clpt_renderer_last_error(r);
  clpt_renderer_release(r);
  clpt_scene_release(s);
}

// Malformed numbers are refused by the loader with a message, not rendered.
TEST(Degenerate, NonFiniteInputIsRejected) {
  STRESS_REQUIRE_API();
  const float nan = std::nanf(""), inf = INFINITY;
  for (int k = 0; k < 3; ++k) {
    GltfDoc d = stress::room(unit());
    if (k == 0) d.meshes[4].normals[7] = nan;
    if (k == 1) d.meshes[4].positions[4] = inf;
    if (k == 2) d.meshes[4].positions[5] = nan;
    const std::string js = d.json();
    clpt_scene s = nullptr;
    const clpt_status st = clpt_scene_load_memory(stress::Api::get().ctx, js.data(), js.size(), nullptr, "bad", &s);
    EXPECT_EQ(st, CLPT_ERROR_INVALID_SCENE) << "case " << k;
    EXPECT_NE(std::string(clpt_context_last_error(stress::Api::get().ctx)), "");
    clpt_scene_release(s);
  }
}

// Triangles the loader accepts (its area test runs in double) although float products of their
// coordinates underflow (edges ~1e-20 and below) or overflow (~1e20 and above): the watertight
// test's edge functions and the integrator's geometric normal (a float cross product) both use
// such products. spawn_trace rebuilds the surface like the integrator's surface_at and spawns a
// mirror ray: a non-finite normal would show as a non-finite spawned ray (in the renderer a NaN
// sample, dropped as black by trace_path's last guard, so invisible in the film). Measured: below
// 1e-19 and above 1e19 the triangle is simply never hit (det underflows to 0 or t overflows), and
// no hit ever yields a non-finite ray. Asserted: no non-finite ray at any size; every ray hits
// between 1e-15 and 1e15.
TEST(Degenerate, SurfaceOfTinyAndHugeTriangles) {
  STRESS_REQUIRE_DEVICE();
  std::printf("## Surface reconstruction on tiny and huge triangles (spawn_trace, mirror rays)\n\n");
  stress::print_row({"triangle size", "kept by the loader", "primary hits", "non-finite spawned rays"});
  stress::print_row({"---:", "---", "---:", "---:"});
  for (double size : {1e-10, 1e-15, 1e-18, 1e-19, 1e-20, 1e-22, 1e15, 1e18, 1e19, 1e20}) {
    // A tilted triangle of edge ~size around (size, size, size) (so its coordinates have that
    // magnitude too), seen along −z.
    GltfDoc d;
    d.camera = false;
    d.materials.resize(1);
    GltfMesh m;
    stress::Transform tr;
    tr.scale = size;
    for (const V& p : {V(0.2, 0.1, 1.0), V(1.9, 0.3, 1.3), V(0.8, 1.7, 0.7)}) stress::push_vertex(&m, tr, p);
    m.indices = {0, 1, 2};
    d.meshes.push_back(m);
    const std::string js = d.json();
    clpt::Scene scene = clpt::load_gltf_memory(js.data(), js.size(), "", "tiny");
    const bool kept = scene.triangles.size() == 1;
    size_t hits = 0, bad = 0;
    if (kept) {
      std::vector<glm::vec3> p = scene.positions;
      stress::TraceScene sc = stress::make_trace_scene(p, scene.triangles);
      dev->load(sc);
      std::vector<RayRecord> rays;
      std::vector<clpt_float4> params;
      for (int i = 0; i < 64; ++i) {
        const double a = (i % 8 + 0.5) / 8.0, b = (i / 8 + 0.5) / 8.0 * (1.0 - a);
        const glm::dvec3 q = (1.0 - a - b) * glm::dvec3(p[0]) + a * glm::dvec3(p[1]) + b * glm::dvec3(p[2]);
        const glm::vec3 o(q + glm::dvec3(0.1, 0.2, 3.0) * size);
        rays.push_back(RayRecord{stress::f4(o, 0.0f), stress::f4(glm::vec3(q) - o, INFINITY)});
        params.push_back(clpt_float4{0.0f, 0.0f, 0.0f, 0.0f});  // mode 0: mirror
      }
      stress::Device::Spawned s = dev->spawn(rays, params);
      for (size_t i = 0; i < rays.size(); ++i) {
        if (s.primary[i].triangle == CLPT_INVALID_INDEX) continue;
        ++hits;
        const RayRecord& r = s.secondary[i];
        bad += !(std::isfinite(r.origin.x) && std::isfinite(r.origin.y) && std::isfinite(r.origin.z) &&
                 std::isfinite(r.direction.x) && std::isfinite(r.direction.y) && std::isfinite(r.direction.z));
      }
      EXPECT_EQ(bad, 0u) << "size " << size;
      if (size >= 1e-15 && size <= 1e15) {
        EXPECT_EQ(hits, rays.size()) << "size " << size;
      }
    }
    stress::print_row({stress::fmt("%g", size), kept ? "yes" : "no (degenerate)", std::to_string(hits),
                       std::to_string(bad)});
  }
}

}  // namespace
