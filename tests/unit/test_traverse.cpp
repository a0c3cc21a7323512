// The device traversal (kernels/intersect.cl through kernels/tests/traverse_test.cl) against the
// host reference (host/bvh, same float operations): closest hits identical (triangle, bit-equal t,
// up to exact ties between triangles at the same t), any-hit agreeing, on generated meshes and on
// the shared scenes when present.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "bvh/bvh.h"
#include "bvh/wide_bvh.h"
#include "gltf_builder.h"
#include "scene/pack.h"
#include "scene/scene.h"
#include "test_util.h"

namespace {

struct DeviceTraversal {
  std::unique_ptr<clpt::DeviceQueue> queue;
  cl_program program = nullptr;
  uint32_t stack_size = 0;
  ~DeviceTraversal() {
    if (program) clReleaseProgram(program);
  }
};

std::vector<RayRecord> random_rays(const clpt::Scene& s, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  glm::vec3 lo = s.bounds_min, hi = s.bounds_max, ext = hi - lo;
  std::vector<RayRecord> rays;
  for (size_t i = 0; i < n; ++i) {
    glm::vec3 o = lo - 0.25f * ext + 1.5f * ext * glm::vec3(u(rng), u(rng), u(rng));
    glm::vec3 d;
    if (i % 2 == 0 && !s.triangles.empty()) {
      // Aimed at a random point of a random triangle: mostly hits.
      const glm::uvec3& t = s.triangles[rng() % s.triangles.size()];
      float a = u(rng), b = u(rng);
      if (a + b > 1.0f) a = 1.0f - a, b = 1.0f - b;
      glm::vec3 p = s.positions[t.x] + a * (s.positions[t.y] - s.positions[t.x]) +
                    b * (s.positions[t.z] - s.positions[t.x]);
      d = glm::normalize(p - o);
    } else {
      d = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) * 2.0f - 1.0f);
    }
    if (i % 10 == 5) {
      // Along a coordinate axis (±inf reciprocals: a sun at the zenith, an orthographic camera).
      glm::vec3 a(0.0f);
      a[int(rng() % 3u)] = (rng() & 1u) ? 1.0f : -1.0f;
      d = a;
    }
    float tmax = (i % 7 == 3) ? 0.5f * glm::length(ext) : INFINITY;  // some bounded rays
    rays.push_back(RayRecord{clpt_float4{o.x, o.y, o.z, 0.0f}, clpt_float4{d.x, d.y, d.z, tmax}});
  }
  // Hostile rays: they must terminate and report no hit.
  float nan = std::nanf(""), inf = INFINITY;
  rays.push_back(RayRecord{clpt_float4{0, 0, 0, 0}, clpt_float4{nan, nan, nan, inf}});
  rays.push_back(RayRecord{clpt_float4{0, 0, 0, 0}, clpt_float4{0, 0, 0, inf}});
  rays.push_back(RayRecord{clpt_float4{nan, 0, 0, 0}, clpt_float4{0, 0, 1, inf}});
  rays.push_back(RayRecord{clpt_float4{inf, 0, 0, 0}, clpt_float4{-1, 0, 0, inf}});
  rays.push_back(RayRecord{clpt_float4{0, 0, 0, 0}, clpt_float4{inf, 1, 0, inf}});
  return rays;
}

using clpt::host_ray;

