// Statistical tests of the glTF BSDF on the device (kernels/bsdf_gltf.cl via tests/bsdf_test.cl):
//  - chi-square test of sampled directions against the pdf that eval reports (pbrt-v4 style:
//    θ×φ bins, expected counts by integrating the pdf over each bin, low bins pooled, Šidák-
//    corrected significance over all cases), with and without energy compensation;
//  - the sample weight is f·cos/pdf: its mean equals the quadrature of f·cos over the hemisphere;
//  - energy: f·cos integrates to ≤ 1 (no energy gain);
//  - multiple-scattering compensation (CLPT_RENDER_ENERGY_COMPENSATION): white furnace of a white
//    metal and a white dielectric at roughness 0…1 and several view angles (albedo 1 within 1 %
//    on; off, the single-scattering albedo of the tables), the generated albedo tables against an
//    independent Monte Carlo estimate, reciprocity where the model has it, and a rendered furnace
//    (white spheres under a uniform environment) through the C API.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>

#include "gltf_builder.h"
#include "gltf_material_ext.h"
#include "png_util.h"
#include "test_util.h"
#include "shared/layout.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kThetaBins = 40, kPhiBins = 80, kSub = 6;
constexpr size_t kSamples = 1000000;

constexpr uint32_t kOn = CLPT_RENDER_ENERGY_COMPENSATION;

struct Case {
  float base, metallic, roughness, theta_o_deg;
  uint32_t flags;  // render flags: 0 = the specification's single-scattering BRDF
  clpt_float4 layer = {0.04f, 0.04f, 0.04f, 1.0f};  // Material.specular (read with CLPT_HAS_SPECULAR)
};

// The spec BRDF (compensation off): the cases the sampler was first tested with.
const Case kCases[] = {
    {0.8f, 0.0f, 1.0f, 10.0f}, {0.8f, 0.0f, 1.0f, 70.0f}, {0.5f, 0.0f, 0.5f, 30.0f},
    {0.5f, 0.0f, 0.5f, 80.0f}, {0.9f, 1.0f, 0.3f, 20.0f}, {0.9f, 1.0f, 0.3f, 75.0f},
    {0.6f, 0.5f, 0.2f, 45.0f}, {0.2f, 0.0f, 0.25f, 60.0f},
};
constexpr int kCaseCount = sizeof(kCases) / sizeof(kCases[0]);

// With compensation: white metal and dielectric where compensation matters most (rough, grazing),
// a mixed material and a low roughness.
const Case kCompensatedCases[] = {
    {1.0f, 1.0f, 1.0f, 10.0f, kOn},  {1.0f, 1.0f, 0.6f, 75.0f, kOn}, {1.0f, 0.0f, 1.0f, 70.0f, kOn},
    {0.5f, 0.0f, 0.5f, 30.0f, kOn},  {0.6f, 0.5f, 0.2f, 45.0f, kOn}, {0.8f, 0.0f, 0.25f, 80.0f, kOn},
};
constexpr int kCompensatedCount = sizeof(kCompensatedCases) / sizeof(kCompensatedCases[0]);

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

  static Material material(float base, float metallic, float roughness) {
    Material m{};
    m.base_color = clpt_float4{base, base, base, 1.0f};
    m.metallic = metallic;
    m.roughness = roughness;
    m.specular = clpt_float4{0.04f, 0.04f, 0.04f, 1.0f};  // the default dielectric layer
    return m;
  }
  static Material material(const Case& c) {
    Material m = material(c.base, c.metallic, c.roughness);
    m.specular = c.layer;
    return m;
  }
  static clpt_float4 direction(double theta_deg, double phi_deg = 0.0) {
    double t = theta_deg * kPi / 180.0, p = phi_deg * kPi / 180.0;
    return clpt_float4{float(std::sin(t) * std::cos(p)), float(std::sin(t) * std::sin(p)),
                       float(std::cos(t)), 0.0f};
  }
  static clpt_float4 wo_of(const Case& c) { return direction(c.theta_o_deg); }

  static cl_kernel kernel(const char* name) {
    cl_int err;
    cl_kernel k = clCreateKernel(program_, name, &err);
    EXPECT_EQ(err, CL_SUCCESS) << name;
    return k;
  }
  static void run(cl_kernel k, size_t n) {
    ASSERT_EQ(clEnqueueNDRangeKernel(queue_->queue(), k, 1, nullptr, &n, nullptr, 0, nullptr, nullptr), CL_SUCCESS);
  }
  template <typename T>
  static clpt::DeviceBuffer input(const std::vector<T>& v, const char* what) {
    return clpt::DeviceBuffer(queue_->context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, v.size() * sizeof(T),
                              const_cast<T*>(v.data()), what);
  }
  template <typename T>
  static std::vector<T> output(const clpt::DeviceBuffer& b, size_t n) {
    std::vector<T> out(n);
    clEnqueueReadBuffer(queue_->queue(), b.get(), CL_TRUE, 0, n * sizeof(T), out.data(), 0, nullptr, nullptr);
    return out;
  }

  // Samples: wi.xyz + pdf (0 = no sample), and weights.
  static void sample(const Case& c, uint32_t seed, std::vector<clpt_float4>* wi_pdf,
                     std::vector<clpt_float4>* weight) {
    cl_kernel k = kernel("bsdf_sample_test");
    clpt::DeviceBuffer mb = input(std::vector<Material>{material(c)}, "material");
    clpt::DeviceBuffer ob(queue_->context(), CL_MEM_WRITE_ONLY, kSamples * 16, nullptr, "samples");
    clpt::DeviceBuffer wb(queue_->context(), CL_MEM_WRITE_ONLY, kSamples * 16, nullptr, "weights");
    clpt_float4 wo = wo_of(c);
    clpt::set_kernel_args(k, "bsdf_sample_test", mb.get(), wo, c.flags, seed, ob.get(), wb.get());
    run(k, kSamples);
    *wi_pdf = output<clpt_float4>(ob, kSamples);
    *weight = output<clpt_float4>(wb, kSamples);
    clReleaseKernel(k);
  }

  // f·cos (xyz) and pdf (w) at the given directions.
  static std::vector<clpt_float4> eval(const Case& c, const std::vector<clpt_float4>& dirs) {
    cl_kernel k = kernel("bsdf_eval_test");
    clpt::DeviceBuffer mb = input(std::vector<Material>{material(c)}, "material");
    clpt::DeviceBuffer db = input(dirs, "directions");
    clpt::DeviceBuffer ob(queue_->context(), CL_MEM_WRITE_ONLY, dirs.size() * 16, nullptr, "values");
    clpt_float4 wo = wo_of(c);
    clpt::set_kernel_args(k, "bsdf_eval_test", mb.get(), wo, c.flags, db.get(), ob.get());
    run(k, dirs.size());
    std::vector<clpt_float4> out = output<clpt_float4>(ob, dirs.size());
    clReleaseKernel(k);
    return out;
  }

  // f·cos and pdf for each (material[i], wo = pair[2i] with flags in w, wi = pair[2i + 1]).
  static std::vector<clpt_float4> eval_pairs(const std::vector<Material>& mats, const std::vector<clpt_float4>& pairs) {
    cl_kernel k = kernel("bsdf_eval_pairs_test");
    clpt::DeviceBuffer mb = input(mats, "materials");
    clpt::DeviceBuffer pb = input(pairs, "pairs");
    clpt::DeviceBuffer ob(queue_->context(), CL_MEM_WRITE_ONLY, mats.size() * 16, nullptr, "values");
    clpt::set_kernel_args(k, "bsdf_eval_pairs_test", mb.get(), pb.get(), ob.get());
    run(k, mats.size());
    std::vector<clpt_float4> out = output<clpt_float4>(ob, mats.size());
    clReleaseKernel(k);
    return out;
  }

  // The kernel's table lookups (E1, Es, EsAvg) at (cos θ, roughness) pairs; `name` another
  // lookup kernel of the same signature (one float4 query in, one float4 out).
  static std::vector<clpt_float4> tables(const std::vector<clpt_float4>& queries, const char* name = "ms_table_test") {
    cl_kernel k = kernel(name);
    clpt::DeviceBuffer qb = input(queries, "queries");
    clpt::DeviceBuffer ob(queue_->context(), CL_MEM_WRITE_ONLY, queries.size() * 16, nullptr, "lookups");
    clpt::set_kernel_args(k, name, qb.get(), ob.get());
    run(k, queries.size());
    std::vector<clpt_float4> out = output<clpt_float4>(ob, queries.size());
    clReleaseKernel(k);
    return out;
  }

  // White furnace: the mean sample weight (red and blue channel) and its standard error, per
  // (material, wo with flags in w), from per_case independent scrambles of count Sobol points.
  struct Albedo {
    double mean, mean_blue, stderr_mc;
  };
  static std::vector<Albedo> furnace(const std::vector<Material>& mats, const std::vector<clpt_float4>& wo,
                                     uint32_t per_case, uint32_t count, uint32_t seed) {
    cl_kernel k = kernel("bsdf_furnace_test");
    clpt::DeviceBuffer mb = input(mats, "materials");
    clpt::DeviceBuffer wb = input(wo, "views");
    const size_t n = mats.size() * per_case;
    clpt::DeviceBuffer ob(queue_->context(), CL_MEM_WRITE_ONLY, n * 16, nullptr, "sums");
    clpt::set_kernel_args(k, "bsdf_furnace_test", mb.get(), wb.get(), per_case, count, seed, ob.get());
    run(k, n);
    std::vector<clpt_float4> sums = output<clpt_float4>(ob, n);
    clReleaseKernel(k);
    // Each work-item's mean is an independent estimate: their spread gives the standard error.
    std::vector<Albedo> out;
    for (size_t c = 0; c < mats.size(); ++c) {
      double s = 0.0, s2 = 0.0, sz = 0.0;
      for (uint32_t g = 0; g < per_case; ++g) {
        const clpt_float4& v = sums[c * per_case + g];
        const double m = v.x / v.z;
        s += m;
        s2 += m * m;
        sz += v.y / v.z;
      }
      const double mean = s / per_case;
      const double var = std::max(0.0, s2 / per_case - mean * mean) * per_case / (per_case - 1.0);
      out.push_back({mean, sz / per_case, std::sqrt(var / per_case)});
    }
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

  // Chi-square test of each case's sampled directions against its pdf (Šidák over the cases).
  static void chi_square(const Case* cases, int count, uint32_t seed) {
    const double alpha = 1.0 - std::pow(1.0 - 0.01, 1.0 / count);
    std::vector<double> dw;
    std::vector<clpt_float4> dirs = grid(&dw);
    for (int ci = 0; ci < count; ++ci) {
      const Case& c = cases[ci];
      std::vector<clpt_float4> wi_pdf, weight;
      sample(c, seed + ci, &wi_pdf, &weight);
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
                                << ", roughness " << c.roughness << ", θo " << c.theta_o_deg << "°, flags "
                                << c.flags << "): chi² " << chi2 << " with " << dof << " dof";
    }
  }

  static clpt::DeviceQueue* queue_;
  static cl_program program_;
};

