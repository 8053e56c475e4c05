cmake_minimum_required(VERSION 3.20)
project(cardiosph VERSION 0.1.0 DESCRIPTION "Meshless SPH cardiac electromechanics" LANGUAGES C)

option(CSPH_WERROR "Treat compiler warnings as errors" ON)
option(CSPH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CSPH_TESTS "Build the test suite" ON)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
find_package(OpenMP REQUIRED COMPONENTS C)

# Static tables end their rows early (trailing members are zero): that is the idiom here.
set(CSPH_WARNINGS -Wall -Wextra -Wno-missing-field-initializers -Wshadow -Wstrict-prototypes
  -Wmissing-prototypes -Wvla)
if(CSPH_WERROR)
  list(APPEND CSPH_WARNINGS -Werror)
endif()
add_compile_options(${CSPH_WARNINGS})
# __FILE__ in messages reads kernel/src/..., not the path of this checkout.
add_compile_options(-fmacro-prefix-map=${CMAKE_SOURCE_DIR}/=)
if(CSPH_SANITIZE)
  # -O1: AddressSanitizer's advice for a usable speed; every check stays in.
  add_compile_options(-O1 -fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Tests whose release run is long check the same code paths over a shorter span here.
  add_compile_definitions(CSPH_SANITIZED=1)
endif()

# Build tree mirrors the install tree: bin/, lib/, lib/cardiosph/plugins/<folder>/<name>.so
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CSPH_PLUGIN_BUILD_DIR ${CMAKE_BINARY_DIR}/lib/cardiosph/plugins)
set(CSPH_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cardiosph/plugins)

# ---- the one header plug-ins build against ------------------------------------------
add_library(cardiosph_plugin INTERFACE)
add_library(cardiosph::plugin ALIAS cardiosph_plugin)
target_include_directories(cardiosph_plugin INTERFACE
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/kernel/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(cardiosph_plugin INTERFACE c_std_11)
set_target_properties(cardiosph_plugin PROPERTIES EXPORT_NAME plugin)

# ---- the kernel -------------------------------------------------------------------------
set(CSPH_KERNEL_SOURCES
  kernel/src/base/base.c
  kernel/src/units/units.c
  kernel/src/scene/ydom.c
  kernel/src/scene/params.c
  kernel/src/loader/loader.c
  kernel/src/registry/registry.c
  kernel/src/sph/sph.c
  kernel/src/output/output.c
  kernel/src/session/api.c
  kernel/src/session/builtin.c
  kernel/src/session/scene.c
  kernel/src/session/prepare.c
  kernel/src/session/run.c
  kernel/src/session/session.c
  kernel/src/session/describe.c)

add_library(csph_objects OBJECT ${CSPH_KERNEL_SOURCES})
set_target_properties(csph_objects PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)
target_include_directories(csph_objects PUBLIC kernel/include PRIVATE kernel/src)
target_link_libraries(csph_objects PUBLIC PkgConfig::YAML PkgConfig::HDF5 OpenMP::OpenMP_C ${CMAKE_DL_LIBS} m)

# libcardiosph: only the csph_ API of cardiosph.h is exported.
add_library(cardiosph SHARED $<TARGET_OBJECTS:csph_objects>)
add_library(cardiosph::cardiosph ALIAS cardiosph)
set_target_properties(cardiosph PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0 C_VISIBILITY_PRESET hidden)
target_include_directories(cardiosph PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/kernel/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(cardiosph PRIVATE PkgConfig::YAML PkgConfig::HDF5 OpenMP::OpenMP_C ${CMAKE_DL_LIBS} m)

# The same objects as a static library, so that unit tests reach the internals.
add_library(csph_core STATIC $<TARGET_OBJECTS:csph_objects>)
target_include_directories(csph_core PUBLIC kernel/include kernel/src)
target_link_libraries(csph_core PUBLIC PkgConfig::YAML PkgConfig::HDF5 OpenMP::OpenMP_C ${CMAKE_DL_LIBS} m)

add_executable(cardiosph_cli kernel/cli/main.c kernel/cli/sweep.c kernel/cli/design.c
  kernel/cli/fit.c kernel/cli/cliutil.c)
set_target_properties(cardiosph_cli PROPERTIES OUTPUT_NAME cardiosph
  BUILD_RPATH "$ORIGIN/../lib" INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(cardiosph_cli PRIVATE cardiosph PkgConfig::YAML PkgConfig::HDF5 PkgConfig::NLOPT m)

# ---- plug-ins ---------------------------------------------------------------------------
include(cmake/CardiosphPlugin.cmake)
add_subdirectory(plugins)

# ---- install and the CMake package for out-of-tree plug-ins ----------------------------
install(TARGETS cardiosph cardiosph_plugin EXPORT cardiosphTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS cardiosph_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES kernel/include/cardiosph/plugin.h kernel/include/cardiosph/plugin_util.h kernel/include/cardiosph/cardiosph.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cardiosph)
install(EXPORT cardiosphTargets NAMESPACE cardiosph:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cardiosph)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/cardiosphConfig.cmake.in
  ${CMAKE_BINARY_DIR}/cardiosphConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cardiosph)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cardiosphConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cardiosphConfig.cmake ${CMAKE_BINARY_DIR}/cardiosphConfigVersion.cmake
  cmake/CardiosphPlugin.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cardiosph)

if(CSPH_TESTS)
  pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)
  enable_testing()
  add_subdirectory(tests)
endif()

add_custom_target(docs
  COMMAND $<TARGET_FILE:cardiosph_cli> plugins --markdown > ${CMAKE_SOURCE_DIR}/docs/PLUGINS.md
  DEPENDS cardiosph_cli csph_all_plugins
  COMMENT "Regenerating docs/PLUGINS.md")

# Benchmarks: bench/run_sph.sh builds and runs this one (not part of the tests).
add_executable(bench_sph EXCLUDE_FROM_ALL bench/bench_sph.c)
target_link_libraries(bench_sph PRIVATE csph_core)
set_target_properties(bench_sph PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
add_executable(bench_stream EXCLUDE_FROM_ALL bench/stream.c)
target_link_libraries(bench_stream PRIVATE OpenMP::OpenMP_C)
set_target_properties(bench_stream PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)

# The independent finite-difference EP reference (tools/ep_grid; make verify runs it).
add_executable(ep_grid tools/ep_grid/ep_grid.c)
target_link_libraries(ep_grid PRIVATE OpenMP::OpenMP_C m)
set_target_properties(ep_grid PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
