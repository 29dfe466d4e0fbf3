#!/usr/bin/env bash
# Build the Docker image without a Docker engine or an image registry, then train inside it: a
# run stopped with SIGTERM (as `docker stop` stops it) and resumed, and one episode on a Unity
# build through mlagents-envs. What works on machines like this one (reference, section 6):
#   - podman/buildah from Debian, building with --isolation chroot and the vfs storage driver;
#   - a base image made locally: debootstrap a minimal bookworm with Python 3.11, podman import;
#   - a wheelhouse built on the host (scripts/make_wheelhouse.sh), so the build downloads
#     nothing; running with `buildah run --isolation chroot` (podman run fails on rlimits here).
#
#   scripts/build_image.sh            # prints the log, the image size and the date at the end
#
# Env: IMAGE (default localhost/reacher-agent:latest), BASE (localhost/reacher-base:bookworm).
set -euo pipefail
cd "$(dirname "$0")/.."

IMAGE=${IMAGE:-localhost/reacher-agent:latest}
BASE=${BASE:-localhost/reacher-base:bookworm}
STORE=(--storage-driver vfs)
PODMAN=(podman "${STORE[@]}" --cgroup-manager cgroupfs --events-backend file)
MIRROR=${MIRROR:-http://deb.debian.org/debian}

need() { command -v "$1" >/dev/null || MISSING+=" $2"; }
MISSING=""
need podman podman; need buildah buildah; need debootstrap debootstrap
if [ -n "$MISSING" ]; then
  echo "== installing$MISSING"
  apt-get install -y -q $MISSING >/dev/null || { apt-get update -q && apt-get install -y -q $MISSING >/dev/null; }
fi

if ! "${PODMAN[@]}" image exists "$BASE"; then
  echo "== base image $BASE: debootstrap bookworm (minbase) with python3, python3-venv"
  ROOTFS=$(mktemp -d)
  chmod 755 "$ROOTFS"  # it becomes the image's /: mktemp's 0700 would lock out uid 1000
  debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates \
    bookworm "$ROOTFS" "$MIRROR" >/dev/null
  tar -C "$ROOTFS" -c . | "${PODMAN[@]}" import --change 'CMD ["/bin/bash"]' - "$BASE" >/dev/null
  rm -rf "$ROOTFS"
fi

if [ ! -d wheelhouse ] || [ -z "$(ls -A wheelhouse)" ]; then
  scripts/make_wheelhouse.sh
fi

echo "== podman build $IMAGE (no network needed: WHEELHOUSE=wheelhouse)"
START=$(date +%s)
# --layers=false: one commit per stage; vfs stores every layer as a full copy (2 GB each here)
"${PODMAN[@]}" build --isolation chroot --network host --layers=false \
  --build-arg BASE_IMAGE="$BASE" --build-arg WHEELHOUSE=wheelhouse \
  -t "$IMAGE" . 2>&1 | grep -E '^(STEP|COMMIT|Successfully)' || true
"${PODMAN[@]}" image exists "$IMAGE"
echo "== built in $(( $(date +%s) - START )) s"

echo "== image config: $("${PODMAN[@]}" image inspect --format \
  'entrypoint {{.Config.Entrypoint}} user {{.Config.User}} volumes {{.Config.Volumes}}' "$IMAGE")"
echo "== training inside the image as uid 1000 with the one command of a container that"
echo "   restarts (--resume auto): started, stopped with SIGTERM during episode 2, the same again"
RESULTS=$(mktemp -d)
chmod 777 "$RESULTS"
CTR=$(buildah "${STORE[@]}" from "$IMAGE")
trap 'buildah "${STORE[@]}" rm "$CTR" >/dev/null 2>&1 || true' EXIT
# buildah run lets the image's VOLUME /results shadow a bind mount at /results (docker run -v
# binds over it), so the host folder goes to /mnt/results and --results-dir (the last one given
# wins) points there.
RUN=(buildah "${STORE[@]}" run --isolation chroot --user 1000:1000
     --mount "type=bind,source=$RESULTS,target=/mnt/results,rw" "$CTR" --)
# torch's threads as a user's container gets them: adapted to the free cores (a fixed 2 collapsed
# beside busy neighbours, docs/benchmarks)
COMMAND=(reacher-train --results-dir /mnt/results --run-id docker --episodes 3 --resume auto)
"${RUN[@]}" "${COMMAND[@]}" &
TRAINING=$!
until grep -q '"event":"episode"' "$RESULTS/docker/metrics.jsonl" 2>/dev/null; do sleep 0.5; done
sleep 2  # into episode 2, which learns
STOPPED=$(date +%s.%N)
# the training's Python process itself, not buildah or its chroot helper (docker stop signals
# the container's PID 1, the training)
pkill -TERM -f "^/opt/venv/bin/python[0-9.]* /opt/venv/bin/reacher-train --results-dir /mnt/results --run-id docker"
set +e; wait "$TRAINING"; CODE=$?; set -e
echo "== exit code $CODE after SIGTERM, in $(awk "BEGIN {print $(date +%s.%N) - $STOPPED}") s"
ls "$RESULTS/docker/checkpoints"
echo "== the same command again"
"${RUN[@]}" "${COMMAND[@]}"
ls -l "$RESULTS/docker"
grep -c '"event":"episode"' "$RESULTS/docker/metrics.jsonl"
grep '"event":"note"' "$RESULTS/docker/metrics.jsonl"

echo "== one episode on a Unity build through mlagents-envs, headless, inside the image"
# The stand-in build, installed inside the container (its launcher names the image's Python),
# in place of a Linux Reacher build mounted at /env.
buildah "${STORE[@]}" run --isolation chroot --user 1000:1000 \
  --mount "type=bind,source=$RESULTS,target=/mnt/results,rw" "$CTR" -- sh -c \
  'reacher-standin-build --install /tmp/env && reacher-train --results-dir /mnt/results \
   --run-id docker-unity --unity-binary /tmp/env/Reacher.x86_64 --episodes 1'
ls "$RESULTS/docker-unity"

SIZE=$("${PODMAN[@]}" image inspect --format '{{.Size}}' "$IMAGE")
echo "== image $IMAGE: $(( SIZE / 1000000 )) MB; $(date -u '+%Y-%m-%d %H:%M UTC')"
