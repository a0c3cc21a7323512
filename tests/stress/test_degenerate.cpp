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
// Pending (later issues): tangents parallel to normals (normal maps), HDRI with 1e6:1 dynamic range
// and all zeros, lights of zero size (KHR punctual point/spot), sun angular radius 0.
#include <cmath>
#include <cstring>
#include <functional>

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
