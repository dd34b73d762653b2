#!/usr/bin/env bash
# The main job, end to end on the built-in phantom hand: build, generate the phantom, read its
# volumes back and show what the pipeline sees.
# Usage: scripts/demo.sh [--postures N] [--voxel MM] [--out DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
postures=50
voxel=0.38
out="${TMPDIR:-/tmp}/handkin-demo"
while [ $# -gt 0 ]; do
  case "$1" in
    --postures) postures="$2"; shift 2 ;;
    --voxel) voxel="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    *) echo "usage: $0 [--postures N] [--voxel MM] [--out DIR]" >&2; exit 2 ;;
  esac
done
"$root/scripts/build.sh" handkin
handkin="${HANDKIN_BUILD_DIR:-$root/build}/server/handkin"

echo "== 1. phantom: $postures postures at ${voxel} mm into $out"
rm -rf "$out"
"$handkin" phantom --out "$out" --postures "$postures" --voxel "$voxel" --seed 1

echo "== 2. the reference posture as handkin reads it"
"$handkin" inspect "$out/p00_labels.nii.gz" --image "$out/p00_image.nii.gz"
"$handkin" inspect --grey "$out/p00_image.nii.gz"

echo "== 3. a moved posture: its own field of view, same bones"
"$handkin" inspect "$out/p01_labels.nii.gz" --image "$out/p01_image.nii.gz" | head -4

echo "== done: volumes and truth.json in $out"
