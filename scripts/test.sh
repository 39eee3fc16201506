#!/usr/bin/env bash
# Sets up (packages, npm, build) and runs every test suite. CI runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900
# Hardening (issue 8): the unit suites again under ASan + UBSan (build-asan/), then a bounded
# libFuzzer smoke run of every parser target (build-fuzz/, PDEFACE_FUZZ_SECONDS each).
scripts/sanitize.sh
scripts/fuzz.sh --seconds "${PDEFACE_FUZZ_SECONDS:-60}"
