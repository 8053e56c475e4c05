# Unit tests (Check, one suite per kernel module and per plug-in) and the test plug-ins.
set(CSPH_TEST_PLUGIN_DIR ${CMAKE_BINARY_DIR}/tests/plugins)      # well-formed test plug-ins
set(CSPH_TEST_BAD_PLUGIN_DIR ${CMAKE_BINARY_DIR}/tests/bad_plugins) # refused on purpose

function(csph_test_plugin name)
  cmake_parse_arguments(T "BAD" "" "SOURCES;DEFINES" ${ARGN})
  if(T_BAD)
    set(dir ${CSPH_TEST_BAD_PLUGIN_DIR})
  else()
    set(dir ${CSPH_TEST_PLUGIN_DIR})
  endif()
  cardiosph_add_plugin(test/${name} SOURCES ${T_SOURCES} OUTPUT_DIRECTORY ${dir} NO_INSTALL)
  if(T_DEFINES)
    target_compile_definitions(${CARDIOSPH_LAST_PLUGIN_TARGET} PRIVATE ${T_DEFINES})
  endif()
  add_dependencies(csph_test_plugins ${CARDIOSPH_LAST_PLUGIN_TARGET})
endfunction()

add_custom_target(csph_test_plugins)
csph_test_plugin(abi_mismatch BAD SOURCES test_plugins/abi_mismatch.c)
csph_test_plugin(fingerprint_mismatch BAD SOURCES test_plugins/fingerprint_mismatch.c)
csph_test_plugin(counter_a SOURCES test_plugins/counter.c)
csph_test_plugin(counter_b SOURCES test_plugins/counter.c DEFINES COUNTER_B)
csph_test_plugin(counter_sub SOURCES test_plugins/counter.c DEFINES COUNTER_SUB)
csph_test_plugin(cycle_a SOURCES test_plugins/cycle.c)
csph_test_plugin(cycle_b SOURCES test_plugins/cycle.c DEFINES CYCLE_B)
csph_test_plugin(cycle_c SOURCES test_plugins/cycle.c DEFINES CYCLE_C)
csph_test_plugin(fake_ep SOURCES test_plugins/fake_ep.c)
csph_test_plugin(needs_activation SOURCES test_plugins/needs_activation.c)
csph_test_plugin(failer SOURCES test_plugins/failer.c)
csph_test_plugin(static_probe SOURCES test_plugins/static_probe.c)
csph_test_plugin(law_linear SOURCES test_plugins/law.c)
csph_test_plugin(law_future SOURCES test_plugins/law.c DEFINES LAW_FUTURE)
csph_test_plugin(sub_user SOURCES test_plugins/sub_user.c)
csph_test_plugin(misbehave SOURCES test_plugins/misbehave.c)
csph_test_plugin(surface_probe SOURCES test_plugins/surface_probe.c)
csph_test_plugin(kick SOURCES test_plugins/kick.c)
csph_test_plugin(ep_initial SOURCES test_plugins/ep_field.c)
csph_test_plugin(fibre_twist SOURCES test_plugins/ep_field.c DEFINES FIBRE_TWIST)
csph_test_plugin(fibre_tube SOURCES test_plugins/ep_field.c DEFINES FIBRE_TUBE)
csph_test_plugin(fibre_driver SOURCES test_plugins/fibre_driver.c)
csph_test_plugin(cavity_driver SOURCES test_plugins/cavity_driver.c)
csph_test_plugin(affine_motion SOURCES test_plugins/affine_motion.c)

add_library(csph_testutil STATIC support/testutil.c)
target_include_directories(csph_testutil PUBLIC support)
target_link_libraries(csph_testutil PUBLIC csph_core PkgConfig::CHECK)
target_compile_definitions(csph_testutil PUBLIC
  CSPH_TEST_BAD_PLUGIN_DIR="${CSPH_TEST_BAD_PLUGIN_DIR}"
  CSPH_TEST_PLUGIN_DIR="${CSPH_TEST_PLUGIN_DIR}"
  CSPH_BUILD_PLUGIN_DIR="${CSPH_PLUGIN_BUILD_DIR}"
  CSPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  CSPH_CLI="$<TARGET_FILE:cardiosph_cli>"
  CSPH_LIB_FILE="$<TARGET_FILE:cardiosph>")

