// The malformed-input corpus (tests/data/bad/, written by make_bad.py there): every file fails to
// load with a clpt::Error that names the file and the field or problem listed in expected.json, and
// nothing crashes (the asan preset runs the same test under AddressSanitizer/UBSan). The valid base
// the mutations start from loads, so each failure is the mutation's.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/error.h"
#include "scene/pack.h"
#include "scene/scene.h"

namespace {

const std::filesystem::path kBad = std::filesystem::path(CLPT_SOURCE_DIR) / "tests" / "data" / "bad";

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(BadInputs, ValidBaseLoads) {
  for (const char* name : {"valid.gltf.txt", "valid.glb.bin"}) {
    const std::string data = read_text(kBad / name);
    ASSERT_FALSE(data.empty()) << name;
    const clpt::Scene s = clpt::load_gltf_memory(data.data(), data.size(), kBad.string(), name);
    EXPECT_EQ(s.triangles.size(), 2u) << name;
    EXPECT_TRUE(s.has_camera) << name;
    EXPECT_TRUE(s.has_sun) << name;
    EXPECT_EQ(s.images.size(), 1u);
    const clpt::PackedScene p = clpt::pack_scene(s);
    EXPECT_EQ(p.triangles.size(), 2u);
  }
}

TEST(BadInputs, EveryFileFailsWithAClearError) {
  const nlohmann::json expected = nlohmann::json::parse(read_text(kBad / "expected.json"));
  ASSERT_GE(expected.size(), 30u) << "the corpus must hold at least 30 malformed files";
  size_t checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kBad)) {
    const std::string name = entry.path().filename().string();
    const std::string ext = entry.path().extension().string();
    if (ext != ".gltf" && ext != ".glb") continue;
    ASSERT_TRUE(expected.contains(name)) << name << " is not listed in expected.json";
    const std::string want = expected[name].get<std::string>();
    SCOPED_TRACE(name);
    try {
      const clpt::Scene s = clpt::load_gltf_file(entry.path().string());
      clpt::pack_scene(s);
      ADD_FAILURE() << name << " loaded without an error";
    } catch (const clpt::Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(name), std::string::npos) << "message does not name the file: " << msg;
      EXPECT_NE(msg.find(want), std::string::npos) << "message lacks '" << want << "': " << msg;
      EXPECT_NE(e.status(), CLPT_OK);
      EXPECT_EQ(msg.find('\n'), std::string::npos) << "messages are one line: " << msg;
    }
    ++checked;
  }
  EXPECT_EQ(checked, expected.size()) << "expected.json lists files that are missing";
}

// ---- URIs that leave the scene's folder ----

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("clpt_uri_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            std::to_string(reinterpret_cast<uintptr_t>(this)));
    std::filesystem::create_directories(path / "scene");
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

// The corpus base with its buffer moved into a file `uri` (relative to `dir`/scene).
void write_scene_with_buffer_uri(const std::filesystem::path& dir, const std::string& uri,
                                 const std::filesystem::path& buffer_file) {
  nlohmann::json doc = nlohmann::json::parse(read_text(kBad / "valid.gltf.txt"));
  const std::string data_uri = doc["buffers"][0]["uri"].get<std::string>();
  const std::string b64 = data_uri.substr(data_uri.find(',') + 1);
  // Decode base64 (the test's own small decoder; the loader uses tinygltf's).
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::string bin;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : b64) {
    const int v = val(c);
    if (v < 0) continue;
    acc = ((acc << 6) | uint32_t(v)) & 0xffffffu;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      bin += char((acc >> bits) & 0xff);
    }
  }
  std::ofstream(buffer_file, std::ios::binary) << bin;
  doc["buffers"][0]["uri"] = uri;
  std::ofstream(dir / "scene" / "scene.gltf") << doc.dump();
}

TEST(BadInputs, UriOutsideTheFolderNeedsPermission) {
  TempDir t;
  write_scene_with_buffer_uri(t.path, "../outside.bin", t.path / "outside.bin");
  const std::string file = (t.path / "scene" / "scene.gltf").string();
  try {
    clpt::load_gltf_file(file);
    ADD_FAILURE() << "a buffer outside the scene's folder was read";
  } catch (const clpt::Error& e) {
    EXPECT_EQ(e.status(), CLPT_ERROR_IO);
    EXPECT_NE(std::string(e.what()).find("buffers[0].uri '../outside.bin'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside the scene's folder"), std::string::npos) << e.what();
  }
  clpt::LoadOptions allow;
  allow.allow_outside_uris = true;
  const clpt::Scene s = clpt::load_gltf_file(file, allow);
  EXPECT_EQ(s.triangles.size(), 2u);
}

TEST(BadInputs, UriInsideTheFolderLoads) {
  TempDir t;
  std::filesystem::create_directories(t.path / "scene" / "data");
  write_scene_with_buffer_uri(t.path, "data/../data/quad%20buffer.bin", t.path / "scene" / "data" / "quad buffer.bin");
  const clpt::Scene s = clpt::load_gltf_file((t.path / "scene" / "scene.gltf").string());
  EXPECT_EQ(s.triangles.size(), 2u);
}

TEST(BadInputs, NonRegularFilesAreNeverRead) {
  TempDir t;
  write_scene_with_buffer_uri(t.path, "fifo.bin", t.path / "unused.bin");
  // A directory where the buffer should be: refused without trying to read it.
  std::filesystem::create_directories(t.path / "scene" / "fifo.bin");
  try {
    clpt::load_gltf_file((t.path / "scene" / "scene.gltf").string());
    ADD_FAILURE() << "a directory was read as a buffer";
  } catch (const clpt::Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  }
}

TEST(BadInputs, UnsupportedUsedExtensionsWarnOnce) {
  nlohmann::json doc = nlohmann::json::parse(read_text(kBad / "valid.gltf.txt"));
  doc["extensionsUsed"] = {"KHR_lights_punctual", "KHR_materials_sheen", "KHR_materials_sheen",
                           "EXT_unknown_thing"};
  const std::string js = doc.dump();
  const clpt::Scene s = clpt::load_gltf_memory(js.data(), js.size(), "", "ext.gltf");
  int sheen = 0, unknown = 0, punctual = 0;
  for (const std::string& w : s.warnings) {
    sheen += w.find("KHR_materials_sheen") != std::string::npos;
    unknown += w.find("EXT_unknown_thing") != std::string::npos;
    punctual += w.find("KHR_lights_punctual") != std::string::npos;
  }
  EXPECT_EQ(sheen, 1);
  EXPECT_EQ(unknown, 1);
  EXPECT_EQ(punctual, 0);
}

}  // namespace

namespace {

// Beyond float32: a 2-unit quad 10 km from the origin (ulp 1e-3 there: 2000 ulps = 2 units) and
// one a million units away warn at load time; the same quad at the origin does not.
TEST(BadInputs, Float32PrecisionLimitsWarnAtLoad) {
  for (double offset : {0.0, 1e4, 1e6}) {
    nlohmann::json doc = nlohmann::json::parse(read_text(kBad / "valid.gltf.txt"));
    doc["nodes"][0]["translation"] = {offset, 0.0, 0.0};
    const std::string js = doc.dump();
    const clpt::Scene s = clpt::load_gltf_memory(js.data(), js.size(), "", "far.gltf");
    bool warned = false;
    for (const std::string& w : s.warnings) warned = warned || w.find("float32 resolves") != std::string::npos;
    EXPECT_EQ(warned, offset >= 1e4) << "offset " << offset;
  }
}

}  // namespace
