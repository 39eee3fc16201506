#!/usr/bin/env bash
# Scale-out on loopback, without a container engine: starts 3 pdeface-server replicas behind
# Debian's nginx (docker/nginx.conf, the compose proxy's configuration), drives load through
# nginx, SIGKILLs one replica mid-run, and fails unless every client request succeeded.
#
# usage: scripts/replicas.sh [--seconds N] [--server PATH] [--port P] [--keep]
#   --seconds N   load duration (default 20); the replica dies at N/3
#   --server PATH pdeface-server binary (default build/server/pdeface-server)
#   --port P      nginx listens on 127.0.0.1:P (default: a free port chosen at random below
#                 the kernel's ephemeral range, so no client socket of a parallel test can
#                 take it; retried on another port if nginx cannot bind). The replicas bind
#                 port 0 and report the port the kernel gave them.
#   --keep        leave the scratch directory (logs, nginx.conf) for inspection
# Needs nginx and wrk (scripts/packages.d/hardening.txt). Prints wrk's summary and the
# client-side counts; exit 0 only with no failed request.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=20
server=build/server/pdeface-server
port=auto
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --server) server="$2"; shift 2 ;;
    --port) port="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "replicas: unknown argument $1" >&2; exit 2 ;;
  esac
done
for tool in nginx wrk curl; do
  # 77: skipped (ctest's SKIP_RETURN_CODE), not failed, where the tools are not installed.
  command -v "$tool" > /dev/null || [ -x "/usr/sbin/$tool" ] || { echo "replicas: $tool is missing (scripts/setup.sh)" >&2; exit 77; }
done
source bench/server_lib.sh  # ready_port, listen_port
fixed_port=0
if [ "$port" = auto ]; then port=$(listen_port); else fixed_port=1; fi
nginx_bin=$(command -v nginx || echo /usr/sbin/nginx)
[ -x "$server" ] || { echo "replicas: no server at $server (build first)" >&2; exit 1; }
server=$(cd "$(dirname "$server")" && pwd)/$(basename "$server")

dir=$(mktemp -d /tmp/pdeface-replicas.XXXXXX)
pids=()
nginx_pid=""
cleanup() {
  # Only what this script started, by pid.
  [ -n "$nginx_pid" ] && kill "$nginx_pid" 2> /dev/null || true
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  wait 2> /dev/null || true
  if [ "$keep" = 1 ]; then echo "replicas: kept $dir"; else rm -rf "$dir"; fi
}
trap cleanup EXIT

replica_ports=()
for i in 1 2 3; do
  "$server" --bind 127.0.0.1 --port 0 > "$dir/replica$i.log" 2>&1 &
  pids+=($!)
done
for i in 1 2 3; do replica_ports+=("$(ready_port "$dir/replica$i.log")"); done

