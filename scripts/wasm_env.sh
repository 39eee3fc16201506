# Sourced by scripts/cmake_configure.sh wasm: the environment Debian's emscripten 3.1.6 needs
# here. Its cache under /usr/share/emscripten is frozen and holds no libraries, so a writable
# cache is used, where emscripten builds its libc, libc++ and the rest once per machine (a few
# minutes on 2 cores) and keeps them; node 20 needs Debian's node-acorn on NODE_PATH.
# PDEFACE_EM_LAUNCHER (a CMake list) gives every compile and link of build-wasm/ the same
# environment, so `ninja -C build-wasm` works from any shell.
if ! command -v em++ > /dev/null; then
  echo "wasm_env: em++ not found (apt-get install emscripten, or scripts/setup.sh)" >&2
  return 1 2> /dev/null || exit 1
fi
em_version="$(cat /usr/share/emscripten/emscripten-version.txt 2> /dev/null | tr -d '"' || echo unknown)"
export EM_CACHE="${PDEFACE_EM_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/pdeface-emscripten-$em_version}"
export EM_FROZEN_CACHE=""
export NODE_PATH="/usr/share/nodejs${NODE_PATH:+:$NODE_PATH}"
mkdir -p "$EM_CACHE"
PDEFACE_EM_LAUNCHER="$(command -v cmake);-E;env;EM_CACHE=$EM_CACHE;EM_FROZEN_CACHE=;NODE_PATH=$NODE_PATH"
