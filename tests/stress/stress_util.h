// Shared pieces of the stress suite (issue #7): the long-mode switch, closed meshes generated in
// double and rounded to float once per welded vertex (so neighbouring triangles share bit-identical
// vertices, the precondition of a watertight test), a BVH over them in the shared layout, and the
// device side (kernels/tests/stress_test.cl: trace_closest, trace_any, spawn_trace).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "bvh/bvh.h"
#include "bvh/wide_bvh.h"
#include "scene/pack.h"
#include "device/device.h"
#include "shared/layout.h"
#include "test_util.h"

namespace stress {

// ---- Run size ----
// CLPT_STRESS_LONG=1 turns the ctest-sized cases (≤ 60 s in all on a 2-core PoCL machine) into the
// benchmark-sized run (≥ 1e8 rays and paths on PoCL) that prints the tables of
// tests/bench/RESULTS.md. Only the long run asserts timings.
inline bool long_mode() {
  const char* v = std::getenv("CLPT_STRESS_LONG");
  return v && std::strcmp(v, "1") == 0;
}
// CLPT_STRESS_LONG_FACTOR=k (long run only) multiplies the long run's ray and path counts by k
// (a GPU does 10× PoCL's work in less time); the host reference keeps its share by checking every
// k-th ray more sparsely.
inline size_t long_factor() {
  const char* v = std::getenv("CLPT_STRESS_LONG_FACTOR");
  const long k = v ? std::atol(v) : 1;
  return long_mode() && k > 1 ? size_t(k) : 1;
}
inline size_t sized(size_t ctest_count, size_t long_count) {
  return long_mode() ? long_count * long_factor() : ctest_count;
}

// Rays and paths traced by this process, printed at its end (stress_totals.cpp).
struct Totals {
  uint64_t device_rays = 0;  // traversal-kernel rays (spawn_trace: 2 per record)
  uint64_t host_rays = 0;    // host/bvh reference queries
  uint64_t paths = 0;        // camera paths rendered through the C API (pixels × spp)
};
inline Totals& totals() {
  static Totals t;
  return t;
}

// ---- Float helpers ----
inline float ulp(float x) {
  x = std::fabs(x);
  return std::nextafter(x, INFINITY) - x;
}
// x moved k representable floats up (k > 0) or down.
inline float step_ulps(float x, int k) {
  for (; k > 0; --k) x = std::nextafter(x, INFINITY);
  for (; k < 0; ++k) x = std::nextafter(x, -INFINITY);
  return x;
}
inline glm::vec3 v3(const clpt_float4& v) { return glm::vec3(v.x, v.y, v.z); }
inline clpt_float4 f4(const glm::vec3& v, float w) { return clpt_float4{v.x, v.y, v.z, w}; }

// ---- Meshes ----
enum class Shape {
  Sphere,  // every vertex on the unit sphere (UV sphere, subdivided icosahedron): convex
  Cube,    // [-1, 1]^3: convex
  Other    // anything else (a real model): not assumed convex
};

// A mesh in its own (double) coordinates; counter-clockwise = outward for closed convex shapes.
struct MeshD {
  std::string name;
  Shape shape = Shape::Other;
  std::vector<glm::dvec3> p;
  std::vector<glm::uvec3> tri;
};

// A UV sphere with one vertex per pole and the seam welded (the seam column j = segments is j = 0),
// so it is closed: every edge has exactly two triangles.
inline MeshD uv_sphere(int rings, int segments) {
  MeshD m;
  m.name = "uv-sphere " + std::to_string(rings) + "x" + std::to_string(segments);
  m.shape = Shape::Sphere;
  const double pi = 3.14159265358979323846;
  m.p.push_back({0, 1, 0});
  for (int i = 1; i < rings; ++i) {
    const double th = pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * pi * j / segments;
      m.p.push_back({std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)});
    }
  }
  m.p.push_back({0, -1, 0});
  const uint32_t south = uint32_t(m.p.size() - 1);
  auto ring = [&](int i, int j) { return uint32_t(1 + (i - 1) * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) {
    m.tri.push_back({0u, ring(1, j + 1), ring(1, j)});
    for (int i = 1; i < rings - 1; ++i) {
      m.tri.push_back({ring(i, j), ring(i, j + 1), ring(i + 1, j)});
      m.tri.push_back({ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)});
    }
    m.tri.push_back({ring(rings - 1, j), ring(rings - 1, j + 1), south});
  }
  return m;
}

