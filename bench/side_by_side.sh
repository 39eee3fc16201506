#!/usr/bin/env bash
# Side by side, in one run, each figure a ratio of two things measured here and now (so it
# holds on a noisy, shared machine):
#   (1) cached replies of pdeface-server against Debian's nginx serving the same glb bytes as
#       a static file, both on loopback under the same wrk settings (rounds interleaved), with
#       each server's CPU time per request (user + system, from /proc) beside its rate;
#   (2) uncached requests' p50 latency (one client, every request unique) against the Draco
#       encode time alone of the same mesh (pdeface_encode_probe, same process settings);
#   (3) our Draco bytes and encode time against Google's draco tools (draco_encoder on the
#       OBJ, draco_transcoder on the plain glb, at the same quantization) and gltfpack (-cc,
#       -vp 14: meshopt compression, not Draco) on the same mesh;
#   (4) the storage claims (pdeface-loadtest against /v1/storage) and the server's resident
#       memory after the cache has been filled, with the default cache;
#   (5) uncached throughput with 2 clients against 1 (bench/uncached_stages.py, every request
#       unique);
#   (6) rigs (face, ARKit names; avatar) with compression=meshopt against glTF-Transform's
#       `gltf-transform meshopt` (npm @gltf-transform/cli) on the same plain rig, bytes, both
#       checked by the Khronos validator;
#   (7) how cost grows: solve, encode, build, reply time and bytes at 5 resolutions (2k to 300k
#       vertices; a server of its own with --work-mb 256), the avatar and the face rig.
# Needs: wrk, nginx, draco_encoder/draco_transcoder, gltfpack, hyperfine (scripts/packages.d/bench.txt),
# node_modules (npm ci: gltf-transform, gltf-validator) for (6).
#   bench/side_by_side.sh [BUILD_DIR]     env: DURATION=10 CONNECTIONS=16 WRK_THREADS=2 ROUNDS=3
#                                              SERVER_ARGS="..." (extra pdeface-server flags)
#                                              PARTS=1234567 (the parts to run: PARTS=1 for (1) alone)
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=bench/server_lib.sh
source bench/server_lib.sh  # ready_port, listen_port
build=${1:-build}
server_bin=$build/server/pdeface-server
loadtest=$build/clients/loadtest/pdeface-loadtest
probe=$build/bench/pdeface_encode_probe
cli=$build/cli/pdeface
duration=${DURATION:-10}
conns=${CONNECTIONS:-16}
wrk_threads=${WRK_THREADS:-2}
rounds=${ROUNDS:-3}
parts=${PARTS:-1234567}
[[ $parts =~ ^[1-7]+$ ]] || { echo "side_by_side: PARTS is a string of part numbers 1-7, e.g. PARTS=1 or PARTS=24"; exit 2; }
part() { [[ $parts == *$1* ]]; }
# The sample face: two AUs, the shape of the unique requests of pdeface-loadtest.
aus_query="AU6:0.5,AU12:0.5"
probe_aus=(--au AU6=0.5 --au AU12=0.5)

tools=(curl python3) bins=("$server_bin")
part 1 && tools+=(wrk nginx)
part 2 && bins+=("$loadtest" "$probe")
part 3 && tools+=(draco_encoder gltfpack hyperfine) && bins+=("$probe" "$cli")
part 4 && bins+=("$loadtest")
part 6 && { [ -x node_modules/.bin/gltf-transform ] || { echo "side_by_side: npm ci first (node_modules/.bin/gltf-transform)"; exit 2; }; }
for t in "${tools[@]}"; do
  command -v "$t" > /dev/null || [ -x "/usr/sbin/$t" ] || { echo "side_by_side: $t is missing (scripts/packages.d/bench.txt)"; exit 2; }
done
for b in "${bins[@]}"; do [ -x "$b" ] || { echo "side_by_side: build $b first"; exit 2; }; done
nginx_bin=$(command -v nginx || echo /usr/sbin/nginx)

work=$(mktemp -d /tmp/pdeface-sbs.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2> /dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2> /dev/null || true; done
}
trap cleanup EXIT