// wide: the compressed 8-wide BVH (-DCLPT_BVH_WIDE) instead of the binary one; the reference is then
// brute force or the binary host BVH over the same (re-ordered) triangles.
// extra: more build options (a traversal variant); the work equality with the host twin is checked
// only without them (a variant may keep more boxes and still find the same hits).
void check_scene(const clpt::Scene& scene, bool brute_force, bool wide = false, const std::string& extra = "") {
  clpt::DeviceEntry dev;
  if (!clpt_test::internal_test_device(&dev)) GTEST_SKIP() << "no OpenCL device '" << clpt_test::device_spec() << "'";
  clpt::PackOptions po = clpt::default_pack_options();
  po.wide_bvh = wide;
  clpt::PackedScene packed = clpt::pack_scene(scene, clpt::default_bvh_settings(), po);
  const uint32_t depth = wide ? packed.wide_depth : packed.bvh_depth;
  clpt::DeviceQueue q(dev);
  cl_program program = clpt_test::build_test_program(
      q, "tests/traverse_test.cl",
      // Correctly rounded division: NVIDIA's default approximate division would make device t differ
      // from the host reference by ulps (the renderer does not need bit-identity, this test does).
      "-cl-fp32-correctly-rounded-divide-sqrt -DCLPT_BVH_STACK_SIZE=" + std::to_string(depth + 1) +
          (wide ? " -DCLPT_BVH_WIDE" : "") + extra);
  std::vector<RayRecord> rays = random_rays(scene, 20000, 42);
  const size_t n = rays.size();
  clpt::DeviceBuffer nodes = wide ? clpt::DeviceBuffer(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                                       packed.wide_nodes.size() * sizeof(WideBvhNode),
                                                       packed.wide_nodes.data(), "wide nodes")
                                  : clpt::DeviceBuffer(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                                       packed.nodes.size() * sizeof(BvhNode), packed.nodes.data(),
                                                       "nodes");
  clpt::DeviceBuffer tris(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                          packed.triangles.size() * sizeof(TriangleGeom), packed.triangles.data(), "triangles");
  clpt::DeviceBuffer rb(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(RayRecord), rays.data(), "rays");
  clpt::DeviceBuffer hb(q.context(), CL_MEM_WRITE_ONLY, n * sizeof(HitRecord), nullptr, "hits");
  clpt::DeviceBuffer ob(q.context(), CL_MEM_WRITE_ONLY, n * sizeof(uint32_t), nullptr, "occluded");
  cl_int err;
  cl_kernel kc = clCreateKernel(program, "trace_closest", &err);
  ASSERT_EQ(err, CL_SUCCESS);
  cl_kernel ka = clCreateKernel(program, "trace_any", &err);
  ASSERT_EQ(err, CL_SUCCESS);
  uint32_t count = static_cast<uint32_t>(n);
  clpt::set_kernel_args(kc, "trace_closest", nodes.get(), tris.get(), rb.get(), hb.get(), count);
  clpt::set_kernel_args(ka, "trace_any", nodes.get(), tris.get(), rb.get(), ob.get(), count);
  ASSERT_EQ(clEnqueueNDRangeKernel(q.queue(), kc, 1, nullptr, &n, nullptr, 0, nullptr, nullptr), CL_SUCCESS);
  ASSERT_EQ(clEnqueueNDRangeKernel(q.queue(), ka, 1, nullptr, &n, nullptr, 0, nullptr, nullptr), CL_SUCCESS);
  std::vector<HitRecord> hits(n);
  std::vector<uint32_t> occluded(n);
  ASSERT_EQ(clEnqueueReadBuffer(q.queue(), hb.get(), CL_TRUE, 0, n * sizeof(HitRecord), hits.data(), 0, nullptr, nullptr),
            CL_SUCCESS);
  ASSERT_EQ(clEnqueueReadBuffer(q.queue(), ob.get(), CL_TRUE, 0, n * sizeof(uint32_t), occluded.data(), 0, nullptr, nullptr),
            CL_SUCCESS);
  clReleaseKernel(kc);
  clReleaseKernel(ka);
  clReleaseProgram(program);

  clpt::Bvh host_bvh;
  host_bvh.nodes = packed.nodes;
  host_bvh.depth = packed.bvh_depth;
  size_t hit_count = 0, mismatches = 0, ties = 0;
  for (size_t i = 0; i < n; ++i) {
    const clpt::HostRay r = host_ray(rays[i]);
    clpt::HostHit ref = brute_force ? clpt::intersect_brute_force(packed.triangles, r)
                                    : clpt::intersect_closest(host_bvh, packed.triangles, r);
    const HitRecord& h = hits[i];
    bool ref_hit = ref.triangle != CLPT_INVALID_INDEX;
    hit_count += ref_hit;
    if (ref_hit != (h.triangle != CLPT_INVALID_INDEX)) {
      if (++mismatches < 10) ADD_FAILURE() << "ray " << i << ": device hit " << (h.triangle != CLPT_INVALID_INDEX) << ", host " << ref_hit;
      continue;
    }
    EXPECT_EQ(occluded[i], ref_hit ? 1u : 0u) << "any-hit disagrees with closest hit for ray " << i;
    if (!ref_hit) continue;
    uint32_t td, tr;
    std::memcpy(&td, &h.t, 4);
    std::memcpy(&tr, &ref.t, 4);
    if (td != tr) {
      if (++mismatches < 10) ADD_FAILURE() << "ray " << i << ": t device " << h.t << " host " << ref.t;
    } else if (h.triangle != ref.triangle) {
      ++ties;  // two triangles at exactly the same distance (shared edge or vertex): either is right
    }
  }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_LT(ties, n / 100) << "exact ties should be rare";

  if (!extra.empty()) return;
  // The same culling, not only the same hits: each ray's work (nodes visited + triangles tested)
  // on the device equals the host twin's. A box test that keeps a box the host culls finds the same
  // hits and costs more, which only this catches (the wide BVH's NaN far distance behind a zero
  // direction component, fixed in intersect.cl, visited most of the tree for axis-aligned rays).
  {
    cl_program counted = clpt_test::build_test_program(
        q, "tests/traverse_test.cl",
        "-cl-fp32-correctly-rounded-divide-sqrt -DCLPT_TRAV_COUNT -DCLPT_BVH_STACK_SIZE=" + std::to_string(depth + 1) +
            (wide ? " -DCLPT_BVH_WIDE" : ""));
    cl_kernel kw = clCreateKernel(counted, "trace_work", &err);
    ASSERT_EQ(err, CL_SUCCESS);
    clpt::DeviceBuffer wb(q.context(), CL_MEM_WRITE_ONLY, n * sizeof(cl_uint2), nullptr, "work");
    clpt::set_kernel_args(kw, "trace_work", nodes.get(), tris.get(), rb.get(), wb.get(), count);
    ASSERT_EQ(clEnqueueNDRangeKernel(q.queue(), kw, 1, nullptr, &n, nullptr, 0, nullptr, nullptr), CL_SUCCESS);
    std::vector<cl_uint2> work(n);
    ASSERT_EQ(clEnqueueReadBuffer(q.queue(), wb.get(), CL_TRUE, 0, n * sizeof(cl_uint2), work.data(), 0, nullptr, nullptr),
              CL_SUCCESS);
    clReleaseKernel(kw);
    clReleaseProgram(counted);
    clpt::WideBvh host_wide;
    host_wide.nodes = packed.wide_nodes;
    host_wide.depth = packed.wide_depth;
    size_t differ = 0;
    uint64_t device_total = 0, host_total = 0;
    for (size_t i = 0; i < n; ++i) {
      const clpt::HostRay r = host_ray(rays[i]);
      clpt::TraversalStats sc, sa;
      if (wide) {
        clpt::intersect_closest_wide(host_wide, packed.triangles, r, &sc);
        clpt::intersect_any_wide(host_wide, packed.triangles, r, &sa);
      } else {
        clpt::intersect_closest(host_bvh, packed.triangles, r, &sc);
        clpt::intersect_any(host_bvh, packed.triangles, r, &sa);
      }
      const uint64_t hc = sc.nodes + sc.triangles, ha = sa.nodes + sa.triangles;
      device_total += uint64_t(work[i].s[0]) + work[i].s[1];
      host_total += hc + ha;
      if (work[i].s[0] != hc || work[i].s[1] != ha) {
        if (++differ <= 5)
          ADD_FAILURE() << "ray " << i << " (direction " << r.direction.x << ", " << r.direction.y << ", "
                        << r.direction.z << "): device work closest " << work[i].s[0] << " any " << work[i].s[1]
                        << ", host " << hc << " / " << ha;
      }
    }
    EXPECT_EQ(differ, 0u) << "rays whose device traversal work differs from the host twin's";
    std::printf("work (nodes + triangles, closest + any) per ray: device %.1f, host %.1f\n",
                double(device_total) / double(n), double(host_total) / double(n));
  }
  EXPECT_GT(hit_count, n / 3) << "the ray set should hit the geometry often";
  std::printf("%zu rays, %zu hits, %zu exact ties, %s BVH depth %u\n", n, hit_count, ties, wide ? "wide" : "binary",
              depth);
}

