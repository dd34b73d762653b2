#!/usr/bin/env bash
# Checks docker/Dockerfile's runtime stage without Docker (this machine has none and no
# registry): runs that stage's RUN line in a fresh Debian 12 root made by debootstrap, copies
# in the handkin binary the build stage would copy (BINARY, default build/server/handkin, built
# on Debian 12 like the build stage), and runs it there: every shared library resolves, the
# phantom, a fit, the OpenSim export, a user and the server answering /healthz work.
# Usage: scripts/docker-runtime-check.sh [BINARY] [WORKDIR]   (root; downloads ~150 MB)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binary="${1:-$root/build/server/handkin}"
work="${2:-/tmp/handkin-runtime}"
command -v debootstrap >/dev/null || { apt-get update -qq && apt-get install -y -qq debootstrap; }
rm -rf "$work"
debootstrap --variant=minbase bookworm "$work/root" http://deb.debian.org/debian >/dev/null
cp /etc/resolv.conf "$work/root/etc/resolv.conf"
mount -t proc proc "$work/root/proc"
mount --bind /dev "$work/root/dev"
trap 'umount "$work/root/proc" "$work/root/dev"' EXIT
# The RUN instruction after the last FROM, with its continuation lines.
run=$(awk '/^FROM/{stage++} stage==2 && /^RUN/{on=1; sub(/^RUN /,"")} on{print; if ($0 !~ /\\$/) exit}' \
  "$root/docker/Dockerfile")
echo "runtime stage: $run" | tr -s ' '
chroot "$work/root" /bin/bash -c "$run"
cp "$binary" "$work/root/usr/local/bin/handkin"
chroot "$work/root" /bin/bash -euo pipefail -c '
  if ldd /usr/local/bin/handkin | grep "not found"; then exit 1; fi
  cd /tmp
  handkin phantom --quiet --out ph --postures 1 --voxel 0.8 --no-image --bones MC2,PP2,PM2,PD2
  handkin fit ph/truth.json --quiet --no-loocv --json --out model.json >/dev/null
  handkin export model.json --reference ph/p00_labels.nii.gz --out hand.zip --quiet
  handkin user add demo --data data >/dev/null
  handkin serve --listen 127.0.0.1:18080 --data data & pid=$!
  for i in $(seq 50); do
    if exec 3<>/dev/tcp/127.0.0.1/18080 2>/dev/null; then break; fi; sleep 0.2
  done
  printf "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n" >&3
  head -1 <&3 | grep -q "200" || { echo "no /healthz"; exit 1; }
  kill -TERM $pid; wait $pid
  echo "runtime stage: every library resolves; phantom, fit, export, user, serve and /healthz work"
'
