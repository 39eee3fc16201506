#!/usr/bin/env bash
# Every glTF variant `pdeface synth` writes passes the Khronos glTF-Validator with 0 errors,
# and the Draco glb decodes with Draco's own decoder.
set -euo pipefail
out=$1
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
"$PDEFACE_MAKE_MODEL" "$out/head.pdef"
files=()
for format in glb gltf; do
  "$PDEFACE" synth --model "$out/head.pdef" --expression happy --format $format --out "$out/draco.$format" 2> /dev/null
  "$PDEFACE" synth --model "$out/head.pdef" --au AU12=0.5 --no-draco --format $format --out "$out/plain.$format" 2> /dev/null
  files+=("$out/draco.$format" "$out/plain.$format")
done
"$PDEFACE" synth --model "$out/head.pdef" --u-per-patch 64 --v-samples 200 --out "$out/large.glb" 2> /dev/null
files+=("$out/large.glb")
node "$root/tests/js/validate_gltf.mjs" "${files[@]}"