// The 12-triangle cube [-1, 1]^3.
inline MeshD cube() {
  MeshD m;
  m.name = "cube";
  m.shape = Shape::Cube;
  for (int i = 0; i < 8; ++i) m.p.push_back({i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0, i & 4 ? 1.0 : -1.0});
  // Faces as quads (outward counter-clockwise), split along one diagonal.
  const uint32_t q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    m.tri.push_back({f[0], f[1], f[2]});
    m.tri.push_back({f[0], f[2], f[3]});
  }
  return m;
}

// An icosahedron subdivided `levels` times (each triangle into four), vertices pushed to the unit
// sphere; edge midpoints are shared through a map, so the mesh stays closed.
inline MeshD icosphere(int levels) {
  MeshD m;
  m.name = "icosphere " + std::to_string(levels);
  m.shape = Shape::Sphere;
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  const double v[12][3] = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                           {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  for (const auto& x : v) m.p.push_back(glm::normalize(glm::dvec3(x[0], x[1], x[2])));
  m.tri = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
           {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
           {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.p.push_back(glm::normalize(m.p[a] + m.p[b]));
      return mid[key] = uint32_t(m.p.size() - 1);
    };
    std::vector<glm::uvec3> next;
    for (const glm::uvec3& t : m.tri) {
      uint32_t a = midpoint(t.x, t.y), b = midpoint(t.y, t.z), c = midpoint(t.z, t.x);
      next.insert(next.end(), {{t.x, a, c}, {t.y, b, a}, {t.z, c, b}, {a, b, c}});
    }
    m.tri = std::move(next);
  }
  return m;
}

// Where a mesh is put in the world: x_world = rotation · (scale · x) + offset, in double, then
// rounded to float once per vertex.
struct Placement {
  double scale = 1.0;
  glm::dmat3 rotation{1.0};
  glm::dvec3 offset{0.0};
  glm::dvec3 to_world(const glm::dvec3& x) const { return rotation * (scale * x) + offset; }
  glm::dvec3 to_local(const glm::dvec3& x) const { return glm::transpose(rotation) * (x - offset) / scale; }
};

// A rotation by Rodrigues' formula about a unit axis.
inline glm::dmat3 rotation(glm::dvec3 axis, double angle) {
  axis = glm::normalize(axis);
  const double c = std::cos(angle), s = std::sin(angle);
  glm::dmat3 k(0, axis.z, -axis.y, -axis.z, 0, axis.x, axis.y, -axis.x, 0);  // columns
  return glm::dmat3(1.0) + s * k + (1 - c) * k * k;
}

// The float mesh the tracers see, with the adjacency the ray generators need.
struct Mesh {
  std::string name;
  Shape shape = Shape::Other;
  Placement placement;
  std::vector<glm::vec3> p;
  std::vector<glm::uvec3> tri;
  std::vector<glm::dvec3> normal;                            // per triangle, unit, from the float vertices
  std::map<std::pair<uint32_t, uint32_t>, std::vector<uint32_t>> edge_faces;  // (lo, hi) → triangles
  std::vector<std::vector<uint32_t>> vertex_faces;
  bool closed = false;  // every edge has exactly two triangles that use it in opposite directions
};

inline void build_adjacency(Mesh* m) {
  m->normal.clear();
  m->edge_faces.clear();
  m->vertex_faces.assign(m->p.size(), {});
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (uint32_t f = 0; f < m->tri.size(); ++f) {
    const glm::uvec3& t = m->tri[f];
    glm::dvec3 a(m->p[t.x]), b(m->p[t.y]), c(m->p[t.z]);
    glm::dvec3 n = glm::cross(b - a, c - a);
    double len = glm::length(n);
    m->normal.push_back(len > 0 ? n / len : glm::dvec3(0.0));
    for (int k = 0; k < 3; ++k) {
      uint32_t i = t[k], j = t[(k + 1) % 3];
      m->edge_faces[{std::min(i, j), std::max(i, j)}].push_back(f);
      directed[{i, j}] += 1;
      m->vertex_faces[i].push_back(f);
    }
  }
  m->closed = !m->tri.empty();
  for (const auto& [e, faces] : m->edge_faces) {
    if (faces.size() != 2 || directed[{e.first, e.second}] != 1 || directed[{e.second, e.first}] != 1) {
      m->closed = false;
      break;
    }
  }
}

inline Mesh place(const MeshD& src, const Placement& pl) {
  Mesh m;
  m.name = src.name;
  m.shape = src.shape;
  m.placement = pl;
  for (const glm::dvec3& x : src.p) m.p.push_back(glm::vec3(pl.to_world(x)));
  m.tri = src.tri;
  build_adjacency(&m);
  return m;
}

// Welds vertices of equal float position (a loaded model's vertices are split by normals and UVs).
inline Mesh welded(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles,
                   const std::string& name) {
  Mesh m;
  m.name = name;
  std::map<std::tuple<float, float, float>, uint32_t> index;
  std::vector<uint32_t> remap(positions.size());
  for (size_t i = 0; i < positions.size(); ++i) {
    auto key = std::make_tuple(positions[i].x, positions[i].y, positions[i].z);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, uint32_t(m.p.size())).first;
      m.p.push_back(positions[i]);
    }
    remap[i] = it->second;
  }
  for (const glm::uvec3& t : triangles) m.tri.push_back({remap[t.x], remap[t.y], remap[t.z]});
  build_adjacency(&m);
  return m;
}

