# The service's tests: the real server on an ephemeral loopback port, in-process (and the
# real binary as a child process for signal handling and the curl client).
add_executable(pdeface_server_tests
  server_test_support.cpp
  server_concurrency_test.cpp
  server_errors_test.cpp
  server_mesh_test.cpp
  server_rig_test.cpp
  server_routes_test.cpp
  server_process.cpp
  server_signal_test.cpp
  server_units_test.cpp
)
target_compile_options(pdeface_server_tests PRIVATE ${PDEFACE_WARNINGS})
target_link_libraries(pdeface_server_tests PRIVATE pdeface_server_lib GTest::gtest_main)
target_compile_definitions(pdeface_server_tests PRIVATE
  PDEFACE_OPENAPI_PATH="${PDEFACE_SOURCE_DIR}/proto/openapi.yaml"
  PDEFACE_SERVER_BINARY="$<TARGET_FILE:pdeface-server>"
  PDEFACE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  PDEFACE_TEST_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models")
add_dependencies(pdeface_server_tests pdeface-server)
gtest_discover_tests(pdeface_server_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# clients/curl/pdeface-curl.sh against the real binary, then the Khronos validator on the
# glb and gltf replies it saved.
add_test(NAME server.curl_client_and_gltf_validator
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE_SERVER=$<TARGET_FILE:pdeface-server>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/curl_client_test.sh ${CMAKE_CURRENT_BINARY_DIR}/curl)
set_tests_properties(server.curl_client_and_gltf_validator PROPERTIES TIMEOUT 300)
