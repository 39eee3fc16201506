# The service's tests: the real server on an ephemeral loopback port, in-process (and the
# real binary as a child process for signal handling and the curl client).
# The support both server suites (here and tests/hardening) use, compiled once.
add_library(pdeface_server_test_support STATIC server_test_support.cpp server_process.cpp)
target_include_directories(pdeface_server_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(pdeface_server_test_support PRIVATE ${PDEFACE_WARNINGS})
find_package(yaml-cpp REQUIRED)  # Debian's libyaml-cpp-dev: reads proto/openapi.yaml
target_link_libraries(pdeface_server_test_support PUBLIC pdeface_server_lib GTest::gtest PRIVATE yaml-cpp)
# The replies' JSON Schema check: Debian's python3 with python3-jsonschema and python3-yaml
# (scripts/packages.d/tests.txt), run as schema_check.py beside this file.
find_program(PDEFACE_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT PDEFACE_TEST_PYTHON)
  find_program(PDEFACE_TEST_PYTHON NAMES python3 REQUIRED)
endif()
# PUBLIC: the suites linking it read the same paths.
target_compile_definitions(pdeface_server_test_support PUBLIC
  PDEFACE_OPENAPI_PATH="${PDEFACE_SOURCE_DIR}/proto/openapi.yaml"
  PDEFACE_TEST_PYTHON="${PDEFACE_TEST_PYTHON}"
  PDEFACE_SCHEMA_CHECK="${CMAKE_CURRENT_SOURCE_DIR}/schema_check.py"
  PDEFACE_SERVER_BINARY="$<TARGET_FILE:pdeface-server>")
add_dependencies(pdeface_server_test_support pdeface-server)

pdeface_gtest(pdeface_server_tests
  SOURCES server_concurrency_test.cpp server_errors_test.cpp server_mesh_test.cpp server_rig_test.cpp
          server_routes_test.cpp server_signal_test.cpp server_units_test.cpp
  LIBRARIES pdeface_server_test_support
  DEFINITIONS PDEFACE_WEIGHT_CASES="${PDEFACE_SOURCE_DIR}/tests/weight_cases.txt"
              PDEFACE_TEST_MODELS_DIR="${PDEFACE_SOURCE_DIR}/models"
  PROPERTIES TIMEOUT 300)

# clients/curl/pdeface-curl.sh against the real binary, then the Khronos validator on the
# glb and gltf replies it saved.
add_test(NAME server.curl_client_and_gltf_validator
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE_SERVER=$<TARGET_FILE:pdeface-server>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/curl_client_test.sh ${CMAKE_CURRENT_BINARY_DIR}/curl)
set_tests_properties(server.curl_client_and_gltf_validator PROPERTIES TIMEOUT 300)

# The CLI's synth and the server's GET /v1/face give the same bytes (one render path).
add_test(NAME server.cli_same_bytes
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE_SERVER=$<TARGET_FILE:pdeface-server> PDEFACE=$<TARGET_FILE:pdeface>
          PDEFACE_MAKE_MODEL=$<TARGET_FILE:pdeface_make_test_model>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_same_bytes_test.sh ${CMAKE_CURRENT_BINARY_DIR}/cli_same_bytes)
set_tests_properties(server.cli_same_bytes PROPERTIES TIMEOUT 120)

# The avatar: part=avatar from the server and the CLI, the same bytes, its errors,
# /v1/storage and the Khronos validator, on the bundled ict-hifi and its companion file.
add_test(NAME server.avatar
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE_SERVER=$<TARGET_FILE:pdeface-server> PDEFACE=$<TARGET_FILE:pdeface>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/avatar_test.sh ${CMAKE_CURRENT_BINARY_DIR}/avatar)
set_tests_properties(server.avatar PROPERTIES TIMEOUT 180)

# The bundled makehuman-facs avatar: part=avatar from the server and the CLI, the
# same bytes, its parts and rig targets, the Khronos validator.
add_test(NAME server.makehuman_avatar
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE_SERVER=$<TARGET_FILE:pdeface-server> PDEFACE=$<TARGET_FILE:pdeface>
          bash ${CMAKE_CURRENT_SOURCE_DIR}/makehuman_avatar_test.sh ${CMAKE_CURRENT_BINARY_DIR}/makehuman_avatar)
set_tests_properties(server.makehuman_avatar PROPERTIES TIMEOUT 120)
