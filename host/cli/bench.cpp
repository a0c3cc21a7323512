// host/cli/bench.cpp — `clpt bench`, see bench.h and kBenchHelp.
//
// Error measure, the one of ../shared/references/README.md, tests/bench and host/film's estimate:
//     relMSE = mean over pixels p and channels c of (x − r)² / (r² + 0.01)
// (x the image, r the reference), optionally over the pixels outside the brightest fraction of the
// reference (sub-pixel sun glints, references/README.md). A reference larger than the image by a
// whole factor k is box-downsampled k × k first: with box pixel filters 1 pixel wide (clpt, the
// peers and the references all use one) the mean over a k × k block of a W × H image is exactly
// the pixel of the W/k × H/k image of the same camera.
#include "bench.h"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "clpt/clpt.h"
#include "film/film.h"
#include "plot.h"

namespace clpt_cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr double kRelMseEpsilon = 1e-2;  // the references' relMSE (references/README.md)

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

const char* kBenchHelp =
    "usage: clpt bench [--config FILE | SCENE... --reference REF.exr] --out DIR [options]\n"
    "       clpt bench --convergence --references DIR --out DIR [--max-spp N] [--device D]\n"
    "\n"
    "Run time against error: renders each configuration progressively, with checkpoints when the\n"
    "render time passes each budget, measures relMSE against the reference and writes\n"
    "DIR/results.csv (renderer,config,spp,seconds,relmse), DIR/plot.png (log-log relMSE against\n"
    "seconds, one curve per renderer x configuration) and DIR/summary.md (time to relMSE 1e-2 and\n"
    "1e-3 per renderer, log-log interpolated between checkpoints; clpt's ratio to the best peer).\n"
    "Seconds are render time only (clpt: the render calls and the read-back of the image); scene\n"
    "load, kernel build and the first launch (PoCL compiles at the first launch) are timed apart.\n"
    "\n"
    "relMSE = mean over pixels and channels of (x - r)^2 / (r^2 + 0.01); a reference k times the\n"
    "image size is box-downsampled k x k.\n"
    "\n"
    "options:\n"
    "  --config FILE        JSON: {\"budgets\": [...], \"configs\": [{\"name\", \"scene\", \"reference\",\n"
    "                       \"width\", \"height\", \"max_depth\", \"camera\", \"hdri\", \"hdri_strength\",\n"
    "                       \"hdri_rotation\", \"mask_brightest\", \"energy_compensation\",\n"
    "                       \"independent_sampler\", \"peer_lambert\", \"budgets\"}]}; paths relative\n"
    "                       to the file (tests/bench/bench_configs.json)\n"
    "  SCENE...             scenes (\"default\" = the built-in Cornell box), each with the options below\n"
    "  --reference FILE     the reference EXR (SCENE mode)\n"
    "  --width W --height H image size (default 128 x 128)\n"
    "  --max-depth N        surface interactions per path (default 65 = Cycles' 64 bounces)\n"
    "  --hdri FILE          environment map (.hdr/.exr); --hdri-strength S, --hdri-rotation DEG\n"
    "  --mask-brightest F   leave the brightest fraction F of reference pixels out (default 0)\n"
    "  --no-energy-compensation, --independent   clpt's single-scattering BRDF / sampler\n"
    "  --budgets LIST       render-time checkpoints in seconds (default 0.5,1,2,4,8,16)\n"
    "  --peers LIST         mitsuba,cycles: render the same configurations with these (through\n"
    "                       tests/bench/peers/run_peer.py); a peer whose module cannot be imported\n"
    "                       is skipped with a message\n"
    "  --peer-script FILE   run_peer.py (default: peers/run_peer.py beside the config file, else\n"
    "                       tests/bench/peers/run_peer.py under the current directory)\n"
    "  --python EXE         the Python that runs it (default python3)\n"
    "  --peer-lambert       peers render Lambert materials (SCENE mode)\n"
    "  --device D           device index, name or gpu/cpu\n"
    "  --convergence        relMSE at 4, 8, ..., --max-spp (4096) spp for every reference in\n"
    "                       --references DIR (tests/data/references: *.meta.json), independent\n"
    "                       sampler, the reference's own noise (its .var.exr) subtracted; the log-log\n"
    "                       slope per reference (1/spp: -1) -> DIR/convergence.{csv,md,png}\n";

struct BenchConfig {
  std::string name;
  std::string scene;            // "" = the built-in Cornell box
  std::string reference;
  uint32_t width = 128, height = 128, max_depth = 65, camera = 0, seed = 0;
  std::string hdri;
  float hdri_strength = 1.0f, hdri_rotation = 0.0f;
  double mask_brightest = 0.0;  // fraction of the brightest reference pixels left out
  bool energy_compensation = true, independent = false, peer_lambert = false;
  std::vector<double> budgets;  // empty: the command's
};

struct Point {
  std::string renderer, config;
  uint64_t spp = 0;
  double seconds = 0.0, relmse = 0.0;
};

struct Setup {  // per renderer × configuration: time outside the measured seconds
  std::string renderer, config, note;
  double load_s = -1.0, build_s = -1.0, warmup_s = -1.0;
  double load_avg[2] = {-1.0, -1.0};  // the machine's 1-minute load average before and after the run
};

double load_average() {
  double l[1] = {-1.0};
  return getloadavg(l, 1) == 1 ? l[0] : -1.0;
}

