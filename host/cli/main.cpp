// clpt — the command-line client of the C API: `clpt render`, `clpt info`, `clpt view` (host/viewer).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "bench.h"
#include "clpt/clpt.h"
#ifdef CLPT_HAVE_VIEWER
#include "viewer/view_main.h"
#endif

namespace {

// The renderer a SIGINT/SIGTERM should stop; clpt_renderer_cancel is async-signal-safe.
clpt_renderer volatile g_active = nullptr;
volatile std::sig_atomic_t g_interrupted = 0;

void on_signal(int) {
  g_interrupted = 1;
  if (g_active) clpt_renderer_cancel(g_active);
}

int error(const std::string& msg) {
  std::fprintf(stderr, "clpt: error: %s\n", msg.c_str());
  return 1;
}

const char* kMainHelp =
    "usage: clpt <command> [options]\n"
    "\n"
    "commands:\n"
    "  render [SCENE]   render a glTF/GLB scene (default: the built-in Cornell box) to an image\n"
    "  view [SCENE]     interactive preview: a window showing the image converge, fly camera\n"
    "  info             list OpenCL platforms and devices\n"
    "  merge PARTS -o OUT  add partial renders (clpt render --partial) into one image\n"
    "  bench            run time against error vs references, with peers (Mitsuba 3, Cycles)\n"
    "  help             this text\n"
    "\n"
    "`clpt <command> --help` describes a command's options.\n";

const char* kRenderHelp =
    "usage: clpt render [SCENE] [options]\n"
    "\n"
    "Renders SCENE (.gltf or .glb; without it, the built-in Cornell box) and writes the image.\n"
    "\n"
    "options:\n"
    "  -o, --output FILE    output image: .png (tonemapped sRGB), .exr (linear float), .pfm\n"
    "                       (linear float); default clpt.png\n"
    "  --spp N              samples per pixel (default 256; with --time or --target-error and no\n"
    "                       --spp: no limit)\n"
    "  --time SECONDS       stop when the time is up (the image has the samples that finished)\n"
    "  --target-error E     stop when the estimated relative MSE of the image (noise only, from two\n"
    "                       half-films; the first of --spp, --time, --target-error wins) is below E;\n"
    "                       prints the estimate it stopped at\n"
    "  --width W            image width in pixels (default 512)\n"
    "  --height H           image height in pixels (default 512)\n"
    "  --device D           gpu, cpu, an index from `clpt info`, or part of a device name\n"
    "                       (default: the first GPU, else the CPU); `all` or a list D1,D2,... renders\n"
    "                       on several devices at once (sample batches dealt to each; the load\n"
    "                       balance is printed at the end)\n"
    "  --samples-from I     first sample index (default 0); with --samples-to J: indices I..J-1\n"
    "  --samples-to J       one past the last sample index (J - I samples; replaces --spp)\n"
    "  --partial FILE       write the film's sums and counts of that range (FILE.part.exr) for\n"
    "                       `clpt merge`; -o is then written only when given\n"
    "  --samples-per-launch N  samples per pixel of each kernel launch (default: adaptive); a fixed\n"
    "                       N with part sizes that are multiples of N makes merges reproducible\n"
    "  --seed S             random seed; the same seed gives the same image (default 0)\n"
    "  --max-depth D        maximum scattering events per path (default 16; 1 = direct light)\n"
    "  --exposure EV        exposure in stops for PNG output (default 0)\n"
    "  --tonemap NAME       PNG output curve (default linear): linear (clamp to [0,1]), reinhard\n"
    "                       (x/(1+x)), aces (Narkowicz's 2015 fit of the ACES RRT+ODT), agx (Troy\n"
    "                       Sobotka's AgX, base look)\n"
    "  --background R,G,B   constant environment radiance (default 0,0,0)\n"
    "  --camera C           the scene's camera by index (0 = the first, in scene-graph order) or name\n"
    "                       (default 0); `clpt info SCENE` lists them\n"
    "  --aperture R         thin-lens depth of field: lens radius in scene units (default 0: pinhole)\n"
    "  --focus-distance D   distance of the plane in focus along the view direction (default: to the\n"
    "                       centre of the scene's bounds)\n"
    "  --hdri FILE          equirectangular environment map (.hdr or .exr) lighting the scene and\n"
    "                       seen by escaping rays in place of the background; image centre along +X,\n"
    "                       u = 0.75 along +Z, top row along +Y (as Cycles)\n"
    "  --hdri-strength S    radiance multiplier of the map (default 1)\n"
    "  --hdri-rotation DEG  turns the map about +Y, counter-clockwise seen from above: what was\n"
    "                       seen along +X is then seen along (cos, 0, -sin) (default 0)\n"
    "  --sun-angle DEG      angular diameter of the scene's directional light (default 0: a delta\n"
    "                       light, as glTF means it; the real sun is about 0.53)\n"
    "  --transparent        escaped camera rays give alpha 0 (the background still lights the scene);\n"
    "                       EXR holds premultiplied RGBA (linear colour, alpha = coverage), PNG\n"
    "                       straight alpha (colour / alpha tonemapped and sRGB-encoded)\n"
    "  --alpha MODE         PNG alpha with --transparent: straight (default) or premultiplied\n"
    "                       (the straight encoded colour × alpha)\n"
    "  --aov LIST           also write first-hit AOVs, any of albedo,normal,depth: extra layers of\n"
    "                       an EXR (albedo.R/G/B, normal.X/Y/Z, depth.Z), else files NAME.albedo.png\n"
    "                       etc.; depth = distance along the camera ray (min(spp, 64) samples)\n"
    "  --sampler NAME       sobol (low-discrepancy, default) or independent random numbers\n"
    "  --no-energy-compensation  the single-scattering glTF BRDF (for comparisons with renderers\n"
    "                       without multiple-scattering compensation)\n"
    "  --allow-outside-uris let the scene read buffers/images outside its folder\n"
    "  --cache-dir DIR      kernel binary cache folder (default $XDG_CACHE_HOME/clpt); '' disables\n"
    "  -q, --quiet          no progress output\n"
    "  -h, --help           this text\n"
    "\n"
    "Ctrl-C finishes the launch in flight, writes the image accumulated so far and exits 130.\n";

const char* kMergeHelp =
    "usage: clpt merge PART.part.exr... -o OUT.{png,exr,pfm,part.exr} [options]\n"
    "\n"
    "Adds partial renders (clpt render --partial) of one image: they must have the same scene,\n"
    "size, seed, depth, flags and settings, and disjoint sample ranges (an overlap is an error, a\n"
    "gap a warning). OUT.part.exr is again a partial render (merge further later).\n"
    "\n"
    "  -o, --output FILE    output image (required)\n"
    "  --exposure EV        exposure in stops for PNG output (default 0)\n"
    "  --tonemap NAME       PNG output curve: linear, reinhard, aces, agx (default linear)\n"
    "  --alpha MODE         PNG alpha of a transparent render: straight (default) or premultiplied\n"
    "  -q, --quiet          no summary line\n"
    "  -h, --help           this text\n";

const char* kInfoHelp =
    "usage: clpt info [SCENE.gltf|SCENE.glb] [options]\n"
    "\n"
    "Without a scene: lists OpenCL platforms and devices: index (for --device), name, type, compute\n"
    "units, memory, OpenCL C version and driver.\n"
    "With a scene: loads it and prints what it uses (the kernel features it is specialised for),\n"
    "triangle, material, texture and camera counts, bounds, BVH and device memory per buffer.\n"
    "\n"
    "  --allow-outside-uris  let the scene read buffers/images outside its folder\n"
    "  -h, --help            this text\n";

std::string format_bytes(uint64_t b) {
  char buf[32];
  if (b < 1024) std::snprintf(buf, sizeof(buf), "%llu B", static_cast<unsigned long long>(b));
  else if (b < (1u << 20)) std::snprintf(buf, sizeof(buf), "%.1f KiB", b / 1024.0);
  else std::snprintf(buf, sizeof(buf), "%.2f MiB", b / 1048576.0);
  return buf;
}

bool parse_uint(const std::string& s, uint32_t min, uint32_t max, uint32_t* out) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 10) return false;
  unsigned long long v = std::strtoull(s.c_str(), nullptr, 10);
  if (v < min || v > max) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