# docker/nginx.conf with loopback paths: the lines marked @replicas-sh are rewritten.
mkdir -p "$dir/tmp"
for attempt in 1 2 3 4 5; do
  awk -v dir="$dir" -v port="$port" -v upstreams="${replica_ports[*]}" '
    /@replicas-sh pid/        { print "pid " dir "/nginx.pid;"; next }
    /@replicas-sh error_log/  { print "error_log " dir "/nginx-error.log warn;"; next }
    /@replicas-sh access_log/ { print "  access_log " dir "/nginx-access.log combined;"; next }
    /@replicas-sh temp/       { sub(/\/tmp\//, dir "/tmp/"); sub(/#.*/, ""); print; next }
    /@replicas-sh upstream/   { n = split(upstreams, u, " "); for (i = 1; i <= n; i++) print "    server 127.0.0.1:" u[i] " max_fails=1 fail_timeout=5s;"; next }
    /@replicas-sh listen/     { print "    listen 127.0.0.1:" port ";"; next }
    { print }' docker/nginx.conf > "$dir/nginx.conf"
  "$nginx_bin" -t -q -p "$dir" -e "$dir/nginx-error.log" -c "$dir/nginx.conf"
  "$nginx_bin" -p "$dir" -e "$dir/nginx-error.log" -c "$dir/nginx.conf" -g 'daemon off;' 2> "$dir/nginx-start.log" &
  nginx_pid=$!
  # Ready, or gone: it could not bind because something took the port after listen_port looked.
  for _ in $(seq 1 100); do
    curl -fsS -o /dev/null --max-time 1 "http://127.0.0.1:$port/healthz" 2> /dev/null && break 2
    kill -0 "$nginx_pid" 2> /dev/null || break
    sleep 0.1
  done
  cat "$dir/nginx-start.log" >&2
  kill "$nginx_pid" 2> /dev/null || true
  wait "$nginx_pid" 2> /dev/null || true
  nginx_pid=""
  if [ "$fixed_port" = 1 ] || [ "$attempt" = 5 ]; then
    echo "replicas: nginx did not start on 127.0.0.1:$port" >&2
    exit 1
  fi
  port=$(listen_port)
  echo "replicas: retrying nginx on 127.0.0.1:$port" >&2
done
echo "replicas: 3 replicas on 127.0.0.1 ports ${replica_ports[*]} behind nginx on 127.0.0.1:$port"

# Load: wrk (keep-alive, GET and POST synthesis) plus a curl loop that checks each status.
base="http://127.0.0.1:$port"
cat > "$dir/mixed.lua" <<'LUA'
-- Alternates GET /healthz, GET /v1/face and POST /v1/synthesize (wrk counts non-2xx replies).
local n = 0
request = function()
  n = n + 1
  if n % 3 == 0 then
    return wrk.format("POST", "/v1/synthesize", {["Content-Type"] = "application/json"},
      '{"aus": {"AU12": 0.8}, "format": "glb", "compression": "draco", "resolution": {"u_per_patch": 4, "v_samples": 25}}')
  elseif n % 3 == 1 then
    return wrk.format("GET", "/v1/face?aus=AU12:0.5,L6:0.4&format=glb&compression=draco")
  end
  return wrk.format("GET", "/healthz")
end
LUA
wrk -t 2 -c 16 -d "${seconds}s" --timeout 5s -s "$dir/mixed.lua" --latency "$base/" > "$dir/wrk.txt" 2>&1 &
wrk_pid=$!
curl_ok=0
curl_bad=0
start=$(date +%s)
killed=0
while kill -0 "$wrk_pid" 2> /dev/null; do
  code=$(curl -s -o /dev/null -w '%{http_code}' --max-time 5 "$base/v1/face?aus=AU4:0.6&format=obj" || echo 000)
  if [ "$code" = 200 ]; then curl_ok=$((curl_ok + 1)); else curl_bad=$((curl_bad + 1)); echo "replicas: curl got $code" >&2; fi
  if [ "$killed" = 0 ] && [ $(( $(date +%s) - start )) -ge $(( seconds / 3 )) ]; then
    kill -KILL "${pids[1]}"
    killed=1
    echo "replicas: killed replica 2 (pid ${pids[1]}) at $(( $(date +%s) - start )) s"
  fi
done
wait "$wrk_pid" || true
cat "$dir/wrk.txt"
requests=$(awk '/requests in/ {print $1}' "$dir/wrk.txt")
non2xx=$(awk '/Non-2xx or 3xx responses/ {print $NF}' "$dir/wrk.txt")
sockerr=$(awk -F'[ ,]+' '/Socket errors/ {print $4 + $6 + $8 + $10}' "$dir/wrk.txt")
retried=$(grep -c 'upstream' "$dir/nginx-error.log" 2> /dev/null || true)
echo "replicas: wrk ${requests:-0} requests, ${non2xx:-0} non-2xx, ${sockerr:-0} socket errors;" \
     "curl $curl_ok ok, $curl_bad failed; nginx logged $retried upstream errors (retried on another replica)"
[ "$killed" = 1 ] || { echo "replicas: the run ended before a replica was killed" >&2; exit 1; }
if [ "${non2xx:-0}" != 0 ] || [ "${sockerr:-0}" != 0 ] || [ "$curl_bad" != 0 ] || [ "${requests:-0}" = 0 ]; then
  echo "replicas: FAILED: some client requests failed" >&2
  exit 1
fi
echo "replicas: no failed client request while a replica died"
