// clpt_trace_bench — ray traversal throughput with a traversal-only kernel
// (kernels/tests/traverse_test.cl): rays are generated once, uploaded, and traced repeatedly;
// the time is the device's (OpenCL profiling events), so it excludes transfers.
//
//   clpt_trace_bench [--device D] [--width W] [--height H] [--reps N | --repeat N] [--quick]
//                    [--variant NAME]... [--variants all|NAME,NAME,...] [--define X[=Y]]... [--wg N]
//                    [--leaf N] [--wide-children N] [--collapse greedy|sah] [--work] [--tile T] [--bins N]
//                    SCENE...
//
// Traversal variants (issue #3; kernels/tests/traverse_variants.cl, kernels/intersect.cl): each is a set
// of -D build options and launch parameters; `--variants all` measures every one of them, one row per
// scene and variant, and checks that each returns exactly the same closest hits (t bit for bit,
// triangle) and any-hit answers as `base` for every ray (exact ties in t may legitimately go to
// another triangle when the visit order changes; they are counted too). `--define X=Y` (repeatable,
// with `--wg N` for the work-group size) adds a variant named `custom` with those options.
// `wide*` variants traverse the compressed 8-wide BVH (host/bvh/wide_bvh.h) over the same triangles.
// `--quick`: 1 launch per set instead of 5, at 960x540. `--leaf N`: the binary BVH's leaves are split
// down to N triangles (BvhBuildSettings::max_leaf_size, default 4; the wide BVH is collapsed from it).
// `--wide-children N` (2–8): the wide BVH's nodes hold at most N children (build_wide_bvh's
// max_children; `wide_scalar` skips the empty slots, so it then tests at most N boxes a visit).
// `--collapse greedy|sah`: the wide BVH collapsed greedily or (the default, as the renderer) by
// SAH-optimal dynamic programming (WideCollapse).
// `--work`: also the host twins' traversal work per ray (nodes visited, triangles tested; every 16th
// ray of each set), binary and wide BVH: device-independent, so a device's time per ray divided by
// it is that device's cost per node and triangle.
//
// `--bins N`: the binary BVH's SAH bins per axis (default 16, BvhBuildSettings::bin_count).
// `--tile T`: the pixels (so every ray set) in T×T tiles, left to right in strips of T rows, as a
// renderer issues them in tiled work-groups, instead of row by row (the default).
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

#include "bvh/bvh.h"
#include "bvh/wide_bvh.h"
#include "device/device.h"
#include "render/renderer.h"
#include "scene/pack.h"
#include "scene/scene.h"

