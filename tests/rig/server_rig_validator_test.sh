#!/usr/bin/env bash
# The real pdeface-server on a free port: GET /v1/rig and POST /v1/animate replies (plain and
# meshopt, glb and gltf, FACS and ARKit names, linear / cubic / sampled, a fitted ICT model)
# and a synthesize reply with ARKit names all pass the Khronos glTF-Validator with 0 errors.
. "$(dirname "$0")/../support/server_script.sh"  # out, root, start_server, stop_server, check
"$PDEFACE_MAKE_MODEL" "$out/head.pdef"
models=(--model "$out/head.pdef")
[ -f "$root/models/ict-thesis.pdef" ] && models+=(--model "$root/models/ict-thesis.pdef")
start_server --web-root '' "${models[@]}"
files=()
get() {  # name query
  curl -sf -o "$out/$1" "$base$2"
  files+=("$out/$1")
}
post() {  # name body
  curl -sf -o "$out/$1" -H 'Content-Type: application/json' -d "$2" "$base/v1/animate"
  files+=("$out/$1")
}
get rig.glb "/v1/rig"
get rig-meshopt.glb "/v1/rig?compression=meshopt"
get rig-arkit.gltf "/v1/rig?names=arkit&format=gltf"
get rig-some.glb "/v1/rig?aus=AU12,mouthSmile_L,browInnerUp&normals=false&u_per_patch=4&v_samples=25"
get face-arkit.glb "/v1/face?aus=mouthSmileLeft:0.5,jawOpen:1&compression=none"
get face-arkit.gltf "/v1/face?aus=mouthSmile_R:0.5&format=gltf"
example='{"keyframes": [{"t": 0, "expression": "neutral"}, {"t": 0.8, "expression": "happy"}, {"t": 1.6, "aus": {"AU9": 1, "AU17": 0.7}}]'
post anim-linear.glb "$example, \"interpolation\": \"linear\"}"
post anim-cubic.glb "$example, \"interpolation\": \"cubic\", \"compression\": \"meshopt\"}"
post anim-thesis.gltf '{"preset": "thesis", "interpolation": "cubic", "fps": 30, "format": "gltf", "names": "arkit"}'
if [ -f "$root/models/ict-thesis.pdef" ]; then
  get ict-rig.glb "/v1/rig?model=ict-thesis&names=arkit&compression=meshopt"
  post ict-anim.glb '{"model": "ict-thesis", "preset": "thesis", "interpolation": "cubic"}'
fi
node "$root/tests/js/validate_gltf.mjs" "${files[@]}"
stop_server
echo "server rig validator test: ok"
