// host/api — the environment map (HDRI) and sun-size entry points of the C API (clpt.h).
#include <cmath>
#include <memory>
#include <string>

#include "api/internal.h"
#include "scene/environment.h"

namespace {
using clpt_api::guarded;
constexpr double kPi = 3.14159265358979323846;
thread_local std::string g_warnings;  // storage for clpt_renderer_environment_warnings
}  // namespace

extern "C" {

void clpt_environment_default(clpt_environment* env) {
  if (env) *env = clpt_environment{1.0f, 0.0f, 0};
}

clpt_status clpt_renderer_set_environment_map(clpt_renderer r, const char* path) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    if (!path || !*path) {
      r->renderer->set_environment(nullptr);
      return;
    }
    const clpt::Environment env = clpt::load_environment(path);
    r->renderer->set_environment(&env);
  });
}

clpt_status clpt_renderer_set_environment(clpt_renderer r, const clpt_environment* env) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(env, "environment settings are NULL");
    CLPT_REQUIRE(std::isfinite(env->strength) && env->strength >= 0.0f,
                 "environment strength must be finite and >= 0");
    CLPT_REQUIRE(std::isfinite(env->rotation_deg) && std::fabs(env->rotation_deg) <= 1e6f,
                 "environment rotation must be a finite number of degrees");
    CLPT_REQUIRE(env->uniform_sampling == 0 || env->uniform_sampling == 1,
                 "environment uniform_sampling must be 0 or 1");
    r->renderer->set_environment_params(
        env->strength, double(env->rotation_deg) * kPi / 180.0,
        env->uniform_sampling ? CLPT_ENV_SAMPLING_UNIFORM : CLPT_ENV_SAMPLING_IMPORTANCE);
  });
}

clpt_status clpt_renderer_get_environment(clpt_renderer r, clpt_environment* env, int* has_map) {
  if (!r || !env) return CLPT_ERROR_INVALID_ARGUMENT;
  env->strength = r->renderer->environment_strength();
  env->rotation_deg = float(r->renderer->environment_rotation() * 180.0 / kPi);
  env->uniform_sampling = r->renderer->environment_sampling() == CLPT_ENV_SAMPLING_UNIFORM ? 1 : 0;
  if (has_map) *has_map = r->renderer->has_environment() ? 1 : 0;
  return CLPT_OK;
}

const char* clpt_renderer_environment_warnings(clpt_renderer r) {
  g_warnings.clear();
  if (!r) return "";
  for (const std::string& w : r->renderer->environment_warnings())
    g_warnings += (g_warnings.empty() ? "" : "\n") + w;
  return g_warnings.c_str();
}

clpt_status clpt_renderer_set_sun_angle(clpt_renderer r, float diameter_deg) {
  if (!r) return CLPT_ERROR_INVALID_ARGUMENT;
  return guarded(&r->last_error, [&] {
    CLPT_REQUIRE(std::isfinite(diameter_deg) && diameter_deg >= 0.0f && diameter_deg < 90.0f,
                 "sun angle must be a diameter in [0, 90) degrees");
    if (!r->has_sun)
      clpt::fail(CLPT_ERROR_UNSUPPORTED, "the scene has no sun (no directional light), so its kernel has no sun code");
    r->renderer->set_sun_angular_radius(0.5 * double(diameter_deg) * kPi / 180.0);
  });
}

clpt_status clpt_renderer_get_sun_angle(clpt_renderer r, float* diameter_deg) {
  if (!r || !diameter_deg) return CLPT_ERROR_INVALID_ARGUMENT;
  *diameter_deg = float(2.0 * r->renderer->sun_angular_radius() * 180.0 / kPi);
  return CLPT_OK;
}

}  // extern "C"
