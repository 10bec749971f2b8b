#!/usr/bin/env bash
# Builds the container image from docker/Dockerfile with Podman and runs it: what CI does on a
# machine without a Docker daemon or Docker Hub (docker/README.md, "Podman").
#
#   1. base image: debian:12 and debian:12-slim made from Debian's mirror with debootstrap, only
#      when Podman does not have them yet (they stay in Podman's storage: the cache);
#   2. build: `podman build --isolation chroot` with RCNAV_SKIP_TESTS=1 (the tests ran outside)
#      and the host's CA bundle for npm behind a TLS-intercepting proxy;
#   3. run with runc and host networking, the server bound to 127.0.0.1 on a free port;
#      /healthz, the bundled data, a simulate job and a train job on a task dataset whose result's
#      train_nmse is checked against the tutorial's number; with MPI, a 2-rank sweep inside it;
#      SIGTERM must stop it within its grace.
#
# Every wait is bounded; the container and the temporary files are removed on exit. Prints the
# base image time, the build time and the image size; non-zero with the reason (and the
# container's log) on any failure. Needs root (debootstrap, rootful Podman); tests/container.sh
# is run by scripts/test.sh (RCNAV_SKIP_CONTAINER=1 skips it there), not by ctest.
#
# Environment: RCNAV_IMAGE [localhost/rcnav:test], RCNAV_DEBIAN_MIRROR [http://deb.debian.org/debian],
# RCNAV_CONTAINER_BUILD_TIMEOUT [3600 s], RCNAV_CONTAINER_NO_CACHE=1 (build without Podman's layer
# cache: a cold build; the base image is still reused).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
IMAGE="${RCNAV_IMAGE:-localhost/rcnav:test}"
MIRROR="${RCNAV_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
BUILD_TIMEOUT="${RCNAV_CONTAINER_BUILD_TIMEOUT:-3600}"
BASE=docker.io/library/debian:12
BASE_SLIM=docker.io/library/debian:12-slim
HOST_CA=/etc/ssl/certs/ca-certificates.crt
GRACE=5         # the server's --grace (running jobs); it must be gone well within STOP_WAIT
STOP_WAIT=30
NAME="rcnav-container-test-$$"
WORK="$(mktemp -d /tmp/rcnav-container.XXXXXX)"
STARTED=""

say() { echo "container: $*"; }

show_logs() {
  if [ -n "$STARTED" ]; then
    echo "---- container log (last 60 lines) ----" >&2
    timeout 20 podman logs --tail 60 "$NAME" >&2 2>&1 || true
    echo "---------------------------------------" >&2
  fi
}

fail() {
  echo "container: FAILED: $*" >&2
  show_logs
  exit 1
}

