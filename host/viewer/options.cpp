// host/viewer — `clpt view` options and the --script format.
#include "viewer/options.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "viewer/gl.h"

namespace clpt_view {

const char* const kViewHelp =
    "usage: clpt view [SCENE] [options]\n"
    "\n"
    "Opens a window that shows SCENE (.gltf or .glb; without it, the built-in Cornell box) converging,\n"
    "with a fly camera and the render settings on a panel. H or F1 lists the keys.\n"
    "\n"
    "options:\n"
    "  --size WxH           window size; the film follows the window (default 640x480)\n"
    "  --device D           gpu, cpu, an index from `clpt info`, or part of a device name\n"
    "  --spp-limit N        stop accumulating at N samples per pixel (default: no limit)\n"
    "  --max-depth D        maximum scattering events per path (default 16)\n"
    "  --seed S             random seed, as `clpt render --seed` (default 0)\n"
    "  --exposure EV        exposure in stops (default 0)\n"
    "  --tonemap NAME       clamp, reinhard, aces or agx (default clamp)\n"
    "  --background R,G,B   constant environment radiance (default 0,0,0)\n"
    "  --hdri FILE          equirectangular environment map (.hdr or .exr), as `clpt render --hdri`;\n"
    "                       dropping a .hdr / .exr onto the window sets it too\n"
    "  --hdri-strength S    radiance multiplier of the map (default 1)\n"
    "  --hdri-rotation DEG  turns the map about +Y, counter-clockwise seen from above (default 0)\n"
    "  --sun-angle DEG      angular diameter of the scene's directional light, 0 <= DEG < 90\n"
    "                       (default 0: a delta light; the real sun is about 0.53)\n"
    "  --transparent        transparent film, as `clpt render --transparent`: escaped camera rays\n"
    "                       give alpha 0, shown on a checkerboard\n"
    "  --sampler NAME       sobol (default) or independent, as `clpt render --sampler`\n"
    "  --no-energy-compensation  the single-scattering glTF BRDF, as `clpt render`\n"
    "  --cache-dir DIR      kernel binary cache folder (default $XDG_CACHE_HOME/clpt); '' disables\n"
    "  --hide-panel         start with the settings panel hidden (Tab toggles it)\n"
    "  -h, --help           this text\n"
    "\n"
    "scripted mode (for tests; input events are fed to the handlers the window's callbacks use):\n"
    "  --frames N           close after N frames, counted from the first frame that shows an image\n"
    "  --script FILE        one command a line, FRAME COMMAND ARGS ('#' starts a comment):\n"
    "                         key NAME [DURATION]     press a key (W, F1, SPACE, LEFT_SHIFT, …) and\n"
    "                                                 release it after DURATION (200ms, 1.5s)\n"
    "                         mouse-drag-left DX DY   pan the image\n"
    "                         mouse-drag-right DX DY  look around\n"
    "                         mouse-move X Y          move the cursor (window coordinates)\n"
    "                         scroll DY               zoom at the cursor\n"
    "                         scroll-right DY         field of view (scroll, right button held)\n"
    "                         resize W H              resize the window\n"
    "                         drop FILE               as if FILE were dropped onto the window\n"
    "                         screenshot FILE.png     the image region of the framebuffer\n"
    "                         screenshot-window FILE  the whole window, panel and HUD included\n"
    "                         wait-samples N          hold the script until the image has N spp\n"
    "                         hdri FILE               load an environment map (panel's Load)\n"
    "                         hdri-remove             remove it (panel's Remove)\n"
    "                         hdri-strength S         HDRI strength (panel's slider)\n"
    "                         hdri-rotation DEG       HDRI rotation (panel's slider)\n"
    "                         sun-angle DEG           sun angular diameter (panel's slider)\n"
    "                         device INDEX            render on device INDEX (panel's combo)\n"
    "                         close                   close the window\n"
    "  --screenshot FILE    at exit, after the image reached --spp-limit (if given), write the\n"
    "                       image region of the framebuffer (glReadPixels) as PNG\n"
    "  --log                print one line per image shown, input-to-image latencies and a summary\n"
    "                       (on by default in scripted mode)\n"
    "\n"
    "Exit codes: 0 closed, 1 error, 2 no window could be opened (no display or no OpenGL 3.3),\n"
    "130 closed by Ctrl-C (SIGINT) or SIGTERM.\n";

namespace {

bool parse_uint(const std::string& s, uint32_t min, uint32_t max, uint32_t* out) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 10) return false;
  unsigned long long v = std::strtoull(s.c_str(), nullptr, 10);
  if (v < min || v > max) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

bool parse_double(const std::string& s, double* out) {
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool parse_size(const std::string& s, uint32_t* w, uint32_t* h) {
  size_t x = s.find_first_of("xX");
  return x != std::string::npos && parse_uint(s.substr(0, x), 1, 16384, w) &&
         parse_uint(s.substr(x + 1), 1, 16384, h);
}

// "200ms", "1.5s", "0.2" (seconds).
bool parse_duration(const std::string& s, double* seconds) {
  std::string num = s;
  double scale = 1.0;
  if (s.size() > 2 && s.compare(s.size() - 2, 2, "ms") == 0) {
    num = s.substr(0, s.size() - 2);
    scale = 1e-3;
  } else if (s.size() > 1 && s.back() == 's') {
    num = s.substr(0, s.size() - 1);
  }
  double v = 0;
  if (!parse_double(num, &v) || v < 0 || v > 3600) return false;
  *seconds = v * scale;
  return true;
}

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::toupper(c); });
  return s;
}

}  // namespace

