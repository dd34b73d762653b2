#!/usr/bin/env bash
# The container image, built and run for real with podman (no Docker daemon or registry
# here): makes the Debian 12 base images with debootstrap (its root file system kept in
# ~/.cache/handkin for a week), builds docker/Dockerfile's runtime stage and puts the handkin
# binary just built into it (the same runtime stage as the full image, without building
# handkin twice; with --full the whole image as a user builds it, by docker/compose.yaml's
# build section through podman-compose, handkin compiled inside: about 30 minutes),
# checks that it runs as a non-root user, names its commit and prints its size, then runs
# the service in it with a data volume on a free loopback port: a user made inside, the
# README's curl flow from the host (hand, uploads, registration, fit, model, .osim), a
# SIGTERM while the registration runs (exit 0, the job handed back), a start on the same
# volume (the data and the job still there, the job finished). Then docker/compose.yaml
# itself, run by podman-compose (its network, published port, named volume and health
# check): up, the first user by `compose run --rm -T handkin user add`, uploads with that
# user's token, stop (exit 0), up again (the data still there), down. Removes what it made.
# Usage: scripts/container-check.sh [--full | BINARY]   (root, Debian 12; about 2 minutes)
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then
  echo "container-check.sh runs podman, debootstrap and apt-get as root: run it as root" >&2
  exit 2
fi
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
full=false
if [ "${1:-}" = "--full" ]; then full=true; shift; fi
given_binary="${1:-}"
binary="${given_binary:-${HANDKIN_BUILD_DIR:-$root/build}/server/handkin}"
work="${CONTAINER_CHECK_DIR:-/tmp/handkin-container-check}"
image=localhost/handkin-check:latest
project=handkin-compose-check
name=handkin-check
volume=handkin-check-data
say() { printf '   %s\n' "$*"; }

missing=()
for p in podman podman-compose runc debootstrap curl python3 python3-yaml binutils; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
# The binary of this checkout (a no-op when it is up to date), unless one is given.
if ! $full && [ -z "$given_binary" ]; then "$root/scripts/build.sh" handkin; fi

# What this sandbox forbids: setting ulimits, cgroup v2 delegation and overlay mounts. The
# service's own container shares the host's loopback; compose's gets its own network.
conf="${TMPDIR:-/tmp}/handkin-containers.conf"
printf '[containers]\ndefault_ulimits = []\n' >"$conf"
export CONTAINERS_CONF="$conf"
pod_args=(--root "$work/storage" --runroot "$work/run" --storage-driver vfs --runtime runc
  --cgroup-manager=cgroupfs --events-backend=file)
pod() { podman "${pod_args[@]}" "$@"; }
cleanup() {
  # CNI keeps a network's configuration in /etc/cni/net.d, outside podman's --root.
  pod network rm -f "${project}_default" >/dev/null 2>&1 || true
  pod rm -f -t 0 "$name" >/dev/null 2>&1 || true
  pod volume rm -f "$volume" >/dev/null 2>&1 || true
  pod rmi -a -f >/dev/null 2>&1 || true
  rm -rf "$work/storage" "$work/run" "$work/context" "$work/phantom" 2>/dev/null || true
}
cleanup  # what a run that was killed left
rm -rf "$work"
mkdir -p "$work/context"
trap cleanup EXIT

echo "== container: the base images (debian:12 for --full's build stage, debian:12-slim)"
# Made as Debian's are: minbase; the slim one with dpkg told to leave out documentation,
# manual pages and locales (for the packages the runtime stage installs too).
cache="${XDG_CACHE_HOME:-$HOME/.cache}/handkin"
base="$cache/debian-12-minbase.tar"
if ! pod image exists debian:12-slim; then
  if [ ! -s "$base" ] || [ -n "$(find "$base" -mtime +7)" ]; then
    debootstrap --variant=minbase bookworm "$work/rootfs" http://deb.debian.org/debian >"$work/debootstrap.log"
    rm -rf "$work/rootfs/var/cache/apt/archives/"*.deb "$work/rootfs/var/lib/apt/lists/"*
    mkdir -p "$cache"
    tar -C "$work/rootfs" -cf "$base.part" . && mv "$base.part" "$base"
    rm -rf "$work/rootfs"
  fi
  if $full; then pod import - debian:12 <"$base" >/dev/null; fi
  mkdir -p "$work/rootfs"
  tar -C "$work/rootfs" -xf "$base"
  printf '%s\n' 'path-exclude /usr/share/doc/*' 'path-include /usr/share/doc/*/copyright' \
    'path-exclude /usr/share/man/*' 'path-exclude /usr/share/info/*' \
    'path-exclude /usr/share/locale/*' 'path-include /usr/share/locale/locale.alias' \
    >"$work/rootfs/etc/dpkg/dpkg.cfg.d/docker"
  find "$work/rootfs/usr/share/doc" -mindepth 2 ! -name copyright -delete 2>/dev/null || true
  rm -rf "$work/rootfs/usr/share/man/"* "$work/rootfs/usr/share/info/"* \
    "$work/rootfs/var/cache/apt/archives/"*.deb "$work/rootfs/var/lib/apt/lists/"*
  find "$work/rootfs/usr/share/locale" -mindepth 1 -maxdepth 1 ! -name locale.alias \
    -exec rm -rf {} +
  tar -C "$work/rootfs" -c . | pod import - debian:12-slim >/dev/null
  rm -rf "$work/rootfs"
