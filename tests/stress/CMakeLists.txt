# Issue #7's stress suite: watertightness, self-intersection, scale and precision, degenerate input
# and hostile rays, all on generated scenes. ctest runs it at a size that fits the CI budget
# (≤ 60 s on a 2-core PoCL machine); `CLPT_STRESS_LONG=1 test_stress` is the benchmark-sized run
# (≥ 1e8 rays and paths) that prints the tables of tests/bench/RESULTS.md.
file(GLOB CLPT_STRESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(test_stress ${CLPT_STRESS_SOURCES})
target_link_libraries(test_stress PRIVATE clpt_lib clpt_test_util clpt_warnings GTest::gtest_main)
# TIMEOUT: a hang (a traversal that never ends, a render that never returns) fails instead of
# stalling CI.
gtest_discover_tests(test_stress DISCOVERY_MODE PRE_TEST
                     PROPERTIES ENVIRONMENT "CLPT_TEST_DEVICE=${CLPT_TEST_DEVICE}" TIMEOUT 120
                     DISCOVERY_TIMEOUT 60)
