// clpt_emitter_bench — how to sample a point on an emissive triangle for next-event estimation:
// uniform in area (what kernels/light_emissive.cl does) or uniform in solid angle (Arvo 1995,
// "Stratified Sampling of Spherical Triangles"). Host-only, double precision, no OpenCL: for shading
// points at several distances below the Cornell box's ceiling light (the built-in scene's two
// emissive triangles, radiance 1), the variance of the unshadowed irradiance estimator
// E = ∫ L cosθ dω per sample under each strategy, the agreement of their means (both unbiased), and
// the host time per sample. Issue #5 asks to choose and measure; RESULTS.md has the numbers.
//
//   clpt_emitter_bench [--samples N]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scene/scene.h"

namespace {

using glm::dvec3;
constexpr double kPi = 3.14159265358979323846;

struct Tri {
  dvec3 a, b, c;
  double area;
  dvec3 n;
};

// Solid angle of triangle (a, b, c) seen from p (Van Oosterom & Strackee 1983).
double solid_angle(const Tri& t, const dvec3& p) {
  const dvec3 a = glm::normalize(t.a - p), b = glm::normalize(t.b - p), c = glm::normalize(t.c - p);
  const double num = std::fabs(glm::dot(a, glm::cross(b, c)));
  const double den = 1.0 + glm::dot(a, b) + glm::dot(b, c) + glm::dot(c, a);
  double om = 2.0 * std::atan2(num, den);
  return om < 0.0 ? om + 2.0 * kPi : om;
}

// Interior angle of the spherical triangle at vertex x (between the great circles to y and to z).
double vertex_angle(const dvec3& x, const dvec3& y, const dvec3& z) {
  const dvec3 n1 = glm::normalize(glm::cross(x, y)), n2 = glm::normalize(glm::cross(x, z));
  return std::acos(std::fmax(-1.0, std::fmin(1.0, glm::dot(n1, n2))));
}

// A direction uniform in the solid angle of the triangle seen from p (Arvo's inversion: choose the
// sub-triangle area u1·Ω, which fixes a point C' on arc AC, then a point on arc BC' by u2).
dvec3 sample_spherical_triangle(const Tri& t, const dvec3& p, double u1, double u2, double* omega) {
  const dvec3 A = glm::normalize(t.a - p), B = glm::normalize(t.b - p), C = glm::normalize(t.c - p);
  const double alpha = vertex_angle(A, B, C), beta = vertex_angle(B, C, A), gamma = vertex_angle(C, A, B);
  const double area = alpha + beta + gamma - kPi;
  *omega = area;
  const double cos_c = glm::dot(A, B);
  const double ap = u1 * area;  // area of the sub-triangle A B C'
  const double s = std::sin(ap - alpha), tt = std::cos(ap - alpha);
  const double u = tt - std::cos(alpha);
  const double v = s + std::sin(alpha) * cos_c;
  double q = ((v * tt - u * s) * std::cos(alpha) - v) / ((v * s + u * tt) * std::sin(alpha));
  q = std::fmax(-1.0, std::fmin(1.0, q));
  const dvec3 perp_ac = glm::normalize(C - glm::dot(C, A) * A);
  const dvec3 Cp = q * A + std::sqrt(std::fmax(0.0, 1.0 - q * q)) * perp_ac;
  const double z = 1.0 - u2 * (1.0 - glm::dot(Cp, B));
  const dvec3 perp_b = glm::normalize(Cp - glm::dot(Cp, B) * B);
  return z * B + std::sqrt(std::fmax(0.0, 1.0 - z * z)) * perp_b;
}

struct Result {
  double mean = 0.0, var = 0.0, ns_per_sample = 0.0;
};

template <typename F>
Result run(size_t n, F&& estimate) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  double s = 0.0, s2 = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < n; ++i) {
    const double f = estimate(U(rng), U(rng), U(rng));
    s += f;
    s2 += f * f;
  }
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Result r;
  r.mean = s / double(n);
  r.var = std::fmax(0.0, s2 / double(n) - r.mean * r.mean);
  r.ns_per_sample = 1e9 * dt / double(n);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  size_t n = 2000000;
  for (int i = 1; i < argc; ++i)
    if (!std::strcmp(argv[i], "--samples") && i + 1 < argc) n = std::strtoull(argv[++i], nullptr, 10);
  const clpt::Scene scene = clpt::load_default_scene();
  std::vector<Tri> tris;
  for (size_t i = 0; i < scene.triangles.size(); ++i) {
    const clpt::SceneMaterial& m = scene.materials[scene.triangle_materials[i]];
    if (m.emission.x + m.emission.y + m.emission.z <= 0.0f) continue;
    Tri t;
    t.a = dvec3(scene.positions[scene.triangles[i].x]);
    t.b = dvec3(scene.positions[scene.triangles[i].y]);
    t.c = dvec3(scene.positions[scene.triangles[i].z]);
    const dvec3 cr = glm::cross(t.b - t.a, t.c - t.a);
    t.area = 0.5 * glm::length(cr);
    t.n = glm::normalize(cr);
    tris.push_back(t);
  }
  if (tris.empty()) {
    std::fprintf(stderr, "no emissive triangles in the default scene\n");
    return 1;
  }
  double total_area = 0.0;
  dvec3 centre(0.0);
  for (const Tri& t : tris) {
    total_area += t.area;
    centre += (t.a + t.b + t.c) / 3.0 * t.area;
  }
  centre /= total_area;
  std::printf("# Emitter sampling: uniform area vs uniform solid angle (Cornell box light, %zu triangles, %.4f m²)\n\n",
              tris.size(), total_area);
  std::printf("Unshadowed irradiance E = ∫ L cos θ dω (L = 1) at points below the light's centre, normal +Y, "
              "offset sideways by half the light's width; %zu samples per estimate, host double precision.\n\n", n);
  std::printf("| height below the light | E (area) | E (solid angle) | variance per sample, area | solid angle | "
              "area / solid-angle variance | ns per sample, area | solid angle |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  const double half_width = 0.5 * std::sqrt(total_area);
  for (double h : {0.5, 0.2, 0.05, 0.01, 0.002}) {
    const dvec3 p = centre + dvec3(half_width, -h, 0.0);
    const dvec3 np(0.0, 1.0, 0.0);
    // Area: a triangle by area, then a uniform point on it.
    const Result ra = run(n, [&](double u0, double u1, double u2) {
      double pick = u0 * total_area;
      size_t k = 0;
      while (k + 1 < tris.size() && pick >= tris[k].area) pick -= tris[k++].area;
      const Tri& t = tris[k];
      const double su = std::sqrt(u1);
      const dvec3 x = (1.0 - su) * t.a + u2 * su * t.b + (1.0 - (1.0 - su) - u2 * su) * t.c;
      const dvec3 d = x - p;
      const double r2 = glm::dot(d, d);
      const dvec3 w = d / std::sqrt(r2);
      const double cs = glm::dot(w, np), cl = std::fabs(glm::dot(w, t.n));
      return cs > 0.0 ? cs * cl / r2 * total_area : 0.0;
    });
    // Solid angle: a triangle by solid angle, then a direction uniform in it.
    std::vector<double> om(tris.size());
    double om_total = 0.0;
    for (size_t k = 0; k < tris.size(); ++k) om_total += (om[k] = solid_angle(tris[k], p));
    const Result rs = run(n, [&](double u0, double u1, double u2) {
      double pick = u0 * om_total;
      size_t k = 0;
      while (k + 1 < tris.size() && pick >= om[k]) pick -= om[k++];
      double omega;
      const dvec3 w = sample_spherical_triangle(tris[k], p, u1, u2, &omega);
      const double cs = glm::dot(w, np);
      return cs > 0.0 ? cs * om_total : 0.0;
    });
    std::printf("| %.3f | %.5f | %.5f | %.3e | %.3e | %.2f | %.0f | %.0f |\n", h, ra.mean, rs.mean, ra.var, rs.var,
                rs.var > 0 ? ra.var / rs.var : 0.0, ra.ns_per_sample, rs.ns_per_sample);
    const double se = std::sqrt(ra.var / double(n) + rs.var / double(n));
    if (std::fabs(ra.mean - rs.mean) > 5.0 * se + 1e-12)
      std::printf("WARNING: the two estimators disagree by %.1f standard errors\n", std::fabs(ra.mean - rs.mean) / se);
  }
  return 0;
}
