// host/scene — the entry points of the glTF loader: read the file, let tinygltf parse it, turn its
// error text into a clpt::Error with the right status, refuse extensions clpt cannot honour, then
// flatten the scene (gltf_geometry.cpp).
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <nlohmann/json.hpp>
#include <set>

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
  // The JSON path of the object (the array is the kind's plural), then its name if it has one.
  static const struct {
    const char* kind;
    const char* array;
  } kArrays[] = {{"node", "nodes"},       {"mesh", "meshes"},       {"material", "materials"},
                 {"camera", "cameras"},   {"texture", "textures"},   {"sampler", "samplers"},
                 {"image", "images"},     {"accessor", "accessors"}, {"buffer", "buffers"},
                 {"scene", "scenes"},     {"light", "extensions.KHR_lights_punctual.lights"}};
  std::string array = std::string(kind) + "s";
  for (const auto& a : kArrays)
    if (std::strcmp(a.kind, kind) == 0) array = a.array;
  std::string s = array + "[" + std::to_string(index) + "]";
  if (!name.empty()) s += " '" + name + "'";
  return s;
}

}  // namespace gltf_detail

namespace {

// extensionsRequired entries clpt renders correctly. KHR_mesh_quantization is here because the
// accessor reader decodes quantized POSITION/NORMAL; files that use it always require it.
constexpr const char* kSupportedExtensions[] = {
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_specular",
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

// ---- External files: the folder guard (LoadOptions::allow_outside_uris) ----

// What tinygltf's file callbacks saw: the first file refused, and why.
struct FileGuard {
  std::filesystem::path root;  // lexically normal, absolute
  bool allow_outside = false;
  std::string refused_path, refused_reason;
};

bool inside(const std::filesystem::path& root, const std::filesystem::path& p) {
  auto r = root.begin(), q = p.begin();
  for (; r != root.end(); ++r, ++q) {
    if (r->empty()) continue;  // trailing separator of the root
    if (q == p.end() || *q != *r) return false;
  }
  return true;
}

// Returns "" if tinygltf may open `path`, else the reason it may not. URIs that leave the folder
// were refused by name before parsing (check_uris); what is outside here is tinygltf's fallback
// search of the working directory, which a scene must not depend on: reported as not found.
std::string guard_check(FileGuard* g, const std::string& path, bool* outside) {
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(path, ec).lexically_normal();
  *outside = false;
  if (ec) return "cannot resolve the path";
  if (!g->allow_outside && !inside(g->root, abs)) {
    *outside = true;
    return "is outside the scene's folder";
  }
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) return "is not a regular file";
  return "";
}

bool guarded_file_exists(const std::string& path, void* user) {
  FileGuard* g = static_cast<FileGuard*>(user);
  bool outside;
  const std::string why = guard_check(g, path, &outside);
  if (outside) return false;
  if (!why.empty()) {
    if (g->refused_path.empty()) {
      g->refused_path = path;
      g->refused_reason = why;
    }
    return false;
  }
  return tinygltf::FileExists(path, nullptr);
}

bool guarded_read_file(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                       void* user) {
  FileGuard* g = static_cast<FileGuard*>(user);
  bool outside;
  const std::string why = guard_check(g, path, &outside);
  if (!why.empty()) {
    if (err) *err += "File read error : " + path + " " + why + "\n";
    if (g->refused_path.empty()) {
      g->refused_path = path;
      g->refused_reason = why;
    }
    return false;
  }
  return tinygltf::ReadWholeFile(out, err, path, nullptr);
}

bool refuse_write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
  return false;
}

std::string identity_path(const std::string& p, void*) { return p; }

// The JSON of a .gltf or the JSON chunk of a .glb, for naming fields in messages.
nlohmann::json json_of(const void* data, size_t size) {
  const unsigned char* b = static_cast<const unsigned char*>(data);
  try {
    if (size >= 20 && std::memcmp(b, "glTF", 4) == 0) {
      uint32_t len;
      std::memcpy(&len, b + 12, 4);
      if (len > size - 20) return nlohmann::json();
      return nlohmann::json::parse(b + 20, b + 20 + len);
    }
    return nlohmann::json::parse(b, b + size);
  } catch (const std::exception&) {
    return nlohmann::json();
  }
}