int fail(const std::string& msg) {
  std::fprintf(stderr, "clpt: bench: error: %s\n", msg.c_str());
  return 1;
}

bool parse_list(const std::string& s, std::vector<double>* out) {
  out->clear();
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end || !(v > 0) || !std::isfinite(v)) return false;
    if (!out->empty() && v <= out->back()) return false;
    out->push_back(v);
  }
  return !out->empty();
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// ---- References and the error ----

struct Reference {
  clpt::Image image;             // at the bench's size
  std::vector<uint8_t> include;  // per pixel: 1 = counted
  uint32_t factor = 1;           // the box-downsampling factor applied
};

bool load_reference(const BenchConfig& c, Reference* ref, std::string* err) {
  clpt::Image full;
  try {
    full = clpt::load_exr(c.reference);
  } catch (const std::exception& e) {
    *err = e.what();
    return false;
  }
  if (full.width % c.width || full.height % c.height || full.width / c.width != full.height / c.height) {
    *err = c.reference + ": " + std::to_string(full.width) + "x" + std::to_string(full.height) +
           " is not a whole multiple of the bench size " + std::to_string(c.width) + "x" + std::to_string(c.height);
    return false;
  }
  const uint32_t k = full.width / c.width;
  ref->factor = k;
  clpt::Image& im = ref->image;
  im.width = c.width, im.height = c.height;
  im.rgba.assign(size_t(c.width) * c.height * 4, 0.0f);
  for (uint32_t y = 0; y < c.height; ++y)
    for (uint32_t x = 0; x < c.width; ++x)
      for (int ch = 0; ch < 4; ++ch) {
        double s = 0.0;
        for (uint32_t dy = 0; dy < k; ++dy)
          for (uint32_t dx = 0; dx < k; ++dx) s += full.rgba[(size_t(y * k + dy) * full.width + x * k + dx) * 4 + ch];
        im.rgba[(size_t(y) * c.width + x) * 4 + ch] = float(s / double(k * k));
      }
  const size_t n = size_t(c.width) * c.height;
  ref->include.assign(n, 1);
  if (c.mask_brightest > 0.0) {
    std::vector<float> lum(n);
    for (size_t i = 0; i < n; ++i)
      lum[i] = 0.2126f * im.rgba[4 * i] + 0.7152f * im.rgba[4 * i + 1] + 0.0722f * im.rgba[4 * i + 2];
    std::vector<float> sorted = lum;
    const size_t keep = std::min(n - 1, size_t(double(n) * (1.0 - c.mask_brightest)));
    std::nth_element(sorted.begin(), sorted.begin() + long(keep), sorted.end());
    for (size_t i = 0; i < n; ++i) ref->include[i] = lum[i] < sorted[keep];
  }
  return true;
}

double rel_mse(const float* rgba, const Reference& ref) {
  double e = 0.0;
  size_t terms = 0;
  for (size_t i = 0; i < ref.include.size(); ++i) {
    if (!ref.include[i]) continue;
    for (int ch = 0; ch < 3; ++ch) {
      const double r = ref.image.rgba[4 * i + ch], d = double(rgba[4 * i + ch]) - r;
      e += d * d / (r * r + kRelMseEpsilon);
    }
    terms += 3;
  }
  return terms ? e / double(terms) : 0.0;
}

// Seconds to reach `target`, log–log interpolated between the checkpoints around it; -1 when not
// reached; *before_first when the first checkpoint is already below it (then its time is returned).
double time_to(const std::vector<Point>& pts, double target, bool* before_first) {
  *before_first = false;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (pts[i].relmse > target) continue;
    if (i == 0) {
      *before_first = true;
      return pts[0].seconds;
    }
    const Point &a = pts[i - 1], &b = pts[i];
    if (!(a.relmse > b.relmse) || a.seconds <= 0) return b.seconds;
    const double f = std::log(a.relmse / target) / std::log(a.relmse / b.relmse);
    return std::exp(std::log(a.seconds) + f * (std::log(b.seconds) - std::log(a.seconds)));
  }
  return -1.0;
}

// ---- clpt ----

struct Api {
  clpt_context ctx = nullptr;
  uint32_t device = 0;
  ~Api() { clpt_context_release(ctx); }
};

clpt_renderer make_renderer(const Api& api, clpt_scene scene, const BenchConfig& c, uint32_t flags, std::string* err) {
  clpt_renderer_settings rs;
  clpt_renderer_settings_default(&rs);
  rs.width = c.width, rs.height = c.height, rs.max_depth = c.max_depth, rs.seed = c.seed, rs.flags = flags;
  clpt_renderer r = nullptr;
  if (clpt_renderer_create(api.ctx, scene, int32_t(api.device), &rs, &r) != CLPT_OK) {
    *err = clpt_context_last_error(api.ctx);
    return nullptr;
  }
  auto bad = [&]() {
    *err = clpt_renderer_last_error(r);
    clpt_renderer_release(r);
    return nullptr;
  };
  if (c.camera != 0) {
    clpt_camera cam;
    if (clpt_scene_get_camera(scene, c.camera, &cam) != CLPT_OK) {
      *err = "camera " + std::to_string(c.camera) + ": not in the scene";
      clpt_renderer_release(r);
      return nullptr;
    }
    if (clpt_renderer_set_camera(r, &cam) != CLPT_OK) return bad();
  }
  if (!c.hdri.empty()) {
    if (clpt_renderer_set_environment_map(r, c.hdri.c_str()) != CLPT_OK) return bad();
    clpt_environment env;
    clpt_environment_default(&env);
    env.strength = c.hdri_strength;
    env.rotation_deg = c.hdri_rotation;
    if (clpt_renderer_set_environment(r, &env) != CLPT_OK) return bad();
  }
  return r;
}

