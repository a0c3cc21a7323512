// Watertightness (issue #7; pbrt-v4 TEST(Triangle, Watertight), Embree verify's WatertightTest):
// rays aimed exactly at the shared vertices and edges of closed meshes, and at points a few ulps off
// them, from outside and from inside, near the origin and 1e3…1e5 away, traced by the device
// kernels (trace_closest / trace_any) and by the host reference (host/bvh). A ray that slips
// between two triangles is a leak; the suite's tolerance for leaks is zero.
//
// What is counted, per mesh and placement, for the device and the host separately:
//   outside  a ray from outside aimed at the target point p (t = 1 at p), entering every triangle
//            around p at least 14.5° off grazing: its closest hit must come no later than p
//            (t ≤ 1 + tol) and any-hit over (0, 1 + tol) must report it ("pass-through" else);
//            for the convex meshes, walking on from hit to hit (tmin = previous t) must find
//            exactly 2 crossings (hits within tol of each other are one crossing: two triangles
//            of a shared edge may both report it, a few ulps apart), and any-hit over
//            (0, 1 − tol) nothing (a hit in front of the mesh);
//   inside   a ray from a point inside a convex mesh towards p: closest hit within tol of p
//            ("escape" when there is none) and exactly 1 crossing.
// tol is 1e-3 of the mesh size plus 32 ulps of the largest coordinate: rounding (and the ulp
// nudges of the targets) move a hit by ulps of the coordinates, while the next crossing of these
// convex shapes is ≥ 0.6 sizes away (rays are drawn so).
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "scene/scene.h"
#include "stress_util.h"

