// host/viewer — the viewer's UI-thread state, shared by the window loop (viewer.cpp), the input
// handlers (controls.cpp) and the panel (panel.cpp).
#pragma once
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "viewer/display.h"
#include "viewer/gl.h"
#include "viewer/options.h"
#include "viewer/render_worker.h"
#include "viewer/sun.h"

namespace clpt_view {

struct FilmPreset {
  const char* name;
  uint32_t width, height;  // 0 × 0: follow the window
};
extern const FilmPreset kFilmPresets[];
extern const int kFilmPresetCount;
extern const uint32_t kSppLimits[];  // the L key cycles through these (0 = none)
extern const int kSppLimitCount;

// Keys and buttons as the handlers saw them (real or scripted events alike).
struct Input {
  bool keys[GLFW_KEY_LAST + 1] = {};
  bool left = false, right = false;  // mouse buttons held
  double cursor_x = 0, cursor_y = 0; // window coordinates
  bool shift() const { return keys[GLFW_KEY_LEFT_SHIFT] || keys[GLFW_KEY_RIGHT_SHIFT]; }
  bool ctrl() const { return keys[GLFW_KEY_LEFT_CONTROL] || keys[GLFW_KEY_RIGHT_CONTROL]; }
};

struct App {
  Options opts;
  GLFWwindow* window = nullptr;
  std::unique_ptr<RenderWorker> worker;
  Display display;
  ViewTransform view;
  int fb_w = 0, fb_h = 0;        // framebuffer size (pixels)
  int win_w = 0, win_h = 0;      // window size (screen coordinates, as the cursor)

  // ---- What to render ----
  RenderState state;
  SceneDesc scene;
  std::vector<std::string> devices;  // names, for the device switch
  uint32_t device_index = 0;
  uint32_t camera_index = 0;
  SunEdit sun;
  int film_preset = 0;               // index into kFilmPresets; kFilmPresetCount = custom
  int custom_w = 800, custom_h = 600;
  float speed_scale = 1.0f;          // fly speed multiplier (+/- keys on the panel)

  // ---- Input and UI ----
  Input input;
  bool show_panel = true, show_help = false;
  char open_path[1024] = {0};
  char hdri_path[1024] = {0};
  char save_path[1024] = "clpt-view.png";
  int save_counter = 0;
  bool close_requested = false;
  int redraws = 0;                   // frames still to draw after an input (ImGui settles in a few)

  // ---- Frames on screen ----
  Frame front;                       // the image in the texture
  bool have_image = false;
  uint64_t shown_generation = 0;
  // Input-to-image latency: when each generation was posted; measured when its first image is on
  // screen (after the buffer swap).
  std::deque<std::pair<uint64_t, Clock::time_point>> posted;
  std::vector<double> latencies_ms;
  double last_latency_ms = 0.0;
  Clock::time_point start = Clock::now();

  // Sends the state to the worker (a no-op for the worker if nothing changed).
  void post();
  // The film size the state should have now (the window's framebuffer, or the preset's size).
  void update_film_size();
  // Seconds since start, for logs.
  double now_s() const;
};

// ---- Input handlers (controls.cpp): called by the GLFW callbacks and by the script ----
void on_key(App& app, int key, int action, int mods);
void on_mouse_button(App& app, int button, int action);
void on_cursor(App& app, double x, double y);
void on_scroll(App& app, double dx, double dy);
// A dropped .hdr / .exr (is_environment_path) becomes the environment map; anything else is
// opened as a scene.
void on_drop(App& app, const std::string& path);
bool is_environment_path(const std::string& path);
void on_framebuffer_size(App& app, int w, int h);
// Moves the fly camera by the keys held over dt seconds; returns whether a movement key is held.
bool update_motion(App& app, double dt);
// Adopts a newly loaded scene: its camera 0, its sun.
void adopt_scene(App& app, const SceneDesc& desc);
void select_camera(App& app, uint32_t index);
// Gives a scene without a directional light a sun (the renderer is recreated with CLPT_RENDER_SUN,
// the kernel rebuilt once): yaw 30°, pitch 45°, intensity 3, white.
void add_sun(App& app);
// Loads `path` as the environment map ("" removes it); the worker keeps the old one on failure.
void set_hdri(App& app, const std::string& path);
// The transparent film on or off: the read side (checkerboard) and the renderer's flag together.
void set_transparent(App& app, bool on);
void switch_device(App& app, uint32_t index);
void save_image(App& app);

// The key help shown by H / F1 and in the README: {"keys", "what they do"}.
struct KeyHelp {
  const char* keys;
  const char* action;
};
extern const KeyHelp kKeyHelp[];
extern const int kKeyHelpCount;

// ---- Panel (panel.cpp) ----
// The Dear ImGui panel, HUD and help window; call between ImGui::NewFrame and ImGui::Render.
void draw_panel(App& app);
// The HUD text (also the window title): samples, samples/s, resolution and (with_device) device.
std::string hud_text(App& app, const WorkerStatus& status, bool with_device);

}  // namespace clpt_view
