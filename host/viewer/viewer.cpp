// host/viewer — `clpt view`: the window, its event loop and the scripted mode. The renderer runs
// on the worker thread (render_worker.h); this thread handles input, uploads the newest image to a
// texture and draws it with the panel at display rate.
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "viewer/app.h"
#include "viewer/view_main.h"

namespace clpt_view {

void App::post() {
  if (!worker) return;
  const uint64_t g = worker->post(state);
  if (g > shown_generation && (posted.empty() || g > posted.back().first)) posted.emplace_back(g, Clock::now());
  while (posted.size() > 512) posted.pop_front();
}

void App::update_film_size() {
  uint32_t w = 0, h = 0;
  if (film_preset == 0) {
    w = uint32_t(std::max(fb_w, 1));
    h = uint32_t(std::max(fb_h, 1));
  } else if (film_preset < kFilmPresetCount) {
    w = kFilmPresets[film_preset].width;
    h = kFilmPresets[film_preset].height;
  } else {
    w = uint32_t(custom_w);
    h = uint32_t(custom_h);
  }
  state.width = w;
  state.height = h;
  post();
}

double App::now_s() const { return std::chrono::duration<double>(Clock::now() - start).count(); }

namespace {

int fail(const std::string& msg, int code = 1) {
  std::fprintf(stderr, "clpt: error: %s\n", msg.c_str());
  return code;
}

// Ctrl-C (SIGINT) or SIGTERM closes the window as its close button does; the loop sees the flag
// within half a second (its longest wait), stops the worker and exits 130, as `clpt render` does.
volatile std::sig_atomic_t g_interrupted = 0;
void on_signal(int) { g_interrupted = 1; }

std::string g_glfw_error;
void on_glfw_error(int code, const char* description) {
  g_glfw_error = description ? description : "GLFW error " + std::to_string(code);
}

App* app_of(GLFWwindow* w) { return static_cast<App*>(glfwGetWindowUserPointer(w)); }

// ---- GLFW callbacks: Dear ImGui sees every event first; the viewer's handlers get those ImGui
// does not claim (releases always, so no key or button sticks). ----
void key_callback(GLFWwindow* w, int key, int scancode, int action, int mods) {
  ImGui_ImplGlfw_KeyCallback(w, key, scancode, action, mods);
  if (action == GLFW_RELEASE || !ImGui::GetIO().WantCaptureKeyboard) on_key(*app_of(w), key, action, mods);
}
void char_callback(GLFWwindow* w, unsigned int c) {
  ImGui_ImplGlfw_CharCallback(w, c);
  app_of(w)->redraws = 3;
}
void mouse_button_callback(GLFWwindow* w, int button, int action, int mods) {
  ImGui_ImplGlfw_MouseButtonCallback(w, button, action, mods);
  if (action == GLFW_RELEASE || !ImGui::GetIO().WantCaptureMouse) on_mouse_button(*app_of(w), button, action);
}
void cursor_callback(GLFWwindow* w, double x, double y) { on_cursor(*app_of(w), x, y); }
void scroll_callback(GLFWwindow* w, double dx, double dy) {
  ImGui_ImplGlfw_ScrollCallback(w, dx, dy);
  if (!ImGui::GetIO().WantCaptureMouse) on_scroll(*app_of(w), dx, dy);
}
// One scene and one map at a time: the last of each kind dropped together.
void drop_callback(GLFWwindow* w, int count, const char** paths) {
  int scene = -1, map = -1;
  for (int i = 0; i < count; ++i) (is_environment_path(paths[i]) ? map : scene) = i;
  if (scene >= 0) on_drop(*app_of(w), paths[scene]);
  if (map >= 0) on_drop(*app_of(w), paths[map]);
}
void framebuffer_callback(GLFWwindow* w, int width, int height) { on_framebuffer_size(*app_of(w), width, height); }
void focus_callback(GLFWwindow* w, int focused) {
  ImGui_ImplGlfw_WindowFocusCallback(w, focused);
  app_of(w)->redraws = 3;
}
void enter_callback(GLFWwindow* w, int entered) {
  ImGui_ImplGlfw_CursorEnterCallback(w, entered);
  app_of(w)->redraws = 3;
}
void refresh_callback(GLFWwindow* w) { app_of(w)->redraws = 1; }

// ---- The scripted mode ----
class Script {
 public:
  explicit Script(App& app) : app_(app) {}

