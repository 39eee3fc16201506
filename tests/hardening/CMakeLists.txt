# Hardening suites (issue 8): replay of the fuzz corpora and of every crash the fuzzers found,
# named regression tests for those crashes, and (with the server) fault, connection and
# security tests against the real server on loopback.
set(PDEFACE_HARDENING_SOURCES
  atomic_write_test.cpp
  fuzz_replay_test.cpp
  model_regression_test.cpp
  ${PDEFACE_SOURCE_DIR}/fuzz/model_targets.cpp
)
set(PDEFACE_HARDENING_LIBS pdeface_core ZLIB::ZLIB GTest::gtest_main)
if(TARGET pdeface_fit)
  list(APPEND PDEFACE_HARDENING_SOURCES ${PDEFACE_SOURCE_DIR}/fuzz/obj_targets.cpp)
  list(APPEND PDEFACE_HARDENING_LIBS pdeface_fit)
endif()
if(TARGET pdeface_server_lib)
  list(APPEND PDEFACE_HARDENING_SOURCES ${PDEFACE_SOURCE_DIR}/fuzz/request_targets.cpp)
  list(APPEND PDEFACE_HARDENING_LIBS pdeface_server_lib)
endif()
add_executable(pdeface_hardening_tests ${PDEFACE_HARDENING_SOURCES})
target_compile_options(pdeface_hardening_tests PRIVATE ${PDEFACE_WARNINGS})
target_compile_definitions(pdeface_hardening_tests PRIVATE PDEFACE_FUZZ_DIR="${PDEFACE_SOURCE_DIR}/fuzz"
                           $<$<TARGET_EXISTS:pdeface_fit>:PDEFACE_FUZZ_HAVE_FIT=1>
                           $<$<TARGET_EXISTS:pdeface_server_lib>:PDEFACE_FUZZ_HAVE_SERVER=1>)
target_link_libraries(pdeface_hardening_tests PRIVATE ${PDEFACE_HARDENING_LIBS})
gtest_discover_tests(pdeface_hardening_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS hardening)

# The server's hardening: connections, faults (start-up, reload, signals), security and caps,
# against the real server in-process (tests/server's TestServer) and the real binary.
if(TARGET pdeface_server_lib)
  add_executable(pdeface_hardening_server_tests
    net_util.cpp
    ${PDEFACE_SOURCE_DIR}/tests/server/server_process.cpp
    server_connections_test.cpp
    server_faults_test.cpp
    server_security_test.cpp
    hostile_clients_test.cpp
    memory_bound_test.cpp
    ${PDEFACE_SOURCE_DIR}/tests/server/server_test_support.cpp
  )
  target_include_directories(pdeface_hardening_server_tests PRIVATE ${PDEFACE_SOURCE_DIR}/tests/server)
  target_compile_options(pdeface_hardening_server_tests PRIVATE ${PDEFACE_WARNINGS})
  target_link_libraries(pdeface_hardening_server_tests PRIVATE pdeface_server_lib GTest::gtest_main)
  target_compile_definitions(pdeface_hardening_server_tests PRIVATE
    PDEFACE_OPENAPI_PATH="${PDEFACE_SOURCE_DIR}/proto/openapi.yaml"
    PDEFACE_NGINX_CONF="${PDEFACE_SOURCE_DIR}/docker/nginx.conf"
    PDEFACE_SERVER_BINARY="$<TARGET_FILE:pdeface-server>"
    PDEFACE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  add_dependencies(pdeface_hardening_server_tests pdeface-server)
  gtest_discover_tests(pdeface_hardening_server_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS hardening TIMEOUT 300)
endif()

# scripts/replicas.sh: 3 real servers behind Debian's nginx, one SIGKILLed under load, no
# client request may fail. Skipped (77) where nginx or wrk is not installed.
if(TARGET pdeface-server)
  add_test(NAME hardening.replicas_behind_nginx
    COMMAND bash ${PDEFACE_SOURCE_DIR}/scripts/replicas.sh --seconds 9 --server $<TARGET_FILE:pdeface-server>)
  set_tests_properties(hardening.replicas_behind_nginx PROPERTIES LABELS hardening SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
