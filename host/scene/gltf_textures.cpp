// host/scene — glTF textures, samplers, texture references (with KHR_texture_transform) and image
// decoding. tinygltf is told to keep each image's encoded bytes (keep_encoded_image); after the
// materials are known, only the images that a rendered slot uses are decoded with stb_image (PNG 8
// and 16 bit, JPEG, and whatever else stb reads), several at a time. Texels stay as the file has
// them: the kernel decodes sRGB or linear by the role of each reference.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <thread>

#include <stb/stb_image.h>

#include "scene/gltf_detail.h"

namespace clpt::gltf_detail {

// "%20" and friends, as in URIs (RFC 3986); anything malformed is kept as it is.
std::string percent_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    auto hex = [](char c) {
      return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
                                          : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
    };
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out += char(hex(s[i + 1]) * 16 + hex(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

namespace {

// Largest image clpt decodes: 32768 texels a side and 2^28 texels (1 GiB of RGBA8) in all. A
// forged PNG header must not make the loader allocate more.
constexpr uint32_t kMaxImageSide = 32768;
constexpr uint64_t kMaxImageTexels = uint64_t(1) << 28;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

Wrap wrap_mode(const Context& ctx, const std::string& what, const char* field, int v) {
  switch (v) {
    case TINYGLTF_TEXTURE_WRAP_REPEAT: return Wrap::Repeat;
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE: return Wrap::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT: return Wrap::MirroredRepeat;
    default:
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              std::string(field) + " " + std::to_string(v) +
                  " is not a glTF wrap mode (33071, 33648, 10497)");
  }
}

// A number of an extension object, or `fallback` when absent; an error when not a finite number.
double ext_number(const Context& ctx, const std::string& what, const tinygltf::Value& obj,
                  const char* key, double fallback) {
  if (!obj.Has(key)) return fallback;
  const tinygltf::Value& v = obj.Get(key);
  const double d = v.IsNumber() ? v.GetNumberAsDouble() : std::nan("");
  if (!std::isfinite(d))
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, std::string(key) + " is not a finite number");
  return d;
}

glm::vec2 ext_vec2(const Context& ctx, const std::string& what, const tinygltf::Value& obj,
                   const char* key, glm::vec2 fallback) {
  if (!obj.Has(key)) return fallback;
  const tinygltf::Value& v = obj.Get(key);
  if (!v.IsArray() || v.ArrayLen() != 2)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, std::string(key) + " must be an array of 2 numbers");
  glm::vec2 out;
  for (int i = 0; i < 2; ++i) {
    const tinygltf::Value& e = v.Get(i);
    const double d = e.IsNumber() ? e.GetNumberAsDouble() : std::nan("");
    if (!std::isfinite(d) || std::fabs(d) > 1e30)
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              std::string(key) + "[" + std::to_string(i) + "] is not a finite number");
    out[i] = float(d);
  }
  return out;
}

// The encoded bytes of image `index` and how to name it in messages.
struct Encoded {
  const unsigned char* data = nullptr;
  size_t size = 0;
  std::string what;  // "images[2].uri 'albedo.png'"
};