clpt::DeviceQueue* BsdfTest::queue_ = nullptr;
cl_program BsdfTest::program_ = nullptr;

TEST_F(BsdfTest, ChiSquareSamplingMatchesPdf) { chi_square(kCases, kCaseCount, 1234u); }

// The mixture's lobe probabilities change with compensation (the tables' albedos); the pdf that
// eval reports must still be the sampler's.
TEST_F(BsdfTest, ChiSquareSamplingMatchesPdfWithCompensation) {
  chi_square(kCompensatedCases, kCompensatedCount, 4321u);
}

TEST_F(BsdfTest, WeightIsFCosOverPdfAndConservesEnergy) {
  std::vector<double> dw;
  std::vector<clpt_float4> dirs = grid(&dw);
  for (uint32_t flags : {0u, kOn}) {
    for (int ci = 0; ci < kCaseCount; ++ci) {
      Case c = kCases[ci];
      c.flags = flags;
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
      EXPECT_NEAR(mean, albedo, 5.0 * stderr_mc + 5e-3 * albedo) << "case " << ci << " flags " << flags;
      EXPECT_LE(albedo, 1.0 + 1e-3) << "case " << ci << " flags " << flags << " reflects more than it receives";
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
}

// ---- Multiple-scattering compensation ----

// Host references in double precision, written independently of the kernel and the generator:
// Smith Λ form of the height-correlated G2, and microfacet-normal (not visible-normal) sampling.
double smith_lambda(double mu, double alpha) {
  const double tan2 = std::max(0.0, 1.0 - mu * mu) / (mu * mu);
  return 0.5 * (std::sqrt(1.0 + alpha * alpha * tan2) - 1.0);
}

// Directional albedo of the GGX lobe with Schlick F0 (f0 = 1: F = 1) by sampling the normal
// distribution D(m)·cos θm (Walter et al. 2007): weight F·G2·(v·m) / (μo·cos θm).
struct McAlbedo {
  double mean, stderr_mc;
};
McAlbedo mc_albedo(double mu, double roughness, double f0, int samples, uint64_t seed) {
  const double alpha = std::max(roughness * roughness, 1e-3);
  const double vx = std::sqrt(1.0 - mu * mu), vz = mu;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double s = 0.0, s2 = 0.0;
  for (int i = 0; i < samples; ++i) {
    const double xi = u(rng), phi = 2.0 * kPi * u(rng);
    const double tan2 = alpha * alpha * xi / (1.0 - xi);
    const double cm = 1.0 / std::sqrt(1.0 + tan2), sm = std::sqrt(std::max(0.0, 1.0 - cm * cm));
    const double mx = sm * std::cos(phi), mz = cm;
    const double v_dot_m = vx * mx + vz * mz;
    double w = 0.0;
    if (v_dot_m > 0.0) {
      const double lz = 2.0 * v_dot_m * mz - vz;
      if (lz > 0.0) {
        const double g2 = 1.0 / (1.0 + smith_lambda(mu, alpha) + smith_lambda(lz, alpha));
        const double f = f0 + (1.0 - f0) * std::pow(1.0 - v_dot_m, 5.0);
        w = f * g2 * v_dot_m / (mu * cm);
      }
    }
    s += w;
    s2 += w * w;
  }
  const double mean = s / samples;
  return {mean, std::sqrt(std::max(0.0, s2 / samples - mean * mean) / samples)};
}

// The generated tables at some of their nodes (x = sqrt(μ) = i/31, r = j/31) against the estimate
// above: E1 (F = 1) and the compensated F0 = 0.04 layer Es = Ess·(1 + 0.04 (1/E1 − 1)). EsAvg is
// checked as what the kernel needs it to be: the cosine-weighted average of the interpolated Es.
TEST_F(BsdfTest, GeneratedTablesMatchIndependentMonteCarlo) {
  const int nodes[][2] = {{31, 31}, {20, 31}, {12, 31}, {31, 20}, {15, 20}, {31, 10}, {25, 6}, {12, 12}, {31, 0}};
  std::vector<clpt_float4> q;
  for (const auto& n : nodes) {
    const double x = n[0] / 31.0;
    q.push_back(clpt_float4{float(x * x), float(n[1] / 31.0), 0.0f, 0.0f});
  }
  std::vector<clpt_float4> t = tables(q);
  uint64_t seed = 1;
  for (size_t k = 0; k < q.size(); ++k) {
    const McAlbedo e1 = mc_albedo(q[k].x, q[k].y, 1.0, 400000, seed++);
    const McAlbedo ess = mc_albedo(q[k].x, q[k].y, 0.04, 400000, seed++);
    const double es = ess.mean * (1.0 + 0.04 * (1.0 / e1.mean - 1.0));
    // 5 σ of the estimate, and 3e-4 for the generator's quadrature (< 6e-5) and float rounding.
    EXPECT_NEAR(t[k].x, e1.mean, 5.0 * e1.stderr_mc + 3e-4) << "E1 at cos θ " << q[k].x << ", roughness " << q[k].y;
    EXPECT_NEAR(t[k].y, es, 5.0 * ess.stderr_mc + 3e-4) << "Es at cos θ " << q[k].x << ", roughness " << q[k].y;
  }
  // EsAvg = 2 ∫ Es(μ) μ dμ of the lookup itself, by a fine midpoint rule in x = sqrt(μ).
  for (float r : {0.0f, 0.3f, 0.55f, 1.0f}) {
    const int n = 4096;
    std::vector<clpt_float4> qq;
    for (int i = 0; i < n; ++i) {
      const double x = (i + 0.5) / n;
      qq.push_back(clpt_float4{float(x * x), r, 0.0f, 0.0f});
    }
    std::vector<clpt_float4> v = tables(qq);
    double avg = 0.0;
    for (int i = 0; i < n; ++i) {
      const double x = (i + 0.5) / n;
      avg += 4.0 * v[i].y * x * x * x / n;
    }
    EXPECT_NEAR(v[0].z, avg, 2e-5) << "EsAvg at roughness " << r;
  }
}

// The host's quadrature of the specification's diffuse term for a white dielectric:
// (1/π) ∫ (1 − F_d(V·H)) cos θi dωi.
double diffuse_off_albedo(double theta_o_deg) {
  const clpt_float4 v4 = clpt_float4{float(std::sin(theta_o_deg * kPi / 180)), 0.0f,
                                     float(std::cos(theta_o_deg * kPi / 180)), 0.0f};
  const double vx = v4.x, vz = v4.z;
  const int nt = 128, np = 256;
  double sum = 0.0;
  for (int i = 0; i < nt; ++i) {
    const double t = (i + 0.5) * 0.5 * kPi / nt;
    for (int j = 0; j < np; ++j) {
      const double p = (j + 0.5) * 2.0 * kPi / np;
      const double lx = std::sin(t) * std::cos(p), ly = std::sin(t) * std::sin(p), lz = std::cos(t);
      const double hx = vx + lx, hy = ly, hz = vz + lz, hl = std::sqrt(hx * hx + hy * hy + hz * hz);
      const double v_dot_h = (vx * hx + vz * hz) / hl;
      const double f = 0.04 + 0.96 * std::pow(std::max(0.0, 1.0 - v_dot_h), 5.0);
      sum += (1.0 - f) / kPi * lz * std::sin(t) * (0.5 * kPi / nt) * (2.0 * kPi / np);
    }
  }
  return sum;
}

// White furnace: a white metal (base 1, metallic 1) and a white dielectric (base 1, metallic 0) at
// roughness 0, 0.1, …, 1 and view angles 0…85°, 2^17 samples each (512 Owen-scrambled Sobol nets
// of 256 points; standard error ≤ 1e-3 from the spread of the nets' means).
// With compensation the albedo ∫ f cos dωi is 1 within 1 % (measured: within 0.2 %, the tables'
// interpolation error). Without it, the metal reflects the single-scattering albedo E1(μo) of the
// tables and the dielectric the tables' single-scattering specular albedo Es/(1 + 0.04 (1/E1 − 1))
// plus the diffuse term's quadrature — within 5 σ + 3e-3 (interpolation between table nodes:
// ≤ 1.6e-3 up to 85°).
TEST_F(BsdfTest, WhiteFurnaceWithAndWithoutCompensation) {
  const float thetas[] = {0.0f, 30.0f, 60.0f, 75.0f, 85.0f};
  std::vector<Material> mats;
  std::vector<clpt_float4> views, queries;
  struct Key {
    float metallic, roughness, theta;
    uint32_t flags;
  };
  std::vector<Key> keys;
  for (float metallic : {1.0f, 0.0f})
    for (int ri = 0; ri <= 10; ++ri)
      for (float th : thetas)
        for (uint32_t flags : {kOn, 0u}) {
          const float r = ri / 10.0f;
          mats.push_back(material(1.0f, metallic, r));
          clpt_float4 v = direction(th);
          v.w = float(flags);
          views.push_back(v);
          queries.push_back(clpt_float4{float(std::cos(th * kPi / 180.0)), r, 0.0f, 0.0f});
          keys.push_back({metallic, r, th, flags});
        }
  std::vector<Albedo> a = furnace(mats, views, 512, 256, 99u);
  std::vector<clpt_float4> t = tables(queries);
  std::vector<double> diffuse(sizeof(thetas) / sizeof(thetas[0]));
  for (size_t i = 0; i < diffuse.size(); ++i) diffuse[i] = diffuse_off_albedo(thetas[i]);

  double worst_on = 0.0, worst_off = 0.0, worst_noise = 0.0;
  std::printf("white furnace albedo (mean over %u samples; on / off)\n", 512u * 256u);
  std::printf("material    rough | θo=0°           30°             60°             75°             85°\n");
  for (size_t k = 0; k < keys.size(); k += 2 * diffuse.size()) {
    std::printf("%-10s  %5.2f |", keys[k].metallic > 0.5f ? "metal" : "dielectric", keys[k].roughness);
    for (size_t i = 0; i < diffuse.size(); ++i) std::printf(" %.4f/%.4f", a[k + 2 * i].mean, a[k + 2 * i + 1].mean);
    std::printf("\n");
  }
  for (size_t k = 0; k < keys.size(); ++k) {
    const Key& key = keys[k];
    const size_t ti = std::find(std::begin(thetas), std::end(thetas), key.theta) - std::begin(thetas);
    std::ostringstream what;
    what << (key.metallic > 0.5f ? "white metal" : "white dielectric") << ", roughness " << key.roughness << ", θo "
         << key.theta << "°, compensation " << (key.flags ? "on" : "off") << ": albedo " << a[k].mean << " ± "
         << a[k].stderr_mc;
    worst_noise = std::max(worst_noise, a[k].stderr_mc);
    EXPECT_NEAR(a[k].mean_blue, a[k].mean, 1e-6 + 1e-6 * a[k].mean) << what.str() << ": grey in, colour out";
    if (key.flags) {
      EXPECT_NEAR(a[k].mean, 1.0, 0.01) << what.str();
      worst_on = std::max(worst_on, std::fabs(a[k].mean - 1.0));
    } else {
      const double e1 = t[k].x, ess = t[k].y / (1.0 + 0.04 * (1.0 / t[k].x - 1.0));
      const double expected = key.metallic > 0.5f ? e1 : ess + diffuse[ti];
      EXPECT_NEAR(a[k].mean, expected, 5.0 * a[k].stderr_mc + 3e-3) << what.str() << ", expected " << expected;
      worst_off = std::max(worst_off, std::fabs(a[k].mean - expected));
    }
  }
  std::printf("worst |albedo - 1| with compensation %.2e; worst |albedo - tables| without %.2e; "
              "largest standard error %.2e\n", worst_on, worst_off, worst_noise);
  EXPECT_LT(worst_noise, 1e-3) << "the furnace's noise must stay well below the 1 % tolerance";
}

// Reciprocity. Off, the specification's BRDF is reciprocal: f(wo, wi) = f(wi, wo). On, the diffuse
// term stays reciprocal and the specular term is the single-scattering lobe S(wo, wi) (reciprocal)
// times Turquin's factor of the view: f_on(o, i) − f_on(i, o) must equal
//   (1 − m)(T_d(μo) − T_d(μi))·S_d(o, i) + m (T_b(μo) − T_b(μi))·S_b(o, i),
// T_x(μ) = 1 + F0_x (1/E1(μ) − 1), S_d the off BRDF of a black dielectric (F_d·Vis·D), S_b that of
// a metal of the base colour (F_b·Vis·D).
TEST_F(BsdfTest, ReciprocityWhereTheModelHasIt) {
  struct M {
    float base, metallic, roughness;
  };
  const M ms[] = {{0.7f, 0.0f, 0.5f}, {0.9f, 1.0f, 0.35f}, {0.6f, 0.5f, 0.8f}, {1.0f, 0.0f, 1.0f}, {0.3f, 0.2f, 0.2f}};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Material> mats;
  std::vector<clpt_float4> pairs, queries;
  const int per = 64;
  // Per pair, 6 evaluations: on (o,i), on (i,o), off (o,i), off (i,o), S_d (o,i), S_b (o,i).
  for (const M& m : ms)
    for (int k = 0; k < per; ++k) {
      const clpt_float4 o = direction(85.0 * std::sqrt(u(rng)), 360.0 * u(rng));
      const clpt_float4 i = direction(85.0 * std::sqrt(u(rng)), 360.0 * u(rng));
      auto add = [&](const Material& mat, clpt_float4 a, const clpt_float4& b, uint32_t flags) {
        mats.push_back(mat);
        a.w = float(flags);
        pairs.push_back(a);
        pairs.push_back(b);
      };
      const Material mat = material(m.base, m.metallic, m.roughness);
      add(mat, o, i, kOn);
      add(mat, i, o, kOn);
      add(mat, o, i, 0u);
      add(mat, i, o, 0u);
      add(material(0.0f, 0.0f, m.roughness), o, i, 0u);
      add(material(m.base, 1.0f, m.roughness), o, i, 0u);
      queries.push_back(clpt_float4{o.z, m.roughness, 0.0f, 0.0f});
      queries.push_back(clpt_float4{i.z, m.roughness, 0.0f, 0.0f});
    }
  std::vector<clpt_float4> f = eval_pairs(mats, pairs);
  std::vector<clpt_float4> t = tables(queries);
  size_t pair = 0;
  for (const M& m : ms)
    for (int k = 0; k < per; ++k, ++pair) {
      const clpt_float4* v = &f[6 * pair];
      const float cos_o = pairs[12 * pair].z, cos_i = pairs[12 * pair + 1].z;
      // f = (f·cos) / cos of the incoming direction of each evaluation.
      const double on_oi = v[0].x / cos_i, on_io = v[1].x / cos_o, off_oi = v[2].x / cos_i, off_io = v[3].x / cos_o;
      const double s_d = v[4].x / cos_i, s_b = v[5].x / cos_i;
      std::ostringstream what;
      what << "base " << m.base << ", metallic " << m.metallic << ", roughness " << m.roughness << ", pair " << k;
      EXPECT_NEAR(off_oi, off_io, 1e-4 * (1.0 + std::fabs(off_oi))) << what.str() << " (off)";
      const double k_o = 1.0 / t[2 * pair].x - 1.0, k_i = 1.0 / t[2 * pair + 1].x - 1.0;
      const double expected = (1.0 - m.metallic) * 0.04 * (k_o - k_i) * s_d + m.metallic * m.base * (k_o - k_i) * s_b;
      EXPECT_NEAR(on_oi - on_io, expected, 1e-4 * (1.0 + std::fabs(on_oi))) << what.str() << " (on)";
    }
}

// The generated tables live only in the build (embedded copies): a kernels/ folder, as with
// CLPT_KERNEL_DIR, gets them from there, and both give the same preprocessed BSDF.
TEST(BsdfTables, KernelDirectoryModeFindsTheGeneratedTables) {
  const std::string embedded = clpt::KernelSources::embedded().preprocess("bsdf_gltf.cl");
  EXPECT_NE(embedded.find("clpt_ms_espec_avg"), std::string::npos);
  const std::string disk =
      clpt::KernelSources::from_directory(std::string(CLPT_SOURCE_DIR) + "/kernels").preprocess("bsdf_gltf.cl");
  EXPECT_EQ(disk, embedded);
}

// ---- Rendered furnace through the C API ----

// A white sphere (flat-shaded, so the shading normal is the facet's and no sample is lost below
// it) under a uniform environment of radiance 1, seen by a camera: with compensation every ring of
// the sphere (view angles from 0 to ~75°) returns the environment's radiance within 1 %, at every
// roughness, metal or dielectric. Without it the rough white metal is visibly darker (the test can
// fail): its mean is below 0.9.
TEST(BsdfRender, WhiteSphereFurnaceMatchesTheEnvironment) {
  CLPT_REQUIRE_API_DEVICE();
  clpt_context ctx = clpt_test::api_fixture().ctx;
  struct Run {
    float metallic, roughness;
    uint32_t flags;
  };
  const Run runs[] = {{1.0f, 0.0f, kOn}, {1.0f, 0.25f, kOn}, {1.0f, 0.5f, kOn}, {1.0f, 0.75f, kOn},
                      {1.0f, 1.0f, kOn}, {0.0f, 0.0f, kOn},  {0.0f, 0.25f, kOn}, {0.0f, 0.5f, kOn},
                      {0.0f, 0.75f, kOn}, {0.0f, 1.0f, kOn}, {1.0f, 1.0f, 0u}};
  const uint32_t w = 48, h = 48, spp = 64;
  std::printf("rendered white sphere under radiance 1 (%ux%u, %u spp): ring means, centre to rim\n", w, h, spp);
  for (const Run& run : runs) {
    clpt_test::GltfBuilder b;
    clpt_test::GltfMaterial m;
    m.metallic = run.metallic;
    m.roughness = run.roughness;
    b.materials.push_back(m);
    b.meshes.push_back(clpt_test::uv_sphere(0, 0, 0, 1, 48, 96, 0));
    b.meshes.back().normals.clear();
    b.camera = true;
    const std::string js = b.json();
    clpt_scene s = nullptr;
    ASSERT_EQ(clpt_scene_load_memory(ctx, js.data(), js.size(), nullptr, "furnace", &s), CLPT_OK)
        << clpt_context_last_error(ctx);
    clpt_renderer_settings rs;
    clpt_renderer_settings_default(&rs);
    rs.width = w;
    rs.height = h;
    rs.max_depth = 4;
    rs.seed = 3;
    rs.background[0] = rs.background[1] = rs.background[2] = 1.0f;
    rs.flags = run.flags;
    clpt_renderer r = nullptr;
    ASSERT_EQ(clpt_renderer_create(ctx, s, clpt_test::api_fixture().device, &rs, &r), CLPT_OK)
        << clpt_context_last_error(ctx);
    ASSERT_EQ(clpt_renderer_render(r, spp), CLPT_OK) << clpt_renderer_last_error(r);
    std::vector<float> sums(size_t(w) * h * 4);
    std::vector<uint32_t> counts(size_t(w) * h);
    ASSERT_EQ(clpt_renderer_read_sums(r, sums.data(), counts.data(), size_t(w) * h), CLPT_OK);
    clpt_renderer_release(r);
    clpt_scene_release(s);
    // Rings by distance from the image centre relative to the sphere's image radius.
    const double tan_half = std::tan(0.5 * 0.7), radius_px = (1.0 / std::sqrt(8.0)) / tan_half * 0.5 * h;
    const double edges[] = {0.0, 0.5, 0.8, 0.95};
    double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0}, all = 0.0;
    int n[3] = {0, 0, 0}, hits = 0;
    for (uint32_t y = 0; y < h; ++y)
      for (uint32_t x = 0; x < w; ++x) {
        const size_t p = size_t(y) * w + x;
        if (sums[p * 4 + 3] < 0.999f * counts[p]) continue;  // only pixels fully on the sphere
        const double v = sums[p * 4 + 1] / counts[p];
        const double rho = std::hypot(x + 0.5 - 0.5 * w, y + 0.5 - 0.5 * h) / radius_px;
        all += v;
        ++hits;
        for (int ring = 0; ring < 3; ++ring)
          if (rho >= edges[ring] && rho < edges[ring + 1]) {
            sum[ring] += v;
            sum2[ring] += v * v;
            ++n[ring];
          }
      }
    ASSERT_GT(hits, 500) << "the sphere should cover much of the image";
    std::printf("%-10s roughness %.2f compensation %-3s:", run.metallic > 0.5f ? "metal" : "dielectric",
                run.roughness, run.flags ? "on" : "off");
    for (int ring = 0; ring < 3; ++ring) {
      ASSERT_GT(n[ring], 20) << "ring " << ring;
      const double mean = sum[ring] / n[ring];
      const double se = std::sqrt(std::max(0.0, sum2[ring] / n[ring] - mean * mean) / n[ring]);
      std::printf(" %.4f ± %.4f", mean, se);
      if (run.flags) {
        EXPECT_NEAR(mean, 1.0, 0.01) << "roughness " << run.roughness << ", metallic " << run.metallic << ", ring " << ring;
        EXPECT_LT(se, 3e-3) << "ring " << ring << " is too noisy for a 1 % test";
      }
    }
    std::printf("\n");
    if (!run.flags) {
      EXPECT_LT(all / hits, 0.9) << "without compensation a rough white metal loses energy";
    }
  }
}

// ---- Effectively smooth materials (roughness² < CLPT_SMOOTH_ALPHA = 1e-3): a delta lobe ----

// Schlick's F at μ.
double schlick(double f0, double mu) { return f0 + (1.0 - f0) * std::pow(1.0 - mu, 5.0); }

// The rays of a smooth material: a delta-lobe sample is exactly the mirror direction, with pdf 0,
// the delta flag and a weight of the layer's reflectance over the lobe's probability (white metal
// with F0 = 1: 1 exactly); every other sample is the cosine lobe, and eval (what light sampling
// and MIS see) holds no spike: towards the mirror direction it is the diffuse base alone
// (f·cos/cos = (1 − Es-ish)·base/π, far below what the α = 1e-3 GGX lobe gave there, ~1e5).
TEST_F(BsdfTest, SmoothSampleIsTheMirrorAndEvalHasNoSpike) {
  struct S {
    float base, metallic, roughness, theta;
    uint32_t flags;
  };
  const S cases[] = {{1.0f, 1.0f, 0.0f, 30.0f, kOn}, {0.8f, 0.0f, 0.0f, 50.0f, kOn}, {0.8f, 0.0f, 0.02f, 70.0f, 0u},
                     {0.5f, 0.5f, 0.0f, 10.0f, kOn}, {0.9f, 1.0f, 0.02f, 80.0f, 0u}};
  for (const S& sc : cases) {
    Case c{sc.base, sc.metallic, sc.roughness, sc.theta, sc.flags};
    std::vector<clpt_float4> wi_pdf, weight;
    sample(c, 31u, &wi_pdf, &weight);
    const clpt_float4 wo = wo_of(c);
    size_t delta = 0, diffuse = 0;
    for (size_t i = 0; i < kSamples; i += 7) {
      const clpt_float4& s = wi_pdf[i];
      if (weight[i].w == 1.0f) {
        ++delta;
        ASSERT_EQ(s.w, 0.0f) << "a delta sample has no density";
        ASSERT_NEAR(s.x, -wo.x, 1e-6f) << "sample " << i;
        ASSERT_NEAR(s.y, -wo.y, 1e-6f) << "sample " << i;
        ASSERT_NEAR(s.z, wo.z, 1e-6f) << "sample " << i;
        if (sc.base == 1.0f && sc.metallic == 1.0f) {
          ASSERT_NEAR(weight[i].x, 1.0f, 1e-5f) << "F0 = 1 mirror";
        }
      } else if (s.w > 0.0f) {
        ++diffuse;
        ASSERT_LE(s.w, s.z / kPi * 1.0001 + 1e-7) << "the continuous pdf is at most the cosine lobe's";
      }
    }
    if (sc.metallic == 1.0f) {
      EXPECT_EQ(diffuse, 0u) << "a metal has no diffuse lobe";
      EXPECT_GT(delta, 0u);
    } else {
      EXPECT_GT(delta, 0u);
      EXPECT_GT(diffuse, 0u);
    }
    // eval at the mirror direction and 0.06° beside it: only the diffuse part, smooth in direction.
    // The diffuse base can exceed (1 − m)·base/π only by 1/(1 − EsAvg) (< 1.1) with compensation.
    const double cr = std::cos(0.001), sn = std::sin(0.001);
    const clpt_float4 mirror{-wo.x, -wo.y, wo.z, 0.0f};
    const clpt_float4 beside{float(-wo.x * cr + wo.z * sn), -wo.y, float(wo.z * cr + wo.x * sn), 0.0f};
    const std::vector<clpt_float4> v = eval(c, {mirror, beside});
    const double cos_i[2] = {wo.z, beside.z};
    const double f_max = (1.0 - sc.metallic) * sc.base / kPi / 0.9;
    double f[2];
    for (int k = 0; k < 2; ++k) {
      f[k] = v[k].x / cos_i[k];
      EXPECT_LE(f[k], f_max + 1e-7) << "eval towards the mirror, roughness " << sc.roughness;
      EXPECT_LE(v[k].w, cos_i[k] / kPi * 1.0001) << "the continuous pdf is at most the cosine lobe's";
    }
    EXPECT_NEAR(f[0], f[1], 1e-2 * f[0] + 1e-7) << "no spike at the mirror direction";
  }
}

// White furnace below the threshold (roughness 0 and 0.02) for a white metal (F0 = 1) and a white
// dielectric, view angles 0…85°, compensation on and off: the delta lobe's reflectance plus the
// diffuse base's albedo. On, energy conservation predicts 1 (within 0.5 %). Off, the metal
// reflects Schlick's F = 1 and the dielectric F(μo) (the specular layer's single-scattering albedo
// for α → 0) plus the specification's diffuse term (its quadrature). A black dielectric reflects
// exactly its delta lobe, F(μo) off and the tables' Es(μo) on.
TEST_F(BsdfTest, WhiteFurnaceOfSmoothMaterials) {
  const float thetas[] = {0.0f, 30.0f, 60.0f, 75.0f, 85.0f};
  std::vector<Material> mats;
  std::vector<clpt_float4> views, queries;
  struct Key {
    float base, metallic, roughness, theta;
    uint32_t flags;
  };
  std::vector<Key> keys;
  for (float base : {1.0f, 0.0f})
    for (float metallic : {1.0f, 0.0f})
      for (float r : {0.0f, 0.02f})
        for (float th : thetas)
          for (uint32_t flags : {kOn, 0u}) {
            if (base == 0.0f && metallic == 1.0f) continue;
            mats.push_back(material(base, metallic, r));
            clpt_float4 v = direction(th);
            v.w = float(flags);
            views.push_back(v);
            queries.push_back(clpt_float4{float(std::cos(th * kPi / 180.0)), 0.0f, 0.0f, 0.0f});
            keys.push_back({base, metallic, r, th, flags});
          }
  const std::vector<Albedo> a = furnace(mats, views, 512, 256, 41u);
  const std::vector<clpt_float4> t = tables(queries);
  double worst_on = 0.0, worst_off = 0.0;
  for (size_t k = 0; k < keys.size(); ++k) {
    const Key& key = keys[k];
    const double mu = std::cos(key.theta * kPi / 180.0);
    std::ostringstream what;
    what << (key.metallic > 0.5f ? "metal" : "dielectric") << " base " << key.base << ", roughness "
         << key.roughness << ", θo " << key.theta << "°, compensation " << (key.flags ? "on" : "off")
         << ": albedo " << a[k].mean << " ± " << a[k].stderr_mc;
    EXPECT_NEAR(a[k].mean_blue, a[k].mean, 1e-6 + 1e-6 * a[k].mean) << what.str();
    double expected;
    if (key.base == 0.0f) {
      expected = key.flags ? t[k].y : schlick(0.04, mu);
    } else if (key.flags) {
      expected = 1.0;
    } else {
      expected = key.metallic > 0.5f ? 1.0 : schlick(0.04, mu) + diffuse_off_albedo(key.theta);
    }
    const double tol = key.flags && key.base > 0.0f ? 5e-3 : 5.0 * a[k].stderr_mc + 2e-3;
    EXPECT_NEAR(a[k].mean, expected, tol) << what.str() << ", expected " << expected;
    (key.flags ? worst_on : worst_off) =
        std::max(key.flags ? worst_on : worst_off, std::fabs(a[k].mean - expected));
  }
  std::printf("smooth furnace: worst |albedo - expected| on %.2e, off %.2e\n", worst_on, worst_off);
}

// The continuous part of a smooth dielectric is the cosine lobe with probability 1 − p_spec: the
// non-delta samples against the pdf that eval reports (chi-square, as for the rough lobes).
TEST_F(BsdfTest, ChiSquareOfTheSmoothContinuousPart) {
  const Case cases[] = {{0.8f, 0.0f, 0.0f, 30.0f, kOn}, {0.5f, 0.0f, 0.0f, 75.0f, 0u},
                        {0.6f, 0.5f, 0.02f, 45.0f, kOn}};
  chi_square(cases, int(sizeof(cases) / sizeof(cases[0])), 8642u);
}

// ---- KHR_materials_ior and KHR_materials_specular: the BSDF built with CLPT_HAS_SPECULAR ----

// The helpers above on the general dielectric code (program_), with the default build kept
// (default_program_) to compare against.
class SpecularBsdfTest : public BsdfTest {
 protected:
  static void SetUpTestSuite() {
    clpt::DeviceEntry dev;
    if (!clpt_test::internal_test_device(&dev)) return;
    queue_ = new clpt::DeviceQueue(dev);
    program_ = clpt_test::build_test_program(*queue_, "tests/bsdf_test.cl", "-DCLPT_HAS_SPECULAR");
    default_program_ = clpt_test::build_test_program(*queue_, "tests/bsdf_test.cl");
  }
  static void TearDownTestSuite() {
    if (default_program_) clReleaseProgram(default_program_);
    default_program_ = nullptr;
    BsdfTest::TearDownTestSuite();
  }
  // The layer as host/scene/pack.cpp packs it: ((ior − 1)/(ior + 1))² (ior 0: 1) × colour, specular.
  static clpt_float4 layer(double ior, float specular, float r = 1.0f, float g = 1.0f, float b = 1.0f) {
    const double q = ior == 0.0 ? 1.0 : (ior - 1.0) / (ior + 1.0);
    return clpt_float4{float(q * q * r), float(q * q * g), float(q * q * b), specular};
  }
  static Material layered(float base, float metallic, float roughness, const clpt_float4& l) {
    Material m = material(base, metallic, roughness);
    m.specular = l;
    return m;
  }
  // (Es(F0, μ), EsAvg(F0), E1(μ)) as the general BSDF forms them, at (cos θ, roughness, F0).
  static std::vector<clpt_float4> espec_f0(const std::vector<clpt_float4>& queries) {
    return tables(queries, "ms_espec_f0_test");
  }
  static cl_program default_program_;
};

cl_program SpecularBsdfTest::default_program_ = nullptr;

// The general code at the default layer (F0 0.04f, specular 1) against the default build, which
// is the code scenes without the extensions compile (host/scene/pack.cpp sets CLPT_HAS_SPECULAR
// only for another layer; that scenes with ior 1.5 get no feature is tests/unit/test_materials.cpp,
// Materials.DefaultLayerNeedsNoSpecularFeature). Only the F0 = 0.04 table against the Lagrange
// combination of the F0 = 0 and 1/2 tables differs, by float rounding.
TEST_F(SpecularBsdfTest, DefaultLayerMatchesTheDefaultKernel) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Material> mats;
  std::vector<clpt_float4> pairs;
  for (int k = 0; k < 2000; ++k) {
    mats.push_back(material(float(u(rng)), k % 3 == 0 ? 0.0f : float(u(rng)), float(u(rng))));
    clpt_float4 o = direction(88.0 * std::sqrt(u(rng)), 360.0 * u(rng));
    o.w = float(k % 2 ? kOn : 0u);
    pairs.push_back(o);
    pairs.push_back(direction(88.0 * std::sqrt(u(rng)), 360.0 * u(rng)));
  }
  const std::vector<clpt_float4> general = eval_pairs(mats, pairs);
  std::swap(program_, default_program_);
  const std::vector<clpt_float4> reference = eval_pairs(mats, pairs);
  std::swap(program_, default_program_);
  size_t identical[2] = {0, 0};
  double worst[2] = {0.0, 0.0};
  for (size_t i = 0; i < mats.size(); ++i) {
    const int on = int(i % 2);
    const float* a = &general[i].x;
    const float* b = &reference[i].x;
    bool same = true;
    for (int c = 0; c < 4; ++c) {
      same = same && std::memcmp(&a[c], &b[c], sizeof(float)) == 0;
      const double rel = std::fabs(double(a[c]) - b[c]) / (1e-6 + std::fabs(double(b[c])));
      worst[on] = std::max(worst[on], rel);
      ASSERT_NEAR(a[c], b[c], 2e-5 * (1e-3 + std::fabs(b[c]))) << "pair " << i << " component " << c;
    }
    identical[on] += same;
  }
  std::printf("default layer, general vs default kernel: off %zu/%zu bit-identical (worst rel. %.1e), "
              "on %zu/%zu (worst rel. %.1e)\n", identical[0], mats.size() / 2, worst[0], identical[1],
              mats.size() / 2, worst[1]);
  EXPECT_EQ(identical[0], mats.size() / 2) << "without compensation the general code is the default's arithmetic";
}

