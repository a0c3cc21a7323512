// clpt_trace_bench — ray traversal throughput with a traversal-only kernel
// (kernels/tests/traverse_test.cl): rays are generated once, uploaded, and traced repeatedly;
// the time is the device's (OpenCL profiling events), so it excludes transfers.
//
//   clpt_trace_bench [--device D] [--width W] [--height H] [--reps N] SCENE...
//
// Ray sets: primary (the scene camera, one ray per pixel centre), shadow (any-hit, from the primary
// hit points towards the sun direction or (0.4, 1, 0.6)), incoherent (closest-hit, cosine-
// distributed about the normal at the primary hit points: a diffuse bounce). It uses the internal
// stages directly (loader, BVH, device layer): traversal alone is not part of the C API.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "device/device.h"
#include "render/renderer.h"
#include "scene/pack.h"
#include "scene/scene.h"

namespace {

struct Traced {
  double seconds_best = 0.0;
  std::vector<HitRecord> hits;
  std::vector<uint32_t> occluded;
};

double event_seconds(cl_event e) {
  cl_ulong t0 = 0, t1 = 0;
  clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_START, sizeof(t0), &t0, nullptr);
  clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_END, sizeof(t1), &t1, nullptr);
  return double(t1 - t0) * 1e-9;
}

Traced trace(const clpt::DeviceQueue& q, cl_program program, const clpt::DeviceBuffer& nodes,
             const clpt::DeviceBuffer& tris, const std::vector<RayRecord>& rays, bool any, int reps) {
  Traced out;
  cl_int err;
  const char* name = any ? "trace_any" : "trace_closest";
  cl_kernel k = clCreateKernel(program, name, &err);
  clpt::check_cl(err, "clCreateKernel", name);
  size_t n = rays.size();
  clpt::DeviceBuffer rb(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, n * sizeof(RayRecord),
                        rays.data(), "rays");
  clpt::DeviceBuffer ob(q.context(), CL_MEM_WRITE_ONLY, n * (any ? sizeof(uint32_t) : sizeof(HitRecord)),
                        nullptr, "results");
  uint32_t count = uint32_t(n);
  clpt::set_kernel_args(k, name, nodes.get(), tris.get(), rb.get(), ob.get(), count);
  out.seconds_best = 1e30;
  for (int r = 0; r < reps + 1; ++r) {  // the first launch is a warm-up
    cl_event e;
    clpt::check_cl(clEnqueueNDRangeKernel(q.queue(), k, 1, nullptr, &n, nullptr, 0, nullptr, &e),
                   "clEnqueueNDRangeKernel", name);
    clpt::check_cl(clWaitForEvents(1, &e), "clWaitForEvents", name);
    if (r > 0) out.seconds_best = std::min(out.seconds_best, event_seconds(e));
    clReleaseEvent(e);
  }
  if (any) {
    out.occluded.resize(n);
    clEnqueueReadBuffer(q.queue(), ob.get(), CL_TRUE, 0, n * 4, out.occluded.data(), 0, nullptr, nullptr);
  } else {
    out.hits.resize(n);
    clEnqueueReadBuffer(q.queue(), ob.get(), CL_TRUE, 0, n * sizeof(HitRecord), out.hits.data(), 0, nullptr,
                        nullptr);
  }
  clReleaseKernel(k);
  return out;
}

glm::vec3 v3(const clpt_float4& v) { return glm::vec3(v.x, v.y, v.z); }

// The kernel's origin offset (kernels/common.h), so secondary rays start off the surface.
float offset_component(float p, float n) {
  int of_i = int(256.0f * n);
  int bits;
  std::memcpy(&bits, &p, 4);
  bits += p < 0.0f ? -of_i : of_i;
  float p_i;
  std::memcpy(&p_i, &bits, 4);
  return std::fabs(p) < 1.0f / 32.0f ? p + n / 65536.0f : p_i;
}

}  // namespace

