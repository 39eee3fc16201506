#!/usr/bin/env bash
# Starts the real pdeface-server (bundled models, or the synthetic head until they exist) on
# a free port, runs clients/curl/pdeface-curl.sh against it, validates the glb and gltf
# replies with the Khronos glTF-Validator, then stops the server with SIGTERM (exit 0).
. "$(dirname "$0")/../support/server_script.sh"  # out, root, start_server, stop_server, check
start_server
bash "$root/clients/curl/pdeface-curl.sh" "$base" "$out/replies"
node "$root/tests/js/validate_gltf.mjs" "$out/replies/face.glb" "$out/replies/face.gltf" "$out/replies/face-plain.glb" \
  "$out/replies/rig.glb" "$out/replies/rig-arkit.glb" "$out/replies/rig-gzip.glb" "$out/replies/animation.glb"
stop_server
echo "server exited with status 0"
