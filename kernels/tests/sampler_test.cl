/* kernels/tests/sampler_test.cl — the sample streams of kernels/sampler.h on host-chosen inputs, for
 * the statistical tests of tests/unit/test_sampler.cpp. One work-item per (pixel, sample); it writes
 * `dims` consecutive values starting at dimension 0, as the integrator draws them. */
#include "sampler.h"

/* out[((p · sample_count) + s) · dims + d] = dimension d of sample sample_begin + s of pixel
 * pixel_begin + p · pixel_stride. */
__kernel void sampler_values(uint seed, uint pixel_begin, uint pixel_stride, uint sample_begin,
                             uint sample_count, uint dims, uint flags, __global float* out) {
  const uint s = (uint)get_global_id(0);
  const uint p = (uint)get_global_id(1);
  if (s >= sample_count) return;
  Sampler smp = sampler_start(seed, pixel_begin + p * pixel_stride, sample_begin + s, flags);
  __global float* o = out + ((size_t)p * sample_count + s) * dims;
  for (uint d = 0; d < dims; ++d) o[d] = sampler_next(&smp);
}

/* sampler_next_2d after `skip` 1D values: out[i] = (x, y, dimension after the pair). */
__kernel void sampler_pairs(uint seed, uint pixel, uint skip, uint flags, __global float4* out) {
  const uint s = (uint)get_global_id(0);
  Sampler smp = sampler_start(seed, pixel, s, flags);
  for (uint d = 0; d < skip; ++d) (void)sampler_next(&smp);
  const float2 u = sampler_next_2d(&smp);
  out[s] = (float4)(u.x, u.y, (float)smp.dimension, 0.0f);
}
