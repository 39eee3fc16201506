#!/usr/bin/env bash
# Rebuilds the bundled models and their reports from ICT-FaceKit, byte for byte:
#   models/ict-thesis.pdef, models/ict-hifi.pdef, models/<id>.report/{report.json,report.md,*.svg}
# usage: scripts/build-models.sh [DATA_DIR]   (default ../shared/data/ict-facekit beside the repo)
# Builds the pdeface binary in build/ first (cmake, -j2) unless PDEFACE points at one.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
data=${1:-$root/../shared/data/ict-facekit}
data=$(cd "$data" && pwd)
if [[ -z "${PDEFACE:-}" ]]; then
  cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release > /dev/null
  cmake --build "$root/build" -j2 --target pdeface > /dev/null
  PDEFACE=$root/build/cli/pdeface
fi
for id in ict-thesis ict-hifi; do
  config=$root/models/$id.config.json
  "$PDEFACE" fit --config "$config" --data-dir "$data" --out "$root/models/$id.pdef"
  rm -rf "$root/models/$id.report"
  "$PDEFACE" report --config "$config" --data-dir "$data" --model "$root/models/$id.pdef" --out "$root/models/$id.report"
done
ls -l "$root"/models/*.pdef
