#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang-14; ASan, UBSan, LeakSanitizer) into
# build-fuzz/ and runs each for a bounded time from a copy of its seed corpus
# (tests/fuzz/corpus/<target>, copied to build-fuzz/corpus/<target>: the repository is not
# written). Fails on any crash, sanitizer report, broken check, leak, timeout (an input over
# 10 s) or out-of-memory (over 2 GiB), printing the reproducer's path; reproduce with
# `build-fuzz/<target> <reproducer>`.
# Usage: scripts/fuzz.sh [TARGET...]   (default: all of them)
#   FUZZ_SECONDS=30 per target; FUZZ_BUILD_JOBS=2; HANDKIN_FUZZ_BUILD_DIR=build-fuzz
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# ccache hits across checkouts (CI clones elsewhere): paths relative to the checkout's parent,
# the build directory not hashed.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(dirname "$root")}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
"$root/scripts/install-deps.sh" --fuzz
build="${HANDKIN_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds="${FUZZ_SECONDS:-30}"

# Each target and its -max_len: past the header fields and the 8 KiB that issue 12's
# detached-data trick hid behind for volumes; a few parts for multipart; bodies, query strings
# and marker files of a few KiB.
declare -A max_len=(
  [volume_header_fuzzer]=16384
  [multipart_fuzzer]=8192
  [json_request_fuzzer]=8192
  [query_path_fuzzer]=2048
  [marker_file_fuzzer]=8192
  [label_table_fuzzer]=8192
  [slurm_output_fuzzer]=16384
)
targets=(volume_header_fuzzer multipart_fuzzer json_request_fuzzer query_path_fuzzer
         marker_file_fuzzer label_table_fuzzer slurm_output_fuzzer)
if [ $# -gt 0 ]; then targets=("$@"); fi
for t in "${targets[@]}"; do
  [ -n "${max_len[$t]:-}" ] || { echo "fuzz: unknown target $t (${!max_len[*]})" >&2; exit 2; }
done

if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang-14 CXX=clang++-14 cmake -S "$root/tests/fuzz" -B "$build" -G Ninja >/dev/null
fi
cmake --build "$build" -j"${FUZZ_BUILD_JOBS:-2}" --target "${targets[@]}"

# multipart_fuzzer's temporary directories: one place, removed even after a crash.
shm=/dev/shm
[ -d "$shm" ] && [ -w "$shm" ] || shm="${TMPDIR:-/tmp}"
scratch=$(mktemp -d "$shm/handkin-fuzz.XXXXXX")
trap 'rm -rf "$scratch"' EXIT

export HANDKIN_FUZZ_TMP="$scratch"
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=1:allocator_may_return_null=0"
# teem's own leaks on its header-parse error paths (bounded per header): see the file.
export LSAN_OPTIONS="${LSAN_OPTIONS:+$LSAN_OPTIONS:}suppressions=$root/tests/fuzz/lsan.supp"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:+$UBSAN_OPTIONS:}print_stacktrace=1:halt_on_error=1"

failed=0
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  artifacts="$build/artifacts/$t"
  log="$build/logs/$t.log"
  mkdir -p "$corpus" "$artifacts" "$(dirname "$log")"
  cp -R "$root/tests/fuzz/corpus/$t/." "$corpus/"
  rc=0
  # libFuzzer stops itself after -max_total_time; the outer timeout only catches a hang of
  # libFuzzer itself (a slow input is its -timeout).
  timeout --kill-after=10 $((seconds + 120)) "$build/$t" \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len="${max_len[$t]}" \
    -detect_leaks=1 -print_final_stats=1 -artifact_prefix="$artifacts/" \
    "$corpus" >"$log" 2>&1 || rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -1)
  [ -n "$runs" ] || runs=$(sed -n 's/^Done \([0-9]*\) runs.*/\1/p' "$log" | tail -1)
  took=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
  reproducer=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
  if [ "$rc" -eq 0 ] && [ -z "$reproducer" ]; then
    echo "fuzz: $t ${runs:-?} runs in ${took:-$seconds} s, no crash"
    continue
  fi
  failed=1
  kind=crash
  if grep -q "ERROR: libFuzzer: timeout" "$log"; then kind=timeout
  elif grep -q "ERROR: libFuzzer: out-of-memory" "$log"; then kind=out-of-memory
  elif grep -q "ERROR: LeakSanitizer" "$log"; then kind=leak
  elif [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then kind="hang (killed after $((seconds + 120)) s)"
  fi
  echo "fuzz: $t FAILED ($kind, exit $rc) after ${runs:-?} runs; log $log"
  # The report: from the first sanitizer, libFuzzer or check line on, at most 50 lines.
  awk '/^==[0-9]+==|ERROR: libFuzzer|runtime error:|fuzz check failed|^SUMMARY/ {on=1} on' "$log" |
    head -50 | sed 's/^/  | /'
  if [ -n "$reproducer" ]; then
    echo "fuzz: $t reproducer $reproducer (run: $build/$t $reproducer)"
  else
    echo "fuzz: $t no reproducer written (the failure came while loading the corpus, or at" \
      "exit): try each input, HANDKIN_FUZZ_VERBOSE=1 $build/$t $corpus/*"
  fi
done
exit "$failed"
