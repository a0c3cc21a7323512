// host/viewer — the on-screen panel (Dear ImGui): HUD, editor controls, key help.
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "viewer/app.h"

namespace clpt_view {
namespace {

constexpr float kRadToDeg = 57.2957795f;
const char* const kTonemaps[] = {"clamp", "Reinhard", "ACES", "AgX"};

std::string format(const char* fmt, double a, double b = 0.0) {
  char buf[128];
  std::snprintf(buf, sizeof buf, fmt, a, b);
  return buf;
}

void help_window(App& app) {
  ImGui::SetNextWindowPos(ImVec2(20, 60), ImGuiCond_FirstUseEver);
  if (!ImGui::Begin("Keys (H or F1 closes)", &app.show_help, ImGuiWindowFlags_AlwaysAutoResize)) {
    ImGui::End();
    return;
  }
  if (ImGui::BeginTable("keys", 2, ImGuiTableFlags_RowBg)) {
    for (int i = 0; i < kKeyHelpCount; ++i) {
      ImGui::TableNextRow();
      ImGui::TableSetColumnIndex(0);
      ImGui::TextUnformatted(kKeyHelp[i].keys);
      ImGui::TableSetColumnIndex(1);
      ImGui::TextUnformatted(kKeyHelp[i].action);
    }
    ImGui::EndTable();
  }
  ImGui::End();
}

void hud_overlay(App& app, const WorkerStatus& st) {
  ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_Always);
  ImGui::SetNextWindowBgAlpha(0.55f);
  const ImGuiWindowFlags flags = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                                 ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav |
                                 ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoInputs;
  if (ImGui::Begin("hud", nullptr, flags)) {
    ImGui::TextUnformatted(hud_text(app, st, false).c_str());
    ImGui::Text("%s", st.device.c_str());
    if (app.latencies_ms.empty())
      ImGui::Text("%s  |  H: keys", app.scene.name.c_str());
    else
      ImGui::Text("%s  |  input to image %.0f ms  |  H: keys", app.scene.name.c_str(), app.last_latency_ms);
    if (!st.busy.empty()) ImGui::TextColored(ImVec4(1.0f, 0.85f, 0.3f, 1.0f), "%s", st.busy.c_str());
    if (!st.error.empty()) ImGui::TextColored(ImVec4(1.0f, 0.4f, 0.35f, 1.0f), "%s", st.error.c_str());
  }
  ImGui::End();
}

}  // namespace

std::string hud_text(App& app, const WorkerStatus& st, bool with_device) {
  const RenderState& s = app.state;
  std::string t = std::to_string(app.front.samples);
  if (s.spp_limit) t += "/" + std::to_string(s.spp_limit);
  t += " spp";
  if (s.paused) {
    t += " (paused)";
  } else if (s.spp_limit && app.front.samples >= s.spp_limit) {
    t += " (done)";
  } else {
    const double mpix = double(app.front.width) * app.front.height / 1e6;
    t += format(" | %.1f spp/s (%.1f Msamples/s)", st.samples_per_second, st.samples_per_second * mpix);
  }
  t += " | " + std::to_string(app.front.width) + "x" + std::to_string(app.front.height);
  if (with_device) t += " | " + st.device;
  return t;
}

