#!/usr/bin/env bash
# A short, deterministic run of pdeface-loadtest against a real pdeface-server on an ephemeral
# loopback port: every reply must check (status, headers, a glb whose Draco mesh decodes, the
# same bytes for the same request) and every storage claim must hold. No timing is asserted.
#   loadtest_test.sh SERVER LOADTEST WORKDIR
set -euo pipefail
# shellcheck source=bench/server_lib.sh
. "$(dirname "$0")/../../bench/server_lib.sh"  # ready_port
server=$1 loadtest=$2 dir=$3
mkdir -p "$dir"
# Empty logs first: else a previous run's port could be read, or (with set -e) sed could fail on
# a log the server has not opened yet.
: > "$dir/server.log"
: > "$dir/access.log"
"$server" --bind 127.0.0.1 --port 0 --threads 4 > "$dir/access.log" 2> "$dir/server.log" &
pid=$!
trap 'kill -TERM "$pid" 2> /dev/null || true; wait "$pid" 2> /dev/null || true' EXIT

port=$(ready_port "$dir/server.log" "$pid")

# 240 requests: 60 % repeated from 12 combinations, the rest unique; half POST, half GET.
# Every reply, every consistency claim and the storage targets (each model as stored <= 1 % of
# its faces as uncompressed glb, its neutral <= 2 % of one face) fail this test when they fail.
"$loadtest" --port "$port" --requests 240 --threads 3 --repeat-fraction 0.6 --distinct 12 --seed 7 --wait 120