Encoded encoded_image(const Context& ctx, size_t index) {
  const tinygltf::Image& img = ctx.model.images[index];
  const std::string at = "images[" + std::to_string(index) + "]";
  Encoded e;
  if (img.bufferView >= 0) {
    e.what = at + ".bufferView " + std::to_string(img.bufferView) +
             (img.name.empty() ? "" : " ('" + img.name + "')");
    const auto& views = ctx.model.bufferViews;
    if (size_t(img.bufferView) >= views.size())
      fail_at(ctx, CLPT_ERROR_PARSE, e.what, "buffer view does not exist");
    const tinygltf::BufferView& view = views[size_t(img.bufferView)];
    if (view.buffer < 0 || size_t(view.buffer) >= ctx.model.buffers.size())
      fail_at(ctx, CLPT_ERROR_PARSE, e.what,
              "buffer view references buffer " + std::to_string(view.buffer) + ", which does not exist");
    const std::vector<unsigned char>& buf = ctx.model.buffers[size_t(view.buffer)].data;
    if (view.byteOffset > buf.size() || view.byteLength > buf.size() - view.byteOffset)
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, e.what,
              "byteOffset " + std::to_string(view.byteOffset) + " + byteLength " +
                  std::to_string(view.byteLength) + " exceeds its buffer (" +
                  std::to_string(buf.size()) + " bytes)");
    e.data = buf.data() + view.byteOffset;
    e.size = view.byteLength;
    return e;
  }
  if (!img.uri.empty()) {
    // tinygltf keeps `uri` for external files only; it could not read this one.
    e.what = at + ".uri '" + img.uri + "'";
    if (img.image.empty()) {
      const std::string rel = percent_decode(img.uri);
      const std::filesystem::path path =
          ctx.base_dir.empty() ? std::filesystem::path(rel) : std::filesystem::path(ctx.base_dir) / rel;
      std::error_code ec;
      const bool present = std::filesystem::exists(path, ec);
      fail_at(ctx, CLPT_ERROR_IO, e.what,
              "cannot read image file '" + path.string() + "'" +
                  (present ? " (unreadable or empty)" : ": no such file"));
    }
  } else {
    e.what = at + ".uri (data URI" + (img.name.empty() ? "" : ", '" + img.name + "'") + ")";
  }
  e.data = img.image.data();
  e.size = img.image.size();
  return e;
}

// Decodes one image; on failure returns false with the reason in *error.
bool decode(const Encoded& e, SceneImage* out, std::string* error) {
  if (e.size == 0 || e.size > size_t(INT32_MAX)) {
    *error = e.size == 0 ? "no image data" : "image data larger than 2 GiB";
    return false;
  }
  const int len = int(e.size);
  int w = 0, h = 0, comps = 0;
  if (!stbi_info_from_memory(e.data, len, &w, &h, &comps)) {
    *error = std::string("cannot decode: ") + stbi_failure_reason();
    return false;
  }
  if (w <= 0 || h <= 0 || uint32_t(w) > kMaxImageSide || uint32_t(h) > kMaxImageSide ||
      uint64_t(w) * uint64_t(h) > kMaxImageTexels) {
    *error = std::to_string(w) + "x" + std::to_string(h) + " texels exceed clpt's limit (" +
             std::to_string(kMaxImageSide) + " a side, 2^28 in all)";
    return false;
  }
  const size_t count = size_t(w) * size_t(h) * 4;
  out->width = uint32_t(w);
  out->height = uint32_t(h);
  if (stbi_is_16_bit_from_memory(e.data, len)) {
    stbi_us* px = stbi_load_16_from_memory(e.data, len, &w, &h, &comps, 4);
    if (!px) {
      *error = std::string("cannot decode: ") + stbi_failure_reason();
      return false;
    }
    out->bits = 16;
    out->texels16.assign(px, px + count);
    stbi_image_free(px);
  } else {
    stbi_uc* px = stbi_load_from_memory(e.data, len, &w, &h, &comps, 4);
    if (!px) {
      *error = std::string("cannot decode: ") + stbi_failure_reason();
      return false;
    }
    out->bits = 8;
    out->texels8.assign(px, px + count);
    stbi_image_free(px);
  }
  return true;
}

}  // namespace

