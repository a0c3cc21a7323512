// Statistical tests of the sample streams (kernels/sampler.h, run on the device through
// kernels/tests/sampler_test.cl):
//  - every value in [0, 1); each dimension uniform over pixels (chi-square, Šidák-corrected), also
//    at sample indices above 2^16 and 2^31;
//  - Sobol: the first 2^k samples (and an aligned block far into the sequence) of each 2D pair
//    (dims 2g, 2g+1) of a pixel are a (0,k,2)-net: every elementary interval holds one point;
//  - neighbouring pixels and different pairs are uncorrelated;
//  - a pure function of (seed, pixel, sample, dimension): launch splits give the same bits;
//  - the error of a 2D integral falls faster than N^-1/2 with Sobol (slope fit), as N^-1/2 with
//    the independent sampler.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "test_util.h"
#include "shared/layout.h"

namespace {

constexpr uint32_t kSobol = 0u;
constexpr uint32_t kIndependent = CLPT_RENDER_INDEPENDENT_SAMPLER;

// Regularized upper incomplete gamma Q(a, x) (series / continued fraction).
double gamma_q(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double gln = std::lgamma(a);
  if (x < a + 1.0) {
    double sum = 1.0 / a, del = sum, ap = a;
    for (int n = 0; n < 100000; ++n) {
      ap += 1.0;
      del *= x / ap;
      sum += del;
      if (std::fabs(del) < std::fabs(sum) * 1e-15) break;
    }
    return 1.0 - sum * std::exp(-x + a * std::log(x) - gln);
  }
  double b = x + 1.0 - a, c = 1.0 / 1e-300, d = 1.0 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::fabs(c) < 1e-300) c = 1e-300;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < 1e-15) break;
  }
  return std::exp(-x + a * std::log(x) - gln) * h;
}

class SamplerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    clpt::DeviceEntry dev;
    if (!clpt_test::internal_test_device(&dev)) return;
    queue_ = new clpt::DeviceQueue(dev);
    program_ = clpt_test::build_test_program(*queue_, "tests/sampler_test.cl");
  }
  static void TearDownTestSuite() {
    if (program_) clReleaseProgram(program_);
    delete queue_;
    queue_ = nullptr;
    program_ = nullptr;
  }
  void SetUp() override {
    if (!queue_) GTEST_SKIP() << "no OpenCL device '" << clpt_test::device_spec() << "'";
  }

  // values[(p · samples + s) · dims + d]: dimension d of sample sample_begin + s of pixel
  // pixel_begin + p · pixel_stride.
  static std::vector<float> values(uint32_t seed, uint32_t pixel_begin, uint32_t pixel_stride,
                                   uint32_t pixels, uint32_t sample_begin, uint32_t samples,
                                   uint32_t dims, uint32_t flags) {
    cl_int err = CL_SUCCESS;
    cl_kernel k = clCreateKernel(program_, "sampler_values", &err);
    EXPECT_EQ(err, CL_SUCCESS);
    const size_t n = size_t(pixels) * samples * dims;
    clpt::DeviceBuffer out(queue_->context(), CL_MEM_WRITE_ONLY, n * sizeof(float), nullptr,
                           "sampler values");
    clpt::set_kernel_args(k, "sampler_values", seed, pixel_begin, pixel_stride, sample_begin,
                          samples, dims, flags, out.get());
    size_t global[2] = {samples, pixels};
    EXPECT_EQ(clEnqueueNDRangeKernel(queue_->queue(), k, 2, nullptr, global, nullptr, 0, nullptr,
                                     nullptr),
              CL_SUCCESS);
    std::vector<float> v(n);
    EXPECT_EQ(clEnqueueReadBuffer(queue_->queue(), out.get(), CL_TRUE, 0, n * sizeof(float),
                                  v.data(), 0, nullptr, nullptr),
              CL_SUCCESS);
    clReleaseKernel(k);
    return v;
  }

  static clpt::DeviceQueue* queue_;
  static cl_program program_;
};

clpt::DeviceQueue* SamplerTest::queue_ = nullptr;
cl_program SamplerTest::program_ = nullptr;

const char* name_of(uint32_t flags) { return flags ? "independent" : "sobol"; }

// ---- Range and uniform marginals ----

