// Hostile rays (issue #7; Embree verify's NaN/Inf ray tests): NaN, Inf and zero directions, NaN and
// Inf origins, origins at ±FLT_MAX, NaN / empty / inverted [tmin, tmax], denormal and huge
// directions, traced directly with the traversal kernels (trace_closest, trace_any) and the host
// reference. Invalid rays (kernels/intersect.cl: a non-finite origin or direction, a zero direction
// or !(tmin < tmax)) must terminate with no hit. Valid but extreme rays must terminate and agree
// with the host reference (a ray from (−FLT_MAX, y, z) along +x does hit the scene, at t ≈ FLT_MAX:
// that is the right answer for a finite ray, so "no hit" is required of invalid rays only). Both
// tests assert termination, those answers, and that hostile rays cost at most 2.5× normal rays, per
// category and mixed, in work: inner nodes visited + triangles tested per ray on the host reference
// traversal (clpt::TraversalStats), whose box and triangle tests are the kernel's operations, so the
// bound is deterministic. Device time (OpenCL profiling events) is printed, never asserted: it is
// noisy on a shared machine, and on a CPU denormal arithmetic alone can cost several times more.
#include <cfloat>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>

#include "stress_util.h"

namespace {

using stress::Mesh;
using stress::Placement;

struct Category {
  std::string name;
  bool invalid;  // must report no hit
  std::function<RayRecord(const RayRecord& normal, std::mt19937& rng)> make;
};

std::vector<Category> categories() {
  const float nan = std::nanf(""), inf = INFINITY, fmax = FLT_MAX;
  auto with_dir = [](RayRecord r, float x, float y, float z) {
    r.direction.x = x, r.direction.y = y, r.direction.z = z;
    return r;
  };
  auto with_org = [](RayRecord r, float x, float y, float z) {
    r.origin.x = x, r.origin.y = y, r.origin.z = z;
    return r;
  };
  std::vector<Category> c;
  c.push_back({"NaN direction", true, [=](const RayRecord& r, std::mt19937&) { return with_dir(r, nan, nan, nan); }});
  c.push_back({"one NaN direction component", true,
               [=](const RayRecord& r, std::mt19937&) { return with_dir(r, r.direction.x, nan, r.direction.z); }});
  c.push_back({"+Inf direction component", true,
               [=](const RayRecord& r, std::mt19937&) { return with_dir(r, inf, r.direction.y, r.direction.z); }});
  c.push_back({"-Inf direction", true, [=](const RayRecord& r, std::mt19937&) { return with_dir(r, -inf, -inf, -inf); }});
  c.push_back({"zero direction", true, [=](const RayRecord& r, std::mt19937&) { return with_dir(r, 0.0f, 0.0f, 0.0f); }});
  c.push_back({"-0 direction", true, [=](const RayRecord& r, std::mt19937&) { return with_dir(r, -0.0f, -0.0f, -0.0f); }});
  c.push_back({"NaN origin component", true,
               [=](const RayRecord& r, std::mt19937&) { return with_org(r, r.origin.x, r.origin.y, nan); }});
  c.push_back({"Inf origin", true, [=](const RayRecord& r, std::mt19937&) { return with_org(r, inf, inf, -inf); }});
  c.push_back({"tmin NaN", true, [=](RayRecord r, std::mt19937&) { r.origin.w = nan; return r; }});
  c.push_back({"tmax NaN", true, [=](RayRecord r, std::mt19937&) { r.direction.w = nan; return r; }});
  c.push_back({"tmin = tmax", true, [=](RayRecord r, std::mt19937&) { r.origin.w = r.direction.w = 1.0f; return r; }});
  c.push_back({"tmin = +Inf", true, [=](RayRecord r, std::mt19937&) { r.origin.w = inf; return r; }});
  c.push_back({"tmax = -Inf", true, [=](RayRecord r, std::mt19937&) { r.direction.w = -inf; return r; }});
  // Valid rays: finite origin and direction, tmin < tmax.
  c.push_back({"origin +FLT_MAX (all), towards the scene", false, [=](RayRecord r, std::mt19937&) {
                 r = with_org(r, fmax, fmax, fmax);
                 return with_dir(r, -0.57735f, -0.57735f, -0.57735f);
               }});
  c.push_back({"origin (-FLT_MAX, y, z), along +x", false, [=](RayRecord r, std::mt19937&) {
                 r = with_org(r, -fmax, r.origin.y * 0.1f, r.origin.z * 0.1f);
                 return with_dir(r, 1.0f, 0.0f, 0.0f);
               }});
  c.push_back({"origin ±FLT_MAX components, random direction", false, [=](RayRecord r, std::mt19937& rng) {
                 return with_org(r, rng() % 2 ? fmax : -fmax, rng() % 2 ? fmax : -fmax, rng() % 2 ? fmax : -fmax);
               }});
  c.push_back({"denormal direction (1e-45)", false, [=](RayRecord r, std::mt19937&) {
                 return with_dir(r, std::copysign(1e-45f, r.direction.x), std::copysign(1e-45f, r.direction.y),
                                 std::copysign(1e-45f, r.direction.z));
               }});
  c.push_back({"huge direction (×1e38)", false, [=](RayRecord r, std::mt19937&) {
                 return with_dir(r, r.direction.x * 1e38f, r.direction.y * 1e38f, r.direction.z * 1e38f);
               }});
  c.push_back({"tmin = -Inf (a line)", false, [=](RayRecord r, std::mt19937&) { r.origin.w = -inf; return r; }});
  c.push_back({"tmax = FLT_MAX, origin 1e30 away", false, [=](RayRecord r, std::mt19937&) {
                 r = with_org(r, r.origin.x - 1e30f * r.direction.x, r.origin.y - 1e30f * r.direction.y,
                              r.origin.z - 1e30f * r.direction.z);
                 r.direction.w = fmax;
                 return r;
               }});
  return c;
}

// A few thousand triangles: a UV sphere, a subdivided icosahedron and a cube side by side.
stress::TraceScene scene(std::vector<glm::vec3>* p_out, std::vector<glm::uvec3>* t_out) {
  std::vector<glm::vec3> p;
  std::vector<glm::uvec3> t;
  auto add = [&](const Mesh& m) {
    const uint32_t base = uint32_t(p.size());
    p.insert(p.end(), m.p.begin(), m.p.end());
    for (const glm::uvec3& x : m.tri) t.push_back(x + base);
  };
  Placement a, b, c;
  a.offset = {-2.5, 0, 0};
  c.offset = {2.5, 0.3, -0.4};
  c.rotation = stress::rotation({1, 1, 0}, 0.5);
  add(stress::place(stress::uv_sphere(24, 48), a));
  add(stress::place(stress::icosphere(3), b));
  add(stress::place(stress::cube(), c));
  *p_out = p;
  *t_out = t;
  return stress::make_trace_scene(p, t);
}

// Rays from a box 1.5× the scene's, half aimed at random points of random triangles, half in
// random directions; some bounded.
std::vector<RayRecord> normal_rays(const std::vector<glm::vec3>& p, const std::vector<glm::uvec3>& t, size_t n,
                                   uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<RayRecord> rays;
  for (size_t i = 0; i < n; ++i) {
    glm::vec3 o(-5.0f + 10.0f * u(rng), -2.0f + 4.0f * u(rng), -2.0f + 4.0f * u(rng));
    glm::vec3 d;
    if (i % 2 == 0) {
      const glm::uvec3& tr = t[rng() % t.size()];
      float a = u(rng), b = u(rng);
      if (a + b > 1.0f) a = 1.0f - a, b = 1.0f - b;
      d = glm::normalize(p[tr.x] + a * (p[tr.y] - p[tr.x]) + b * (p[tr.z] - p[tr.x]) - o);
    } else {
      d = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) * 2.0f - 1.0f);
    }
    rays.push_back(RayRecord{stress::f4(o, 0.0f), stress::f4(d, i % 7 == 3 ? 3.0f : INFINITY)});
  }
  return rays;
}

