# Hardening suites: replay of the fuzz corpora and of every crash the fuzzers found,
# named regression tests for those crashes, and (with the server) fault, connection and
# security tests against the real server on loopback.
set(PDEFACE_HARDENING_SOURCES
  atomic_write_test.cpp
  fuzz_replay_test.cpp
  model_regression_test.cpp
  ${PDEFACE_SOURCE_DIR}/fuzz/model_targets.cpp
  ${PDEFACE_SOURCE_DIR}/fuzz/avatar_targets.cpp
  ${PDEFACE_SOURCE_DIR}/fuzz/obj_targets.cpp
  ${PDEFACE_SOURCE_DIR}/fuzz/request_targets.cpp
  ${PDEFACE_SOURCE_DIR}/fuzz/speech_targets.cpp
)
pdeface_gtest(pdeface_hardening_tests
  SOURCES ${PDEFACE_HARDENING_SOURCES}
  LIBRARIES pdeface_core pdeface_fit pdeface_server_lib ZLIB::ZLIB
  DEFINITIONS PDEFACE_FUZZ_DIR="${PDEFACE_SOURCE_DIR}/fuzz"
  PROPERTIES LABELS hardening)

# The server's hardening: connections, faults (start-up, reload, signals), security and caps,
# against the real server in-process (tests/server's TestServer) and the real binary.
pdeface_gtest(pdeface_hardening_server_tests
  SOURCES net_util.cpp front_stream_test.cpp server_connections_test.cpp server_faults_test.cpp
          server_security_test.cpp hostile_clients_test.cpp memory_bound_test.cpp
  LIBRARIES pdeface_server_test_support
  DEFINITIONS PDEFACE_NGINX_CONF="${PDEFACE_SOURCE_DIR}/docker/nginx.conf"
  PROPERTIES LABELS hardening TIMEOUT 300)

# scripts/replicas.sh: 3 real servers behind Debian's nginx, one SIGKILLed under load, no
# client request may fail. Skipped (77) where nginx or wrk is not installed.
add_test(NAME hardening.replicas_behind_nginx
  COMMAND bash ${PDEFACE_SOURCE_DIR}/scripts/replicas.sh --seconds 9 --server $<TARGET_FILE:pdeface-server>)
set_tests_properties(hardening.replicas_behind_nginx PROPERTIES LABELS hardening SKIP_RETURN_CODE 77 TIMEOUT 120)