// One value per pixel at a fixed sample index: over pixels these are independent draws (each pixel
// has its own scrambles), so each dimension must be uniform: 64-bin chi-square per (sampler, sample
// index, dimension), Šidák-corrected over all of them. Indices above 2^16 and 2^31 included.
TEST_F(SamplerTest, UniformMarginalsAndRange) {
  constexpr uint32_t kPixels = 1u << 16, kDims = 8, kBins = 64;
  const uint32_t indices[] = {0u, 1u, 5u, 1000u, 70001u, 0x80000005u, 0xfffffff0u};
  const int tests = 2 * int(sizeof(indices) / sizeof(indices[0])) * int(kDims);
  const double alpha = 1.0 - std::pow(1.0 - 0.01, 1.0 / tests);
  for (uint32_t flags : {kSobol, kIndependent}) {
    for (uint32_t index : indices) {
      const std::vector<float> v = values(3u, 0u, 1u, kPixels, index, 1u, kDims, flags);
      for (uint32_t d = 0; d < kDims; ++d) {
        std::vector<double> count(kBins, 0.0);
        for (uint32_t p = 0; p < kPixels; ++p) {
          const float x = v[size_t(p) * kDims + d];
          ASSERT_TRUE(x >= 0.0f && x < 1.0f) << name_of(flags) << " value " << x << " outside [0, 1)";
          count[std::min<size_t>(size_t(x * kBins), kBins - 1)] += 1.0;
        }
        const double expect = double(kPixels) / kBins;
        double chi2 = 0.0;
        for (double c : count) chi2 += (c - expect) * (c - expect) / expect;
        const double p = gamma_q(0.5 * (kBins - 1), 0.5 * chi2);
        EXPECT_GT(p, alpha) << name_of(flags) << " sample " << index << " dim " << d
                            << ": chi2 " << chi2 << " for " << kBins - 1 << " dof";
      }
    }
  }
}

// ---- Nets ----

// Every elementary interval [i/2^a, (i+1)/2^a) x [j/2^b, (j+1)/2^b), a + b = k, holds exactly one
// of the 2^k points.
bool is_0k2_net(const std::vector<float>& v, size_t first, size_t stride, uint32_t k,
                std::string* why) {
  const uint32_t n = 1u << k;
  for (uint32_t a = 0; a <= k; ++a) {
    const uint32_t b = k - a;
    std::vector<uint8_t> seen(n, 0);
    for (uint32_t i = 0; i < n; ++i) {
      const double x = v[first + i * stride], y = v[first + i * stride + 1];
      const uint32_t cx = uint32_t(x * double(1u << a)), cy = uint32_t(y * double(1u << b));
      const uint32_t cell = (cx << b) | cy;
      if (cell >= n || seen[cell]++) {
        *why = "elementary intervals 2^-" + std::to_string(a) + " x 2^-" + std::to_string(b) +
               ": two points in one";
        return false;
      }
    }
  }
  return true;
}

TEST_F(SamplerTest, SobolPairsAreNets) {
  constexpr uint32_t kDims = 8, kMaxK = 10;
  const uint32_t pixels[] = {0u, 1u, 12345u, 999999u};
  // (seed, first sample): the start of the sequence and an aligned block far into it (2^20 + 5·2^10).
  const std::pair<uint32_t, uint32_t> starts[] = {{0u, 0u}, {7u, 0u}, {7u, (1u << 20) + 5u * 1024u}};
  for (const auto& [seed, begin] : starts) {
    for (uint32_t pixel : pixels) {
      const std::vector<float> v = values(seed, pixel, 1u, 1u, begin, 1u << kMaxK, kDims, kSobol);
      for (uint32_t g = 0; g < kDims / 2; ++g) {
        for (uint32_t k = 1; k <= kMaxK; ++k) {
          std::string why;
          EXPECT_TRUE(is_0k2_net(v, 2 * g, kDims, k, &why))
              << "seed " << seed << " pixel " << pixel << " samples from " << begin << ", dims ("
              << 2 * g << ", " << 2 * g + 1 << "), first 2^" << k << ": " << why;
        }
      }
    }
  }
  // The same check must fail for the independent sampler (else it would prove nothing).
  const std::vector<float> v = values(0u, 0u, 1u, 1u, 0u, 1u << 8, 2, kIndependent);
  std::string why;
  EXPECT_FALSE(is_0k2_net(v, 0, 2, 8, &why));
}