bool keep_encoded_image(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                        const unsigned char* bytes, int size, void*) {
  // Images in a buffer view are read later from the validated view (tinygltf does not check that
  // the view lies inside its buffer, so `bytes` is not trusted here).
  if (image->bufferView >= 0) return true;
  if (bytes && size > 0) image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

std::vector<SceneTexture> convert_textures(const Context& ctx) {
  std::vector<SceneTexture> out;
  out.reserve(ctx.model.textures.size());
  for (size_t i = 0; i < ctx.model.textures.size(); ++i) {
    const tinygltf::Texture& src = ctx.model.textures[i];
    const std::string what = describe("texture", int(i), src.name);
    SceneTexture t;
    if (src.source >= 0 && size_t(src.source) >= ctx.model.images.size())
      fail_at(ctx, CLPT_ERROR_PARSE, what,
              "source " + std::to_string(src.source) + " is not an image of the file (" +
                  std::to_string(ctx.model.images.size()) + " images)");
    t.image = src.source >= 0 ? uint32_t(src.source) : UINT32_MAX;
    if (src.sampler >= 0) {
      if (size_t(src.sampler) >= ctx.model.samplers.size())
        fail_at(ctx, CLPT_ERROR_PARSE, what,
                "sampler " + std::to_string(src.sampler) + " does not exist");
      const tinygltf::Sampler& s = ctx.model.samplers[size_t(src.sampler)];
      const std::string swhat = describe("sampler", src.sampler, s.name);
      t.wrap_s = wrap_mode(ctx, swhat, "wrapS", s.wrapS);
      t.wrap_t = wrap_mode(ctx, swhat, "wrapT", s.wrapT);
      switch (s.magFilter) {
        case -1:
        case TINYGLTF_TEXTURE_FILTER_LINEAR: t.mag_filter = Filter::Linear; break;
        case TINYGLTF_TEXTURE_FILTER_NEAREST: t.mag_filter = Filter::Nearest; break;
        default:
          fail_at(ctx, CLPT_ERROR_INVALID_SCENE, swhat,
                  "magFilter " + std::to_string(s.magFilter) + " is not NEAREST (9728) or LINEAR (9729)");
      }
      switch (s.minFilter) {
        case -1: break;  // unspecified: trilinear (the defaults)
        case TINYGLTF_TEXTURE_FILTER_NEAREST:
          t.min_filter = Filter::Nearest, t.mip_filter = MipFilter::None;
          break;
        case TINYGLTF_TEXTURE_FILTER_LINEAR:
          t.min_filter = Filter::Linear, t.mip_filter = MipFilter::None;
          break;
        case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST:
          t.min_filter = Filter::Nearest, t.mip_filter = MipFilter::Nearest;
          break;
        case TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_NEAREST:
          t.min_filter = Filter::Linear, t.mip_filter = MipFilter::Nearest;
          break;
        case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_LINEAR:
          t.min_filter = Filter::Nearest, t.mip_filter = MipFilter::Linear;
          break;
        case TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR:
          t.min_filter = Filter::Linear, t.mip_filter = MipFilter::Linear;
          break;
        default:
          fail_at(ctx, CLPT_ERROR_INVALID_SCENE, swhat,
                  "minFilter " + std::to_string(s.minFilter) + " is not a glTF minification filter");
      }
    }
    out.push_back(t);
  }
  return out;
}

SceneTextureRef convert_texture_ref(const Context& ctx, const std::string& material_what,
                                    const std::string& field, int index, int texcoord,
                                    const tinygltf::ExtensionMap& extensions,
                                    std::vector<std::string>& warnings) {
  SceneTextureRef r;
  if (index < 0) return r;
  const std::string what = material_what + " " + field;
  if (size_t(index) >= ctx.model.textures.size())
    fail_at(ctx, CLPT_ERROR_PARSE, what,
            "index " + std::to_string(index) + " is not a texture of the file (" +
                std::to_string(ctx.model.textures.size()) + " textures)");
  r.texture = index;
  int set = texcoord;
  const auto ext = extensions.find("KHR_texture_transform");
  if (ext != extensions.end() && ext->second.IsObject()) {
    const std::string ewhat = what + ".extensions.KHR_texture_transform";
    const tinygltf::Value& o = ext->second;
    r.offset = ext_vec2(ctx, ewhat, o, "offset", glm::vec2(0.0f));
    r.rotation = float(ext_number(ctx, ewhat, o, "rotation", 0.0));
    r.scale = ext_vec2(ctx, ewhat, o, "scale", glm::vec2(1.0f));
    if (o.Has("texCoord")) {
      const double tc = ext_number(ctx, ewhat, o, "texCoord", 0.0);
      if (!(tc >= 0.0 && tc == std::floor(tc) && tc < 1e6))
        fail_at(ctx, CLPT_ERROR_INVALID_SCENE, ewhat, "texCoord " + number(tc) + " is not an index");
      set = int(tc);
    }
  }
  if (set < 0)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "texCoord " + std::to_string(set) + " is negative");
  if (set > 1) {
    warnings.push_back(ctx.file + ": " + what + ": texCoord " + std::to_string(set) +
                       " is not supported (TEXCOORD_0 and TEXCOORD_1 are): TEXCOORD_0 used");
    set = 0;
  }
  r.texcoord = uint32_t(set);
  return r;
}

