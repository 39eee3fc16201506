# Rigs, animations, ARKit names (core/rig/rig.h, core/rig/animation.h, core/model/arkit.h).
add_executable(pdeface_rig_tests
  animation_test.cpp
  avatar_profile_test.cpp
  avatar_rig_test.cpp
  arkit_test.cpp
  rig_test.cpp
)
target_compile_options(pdeface_rig_tests PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface_rig_tests PRIVATE pdeface_core meshoptimizer::meshoptimizer GTest::gtest_main)
target_compile_definitions(pdeface_rig_tests PRIVATE PDEFACE_TEST_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models")
gtest_discover_tests(pdeface_rig_tests DISCOVERY_TIMEOUT 60)

# Every rig and animation variant the CLI writes passes the Khronos glTF-Validator.
add_test(NAME gltf.validator.rig
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE=$<TARGET_FILE:pdeface> PDEFACE_MAKE_MODEL=$<TARGET_FILE:pdeface_make_test_model>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/rig_validator_test.sh ${CMAKE_CURRENT_BINARY_DIR}/validator)

# The same through the real server binary.
add_test(NAME gltf.validator.server_rig
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE_SERVER=$<TARGET_FILE:pdeface-server>
          PDEFACE_MAKE_MODEL=$<TARGET_FILE:pdeface_make_test_model>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/server_rig_validator_test.sh ${CMAKE_CURRENT_BINARY_DIR}/server)
set_tests_properties(gltf.validator.server_rig PROPERTIES TIMEOUT 300)
