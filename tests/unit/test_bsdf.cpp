// Statistical tests of the glTF BSDF on the device (kernels/bsdf_gltf.cl via tests/bsdf_test.cl):
//  - chi-square test of sampled directions against the pdf that eval reports (pbrt-v4 style:
//    θ×φ bins, expected counts by integrating the pdf over each bin, low bins pooled, Šidák-
//    corrected significance over all cases);
//  - the sample weight is f·cos/pdf: its mean equals the quadrature of f·cos over the hemisphere;
//  - reciprocity and energy: f·cos integrates to ≤ 1 (no energy gain).
#include <cmath>
#include <random>

#include "test_util.h"
#include "shared/layout.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kThetaBins = 40, kPhiBins = 80, kSub = 6;
constexpr size_t kSamples = 1000000;

struct Case {
  float base, metallic, roughness, theta_o_deg;
};

const Case kCases[] = {
    {0.8f, 0.0f, 1.0f, 10.0f}, {0.8f, 0.0f, 1.0f, 70.0f}, {0.5f, 0.0f, 0.5f, 30.0f},
    {0.5f, 0.0f, 0.5f, 80.0f}, {0.9f, 1.0f, 0.3f, 20.0f}, {0.9f, 1.0f, 0.3f, 75.0f},
    {0.6f, 0.5f, 0.2f, 45.0f}, {0.2f, 0.0f, 0.25f, 60.0f},
};
constexpr int kCaseCount = sizeof(kCases) / sizeof(kCases[0]);

// Regularized upper incomplete gamma Q(a, x) (Numerical Recipes' series / continued fraction).
double gamma_q(double a, double x) {
  if (x <= 0.0) return 1.0;
  double gln = std::lgamma(a);
  if (x < a + 1.0) {
    double sum = 1.0 / a, del = sum, ap = a;
    for (int n = 0; n < 10000; ++n) {
      ap += 1.0;
      del *= x / ap;
      sum += del;
      if (std::fabs(del) < std::fabs(sum) * 1e-14) break;
    }
    return 1.0 - sum * std::exp(-x + a * std::log(x) - gln);
  }
  double b = x + 1.0 - a, c = 1.0 / 1e-300, d = 1.0 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::fabs(c) < 1e-300) c = 1e-300;
    d = 1.0 / d;
    double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < 1e-14) break;
  }
  return std::exp(-x + a * std::log(x) - gln) * h;
}

class BsdfTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    clpt::DeviceEntry dev;
    if (!clpt_test::internal_test_device(&dev)) return;
    queue_ = new clpt::DeviceQueue(dev);
    program_ = clpt_test::build_test_program(*queue_, "tests/bsdf_test.cl");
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

  static Material material(const Case& c) {
    Material m{};
    m.base_color = clpt_float4{c.base, c.base, c.base, 1.0f};
    m.metallic = c.metallic;
    m.roughness = c.roughness;
    return m;
  }
  static clpt_float4 wo_of(const Case& c) {
    double t = c.theta_o_deg * kPi / 180.0;
    return clpt_float4{float(std::sin(t)), 0.0f, float(std::cos(t)), 0.0f};
  }

  // Samples: wi.xyz + pdf (0 = no sample), and weights.
  static void sample(const Case& c, uint32_t seed, std::vector<clpt_float4>* wi_pdf,
                     std::vector<clpt_float4>* weight) {
    cl_int err;
    cl_kernel k = clCreateKernel(program_, "bsdf_sample_test", &err);
    ASSERT_EQ(err, CL_SUCCESS);
    Material m = material(c);
    clpt::DeviceBuffer mb(queue_->context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, sizeof(m), &m, "material");
    clpt::DeviceBuffer ob(queue_->context(), CL_MEM_WRITE_ONLY, kSamples * 16, nullptr, "samples");
    clpt::DeviceBuffer wb(queue_->context(), CL_MEM_WRITE_ONLY, kSamples * 16, nullptr, "weights");
    clpt_float4 wo = wo_of(c);
    clpt::set_kernel_args(k, "bsdf_sample_test", mb.get(), wo, seed, ob.get(), wb.get());
    size_t n = kSamples;
    ASSERT_EQ(clEnqueueNDRangeKernel(queue_->queue(), k, 1, nullptr, &n, nullptr, 0, nullptr, nullptr), CL_SUCCESS);
    wi_pdf->resize(kSamples);
    weight->resize(kSamples);
    clEnqueueReadBuffer(queue_->queue(), ob.get(), CL_TRUE, 0, kSamples * 16, wi_pdf->data(), 0, nullptr, nullptr);
    clEnqueueReadBuffer(queue_->queue(), wb.get(), CL_TRUE, 0, kSamples * 16, weight->data(), 0, nullptr, nullptr);
    clReleaseKernel(k);
  }

  // f·cos (xyz) and pdf (w) at the given directions.
  static std::vector<clpt_float4> eval(const Case& c, const std::vector<clpt_float4>& dirs) {
    cl_int err;
    cl_kernel k = clCreateKernel(program_, "bsdf_eval_test", &err);
    EXPECT_EQ(err, CL_SUCCESS);
    Material m = material(c);
    clpt::DeviceBuffer mb(queue_->context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, sizeof(m), &m, "material");
    clpt::DeviceBuffer db(queue_->context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, dirs.size() * 16,
                          const_cast<clpt_float4*>(dirs.data()), "directions");
    clpt::DeviceBuffer ob(queue_->context(), CL_MEM_WRITE_ONLY, dirs.size() * 16, nullptr, "values");
    clpt_float4 wo = wo_of(c);
    clpt::set_kernel_args(k, "bsdf_eval_test", mb.get(), wo, db.get(), ob.get());
    size_t n = dirs.size();
    EXPECT_EQ(clEnqueueNDRangeKernel(queue_->queue(), k, 1, nullptr, &n, nullptr, 0, nullptr, nullptr), CL_SUCCESS);
    std::vector<clpt_float4> out(dirs.size());
    clEnqueueReadBuffer(queue_->queue(), ob.get(), CL_TRUE, 0, out.size() * 16, out.data(), 0, nullptr, nullptr);
    clReleaseKernel(k);
    return out;
  }

  // Midpoint quadrature grid over the upper hemisphere: kSub×kSub points per (θ, φ) bin.
  static std::vector<clpt_float4> grid(std::vector<double>* solid_angle) {
    std::vector<clpt_float4> d;
    const double dt = 0.5 * kPi / (kThetaBins * kSub), dp = 2.0 * kPi / (kPhiBins * kSub);
    for (int i = 0; i < kThetaBins * kSub; ++i)
      for (int j = 0; j < kPhiBins * kSub; ++j) {
        double t = (i + 0.5) * dt, p = (j + 0.5) * dp;
        d.push_back(clpt_float4{float(std::sin(t) * std::cos(p)), float(std::sin(t) * std::sin(p)),
                                float(std::cos(t)), 0.0f});
        solid_angle->push_back(std::sin(t) * dt * dp);
      }
    return d;
  }

  static clpt::DeviceQueue* queue_;
  static cl_program program_;
};

clpt::DeviceQueue* BsdfTest::queue_ = nullptr;
cl_program BsdfTest::program_ = nullptr;