// ---- BVH in the shared layout ----
// The device traverses the layout a renderer on it would (clpt::use_wide_bvh: CLPT_BVH, else the
// wide BVH on CPUs and the binary one on GPUs); the host references use the binary BVH, which
// indexes the same triangles.
struct TraceScene {
  clpt::Bvh bvh;
  clpt::WideBvh wide;               // empty nodes: not built (CLPT_BVH=binary)
  clpt::BvhLayout layout = clpt::BvhLayout::Auto;
  std::vector<TriangleGeom> tris;   // leaf order
  std::vector<uint32_t> original;   // leaf index → index into the source triangles
  std::vector<uint32_t> leaf;       // source triangle → leaf index
};

inline TraceScene make_trace_scene(const std::vector<glm::vec3>& p, const std::vector<glm::uvec3>& tri) {
  TraceScene s;
  std::vector<clpt::Aabb> boxes(tri.size());
  for (size_t i = 0; i < tri.size(); ++i) {
    boxes[i].min = glm::min(p[tri[i].x], glm::min(p[tri[i].y], p[tri[i].z]));
    boxes[i].max = glm::max(p[tri[i].x], glm::max(p[tri[i].y], p[tri[i].z]));
  }
  s.bvh = clpt::build_bvh(boxes);
  const clpt::PackOptions po = clpt::default_pack_options();
  if (po.wide_bvh) s.wide = clpt::build_wide_bvh(&s.bvh, boxes);
  s.layout = po.wide_bvh ? po.bvh_layout : clpt::BvhLayout::Binary;
  s.original = s.bvh.triangle_order;
  s.leaf.assign(tri.size(), CLPT_INVALID_INDEX);
  for (uint32_t i = 0; i < s.original.size(); ++i) {
    const glm::uvec3& t = tri[s.original[i]];
    s.tris.push_back(TriangleGeom{f4(p[t.x], 0), f4(p[t.y], 0), f4(p[t.z], 0)});
    s.leaf[s.original[i]] = i;
  }
  return s;
}
inline TraceScene make_trace_scene(const Mesh& m) { return make_trace_scene(m.p, m.tri); }

using clpt::host_ray;