// ior 1 gives F0 = 0: Schlick's F is then (1 − V·H)⁵ (F90 stays 1, as the extensions define it), so
// a black dielectric reflects only that grazing term: nothing for a mirror at normal incidence,
// the tables' Es(0, μo) (no compensation: F0·k = 0) elsewhere. specular 0 reflects nothing at
// all, and over a white base leaves exactly the Lambertian base.
TEST_F(SpecularBsdfTest, IorOneAndSpecularZero) {
  std::vector<Material> mats;
  std::vector<clpt_float4> views, queries;
  struct Key {
    float roughness, theta, specular, base;
    uint32_t flags;
  };
  std::vector<Key> keys;
  for (float base : {0.0f, 1.0f})
    for (float spec : {1.0f, 0.0f})
      for (float r : {0.0f, 0.5f, 1.0f})
        for (float th : {0.0f, 60.0f, 80.0f})
          for (uint32_t flags : {kOn, 0u}) {
            if (base > 0.0f && spec > 0.0f) continue;
            mats.push_back(layered(base, 0.0f, r, layer(1.0, spec)));
            clpt_float4 v = direction(th);
            v.w = float(flags);
            views.push_back(v);
            queries.push_back(clpt_float4{float(std::cos(th * kPi / 180.0)), r, 0.0f, 0.0f});
            keys.push_back({r, th, spec, base, flags});
          }
  const std::vector<Albedo> a = furnace(mats, views, 256, 256, 5u);
  const std::vector<clpt_float4> t = espec_f0(queries);
  for (size_t k = 0; k < keys.size(); ++k) {
    const Key& key = keys[k];
    std::ostringstream what;
    what << "ior 1, base " << key.base << ", specular " << key.specular << ", roughness " << key.roughness
         << ", θo " << key.theta << "°, compensation " << (key.flags ? "on" : "off") << ": albedo " << a[k].mean;
    if (key.base > 0.0f) {
      EXPECT_NEAR(a[k].mean, 1.0, 1e-5) << what.str() << ": specular 0 is the Lambertian base alone";
    } else if (key.specular == 0.0f) {
      EXPECT_EQ(a[k].mean, 0.0) << what.str();
    } else {
      EXPECT_NEAR(a[k].mean, t[k].x, 5.0 * a[k].stderr_mc + 3e-3) << what.str() << ", Es(0) " << t[k].x;
      if (key.roughness == 0.0f && key.theta == 0.0f) {
        EXPECT_LT(a[k].mean, 1e-6) << what.str();
      }
    }
  }
}

