# pdeface-loadtest against a real server on an ephemeral port: a correctness check (every
# reply decodes, every storage claim holds), short and deterministic; no timing assertions.
add_test(NAME loadtest.claims_and_replies
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/loadtest_test.sh
          $<TARGET_FILE:pdeface-server> $<TARGET_FILE:pdeface-loadtest> ${CMAKE_CURRENT_BINARY_DIR}/run)
set_tests_properties(loadtest.claims_and_replies PROPERTIES TIMEOUT 300)