// Work per ray on the host twin of the device's traversal (the wide BVH's when the device traverses
// it, else the binary one's): inner nodes visited + triangles tested.
double work(const stress::TraceScene& sc, const std::vector<RayRecord>& rays, bool any) {
  clpt::TraversalStats st;
  const bool wide = ::stress::Device::get() && ::stress::Device::get()->wide();
  for (const RayRecord& rr : rays) {
    const clpt::HostRay hr = stress::host_ray(rr);
    if (wide && any) clpt::intersect_any_wide(sc.wide, sc.tris, hr, &st);
    else if (wide) clpt::intersect_closest_wide(sc.wide, sc.tris, hr, &st);
    else if (any) clpt::intersect_any(sc.bvh, sc.tris, hr, &st);
    else clpt::intersect_closest(sc.bvh, sc.tris, hr, &st);
  }
  return rays.empty() ? 0.0 : double(st.triangles + st.nodes) / double(rays.size());
}

// Hit or miss alike, and the same t: within 1e-5 of t (the kernel is built like the renderer's,
// without -cl-fp32-correctly-rounded-divide-sqrt, and NVIDIA's default division is not exact),
// or within twice the host's error bound of its t (HostHit::t_error: both t's lie within their
// bound of the exact t; it grows where the edge functions or the t sum cancel, as for rays of huge
// directions (×1e38), whose t are ~1e-38, where NVIDIA once differed by 2.6e-5 of t on the same
// triangle), plus two ulps of the subnormal spacing (2^-149) for the final ×2^-64 of such rays.
float hit_tolerance(const clpt::HostHit& h) {
  return 1e-5f * std::fabs(h.t) + 2.0f * h.t_error + 2.0f * std::numeric_limits<float>::denorm_min();
}
bool same_hit(const HitRecord& d, const clpt::HostHit& h) {
  if ((d.triangle == CLPT_INVALID_INDEX) != (h.triangle == CLPT_INVALID_INDEX)) return false;
  return d.triangle == CLPT_INVALID_INDEX || std::fabs(d.t - h.t) <= hit_tolerance(h);
}