ratio() { python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); print(f'{a / b:.3f}' if b else 'nan')" "$1" "$2"; }
median() { python3 -c 'import sys, statistics; print(statistics.median(float(x) for x in sys.argv[1:]))' "$@"; }
verdict() { python3 -c "import sys; v, op, t = float(sys.argv[1]), sys.argv[2], float(sys.argv[3]); print('met' if (v >= t if op == '>=' else v <= t) else 'MISSED')" "$1" "$2" "$3"; }
get() { sed -n "s/^$1 //p" "$2" | head -n 1; }
# wrk's "Requests/sec" line.
wrk_rps() { wrk -t "$wrk_threads" -c "$conns" -d "${duration}s" --latency "$1" > "$2" 2>&1; sed -n 's/^Requests\/sec: *//p' "$2"; }
# CPU seconds (user + system) used so far by the processes given and their children (nginx's
# workers), from /proc.
cpu_seconds() {
  python3 - "$@" << 'EOF'
import os, sys
roots = {int(p) for p in sys.argv[1:]}
total = 0
for d in os.listdir("/proc"):
    if not d.isdigit():
        continue
    try:
        f = open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()
    except OSError:
        continue
    if int(d) in roots or int(f[1]) in roots:  # f[1]: the parent's pid
        total += int(f[11]) + int(f[12])         # utime, stime (fields 14 and 15)
print(total / os.sysconf("SC_CLK_TCK"))
EOF
}
# CPU microseconds per request of one wrk round: CPU seconds before, after, wrk output file.
us_per_request() {
  python3 -c "import sys, re; n = int(re.search(r'(\d+) requests in', open(sys.argv[3]).read()).group(1)); print(f'{1e6 * (float(sys.argv[2]) - float(sys.argv[1])) / n:.1f}')" "$@"
}

echo "== machine: $(nproc) cores, $(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -n 1), $(date -u +%Y-%m-%dT%H:%MZ), load average $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== work dir $work; parts $parts; commit $(git rev-parse --short HEAD 2> /dev/null || echo '?')$(git diff --quiet HEAD -- 2> /dev/null || echo ' (with uncommitted changes)')"

# --- the server ---------------------------------------------------------------------------------
: > "$work/server.log"
# shellcheck disable=SC2086
"$server_bin" --bind 127.0.0.1 --port 0 ${SERVER_ARGS:-} > "$work/access.log" 2> "$work/server.log" &
server_pid=$!
pids+=("$server_pid")
port=$(ready_port "$work/server.log") || exit 1
model=$(curl -s "http://127.0.0.1:$port/v1/models" | python3 -c 'import json, sys; print(json.load(sys.stdin)["default"])')
echo "== pdeface-server pid $server_pid on port $port, model $model, flags: ${SERVER_ARGS:-(defaults)}"
face_url="http://127.0.0.1:$port/v1/face?aus=$aus_query&format=glb&compression=draco"
curl -s -o "$work/face.glb" "$face_url"   # the bytes nginx will serve; also warms our cache
curl -s -o "$work/face2.glb" -D "$work/face.headers" "$face_url"
cmp -s "$work/face.glb" "$work/face2.glb" || { echo "side_by_side: two replies to one request differ"; exit 1; }
grep -qi '^x-cache: hit' "$work/face.headers" || echo "   (note: the second reply was not marked X-Cache: hit)"

