#!/usr/bin/env bash
# The main job, end to end on the built-in phantom hand: build, generate the phantom, read its
# volumes back, register every bone of every posture against the reference posture, compare
# the poses with the phantom's truth, fit every joint with every joint type, select the
# intermediate model and compare it with the truth. About 1.5 minutes on 2 cores; --postures
# 50 for the paper's number of postures (about 3 minutes).
# Usage: scripts/demo.sh [--postures N] [--register K] [--voxel MM] [--out DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
postures=20
register=""
voxel=0.38
out="${TMPDIR:-/tmp}/handkin-demo"
while [ $# -gt 0 ]; do
  case "$1" in
    --postures) postures="$2"; shift 2 ;;
    --register) register="$2"; shift 2 ;;
    --voxel) voxel="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    *) echo "usage: $0 [--postures N] [--register K] [--voxel MM] [--out DIR]" >&2; exit 2 ;;
  esac
done
[ -z "$register" ] || [ "$register" -gt "$postures" ] && register="$postures"
"$root/scripts/build.sh" handkin
handkin="${HANDKIN_BUILD_DIR:-$root/build}/server/handkin"

echo "== 1. phantom: $postures postures at ${voxel} mm into $out"
rm -rf "$out"
"$handkin" phantom --out "$out" --postures "$postures" --voxel "$voxel" --seed 1

echo "== 2. the reference posture as handkin reads it"
"$handkin" inspect "$out/p00_labels.nii.gz" --image "$out/p00_image.nii.gz" | head -3

echo "== 3. registration: every bone of p01..p$(printf %02d "$register") against p00 (100 repeats each)"
poses=()
for i in $(seq 1 "$register"); do
  p=$(printf "p%02d" "$i")
  "$handkin" register --json "$out/p00_labels.nii.gz" "$out/${p}_labels.nii.gz" \
    --ref-image "$out/p00_image.nii.gz" --image "$out/${p}_image.nii.gz" > "$out/${p}_poses.json"
  poses+=("$out/${p}_poses.json")
done
echo "== 4. against the phantom's truth (the last posture bone by bone, then all)"
"$handkin" compare --truth "$out/truth.json" --per-pose "${poses[-1]}" | head -20
"$handkin" compare --truth "$out/truth.json" "${poses[@]}"
echo "== 5. fit: 18 joints x 8 joint types with leave-one-out cross-validation, intermediate preset"
"$handkin" fit "${poses[@]}" --preset intermediate --out "$out/model.json" --truth "$out/truth.json"
echo "== done: volumes, truth.json, pose JSON and model.json in $out"