bool parse_float(const std::string& s, float* out) {
  char* end = nullptr;
  float v = std::strtof(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v == v) || v > 1e30f || v < -1e30f) return false;
  *out = v;
  return true;
}

std::string format_duration(double s) {
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof(buf), "%.1fs", s);
  else std::snprintf(buf, sizeof(buf), "%dm%02ds", static_cast<int>(s / 60), static_cast<int>(s) % 60);
  return buf;
}

struct Context {
  clpt_context ctx = nullptr;
  clpt_scene scene = nullptr;
  clpt_renderer renderer = nullptr;
  ~Context() {
    g_active = nullptr;
    clpt_renderer_release(renderer);
    clpt_scene_release(scene);
    clpt_context_release(ctx);
  }
};

int info_scene(const std::string& path, bool allow_outside) {
  Context c;
  clpt_context_options co;
  clpt_context_options_default(&co);
  co.allow_outside_uris = allow_outside ? 1 : 0;
  if (clpt_context_create(&co, &c.ctx) != CLPT_OK) return error("cannot create a context");
  if (clpt_scene_load_file(c.ctx, path.c_str(), &c.scene) != CLPT_OK) return error(clpt_context_last_error(c.ctx));
  clpt_scene_info si;
  clpt_scene_get_info(c.scene, &si);
  clpt_scene_memory mem;
  clpt_scene_get_memory(c.scene, &mem);
  std::printf("%s\n", path.c_str());
  std::printf("  triangles  %llu (%llu degenerate dropped), %llu vertices\n",
              static_cast<unsigned long long>(si.triangle_count),
              static_cast<unsigned long long>(si.degenerate_triangles),
              static_cast<unsigned long long>(si.vertex_count));
  std::printf("  materials  %u, textures %u (images %u), emissive triangles %u\n", si.material_count,
              mem.texture_count, mem.image_count, si.emissive_triangle_count);
  std::printf("  cameras    %u%s, sun %s\n", mem.camera_count, si.has_camera ? "" : " (default camera used)",
              si.has_sun ? "yes" : "no");
  for (uint32_t i = 0; i < clpt_scene_camera_count(c.scene); ++i) {
    clpt_camera cam;
    clpt_scene_get_camera(c.scene, i, &cam);
    if (cam.projection == CLPT_PROJECTION_ORTHOGRAPHIC)
      std::printf("    camera %u '%s': orthographic, ymag %g\n", i, clpt_scene_camera_name(c.scene, i), cam.ymag);
    else
      std::printf("    camera %u '%s': perspective, yfov %.2f deg\n", i, clpt_scene_camera_name(c.scene, i),
                  cam.yfov * 57.29577951308232);
  }
  std::printf("  bounds     (%g, %g, %g) – (%g, %g, %g)\n", si.bounds_min[0], si.bounds_min[1],
              si.bounds_min[2], si.bounds_max[0], si.bounds_max[1], si.bounds_max[2]);
  std::printf("  features  ");
  const uint32_t nf = clpt_scene_feature_count(c.scene);
  for (uint32_t i = 0; i < nf; ++i) std::printf(" %s", clpt_scene_feature(c.scene, i));
  std::printf("%s\n", nf ? "" : " (none)");
  std::printf("  BVH        binary %u nodes, depth %u, SAH cost %.1f; 8-wide %u nodes, depth %u; built in %.3f s;"
              " rendered with %s\n",
              si.bvh_node_count, si.bvh_depth, si.bvh_sah_cost, si.wide_bvh_node_count, si.wide_bvh_depth,
              si.bvh_build_seconds,
              si.bvh_layout == 2 ? "binary" : (si.bvh_layout == 8 ? "8-wide" : "8-wide on CPUs, binary on GPUs"));
  std::printf("  memory     BVH %s, geometry %s, shading %s, textures %s (total %s + film)\n",
              format_bytes(mem.bvh).c_str(), format_bytes(mem.geometry).c_str(),
              format_bytes(mem.shading).c_str(), format_bytes(mem.textures).c_str(),
              format_bytes(mem.bvh + mem.geometry + mem.shading + mem.textures).c_str());
  for (uint32_t i = 0; i < clpt_scene_warning_count(c.scene); ++i)
    std::printf("  warning    %s\n", clpt_scene_warning(c.scene, i));
  return 0;
}

