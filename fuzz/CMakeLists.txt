# libFuzzer targets (PDEFACE_FUZZ=ON, clang only): one executable per parser of untrusted
# bytes, with AddressSanitizer and UndefinedBehaviorSanitizer. scripts/fuzz.sh builds them in
# build-asan/, the clang build the sanitizer suites run from (scripts/cmake_configure.sh), and
# runs them; tests/hardening/ replays the corpora and every saved crash in the ordinary test
# build.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PDEFACE_FUZZ needs clang: cmake -DCMAKE_CXX_COMPILER=clang++-14 -DPDEFACE_FUZZ=ON")
endif()

set(PDEFACE_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
# The code under test gets coverage instrumentation (fuzzer-no-link) and the sanitizers.
foreach(lib pdeface_core pdeface_fit pdeface_server_lib)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${PDEFACE_FUZZ_SANITIZERS})
endforeach()

add_library(pdeface_fuzz_targets STATIC model_targets.cpp avatar_targets.cpp obj_targets.cpp request_targets.cpp speech_targets.cpp)
target_link_libraries(pdeface_fuzz_targets PUBLIC pdeface_core pdeface_fit pdeface_server_lib ZLIB::ZLIB)
target_compile_options(pdeface_fuzz_targets PRIVATE ${PDEFACE_WARNINGS} -fsanitize=fuzzer-no-link ${PDEFACE_FUZZ_SANITIZERS})

set(PDEFACE_FUZZERS model_pdef model_json avatar obj request speech)
foreach(entry ${PDEFACE_FUZZERS})
  add_executable(fuzz_${entry} fuzz_main.cpp)
  target_compile_definitions(fuzz_${entry} PRIVATE PDEFACE_FUZZ_ENTRY=${entry})
  target_compile_options(fuzz_${entry} PRIVATE -fsanitize=fuzzer ${PDEFACE_FUZZ_SANITIZERS})
  target_link_options(fuzz_${entry} PRIVATE -fsanitize=fuzzer ${PDEFACE_FUZZ_SANITIZERS})
  target_link_libraries(fuzz_${entry} PRIVATE pdeface_fuzz_targets)
endforeach()
list(TRANSFORM PDEFACE_FUZZERS PREPEND fuzz_ OUTPUT_VARIABLE PDEFACE_FUZZER_TARGETS)
add_custom_target(fuzzers DEPENDS ${PDEFACE_FUZZER_TARGETS})
# The list scripts/fuzz.sh runs.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/fuzzers.txt "${PDEFACE_FUZZERS}")

add_executable(pdeface_fuzz_make_seeds make_seeds.cpp)
target_link_libraries(pdeface_fuzz_make_seeds PRIVATE pdeface_core ZLIB::ZLIB)
target_link_options(pdeface_fuzz_make_seeds PRIVATE ${PDEFACE_FUZZ_SANITIZERS})
