// host/film — the error estimate of a progressive render from two half-films: successive batches
// of samples go to two host-side sums (each batch to the half with fewer samples), and the spread
// of the two half means estimates the variance of the full mean.
//
// Per pixel p and colour channel c, with half means a, b (n_a, n_b samples), full mean m
// (N = n_a + n_b):
//     var(m) ≈ (a − b)² · n_a · n_b / N²          ((a − b)² / 4 for equal halves)
//     relMSE ≈ mean over p, c of var(m) / (m² + 0.01)
// (0.01 as in the references' relMSE, ../shared/references/README.md). The numerator is unbiased
// for independent samples. Known biases: (1) m² in the denominator is itself noisy (E[m²] =
// μ² + var(m)), so at very low spp the estimate is a little low where μ is small; (2) it measures
// noise only — a systematic difference from a reference (another BRDF, a bug) is invisible to it;
// (3) with a low-discrepancy sampler the samples of one pixel are negatively correlated, and the
// full mean of both halves is better stratified than the halves, so the estimate tends to be high
// (conservative) there; (4) one estimate of a few thousand pixels is itself noisy (a few %).
#pragma once
#include <cstdint>
#include <vector>

namespace clpt {

class ErrorHalves {
 public:
  // Folds the film's samples since the last call into the half with fewer samples. sums: 4 floats a
  // pixel (rgb sum, alpha sum), counts: samples a pixel. A film that shrank (fewer samples, another
  // size, a sum that went down: it was reset) starts the halves over.
  void add(uint32_t width, uint32_t height, const float* sums, const uint32_t* counts);
  // The relMSE estimate above, or +inf while a half is empty.
  double relmse() const;
  // Samples per pixel in each half (pixel 0).
  uint32_t half_samples(int half) const;
  void clear();

 private:
  uint32_t width_ = 0, height_ = 0;
  std::vector<double> half_[2];           // rgb sums per pixel
  std::vector<uint32_t> half_count_[2];   // samples per pixel
  std::vector<float> last_sums_;          // the film at the last call
  std::vector<uint32_t> last_counts_;
};

}  // namespace clpt