// ---- The device side ----
// kernels/tests/stress_test.cl on the suite's device, one program per BVH stack size.
class Device {
 public:
  // The process's device (nullptr when CLPT_TEST_DEVICE names none: the caller skips).
  static Device* get() {
    static std::unique_ptr<Device> d = [] {
      clpt::DeviceEntry e;
      if (!clpt_test::internal_test_device(&e)) return std::unique_ptr<Device>();
      return std::unique_ptr<Device>(new Device(e));
    }();
    return d.get();
  }
  ~Device() {
    for (auto& [size, prog] : programs_) clReleaseProgram(prog);
  }
  std::string name() const { return std::string(queue_.device().info.name); }
  bool wide() const { return wide_; }  // the loaded scene is traversed through its wide BVH
  const clpt::DeviceQueue& queue() const { return queue_; }

  void load(const TraceScene& s) {
    const bool gpu = queue_.device().info.type == CLPT_DEVICE_GPU;
    const bool wide = clpt::use_wide_bvh(s.layout, !s.wide.nodes.empty(), gpu);
    wide_ = wide;
    nodes_ = wide ? buffer(s.wide.nodes, "wide BVH nodes") : buffer(s.bvh.nodes, "BVH nodes");
    tris_ = buffer(s.tris, "triangles");
    // The renderer's option (host/render: depth + 1), rounded up so few programs are built.
    const uint32_t depth = wide ? std::max(s.wide.depth, 1u) : clpt::bvh_stack_size(s.bvh);
    const uint32_t stack = (depth + 1 + 15) / 16 * 16;
    const uint32_t key = stack * 2 + (wide ? 1u : 0u);
    auto it = programs_.find(key);
    if (it == programs_.end())
      it = programs_.emplace(key, clpt_test::build_test_program(queue_, "tests/stress_test.cl",
                                                                "-DCLPT_BVH_STACK_SIZE=" + std::to_string(stack) +
                                                                    (wide ? " -DCLPT_BVH_WIDE" : "")))
               .first;
    program_ = it->second;
  }

  // Closest hits; *seconds (if given) is the best device time of `reps` launches (profiling events).
  std::vector<HitRecord> closest(const std::vector<RayRecord>& rays, double* seconds = nullptr, int reps = 1) {
    std::vector<HitRecord> hits(rays.size());
    run("trace_closest", rays, hits.data(), sizeof(HitRecord), seconds, reps);
    return hits;
  }
  std::vector<uint32_t> any(const std::vector<RayRecord>& rays, double* seconds = nullptr, int reps = 1) {
    std::vector<uint32_t> occluded(rays.size());
    run("trace_any", rays, occluded.data(), sizeof(uint32_t), seconds, reps);
    return occluded;
  }

  struct Spawned {
    std::vector<HitRecord> primary;
    std::vector<RayRecord> secondary;
    std::vector<HitRecord> secondary_hits;
  };
  // spawn_trace: spawn[i] = (mode as uint bits, x, y, z), see stress_test.cl.
  Spawned spawn(const std::vector<RayRecord>& rays, const std::vector<clpt_float4>& spawn_params) {
    Spawned out;
    const size_t n = rays.size();
    out.primary.resize(n);
    out.secondary.resize(n);
    out.secondary_hits.resize(n);
    if (n == 0) return out;
    cl_context ctx = queue_.context();
    clpt::DeviceBuffer rb(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(RayRecord), rays.data(), "rays");
    clpt::DeviceBuffer sb(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(clpt_float4),
                          spawn_params.data(), "spawn parameters");
    clpt::DeviceBuffer ph(ctx, CL_MEM_WRITE_ONLY, n * sizeof(HitRecord), nullptr, "primary hits");
    clpt::DeviceBuffer sr(ctx, CL_MEM_WRITE_ONLY, n * sizeof(RayRecord), nullptr, "secondary rays");
    clpt::DeviceBuffer sh(ctx, CL_MEM_WRITE_ONLY, n * sizeof(HitRecord), nullptr, "secondary hits");
    cl_int err = CL_SUCCESS;
    cl_kernel k = clCreateKernel(program_, "spawn_trace", &err);
    clpt::check_cl(err, "clCreateKernel", "spawn_trace");
    clpt::set_kernel_args(k, "spawn_trace", nodes_.get(), tris_.get(), rb.get(), sb.get(), ph.get(), sr.get(),
                          sh.get(), uint32_t(n));
    clpt::check_cl(clEnqueueNDRangeKernel(queue_.queue(), k, 1, nullptr, &n, nullptr, 0, nullptr, nullptr),
                   "clEnqueueNDRangeKernel", "spawn_trace");
    read(ph, out.primary.data(), n * sizeof(HitRecord));
    read(sr, out.secondary.data(), n * sizeof(RayRecord));
    read(sh, out.secondary_hits.data(), n * sizeof(HitRecord));
    clReleaseKernel(k);
    totals().device_rays += 2 * n;
    return out;
  }