bool load_scene(const Api& api, const std::string& path, clpt_scene* s, std::string* err) {
  const clpt_status st =
      path.empty() ? clpt_scene_load_default(api.ctx, s) : clpt_scene_load_file(api.ctx, path.c_str(), s);
  if (st != CLPT_OK) *err = clpt_context_last_error(api.ctx);
  return st == CLPT_OK;
}

// Progressive render with a checkpoint as soon as the render time passes each budget. The batch
// before a checkpoint is sized from the rate so far to end near the budget.
bool run_clpt(const Api& api, const BenchConfig& c, const Reference& ref, const std::vector<double>& budgets,
              std::vector<Point>* pts, Setup* setup, std::string* err) {
  setup->renderer = "clpt", setup->config = c.name;
  auto t0 = Clock::now();
  clpt_scene scene = nullptr;
  if (!load_scene(api, c.scene, &scene, err)) return false;
  setup->load_s = since(t0);
  uint32_t flags = (c.energy_compensation ? CLPT_RENDER_ENERGY_COMPENSATION : 0u) |
                   (c.independent ? CLPT_RENDER_INDEPENDENT_SAMPLER : 0u);
  t0 = Clock::now();
  clpt_renderer r = make_renderer(api, scene, c, flags, err);
  if (!r) {
    clpt_scene_release(scene);
    return false;
  }
  setup->build_s = since(t0);
  clpt_render_stats st;
  clpt_renderer_get_stats(r, &st);
  setup->note = st.kernel_from_cache ? "kernel from cache" : "kernel compiled";
  t0 = Clock::now();
  bool ok = clpt_renderer_render(r, 1) == CLPT_OK && clpt_renderer_reset(r) == CLPT_OK;
  setup->warmup_s = since(t0);
  std::vector<float> img(size_t(c.width) * c.height * 4);
  double secs = 0.0;
  uint64_t spp = 0;
  for (size_t k = 0; ok && k < budgets.size(); ++k) {
    while (ok && secs < budgets[k]) {
      uint64_t n = 1;
      if (spp > 0 && secs > 0) n = std::max<uint64_t>(1, uint64_t(double(spp) * (budgets[k] - secs) / secs));
      n = std::min<uint64_t>(n, std::max<uint64_t>(1, spp));  // at most doubling: the rate estimate is young
      auto b0 = Clock::now();
      ok = clpt_renderer_render(r, uint32_t(n)) == CLPT_OK && clpt_renderer_read_linear(r, img.data(), img.size()) == CLPT_OK;
      secs += since(b0);
      spp += n;
    }
    if (!ok) break;
    Point p{"clpt", c.name, spp, secs, rel_mse(img.data(), ref)};
    std::printf("  clpt    %-24s %7llu spp %8.3f s  relMSE %.3e\n", c.name.c_str(), (unsigned long long)spp, secs, p.relmse);
    std::fflush(stdout);
    pts->push_back(p);
  }
  if (!ok) *err = clpt_renderer_last_error(r);
  clpt_renderer_release(r);
  clpt_scene_release(scene);
  return ok;
}

// ---- Peers (tests/bench/peers/run_peer.py) ----

struct PeerRun {
  std::string python, script;
};

bool peer_available(const PeerRun& pr, const std::string& peer, std::string* why) {
  struct stat sb;
  if (stat(pr.script.c_str(), &sb) != 0) {
    *why = pr.script + " not found (--peer-script)";
    return false;
  }
  const std::string cmd = shell_quote(pr.python) + " " + shell_quote(pr.script) + " " + peer + " --check >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    *why = "its Python module cannot be imported by " + pr.python + " (" + (peer == "cycles" ? "pip install bpy" : "pip install mitsuba") + ")";
    return false;
  }
  return true;
}