namespace {

using stress::Mesh;
using stress::MeshD;
using stress::Placement;
using stress::Shape;

struct Target {
  glm::vec3 p;
  std::vector<uint32_t> faces;  // triangles that contain p (exactly, or up to its few-ulp nudge)
};

// Distance from x to triangle f (double): the nearest of the plane point (when inside) and the edges.
double point_triangle_distance(const glm::dvec3& x, const Mesh& m, uint32_t f) {
  const glm::dvec3 a(m.p[m.tri[f].x]), b(m.p[m.tri[f].y]), c(m.p[m.tri[f].z]);
  auto seg = [&](const glm::dvec3& p, const glm::dvec3& q) {
    glm::dvec3 e = q - p;
    double l2 = glm::dot(e, e);
    double s = l2 > 0 ? std::clamp(glm::dot(x - p, e) / l2, 0.0, 1.0) : 0.0;
    return glm::length(x - (p + s * e));
  };
  double d = std::min({seg(a, b), seg(b, c), seg(c, a)});
  const glm::dvec3 n = m.normal[f];
  const glm::dvec3 y = x - glm::dot(x - a, n) * n;
  const bool inside = glm::dot(glm::cross(b - a, y - a), n) >= 0 && glm::dot(glm::cross(c - b, y - b), n) >= 0 &&
                      glm::dot(glm::cross(a - c, y - c), n) >= 0;
  return inside ? std::min(d, std::fabs(glm::dot(x - a, n))) : d;
}

// Exact vertices, points on edges (midpoints, random, and within 1…3 ulps of 2^-24 of either end),
// and either of them nudged by up to ±3 ulps per coordinate.
Target random_target(const Mesh& m, const std::vector<std::pair<uint32_t, uint32_t>>& edges, std::mt19937& rng) {
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  Target t;
  const uint32_t kind = rng() % 4;
  if (kind % 2 == 0) {
    const uint32_t v = rng() % uint32_t(m.p.size());
    t.p = m.p[v];
    t.faces = m.vertex_faces[v];
  } else {
    const auto& e = edges[rng() % edges.size()];
    float lambda = 0.5f;
    switch (rng() % 4) {
      case 0: lambda = 0.5f; break;
      case 1: lambda = u01(rng); break;
      case 2: lambda = float(1 + rng() % 3) * 0x1p-24f; break;
      default: lambda = 1.0f - float(1 + rng() % 3) * 0x1p-24f; break;
    }
    const glm::vec3 a = m.p[e.first], b = m.p[e.second];
    t.p = a + (b - a) * lambda;
    t.faces = m.edge_faces.at(e);
  }
  if (kind >= 2)
    for (int c = 0; c < 3; ++c) t.p[c] = stress::step_ulps(t.p[c], int(rng() % 7) - 3);
  // Far from the origin a point 2^-24 of an edge from its end rounds onto the vertex itself, and a
  // nudged point may land on a triangle of the fan: the ray conditions below need every triangle
  // that p is on (within rounding), so take all triangles of the fans near p within 4 ulps.
  std::vector<uint32_t> near;
  for (uint32_t f : t.faces)
    for (int k = 0; k < 3; ++k)
      for (uint32_t g : m.vertex_faces[m.tri[f][k]]) near.push_back(g);
  std::sort(near.begin(), near.end());
  near.erase(std::unique(near.begin(), near.end()), near.end());
  float big = std::max({std::fabs(t.p.x), std::fabs(t.p.y), std::fabs(t.p.z)});
  const double eps = 4.0 * stress::ulp(big);
  for (uint32_t g : near)
    if (std::find(t.faces.begin(), t.faces.end(), g) == t.faces.end() &&
        point_triangle_distance(glm::dvec3(t.p), m, g) <= eps)
      t.faces.push_back(g);
  return t;
}

glm::dvec3 random_unit(std::mt19937& rng) {
  std::normal_distribution<double> g;
  for (;;) {
    glm::dvec3 d(g(rng), g(rng), g(rng));
    double l = glm::length(d);
    if (l > 1e-6) return d / l;
  }
}

// Interval [t0, t1] of the local unit line o + t·d inside the shape's bounding solid (the unit
// sphere or the cube), or t1 < t0 when it misses. Used only to keep the next crossing far.
std::pair<double, double> solid_interval(Shape shape, const glm::dvec3& o, const glm::dvec3& d) {
  if (shape == Shape::Cube) {
    double t0 = -1e300, t1 = 1e300;
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) {
        if (std::fabs(o[a]) > 1.0) return {1, 0};
        continue;
      }
      double ta = (-1.0 - o[a]) / d[a], tb = (1.0 - o[a]) / d[a];
      t0 = std::max(t0, std::min(ta, tb));
      t1 = std::min(t1, std::max(ta, tb));
    }
    return {t0, t1};
  }
  const double b = glm::dot(o, d), c = glm::dot(o, o) - 1.0, disc = b * b - c;
  if (disc < 0) return {1, 0};
  return {-b - std::sqrt(disc), -b + std::sqrt(disc)};
}

struct Counts {
  size_t outside = 0, inside = 0;
  size_t pass_through = 0;      // outside: no hit up to p (closest or any-hit)
  size_t front_hit = 0;         // outside, convex: any-hit in (0, 1 − tol)
  size_t escape = 0;            // inside: no hit at all
  size_t inside_wrong_t = 0;    // inside: first hit not within tol of p
  size_t crossings_wrong = 0;   // convex: not 2 (outside) / 1 (inside) crossings
  size_t leaks() const { return pass_through + front_hit + escape + inside_wrong_t + crossings_wrong; }
  void add(const Counts& o) {
    outside += o.outside, inside += o.inside, pass_through += o.pass_through, front_hit += o.front_hit;
    escape += o.escape, inside_wrong_t += o.inside_wrong_t, crossings_wrong += o.crossings_wrong;
  }
};

struct RaySet {
  std::vector<RayRecord> rays;
  std::vector<float> tol;       // in t units
  std::vector<uint8_t> inside;
  std::vector<Target> targets;
};

