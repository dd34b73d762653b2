#!/usr/bin/env bash
# Runs .ci/run in a fresh Debian 12 (bookworm) root made by debootstrap, as CI's clean
# machine would: proof that the project's own scripts install everything they need.
# Usage: scripts/fresh-machine-check.sh [WORKDIR]   (root; downloads ~300 MB)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="${1:-/tmp/handkin-fresh}"
command -v debootstrap >/dev/null || { apt-get update -qq && apt-get install -y -qq debootstrap; }
if [ ! -x "$work/root/bin/bash" ]; then
  debootstrap --variant=minbase bookworm "$work/root" http://deb.debian.org/debian
fi
rm -rf "$work/root/src"
git clone -q "$root" "$work/root/src"
cp /etc/resolv.conf "$work/root/etc/resolv.conf"
mount -t proc proc "$work/root/proc"
mount --bind /dev "$work/root/dev"
trap 'umount "$work/root/proc" "$work/root/dev"' EXIT
chroot "$work/root" /bin/bash -c "cd /src && ./.ci/run"
