#!/usr/bin/env bash
# A fit of the MakeHuman + FACSHuman data: a closed body mesh with helper
# geometry and no open holes, its face cut out by OBJ group and box, eyes and mouth opened by
# rim landmarks, shapes read from FACSHuman .target files. Small resolution (37 samples a curve,
# four AUs, report mesh 8 x 65) so it runs in well under a minute; the bounds it checks:
#   neutral source -> PDE RMS <= 0.6 mm, coverage >= 0.95, two split curves (eyes, mouth),
#   every AU's median motion error <= 0.35, the report refits the model byte for byte and
#   renders AU26 (the jaw drop) beside the scan.
# usage: makehuman_fit_test.sh SOURCE_DIR DATA_DIR WORK_DIR (PDEFACE = the binary). Exits 77
# (skipped) when DATA_DIR is absent.
set -euo pipefail
src=$1
data=$2
work=$3
[ -f "$data/base.obj.gz" ] && [ -f "$data/facshuman-targets.tar.gz" ] || { echo "no MakeHuman data at $data: skipped"; exit 77; }
rm -rf "$work" && mkdir -p "$work/data"
ln -s "$(cd "$data" && pwd)/base.obj.gz" "$work/data/base.obj.gz"
tar -xzf "$data/facshuman-targets.tar.gz" -C "$work/data"
python3 "$src/tests/fit/ci_config.py" "$src/models/makehuman-facs.config.json" "$work/ci.config.json" makehuman-ci \
  AU12,L12,AU26,AU45 '{"happy": ["AU12"]}' '{"happy": "06_Happy"}'
"$PDEFACE" fit --quiet --config "$work/ci.config.json" --data-dir "$work/data" --out "$work/ci.pdef"
"$PDEFACE" report --quiet --config "$work/ci.config.json" --data-dir "$work/data" --model "$work/ci.pdef" --out "$work/report"
"$PDEFACE" inspect "$work/ci.pdef" > "$work/inspect.txt"
"$PDEFACE" rig --model "$work/ci.pdef" --names arkit --u-per-patch 2 --v-samples 5 --out "$work/rig.glb" 2> /dev/null
python3 - "$work/report/report.json" "$work/inspect.txt" "$work/rig.glb" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
fails = []
rms = j["neutral"]["source_to_pde"]["rms_mm"]
cov = j["coverage"]["share_visible"]
print("neutral RMS %.3f mm (bound 0.6), coverage %.4f (bound 0.95)" % (rms, cov))
if not rms <= 0.6: fails.append("neutral RMS %.3f mm > 0.6" % rms)
if not cov >= 0.95: fails.append("coverage %.4f < 0.95" % cov)
if j["model"].get("refit_reproduces_model_bytes") is not True: fails.append("refit does not reproduce the model")
# FACSHuman has no AU27: the jaw drop the report renders beside the scan is AU26.
import os
jaw = [r["png"] for r in j["renders"] if r["subject"] == "AU26"]
print("jaw-drop render: %s" % jaw)
if not jaw or not os.path.isfile(os.path.join(os.path.dirname(sys.argv[1]), jaw[0])):
    fails.append("no AU26 render (render-AU26.png) in the report")
for e in j["action_units"]:
    m = e["motion"]["median_relative_error"]
    print("%s motion error %.3f (bound 0.35)" % (e["name"], m))
    if not m <= 0.35: fails.append("%s motion error %.3f > 0.35" % (e["name"], m))
t = j["expression_truth"][0]
print("happy (AU12) vs 06_Happy: recipe scan RMS %.3f mm, PDE RMS %.3f mm" %
      (t["recipe_scan_vs_truth"]["rms_mm"], t["pde_vs_truth"]["source_to_pde"]["rms_mm"]))
# Two split curves (eyes, mouth): 46 patch curves and two lower-margin rows.
rows = json.load(open(sys.argv[2]))["curves"]
print("coefficient rows %d (46 curves + 2 margins)" % rows)
if rows != 48: fails.append("the model has %d curve rows, not 46 + 2 margins: an opening is missing" % rows)
# The model names through its config's table: jawOpen is its AU26; every descriptor is a
# target (AU12 and AU45, which no ARKit shape of the table uses, under their FACS names).
import struct
glb = open(sys.argv[3], "rb").read()
n = struct.unpack("<I", glb[12:16])[0]
names = json.loads(glb[20:20 + n])["meshes"][0]["extras"]["targetNames"]
print("arkit rig targets: %s" % names)
if names != ["jawOpen", "mouthSmileLeft", "AU12", "AU45"]: fails.append("arkit rig targets %s" % names)
if fails:
    print("FAIL: " + "; ".join(fails)); sys.exit(1)
print("ok")
PY