fi
say "$(pod image inspect debian:12-slim --format '{{.Size}}' | awk '{printf "%.0f MB", $1 / 1e6}')"

commit=$(git -C "$root" rev-parse --short=12 HEAD 2>/dev/null || true)
if $full; then
  echo "== container: the whole image (docker/Dockerfile: handkin built in its build stage)"
  started=$(date +%s)
  # As the README builds it: docker/compose.yaml's build section (context, Dockerfile,
  # HANDKIN_COMMIT), by podman-compose. This machine's own CAs (a TLS-inspecting proxy's, for
  # npm's registry) are lent to the build as a lab behind such a proxy would add them.
  host_cas=""
  if [ -n "$(ls /usr/local/share/ca-certificates/ 2>/dev/null)" ]; then
    host_cas="--volume /usr/local/share/ca-certificates:/usr/local/share/ca-certificates:ro"
  fi
  (cd "$root/docker" && HANDKIN_COMMIT="${commit:-unknown}" podman-compose --no-ansi \
    -p handkin-compose-build --podman-args "${pod_args[*]}" \
    --podman-build-args "--format docker --network host $host_cas" -f compose.yaml build) \
    >"$work/build.log" 2>&1 || { tail -30 "$work/build.log"; exit 1; }
  # podman-compose 1.0 exits 0 whatever podman did: the image is the proof.
  pod image exists localhost/handkin:latest || { tail -30 "$work/build.log"; exit 1; }
  pod tag localhost/handkin:latest "$image"
  say "built in $(( ($(date +%s) - started) / 60 )) min"
else
  echo "== container: the runtime image (docker/Dockerfile --target runtime) with this binary"
  pod build --format docker --network host --target runtime -f "$root/docker/Dockerfile" \
    -t localhost/handkin-runtime:check "$work/context" >"$work/build.log" 2>&1 ||
    { tail -30 "$work/build.log"; exit 1; }
  # The final stage's COPY, from the binary built outside; without debug information, as
  # the build stage strips it.
  strip --strip-debug -o "$work/context/handkin" "$binary"
  printf 'FROM localhost/handkin-runtime:check\nCOPY handkin /usr/local/bin/handkin\n' \
    >"$work/context/Containerfile"
  pod build --format docker --network host -t "$image" "$work/context" >>"$work/build.log" 2>&1 ||
    { tail -30 "$work/build.log"; exit 1; }
fi
health=$(pod image inspect "$image" --format '{{json .Config.Healthcheck}}')
case "$health" in *healthz*) ;; *) echo "the image has no health check: $health" >&2; exit 1 ;; esac
size=$(pod image inspect "$image" --format '{{.Size}}')
say "image $(awk -v s="$size" 'BEGIN {printf "%.0f MB", s / 1e6}') (aim: under 250 MB)"
version=$(pod run --rm --network host "$image" --version)
say "$version"
if [ -n "$commit" ]; then
  case "$version" in *"commit $commit"*) ;; *) echo "--version does not name $commit" >&2; exit 1 ;; esac
fi
uid=$(pod run --rm --network host --entrypoint id "$image" -u)
[ "$uid" != 0 ] || { echo "the image runs as root" >&2; exit 1; }
say "runs as uid $uid"

echo "== container: the service on a data volume"
pod volume create "$volume" >/dev/null
token=$(pod run --rm --network host -v "$volume:/data" "$image" user add alice --admin 2>/dev/null)
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
url="http://127.0.0.1:$port"
# podman's complaints that no systemd runs the health check's timer (it is run by hand
# below) go to a log, shown when something fails.
start() {
  pod start "$name" >/dev/null 2>>"$work/podman.log" || { cat "$work/podman.log" >&2; exit 1; }
  for _ in $(seq 1 100); do
    curl -sf "$url/healthz" >/dev/null 2>&1 && return 0
    sleep 0.2
  done
  pod logs "$name" | tail -20
  echo "the service did not answer /healthz" >&2
  exit 1
}
pod create --name "$name" --network host -v "$volume:/data" "$image" \
  serve --listen "127.0.0.1:$port" >/dev/null
