# Fuzz targets (libFuzzer): built only with -DCSPH_FUZZ=ON by clang, which `make fuzz` and
# `make test-fuzz` configure in their own build folder (the kernel and plug-ins instrumented
# with -fsanitize=fuzzer-no-link besides ASan and UBSan). tests/fuzz/run.sh runs them.
if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CSPH_FUZZ needs clang (libFuzzer): configure with -DCMAKE_C_COMPILER=clang")
endif()

# Each target links only what it reaches: the kernel (csph_core), or one reader's sources.
function(csph_fuzz_target name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE CSPH_BUILD_PLUGIN_DIR="${CSPH_PLUGIN_BUILD_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(csph_fuzz_targets ${name})
endfunction()

add_custom_target(csph_fuzz_targets)
csph_fuzz_target(fuzz_scene fuzz_scene.c)
target_link_libraries(fuzz_scene PRIVATE csph_core)
add_dependencies(fuzz_scene csph_all_plugins) # it loads them
csph_fuzz_target(fuzz_quantity fuzz_quantity.c)
target_link_libraries(fuzz_quantity PRIVATE csph_core)
csph_fuzz_target(fuzz_design fuzz_design.c ${CMAKE_SOURCE_DIR}/kernel/cli/design.c)
target_include_directories(fuzz_design PRIVATE ${CMAKE_SOURCE_DIR}/kernel/cli)
target_link_libraries(fuzz_design PRIVATE cardiosph::plugin PkgConfig::YAML m)
set(CSPH_PC ${CMAKE_SOURCE_DIR}/plugins/geometry/point_cloud)
csph_fuzz_target(fuzz_surface fuzz_surface.c ${CSPH_PC}/mesh.c ${CSPH_PC}/ply.c)
target_include_directories(fuzz_surface PRIVATE ${CSPH_PC})
target_link_libraries(fuzz_surface PRIVATE cardiosph::plugin m)
csph_fuzz_target(fuzz_image fuzz_image.c ${CSPH_PC}/image.c ${CSPH_PC}/mesh.c ${CSPH_PC}/ply.c)
target_include_directories(fuzz_image PRIVATE ${CSPH_PC} ${NIFTI2_INCLUDE_DIR})
target_compile_definitions(fuzz_image PRIVATE CSPH_NIFTI=1)
find_package(ZLIB REQUIRED)
target_link_libraries(fuzz_image PRIVATE csph_geo_common cardiosph::plugin ${NIFTI2_LIBRARY} ZLIB::ZLIB m)
csph_fuzz_target(fuzz_cloud fuzz_cloud.c ${CSPH_PC}/cloud_file.c ${CSPH_PC}/ply.c ${CSPH_PC}/mesh.c)
target_include_directories(fuzz_cloud PRIVATE ${CSPH_PC})
target_link_libraries(fuzz_cloud PRIVATE cardiosph::plugin m)
# The tracked points' readers are static in their plug-ins: the target compiles their sources.
csph_fuzz_target(fuzz_tracks fuzz_tracks.c tracks_tagged.c tracks_point_tracks.c)
target_link_libraries(fuzz_tracks PRIVATE cardiosph::plugin PkgConfig::HDF5 m)
