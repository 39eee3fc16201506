#!/usr/bin/env bash
# The bundled makehuman-facs model and its companion models/makehuman-facs.avatar (built from
# MakeHuman's base.obj helper groups) through the real pdeface-server: `part=avatar` on GET
# /v1/face (with FACSHuman's jaw drop, AU26) and GET /v1/rig give the bytes the CLI writes, hold
# the head, mouth, tongue, teeth, eyeballs, irises and pupils, and pass the Khronos validator
# with 0 errors; GET /v1/models/makehuman-facs/avatar is the file byte for byte; seen from the
# front, the served eyes show a pupil within an iris within the sclera (eyes_in_gltf.py).
. "$(dirname "$0")/../support/server_script.sh"  # out, root, start_server, stop_server, check
model=$root/models/makehuman-facs.pdef
start_server --model "$model"
curl -sS -f -o "$out/jaw.server" "$base/v1/face?part=avatar&aus=AU26:1"
"$PDEFACE" synth --model "$model" --part avatar --au AU26=1 --out "$out/jaw.cli" 2> /dev/null
check "part=avatar AU26: the CLI's $(wc -c < "$out/jaw.cli") bytes are the server's" cmp -s "$out/jaw.server" "$out/jaw.cli"
curl -sS -f -o "$out/happy.gltf" "$base/v1/face?part=avatar&expression=happy&compression=none&format=gltf"
curl -sS -f -o "$out/rig.server" "$base/v1/rig?part=avatar&names=arkit"
"$PDEFACE" rig --model "$model" --part avatar --names arkit --out "$out/rig.cli" 2> /dev/null
check "avatar rig: the CLI's $(wc -c < "$out/rig.cli") bytes are the server's" cmp -s "$out/rig.server" "$out/rig.cli"
curl -sS -f -o "$out/avatar-file" "$base/v1/models/makehuman-facs/avatar"
check "GET /v1/models/makehuman-facs/avatar is the bundled file" cmp -s "$out/avatar-file" "$root/models/makehuman-facs.avatar"
python3 - "$out/jaw.server" "$out/rig.server" <<'PY' || fails=$((fails + 1))
import json, struct, sys
def doc(path):
    b = open(path, "rb").read()
    n = struct.unpack_from("<I", b, 12)[0]
    return json.loads(b[20:20 + n])
names = [m["name"] for m in doc(sys.argv[1])["meshes"]]
want = ["face", "head", "mouth_socket", "gums_tongue", "teeth", "eyeball_left", "iris_left", "pupil_left",
        "eyeball_right", "iris_right", "pupil_right"]
assert names == want, names
rig = {m["name"]: m.get("extras", {}).get("targetNames", []) for m in doc(sys.argv[2])["meshes"]}
assert "jawOpen" in rig["teeth"] and "jawOpen" in rig["gums_tongue"], (rig["teeth"], rig["gums_tongue"])
assert "jawOpen" in rig["face"] and "eyeBlinkLeft" in rig["face"], rig["face"][:8]
print("ok: avatar meshes %s; teeth targets %s" % (" ".join(names), rig["teeth"]))
PY
# From the front, the served eyes (mesh and rig at rest) show pupil, iris and sclera where a viewer expects them.
curl -sS -f -o "$out/neutral.gltf" "$base/v1/face?part=avatar&compression=none&format=gltf"
python3 "$root/tests/server/eyes_in_gltf.py" "$out/neutral.gltf" "$out/happy.gltf" "$out/rig.server" || fails=$((fails + 1))
node "$root/tests/js/validate_gltf.mjs" "$out/jaw.server" "$out/happy.gltf" "$out/rig.server" || fails=$((fails + 1))
[ "$fails" = 0 ] || { echo "$fails check(s) failed"; exit 1; }
echo "all makehuman-facs avatar checks passed"
