// gen_ms_tables — writes the directional-albedo tables of the glTF GGX lobe that the kernel's
// multiple-scattering compensation reads (kernels/bsdf_gltf.cl), as a kernel header of __constant
// arrays. CMake builds and runs it at build time (host/CMakeLists.txt); the header lives only in
// the build tree and is embedded into the binary like the kernel files. Nothing here is committed
// output: change the generator and the build regenerates the tables. tests/unit/test_bsdf.cpp
// checks the tables against an independent Monte Carlo estimate.
//
//   usage: clpt_gen_ms_tables OUT.h
//
// What is tabulated (α = max(roughness², 1e-3), the kernel's gltf_alpha; μ = cos θ):
//   E1(μ, r)   = ∫ D·Vis·cos θi dωi                single-scattering albedo with F = 1
//   Es(μ, r)   = Ess(μ, r)·(1 + 0.04 (1/E1 − 1))  albedo of the F0 = 0.04 specular layer,
//                Ess = ∫ F_Schlick(0.04, V·H)·D·Vis·cos θi dωi, compensated as the kernel does
//                (Turquin 2019's scaling, see bsdf_gltf.cl)
//   EsAvg(r)   = 2 ∫₀¹ Es_lerp(μ, r) μ dμ          cosine-weighted hemispherical average of the
//                kernel's interpolant of Es (not of the exact Es), so that the diffuse base
//                weighted by (1 − Es(μo))(1 − Es(μi)) / (1 − EsAvg) reflects exactly 1 − Es(μo).
//   Es0, Esh   the same compensated albedo for F0 = 0 and F0 = 1/2, with their averages Es0Avg,
//                EshAvg: for KHR_materials_ior / _specular, where F0 is any value in [0, 1].
//                Schlick's F is linear in F0 and Turquin's factor 1 + F0 (1/E1 − 1) too, so
//                Es(F0) = (F0·E1 + (1 − F0)·Ew)(1 + F0 (1/E1 − 1)) is a quadratic in F0 (Ew the
//                albedo with F = (1 − V·H)⁵) whose value at F0 = 1 is exactly 1. The kernel
//                evaluates it by Lagrange interpolation through F0 = 0, 1/2, 1:
//                  Es(F0) = (2F0 − 1)(F0 − 1)·Es0 + 4F0(1 − F0)·Esh + F0(2F0 − 1),
//                exact at every node, and because the weights do not depend on μ, the same
//                weights on Es0Avg, EshAvg and 1 give exactly the average of that interpolant.
//                (Nodes 0, 1/2, 1 keep the weights within [−1/8, 1]; nodes 0, 0.04, 1 would
//                multiply the tables' interpolation error by up to 6.)
// D, Vis (height-correlated Smith) and G1 are the kernel's formulas, in double precision.
//
// Grid: 32 × 32 nodes, rows = roughness r = j/31 (the material's perceptual roughness, which the
// kernel has at hand), columns = x = sqrt(μ) = i/31. The sqrt puts nodes near grazing, where
// shadowing makes E fall steeply at low roughness: with nodes uniform in μ the largest relative
// interpolation error of E1 for view angles up to 85° is 2e-3 and up to 89° 6 %, with x = sqrt(μ)
// 1.6e-3 and 0.7 % (against the integrals at cell midpoints, measured while choosing the grid).
//
// Quadrature: E(μ) = E_h[G2/G1 · F] over GGX visible normals h (Heitz 2018), as a product midpoint
// rule over the sampler's two uniform numbers (u0, u1). The integrand vanishes continuously at the
// horizon (G2 → 0) but the visible-normal disk has a square-root edge at u0 → 1, where the low-
// roughness lobe's tail — the energy the lobe loses — lives; the substitution u0 = 1 − (1 − s)³
// (midpoint in s) resolves it. 128 × 128 points give |error| < 6e-5 against 4096² points at the
// roughness / angle pairs checked while choosing it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

constexpr int kSize = 32;         // table nodes per axis
constexpr int kQuadrature = 128;  // midpoint points per axis of the visible-normal quadrature
constexpr double kPi = 3.14159265358979323846;
constexpr double kMinAlpha = 1.0e-3;  // CLPT_MIN_ALPHA
constexpr double kF0 = 0.04;          // the dielectric layer's Schlick F0 (glTF, ior 1.5)
constexpr double kF0Half = 0.5;       // the middle Lagrange node of Es(F0) (above)
constexpr double kMinMu = 1.0e-6;     // the x = 0 column (the kernel never asks for μ = 0)