int cmd_info(int argc, char** argv) {
  std::string scene_path;
  bool allow_outside = false;
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kInfoHelp, stdout);
      return 0;
    } else if (a == "--allow-outside-uris") {
      allow_outside = true;
    } else if (!a.empty() && a[0] == '-') {
      return error("info: unknown option '" + a + "' (see clpt info --help)");
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      return error("info: more than one scene given ('" + scene_path + "', '" + a + "')");
    }
  }
  if (!scene_path.empty()) return info_scene(scene_path, allow_outside);
  Context c;
  if (clpt_context_create(nullptr, &c.ctx) != CLPT_OK) return error("cannot create a context");
  uint32_t n = 0;
  clpt_device_count(c.ctx, &n);
  std::printf("clpt %s\n", clpt_version());
  if (n == 0) {
    std::printf("no OpenCL devices found (is an ICD installed? e.g. apt-get install pocl-opencl-icd)\n");
    return 1;
  }
  uint32_t def = 0;
  bool has_def = clpt_device_select(c.ctx, nullptr, &def) == CLPT_OK;
  int last_platform = -1;
  for (uint32_t i = 0; i < n; ++i) {
    clpt_device_info d;
    clpt_device_get_info(c.ctx, i, &d);
    if (static_cast<int>(d.platform_index) != last_platform) {
      std::printf("platform %u: %s (%s)\n", d.platform_index, d.platform, d.platform_version);
      last_platform = static_cast<int>(d.platform_index);
    }
    const char* type = d.type == CLPT_DEVICE_GPU ? "gpu" : d.type == CLPT_DEVICE_CPU ? "cpu" : "other";
    std::printf("  device %u%s: %s [%s]\n", i, has_def && def == i ? " (default)" : "", d.name, type);
    std::printf("    vendor %s, %u compute units, %.2f GiB memory, max allocation %.2f GiB\n", d.vendor,
                d.compute_units, d.global_memory_bytes / 1073741824.0, d.max_allocation_bytes / 1073741824.0);
    std::printf("    %s, driver %s\n", d.opencl_c_version, d.driver_version);
  }
  return 0;
}

