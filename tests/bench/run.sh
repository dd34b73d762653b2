#!/usr/bin/env bash
# The benchmarks: builds what they need and prints one table of figures with the machine
# they came from. Slow figures live here, not in the tests.
# Usage: tests/bench/run.sh [--quick]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
quick=0
[ "${1:-}" = "--quick" ] && quick=1
# The peer baseline: Open3D 0.16 from Debian (the registration benchmark compares with it).
if ! dpkg-query -W -f='${Status}' libopen3d-dev 2>/dev/null | grep -q "install ok installed"; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends libopen3d-dev >/dev/null
  if [ -f "${HANDKIN_BUILD_DIR:-$root/build}/CMakeCache.txt" ]; then  # let CMake find it
    cmake -S "$root" -B "${HANDKIN_BUILD_DIR:-$root/build}" >/dev/null
  fi
fi
"$root/scripts/build.sh" handkin registration_bench fitting_bench service_bench
build="${HANDKIN_BUILD_DIR:-$root/build}"
handkin="$build/server/handkin"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

machine="$(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
printf '%-52s %12s  %s\n' "figure" "value" "target"

seconds() { # command... -> wall seconds
  local start=$EPOCHREALTIME
  "$@" >/dev/null 2>&1
  awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }'
}

postures=50
[ $quick -eq 1 ] && postures=5
t=$(seconds "$handkin" phantom --out "$work/phantom" --postures $postures --voxel 0.38 --seed 1 --quiet)
size=$(du -sm "$work/phantom" | cut -f1)
printf '%-52s %10.1f s  %s\n' "phantom: $postures postures + reference at (0.38 mm)^3" "$t" "well under 60 s (50 postures)"
printf '%-52s %10d MB\n' "phantom: files written" "$size"
t1=$(seconds "$handkin" inspect "$work/phantom/p01_labels.nii.gz")
printf '%-52s %10.2f s\n' "read + split one label map (inspect p01)" "$t1"
echo "machine: $machine"

# Registration: handkin against Open3D's FPFH + RANSAC + point-to-plane ICP, same point clouds.
if [ $quick -eq 1 ]; then
  "$build/tests/bench/registration_bench" --phantom "$work/phantom" --postures 5 --open3d-postures 2
else
  "$build/tests/bench/registration_bench" --phantom "$work/phantom" --postures 50 --open3d-postures 10
fi

# Fitting: the whole hand on the phantom's truth with registration-like error.
if [ $quick -eq 1 ]; then
  "$build/tests/bench/fitting_bench" --seeds 1
else
  "$build/tests/bench/fitting_bench" --seeds 3
  # The axis bootstrap's calibration per axis, the types pinned to the truth.
  "$build/tests/bench/fitting_bench" --coverage 12
  # Every axis's RMS error over 200 noise draws against its Cramer-Rao bound.
  "$build/tests/bench/fitting_bench" --efficiency 200
fi

# The service: job polling at 64 connections and upload throughput, on loopback.
if [ $quick -eq 1 ]; then
  "$build/tests/bench/service_bench" --seconds 2 --upload-mb 128
else
  "$build/tests/bench/service_bench" --seconds 10 --upload-mb 1024
fi

# Registration on Slurm (a one-node cluster on this machine) against the local executor.
if [ $quick -eq 1 ]; then
  python3 "$root/tests/bench/slurm_bench.py" --handkin "$handkin" --postures 4
else
  python3 "$root/tests/bench/slurm_bench.py" --handkin "$handkin" --postures 12
fi
