// host/viewer — input: the fly camera, zoom and pan, and the keys of the editor controls. The
// GLFW callbacks (viewer.cpp) and the script both call these handlers.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>

#include <glm/glm.hpp>

#include "viewer/app.h"

namespace clpt_view {

const FilmPreset kFilmPresets[] = {
    {"window", 0, 0},      {"320 x 240", 320, 240},   {"640 x 480", 640, 480},
    {"1280 x 720", 1280, 720}, {"1920 x 1080", 1920, 1080},
};
const int kFilmPresetCount = int(sizeof kFilmPresets / sizeof kFilmPresets[0]);
const uint32_t kSppLimits[] = {0, 16, 64, 256, 1024, 4096, 16384};
const int kSppLimitCount = int(sizeof kSppLimits / sizeof kSppLimits[0]);

const KeyHelp kKeyHelp[] = {
    {"right mouse + move", "look around"},
    {"W A S D / Q E", "fly forward, left, back, right / down, up"},
    {"Shift / Ctrl", "fly 4x faster / 4x slower"},
    {"right mouse + scroll", "field of view"},
    {"scroll", "zoom the image at the cursor"},
    {"left mouse + drag", "pan the image"},
    {"F", "fit: reset zoom and pan"},
    {"C / Shift+C", "next / previous glTF camera"},
    {"Home", "back to the current glTF camera"},
    {"Space or P", "pause / resume"},
    {"R", "reset the accumulation"},
    {"L", "cycle the sample limit (none, 16 ... 16384)"},
    {"[ / ]", "max depth - / +"},
    {"- / =", "exposure -/+ 0.5 EV"},
    {"T", "tonemap: clamp, Reinhard, ACES, AgX"},
    {"B", "transparent film on a checkerboard (recreates the renderer)"},
    {"Left/Right, Up/Down", "sun yaw, sun pitch (scenes with a sun)"},
    {"PageUp / PageDown", "sun intensity x1.25 / /1.25"},
    {"1 ... 5", "film: window size, 320x240, 640x480, 1280x720, 1920x1080"},
    {"N", "next OpenCL device"},
    {"F2", "save the image (PNG and EXR)"},
    {"drop a file", "open a .gltf / .glb, or set a .hdr / .exr as the HDRI (an error keeps the old)"},
    {"Tab", "show / hide the panel"},
    {"H or F1", "this help"},
    {"Esc", "close"},
};
const int kKeyHelpCount = int(sizeof kKeyHelp / sizeof kKeyHelp[0]);

namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kLookRadiansPerPixel = 0.004f;
constexpr float kMaxPitch = 89.0f * kPi / 180.0f;
const glm::vec3 kWorldUp(0.0f, 1.0f, 0.0f);  // glTF is +Y up

glm::vec3 v3(const float a[3]) { return glm::vec3(a[0], a[1], a[2]); }
void put(const glm::vec3& v, float out[3]) {
  out[0] = v.x;
  out[1] = v.y;
  out[2] = v.z;
}

// Yaw 0 looks down −Z (a glTF camera's default), positive yaw turns right (towards +X).
void look(App& app, double dx, double dy) {
  clpt_camera& c = app.state.camera;
  const glm::vec3 f = glm::normalize(v3(c.forward));
  float yaw = std::atan2(f.x, -f.z);
  float pitch = std::asin(std::clamp(f.y, -1.0f, 1.0f));
  yaw += float(dx) * kLookRadiansPerPixel;
  pitch = std::clamp(pitch - float(dy) * kLookRadiansPerPixel, -kMaxPitch, kMaxPitch);
  put(glm::vec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch), -std::cos(pitch) * std::cos(yaw)),
      c.forward);
  put(kWorldUp, c.up);  // the API re-orthogonalises; looking around levels the horizon
}

void change_fov(App& app, double dy) {
  clpt_camera& c = app.state.camera;
  const float factor = std::pow(1.1f, float(-dy));
  if (c.projection == CLPT_PROJECTION_ORTHOGRAPHIC) {
    c.ymag = std::clamp(c.ymag * factor, 1e-4f, 1e6f);
  } else {
    c.yfov = std::clamp(c.yfov * factor, 1.0f * kPi / 180.0f, 170.0f * kPi / 180.0f);
  }
}

void fb_cursor(const App& app, double* x, double* y) {
  // Cursor positions are in screen coordinates; the image is placed in framebuffer pixels.
  *x = app.win_w > 0 ? app.input.cursor_x * app.fb_w / app.win_w : app.input.cursor_x;
  *y = app.win_h > 0 ? app.input.cursor_y * app.fb_h / app.win_h : app.input.cursor_y;
}

void edit_sun(App& app) {
  if (!app.state.has_sun) return;
  app.sun.pitch_deg = std::clamp(app.sun.pitch_deg, -90.0f, 90.0f);
  app.sun.yaw_deg = std::remainder(app.sun.yaw_deg, 360.0f);
  app.state.sun = sun_from_edit(app.sun);
}

}  // namespace

