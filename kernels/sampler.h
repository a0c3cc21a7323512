/* kernels/sampler.h — sample values as a pure function of (seed, pixel, sample index, dimension).
 *
 * No state is shared between work-items and nothing depends on launch order, so any range of sample
 * indices can be rendered by any launch on any device and the sums add up to the same image.
 *
 * Two samplers, chosen per launch by RenderParams.flags:
 *
 * - Owen-scrambled Sobol (the default), after Burley 2020, "Practical Hash-based Owen Scrambling"
 *   (JCGT 9(4)), in its "padded 2D" form: dimensions are taken in pairs (2g, 2g+1); each pair is
 *   Sobol dimensions 0 and 1 (van der Corput and the x + 1 polynomial, a (0,2)-sequence) of the sample
 *   index shuffled for this (pixel, pair) by a nested-uniform Owen scramble of the index, and each of
 *   the two values is Owen-scrambled again by a hash of (pixel, dimension). So, for every pixel and
 *   every pair, the first 2^k samples (any aligned block of 2^k samples, in fact) are a (0,k,2)-net;
 *   pixels and pairs are decorrelated by their independent scrambles. Why pairs and not groups of 4
 *   Sobol dimensions: no other pair of Sobol dimensions is a (0,2)-sequence (dimensions 2 and 3 of
 *   the Joe-Kuo table have t = 1 at 2^8 points), and the integrator consumes its numbers in 1D and 2D
 *   pieces (jitter, light sample, BSDF sample); a 2D sample is best taken at an even dimension
 *   (sampler_next_2d skips to one).
 * - Independent uniform numbers (CLPT_RENDER_INDEPENDENT_SAMPLER, the comparison baseline): each path
 *   derives one key from (seed, pixel, sample); dimension d is a hash of the key and d.
 *
 * Sample indices are 32-bit (any index below 2^32). Values are in [0, 1), never 1: the top 24 bits
 * of a 32-bit fraction, so the float is exact. */
#ifndef CLPT_SAMPLER_H
#define CLPT_SAMPLER_H

#include "shared/layout.h" /* CLPT_RENDER_INDEPENDENT_SAMPLER */

/* Chris Wellons' "triple32"-style integer mixer (low bias, full avalanche). */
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

/* OpenCL C 1.2 has no bit reversal built-in. */
uint reverse_bits_u32(uint x) {
  x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
  x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
  x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
  x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
  return (x >> 16) | (x << 16);
}

/* A hashed permutation of 32-bit words in which bit k of the result depends only on bits 0…k of the
 * input: every step is an addition, an odd multiplication or x ^= x·(even), each of which carries
 * information only towards higher bits. Applied to bit-reversed fractions (below), bit k becomes the
 * k-th binary digit after the point, and "depends only on the digits before it" is exactly Owen's
 * nested uniform scramble (Laine & Karras 2011; this mix of steps and multipliers is Vegdahl's 2021
 * improvement of their hash, as recommended by Burley). */
uint owen_permutation(uint x, uint seed) {
  x ^= x * 0x3d20adeau;
  x += seed;
  x *= (seed >> 16) | 1u;
  x ^= x * 0x05526c56u;
  x ^= x * 0x53a22864u;
  return x;
}

/* Owen scramble of a 32-bit binary fraction x / 2^32 (digit 1 = the most significant bit). */
uint owen_scramble(uint x, uint seed) {
  return reverse_bits_u32(owen_permutation(reverse_bits_u32(x), seed));
}

/* Sobol dimension 1 (primitive polynomial x + 1, direction number m1 = 1), bit-reversed: the
 * direction vectors v_1 = 2^31, v_{k+1} = v_k ^ (v_k >> 1) are the rows of the Pascal matrix mod 2,
 * so (Lucas) digit i of the value (i = 0 the most significant) is the XOR of the index bits k whose
 * binary digits contain i's (k ⊇ i). With digit i stored as bit i, that is the superset-XOR
 * transform of the index's bits, computed in five shift-and-mask steps instead of a loop over the
 * 32 index bits: reverse_bits_u32(sobol_dim1_reversed(i)) is the textbook dimension-1 value. */
