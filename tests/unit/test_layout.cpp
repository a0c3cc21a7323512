// The shared layout (kernels/shared/layout.h) as the device compiler sees it must match the host:
// a kernel writes sizeof/offsetof of every shared struct back and the test compares them.
#include <cstddef>

#include "test_util.h"
#include "shared/layout.h"

namespace {

std::vector<uint32_t> host_layout() {
  return {
      sizeof(BvhChild), offsetof(BvhChild, index), offsetof(BvhChild, max_x), offsetof(BvhChild, count),
      sizeof(BvhNode), offsetof(BvhNode, child) + sizeof(BvhChild),
      sizeof(WideBvhNode), offsetof(WideBvhNode, exps_imask), offsetof(WideBvhNode, child_base),
      offsetof(WideBvhNode, meta_hi), offsetof(WideBvhNode, qlo_x), offsetof(WideBvhNode, qlo_z),
      offsetof(WideBvhNode, qhi_x), offsetof(WideBvhNode, qhi_z),
      sizeof(TriangleGeom), offsetof(TriangleGeom, v1), offsetof(TriangleGeom, v2),
      sizeof(TriangleShade), offsetof(TriangleShade, i2), offsetof(TriangleShade, material),
      sizeof(TextureRef), offsetof(TextureRef, m01), offsetof(TextureRef, m02), offsetof(TextureRef, texture),
      offsetof(TextureRef, m10), offsetof(TextureRef, m11), offsetof(TextureRef, m12),
      offsetof(TextureRef, texcoord),
      sizeof(Material), offsetof(Material, emission), offsetof(Material, metallic),
      offsetof(Material, roughness), offsetof(Material, flags), offsetof(Material, alpha_cutoff),
      offsetof(Material, normal_scale), offsetof(Material, base_color_texture),
      offsetof(Material, metallic_roughness_texture), offsetof(Material, normal_texture),
      offsetof(Material, emissive_texture), offsetof(Material, specular),
      offsetof(Material, specular_texture), offsetof(Material, specular_color_texture),
      sizeof(Texture), offsetof(Texture, level_count), offsetof(Texture, flags), offsetof(Texture, lod_bias),
      sizeof(TextureLevel), offsetof(TextureLevel, width), offsetof(TextureLevel, height),
      sizeof(EmissiveTriangle), offsetof(EmissiveTriangle, threshold), offsetof(EmissiveTriangle, alias),
      offsetof(EmissiveTriangle, pmf),
      sizeof(Camera), offsetof(Camera, forward), offsetof(Camera, up), offsetof(Camera, tan_half_fov_y),
      offsetof(Camera, aspect), offsetof(Camera, projection),
      sizeof(RenderParams), offsetof(RenderParams, sun_direction), offsetof(RenderParams, sun_radiance),
      offsetof(RenderParams, background), offsetof(RenderParams, width), offsetof(RenderParams, height),
      offsetof(RenderParams, sample_begin), offsetof(RenderParams, sample_count),
      offsetof(RenderParams, seed), offsetof(RenderParams, max_depth),
      offsetof(RenderParams, triangle_count), offsetof(RenderParams, emissive_count),
      offsetof(RenderParams, emissive_total_power), offsetof(RenderParams, row_begin),
      offsetof(RenderParams, flags), offsetof(RenderParams, env_cos_rotation),
      offsetof(RenderParams, env_sin_rotation), offsetof(RenderParams, env_strength),
      offsetof(RenderParams, env_sampling), offsetof(RenderParams, env_width),
      offsetof(RenderParams, env_height), offsetof(RenderParams, sun_one_minus_cos),
      offsetof(RenderParams, punctual_count),
      sizeof(PunctualLight), offsetof(PunctualLight, direction), offsetof(PunctualLight, intensity),
      offsetof(PunctualLight, angle_scale), offsetof(PunctualLight, angle_offset),
      offsetof(PunctualLight, threshold), offsetof(PunctualLight, alias),
      sizeof(RayRecord), offsetof(RayRecord, direction),
      sizeof(HitRecord), offsetof(HitRecord, u), offsetof(HitRecord, v), offsetof(HitRecord, triangle),
      0xC1A0C1A0u,
  };
}

TEST(Layout, DeviceMatchesHost) {
  clpt::DeviceEntry dev;
  if (!clpt_test::internal_test_device(&dev)) GTEST_SKIP() << "no OpenCL device '" << clpt_test::device_spec() << "'";
  clpt::DeviceQueue q(dev);
  cl_program program = clpt_test::build_test_program(q, "tests/layout_query.cl");
  cl_int err = CL_SUCCESS;
  cl_kernel kernel = clCreateKernel(program, "layout_query", &err);
  ASSERT_EQ(err, CL_SUCCESS);
  std::vector<uint32_t> expected = host_layout();
  std::vector<uint32_t> got(expected.size() + 8, 0);
  clpt::DeviceBuffer out(q.context(), CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, got.size() * 4, got.data(),
                         "layout output");
  clpt::set_kernel_args(kernel, "layout_query", out.get());
  size_t global = 1;
  ASSERT_EQ(clEnqueueNDRangeKernel(q.queue(), kernel, 1, nullptr, &global, nullptr, 0, nullptr, nullptr),
            CL_SUCCESS);
  ASSERT_EQ(clEnqueueReadBuffer(q.queue(), out.get(), CL_TRUE, 0, got.size() * 4, got.data(), 0, nullptr,
                                nullptr),
            CL_SUCCESS);
  for (size_t i = 0; i < expected.size(); ++i)
    EXPECT_EQ(got[i], expected[i]) << "layout value #" << i << " differs between host and device";
  EXPECT_EQ(got[expected.size()], 0u) << "the device wrote more values than the host expects";
  clReleaseKernel(kernel);
  clReleaseProgram(program);
}

}  // namespace
