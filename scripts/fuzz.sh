#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang-14, ASan + UBSan) in build-asan/
# (scripts/cmake_configure.sh fuzz) and runs each for a bounded time on
# a scratch copy of its committed corpus, as many targets at once as there are cores
# (PDEFACE_JOBS). Fails on any crash, leak, timeout or sanitizer report; the reproducer is left
# in build-asan/artifacts/<target>/ (copy it to fuzz/regressions/<target>/ and add a named test
# in tests/hardening/, see README).
#
# usage: scripts/fuzz.sh [--seconds N] [--merge] [target...]
#   --seconds N  time per target (default 60; CI smoke: scripts/test.sh)
#   --merge      afterwards, merge new coverage-increasing inputs into fuzz/corpus/<target>/
#                (minimised with -merge=1; review the diff before committing: keep it small)
#   target       model_pdef, model_json, obj, request (default: every target this tree builds)
# Longer run (documented in README): scripts/fuzz.sh --seconds 3600 --merge
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=60
merge=0
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --merge) merge=1; shift ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
jobs="${PDEFACE_JOBS:-$(nproc)}"
scripts/cmake_configure.sh fuzz
cmake --build build-asan -j "$jobs" --target fuzzers
# (the list has no trailing newline: echo one, or read would fail the script under set -e)
[ ${#targets[@]} -gt 0 ] || read -r -a targets < <(tr ';' ' ' < build-asan/fuzz/fuzzers.txt; echo)

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# One target: its summary (or failure) goes to build-asan/run/<target>.out, its status to
# <target>.status; fuzz_one runs in the background, up to $jobs targets at once (each is one
# process on one core), and the summaries are printed in order afterwards.
fuzz_one() {
  local t="$1" bin="build-asan/fuzz/fuzz_$1" work="build-asan/run/$1" art="build-asan/artifacts/$1"
  local out="build-asan/run/$t.out"
  rm -rf "$work"
  mkdir -p "$work" "$art"
  cp fuzz/corpus/"$t"/* "$work"/ 2> /dev/null || true
  local extra=()
  [ -f "fuzz/dict/$t.dict" ] && extra+=(-dict="fuzz/dict/$t.dict")
  [ -d "fuzz/regressions/$t" ] && extra+=("fuzz/regressions/$t")
  {
    echo "fuzz: $t for ${seconds}s"
    # -timeout: one input taking 10 s is a finding (a hang); -rss_limit_mb: so is 2 GiB.
    # The scratch corpus comes first: libFuzzer adds new inputs to the first directory only.
    if "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
         -artifact_prefix="$art/" "$work" "${extra[@]}" > "build-asan/run/$t.log" 2>&1; then
      # The figures the README and reports quote: executions, coverage, corpus size.
      grep -E '^#[0-9]+ +DONE' "build-asan/run/$t.log" | tail -1 || true
      grep -E 'stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)' "build-asan/run/$t.log" | tr '\n' ' '
      echo
      echo ok > "build-asan/run/$t.status"
    else
      echo "fuzz: $t FAILED; log build-asan/run/$t.log, reproducer in $art/:"
      grep -E 'ERROR|runtime error|fuzz property|what\(\)|SUMMARY' "build-asan/run/$t.log" | head -5 || true
      ls "$art"
      echo failed > "build-asan/run/$t.status"
    fi
    if [ "$merge" = 1 ]; then
      mkdir -p fuzz/corpus/"$t"
      "$bin" -merge=1 fuzz/corpus/"$t" "$work" > "build-asan/run/$t.merge.log" 2>&1
      echo "fuzz: $t corpus now $(ls fuzz/corpus/"$t" | wc -l) files, $(du -sh fuzz/corpus/"$t" | cut -f1)"
    fi
  } > "$out" 2>&1
}

mkdir -p build-asan/run
failed=()
running=0
ran=()
for t in "${targets[@]}"; do
  if [ ! -x "build-asan/fuzz/fuzz_$t" ]; then
    echo "fuzz: no target $t in this tree" >&2
    failed+=("$t")
    continue
  fi
  rm -f "build-asan/run/$t.status"
  fuzz_one "$t" &
  ran+=("$t")
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait || true  # each target's status is in its .status file
for t in "${ran[@]}"; do
  cat "build-asan/run/$t.out"
  [ "$(cat "build-asan/run/$t.status" 2> /dev/null)" = ok ] || failed+=("$t")
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: failures in ${failed[*]}" >&2
  exit 1
fi
echo "fuzz: ${#targets[@]} targets ran ${seconds}s each without a finding ($jobs at a time)"
