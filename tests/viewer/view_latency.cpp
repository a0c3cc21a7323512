// clpt_view_latency [--device D]... [--size WxH]... [--hdri FILE] [SCENE]... — the render worker's
// input-to-image path of `clpt view` without a window, on the devices given (default: nvidia and
// cpu): after a camera change the worker sets the camera, renders one sample and reads back
// tonemapped RGBA8; this times that path (median and max of 20 changes) per scene and film size,
// then the steady rate of batches sized as the worker sizes them. A benchmark, not a test: it
// prints a table. The window adds a texture upload, a draw and a buffer swap (a few ms; `clpt view
// --log` measures all of it).
// With --hdri, a second table times the other interactive changes the same way — HDRI strength,
// HDRI rotation, sun angle (scenes with a sun) next to the camera — and, for contrast, loading the
// map again (file read, importance table, upload) and the first map (that one rebuilds the kernel
// with HDRI code, from the program cache when warm).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "clpt/clpt.h"

namespace {

using Clock = std::chrono::steady_clock;
double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

void measure(clpt_context ctx, uint32_t device, const char* device_name, clpt_scene scene,
             const std::string& scene_name, uint32_t w, uint32_t h) {
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = w;
  rs.height = h;
  clpt_renderer r = nullptr;
  const Clock::time_point c0 = Clock::now();
  if (clpt_renderer_create(ctx, scene, int32_t(device), &rs, &r) != CLPT_OK) {
    std::printf("| %s | %s | %ux%u | create failed: %s |\n", scene_name.c_str(), device_name, w, h,
                clpt_context_last_error(ctx));
    return;
  }
  const double create_ms = ms_between(c0, Clock::now());
  std::vector<uint8_t> px(size_t(w) * h * 4);
  clpt_renderer_render(r, 2);  // first launches (PoCL specialises work-group functions here)
  clpt_camera cam;
  clpt_renderer_get_camera(r, &cam);
  std::vector<double> total, render;
  for (int i = 0; i <= 20; ++i) {
    clpt_camera c = cam;
    c.position[0] += 1e-3f * float(i % 2 ? i : -i);
    const Clock::time_point t0 = Clock::now();
    clpt_renderer_set_camera(r, &c);
    clpt_renderer_render(r, 1);
    const Clock::time_point t1 = Clock::now();
    clpt_renderer_read_rgba8(r, nullptr, px.data(), px.size());
    const Clock::time_point t2 = Clock::now();
    if (i > 0) {  // the first one warms up
      total.push_back(ms_between(t0, t2));
      render.push_back(ms_between(t0, t1));
    }
  }
  std::sort(total.begin(), total.end());
  std::sort(render.begin(), render.end());
  // Steady accumulation for 2 s with the worker's batch sizing (render_worker.cpp).
  clpt_renderer_reset(r);
  uint32_t n = 1, samples = 0, images = 0;
  const Clock::time_point s0 = Clock::now();
  while (ms_between(s0, Clock::now()) < 2000.0) {
    const Clock::time_point b0 = Clock::now();
    clpt_renderer_render(r, n);
    const Clock::time_point b1 = Clock::now();
    clpt_renderer_read_rgba8(r, nullptr, px.data(), px.size());
    const double render_ms = ms_between(b0, b1), readback_ms = ms_between(b1, Clock::now());
    samples += n;
    ++images;
    const double budget = std::max(50.0, 2.0 * readback_ms) - readback_ms;
    n = uint32_t(std::clamp(render_ms > 0 ? n * budget / render_ms : 2.0 * n, 1.0, 2.0 * n));
  }
  const double secs = ms_between(s0, Clock::now()) / 1000.0;
  const double med = total[total.size() / 2], med_render = render[render.size() / 2];
  std::printf("| %s | %s | %ux%u | %.0f | %.1f | %.1f | %.1f | %.1f | %.0f | %.1f |\n", scene_name.c_str(),
              device_name, w, h, create_ms, med, total.back(), med_render, med - med_render,
              samples / secs, images / secs);
  std::fflush(stdout);
  clpt_renderer_release(r);
}

// Times `change(i)` + one sample + the RGBA8 read-back, `n` times after one warm-up; returns the
// sorted times in ms.
template <typename Change>
std::vector<double> time_changes(clpt_renderer r, std::vector<uint8_t>& px, int n, Change change) {
  std::vector<double> total;
  for (int i = 0; i <= n; ++i) {
    const Clock::time_point t0 = Clock::now();
    if (!change(i)) return {};
    clpt_renderer_render(r, 1);
    clpt_renderer_read_rgba8(r, nullptr, px.data(), px.size());
    if (i > 0) total.push_back(ms_between(t0, Clock::now()));
  }
  std::sort(total.begin(), total.end());
  return total;
}

void print_row(const std::string& scene, const char* device, uint32_t w, uint32_t h, const char* what,
               const std::vector<double>& t) {
  if (t.empty()) {
    std::printf("| %s | %s | %ux%u | %s | (failed) | |\n", scene.c_str(), device, w, h, what);
    return;
  }
  std::printf("| %s | %s | %ux%u | %s | %.1f | %.1f |\n", scene.c_str(), device, w, h, what, t[t.size() / 2],
              t.back());
  std::fflush(stdout);
}

// The environment changes of the viewer's panel, each as the worker applies it.
void measure_environment(clpt_context ctx, uint32_t device, const char* device_name, clpt_scene scene,
                         const std::string& scene_name, uint32_t w, uint32_t h, const std::string& hdri) {
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = w;
  rs.height = h;
  clpt_renderer r = nullptr;
  if (clpt_renderer_create(ctx, scene, int32_t(device), &rs, &r) != CLPT_OK) {
    std::printf("(create failed: %s)\n", clpt_context_last_error(ctx));
    return;
  }
  std::vector<uint8_t> px(size_t(w) * h * 4);
  // The first map: a kernel with HDRI code (one sample and the read-back included, as above).
  const Clock::time_point f0 = Clock::now();
  const bool map_ok = clpt_renderer_set_environment_map(r, hdri.c_str()) == CLPT_OK;
  clpt_renderer_render(r, 1);
  clpt_renderer_read_rgba8(r, nullptr, px.data(), px.size());
  if (!map_ok) {
    std::printf("(cannot load %s: %s)\n", hdri.c_str(), clpt_renderer_last_error(r));
    clpt_renderer_release(r);
    return;
  }
  print_row(scene_name, device_name, w, h, "first HDRI (kernel rebuild)", {ms_between(f0, Clock::now())});
  clpt_renderer_render(r, 2);
  clpt_camera cam;
  clpt_renderer_get_camera(r, &cam);
  const int n = 20;
  print_row(scene_name, device_name, w, h, "camera", time_changes(r, px, n, [&](int i) {
              clpt_camera c = cam;
              c.position[0] += 1e-3f * float(i % 2 ? i : -i);
              return clpt_renderer_set_camera(r, &c) == CLPT_OK;
            }));
  clpt_environment env;
  clpt_environment_default(&env);
  print_row(scene_name, device_name, w, h, "HDRI strength", time_changes(r, px, n, [&](int i) {
              env.strength = 1.0f + 0.05f * float(i);
              return clpt_renderer_set_environment(r, &env) == CLPT_OK;
            }));
  print_row(scene_name, device_name, w, h, "HDRI rotation", time_changes(r, px, n, [&](int i) {
              env.rotation_deg = 7.0f * float(i);
              return clpt_renderer_set_environment(r, &env) == CLPT_OK;
            }));
  float angle = 0.0f;
  if (clpt_renderer_get_sun_angle(r, &angle) == CLPT_OK && clpt_renderer_set_sun_angle(r, 0.0f) == CLPT_OK) {
    print_row(scene_name, device_name, w, h, "sun angle", time_changes(r, px, n, [&](int i) {
                return clpt_renderer_set_sun_angle(r, 0.5f * float(i % 10)) == CLPT_OK;
              }));
  }
  print_row(scene_name, device_name, w, h, "same HDRI again (no rebuild)", time_changes(r, px, 4, [&](int) {
              return clpt_renderer_set_environment_map(r, hdri.c_str()) == CLPT_OK;
            }));
  clpt_renderer_release(r);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> devices, scenes;
  std::vector<std::pair<uint32_t, uint32_t>> sizes;
  std::string hdri;
  for (int i = 1; i < argc; ++i) {
    uint32_t w = 0, h = 0;
    if (std::strcmp(argv[i], "--device") == 0 && i + 1 < argc) devices.push_back(argv[++i]);
    else if (std::strcmp(argv[i], "--hdri") == 0 && i + 1 < argc) hdri = argv[++i];
    else if (std::strcmp(argv[i], "--size") == 0 && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%ux%u", &w, &h) != 2 || w == 0 || h == 0) {
        std::fprintf(stderr, "clpt_view_latency: --size needs WxH\n");
        return 2;
      }
      sizes.emplace_back(w, h);
    } else scenes.push_back(argv[i]);
  }
  if (devices.empty()) devices = {"nvidia", "cpu"};
  clpt_context_options o;
  clpt_context_options_default(&o);
  clpt_context ctx = nullptr;
  if (clpt_context_create(&o, &ctx) != CLPT_OK) return 1;
  std::printf("| scene | device | film | create ms | input->image median ms | max ms | of it 1 spp ms | "
              "read-back + tonemap ms | steady spp/s | images/s |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const std::string& spec : devices) {
    uint32_t device = 0;
    if (clpt_device_select(ctx, spec.c_str(), &device) != CLPT_OK) {
      std::printf("(no device matches '%s')\n", spec.c_str());
      continue;
    }
    clpt_device_info info;
    clpt_device_get_info(ctx, device, &info);
    const bool gpu = info.type == CLPT_DEVICE_GPU;
    for (size_t k = 0; k <= scenes.size(); ++k) {
      clpt_scene scene = nullptr;
      const std::string name = k == 0 ? "Cornell box" : scenes[k - 1].substr(scenes[k - 1].find_last_of('/') + 1);
      if ((k == 0 ? clpt_scene_load_default(ctx, &scene) : clpt_scene_load_file(ctx, scenes[k - 1].c_str(), &scene)) != CLPT_OK) {
        std::printf("(cannot load %s: %s)\n", name.c_str(), clpt_context_last_error(ctx));
        continue;
      }
      std::vector<std::pair<uint32_t, uint32_t>> film = sizes;
      if (film.empty()) {
        film = {{640, 480}};
        if (gpu) film.insert(film.end(), {{1280, 720}, {1920, 1080}});
      }
      for (const auto& s : film) measure(ctx, device, info.name, scene, name, s.first, s.second);
      clpt_scene_release(scene);
    }
  }
  if (!hdri.empty()) {
    std::printf("\n| scene | device | film | change (+ 1 spp + read-back) | median ms | max ms |\n"
                "|---|---|---|---|---:|---:|\n");
    for (const std::string& spec : devices) {
      uint32_t device = 0;
      if (clpt_device_select(ctx, spec.c_str(), &device) != CLPT_OK) continue;
      clpt_device_info info;
      clpt_device_get_info(ctx, device, &info);
      const bool gpu = info.type == CLPT_DEVICE_GPU;
      for (size_t k = 0; k <= scenes.size(); ++k) {
        clpt_scene scene = nullptr;
        const std::string name = k == 0 ? "Cornell box" : scenes[k - 1].substr(scenes[k - 1].find_last_of('/') + 1);
        if ((k == 0 ? clpt_scene_load_default(ctx, &scene) : clpt_scene_load_file(ctx, scenes[k - 1].c_str(), &scene)) != CLPT_OK)
          continue;
        std::vector<std::pair<uint32_t, uint32_t>> film = sizes;
        if (film.empty()) {
          film = {{640, 480}};
          if (gpu) film.push_back({1920, 1080});
        }
        for (const auto& s : film) measure_environment(ctx, device, info.name, scene, name, s.first, s.second, hdri);
        clpt_scene_release(scene);
      }
    }
  }
  clpt_context_release(ctx);
  return 0;
}