int key_from_name(const std::string& name) {
  const std::string n = upper(name);
  if (n.size() == 1 && n[0] >= 'A' && n[0] <= 'Z') return GLFW_KEY_A + (n[0] - 'A');
  if (n.size() == 1 && n[0] >= '0' && n[0] <= '9') return GLFW_KEY_0 + (n[0] - '0');
  if (n.size() >= 2 && n[0] == 'F' && n.find_first_not_of("0123456789", 1) == std::string::npos) {
    int k = std::atoi(n.c_str() + 1);
    if (k >= 1 && k <= 25) return GLFW_KEY_F1 + (k - 1);
  }
  static const struct {
    const char* name;
    int key;
  } kNamed[] = {
      {"SPACE", GLFW_KEY_SPACE},       {"ESCAPE", GLFW_KEY_ESCAPE},
      {"TAB", GLFW_KEY_TAB},           {"ENTER", GLFW_KEY_ENTER},
      {"BACKSPACE", GLFW_KEY_BACKSPACE}, {"HOME", GLFW_KEY_HOME},
      {"LEFT", GLFW_KEY_LEFT},         {"RIGHT", GLFW_KEY_RIGHT},
      {"UP", GLFW_KEY_UP},             {"DOWN", GLFW_KEY_DOWN},
      {"PAGE_UP", GLFW_KEY_PAGE_UP},   {"PAGE_DOWN", GLFW_KEY_PAGE_DOWN},
      {"LEFT_SHIFT", GLFW_KEY_LEFT_SHIFT}, {"RIGHT_SHIFT", GLFW_KEY_RIGHT_SHIFT},
      {"LEFT_CONTROL", GLFW_KEY_LEFT_CONTROL}, {"RIGHT_CONTROL", GLFW_KEY_RIGHT_CONTROL},
      {"MINUS", GLFW_KEY_MINUS},       {"EQUAL", GLFW_KEY_EQUAL},
      {"LEFT_BRACKET", GLFW_KEY_LEFT_BRACKET}, {"RIGHT_BRACKET", GLFW_KEY_RIGHT_BRACKET},
  };
  for (const auto& k : kNamed)
    if (n == k.name) return k.key;
  return -1;
}

