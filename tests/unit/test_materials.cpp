// Materials, textures and images on the host: what the loader makes of every material input,
// sampler and image format (PNG 8/16 bit, JPEG, embedded and external), and what the packer makes
// of it for the device (mip chains, octahedral normals and tangents, vertex colours, texture
// flags, feature bits). Documents are built in memory (tests/gltf_builder.h) with images encoded
// here (tests/png_util.h).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/error.h"
#include "gltf_builder.h"
#include "gltf_material_ext.h"
#include "png_util.h"
#include "scene/mipmap.h"
#include "scene/pack.h"
#include "scene/scene.h"

namespace {

using clpt_test::GltfBuilder;
using clpt_test::GltfMaterial;
using clpt_test::GltfMesh;

clpt::Scene load(const std::string& json, const std::string& base_dir = "") {
  return clpt::load_gltf_memory(json.data(), json.size(), base_dir, "materials.gltf");
}

clpt::Error load_error(const std::string& json, const std::string& base_dir = "") {
  try {
    load(json, base_dir);
  } catch (const clpt::Error& e) {
    return e;
  }
  ADD_FAILURE() << "loading succeeded, an error was expected";
  return clpt::Error(CLPT_OK, "");
}

#define EXPECT_MESSAGE(err, part) \
  EXPECT_NE(std::string((err).what()).find(part), std::string::npos) << (err).what()

// A unit quad in z = 0 facing +Z, UV (0,0) at its top-left corner (x = 0, y = 1) as images are.
GltfMesh quad(uint32_t material = 0) {
  GltfMesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  m.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  m.uvs = {0, 1, 1, 1, 1, 0, 0, 0};
  m.indices = {0, 1, 2, 0, 2, 3};
  m.material = material;
  return m;
}

// A w × h RGB PNG whose texel (x, y) is f(x, y).
template <typename F>
std::string png_uri(int w, int h, int comps, F f) {
  std::vector<uint8_t> px(size_t(w) * h * comps);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < comps; ++c) px[(size_t(y) * w + x) * comps + c] = f(x, y, c);
  return clpt_test::data_uri("image/png", clpt_test::encode_png8(w, h, comps, px));
}

std::string grey_uri(uint8_t v) {
  return png_uri(1, 1, 3, [v](int, int, int) { return v; });
}

// A builder with one quad, one material and `n` 1×1 grey textures (one image each).
GltfBuilder textured(int n = 1) {
  GltfBuilder b;
  for (int i = 0; i < n; ++i) {
    b.image_uris.push_back(grey_uri(uint8_t(100 + i)));
    b.textures.push_back({i, -1});
  }
  b.materials.push_back(GltfMaterial{});
  b.meshes.push_back(quad());
  return b;
}

// ---- Material inputs ----

TEST(Materials, EveryTextureSlotAndFactor) {
  GltfBuilder b = textured(5);
  GltfMaterial& m = b.materials[0];
  m.base_texture = 0;
  m.mr_texture = 1;
  m.normal_texture = 2;
  m.normal_scale = 0.5f;
  m.emissive_texture = 3;
  m.emissive[0] = m.emissive[1] = m.emissive[2] = 1.0f;
  m.emissive_strength = 4.0f;
  m.occlusion_texture = 4;
  m.double_sided = false;
  const clpt::Scene s = load(b.json());
  ASSERT_EQ(s.materials.size(), 1u);
  const clpt::SceneMaterial& sm = s.materials[0];
  EXPECT_EQ(sm.base_color_texture.texture, 0);
  EXPECT_EQ(sm.metallic_roughness_texture.texture, 1);
  EXPECT_EQ(sm.normal_texture.texture, 2);
  EXPECT_FLOAT_EQ(sm.normal_scale, 0.5f);
  EXPECT_EQ(sm.emissive_texture.texture, 3);
  EXPECT_EQ(sm.emission, glm::vec3(4.0f));
  EXPECT_EQ(sm.occlusion_texture.texture, 4);
  EXPECT_FALSE(sm.double_sided);
  EXPECT_EQ(sm.alpha_mode, clpt::AlphaMode::Opaque);
  EXPECT_FLOAT_EQ(sm.alpha_cutoff, 0.5f);
  ASSERT_EQ(s.images.size(), 5u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(s.images[size_t(i)].width, 1u) << i;
    EXPECT_EQ(s.images[size_t(i)].texels8[0], 100 + i) << i;
  }
  // The occlusion image is referenced, not decoded (it is not applied); a note says so.
  EXPECT_EQ(s.images[4].width, 0u);
  bool noted = false;
  for (const std::string& w : s.warnings) noted = noted || w.find("occlusionTexture") != std::string::npos;
  EXPECT_TRUE(noted);
  // Tangents were generated for the normal map; UVs were loaded.
  EXPECT_EQ(s.tangents.size(), s.positions.size());
  EXPECT_EQ(s.texcoords[0].size(), s.positions.size());
  EXPECT_TRUE(s.texcoords[1].empty());
}

