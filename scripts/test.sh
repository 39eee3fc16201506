#!/usr/bin/env bash
# Sets up (packages, npm, build) and runs every test suite. CI runs exactly this. Each stage
# prints its elapsed time ("test.sh: stage NAME N s"), and the whole run its total.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
stage() {
  local name="$1" t0=$SECONDS
  shift
  "$@"
  echo "test.sh: stage $name $((SECONDS - t0)) s"
}
stage setup scripts/setup.sh
stage ctest ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900
# The unit suites again under ASan + UBSan, then every libFuzzer target for 45 s on its
# committed corpus and regressions, both from one clang-14 build (build-asan/): any report
# fails the run.
stage sanitize scripts/sanitize.sh
stage fuzz scripts/fuzz.sh --seconds 45
# The server and proxy images built with podman from a local Debian base, run as
# docker/compose.yaml and docker/k8s/ say, and probed (docker/image_checks.py).
stage image_rehearsal scripts/image_rehearsal.sh
echo "test.sh: all stages passed in $((SECONDS - start)) s"
