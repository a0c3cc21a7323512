// Self-intersection (issue #7; pbrt-v4 TEST(Triangle, Reintersect)): rays spawned from hit points
// the way the renderer spawns them (kernels/tests/stress_test.cl: spawn_trace rebuilds the surface
// like integrator.cl's surface_at and offsets the origin with common.h's offset_ray_origin, as
// spawn_ray does) must not hit the surface they left.
//
// Spawned rays, one kind per primary ray in turn:
//   reflect   mirror reflection about the geometric normal, or a cosine-distributed direction;
//   through   the primary direction (transmission, offset to the far side), or a random direction
//             on the far side;
//   grazing   89.9° from the normal, on the near or the far side (tmax = ∞);
//   shadow    a shadow ray to a point light (tmax = 1, the integrator's emitter shadow rays) at
//             89.9° from the normal or in a random direction above the surface.
// Counted, device and host (the host re-traces the device's spawned ray with host/bvh):
//   same      the secondary ray hits the triangle it left. A flat triangle can never be hit again
//             by a ray that starts on it, so every such hit is the offset failing;
//   surface   the secondary ray hits anything where the geometry allows no hit at all: leaving a
//             face of a convex mesh to its outer side (a ray that starts on a face of a convex
//             polyhedron and leaves the face's half-space cannot come back), or leaving a plane.
#include <cmath>
#include <cstring>
#include <random>

#include "stress_util.h"

namespace {

using stress::Mesh;
using stress::MeshD;
using stress::Placement;
using stress::Shape;

// A (2n × 2n)-triangle grid over [-1, 1]² in the plane z = 0.
MeshD plane_grid(int n) {
  MeshD m;
  m.name = "plane grid " + std::to_string(2 * n * n);
  m.shape = Shape::Other;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.p.push_back({-1.0 + 2.0 * i / n, -1.0 + 2.0 * j / n, 0.0});
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.tri.push_back({a, b, d});
      m.tri.push_back({a, d, c});
    }
  return m;
}

// Two triangles spanning [-1, 1]²: with a large scale, a plane whose hit points can be far smaller
// than its vertices.
MeshD big_quad() {
  MeshD m = plane_grid(1);
  m.name = "big quad";
  return m;
}

enum Kind { kReflect, kThrough, kGrazing, kShadow, kKinds };
const char* kind_name[kKinds] = {"reflect", "through", "grazing", "shadow"};

struct Tally {
  size_t rays[kKinds] = {};
  size_t same[kKinds] = {};
  size_t surface[kKinds] = {};
  size_t host_same[kKinds] = {};
  size_t host_surface[kKinds] = {};
  double max_offset = 0.0;  // largest |spawned origin − hit point| / mesh size
  size_t total_same() const {
    size_t s = 0;
    for (int k = 0; k < kKinds; ++k) s += same[k] + host_same[k];
    return s;
  }
  size_t total_surface() const {
    size_t s = 0;
    for (int k = 0; k < kKinds; ++k) s += surface[k] + host_surface[k];
    return s;
  }
  void add(const Tally& o) {
    for (int k = 0; k < kKinds; ++k) {
      rays[k] += o.rays[k], same[k] += o.same[k], surface[k] += o.surface[k];
      host_same[k] += o.host_same[k], host_surface[k] += o.host_surface[k];
    }
    max_offset = std::max(max_offset, o.max_offset);
  }
};

clpt_float4 spawn_param(uint32_t mode, const glm::dvec3& v) {
  float m;
  std::memcpy(&m, &mode, 4);
  return clpt_float4{m, float(v.x), float(v.y), float(v.z)};
}

glm::dvec3 random_unit(std::mt19937& rng) {
  std::normal_distribution<double> g;
  for (;;) {
    glm::dvec3 d(g(rng), g(rng), g(rng));
    double l = glm::length(d);
    if (l > 1e-6) return d / l;
  }
}

// method: 0 = the renderer's offset (the error bound of kernels/common.h offset_ray_origin_bound),
// kPrevious = the ulp-based offset_ray_origin it replaced (stress_test.cl), kept for comparison.
constexpr uint32_t kPrevious = 0x100u;

