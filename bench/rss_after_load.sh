#!/usr/bin/env bash
# Resident memory of a fresh pdeface-server before and after the 1,500-request loadtest of
# side_by_side.sh part (4), without parts (1)-(3) before it: isolates what one change does to
# memory. Extra arguments are environment settings for the server (e.g. MALLOC_ARENA_MAX=2).
#   bench/rss_after_load.sh [BUILD_DIR] [NAME=value...]
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=bench/server_lib.sh
source bench/server_lib.sh
build=build
if [ $# -gt 0 ] && [ -d "$1" ]; then build=$1; shift; fi
work=$(mktemp -d /tmp/pdeface-rss.XXXXXX)
env "$@" "$build/server/pdeface-server" --bind 127.0.0.1 --port 0 --web-root "" > /dev/null 2> "$work/server.log" &
pid=$!
trap 'kill -TERM $pid 2> /dev/null || true; wait $pid 2> /dev/null || true' EXIT
port=$(ready_port "$work/server.log") || exit 1
mem() { grep -E '^(VmRSS|VmHWM)' "/proc/$pid/status" | tr -s ' \t' ' ' | tr '\n' ' '; }
echo "ready: $(mem)"
"$build/clients/loadtest/pdeface-loadtest" --port "$port" --threads 2 --requests 1500 --repeat-fraction 0.2 \
  --quiet --targets-advisory > "$work/loadtest.txt" || echo "pdeface-loadtest FAILED (see $work/loadtest.txt)"
echo "after 1500 requests: $(mem)"
curl -s "http://127.0.0.1:$port/metrics" | grep -E '^pdeface_(cache_bytes|cache_entries|basis_bytes) '
grep -E '^latency unique' "$work/loadtest.txt"
