# CLI smoke tests: the `clpt` binary as a user runs it. Each test runs tests/cli/check.cmake, which
# runs a command and checks its exit code, a regex on its output and the files it must write.
set(CLI_OUT ${CMAKE_BINARY_DIR}/test-output/cli)
file(MAKE_DIRECTORY ${CLI_OUT})
set(CHECK ${CMAKE_CURRENT_SOURCE_DIR}/check.cmake)
set(CLPT_BIN $<TARGET_FILE:clpt>)
set(DEV --device ${CLPT_TEST_DEVICE})

function(clpt_cli_test name)
  cmake_parse_arguments(T "" "EXIT;REGEX;WRITES;TRUNCATE" "ARGS" ${ARGN})
  add_test(NAME cli.${name}
           COMMAND ${CMAKE_COMMAND} "-DCMD=${CLPT_BIN};${T_ARGS}" -DEXIT=${T_EXIT} "-DREGEX=${T_REGEX}"
                   -DWRITES=${T_WRITES} -DTRUNCATE=${T_TRUNCATE} -P ${CHECK})
  set_tests_properties(cli.${name} PROPERTIES ENVIRONMENT "${CLPT_TEST_ENV}")
endfunction()

clpt_cli_test(help EXIT 0 REGEX "usage: clpt" ARGS --help)
clpt_cli_test(render_help EXIT 0 REGEX "--max-depth" ARGS render --help)
clpt_cli_test(info EXIT 0 REGEX "device 0" ARGS info)
clpt_cli_test(default_scene EXIT 0 WRITES ${CLI_OUT}/default.png
              ARGS render -o ${CLI_OUT}/default.png --spp 4 --width 64 --height 64 ${DEV})
clpt_cli_test(glb_to_exr EXIT 0 WRITES ${CLI_OUT}/glb.exr
              ARGS render ${PROJECT_SOURCE_DIR}/tests/data/cornell_box.glb -o ${CLI_OUT}/glb.exr
                   --spp 2 --width 32 --height 24 --quiet ${DEV})
clpt_cli_test(gltf_to_pfm EXIT 0 WRITES ${CLI_OUT}/gltf.pfm
              ARGS render ${PROJECT_SOURCE_DIR}/host/data/cornell_box.gltf -o ${CLI_OUT}/gltf.pfm
                   --spp 2 --width 32 --height 32 --max-depth 4 --seed 7 --exposure 1 --quiet ${DEV})
clpt_cli_test(missing_file EXIT 1 REGEX "no/such/scene.gltf"
              ARGS render ${CLI_OUT}/no/such/scene.gltf -o ${CLI_OUT}/x.png ${DEV})
clpt_cli_test(truncated_glb EXIT 1 REGEX "truncated.glb"
              TRUNCATE ${PROJECT_SOURCE_DIR}/tests/data/cornell_box.glb
              ARGS render ${CLI_OUT}/truncated.glb -o ${CLI_OUT}/x.png ${DEV})
clpt_cli_test(bad_flag EXIT 1 REGEX "unknown option '--frobnicate'" ARGS render --frobnicate)
clpt_cli_test(bad_spp EXIT 1 REGEX "--spp needs" ARGS render --spp many)
clpt_cli_test(bad_extension EXIT 1 REGEX "must end in" ARGS render -o ${CLI_OUT}/image.bmp)
clpt_cli_test(no_device EXIT 1 REGEX "no OpenCL device matches .no-such-device"
              ARGS render --device no-such-device -o ${CLI_OUT}/x.png)
clpt_cli_test(unknown_command EXIT 1 REGEX "unknown command" ARGS frobnicate)

# Film outputs and stopping controls (issue 5): tonemaps, transparent PNG/EXR, AOVs, --time,
# --target-error.
clpt_cli_test(render_help_tonemaps EXIT 0 REGEX "agx .Troy" ARGS render --help)
clpt_cli_test(tonemap_agx_premultiplied EXIT 0 WRITES ${CLI_OUT}/agx.png
              ARGS render -o ${CLI_OUT}/agx.png --spp 2 --width 16 --height 16 --tonemap agx
                   --exposure 1 --transparent --alpha premultiplied --quiet ${DEV})
clpt_cli_test(aov_exr EXIT 0 WRITES ${CLI_OUT}/aov.exr
              ARGS render -o ${CLI_OUT}/aov.exr --spp 2 --width 16 --height 16 --transparent
                   --aov albedo,normal,depth --quiet ${DEV})
