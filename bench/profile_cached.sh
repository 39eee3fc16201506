#!/usr/bin/env bash
# Where a cached reply's time goes: pdeface-server under the wrk load of bench/side_by_side.sh
# part (1) (the same sample face, cache warm), with
#   - CPU time and context switches per request (from /proc, over a wrk round of its own);
#   - system calls per request (strace -c -f over a second round; strace slows the server, so
#     read the counts, not the rate);
#   - where the CPU samples fall (perf record --call-graph dwarf over a third round): by
#     library, then the user-space functions with the largest inclusive share.
# Absolute rates here mean little (strace and perf slow the server); compare two binaries by
# running this on each, and take throughput ratios from bench/side_by_side.sh.
# Needs: wrk, strace, perf (scripts/packages.d/bench.txt).
#   bench/profile_cached.sh [BUILD_DIR]    env: DURATION=6 CONNECTIONS=16 WRK_THREADS=2 SERVER_ARGS="..."
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=bench/server_lib.sh
source bench/server_lib.sh
server_bin=${1:-build}/server/pdeface-server
duration=${DURATION:-6}
conns=${CONNECTIONS:-16}
wrk_threads=${WRK_THREADS:-2}
profile_setup profile_cached "$server_bin" /tmp/pdeface-prof wrk strace perf curl python3
# shellcheck disable=SC2086
"$server_bin" --bind 127.0.0.1 --port 0 ${SERVER_ARGS:-} > "$work/access.log" 2> "$work/server.log" &
server_pid=$!
port=$(ready_port "$work/server.log") || exit 1
url="http://127.0.0.1:$port/v1/face?aus=AU6:0.5,AU12:0.5&format=glb&compression=draco"
curl -s -o /dev/null "$url"  # warms the cache

requests() { sed -n 's/^ *\([0-9]*\) requests in.*/\1/p' "$1"; }
cpu_seconds() { python3 -c "import os; f = open('/proc/$1/stat').read().rsplit(')', 1)[1].split(); print((int(f[11]) + int(f[12])) / os.sysconf('SC_CLK_TCK'))"; }
switches() { cat /proc/"$1"/task/*/status 2> /dev/null | awk '/ctxt_switches/ { s += $2 } END { print s }'; }
per() { python3 -c "import sys; print(f'{float(sys.argv[1]) / float(sys.argv[2]):.2f}')" "$1" "$2"; }

# Round 1: CPU and context switches per request.
c0=$(cpu_seconds "$server_pid") s0=$(switches "$server_pid")
wrk -t "$wrk_threads" -c "$conns" -d "${duration}s" "$url" > "$work/wrk-plain.txt"
c1=$(cpu_seconds "$server_pid") s1=$(switches "$server_pid")
n=$(requests "$work/wrk-plain.txt")
echo "== plain round: $n requests, $(sed -n 's/^Requests\/sec: *//p' "$work/wrk-plain.txt") req/s;" \
     "CPU $(per "$(python3 -c "print(1e6 * ($c1 - $c0))")" "$n") us/request;" \
     "context switches $(per "$((s1 - s0))" "$n")/request (threads alive at the end)"

# Round 2: system calls per request.
strace -f -c -p "$server_pid" -o "$work/strace.txt" 2> /dev/null &
strace_pid=$!
sleep 0.5
wrk -t "$wrk_threads" -c "$conns" -d "${duration}s" "$url" > "$work/wrk-strace.txt"
kill -INT "$strace_pid"
wait "$strace_pid" 2> /dev/null || true
n=$(requests "$work/wrk-strace.txt")
echo "== system calls per request under strace ($n requests):"
python3 - "$work/strace.txt" "$n" << 'EOF'
import re, sys
n = int(sys.argv[2])
rows = []
for line in open(sys.argv[1]):
    f = line.split()
    # "% time  seconds  usecs/call  calls  [errors]  syscall"
    if len(f) in (5, 6) and re.fullmatch(r"[0-9.]+", f[0]) and f[-1] != "total":
        rows.append((int(f[3]), f[-1]))
for calls, name in sorted(rows, reverse=True):
    if calls / n >= 0.01:
        print(f"   {name:<16} {calls / n:6.2f}")
print(f"   {'total':<16} {sum(c for c, _ in rows) / n:6.2f}")
EOF

# Round 3: CPU samples.
wrk -t "$wrk_threads" -c "$conns" -d "${duration}s" "$url" > "$work/wrk-perf.txt" &
wrk_pid=$!
sleep 1
perf record -q -F 499 --call-graph dwarf,16384 -p "$server_pid" -o "$work/perf.data" -- sleep "$((duration > 3 ? duration - 2 : 1))" > /dev/null 2>&1
wait "$wrk_pid"
echo "== CPU samples by library:"
perf report -i "$work/perf.data" --no-children --sort dso -g none --stdio 2> /dev/null | grep '%' | head -n 8 | sed 's/^ */   /'
echo "== user-space functions, inclusive share of all samples (children included):"
perf report -i "$work/perf.data" --children --sort symbol -g none --stdio 2> /dev/null | grep '%' | grep -v '\[k\]' |
  grep -E 'pdeface::|httplib::|spdlog::|sha256|SHA256|EVP_|malloc|free|memmove|tolower|__poll|__libc_send|__libc_recv|fstatat|getpeername|getsockname' |
  grep -v -E 'operator\(\)|_M_invoke|__invoke' | head -n 40 | cut -c1-150 | sed 's/^ */   /'
echo "== outputs kept in $work"