Tally run_case(stress::Device* dev, const Mesh& m, size_t n, uint32_t seed, uint32_t method,
               bool near_center = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const bool convex = m.shape != Shape::Other;
  const Placement& pl = m.placement;
  const double pi = 3.14159265358979323846;
  const double graze = 89.9 * pi / 180.0;
  std::vector<RayRecord> rays;
  std::vector<clpt_float4> params;
  std::vector<uint8_t> kinds, from_inside, far_side, modes;
  while (rays.size() < n) {
    // ---- A target point on the surface: inside a triangle, or on an edge / at a vertex ----
    const uint32_t f = rng() % uint32_t(m.tri.size());
    const glm::dvec3 a(m.p[m.tri[f].x]), b(m.p[m.tri[f].y]), c(m.p[m.tri[f].z]);
    double s1 = std::sqrt(u01(rng)), b1 = s1 * u01(rng), b0 = 1.0 - s1;
    switch (rng() % 8) {
      case 0: b1 = 0.0; break;                // on edge a–c
      case 1: b0 = 0.0, b1 = 1.0 - b1; break;  // on edge b–c
      case 2: b0 = 1.0, b1 = 0.0; break;      // vertex a
      default: break;
    }
    glm::dvec3 p = b0 * a + b1 * b + (1.0 - b0 - b1) * c;
    if (near_center) {
      // Points of the big quad at 1e-6 … 1e-1 of its size from its centre (log-uniform).
      const double r = pl.scale * std::pow(10.0, -1.0 - 5.0 * u01(rng));
      const double phi = 2 * pi * u01(rng);
      p = pl.to_world(glm::dvec3(r / pl.scale * std::cos(phi), r / pl.scale * std::sin(phi), 0.0));
    }
    const glm::vec3 pf(p);
    // ---- The primary ray: from outside / inside (convex) or either side (planes) ----
    const glm::dvec3 n_f = m.normal[f];
    const bool inside = convex ? rng() % 2 == 1 : false;
    glm::dvec3 o;
    if (inside) {
      o = pl.to_world(random_unit(rng) * (0.45 * std::cbrt(u01(rng))));
      if (glm::dot(glm::normalize(p - o), n_f) < 0.05) continue;
    } else {
      glm::dvec3 d = random_unit(rng);
      if (glm::dot(d, n_f) > 0.0) d = -d;
      if (!convex && rng() % 2) d = -d;  // planes: from either side
      if (std::fabs(glm::dot(d, n_f)) < 0.2) continue;
      o = p - 3.0 * pl.scale * d;
    }
    const glm::vec3 of(o);
    rays.push_back(RayRecord{stress::f4(of, 0.0f), stress::f4(pf - of, INFINITY)});
    // ---- How the secondary ray leaves: in the frame (t, b, n) of the facing normal ----
    const uint32_t kind = uint32_t(rays.size() % kKinds);
    const bool variant = (rays.size() / kKinds) % 2 == 1;
    const double phi = 2 * pi * u01(rng);
    const glm::dvec3 grazing(std::sin(graze) * std::cos(phi), std::sin(graze) * std::sin(phi), std::cos(graze));
    const double r = std::sqrt(u01(rng));
    const glm::dvec3 cosine(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1.0 - r * r)));
    const glm::dvec3 flip(1, 1, -1);
    bool far = false;
    switch (kind) {
      case kReflect: params.push_back(variant ? spawn_param(2, cosine) : spawn_param(0, {})); break;
      case kThrough:
        far = true;
        params.push_back(variant ? spawn_param(2, cosine * flip) : spawn_param(1, {}));
        break;
      case kGrazing:
        far = variant;
        params.push_back(spawn_param(2, variant ? grazing * flip : grazing));
        break;
      default: params.push_back(spawn_param(3, 2.0 * pl.scale * (variant ? cosine : grazing))); break;
    }
    uint32_t mode_bits;
    std::memcpy(&mode_bits, &params.back().x, 4);
    modes.push_back(uint8_t(mode_bits));
    mode_bits |= method;
    std::memcpy(&params.back().x, &mode_bits, 4);
    kinds.push_back(uint8_t(kind));
    from_inside.push_back(inside ? 1 : 0);
    far_side.push_back(far ? 1 : 0);
  }

  stress::TraceScene sc = stress::make_trace_scene(m);
  dev->load(sc);
  stress::Device::Spawned sp = dev->spawn(rays, params);
  Tally t;
  for (size_t i = 0; i < rays.size(); ++i) {
    const uint32_t left = sp.primary[i].triangle;
    if (left == CLPT_INVALID_INDEX) continue;  // the primary ray missed (a vertex target, rarely)
    const int k = kinds[i];
    ++t.rays[k];
    // A ray that leaves a face of a convex mesh to its outer side leaves the mesh's half-space of
    // that face: nothing may be hit (the face is the one the primary ray hit, which at an edge may be
    // either neighbour). A plane allows no hit on either side.
    // The intended direction: a shadow ray's is recomputed from the offset origin, so take the
    // light point (origin + direction) seen from the hit point.
    const TriangleGeom& g = sc.tris[left];
    const double hu = sp.primary[i].u, hv = sp.primary[i].v;
    const glm::dvec3 hit_p = (1.0 - hu - hv) * glm::dvec3(stress::v3(g.v0)) + hu * glm::dvec3(stress::v3(g.v1)) +
                             hv * glm::dvec3(stress::v3(g.v2));
    const glm::dvec3 o2(stress::v3(sp.secondary[i].origin)), d2(stress::v3(sp.secondary[i].direction));
    const glm::dvec3 leave_dir = modes[i] == 3 ? o2 + d2 - hit_p : d2;
    const bool no_hit_allowed = convex ? glm::dot(leave_dir, m.normal[sc.original[left]]) > 0.0 : true;
    t.max_offset = std::max(t.max_offset, glm::length(o2 - hit_p) / pl.scale);
    const uint32_t hit = sp.secondary_hits[i].triangle;
    t.same[k] += hit == left;
    t.surface[k] += no_hit_allowed && hit != CLPT_INVALID_INDEX;
    if (i % stress::long_factor() == 0) {  // the host re-traces every ray (every k-th, factor k)
      clpt::HostHit h = clpt::intersect_closest(sc.bvh, sc.tris, stress::host_ray(sp.secondary[i]));
      t.host_same[k] += h.triangle == left;
      t.host_surface[k] += no_hit_allowed && h.triangle != CLPT_INVALID_INDEX;
      stress::totals().host_rays += 1;
    }
    if (std::getenv("STRESS_DEBUG") && (hit == left || (no_hit_allowed && hit != CLPT_INVALID_INDEX)))
      std::printf("DEBUG kind %d inside %d far %d: origin (%.9g %.9g %.9g) dir (%g %g %g) hit t=%g tri %u left %u\n", k,
                  from_inside[i], far_side[i], sp.secondary[i].origin.x, sp.secondary[i].origin.y,
                  sp.secondary[i].origin.z, sp.secondary[i].direction.x, sp.secondary[i].direction.y,
                  sp.secondary[i].direction.z, sp.secondary_hits[i].t, hit, left);
  }
  return t;
}

