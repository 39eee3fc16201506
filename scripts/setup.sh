#!/usr/bin/env bash
# Installs what pdeface needs on Debian 12 (only the packages that are missing), the npm
# packages from package-lock.json, and builds everything into build/ (Ninja; through ccache
# when it is installed, as scripts/packages.d/build.txt has it).
# usage: scripts/setup.sh [--no-build] [--image]
#   --no-build  install only
#   --image     only what the server image's build stage needs (docker/Dockerfile): the core,
#               server and fit (the CLI's report) packages, ccache and the web front-end's runtime npm
#               packages (three.js); none of the test, benchmark or fuzzing tools of
#               scripts/packages.d/; and it builds only the two binaries of the image
#               (pdeface-server, pdeface), no tests, and not the WebAssembly engine (no
#               emscripten in the image: its page solves on the server)
set -euo pipefail
cd "$(dirname "$0")/.."
build=1
image=0
for arg in "$@"; do
  case "$arg" in
    --no-build) build=0 ;;
    --image) image=1 ;;
    *) echo "setup: unknown option $arg (expected --no-build, --image)" >&2; exit 2 ;;
  esac
done

packages=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev nlohmann-json3-dev libdraco-dev libtinygltf-dev libspdlog-dev libgtest-dev
  libcli11-dev libcpp-httplib-dev libmeshoptimizer-dev zlib1g-dev libbenchmark-dev
  python3 curl
)
# Each part of the project lists the further Debian packages it needs in scripts/packages.d/.
lists=(scripts/packages.d/*.txt)
[ "$image" = 0 ] || lists=(scripts/packages.d/build.txt scripts/packages.d/server.txt scripts/packages.d/fit.txt)
for list in "${lists[@]}"; do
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

# npm packages, from each lock file (no CDN: everything served or run locally). The image
# takes only the web front-end's runtime dependencies.
npm_dirs=(. clients/web)
npm_args=()
[ "$image" = 0 ] || { npm_dirs=(clients/web); npm_args=(--omit=dev); }
for dir in "${npm_dirs[@]}"; do
  [ -f "$dir/package-lock.json" ] || continue
  if [ ! -d "$dir/node_modules" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules" ]; then
    npm ci --prefix "$dir" --no-audit --no-fund "${npm_args[@]}"
  fi
done

if [ "$build" = 1 ]; then
  if [ "$image" = 0 ]; then
    scripts/cmake_configure.sh release -DPDEFACE_BUILD_TESTS=ON
    cmake --build build -j "$(nproc)"
    # The engine for the web page (clients/web/engine/ -> clients/web/wasm/): about 100 s of compiling
    # on 2 cores, plus emscripten's own libc and libc++ once per machine (built into its cache,
    # scripts/wasm_env.sh; about 19 min on a loaded 2-core machine the first time).
    scripts/cmake_configure.sh wasm
    cmake --build build-wasm -j "$(nproc)"
  else
    scripts/cmake_configure.sh release -DPDEFACE_BUILD_TESTS=OFF
    cmake --build build -j "$(nproc)" --target pdeface-server pdeface
  fi
fi