clpt::Scene generated_scene() {
  clpt_test::GltfBuilder b;
  b.materials.push_back(clpt_test::GltfMaterial{});
  b.meshes.push_back(clpt_test::uv_sphere(0, 0, 0, 1, 24, 48, 0));
  b.meshes.push_back(clpt_test::uv_sphere(1.5f, 0.3f, -0.2f, 0.6f, 16, 32, 0));
  b.meshes.push_back(clpt_test::uv_sphere(-1.2f, -0.5f, 0.4f, 0.3f, 12, 24, 0));
  std::string js = b.json();
  return clpt::load_gltf_memory(js.data(), js.size(), "", "generated spheres");
}

TEST(DeviceTraversal, GeneratedSpheresMatchBruteForce) { check_scene(generated_scene(), true); }

TEST(DeviceTraversal, CornellBoxMatchesBruteForce) { check_scene(clpt::load_default_scene(), true); }

TEST(DeviceTraversal, DamagedHelmetMatchesBruteForce) {
  std::string path = clpt_test::shared_dir() + "/scenes/DamagedHelmet/DamagedHelmet.gltf";
  if (!clpt_test::file_exists(path)) GTEST_SKIP() << path << " not found (the shared scenes are absent)";
  check_scene(clpt::load_gltf_file(path), true);
}