cleanup() {
  if [ -n "$STARTED" ]; then
    timeout 60 podman rm -f -v "$NAME" >/dev/null 2>&1 || true
  fi
  # a debootstrap that was interrupted may leave /proc or /sys mounted in its root: unmount
  # first, and never cross into another file system while removing
  if [ -d "$WORK/rootfs" ]; then
    findmnt -rn -o TARGET | grep "^$WORK/rootfs/" | sort -r | while read -r m; do
      umount -l "$m" 2>/dev/null || true
    done
  fi
  rm -rf --one-file-system "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

[ "$(id -u)" -eq 0 ] || fail "needs root (debootstrap and rootful Podman)"
for tool in podman debootstrap runc curl; do
  command -v "$tool" >/dev/null || fail "$tool is not installed (bash scripts/setup.sh installs it)"
done
PY=/usr/bin/python3
[ -x "$PY" ] || fail "no $PY (bash scripts/setup.sh installs it)"

# runc without default ulimits or a pids limit: the default runtime (crun) and the defaults fail
# on this machine kind (setrlimit not permitted, hybrid cgroups)
printf '[containers]\ndefault_ulimits = []\npids_limit = 0\n' > "$WORK/containers.conf"
export CONTAINERS_CONF="$WORK/containers.conf"

# ---- 1. base image ------------------------------------------------------------------------------
BASE_S=cached
if podman image exists "$BASE" && podman image exists "$BASE_SLIM"; then
  say "base images $BASE and $BASE_SLIM present (cached)"
else
  say "making $BASE and $BASE_SLIM with debootstrap from $MIRROR"
  t0=$(date +%s)
  timeout 1200 debootstrap --variant=minbase bookworm "$WORK/rootfs" "$MIRROR" > "$WORK/debootstrap.log" 2>&1 ||
    { tail -30 "$WORK/debootstrap.log" >&2; fail "debootstrap failed or took over 20 min (log above)"; }
  # the apt sources of the official image: bookworm, its updates and the security archive
  rm -f "$WORK/rootfs/etc/apt/sources.list"
  cat > "$WORK/rootfs/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $MIRROR
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: ${MIRROR%/debian}/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  # apt as in the official image: no downloaded packages or package caches kept, no translations
  cat > "$WORK/rootfs/etc/apt/apt.conf.d/docker-clean" <<'EOF'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
EOF
  echo 'Acquire::Languages "none";' > "$WORK/rootfs/etc/apt/apt.conf.d/docker-no-languages"
  echo 'Apt::AutoRemove::SuggestsImportant "false";' > "$WORK/rootfs/etc/apt/apt.conf.d/docker-autoremove-suggests"
  rm -rf "$WORK/rootfs/var/lib/apt/lists/"* "$WORK/rootfs/var/cache/apt/archives/"*.deb "$WORK/rootfs/var/cache/apt/"*.bin
  CHANGES=(--change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' --change 'CMD ["bash"]')
  tar -C "$WORK/rootfs" -c . | podman import -q "${CHANGES[@]}" - "$BASE" > /dev/null ||
    fail "podman import of $BASE failed"
  # -slim as the official one: no documentation, manual pages or translations (kept out of every
  # package installed later too)
  cat > "$WORK/rootfs/etc/dpkg/dpkg.cfg.d/docker" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
EOF
  find "$WORK/rootfs/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
  rm -rf "$WORK/rootfs/usr/share/man/"* "$WORK/rootfs/usr/share/info/"* "$WORK/rootfs/usr/share/groff/"* \
    "$WORK/rootfs/usr/share/lintian/"*
  find "$WORK/rootfs/usr/share/locale" -mindepth 1 -maxdepth 1 -not -name locale.alias -exec rm -rf {} +
  tar -C "$WORK/rootfs" -c . | podman import -q "${CHANGES[@]}" - "$BASE_SLIM" > /dev/null ||
    fail "podman import of $BASE_SLIM failed"
  rm -rf --one-file-system "$WORK/rootfs"
  BASE_S=$(( $(date +%s) - t0 ))
  say "base images made in $BASE_S s"
fi

# ---- 2. build -----------------------------------------------------------------------------------
BUILD_ARGS=(--isolation chroot --format docker -f "$ROOT/docker/Dockerfile"
  --ignorefile "$ROOT/docker/Dockerfile.dockerignore" --build-arg RCNAV_SKIP_TESTS=1 -t "$IMAGE")
if [ -f "$HOST_CA" ]; then
  # npm reaches its registry through a proxy whose CA the host trusts; nothing of it stays in the image
  # (mounted outside /etc/ssl/certs, so that no stage's update-ca-certificates links it)
  BUILD_ARGS+=(-v "$HOST_CA:/host-ca.crt:ro" --build-arg NODE_EXTRA_CA_CERTS=/host-ca.crt)
fi
if [ "${RCNAV_CONTAINER_NO_CACHE:-0}" = 1 ]; then BUILD_ARGS+=(--no-cache); fi
OLD_ID="$(podman image inspect -f '{{.Id}}' "$IMAGE" 2>/dev/null || true)"
say "building $IMAGE from $ROOT (its steps, seconds since the start)"
t0=$(date +%s)
set +e  # the build's steps as they start (the whole log on failure)
timeout "$BUILD_TIMEOUT" podman build "${BUILD_ARGS[@]}" "$ROOT" 2>&1 | tee "$WORK/build.log" |
  grep --line-buffered -E '^(\[[0-9]+/[0-9]+\] )?(STEP|COMMIT) ' |
  while IFS= read -r line; do printf '  %4d s  %.150s\n' "$(( $(date +%s) - t0 ))" "$line"; done
rc=${PIPESTATUS[0]}
set -e
BUILD_S=$(( $(date +%s) - t0 ))
if [ "$rc" -ne 0 ]; then
  tail -40 "$WORK/build.log" >&2
  [ "$rc" -eq 124 ] && fail "podman build took over $BUILD_TIMEOUT s"
  fail "podman build failed (exit $rc; the end of its log above)"
fi
NEW_ID="$(podman image inspect -f '{{.Id}}' "$IMAGE")"
if [ -n "$OLD_ID" ] && [ "$OLD_ID" != "$NEW_ID" ]; then
  podman rmi "$OLD_ID" > /dev/null 2>&1 || true  # the image this tag named before (if unused)
fi
SIZE_B="$(podman image inspect -f '{{.Size}}' "$IMAGE")"
SIZE_MB=$(( SIZE_B / 1000000 ))
say "build $BUILD_S s, image $IMAGE ${NEW_ID:0:12} $SIZE_MB MB ($SIZE_B bytes)"
podman image inspect "$IMAGE" > "$WORK/inspect.json"
"$PY" -c "import json,sys; d=json.load(open('$WORK/inspect.json'))[0]
sys.exit(0 if d.get('Healthcheck') or d.get('Config', {}).get('Healthcheck') else 1)" ||
  fail "the image has no HEALTHCHECK (the OCI format drops it: --format docker)"

# ---- 3. run -------------------------------------------------------------------------------------
# host networking: the server's port is the machine's, so it binds 127.0.0.1 (the image's own
# entrypoint binds 0.0.0.0:8080) and port 0, and reads the port the kernel gave it from the log
# (no race with another test picking the same free port). The health check's timer needs systemd:
# off here (its URL is the image's port anyway), its command (curl in the image) is run below.
timeout 120 podman run -d --name "$NAME" --runtime runc --network=host --no-healthcheck \
  --entrypoint rcnav "$IMAGE" serve --host 127.0.0.1 --port 0 --data-dir /data --web-dir /src/web \
  --workers 1 --grace "$GRACE" > /dev/null || fail "podman run failed"
STARTED=1
PORT=""
t0=$(date +%s)
for _ in $(seq 1 120); do  # 60 s
  if [ "$(timeout 20 podman inspect -f '{{.State.Running}}' "$NAME" 2>/dev/null)" != true ]; then
    fail "the container exited at start"
  fi
  PORT="$(timeout 20 podman logs "$NAME" 2>/dev/null | sed -n 's/^port \([0-9]*\)$/\1/p' | head -1)"
  if [ -n "$PORT" ] && curl -fsS --max-time 5 "http://127.0.0.1:$PORT/healthz" > "$WORK/body" 2>/dev/null; then break; fi
  sleep 0.5
done
[ -s "$WORK/body" ] || fail "no answer on /healthz within 60 s (port '${PORT}')"
B="http://127.0.0.1:$PORT"
"$PY" -c "import json,sys; j=json.load(open('$WORK/body')); sys.exit(0 if j['status']=='ok' and j['accepting'] else 1)" ||
  fail "/healthz: $(cat "$WORK/body")"
say "server on $B, /healthz ok after $(( $(date +%s) - t0 )) s"

# req METHOD PATH [BODY] -> STATUS, the body in $WORK/body
req() {
  local args=(-s -o "$WORK/body" -w '%{http_code}' --max-time 30 -X "$1")
  if [ -n "${3-}" ]; then args+=(-H 'Content-Type: application/json' --data-binary "$3"); fi
  STATUS="$(curl "${args[@]}" "$B$2" || echo 000)"
}
jget() { "$PY" -c "import json; j=json.load(open('$WORK/body')); print($1)"; }
expect() {  # STATUS METHOD PATH [BODY]
  local want="$1"; shift
  req "$@"
  [ "$STATUS" = "$want" ] || fail "$1 $2 -> $STATUS (want $want): $(head -c 400 "$WORK/body")"
}
wait_job() {  # ID: polls to a final state (120 s); it must be succeeded
  local state=""
  for _ in $(seq 1 240); do
    expect 200 GET "/v1/jobs/$1"
    state="$(jget "j['state']")"
    case "$state" in succeeded) return 0 ;; failed|cancelled) fail "job $1 $state: $(head -c 600 "$WORK/body")" ;; esac
    sleep 0.5
  done
  fail "job $1 not finished within 120 s (state $state)"
}