bool run_peer(const PeerRun& pr, const std::string& peer, const BenchConfig& c, const Reference& ref,
              const std::vector<double>& budgets, const std::string& work, std::vector<Point>* pts, Setup* setup,
              std::string* err) {
  setup->renderer = peer, setup->config = c.name;
  if (c.scene.empty()) {
    *err = "the built-in scene has no file for a peer to read";
    return false;
  }
  std::string list;
  for (double b : budgets) list += (list.empty() ? "" : ",") + fmt("%g", b);
  std::string cmd = shell_quote(pr.python) + " " + shell_quote(pr.script) + " " + peer + " " + shell_quote(c.scene) +
                    " --out-dir " + shell_quote(work) + " --budgets " + list + " --width " + std::to_string(c.width) +
                    " --height " + std::to_string(c.height) + " --max-depth " + std::to_string(c.max_depth) +
                    " --seed " + std::to_string(c.seed);
  if (!c.hdri.empty())
    cmd += " --hdri " + shell_quote(c.hdri) + " --hdri-strength " + fmt("%g", c.hdri_strength) +
           " --hdri-rotation " + fmt("%g", c.hdri_rotation);
  if (c.peer_lambert) cmd += " --lambert";
  const std::string log = work + "/" + peer + ".log";
  cmd += " 2>" + shell_quote(log);
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) {
    *err = "cannot start " + pr.python;
    return false;
  }
  char line[4096];
  size_t images = 0;
  while (std::fgets(line, sizeof line, f)) {
    std::string s(line);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    std::istringstream is(s);
    std::string key;
    is >> key;
    if (key == "load_seconds") is >> setup->load_s;
    else if (key == "warmup_seconds") is >> setup->warmup_s;
    else if (key == "variant") is >> setup->note;
    else if (key == "image") {
      Point p{peer, c.name, 0, 0.0, 0.0};
      std::string path;
      is >> p.spp >> p.seconds >> path;
      try {
        clpt::Image im = clpt::load_exr(path);
        if (im.width != c.width || im.height != c.height) throw std::runtime_error(path + ": wrong size");
        p.relmse = rel_mse(im.rgba.data(), ref);
      } catch (const std::exception& e) {
        *err = e.what();
        pclose(f);
        return false;
      }
      std::printf("  %-7s %-24s %7llu spp %8.3f s  relMSE %.3e\n", peer.c_str(), c.name.c_str(),
                  (unsigned long long)p.spp, p.seconds, p.relmse);
      std::fflush(stdout);
      pts->push_back(p);
      ++images;
    }
  }
  const int rc = pclose(f);
  if (rc != 0 || images != budgets.size()) {
    *err = peer + " exited with status " + std::to_string(rc) + " after " + std::to_string(images) + " of " +
           std::to_string(budgets.size()) + " images; its log: " + log;
    return false;
  }
  if (peer == "cycles") setup->note = c.peer_lambert ? "Diffuse BSDF (Lambert)" : "Principled BSDF (glTF importer)";
  else setup->note += c.peer_lambert ? ", Lambert" : ", glTF BRDF in Python";
  return true;
}

// ---- Configurations ----

bool parse_config_file(const std::string& path, std::vector<BenchConfig>* out, std::vector<double>* budgets,
                       std::string* err) {
  std::ifstream in(path);
  if (!in) {
    *err = path + ": cannot read";
    return false;
  }
  const fs::path dir = fs::absolute(path).parent_path();
  auto resolve = [&](const std::string& p) {
    return p.empty() || p == "default" ? std::string() : (dir / p).lexically_normal().string();
  };
  try {
    json j = json::parse(in);
    if (j.contains("budgets")) *budgets = j["budgets"].get<std::vector<double>>();
    for (const json& e : j.at("configs")) {
      BenchConfig c;
      c.name = e.at("name").get<std::string>();
      c.scene = resolve(e.value("scene", std::string()));
      c.reference = resolve(e.at("reference").get<std::string>());
      c.hdri = resolve(e.value("hdri", std::string()));
      c.width = e.value("width", c.width), c.height = e.value("height", c.height);
      c.max_depth = e.value("max_depth", c.max_depth), c.camera = e.value("camera", c.camera);
      c.seed = e.value("seed", c.seed);
      c.hdri_strength = e.value("hdri_strength", c.hdri_strength);
      c.hdri_rotation = e.value("hdri_rotation", c.hdri_rotation);
      c.mask_brightest = e.value("mask_brightest", c.mask_brightest);
      c.energy_compensation = e.value("energy_compensation", c.energy_compensation);
      c.independent = e.value("independent_sampler", c.independent);
      c.peer_lambert = e.value("peer_lambert", c.peer_lambert);
      if (e.contains("budgets")) c.budgets = e["budgets"].get<std::vector<double>>();
      out->push_back(c);
    }
  } catch (const std::exception& e) {
    *err = path + ": " + e.what();
    return false;
  }
  return true;
}

std::string config_name_of(const std::string& scene) {
  if (scene.empty()) return "default";
  return fs::path(scene).stem().string();
}

// ---- Output ----