int cmd_render(int argc, char** argv) {
  std::string scene_path, output = "clpt.png", device, cache_dir;
  bool have_cache_dir = false, quiet = false, allow_outside = false;
  uint32_t spp = 256;
  bool have_spp = false;
  double time_limit = 0.0, target_error = 0.0;  // 0: no limit
  uint32_t aovs = 0;
  std::string hdri, camera_spec;
  float aperture = 0.0f, focus_distance = 0.0f;
  clpt_environment env;
  clpt_environment_default(&env);
  float sun_angle = 0.0f;
  bool have_sun_angle = false;
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  clpt_image_settings is;
  clpt_image_settings_default(&is);
  std::string partial;  // --partial: the film's sums and counts (issue 9)
  uint32_t samples_from = 0, samples_to = 0;
  bool have_samples_to = false, have_output = false;

  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&](std::string* v) {
      if (i + 1 >= argc) return false;
      *v = argv[++i];
      return true;
    };
    std::string v;
    if (a == "-h" || a == "--help") {
      std::fputs(kRenderHelp, stdout);
      return 0;
    } else if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else if (a == "--transparent") {
      is.transparent = 1;
      rs.flags |= CLPT_RENDER_TRANSPARENT;
    } else if (a == "--allow-outside-uris") {
      allow_outside = true;
    } else if (a == "--alpha") {
      if (!value(&v) || (v != "straight" && v != "premultiplied"))
        return error("render: --alpha needs straight or premultiplied");
      is.premultiplied = v == "premultiplied";
    } else if (a == "--time" || a == "--target-error") {
      float f = 0.0f;
      if (!value(&v) || !parse_float(v, &f) || !(f > 0.0f))
        return error("render: " + a + " needs a positive number");
      (a == "--time" ? time_limit : target_error) = f;
    } else if (a == "--aov") {
      if (!value(&v) || v.empty()) return error("render: --aov needs albedo, normal and/or depth");
      for (size_t b = 0; b <= v.size();) {
        size_t e = std::min(v.find(',', b), v.size());
        std::string name = v.substr(b, e - b);
        if (name == "albedo") aovs |= CLPT_AOV_BIT(CLPT_AOV_ALBEDO);
        else if (name == "normal") aovs |= CLPT_AOV_BIT(CLPT_AOV_NORMAL);
        else if (name == "depth") aovs |= CLPT_AOV_BIT(CLPT_AOV_DEPTH);
        else return error("render: --aov: unknown AOV '" + name + "' (albedo, normal, depth)");
        b = e + 1;
      }
    } else if (a == "--sampler") {
      if (!value(&v) || (v != "sobol" && v != "independent"))
        return error("render: --sampler needs sobol or independent");
      if (v == "independent") rs.flags |= CLPT_RENDER_INDEPENDENT_SAMPLER;
      else rs.flags &= ~CLPT_RENDER_INDEPENDENT_SAMPLER;
    } else if (a == "--no-energy-compensation") {
      rs.flags &= ~CLPT_RENDER_ENERGY_COMPENSATION;
    } else if (a == "-o" || a == "--output") {
      if (!value(&output) || output.empty()) return error("render: " + a + " needs a file name");
      have_output = true;
    } else if (a == "--samples-from" || a == "--samples-to") {
      uint32_t x = 0;
      if (!value(&v) || !parse_uint(v, 0, 0xfffffffeu, &x))
        return error("render: " + a + " needs a sample index 0…4294967294");
      (a == "--samples-from" ? samples_from : samples_to) = x;
      have_samples_to = have_samples_to || a == "--samples-to";
    } else if (a == "--partial") {
      if (!value(&partial) || partial.empty()) return error("render: --partial needs a file name (.part.exr)");
    } else if (a == "--samples-per-launch") {
      if (!value(&v) || !parse_uint(v, 1, 1u << 20, &rs.samples_per_launch))
        return error("render: --samples-per-launch needs an integer 1…1048576");
    } else if (a == "--spp") {
      if (!value(&v) || !parse_uint(v, 1, 1u << 30, &spp)) return error("render: --spp needs an integer 1…2^30");
      have_spp = true;
    } else if (a == "--width") {
      if (!value(&v) || !parse_uint(v, 1, 32768, &rs.width)) return error("render: --width needs an integer 1…32768");
    } else if (a == "--height") {
      if (!value(&v) || !parse_uint(v, 1, 32768, &rs.height)) return error("render: --height needs an integer 1…32768");
    } else if (a == "--seed") {
      if (!value(&v) || !parse_uint(v, 0, 0xffffffffu, &rs.seed)) return error("render: --seed needs an integer 0…4294967295");
    } else if (a == "--max-depth") {
      if (!value(&v) || !parse_uint(v, 0, 1024, &rs.max_depth)) return error("render: --max-depth needs an integer 0…1024");
    } else if (a == "--exposure") {
      if (!value(&v) || !parse_float(v, &is.exposure_ev)) return error("render: --exposure needs a number");
    } else if (a == "--tonemap") {
      if (!value(&v) || clpt_tonemap_from_name(v.c_str(), &is.tonemap) != CLPT_OK)
        return error("render: --tonemap needs linear, reinhard, aces or agx");
    } else if (a == "--camera") {
      if (!value(&camera_spec) || camera_spec.empty()) return error("render: --camera needs an index or a name");
    } else if (a == "--aperture") {
      if (!value(&v) || !parse_float(v, &aperture) || !(aperture >= 0.0f))
        return error("render: --aperture needs a lens radius >= 0");
    } else if (a == "--focus-distance") {
      if (!value(&v) || !parse_float(v, &focus_distance) || !(focus_distance > 0.0f))
        return error("render: --focus-distance needs a distance > 0");
    } else if (a == "--hdri") {
      if (!value(&hdri) || hdri.empty()) return error("render: --hdri needs a file (.hdr or .exr)");
    } else if (a == "--hdri-strength") {
      if (!value(&v) || !parse_float(v, &env.strength) || env.strength < 0)
        return error("render: --hdri-strength needs a number >= 0");
    } else if (a == "--hdri-rotation") {
      if (!value(&v) || !parse_float(v, &env.rotation_deg)) return error("render: --hdri-rotation needs degrees");
    } else if (a == "--sun-angle") {
      if (!value(&v) || !parse_float(v, &sun_angle) || sun_angle < 0 || sun_angle >= 90)
        return error("render: --sun-angle needs a diameter in degrees, 0 <= DEG < 90");
      have_sun_angle = true;
    } else if (a == "--background") {
      float c[3];
      if (!value(&v) || std::sscanf(v.c_str(), "%f,%f,%f", &c[0], &c[1], &c[2]) != 3 || c[0] < 0 || c[1] < 0 || c[2] < 0)
        return error("render: --background needs R,G,B (non-negative numbers)");
      std::copy(c, c + 3, rs.background);
    } else if (a == "--device") {
      if (!value(&device)) return error("render: --device needs a value (gpu, cpu, index or name)");
    } else if (a == "--cache-dir") {
      if (!value(&cache_dir)) return error("render: --cache-dir needs a folder");
      have_cache_dir = true;
    } else if (!a.empty() && a[0] == '-') {
      return error("render: unknown option '" + a + "' (see clpt render --help)");
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      return error("render: more than one scene given ('" + scene_path + "', '" + a + "')");
    }
  }
  if (have_samples_to) {
    if (samples_to <= samples_from)
      return error("render: --samples-to " + std::to_string(samples_to) + " must be above --samples-from " +
                   std::to_string(samples_from));
    if (have_spp && spp != samples_to - samples_from)
      return error("render: --spp " + std::to_string(spp) + " disagrees with --samples-from/--samples-to (" +
                   std::to_string(samples_to - samples_from) + " samples)");
    spp = samples_to - samples_from;
    have_spp = true;
  } else if (uint64_t(samples_from) + spp > 0xffffffffu) {
    return error("render: --samples-from " + std::to_string(samples_from) + " + --spp passes 2^32 - 1");
  }
  const bool write_image = partial.empty() || have_output;
  auto lower_tail = [](const std::string& f, size_t n) {
    std::string t = f.size() >= n ? f.substr(f.size() - n) : "";
    std::transform(t.begin(), t.end(), t.begin(), [](unsigned char ch) { return std::tolower(ch); });
    return t;
  };
  if (!partial.empty() && lower_tail(partial, 4) != ".exr")
    return error("render: --partial file '" + partial + "' must end in .exr (e.g. frame.0.part.exr)");
  std::string ext = lower_tail(output, 4);
  if (write_image && ext != ".png" && ext != ".exr" && ext != ".pfm")
    return error("render: output '" + output + "' must end in .png, .exr or .pfm");

  Context c;
  clpt_context_options co;
  clpt_context_options_default(&co);
  if (have_cache_dir) co.cache_dir = cache_dir.c_str();
  co.allow_outside_uris = allow_outside ? 1 : 0;
  if (clpt_context_create(&co, &c.ctx) != CLPT_OK) return error("cannot create a context");
  clpt_status st = scene_path.empty() ? clpt_scene_load_default(c.ctx, &c.scene)
                                      : clpt_scene_load_file(c.ctx, scene_path.c_str(), &c.scene);
  if (st != CLPT_OK) return error(clpt_context_last_error(c.ctx));
  // --device: one spec, `all`, or specs separated by commas (several devices: issue 9).
  std::vector<uint32_t> devices;
  if (device == "all") {
    uint32_t n = 0;
    clpt_device_count(c.ctx, &n);
    for (uint32_t k = 0; k < n; ++k) devices.push_back(k);
    if (devices.empty()) return error("render: --device all: no OpenCL devices found");
  } else {
    for (size_t b = 0; b <= device.size();) {
      const size_t e = std::min(device.find(',', b), device.size());
      uint32_t k = 0;
      if (clpt_device_select(c.ctx, device.substr(b, e - b).c_str(), &k) != CLPT_OK)
        return error(clpt_context_last_error(c.ctx));
      devices.push_back(k);
      b = e + 1;
    }
  }
  uint32_t device_index = devices[0];
  st = devices.size() > 1
           ? clpt_renderer_create_multi(c.ctx, c.scene, devices.data(), uint32_t(devices.size()), &rs, &c.renderer)
           : clpt_renderer_create(c.ctx, c.scene, static_cast<int32_t>(device_index), &rs, &c.renderer);
  if (st != CLPT_OK) return error(clpt_context_last_error(c.ctx));
  if (!camera_spec.empty() || aperture > 0.0f) {
    const uint32_t ncam = clpt_scene_camera_count(c.scene);
    uint32_t index = 0;
    if (!camera_spec.empty()) {
      uint32_t by_index = 0;
      const bool numeric = parse_uint(camera_spec, 0, 0xffffffffu, &by_index);
      index = ncam;
      for (uint32_t i = 0; i < ncam && index == ncam; ++i)
        if (numeric ? i == by_index : camera_spec == clpt_scene_camera_name(c.scene, i)) index = i;
      if (index == ncam) {
        std::string names;
        for (uint32_t i = 0; i < ncam; ++i)
          names += (i ? ", " : "") + std::to_string(i) + " '" + clpt_scene_camera_name(c.scene, i) + "'";
        return error("render: --camera " + camera_spec + ": the scene has no such camera (" + names + ")");
      }
    }
    clpt_camera cam;
    clpt_scene_get_camera(c.scene, index, &cam);
    if (aperture > 0.0f) {
      if (cam.projection != CLPT_PROJECTION_PERSPECTIVE)
        return error("render: --aperture needs a perspective camera");
      float fd = focus_distance;
      if (!(fd > 0.0f)) {
        // Default focus: the centre of the scene's bounds, measured along the view direction.
        clpt_scene_info si;
        clpt_scene_get_info(c.scene, &si);
        float along = 0.0f, len = 0.0f;
        for (int k = 0; k < 3; ++k) {
          along += (0.5f * (si.bounds_min[k] + si.bounds_max[k]) - cam.position[k]) * cam.forward[k];
          len += cam.forward[k] * cam.forward[k];
        }
        fd = along / std::sqrt(len);
        if (!(fd > 0.0f)) return error("render: --aperture: the scene is behind the camera; give --focus-distance");
      }
      cam.lens_radius = aperture;
      cam.focus_distance = fd;
    }
    if (clpt_renderer_set_camera(c.renderer, &cam) != CLPT_OK) return error(clpt_renderer_last_error(c.renderer));
  }
  if (!hdri.empty() && (clpt_renderer_set_environment_map(c.renderer, hdri.c_str()) != CLPT_OK ||
                        clpt_renderer_set_environment(c.renderer, &env) != CLPT_OK))
    return error(clpt_renderer_last_error(c.renderer));
  if (!quiet && !hdri.empty() && *clpt_renderer_environment_warnings(c.renderer))
    std::fprintf(stderr, "clpt: warning: %s\n", clpt_renderer_environment_warnings(c.renderer));
  if (have_sun_angle) {
    st = clpt_renderer_set_sun_angle(c.renderer, sun_angle);
    if (st == CLPT_ERROR_UNSUPPORTED) {
      if (!quiet) std::fprintf(stderr, "clpt: warning: --sun-angle ignored: the scene has no sun\n");
    } else if (st != CLPT_OK) {
      return error(clpt_renderer_last_error(c.renderer));
    }
  }

  clpt_device_info di;
  clpt_device_get_info(c.ctx, device_index, &di);
  if (devices.size() > 1) std::snprintf(di.name, sizeof di.name, "%zu devices", devices.size());
  if (samples_from > 0 && clpt_renderer_set_next_sample(c.renderer, samples_from) != CLPT_OK)
    return error(clpt_renderer_last_error(c.renderer));
  if (!have_spp && (time_limit > 0.0 || target_error > 0.0)) spp = 1u << 30;  // the other limit decides
  const bool progress = !quiet && isatty(STDERR_FILENO);
  if (!quiet) {
    for (uint32_t i = 0; i < clpt_scene_warning_count(c.scene); ++i)
      std::fprintf(stderr, "clpt: warning: %s\n", clpt_scene_warning(c.scene, i));
    clpt_scene_info si;
    clpt_scene_get_info(c.scene, &si);
    std::fprintf(stderr, "clpt: %s: %llu triangles, %ux%u, %u spp on %s\n",
                 scene_path.empty() ? "default scene (Cornell box)" : scene_path.c_str(),
                 static_cast<unsigned long long>(si.triangle_count), rs.width, rs.height, spp, di.name);
  }

  double relmse = std::numeric_limits<double>::infinity();
  bool reached_error = false;

  // Render in batches of about a quarter second so the progress bar moves and Ctrl-C is prompt.
  g_active = c.renderer;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  auto t0 = std::chrono::steady_clock::now();
  // With a fixed launch size every batch is a multiple of it, so launches cover the same sample
  // indices however the range is split (what makes merged parts reproducible).
  const uint32_t launch = std::max<uint32_t>(1, rs.samples_per_launch);
  uint32_t done = 0, batch = launch;
  bool cancelled = false;
  while (done < spp && !g_interrupted) {
    uint32_t n = std::min(batch, spp - done);
    if (time_limit > 0.0) {
      // Stop before a batch that would not finish in time (at the rate so far), never before one.
      const double now = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (done > 0 && now >= time_limit) break;
      const double per_sample = done > 0 ? now / done : 0.0;
      if (per_sample > 0.0)
        n = static_cast<uint32_t>(std::clamp((time_limit - now) / per_sample, 1.0, double(n)));
      if (n > launch) n -= n % launch;
    }
    auto b0 = std::chrono::steady_clock::now();
    st = clpt_renderer_render(c.renderer, n);
    clpt_renderer_sample_count(c.renderer, &done);
    if (st == CLPT_ERROR_CANCELLED) {
      cancelled = true;
      break;
    }
    if (st != CLPT_OK) {
      g_active = nullptr;
      return error(clpt_renderer_last_error(c.renderer));
    }
    double bt = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
    if (bt < 0.25) batch = std::min<uint32_t>(batch * 2, 1u << 20);
    if (target_error > 0.0) {
      if (clpt_renderer_estimate_error(c.renderer, &relmse) != CLPT_OK) {
        g_active = nullptr;
        return error(clpt_renderer_last_error(c.renderer));
      }
      if (relmse < target_error && done >= 8) {
        reached_error = true;
        break;
      }
    }
    double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (progress) {
      double rate = done / std::max(elapsed, 1e-9);
      double msps = rate * rs.width * rs.height / 1e6;
      int bar = static_cast<int>(30.0 * done / spp);
      std::fprintf(stderr, "\r[%-30s] %u/%u spp  %.2f Msamples/s  ETA %s   ", std::string(bar, '#').c_str(),
                   done, spp, msps, format_duration((spp - done) / std::max(rate, 1e-9)).c_str());
    }
  }
  g_active = nullptr;
  cancelled = cancelled || g_interrupted;
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (progress) std::fputc('\n', stderr);

  if (!partial.empty() && (done > 0 || !cancelled) &&
      clpt_renderer_save_partial(c.renderer, c.scene, scene_path.empty() ? "default scene" : scene_path.c_str(),
                                 partial.c_str()) != CLPT_OK)
    return error(clpt_renderer_last_error(c.renderer));
  uint32_t device_count = 1;
  clpt_renderer_device_count(c.renderer, &device_count);
  for (uint32_t k = 0; device_count > 1 && k < device_count; ++k) {
    // The load balance: each device's share of the samples and how busy it was.
    clpt_device_stats ds;
    if (clpt_renderer_get_device_stats(c.renderer, k, &ds) != CLPT_OK) continue;
    if (ds.failed) std::fprintf(stderr, "clpt: warning: %s (its samples went to the other devices)\n", ds.error);
    if (quiet) continue;
    std::fprintf(stderr, "clpt: %s: %llu spp (%.1f%%), %llu launches, busy %.2f s (%.0f%% of %.2f s), %.2f Msamples/s\n",
                 ds.name, static_cast<unsigned long long>(ds.samples), done ? 100.0 * ds.samples / done : 0.0,
                 static_cast<unsigned long long>(ds.batches), ds.busy_seconds,
                 100.0 * ds.busy_seconds / std::max(elapsed, 1e-9), elapsed,
                 ds.busy_seconds > 0 ? ds.samples_rendered * double(rs.width) * rs.height / ds.busy_seconds / 1e6 : 0.0);
  }
  if (write_image && (done > 0 || !cancelled)) {
    if (clpt_renderer_save_with_aovs(c.renderer, output.c_str(), &is, aovs,
                                     std::max<uint32_t>(1, std::min<uint32_t>(done, 64))) != CLPT_OK)
      return error(clpt_renderer_last_error(c.renderer));
  }
  if (target_error > 0.0)
    std::fprintf(stderr, "clpt: estimated relMSE %.3e at %u spp (target %.3e%s)\n", relmse, done,
                 target_error, reached_error ? ", reached" : ", not reached");
  if (!quiet) {
    std::fprintf(stderr, "clpt: %s %u spp in %s (%.2f Msamples/s)%s\n",
                 cancelled ? "interrupted after" : "rendered", done, format_duration(elapsed).c_str(),
                 done * double(rs.width) * rs.height / std::max(elapsed, 1e-9) / 1e6,
                 done == 0 ? ", nothing written"
                 : (", wrote " + (write_image ? output : std::string()) +
                    (write_image && !partial.empty() ? " and " : "") + partial).c_str());
  }
  return cancelled ? 130 : 0;
}

