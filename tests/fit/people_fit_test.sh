#!/usr/bin/env bash
# Generated people fitted by the bundled MakeHuman config: three people of `pdeface people`
# (seeds 7, 8, 9; 14 face modifiers each at weights 0.3-1.0) fitted with
# models/makehuman-facs.config.json at a small resolution (37 samples a curve, AU26 and AU45,
# report mesh 8 x 65), only the data folder changed. Checks per person: the person differs from
# the base mesh (max vertex offset >= 2 mm), the same seed makes the same mesh, the fit
# succeeds (the layout follows the landmarks), neutral RMS <= 0.7 mm over the covered vertices
# (the config's smooth-skin fairness and robust weights trade RMS for smooth skin: hm08 itself
# 0.373 -> 0.462 mm, these three 0.59-0.64 mm; the whole inner face's is printed;
# bench/people.sh measures the goals), coverage >= 0.95,
# 46 curves + 2 margins. And a config whose bottom landmark offset puts the last curves below
# the chin fails naming curves.bottom and the landmark.
# usage: people_fit_test.sh SOURCE_DIR DATA_DIR MODIFIER_DIR WORK_DIR (PDEFACE = the binary).
# Exits 77 (skipped) when the data is absent.
set -euo pipefail
src=$1
data=$2
mods=$3
work=$4
[ -f "$data/base.obj.gz" ] && [ -f "$data/facshuman-targets.tar.gz" ] && [ -f "$mods/modifiers.tar.gz" ] ||
  { echo "no MakeHuman data at $data and $mods: skipped"; exit 77; }
rm -rf "$work" && mkdir -p "$work/facs" "$work/modifiers"
tar -xzf "$data/facshuman-targets.tar.gz" -C "$work/facs"
tar -xzf "$mods/modifiers.tar.gz" -C "$work/modifiers"
python3 "$src/tests/fit/ci_config.py" "$src/models/makehuman-facs.config.json" "$work/ci.config.json" people-ci \
  AU26,AU45 '{}' '{}' "$work/low.config.json"
for seed in 7 8 9; do
  d=$work/seed-$seed
  "$PDEFACE" people --base "$data/base.obj.gz" --modifiers "$work/modifiers/targets" --seed $seed --shapes "$work/facs" --out "$d" > /dev/null
  "$PDEFACE" fit --quiet --config "$work/ci.config.json" --data-dir "$d" --out "$d/ci.pdef"
  "$PDEFACE" report --quiet --config "$work/ci.config.json" --data-dir "$d" --model "$d/ci.pdef" --out "$d/report"
  "$PDEFACE" inspect "$d/ci.pdef" > "$d/inspect.txt"
done
"$PDEFACE" people --base "$data/base.obj.gz" --modifiers "$work/modifiers/targets" --seed 7 --out "$work/again" > /dev/null
# Bad input: a clear error naming the culprit, exit status 2.
if "$PDEFACE" people --base "$data/base.obj.gz" --modifiers "$work/none" --out "$work/bad" 2> "$work/bad.err"; then
  echo "FAIL: people made a person from a missing modifier folder"; exit 1
fi
grep -q "$work/none" "$work/bad.err" || { echo "FAIL: the error does not name the folder: $(cat "$work/bad.err")"; exit 1; }
if "$PDEFACE" people --base "$data/base.obj.gz" --modifiers "$work/modifiers/targets" --count 0 --out "$work/bad" 2> "$work/bad.err"; then
  echo "FAIL: people accepted --count 0"; exit 1
fi
grep -q -- "--count" "$work/bad.err" || { echo "FAIL: the error does not name --count: $(cat "$work/bad.err")"; exit 1; }
if "$PDEFACE" fit --quiet --config "$work/low.config.json" --data-dir "$work/seed-7" --out "$work/low.pdef" 2> "$work/low.err"; then
  echo "FAIL: a bottom curve 40 mm below the chin fitted"; exit 1
fi
python3 - "$work" "$data/base.obj.gz" <<'PY'
import gzip, json, os, sys
work = sys.argv[1]
def verts(path):
    return [tuple(map(float, l.split()[1:4])) for l in gzip.open(path, "rt") if l.startswith("v ")]
base = verts(sys.argv[2])
fails = []
err = open(os.path.join(work, "low.err")).read().strip()
print("bottom 40 mm below the chin: %s" % err)
if "curves.bottom" not in err or "vertex 5171" not in err: fails.append("the error names neither curves.bottom nor its landmark")
if gzip.open(os.path.join(work, "seed-7/base.obj.gz")).read() != gzip.open(os.path.join(work, "again/base.obj.gz")).read():
    fails.append("seed 7 made two different meshes")
for seed in (7, 8, 9):
    d = os.path.join(work, "seed-%d" % seed)
    v = verts(os.path.join(d, "base.obj.gz"))
    moved = max(max(abs(a - b) for a, b in zip(p, q)) for p, q in zip(v, base)) * 100  # dm -> mm
    j = json.load(open(os.path.join(d, "report/report.json")))
    rms = j["neutral"]["source_to_pde"]["rms_mm"]
    inner = j["inner_face"]["source_to_pde_all"]["rms_mm"]
    cov = j["coverage"]["share_visible"]
    rows = json.load(open(os.path.join(d, "inspect.txt")))["curves"]
    print("seed %d: %d modifiers, max offset %.1f mm; neutral RMS %.3f mm (bound 0.7), inner-face RMS %.3f mm, "
          "coverage %.4f, rows %d" % (seed, len(json.load(open(os.path.join(d, "person.json")))["modifiers"]), moved, rms,
                                      inner, cov, rows))
    if not moved >= 2: fails.append("seed %d: the person is the base mesh (%.2f mm)" % (seed, moved))
    if not rms <= 0.7: fails.append("seed %d: neutral RMS %.3f mm > 0.7" % (seed, rms))
    if not cov >= 0.95: fails.append("seed %d: coverage %.4f < 0.95" % (seed, cov))
    if rows != 48: fails.append("seed %d: %d curve rows, not 46 + 2 margins" % (seed, rows))
if fails:
    print("FAIL: " + "; ".join(fails)); sys.exit(1)
print("ok")
PY