std::string placement_name(const Placement& p) {
  return "scale " + stress::fmt("%g", p.scale) + ", offset " + stress::fmt("%g", glm::length(p.offset));
}
const char* method_name(uint32_t method) { return method ? "offset_ray_origin (previous)" : "error bound (renderer)"; }

void print_header() {
  std::vector<std::string> h = {"mesh", "placement", "offset"}, sep = {"---", "---", "---"};
  for (const char* k : kind_name) {
    h.push_back(std::string(k) + " rays: same / surface (host)");
    sep.push_back("---:");
  }
  h.push_back("max offset / size");
  sep.push_back("---:");
  stress::print_row(h);
  stress::print_row(sep);
}

void report(const std::string& mesh, const Placement& pl, uint32_t method, const Tally& t) {
  std::vector<std::string> row = {mesh, placement_name(pl), method_name(method)};
  for (int k = 0; k < kKinds; ++k)
    row.push_back(std::to_string(t.rays[k]) + ": " + std::to_string(t.same[k]) + " / " + std::to_string(t.surface[k]) +
                  " (" + std::to_string(t.host_same[k]) + " / " + std::to_string(t.host_surface[k]) + ")");
  row.push_back(stress::fmt("%.2g", t.max_offset));
  stress::print_row(row);
}

// Scales 1e-4 … 1e6 near the origin, and offsets 1e3 … 1e7 for the scales that float32 still
// resolves there (an ulp of the offset at most 1e-3 of the size: a mesh of coarser vertices is no
// longer the mesh).
std::vector<Placement> placements() {
  std::vector<Placement> out;
  const glm::dvec3 away = glm::normalize(glm::dvec3(0.48, -0.6, 0.64));
  const glm::dmat3 tilt = stress::rotation({0.3, 1.0, -0.5}, 0.7);
  for (double d : {0.0, 1e3, 1e5, 1e7})
    for (double s : {1e-4, 1e-2, 1.0, 1e2, 1e4, 1e6}) {
      if (d > 0 && stress::ulp(float(d)) > 1e-3 * s) continue;
      Placement p;
      p.scale = s;
      p.rotation = tilt;
      p.offset = d * away;
      out.push_back(p);
    }
  return out;
}

