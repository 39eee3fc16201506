add_executable(pdeface_fit_tests
  fit_obj_reader_test.cpp
  fit_curves_test.cpp
  fit_inputs_test.cpp
  fit_fixture_test.cpp
  fit_face_metrics_test.cpp
  fit_render_test.cpp
  fit_closed_mesh_test.cpp
  fit_opening_gaps_test.cpp
  fit_layout_test.cpp
  fit_surface_test.cpp
)
target_compile_options(pdeface_fit_tests PRIVATE ${PDEFACE_WARNINGS})
target_compile_definitions(pdeface_fit_tests PRIVATE PDEFACE_TEST_DATA_DIR="${PDEFACE_SOURCE_DIR}/tests/data"
                           PDEFACE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
                           PDEFACE_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models")
target_link_libraries(pdeface_fit_tests PRIVATE pdeface_fit GTest::gtest_main)
gtest_discover_tests(pdeface_fit_tests DISCOVERY_TIMEOUT 60)

# fit and report on the committed fixture through the CLI.
add_test(NAME cli.fit_and_report_fixture
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE=$<TARGET_FILE:pdeface>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/fit_cli_test.sh ${PDEFACE_SOURCE_DIR}/tests/data/ict-face ${CMAKE_CURRENT_BINARY_DIR}/cli)

# Fuzzer for the OBJ reader (clang only): cmake -DPDEFACE_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++
if(PDEFACE_FUZZ)
  add_executable(pdeface_fit_obj_fuzz fit_obj_fuzz.cpp)
  target_compile_options(pdeface_fit_obj_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(pdeface_fit_obj_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(pdeface_fit_obj_fuzz PRIVATE pdeface_fit)
endif()

# A fit of the MakeHuman + FACSHuman data beside the repo (../shared/data), small resolution:
# skipped (77) where the data is absent.
add_test(NAME fit.makehuman
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE=$<TARGET_FILE:pdeface>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/makehuman_fit_test.sh ${PDEFACE_SOURCE_DIR}
          ${PDEFACE_SOURCE_DIR}/../shared/data/makehuman-facshuman ${CMAKE_CURRENT_BINARY_DIR}/makehuman)
set_tests_properties(fit.makehuman PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Three generated people (pdeface people, MakeHuman's face modifiers) fitted by the bundled
# MakeHuman config at a small resolution: skipped (77) where the data is absent.
add_test(NAME fit.people
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE=$<TARGET_FILE:pdeface>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/people_fit_test.sh ${PDEFACE_SOURCE_DIR}
          ${PDEFACE_SOURCE_DIR}/../shared/data/makehuman-facshuman ${PDEFACE_SOURCE_DIR}/../shared/data/makehuman-modifiers
          ${CMAKE_CURRENT_BINARY_DIR}/people)
set_tests_properties(fit.people PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