RaySet make_rays(const Mesh& m, size_t n, uint32_t seed,
                 const std::function<bool(const Target&)>& keep = nullptr) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  for (const auto& [e, f] : m.edge_faces) edges.push_back(e);
  const bool convex = m.shape != Shape::Other;
  const Placement& pl = m.placement;
  const glm::dmat3 rt = glm::transpose(pl.rotation);
  RaySet s;
  while (s.rays.size() < n) {
    const Target tg = random_target(m, edges, rng);
    if (keep && !keep(tg)) continue;
    const bool inside = convex && (s.rays.size() % 2 == 1);
    glm::dvec3 o;
    bool ok = false;
    for (int attempt = 0; attempt < 64 && !ok; ++attempt) {
      if (inside) {
        glm::dvec3 ol = random_unit(rng) * (0.45 * std::cbrt(u01(rng)));
        o = pl.to_world(ol);
        glm::dvec3 d = glm::normalize(glm::dvec3(tg.p) - o);
        ok = true;
        for (uint32_t f : tg.faces) ok = ok && glm::dot(d, m.normal[f]) > 0.05;
      } else {
        glm::dvec3 d = random_unit(rng);
        // A quarter of the rays have one or two direction components exactly 0 (1/d = ±inf).
        if (rng() % 4 == 0) {
          d[rng() % 3] = 0.0;
          if (rng() % 2) d[rng() % 3] = 0.0;
          if (glm::length(d) == 0.0) continue;
          d = glm::normalize(d);
        }
        // Entering (from the front of) every triangle around p, ≥ 14.5° off grazing; for the real
        // model half of the rays come from the back instead.
        const double sign = (!convex && s.rays.size() % 2 == 1) ? -1.0 : 1.0;
        ok = true;
        for (uint32_t f : tg.faces) ok = ok && sign * glm::dot(d, m.normal[f]) < -0.25;
        if (!ok) continue;
        const double dist = 3.0 * pl.scale;
        o = glm::dvec3(tg.p) - dist * d;
        if (convex) {
          // The far crossing must be ≥ 0.6 sizes beyond p (≥ 2.4 tolerances at 1e5 from the origin).
          auto [t0, t1] = solid_interval(m.shape, pl.to_local(o), rt * d);
          ok = t1 - 3.0 >= 0.6 && t0 <= 3.0 + 1e-3;
        }
      }
    }
    if (!ok) continue;
    const glm::vec3 of(o);
    const glm::vec3 dir = tg.p - of;  // t = 1 at the target (up to the rounding of this difference)
    float big = 0.0f;
    for (int c = 0; c < 3; ++c) big = std::max({big, std::fabs(tg.p[c]), std::fabs(of[c])});
    // Targets nudged by ≤ 3 ulps per coordinate lie ≤ 5.2 ulps off the surface, which moves the hit
    // by up to 1/0.25 times that along a ray 14.5° off grazing: 32 ulps cover it.
    const float tol_dist = float(1e-3 * pl.scale) + 32.0f * stress::ulp(big);
    s.rays.push_back(RayRecord{stress::f4(of, 0.0f), stress::f4(dir, INFINITY)});
    s.tol.push_back(tol_dist / glm::length(dir));
    s.inside.push_back(inside ? 1 : 0);
    s.targets.push_back(tg);
  }
  return s;
}

// Hits along each ray, nearest first, by repeated closest-hit queries with tmin = the last t.
std::vector<std::vector<float>> walk_device(stress::Device* dev, const std::vector<RayRecord>& rays, int max_steps) {
  std::vector<std::vector<float>> ts(rays.size());
  std::vector<uint32_t> active(rays.size());
  for (uint32_t i = 0; i < active.size(); ++i) active[i] = i;
  std::vector<RayRecord> cur = rays;
  for (int step = 0; step < max_steps && !active.empty(); ++step) {
    std::vector<RayRecord> batch;
    for (uint32_t i : active) batch.push_back(cur[i]);
    std::vector<HitRecord> h = dev->closest(batch);
    std::vector<uint32_t> next;
    for (size_t k = 0; k < active.size(); ++k) {
      if (h[k].triangle == CLPT_INVALID_INDEX) continue;
      ts[active[k]].push_back(h[k].t);
      cur[active[k]].origin.w = h[k].t;
      next.push_back(active[k]);
    }
    active.swap(next);
  }
  return ts;
}

