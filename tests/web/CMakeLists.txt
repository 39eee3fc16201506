# Browser test of the web front-end (clients/web) against the real pdeface-server: Debian's
# chromium driven by playwright-core (clients/web/package-lock.json), headless, software WebGL.
# Screenshots and report.json go to build/artifacts/web/.
find_program(PDEFACE_NODE node)
if(NOT TARGET pdeface-server)
  message(STATUS "tests/web: no pdeface-server target; the browser test is not registered")
elseif(NOT PDEFACE_NODE)
  message(STATUS "tests/web: node not found; the browser test is not registered")
else()
  add_test(NAME web.browser
    COMMAND ${PDEFACE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web_test.mjs
            --server $<TARGET_FILE:pdeface-server>
            --web-root ${PROJECT_SOURCE_DIR}/clients/web
            --artifacts ${PROJECT_BINARY_DIR}/artifacts/web)
  # One chromium with software WebGL takes most of a core: keep the other suites company,
  # but give it time on a busy machine (its waits have their own deadlines).
  set_tests_properties(web.browser PROPERTIES TIMEOUT 600 PROCESSORS 2)
  # The engine in the page (core/wasm/, built into clients/web/wasm/ by build-wasm/): its
  # positions against the server's for both bundled models, and the page's local mode.
  add_test(NAME web.wasm
    COMMAND ${PDEFACE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/wasm_test.mjs
            --server $<TARGET_FILE:pdeface-server>
            --web-root ${PROJECT_SOURCE_DIR}/clients/web
            --artifacts ${PROJECT_BINARY_DIR}/artifacts/wasm)
  set_tests_properties(web.wasm PROPERTIES TIMEOUT 600 PROCESSORS 2)
endif()