double alpha_of(double roughness) { return std::max(roughness * roughness, kMinAlpha); }

// The kernel's ggx_g1 and ggx_vis.
double ggx_g1(double n_dot_v, double alpha) {
  const double a2 = alpha * alpha;
  return 2.0 * n_dot_v / (n_dot_v + std::sqrt(a2 + (1.0 - a2) * n_dot_v * n_dot_v));
}
double ggx_vis(double n_dot_l, double n_dot_v, double alpha) {
  const double a2 = alpha * alpha;
  const double gv = n_dot_l * std::sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
  const double gl = n_dot_v * std::sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
  return 0.5 / (gv + gl);
}

struct Albedo {
  double e1;  // F = 1
  double ew;  // F = (1 − V·H)⁵ (so that Schlick's F0 + (1 − F0)·w gives F0·e1 + (1 − F0)·ew)
};

// Directional albedo for view cosine mu: visible normals by Heitz 2018's mapping of (u0, u1),
// weight f·cos/pdf = F·G2/G1 where the reflected direction is above the horizon.
Albedo directional_albedo(double mu, double alpha) {
  const double vx = std::sqrt(std::max(0.0, 1.0 - mu * mu)), vz = mu;  // view in the xz plane
  // The view in the hemisphere configuration (α = 1) and a frame around it.
  double hx = alpha * vx, hz = vz;
  const double len = std::sqrt(hx * hx + hz * hz);
  hx /= len;
  hz /= len;
  // Frame around vh = (hx, 0, hz): t1 = (0, 1, 0), t2 = cross(vh, t1) = (−hz, 0, hx). (At normal
  // incidence the kernel picks another t1; the integral is rotation invariant there.)
  const double s = 0.5 * (1.0 + hz);
  const double g1 = ggx_g1(mu, alpha);
  double e1 = 0.0, ew = 0.0;
  for (int i = 0; i < kQuadrature; ++i) {
    const double si = (i + 0.5) / kQuadrature;
    const double q = (1.0 - si) * (1.0 - si) * (1.0 - si);
    const double u0 = 1.0 - q;
    const double w_u0 = 3.0 * (1.0 - si) * (1.0 - si) / kQuadrature;  // du0/ds · ds
    const double r = std::sqrt(u0);
    for (int j = 0; j < kQuadrature; ++j) {
      const double phi = 2.0 * kPi * (j + 0.5) / kQuadrature;
      const double p1 = r * std::cos(phi);
      double p2 = r * std::sin(phi);
      p2 = (1.0 - s) * std::sqrt(std::max(0.0, 1.0 - p1 * p1)) + s * p2;
      const double p3 = std::sqrt(std::max(0.0, 1.0 - p1 * p1 - p2 * p2));
      // nh = p1·t1 + p2·t2 + p3·vh, then back to the ellipsoid configuration.
      double mx = alpha * (p3 * hx - p2 * hz);
      double my = alpha * p1;
      double mz = std::max(0.0, p2 * hx + p3 * hz);
      const double ml = std::sqrt(mx * mx + my * my + mz * mz);
      mx /= ml;
      my /= ml;
      mz /= ml;
      const double v_dot_h = vx * mx + vz * mz;
      const double lz = 2.0 * v_dot_h * mz - vz;
      if (!(lz > 0.0)) continue;
      const double g2 = ggx_vis(lz, mu, alpha) * 4.0 * lz * mu;
      const double w = w_u0 * g2 / g1;
      const double m1 = std::max(0.0, 1.0 - v_dot_h), m2 = m1 * m1;
      e1 += w;
      ew += w * m2 * m2 * m1;
    }
  }
  return {e1 / kQuadrature, ew / kQuadrature};
}

// 2 ∫₀¹ E(μ) μ dμ for E linear in x = sqrt(μ) between the nodes of `row` (μ = x², dμ = 2x dx:
// 4 ∫ E(x) x³ dx, a quartic per cell, exact with 3-point Gauss-Legendre).
double hemispherical_average(const double* row) {
  const double gx[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)}, gw[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  const double h = 1.0 / (kSize - 1);
  double sum = 0.0;
  for (int i = 0; i + 1 < kSize; ++i) {
    for (int k = 0; k < 3; ++k) {
      const double t = 0.5 * (1.0 + gx[k]);
      const double x = (i + t) * h;
      const double e = (1.0 - t) * row[i] + t * row[i + 1];
      sum += 0.5 * h * gw[k] * 4.0 * e * x * x * x;
    }
  }
  return sum;
}

