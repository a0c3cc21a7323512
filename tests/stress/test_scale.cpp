// Scale and precision (issue #7): the same room (stress_gltf.h: a closed Cornell-like box with a
// ceiling light, a glossy sphere 2 cm above the floor and a box standing on it) with every
// position and the camera mapped to s·x + d·u (u a fixed unit vector), rendered through the C API
// for s = 1e-4 … 1e6 and |d| = 0, 1e3 … 1e7, and compared with the unit render by relative MSE.
//
// Every render uses the same seed, so the sample streams are identical and an exactly scale-
// invariant renderer would give the same image up to float rounding: rel MSE ~1e-6 and below. The
// noise level (the unit room rendered with another seed) is printed for comparison; rel MSE near
// or above it means the image has changed, not just its noise.
#include <cmath>
#include <map>

#include "stress_gltf.h"
#include "stress_render.h"

namespace {

const glm::dvec3 kAway = glm::normalize(glm::dvec3(0.8, 0.36, 0.48));

struct Size {
  uint32_t w, h, spp;
};
Size sweep_size() {
  return stress::long_mode() ? Size{96, 96, uint32_t(256 * stress::long_factor())} : Size{32, 32, 32};
}

stress::Film render_room(double s, double d, uint32_t seed) {
  stress::Transform tr;
  tr.scale = s;
  tr.offset = d * kAway;
  const Size z = sweep_size();
  return stress::render_json(stress::room(tr).json(), "room s=" + stress::fmt("%g", s) + " d=" + stress::fmt("%g", d),
                             z.w, z.h, z.spp, seed);
}

// The feature the sweep can lose first: the 2 cm (0.01 of the room's size 2) gap under the sphere,
// against one float ulp at the offset's magnitude.
double ulps_per_gap(double s, double d) {
  return 0.02 * s / stress::ulp(float(std::max(d, 2.0 * s)));
}

double luminance_change(const stress::Film& f, const stress::Film& ref) {
  return f.mean_radiance() / ref.mean_radiance() - 1.0;
}

// The range that must hold, from the measured sweep (tests/bench/RESULTS.md has the tables):
//  - near the origin (d = 0), every scale from 0.1 to 1e6: the image is the unit image up to float
//    rounding (≤ 2.5e-4 of the noise level at 256 spp, ≤ 4e-6 at ctest's 32). Below 0.1 it is not:
//    offset_ray_origin moves coordinates under 1/32 by a fixed 1/65536 ≈ 1.5e-5, which is 1.5 % of
//    the room at s = 1e-3 (0.09 of the noise, mean +0.5 %) and 7× the sphere's 2e-6 gap over the
//    floor at s = 1e-4 (1.7 of the noise, mean +3.8 %): those constants assume scenes of unit size;
//  - away from the origin, while one ulp of the offset is at most 1e-5 of the scale (the 2-cm gap
//    spans ≥ 2000 ulps): ≤ 0.016 of the noise measured. Beyond, the error depends on ulp(d)/s only:
//    0.07 of the noise and the mean +0.3 % at 200–330 ulps per gap, 0.7 and +2–3 % at 20–33, and
//    hundreds of noise levels (mean −50 %) once the gap is under an ulp. What goes first is not the
//    geometry but the spawn offset: 256 ulps per coordinate, 0.8 cm at 1 km, where the gap is still
//    330 ulps wide; light then leaks under the sphere and the box.
// Asserted: rel MSE ≤ 0.05 × the noise level in that range (a 5 % share of paths that changed),
// and a clean film (no NaN/Inf, no negative sum, every sample counted) everywhere.
bool must_hold(double s, double d) {
  if (d == 0.0) return s >= 0.1;
  return stress::ulp(float(d)) <= 1e-5 * s;
}

TEST(ScalePrecision, RoomAtEveryScaleAndOffset) {
  STRESS_REQUIRE_API();
  // ctest renders every other decade (the CI budget); the long run the whole grid.
  const std::vector<double> scales = stress::long_mode()
                                         ? std::vector<double>{1e-4, 1e-3, 1e-2, 1e-1, 1, 10, 1e2, 1e3, 1e4, 1e5, 1e6}
                                         : std::vector<double>{1e-4, 1e-2, 1, 1e2, 1e4, 1e6};
  const std::vector<double> offsets = stress::long_mode() ? std::vector<double>{0, 1e3, 1e4, 1e5, 1e6, 1e7}
                                                          : std::vector<double>{0, 1e3, 1e5, 1e7};
  stress::Film ref = render_room(1, 0, 1);
  ASSERT_TRUE(ref.clean()) << ref.error;
  const std::vector<float> ref_mean = ref.mean();
  stress::Film other_seed = render_room(1, 0, 2);
  const double noise = stress::rel_mse(other_seed.mean(), ref_mean);
  const Size z = sweep_size();
  std::printf("## Scale / offset sweep: rel MSE against the unit render (%ux%u, %u spp, same seed); noise level "
              "(the unit render with another seed) %.2e, its mean differs by %+.2f %%\n\n",
              z.w, z.h, z.spp, noise, 100.0 * luminance_change(other_seed, ref));
  std::vector<std::string> head = {"scale \\ offset"}, sep = {"---:"};
  for (double d : offsets) {
    head.push_back(stress::fmt("%g", d));
    sep.push_back("---:");
  }
  std::map<std::pair<double, double>, std::pair<double, double>> err;  // (rel MSE, mean change)
  for (double s : scales)
    for (double d : offsets) {
      // A room under 4 ulps at that distance has collapsed to a few float values: not rendered.
      if (d > 0 && 2.0 * s < 4.0 * stress::ulp(float(d))) continue;
      stress::Film f = render_room(s, d, 1);
      EXPECT_TRUE(f.clean()) << "s " << s << " d " << d << ": " << f.error << ", non-finite " << f.non_finite
                             << ", negative " << f.negative << ", wrong counts " << f.wrong_counts;
      const double e = f.error.empty() ? stress::rel_mse(f.mean(), ref_mean) : INFINITY;
      err[{s, d}] = {e, f.error.empty() ? luminance_change(f, ref) : INFINITY};
      if (must_hold(s, d)) {
        EXPECT_LE(e, 0.05 * noise) << "s " << s << " d " << d;
      }
    }
  auto table = [&](const char* title, auto cell) {
    std::printf("%s\n\n", title);
    stress::print_row(head);
    stress::print_row(sep);
    for (double s : scales) {
      std::vector<std::string> row = {stress::fmt("%g", s)};
      for (double d : offsets) {
        auto it = err.find({s, d});
        row.push_back(it == err.end() ? "—" : cell(s, d, it->second));
      }
      stress::print_row(row);
    }
    std::printf("\n");
  };
  table("rel MSE / noise level (bold: the range ctest asserts, ≤ 0.05)",
        [&](double s, double d, std::pair<double, double> v) {
          std::string c = stress::fmt("%.2g", v.first / noise);
          return must_hold(s, d) ? "**" + c + "**" : c;
        });
  table("change of the image mean, %", [](double, double, std::pair<double, double> v) {
    return stress::fmt("%+.2f", 100.0 * v.second);
  });
  table("ulps of the offset per 2-cm gap (0.01 of the room)", [](double s, double d, std::pair<double, double>) {
    return stress::fmt("%.2g", ulps_per_gap(s, d));
  });
}

}  // namespace
