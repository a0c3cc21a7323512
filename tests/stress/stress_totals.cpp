// Prints how much the process traced when it ends: the long run's total for tests/bench/RESULTS.md.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>

#include "stress_util.h"

namespace {

class TotalsPrinter : public ::testing::Environment {
 public:
  void TearDown() override {
    const stress::Totals& t = stress::totals();
    std::printf("\nstress totals (%s): %" PRIu64 " device rays, %" PRIu64 " host reference rays, %" PRIu64
                " rendered paths; %.3g in all\n",
                stress::long_mode() ? "long run" : "ctest size", t.device_rays, t.host_rays, t.paths,
                double(t.device_rays + t.host_rays + t.paths));
  }
};

::testing::Environment* const kTotals = ::testing::AddGlobalTestEnvironment(new TotalsPrinter);

}  // namespace
