#!/usr/bin/env bash
# The avatar through the real pdeface-server and CLI on the bundled ict-hifi model
# and its companion file models/ict-hifi.avatar: `part=avatar` on GET /v1/face and POST
# /v1/synthesize gives the bytes `pdeface synth --part avatar` writes; bad values are a 400
# naming "part"; the face stays the default; /v1/storage lists the avatar's bytes beside the
# .pdef's; every avatar glb and glTF passes the Khronos validator with 0 errors. Avatar rigs and
# animations (part=avatar on GET /v1/rig, POST /v1/animate, `pdeface rig|animate --part avatar`):
# the same bytes from both, one mesh per part each with the targets that move it, gaze on the
# eyes; the face rig stays the default; part=avatar for a model without an avatar is a 404.
# Seen from the front, the served eyes show a pupil within an iris within the sclera
# (tests/server/eyes_in_gltf.py).
. "$(dirname "$0")/../support/server_script.sh"  # out, root, start_server, stop_server, check
model=$root/models/ict-hifi.pdef
start_server --model "$model" --model "$root/models/ict-thesis.pdef"
same() {  # name, query, CLI arguments...
  local name=$1 query=$2; shift 2
  curl -sS -f -o "$out/$name.server" "$base/v1/face?$query"
  "$PDEFACE" synth --model "$model" "$@" --out "$out/$name.cli" 2> /dev/null
  check "$name: the CLI's $(wc -c < "$out/$name.cli") bytes are the server's" cmp -s "$out/$name.server" "$out/$name.cli"
}
same avatar-draco-glb "part=avatar&aus=AU27:1" --part avatar --au AU27=1
same avatar-plain-glb "part=avatar&expression=happy&compression=none" --part avatar --expression happy --no-draco
same avatar-gltf "part=avatar&aus=L12:C&format=gltf&u_per_patch=6&v_samples=37" --part avatar --au L12=C --format gltf \
  --u-per-patch 6 --v-samples 37
same face-default "aus=AU27:1" --au AU27=1
curl -sS -f -o "$out/post.glb" -H 'Content-Type: application/json' -d '{"part": "avatar", "aus": {"AU27": 1}}' \
  "$base/v1/synthesize"