  // Runs the commands due at `frame`; false when one failed (*error says why).
  bool run(uint64_t frame, std::string* error) {
    release_due();
    if (waiting_ > 0) {
      if (!shows_current(waiting_)) {
        if (Clock::now() - wait_start_ > std::chrono::seconds(120)) {
          *error = "script: timed out waiting for " + std::to_string(waiting_) + " samples";
          return false;
        }
        return true;
      }
      waiting_ = 0;
    }
    const auto& cmds = app_.opts.script;
    // Frames spent waiting do not count: the script's clock is `frame - held_frames_`.
    while (next_ < cmds.size() && waiting_ == 0 && cmds[next_].frame + held_frames_ <= frame) {
      execute(cmds[next_++]);
    }
    return true;
  }
  // Called once a frame (after run); frames spent in wait-samples are held back.
  void count_frame() {
    if (waiting_ > 0) ++held_frames_;
  }
  bool done() const { return next_ >= app_.opts.script.size() && releases_.empty() && waiting_ == 0; }
  std::vector<std::string> take_screenshots() { return std::move(screenshots_); }
  std::vector<std::string> take_window_shots() { return std::move(window_shots_); }

  // The shown image is of the newest posted state and has at least n samples.
  bool shows_current(uint32_t n) const {
    const uint64_t newest = app_.posted.empty() ? app_.shown_generation : app_.posted.back().first;
    return app_.have_image && !app_.worker->busy() && app_.front.generation >= newest && app_.front.samples >= n &&
           app_.front.width == app_.state.width && app_.front.height == app_.state.height;
  }

 private:
  void execute(const ScriptCommand& c) {
    using K = ScriptCommand::Kind;
    Input& in = app_.input;
    if (app_.opts.log) std::printf("script line %d at frame %llu (t=%.3f)\n", c.line,
                                   static_cast<unsigned long long>(c.frame), app_.now_s());
    switch (c.kind) {
      case K::Key:
        on_key(app_, c.key, GLFW_PRESS, 0);
        releases_.push_back({c.key, Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                       std::chrono::duration<double>(c.seconds))});
        break;
      case K::MouseDragLeft:
      case K::MouseDragRight: {
        const int button = c.kind == K::MouseDragLeft ? GLFW_MOUSE_BUTTON_LEFT : GLFW_MOUSE_BUTTON_RIGHT;
        on_mouse_button(app_, button, GLFW_PRESS);
        on_cursor(app_, in.cursor_x + c.x, in.cursor_y + c.y);
        on_mouse_button(app_, button, GLFW_RELEASE);
        break;
      }
      case K::MouseMove: on_cursor(app_, c.x, c.y); break;
      case K::Scroll: on_scroll(app_, 0.0, c.y); break;
      case K::ScrollRight:
        on_mouse_button(app_, GLFW_MOUSE_BUTTON_RIGHT, GLFW_PRESS);
        on_scroll(app_, 0.0, c.y);
        on_mouse_button(app_, GLFW_MOUSE_BUTTON_RIGHT, GLFW_RELEASE);
        break;
      case K::Resize: glfwSetWindowSize(app_.window, int(c.n), int(c.m)); break;
      case K::Drop: on_drop(app_, c.text); break;
      case K::Screenshot: screenshots_.push_back(c.text); break;
      case K::ScreenshotWindow: window_shots_.push_back(c.text); break;
      case K::WaitSamples:
        waiting_ = c.n;
        wait_start_ = Clock::now();
        break;
      case K::Hdri: set_hdri(app_, c.text); break;
      case K::HdriRemove: set_hdri(app_, ""); break;
      case K::HdriStrength:
        app_.state.env.strength = float(c.x);
        app_.post();
        break;
      case K::HdriRotation:
        app_.state.env.rotation_deg = float(c.x);
        app_.post();
        break;
      case K::SunAngle:
        app_.state.sun_angle_deg = float(c.x);
        app_.post();
        break;
      case K::SunAdd:
        add_sun(app_);
        break;
      case K::Device:
        if (c.n < app_.devices.size()) switch_device(app_, c.n);
        else std::fprintf(stderr, "clpt: warning: script line %d: no device %u (%zu devices)\n", c.line, c.n, app_.devices.size());
        break;
      case K::Close: app_.close_requested = true; break;
    }
  }
  void release_due() {
    const Clock::time_point now = Clock::now();
    for (size_t i = 0; i < releases_.size();) {
      if (releases_[i].second <= now) {
        on_key(app_, releases_[i].first, GLFW_RELEASE, 0);
        releases_.erase(releases_.begin() + long(i));
      } else {
        ++i;
      }
    }
  }