// sampler_next_2d takes the next even dimension: after an odd number of 1D values it skips one.
TEST_F(SamplerTest, Next2dIsAPair) {
  constexpr uint32_t kSamples = 256;
  const std::vector<float> v = values(5u, 42u, 1u, 1u, 0u, kSamples, 4, kSobol);
  for (uint32_t skip : {1u, 2u}) {
    cl_int err = CL_SUCCESS;
    cl_kernel k = clCreateKernel(program_, "sampler_pairs", &err);
    ASSERT_EQ(err, CL_SUCCESS);
    clpt::DeviceBuffer out(queue_->context(), CL_MEM_WRITE_ONLY, kSamples * 16, nullptr, "pairs");
    clpt::set_kernel_args(k, "sampler_pairs", 5u, 42u, skip, kSobol, out.get());
    size_t global = kSamples;
    ASSERT_EQ(clEnqueueNDRangeKernel(queue_->queue(), k, 1, nullptr, &global, nullptr, 0, nullptr,
                                     nullptr),
              CL_SUCCESS);
    std::vector<clpt_float4> got(kSamples);
    ASSERT_EQ(clEnqueueReadBuffer(queue_->queue(), out.get(), CL_TRUE, 0, kSamples * 16, got.data(),
                                  0, nullptr, nullptr),
              CL_SUCCESS);
    clReleaseKernel(k);
    for (uint32_t s = 0; s < kSamples; ++s) {
      EXPECT_EQ(got[s].x, v[s * 4 + 2]) << "skip " << skip << " sample " << s;
      EXPECT_EQ(got[s].y, v[s * 4 + 3]) << "skip " << skip << " sample " << s;
      EXPECT_EQ(got[s].z, 4.0f) << "skip " << skip;
    }
  }
}

// ---- Decorrelation ----

double correlation(const std::vector<std::pair<double, double>>& xy) {
  double mx = 0, my = 0;
  for (const auto& [x, y] : xy) mx += x, my += y;
  mx /= double(xy.size());
  my /= double(xy.size());
  double sxy = 0, sxx = 0, syy = 0;
  for (const auto& [x, y] : xy) {
    sxy += (x - mx) * (y - my);
    sxx += (x - mx) * (x - mx);
    syy += (y - my) * (y - my);
  }
  return sxy / std::sqrt(sxx * syy);
}

// Neighbouring pixels (same sample, same dimension) and different pairs of one pixel: Pearson
// correlation within 5 standard errors of 0 (|r| < 5/sqrt(n)). The neighbour test also runs on the
// values' error against a stratified estimate: the mean of a pixel's 64 samples of dimension d.
TEST_F(SamplerTest, PixelsAndPairsDecorrelated) {
  constexpr uint32_t kW = 64, kH = 64, kSamples = 64, kDims = 8;
  const std::vector<float> v = values(11u, 0u, 1u, kW * kH, 0u, kSamples, kDims, kSobol);
  auto at = [&](uint32_t p, uint32_t s, uint32_t d) { return double(v[(size_t(p) * kSamples + s) * kDims + d]); };
  for (uint32_t offset : {1u, kW}) {  // right neighbour, neighbour below
    for (uint32_t d = 0; d < kDims; ++d) {
      std::vector<std::pair<double, double>> xy;
      for (uint32_t p = 0; p + offset < kW * kH; ++p)
        for (uint32_t s = 0; s < kSamples; ++s) xy.push_back({at(p, s, d), at(p + offset, s, d)});
      const double r = correlation(xy);
      EXPECT_LT(std::fabs(r), 5.0 / std::sqrt(double(xy.size())))
          << "pixels " << offset << " apart, dim " << d << ": correlation " << r;
      // Per-pixel means (the pixel estimates of a linear integrand): neighbours independent too.
      std::vector<std::pair<double, double>> means;
      for (uint32_t p = 0; p + offset < kW * kH; ++p) {
        double a = 0, b = 0;
        for (uint32_t s = 0; s < kSamples; ++s) a += at(p, s, d), b += at(p + offset, s, d);
        means.push_back({a, b});
      }
      const double rm = correlation(means);
      EXPECT_LT(std::fabs(rm), 5.0 / std::sqrt(double(means.size())))
          << "pixel means " << offset << " apart, dim " << d << ": correlation " << rm;
    }
  }
  const std::pair<uint32_t, uint32_t> dim_pairs[] = {{0, 2}, {1, 3}, {0, 3}, {2, 4}, {3, 6}, {5, 7}, {0, 1}};
  for (const auto& [d0, d1] : dim_pairs) {
    std::vector<std::pair<double, double>> xy;
    for (uint32_t p = 0; p < kW * kH; ++p)
      for (uint32_t s = 0; s < kSamples; ++s) xy.push_back({at(p, s, d0), at(p, s, d1)});
    const double r = correlation(xy);
    EXPECT_LT(std::fabs(r), 5.0 / std::sqrt(double(xy.size())))
        << "dims " << d0 << " and " << d1 << ": correlation " << r;
  }
}

// ---- Pure function ----