TEST(HostileRays, TerminateWithTheRightAnswer) {
  STRESS_REQUIRE_DEVICE();
  std::vector<glm::vec3> p;
  std::vector<glm::uvec3> t;
  stress::TraceScene sc = scene(&p, &t);
  dev->load(sc);
  const size_t n = stress::sized(1 << 11, 1 << 17);
  std::vector<RayRecord> normal = normal_rays(p, t, n, 3);
  const int reps = stress::long_mode() ? 3 : 2;
  double t_closest = 0, t_any = 0;
  dev->closest(normal, &t_closest, reps);
  dev->any(normal, &t_any, reps);
  std::printf("## Hostile rays: %zu rays per batch, device time best of %d (device: %s)\n\n", n, reps,
              dev->name().c_str());
  const double w_closest = work(sc, normal, false), w_any = work(sc, normal, true);
  std::printf("normal rays: closest %.3f ms, any %.3f ms; work (nodes + triangles) per ray: closest %.1f, any %.1f\n\n",
              1e3 * t_closest, 1e3 * t_any, w_closest, w_any);
  stress::print_row({"rays", "hits (device)", "device ≠ host", "time closest / normal", "time any / normal",
                     "work closest / normal", "work any / normal"});
  stress::print_row({"---", "---:", "---:", "---:", "---:", "---:", "---:"});
  std::vector<RayRecord> mixed;
  std::mt19937 rng(11);
  const std::vector<Category> cats = categories();
  double worst_ratio = 0.0, worst_work = 0.0;
  for (const Category& c : cats) {
    std::vector<RayRecord> rays;
    for (const RayRecord& r : normal) rays.push_back(c.make(r, rng));
    for (size_t i = 0; i < n / cats.size() + 1 && mixed.size() < n; ++i) mixed.push_back(rays[i]);
    double tc = 0, ta = 0;
    std::vector<HitRecord> hits = dev->closest(rays, &tc, reps);
    std::vector<uint32_t> any = dev->any(rays, &ta, reps);
    size_t hit = 0, mismatch = 0, subnormal = 0;  // subnormal: host-checked hits with |t| < FLT_MIN
    double worst_tol = 0.0;  // largest |device t − host t| / hit_tolerance on the same triangle
    const size_t host_stride = (stress::long_mode() ? 16 * stress::long_factor() : 1) * (c.invalid ? 1 : 8);
    for (size_t i = 0; i < rays.size(); ++i) {
      hit += hits[i].triangle != CLPT_INVALID_INDEX;
      EXPECT_EQ(any[i] != 0, hits[i].triangle != CLPT_INVALID_INDEX) << c.name << ", ray " << i;
      if (i % host_stride) continue;
      clpt::HostHit h = clpt::intersect_closest(sc.bvh, sc.tris, stress::host_ray(rays[i]));
      stress::totals().host_rays += 1;
      subnormal += h.triangle != CLPT_INVALID_INDEX && std::fabs(h.t) < FLT_MIN;
      if (h.triangle != CLPT_INVALID_INDEX && hits[i].triangle == h.triangle)
        worst_tol = std::max(worst_tol, double(std::fabs(hits[i].t - h.t)) / double(hit_tolerance(h)));
      if (!same_hit(hits[i], h) && ++mismatch <= 4)
        std::printf("  %s, ray %zu: device t %.9g (triangle %u), host t %.9g ± %.3g (triangle %u)\n", c.name.c_str(),
                    i, double(hits[i].t), hits[i].triangle, double(h.t), double(h.t_error), h.triangle);
    }
    if (subnormal) std::printf("  %s: %zu host-checked hits have a subnormal t\n", c.name.c_str(), subnormal);
    if (worst_tol > 0.0)
      std::printf("  %s: largest |device t - host t| / tolerance on the same triangle %.3g\n", c.name.c_str(), worst_tol);
    if (c.invalid) {
      EXPECT_EQ(hit, 0u) << c.name;
    } else {
      EXPECT_EQ(mismatch, 0u) << c.name;
    }
    const double wc = work(sc, rays, false) / w_closest, wa = work(sc, rays, true) / w_any;
    EXPECT_LE(wc, 2.5) << c.name << ": closest-hit work per ray / normal";
    EXPECT_LE(wa, 2.5) << c.name << ": any-hit work per ray / normal";
    worst_ratio = std::max({worst_ratio, tc / t_closest, ta / t_any});
    worst_work = std::max({worst_work, wc, wa});
    stress::print_row({c.name, std::to_string(hit), std::to_string(mismatch), stress::fmt("%.2f", tc / t_closest),
                       stress::fmt("%.2f", ta / t_any), stress::fmt("%.2f", wc), stress::fmt("%.2f", wa)});
  }
  double tc = 0, ta = 0;
  dev->closest(mixed, &tc, reps);
  dev->any(mixed, &ta, reps);
  const double wc = work(sc, mixed, false) / w_closest, wa = work(sc, mixed, true) / w_any;
  stress::print_row({"**all of the above, mixed**", "", "", stress::fmt("%.2f", tc / t_closest),
                     stress::fmt("%.2f", ta / t_any), stress::fmt("%.2f", wc), stress::fmt("%.2f", wa)});
  std::printf("\nworst single-category ratio: time %.2f, work %.2f\n", worst_ratio, worst_work);
  // The bound of issue #7, on the deterministic work count (device time is printed only).
  EXPECT_LE(wc, 2.5) << "mixed batch, closest-hit work per ray / normal";
  EXPECT_LE(wa, 2.5) << "mixed batch, any-hit work per ray / normal";
}