// Refuses, by field, external URIs that leave the scene's folder: absolute paths, other schemes,
// and relative paths whose "." / ".." resolve outside. Runs before tinygltf opens any file.
void check_uris(const nlohmann::json& js, const FileGuard& g, const std::string& name) {
  if (g.allow_outside || !js.is_object()) return;
  for (const char* array : {"buffers", "images"}) {
    if (!js.contains(array) || !js[array].is_array()) continue;
    const nlohmann::json& arr = js[array];
    for (size_t i = 0; i < arr.size(); ++i) {
      if (!arr[i].is_object() || !arr[i].contains("uri") || !arr[i]["uri"].is_string()) continue;
      const std::string uri = arr[i]["uri"].get<std::string>();
      if (uri.compare(0, 5, "data:") == 0) continue;
      const std::string path = gltf_detail::percent_decode(uri);
      const std::string field = std::string(array) + "[" + std::to_string(i) + "].uri '" + uri + "'";
      const std::string allow =
          " (allow with --allow-outside-uris / clpt_context_options.allow_outside_uris)";
      if (!path.empty() && (path[0] == '/' || path[0] == '\\' || path.find(':') != std::string::npos))
        fail(CLPT_ERROR_IO, name + ": " + field +
                                " is absolute or has a scheme; only paths relative to the scene's folder "
                                "are read" + allow);
      const std::filesystem::path resolved = (g.root / path).lexically_normal();
      if (!inside(g.root, resolved))
        fail(CLPT_ERROR_IO, name + ": " + field + " resolves to '" + resolved.string() +
                                "', outside the scene's folder '" + g.root.string() + "'" + allow);
    }
  }
}

tinygltf::Model parse(const void* data, size_t size, const std::string& base_dir,
                      const std::string& name, const LoadOptions& options,
                      std::vector<std::string>& warnings) {
  // tinygltf takes 32-bit lengths.
  if (size > std::numeric_limits<unsigned int>::max())
    fail(CLPT_ERROR_PARSE, name + ": file is larger than 4 GiB");
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  if (binary && size >= 8) {
    uint32_t version;
    std::memcpy(&version, static_cast<const char*>(data) + 4, 4);
    if (version != 2)
      fail(CLPT_ERROR_PARSE, name + ": GLB: header version " + std::to_string(version) +
                                 " (clpt reads glTF 2.0 binaries, version 2)");
  }

  tinygltf::TinyGLTF loader;
  FileGuard guard;
  {
    std::error_code ec;
    guard.root = std::filesystem::absolute(base_dir.empty() ? "." : base_dir, ec).lexically_normal();
    guard.allow_outside = options.allow_outside_uris;
  }
  loader.SetFsCallbacks(tinygltf::FsCallbacks{&guarded_file_exists, &identity_path, &guarded_read_file,
                                              &refuse_write, &guard});
  check_uris(json_of(data, size), guard, name);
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
  if (!ok && !guard.refused_path.empty())
    fail(CLPT_ERROR_IO, name + ": '" + guard.refused_path + "' " + guard.refused_reason);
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

// Extensions a file uses without requiring them: clpt renders without them (the spec allows it),
// but the image may differ from what the author saw, so each one clpt ignores is named once.
void warn_unused_extensions(const tinygltf::Model& model, std::vector<std::string>& warnings) {
  std::set<std::string> seen;
  for (const std::string& ext : model.extensionsUsed) {
    bool supported = false;
    for (const char* s : kSupportedExtensions) supported = supported || ext == s;
    if (!supported && seen.insert(ext).second)
      warnings.push_back("extensionsUsed: '" + ext + "' is not supported by clpt and is ignored");
  }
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
                       const std::string& name, const LoadOptions& options) {
  try {
    Scene scene;
    scene.name = name;
    const tinygltf::Model model = parse(data, size, base_dir, name, options, scene.warnings);
    check_required_extensions(model, name);
    warn_unused_extensions(model, scene.warnings);
    const gltf_detail::Context ctx{model, scene.name, base_dir};
    gltf_detail::build_scene(ctx, scene);
    return scene;
  } catch (const std::bad_alloc&) {
    fail(CLPT_ERROR_OUT_OF_MEMORY, name + ": out of memory while loading the scene");
  } catch (const std::length_error&) {
    fail(CLPT_ERROR_OUT_OF_MEMORY, name + ": scene too large to hold in memory");
  }
}

Scene load_gltf_file(const std::string& path, const LoadOptions& options) {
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
  return load_gltf_memory(data.data(), data.size(), base_dir, path, options);
}

}  // namespace clpt
