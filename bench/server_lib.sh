# Sourced by the bench scripts, scripts/replicas.sh and the tests that start the real server
# binary (tests/server, tests/rig, tests/loadtest): the one way they wait for it.
#
# ready_port LOG [PID]: waits up to 60 s until the pdeface-server whose stderr goes to LOG
# answers /readyz, then prints its port; else (or as soon as process PID, when given, has
# exited) prints the log to stderr and fails.
ready_port() {
  local log=$1 pid=${2:-} port=
  for _ in $(seq 600); do
    port=$(sed -n 's|.*listening on http://[0-9.]*:\([0-9]*\).*|\1|p' "$log" 2> /dev/null | head -n 1 || true)
    if [ -n "$port" ] && curl -sf "http://127.0.0.1:$port/readyz" > /dev/null; then
      echo "$port"
      return 0
    fi
    if [ -n "$pid" ] && ! kill -0 "$pid" 2> /dev/null; then
      echo "ready_port: the server exited" >&2
      break
    fi
    sleep 0.1
  done
  cat "$log" >&2
  return 1
}

# listen_port: prints a port for a program that cannot bind port 0 and report it (nginx):
# one nothing listens on, below net.ipv4.ip_local_port_range, so that no connecting socket
# is given it as its local port between this check and the program's bind(). A listener that
# binds it in between remains possible: callers check that theirs started.
listen_port() {
  local low p
  low=$(awk '{print $1}' /proc/sys/net/ipv4/ip_local_port_range 2> /dev/null || echo 32768)
  for _ in $(seq 1 100); do
    p=$((10000 + RANDOM % (low - 10000)))
    (exec 3<> "/dev/tcp/127.0.0.1/$p") 2> /dev/null || { echo "$p"; return 0; }
  done
  echo "listen_port: no free port below $low" >&2
  return 1
}

# profile_setup NAME SERVER_BIN WORK_PREFIX TOOL...: what the profiling scripts do before they
# start a server: fails (exit 2) naming the first TOOL not installed or a SERVER_BIN not built,
# makes the scratch directory $work (mktemp WORK_PREFIX.XXXXXX), and stops $server_pid, once
# the caller has set it, when the script exits. Then prints the machine line.
profile_setup() {
  local name=$1 bin=$2 prefix=$3 t
  shift 3
  for t in "$@"; do
    command -v "$t" > /dev/null || { echo "$name: $t is missing (scripts/packages.d/bench.txt)"; exit 2; }
  done
  [ -x "$bin" ] || { echo "$name: build $bin first"; exit 2; }
  work=$(mktemp -d "$prefix.XXXXXX")
  server_pid=
  trap '[ -z "$server_pid" ] || { kill -TERM "$server_pid" 2> /dev/null; wait "$server_pid" 2> /dev/null; } || true' EXIT
  echo "== machine: $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ), load average $(cut -d' ' -f1-3 /proc/loadavg); binary $bin; commit $(git rev-parse --short HEAD 2> /dev/null || echo '?')"
}
