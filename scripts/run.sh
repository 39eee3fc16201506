#!/usr/bin/env bash
# Sets up and runs the service on its bundled models (http://127.0.0.1:8080/).
# Extra arguments go to pdeface-server (e.g. --port 9000).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec build/server/pdeface-server "$@"
