#!/usr/bin/env bash
# Configures (once) and builds handkin into build/ with warnings as errors.
# Usage: scripts/build.sh [ninja targets...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# ccache hits across checkouts (CI clones elsewhere): paths relative to the checkout's parent,
# the build directory not hashed.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(dirname "$root")}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-true}"
"$root/scripts/install-deps.sh"
build="${HANDKIN_BUILD_DIR:-$root/build}"
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHANDKIN_WERROR=ON >/dev/null
fi
cmake --build "$build" -j2 -- "$@"
