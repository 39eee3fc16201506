# Sourced by the bench scripts. ready_port LOG: waits up to 60 s until the pdeface-server
# whose stderr goes to LOG answers /readyz, then prints its port; else prints the log to
# stderr and fails.
ready_port() {
  local log=$1 port=
  for _ in $(seq 600); do
    port=$(sed -n 's|.*listening on http://[0-9.]*:\([0-9]*\).*|\1|p' "$log" | head -n 1 || true)
    if [ -n "$port" ] && curl -sf "http://127.0.0.1:$port/readyz" > /dev/null; then
      echo "$port"
      return 0
    fi
    sleep 0.1
  done
  cat "$log" >&2
  return 1
}