bool write_outputs(const std::string& out, const std::vector<BenchConfig>& configs, const std::vector<Point>& pts,
                   const std::vector<Setup>& setups, const std::vector<std::string>& renderers,
                   const std::string& command, const std::string& device, std::string* err) {
  {
    std::ofstream csv(out + "/results.csv");
    csv << "renderer,config,spp,seconds,relmse\n";
    for (const Point& p : pts)
      csv << p.renderer << "," << p.config << "," << p.spp << "," << fmt("%.6f", p.seconds) << ","
          << fmt("%.6e", p.relmse) << "\n";
    if (!csv) {
      *err = out + "/results.csv: cannot write";
      return false;
    }
  }
  // ---- The plot ----
  PlotSpec spec;
  spec.title = "relMSE against render seconds";
  spec.x_label = "render time (s)";
  spec.y_label = "relMSE";
  spec.h_lines = {1e-2, 1e-3};
  for (size_t ci = 0; ci < configs.size(); ++ci)
    for (size_t ri = 0; ri < renderers.size(); ++ri) {
      PlotCurve curve;
      curve.label = renderers[ri] + " " + configs[ci].name;
      curve.colour = plot_palette(ci);
      curve.marker = int(ri);
      curve.dashed = ri > 0;
      for (const Point& p : pts)
        if (p.renderer == renderers[ri] && p.config == configs[ci].name) curve.x.push_back(p.seconds), curve.y.push_back(p.relmse);
      if (!curve.x.empty()) spec.curves.push_back(curve);
    }
  std::string perr;
  if (!write_loglog_png(out + "/plot.png", spec, &perr)) {
    *err = perr;
    return false;
  }
  // ---- The summary ----
  std::ofstream md(out + "/summary.md");
  md << "# clpt bench\n\ncommand: `" << command << "`\n\nclpt device: " << device << "\n\n";
  md << "Seconds are render time only: clpt's render calls and the read-back of the image; the peers' as "
        "tests/bench/peers/run_peer.py states (Mitsuba: render calls and read-back, progressive; Cycles: "
        "one render per budget, its wall time). Scene load, kernel build / JIT and the first launch are "
        "not in them (table below). Time to a target: log-log interpolation between the checkpoints "
        "around it; \"<= t\": already below at the first checkpoint. relMSE = mean over pixels and "
        "channels of (x - r)^2 / (r^2 + 0.01).\n\n";
  md << "| config | renderer | time to relMSE 1e-2 | time to 1e-3 | last checkpoint (spp, s, relMSE) | clpt / best peer, 1e-2 | 1e-3 |\n"
        "|---|---|---:|---:|---|---:|---:|\n";
  for (const BenchConfig& c : configs) {
    std::map<std::string, double> t2, t3;
    std::map<std::string, bool> first2, first3;  // already below at the first checkpoint: a bound
    std::map<std::string, std::string> s2, s3, last;
    for (const std::string& rn : renderers) {
      std::vector<Point> v;
      for (const Point& p : pts)
        if (p.renderer == rn && p.config == c.name) v.push_back(p);
      if (v.empty()) continue;
      bool b2 = false, b3 = false;
      t2[rn] = time_to(v, 1e-2, &b2);
      t3[rn] = time_to(v, 1e-3, &b3);
      first2[rn] = b2, first3[rn] = b3;
      auto show = [&](double t, bool before) {
        return t < 0 ? std::string("not reached") : (before ? "<= " : "") + fmt("%.3g s", t);
      };
      s2[rn] = show(t2[rn], b2);
      s3[rn] = show(t3[rn], b3);
      last[rn] = std::to_string(v.back().spp) + ", " + fmt("%.3g", v.back().seconds) + ", " + fmt("%.2e", v.back().relmse);
    }
    // A time measured at the first checkpoint is only an upper bound: the ratio is then a bound too
    // (or unknown when both are bounds).
    auto ratio = [&](std::map<std::string, double>& t, std::map<std::string, bool>& bound) -> std::string {
      if (!t.count("clpt")) return "-";
      double best = -1.0;
      std::string who;
      for (auto& [rn, v] : t)
        if (rn != "clpt" && v > 0 && (best < 0 || v < best)) best = v, who = rn;
      if (best < 0) return t.size() > 1 ? "no peer reached" : "-";
      if (t["clpt"] < 0) return "clpt not reached (" + who + fmt(" %.3g s)", best);
      const bool bc = bound["clpt"], bp = bound[who];
      if (bc && bp) return "- (both below at the first checkpoint: start the budgets lower)";
      return (bc ? "<= " : bp ? ">= " : "") + fmt("%.2f", t["clpt"] / best) + " (vs " + who + ")";
    };
    bool first = true;
    for (const std::string& rn : renderers) {
      if (!s2.count(rn)) continue;
      md << "| " << c.name << " | " << rn << " | " << s2[rn] << " | " << s3[rn] << " | " << last[rn] << " | "
         << (first ? ratio(t2, first2) : "") << " | " << (first ? ratio(t3, first3) : "") << " |\n";
      first = false;
    }
  }
  md << "\nRatio = clpt's time / the fastest peer's time to the same relMSE (below 1: clpt is faster).\n\n";
  md << "| config | renderer | scene load s | kernel build / JIT s | first launch (warm-up) s | load average before, after | note |\n"
        "|---|---|---:|---:|---:|---|---|\n";
  for (const Setup& s : setups)
    md << "| " << s.config << " | " << s.renderer << " | " << (s.load_s >= 0 ? fmt("%.2f", s.load_s) : "-") << " | "
       << (s.build_s >= 0 ? fmt("%.2f", s.build_s) : "-") << " | " << (s.warmup_s >= 0 ? fmt("%.2f", s.warmup_s) : "-")
       << " | " << fmt("%.2f", s.load_avg[0]) << ", " << fmt("%.2f", s.load_avg[1]) << " | " << s.note << " |\n";
  md << "\n| config | scene | reference | size | max depth | HDRI | masked | clpt flags |\n|---|---|---|---|---:|---|---|---|\n";
  for (const BenchConfig& c : configs)
    md << "| " << c.name << " | " << (c.scene.empty() ? "built-in Cornell box" : fs::path(c.scene).filename().string())
       << " | " << fs::path(c.reference).filename().string() << " | " << c.width << "x" << c.height << " | "
       << c.max_depth << " | " << (c.hdri.empty() ? "-" : fs::path(c.hdri).filename().string() + fmt(" x%g", c.hdri_strength))
       << " | " << (c.mask_brightest > 0 ? fmt("brightest %g %%", 100.0 * c.mask_brightest) : "-") << " | "
       << (c.energy_compensation ? "energy compensation" : "single scattering")
       << (c.independent ? ", independent sampler" : ", Sobol") << (c.peer_lambert ? "; peers Lambert" : "") << " |\n";
  if (!md) {
    *err = out + "/summary.md: cannot write";
    return false;
  }
  return true;
}

