#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer (g++) build of the unit tests that exercise
# handkin's parsers of outside input and the store: volumes, the API's parsers, motion
# capture, the job store, model JSON, status/UTF-8 and the hand topology. Built into
# build-asan/ (-O1 -g, assertions on) with the handkin binary some of them run, and run with
# ctest -L unit restricted to those tests. Fails on any failing test and on any sanitizer
# report, also one from a handkin process a test started (reports go to
# build-asan/sanitizer-logs/ and are printed).
# Usage: scripts/sanitize.sh [extra ctest arguments]
#   SANITIZE_TARGETS="core_volume_test api_test ..." to choose other test binaries;
#   SANITIZE_BUILD_JOBS=2; HANDKIN_ASAN_BUILD_DIR=build-asan
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# ccache hits across checkouts (CI clones elsewhere): paths relative to the checkout's parent,
# the build directory not hashed.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(dirname "$root")}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
"$root/scripts/install-deps.sh"
build="${HANDKIN_ASAN_BUILD_DIR:-$root/build-asan}"
read -r -a targets <<<"${SANITIZE_TARGETS:-core_volume_test api_test core_mocap_test \
server_store_test core_io_test core_util_test core_hand_test}"

sanitize="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
if [ ! -f "$build/CMakeCache.txt" ]; then
  # RelWithDebInfo with -O1 and without -DNDEBUG: fast enough to run, assertions kept. No
  # -Werror: g++ warns differently with sanitizers on, and the normal build checks warnings.
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DCMAKE_C_FLAGS="$sanitize" -DCMAKE_CXX_FLAGS="$sanitize" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DHANDKIN_WERROR=OFF -DHANDKIN_BUILD_BENCHMARKS=OFF >/dev/null
fi
# The test binaries, and the handkin binary that inspect's and mocap's command tests run.
cmake --build "$build" -j"${SANITIZE_BUILD_JOBS:-2}" --target handkin "${targets[@]}"

# The tests of those binaries only (ctest -R takes test names, which gtest_discover_tests
# makes Suite.Test): listed from ctest's own view of the build tree.
regex=$(cd "$build" && ctest -L unit --show-only=json-v1 | python3 -c '
import json, os, re, sys
wanted = set(sys.argv[1:])
names = [t["name"] for t in json.load(sys.stdin)["tests"]
         if t.get("command") and os.path.basename(t["command"][0]) in wanted]
print("^(" + "|".join(re.escape(n) for n in names) + ")$" if names else "")
' "${targets[@]}")
[ -n "$regex" ] || { echo "sanitize: no tests found for ${targets[*]}" >&2; exit 1; }

logs="$build/sanitizer-logs"
rm -rf "$logs"
mkdir -p "$logs"
# log_path: every process writes its report to a file, so that a report from a handkin
# process whose stderr a test captured is seen too.
export ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:log_path=$logs/asan"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$logs/ubsan"
rc=0
(cd "$build" && ctest -L unit -R "$regex" --output-on-failure -j2 "$@") || rc=$?

reports=$(find "$logs" -type f | sort)
if [ -n "$reports" ]; then
  echo "sanitize: sanitizer reports:"
  for f in $reports; do
    echo "== $f"
    head -60 "$f"
  done
  rc=1
fi
if [ "$rc" -eq 0 ]; then
  echo "sanitize: ${targets[*]}: every test passed, no sanitizer report"
fi
exit "$rc"
