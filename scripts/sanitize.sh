#!/usr/bin/env bash
# Builds the project with AddressSanitizer + UndefinedBehaviorSanitizer (PDEFACE_SANITIZE=ON)
# in build-asan/ (clang-14; the same build holds the fuzzers, scripts/cmake_configure.sh asan)
# and runs the GoogleTest suites (core, fit, server, hardening) under them.
# Any sanitizer report fails the run: UBSan is built with -fno-sanitize-recover, and ASan and
# LeakSanitizer abort the test that trips them.
# usage: scripts/sanitize.sh [extra ctest args...]   (CI: called from scripts/test.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="${PDEFACE_JOBS:-$(nproc)}"

scripts/cmake_configure.sh asan -DPDEFACE_BUILD_TESTS=ON
# Only the test executables and what they run: benchmarks add nothing under a sanitizer.
targets=$(ninja -C build-asan -t targets all | sed -n 's/^\([a-z_]*_tests\|pdeface\|pdeface-server\|pdeface_make_test_model\): phony$/\1/p' | grep -v '^cmake_' | sort -u)
# shellcheck disable=SC2086
cmake --build build-asan -j "$jobs" --target $targets

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# The unit suites are the GoogleTest tests (named Suite.Test); the end-to-end scripts
# (cli.*, gltf.*, ...) run in the ordinary build.
ctest --test-dir build-asan --output-on-failure -j "$jobs" --timeout 900 -R '^[A-Z][A-Za-z0-9_]*\.' "$@"