void draw_panel(App& app) {
  const WorkerStatus st = app.worker->status();
  // A device switch that failed leaves the worker on its old device: the combo follows it.
  if (!app.worker->busy()) app.device_index = st.device_index;
  hud_overlay(app, st);
  if (app.show_help) help_window(app);
  if (!app.show_panel) return;

  RenderState& s = app.state;
  const ImGuiViewport* vp = ImGui::GetMainViewport();
  ImGui::SetNextWindowPos(ImVec2(vp->WorkPos.x + vp->WorkSize.x - 8, vp->WorkPos.y + 8),
                          ImGuiCond_FirstUseEver, ImVec2(1.0f, 0.0f));
  ImGui::SetNextWindowSize(ImVec2(280, 0), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowBgAlpha(0.85f);
  if (!ImGui::Begin("clpt view (Tab hides)", &app.show_panel)) {
    ImGui::End();
    return;
  }
  ImGui::PushItemWidth(-110);

  if (ImGui::CollapsingHeader("Scene")) {
    ImGui::Text("%s: %llu triangles", app.scene.name.c_str(), static_cast<unsigned long long>(app.scene.triangles));
    ImGui::InputTextWithHint("##open", ".gltf / .glb path", app.open_path, sizeof app.open_path);
    ImGui::SameLine();
    if (ImGui::Button("Open") && app.open_path[0]) app.worker->load(app.open_path);
    ImGui::TextDisabled("or drop a file onto the window");
  }

  if (ImGui::CollapsingHeader("Environment (HDRI)", app.opts.hdri.empty() ? 0 : ImGuiTreeNodeFlags_DefaultOpen)) {
    if (st.hdri.empty()) {
      ImGui::TextDisabled("no HDRI: escaped rays see the background");
    } else {
      const size_t slash = st.hdri.find_last_of('/');
      ImGui::Text("HDRI: %s", slash == std::string::npos ? st.hdri.c_str() : st.hdri.c_str() + slash + 1);
      if (!st.hdri_warnings.empty()) ImGui::TextColored(ImVec4(1.0f, 0.85f, 0.3f, 1.0f), "%s", st.hdri_warnings.c_str());
    }
    ImGui::InputTextWithHint("##hdri", ".hdr / .exr path", app.hdri_path, sizeof app.hdri_path);
    ImGui::SameLine();
    if (ImGui::Button("Load") && app.hdri_path[0]) set_hdri(app, app.hdri_path);
    ImGui::TextDisabled("or drop a .hdr / .exr file here");
    // Strength and rotation are launch parameters: dragging them never rebuilds the kernel.
    if (ImGui::SliderFloat("strength", &s.env.strength, 0.0f, 100.0f, "%.3g", ImGuiSliderFlags_Logarithmic))
      s.env.strength = std::isfinite(s.env.strength) ? std::max(s.env.strength, 0.0f) : 1.0f;  // typed in
    ImGui::SliderFloat("rotation", &s.env.rotation_deg, -180.0f, 180.0f, "%.1f deg", ImGuiSliderFlags_AlwaysClamp);
    bool uniform = s.env.uniform_sampling != 0;
    if (ImGui::Checkbox("uniform sampling (for comparison)", &uniform)) s.env.uniform_sampling = uniform ? 1 : 0;
    if (!st.hdri.empty() && ImGui::Button("Remove HDRI")) set_hdri(app, "");
  }

  if (ImGui::CollapsingHeader("Camera")) {
    const int n = int(app.scene.cameras.size());
    int cam = int(app.camera_index);
    std::string label = "camera " + std::to_string(cam) + " of " + std::to_string(n);
    if (ImGui::BeginCombo("glTF camera", label.c_str())) {
      for (int i = 0; i < n; ++i) {
        std::string item = "camera " + std::to_string(i);
        if (ImGui::Selectable(item.c_str(), i == cam)) select_camera(app, uint32_t(i));
      }
      ImGui::EndCombo();
    }
    if (s.camera.projection == CLPT_PROJECTION_PERSPECTIVE) {
      float fov = s.camera.yfov * kRadToDeg;
      if (ImGui::SliderFloat("vertical fov", &fov, 1.0f, 170.0f, "%.1f deg")) s.camera.yfov = fov / kRadToDeg;
    } else {
      ImGui::SliderFloat("ortho ymag", &s.camera.ymag, 1e-3f, 1e4f, "%.3f", ImGuiSliderFlags_Logarithmic);
    }
    ImGui::SliderFloat("fly speed", &app.speed_scale, 0.02f, 50.0f, "x%.2f", ImGuiSliderFlags_Logarithmic);
    if (ImGui::Button("Back to the glTF camera")) select_camera(app, app.camera_index);
  }

  if (ImGui::CollapsingHeader("Sun")) {
    if (s.has_sun) {
      bool changed = false;
      changed |= ImGui::SliderFloat("yaw", &app.sun.yaw_deg, -180.0f, 180.0f, "%.1f deg");
      changed |= ImGui::SliderFloat("pitch", &app.sun.pitch_deg, -90.0f, 90.0f, "%.1f deg");
      changed |= ImGui::SliderFloat("intensity", &app.sun.intensity, 0.0f, 200000.0f, "%.3g",
                                    ImGuiSliderFlags_Logarithmic);
      changed |= ImGui::Checkbox("colour temperature", &app.sun.use_temperature);
      if (app.sun.use_temperature)
        changed |= ImGui::SliderFloat("kelvin", &app.sun.temperature_k, 1700.0f, 25000.0f, "%.0f K");
      if (changed) s.sun = sun_from_edit(app.sun);
      // 0 is glTF's delta light; the real sun is about 0.53 degrees across.
      ImGui::SliderFloat("angular diameter", &s.sun_angle_deg, 0.0f, 89.9f, "%.2f deg",
                         ImGuiSliderFlags_Logarithmic | ImGuiSliderFlags_AlwaysClamp);
    } else {
      ImGui::TextDisabled("no sun: the scene has no directional light");
      // A sun for it: the kernel is rebuilt once with sun code (CLPT_RENDER_SUN); from then on
      // every sun control is a launch parameter again.
      if (ImGui::Button("Add a sun")) add_sun(app);
    }
  }

  if (ImGui::CollapsingHeader("Render", ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::Checkbox("paused", &s.paused);
    ImGui::SameLine();
    if (ImGui::Button("Reset")) app.posted.emplace_back(app.worker->reset(), Clock::now());
    int limit = int(s.spp_limit);
    if (ImGui::InputInt("sample limit", &limit, 16, 256)) s.spp_limit = uint32_t(std::clamp(limit, 0, 1 << 30));
    int depth = int(s.max_depth);
    if (ImGui::SliderInt("max depth", &depth, 0, 64)) s.max_depth = uint32_t(depth);
    ImGui::ColorEdit3("background", s.background, ImGuiColorEditFlags_Float | ImGuiColorEditFlags_HDR);
    bool transparent = s.image.transparent != 0;
    if (ImGui::Checkbox("transparent background", &transparent)) set_transparent(app, transparent);
    // Renderer flags: the C API takes them at creation, so each toggle makes a new renderer (the
    // same kernel, from the cache).
    bool compensation = (s.flags & CLPT_RENDER_ENERGY_COMPENSATION) != 0;
    if (ImGui::Checkbox("energy compensation (GGX)", &compensation))
      s.flags = compensation ? s.flags | CLPT_RENDER_ENERGY_COMPENSATION : s.flags & ~CLPT_RENDER_ENERGY_COMPENSATION;
    bool independent = (s.flags & CLPT_RENDER_INDEPENDENT_SAMPLER) != 0;
    if (ImGui::Checkbox("independent sampler", &independent))
      s.flags = independent ? s.flags | CLPT_RENDER_INDEPENDENT_SAMPLER : s.flags & ~CLPT_RENDER_INDEPENDENT_SAMPLER;
    ImGui::SliderFloat("exposure", &s.image.exposure_ev, -10.0f, 10.0f, "%.1f EV");
    int tm = int(s.image.tonemap);
    if (ImGui::Combo("tonemap", &tm, kTonemaps, 4)) s.image.tonemap = clpt_tonemap(tm);
  }

  if (ImGui::CollapsingHeader("Film and device")) {
    const char* preset = app.film_preset < kFilmPresetCount ? kFilmPresets[app.film_preset].name : "custom";
    if (ImGui::BeginCombo("resolution", preset)) {
      for (int i = 0; i <= kFilmPresetCount; ++i) {
        const char* name = i < kFilmPresetCount ? kFilmPresets[i].name : "custom";
        if (ImGui::Selectable(name, i == app.film_preset)) {
          app.film_preset = i;
          app.update_film_size();
          app.view = ViewTransform{};
        }
      }
      ImGui::EndCombo();
    }
    if (app.film_preset == kFilmPresetCount) {
      ImGui::InputInt("width", &app.custom_w, 16, 128);
      ImGui::InputInt("height", &app.custom_h, 16, 128);
      app.custom_w = std::clamp(app.custom_w, 1, 16384);
      app.custom_h = std::clamp(app.custom_h, 1, 16384);
      if (ImGui::Button("Apply size")) app.update_film_size();
    }
    const std::string dev = app.device_index < app.devices.size() ? app.devices[app.device_index] : "?";
    if (ImGui::BeginCombo("device", dev.c_str())) {
      for (uint32_t i = 0; i < app.devices.size(); ++i) {
        if (ImGui::Selectable(app.devices[i].c_str(), i == app.device_index)) switch_device(app, i);
      }
      ImGui::EndCombo();
    }
    ImGui::Text("kernel: %s in %.2f s, %u built, %u renderers", st.kernel_from_cache ? "from cache" : "compiled",
                st.kernel_build_seconds, st.kernel_builds, st.renderers_created);
    ImGui::Text("zoom %.0f%%", app.view.zoom * 100.0);
    ImGui::SameLine();
    if (ImGui::Button("Fit")) app.view = ViewTransform{};
  }

  if (ImGui::CollapsingHeader("Save")) {
    ImGui::InputText("##save", app.save_path, sizeof app.save_path);
    ImGui::SameLine();
    if (ImGui::Button("Save PNG + EXR")) save_image(app);
    if (!st.notice.empty()) ImGui::TextDisabled("%s", st.notice.c_str());
  }
  ImGui::PopItemWidth();
  ImGui::End();
  app.post();
}

}  // namespace clpt_view