bool parse_script(const std::string& text, const std::string& name, std::vector<ScriptCommand>* out,
                  std::string* error) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  out->clear();
  while (std::getline(in, line)) {
    ++line_no;
    if (size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::vector<std::string> w;
    for (std::string t; ls >> t;) w.push_back(t);
    if (w.empty()) continue;
    auto bad = [&](const std::string& why) {
      *error = name + ":" + std::to_string(line_no) + ": " + why;
      return false;
    };
    ScriptCommand c;
    c.line = line_no;
    uint32_t frame = 0;
    if (!parse_uint(w[0], 0, 100000000, &frame)) return bad("expected a frame number, got '" + w[0] + "'");
    c.frame = frame;
    if (w.size() < 2) return bad("missing command after the frame number");
    const std::string& cmd = w[1];
    const size_t args = w.size() - 2;
    auto need = [&](size_t k) { return args == k; };
    if (cmd == "key") {
      if (args < 1 || args > 2) return bad("usage: FRAME key NAME [DURATION]");
      c.kind = ScriptCommand::Kind::Key;
      c.key = key_from_name(w[2]);
      if (c.key < 0) return bad("unknown key '" + w[2] + "'");
      if (args == 2 && !parse_duration(w[3], &c.seconds)) return bad("bad duration '" + w[3] + "'");
    } else if (cmd == "mouse-drag-left" || cmd == "mouse-drag-right" || cmd == "mouse-move") {
      if (!need(2) || !parse_double(w[2], &c.x) || !parse_double(w[3], &c.y))
        return bad("usage: FRAME " + cmd + " X Y");
      c.kind = cmd == "mouse-move"         ? ScriptCommand::Kind::MouseMove
               : cmd == "mouse-drag-left" ? ScriptCommand::Kind::MouseDragLeft
                                          : ScriptCommand::Kind::MouseDragRight;
    } else if (cmd == "scroll" || cmd == "scroll-right") {
      if (!need(1) || !parse_double(w[2], &c.y)) return bad("usage: FRAME " + cmd + " DY");
      c.kind = cmd == "scroll" ? ScriptCommand::Kind::Scroll : ScriptCommand::Kind::ScrollRight;
    } else if (cmd == "resize") {
      if (!need(2) || !parse_uint(w[2], 1, 16384, &c.n) || !parse_uint(w[3], 1, 16384, &c.m))
        return bad("usage: FRAME resize W H");
      c.kind = ScriptCommand::Kind::Resize;
    } else if (cmd == "drop" || cmd == "screenshot" || cmd == "screenshot-window") {
      if (!need(1)) return bad("usage: FRAME " + cmd + " FILE");
      c.kind = cmd == "drop"         ? ScriptCommand::Kind::Drop
               : cmd == "screenshot" ? ScriptCommand::Kind::Screenshot
                                     : ScriptCommand::Kind::ScreenshotWindow;
      c.text = w[2];
    } else if (cmd == "wait-samples") {
      if (!need(1) || !parse_uint(w[2], 1, 1u << 30, &c.n)) return bad("usage: FRAME wait-samples N");
      c.kind = ScriptCommand::Kind::WaitSamples;
    } else if (cmd == "hdri") {
      if (!need(1)) return bad("usage: FRAME hdri FILE");
      c.kind = ScriptCommand::Kind::Hdri;
      c.text = w[2];
    } else if (cmd == "hdri-remove") {
      if (!need(0)) return bad("usage: FRAME hdri-remove");
      c.kind = ScriptCommand::Kind::HdriRemove;
    } else if (cmd == "hdri-strength") {
      if (!need(1) || !parse_double(w[2], &c.x) || c.x < 0 || c.x > 1e30)
        return bad("usage: FRAME hdri-strength S (a number >= 0)");
      c.kind = ScriptCommand::Kind::HdriStrength;
    } else if (cmd == "hdri-rotation") {
      if (!need(1) || !parse_double(w[2], &c.x) || std::fabs(c.x) > 1e6)
        return bad("usage: FRAME hdri-rotation DEG");
      c.kind = ScriptCommand::Kind::HdriRotation;
    } else if (cmd == "sun-angle") {
      if (!need(1) || !parse_double(w[2], &c.x) || c.x < 0 || c.x >= 90)
        return bad("usage: FRAME sun-angle DEG (0 <= DEG < 90)");
      c.kind = ScriptCommand::Kind::SunAngle;
    } else if (cmd == "sun-add") {
      if (!need(0)) return bad("usage: FRAME sun-add");
      c.kind = ScriptCommand::Kind::SunAdd;
    } else if (cmd == "device") {
      if (!need(1) || !parse_uint(w[2], 0, 1023, &c.n)) return bad("usage: FRAME device INDEX");
      c.kind = ScriptCommand::Kind::Device;
    } else if (cmd == "close") {
      if (!need(0)) return bad("usage: FRAME close");
      c.kind = ScriptCommand::Kind::Close;
    } else {
      return bad("unknown command '" + cmd + "'");
    }
    out->push_back(c);
  }
  // Commands run in frame order; lines of the same frame in file order.
  std::stable_sort(out->begin(), out->end(),
                   [](const ScriptCommand& a, const ScriptCommand& b) { return a.frame < b.frame; });
  return true;
}

