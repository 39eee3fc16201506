# The prologue of the shell tests that drive the real pdeface-server, sourced with the test's
# own arguments: `out`, the first argument (a directory, emptied), `root`, the repository,
# and ready_port (bench/server_lib.sh).
#   start_server ARGS...  pdeface-server ($PDEFACE_SERVER) on a free loopback port with ARGS,
#                         its access and server logs in $out; sets pid, port and base; the
#                         server is killed when the script exits
#   stop_server           SIGTERM, then waits for the server's exit (its status, under set -e)
#   check WHAT CMD...     runs CMD, prints "ok: WHAT" or "FAIL: WHAT" and counts the failures in fails
set -euo pipefail
# shellcheck source=bench/server_lib.sh
. "$(dirname "${BASH_SOURCE[0]}")/../../bench/server_lib.sh"  # ready_port
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
out=$1
rm -rf "$out"
mkdir -p "$out"
fails=0

start_server() {
  "$PDEFACE_SERVER" --port 0 "$@" > "$out/access.log" 2> "$out/server.log" &
  pid=$!
  trap 'kill $pid 2> /dev/null || true' EXIT
  port=$(ready_port "$out/server.log" $pid)
  base=http://127.0.0.1:$port
}

stop_server() {
  kill -TERM $pid
  trap - EXIT
  wait $pid
}

check() {  # description, command...
  local what=$1; shift
  if "$@"; then echo "ok: $what"; else echo "FAIL: $what"; fails=$((fails + 1)); fi
}
