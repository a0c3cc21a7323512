// Per-pixel statistics for comparing renders: Welch's t-test per pixel and channel with a
// Šidák-corrected significance, Mitsuba 3's test_renders method adapted to batch estimates of the
// variance (each image is the mean of B independent batches; the variance of the mean is the
// batches' sample variance / B, so the statistic is Student-t with Welch–Satterthwaite dof).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace clpt_test {

// Continued fraction of the regularized incomplete beta function (modified Lentz).
inline double beta_cf(double a, double b, double x) {
  const double tiny = 1e-300;
  double qab = a + b, qap = a + 1.0, qam = a - 1.0, c = 1.0, d = 1.0 - qab * x / qap;
  if (std::fabs(d) < tiny) d = tiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m < 500; ++m) {
    int m2 = 2 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < 1e-14) break;
  }
  return h;
}

inline double incomplete_beta(double a, double b, double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  double bt = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) +
                       b * std::log(1.0 - x));
  if (x < (a + 1.0) / (a + b + 2.0)) return bt * beta_cf(a, b, x) / a;
  return 1.0 - bt * beta_cf(b, a, 1.0 - x) / b;
}

// Two-sided p-value of Student's t with `dof` degrees of freedom.
inline double student_t_p_two_sided(double t, double dof) {
  return incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t));
}

struct BatchImage {
  // Per value (pixel × 4 channels): mean over batches and the variance of that mean.
  std::vector<double> mean, var_of_mean;
  int batches = 0;
};

// batches[b][i]: value i of batch b (each batch is itself a mean over its samples).
inline BatchImage batch_statistics(const std::vector<std::vector<float>>& batches) {
  BatchImage out;
  out.batches = static_cast<int>(batches.size());
  size_t n = batches.empty() ? 0 : batches[0].size();
  out.mean.assign(n, 0.0);
  out.var_of_mean.assign(n, 0.0);
  for (const auto& b : batches)
    for (size_t i = 0; i < n; ++i) out.mean[i] += b[i];
  for (size_t i = 0; i < n; ++i) out.mean[i] /= out.batches;
  for (const auto& b : batches)
    for (size_t i = 0; i < n; ++i) {
      double d = b[i] - out.mean[i];
      out.var_of_mean[i] += d * d;
    }
  for (size_t i = 0; i < n; ++i) out.var_of_mean[i] /= double(out.batches - 1) * out.batches;
  return out;
}

// Floors the variance of a test image's mean at the reference's per-sample variance scaled to the
// test's sample count: var_test ≥ var_ref_of_mean · n_ref / n_test. Batch variances of skewed pixel
// distributions (rare bright paths) are low exactly when the bright samples are missing, which
// makes the batch t-test reject such pixels too often; Mitsuba's test_renders.py uses the
// reference's variance for that reason. Conservative where the test samples better than the
// reference's independent sampler.
inline void floor_variance(BatchImage* test, const BatchImage& ref, double n_ref, double n_test) {
  for (size_t i = 0; i < test->var_of_mean.size() && i < ref.var_of_mean.size(); ++i)
    test->var_of_mean[i] = std::max(test->var_of_mean[i], ref.var_of_mean[i] * n_ref / n_test);
}

struct ZTestResult {
  size_t tested = 0;      // pixels with variance (constant pixels that agree exactly pass)
  size_t failed = 0;      // pixels with p < Šidák-corrected alpha in any colour channel
  double pass_fraction = 1.0;
  double min_p = 1.0;
  std::vector<float> pixel_t;          // per pixel: the tested channel's t with the largest |t|
  std::vector<uint8_t> pixel_failed;   // per pixel: 1 where it failed (for error images)
};

// Per pixel: Welch's t-test on each colour channel (alpha ignored; `channels` = 4 tests it too); a
// pixel fails if any channel's p-value is below alpha corrected by Šidák for pixels × channels.
inline ZTestResult z_test(const BatchImage& a, const BatchImage& b, double alpha = 0.01,
                          int channels = 3) {
  ZTestResult r;
  size_t pixels = a.mean.size() / 4;
  r.pixel_t.assign(pixels, 0.0f);
  r.pixel_failed.assign(pixels, 0);
  double corrected = 1.0 - std::pow(1.0 - alpha, 1.0 / double(pixels * channels));
  for (size_t p = 0; p < pixels; ++p) {
    bool fail = false, any_var = false;
    for (int c = 0; c < channels; ++c) {
      size_t i = p * 4 + c;
      double va = a.var_of_mean[i], vb = b.var_of_mean[i], diff = a.mean[i] - b.mean[i];
      if (va + vb <= 0.0) {
        if (std::fabs(diff) > 1e-6 * (1.0 + std::fabs(a.mean[i]))) fail = true;
        continue;
      }
      any_var = true;
      double t = diff / std::sqrt(va + vb);
      double dof = (va + vb) * (va + vb) /
                   (va * va / (a.batches - 1) + vb * vb / (b.batches - 1) + 1e-300);
      double pv = student_t_p_two_sided(t, std::max(1.0, dof));
      r.min_p = std::min(r.min_p, pv);
      if (pv < corrected) fail = true;
      if (std::fabs(t) > std::fabs(r.pixel_t[p])) r.pixel_t[p] = float(t);
    }
    r.tested += any_var;
    r.failed += fail;
    r.pixel_failed[p] = fail;
  }
  r.pass_fraction = pixels ? 1.0 - double(r.failed) / pixels : 1.0;
  return r;
}

}  // namespace clpt_test
