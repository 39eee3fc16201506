#!/usr/bin/env bash
# Exercises every route of a running pdeface-server with curl (each of proto/openapi.yaml's
# paths, rigs and animations included) and checks each status code.
# usage: clients/curl/pdeface-curl.sh [BASE_URL] [OUT_DIR]
#   BASE_URL defaults to http://127.0.0.1:8080, OUT_DIR (where meshes are saved) to ./pdeface-out.
# Exits 1 on the first reply that is not what the API promises; prints one line per call.
set -euo pipefail
base=${1:-http://127.0.0.1:8080}
out=${2:-pdeface-out}
mkdir -p "$out"

# check METHOD PATH EXPECTED_STATUS OUTFILE [curl args...]
check() {
  local method=$1 path=$2 want=$3 file=$4
  shift 4
  local got
  : > "$file"
  got=$(curl -sS -o "$file" -w '%{http_code}' -X "$method" "$@" "$base$path")
  if [ "$got" != "$want" ]; then
    echo "FAIL $method $path: HTTP $got, expected $want" >&2
    cat "$file" >&2 2> /dev/null || true
    exit 1
  fi
  printf 'ok   %-4s %-60s %s %8s bytes\n' "$method" "$path" "$got" "$(wc -c < "$file")"
}

check GET /healthz 200 "$out/healthz.json"
check GET /readyz 200 "$out/readyz.json"
check GET /v1/models 200 "$out/models.json"
model=$(grep -o '"default": *"[^"]*"' "$out/models.json" | head -1 | sed 's/.*: *"\(.*\)"/\1/')
check GET "/v1/models/$model" 200 "$out/model.json"
check GET /v1/aus 200 "$out/aus.json"
check GET /v1/expressions 200 "$out/expressions.json"

# Meshes: GET /v1/face (defaults: glb, Draco) and POST /v1/synthesize in every format.
check GET "/v1/face?aus=AU12:0.8,AU4:C&expression=happy:0.6" 200 "$out/face.glb"
check POST /v1/synthesize 200 "$out/face.gltf" -H 'Content-Type: application/json' \
  -d '{"aus": {"AU12": 0.8, "AU4": "C"}, "expression": "happy", "expression_weight": 0.6, "format": "gltf"}'
check POST /v1/synthesize 200 "$out/face-plain.glb" -H 'Content-Type: application/json' \
  -d '{"aus": {"AU12": 0.8}, "format": "glb", "compression": "none", "resolution": {"u_per_patch": 8, "v_samples": 49}}'
check GET "/v1/face?expression=surprise&format=obj" 200 "$out/face.obj"

# Conditional GET: the ETag of a reply gives 304 Not Modified.
etag=$(curl -sS -D - -o /dev/null "$base/v1/face?aus=AU12:0.8" | tr -d '\r' | sed -n 's/^[Ee][Tt][Aa][Gg]: *//p')
check GET "/v1/face?aus=AU12:0.8" 304 "$out/not-modified.txt" -H "If-None-Match: $etag"

# Errors: one JSON shape {"error": {"code", "message", "field"}}.
check GET "/v1/face?aus=AU99:0.5" 404 "$out/error-unknown-au.json"
check GET "/v1/face?aus=AU12:1.5" 400 "$out/error-range.json"
check POST /v1/synthesize 400 "$out/error-json.json" -H 'Content-Type: application/json' -d '{"aus": '
check GET /v1/nothing-here 404 "$out/error-route.json"

# Blendshape rigs and animations: a small FACS rig, an ARKit rig (what the model lacks is
# skipped: X-Skipped-Aus), the same rig gzipped on the wire (--compressed decodes it), and an
# animation; the Content-Disposition names each file.
check GET "/v1/rig?aus=AU12,L12,AU4&u_per_patch=6&v_samples=37" 200 "$out/rig.glb"
check GET "/v1/rig?names=arkit&aus=mouthSmileLeft,jawOpen,eyeLookUpLeft&u_per_patch=6&v_samples=37" 200 "$out/rig-arkit.glb"
check GET "/v1/rig?aus=AU12&u_per_patch=6&v_samples=37" 200 "$out/rig-gzip.glb" --compressed
check POST /v1/animate 200 "$out/animation.glb" -H 'Content-Type: application/json' \
  -d '{"preset": "happy-disgust", "interpolation": "cubic", "resolution": {"u_per_patch": 6, "v_samples": 37}}'
check OPTIONS /v1/face 204 "$out/options.txt"

check GET /v1/storage 200 "$out/storage.json"
check GET /metrics 200 "$out/metrics.txt"
check GET /openapi.yaml 200 "$out/openapi.yaml"
check GET / 200 "$out/index"
echo "all routes answered as specified; meshes in $out/"
