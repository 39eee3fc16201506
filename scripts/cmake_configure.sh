#!/usr/bin/env bash
# Configures one of the project's build directories the way every script here builds: the
# Ninja generator; ccache as the compiler launcher when it is installed (CCACHE_DISABLE=1
# turns it off for one run); RelWithDebInfo with line tables only (-g1: backtraces and
# sanitizer reports keep file:line, and the generated code is the same as with -g, so are the
# outputs, while the compile takes about a third less).
# usage: scripts/cmake_configure.sh release [cmake args...]   build/: the release (RelWithDebInfo)
#        scripts/cmake_configure.sh asan|fuzz [cmake args...]  build-asan/: clang-14 with ASan +
#            UBSan (PDEFACE_SANITIZE) and the libFuzzer targets (PDEFACE_FUZZ), one build for
#            scripts/sanitize.sh (the test executables) and scripts/fuzz.sh (the fuzzers); the
#            two names configure the same directory the same way.
#        scripts/cmake_configure.sh wasm [cmake args...]      build-wasm/: Debian's emscripten,
#            core's solver as WebAssembly for the web page (clients/web/engine/), written to
#            clients/web/wasm/. Emscripten's own libraries (libc, libc++) are built once into
#            PDEFACE_EM_CACHE (default ~/.cache/pdeface-emscripten-VERSION: Debian's cache
#            under /usr/share is frozen and empty); scripts/wasm_env.sh sets that up.
# A directory configured earlier with another generator or compiler is configured afresh.
set -euo pipefail
cd "$(dirname "$0")/.."
kind="${1:-}"
[ $# -gt 0 ] && shift
args=(-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG")
case "$kind" in
  release) dir=build; cxx="${CXX:-}" ;;
  asan|fuzz)
    dir=build-asan
    cxx="${PDEFACE_FUZZ_CXX:-$(command -v clang++-14 || command -v clang++ || true)}"
    [ -x "$cxx" ] || { echo "cmake_configure: clang++-14 not found (apt-get install clang-14 libclang-rt-14-dev)" >&2; exit 1; }
    args+=(-DPDEFACE_SANITIZE=ON -DPDEFACE_FUZZ=ON -DPDEFACE_BUILD_TESTS=ON) ;;
  wasm)
    dir=build-wasm; cxx=""
    # shellcheck source=scripts/wasm_env.sh
    . scripts/wasm_env.sh
    # -O2 for the module whatever the build type; no tests are compiled to wasm (the browser
    # check, tests/web/wasm_test.mjs, runs from the native build's ctest).
    args=(-G Ninja -DCMAKE_BUILD_TYPE=Release "-DCMAKE_CXX_FLAGS_RELEASE=-O2 -DNDEBUG"
          -DCMAKE_TOOLCHAIN_FILE=/usr/share/emscripten/cmake/Modules/Platform/Emscripten.cmake
          "-DCMAKE_CXX_COMPILER_LAUNCHER=${PDEFACE_EM_LAUNCHER}" "-DCMAKE_CXX_LINKER_LAUNCHER=${PDEFACE_EM_LAUNCHER}") ;;
  *) echo "usage: scripts/cmake_configure.sh release|asan|fuzz|wasm [cmake args...]" >&2; exit 2 ;;
esac
[ -z "$cxx" ] || args+=(-DCMAKE_CXX_COMPILER="$cxx")
# ccache keys paths relative to the checkout (CCACHE_BASEDIR) and leaves the build directory
# out of the key (CCACHE_NOHASHDIR: -g1 would put it in), so another clone or worktree of the
# same sources, wherever it is, is a cache hit; its line tables then name the first clone's
# build directory, which only a debugger's source lookup would notice.
[ "$kind" = wasm ] || ! command -v ccache > /dev/null ||
  args+=("-DCMAKE_CXX_COMPILER_LAUNCHER=/usr/bin/env;CCACHE_BASEDIR=$PWD;CCACHE_NOHASHDIR=1;ccache")

cache="$dir/CMakeCache.txt"
if [ -f "$cache" ]; then
  fresh=0
  grep -qx 'CMAKE_GENERATOR:INTERNAL=Ninja' "$cache" || fresh=1
  if [ -n "$cxx" ] && ! grep -q "^CMAKE_CXX_COMPILER:[A-Z]*=$(command -v "$cxx")\$" "$cache"; then fresh=1; fi
  [ "$fresh" = 0 ] || rm -rf "$cache" "$dir/CMakeFiles"
fi
cmake -S . -B "$dir" "${args[@]}" "$@" > /dev/null
