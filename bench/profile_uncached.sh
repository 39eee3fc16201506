#!/usr/bin/env bash
# Where an uncached /v1/face reply's time goes (the sample face of bench/side_by_side.sh, every
# request unique so every one is solved and encoded), in three views of the same server:
#   (1) stage times: bench/uncached_stages.py's medians of the Server-Timing stages (solve,
#       Draco encode, glb writing) and of what is left to HTTP, over REQUESTS replies;
#   (2) page faults and CPU per reply (from /proc, over the same replies): a first touch of a
#       fresh page costs microseconds on a virtual machine, and a build that gets its buffers
#       from new mappings pays it on every page;
#   (3) CPU samples (perf record --call-graph dwarf over another REQUESTS replies): the share
#       of each stage's functions (inclusive), page faults by the stage that takes them, and the
#       top user-space and kernel frames (self time).
# perf slows the server; read its shares, not its rates. Needs perf (scripts/packages.d/bench.txt).
#   bench/profile_uncached.sh [BUILD_DIR]   env: REQUESTS=150  SERVER_ARGS="..."  SERVER_ENV="K=V ..."
#                                                QUERY="&part=avatar" (appended to each request)
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=bench/server_lib.sh
source bench/server_lib.sh
server_bin=${1:-build}/server/pdeface-server
requests=${REQUESTS:-150}
query=${QUERY:-}
profile_setup profile_uncached "$server_bin" /tmp/pdeface-uprof perf curl python3
# shellcheck disable=SC2086
env ${SERVER_ENV:-} "$server_bin" --bind 127.0.0.1 --port 0 --web-root '' ${SERVER_ARGS:-} > /dev/null 2> "$work/server.log" &
server_pid=$!
port=$(ready_port "$work/server.log" "$server_pid") || exit 1
stat_field() { awk -v f="$1" '{ print $f }' "/proc/$server_pid/stat"; }  # 10 minflt, 14 utime, 15 stime
python3 bench/uncached_stages.py --port "$port" --requests 20 --seed 900 --query "$query" > /dev/null  # warm-up

# (1) and (2)
f0=$(stat_field 10) u0=$(stat_field 14) s0=$(stat_field 15)
python3 bench/uncached_stages.py --port "$port" --requests "$requests" --seed 1 --query "$query" > "$work/stages.txt"
f1=$(stat_field 10) u1=$(stat_field 14) s1=$(stat_field 15)
echo "== (1) stage medians over $requests uncached replies, one client (ms; Server-Timing, then the client's clock)"
sed 's/^/   /' "$work/stages.txt"
echo "== (2) per reply: $(( (f1 - f0) / requests )) minor page faults;" \
     "CPU $(python3 -c "import os; t = os.sysconf('SC_CLK_TCK'); print(f'user {1000 * ($u1 - $u0) / t / $requests:.2f} ms, system {1000 * ($s1 - $s0) / t / $requests:.2f} ms')")"

# (3)
python3 bench/uncached_stages.py --port "$port" --requests "$requests" --seed 2 --query "$query" > /dev/null &
driver=$!
sleep 0.3
perf record -q -F 1999 --call-graph dwarf,32768 -p "$server_pid" -o "$work/perf.data" -- sleep 600 > /dev/null 2>&1 &
perf_pid=$!
wait "$driver"
kill -INT "$perf_pid"
wait "$perf_pid" 2> /dev/null || true
perf script -i "$work/perf.data" --no-demangle -F tid,ip,sym,dso 2> /dev/null | c++filt > "$work/stacks.txt" || true
python3 - "$work/stacks.txt" << 'EOF'
import collections, re, sys
# perf script: a header line per sample, then its frames (innermost first), a blank line after.
samples, cur = [], []
for line in open(sys.argv[1], errors="replace"):
    if not line.strip():
        if cur:
            samples.append(cur)
        cur = []
        continue
    if line[0] not in " \t":
        cur = []
        continue
    m = re.match(r"\s*[0-9a-f]+\s+(.*?)\s+\((.*)\)\s*$", line)
    if m:
        cur.append((m.group(1), m.group(2)))
if cur:
    samples.append(cur)
total = len(samples)
if not total:
    sys.exit("   no samples (perf_event_paranoid?)")
# Stages, innermost match wins: each sample is charged to the first stage found going outwards.
stages = [
    ("Draco: draco::Encoder (EncodeMeshToBuffer)", r"draco::(Encoder|ExpertEncoder|EncoderBase)::Encode|draco::MeshEncoder::Encode|draco::PointCloudEncoder::Encode"),
    ("Draco: our draco::Mesh set-up (encode_draco)", r"pdeface::encode_draco"),
    ("glb / glTF writing (write_gltf, encode_face)", r"pdeface::write_gltf|pdeface::(\w+::)*encode_face|pdeface::(\w+::)*pack_glb"),
    ("mesh (build_mesh)", r"pdeface::build_mesh"),
    ("solve (solve_face, FaceBasis::evaluate)", r"pdeface::solve_face|pdeface::FaceBasis::"),
    ("request parsing, prepare, ETag", r"pdeface::server::FaceService::prepare|sha256|pdeface::server::parse_"),
    ("memory trimmer (malloc_trim, its own thread)", r"MemoryTrimmer|malloc_trim"),
    ("HTTP (httplib, routes, sending)", r"httplib::|pdeface::server::(\w+::)*(send_|handle_|Http)"),
]
charged = collections.Counter()
kernel = collections.Counter()  # the innermost frame is the kernel's
vm = collections.Counter()      # ... inside a page fault, mmap, munmap, brk or madvise
for s in samples:
    names = [f for f, _ in s]
    stage = "other"
    for label, rx in stages:
        if any(re.search(rx, n) for n in names):
            stage = label
            break
    charged[stage] += 1
    if s[0][1].startswith("[kernel"):
        kernel[stage] += 1
        if any(re.search(r"exc_page_fault|sys_munmap|sys_mmap|sys_brk|sys_madvise", n) for n in names):
            vm[stage] += 1
print(f"== (3) CPU samples: {total} (perf record -F 1999 --call-graph dwarf); by stage (inclusive), with the part")
print("   of each in the kernel, and of that in page faults and (un)mapping memory (mmap, munmap, brk, madvise)")
for label, n in charged.most_common():
    print(f"   {label:<48} {100 * n / total:5.1f} %   kernel {100 * kernel[label] / total:5.1f} %   memory mapping {100 * vm[label] / total:5.1f} %")
selfs = collections.Counter(s[0][0] + ("  [k]" if s[0][1].startswith("[kernel") else "") for s in samples if s)
print("   top frames (self):")
for name, n in selfs.most_common(18):
    print(f"   {100 * n / total:5.1f} %  {name[:110]}")
EOF
echo "== outputs kept in $work (perf report -i $work/perf.data)"