# the health check's command exists in the image, and the server does not run as root
timeout 30 podman exec "$NAME" curl -fsS "$B/healthz" > /dev/null || fail "curl inside the container (the HEALTHCHECK's command)"
[ "$(timeout 30 podman exec "$NAME" id -u)" != 0 ] || fail "the server runs as root in the container"
# the bundled data the binary finds at its build paths: environments, presets, the web page
expect 200 GET /v1/environments
[ "$(jget "len(j['items'])")" -gt 0 ] || fail "no bundled environments"
expect 200 GET /v1/experiments
[ "$(jget "len(j['items'])")" -gt 0 ] || fail "no bundled experiment presets"
req GET /
[ "$STATUS" = 200 ] && grep -qi '<html' "$WORK/body" || fail "GET / -> $STATUS: no web page"
# the plotting library at the versioned URL the page names (the server reads the version from
# node_modules/plotly.js-dist-min/package.json)
PLOTLY="$(grep -o 'vendor/plotly-[^"]*\.min\.js' "$WORK/body" | head -1)"
[ -n "$PLOTLY" ] || fail "the page names no vendor/plotly-<version>.min.js"
expect 200 GET "/$PLOTLY"
[ "$(stat -c %s "$WORK/body")" -gt 1000000 ] || fail "/$PLOTLY is not the plotting library"