 private:
  explicit Device(const clpt::DeviceEntry& e) : queue_(e) {}

  template <typename T>
  clpt::DeviceBuffer buffer(const std::vector<T>& v, const char* what) {
    return clpt::DeviceBuffer(queue_.context(), CL_MEM_READ_ONLY | (v.empty() ? 0 : CL_MEM_COPY_HOST_PTR),
                              v.size() * sizeof(T), v.empty() ? nullptr : v.data(), what);
  }
  void read(const clpt::DeviceBuffer& b, void* dst, size_t bytes) {
    clpt::check_cl(clEnqueueReadBuffer(queue_.queue(), b.get(), CL_TRUE, 0, bytes, dst, 0, nullptr, nullptr),
                   "clEnqueueReadBuffer", "reading stress results");
  }
  void run(const char* kernel, const std::vector<RayRecord>& rays, void* out, size_t out_size, double* seconds,
           int reps) {
    const size_t n = rays.size();
    if (n == 0) return;
    cl_context ctx = queue_.context();
    clpt::DeviceBuffer rb(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(RayRecord), rays.data(), "rays");
    clpt::DeviceBuffer ob(ctx, CL_MEM_WRITE_ONLY, n * out_size, nullptr, "results");
    cl_int err = CL_SUCCESS;
    cl_kernel k = clCreateKernel(program_, kernel, &err);
    clpt::check_cl(err, "clCreateKernel", kernel);
    clpt::set_kernel_args(k, kernel, nodes_.get(), tris_.get(), rb.get(), ob.get(), uint32_t(n));
    double best = 1e30;
    for (int r = 0; r < std::max(reps, 1); ++r) {
      cl_event e = nullptr;
      clpt::check_cl(clEnqueueNDRangeKernel(queue_.queue(), k, 1, nullptr, &n, nullptr, 0, nullptr, &e),
                     "clEnqueueNDRangeKernel", kernel);
      clpt::check_cl(clWaitForEvents(1, &e), "clWaitForEvents", kernel);
      cl_ulong t0 = 0, t1 = 0;
      clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_START, sizeof(t0), &t0, nullptr);
      clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_END, sizeof(t1), &t1, nullptr);
      best = std::min(best, double(t1 - t0) * 1e-9);
      clReleaseEvent(e);
      totals().device_rays += n;
    }
    if (seconds) *seconds = best;
    read(ob, out, n * out_size);
    clReleaseKernel(k);
  }

  clpt::DeviceQueue queue_;
  std::map<uint32_t, cl_program> programs_;
  cl_program program_ = nullptr;
  clpt::DeviceBuffer nodes_, tris_;
  bool wide_ = false;
};

#define STRESS_REQUIRE_DEVICE()                                                                        \
  ::stress::Device* dev = ::stress::Device::get();                                                      \
  if (!dev) GTEST_SKIP() << "no OpenCL device '" << clpt_test::device_spec() << "'"

// A row of a Markdown table, printed by the long run (and by ctest, for the log).
inline void print_row(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const std::string& c : cells) line += " " + c + " |";
  std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}
inline std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace stress