int main(int argc, char** argv) {
  std::string device = "";
  uint32_t width = 1920, height = 1080;
  int reps = 5;
  std::vector<std::string> scenes;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--device" && i + 1 < argc) device = argv[++i];
    else if (a == "--width" && i + 1 < argc) width = uint32_t(std::atoi(argv[++i]));
    else if (a == "--height" && i + 1 < argc) height = uint32_t(std::atoi(argv[++i]));
    else if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "usage: clpt_trace_bench [--device D] [--width W] [--height H] [--reps N] SCENE...\n");
      return 2;
    } else scenes.push_back(a);
  }
  try {
    auto devices = clpt::enumerate_devices();
    const clpt::DeviceEntry& dev = devices.at(clpt::select_device(devices, device));
    clpt::DeviceQueue q(dev);
    std::printf("## Ray traversal (%ux%u rays per set, best of %d launches)\n\ndevice: %s (%s, driver %s)\n\n",
                width, height, reps, dev.info.name, dev.info.platform, dev.info.driver_version);
    std::printf("| scene | triangles | BVH depth | primary Mrays/s | shadow (any-hit) Mrays/s | incoherent Mrays/s | primary hit %% |\n");
    std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
    clpt::KernelSources sources = clpt::KernelSources::embedded();
    for (const std::string& path : scenes) {
      clpt::Scene scene = clpt::load_gltf_file(path);
      clpt::PackedScene packed = clpt::pack_scene(scene);
      std::string src = sources.preprocess("tests/traverse_test.cl");
      clpt::ProgramBuildInfo info;
      cl_program program = clpt::build_program(
          q.context(), dev, src, "-cl-std=CL1.2 -DCLPT_BVH_STACK_SIZE=" + std::to_string(packed.bvh_depth + 1),
          "", sources, &info);
      clpt::DeviceBuffer nodes(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                               packed.nodes.size() * sizeof(BvhNode), packed.nodes.data(), "nodes");
      clpt::DeviceBuffer tris(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                              packed.triangles.size() * sizeof(TriangleGeom), packed.triangles.data(), "triangles");

      // ---- Primary rays ----
      Camera cam = clpt::make_camera(scene.camera, width, height);
      std::vector<RayRecord> primary;
      primary.reserve(size_t(width) * height);
      for (uint32_t y = 0; y < height; ++y)
        for (uint32_t x = 0; x < width; ++x) {
          float sx = (2.0f * (x + 0.5f) / width - 1.0f) * cam.aspect * cam.tan_half_fov_y;
          float sy = (1.0f - 2.0f * (y + 0.5f) / height) * cam.tan_half_fov_y;
          glm::vec3 d = glm::normalize(v3(cam.forward) + sx * v3(cam.right) + sy * v3(cam.up));
          primary.push_back(RayRecord{cam.position, clpt_float4{d.x, d.y, d.z, INFINITY}});
        }
      Traced tp = trace(q, program, nodes, tris, primary, false, reps);

      // ---- Secondary rays from the primary hits ----
      glm::vec3 sun = scene.has_sun ? scene.sun.direction : glm::normalize(glm::vec3(0.4f, 1.0f, 0.6f));
      std::mt19937 rng(7);
      std::uniform_real_distribution<float> u01(0.0f, 1.0f);
      std::vector<RayRecord> shadow, bounce;
      size_t hits = 0;
      for (size_t i = 0; i < primary.size(); ++i) {
        const HitRecord& h = tp.hits[i];
        if (h.triangle == CLPT_INVALID_INDEX) continue;
        ++hits;
        const TriangleGeom& g = packed.triangles[h.triangle];
        glm::vec3 p = (1.0f - h.u - h.v) * v3(g.v0) + h.u * v3(g.v1) + h.v * v3(g.v2);
        glm::vec3 n = glm::normalize(glm::cross(v3(g.v1) - v3(g.v0), v3(g.v2) - v3(g.v0)));
        if (glm::dot(n, v3(primary[i].direction)) > 0.0f) n = -n;
        glm::vec3 o(offset_component(p.x, n.x), offset_component(p.y, n.y), offset_component(p.z, n.z));
        shadow.push_back(RayRecord{clpt_float4{o.x, o.y, o.z, 0.0f}, clpt_float4{sun.x, sun.y, sun.z, INFINITY}});
        // Cosine-weighted direction about n.
        glm::vec3 t = std::fabs(n.x) > 0.5f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
        glm::vec3 b1 = glm::normalize(glm::cross(n, t)), b2 = glm::cross(n, b1);
        float r = std::sqrt(u01(rng)), phi = 6.2831853f * u01(rng);
        glm::vec3 d = r * std::cos(phi) * b1 + r * std::sin(phi) * b2 + std::sqrt(std::max(0.0f, 1.0f - r * r)) * n;
        bounce.push_back(RayRecord{clpt_float4{o.x, o.y, o.z, 0.0f}, clpt_float4{d.x, d.y, d.z, INFINITY}});
      }
      double ps = double(primary.size()) / tp.seconds_best / 1e6;
      double ss = 0.0, bs = 0.0;
      if (!shadow.empty()) {
        ss = double(shadow.size()) / trace(q, program, nodes, tris, shadow, true, reps).seconds_best / 1e6;
        bs = double(bounce.size()) / trace(q, program, nodes, tris, bounce, false, reps).seconds_best / 1e6;
      }
      std::string name = path.substr(path.find_last_of('/') + 1);
      std::printf("| %s | %zu | %u | %.1f | %.1f | %.1f | %.1f |\n", name.c_str(), packed.triangles.size(),
                  packed.bvh_depth, ps, ss, bs, 100.0 * hits / primary.size());
      std::fflush(stdout);
      clReleaseProgram(program);
    }
  } catch (const clpt::Error& e) {
    std::fprintf(stderr, "clpt_trace_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