// `clpt merge`: partial renders (clpt render --partial) added into one image (issue 9).
int cmd_merge(int argc, char** argv) {
  std::vector<std::string> parts;
  std::string output;
  bool quiet = false;
  clpt_image_settings is;
  clpt_image_settings_default(&is);
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i], v;
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kMergeHelp, stdout);
      return 0;
    } else if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else if (a == "-o" || a == "--output") {
      if (!value(&output) || output.empty()) return error("merge: " + a + " needs a file name");
    } else if (a == "--exposure") {
      if (!value(&v) || !parse_float(v, &is.exposure_ev)) return error("merge: --exposure needs a number");
    } else if (a == "--tonemap") {
      if (!value(&v) || clpt_tonemap_from_name(v.c_str(), &is.tonemap) != CLPT_OK)
        return error("merge: --tonemap needs linear, reinhard, aces or agx");
    } else if (a == "--alpha") {
      if (!value(&v) || (v != "straight" && v != "premultiplied"))
        return error("merge: --alpha needs straight or premultiplied");
      is.premultiplied = v == "premultiplied";
    } else if (!a.empty() && a[0] == '-') {
      return error("merge: unknown option '" + a + "' (see clpt merge --help)");
    } else {
      parts.push_back(a);
    }
  }
  if (parts.empty()) return error("merge: no partial renders given (see clpt merge --help)");
  if (output.empty()) return error("merge: -o OUT.{png,exr,pfm,part.exr} is required");
  Context c;
  if (clpt_context_create(nullptr, &c.ctx) != CLPT_OK) return error("cannot create a context");
  std::vector<const char*> paths;
  for (const std::string& p : parts) paths.push_back(p.c_str());
  clpt_merge_result mr;
  if (clpt_partials_merge(c.ctx, paths.data(), uint32_t(paths.size()), output.c_str(), &is, &mr) != CLPT_OK)
    return error("merge: " + std::string(clpt_context_last_error(c.ctx)));
  for (size_t b = 0; mr.warning_count > 0 && b < std::strlen(mr.warnings);) {
    const size_t e = std::string(mr.warnings).find('\n', b);
    std::fprintf(stderr, "clpt: warning: %s\n", std::string(mr.warnings).substr(b, e - b).c_str());
    b = e == std::string::npos ? std::strlen(mr.warnings) : e + 1;
  }
  if (!quiet)
    std::fprintf(stderr, "clpt: merged %zu parts: %ux%u, %llu spp (samples %u-%u), wrote %s\n", parts.size(),
                 mr.width, mr.height, static_cast<unsigned long long>(mr.samples), mr.sample_begin,
                 mr.sample_end, output.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    // No command: render the default scene with the defaults.
    return cmd_render(0, argv + 1);
  }
  std::string cmd = argv[1];
  if (cmd == "render") return cmd_render(argc - 2, argv + 2);
  if (cmd == "info") return cmd_info(argc - 2, argv + 2);
  if (cmd == "merge") return cmd_merge(argc - 2, argv + 2);
  if (cmd == "bench") return clpt_cli::cmd_bench(argc - 2, argv + 2);
  if (cmd == "view") {
#ifdef CLPT_HAVE_VIEWER
    return clpt_view_main(argc - 2, argv + 2);
#else
    return error("view: this clpt was built without the viewer (it needs GLFW 3.3, OpenGL and Dear "
                 "ImGui: apt-get install libglfw3-dev libgl-dev libopengl-dev libimgui-dev, rebuild)");
#endif
  }
  if (cmd == "help" || cmd == "-h" || cmd == "--help") {
    std::fputs(kMainHelp, stdout);
    return 0;
  }
  if (cmd == "--version") {
    std::printf("clpt %s\n", clpt_version());
    return 0;
  }
  return error("unknown command '" + cmd + "' (see clpt --help)");
}
