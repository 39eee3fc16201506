# Browser test of the web front-end (clients/web) against the real pdeface-server: Debian's
# chromium driven by playwright-core (clients/web/package-lock.json), headless, software WebGL.
# Screenshots and report.json go to build/artifacts/web/.
find_program(PDEFACE_NODE node)
if(NOT PDEFACE_NODE)
  message(STATUS "tests/web: node not found; the browser test is not registered")
else()
  # One chromium with software WebGL takes most of a core and is the longest test of the run
  # (about 150 s on a loaded machine): it starts first (COST; ctest has no timings of its own
  # on a fresh clone) and counts as one processor, so the other suites, most of whose time is
  # waiting on servers and timeouts, run beside it; its waits have their own deadlines.
  function(pdeface_web_test name script artifacts)
    add_test(NAME ${name}
      COMMAND ${PDEFACE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/${script}
              --server $<TARGET_FILE:pdeface-server>
              --web-root ${PROJECT_SOURCE_DIR}/clients/web
              --artifacts ${PROJECT_BINARY_DIR}/artifacts/${artifacts})
    set_tests_properties(${name} PROPERTIES TIMEOUT 600 PROCESSORS 1 COST 10000)
  endfunction()
  pdeface_web_test(web.browser web_test.mjs web)
  # The engine in the page (clients/web/engine/, built into clients/web/wasm/ by build-wasm/): its
  # positions against the server's for both bundled models, and the page's local mode.
  pdeface_web_test(web.wasm wasm_test.mjs wasm)
  # The avatar profiles in TalkingHead and three-vrm from npm, POST /v1/speak in TalkingHead
  # and in the page (GET /v1/avatar, core/rig/avatar_profile.h).
  pdeface_web_test(web.frontends frontends_test.mjs frontends)
endif()
