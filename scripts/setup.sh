#!/usr/bin/env bash
# Installs what pdeface needs on Debian 12 (only the packages that are missing), the npm
# packages from package-lock.json, and builds everything into build/.
# usage: scripts/setup.sh [--no-build]
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config git ca-certificates
  libeigen3-dev nlohmann-json3-dev libdraco-dev libtinygltf-dev libspdlog-dev libgtest-dev
  libcli11-dev libcpp-httplib-dev libmeshoptimizer-dev zlib1g-dev libbenchmark-dev
  python3 curl
)
# Each part of the project lists the further Debian packages it needs in scripts/packages.d/.
for list in scripts/packages.d/*.txt; do
  [ -e "$list" ] || continue
  while read -r p; do packages+=("$p"); done < <(grep -v '^#' "$list" | tr ' ' '\n' | grep .)
done
command -v node > /dev/null || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2> /dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  as_root=()
  [ "$(id -u)" = 0 ] || as_root=(sudo)
  "${as_root[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# npm packages, from each lock file (no CDN: everything served or run locally).
for dir in . clients/web; do
  [ -f "$dir/package-lock.json" ] || continue
  if [ ! -d "$dir/node_modules" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules" ]; then
    npm ci --prefix "$dir" --no-audit --no-fund
  fi
done

if [ "${1:-}" != "--no-build" ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
  cmake --build build -j "$(nproc)"
fi