// ---- Convergence (#6 item 4): every committed reference, 4 … max spp ----

int run_convergence(const Api& api, const std::string& refs_dir, const std::string& out, uint32_t max_spp) {
  std::vector<fs::path> metas;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(refs_dir, ec))
    if (e.path().string().size() > 10 && e.path().string().substr(e.path().string().size() - 10) == ".meta.json")
      metas.push_back(e.path());
  if (ec || metas.empty()) return fail(refs_dir + ": no *.meta.json references");
  std::sort(metas.begin(), metas.end());
  std::ofstream csv(out + "/convergence.csv");
  csv << "reference,spp,seconds_per_render,relmse,relmse_minus_reference_noise\n";
  std::ostringstream md;
  md << "| reference | size | max depth | relMSE at 4 spp | at " << max_spp << " spp | reference noise | slope (log-log, "
     << "4 to " << max_spp << " spp) | -1 +- 0.1 |\n|---|---|---:|---:|---:|---:|---:|---|\n";
  PlotSpec spec;
  spec.title = "relMSE (reference noise subtracted) against spp";
  spec.x_label = "samples per pixel";
  spec.y_label = "relMSE";
  int bad = 0;
  for (size_t mi = 0; mi < metas.size(); ++mi) {
    const fs::path& mp = metas[mi];
    std::string name = mp.filename().string();
    name = name.substr(0, name.size() - 10);
    BenchConfig c;
    c.name = name;
    clpt::Image var;
    Reference ref;
    try {
      std::ifstream in(mp);
      json m = json::parse(in);
      c.scene = (mp.parent_path() / m.at("scene").get<std::string>()).lexically_normal().string();
      c.width = m.at("width"), c.height = m.at("height"), c.max_depth = m.at("clpt_max_depth");
      if (!m.at("hdri").is_null())
        c.hdri = (fs::path(c.scene).parent_path() / m.at("hdri").get<std::string>()).string();
      c.hdri_strength = m.value("hdri_strength", 1.0f), c.hdri_rotation = m.value("hdri_rotation_deg", 0.0f);
      c.energy_compensation = m.value("energy_compensation", false);
      c.independent = true;
      c.reference = (mp.parent_path() / (name + ".exr")).string();
      std::string err;
      if (!load_reference(c, &ref, &err)) return fail(err);
      var = clpt::load_exr((mp.parent_path() / (name + ".var.exr")).string());
      const bool transparent = m.at("transparent").get<bool>();
      float bg[3];
      for (int k = 0; k < 3; ++k) bg[k] = m.at("background").at(k);
      // ---- Render ----
      clpt_scene scene = nullptr;
      if (!load_scene(api, c.scene, &scene, &err)) return fail(err);
      uint32_t flags = CLPT_RENDER_INDEPENDENT_SAMPLER | (c.energy_compensation ? CLPT_RENDER_ENERGY_COMPENSATION : 0u) |
                       (transparent ? CLPT_RENDER_TRANSPARENT : 0u);
      double ref_noise = 0.0;
      size_t n = 0;
      for (size_t i = 0; i < var.rgba.size(); ++i) {
        if (i % 4 == 3) continue;
        const double rv = ref.image.rgba[i];
        ref_noise += var.rgba[i] / (rv * rv + kRelMseEpsilon);
        ++n;
      }
      ref_noise /= double(n);
      std::vector<float> img(size_t(c.width) * c.height * 4);
      std::vector<double> xs, ys;
      PlotCurve curve;
      curve.label = name;
      curve.colour = plot_palette(mi);
      curve.marker = int(mi % 4);
      double e4 = 0.0, elast = 0.0;
      // Each point is the mean relMSE of independent renders (own seeds): one render's relMSE scatters
      // and, for heavy-tailed integrands (sun glints), is biased low at few spp; averaging
      // max(1, min(64, 1024 / spp)) renders gives E[relMSE] ~ 1/spp where the variance is finite.
      for (uint32_t spp = 4; spp <= max_spp; spp *= 2) {
        const uint32_t reps = std::max(1u, std::min(64u, 1024u / spp));
        double e_sum = 0.0, secs = 0.0;
        for (uint32_t k = 0; k < reps; ++k) {
          BenchConfig ck = c;
          ck.seed = 7919u * spp + k;
          clpt_renderer r = make_renderer(api, scene, ck, flags, &err);
          if (!r) return fail(name + ": " + err);
          if ((bg[0] > 0 || bg[1] > 0 || bg[2] > 0) && clpt_renderer_set_background(r, bg) != CLPT_OK)
            return fail(clpt_renderer_last_error(r));
          auto t0 = Clock::now();
          if (clpt_renderer_render(r, spp) != CLPT_OK || clpt_renderer_read_linear(r, img.data(), img.size()) != CLPT_OK)
            return fail(name + ": " + clpt_renderer_last_error(r));
          secs += since(t0);
          clpt_renderer_release(r);
          e_sum += rel_mse(img.data(), ref);
        }
        const double e = e_sum / reps, ec2 = e - ref_noise;
        secs /= reps;
        csv << name << "," << spp << "," << fmt("%.4f", secs) << "," << fmt("%.6e", e) << "," << fmt("%.6e", ec2) << "\n";
        std::printf("  %-18s %5u spp (mean of %2u renders) %8.2f s  relMSE %.3e  minus reference noise %.3e\n",
                    name.c_str(), spp, reps, secs, e, ec2);
        std::fflush(stdout);
        if (spp == 4) e4 = ec2;
        elast = ec2;
        if (ec2 > 0) {
          xs.push_back(std::log(double(spp))), ys.push_back(std::log(ec2));
          curve.x.push_back(spp), curve.y.push_back(ec2);
        }
      }
      clpt_scene_release(scene);
      double slope = NAN;
      if (xs.size() >= 2) {
        double mx = 0, my = 0;
        for (size_t i = 0; i < xs.size(); ++i) mx += xs[i], my += ys[i];
        mx /= double(xs.size()), my /= double(xs.size());
        double sxy = 0, sxx = 0;
        for (size_t i = 0; i < xs.size(); ++i) sxy += (xs[i] - mx) * (ys[i] - my), sxx += (xs[i] - mx) * (xs[i] - mx);
        slope = sxy / sxx;
      }
      const bool ok = std::fabs(slope + 1.0) <= 0.1;
      bad += !ok;
      md << "| " << name << " | " << c.width << "x" << c.height << " | " << c.max_depth << " | " << fmt("%.3e", e4)
         << " | " << fmt("%.3e", elast) << " | " << fmt("%.2e", ref_noise) << " | " << fmt("%.3f", slope) << " | "
         << (ok ? "yes" : "**no**") << " |\n";
      spec.curves.push_back(curve);
    } catch (const std::exception& e) {
      return fail(mp.string() + ": " + e.what());
    }
  }
  std::ofstream mdf(out + "/convergence.md");
  mdf << "Convergence: clpt (independent sampler, the reference's settings from its meta.json) against each "
         "reference; each point the mean relMSE of max(1, min(64, 1024 / spp)) independent renders (own "
         "seeds); relMSE minus the reference's own noise "
         "(mean over pixels and channels of its variance of the mean / (r^2 + 0.01)); slope = least-squares "
         "fit of log relMSE on log spp over the points with a positive difference.\n\n"
      << md.str();
  std::string perr;
  if (!write_loglog_png(out + "/convergence.png", spec, &perr)) return fail(perr);
  std::printf("\n%s\nwrote %s/convergence.{csv,md,png}\n", md.str().c_str(), out.c_str());
  return bad ? 3 : 0;
}

}  // namespace