check "POST part avatar = GET part avatar" cmp -s "$out/post.glb" "$out/avatar-draco-glb.server"
check "the avatar is not the face" bash -c "! cmp -s '$out/avatar-draco-glb.server' '$out/face-default.server'"
meshes() { python3 -c '
import json, struct, sys
b = open(sys.argv[1], "rb").read()
n = struct.unpack_from("<I", b, 12)[0]
print(" ".join(m["name"] for m in json.loads(b[20:20 + n])["meshes"]))' "$1"; }
names=$(meshes "$out/avatar-draco-glb.server")
echo "avatar meshes: $names"
for part in face head teeth gums_tongue mouth_socket eyeball_left eyeball_right iris_left iris_right pupil_left pupil_right; do
  check "the avatar has $part" grep -qw "$part" <<< "$names"
done
check "the face alone is one mesh" test "$(meshes "$out/face-default.server")" = pdeface
status_field() {  # query -> "status field"
  curl -sS -o "$out/error.json" -w '%{http_code}' "$base/v1/face?$1" > "$out/status"
  echo "$(cat "$out/status") $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["error"]["field"])' "$out/error.json")"
}
check "part=hat is a 400 naming part" test "$(status_field 'part=hat')" = "400 part"
check "part=avatar&format=obj is a 400 naming part" test "$(status_field 'part=avatar&format=obj')" = "400 part"
code=$(curl -sS -o "$out/error.json" -w '%{http_code}' -H 'Content-Type: application/json' -d '{"part": 3}' "$base/v1/synthesize")
check "a part that is not a string is a 400" test "$code" = 400
curl -sS -f -o "$out/storage.json" "$base/v1/storage"
python3 - "$out/storage.json" <<'PY' || fails=$((fails + 1))
import json, sys
m = json.load(open(sys.argv[1]))["models"][0]
a = m["avatar"]
assert a and a["file_bytes"] > 0 and a["draco_glb_bytes"] > m["face"]["draco_glb_bytes"], a
print(f"ok: /v1/storage: pdef {m['pdef_file_bytes']} B, avatar file {a['file_bytes']} B, "
      f"happy face Draco glb {m['face']['draco_glb_bytes']} B, happy avatar Draco glb {a['draco_glb_bytes']} B")
PY
# The companion file for clients that assemble the avatar themselves (the page's local mode):
# the file's own bytes, its SHA-256 as the ETag (also in /v1/models/{id}), 304 on revalidation,
# a 404 naming the model for a model without one.
curl -sS -f -D "$out/avatar-file.headers" -o "$out/avatar-file" "$base/v1/models/ict-hifi/avatar"
check "GET /v1/models/ict-hifi/avatar is models/ict-hifi.avatar byte for byte" cmp -s "$out/avatar-file" "$root/models/ict-hifi.avatar"
etag=$(tr -d '\r' < "$out/avatar-file.headers" | sed -n 's/^[Ee][Tt][Aa][Gg]: //p')
check "its ETag is the file's SHA-256" test "$etag" = "\"$(sha256sum "$root/models/ict-hifi.avatar" | cut -d' ' -f1)\""
check "it is application/octet-stream" grep -qi '^content-type: application/octet-stream' "$out/avatar-file.headers"
code=$(curl -sS -o /dev/null -w '%{http_code}' -H "If-None-Match: $etag" "$base/v1/models/ict-hifi/avatar")
check "If-None-Match gives 304" test "$code" = 304
curl -sS -f -o "$out/model.json" "$base/v1/models/ict-hifi"
check "/v1/models/ict-hifi names the avatar file, its bytes and SHA-256" python3 -c '
import json, sys
a = json.load(open(sys.argv[1]))["avatar"]
assert a["file"] == "/v1/models/ict-hifi/avatar" and a["file_bytes"] == int(sys.argv[2]) and "\"%s\"" % a["file_sha256"] == sys.argv[3], a
assert "head" in a["parts"] and "teeth" in a["parts"], a' "$out/model.json" "$(wc -c < "$root/models/ict-hifi.avatar")" "$etag"
code=$(curl -sS -o "$out/error.json" -w '%{http_code}' "$base/v1/models/nope/avatar")
check "an unknown model's avatar is a 404 naming id" test "$code $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["error"]["field"])' "$out/error.json")" = "404 id"
# Gaze (AU61-AU64, eyeLook*) turns the avatar's eyes; the face alone still refuses AU61.
same avatar-gaze "part=avatar&aus=AU61:0.5,eyeLookUpLeft:0.3,AU12:0.4" --part avatar --au AU61=0.5 \
  --au eyeLookUpLeft=0.3 --au AU12=0.4
check "gaze changes the avatar" bash -c "! cmp -s '$out/avatar-gaze.server' '$out/avatar-draco-glb.server'"
check "the face alone refuses AU61 (404 aus.AU61)" test "$(status_field 'aus=AU61:0.5')" = "404 aus.AU61"

# Avatar rigs and animations: the server's bytes are the CLI's.
rig_same() {  # name, query, CLI arguments...
  local name=$1 query=$2; shift 2
  curl -sS -f -o "$out/$name.server" "$base/v1/rig?$query"
  "$PDEFACE" rig --model "$model" "$@" --out "$out/$name.cli" 2> /dev/null
  check "$name: the CLI's $(wc -c < "$out/$name.cli") bytes are the server's" cmp -s "$out/$name.server" "$out/$name.cli"
}
rig_same avatar-rig "part=avatar" --part avatar
rig_same avatar-rig-arkit-meshopt "part=avatar&names=arkit&compression=meshopt&aus=AU27,AU61,mouthSmileLeft,eyeLookUpRight" \
  --part avatar --names arkit --compression meshopt --au AU27 --au AU61 --au mouthSmileLeft --au eyeLookUpRight
rig_same avatar-rig-gltf "part=avatar&format=gltf&u_per_patch=6&v_samples=37&normals=false&aus=AU27,L12,AU61" \
  --part avatar --format gltf --u-per-patch 6 --v-samples 37 --no-normals --au AU27 --au L12 --au AU61
rig_same face-rig "aus=AU27,L12" --au AU27 --au L12
cat > "$out/animate.json" <<'JSON'
{"part": "avatar", "keyframes": [{"t": 0, "expression": "neutral"}, {"t": 0.5, "aus": {"AU27": 1, "AU61": 0.8}},
 {"t": 1.2, "expression": "happy", "aus": {"eyeLookDownLeft": 0.5}}], "interpolation": "cubic",
 "resolution": {"u_per_patch": 6, "v_samples": 37}}
JSON
curl -sS -f -o "$out/avatar-anim.server" -H 'Content-Type: application/json' --data-binary "@$out/animate.json" \
  "$base/v1/animate"
python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); del j["part"], j["resolution"]; json.dump(j, open(sys.argv[2], "w"))' \
  "$out/animate.json" "$out/animate-cli.json"
