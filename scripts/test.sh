#!/usr/bin/env bash
# Installs what is needed, builds, and runs every test (ctest; labels: unit, api, e2e).
# Extra arguments go to ctest, e.g. scripts/test.sh -L unit
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/build.sh"
build="${HANDKIN_BUILD_DIR:-$root/build}"
cd "$build"
ctest --output-on-failure -j2 "$@"