start
say "$url answers /healthz"
# The health checks of the image and of docker/compose.yaml, run in the container as Docker
# runs them (on this check's port instead of 8080).
image_health=$(pod image inspect "$image" --format '{{json .Config.Healthcheck.Test}}' |
  python3 -c 'import json, shlex, sys; t = json.load(sys.stdin); print(shlex.join(t[1:]))')
compose_health=$(python3 -c 'import sys, yaml
print(yaml.safe_load(open(sys.argv[1]))["services"]["handkin"]["healthcheck"]["test"])' \
  "$root/docker/compose.yaml")
pod exec "$name" sh -c "${image_health//8080/$port}" ||
  { echo "the image's health check fails: $image_health" >&2; exit 1; }
pod exec "$name" sh -c "${compose_health//8080/$port}" ||
  { echo "compose.yaml's health check fails: $compose_health" >&2; exit 1; }
say "the image's and compose.yaml's health checks pass in the container"

auth="Authorization: Bearer $token"
source "$root/scripts/lib/service.sh"  # api, field, upload_postures, osim_summary
state_of() { api GET "/v1/jobs/$1" | field "['state']"; }
wait_job() { # job id -> waits until it ends; fails unless it succeeded
  local state=""
  for _ in $(seq 1 600); do
    state=$(state_of "$1")
    case "$state" in succeeded) return 0 ;; failed|cancelled) api GET "/v1/jobs/$1" >&2; return 1 ;; esac
    sleep 0.5
  done
  echo "job $1 still $state" >&2
  return 1
}

# The phantom from the image itself (as root: into the host's work directory).
pod run --rm --network host --user 0 -v "$work:/out" "$image" \
  phantom --quiet --out /out/phantom --postures 6 --voxel 0.76 --acq-voxel 0.76 --no-mocap
hand=$(api POST /v1/hands '{"name": "container check", "reference_posture": "p00"}' | field "['id']")
upload_postures "$hand" "$work/phantom"
say "hand $hand: $(api GET "/v1/hands/$hand/postures" | field "['postures'].__len__()") postures uploaded"

job=$(api POST "/v1/hands/$hand/registrations" '{}' | field "['id']")
seen=""
for _ in $(seq 1 200); do
  seen=$(state_of "$job")
  [ "$seen" = running ] && break
  sleep 0.1
done
[ "$seen" = running ] || { echo "the registration was $seen, never seen running" >&2; exit 1; }
pod stop -t 60 "$name" >/dev/null 2>>"$work/podman.log"  # SIGTERM
code=$(pod inspect "$name" --format '{{.State.ExitCode}}')
[ "$code" = 0 ] || { pod logs "$name" | tail -20; echo "exit code $code after SIGTERM" >&2; exit 1; }
say "SIGTERM during registration: exit 0"
start
after=$(state_of "$job")
case "$after" in queued|running|succeeded) ;; *) echo "the job is $after after the restart" >&2; exit 1 ;; esac
say "started again on the same volume: hand $(api GET "/v1/hands/$hand" | field "['name']"), job $after"
wait_job "$job"
# Handed back at the stop, its attempt not counted: one attempt. A job left to its lease
# would have been taken over when the lease ran out, as a second attempt.
attempts=$(api GET "/v1/jobs/$job" | field "['attempts']")
[ "$attempts" = 1 ] || { echo "the registration took $attempts attempts" >&2; exit 1; }
poses=$(api GET "/v1/hands/$hand/poses?page_size=1000" | field "['poses'].__len__()")
say "registration finished after the restart in its first attempt: $poses poses"

job=$(api POST "/v1/hands/$hand/models" '{"preset": "intermediate"}' | field "['id']")
wait_job "$job"
model=$(api GET "/v1/jobs/$job" | field "['result']['model']")
say "model $model: $(api GET "/v1/models/$model" | field "['dof']") DoF"
curl -sS --fail-with-body -H "$auth" -o "$work/hand.osim.zip" "$url/v1/models/$model/osim"
osim_summary "$work/hand.osim.zip"
owner=$(pod exec "$name" stat -c %U /data/handkin.db)
[ "$owner" = handkin ] || { echo "the database belongs to $owner" >&2; exit 1; }
pod stop -t 60 "$name" >/dev/null 2>>"$work/podman.log"
pod rm -f -t 0 "$name" >/dev/null 2>&1