bool parse_options(int argc, char** argv, Options* o, std::string* error) {
  clpt_renderer_settings_default(&o->render);
  clpt_image_settings_default(&o->image);
  auto fail = [&](const std::string& why) {
    *error = "view: " + why;
    return false;
  };
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i], v;
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    if (a == "-h" || a == "--help") {
      o->help = true;
    } else if (a == "--transparent") {
      o->image.transparent = 1;
      o->render.flags |= CLPT_RENDER_TRANSPARENT;
    } else if (a == "--no-energy-compensation") {
      o->render.flags &= ~CLPT_RENDER_ENERGY_COMPENSATION;
    } else if (a == "--sampler") {
      if (!value(&v) || (v != "sobol" && v != "independent")) return fail("--sampler needs sobol or independent");
      if (v == "independent") o->render.flags |= CLPT_RENDER_INDEPENDENT_SAMPLER;
      else o->render.flags &= ~CLPT_RENDER_INDEPENDENT_SAMPLER;
    } else if (a == "--hdri") {
      if (!value(&o->hdri) || o->hdri.empty()) return fail("--hdri needs a file (.hdr or .exr)");
    } else if (a == "--hdri-strength") {
      double x = 0;
      if (!value(&v) || !parse_double(v, &x) || x < 0 || x > 1e30) return fail("--hdri-strength needs a number >= 0");
      o->env.strength = static_cast<float>(x);
    } else if (a == "--hdri-rotation") {
      double x = 0;
      if (!value(&v) || !parse_double(v, &x) || std::fabs(x) > 1e6) return fail("--hdri-rotation needs degrees");
      o->env.rotation_deg = static_cast<float>(x);
    } else if (a == "--sun-angle") {
      double x = 0;
      if (!value(&v) || !parse_double(v, &x) || x < 0 || x >= 90)
        return fail("--sun-angle needs a diameter in degrees, 0 <= DEG < 90");
      o->sun_angle = static_cast<float>(x);
      o->have_sun_angle = true;
    } else if (a == "--log") {
      o->log = true;
    } else if (a == "--hide-panel") {
      o->hide_panel = true;
    } else if (a == "--size") {
      if (!value(&v) || !parse_size(v, &o->width, &o->height)) return fail("--size needs WxH (1…16384 each)");
    } else if (a == "--device") {
      if (!value(&o->device)) return fail("--device needs a value (gpu, cpu, index or name)");
    } else if (a == "--spp-limit") {
      if (!value(&v) || !parse_uint(v, 1, 1u << 30, &o->spp_limit)) return fail("--spp-limit needs an integer 1…2^30");
    } else if (a == "--max-depth") {
      if (!value(&v) || !parse_uint(v, 0, 1024, &o->render.max_depth)) return fail("--max-depth needs an integer 0…1024");
    } else if (a == "--seed") {
      if (!value(&v) || !parse_uint(v, 0, 0xffffffffu, &o->render.seed)) return fail("--seed needs an integer 0…4294967295");
    } else if (a == "--exposure") {
      double ev = 0;
      if (!value(&v) || !parse_double(v, &ev) || std::fabs(ev) > 64) return fail("--exposure needs a number");
      o->image.exposure_ev = static_cast<float>(ev);
    } else if (a == "--tonemap") {
      if (!value(&v) || clpt_tonemap_from_name(v.c_str(), &o->image.tonemap) != CLPT_OK)
        return fail("--tonemap needs clamp, reinhard, aces or agx");
    } else if (a == "--background") {
      float c[3];
      char tail = 0;
      if (!value(&v) || std::sscanf(v.c_str(), "%f,%f,%f%c", &c[0], &c[1], &c[2], &tail) != 3 ||
          !(c[0] >= 0 && c[1] >= 0 && c[2] >= 0 && c[0] < 1e30f && c[1] < 1e30f && c[2] < 1e30f))
        return fail("--background needs R,G,B (non-negative numbers)");
      std::copy(c, c + 3, o->render.background);
    } else if (a == "--cache-dir") {
      if (!value(&o->cache_dir)) return fail("--cache-dir needs a folder");
      o->have_cache_dir = true;
    } else if (a == "--frames") {
      uint32_t n = 0;
      if (!value(&v) || !parse_uint(v, 1, 100000000, &n)) return fail("--frames needs an integer ≥ 1");
      o->frames = n;
    } else if (a == "--script") {
      if (!value(&o->script_path) || o->script_path.empty()) return fail("--script needs a file");
    } else if (a == "--screenshot") {
      if (!value(&o->screenshot) || o->screenshot.empty()) return fail("--screenshot needs a .png file");
    } else if (!a.empty() && a[0] == '-') {
      return fail("unknown option '" + a + "' (see clpt view --help)");
    } else if (o->scene_path.empty()) {
      o->scene_path = a;
    } else {
      return fail("more than one scene given ('" + o->scene_path + "', '" + a + "')");
    }
  }
  if (!o->script_path.empty()) {
    std::ifstream f(o->script_path, std::ios::binary);
    if (!f) return fail("cannot open the script '" + o->script_path + "'");
    std::stringstream ss;
    ss << f.rdbuf();
    std::string why;
    if (!parse_script(ss.str(), o->script_path, &o->script, &why)) return fail(why);
    if (o->script.empty() && o->frames == 0) return fail("the script '" + o->script_path + "' has no commands");
  }
  if (o->scripted()) o->log = true;
  o->render.width = o->width;
  o->render.height = o->height;
  return true;
}

}  // namespace clpt_view