"$PDEFACE" animate --model "$model" --part avatar --request "$out/animate-cli.json" --u-per-patch 6 --v-samples 37 \
  --out "$out/avatar-anim.cli" 2> /dev/null
check "avatar animation: the CLI's bytes are the server's" cmp -s "$out/avatar-anim.server" "$out/avatar-anim.cli"
python3 - "$out/avatar-rig.server" "$out/avatar-anim.server" "$out/face-rig.server" <<'PY' || fails=$((fails + 1))
import json, struct, sys
def doc(path):
    b = open(path, "rb").read()
    n = struct.unpack_from("<I", b, 12)[0]
    return json.loads(b[20:20 + n])
rig = doc(sys.argv[1])
names = {m["name"]: m.get("extras", {}).get("targetNames", []) for m in rig["meshes"]}
assert len(rig["meshes"]) == 13, list(names)
assert len(names["face"]) >= 58 and names["face"][0] == "AU1", names["face"][:3]  # gaze too where the lids follow the eyes
assert names["teeth"] == ["AU26", "AU27", "AU29", "L30", "R30"], names["teeth"]
for eye in ("eyeball_left", "iris_left", "pupil_left", "eyeball_right", "iris_right", "pupil_right"):
    assert names[eye] == ["AU61", "AU62", "AU63", "AU64"], (eye, names[eye])
assert "AU27" in names["head"] and "AU61" not in names["head"], names["head"]
assert rig["meshes"][0]["extras"]["pdeface"]["part"] == "avatar"
for m in rig["meshes"]:
    t = m["primitives"][0].get("targets", [])
    assert len(t) == len(m.get("weights", [])) == len(m.get("extras", {}).get("targetNames", [])), m["name"]
sparse = sum(1 for a in rig["accessors"] if "sparse" in a)
assert sparse > 100, sparse
anim = doc(sys.argv[2])
with_targets = [i for i, m in enumerate(anim["meshes"]) if m["primitives"][0].get("targets")]
chans = anim["animations"][0]["channels"]
assert sorted(c["target"]["node"] for c in chans) == with_targets, (chans, with_targets)
anames = {m["name"]: m.get("extras", {}).get("targetNames", []) for m in anim["meshes"]}
assert anames["iris_left"] == ["AU61", "L64"], anames["iris_left"]
assert anames["iris_right"] == ["AU61"], anames["iris_right"]
assert anames["pupil_left"] == ["AU61", "L64"], anames["pupil_left"]
face = doc(sys.argv[3])
assert len(face["meshes"]) == 1 and face["meshes"][0]["extras"]["targetNames"] == ["AU27", "L12"]
print(f"ok: avatar rig: 13 meshes, {sparse} sparse accessors, teeth {names['teeth']}, eyes gaze only; "
      f"animation: {len(chans)} channels")
PY
code=$(curl -sS -o "$out/error.json" -w '%{http_code}' "$base/v1/rig?part=avatar&model=ict-thesis")
check "a rig of part avatar for a model without one is a 404 naming part" \
  test "$code $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["error"]["field"])' "$out/error.json")" = "404 part"
code=$(curl -sS -o "$out/error.json" -w '%{http_code}' -H 'Content-Type: application/json' \
  -d '{"part": "hat", "preset": "thesis"}' "$base/v1/animate")
check "POST /v1/animate part hat is a 400" test "$code" = 400
check "the server kept serving" curl -sSf -o /dev/null "$base/readyz"
# From the front, the served eyes (mesh and rig at rest) show pupil, iris and sclera where a viewer expects them.
curl -sS -f -o "$out/avatar-neutral.gltf" "$base/v1/face?part=avatar&compression=none&format=gltf"
python3 "$root/tests/server/eyes_in_gltf.py" "$out/avatar-neutral.gltf" "$out/avatar-plain-glb.server" "$out/avatar-rig.server" || fails=$((fails + 1))
node "$root/tests/js/validate_gltf.mjs" "$out/avatar-draco-glb.server" "$out/avatar-plain-glb.server" \
  "$out/avatar-gltf.server" "$out/avatar-gaze.server" "$out/avatar-rig.server" "$out/avatar-rig-arkit-meshopt.server" \
  "$out/avatar-rig-gltf.server" "$out/avatar-anim.server" || fails=$((fails + 1))
stop_server
[ "$fails" = 0 ] || { echo "$fails check(s) failed"; exit 1; }
echo "all avatar checks passed"