TEST(Materials, AlphaModesAndCutoff) {
  GltfBuilder b;
  for (const char* mode : {"OPAQUE", "MASK", "BLEND"}) {
    GltfMaterial m;
    m.alpha_mode = mode;
    b.materials.push_back(m);
  }
  b.materials[1].alpha_cutoff = 0.25f;
  GltfMaterial implicit;
  implicit.alpha_mode = "MASK";  // cutoff absent: 0.5
  b.materials.push_back(implicit);
  for (uint32_t i = 0; i < 4; ++i) b.meshes.push_back(quad(i));
  const clpt::Scene s = load(b.json());
  EXPECT_EQ(s.materials[0].alpha_mode, clpt::AlphaMode::Opaque);
  EXPECT_EQ(s.materials[1].alpha_mode, clpt::AlphaMode::Mask);
  EXPECT_FLOAT_EQ(s.materials[1].alpha_cutoff, 0.25f);
  EXPECT_EQ(s.materials[2].alpha_mode, clpt::AlphaMode::Blend);
  EXPECT_FLOAT_EQ(s.materials[3].alpha_cutoff, 0.5f);
  const clpt::PackedScene p = clpt::pack_scene(s);
  EXPECT_TRUE(p.materials[1].flags & CLPT_MATERIAL_ALPHA_MASK);
  EXPECT_TRUE(p.materials[2].flags & CLPT_MATERIAL_ALPHA_BLEND);
  EXPECT_FLOAT_EQ(p.materials[1].alpha_cutoff, 0.25f);
  EXPECT_TRUE(p.features & CLPT_FEATURE_ALPHA_MASK);
  EXPECT_TRUE(p.features & CLPT_FEATURE_ALPHA_BLEND);
  EXPECT_FALSE(p.features & CLPT_FEATURE_SINGLE_SIDED);  // the builder's materials are double-sided
}

TEST(Materials, DefaultMaterialIsSingleSidedAndUntextured) {
  GltfBuilder b;
  b.meshes.push_back(quad());
  std::string js = b.json();
  // Drop the primitive's material reference and the materials array.
  const size_t at = js.find(",\"material\":0");
  ASSERT_NE(at, std::string::npos);
  js.erase(at, std::string(",\"material\":0").size());
  const clpt::Scene s = load(js);
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_FALSE(s.materials[0].double_sided);
  EXPECT_FALSE(s.materials[0].base_color_texture.valid());
  EXPECT_EQ(s.materials[0].base_color, glm::vec4(1.0f));
  const clpt::PackedScene p = clpt::pack_scene(s);
  EXPECT_EQ(p.features & (CLPT_FEATURE_TEXTURES | CLPT_FEATURE_ALPHA_MASK | CLPT_FEATURE_ALPHA_BLEND),
            0u);
  EXPECT_TRUE(p.features & CLPT_FEATURE_SINGLE_SIDED);
  EXPECT_EQ(p.materials[0].base_color_texture.texture, CLPT_INVALID_INDEX);
}

TEST(Materials, TextureTransformAndTexCoordOverride) {
  GltfBuilder b = textured(1);
  b.meshes[0].uvs1 = {0, 0, 1, 0, 1, 1, 0, 1};
  b.extensions_used.push_back("KHR_texture_transform");
  b.materials[0].base_texture = 0;
  b.materials[0].base_info =
      ",\"extensions\":{\"KHR_texture_transform\":{\"offset\":[0.5,0.25],\"rotation\":1.5707963,"
      "\"scale\":[2,4],\"texCoord\":1}}";
  const clpt::Scene s = load(b.json());
  const clpt::SceneTextureRef& r = s.materials[0].base_color_texture;
  EXPECT_EQ(r.texcoord, 1u);
  EXPECT_EQ(s.texcoords[1].size(), s.positions.size());
  // uv' = T R S uv with R = [[cos, sin], [−sin, cos]]: rotation π/2 gives
  // u' = 4 v + 0.5, v' = −2 u + 0.25.
  const glm::vec3 r0 = r.row0(), r1 = r.row1();
  EXPECT_NEAR(r0.x, 0.0f, 1e-6f);
  EXPECT_NEAR(r0.y, 4.0f, 1e-6f);
  EXPECT_NEAR(r0.z, 0.5f, 1e-6f);
  EXPECT_NEAR(r1.x, -2.0f, 1e-6f);
  EXPECT_NEAR(r1.y, 0.0f, 1e-6f);
  EXPECT_NEAR(r1.z, 0.25f, 1e-6f);
  const clpt::PackedScene p = clpt::pack_scene(s);
  EXPECT_TRUE(p.features & CLPT_FEATURE_TEXCOORD_1);
  EXPECT_EQ(p.materials[0].base_color_texture.texcoord, 1u);
  EXPECT_NEAR(p.materials[0].base_color_texture.m01, 4.0f, 1e-6f);
  EXPECT_EQ(p.texcoords[1].size(), 2 * s.positions.size());
  EXPECT_TRUE(p.features & CLPT_FEATURE_TEXTURES);
  // No texture reads TEXCOORD_0, but the texture code does: zeros.
  ASSERT_EQ(p.texcoords[0].size(), 2 * s.positions.size());
  EXPECT_EQ(p.texcoords[0][3], 0.0f);
}

