# Hardening suites (issue 8): replay of the fuzz corpora and of every crash the fuzzers found,
# named regression tests for those crashes, and (with the server) fault, connection and
# security tests against the real server on loopback.
set(PDEFACE_HARDENING_SOURCES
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
