#!/usr/bin/env bash
# The main job, end to end through the service, on the built-in phantom hand: build, start
# `handkin serve` on a free loopback port with a fresh data directory, generate the phantom,
# upload every posture over HTTP, register (polling the job's progress), fit the
# intermediate model, download the model JSON, the poses, the HTML report and the .osim
# bundle, compare the poses and the model with the
# phantom's truth, stop the server. About 55 s on 2 cores with the default 20 postures;
# --postures 50 for the paper's number (about 5 minutes). --segment-one: only the reference
# posture's label map is uploaded, every other posture as its grey image alone (issue 18: the
# bones are found in the images), and a propagated label map is downloaded.
# Usage: scripts/demo.sh [--postures N] [--voxel MM] [--preset P] [--out DIR] [--segment-one]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
postures=20
voxel=0.38
preset=intermediate
out="${TMPDIR:-/tmp}/handkin-demo"
segment_one=""
while [ $# -gt 0 ]; do
  case "$1" in
    --postures) postures="$2"; shift 2 ;;
    --voxel) voxel="$2"; shift 2 ;;
    --preset) preset="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --segment-one) segment_one=p00; shift ;;
    *) echo "usage: $0 [--postures N] [--voxel MM] [--preset P] [--out DIR] [--segment-one]" >&2
       exit 2 ;;
  esac
done
"$root/scripts/build.sh" handkin
handkin="${HANDKIN_BUILD_DIR:-$root/build}/server/handkin"
rm -rf "$out"
mkdir -p "$out"

echo "== 1. phantom: $postures postures + reference at ${voxel} mm into $out/phantom"
"$handkin" phantom --out "$out/phantom" --postures "$postures" --voxel "$voxel" --seed 1

echo "== 2. the service: a user, then handkin serve on a free loopback port"
token=$("$handkin" user add demo --data "$out/data")
"$handkin" serve --listen 127.0.0.1:0 --data "$out/data" >"$out/serve.log" 2>"$out/serve.err" &
server=$!
trap 'kill -TERM $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do
  grep -q "listening on" "$out/serve.log" 2>/dev/null && break
  sleep 0.1
done
url=$(grep -o 'http://[0-9.:]*' "$out/serve.log" | head -1)
echo "   $url (web form at $url/, API description at $url/openapi.json)"
auth="Authorization: Bearer $token"
source "$root/scripts/lib/service.sh"  # api, field, flagged_bones, upload_postures, osim_summary
poll() { # job id -> waits, printing its progress (one updating line on a terminal, a line
         # per change otherwise); fails unless it succeeded
  local job=$1 state="" line="" last=""
  while true; do
    local j; j=$(api GET "/v1/jobs/$job")
    state=$(echo "$j" | field "['state']")
    line=$(printf '   %-10s %s/%s %s' "$state" "$(echo "$j" | field "['progress']['done']")" \
      "$(echo "$j" | field "['progress']['total']")" "$(echo "$j" | field "['progress']['message']")")
    if [ -t 1 ]; then printf '\r%-70s' "$line"; elif [ "$line" != "$last" ]; then echo "$line"; fi
    last=$line
    case "$state" in succeeded|failed|cancelled) break ;; esac
    sleep 1
  done
  if [ -t 1 ]; then echo; fi
  [ "$state" = succeeded ] || { echo "$j" >&2; return 1; }
}

if [ -n "$segment_one" ]; then
  echo "== 3. a hand: the reference posture's label map and image, every other posture's image alone"
else
  echo "== 3. a hand, and every posture's label map and image uploaded"
fi
hand=$(api POST /v1/hands '{"name": "phantom", "reference_posture": "p00"}' | field "['id']")
upload_postures "$hand" "$out/phantom" "$segment_one"
echo "   $(api GET "/v1/hands/$hand/postures" | field "['postures'].__len__()") postures"