uint sobol_dim1_reversed(uint index) {
  uint z = index;
  z ^= (z >> 1) & 0x55555555u;
  z ^= (z >> 2) & 0x33333333u;
  z ^= (z >> 4) & 0x0f0f0f0fu;
  z ^= (z >> 8) & 0x00ff00ffu;
  z ^= (z >> 16) & 0x0000ffffu;
  return z;
}

typedef struct Sampler {
  uint key;         /* independent: hash of (seed, pixel, sample); Sobol: hash of (seed, pixel) */
  uint index;       /* sample index */
  uint dimension;   /* next dimension to hand out */
  uint independent; /* 1: independent numbers; 0: Owen-scrambled Sobol */
  uint shuffled;    /* Sobol: the shuffled index of the current pair (set at its even dimension) */
  uint pair_seed;   /* Sobol: the scramble seed of the current pair */
} Sampler;

Sampler sampler_start(uint seed, uint pixel, uint sample_index, uint flags) {
  Sampler s;
  const uint pixel_key = hash_u32(pixel ^ hash_u32(seed + 0x9e3779b9u));
  s.independent = (flags & CLPT_RENDER_INDEPENDENT_SAMPLER) ? 1u : 0u;
  s.key = s.independent ? hash_u32(sample_index ^ pixel_key) : pixel_key;
  s.index = sample_index;
  s.dimension = 0u;
  s.shuffled = 0u;
  s.pair_seed = 0u;
  return s;
}

/* The 32-bit fraction of the next dimension. */
uint sampler_next_bits(Sampler* s) {
  const uint d = s->dimension;
  s->dimension += 1u;
  if (s->independent) return hash_u32(s->key ^ hash_u32(d * 0x85ebca6bu + 0x68e31da4u));
  if ((d & 1u) == 0u) {
    /* A new pair: its own shuffle of the sample indices (an Owen scramble of the index read as a
     * fraction maps each aligned block of 2^k indices onto an aligned block of 2^k indices, so the
     * shuffled first 2^k samples are still a (0,k,2)-net), and its own value scrambles. */
    s->pair_seed = hash_u32(s->key + (d >> 1) * 0x9e3779b9u);
    s->shuffled = owen_scramble(s->index, s->pair_seed);
  }
  /* owen_scramble(x) = reverse(permutation(reverse(x))), and both values are cheapest reversed:
   * reverse(van der Corput(i)) = i, reverse(Sobol dimension 1 of i) = sobol_dim1_reversed(i). */
  const uint x_reversed = (d & 1u) ? sobol_dim1_reversed(s->shuffled) : s->shuffled;
  return reverse_bits_u32(
      owen_permutation(x_reversed, hash_u32(s->pair_seed + 0x165667b1u + (d & 1u) * 0x9e3779b9u)));
}

/* Uniform in [0, 1): the top 24 bits, so the float is exact and never rounds up to 1. */
float sampler_next(Sampler* s) { return (float)(sampler_next_bits(s) >> 8) * (1.0f / 16777216.0f); }

/* Dimensions a kernel variant does not use (a light or feature compiled out): skipped without being
 * computed, so every variant gives each use the same dimensions. */
void sampler_skip(Sampler* s, uint count) { s->dimension += count; }

void sampler_skip_2d(Sampler* s) { s->dimension += (s->dimension & 1u) + 2u; }

/* A 2D sample from one Sobol pair: skips to the next even dimension first (one dimension is left
 * unused when the count so far is odd), so the two values are a stratified pair. */
float2 sampler_next_2d(Sampler* s) {
  s->dimension += s->dimension & 1u;
  float2 u;
  u.x = sampler_next(s);
  u.y = sampler_next(s);
  return u;
}

#endif /* CLPT_SAMPLER_H */
