// cli.bench_smoke: `clpt bench` end to end, small — the committed 64² Cornell box (tests/data/
// cornell_box.glb) against its Mitsuba reference (tests/data/references/cornell_box.exr: max depth
// 16, clpt's single-scattering BRDF), three time budgets, and a peer whose Python is missing.
// Checks: exit 0; the missing peer is reported as skipped (not a failure); results.csv has a clpt
// row per budget with spp and seconds rising and relMSE falling; plot.png decodes; summary.md has
// the table.
//
//   clpt_bench_smoke CLPT_BINARY TESTS_DATA_DIR OUT_DIR DEVICE
#include <stb_image.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

int failures = 0;

void check(bool ok, const std::string& what) {
  std::printf("%s: %s\n", ok ? "ok" : "FAILED", what.c_str());
  failures += !ok;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: clpt_bench_smoke CLPT_BINARY TESTS_DATA_DIR OUT_DIR DEVICE\n");
    return 2;
  }
  const std::string clpt = argv[1], data = argv[2], out = argv[3], device = argv[4];
  std::remove((out + "/results.csv").c_str());
  std::remove((out + "/plot.png").c_str());
  std::remove((out + "/summary.md").c_str());
  const std::string cmd = "'" + clpt + "' bench '" + data + "/cornell_box.glb' --reference '" + data +
                          "/references/cornell_box.exr' --width 64 --height 64 --max-depth 16 "
                          "--no-energy-compensation --budgets 0.15,0.6,2.4 --peers mitsuba "
                          "--python /nonexistent/python3 --device '" + device + "' --out '" + out + "' 2>&1";
  std::printf("%s\n", cmd.c_str());
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return 1;
  std::string log;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) log += buf;
  const int rc = pclose(p);
  std::printf("%s\n", log.c_str());
  check(rc == 0, "clpt bench exits 0");
  check(log.find("peer mitsuba skipped") != std::string::npos, "the missing peer is skipped with a message");

  // ---- results.csv ----
  std::istringstream csv(read_text(out + "/results.csv"));
  std::string line;
  std::getline(csv, line);
  check(line == "renderer,config,spp,seconds,relmse", "results.csv header");
  std::vector<double> spp, secs, err;
  while (std::getline(csv, line)) {
    std::istringstream ls(line);
    std::string f[5];
    for (std::string& x : f) std::getline(ls, x, ',');
    check(f[0] == "clpt", "row of clpt: " + line);
    spp.push_back(std::atof(f[2].c_str()));
    secs.push_back(std::atof(f[3].c_str()));
    err.push_back(std::atof(f[4].c_str()));
  }
  check(spp.size() == 3, "one row per budget (3)");
  for (size_t i = 1; i < spp.size(); ++i) {
    check(spp[i] > spp[i - 1] && secs[i] > secs[i - 1], "spp and seconds rise, row " + std::to_string(i));
    check(err[i] < err[i - 1], "relMSE falls with the budget, row " + std::to_string(i));
  }
  if (!err.empty()) check(err.back() > 0 && err.back() < 0.5 * err.front(), "relMSE at 16x the time is below half");
  if (!secs.empty()) check(secs.back() >= 2.4 && secs.back() < 10.0, "the last checkpoint is just past its budget");

  // ---- plot.png and summary.md ----
  int w = 0, h = 0, n = 0;
  unsigned char* img = stbi_load((out + "/plot.png").c_str(), &w, &h, &n, 3);
  check(img != nullptr && w > 100 && h > 100, "plot.png decodes (" + std::to_string(w) + "x" + std::to_string(h) + ")");
  if (img) {
    size_t coloured = 0;  // curve pixels: neither grey nor white
    for (int i = 0; i < w * h; ++i) coloured += !(img[3 * i] == img[3 * i + 1] && img[3 * i + 1] == img[3 * i + 2]);
    check(coloured > 100, "plot.png has a coloured curve");
    stbi_image_free(img);
  }
  const std::string md = read_text(out + "/summary.md");
  check(md.find("time to relMSE 1e-2") != std::string::npos && md.find("| cornell_box | clpt |") != std::string::npos,
        "summary.md has the table");
  return failures ? 1 : 0;
}
