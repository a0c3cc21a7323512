# Viewer tests: `clpt view` in its scripted mode under Xvfb, on CLPT_TEST_DEVICE (PoCL by default).
# viewer_test.sh skips them (SKIP_RETURN_CODE 77) where xvfb-run is missing or no OpenGL 3.3
# window can be opened. They share one lock: parallel xvfb-run -a may race for a display number.
# A benchmark, not a test: the render worker's input-to-image path without a window (it needs no
# GLFW, so it builds where the viewer does not, e.g. on the GPU machine).
add_executable(clpt_view_latency view_latency.cpp)
target_link_libraries(clpt_view_latency PRIVATE clpt_lib clpt_warnings)

# Without the viewer, `clpt view` must say so and exit 1.
if(NOT TARGET clpt_viewer)
  add_test(NAME viewer.not_built COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:clpt>;view" -DEXIT=1
                                         "-DREGEX=built without the viewer" -P ${PROJECT_SOURCE_DIR}/tests/cli/check.cmake)
  return()
endif()

add_executable(clpt_png_diff png_diff.cpp)
target_link_libraries(clpt_png_diff PRIVATE PkgConfig::STB clpt_warnings)

set(VIEW_OUT ${CMAKE_BINARY_DIR}/test-output/viewer)
foreach(name matches_render camera_move resize robustness hdri hdri_robustness sun_add)
  add_test(NAME viewer.${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.sh ${name} $<TARGET_FILE:clpt>
                   $<TARGET_FILE:clpt_png_diff> ${VIEW_OUT} ${CLPT_TEST_DEVICE} ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(viewer.${name} PROPERTIES ENVIRONMENT "${CLPT_TEST_ENV}" SKIP_RETURN_CODE 77
                       RESOURCE_LOCK xvfb TIMEOUT 120)
endforeach()

# A scene that cannot be loaded is an error before any window opens (no X server needed).
add_test(NAME viewer.missing_scene
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:clpt>;view;${VIEW_OUT}/no/such/scene.gltf" -DEXIT=1
                 "-DREGEX=no/such/scene.gltf" -P ${PROJECT_SOURCE_DIR}/tests/cli/check.cmake)
add_test(NAME viewer.bad_script
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:clpt>;view;--script;${CMAKE_CURRENT_SOURCE_DIR}/bad.script"
                 -DEXIT=1 "-DREGEX=expected a frame number" -P ${PROJECT_SOURCE_DIR}/tests/cli/check.cmake)
add_test(NAME viewer.help COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:clpt>;view;--help" -DEXIT=0
                                   "-DREGEX=--spp-limit" -P ${PROJECT_SOURCE_DIR}/tests/cli/check.cmake)
# So is a missing --hdri file (a map that cannot be parsed is reported once the renderer loads it).
add_test(NAME viewer.missing_hdri
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:clpt>;view;--hdri;${VIEW_OUT}/no/such/map.hdr" -DEXIT=1
                 "-DREGEX=--hdri: cannot open .*no/such/map.hdr" -P ${PROJECT_SOURCE_DIR}/tests/cli/check.cmake)
set_tests_properties(viewer.missing_scene viewer.bad_script viewer.help viewer.missing_hdri
                     PROPERTIES ENVIRONMENT "${CLPT_TEST_ENV}")