TEST(Materials, TexCoordBeyondOneWarnsAndUsesZero) {
  GltfBuilder b = textured(1);
  b.materials[0].base_texture = 0;
  b.materials[0].base_info = ",\"texCoord\":3";
  const clpt::Scene s = load(b.json());
  EXPECT_EQ(s.materials[0].base_color_texture.texcoord, 0u);
  bool warned = false;
  for (const std::string& w : s.warnings) warned = warned || w.find("texCoord 3") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(Materials, SamplersWrapAndFilters) {
  GltfBuilder b = textured(1);
  b.samplers = {"{\"wrapS\":33071,\"wrapT\":33648,\"magFilter\":9728,\"minFilter\":9984}",
                "{\"minFilter\":9729}", "{}", "{\"minFilter\":9986}"};
  for (int i = 0; i < 4; ++i) b.textures.push_back({0, i});
  b.materials[0].base_texture = 0;
  const clpt::Scene s = load(b.json());
  ASSERT_EQ(s.textures.size(), 5u);
  const clpt::SceneTexture& a = s.textures[1];
  EXPECT_EQ(a.wrap_s, clpt::Wrap::ClampToEdge);
  EXPECT_EQ(a.wrap_t, clpt::Wrap::MirroredRepeat);
  EXPECT_EQ(a.mag_filter, clpt::Filter::Nearest);
  EXPECT_EQ(a.min_filter, clpt::Filter::Nearest);
  EXPECT_EQ(a.mip_filter, clpt::MipFilter::Nearest);
  EXPECT_EQ(s.textures[2].mip_filter, clpt::MipFilter::None);  // LINEAR: no mipmap mode
  EXPECT_EQ(s.textures[2].min_filter, clpt::Filter::Linear);
  for (const clpt::SceneTexture* t : {&s.textures[0], &s.textures[3]}) {  // no sampler / no filters
    EXPECT_EQ(t->wrap_s, clpt::Wrap::Repeat);
    EXPECT_EQ(t->mag_filter, clpt::Filter::Linear);
    EXPECT_EQ(t->mip_filter, clpt::MipFilter::Linear);
  }
  EXPECT_EQ(s.textures[4].min_filter, clpt::Filter::Nearest);
  EXPECT_EQ(s.textures[4].mip_filter, clpt::MipFilter::Linear);

  // Device flags of texture 1.
  b.materials[0].base_texture = 1;
  const clpt::PackedScene p = clpt::pack_scene(load(b.json()));
  ASSERT_EQ(p.textures.size(), 1u);
  const uint32_t f = p.textures[0].flags;
  EXPECT_EQ((f >> CLPT_TEXTURE_WRAP_S_SHIFT) & 3u, CLPT_WRAP_CLAMP);
  EXPECT_EQ((f >> CLPT_TEXTURE_WRAP_T_SHIFT) & 3u, CLPT_WRAP_MIRROR);
  EXPECT_TRUE(f & CLPT_TEXTURE_MAG_NEAREST);
  EXPECT_TRUE(f & CLPT_TEXTURE_MIN_NEAREST);
  EXPECT_EQ((f >> CLPT_TEXTURE_MIP_SHIFT) & 3u, CLPT_MIP_NEAREST);
  EXPECT_FALSE(f & CLPT_TEXTURE_RGBA16);
}

TEST(Materials, BadReferencesAreErrorsNamingTheField) {
  {
    GltfBuilder b = textured(1);
    b.materials[0].base_texture = 7;
    const clpt::Error e = load_error(b.json());
    EXPECT_EQ(e.status(), CLPT_ERROR_PARSE);
    EXPECT_MESSAGE(e, "pbrMetallicRoughness.baseColorTexture");
    EXPECT_MESSAGE(e, "index 7");
  }
  {
    GltfBuilder b = textured(1);
    b.samplers.push_back("{\"wrapS\":1234}");
    b.textures[0].sampler = 0;
    const clpt::Error e = load_error(b.json());
    EXPECT_MESSAGE(e, "samplers[0]");
    EXPECT_MESSAGE(e, "wrapS 1234");
  }
  {
    GltfBuilder b = textured(1);
    b.materials[0].alpha_mode = "TRANSLUCENT";
    const clpt::Error e = load_error(b.json());
    EXPECT_MESSAGE(e, "alphaMode 'TRANSLUCENT'");
  }
  {
    GltfBuilder b = textured(1);
    b.materials[0].base_texture = 0;
    b.materials[0].base_info = ",\"extensions\":{\"KHR_texture_transform\":{\"scale\":[1]}}";
    const clpt::Error e = load_error(b.json());
    EXPECT_MESSAGE(e, "KHR_texture_transform");
    EXPECT_MESSAGE(e, "scale");
  }
}

// ---- KHR_materials_ior and KHR_materials_specular ----

TEST(Materials, IorAndSpecularFactorsAndTextures) {
  GltfBuilder b = textured(2);
  b.image_uris[1] = png_uri(1, 1, 4, [](int, int, int c) { return uint8_t(c == 3 ? 51 : 200); });
  b.extensions_used = {"KHR_materials_ior", "KHR_materials_specular", "KHR_texture_transform"};
  b.meshes[0].uvs1 = {0, 0, 1, 0, 1, 1, 0, 1};
  const std::string js = clpt_test::with_material_extensions(
      b.json(), 0,
      "\"KHR_materials_ior\":{\"ior\":1.33},\"KHR_materials_specular\":{\"specularFactor\":0.6,"
      "\"specularColorFactor\":[1.2,0.5,0],\"specularTexture\":{\"index\":1,\"texCoord\":1},"
      "\"specularColorTexture\":{\"index\":0,\"extensions\":{\"KHR_texture_transform\":{\"scale\":[2,3]}}}}");
  const clpt::Scene s = load(js);
  const clpt::SceneMaterial& m = s.materials[0];
  EXPECT_FLOAT_EQ(m.ior, 1.33f);
  EXPECT_FLOAT_EQ(m.specular, 0.6f);
  EXPECT_EQ(m.specular_color, glm::vec3(1.2f, 0.5f, 0.0f));
  EXPECT_EQ(m.specular_texture.texture, 1);
  EXPECT_EQ(m.specular_texture.texcoord, 1u);
  EXPECT_EQ(m.specular_color_texture.texture, 0);
  EXPECT_EQ(m.specular_color_texture.scale, glm::vec2(2.0f, 3.0f));
  // Both images are decoded (the slots are rendered); TEXCOORD_1 is loaded for the texture.
  EXPECT_EQ(s.images[0].width, 1u);
  EXPECT_EQ(s.images[1].width, 1u);
  EXPECT_EQ(s.texcoords[1].size(), s.positions.size());
  for (const std::string& w : s.warnings) EXPECT_EQ(w.find("KHR_materials"), std::string::npos) << w;

  const clpt::PackedScene p = clpt::pack_scene(s);
  const Material& d = p.materials[0];
  const double f0 = (0.33 / 2.33) * (0.33 / 2.33);
  EXPECT_NEAR(d.specular.x, f0 * 1.2, 1e-7);
  EXPECT_NEAR(d.specular.y, f0 * 0.5, 1e-7);
  EXPECT_EQ(d.specular.z, 0.0f);
  EXPECT_FLOAT_EQ(d.specular.w, 0.6f);
  ASSERT_EQ(p.textures.size(), 2u);
  EXPECT_NE(d.specular_texture.texture, CLPT_INVALID_INDEX);
  EXPECT_EQ(d.specular_texture.texcoord, 1u);
  EXPECT_NE(d.specular_color_texture.texture, CLPT_INVALID_INDEX);
  EXPECT_NEAR(d.specular_color_texture.m00, 2.0f, 1e-6f);
  EXPECT_NEAR(d.specular_color_texture.m11, 3.0f, 1e-6f);
  EXPECT_EQ(p.features & (CLPT_FEATURE_SPECULAR | CLPT_FEATURE_SPECULAR_TEXTURES | CLPT_FEATURE_TEXTURES |
                          CLPT_FEATURE_TEXCOORD_1),
            CLPT_FEATURE_SPECULAR | CLPT_FEATURE_SPECULAR_TEXTURES | CLPT_FEATURE_TEXTURES | CLPT_FEATURE_TEXCOORD_1);
  const std::string defines = clpt::feature_defines(p.features);
  EXPECT_NE(defines.find("-DCLPT_HAS_SPECULAR_TEXTURES"), std::string::npos) << defines;
  // The specular colour image is colour (sRGB), the specular image data: texel 200 stays raw in
  // the data texture's level 0.
  EXPECT_EQ(p.texels.size(), 2u);
}

// Without the extensions, and with the extensions at their defaults (ior 1.5, specular 1, colour
// 1), the layer is the bits of the default one (F0 0.04f, the constant of the default kernel) and
// the scene needs no specular code; ior 1 and 0 give F0 0 and 1.
TEST(Materials, DefaultLayerNeedsNoSpecularFeature) {
  auto packed = [](const std::string& members) {
    GltfBuilder b;
    b.materials.push_back(GltfMaterial{});
    b.meshes.push_back(quad());
    const std::string js = b.json();
    return clpt::pack_scene(load(members.empty() ? js : clpt_test::with_material_extensions(js, 0, members)));
  };
  for (const char* members : {"", "\"KHR_materials_ior\":{\"ior\":1.5}", "\"KHR_materials_ior\":{}",
                              "\"KHR_materials_specular\":{\"specularFactor\":1,\"specularColorFactor\":[1,1,1]}"}) {
    const clpt::PackedScene p = packed(members);
    EXPECT_EQ(p.materials[0].specular.x, 0.04f) << members;
    EXPECT_EQ(p.materials[0].specular.z, 0.04f) << members;
    EXPECT_EQ(p.materials[0].specular.w, 1.0f) << members;
    EXPECT_EQ(p.features & (CLPT_FEATURE_SPECULAR | CLPT_FEATURE_SPECULAR_TEXTURES), 0u) << members;
  }
  const clpt::PackedScene one = packed("\"KHR_materials_ior\":{\"ior\":1}");
  EXPECT_EQ(one.materials[0].specular.x, 0.0f);
  EXPECT_TRUE(one.features & CLPT_FEATURE_SPECULAR);
  const clpt::PackedScene zero = packed("\"KHR_materials_ior\":{\"ior\":0}");
  EXPECT_EQ(zero.materials[0].specular.y, 1.0f);
  const clpt::PackedScene off = packed("\"KHR_materials_specular\":{\"specularFactor\":0}");
  EXPECT_EQ(off.materials[0].specular.w, 0.0f);
  EXPECT_EQ(off.materials[0].specular.x, 0.04f);
  EXPECT_TRUE(off.features & CLPT_FEATURE_SPECULAR);
  EXPECT_FALSE(off.features & CLPT_FEATURE_SPECULAR_TEXTURES);
}

// (NaN and infinities cannot be written in JSON: the parser refuses them before the material is
// read, tests/data/bad/alpha_cutoff_nan.gltf.)
TEST(Materials, BadIorAndSpecularAreErrorsNamingTheField) {
  struct Bad {
    const char* members;
    const char* part;
  };
  const Bad bad[] = {
      {"\"KHR_materials_ior\":{\"ior\":-1}", "extensions.KHR_materials_ior.ior -1"},
      {"\"KHR_materials_ior\":{\"ior\":0.5}", "extensions.KHR_materials_ior.ior 0.5"},
      {"\"KHR_materials_ior\":{\"ior\":\"glass\"}", "extensions.KHR_materials_ior.ior is not a number"},
      {"\"KHR_materials_specular\":{\"specularFactor\":1.5}", "extensions.KHR_materials_specular.specularFactor 1.5"},
      {"\"KHR_materials_specular\":{\"specularFactor\":-0.1}", "specularFactor -0.1 is outside [0, 1]"},
      {"\"KHR_materials_specular\":{\"specularColorFactor\":[1,-1,0]}",
       "extensions.KHR_materials_specular.specularColorFactor[1] -1"},
      {"\"KHR_materials_specular\":{\"specularColorFactor\":[1,1]}", "specularColorFactor must have 3 components"},
      {"\"KHR_materials_specular\":{\"specularTexture\":{\"index\":9}}",
       "extensions.KHR_materials_specular.specularTexture: index 9"},
      {"\"KHR_materials_specular\":{\"specularColorTexture\":{\"index\":0,\"texCoord\":-1}}",
       "extensions.KHR_materials_specular.specularColorTexture.texCoord"},
      {"\"KHR_materials_specular\":{\"specularColorTexture\":3}",
       "extensions.KHR_materials_specular.specularColorTexture is not a textureInfo"},
  };
  for (const Bad& c : bad) {
    GltfBuilder b = textured(1);
    const clpt::Error e = load_error(clpt_test::with_material_extensions(b.json(), 0, c.members));
    EXPECT_NE(e.status(), CLPT_OK) << c.members;
    EXPECT_MESSAGE(e, c.part);
    EXPECT_MESSAGE(e, "materials[0]");
  }
}

// ---- Images ----

TEST(Images, Png8GreyAndRgbaJpegAnd16Bit) {
  GltfBuilder b;
  b.image_uris.push_back(png_uri(2, 1, 1, [](int x, int, int) { return uint8_t(x ? 200 : 10); }));
  b.image_uris.push_back(png_uri(1, 1, 4, [](int, int, int c) { return uint8_t(10 + 50 * c); }));
  std::vector<uint8_t> flat(8 * 8 * 3, 128);
  b.image_uris.push_back(clpt_test::data_uri("image/jpeg", clpt_test::encode_jpg(8, 8, 3, flat)));
  b.image_uris.push_back(clpt_test::data_uri(
      "image/png", clpt_test::encode_png16(2, 1, 3, {1000, 2000, 3000, 65535, 0, 40000})));
  GltfMaterial m;
  m.base_texture = 0;
  m.mr_texture = 1;
  m.emissive_texture = 2;
  m.normal_texture = 3;
  b.materials.push_back(m);
  for (int i = 0; i < 4; ++i) b.textures.push_back({i, -1});
  b.meshes.push_back(quad());
  const clpt::Scene s = load(b.json());
  ASSERT_EQ(s.images.size(), 4u);
  // Grey expands to RGB, alpha 255.
  const clpt::SceneImage& g = s.images[0];
  ASSERT_EQ(g.width, 2u);
  EXPECT_EQ(g.bits, 8u);
  EXPECT_EQ(std::vector<uint8_t>(g.texels8.begin(), g.texels8.end()),
            (std::vector<uint8_t>{10, 10, 10, 255, 200, 200, 200, 255}));
  EXPECT_EQ(std::vector<uint8_t>(s.images[1].texels8.begin(), s.images[1].texels8.end()),
            (std::vector<uint8_t>{10, 60, 110, 160}));
  // JPEG: lossy, but a flat image stays flat.
  ASSERT_EQ(s.images[2].width, 8u);
  for (uint8_t v : s.images[2].texels8) EXPECT_TRUE(v == 255 || std::abs(int(v) - 128) <= 2) << int(v);
  // 16 bits kept as 16 bits.
  const clpt::SceneImage& w = s.images[3];
  EXPECT_EQ(w.bits, 16u);
  EXPECT_EQ(w.texels16, (std::vector<uint16_t>{1000, 2000, 3000, 65535, 65535, 0, 40000, 65535}));
  const clpt::PackedScene p = clpt::pack_scene(s);
  // Texture order follows first use: base (0), metallicRoughness (1), normal (3), emissive (2).
  ASSERT_EQ(p.textures.size(), 4u);
  EXPECT_TRUE(p.textures[2].flags & CLPT_TEXTURE_RGBA16);
  const TextureLevel& l0 = p.texture_levels[p.textures[2].first_level];
  EXPECT_EQ(p.texels[l0.offset], 1000u | 2000u << 16);
  EXPECT_EQ(p.texels[l0.offset + 1], 3000u | 65535u << 16);
}

TEST(Images, ExternalFileAndMissingFile) {
  const std::string dir = std::string(CLPT_TEST_OUTPUT_DIR) + "/materials_images";
  std::filesystem::create_directories(dir);
  std::vector<uint8_t> px = {1, 2, 3, 4, 5, 6};
  const std::vector<uint8_t> png = clpt_test::encode_png8(2, 1, 3, px);
  std::ofstream(dir + "/albedo map.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
  GltfBuilder b = textured(0);
  b.image_uris.push_back("albedo%20map.png");  // URIs are percent-encoded
  b.textures.push_back({0, -1});
  b.materials[0].base_texture = 0;
  const clpt::Scene s = load(b.json(), dir);
  ASSERT_EQ(s.images[0].width, 2u);
  EXPECT_EQ(s.images[0].texels8[4], 4);

  b.image_uris[0] = "missing.png";
  const clpt::Error e = load_error(b.json(), dir);
  EXPECT_EQ(e.status(), CLPT_ERROR_IO);
  EXPECT_MESSAGE(e, "materials.gltf: images[0].uri 'missing.png'");
  EXPECT_MESSAGE(e, "no such file");
}

TEST(Images, UndecodableImageNamesTheImage) {
  GltfBuilder b = textured(0);
  b.image_uris.push_back(clpt_test::data_uri("image/png", {0x89, 'P', 'N', 'G', 1, 2, 3, 4, 5}));
  b.textures.push_back({0, -1});
  b.materials[0].emissive_texture = 0;
  const clpt::Error e = load_error(b.json());
  EXPECT_EQ(e.status(), CLPT_ERROR_PARSE);
  EXPECT_MESSAGE(e, "images[0].uri (data URI)");
  EXPECT_MESSAGE(e, "cannot decode");
  // The same junk referenced only by the (unapplied) occlusion slot is not decoded: no error.
  b.materials[0].emissive_texture = -1;
  b.materials[0].occlusion_texture = 0;
  EXPECT_NO_THROW(load(b.json()));
}

TEST(Images, GlbBufferViewImage) {
  // A GLB whose image lives in a buffer view of the binary chunk.
  std::vector<uint8_t> px = {9, 8, 7};
  const std::vector<uint8_t> png = clpt_test::encode_png8(1, 1, 3, px);
  std::vector<uint8_t> bin;
  const std::vector<float> pos = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const std::vector<float> uv = {0, 0, 1, 0, 0, 1};
  auto put = [&](const void* d, size_t n) {
    const size_t off = bin.size();
    bin.insert(bin.end(), static_cast<const uint8_t*>(d), static_cast<const uint8_t*>(d) + n);
    while (bin.size() % 4) bin.push_back(0);
    return off;
  };
  const size_t p_off = put(pos.data(), 36), uv_off = put(uv.data(), 24), img_off = put(png.data(), png.size());
  auto glb_with_image_length = [&](size_t image_length) {
    std::string js =
        "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":1},\"material\":0}]}],"
        "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}],"
        "\"textures\":[{\"source\":0}],\"images\":[{\"bufferView\":2,\"mimeType\":\"image/png\"}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
        "\"min\":[0,0,0],\"max\":[1,1,0]},{\"bufferView\":1,\"componentType\":5126,\"count\":3,\"type\":\"VEC2\"}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":" + std::to_string(p_off) + ",\"byteLength\":36},"
        "{\"buffer\":0,\"byteOffset\":" + std::to_string(uv_off) + ",\"byteLength\":24},"
        "{\"buffer\":0,\"byteOffset\":" + std::to_string(img_off) + ",\"byteLength\":" +
        std::to_string(image_length) + "}],\"buffers\":[{\"byteLength\":" + std::to_string(bin.size()) + "}]}";
    while (js.size() % 4) js += ' ';
    std::vector<uint8_t> out;
    auto u32 = [&](uint32_t v) {
      for (int k = 0; k < 4; ++k) out.push_back(uint8_t(v >> (8 * k)));
    };
    u32(0x46546C67u);
    u32(2);
    u32(uint32_t(12 + 8 + js.size() + 8 + bin.size()));
    u32(uint32_t(js.size()));
    u32(0x4E4F534Au);
    out.insert(out.end(), js.begin(), js.end());
    u32(uint32_t(bin.size()));
    u32(0x004E4942u);
    out.insert(out.end(), bin.begin(), bin.end());
    return out;
  };
  const std::vector<uint8_t> good = glb_with_image_length(png.size());
  const clpt::Scene s = clpt::load_gltf_memory(good.data(), good.size(), "", "image.glb");
  ASSERT_EQ(s.images[0].width, 1u);
  EXPECT_EQ(s.images[0].texels8[0], 9);
  const std::vector<uint8_t> bad = glb_with_image_length(bin.size() * 4);
  try {
    clpt::load_gltf_memory(bad.data(), bad.size(), "", "image.glb");
    ADD_FAILURE() << "an image view past its buffer must fail";
  } catch (const clpt::Error& e) {
    EXPECT_MESSAGE(e, "images[0].bufferView 2");
    EXPECT_MESSAGE(e, "exceeds its buffer");
  }
}

TEST(Images, MutatedEmbeddedImagesNeverCrash) {
  // PNG (8 and 16 bit) and JPEG data URIs with random bytes changed: every load either succeeds
  // with consistent images or fails with a clpt::Error naming the file. (Longer runs under ASan:
  // CLPT_IMAGE_FUZZ_ITERATIONS.)
  std::vector<uint8_t> px(16 * 16 * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t(i * 37);
  std::vector<uint16_t> px16(8 * 8 * 4);
  for (size_t i = 0; i < px16.size(); ++i) px16[i] = uint16_t(i * 1021);
  const std::vector<std::vector<uint8_t>> files = {clpt_test::encode_png8(16, 16, 3, px),
                                                   clpt_test::encode_png16(8, 8, 4, px16),
                                                   clpt_test::encode_jpg(16, 16, 3, px)};
  const char* env = std::getenv("CLPT_IMAGE_FUZZ_ITERATIONS");
  const int iterations = env ? std::atoi(env) : 1500;
  std::mt19937 rng(99);
  int loaded = 0, rejected = 0;
  for (int it = 0; it < iterations; ++it) {
    std::vector<uint8_t> f = files[size_t(it) % files.size()];
    const int edits = 1 + int(rng() % 4);
    for (int k = 0; k < edits; ++k) f[rng() % f.size()] = uint8_t(rng());
    if (rng() % 8 == 0) f.resize(rng() % f.size());  // truncated
    GltfBuilder b = textured(0);
    b.image_uris.push_back(clpt_test::data_uri(it % 3 == 2 ? "image/jpeg" : "image/png", f));
    b.textures.push_back({0, -1});
    b.materials[0].base_texture = 0;
    try {
      const clpt::Scene sc = load(b.json());
      const clpt::SceneImage& im = sc.images[0];
      ASSERT_GT(im.width, 0u);
      ASSERT_EQ(im.bits == 16 ? im.texels16.size() : im.texels8.size(), size_t(im.width) * im.height * 4);
      clpt::pack_scene(sc);
      ++loaded;
    } catch (const clpt::Error& e) {
      ++rejected;
      ASSERT_NE(std::string(e.what()).find("materials.gltf"), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(rejected, 0);
  EXPECT_GT(loaded, 0);
}

// ---- Mip chains ----

clpt::SceneImage image8(uint32_t w, uint32_t h, const std::vector<uint8_t>& rgba) {
  clpt::SceneImage im;
  im.width = w;
  im.height = h;
  im.texels8 = rgba;
  return im;
}

uint8_t channel(uint32_t texel, int c) { return uint8_t(texel >> (8 * c)); }

TEST(Mipmaps, BoxFilterInLinearLightForColourRawForData) {
  // 2×2: two black and two white texels; alpha 0 and 255.
  const clpt::SceneImage im =
      image8(2, 2, {0, 0, 0, 0, 255, 255, 255, 255, 0, 0, 0, 0, 255, 255, 255, 255});
  std::vector<uint32_t> texels;
  std::vector<TextureLevel> levels;
  clpt::append_mip_chain(im, true, 32, &texels, &levels);
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_EQ(levels[1].width, 1u);
  EXPECT_EQ(levels[1].offset, 4u);
  // Colour: linear average 0.5 re-encoded: sRGB(0.5) = 0.7354 → 188; alpha averaged linearly.
  EXPECT_EQ(channel(texels[4], 0), uint8_t(std::lround(clpt::linear_to_srgb(0.5) * 255)));
  EXPECT_EQ(channel(texels[4], 0), 188);
  EXPECT_EQ(channel(texels[4], 3), 128);
  texels.clear();
  levels.clear();
  clpt::append_mip_chain(im, false, 32, &texels, &levels);
  EXPECT_EQ(channel(texels[4], 0), 128);  // data: the stored values averaged
  // max_levels 1: level 0 only.
  texels.clear();
  levels.clear();
  clpt::append_mip_chain(im, false, 1, &texels, &levels);
  EXPECT_EQ(levels.size(), 1u);
  EXPECT_EQ(texels.size(), 4u);
}

TEST(Mipmaps, OddSizesWeighCoverage) {
  // 3×1 → 1×1: each source texel covers a third.
  const clpt::SceneImage im = image8(3, 1, {0, 0, 0, 255, 90, 0, 0, 255, 255, 0, 0, 255});
  std::vector<uint32_t> texels;
  std::vector<TextureLevel> levels;
  clpt::append_mip_chain(im, false, 32, &texels, &levels);
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_EQ(channel(texels[3], 0), 115);  // (0 + 90 + 255) / 3
  EXPECT_EQ(clpt::mip_level_count(5, 3), 3u);  // 5×3, 2×1, 1×1
  EXPECT_EQ(clpt::mip_level_count(1, 1), 1u);
  EXPECT_EQ(clpt::mip_level_count(2048, 2048), 12u);
}

TEST(Mipmaps, SrgbCurveIsExact) {
  EXPECT_NEAR(clpt::srgb_to_linear(0.5), 0.214041140, 1e-9);
  EXPECT_NEAR(clpt::srgb_to_linear(0.04), 0.04 / 12.92, 1e-12);
  for (int i = 0; i <= 255; ++i) EXPECT_NEAR(clpt::linear_to_srgb(clpt::srgb_to_linear(i / 255.0)), i / 255.0, 1e-12);
}

// ---- Packing ----

TEST(Packing, OctahedralNormalsAndTangents) {
  std::mt19937 rng(7);
  std::normal_distribution<float> g;
  double worst_n = 0.0, worst_t = 0.0;
  for (int i = 0; i < 20000; ++i) {
    glm::vec3 n = glm::normalize(glm::vec3(g(rng), g(rng), g(rng)));
    if (i < 6) n = glm::vec3(0.0f), n[i % 3] = i < 3 ? 1.0f : -1.0f;  // the axes
    // Angle between unit vectors, accurate near 0 (acos of a float dot product is not).
    auto angle = [](const glm::vec3& a, const glm::vec3& b) {
      return 2.0 * std::asin(std::min(1.0, glm::length(glm::dvec3(a) - glm::dvec3(b)) / 2.0));
    };
    const glm::vec3 dn = clpt::decode_normal_oct(clpt::encode_normal_oct(n));
    worst_n = std::max(worst_n, angle(dn, n));
    const float w = i % 2 ? 1.0f : -1.0f;
    const glm::vec4 dt = clpt::decode_tangent_oct(clpt::encode_tangent_oct(glm::vec4(n, w)));
    worst_t = std::max(worst_t, angle(glm::vec3(dt), n));
    ASSERT_EQ(dt.w, w);
  }
  EXPECT_LT(worst_n, 5e-5) << "normals: 2 x 16 bits";
  EXPECT_LT(worst_t, 1e-4) << "tangents: 16 + 15 bits";
}

TEST(Packing, ArraysOnlyWhenUsedAndFeatureDefines) {
  // UVs and no textures: no UV array, no texture feature; COLOR_0: colours.
  GltfBuilder b;
  b.materials.push_back(GltfMaterial{});
  b.meshes.push_back(quad());
  b.meshes[0].colors = {1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 0.5f, 1, 1, 1, 1};
  const clpt::Scene s = load(b.json());
  EXPECT_TRUE(s.texcoords[0].empty());
  ASSERT_EQ(s.colors.size(), 4u);
  EXPECT_EQ(s.colors[2], glm::vec4(0, 0, 1, 0.5f));
  const clpt::PackedScene p = clpt::pack_scene(s);
  EXPECT_TRUE(p.texcoords[0].empty());
  EXPECT_TRUE(p.tangents.empty());
  EXPECT_TRUE(p.texels.empty());
  ASSERT_EQ(p.colors.size(), 8u);
  EXPECT_EQ(p.colors[4], 0u);                      // vertex 2: R 0, G 0
  EXPECT_EQ(p.colors[5], 65535u | 32768u << 16);   // B 1, A 0.5
  EXPECT_EQ(p.features & (CLPT_FEATURE_TEXTURES | CLPT_FEATURE_NORMAL_MAPS), 0u);
  EXPECT_TRUE(p.features & CLPT_FEATURE_VERTEX_COLORS);
  EXPECT_EQ(p.normals.size(), 4u);
  const std::string d = clpt::feature_defines(p.features);
  EXPECT_NE(d.find("-DCLPT_HAS_VERTEX_COLORS"), std::string::npos) << d;
  EXPECT_EQ(d.find("-DCLPT_HAS_TEXTURES"), std::string::npos) << d;

  // Every feature's define.
  const std::string all = clpt::feature_defines(CLPT_FEATURE_ALL);
  for (const char* f : {"EMISSIVE", "SUN", "VERTEX_NORMALS", "TEXTURES", "NORMAL_MAPS", "VERTEX_COLORS",
                        "ALPHA_MASK", "ALPHA_BLEND", "SINGLE_SIDED", "TEXCOORD_1", "SPECULAR",
                        "SPECULAR_TEXTURES"})
    EXPECT_NE(all.find(std::string("-DCLPT_HAS_") + f), std::string::npos) << f;

  // The "all features" packing fills every array.
  clpt::PackOptions o;
  o.all_features = true;
  const clpt::PackedScene pa = clpt::pack_scene(s, {}, o);
  EXPECT_EQ(pa.features, CLPT_FEATURE_ALL);
  EXPECT_EQ(pa.texcoords[0].size(), 8u);
  EXPECT_EQ(pa.texcoords[1].size(), 8u);
  EXPECT_EQ(pa.tangents.size(), 4u);
}

TEST(Packing, TexturedMaterialAndEmissionWeight) {
  GltfBuilder b;
  // A 2×1 emissive texture: one white and one black texel: mean luminance 0.5.
  b.image_uris.push_back(png_uri(2, 1, 3, [](int x, int, int) { return uint8_t(x ? 0 : 255); }));
  b.textures.push_back({0, -1});
  GltfMaterial m;
  m.emissive[0] = m.emissive[1] = m.emissive[2] = 2.0f / 3.0f;
  m.emissive_strength = 3.0f;  // emission factor 2
  m.emissive_texture = 0;
  m.base_texture = 0;  // the same image as colour twice: one device texture
  b.materials.push_back(m);
  b.meshes.push_back(quad());
  const clpt::PackedScene p = clpt::pack_scene(load(b.json()));
  ASSERT_EQ(p.textures.size(), 1u);
  EXPECT_EQ(p.materials[0].emissive_texture.texture, 0u);
  EXPECT_EQ(p.materials[0].base_color_texture.texture, 0u);
  EXPECT_NEAR(p.materials[0].emission.x, 2.0f, 1e-5f);
  EXPECT_NEAR(p.materials[0].emission.w, 2.0f * 0.5f, 1e-5f) << "luminance × mean texture luminance";
  EXPECT_NEAR(p.emissive_total_power, 1.0f * 1.0f, 1e-5f);  // weight × area 1
  EXPECT_EQ(p.texture_levels.size(), 2u);
  EXPECT_NEAR(p.textures[0].lod_bias, 0.5f, 1e-6f);  // 0.5·log2(2·1)
  EXPECT_TRUE(p.features & CLPT_FEATURE_TEXTURES);
  EXPECT_TRUE(p.features & CLPT_FEATURE_EMISSIVE_TRIANGLES);
  EXPECT_EQ(p.texcoords[0].size(), 8u);
  EXPECT_EQ(p.texcoords[0][1], 1.0f);  // vertex 0: (0, 1)
}

}  // namespace