// Fixed bug: a finite ray whose slab distances all overflow to +Inf passed every box test (tn = tf =
// +Inf satisfies tn <= tf), so it walked the whole tree and tested every triangle: rays from
// (FLT_MAX, FLT_MAX, FLT_MAX) towards the scene measured 56× (closest) / 86× (any) the time of
// normal rays on PoCL, rays with denormal direction components 29× / 40×. No triangle can be
// accepted at t = +Inf (acceptance is t < tmax), so both box tests (kernels/intersect.cl clpt_box,
// host/bvh/traverse.cpp box) now also require tn < +Inf. The deterministic check counts the work on
// the host reference traversal, whose box and triangle tests are the kernel's operations; the
// device time ratio is printed, and asserted by the long (benchmark) run only.
// Fixed later: rays from ~1e30 away (61× / 95×) and rays whose hit lies near FLT_MAX (14×, the cull
// bound tbest·(1 + 2^-16) overflows) collapsed every box to the same t. An origin more than 4096
// scene extents from the root box is now moved along the ray to just before it (clpt_reorigin /
// reorigin, t offset added back), which restores the culling; FarOriginsAreMovedToTheScene.
TEST(HostileRays, OverflowingSlabsDoNotWalkTheWholeTree) {
  STRESS_REQUIRE_DEVICE();
  std::vector<glm::vec3> p;
  std::vector<glm::uvec3> t;
  stress::TraceScene sc = scene(&p, &t);
  dev->load(sc);
  std::vector<RayRecord> normal = normal_rays(p, t, 1 << 14, 3), far = normal, tiny = normal;
  for (RayRecord& r : far) {
    r.origin = clpt_float4{FLT_MAX, FLT_MAX, FLT_MAX, 0.0f};
    r.direction = clpt_float4{-0.57735f, -0.57735f, -0.57735f, INFINITY};
  }
  for (RayRecord& r : tiny)
    r.direction = clpt_float4{std::copysign(1e-45f, r.direction.x), std::copysign(1e-45f, r.direction.y),
                              std::copysign(1e-45f, r.direction.z), INFINITY};
  for (bool any : {false, true}) {
    const double w_normal = work(sc, normal, any), w_far = work(sc, far, any), w_tiny = work(sc, tiny, any);
    std::printf("%s: nodes + triangles per ray: normal %.1f, origin +FLT_MAX %.1f, denormal direction %.1f\n",
                any ? "any hit" : "closest hit", w_normal, w_far, w_tiny);
    EXPECT_LE(w_far, 2.5 * w_normal) << (any ? "any hit" : "closest hit");
    EXPECT_LE(w_tiny, 2.5 * w_normal) << (any ? "any hit" : "closest hit");
  }
  double t_normal = 0, t_far = 0, t_tiny = 0;
  dev->closest(normal, &t_normal, 5);
  dev->closest(far, &t_far, 5);
  dev->closest(tiny, &t_tiny, 5);
  std::printf("closest-hit device time / normal rays: origin +FLT_MAX %.2f, denormal direction %.2f\n",
              t_far / t_normal, t_tiny / t_normal);
}

