include(GoogleTest)

# pdeface_gtest(NAME SOURCES ... LIBRARIES ... [DEFINITIONS ...] [PROPERTIES ...]): a gtest
# executable with the project's warnings, linked to LIBRARIES and gtest_main, its tests
# registered one by one (gtest_discover_tests) with the test PROPERTIES (LABELS, TIMEOUT).
# PDEFACE_TEST_TMP names a scratch directory in the calling folder's build directory.
function(pdeface_gtest name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;LIBRARIES;DEFINITIONS;PROPERTIES")
  add_executable(${name} ${arg_SOURCES})
  target_compile_options(${name} PRIVATE ${PDEFACE_WARNINGS})
  target_link_libraries(${name} PRIVATE ${arg_LIBRARIES} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE PDEFACE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp" ${arg_DEFINITIONS})
  if(arg_PROPERTIES)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${arg_PROPERTIES})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

pdeface_gtest(pdeface_core_tests
  SOURCES core_avatar_test.cpp core_makehuman_avatar_test.cpp core_fourier_curve_test.cpp core_grid_test.cpp core_model_io_test.cpp
          core_pde_patch_test.cpp core_spline_test.cpp core_tessellate_test.cpp core_writers_test.cpp
  LIBRARIES pdeface_core
  DEFINITIONS PDEFACE_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models")

# The CLI, run as users' scripts run it.
add_test(NAME cli.synth_and_inspect
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE=$<TARGET_FILE:pdeface> PDEFACE_MAKE_MODEL=$<TARGET_FILE:pdeface_make_test_model>
          WEIGHT_CASES=${CMAKE_CURRENT_SOURCE_DIR}/weight_cases.txt
          bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${CMAKE_CURRENT_BINARY_DIR}/cli)

add_executable(pdeface_make_test_model make_test_model.cpp)
target_link_libraries(pdeface_make_test_model PRIVATE pdeface_core)

add_subdirectory(rig)
add_subdirectory(fit)
add_subdirectory(server)
add_subdirectory(contract)
add_subdirectory(web)

add_subdirectory(hardening)

add_test(NAME gltf.validator
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE=$<TARGET_FILE:pdeface> PDEFACE_MAKE_MODEL=$<TARGET_FILE:pdeface_make_test_model>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/gltf_validator_test.sh ${CMAKE_CURRENT_BINARY_DIR}/validator)

add_subdirectory(loadtest)

# docker/image_checks.py's readings of docker/k8s/ and docker/compose.yaml (the whole image
# check, podman build and run, is scripts/image_rehearsal.sh, run by scripts/test.sh).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME docker.image_checks_units COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docker/image_checks_test.py)
  # core/'s folders include only their own and those below (scripts/check_layers.py).
  add_test(NAME layers.core COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layers_test.sh)
  # No function over 150 lines in the library, the fitter, the server or the CLI.
  add_test(NAME style.function_length
    COMMAND ${Python3_EXECUTABLE} ${PDEFACE_SOURCE_DIR}/scripts/check_function_length.py --max 150
            ${PDEFACE_SOURCE_DIR}/core ${PDEFACE_SOURCE_DIR}/fit ${PDEFACE_SOURCE_DIR}/server ${PDEFACE_SOURCE_DIR}/cli)
endif()