TEST(DeviceTraversal, DamagedHelmetGridMatchesHostBvh) {
  std::string path = clpt_test::shared_dir() + "/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf";
  if (!clpt_test::file_exists(path)) GTEST_SKIP() << path << " not found (the shared scenes are absent)";
  check_scene(clpt::load_gltf_file(path), false);
}

TEST(DeviceTraversal, WideBvhGeneratedSpheresMatchBruteForce) { check_scene(generated_scene(), true, true); }

TEST(DeviceTraversal, WideBvhCornellBoxMatchesBruteForce) { check_scene(clpt::load_default_scene(), true, true); }

// The ray-space decode of the wide BVH's child boxes (opt-in, -DCLPT_BVH_WIDE_RAYSPACE, with its
// error bound): the same closest hits as brute force, axis-aligned and hostile rays included.
// The binary traversal's other stacks (the renderer's CLPT_TRAV_STACK = tnear | whilewhile): the
// same closest hits as brute force (t bit for bit; exact ties aside), axis-aligned rays included.
// Their work differs from the host twin's by design (a t-near pop skips a re-test), so no work check.
TEST(DeviceTraversal, TNearStackMatchesBruteForce) {
  check_scene(generated_scene(), true, false, " -DCLPT_TRAV_STACK_TNEAR");
  check_scene(clpt::load_default_scene(), true, false, " -DCLPT_TRAV_STACK_TNEAR");
}

TEST(DeviceTraversal, WhileWhileMatchesBruteForce) {
  check_scene(generated_scene(), true, false, " -DCLPT_TRAV_WHILE_WHILE");
  check_scene(clpt::load_default_scene(), true, false, " -DCLPT_TRAV_WHILE_WHILE");
}

TEST(DeviceTraversal, WideBvhRaySpaceDecodeMatchesBruteForce) {
  check_scene(generated_scene(), true, true, " -DCLPT_BVH_WIDE_RAYSPACE");
  check_scene(clpt::load_default_scene(), true, true, " -DCLPT_BVH_WIDE_RAYSPACE");
}

TEST(DeviceTraversal, WideBvhBitLoopMatchesBruteForce) {
  check_scene(generated_scene(), true, true, " -DCLPT_BVH_WIDE_BITLOOP");
}

TEST(DeviceTraversal, WideBvhDamagedHelmetMatchesBruteForce) {
  std::string path = clpt_test::shared_dir() + "/scenes/DamagedHelmet/DamagedHelmet.gltf";
  if (!clpt_test::file_exists(path)) GTEST_SKIP() << path << " not found (the shared scenes are absent)";
  check_scene(clpt::load_gltf_file(path), true, true);
}

TEST(DeviceTraversal, WideBvhDamagedHelmetGridMatchesHostBvh) {
  std::string path = clpt_test::shared_dir() + "/scenes/DamagedHelmetGrid/DamagedHelmetGrid.gltf";
  if (!clpt_test::file_exists(path)) GTEST_SKIP() << path << " not found (the shared scenes are absent)";
  check_scene(clpt::load_gltf_file(path), false, true);
}

}  // namespace
