#!/usr/bin/env bash
# The pdeface CLI as users' scripts drive it: synth in every format, inspect, and every bad
# argument giving one line on stderr and exit status 2.
set -euo pipefail
out=$1
mkdir -p "$out"
"$PDEFACE_MAKE_MODEL" "$out/head.pdef" "$out/head.json"
fails=0
check() { if ! eval "$2"; then echo "FAIL: $1"; fails=$((fails + 1)); else echo "ok: $1"; fi; }

"$PDEFACE" synth --model "$out/head.pdef" --au AU12=0.4 --au L12=C --expression happy=0.5 --out "$out/face.glb"
check "glb magic" '[ "$(head -c 4 "$out/face.glb")" = glTF ]'
check "draco required" 'grep -a -q "\"extensionsRequired\":\[\"KHR_draco_mesh_compression\"\]" "$out/face.glb"'
"$PDEFACE" synth --model "$out/head.json" --no-draco --format gltf --out "$out/face.gltf"
check "gltf json" 'python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d[\"asset\"][\"version\"]==\"2.0\"" "$out/face.gltf"'
"$PDEFACE" synth --model "$out/head.pdef" --format obj --u-per-patch 4 --v-samples 9 --out "$out/face.obj"
check "obj vertex count" '[ "$(grep -c "^v " "$out/face.obj")" = $(( (10*4+1)*9 )) ]'

"$PDEFACE" inspect "$out/head.pdef" > "$out/inspect.json"
check "inspect keys" 'python3 -c "import json,sys; d=json.load(open(sys.argv[1])); [d[k] for k in (\"curves\",\"modes\",\"smoothing\",\"aus\",\"bytes\")]; assert d[\"curves\"]==31; assert all(\"curves\" in a for a in d[\"aus\"])" "$out/inspect.json"'

# The first extra argument after the name is what the message must mention.
expect_usage_error_named() {
  local name=$1 needle=$2; shift 2
  local status=0
  "$PDEFACE" "$@" 2> "$out/err.txt" > /dev/null || status=$?
  check "$name: exit 2" "[ $status = 2 ]"
  check "$name: one line" '[ "$(wc -l < "$out/err.txt")" = 1 ]'
  check "$name: names $needle" "grep -q -- '$needle' '$out/err.txt'"
}
expect_usage_error_named "unknown AU" "AU99" synth --model "$out/head.pdef" --au AU99=1 --out "$out/x.glb"
expect_usage_error_named "NaN weight" "AU12" synth --model "$out/head.pdef" --au AU12=nan --out "$out/x.glb"
expect_usage_error_named "weight over range" "AU12" synth --model "$out/head.pdef" --au AU12=3 --out "$out/x.glb"
expect_usage_error_named "resolution over the cap" "v_samples" synth --model "$out/head.pdef" --v-samples 100000 --out "$out/x.glb"
expect_usage_error_named "unreadable model" "missing.pdef" synth --model "$out/missing.pdef" --out "$out/x.glb"
expect_usage_error_named "unknown expression" "expression" synth --model "$out/head.pdef" --expression grumpy --out "$out/x.glb"
expect_usage_error_named "unknown format" "format" synth --model "$out/head.pdef" --format stl --out "$out/x.glb"
expect_usage_error_named "missing option" "out" synth --model "$out/head.pdef"
head -c 300 "$out/head.pdef" > "$out/truncated.pdef"
expect_usage_error_named "truncated model" "truncated" inspect "$out/truncated.pdef"
check "no partial output" '[ ! -e "$out/x.glb" ]'

# The weights the server takes and no others (tests/weight_cases.txt, shared with the server's test).
while IFS=$'\t' read -r verdict weight; do
  case "$verdict" in accept|reject) ;; *) continue ;; esac
  status=0
  "$PDEFACE" synth --model "$out/head.pdef" --format obj --u-per-patch 1 --v-samples 3 --au "AU12=$weight" \
    --out "$out/w.obj" 2> "$out/err.txt" > /dev/null || status=$?
  if [ "$verdict" = accept ]; then
    check "weight '$weight' accepted" "[ $status = 0 ]"
  else
    check "weight '$weight' refused naming AU12" "[ $status = 2 ] && grep -q AU12 '$out/err.txt'"
  fi
done < "$WEIGHT_CASES"
check "weight cases read" '[ "$(grep -c "^accept" "$WEIGHT_CASES")" -gt 5 ]'

[ "$fails" = 0 ] || { echo "$fails check(s) failed"; exit 1; }