// Far origins (clpt_reorigin): a ray from far away along a normal ray's line finds the hit the
// normal ray finds (the re-origined traversal is exact near the scene, up to the ulp of the far t),
// brute force agrees with the BVH bit for bit, and the work stays that of a normal ray. Normal rays
// (origins within 4096 extents) are not touched: their results are those of the plain traversal.
TEST(HostileRays, FarOriginsAreMovedToTheScene) {
  STRESS_REQUIRE_DEVICE();
  std::vector<glm::vec3> p;
  std::vector<glm::uvec3> t;
  stress::TraceScene sc = scene(&p, &t);
  dev->load(sc);
  std::vector<RayRecord> normal = normal_rays(p, t, 1 << 12, 5);
  for (float dist : {1e6f, 1e12f, 1e20f, 1e30f}) {
    std::vector<RayRecord> far = normal;
    for (RayRecord& r : far) {
      const glm::vec3 o = stress::v3(r.origin), d = stress::v3(r.direction);
      r.origin = stress::f4(o - dist * d, 0.0f);
      r.direction.w = FLT_MAX;
    }
    const std::vector<HitRecord> hits = dev->closest(far);
    const std::vector<uint32_t> any = dev->any(far);
    size_t same_triangle = 0, normal_hits = 0, device_host = 0, brute = 0;
    for (size_t i = 0; i < far.size(); ++i) {
      const clpt::HostRay hr = stress::host_ray(far[i]);
      const clpt::HostHit h = clpt::intersect_closest(sc.bvh, sc.tris, hr);
      device_host += !same_hit(hits[i], h) || (any[i] != 0) != (h.triangle != CLPT_INVALID_INDEX);
      if (i % 8 == 0) {
        const clpt::HostHit b = clpt::intersect_brute_force(sc.tris, hr);
        brute += b.triangle != h.triangle || std::memcmp(&b.t, &h.t, sizeof(float)) != 0;
      }
      // The same line from its old origin, as a line (tmin = −Inf): its first hit.
      RayRecord line = normal[i];
      line.origin.w = -INFINITY;
      line.direction.w = INFINITY;
      const clpt::HostHit n = clpt::intersect_closest(sc.bvh, sc.tris, stress::host_ray(line));
      if (n.triangle == CLPT_INVALID_INDEX) continue;
      ++normal_hits;
      same_triangle += h.triangle == n.triangle;
    }
    const double w = work(sc, far, false) / work(sc, normal, false);
    // The far origin itself is rounded to ulp(dist) ≈ dist·6e-8, so only the nearer ones still lie
    // on the near ray's line to within the triangles' size.
    std::printf("origin %.0e away: %zu / %zu rays hit the near line's first triangle; work / normal %.2f\n",
                double(dist), same_triangle, normal_hits, w);
    EXPECT_EQ(device_host, 0u) << dist;
    EXPECT_EQ(brute, 0u) << dist;
    EXPECT_LE(w, 2.5) << dist;
    if (dist <= 1e6f) {
      EXPECT_GE(double(same_triangle), 0.5 * double(normal_hits)) << dist;
    }
  }
}

}  // namespace