// White furnace of a white dielectric for ior 1 … 5 and 0 (F0 = 1) and specular 0, 1/2, 1, with
// compensation: the albedo is 1 within 0.5 % at roughness 0 … 1 and view angles 0 … 85°
// (2^18 samples each, standard error ≤ 1e-3). A coloured F0 (ior 2.5, specularColor
// (1, 0.5, 0.1)) reflects 1 in its strongest channel (red) and less in the others (blue).
TEST_F(SpecularBsdfTest, WhiteFurnaceForAnyIorAndSpecular) {
  const double iors[] = {1.0, 1.33, 1.5, 2.5, 5.0, 0.0};
  const float speculars[] = {0.0f, 0.5f, 1.0f}, roughs[] = {0.0f, 0.3f, 0.6f, 1.0f};
  const float thetas[] = {0.0f, 45.0f, 75.0f, 85.0f};
  std::vector<Material> mats;
  std::vector<clpt_float4> views;
  struct Key {
    double ior;
    float specular, roughness, theta;
    bool coloured;
  };
  std::vector<Key> keys;
  auto add = [&](const Key& key, const clpt_float4& l) {
    mats.push_back(layered(1.0f, 0.0f, key.roughness, l));
    clpt_float4 v = direction(key.theta);
    v.w = float(kOn);
    views.push_back(v);
    keys.push_back(key);
  };
  for (double ior : iors)
    for (float spec : speculars)
      for (float r : roughs)
        for (float th : thetas) add({ior, spec, r, th, false}, layer(ior, spec));
  for (float r : roughs)
    for (float th : thetas) add({2.5, 1.0f, r, th, true}, layer(2.5, 1.0f, 1.0f, 0.5f, 0.1f));
  const std::vector<Albedo> a = furnace(mats, views, 1024, 256, 17u);
  double worst = 0.0, worst_noise = 0.0;
  std::printf("white dielectric furnace with compensation: worst |albedo - 1| per ior (over specular, "
              "roughness, angle)\n");
  for (size_t i = 0; i < sizeof(iors) / sizeof(iors[0]); ++i) {
    double w = 0.0;
    for (size_t k = 0; k < keys.size(); ++k)
      if (!keys[k].coloured && keys[k].ior == iors[i]) w = std::max(w, std::fabs(a[k].mean - 1.0));
    std::printf("  ior %.2f (F0 %.4f): %.2e\n", iors[i], double(layer(iors[i], 1.0f).x), w);
  }
  for (size_t k = 0; k < keys.size(); ++k) {
    const Key& key = keys[k];
    std::ostringstream what;
    what << "ior " << key.ior << (key.coloured ? " coloured" : "") << ", specular " << key.specular << ", roughness "
         << key.roughness << ", θo " << key.theta << "°: albedo " << a[k].mean << " ± " << a[k].stderr_mc
         << " (blue " << a[k].mean_blue << ")";
    worst_noise = std::max(worst_noise, a[k].stderr_mc);
    EXPECT_NEAR(a[k].mean, 1.0, 5e-3) << what.str();
    worst = std::max(worst, std::fabs(a[k].mean - 1.0));
    if (key.coloured) {
      EXPECT_LT(a[k].mean_blue, a[k].mean) << what.str();
      EXPECT_LE(a[k].mean_blue, 1.0 + 1e-3) << what.str();
    } else {
      EXPECT_NEAR(a[k].mean_blue, a[k].mean, 1e-6 + 1e-6 * a[k].mean) << what.str() << ": grey in, colour out";
    }
  }
  std::printf("worst |albedo - 1| %.2e over %zu cases; largest standard error %.2e\n", worst, keys.size(), worst_noise);
  EXPECT_LT(worst_noise, 1e-3);
}

