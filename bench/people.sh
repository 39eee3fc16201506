#!/usr/bin/env bash
# Fits generated people with the bundled models/makehuman-facs.config.json, only the data
# folder changed, and prints per person the report's figures and their spread (bench/people.py).
# A person is MakeHuman's base mesh plus COUNT face modifiers of ../shared/data/makehuman-modifiers
# at weights 0.3-1.0, picked by its seed (`pdeface people`); FACSHuman's targets apply to it.
# usage: bench/people.sh [N [FIRST_SEED [COUNT]]]   (defaults 20, 1001, 14)
#   PDEFACE = the binary (default build/cli/pdeface); WORK = output folder (default build/people);
#   CONFIG = another fit config to compare (default the bundled one); FIT_ONLY=1 fits without
#   reports and prints, per person, whether it fitted and its bytes (seconds a person).
# Each person takes one fit and one report (minutes on one core): run it under nice.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
n=${1:-20}
first=${2:-1001}
count=${3:-14}
PDEFACE=${PDEFACE:-$root/build/cli/pdeface}
mh=$root/../shared/data/makehuman-facshuman
mods=$root/../shared/data/makehuman-modifiers
work=${WORK:-$root/build/people}
[ -f "$mh/base.obj.gz" ] && [ -f "$mods/modifiers.tar.gz" ] || { echo "no MakeHuman data at $mh and $mods"; exit 77; }
# The data as scripts/build-models.sh unpacks it (targets beside a link to the base mesh).
facs=$root/build/data/makehuman-facshuman
if [ ! -d "$facs/FACSHuman" ]; then
  mkdir -p "$facs" && ln -sf "$mh/base.obj.gz" "$facs/base.obj.gz" && tar -xzf "$mh/facshuman-targets.tar.gz" -C "$facs"
fi
modifiers=$root/build/data/makehuman-modifiers
[ -d "$modifiers/targets" ] || { mkdir -p "$modifiers" && tar -xzf "$mods/modifiers.tar.gz" -C "$modifiers"; }
config=${CONFIG:-$root/models/makehuman-facs.config.json}
mkdir -p "$work"
# Side by side: the same config with its layout frozen in metres (every landmark length at its
# value on the base mesh, no scaling), the way the config was written before it had a layout.
frozen=$work/frozen.config.json
python3 - "$config" "$mh/base.obj.gz" "$frozen" <<'PY'
import gzip, json, sys
c = json.load(open(sys.argv[1]))
v = [tuple(float(x) * c["units"] for x in l.split()[1:4]) for l in gzip.open(sys.argv[2], "rt") if l.startswith("v ")]
tip = v[c["landmarks"]["nose_tip"]]
def freeze(x, axis):
    return v[x["vertex"]][axis] - tip[axis] + x["offset"] if isinstance(x, dict) else x
for key in ("top", "bottom"):
    c["curves"][key] = freeze(c["curves"][key], 1)
for key in ("min", "max"):
    c["surface_box"][key] = [freeze(x, k) for k, x in enumerate(c["surface_box"][key])]
c.pop("layout", None)
json.dump(c, open(sys.argv[3], "w"), indent=1)
PY
for ((seed = first; seed < first + n; ++seed)); do
  d=$work/seed-$seed
  rm -rf "$d"
  "$PDEFACE" people --base "$mh/base.obj.gz" --modifiers "$modifiers/targets" --seed "$seed" --count "$count" \
    --shapes "$facs" --out "$d" > /dev/null
  "$PDEFACE" fit --quiet --config "$frozen" --data-dir "$d" --out "$d/frozen.pdef" 2> "$d/frozen.err" || true
  if [ -n "${FIT_ONLY:-}" ]; then
    if "$PDEFACE" fit --quiet --config "$config" --data-dir "$d" --out "$d/model.pdef" 2> "$d/fit.err"; then
      echo "seed $seed: fitted, $(wc -c < "$d/model.pdef") B; frozen metres: $([ -s "$d/frozen.err" ] && echo stopped || echo fitted)"
    else
      echo "seed $seed: failed: $(tail -1 "$d/fit.err")"
    fi
    continue
  fi
  start=$(date +%s.%N)
  if "$PDEFACE" fit --quiet --config "$config" --data-dir "$d" --out "$d/model.pdef" 2> "$d/fit.err" &&
     "$PDEFACE" report --quiet --config "$config" --data-dir "$d" --model "$d/model.pdef" --out "$d/report" 2> "$d/report.err"; then
    echo "seed $seed: fitted in $(echo "$(date +%s.%N) - $start" | bc) s" >&2
  else
    echo "seed $seed: failed: $(cat "$d/fit.err" "$d/report.err" 2> /dev/null | tail -1)" >&2
  fi
done
[ -n "${FIT_ONLY:-}" ] || python3 "$root/bench/people.py" "$work" "$first" "$n"