echo "== container: docker/compose.yaml, run by podman-compose"
# docker/compose.yaml as the README runs it, on its own network with its port published, with
# two changes: the image just built (compose's build is the --full build above) and a free
# host port instead of 8080. (A copy, not an override file: podman-compose 1.0 appends an
# override's lists to the original's, so a port could not be replaced.)
cport=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 - "$root/docker/compose.yaml" "$work/compose.yaml" "$image" "$cport" <<'PY'
import sys, yaml
src, out, image, port = sys.argv[1:]
c = yaml.safe_load(open(src))
s = c["services"]["handkin"]
assert s["ports"] == ["127.0.0.1:8080:8080"], s["ports"]
del s["build"]
s["image"] = image
s["ports"] = ["127.0.0.1:%s:8080" % port]
yaml.safe_dump(c, open(out, "w"), sort_keys=False)
PY
compose_raw() {
  podman-compose --no-ansi -p "$project" --podman-args "${pod_args[*]}" \
    -f "$work/compose.yaml" "$@"
}
# podman-compose 1.0 prints a failed podman's "exit code: N" and exits 0: that line fails here.
compose() {
  local before
  before=0  # the log's lines before this call (no log before the first)
  if [ -f "$work/compose.log" ]; then before=$(wc -l <"$work/compose.log"); fi
  compose_raw "$@" >>"$work/compose.log" 2>&1 &&
    ! tail -n +"$((before + 1))" "$work/compose.log" | grep -q '^exit code: [1-9]' ||
    { tail -30 "$work/compose.log" >&2; echo "podman-compose $* failed" >&2; exit 1; }
}
compose_cleanup() { compose_raw down -v >/dev/null 2>&1 || true; cleanup; }
trap compose_cleanup EXIT
url="http://127.0.0.1:$cport"
compose up -d --no-build
for _ in $(seq 1 100); do curl -sf "$url/healthz" >/dev/null 2>&1 && break; sleep 0.2; done
curl -sf "$url/healthz" >/dev/null || { tail -30 "$work/compose.log" >&2; echo "compose's service does not answer" >&2; exit 1; }
say "compose up: $url answers /healthz"
container=$(pod ps --filter "label=io.podman.compose.project=$project" --format '{{.Names}}' | head -1)
[ -n "$container" ] || { echo "no container of project $project" >&2; exit 1; }
pod healthcheck run "$container" >/dev/null 2>>"$work/podman.log" ||
  { echo "compose.yaml's health check fails in $container" >&2; exit 1; }
say "compose's health check passes in $container"
# The first user, as the README says: compose run --rm -T handkin user add alice --admin.
compose_raw run --rm -T --no-deps handkin user add alice --admin >"$work/compose.token" 2>>"$work/compose.log" ||
  { tail -30 "$work/compose.log" >&2; echo "compose run user add failed" >&2; exit 1; }
# The token is the line of the form handkin prints (podman-compose adds lines of its own,
# before it and after: "exit code: 0").
token=$(grep -E '^hk_[0-9a-f]{64}$' "$work/compose.token" | tail -1 || true)
[ -n "$token" ] ||
  { cat "$work/compose.token" >&2; echo "compose run printed no token" >&2; exit 1; }
auth="Authorization: Bearer $token"
hand=$(api POST /v1/hands '{"name": "compose check", "reference_posture": "p00"}' | field "['id']")
upload_postures "$hand" "$work/phantom"
say "compose run made user alice; her token made hand $hand with its postures"
compose stop
status=$(pod inspect "$container" --format '{{.State.Status}} {{.State.ExitCode}}')
[ "$status" = "exited 0" ] || { echo "compose stop: the container is $status" >&2; exit 1; }
# A new container on the same named volume: down keeps the volume (down -v would not).
compose down
compose up -d --no-build
for _ in $(seq 1 100); do curl -sf "$url/healthz" >/dev/null 2>&1 && break; sleep 0.2; done
curl -sf "$url/healthz" >/dev/null || { tail -30 "$work/compose.log" >&2; echo "compose up again: no answer" >&2; exit 1; }
n=$(api GET "/v1/hands/$hand/postures" | field "['postures'].__len__()")
[ "$n" -gt 0 ] || { echo "the hand's postures are gone after compose stop / up" >&2; exit 1; }
say "compose stop (exit 0), down, and up again (a new container on the named volume): hand $hand still has $n postures"
compose down -v
pod network rm -f "${project}_default" >/dev/null 2>>"$work/podman.log"
echo "== container: built, served, stopped and started again, and run by compose; removed"