clpt_cli_test(aov_png EXIT 0 WRITES ${CLI_OUT}/aov.normal.png
              ARGS render -o ${CLI_OUT}/aov.png --spp 2 --width 16 --height 16 --aov normal --quiet ${DEV})
clpt_cli_test(bad_aov EXIT 1 REGEX "unknown AOV 'colour'" ARGS render --aov albedo,colour)
clpt_cli_test(bad_alpha EXIT 1 REGEX "--alpha needs" ARGS render --alpha sideways)
clpt_cli_test(time_limit EXIT 0 WRITES ${CLI_OUT}/time.png REGEX "rendered [0-9]+ spp"
              ARGS render -o ${CLI_OUT}/time.png --time 1 --width 16 --height 16 ${DEV})
clpt_cli_test(target_error EXIT 0 WRITES ${CLI_OUT}/target.png
              REGEX "estimated relMSE [0-9.e+-]+ at [0-9]+ spp .target 5.000e-02, reached"
              ARGS render -o ${CLI_OUT}/target.png --target-error 0.05 --width 16 --height 16 --quiet ${DEV})
clpt_cli_test(bad_time EXIT 1 REGEX "--time needs a positive number" ARGS render --time -3)

# Ctrl-C keeps the work done: SIGINT mid-render writes the image so far and exits 130.
add_test(NAME cli.sigint_keeps_work
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sigint.sh ${CLPT_BIN} ${CLI_OUT}/sigint.png
                 ${CLPT_TEST_DEVICE})
set_tests_properties(cli.sigint_keeps_work PROPERTIES ENVIRONMENT "${CLPT_TEST_ENV}")

# Several devices and partial renders (issue 9): the suite's device twice (two contexts), all
# devices, split-and-merge byte for byte, merge errors.
clpt_cli_test(multi_device EXIT 0 WRITES ${CLI_OUT}/multi.png REGEX "device [0-9]+ #2 .*spp .*launches"
              ARGS render -o ${CLI_OUT}/multi.png --spp 8 --width 16 --height 16
                   --device ${CLPT_TEST_DEVICE},${CLPT_TEST_DEVICE})
clpt_cli_test(device_all EXIT 0 WRITES ${CLI_OUT}/all.png REGEX "rendered 4 spp"
              ARGS render -o ${CLI_OUT}/all.png --spp 4 --width 16 --height 16 --device all)
clpt_cli_test(merge_help EXIT 0 REGEX "disjoint sample ranges" ARGS merge --help)
clpt_cli_test(merge_not_partial EXIT 1 REGEX "cornell_box.glb: not an OpenEXR file"
              ARGS merge ${PROJECT_SOURCE_DIR}/tests/data/cornell_box.glb -o ${CLI_OUT}/x.png)
clpt_cli_test(bad_sample_range EXIT 1 REGEX "--samples-to 4 must be above --samples-from 8"
              ARGS render --samples-from 8 --samples-to 4 --partial ${CLI_OUT}/x.part.exr)
add_test(NAME cli.partial_merge
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/partial_merge.sh ${CLPT_BIN} ${CLI_OUT}
                 ${CLPT_TEST_DEVICE})
set_tests_properties(cli.partial_merge PROPERTIES ENVIRONMENT "${CLPT_TEST_ENV}")

# `clpt bench` (issue 6, item 5): the 64² Cornell box against its committed reference at three
# small time budgets, a peer whose Python is missing (skipped with a message); checks the CSV, the
# falling error, the PNG plot and the summary (tests/cli/bench_smoke.cpp).
clpt_cli_test(bench_help EXIT 0 REGEX "--peers" ARGS bench --help)
clpt_cli_test(bench_no_out EXIT 1 REGEX "--out DIR is needed" ARGS bench)
add_executable(clpt_bench_smoke bench_smoke.cpp)
target_link_libraries(clpt_bench_smoke PRIVATE clpt_warnings PkgConfig::STB)
add_test(NAME cli.bench_smoke
         COMMAND clpt_bench_smoke ${CLPT_BIN} ${PROJECT_SOURCE_DIR}/tests/data ${CLI_OUT}/bench
                 ${CLPT_TEST_DEVICE})
set_tests_properties(cli.bench_smoke PROPERTIES ENVIRONMENT "${CLPT_TEST_ENV}" TIMEOUT 60)