void decode_used_images(const Context& ctx, Scene& scene) {
  scene.images.assign(ctx.model.images.size(), SceneImage{});
  std::vector<char> used(ctx.model.images.size(), 0);
  auto use = [&](const SceneMaterial& m, const SceneTextureRef& r, const char* field) {
    if (!r.valid()) return;
    const SceneTexture& t = scene.textures[size_t(r.texture)];
    if (t.image == UINT32_MAX)
      fail_at(ctx, CLPT_ERROR_UNSUPPORTED,
              "material '" + m.name + "' " + field + " (texture " + std::to_string(r.texture) + ")",
              "the texture has no source image (image sources of extensions such as "
              "KHR_texture_basisu or EXT_texture_webp are not supported)");
    used[t.image] = 1;
  };
  for (const SceneMaterial& m : scene.materials) {
    use(m, m.base_color_texture, "pbrMetallicRoughness.baseColorTexture");
    use(m, m.metallic_roughness_texture, "pbrMetallicRoughness.metallicRoughnessTexture");
    use(m, m.normal_texture, "normalTexture");
    use(m, m.emissive_texture, "emissiveTexture");
    use(m, m.specular_texture, "extensions.KHR_materials_specular.specularTexture");
    use(m, m.specular_color_texture, "extensions.KHR_materials_specular.specularColorTexture");
  }
  std::vector<size_t> todo;
  std::vector<Encoded> encoded(ctx.model.images.size());
  for (size_t i = 0; i < used.size(); ++i) {
    if (!used[i]) continue;
    encoded[i] = encoded_image(ctx, i);  // throws for unreadable files and bad views
    scene.images[i].name = encoded[i].what;
    todo.push_back(i);
  }
  if (todo.empty()) return;

  // Decode several images at once (JPEG/PNG decoding dominates loading a textured model).
  std::vector<std::string> errors(ctx.model.images.size());
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t k = next++; k < todo.size(); k = next++) {
      const size_t i = todo[k];
      try {
        if (!decode(encoded[i], &scene.images[i], &errors[i]) && errors[i].empty())
          errors[i] = "cannot decode";
      } catch (const std::bad_alloc&) {
        errors[i] = "out of memory while decoding";
      }
    }
  };
  const size_t threads =
      std::min<size_t>(todo.size(), std::max(1u, std::min(8u, std::thread::hardware_concurrency())));
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  for (size_t i : todo) {
    if (!errors[i].empty())
      fail_at(ctx, errors[i].rfind("cannot decode", 0) == 0 ? CLPT_ERROR_PARSE : CLPT_ERROR_INVALID_SCENE,
              encoded[i].what, errors[i]);
    scene.images[i].name = encoded[i].what;
  }
}

}  // namespace clpt::gltf_detail

namespace clpt {

// KHR_texture_transform: uv' = T · R · S · uv with R = [[cos, sin], [−sin, cos]] (rows): the
// extension's rotation is counter-clockwise in UV space, whose v axis points down the image. The
// GLSL listing in the extension's README has the transposed matrix (KhronosGroup/glTF issue
// #1563); the sample viewer, Babylon.js and Blender use this one, as the TextureTransformTest
// sample model expects.
glm::vec3 SceneTextureRef::row0() const {
  const float c = std::cos(rotation), s = std::sin(rotation);
  return {c * scale.x, s * scale.y, offset.x};
}

glm::vec3 SceneTextureRef::row1() const {
  const float c = std::cos(rotation), s = std::sin(rotation);
  return {-s * scale.x, c * scale.y, offset.y};
}

}  // namespace clpt