// Sampling against the pdf with layers other than the default: a tinted, weakened layer, a high
// IOR, F0 = 1 (ior 0), F0 = 0 (ior 1), and specular 0 (the cosine lobe alone), on and off.
TEST_F(SpecularBsdfTest, ChiSquareSamplingMatchesPdfWithIorAndSpecular) {
  const Case cases[] = {
      {0.8f, 0.0f, 0.5f, 30.0f, kOn, layer(2.5, 0.7f, 1.0f, 0.5f, 0.25f)},
      {0.5f, 0.0f, 0.2f, 70.0f, 0u, layer(5.0, 1.0f)},
      {0.6f, 0.3f, 0.4f, 45.0f, kOn, layer(0.0, 1.0f, 0.3f, 0.6f, 0.9f)},
      {0.7f, 0.0f, 0.8f, 20.0f, 0u, layer(1.0, 1.0f)},
      {0.9f, 0.0f, 0.3f, 60.0f, kOn, layer(1.5, 0.0f)},
      {0.4f, 0.0f, 0.25f, 80.0f, kOn, layer(1.33, 0.5f)},
  };
  chi_square(cases, int(sizeof(cases) / sizeof(cases[0])), 2468u);
}

// Es(F0, μ) from the F0 = 0 and 1/2 tables against the independent Monte Carlo estimate of the
// compensated layer, Ess(F0)·(1 + F0 (1/E1 − 1)), at table nodes; EsAvg(F0) against the cosine-
// weighted average of the lookup itself.
TEST_F(SpecularBsdfTest, TablesForAnyF0MatchIndependentMonteCarlo) {
  const int nodes[][2] = {{31, 31}, {12, 31}, {15, 20}, {31, 10}, {25, 6}, {12, 12}};
  std::vector<clpt_float4> q;
  for (float f0 : {0.0f, 0.2f, 0.7f})
    for (const auto& n : nodes) {
      const double x = n[0] / 31.0;
      q.push_back(clpt_float4{float(x * x), float(n[1] / 31.0), f0, 0.0f});
    }
  const std::vector<clpt_float4> t = espec_f0(q);
  uint64_t seed = 100;
  for (size_t k = 0; k < q.size(); ++k) {
    const McAlbedo e1 = mc_albedo(q[k].x, q[k].y, 1.0, 400000, seed++);
    const McAlbedo ess = mc_albedo(q[k].x, q[k].y, q[k].z, 400000, seed++);
    const double es = ess.mean * (1.0 + q[k].z * (1.0 / e1.mean - 1.0));
    EXPECT_NEAR(t[k].x, es, 5.0 * ess.stderr_mc * (1.0 + q[k].z / e1.mean) + 5.0 * e1.stderr_mc + 3e-4)
        << "Es at cos θ " << q[k].x << ", roughness " << q[k].y << ", F0 " << q[k].z;
  }
  for (float f0 : {0.0f, 0.3f, 0.9f})
    for (float r : {0.0f, 0.55f, 1.0f}) {
      const int n = 4096;
      std::vector<clpt_float4> qq;
      for (int i = 0; i < n; ++i) {
        const double x = (i + 0.5) / n;
        qq.push_back(clpt_float4{float(x * x), r, f0, 0.0f});
      }
      const std::vector<clpt_float4> v = espec_f0(qq);
      double avg = 0.0;
      for (int i = 0; i < n; ++i) {
        const double x = (i + 0.5) / n;
        avg += 4.0 * v[i].x * x * x * x / n;
      }
      EXPECT_NEAR(v[0].y, avg, 2e-5) << "EsAvg at roughness " << r << ", F0 " << f0;
    }
}

