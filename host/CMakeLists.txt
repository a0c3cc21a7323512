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
file(GLOB_RECURSE CLPT_KERNEL_FILES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/kernels
     ${PROJECT_SOURCE_DIR}/kernels/*.cl ${PROJECT_SOURCE_DIR}/kernels/*.h)
set(CLPT_KERNEL_ABS "")
foreach(f IN LISTS CLPT_KERNEL_FILES)
  list(APPEND CLPT_KERNEL_ABS ${PROJECT_SOURCE_DIR}/kernels/${f})
endforeach()
# The file list travels as one "|"-separated argument (a ";" would end the shell command).
string(REPLACE ";" "|" CLPT_KERNEL_FILES_ARG "${CLPT_KERNEL_FILES}")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_kernels.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/embedded_kernels.cpp
          -DBASE_DIR=${PROJECT_SOURCE_DIR}/kernels -DSYMBOL=kEmbeddedKernels
          "-DFILES=${CLPT_KERNEL_FILES_ARG}" -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${CLPT_KERNEL_ABS} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Embedding kernel sources" VERBATIM)

file(GLOB CLPT_DATA_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/data
     ${CMAKE_CURRENT_SOURCE_DIR}/data/*.gltf)
set(CLPT_DATA_ABS "")
foreach(f IN LISTS CLPT_DATA_FILES)
  list(APPEND CLPT_DATA_ABS ${CMAKE_CURRENT_SOURCE_DIR}/data/${f})
endforeach()
string(REPLACE ";" "|" CLPT_DATA_FILES_ARG "${CLPT_DATA_FILES}")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp
          -DBASE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/data -DSYMBOL=kEmbeddedData
          "-DFILES=${CLPT_DATA_FILES_ARG}" -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${CLPT_DATA_ABS} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Embedding data files" VERBATIM)

# ---- Stages ----
clpt_module(clpt_core core ${CMAKE_CURRENT_BINARY_DIR}/embedded_kernels.cpp
            ${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp)
target_link_libraries(clpt_core PUBLIC glm::glm)
if(CLPT_KERNEL_DIR_DEFAULT)
  target_compile_definitions(clpt_core PRIVATE CLPT_KERNEL_DIR_DEFAULT="${CLPT_KERNEL_DIR_DEFAULT}")
endif()

clpt_module(clpt_bvh bvh)
target_link_libraries(clpt_bvh PUBLIC clpt_core)

clpt_module(clpt_scene scene)
target_link_libraries(clpt_scene PUBLIC clpt_core clpt_bvh PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json PkgConfig::STB)

clpt_module(clpt_film film)
target_link_libraries(clpt_film PUBLIC clpt_core PRIVATE tinyexr::tinyexr PkgConfig::STB)

clpt_module(clpt_device device)
target_link_libraries(clpt_device PUBLIC clpt_core OpenCL::OpenCL)

clpt_module(clpt_lib render)
file(GLOB _api_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/api/*.cpp)
target_sources(clpt_lib PRIVATE ${_api_srcs})
target_link_libraries(clpt_lib PUBLIC clpt_scene clpt_bvh clpt_film clpt_device clpt_core)

# ---- Clients ----
add_executable(clpt cli/main.cpp)
target_link_libraries(clpt PRIVATE clpt_lib clpt_warnings)
