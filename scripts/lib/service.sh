# Helpers for scripts that drive a running handkin server over HTTP (scripts/demo.sh,
# scripts/container-check.sh): sourced, not run. The caller sets $url (http://host:port) and
# $auth ("Authorization: Bearer <token>").

api() { # method path [json] -> body on stdout; fails on HTTP errors
  local method=$1 path=$2 body=${3:-}
  curl -sS --fail-with-body -X "$method" -H "$auth" \
    ${body:+-H "Content-Type: application/json" -d "$body"} "$url$path"
}

field() { # python subscript ("['id']") -> that field of the JSON on stdin
  python3 -c "import json,sys; d=json.load(sys.stdin); print(eval('d' + sys.argv[1]))" "$1"
}

flagged_bones() { # a registration job's JSON on stdin -> "PD5 (20 of 20), ..." or "none"
                  # ("unknown" when the server did not say)
  python3 -c "import json,sys
r = json.load(sys.stdin)['result']
b = r.get('flagged_bones')
print('unknown' if b is None else ', '.join('%s (%d of %d)' % (x['bone'], x['needs_review'], x['postures']) for x in b) or 'none')"
}

upload_postures() { # hand dir [only] -> every p*_labels.nii.gz of dir and its p*_image.nii.gz
                    # uploaded to the hand, a dot per posture; with `only` (a posture), the
                    # others' images alone (registered into them: segment one posture)
  local hand=$1 dir=$2 only=${3:-} labels p
  for labels in "$dir"/p*_labels.nii.gz; do
    p=$(basename "$labels" _labels.nii.gz)
    if [ -z "$only" ] || [ "$p" = "$only" ]; then
      curl -sS --fail-with-body -H "$auth" -T "$labels" \
        "$url/v1/hands/$hand/postures/$p/labels" >/dev/null
    fi
    curl -sS --fail-with-body -H "$auth" -T "$dir/${p}_image.nii.gz" \
      "$url/v1/hands/$hand/postures/$p/image" >/dev/null
    printf '.'
  done
  echo
}

osim_summary() { # bundle.zip -> a line on its .osim and meshes; fails if it has no coordinate
  python3 - "$1" <<'PY'
import sys, zipfile
z = zipfile.ZipFile(sys.argv[1])
osim = next(n for n in z.namelist() if n.endswith(".osim"))
xml = z.read(osim).decode()
assert xml.count("<Coordinate ") > 0, "no coordinates in the .osim"
print(f"   OpenSim bundle -> {sys.argv[1]}: {osim}, "
      f"{sum(n.endswith('.vtp') for n in z.namelist())} bone meshes, "
      f"{xml.count('<Coordinate ')} coordinates, {xml.count('<PinJoint ')} PinJoints, "
      f"{xml.count('<CustomJoint ')} CustomJoints")
PY
}
