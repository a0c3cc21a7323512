// host/scene — the entry points of the glTF loader: read the file, let tinygltf parse it, turn its
// error text into a clpt::Error with the right status, refuse extensions clpt cannot honour, then
// flatten the scene (gltf_geometry.cpp).
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>

#include "core/error.h"
#include "scene/gltf_detail.h"
#include "scene/scene.h"

namespace clpt {
namespace gltf_detail {

void fail_at(const Context& ctx, clpt_status status, const std::string& what,
             const std::string& problem) {
  fail(status, ctx.file + ": " + what + ": " + problem);
}

std::string describe(const char* kind, int index, const std::string& name) {
  std::string s = std::string(kind) + " " + std::to_string(index);
  if (!name.empty()) s += " '" + name + "'";
  return s;
}

}  // namespace gltf_detail

namespace {

// extensionsRequired entries clpt renders correctly. KHR_mesh_quantization is here because the
// accessor reader decodes quantized POSITION/NORMAL; files that use it always require it.
constexpr const char* kSupportedExtensions[] = {
    "KHR_materials_emissive_strength",
    "KHR_lights_punctual",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
};

// tinygltf's messages are newline-separated sentences; a clpt message is one line.
std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) out.push_back(std::move(line));
    start = end + 1;
  }
  return out;
}

std::string first_lines(const std::string& text, size_t n) {
  const std::vector<std::string> lines = lines_of(text);
  std::string out;
  for (size_t i = 0; i < lines.size() && i < n; ++i) out += (i ? "; " : "") + lines[i];
  if (lines.size() > n) out += "; ...";
  return out.empty() ? "unknown error" : out;
}

tinygltf::Model parse(const void* data, size_t size, const std::string& base_dir,
                      const std::string& name, std::vector<std::string>& warnings) {
  // tinygltf takes 32-bit lengths.
  if (size > std::numeric_limits<unsigned int>::max())
    fail(CLPT_ERROR_PARSE, name + ": file is larger than 4 GiB");
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;

  tinygltf::TinyGLTF loader;
  // Images are only collected here (encoded); the ones a material renders with are decoded after
  // parsing (gltf_textures.cpp), so unused images cost no decoding and errors name the image.
  loader.SetImageLoader(gltf_detail::keep_encoded_image, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn,
                                              static_cast<const unsigned char*>(data),
                                              static_cast<unsigned int>(size), base_dir)
                : loader.LoadASCIIFromString(&model, &err, &warn, static_cast<const char*>(data),
                                             static_cast<unsigned int>(size), base_dir);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {  // nlohmann::json may throw on odd input
    err = e.what();
    ok = false;
  }
  if (!ok) {
    // An external buffer that cannot be read is an I/O problem, not a malformed file.
    const bool io = err.find("File not found") != std::string::npos ||
                    err.find("File read error") != std::string::npos ||
                    err.find("File is empty") != std::string::npos;
    fail(io ? CLPT_ERROR_IO : CLPT_ERROR_PARSE,
         name + ": " + (binary ? "GLB" : "glTF JSON") + ": " + first_lines(err, 2));
  }
  for (std::string& line : lines_of(warn)) warnings.push_back("tinygltf: " + line);
  return model;
}

void check_required_extensions(const tinygltf::Model& model, const std::string& name) {
  for (const std::string& ext : model.extensionsRequired) {
    bool supported = false;
    for (const char* s : kSupportedExtensions) supported = supported || ext == s;
    if (!supported) {
      std::string list;
      for (const char* s : kSupportedExtensions) list += (list.empty() ? "" : ", ") + std::string(s);
      fail(CLPT_ERROR_UNSUPPORTED, name + ": extensionsRequired: '" + ext +
                                       "' is not supported by clpt (supported: " + list + ")");
    }
  }
}

}  // namespace

Scene load_gltf_memory(const void* data, size_t size, const std::string& base_dir,
                       const std::string& name) {
  try {
    Scene scene;
    scene.name = name;
    const tinygltf::Model model = parse(data, size, base_dir, name, scene.warnings);
    check_required_extensions(model, name);
    const gltf_detail::Context ctx{model, scene.name, base_dir};
    gltf_detail::build_scene(ctx, scene);
    return scene;
  } catch (const std::bad_alloc&) {
    fail(CLPT_ERROR_OUT_OF_MEMORY, name + ": out of memory while loading the scene");
  } catch (const std::length_error&) {
    fail(CLPT_ERROR_OUT_OF_MEMORY, name + ": scene too large to hold in memory");
  }
}

Scene load_gltf_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    fail(CLPT_ERROR_IO, path + ": cannot read scene file: is a directory");
  std::ifstream file(path, std::ios::binary);
  if (!file) fail(CLPT_ERROR_IO, path + ": cannot open scene file: " + std::strerror(errno));
  file.seekg(0, std::ios::end);
  const std::streamoff size = file.tellg();
  file.seekg(0, std::ios::beg);
  if (size < 0 || !file) fail(CLPT_ERROR_IO, path + ": cannot read scene file");
  std::vector<char> data(static_cast<size_t>(size));
  if (size > 0 && !file.read(data.data(), size))
    fail(CLPT_ERROR_IO, path + ": cannot read scene file (read " +
                            std::to_string(file.gcount()) + " of " + std::to_string(size) +
                            " bytes)");
  // External buffers and images are relative to the file's folder.
  const std::string base_dir = std::filesystem::path(path).parent_path().string();
  return load_gltf_memory(data.data(), data.size(), base_dir, path);
}

}  // namespace clpt