// A grey sphere (base 0.5, flat-shaded) under a uniform environment of radiance 1: with
// specularFactor 0, or a specularTexture whose A is 0, it is the Lambertian base alone and every
// ring returns 0.5; with the default layer the specular reflection makes it brighter (the test
// can fail).
TEST(BsdfRender, SpecularZeroSphereIsLambertian) {
  CLPT_REQUIRE_API_DEVICE();
  clpt_context ctx = clpt_test::api_fixture().ctx;
  const uint32_t w = 40, h = 40, spp = 64;
  const std::vector<uint8_t> clear = {255, 255, 255, 0};
  const std::string texture_uri = clpt_test::data_uri("image/png", clpt_test::encode_png8(1, 1, 4, clear));
  struct Run {
    const char* name;
    const char* members;  // material extensions
    bool texture;
    bool lambertian;
  };
  const Run runs[] = {
      {"specularFactor 0", "\"KHR_materials_specular\":{\"specularFactor\":0}", false, true},
      {"specularTexture A 0", "\"KHR_materials_specular\":{\"specularTexture\":{\"index\":0}}", true, true},
      {"default layer", "", false, false},
  };
  for (const Run& run : runs) {
    clpt_test::GltfBuilder b;
    clpt_test::GltfMaterial m;
    m.base[0] = m.base[1] = m.base[2] = 0.5f;
    m.metallic = 0.0f;
    m.roughness = 0.4f;
    b.materials.push_back(m);
    b.meshes.push_back(clpt_test::uv_sphere(0, 0, 0, 1, 48, 96, 0));
    b.meshes.back().normals.clear();
    if (run.texture) {
      b.image_uris.push_back(texture_uri);
      b.textures.push_back({0, -1});
      b.meshes.back().uvs.assign(2 * (b.meshes.back().positions.size() / 3), 0.5f);
    }
    b.camera = true;
    b.extensions_used.push_back("KHR_materials_specular");
    std::string js = b.json();
    if (*run.members) js = clpt_test::with_material_extensions(js, 0, run.members);
    clpt_scene s = nullptr;
    ASSERT_EQ(clpt_scene_load_memory(ctx, js.data(), js.size(), nullptr, "specular", &s), CLPT_OK)
        << clpt_context_last_error(ctx);
    clpt_renderer_settings rs;
    clpt_renderer_settings_default(&rs);
    rs.width = w;
    rs.height = h;
    rs.max_depth = 4;
    rs.seed = 9;
    rs.background[0] = rs.background[1] = rs.background[2] = 1.0f;
    clpt_renderer r = nullptr;
    ASSERT_EQ(clpt_renderer_create(ctx, s, clpt_test::api_fixture().device, &rs, &r), CLPT_OK)
        << clpt_context_last_error(ctx);
    ASSERT_EQ(clpt_renderer_render(r, spp), CLPT_OK) << clpt_renderer_last_error(r);
    std::vector<float> sums(size_t(w) * h * 4);
    std::vector<uint32_t> counts(size_t(w) * h);
    ASSERT_EQ(clpt_renderer_read_sums(r, sums.data(), counts.data(), size_t(w) * h), CLPT_OK);
    clpt_renderer_release(r);
    clpt_scene_release(s);
    const double tan_half = std::tan(0.5 * 0.7), radius_px = (1.0 / std::sqrt(8.0)) / tan_half * 0.5 * h;
    const double edges[] = {0.0, 0.5, 0.8, 0.95};
    double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0};
    int n[3] = {0, 0, 0};
    for (uint32_t y = 0; y < h; ++y)
      for (uint32_t x = 0; x < w; ++x) {
        const size_t p = size_t(y) * w + x;
        if (sums[p * 4 + 3] < 0.999f * counts[p]) continue;
        const double v = sums[p * 4 + 1] / counts[p];
        const double rho = std::hypot(x + 0.5 - 0.5 * w, y + 0.5 - 0.5 * h) / radius_px;
        for (int ring = 0; ring < 3; ++ring)
          if (rho >= edges[ring] && rho < edges[ring + 1]) {
            sum[ring] += v;
            sum2[ring] += v * v;
            ++n[ring];
          }
      }
    std::printf("grey sphere, %-20s:", run.name);
    for (int ring = 0; ring < 3; ++ring) {
      ASSERT_GT(n[ring], 10) << run.name << ", ring " << ring;
      const double mean = sum[ring] / n[ring];
      const double se = std::sqrt(std::max(0.0, sum2[ring] / n[ring] - mean * mean) / n[ring]);
      std::printf(" %.4f ± %.4f", mean, se);
      if (run.lambertian) {
        EXPECT_NEAR(mean, 0.5, 5e-3) << run.name << ", ring " << ring;
      } else {
        EXPECT_GT(mean, 0.51) << run.name << ", ring " << ring << ": the default layer reflects";
      }
    }
    std::printf("\n");
  }
}

}  // namespace