TEST_F(SamplerTest, PureFunctionOfItsInputs) {
  constexpr uint32_t kPixels = 64, kSamples = 256, kDims = 12;
  for (uint32_t flags : {kSobol, kIndependent}) {
    const std::vector<float> all = values(9u, 100u, 1u, kPixels, 0u, kSamples, kDims, flags);
    const std::vector<float> again = values(9u, 100u, 1u, kPixels, 0u, kSamples, kDims, flags);
    EXPECT_EQ(0, std::memcmp(all.data(), again.data(), all.size() * sizeof(float))) << name_of(flags);
    // Split by samples: [0, 100) and [100, 256).
    const std::vector<float> lo = values(9u, 100u, 1u, kPixels, 0u, 100u, kDims, flags);
    const std::vector<float> hi = values(9u, 100u, 1u, kPixels, 100u, kSamples - 100u, kDims, flags);
    // Split by pixels: every 3rd pixel from pixel 101.
    const std::vector<float> third = values(9u, 101u, 3u, kPixels / 3, 0u, kSamples, kDims, flags);
    size_t mismatches = 0;
    for (uint32_t p = 0; p < kPixels; ++p)
      for (uint32_t s = 0; s < kSamples; ++s)
        for (uint32_t d = 0; d < kDims; ++d) {
          const float x = all[(size_t(p) * kSamples + s) * kDims + d];
          const float y = s < 100 ? lo[(size_t(p) * 100 + s) * kDims + d]
                                  : hi[(size_t(p) * (kSamples - 100) + s - 100) * kDims + d];
          mismatches += x != y;
          if (p % 3 == 1 && p / 3 < kPixels / 3)
            mismatches += x != third[(size_t(p / 3) * kSamples + s) * kDims + d];
        }
    EXPECT_EQ(mismatches, 0u) << name_of(flags) << ": launch splits changed values";
    // A different seed changes the values.
    const std::vector<float> other = values(10u, 100u, 1u, kPixels, 0u, kSamples, kDims, flags);
    size_t same = 0;
    for (size_t i = 0; i < all.size(); ++i) same += all[i] == other[i];
    EXPECT_LT(same, all.size() / 1000) << name_of(flags) << ": the seed barely changes the values";
  }
}

// ---- Convergence of a 2D integral ----

// f(x, y) = exp(-(x² + y²)) over the unit square: (√π/2 · erf 1)². The RMS error over 256
// pixels (independent scrambles) of the N-sample mean, N = 4 … 4096, fitted by a power law: Owen-
// scrambled Sobol on a smooth integrand goes as N^-1.5; the brief's bar is a slope < -0.75; the
// independent sampler must show -0.5.
TEST_F(SamplerTest, IntegrationErrorSlope) {
  constexpr uint32_t kPixels = 256, kMaxK = 12, kDims = 4;
  const double pi = 3.14159265358979323846;
  const double exact = std::pow(0.5 * std::sqrt(pi) * std::erf(1.0), 2.0);
  for (uint32_t flags : {kSobol, kIndependent}) {
    const std::vector<float> v = values(21u, 0u, 1u, kPixels, 0u, 1u << kMaxK, kDims, flags);
    for (uint32_t g = 0; g < kDims / 2; ++g) {
      std::vector<double> lx, ly;
      for (uint32_t k = 2; k <= kMaxK; ++k) {
        const uint32_t n = 1u << k;
        double se = 0.0;
        for (uint32_t p = 0; p < kPixels; ++p) {
          double sum = 0.0;
          for (uint32_t s = 0; s < n; ++s) {
            const size_t i = (size_t(p) * (1u << kMaxK) + s) * kDims + 2 * g;
            const double x = v[i], y = v[i + 1];
            sum += std::exp(-(x * x + y * y));
          }
          const double e = sum / n - exact;
          se += e * e;
        }
        lx.push_back(std::log(double(n)));
        ly.push_back(0.5 * std::log(se / kPixels));
      }
      const double mx = std::accumulate(lx.begin(), lx.end(), 0.0) / lx.size();
      const double my = std::accumulate(ly.begin(), ly.end(), 0.0) / ly.size();
      double sxy = 0, sxx = 0;
      for (size_t i = 0; i < lx.size(); ++i) {
        sxy += (lx[i] - mx) * (ly[i] - my);
        sxx += (lx[i] - mx) * (lx[i] - mx);
      }
      const double slope = sxy / sxx;
      RecordProperty(std::string(name_of(flags)) + "_pair" + std::to_string(g) + "_slope",
                     std::to_string(slope));
      if (flags == kSobol)
        EXPECT_LT(slope, -0.75) << "Sobol dims (" << 2 * g << ", " << 2 * g + 1 << "): RMSE ~ N^" << slope;
      else
        EXPECT_NEAR(slope, -0.5, 0.1) << "independent dims (" << 2 * g << ", " << 2 * g + 1
                                      << "): RMSE ~ N^" << slope;
    }
  }
}

}  // namespace
