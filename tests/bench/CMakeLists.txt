# Benchmarks: not tests. `clpt_bench` prints tables of samples/s, BVH build rate, kernel build
# times and device memory per triangle; results go to tests/bench/RESULTS.md by hand, with the
# machine and the command.
add_executable(clpt_bench clpt_bench.cpp)
target_link_libraries(clpt_bench PRIVATE clpt_lib clpt_warnings)
target_compile_definitions(clpt_bench PRIVATE CLPT_SHARED_DIR_DEFAULT="${CLPT_SHARED_DIR}")

add_executable(clpt_trace_bench trace_bench.cpp)
target_link_libraries(clpt_trace_bench PRIVATE clpt_lib clpt_warnings)

add_executable(clpt_emitter_bench emitter_bench.cpp)
target_link_libraries(clpt_emitter_bench PRIVATE clpt_lib clpt_warnings)