echo "== 4. registration (100 repeats per bone${segment_one:+; the bones found in the images})"
registration=$(api POST "/v1/hands/$hand/registrations" '{}' | field "['id']")
poll "$registration"
# A bone flagged in most postures: its reference view is the likely cause (review it once).
echo "   bones flagged in most postures: $(api GET "/v1/jobs/$registration" | flagged_bones)"
api GET "/v1/hands/$hand/poses" >"$out/poses.json"
if [ -n "$segment_one" ]; then
  curl -sS --fail-with-body -H "$auth" -o "$out/p01_propagated_labels.nii.gz" \
    "$url/v1/hands/$hand/postures/p01/labels?propagated=1"
  echo "   p01's propagated label map (to check in 3D Slicer or ITK-SNAP) -> $out/p01_propagated_labels.nii.gz"
fi

echo "== 5. fit: 18 joints x 8 types with leave-one-out cross-validation, preset $preset"
job=$(api POST "/v1/hands/$hand/models" "{\"preset\": \"$preset\"}" | field "['id']")
poll "$job"
model=$(api GET "/v1/jobs/$job" | field "['result']['model']")
api GET "/v1/models/$model" >"$out/model.json"
api GET "/v1/models/$model/report?format=html" >"$out/report.html"
echo "   model $model: $(field "['dof']" <"$out/model.json") DoF -> $out/model.json, $out/report.html"
curl -sS --fail-with-body -H "$auth" -o "$out/hand.osim.zip" "$url/v1/models/$model/osim"
osim_summary "$out/hand.osim.zip"
# What the 3D viewer draws; the page itself is $url/v1/models/$model/viewer while a server runs
# (scripts/demo.sh stops its own at the end).
api GET "/v1/models/$model/meshes" >"$out/meshes.json"
echo "   viewer surfaces -> $out/meshes.json: $(field "['bones'].__len__()" <"$out/meshes.json") bones; page: /v1/models/$model/viewer"

echo "== 6. motion capture of the same postures (the phantom's mocap.trc: 3 markers per segment," \
  "skin artefact 2 mm), Section II-F's MoCap model, and MRI versus MoCap"
curl -sS --fail-with-body -H "$auth" -T "$out/phantom/mocap.trc" \
  "$url/v1/hands/$hand/mocap?reference_frame=1" >"$out/mocap.json"
echo "   $(field "['segments'].__len__()" <"$out/mocap.json") segments," \
  "$(field "['postures'].__len__()" <"$out/mocap.json") postures"
job=$(api POST "/v1/hands/$hand/models" '{"source": "mocap"}' | field "['id']")
poll "$job"
mocap_model=$(api GET "/v1/jobs/$job" | field "['result']['model']")
# Like the paper, the same joint set (and DoF) on both sources: the MRI poses fitted with it.
job=$(api POST "/v1/hands/$hand/models" '{"preset": "mocap"}' | field "['id']")
poll "$job"
mri_model=$(api GET "/v1/jobs/$job" | field "['result']['model']")
api GET "/v1/models/$mri_model/comparison?mocap=$mocap_model" >"$out/comparison.json"
api GET "/v1/models/$mri_model/comparison?mocap=$mocap_model&format=html" >"$out/comparison.html"
python3 - "$out/comparison.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
for r in c["comparisons"]:
    print(f"   {r['residuals']:>13} {r['quantity']:<11} MRI {r['mri']['mean']:.2f} {r['unit']} "
          f"(n {r['mri']['n']})  MoCap {r['mocap']['mean']:.2f} {r['unit']} (n {r['mocap']['n']})"
          f"  p = {r['p']:.3g}{'  significant' if r['significant'] else ''}")
PY

echo "== 7. against the phantom's truth: the poses, then the model"
"$handkin" compare --truth "$out/phantom/truth.json" "$out/poses.json"
"$handkin" compare --truth "$out/phantom/truth.json" --model "$out/model.json"
echo "== done: phantom, data directory, poses.json, model.json, report.html, hand.osim.zip and comparison.json/.html in $out"
