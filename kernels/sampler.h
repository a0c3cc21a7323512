/* kernels/sampler.h — sample values as a pure function of (pixel, sample index, dimension, seed).
 *
 * No state is shared between work-items and nothing depends on launch order, so any range of sample
 * indices can be rendered by any launch on any device and the sums add up to the same image. Each
 * path derives one 32-bit key from (seed, pixel, sample); dimension d of that path is a hash of the
 * key and d. The hash is Chris Wellons' "triple32"-style integer mixer (low bias, full avalanche).
 * (Independent uniform samples; a low-discrepancy sequence replaces this in a later issue.) */
#ifndef CLPT_SAMPLER_H
#define CLPT_SAMPLER_H

uint hash_u32(uint x) {
  x ^= x >> 17;
  x *= 0xed5ad4bbu;
  x ^= x >> 11;
  x *= 0xac4c1b51u;
  x ^= x >> 15;
  x *= 0x31848babu;
  x ^= x >> 14;
  return x;
}

typedef struct Sampler {
  uint key;       /* hash of (seed, pixel, sample index) */
  uint dimension; /* next dimension to hand out */
} Sampler;

Sampler sampler_start(uint seed, uint pixel, uint sample_index, uint flags) {
  (void)flags;
  Sampler s;
  s.key = hash_u32(sample_index ^ hash_u32(pixel ^ hash_u32(seed + 0x9e3779b9u)));
  s.dimension = 0u;
  return s;
}

/* Uniform in [0, 1): the top 24 bits, so the float is exact and never rounds up to 1. */
float sampler_next(Sampler* s) {
  uint h = hash_u32(s->key ^ hash_u32(s->dimension * 0x85ebca6bu + 0x68e31da4u));
  s->dimension += 1u;
  return (float)(h >> 8) * (1.0f / 16777216.0f);
}

#endif /* CLPT_SAMPLER_H */