# --- (1) cached replies against nginx static -----------------------------------------------------
if part 1; then
nport=$(listen_port)
mkdir -p "$work/nginx/www/v1" "$work/nginx/tmp"
cp "$work/face.glb" "$work/nginx/www/face.glb"
cat > "$work/nginx/nginx.conf" << EOF
worker_processes auto;
daemon off;
pid $work/nginx/nginx.pid;
error_log $work/nginx/error.log warn;
events { worker_connections 1024; }
http {
  access_log $work/nginx/access.log;
  client_body_temp_path $work/nginx/tmp/body;
  proxy_temp_path $work/nginx/tmp/proxy;
  fastcgi_temp_path $work/nginx/tmp/fastcgi;
  uwsgi_temp_path $work/nginx/tmp/uwsgi;
  scgi_temp_path $work/nginx/tmp/scgi;
  sendfile on;
  server {
    listen 127.0.0.1:$nport;
    root $work/nginx/www;
    location = /face.glb { default_type model/gltf-binary; }
  }
}
EOF
chmod -R a+rX "$work"
"$nginx_bin" -c "$work/nginx/nginx.conf" -e "$work/nginx/error.log" &
nginx_pid=$!
pids+=("$nginx_pid")
for _ in $(seq 100); do curl -sf -o "$work/nginx.glb" "http://127.0.0.1:$nport/face.glb" && break; sleep 0.1; done
cmp -s "$work/face.glb" "$work/nginx.glb" || { echo "side_by_side: nginx does not serve the same bytes"; cat "$work/nginx/error.log"; exit 1; }
glb_bytes=$(stat -c %s "$work/face.glb")
echo "== (1) cached: wrk -t $wrk_threads -c $conns -d ${duration}s, $rounds interleaved rounds, the same $glb_bytes-byte glb"
ours=() theirs=()
for r in $(seq "$rounds"); do
  c0=$(cpu_seconds "$server_pid")
  ours+=("$(wrk_rps "$face_url" "$work/wrk-ours-$r.txt")")
  c1=$(cpu_seconds "$server_pid")
  n0=$(cpu_seconds "$nginx_pid")
  theirs+=("$(wrk_rps "http://127.0.0.1:$nport/face.glb" "$work/wrk-nginx-$r.txt")")
  n1=$(cpu_seconds "$nginx_pid")
  echo "   round $r: pdeface ${ours[-1]} req/s (p50 $(sed -n 's/^ *50% *//p' "$work/wrk-ours-$r.txt"), $(us_per_request "$c0" "$c1" "$work/wrk-ours-$r.txt") us CPU/request)," \
       "nginx ${theirs[-1]} req/s (p50 $(sed -n 's/^ *50% *//p' "$work/wrk-nginx-$r.txt"), $(us_per_request "$n0" "$n1" "$work/wrk-nginx-$r.txt") us CPU/request)"
done
cached_ours=$(median "${ours[@]}")
cached_nginx=$(median "${theirs[@]}")
cached_ratio=$(ratio "$cached_ours" "$cached_nginx")
grep -h "Non-2xx\|Socket errors" "$work"/wrk-*.txt || true
fi

# --- (2) uncached p50 against the Draco encode alone -----------------------------------------------
if part 2; then
echo "== (2) uncached: one client, every request unique (300 requests), against encode_draco of the same mesh"
"$probe" "${probe_aus[@]}" --out-dir "$work/probe1" > "$work/probe1.txt"
"$loadtest" --port "$port" --threads 1 --requests 300 --repeat-fraction 0 --post-fraction 0.5 --no-claims --quiet > "$work/uncached.txt"
"$probe" "${probe_aus[@]}" --out-dir "$work/probe2" > "$work/probe2.txt"
encode_ms=$(python3 -c "import sys; print((float(sys.argv[1]) + float(sys.argv[2])) / 2000)" "$(get ours_encode_us "$work/probe1.txt")" "$(get ours_encode_us "$work/probe2.txt")")
fast_ms=$(python3 -c "import sys; print((float(sys.argv[1]) + float(sys.argv[2])) / 2000)" "$(get fast_path_us "$work/probe1.txt")" "$(get fast_path_us "$work/probe2.txt")")
ref_ms=$(python3 -c "import sys; print((float(sys.argv[1]) + float(sys.argv[2])) / 2000)" "$(get ref_same_mesh_encode_us "$work/probe1.txt")" "$(get ref_same_mesh_encode_us "$work/probe2.txt")")
uncached_p50=$(get "result unique_p50_ms" "$work/uncached.txt")
goal_ratio=$(python3 -c "import sys; a, b, c = map(float, sys.argv[1:]); print(f'{a / (1.1 * (b + c)):.3f}')" "$uncached_p50" "$ref_ms" "$fast_ms")
uncached_ratio=$(ratio "$uncached_p50" "$encode_ms")
grep -E '^(load|latency)' "$work/uncached.txt" | sed 's/^/   /'
overhead_ms=$(python3 -c "import sys; print(f'{float(sys.argv[1]) - float(sys.argv[2]):.3f}')" "$uncached_p50" "$encode_ms")
# The same requests against the server's own Draco encode of each reply (Server-Timing), taken
# at the same moment as the latency: immune to the load changing between probe and loadtest.
built_ratio=$(get "result built_p50_over_encode" "$work/uncached.txt" || true)
echo "   encode_draco alone: $encode_ms ms (median, mean of before/after); Google's Encoder alone on the same floats $ref_ms ms; fast path + build_mesh $fast_ms ms"
echo "   overhead (uncached p50 - encode): $overhead_ms ms"
fi

# --- (3) our Draco against Google's tools and gltfpack ---------------------------------------------
if part 3; then
echo "== (3) the same mesh through Google's draco tools and gltfpack (qp 14, qn 10, qt 12; our speed 7 = -cl 3,"
echo "   with geometric normal prediction, which Draco's tools use only at -cl 7 and up)"
p=$work/probe1
[ -f "$p.txt" ] || "$probe" "${probe_aus[@]}" --out-dir "$p" > "$p.txt"
draco_encoder -i "$p/face.obj" -o "$work/ref.drc" -qp 14 -qn 10 -qt 12 -cl 3 > "$work/draco_encoder.txt" 2>&1
draco_encoder -i "$p/face.obj" -o "$work/ref-cl7.drc" -qp 14 -qn 10 -qt 12 > "$work/draco_encoder7.txt" 2>&1
ref_drc=$(stat -c %s "$work/ref.drc")
ref_drc7=$(stat -c %s "$work/ref-cl7.drc")
ref_cli_ms=$(sed -n 's/.*(\([0-9]*\) ms to encode).*/\1/p' "$work/draco_encoder.txt")
if command -v draco_transcoder > /dev/null; then
  draco_transcoder -i "$p/plain.glb" -o "$work/transcoded.glb" -qp 14 -qn 10 -qt 12 > /dev/null 2>&1
  transcoded=$(stat -c %s "$work/transcoded.glb")
else
  transcoded=
  echo "   draco_transcoder is not in this Debian build"
fi
gltfpack -i "$p/plain.glb" -o "$work/gltfpack.glb" -cc -vp 14 > /dev/null 2>&1
gltfpack_bytes=$(stat -c %s "$work/gltfpack.glb")
ours_drc=$(get ours_drc_bytes "$p.txt")
ours_glb=$(get ours_glb_bytes "$p.txt")
ref_inproc=$(get ref_drc_bytes "$p.txt")
ours_enc_us=$(get ours_encode_us "$p.txt")
ref_enc_us=$(get ref_encode_us "$p.txt")
echo "   Draco bitstream: ours $ours_drc B, Google's Encoder in-process on draco's OBJ reading at our settings $ref_inproc B (ratio $(ratio "$ours_drc" "$ref_inproc")), draco_encoder -cl 3 $ref_drc B (ratio $(ratio "$ours_drc" "$ref_drc")), draco_encoder default -cl 7 $ref_drc7 B (ratio $(ratio "$ours_drc" "$ref_drc7"))"
[ -n "$transcoded" ] && echo "   glb: ours $ours_glb B, draco_transcoder $transcoded B (ratio $(ratio "$ours_glb" "$transcoded")), gltfpack -cc -vp 14 $gltfpack_bytes B (ratio $(ratio "$ours_glb" "$gltfpack_bytes")), plain $(get plain_glb_bytes "$p.txt") B, OBJ $(get obj_bytes "$p.txt") B"
echo "   encode time in-process: ours $ours_enc_us us, Google's Encoder on the OBJ-read mesh $ref_enc_us us (ratio $(ratio "$ours_enc_us" "$ref_enc_us")); draco_encoder reports ${ref_cli_ms} ms"
model_file=models/ict-hifi.pdef
[ -f "$model_file" ] || { model_file=$work/model.pdef; "$build/tests/pdeface_make_test_model" "$model_file"; }
cmds=(-n "pdeface synth (load model, solve, Draco glb)" "$cli synth --model $model_file --au AU6=0.5 --au AU12=0.5 --out $work/cli.glb"
      -n "draco_encoder (OBJ -> drc)" "draco_encoder -i $p/face.obj -o $work/h.drc -qp 14 -qn 10 -qt 12 -cl 3")
[ -n "$transcoded" ] && cmds+=(-n "draco_transcoder (glb -> Draco glb)" "draco_transcoder -i $p/plain.glb -o $work/h.glb -qp 14 -qn 10 -qt 12")
cmds+=(-n "gltfpack -cc -vp 14 (glb -> meshopt glb)" "gltfpack -i $p/plain.glb -o $work/g.glb -cc -vp 14")
hyperfine -N --warmup 3 --min-runs 15 --export-json "$work/hyperfine.json" "${cmds[@]}" > "$work/hyperfine.txt" 2>&1 || true
python3 - "$work/hyperfine.json" << 'EOF' || echo "   (hyperfine failed: see $work/hyperfine.txt)"
import json, sys
r = json.load(open(sys.argv[1]))["results"]
base = r[0]["mean"]
for x in r:
    print(f"   whole command: {x['command']:<45} {1000 * x['mean']:7.2f} ms +- {1000 * x['stddev']:.2f}  ({x['mean'] / base:.2f}x ours)")
EOF
fi

# --- (4) storage claims and resident memory --------------------------------------------------------
if part 4; then
echo "== (4) storage claims (pdeface-loadtest) and resident memory after filling the default cache"
"$loadtest" --port "$port" --threads 2 --requests 1500 --repeat-fraction 0.2 --quiet --targets-advisory > "$work/claims.txt" || echo "   pdeface-loadtest FAILED (see $work/claims.txt)"
grep -E '^(load|latency|claims)' "$work/claims.txt" | sed 's/^/   /'
rss_kb=$(sed -n 's/^VmRSS:\s*\([0-9]*\) kB/\1/p' "/proc/$server_pid/status")
hwm_kb=$(sed -n 's/^VmHWM:\s*\([0-9]*\) kB/\1/p' "/proc/$server_pid/status")
cache_line=$(curl -s "http://127.0.0.1:$port/metrics" | grep -E '^pdeface_cache_(bytes|entries)' | tr '\n' ' ' || true)
echo "   server VmRSS $((rss_kb / 1024)) MiB, peak VmHWM $((hwm_kb / 1024)) MiB; $cache_line"
fi


# --- (5) uncached throughput, 2 clients against 1 ---------------------------------------------------
if part 5; then
echo "== (5) uncached throughput: bench/uncached_stages.py, 150 unique requests per client, 1 then 2 clients"
python3 bench/uncached_stages.py --port "$port" --requests 150 --clients 1 --seed 11 > "$work/one.txt"
python3 bench/uncached_stages.py --port "$port" --requests 150 --clients 2 --seed 12 > "$work/two.txt"
one_rps=$(get replies_per_s "$work/one.txt")
two_rps=$(get replies_per_s "$work/two.txt")
two_ratio=$(ratio "$two_rps" "$one_rps")
echo "   1 client $one_rps replies/s (p50 $(get latency_ms "$work/one.txt") ms), 2 clients $two_rps replies/s (p50 $(get latency_ms "$work/two.txt") ms)"
fi

# --- (6) rigs against gltf-transform meshopt ---------------------------------------------------------
if part 6; then
echo "== (6) rigs, compression=meshopt against gltf-transform meshopt (glTF-Transform $(node_modules/.bin/gltf-transform --version 2> /dev/null | tail -n 1)) on the same plain rig"
rig_ratios=()
for kind in face avatar; do
  q="names=arkit"
  [ "$kind" = avatar ] && q="$q&part=avatar"
  curl -s -o "$work/rig-$kind-none.glb" "http://127.0.0.1:$port/v1/rig?$q&compression=none"
  curl -s -o "$work/rig-$kind-ours.glb" "http://127.0.0.1:$port/v1/rig?$q&compression=meshopt"
  node_modules/.bin/gltf-transform meshopt "$work/rig-$kind-none.glb" "$work/rig-$kind-gt.glb" > "$work/gt-$kind.txt" 2>&1
  plain=$(stat -c %s "$work/rig-$kind-none.glb") ours_b=$(stat -c %s "$work/rig-$kind-ours.glb") gt=$(stat -c %s "$work/rig-$kind-gt.glb")
  rig_ratios+=("$(ratio "$ours_b" "$gt")")
  echo "   $kind rig: plain $plain B, ours (meshopt) $ours_b B, gltf-transform meshopt $gt B: ours / theirs ${rig_ratios[-1]}"
done
node tests/js/validate_gltf.mjs "$work"/rig-*-ours.glb "$work"/rig-*-gt.glb 2>&1 | sed 's/^/   validator: /'
face_rig_ratio=${rig_ratios[0]}
avatar_rig_ratio=${rig_ratios[1]}
fi

# --- (7) how cost grows ------------------------------------------------------------------------------
if part 7; then
echo "== (7) cost growth: one client, 15 unique requests per row (medians), a server with --work-mb 256"
: > "$work/server7.log"
"$server_bin" --bind 127.0.0.1 --port 0 --work-mb 256 > /dev/null 2> "$work/server7.log" &
pids+=("$!")
port7=$(ready_port "$work/server7.log") || exit 1
printf '   %-22s %9s %9s %9s %9s %9s %10s %12s\n' "mesh" vertices solve_ms encode_ms build_ms reply_ms bytes "build_us/vtx"
for res in 2x61 6x73 12x73 24x146 40x512 avatar; do
  if [ "$res" = avatar ]; then q="&part=avatar" label="avatar (default grid)"; else q="&u_per_patch=${res%x*}&v_samples=${res#*x}" label="face $res"; fi
  python3 bench/uncached_stages.py --port "$port7" --requests 15 --seed 21 --query "$q" > "$work/grow-$res.txt"
  v=$(get vertices "$work/grow-$res.txt")
  printf '   %-22s %9s %9s %9s %9s %9s %10s %12s\n' "$label" "$v" "$(get solve_ms "$work/grow-$res.txt")" "$(get encode_ms "$work/grow-$res.txt")" \
    "$(get build_ms "$work/grow-$res.txt")" "$(get latency_ms "$work/grow-$res.txt")" "$(get bytes "$work/grow-$res.txt")" \
    "$(python3 -c "import sys; print(f'{1000 * float(sys.argv[1]) / float(sys.argv[2]):.3f}')" "$(get build_ms "$work/grow-$res.txt")" "$v")"
done
for kind in face avatar; do
  q="names=arkit&compression=meshopt"
  [ "$kind" = avatar ] && q="$q&part=avatar"
  t=$(curl -s -o "$work/grow-rig-$kind.glb" -D "$work/grow-rig-$kind.h" -w '%{time_total}' "http://127.0.0.1:$port7/v1/rig?$q")
  build=$(sed -n 's/.*build;dur=\([0-9.]*\).*/\1/p' "$work/grow-rig-$kind.h")
  v=$(sed -n 's/^X-Vertex-Count: *\([0-9]*\).*/\1/ip' "$work/grow-rig-$kind.h" | tr -d '\r')
  printf '   %-22s %9s %9s %9s %9s %9s %10s %12s\n' "$kind rig (52 ARKit)" "$v" "-" "-" "$build" "$(python3 -c "print(f'{1000 * $t:.1f}')")" \
    "$(stat -c %s "$work/grow-rig-$kind.glb")" "$(python3 -c "import sys; print(f'{1000 * float(sys.argv[1]) / float(sys.argv[2]):.3f}')" "$build" "$v")"
done
fi

# --- summary ---------------------------------------------------------------------------------------
row() { printf '   %-62s %-10s %-10s %s\n' "$1" "$2 $3" "$4" "$(verdict "$4" "$2" "$3")"; }
echo
echo "== summary (target, reached, verdict)"
part 1 && row "cached throughput / nginx static" '>=' 1.0 "$cached_ratio"
part 2 && row "uncached p50 / 1.1 x (Google's encode + our solve)" '<=' 1.0 "$goal_ratio"
part 2 && row "uncached p50 / Draco encode of the same mesh (probe)" '<=' 1.25 "$uncached_ratio"
part 2 && [ -n "$built_ratio" ] && row "uncached p50 / server's own encode (Server-Timing)" '<=' 1.25 "$built_ratio"
part 5 && row "uncached throughput, 2 clients / 1 client" '>=' 1.8 "$two_ratio"
part 6 && row "face rig bytes / gltf-transform meshopt's" '<=' 1.05 "$face_rig_ratio"
part 6 && row "avatar rig bytes / gltf-transform meshopt's" '<=' 1.05 "$avatar_rig_ratio"
if part 3; then
  row "Draco bytes / Google's Encoder's (same settings, in-process)" '<=' 1.05 "$(ratio "$ours_drc" "$ref_inproc")"
  row "Draco bytes / draco_encoder's default -cl 7" '<=' 1.05 "$(ratio "$ours_drc" "$ref_drc7")"
  [ -n "$transcoded" ] && row "Draco glb bytes / draco_transcoder's glb" '<=' 1.05 "$(ratio "$ours_glb" "$transcoded")"
fi
if part 4; then
  paste <(sed -n 's/^result model //p' "$work/claims.txt") <(sed -n 's/^result model_per_faces //p' "$work/claims.txt") \
    <(sed -n 's/^result neutral_per_face //p' "$work/claims.txt") | while read -r m mp np; do
    row "$m: whole model / its faces as uncompressed glb" '<=' 0.01 "$mp"
    row "$m: neutral part / one uncompressed face" '<=' 0.02 "$np"
  done
  row "server peak resident memory, MiB (default cache, filled)" '<=' 64 "$(python3 -c "print($hwm_kb / 1024)")"
fi
raw=()
part 1 && raw+=("cached $cached_ours vs nginx $cached_nginx req/s")
part 2 && raw+=("uncached p50 $uncached_p50 ms vs encode $encode_ms ms (overhead $overhead_ms ms)")
printf '   raw: %s\n' "$(IFS=';'; echo "${raw[*]}" | sed 's/;/; /g')"
echo "== logs and outputs kept in $work"