std::vector<float> walk_host(const stress::TraceScene& sc, RayRecord r, int max_steps) {
  std::vector<float> ts;
  for (int step = 0; step < max_steps; ++step) {
    clpt::HostHit h = clpt::intersect_closest(sc.bvh, sc.tris, stress::host_ray(r));
    if (h.triangle == CLPT_INVALID_INDEX) break;
    ts.push_back(h.t);
    r.origin.w = h.t;
  }
  stress::totals().host_rays += ts.size() + 1;
  return ts;
}

int crossings(const std::vector<float>& ts, float tol) {
  int n = 0;
  float start = -INFINITY;
  for (float t : ts)
    if (t - start > tol) ++n, start = t;
  return n;
}

// Classifies one ray from its walk (hits nearest first) and its two any-hit answers.
void classify(const RaySet& s, size_t i, bool convex, const std::vector<float>& ts, bool any_to_p, bool any_before_p,
              Counts* c) {
  const float tol = s.tol[i];
  if (s.inside[i]) {
    ++c->inside;
    if (ts.empty()) {
      ++c->escape;
      return;
    }
    if (std::fabs(ts[0] - 1.0f) > tol || !any_to_p) ++c->inside_wrong_t;
    if (crossings(ts, tol) != 1) ++c->crossings_wrong;
    return;
  }
  ++c->outside;
  if (ts.empty() || ts[0] > 1.0f + tol || !any_to_p) ++c->pass_through;
  if (!convex) return;
  if (any_before_p) ++c->front_hit;
  if (crossings(ts, tol) != 2) ++c->crossings_wrong;
}

struct CaseResult {
  Counts device, host;
  size_t disagree = 0;  // closest hit found by one side only
};

CaseResult run_case(stress::Device* dev, const Mesh& m, size_t n, uint32_t seed,
                    const std::function<bool(const Target&)>& keep = nullptr, bool host_every_ray = false) {
  const bool convex = m.shape != Shape::Other;
  RaySet s = make_rays(m, n, seed, keep);
  stress::TraceScene sc = stress::make_trace_scene(m);
  dev->load(sc);
  const int max_steps = 160;  // a vertex of a 48-segment pole is in 48 triangles, each may report it
  std::vector<std::vector<float>> dts = walk_device(dev, s.rays, max_steps);
  std::vector<RayRecord> to_p = s.rays, before_p = s.rays;
  for (size_t i = 0; i < s.rays.size(); ++i) {
    to_p[i].direction.w = 1.0f + s.tol[i];
    before_p[i].direction.w = 1.0f - s.tol[i];
  }
  std::vector<uint32_t> any_to = dev->any(to_p), any_before = dev->any(before_p);
  CaseResult r;
  // The host reference on every ray in ctest, on every 4th in the long run (it is single-threaded;
  // every 4k-th with CLPT_STRESS_LONG_FACTOR=k).
  const size_t host_stride = stress::long_mode() && !host_every_ray ? 4 * stress::long_factor() : 1;
  for (size_t i = 0; i < s.rays.size(); ++i) {
    size_t before = r.device.leaks();
    classify(s, i, convex, dts[i], any_to[i] != 0, any_before[i] != 0, &r.device);
    if (std::getenv("STRESS_DEBUG") && r.device.leaks() != before) {
      // STRESS_DEBUG=1: the leaking rays, for a closer look.
      const RayRecord& ray = s.rays[i];
      std::printf("leak: %s ray (%.9g %.9g %.9g) + t (%.9g %.9g %.9g), tol %g, target on %zu triangles, hits at t =",
                  s.inside[i] ? "inside" : "outside", ray.origin.x, ray.origin.y, ray.origin.z, ray.direction.x,
                  ray.direction.y, ray.direction.z, s.tol[i], s.targets[i].faces.size());
      for (float t : dts[i]) std::printf(" %.9g", t);
      std::printf("\n");
    }
    if (i % host_stride) continue;
    std::vector<float> hts = walk_host(sc, s.rays[i], max_steps);
    bool hto = clpt::intersect_any(sc.bvh, sc.tris, stress::host_ray(to_p[i]));
    bool hbe = clpt::intersect_any(sc.bvh, sc.tris, stress::host_ray(before_p[i]));
    stress::totals().host_rays += 2;
    classify(s, i, convex, hts, hto, hbe, &r.host);
    r.disagree += hts.empty() != dts[i].empty();
  }
  return r;
}