void write_array(FILE* f, const char* name, const std::vector<double>& v, int per_line) {
  std::fprintf(f, "__constant float %s[%zu] = {\n", name, v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    std::fprintf(f, "%s%.9ef,%s", i % per_line == 0 ? "    " : " ", v[i],
                 (i + 1) % per_line == 0 || i + 1 == v.size() ? "\n" : "");
  }
  std::fprintf(f, "};\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT.h\n", argv[0]);
    return 2;
  }
  std::vector<double> e1(kSize * kSize), es(kSize * kSize), es_avg(kSize);
  std::vector<double> es0(kSize * kSize), es0_avg(kSize), esh(kSize * kSize), esh_avg(kSize);
  for (int j = 0; j < kSize; ++j) {
    const double alpha = alpha_of(double(j) / (kSize - 1));
    for (int i = 0; i < kSize; ++i) {
      const double x = double(i) / (kSize - 1);
      const Albedo a = directional_albedo(std::max(x * x, kMinMu), alpha);
      // The compensated albedo of the layer with Schlick F0 = f (see the header).
      auto compensated = [&](double f) { return (f * a.e1 + (1.0 - f) * a.ew) * (1.0 + f * (1.0 / a.e1 - 1.0)); };
      e1[j * kSize + i] = a.e1;
      es[j * kSize + i] = compensated(kF0);
      es0[j * kSize + i] = compensated(0.0);
      esh[j * kSize + i] = compensated(kF0Half);
    }
    es_avg[j] = hemispherical_average(&es[j * kSize]);
    es0_avg[j] = hemispherical_average(&es0[j * kSize]);
    esh_avg[j] = hemispherical_average(&esh[j * kSize]);
  }

  const std::string out = argv[1];
  const std::string tmp = out + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "gen_ms_tables: cannot write %s\n", tmp.c_str());
    return 1;
  }
  std::fprintf(f,
               "/* Generated by host/tools/gen_ms_tables.cpp at build time. Do not edit.\n"
               " * Directional albedo of the glTF GGX lobe (kernels/bsdf_gltf.cl): rows roughness\n"
               " * j/%d, columns sqrt(cos theta) i/%d, row-major. See the generator for the\n"
               " * definitions and the quadrature. */\n"
               "#ifndef CLPT_MS_TABLES_H\n#define CLPT_MS_TABLES_H\n\n"
               "#define CLPT_MS_TABLE_SIZE %d\n\n",
               kSize - 1, kSize - 1, kSize);
  std::fprintf(f, "/* E1: single-scattering albedo with F = 1. */\n");
  write_array(f, "clpt_ms_e1", e1, 4);
  std::fprintf(f, "\n/* Es: compensated albedo of the F0 = 0.04 specular layer. */\n");
  write_array(f, "clpt_ms_espec", es, 4);
  std::fprintf(f, "\n/* EsAvg: 2 * integral of the interpolated Es(mu) mu dmu, per roughness row. */\n");
  write_array(f, "clpt_ms_espec_avg", es_avg, 4);
  std::fprintf(f, "\n/* Es0, Esh: compensated albedo of the layer with F0 = 0 and F0 = 1/2 (any F0: the\n"
                  " * Lagrange interpolation through F0 = 0, 1/2, 1 in the generator), and their averages. */\n");
  write_array(f, "clpt_ms_espec0", es0, 4);
  write_array(f, "clpt_ms_espec0_avg", es0_avg, 4);
  write_array(f, "clpt_ms_espech", esh, 4);
  write_array(f, "clpt_ms_espech_avg", esh_avg, 4);
  std::fprintf(f, "\n#endif /* CLPT_MS_TABLES_H */\n");
  if (std::fclose(f) != 0 || std::rename(tmp.c_str(), out.c_str()) != 0) {
    std::fprintf(stderr, "gen_ms_tables: cannot write %s\n", out.c_str());
    return 1;
  }
  return 0;
}