void add_sun(App& app) {
  if (app.state.has_sun) return;
  app.state.flags |= CLPT_RENDER_SUN;
  app.state.has_sun = true;
  app.sun = SunEdit{};
  app.sun.yaw_deg = 30.0f;
  app.sun.pitch_deg = 45.0f;
  app.sun.intensity = 3.0f;
  app.state.sun = sun_from_edit(app.sun);
  app.post();
}

void select_camera(App& app, uint32_t index) {
  if (app.scene.cameras.empty()) return;
  app.camera_index = index % uint32_t(app.scene.cameras.size());
  app.state.camera = app.scene.cameras[app.camera_index];
  app.post();
}

void adopt_scene(App& app, const SceneDesc& desc) {
  app.scene = desc;
  app.state.scene_serial = desc.serial;
  app.camera_index = 0;
  if (!desc.cameras.empty()) app.state.camera = desc.cameras[0];
  app.state.has_sun = desc.has_sun;
  if (desc.has_sun) {
    app.state.sun = desc.sun;
    app.sun = sun_edit_from(desc.sun);
  }
  app.view = ViewTransform{};
  app.post();
}

void set_hdri(App& app, const std::string& path) {
  std::snprintf(app.hdri_path, sizeof app.hdri_path, "%s", path.c_str());
  const uint64_t g = app.worker->set_environment_map(path);
  app.posted.emplace_back(g, Clock::now());
}

void set_transparent(App& app, bool on) {
  app.state.image.transparent = on ? 1 : 0;
  if (on) app.state.flags |= CLPT_RENDER_TRANSPARENT;
  else app.state.flags &= ~CLPT_RENDER_TRANSPARENT;
  app.post();
}

void switch_device(App& app, uint32_t index) {
  if (index >= app.devices.size() || index == app.device_index) return;
  app.device_index = index;
  app.worker->switch_device(index);
}

void save_image(App& app) {
  std::string base = app.save_path;
  for (const char* ext : {".png", ".exr", ".pfm"}) {
    const size_t n = std::char_traits<char>::length(ext);
    if (base.size() > n && base.compare(base.size() - n, n, ext) == 0) base.resize(base.size() - n);
  }
  if (base.empty()) base = "clpt-view";
  char suffix[16];
  std::snprintf(suffix, sizeof suffix, "-%03d", ++app.save_counter);
  app.worker->save(base + suffix + ".png");
  app.worker->save(base + suffix + ".exr");
}

void on_key(App& app, int key, int action, int mods) {
  app.redraws = 3;
  if (key < 0 || key > GLFW_KEY_LAST) return;
  if (action == GLFW_RELEASE) {
    app.input.keys[key] = false;
    return;
  }
  const bool repeat = action == GLFW_REPEAT;
  app.input.keys[key] = true;
  const bool shift = (mods & GLFW_MOD_SHIFT) != 0 || app.input.shift();
  RenderState& s = app.state;
  switch (key) {
    // Held keys (WASD/QE, Shift, Ctrl) act in update_motion; keys below act on press (and the
    // stepping ones on repeat).
    case GLFW_KEY_ESCAPE: app.close_requested = true; break;
    case GLFW_KEY_H:
    case GLFW_KEY_F1:
      if (!repeat) app.show_help = !app.show_help;
      break;
    case GLFW_KEY_TAB:
      if (!repeat) app.show_panel = !app.show_panel;
      break;
    case GLFW_KEY_SPACE:
    case GLFW_KEY_P:
      if (!repeat) s.paused = !s.paused;
      break;
    case GLFW_KEY_R: {
      const uint64_t g = app.worker->reset();
      app.posted.emplace_back(g, Clock::now());
      break;
    }
    case GLFW_KEY_C:
      if (!repeat && !app.scene.cameras.empty()) {
        const uint32_t n = uint32_t(app.scene.cameras.size());
        select_camera(app, shift ? (app.camera_index + n - 1) % n : app.camera_index + 1);
      }
      break;
    case GLFW_KEY_HOME: select_camera(app, app.camera_index); break;
    case GLFW_KEY_F: app.view = ViewTransform{}; break;
    case GLFW_KEY_L:
      if (!repeat) {
        int i = 0;
        while (i < kSppLimitCount && kSppLimits[i] != s.spp_limit) ++i;
        s.spp_limit = kSppLimits[(i + 1) % kSppLimitCount];
      }
      break;
    case GLFW_KEY_LEFT_BRACKET: s.max_depth = s.max_depth > 0 ? s.max_depth - 1 : 0; break;
    case GLFW_KEY_RIGHT_BRACKET: s.max_depth = std::min<uint32_t>(s.max_depth + 1, 1024); break;
    case GLFW_KEY_MINUS: s.image.exposure_ev -= 0.5f; break;
    case GLFW_KEY_EQUAL: s.image.exposure_ev += 0.5f; break;
    case GLFW_KEY_T:
      if (!repeat) s.image.tonemap = clpt_tonemap((int(s.image.tonemap) + 1) % 4);
      break;
    case GLFW_KEY_B:
      if (!repeat) set_transparent(app, !s.image.transparent);
      break;
    case GLFW_KEY_LEFT: app.sun.yaw_deg -= 5.0f; edit_sun(app); break;
    case GLFW_KEY_RIGHT: app.sun.yaw_deg += 5.0f; edit_sun(app); break;
    case GLFW_KEY_UP: app.sun.pitch_deg += 5.0f; edit_sun(app); break;
    case GLFW_KEY_DOWN: app.sun.pitch_deg -= 5.0f; edit_sun(app); break;
    case GLFW_KEY_PAGE_UP: app.sun.intensity *= 1.25f; edit_sun(app); break;
    case GLFW_KEY_PAGE_DOWN: app.sun.intensity /= 1.25f; edit_sun(app); break;
    case GLFW_KEY_1:
    case GLFW_KEY_2:
    case GLFW_KEY_3:
    case GLFW_KEY_4:
    case GLFW_KEY_5:
      if (!repeat) {
        app.film_preset = key - GLFW_KEY_1;
        app.update_film_size();
        app.view = ViewTransform{};
      }
      break;
    case GLFW_KEY_N:
      if (!repeat && app.devices.size() > 1)
        switch_device(app, (app.device_index + 1) % uint32_t(app.devices.size()));
      break;
    case GLFW_KEY_F2:
      if (!repeat) save_image(app);
      break;
    default: break;
  }
  app.post();
}