std::vector<Placement> placements() {
  std::vector<Placement> out;
  const glm::dvec3 away = glm::normalize(glm::dvec3(0.48, -0.6, 0.64));
  const glm::dmat3 tilt = stress::rotation({0.3, 1.0, -0.5}, 0.7);
  for (double d : {0.0, 1e3, 1e4, 1e5})
    for (int rotated = 0; rotated < 2; ++rotated) {
      Placement p;
      p.offset = d * away;
      if (rotated) p.rotation = tilt;
      out.push_back(p);
    }
  for (double s : {1e-3, 1e3}) {
    Placement p;
    p.scale = s;
    p.rotation = tilt;
    out.push_back(p);
  }
  return out;
}

std::string placement_name(const Placement& p) {
  return "scale " + stress::fmt("%g", p.scale) + ", offset " + stress::fmt("%g", glm::length(p.offset)) +
         (p.rotation == glm::dmat3(1.0) ? ", axis-aligned" : ", rotated");
}

void print_header() {
  stress::print_row({"mesh", "triangles", "placement", "rays out/in", "device pass-through / front / escape / t / crossings",
                     "host (same)", "device≠host"});
  stress::print_row({"---", "---:", "---", "---:", "---", "---", "---:"});
}

void report(const Mesh& m, const CaseResult& r) {
  auto cells = [](const Counts& c) {
    return std::to_string(c.pass_through) + " / " + std::to_string(c.front_hit) + " / " + std::to_string(c.escape) +
           " / " + std::to_string(c.inside_wrong_t) + " / " + std::to_string(c.crossings_wrong);
  };
  stress::print_row({m.name, std::to_string(m.tri.size()), placement_name(m.placement),
                     std::to_string(r.device.outside) + " / " + std::to_string(r.device.inside), cells(r.device),
                     cells(r.host), std::to_string(r.disagree)});
}

TEST(Watertight, GeneratedMeshesAreClosedAndOutward) {
  for (const MeshD& md : {stress::uv_sphere(24, 48), stress::cube(), stress::icosphere(3)}) {
    Mesh m = stress::place(md, Placement{});
    EXPECT_TRUE(m.closed) << m.name;
    for (size_t f = 0; f < m.tri.size(); ++f) {
      glm::dvec3 c = (glm::dvec3(m.p[m.tri[f].x]) + glm::dvec3(m.p[m.tri[f].y]) + glm::dvec3(m.p[m.tri[f].z])) / 3.0;
      ASSERT_GT(glm::dot(m.normal[f], c), 0.0) << m.name << " triangle " << f << " faces inwards";
    }
  }
}