TEST_F(BsdfTest, ChiSquareSamplingMatchesPdf) {
  const double alpha = 1.0 - std::pow(1.0 - 0.01, 1.0 / kCaseCount);  // Šidák over the cases
  std::vector<double> dw;
  std::vector<clpt_float4> dirs = grid(&dw);
  for (int ci = 0; ci < kCaseCount; ++ci) {
    const Case& c = kCases[ci];
    std::vector<clpt_float4> wi_pdf, weight;
    sample(c, 1234u + ci, &wi_pdf, &weight);
    std::vector<double> observed(kThetaBins * kPhiBins, 0.0), expected(kThetaBins * kPhiBins, 0.0);
    for (const clpt_float4& s : wi_pdf) {
      if (!(s.w > 0.0f)) continue;
      double t = std::acos(std::min(1.0, std::max(-1.0, double(s.z))));
      double p = std::atan2(double(s.y), double(s.x));
      if (p < 0) p += 2.0 * kPi;
      int ti = std::min(kThetaBins - 1, int(t / (0.5 * kPi) * kThetaBins));
      int pj = std::min(kPhiBins - 1, int(p / (2.0 * kPi) * kPhiBins));
      observed[ti * kPhiBins + pj] += 1.0;
    }
    std::vector<clpt_float4> values = eval(c, dirs);
    for (int i = 0; i < kThetaBins * kSub; ++i)
      for (int j = 0; j < kPhiBins * kSub; ++j) {
        size_t g = size_t(i) * kPhiBins * kSub + j;
        expected[(i / kSub) * kPhiBins + j / kSub] += values[g].w * dw[g] * kSamples;
      }
    // Pool bins with expected < 5 into one.
    double chi2 = 0.0, pool_o = 0.0, pool_e = 0.0;
    int dof = -1;
    for (size_t b = 0; b < observed.size(); ++b) {
      if (expected[b] < 5.0) {
        pool_o += observed[b];
        pool_e += expected[b];
        continue;
      }
      chi2 += (observed[b] - expected[b]) * (observed[b] - expected[b]) / expected[b];
      ++dof;
    }
    if (pool_e >= 5.0) {
      chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
      ++dof;
    }
    double p_value = gamma_q(0.5 * dof, 0.5 * chi2);
    EXPECT_GT(p_value, alpha) << "case " << ci << " (base " << c.base << ", metallic " << c.metallic
                              << ", roughness " << c.roughness << ", θo " << c.theta_o_deg << "°): chi² "
                              << chi2 << " with " << dof << " dof";
  }
}

TEST_F(BsdfTest, WeightIsFCosOverPdfAndConservesEnergy) {
  std::vector<double> dw;
  std::vector<clpt_float4> dirs = grid(&dw);
  for (int ci = 0; ci < kCaseCount; ++ci) {
    const Case& c = kCases[ci];
    std::vector<clpt_float4> wi_pdf, weight;
    sample(c, 777u + ci, &wi_pdf, &weight);
    double mean = 0.0, mean2 = 0.0;
    for (const clpt_float4& w : weight) {
      mean += w.x;
      mean2 += double(w.x) * w.x;
    }
    mean /= kSamples;
    double stderr_mc = std::sqrt(std::max(0.0, mean2 / kSamples - mean * mean) / kSamples);
    std::vector<clpt_float4> values = eval(c, dirs);
    double albedo = 0.0;
    for (size_t g = 0; g < dirs.size(); ++g) albedo += values[g].x * dw[g];
    // The quadrature has its own error on peaked lobes; allow 0.5 % of it besides 5 σ of MC noise.
    EXPECT_NEAR(mean, albedo, 5.0 * stderr_mc + 5e-3 * albedo) << "case " << ci;
    EXPECT_LE(albedo, 1.0 + 1e-3) << "case " << ci << " reflects more than it receives";
    // Each sample's weight equals f·cos / pdf evaluated for its direction (same code path).
    std::vector<clpt_float4> some(wi_pdf.begin(), wi_pdf.begin() + 4096);
    std::vector<clpt_float4> check = eval(c, some);
    for (size_t i = 0; i < some.size(); ++i) {
      if (!(some[i].w > 0.0f)) continue;
      ASSERT_NEAR(check[i].w, some[i].w, 1e-3f * some[i].w) << "pdf of sample " << i;
      ASSERT_NEAR(check[i].x / check[i].w, weight[i].x, 1e-3f * (1.0f + weight[i].x)) << "weight of sample " << i;
    }
  }
}

}  // namespace
