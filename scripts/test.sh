#!/usr/bin/env bash
# Sets up (packages, npm, build) and runs every test suite. CI runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900
# Not yet part of CI (issue 8 is open): scripts/sanitize.sh (the unit suites under ASan + UBSan)
# fails one test, ServerSignal.SigtermFinishesInFlightRequestsAndExitsZero aborts under ASan,
# and scripts/fuzz.sh has not completed a run on this tree. Run both by hand until they pass.
