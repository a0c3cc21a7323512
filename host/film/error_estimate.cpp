#include "film/error_estimate.h"

#include <cmath>
#include <limits>

namespace clpt {

void ErrorHalves::clear() {
  width_ = height_ = 0;
  for (int h = 0; h < 2; ++h) {
    half_[h].clear();
    half_count_[h].clear();
  }
  last_sums_.clear();
  last_counts_.clear();
}

void ErrorHalves::add(uint32_t width, uint32_t height, const float* sums, const uint32_t* counts) {
  const size_t n = size_t(width) * height;
  bool restart = width != width_ || height != height_ || last_counts_.size() != n;
  for (size_t i = 0; i < n && !restart; ++i) {
    if (counts[i] < last_counts_[i]) restart = true;
    for (size_t c = 0; c < 3 && !restart; ++c)
      if (sums[4 * i + c] < last_sums_[4 * i + c]) restart = true;  // sums only ever grow
  }
  if (restart) {
    width_ = width;
    height_ = height;
    for (int h = 0; h < 2; ++h) {
      half_[h].assign(3 * n, 0.0);
      half_count_[h].assign(n, 0u);
    }
    last_sums_.assign(4 * n, 0.0f);
    last_counts_.assign(n, 0u);
  }
  if (n == 0 || counts[0] == last_counts_[0]) return;  // nothing new (whole passes: pixel 0 tells)
  const int h = half_count_[0][0] <= half_count_[1][0] ? 0 : 1;
  for (size_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < 3; ++c)
      half_[h][3 * i + c] += double(sums[4 * i + c]) - double(last_sums_[4 * i + c]);
    half_count_[h][i] += counts[i] - last_counts_[i];
  }
  last_sums_.assign(sums, sums + 4 * n);
  last_counts_.assign(counts, counts + n);
}

double ErrorHalves::relmse() const {
  const size_t n = size_t(width_) * height_;
  double total = 0.0;
  size_t terms = 0;
  for (size_t i = 0; i < n; ++i) {
    const double na = half_count_[0][i], nb = half_count_[1][i];
    if (na == 0 || nb == 0) return std::numeric_limits<double>::infinity();
    const double nn = na + nb;
    for (size_t c = 0; c < 3; ++c) {
      const double sa = half_[0][3 * i + c], sb = half_[1][3 * i + c];
      const double a = sa / na, b = sb / nb, m = (sa + sb) / nn;
      const double var = (a - b) * (a - b) * na * nb / (nn * nn);
      if (std::isfinite(var) && std::isfinite(m)) total += var / (m * m + 0.01);
      ++terms;
    }
  }
  return terms ? total / double(terms) : std::numeric_limits<double>::infinity();
}

uint32_t ErrorHalves::half_samples(int half) const {
  return half_count_[half & 1].empty() ? 0u : half_count_[half & 1][0];
}

}  // namespace clpt