void on_mouse_button(App& app, int button, int action) {
  app.redraws = 3;
  const bool down = action == GLFW_PRESS;
  if (button == GLFW_MOUSE_BUTTON_LEFT) app.input.left = down;
  if (button == GLFW_MOUSE_BUTTON_RIGHT) app.input.right = down;
}

void on_cursor(App& app, double x, double y) {
  app.redraws = 3;
  const double dx = x - app.input.cursor_x, dy = y - app.input.cursor_y;
  app.input.cursor_x = x;
  app.input.cursor_y = y;
  if (app.input.right) {
    look(app, dx, dy);
    app.post();
  } else if (app.input.left) {
    const double sx = app.win_w > 0 ? double(app.fb_w) / app.win_w : 1.0;
    const double sy = app.win_h > 0 ? double(app.fb_h) / app.win_h : 1.0;
    app.view.pan_x += dx * sx;
    app.view.pan_y += dy * sy;
  }
}

void on_scroll(App& app, double /*dx*/, double dy) {
  app.redraws = 3;
  if (app.input.right) {
    change_fov(app, dy);
    app.post();
    return;
  }
  double x = 0, y = 0;
  fb_cursor(app, &x, &y);
  app.view.zoom_at(x, y, std::pow(1.15, dy), app.fb_w, app.fb_h, app.display.width(),
                   app.display.height());
}

bool is_environment_path(const std::string& path) {
  std::string ext = path.size() >= 4 ? path.substr(path.size() - 4) : "";
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".hdr" || ext == ".exr";
}

void on_drop(App& app, const std::string& path) {
  app.redraws = 3;
  if (is_environment_path(path)) {
    set_hdri(app, path);
    return;
  }
  std::snprintf(app.open_path, sizeof app.open_path, "%s", path.c_str());
  app.worker->load(path);
}

void on_framebuffer_size(App& app, int w, int h) {
  app.redraws = 3;
  app.fb_w = w;
  app.fb_h = h;
  if (app.window) glfwGetWindowSize(app.window, &app.win_w, &app.win_h);
  app.update_film_size();
  app.post();
}

bool update_motion(App& app, double dt) {
  const bool* k = app.input.keys;
  glm::vec3 move(0.0f);
  const clpt_camera& c = app.state.camera;
  const glm::vec3 f = glm::normalize(v3(c.forward));
  glm::vec3 right = glm::cross(f, kWorldUp);
  right = glm::length(right) > 1e-6f ? glm::normalize(right) : glm::normalize(glm::cross(f, v3(c.up)));
  if (k[GLFW_KEY_W]) move += f;
  if (k[GLFW_KEY_S]) move -= f;
  if (k[GLFW_KEY_D]) move += right;
  if (k[GLFW_KEY_A]) move -= right;
  if (k[GLFW_KEY_E]) move += kWorldUp;
  if (k[GLFW_KEY_Q]) move -= kWorldUp;
  const bool held = k[GLFW_KEY_W] || k[GLFW_KEY_S] || k[GLFW_KEY_A] || k[GLFW_KEY_D] ||
                    k[GLFW_KEY_Q] || k[GLFW_KEY_E];
  if (!held || glm::length(move) == 0.0f || dt <= 0.0) return held;
  // Speed scales with the scene: a third of its bounding box diagonal per second.
  const glm::vec3 extent = v3(app.scene.bounds_max) - v3(app.scene.bounds_min);
  float speed = std::max(0.3f * glm::length(extent), 0.1f) * app.speed_scale;
  if (app.input.shift()) speed *= 4.0f;
  if (app.input.ctrl()) speed *= 0.25f;
  const glm::vec3 p = v3(c.position) + glm::normalize(move) * speed * float(std::min(dt, 0.1));
  put(p, app.state.camera.position);
  app.post();
  return held;
}

}  // namespace clpt_view