namespace {

// A traversal variant: build options appended to the baseline's and how it is launched.
struct Variant {
  std::string name;
  std::string defines;      // appended to the build options
  size_t local_size = 0;    // 0: the driver picks
  uint32_t groups_per_cu = 0;  // persistent threads: work-groups per compute unit (0: one work-item per ray)
  bool wide = false;           // the compressed 8-wide BVH (-DCLPT_BVH_WIDE) instead of the binary one
};

std::vector<Variant> all_variants() {
  return {
      {"base", "", 0, 0},
      {"wg32", "", 32, 0},
      {"wg64", "", 64, 0},
      {"wg128", "", 128, 0},
      {"wg256", "", 256, 0},
      {"persistent", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_WG=64", 64, 16},
      {"persistent_b4", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_BATCH=4 -DCLPT_TRAV_WG=64", 64, 16},
      {"lstack64", " -DCLPT_TRAV_STACK_LOCAL -DCLPT_TRAV_WG=64", 64, 0},
      {"lstack32", " -DCLPT_TRAV_STACK_LOCAL -DCLPT_TRAV_WG=32", 32, 0},
      {"tnear", " -DCLPT_TRAV_STACK_TNEAR", 0, 0},
      {"tnear_wg64", " -DCLPT_TRAV_STACK_TNEAR", 64, 0},
      {"dirorder", " -DCLPT_TRAV_ORDER_DIR", 0, 0},
      {"persistent_lstack", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_LOCAL -DCLPT_TRAV_WG=64", 64, 16},
      {"persistent_tnear", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRAV_WG=64", 64, 16},
      {"trisel", " -DCLPT_TRI_SELECT", 0, 0},
      {"persistent_tnear_trisel", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRI_SELECT -DCLPT_TRAV_WG=64", 64, 16},
      {"whilewhile", " -DCLPT_TRAV_WHILE_WHILE", 0, 0},
      {"persistent_whilewhile", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_WHILE_WHILE -DCLPT_TRAV_WG=64", 64, 16},
      // The read-only arguments declared restrict (NVIDIA: loads through the non-coherent cache), and
      // persistent launches of 32 work-groups per compute unit instead of 16 (occupancy).
      {"whilewhile_restrict", " -DCLPT_TRAV_WHILE_WHILE -DCLPT_RESTRICT=restrict", 0, 0},
      {"persistent_tnear_trisel_restrict", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRI_SELECT -DCLPT_TRAV_WG=64 -DCLPT_RESTRICT=restrict", 64, 16},
      {"persistent_whilewhile_restrict", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_WHILE_WHILE -DCLPT_TRAV_WG=64 -DCLPT_RESTRICT=restrict", 64, 16},
      {"persistent_tnear_trisel_g32", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRI_SELECT -DCLPT_TRAV_WG=64", 64, 32},
      {"persistent_whilewhile_g32", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_WHILE_WHILE -DCLPT_TRAV_WG=64", 64, 32},
      // Register caps (NVIDIA's -cl-nv-maxrregcount; skipped on other platforms) with as many
      // persistent work-groups of 64 as the SM's 65536 registers then hold: occupancy for latency.
      {"persistent_tnear_trisel_r64", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRI_SELECT -DCLPT_TRAV_WG=64 -cl-nv-maxrregcount=64", 64, 16},
      {"persistent_tnear_trisel_g20_r48", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRI_SELECT -DCLPT_TRAV_WG=64 -cl-nv-maxrregcount=48", 64, 20},
      {"persistent_tnear_trisel_g24_r40", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRI_SELECT -DCLPT_TRAV_WG=64 -cl-nv-maxrregcount=40", 64, 24},
      {"persistent_tnear_trisel_g32_r32", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_STACK_TNEAR -DCLPT_TRI_SELECT -DCLPT_TRAV_WG=64 -cl-nv-maxrregcount=32", 64, 32},
      {"wide", "", 0, 0, true},
      {"wide_scalar", " -DCLPT_BVH_WIDE_SCALAR", 0, 0, true},
      {"wide_rayspace", " -DCLPT_BVH_WIDE_RAYSPACE", 0, 0, true},
      {"wide_rayspace_trisel", " -DCLPT_BVH_WIDE_RAYSPACE -DCLPT_TRI_SELECT", 0, 0, true},
      {"wide_rayspace_persistent", " -DCLPT_BVH_WIDE_RAYSPACE -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_WG=64", 64, 16, true},
      {"wide_bitloop", " -DCLPT_BVH_WIDE_BITLOOP", 0, 0, true},
      {"wide_rayspace_bitloop", " -DCLPT_BVH_WIDE_RAYSPACE -DCLPT_BVH_WIDE_BITLOOP", 0, 0, true},
      {"wide_wg64", "", 64, 0, true},
      {"wide_persistent", " -DCLPT_TRAV_PERSISTENT -DCLPT_TRAV_WG=64", 64, 16, true},
  };
}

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

Traced trace(const clpt::DeviceQueue& q, cl_program program, const Variant& v, const clpt::DeviceBuffer& nodes,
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
  clpt::DeviceBuffer cb(q.context(), CL_MEM_READ_WRITE, sizeof(uint32_t), nullptr, "ray counter");
  uint32_t count = uint32_t(n);
  clpt::set_kernel_args(k, name, nodes.get(), tris.get(), rb.get(), ob.get(), count, cb.get());
  // Persistent threads: a fixed number of work-groups; otherwise one work-item per ray, rounded up to
  // whole work-groups (the kernel skips i >= count).
  size_t global = n;
  const size_t* local = v.local_size ? &v.local_size : nullptr;
  if (v.groups_per_cu) global = size_t(q.device().info.compute_units) * v.groups_per_cu * v.local_size;
  else if (v.local_size) global = (n + v.local_size - 1) / v.local_size * v.local_size;
  out.seconds_best = 1e30;
  for (int r = 0; r < reps + 1; ++r) {  // the first launch is a warm-up
    const uint32_t zero = 0;
    clpt::check_cl(clEnqueueWriteBuffer(q.queue(), cb.get(), CL_TRUE, 0, sizeof(zero), &zero, 0, nullptr, nullptr),
                   "clEnqueueWriteBuffer", "resetting the ray counter");
    cl_event e;
    clpt::check_cl(clEnqueueNDRangeKernel(q.queue(), k, 1, nullptr, &global, local, 0, nullptr, &e),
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

// Rays whose closest hit differs from the reference's: triangle, or t bit for bit.
size_t hit_mismatches(const std::vector<HitRecord>& a, const std::vector<HitRecord>& b) {
  size_t m = 0;
  for (size_t i = 0; i < a.size(); ++i)
    m += a[i].triangle != b[i].triangle || std::memcmp(&a[i].t, &b[i].t, sizeof(float)) != 0;
  return m;
}
size_t any_mismatches(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  size_t m = 0;
  for (size_t i = 0; i < a.size(); ++i) m += (a[i] != 0) != (b[i] != 0);
  return m;
}

// The host twins' work per ray (TraversalStats: nodes visited, triangles tested) over every 16th
// ray of each set, binary and wide: rows of the --work table.
std::string work_row(const std::string& name, const clpt::PackedScene& packed, const std::vector<RayRecord>& primary,
                     const std::vector<RayRecord>& shadow, const std::vector<RayRecord>& bounce) {
  clpt::Bvh bvh;
  bvh.nodes = packed.nodes;
  bvh.depth = packed.bvh_depth;
  clpt::WideBvh wide;
  wide.nodes = packed.wide_nodes;
  wide.depth = packed.wide_depth;
  // Occupied child slots per wide node (all nodes alike, not weighted by visits).
  double slots = 0.0;
  for (size_t i = 1; i < wide.nodes.size(); ++i)
    for (uint32_t k = 0; k < 8; ++k)
      slots += ((k < 4 ? wide.nodes[i].meta_lo : wide.nodes[i].meta_hi) >> (8 * (k & 3)) & 0xffu) != 0;
  slots /= double(std::max<size_t>(1, wide.nodes.size() - 1));
  std::string out;
  const struct {
    const char* set;
    const std::vector<RayRecord>* rays;
    bool any;
  } sets[] = {{"primary", &primary, false}, {"shadow (any hit)", &shadow, true}, {"incoherent", &bounce, false}};
  for (const auto& st : sets) {
    clpt::TraversalStats b, w;
    size_t n = 0;
    for (size_t i = 0; i < st.rays->size(); i += 16, ++n) {
      const clpt::HostRay r = clpt::host_ray((*st.rays)[i]);
      if (st.any) {
        clpt::intersect_any(bvh, packed.triangles, r, &b);
        clpt::intersect_any_wide(wide, packed.triangles, r, &w);
      } else {
        clpt::intersect_closest(bvh, packed.triangles, r, &b);
        clpt::intersect_closest_wide(wide, packed.triangles, r, &w);
      }
    }
    const double k = n ? 1.0 / double(n) : 0.0;
    char row[256];
    std::snprintf(row, sizeof row, "| %s | %s | %.1f / %.1f | %.1f / %.1f | %.2f |\n", name.c_str(), st.set,
                  double(b.nodes) * k, double(b.triangles) * k, double(w.nodes) * k, double(w.triangles) * k, slots);
    out += row;
  }
  return out;
}

int usage() {
  std::fprintf(stderr,
               "usage: clpt_trace_bench [--device D] [--width W] [--height H] [--reps N | --repeat N] [--quick]\n"
               "                        [--variant NAME]... [--variants all|NAME,NAME,...] [--define X[=Y]]...\n"
               "                        [--wg N] [--leaf N] [--wide-children N] [--collapse greedy|sah] [--work] [--tile T] [--bins N]\n"
               "                        [--optimize PASSES]\n"
               "                        SCENE...\nvariants:");
  for (const Variant& v : all_variants()) std::fprintf(stderr, " %s", v.name.c_str());
  std::fprintf(stderr, "\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string device = "";
  uint32_t width = 1920, height = 1080;
  int reps = 5;
  bool quick = false, size_given = false, reps_given = false;
  std::vector<std::string> scenes, names;
  Variant custom{"custom", "", 0, 0};
  bool have_custom = false;
  clpt::BvhBuildSettings bvh_settings = clpt::default_bvh_settings();  // --optimize overrides CLPT_BVH_OPTIMIZE
  bool work = false;
  uint32_t tile = 0;
  uint32_t wide_children = 8;
  clpt::WideCollapse collapse = clpt::WideCollapse::Sah;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--device" && i + 1 < argc) device = argv[++i];
    else if (a == "--width" && i + 1 < argc) width = uint32_t(std::atoi(argv[++i])), size_given = true;
    else if (a == "--height" && i + 1 < argc) height = uint32_t(std::atoi(argv[++i])), size_given = true;
    else if ((a == "--reps" || a == "--repeat") && i + 1 < argc) reps = std::atoi(argv[++i]), reps_given = true;
    else if (a == "--quick") quick = true;
    else if (a == "--work") work = true;
    else if (a == "--tile" && i + 1 < argc) {
      const int n = std::atoi(argv[++i]);
      if (n < 0 || n > 64) return usage();
      tile = uint32_t(n);
    }
    else if (a == "--collapse" && i + 1 < argc) {
      const std::string c = argv[++i];
      if (c != "greedy" && c != "sah") return usage();
      collapse = c == "sah" ? clpt::WideCollapse::Sah : clpt::WideCollapse::Greedy;
    }
    else if (a == "--wide-children" && i + 1 < argc) {
      const int n = std::atoi(argv[++i]);
      if (n < 2 || n > 8) return usage();
      wide_children = uint32_t(n);
    }
    else if (a == "--bins" && i + 1 < argc) {
      const int n = std::atoi(argv[++i]);
      if (n < 2 || n > 64) return usage();
      bvh_settings.bin_count = n;
    }
    else if (a == "--optimize" && i + 1 < argc) {
      const int n = std::atoi(argv[++i]);
      if (n < 0 || n > 1000) return usage();
      bvh_settings.optimize_passes = uint32_t(n);
    }
    else if (a == "--leaf" && i + 1 < argc) {
      const int n = std::atoi(argv[++i]);
      if (n < 1 || n > 16) return usage();
      bvh_settings.max_leaf_size = uint32_t(n);
    }
    else if (a == "--variant" && i + 1 < argc) names.push_back(argv[++i]);
    else if (a == "--variants" && i + 1 < argc) {
      std::string list = argv[++i];
      if (list == "all") {
        for (const Variant& v : all_variants()) names.push_back(v.name);
      } else {
        for (size_t p = 0; p <= list.size();) {
          size_t c = list.find(',', p);
          if (c == std::string::npos) c = list.size();
          if (c > p) names.push_back(list.substr(p, c - p));
          p = c + 1;
        }
      }
    } else if (a == "--define" && i + 1 < argc) custom.defines += std::string(" -D") + argv[++i], have_custom = true;
    else if (a == "--wg" && i + 1 < argc) custom.local_size = size_t(std::atoi(argv[++i])), have_custom = true;
    else if (!a.empty() && a[0] == '-') return usage();
    else scenes.push_back(a);
  }
  if (quick) {
    if (!reps_given) reps = 1;
    if (!size_given) width = 960, height = 540;
  }
  // The variants to run: base first (the reference of the hit check), each once.
  std::vector<Variant> variants;
  auto add = [&](const Variant& v) {
    for (const Variant& w : variants)
      if (w.name == v.name) return;
    variants.push_back(v);
  };
  add(all_variants().front());
  for (const std::string& n : names) {
    bool found = false;
    for (const Variant& v : all_variants())
      if (v.name == n) add(v), found = true;
    if (!found) {
      std::fprintf(stderr, "clpt_trace_bench: unknown variant '%s'\n", n.c_str());
      return usage();
    }
  }
  if (have_custom) add(custom);
  try {
    auto devices = clpt::enumerate_devices();
    const clpt::DeviceEntry& dev = devices.at(clpt::select_device(devices, device));
    clpt::DeviceQueue q(dev);
    // NVIDIA's build options (-cl-nv-*) only where NVIDIA's compiler takes them.
    if (std::strstr(dev.info.platform, "NVIDIA") == nullptr) {
      for (size_t i = variants.size(); i-- > 1;)
        if (variants[i].defines.find("-cl-nv") != std::string::npos) {
          std::fprintf(stderr, "clpt_trace_bench: variant %s skipped (NVIDIA build options)\n", variants[i].name.c_str());
          variants.erase(variants.begin() + long(i));
        }
    }
    std::printf("## Ray traversal (%ux%u rays per set, best of %d launches)\n\ndevice: %s (%s, driver %s, %u compute units)\n\n",
                width, height, reps, dev.info.name, dev.info.platform, dev.info.driver_version, dev.info.compute_units);
    std::printf("binary BVH of %d SAH bins (--bins), leaves split down to %u triangles (--leaf); wide nodes of at most %u children "
                "(--wide-children), collapsed %s (--collapse); %u passes of subtree reinsertion (--optimize)\n\n",
                bvh_settings.bin_count, bvh_settings.max_leaf_size, wide_children, collapse == clpt::WideCollapse::Sah ? "by SAH" : "greedily",
                bvh_settings.optimize_passes);
    if (tile > 1) std::printf("rays in %ux%u pixel tiles (--tile)\n\n", tile, tile);
    if (variants.size() > 1) {
      std::printf("variants:");
      for (const Variant& v : variants)
        std::printf(" %s = [%s%s%s]", v.name.c_str(), v.defines.empty() ? "" : v.defines.c_str() + 1,
                    v.local_size ? (v.defines.empty() ? "wg " : ", wg ") : "",
                    v.local_size ? std::to_string(v.local_size).c_str() : "");
      std::printf("\n\nmismatches: rays whose closest hit (triangle, t bit for bit) or any-hit answer differs from base's\n\n");
    }
    std::printf("| scene | triangles | BVH depth | variant | primary Mrays/s | shadow (any-hit) Mrays/s | incoherent Mrays/s | primary hit %% | mismatches primary / shadow / incoherent |\n");
    std::printf("|---|---:|---:|---|---:|---:|---:|---:|---:|\n");
    std::fflush(stdout);
    clpt::KernelSources sources = clpt::KernelSources::embedded();
    // incoherent Mrays/s of each variant summed over the scenes, for the summary.
    std::vector<double> sum_primary(variants.size()), sum_shadow(variants.size()), sum_bounce(variants.size());
    size_t total_mismatches = 0;
    std::vector<std::string> work_rows, bvh_rows;
    for (const std::string& path : scenes) {
      clpt::Scene scene = clpt::load_gltf_file(path);
      // Both BVHs over one (re-ordered) triangle array, so every variant traces the same triangles.
      clpt::PackOptions po = clpt::default_pack_options();
      po.wide_bvh = true;
      po.wide_children = wide_children;
      po.wide_collapse = collapse;
      clpt::PackedScene packed = clpt::pack_scene(scene, bvh_settings, po);
      std::string src = sources.preprocess("tests/traverse_variants.cl");
      const std::string base_options = "-cl-std=CL1.2 -DCLPT_BVH_STACK_SIZE=" + std::to_string(packed.bvh_depth + 1);
      clpt::DeviceBuffer nodes(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                               packed.nodes.size() * sizeof(BvhNode), packed.nodes.data(), "nodes");
      clpt::DeviceBuffer wide_nodes(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                    packed.wide_nodes.size() * sizeof(WideBvhNode), packed.wide_nodes.data(),
                                    "wide nodes");
      const std::string wide_options =
          "-cl-std=CL1.2 -DCLPT_BVH_WIDE -DCLPT_BVH_STACK_SIZE=" + std::to_string(packed.wide_depth + 1);
      clpt::DeviceBuffer tris(q.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                              packed.triangles.size() * sizeof(TriangleGeom), packed.triangles.data(), "triangles");
      std::string name = path.substr(path.find_last_of('/') + 1);

      // ---- Primary rays ----
      Camera cam = clpt::make_camera(scene.camera, width, height);
      std::vector<RayRecord> primary;
      primary.reserve(size_t(width) * height);
      // Row by row, or (--tile) tile by tile: strips of T rows, each T×T tile's rows in turn.
      const uint32_t tile_h = tile > 1 ? tile : 1, tile_w = tile > 1 ? tile : width;
      std::vector<std::pair<uint32_t, uint32_t>> pixels;
      pixels.reserve(size_t(width) * height);
      for (uint32_t y0 = 0; y0 < height; y0 += tile_h)
        for (uint32_t x0 = 0; x0 < width; x0 += tile_w)
          for (uint32_t y = y0; y < std::min(height, y0 + tile_h); ++y)
            for (uint32_t x = x0; x < std::min(width, x0 + tile_w); ++x) pixels.emplace_back(x, y);
      for (const auto& [x, y] : pixels) {
        float sx = (2.0f * (x + 0.5f) / width - 1.0f) * cam.aspect * cam.tan_half_fov_y;
        float sy = (1.0f - 2.0f * (y + 0.5f) / height) * cam.tan_half_fov_y;
        glm::vec3 d = glm::normalize(v3(cam.forward) + sx * v3(cam.right) + sy * v3(cam.up));
        primary.push_back(RayRecord{cam.position, clpt_float4{d.x, d.y, d.z, INFINITY}});
      }
      std::vector<RayRecord> shadow, bounce;
      size_t hits = 0;
      Traced ref_p, ref_s, ref_b;
      for (size_t vi = 0; vi < variants.size(); ++vi) {
        const Variant& v = variants[vi];
        clpt::ProgramBuildInfo info;
        cl_program program = clpt::build_program(q.context(), dev, src, (v.wide ? wide_options : base_options) + v.defines,
                                                 "", sources, &info);
        const clpt::DeviceBuffer& vn = v.wide ? wide_nodes : nodes;
        Traced tp = trace(q, program, v, vn, tris, primary, false, reps);
        if (vi == 0) {
          // ---- Secondary rays from base's primary hits (every variant traces the same rays) ----
          glm::vec3 sun = scene.has_sun ? scene.sun.direction : glm::normalize(glm::vec3(0.4f, 1.0f, 0.6f));
          std::mt19937 rng(7);
          std::uniform_real_distribution<float> u01(0.0f, 1.0f);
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
        }
        Traced ts, tb;
        if (!shadow.empty()) {
          ts = trace(q, program, v, vn, tris, shadow, true, reps);
          tb = trace(q, program, v, vn, tris, bounce, false, reps);
        }
        clReleaseProgram(program);
        double ps = double(primary.size()) / tp.seconds_best / 1e6;
        double ss = shadow.empty() ? 0.0 : double(shadow.size()) / ts.seconds_best / 1e6;
        double bs = shadow.empty() ? 0.0 : double(bounce.size()) / tb.seconds_best / 1e6;
        sum_primary[vi] += ps, sum_shadow[vi] += ss, sum_bounce[vi] += bs;
        std::string check = "(reference)";
        if (vi == 0) {
          ref_p = std::move(tp), ref_s = std::move(ts), ref_b = std::move(tb);
        } else {
          const size_t mp = hit_mismatches(tp.hits, ref_p.hits), ms = any_mismatches(ts.occluded, ref_s.occluded),
                       mb = hit_mismatches(tb.hits, ref_b.hits);
          total_mismatches += mp + ms + mb;
          check = std::to_string(mp) + " / " + std::to_string(ms) + " / " + std::to_string(mb);
        }
        std::printf("| %s | %zu | %u | %s | %.1f | %.1f | %.1f | %.1f | %s |\n", name.c_str(), packed.triangles.size(),
                    v.wide ? packed.wide_depth : packed.bvh_depth, v.name.c_str(), ps, ss, bs, 100.0 * hits / primary.size(), check.c_str());
        std::fflush(stdout);
      }
      if (work) work_rows.push_back(work_row(name, packed, primary, shadow, bounce));
      char bvh_row[256];
      std::snprintf(bvh_row, sizeof bvh_row, "| %s | %.2f | %u | %.3f |\n", name.c_str(), packed.bvh_sah_cost,
                    packed.bvh_depth, packed.bvh_build_seconds);
      bvh_rows.push_back(bvh_row);
    }
    std::printf("\n| scene | binary BVH SAH cost | depth | build s (both BVHs) |\n|---|---:|---:|---:|\n");
    for (const std::string& r : bvh_rows) std::printf("%s", r.c_str());
    if (!work_rows.empty()) {
      std::printf("\n| scene | ray set | binary: nodes / triangles per ray | wide: nodes / triangles per ray | wide: "
                  "occupied slots per node |\n|---|---|---:|---:|---:|\n");
      for (const std::string& r : work_rows) std::printf("%s", r.c_str());
    }
    if (variants.size() > 1) {
      std::printf("\n| variant | primary / base | shadow / base | incoherent / base |\n|---|---:|---:|---:|\n");
      for (size_t vi = 0; vi < variants.size(); ++vi)
        std::printf("| %s | %.3f | %.3f | %.3f |\n", variants[vi].name.c_str(), sum_primary[vi] / sum_primary[0],
                    sum_shadow[0] > 0 ? sum_shadow[vi] / sum_shadow[0] : 0.0,
                    sum_bounce[0] > 0 ? sum_bounce[vi] / sum_bounce[0] : 0.0);
      std::printf("\n(ratios of Mrays/s summed over the scenes)\ntotal mismatches vs base: %zu\n", total_mismatches);
    }
  } catch (const clpt::Error& e) {
    std::fprintf(stderr, "clpt_trace_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