# Tests run in parallel (ctest -j) on few cores: OpenMP threads that spin at barriers while
# another test holds the core make a run many times slower, so they sleep instead.
set(CSPH_TEST_ENV
  "CARDIOSPH_PLUGIN_PATH=${CSPH_TEST_PLUGIN_DIR}:${CSPH_PLUGIN_BUILD_DIR}"
  "CK_DEFAULT_TIMEOUT=120"
  "OMP_WAIT_POLICY=passive")

function(csph_unit_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE csph_testutil)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(${name} csph_test_plugins csph_all_plugins cardiosph_cli)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS unit ENVIRONMENT "${CSPH_TEST_ENV}" TIMEOUT 900)
endfunction()

csph_unit_test(test_base kernel/test_base.c)
csph_unit_test(test_units kernel/test_units.c)
csph_unit_test(test_input kernel/test_input.c)
csph_unit_test(test_loader kernel/test_loader.c)
csph_unit_test(test_registry kernel/test_registry.c)
csph_unit_test(test_scheduler kernel/test_scheduler.c)
csph_unit_test(test_output kernel/test_output.c)
csph_unit_test(test_sph kernel/test_sph.c)
csph_unit_test(test_session kernel/test_session.c)
csph_unit_test(test_kernels plugins/test_kernels.c)
csph_unit_test(test_geometry plugins/test_geometry.c)
find_package(ZLIB REQUIRED)
target_link_libraries(test_geometry PRIVATE ZLIB::ZLIB) # gzip images
csph_unit_test(test_fibres plugins/test_fibres.c)
csph_unit_test(test_laws plugins/test_laws.c)
csph_unit_test(test_tlsph plugins/test_tlsph.c)
csph_unit_test(test_bc plugins/test_bc.c)
csph_unit_test(test_ep plugins/test_ep.c)
csph_unit_test(test_circulation plugins/test_circulation.c)
csph_unit_test(test_sarcomere plugins/test_sarcomere.c)
csph_unit_test(test_sphere0d plugins/test_sphere0d.c)
csph_unit_test(test_point_tracks plugins/test_point_tracks.c)
csph_unit_test(test_cli cli/test_cli.c)
csph_unit_test(test_design cli/test_design.c ${CMAKE_SOURCE_DIR}/kernel/cli/design.c)
target_link_libraries(test_design PRIVATE PkgConfig::YAML m)

# cardiosph sweep: its table, failures, resuming, and a sweep killed mid-run.
add_test(NAME test_sweep COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_sweep.py
  $<TARGET_FILE:cardiosph_cli>)
set_tests_properties(test_sweep PROPERTIES LABELS unit ENVIRONMENT "${CSPH_TEST_ENV}" TIMEOUT 300)

# cardiosph fit: recovering known parameters, a killed fit resumed, refused input (release
# only: each evaluation is a 3D run).
add_test(NAME test_fit COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_fit.py
  $<TARGET_FILE:cardiosph_cli> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_fit PROPERTIES LABELS integration ENVIRONMENT "${CSPH_TEST_ENV}" TIMEOUT 300)

# tools/sensitivity.py (the ANOVA of a sweep's table) against ANOVAs worked by hand.
add_test(NAME test_sensitivity COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_sensitivity.py)
set_tests_properties(test_sensitivity PROPERTIES LABELS unit)

# The verification study's memory of its runs (verify.py --runs, the elastodynamics store),
# with a stand-in for the cardiosph command.
add_test(NAME test_verify_runs COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_verify_runs.py)
set_tests_properties(test_verify_runs PROPERTIES LABELS unit)