  App& app_;
  size_t next_ = 0;
  uint64_t held_frames_ = 0;
  uint32_t waiting_ = 0;
  Clock::time_point wait_start_;
  std::vector<std::pair<int, Clock::time_point>> releases_;
  std::vector<std::string> screenshots_, window_shots_;
};

bool screenshot(App& app, const Placement& p, const std::string& path) {
  std::vector<uint8_t> px;
  uint32_t w = 0, h = 0;
  std::string error;
  if (!app.display.read_image_region(app.fb_w, app.fb_h, p, &px, &w, &h)) {
    std::fprintf(stderr, "clpt: error: screenshot %s: no image on screen\n", path.c_str());
    return false;
  }
  if (!write_png(path, px.data(), w, h, &error)) {
    std::fprintf(stderr, "clpt: error: screenshot: %s\n", error.c_str());
    return false;
  }
  if (app.opts.log)
    std::printf("screenshot %s %ux%u samples=%u t=%.3f\n", path.c_str(), w, h, app.front.samples, app.now_s());
  return true;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Creates the context, loads the scene and makes its renderer: every error here exits before a
// window opens.
struct Setup {
  clpt_context ctx = nullptr;
  clpt_scene scene = nullptr;
  clpt_renderer renderer = nullptr;
  uint32_t device = 0;
  ~Setup() {
    clpt_renderer_release(renderer);
    clpt_scene_release(scene);
    clpt_context_release(ctx);
  }
};

int run_window(App& app, Setup& setup);

}  // namespace
}  // namespace clpt_view

int clpt_view_main(int argc, char** argv) {
  using namespace clpt_view;
  App app;
  std::string error;
  if (!parse_options(argc, argv, &app.opts, &error)) return fail(error);
  if (app.opts.help) {
    std::fputs(kViewHelp, stdout);
    return 0;
  }
  const Options& o = app.opts;
  Setup setup;
  clpt_context_options co;
  clpt_context_options_default(&co);
  if (o.have_cache_dir) co.cache_dir = o.cache_dir.c_str();
  if (clpt_context_create(&co, &setup.ctx) != CLPT_OK) return fail("cannot create a context");
  clpt_status st = o.scene_path.empty() ? clpt_scene_load_default(setup.ctx, &setup.scene)
                                        : clpt_scene_load_file(setup.ctx, o.scene_path.c_str(), &setup.scene);
  if (st != CLPT_OK) return fail(clpt_context_last_error(setup.ctx));
  if (clpt_device_select(setup.ctx, o.device.c_str(), &setup.device) != CLPT_OK)
    return fail(clpt_context_last_error(setup.ctx));
  for (uint32_t i = 0; i < clpt_scene_warning_count(setup.scene); ++i)
    std::fprintf(stderr, "clpt: warning: %s\n", clpt_scene_warning(setup.scene, i));
  // A missing map is reported before a window opens, as a missing scene is; a map that cannot be
  // read is reported when the renderer loads it (the renderer needs the window's size first).
  if (!o.hdri.empty() && !std::ifstream(o.hdri, std::ios::binary))
    return fail("--hdri: cannot open '" + o.hdri + "'");
  return run_window(app, setup);
}

