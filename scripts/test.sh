#!/usr/bin/env bash
# Sets up (packages, npm, build) and runs every test suite. CI runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900
# The unit suites again under ASan + UBSan (build-asan/), then every libFuzzer target for 60 s
# on its committed corpus and regressions (build-fuzz/): any report fails the run.
scripts/sanitize.sh
scripts/fuzz.sh --seconds 60
# The server image built from docker/Dockerfile without a Docker engine (none runs here), then
# run and probed, with the proxy image in front as docker/compose.yaml has it (docker/rehearse.py).
scripts/image_rehearsal.sh