TEST(SelfIntersection, SpawnedRaysDoNotRehitTheSurface) {
  STRESS_REQUIRE_DEVICE();
  const size_t n = stress::sized(1600, 160000);
  std::printf("## Self-intersection, %zu spawned rays per row (device: %s)\n\n", n, dev->name().c_str());
  print_header();
  Tally total[2];
  uint32_t seed = 100;
  for (const MeshD& md : {stress::uv_sphere(24, 48), stress::icosphere(3), stress::cube(), plane_grid(8)})
    for (const Placement& pl : placements()) {
      Mesh m = stress::place(md, pl);
      ++seed;
      for (uint32_t method : {0u, kPrevious}) {
        Tally t = run_case(dev, m, n, seed, method);
        report(m.name, pl, method, t);
        total[method ? 1 : 0].add(t);
        EXPECT_EQ(t.total_same(), 0u) << m.name << ", " << placement_name(pl) << ", " << method_name(method);
        EXPECT_EQ(t.total_surface(), 0u) << m.name << ", " << placement_name(pl) << ", " << method_name(method);
      }
    }
  for (int k = 0; k < 2; ++k) {
    size_t rays = 0;
    for (int j = 0; j < kKinds; ++j) rays += total[k].rays[j];
    std::printf("\ntotal, %s: %zu spawned rays, %zu same-triangle and %zu surface re-hits (device + host), "
                "largest offset %.2g of the mesh size\n",
                method_name(k ? kPrevious : 0), rays, total[k].total_same(), total[k].total_surface(),
                total[k].max_offset);
  }
}

// Large triangles seen close to their centre (and, offset 0, close to the world origin): measured,
// asserted only where the renderer's offset holds (scale 1) and for the proposed offset. The point
// rebuilt from the barycentrics carries the rounding of the vertices (~6e-8 of their magnitude S),
// while offset_ray_origin moves it by ulps of the point itself (256 ulps of |p|, or 1/65536 where
// |p| < 1/32): once S·~2e-7 exceeds that, spawned rays start below the surface. See
// DISABLED_BigTiltedQuadNearTheOrigin for the failing case and the proposed fix.
TEST(SelfIntersection, BigTrianglesNearTheOrigin) {
  STRESS_REQUIRE_DEVICE();
  const size_t n = stress::sized(2000, 200000);
  std::printf("## Self-intersection near the centre of a large two-triangle quad, %zu rays per row\n\n", n);
  print_header();
  uint32_t seed = 500;
  for (double s : {1.0, 1e2, 1e3, 1e4, 1e6}) {
    Placement pl;
    pl.scale = s;
    pl.rotation = stress::rotation({0.3, 1.0, -0.5}, 0.7);
    Mesh m = stress::place(big_quad(), pl);
    ++seed;
    for (uint32_t method : {0u, kPrevious}) {
      Tally t = run_case(dev, m, n, seed, method, true);
      report(m.name, pl, method, t);
      if (s == 1.0 || method == 0u) {
        EXPECT_EQ(t.total_same(), 0u) << "scale " << s << ", " << method_name(method);
        EXPECT_EQ(t.total_surface(), 0u) << "scale " << s << ", " << method_name(method);
      }
    }
  }
}

// Fixed bug (the previous kernels/common.h offset_ray_origin in kernels/integrator.cl spawn_ray):
// a tilted 2 km quad (two triangles, vertices at ±1000) hit within a few metres of its centre at the
// world origin. The hit point is rebuilt from barycentrics of vertices of magnitude 1e3, so it is
// off the plane by up to ~1e-4, but the ulp-based offset moved it by 256 ulps of the point itself
// or, where a coordinate is below 1/32, by 1/65536 ≈ 1.5e-5: about 20 % of the spawned rays
// (reflection, transmission, grazing and shadow rays alike) started on the wrong side and re-hit
// the triangle they left (shadow acne on large tilted planes: roofs, ramps, terrain). The renderer
// now offsets by a bound of the reconstruction error, γ7·Σ|b_i·v_i| per axis projected on the normal,
// and the triangle test rejects t within its own rounding bound (pbrt-v4): zero re-hits.
TEST(SelfIntersection, BigTiltedQuadNearTheOrigin) {
  STRESS_REQUIRE_DEVICE();
  Placement pl;
  pl.scale = 1e3;
  pl.rotation = stress::rotation({0.3, 1.0, -0.5}, 0.7);
  Tally t = run_case(dev, stress::place(big_quad(), pl), 2000, 501, 0, true);
  report("big quad", pl, 0, t);
  EXPECT_EQ(t.total_same(), 0u);
  EXPECT_EQ(t.total_surface(), 0u);
}

}  // namespace