// Closed convex meshes, every placement: zero leaks on the device and on the host.
TEST(Watertight, ClosedConvexMeshesDoNotLeak) {
  STRESS_REQUIRE_DEVICE();
  const size_t n = stress::sized(3000, 400000);
  std::printf("## Watertightness, %zu rays per row (device: %s)\n\n", n, dev->name().c_str());
  print_header();
  Counts dev_total, host_total;
  size_t disagree = 0;
  uint32_t seed = 1;
  for (const MeshD& md : {stress::uv_sphere(24, 48), stress::cube(), stress::icosphere(3)})
    for (const Placement& pl : placements()) {
      Mesh m = stress::place(md, pl);
      ASSERT_TRUE(m.closed) << m.name << " at " << placement_name(pl);
      CaseResult r = run_case(dev, m, n, seed++);
      report(m, r);
      dev_total.add(r.device);
      host_total.add(r.host);
      disagree += r.disagree;
      EXPECT_EQ(r.device.leaks(), 0u) << m.name << ", " << placement_name(pl) << " (device)";
      EXPECT_EQ(r.host.leaks(), 0u) << m.name << ", " << placement_name(pl) << " (host)";
    }
  std::printf("\ntotal: device %zu rays, %zu leaks; host %zu rays, %zu leaks; device/host disagree %zu\n",
              dev_total.outside + dev_total.inside, dev_total.leaks(), host_total.outside + host_total.inside,
              host_total.leaks(), disagree);
  EXPECT_EQ(disagree, 0u);
}

// The negative control: the same rays find a hole. One triangle of the icosphere is removed and
// rays are aimed at the points of its boundary (edges, vertices, points a few ulps off them): the
// ones that fall into the hole must be counted, by the device and by the host alike.
TEST(Watertight, NegativeControlFindsAHole) {
  STRESS_REQUIRE_DEVICE();
  Placement pl;
  pl.rotation = stress::rotation({0.3, 1.0, -0.5}, 0.7);
  Mesh full = stress::place(stress::icosphere(3), pl);
  const uint32_t removed = 77;
  MeshD md = stress::icosphere(3);
  md.tri.erase(md.tri.begin() + removed);
  Mesh holed = stress::place(md, pl);
  EXPECT_FALSE(holed.closed);
  CaseResult r = run_case(
      dev, holed, 400, 5,
      [&](const Target& t) { return point_triangle_distance(glm::dvec3(t.p), full, removed) < 1e-6; }, true);
  print_header();
  report(holed, r);
  EXPECT_GT(r.device.pass_through, 10u);
  EXPECT_GT(r.host.pass_through, 10u);
}

// A real closed model from the shared scenes, if one is closed once its vertices are welded by
// position (models split vertices along UV seams). Not convex: only pass-through is counted.
TEST(Watertight, RealClosedModelDoesNotLeak) {
  STRESS_REQUIRE_DEVICE();
  const char* candidates[] = {"WaterBottle/PF_WaterBottle_MR.gltf", "DamagedHelmet/DamagedHelmet.gltf",
                              "Suzanne/Suzanne.gltf"};
  bool any_found = false;
  for (const char* c : candidates) {
    std::string path = clpt_test::shared_dir() + "/scenes/" + c;
    if (!clpt_test::file_exists(path)) continue;
    any_found = true;
    clpt::Scene scene = clpt::load_gltf_file(path);
    Mesh m = stress::welded(scene.positions, scene.triangles, c);
    size_t open_edges = 0;
    for (const auto& [e, f] : m.edge_faces) open_edges += f.size() != 2;
    std::printf("%s: %zu triangles, %zu welded vertices, %zu edges not shared by exactly 2 triangles%s\n", c,
                m.tri.size(), m.p.size(), open_edges, m.closed ? " (closed)" : "");
    if (!m.closed) continue;
    glm::vec3 ext = scene.bounds_max - scene.bounds_min;
    m.placement.scale = std::max({ext.x, ext.y, ext.z}) / 2.0;
    const size_t n = stress::sized(4000, 400000);
    print_header();
    CaseResult r = run_case(dev, m, n, 99);
    report(m, r);
    EXPECT_EQ(r.device.leaks(), 0u);
    EXPECT_EQ(r.host.leaks(), 0u);
    return;
  }
  if (!any_found) GTEST_SKIP() << "the shared scenes are absent";
  GTEST_SKIP() << "none of the shared models is closed (the counts are printed above)";
}

}  // namespace