# tools/wave_limit.py (which particle sets a run's step) against the run.h5 it reads.
add_test(NAME test_wave_limit COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_wave_limit.py
  $<TARGET_FILE:cardiosph_cli> ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/tests/wave_limit)
set_tests_properties(test_wave_limit PROPERTIES LABELS integration ENVIRONMENT "${CSPH_TEST_ENV}" TIMEOUT 300)

add_test(NAME plugin_symbols COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/plugin_symbols.sh ${CSPH_PLUGIN_BUILD_DIR})
set_tests_properties(plugin_symbols PROPERTIES LABELS unit)

add_test(NAME scenes_check COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/scenes_check.sh
  $<TARGET_FILE:cardiosph_cli> ${CMAKE_SOURCE_DIR})
set_tests_properties(scenes_check PROPERTIES LABELS unit)

# circulation/closed_loop against an independent integration of the same equations (SciPy;
# `make test` installs python3-scipy, a bare ctest without it skips).
add_test(NAME closed_loop_reference
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/circulation/closed_loop_reference.py
          $<TARGET_FILE:cardiosph_cli> ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/tests/closed_loop_reference)
set_tests_properties(closed_loop_reference PROPERTIES LABELS integration TIMEOUT 300
  SKIP_RETURN_CODE 77 ENVIRONMENT "CARDIOSPH_PLUGIN_PATH=;OMP_WAIT_POLICY=passive")

# The independent finite-element references of tools/fem on small problems (FEniCS, gmsh and
# meshio: `make test` installs them).
add_test(NAME test_fem COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_fem.py)
set_tests_properties(test_fem PROPERTIES LABELS integration TIMEOUT 900)

# Needs an install and a second CMake project: release build only.
# The ABI cannot be misused quietly: a parameter row on a member of the wrong type stops the
# build of an out-of-tree plug-in with its message; CSPH_API_HAS tells an older kernel's api.
add_test(NAME abi_misuse
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree/misuse/check.sh ${CMAKE_C_COMPILER}
          ${CMAKE_SOURCE_DIR}/kernel/include ${CMAKE_BINARY_DIR}/tests/abi_misuse)
set_tests_properties(abi_misuse PROPERTIES LABELS unit TIMEOUT 120)

add_test(NAME out_of_tree_plugin
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree/run.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
          ${CMAKE_BINARY_DIR}/tests/out_of_tree)
set_tests_properties(out_of_tree_plugin PROPERTIES LABELS integration TIMEOUT 300
  ENVIRONMENT "OMP_WAIT_POLICY=passive")

# The verification script (make verify) on tiny resolutions: that it runs and writes its
# report. `make test` installs python3-numpy and python3-matplotlib; a bare ctest without them
# skips it.
add_test(NAME verify_quick
  COMMAND /bin/sh -c "/usr/bin/python3 -c 'import numpy, matplotlib' 2>/dev/null || exit 77; \
/usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/verify/verify.py --quick --build ${CMAKE_BINARY_DIR} \
--docs ${CMAKE_BINARY_DIR}/verify-quick >/dev/null && \
grep -q 'Problem 3' ${CMAKE_BINARY_DIR}/verify-quick/VERIFICATION.md && \
grep -q 'cardiac elastodynamics benchmark' ${CMAKE_BINARY_DIR}/verify-quick/VERIFICATION.md && \
test -s ${CMAKE_BINARY_DIR}/verify-quick/verification/p1_error_vs_time.png")
set_tests_properties(verify_quick PROPERTIES LABELS integration TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "CARDIOSPH_PLUGIN_PATH=;OMP_WAIT_POLICY=passive")

# The fuzz targets (libFuzzer, clang only): `make fuzz` and `make test-fuzz` build them.
option(CSPH_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang)" OFF)
if(CSPH_FUZZ)
  add_subdirectory(fuzz)
endif()
