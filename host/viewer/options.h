// host/viewer — the command line of `clpt view` and its scripted, headless-driving mode.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "clpt/clpt.h"

namespace clpt_view {

// One line of a --script file: "FRAME COMMAND ARGS…".
struct ScriptCommand {
  enum class Kind {
    Key,              // key NAME [DURATION]: press, release after DURATION (default: next frame)
    MouseDragLeft,    // mouse-drag-left DX DY: pan
    MouseDragRight,   // mouse-drag-right DX DY: look around
    MouseMove,        // mouse-move X Y (window coordinates)
    Scroll,           // scroll DY: zoom at the cursor
    ScrollRight,      // scroll-right DY: field of view (scroll with the right button held)
    Resize,           // resize W H: the window's size
    Drop,             // drop PATH: as if the file were dropped onto the window
    Screenshot,       // screenshot FILE.png: the image region of the framebuffer
    ScreenshotWindow, // screenshot-window FILE.png: the whole window, panel and HUD included
    WaitSamples,      // wait-samples N: hold the script until the shown image has N samples
    Hdri,             // hdri FILE: load an environment map, as the panel's Load button
    HdriRemove,       // hdri-remove: back to the constant background
    HdriStrength,     // hdri-strength S
    HdriRotation,     // hdri-rotation DEG
    SunAngle,         // sun-angle DEG: the sun's angular diameter
    SunAdd,           // sun-add: give a scene without a directional light a sun (panel "Add a sun")
    Device,           // device INDEX: switch devices, as the panel's combo
    Close             // close: as if the window's close button were pressed
  };
  uint64_t frame = 0;
  Kind kind = Kind::Close;
  int key = 0;              // GLFW key code (Key)
  double seconds = 0.0;     // hold time (Key)
  double x = 0.0, y = 0.0;  // deltas / position / scroll (y)
  uint32_t n = 0, m = 0;    // Resize W H, WaitSamples N, Device INDEX
  std::string text;         // path (Drop, Screenshot, Hdri)
  int line = 0;             // in the script file, for messages
};

struct Options {
  std::string scene_path;   // "" = the built-in Cornell box
  std::string device;       // --device (clpt_device_select syntax)
  std::string cache_dir;
  bool have_cache_dir = false;
  uint32_t width = 640, height = 480;  // --size: window (and, following it, film) size
  uint32_t spp_limit = 0;   // 0 = none
  clpt_renderer_settings render{};
  clpt_image_settings image{};
  std::string hdri;         // --hdri: environment map (.hdr / .exr)
  clpt_environment env{1.0f, 0.0f, 0};  // --hdri-strength, --hdri-rotation
  float sun_angle = 0.0f;   // --sun-angle: angular diameter in degrees
  bool have_sun_angle = false;
  bool help = false;
  // Scripted mode
  uint64_t frames = 0;      // --frames: close after this many frames (0 = run until closed)
  std::string script_path;
  std::vector<ScriptCommand> script;
  std::string screenshot;   // --screenshot: written at exit (after reaching --spp-limit, if any)
  bool log = false;         // --log (implied by --frames/--script): one line per shown image
  bool hide_panel = false;
  bool scripted() const { return frames > 0 || !script.empty(); }
};

extern const char* const kViewHelp;

// Parses the arguments after "view". Returns false with *error set on a bad option or script.
bool parse_options(int argc, char** argv, Options* options, std::string* error);

// Parses a script (one command a line, '#' comments). `name` is used in messages.
bool parse_script(const std::string& text, const std::string& name, std::vector<ScriptCommand>* out,
                  std::string* error);

// A GLFW key code for a name: "W", "7", "F1", "SPACE", "LEFT_SHIFT", "ESCAPE", … (-1 if unknown).
int key_from_name(const std::string& name);

}  // namespace clpt_view
