#!/usr/bin/env bash
# scripts/check_layers.py on the checkout (no include of core/ runs back up), then on a copy of
# core/ given one back edge and one cycle, which it must refuse.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
python3 "$root/scripts/check_layers.py" --root "$root" --graph
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for edit in 's|#include "core/base/status.h"|#include "core/rig/rig.h"|' \
            's|#include "core/base/status.h"|#include "core/model/face_model.h"|'; do
  rm -rf "$tmp/core" && cp -r "$root/core" "$tmp/core"
  sed -i "$edit" "$tmp/core/model/arkit.h"
  if python3 "$root/scripts/check_layers.py" --root "$tmp" > "$tmp/out"; then
    echo "check_layers.py passed a tree with: $edit" >&2
    exit 1
  fi
  head -3 "$tmp/out"
done
echo "layers: the checker refuses a back edge and a cycle"
