# What clients rely on, against the real binaries: the API contract generated from
# proto/openapi.yaml, the caching and encoding conventions, names in = names out, redocly's
# lint of the document, and the README's figures against what the repo's commands measure.
# Debian's python3 (python3-yaml, python3-jsonschema: scripts/packages.d/contract.txt) when
# it is there, as on a fresh machine; npm's @redocly/cli from the root package-lock.json.
find_program(PDEFACE_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT PDEFACE_TEST_PYTHON)
  find_program(PDEFACE_TEST_PYTHON NAMES python3 REQUIRED)
endif()
set(env PDEFACE_SERVER=$<TARGET_FILE:pdeface-server> PDEFACE=$<TARGET_FILE:pdeface>)
add_test(NAME contract.openapi
  COMMAND ${CMAKE_COMMAND} -E env ${env} ${PDEFACE_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/contract_test.py)
add_test(NAME contract.conventions
  COMMAND ${CMAKE_COMMAND} -E env ${env} ${PDEFACE_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/conventions_test.py)
add_test(NAME contract.names
  COMMAND ${CMAKE_COMMAND} -E env ${env} ${PDEFACE_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/names_test.py
          ${CMAKE_CURRENT_BINARY_DIR}/names)
# Offline: no telemetry, no update check.
add_test(NAME contract.redocly_lint
  COMMAND ${CMAKE_COMMAND} -E env REDOCLY_TELEMETRY=off REDOCLY_SUPPRESS_UPDATE_NOTICE=true
          ${PDEFACE_SOURCE_DIR}/node_modules/.bin/redocly lint --extends recommended --format stylish
          ${PDEFACE_SOURCE_DIR}/proto/openapi.yaml)
set_tests_properties(contract.redocly_lint PROPERTIES FAIL_REGULAR_EXPRESSION "[Ww]arning|[Ee]rror")
set_tests_properties(contract.openapi contract.conventions contract.names PROPERTIES TIMEOUT 300)
# The README's sizes against what scripts/readme_figures.py measures (12 CLI rigs, the
# server's logged bound, a default rig's resident growth, model files, fuzz corpora,
# node_modules; about 25 s): more than 5 % off, or a count that differs, fails.
add_test(NAME docs.figures
  COMMAND ${CMAKE_COMMAND} -E env PDEFACE=$<TARGET_FILE:pdeface> PDEFACE_MAKE_MODEL=$<TARGET_FILE:pdeface_make_test_model>
          PDEFACE_SERVER=$<TARGET_FILE:pdeface-server>
          ${PDEFACE_TEST_PYTHON} ${PDEFACE_SOURCE_DIR}/scripts/readme_figures.py --check)
set_tests_properties(docs.figures PROPERTIES TIMEOUT 300)
