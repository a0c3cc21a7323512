# One static library per stage of the data flow (DESIGN.md); clpt_lib joins them behind the C API.
# Sources are globbed per folder: adding a file to a stage needs no CMake edit.

macro(clpt_module name dir)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  add_library(${name} STATIC ${_srcs} ${ARGN})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/include
                                            ${PROJECT_SOURCE_DIR}/kernels)
  target_compile_definitions(${name} PUBLIC CL_TARGET_OPENCL_VERSION=120 GLM_FORCE_XYZW_ONLY)
  target_link_libraries(${name} PRIVATE clpt_warnings)
endmacro()

# ---- Embedded kernel sources and data ----
# clpt_embed(OUTPUT SYMBOL BASE_DIR GLOB...): a generated .cpp holding the files under BASE_DIR that
# match the globs, looked up by their path relative to BASE_DIR (cmake/embed_files.cmake).
function(clpt_embed output symbol base_dir)
  file(GLOB_RECURSE files CONFIGURE_DEPENDS RELATIVE ${base_dir} ${ARGN})
  list(TRANSFORM files PREPEND ${base_dir}/ OUTPUT_VARIABLE abs)
  # The file list travels as one "|"-separated argument (a ";" would end the shell command).
  string(REPLACE ";" "|" files_arg "${files}")
  add_custom_command(
    OUTPUT ${output}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${output} -DBASE_DIR=${base_dir} -DSYMBOL=${symbol}
            "-DFILES=${files_arg}" -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    DEPENDS ${abs} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    COMMENT "Embedding ${symbol}" VERBATIM)
endfunction()

set(kdir ${PROJECT_SOURCE_DIR}/kernels)
clpt_embed(${CMAKE_CURRENT_BINARY_DIR}/embedded_kernels.cpp kEmbeddedKernels ${kdir} ${kdir}/*.cl ${kdir}/*.h)
set(ddir ${CMAKE_CURRENT_SOURCE_DIR}/data)
clpt_embed(${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp kEmbeddedData ${ddir} ${ddir}/*.gltf)

# Kernel headers generated at build time, never committed: the directional-albedo tables of the
# glTF BRDF's multiple-scattering compensation (host/tools/gen_ms_tables.cpp, ~1 s). They are
# embedded as kGeneratedKernels, which the kernel source lookup also serves when kernels come from
# a directory (CLPT_KERNEL_DIR; host/device/kernel_sources.cpp).
add_executable(clpt_gen_ms_tables tools/gen_ms_tables.cpp)
target_link_libraries(clpt_gen_ms_tables PRIVATE clpt_warnings)
set(gdir ${CMAKE_CURRENT_BINARY_DIR}/generated_kernels)
add_custom_command(
  OUTPUT ${gdir}/generated/ms_tables.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gdir}/generated
  COMMAND clpt_gen_ms_tables ${gdir}/generated/ms_tables.h
  DEPENDS clpt_gen_ms_tables
  COMMENT "Generating the multiple-scattering albedo tables" VERBATIM)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_generated_kernels.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/embedded_generated_kernels.cpp
          -DBASE_DIR=${gdir} -DSYMBOL=kGeneratedKernels "-DFILES=generated/ms_tables.h"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${gdir}/generated/ms_tables.h ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Embedding kGeneratedKernels" VERBATIM)

# ---- Stages ----
clpt_module(clpt_core core ${CMAKE_CURRENT_BINARY_DIR}/embedded_kernels.cpp
            ${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp
            ${CMAKE_CURRENT_BINARY_DIR}/embedded_generated_kernels.cpp)
target_link_libraries(clpt_core PUBLIC glm::glm)
if(CLPT_KERNEL_DIR_DEFAULT)
  target_compile_definitions(clpt_core PRIVATE CLPT_KERNEL_DIR_DEFAULT="${CLPT_KERNEL_DIR_DEFAULT}")
endif()

clpt_module(clpt_bvh bvh)
target_link_libraries(clpt_bvh PUBLIC clpt_core)

clpt_module(clpt_scene scene)
target_link_libraries(clpt_scene PUBLIC clpt_core clpt_bvh PRIVATE clpt_film TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json PkgConfig::STB)

clpt_module(clpt_film film)
target_link_libraries(clpt_film PUBLIC clpt_core PRIVATE tinyexr::tinyexr PkgConfig::STB)

clpt_module(clpt_device device)
target_link_libraries(clpt_device PUBLIC clpt_core OpenCL::OpenCL)

clpt_module(clpt_lib render)
file(GLOB _api_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/api/*.cpp)
target_sources(clpt_lib PRIVATE ${_api_srcs})
target_link_libraries(clpt_lib PUBLIC clpt_scene clpt_bvh clpt_film clpt_device clpt_core)

# ---- Clients ----
add_executable(clpt cli/main.cpp cli/bench.cpp cli/plot.cpp)
target_link_libraries(clpt PRIVATE clpt_lib clpt_warnings nlohmann_json::nlohmann_json PkgConfig::STB)

# ---- The viewer (`clpt view`): GLFW + OpenGL 3.3 core + Dear ImGui, built when all are found ----
# Debian: libglfw3-dev, libgl-dev + libopengl-dev, libimgui-dev (its static library carries the
# GLFW and OpenGL3 backends). It is a client of the C API like the CLI.
if(CLPT_BUILD_VIEWER)
  find_package(glfw3 3.3 QUIET)
  find_package(OpenGL QUIET)
  find_package(Threads REQUIRED)
  pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)
  if(glfw3_FOUND AND OPENGL_FOUND AND TARGET OpenGL::GL AND IMGUI_FOUND)
    file(GLOB _viewer_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/*.cpp)
    add_library(clpt_viewer STATIC ${_viewer_srcs})
    target_link_libraries(clpt_viewer PRIVATE clpt_lib clpt_warnings glfw OpenGL::GL PkgConfig::IMGUI
                                              PkgConfig::STB Threads::Threads)
    target_link_libraries(clpt PRIVATE clpt_viewer)
    target_compile_definitions(clpt PRIVATE CLPT_HAVE_VIEWER)
    message(STATUS "clpt view: building the viewer (GLFW ${glfw3_VERSION}, Dear ImGui ${IMGUI_VERSION})")
  else()
    message(STATUS "clpt view: not built (needs GLFW 3.3, OpenGL and Dear ImGui: libglfw3-dev "
                   "libgl-dev libopengl-dev libimgui-dev)")
  endif()
endif()