# a small simulate job (the simulator on a bundled environment)
expect 202 POST /v1/jobs '{"kind": "simulate", "environment": "e1", "seed": 3, "steps": 2000}'
SIM="$(jget "j['id']")"
wait_job "$SIM"
expect 200 GET "/v1/jobs/$SIM/result"
[ "$(jget "len(j['datasets'])")" = 1 ] && [ "$(jget "len(j['arrays']['trajectories'][0]['x'])")" -gt 0 ] ||
  fail "simulate result without its dataset or trajectory"

# a train job on the Mackey-Glass task dataset (OpenBLAS, the ridge solve): docs/tutorial.md's
# reservoir, whose train_nmse there is 2.504520573597234e-06 (a -march=native build; this image's
# generic x86-64-v2 build may differ in the last digits)
expect 201 POST /v1/datasets/tasks '{"task": "mackey_glass", "length": 6000, "seed": 1}'
DS="$(jget "j['id']")"
expect 202 POST /v1/jobs "{\"kind\": \"train\", \"dataset\": \"$DS\", \"inputs\": [], \"outputs\": [\"x\"],
  \"reservoir\": {\"size\": 400, \"seed\": 1, \"feedback\": true, \"spectral_radius\": 1.1, \"leak_rate\": 0.5},
  \"readout\": {\"cv\": null, \"ridge\": {\"lambda\": 1e-5}}, \"washout\": 100, \"end\": 5000}"
TRAIN="$(jget "j['id']")"
wait_job "$TRAIN"
expect 200 GET "/v1/jobs/$TRAIN/result"
NMSE="$(jget "j['metrics']['train_nmse']")"
"$PY" -c "import sys; v=float('$NMSE'); ref=2.504520573597234e-06; sys.exit(0 if abs(v-ref) <= 1e-3*ref else 1)" ||
  fail "train job's train_nmse $NMSE, want 2.5045e-06 (within 0.1 %)"
[ "$(jget "j['model']")" != "" ] || fail "train result names no model"
say "simulate $SIM and train $TRAIN succeeded; train_nmse $NMSE (tutorial: 2.504520573597234e-06)"

# Open MPI in the image (libopenmpi3, openmpi-bin): when rcnav links libmpi, a small sweep over
# `mpirun -np 2` inside the container gives the result of one process (tests/mpi.sh checks the
# MPI runs themselves in depth, outside)
MPI_CHECK='set -euo pipefail
cd "$(mktemp -d)"
rcnav dataset task mackey_glass --length 2000 --seed 1 --data-dir data > ds.txt
DS=$(grep -o "ds_[0-9a-f]*" ds.txt | head -1)
printf "{\"kind\": \"sweep\", \"dataset\": \"%s\", \"inputs\": [], \"outputs\": [\"x\"], \"reservoir\": {\"size\": 60, \"feedback\": true},
 \"end\": 1500, \"grid\": {\"spectral_radius\": [0.8, 0.9, 1.0, 1.1]}, \"seeds\": 1, \"batch_points\": 1}" "$DS" > sweep.json
rcnav sweep sweep.json --data-dir data --out one --quiet --top 1
mpirun -np 2 --oversubscribe rcnav sweep sweep.json --data-dir data --out two --quiet --top 1 --threads 1 < /dev/null
cmp one/result.json two/result.json
grep -q "\"ranks\":2" two/run.json || { echo "two/run.json: not 2 ranks: $(head -c 300 two/run.json)"; exit 1; }
echo "mpi check done"'
if timeout 30 podman exec "$NAME" sh -c 'ldd /usr/local/bin/rcnav | grep -q libmpi'; then
  timeout 300 podman exec "$NAME" bash -c "$MPI_CHECK" > "$WORK/mpi.log" 2>&1 < /dev/null && grep -q '^mpi check done$' "$WORK/mpi.log" ||
    { tail -30 "$WORK/mpi.log" >&2; fail "the 2-rank sweep inside the container (its output above)"; }
  say "mpirun -np 2 rcnav sweep inside the container: the result of one process"
else
  say "rcnav does not link MPI (RCNAV_MPI off): no mpirun check"
fi

# ---- 4. stop on SIGTERM -------------------------------------------------------------------------
t0=$(date +%s)
timeout 30 podman kill -s TERM "$NAME" > /dev/null || fail "podman kill -s TERM failed"
CODE="$(timeout "$STOP_WAIT" podman wait "$NAME" 2>/dev/null)" ||
  fail "still running $STOP_WAIT s after SIGTERM (its --grace is $GRACE s)"
STOP_S=$(( $(date +%s) - t0 ))
[ "$CODE" = 0 ] || fail "exit status $CODE after SIGTERM (want 0)"
timeout 20 podman logs "$NAME" 2>&1 | grep -q 'stopped' || fail "the log does not say the server stopped"
say "stopped on SIGTERM in $STOP_S s, exit status 0"
say "passed: base image ${BASE_S}$([ "$BASE_S" = cached ] || echo " s"), build $BUILD_S s, image $SIZE_MB MB"