namespace clpt_view {
namespace {

int run_window(App& app, Setup& setup) {
  const Options& o = app.opts;
  // ---- Window and OpenGL 3.3 core ----
  glfwSetErrorCallback(on_glfw_error);
  if (!glfwInit()) return fail("cannot open a window: " + g_glfw_error, 2);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  app.window = glfwCreateWindow(int(o.width), int(o.height), "clpt view", nullptr, nullptr);
  if (!app.window) {
    glfwTerminate();
    return fail("cannot open a window with OpenGL 3.3 core: " + g_glfw_error, 2);
  }
  glfwMakeContextCurrent(app.window);
  glfwSwapInterval(o.scripted() ? 0 : 1);
  std::string error;
  if (!app.display.init(&error)) {
    glfwDestroyWindow(app.window);
    glfwTerminate();
    return fail("OpenGL: " + error, 2);
  }
  glfwGetFramebufferSize(app.window, &app.fb_w, &app.fb_h);
  glfwGetWindowSize(app.window, &app.win_w, &app.win_h);

  // ---- The renderer, at the framebuffer's size ----
  clpt_renderer_settings rs = o.render;
  rs.width = uint32_t(std::max(app.fb_w, 1));
  rs.height = uint32_t(std::max(app.fb_h, 1));
  auto close_window = [&](const std::string& msg) {
    app.display.release();
    glfwDestroyWindow(app.window);
    glfwTerminate();
    return fail(msg);
  };
  if (clpt_renderer_create(setup.ctx, setup.scene, int32_t(setup.device), &rs, &setup.renderer) != CLPT_OK)
    return close_window(clpt_context_last_error(setup.ctx));
  // ---- The environment, as `clpt render` sets it ----
  if (!o.hdri.empty()) {
    if (clpt_renderer_set_environment_map(setup.renderer, o.hdri.c_str()) != CLPT_OK)
      return close_window(std::string("--hdri: ") + clpt_renderer_last_error(setup.renderer));
    if (*clpt_renderer_environment_warnings(setup.renderer))
      std::fprintf(stderr, "clpt: warning: %s\n", clpt_renderer_environment_warnings(setup.renderer));
  }
  if (clpt_renderer_set_environment(setup.renderer, &o.env) != CLPT_OK)
    return close_window(clpt_renderer_last_error(setup.renderer));
  if (o.have_sun_angle) {
    const clpt_status sa = clpt_renderer_set_sun_angle(setup.renderer, o.sun_angle);
    if (sa == CLPT_ERROR_UNSUPPORTED)
      std::fprintf(stderr, "clpt: warning: --sun-angle: the scene has no sun (kept for a scene with one)\n");
    else if (sa != CLPT_OK)
      return close_window(clpt_renderer_last_error(setup.renderer));
  }
  uint32_t device_count = 0;
  clpt_device_count(setup.ctx, &device_count);
  for (uint32_t i = 0; i < device_count; ++i) {
    clpt_device_info di{};
    clpt_device_get_info(setup.ctx, i, &di);
    app.devices.push_back(std::to_string(i) + ": " + di.name);
  }
  app.device_index = setup.device;
  const std::string scene_name = o.scene_path.empty() ? "Cornell box (built in)"
                                                      : o.scene_path.substr(o.scene_path.find_last_of('/') + 1);
  app.scene = RenderWorker::describe(setup.scene, setup.renderer, scene_name, 0);
  RenderState& s = app.state;
  clpt_renderer_get_camera(setup.renderer, &s.camera);  // bit-identical to what it renders with
  s.width = rs.width;
  s.height = rs.height;
  s.max_depth = rs.max_depth;
  std::copy(rs.background, rs.background + 3, s.background);
  s.has_sun = app.scene.has_sun;
  if (s.has_sun) {
    s.sun = app.scene.sun;
    app.sun = sun_edit_from(s.sun);
  }
  s.image = o.image;
  s.spp_limit = o.spp_limit;
  s.env = o.env;
  s.sun_angle_deg = o.sun_angle;
  s.flags = rs.flags;
  std::snprintf(app.hdri_path, sizeof app.hdri_path, "%s", o.hdri.c_str());
  app.show_panel = !o.hide_panel;
  if (o.log) {
    clpt_render_stats stats{};
    clpt_renderer_get_stats(setup.renderer, &stats);
    std::printf("clpt view: %s on %s, film %ux%u, kernel %s in %.2f s\n", scene_name.c_str(),
                app.devices[setup.device].c_str(), rs.width, rs.height,
                stats.kernel_from_cache ? "from cache" : "compiled", stats.kernel_build_seconds);
  }
  // The worker owns the handles from here on.
  app.worker = std::make_unique<RenderWorker>(setup.ctx, setup.scene, setup.renderer, setup.device, rs,
                                              s, app.scene, o.hdri, [] { glfwPostEmptyEvent(); });
  setup.ctx = nullptr;
  setup.scene = nullptr;
  setup.renderer = nullptr;

  // ---- Dear ImGui ----
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the working directory
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(app.window, false);  // our callbacks forward to it
  ImGui_ImplOpenGL3_Init("#version 330 core");

  glfwSetWindowUserPointer(app.window, &app);
  glfwSetKeyCallback(app.window, key_callback);
  glfwSetCharCallback(app.window, char_callback);
  glfwSetMouseButtonCallback(app.window, mouse_button_callback);
  glfwSetCursorPosCallback(app.window, cursor_callback);
  glfwSetScrollCallback(app.window, scroll_callback);
  glfwSetDropCallback(app.window, drop_callback);
  glfwSetFramebufferSizeCallback(app.window, framebuffer_callback);
  glfwSetWindowFocusCallback(app.window, focus_callback);
  glfwSetCursorEnterCallback(app.window, enter_callback);
  glfwSetWindowRefreshCallback(app.window, refresh_callback);
  glfwGetCursorPos(app.window, &app.input.cursor_x, &app.input.cursor_y);

  // ---- The loop ----
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Script script(app);
  int exit_code = 0;
  uint64_t frames = 0, images = 0;  // frames since the first image
  uint64_t draws = 0;               // frames drawn (the others had nothing new to show)
  double draw_ms = 0.0;             // time spent drawing them: panel, image, swap
  bool finishing = false;           // closing: waiting for the final screenshot's image
  Clock::time_point finish_start, last = Clock::now(), next_tick = last, last_draw;
  const auto tick = std::chrono::microseconds(16667);
  std::string title;
  bool moving = false;
  while (true) {
    // Scripted: a steady 60 frames/s. Interactive: sleep until an event, a new image (the worker
    // posts an empty event) or, while flying, the next frame; idle wake-ups are 2 a second.
    if (o.scripted()) {
      std::this_thread::sleep_until(next_tick);
      next_tick = std::max(next_tick + tick, Clock::now());
      glfwPollEvents();
    } else if (moving || app.input.right || app.input.left) {
      glfwWaitEventsTimeout(1.0 / 120.0);
    } else {
      glfwWaitEventsTimeout(0.5);
    }
    const Clock::time_point now = Clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    last = now;
    if (glfwWindowShouldClose(app.window)) app.close_requested = true;
    if (g_interrupted && !app.close_requested) {
      app.close_requested = true;
      exit_code = 130;
    }

    SceneDesc desc;
    if (app.worker->take_scene(app.scene.serial, &desc)) adopt_scene(app, desc);
    for (const std::string& e : app.worker->take_errors())
      if (o.log) std::printf("error: %s (t=%.3f)\n", e.c_str(), app.now_s());
    moving = update_motion(app, dt);

    std::vector<std::string> shots, window_shots;
    if (o.scripted() && app.have_image && !finishing) {
      if (!script.run(frames, &error)) {
        std::fprintf(stderr, "clpt: error: %s\n", error.c_str());
        exit_code = 1;
        break;
      }
      shots = script.take_screenshots();
      window_shots = script.take_window_shots();
      if ((o.frames && frames >= o.frames) || (!o.frames && script.done())) app.close_requested = true;
    }
    if (app.close_requested && !finishing) {
      finishing = true;
      finish_start = now;
    }

    const bool new_image = app.worker->take_frame(&app.front);
    if (new_image) app.display.upload(app.front.rgba.data(), app.front.width, app.front.height);

    // The final screenshot waits (in scripted mode) for the image of the newest state at the
    // sample limit, so it can be compared with `clpt render`.
    bool final_shot = false;
    if (finishing) {
      const bool ready = !o.scripted() || script.shows_current(o.spp_limit);
      if (!o.screenshot.empty() && !ready && now - finish_start < std::chrono::seconds(300)) {
        // keep drawing until ready
      } else {
        final_shot = !o.screenshot.empty();
        if (!ready && final_shot) {
          std::fprintf(stderr, "clpt: error: timed out waiting for %u samples for the screenshot\n", o.spp_limit);
          exit_code = 1;
        }
      }
    }

    // Draw only when something changed (an image, an input, a screenshot) and twice a second for
    // the HUD: drawing costs CPU time that a CPU (PoCL) device would rather render with.
    const bool draw = new_image || app.redraws > 0 || !shots.empty() || !window_shots.empty() ||
                      final_shot || moving || now - last_draw > std::chrono::milliseconds(500);
    if (!draw) {
      if (finishing && o.screenshot.empty()) break;
      if (app.have_image && !finishing) {
        script.count_frame();
        ++frames;
      }
      continue;
    }
    app.redraws = std::max(0, app.redraws - 1);
    last_draw = now;
    const Clock::time_point draw_start = Clock::now();
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    draw_panel(app);
    ImGui::Render();

    const Placement place = app.view.place(app.fb_w, app.fb_h, app.display.width(), app.display.height());
    app.display.draw(app.fb_w, app.fb_h, place, app.state.image.transparent != 0);
    // Screenshots read the image before the panel is drawn over it.
    for (const std::string& path : shots)
      if (!screenshot(app, place, path)) exit_code = 1;
    if (final_shot && !screenshot(app, place, o.screenshot)) exit_code = 1;
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    for (const std::string& path : window_shots) {
      std::vector<uint8_t> px;
      Display::read_framebuffer(app.fb_w, app.fb_h, &px);
      if (!write_png(path, px.data(), uint32_t(app.fb_w), uint32_t(app.fb_h), &error)) {
        std::fprintf(stderr, "clpt: error: %s\n", error.c_str());
        exit_code = 1;
      } else if (o.log) {
        std::printf("screenshot-window %s %dx%d\n", path.c_str(), app.fb_w, app.fb_h);
      }
    }
    glfwSwapBuffers(app.window);
    ++draws;
    draw_ms += std::chrono::duration<double, std::milli>(Clock::now() - draw_start).count();

    if (new_image) {
      ++images;
      double latency = -1.0;
      if (app.front.generation > app.shown_generation) {
        // The first image of a new state is on screen: input-to-image latency.
        for (const auto& p : app.posted) {
          if (p.first == app.front.generation) {
            latency = std::chrono::duration<double, std::milli>(Clock::now() - p.second).count();
            app.latencies_ms.push_back(latency);
            app.last_latency_ms = latency;
          }
        }
        while (!app.posted.empty() && app.posted.front().first <= app.front.generation) app.posted.pop_front();
        app.shown_generation = app.front.generation;
      }
      app.have_image = true;
      if (o.log) {
        std::printf("image frame=%llu t=%.3f samples=%u size=%ux%u generation=%llu", static_cast<unsigned long long>(frames),
                    app.now_s(), app.front.samples, app.front.width, app.front.height,
                    static_cast<unsigned long long>(app.front.generation));
        if (latency >= 0) std::printf(" latency_ms=%.1f", latency);
        std::printf("\n");
        std::fflush(stdout);
      }
    }
    const WorkerStatus status = app.worker->status();
    const std::string t = "clpt view - " + app.scene.name + " - " + hud_text(app, status, true);
    if (t != title) {
      glfwSetWindowTitle(app.window, t.c_str());
      title = t;
    }
    if (app.have_image && !finishing) {
      script.count_frame();
      ++frames;
    }
    if (finishing && (o.screenshot.empty() || final_shot)) break;
  }

  // ---- Shutdown: the worker first (cancels the batch in flight, joins, releases the renderer) ----
  const WorkerStatus status = app.worker->status();
  const Clock::time_point stop_start = Clock::now();
  const bool was_rendering = app.worker->stop();
  const double stop_ms = std::chrono::duration<double, std::milli>(Clock::now() - stop_start).count();
  app.worker.reset();
  if (o.log) {
    std::printf("closed: batch in flight %s, worker stopped in %.1f ms\n", was_rendering ? "yes" : "no", stop_ms);
    std::printf("summary frames=%llu images=%llu draws=%llu draw_ms_mean=%.2f renderers_created=%u "
                "kernel_builds=%u latency_ms_median=%.1f latency_ms_max=%.1f latency_count=%zu hdri=\"%s\" "
                "device=\"%s\"\n",
                static_cast<unsigned long long>(frames), static_cast<unsigned long long>(images),
                static_cast<unsigned long long>(draws), draws ? draw_ms / double(draws) : 0.0,
                status.renderers_created, status.kernel_builds, median(app.latencies_ms),
                app.latencies_ms.empty() ? 0.0 : *std::max_element(app.latencies_ms.begin(), app.latencies_ms.end()),
                app.latencies_ms.size(), status.hdri.c_str(), status.device.c_str());
    if (!status.error.empty()) std::printf("last error: %s\n", status.error.c_str());
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  app.display.release();
  glfwDestroyWindow(app.window);
  glfwTerminate();
  return exit_code;
}

}  // namespace
}  // namespace clpt_view
