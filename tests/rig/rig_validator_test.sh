#!/usr/bin/env bash
# Every rig and animation variant `pdeface rig` / `pdeface animate` writes (plain and
# EXT_meshopt_compression with KHR_mesh_quantization, glb and gltf, FACS and ARKit names, LINEAR, CUBICSPLINE and
# sampled tracks) passes the Khronos glTF-Validator with 0 errors; bad arguments exit 2.
set -euo pipefail
out=$1
root=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$out"
"$PDEFACE_MAKE_MODEL" "$out/head.pdef"
m=(--model "$out/head.pdef" --u-per-patch 6 --v-samples 31)
files=()
for format in glb gltf; do
  for compression in none meshopt; do
    "$PDEFACE" rig "${m[@]}" --format $format --compression $compression --out "$out/rig-$compression.$format" 2> /dev/null
    files+=("$out/rig-$compression.$format")
  done
done
"$PDEFACE" rig "${m[@]}" --names arkit --out "$out/rig-arkit.glb" 2> /dev/null
"$PDEFACE" rig "${m[@]}" --au AU12 --au mouthSmile_L --au browInnerUp --no-normals --out "$out/rig-some.glb" 2> /dev/null
files+=("$out/rig-arkit.glb" "$out/rig-some.glb")
cat > "$out/request.json" <<'JSON'
{"keyframes": [{"t": 0, "expression": "neutral"}, {"t": 0.8, "expression": "happy"},
               {"t": 1.6, "aus": {"AU9": 1, "AU17": 0.7}}], "interpolation": "linear"}
JSON
"$PDEFACE" animate "${m[@]}" --request "$out/request.json" --out "$out/anim-linear.glb" 2> /dev/null
"$PDEFACE" animate "${m[@]}" --request "$out/request.json" --interpolation cubic --compression meshopt --out "$out/anim-cubic.glb" 2> /dev/null
"$PDEFACE" animate "${m[@]}" --preset thesis --interpolation cubic --fps 30 --format gltf --names arkit --out "$out/anim-thesis.gltf" 2> /dev/null
files+=("$out/anim-linear.glb" "$out/anim-cubic.glb" "$out/anim-thesis.gltf")
node "$root/tests/js/validate_gltf.mjs" "${files[@]}"

python3 - "$out/anim-cubic.glb" <<'PY'
import json, struct, sys
b = open(sys.argv[1], 'rb').read()
n = struct.unpack('<I', b[12:16])[0]
j = json.loads(b[20:20 + n])
s = j['animations'][0]['samplers'][0]
assert s['interpolation'] == 'CUBICSPLINE', s
assert j['animations'][0]['channels'][0]['target']['path'] == 'weights'
assert j['extensionsRequired'] == ['EXT_meshopt_compression', 'KHR_mesh_quantization'], j['extensionsRequired']
assert j['meshes'][0]['extras']['targetNames'] == ['AU6', 'AU12', 'AU17', 'AU9'], j['meshes'][0]['extras']  # order of first use
PY

status=0
"$PDEFACE" rig "${m[@]}" --compression draco --out "$out/x.glb" 2> "$out/err.txt" || status=$?
[ $status = 2 ] && grep -q -- "--compression" "$out/err.txt"
status=0
"$PDEFACE" rig "${m[@]}" --au AU99 --out "$out/x.glb" 2> "$out/err.txt" || status=$?
[ $status = 2 ] && grep -q "aus.AU99" "$out/err.txt"
# --part: face or avatar, and an avatar needs the model's companion file (the analytic head has none).
status=0
"$PDEFACE" rig "${m[@]}" --part hat --out "$out/x.glb" 2> "$out/err.txt" || status=$?
[ $status = 2 ] && grep -q -- "--part" "$out/err.txt"
status=0
"$PDEFACE" animate "${m[@]}" --preset thesis --part avatar --out "$out/x.glb" 2> "$out/err.txt" || status=$?
[ $status = 2 ] && grep -q "head.avatar" "$out/err.txt"
echo "rig validator test: ok"
