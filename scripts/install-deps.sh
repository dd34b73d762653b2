#!/usr/bin/env bash
# Installs the Debian 12 packages handkin builds, tests and runs with. Does nothing when they
# are all present already; otherwise runs apt-get update first, as a fresh machine needs.
# Usage: scripts/install-deps.sh [--fuzz]   (--fuzz: also FUZZ_PACKAGES, for scripts/fuzz.sh)
set -euo pipefail

PACKAGES=(
  # toolchain
  g++ cmake ninja-build ccache pkg-config curl
  # libraries (docs/design.md, "Libraries")
  libeigen3-dev libceres-dev libboost-dev nlohmann-json3-dev libsqlite3-dev sqlite3
  libnifti2-dev libniftiio-dev libznz-dev libteem-dev libzip-dev libnanoflann-dev
  libcli11-dev libspdlog-dev libfmt-dev zlib1g-dev libdeflate-dev libssl-dev
  libpugixml-dev libopenvdb-dev libmeshoptimizer-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev python3-nibabel python3-jsonschema
  # the HTML report rendered in a browser, its screenshot read back
  chromium libpng-dev
  # a one-node Slurm for the tests of --executor slurm (scripts/slurm-local.sh)
  slurmctld slurmd slurm-client munge
)

# The libFuzzer build of tests/fuzz (scripts/fuzz.sh) only: the normal build needs no clang.
FUZZ_PACKAGES=(clang-14 libfuzzer-14-dev libclang-rt-14-dev)

if [ "${1:-}" = "--fuzz" ]; then
  PACKAGES+=("${FUZZ_PACKAGES[@]}")
elif [ $# -gt 0 ]; then
  echo "usage: $0 [--fuzz]" >&2
  exit 2
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# The model viewer's three.js comes from the npm registry at build time (api/viewer/): npm
# from Debian unless a Node.js with its own npm is installed already.
command -v npm >/dev/null 2>&1 || missing+=(npm)
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
