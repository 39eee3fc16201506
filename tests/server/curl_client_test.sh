#!/usr/bin/env bash
# Starts the real pdeface-server (bundled models, or the synthetic head until they exist) on
# a free port, runs clients/curl/pdeface-curl.sh against it, validates the glb and gltf
# replies with the Khronos glTF-Validator, then stops the server with SIGTERM (exit 0).
set -euo pipefail
# shellcheck source=bench/server_lib.sh
. "$(dirname "$0")/../../bench/server_lib.sh"  # ready_port
out=$1
root=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$out"
mkdir -p "$out"
"$PDEFACE_SERVER" --port 0 > "$out/access.log" 2> "$out/server.log" &
pid=$!
trap 'kill $pid 2> /dev/null || true' EXIT
port=$(ready_port "$out/server.log" $pid)
bash "$root/clients/curl/pdeface-curl.sh" "http://127.0.0.1:$port" "$out/replies"
node "$root/tests/js/validate_gltf.mjs" "$out/replies/face.glb" "$out/replies/face.gltf" "$out/replies/face-plain.glb" \
  "$out/replies/rig.glb" "$out/replies/rig-arkit.glb" "$out/replies/rig-gzip.glb" "$out/replies/animation.glb"
kill -TERM $pid
trap - EXIT
wait $pid
echo "server exited with status 0"
