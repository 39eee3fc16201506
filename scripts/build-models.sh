#!/usr/bin/env bash
# Rebuilds the bundled models and their reports, byte for byte:
#   models/ict-thesis.pdef, models/ict-hifi.pdef (ICT-FaceKit), models/makehuman-facs.pdef
#   (MakeHuman hm08 + FACSHuman), models/<id>.report/{report.json,report.md,*.svg,*.png},
#   and the avatar companions models/ict-hifi.avatar (head, eyes, teeth, mouth interior
#   from models/ict.avatar.json) with its renders report/avatar-*.png. ict-thesis has none: a
#   second bundled avatar (2.5 MB held) would put the server's default memory bound past 96 MB.
#   makehuman-facs.avatar is built from base.obj's helper groups (eyes, teeth, tongue) and its
#   body's head (models/makehuman.avatar.json); the server loads it only when that model is
#   served (it is not among the defaults).
# usage: scripts/build-models.sh [ICT_DATA_DIR [MAKEHUMAN_DATA_DIR]]
#   defaults: ../shared/data/ict-facekit and ../shared/data/makehuman-facshuman beside the repo.
# FACSHuman's targets come as one archive: it is unpacked (with a link to the base mesh) into
# build/data/makehuman-facshuman, the data_dir models/makehuman-facs.config.json names.
# Builds the pdeface binary in build/ first (scripts/cmake_configure.sh release) unless PDEFACE
# points at one.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
data=${1:-$root/../shared/data/ict-facekit}
data=$(cd "$data" && pwd)
mh=${2:-$root/../shared/data/makehuman-facshuman}
mh=$(cd "$mh" && pwd)
if [[ -z "${PDEFACE:-}" ]]; then
  # The release build as every script configures it (scripts/cmake_configure.sh), so an
  # existing build/ is not reconfigured to another build type.
  "$root/scripts/cmake_configure.sh" release
  cmake --build "$root/build" -j "$(nproc)" --target pdeface > /dev/null
  PDEFACE=$root/build/cli/pdeface
fi
build_one() {  # id data_dir
  local config=$root/models/$1.config.json
  "$PDEFACE" fit --config "$config" --data-dir "$2" --out "$root/models/$1.pdef"
  rm -rf "$root/models/$1.report"
  "$PDEFACE" report --config "$config" --data-dir "$2" --model "$root/models/$1.pdef" --out "$root/models/$1.report"
}
build_avatar() {  # id data_dir avatar_config
  "$PDEFACE" avatar --config "$root/models/$1.config.json" --avatar-config "$root/models/$3" \
    --data-dir "$2" --model "$root/models/$1.pdef" --out "$root/models/$1.avatar" --renders "$root/models/$1.report"
}
for id in ict-thesis ict-hifi; do build_one "$id" "$data"; done
build_avatar ict-hifi "$data" ict.avatar.json
unpacked=$root/build/data/makehuman-facshuman
rm -rf "$unpacked"
mkdir -p "$unpacked"
ln -s "$mh/base.obj.gz" "$unpacked/base.obj.gz"
tar -xzf "$mh/facshuman-targets.tar.gz" -C "$unpacked"
build_one makehuman-facs "$unpacked"
build_avatar makehuman-facs "$unpacked" makehuman.avatar.json
ls -l "$root"/models/*.pdef "$root"/models/*.avatar
