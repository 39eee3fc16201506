#!/usr/bin/env bash
# pdeface fit + report on the committed fixture: the model matches the committed bytes and the
# report files appear. usage: fit_cli_test.sh FIXTURE_DIR WORK_DIR (PDEFACE = the binary).
set -euo pipefail
fixture=$1
work=$2
rm -rf "$work" && mkdir -p "$work"
"$PDEFACE" fit --quiet --config "$fixture/fixture.config.json" --out "$work/fixture.pdef"
cmp "$work/fixture.pdef" "$fixture/fixture.pdef"
"$PDEFACE" report --quiet --config "$fixture/fixture.config.json" --model "$work/fixture.pdef" --out "$work/report"
for f in report.json report.md cut-neutral-horizontal.svg cut-AU4-horizontal.svg; do
  test -s "$work/report/$f" || { echo "missing $f"; exit 1; }
done
grep -q '"refit_reproduces_model_bytes": true' "$work/report/report.json"
# The viewer-side measures and the pictures: PNG files linked from report.md.
for f in render-neutral.png normal-error.png; do
  [ "$(head -c 8 "$work/report/$f" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || { echo "$f is not a PNG"; exit 1; }
  grep -q "($f)" "$work/report/report.md" || { echo "report.md does not link $f"; exit 1; }
done
for k in normal_error inner_face folded_triangles renders; do
  grep -q "\"$k\"" "$work/report/report.json" || { echo "report.json lacks $k"; exit 1; }
done
# A missing config file fails with status 2 and names the file.
if "$PDEFACE" fit --config "$work/nope.json" --out "$work/x.pdef" 2> "$work/err.txt"; then exit 1; fi
grep -q "nope.json" "$work/err.txt"
echo ok
