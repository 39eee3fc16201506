#!/usr/bin/env bash
# One render path: `pdeface synth` and the real pdeface-server (GET /v1/face) serving the same
# model file give the same bytes for the same face, in every format (core/request/face_mesh.h). The
# weights both take and refuse: tests/weight_cases.txt, run by tests/cli_test.sh and
# ServerErrors.WeightGrammarSharedWithTheCli.
. "$(dirname "$0")/../support/server_script.sh"  # out, root, start_server, stop_server, check
"$PDEFACE_MAKE_MODEL" "$out/head.pdef" "$out/head.json"
start_server --model "$out/head.pdef"
same() {  # name, query, CLI arguments...
  local name=$1 query=$2; shift 2
  curl -sS -f -o "$out/$name.server" "$base/v1/face?$query"
  "$PDEFACE" synth --model "$out/head.pdef" "$@" --out "$out/$name.cli" 2> /dev/null
  if cmp -s "$out/$name.server" "$out/$name.cli"; then
    echo "ok: $name: the same $(wc -c < "$out/$name.cli") bytes"
  else
    echo "FAIL: $name: the CLI's bytes differ from the server's"; fails=$((fails + 1))
  fi
}
same draco-glb "aus=AU12:0.4,L12:C&expression=happy:0.5" --au AU12=0.4 --au L12=C --expression happy=0.5
same plain-glb "aus=AU4:.5&compression=none" --au AU4=.5 --no-draco
same gltf "aus=AU12:5e-1&format=gltf&u_per_patch=4&v_samples=9" --au AU12=5e-1 --format gltf --u-per-patch 4 --v-samples 9
same obj "aus=AU1:B&format=obj" --au AU1=B --format obj
same neutral-obj "format=obj&u_per_patch=2&v_samples=5" --format obj --u-per-patch 2 --v-samples 5
stop_server
[ "$fails" = 0 ] || { echo "$fails case(s) differ"; exit 1; }
echo "all cases the same"