int cmd_bench(int argc, char** argv) {
  std::string config_file, out, reference, hdri, device, peer_script, python = "python3", refs_dir;
  std::vector<std::string> scenes, peers;
  std::vector<double> budgets = {0.5, 1, 2, 4, 8, 16};
  bool budgets_given = false, convergence = false;
  BenchConfig base;
  uint32_t max_spp = 4096;
  std::string command = "clpt bench";
  for (int i = 0; i < argc; ++i) command += std::string(" ") + argv[i];
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](std::string* v) {
      if (i + 1 >= argc) return false;
      *v = argv[++i];
      return true;
    };
    auto next_uint = [&](uint32_t* v) {
      std::string s;
      if (!next(&s)) return false;
      char* end = nullptr;
      const unsigned long x = std::strtoul(s.c_str(), &end, 10);
      if (s.empty() || *end || x == 0 || x > 65536) return false;
      *v = uint32_t(x);
      return true;
    };
    auto next_float = [&](float* v) {
      std::string s;
      if (!next(&s)) return false;
      char* end = nullptr;
      *v = std::strtof(s.c_str(), &end);
      return !s.empty() && !*end && std::isfinite(*v);
    };
    std::string s;
    if (a == "-h" || a == "--help") {
      std::fputs(kBenchHelp, stdout);
      return 0;
    } else if (a == "--config") {
      if (!next(&config_file)) return fail("--config needs a file");
    } else if (a == "--out" || a == "-o") {
      if (!next(&out)) return fail("--out needs a directory");
    } else if (a == "--reference") {
      if (!next(&reference)) return fail("--reference needs a file");
    } else if (a == "--budgets") {
      if (!next(&s) || !parse_list(s, &budgets)) return fail("--budgets needs increasing positive seconds, e.g. 0.5,1,2");
      budgets_given = true;
    } else if (a == "--peers") {
      if (!next(&s)) return fail("--peers needs a list (mitsuba,cycles)");
      std::stringstream ss(s);
      std::string p;
      while (std::getline(ss, p, ','))
        if (p == "mitsuba" || p == "cycles") peers.push_back(p);
        else if (!p.empty()) return fail("unknown peer '" + p + "' (mitsuba, cycles)");
    } else if (a == "--peer-script") {
      if (!next(&peer_script)) return fail("--peer-script needs a file");
    } else if (a == "--python") {
      if (!next(&python)) return fail("--python needs an executable");
    } else if (a == "--device") {
      if (!next(&device)) return fail("--device needs a value");
    } else if (a == "--width") {
      if (!next_uint(&base.width)) return fail("--width needs a positive integer");
    } else if (a == "--height") {
      if (!next_uint(&base.height)) return fail("--height needs a positive integer");
    } else if (a == "--max-depth") {
      if (!next_uint(&base.max_depth)) return fail("--max-depth needs a positive integer");
    } else if (a == "--camera") {
      if (!next(&s)) return fail("--camera needs an index");
      base.camera = uint32_t(std::strtoul(s.c_str(), nullptr, 10));
    } else if (a == "--hdri") {
      if (!next(&base.hdri)) return fail("--hdri needs a file");
    } else if (a == "--hdri-strength") {
      if (!next_float(&base.hdri_strength)) return fail("--hdri-strength needs a number");
    } else if (a == "--hdri-rotation") {
      if (!next_float(&base.hdri_rotation)) return fail("--hdri-rotation needs a number");
    } else if (a == "--mask-brightest") {
      float f = 0;
      if (!next_float(&f) || f < 0 || f >= 1) return fail("--mask-brightest needs a fraction in [0, 1)");
      base.mask_brightest = f;
    } else if (a == "--no-energy-compensation") {
      base.energy_compensation = false;
    } else if (a == "--independent") {
      base.independent = true;
    } else if (a == "--peer-lambert") {
      base.peer_lambert = true;
    } else if (a == "--convergence") {
      convergence = true;
    } else if (a == "--references") {
      if (!next(&refs_dir)) return fail("--references needs a directory");
    } else if (a == "--max-spp") {
      if (!next_uint(&max_spp) || max_spp < 8) return fail("--max-spp needs an integer >= 8");
    } else if (!a.empty() && a[0] == '-') {
      return fail("unknown option '" + a + "' (see clpt bench --help)");
    } else {
      scenes.push_back(a);
    }
  }
  if (out.empty()) return fail("--out DIR is needed (see clpt bench --help)");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return fail(out + ": " + ec.message());

  Api api;
  if (clpt_context_create(nullptr, &api.ctx) != CLPT_OK) return fail("cannot create a context");
  if (clpt_device_select(api.ctx, device.c_str(), &api.device) != CLPT_OK) return fail(clpt_context_last_error(api.ctx));
  clpt_device_info di;
  clpt_device_get_info(api.ctx, api.device, &di);
  const std::string device_desc = std::string(di.name) + " (" + di.platform + ", " + std::to_string(di.compute_units) + " compute units)";
  std::printf("clpt bench on device %u: %s\n", api.device, device_desc.c_str());

  if (convergence) {
    if (refs_dir.empty()) return fail("--convergence needs --references DIR (tests/data/references)");
    return run_convergence(api, refs_dir, out, max_spp);
  }

  // ---- The configurations ----
  std::vector<BenchConfig> configs;
  std::string err;
  if (!config_file.empty()) {
    if (!scenes.empty()) return fail("give --config or scenes, not both");
    std::vector<double> file_budgets;
    if (!parse_config_file(config_file, &configs, &file_budgets, &err)) return fail(err);
    if (!budgets_given && !file_budgets.empty()) budgets = file_budgets;
    if (peer_script.empty()) peer_script = (fs::absolute(config_file).parent_path() / "peers" / "run_peer.py").string();
  } else {
    if (scenes.empty()) return fail("no configuration: give --config FILE or SCENE... --reference REF.exr");
    if (reference.empty()) return fail("--reference REF.exr is needed with scenes");
    for (const std::string& s : scenes) {
      BenchConfig c = base;
      c.scene = s == "default" ? std::string() : s;
      c.reference = reference;
      c.name = config_name_of(c.scene);
      configs.push_back(c);
    }
  }
  if (peer_script.empty()) peer_script = "tests/bench/peers/run_peer.py";
  if (configs.empty()) return fail("no configuration");

  // ---- Peers present? ----
  PeerRun pr{python, peer_script};
  std::vector<std::string> renderers = {"clpt"};
  for (const std::string& p : peers) {
    std::string why;
    if (peer_available(pr, p, &why)) renderers.push_back(p);
    else std::printf("peer %s skipped: %s\n", p.c_str(), why.c_str());
  }

  std::vector<Point> pts;
  std::vector<Setup> setups;
  for (const BenchConfig& c : configs) {
    Reference ref;
    if (!load_reference(c, &ref, &err)) return fail(c.name + ": " + err);
    const std::vector<double>& b = budgets_given || c.budgets.empty() ? budgets : c.budgets;
    std::printf("%s: %ux%u, max depth %u, reference %s%s\n", c.name.c_str(), c.width, c.height, c.max_depth,
                c.reference.c_str(), ref.factor > 1 ? (" (box-downsampled " + std::to_string(ref.factor) + "x)").c_str() : "");
    for (const std::string& rn : renderers) {
      Setup setup;
      std::vector<Point> v;
      bool ok;
      const double load_before = load_average();
      if (rn == "clpt") {
        ok = run_clpt(api, c, ref, b, &v, &setup, &err);
      } else {
        const std::string work = out + "/" + rn + "-" + c.name;
        fs::create_directories(work, ec);
        ok = run_peer(pr, rn, c, ref, b, work, &v, &setup, &err);
      }
      if (!ok) {
        if (rn == "clpt") return fail(c.name + ": " + err);
        std::printf("peer %s on %s failed (left out): %s\n", rn.c_str(), c.name.c_str(), err.c_str());
      }
      setup.load_avg[0] = load_before;
      setup.load_avg[1] = load_average();
      pts.insert(pts.end(), v.begin(), v.end());
      setups.push_back(setup);
    }
  }
  if (!write_outputs(out, configs, pts, setups, renderers, command, device_desc, &err)) return fail(err);
  std::ifstream md(out + "/summary.md");
  std::printf("\n%s\nwrote %s/results.csv, plot.png, summary.md\n", std::string(std::istreambuf_iterator<char>(md), {}).c_str(),
              out.c_str());
  return 0;
}

}  // namespace clpt_cli
