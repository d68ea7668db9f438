#!/bin/sh
# Build and check the BlueOS image (deploy/blueos/Dockerfile) for one architecture with podman on a machine
# that reaches Debian's archive and PyPI but no container registry, the ARM ones under qemu-user through
# binfmt_misc (Debian: apt-get install podman qemu-user-static binfmt-support debootstrap). docs/deploy.md,
# "Image, per architecture", has the commands as run, their wall times and results. Run as root from the
# repository root:
#   deploy/blueos/build-local-podman.sh base  ARCH   # debian:trixie-slim made with debootstrap, imported
#   deploy/blueos/build-local-podman.sh build ARCH   # podman build of deploy/blueos/Dockerfile
#   deploy/blueos/build-local-podman.sh check ARCH   # the CLI, check-config and replay in the image's files
#   deploy/blueos/build-local-podman.sh health ARCH  # podman run of the simulated rig; the HEALTHCHECK
# ARCH: arm64, armhf (linux/arm/v7) or amd64. Environment:
#   WORK        where the root file systems go (default /var/tmp/north-finder-image)
#   MIRROR      Debian mirror (default http://deb.debian.org/debian)
#   BUILD_OPTS  more `podman build` options, e.g. -v mounts of a TLS proxy's CA bundle and /etc/pip.conf
#   TAG         image name (default localhost/blueos-north-finder:0.1.0-ARCH)
#   RUN_OPTS    more `podman run` options for `health`, e.g. --runtime=runc and --ulimit within the limits
# With a registry and docker buildx, the Dockerfile's own header is the way to build; this script only
# stands in for `FROM debian:trixie-slim` and `docker run` where those are not available.
set -eu

usage() { sed -n '7,11p' "$0" >&2; exit 2; }
[ $# -eq 2 ] || usage
step=$1 arch=$2
case $arch in
    arm64) platform=linux/arm64 import_arch="--arch arm64" ;;
    armhf) platform=linux/arm/v7 import_arch="--arch arm --variant v7" ;;
    amd64) platform=linux/amd64 import_arch="--arch amd64" ;;
    *) usage ;;
esac
WORK=${WORK:-/var/tmp/north-finder-image}
MIRROR=${MIRROR:-http://deb.debian.org/debian}
BUILD_OPTS=${BUILD_OPTS:-}
RUN_OPTS=${RUN_OPTS:-}
TAG=${TAG:-localhost/blueos-north-finder:0.1.0-$arch}
root=$WORK/root-$arch
base=localhost/debian:trixie-slim-$arch

case $step in
base)
    # The same kind of base as Docker Hub's debian:trixie-slim: minbase (apt, dpkg, no Python), no
    # documentation, manuals or translations (debuerreotype's scripts/.slimify-excludes and -includes, as
    # dpkg path excludes for what the image's apt-get installs later), no apt lists.
    [ ! -e "$root" ] || { echo "$root exists: remove it first" >&2; exit 1; }
    mkdir -p "$WORK"
    debootstrap --foreign --arch="$arch" --variant=minbase trixie "$root" "$MIRROR"
    mkdir -p "$root/etc/dpkg/dpkg.cfg.d"
    cat > "$root/etc/dpkg/dpkg.cfg.d/slim" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/lintian/overrides/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
path-exclude /usr/share/man/*
EOF
    # The second stage runs the target's own binaries: natively on amd64, through qemu-user elsewhere
    # (binfmt_misc with the F flag, so the interpreter works inside the chroot).
    chroot "$root" /debootstrap/debootstrap --second-stage
    # What the first stage unpacked before dpkg read the excludes.
    find "$root/usr/share/doc" -mindepth 1 ! -type d ! -name copyright -delete
    find "$root/usr/share/locale" -mindepth 1 ! -type d ! -name locale.alias -delete
    rm -rf "$root"/usr/share/groff/* "$root"/usr/share/info/* "$root"/usr/share/linda/* \
        "$root"/usr/share/lintian/overrides/* "$root"/usr/share/man/*
    find "$root/usr/share/doc" "$root/usr/share/locale" -mindepth 1 -type d -empty -delete
    rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/*.bin "$root"/var/cache/apt/archives/*.deb
    # shellcheck disable=SC2086
    tar -C "$root" --numeric-owner -c . | podman import $import_arch --change 'CMD ["bash"]' - "$base"
    podman image inspect --format '{{.Os}}/{{.Architecture}} {{.Size}} bytes' "$base"
    ;;
build)
    # The Dockerfile names debian:trixie-slim in both stages: point that name at this architecture's base.
    podman tag "$base" localhost/debian:trixie-slim
    # --isolation=chroot: podman's default runtime (crun) needs cgroups this kind of sandbox may lack;
    # --format docker: OCI images drop HEALTHCHECK.
    # shellcheck disable=SC2086
    podman build --isolation=chroot --format docker --pull=never --platform "$platform" \
        -f deploy/blueos/Dockerfile $BUILD_OPTS -t "$TAG" .
    podman image inspect --format '{{.Os}}/{{.Architecture}} {{.Size}} bytes' "$TAG"
    ;;
check)
    # The image's file system, run with chroot (qemu-user through binfmt_misc for ARM) instead of
    # `podman run`, which needs what a sandbox may not allow (crun's setrlimit and cgroups; docs/deploy.md
    # has the runc and --ulimit options that ran it there): a container is created, never started, and
    # its writable root mounted. The golden recording is copied in (.dockerignore keeps
    # tests/ out of the image).
    ctr=$(podman create "$TAG")
    mnt=$(podman mount "$ctr")
    mount -t proc proc "$mnt/proc"
    mount --bind /dev "$mnt/dev"
    trap 'umount "$mnt/dev" "$mnt/proc"; podman umount "$ctr" >/dev/null; podman rm "$ctr" >/dev/null' EXIT
    cp -r tests/data/golden-recording "$mnt/tmp/golden-recording"
    in_image() { chroot "$mnt" /usr/bin/env -i PATH=/opt/north-finder/bin:/usr/bin:/bin HOME=/tmp "$@"; }
    # Peak RSS as the kernel counts it (under qemu-user: the emulator's own memory included), wall time.
    measured() {
        t0=$(date +%s)
        in_image python3 -c 'import resource, subprocess, sys
r = subprocess.run(sys.argv[1:])
print("peak RSS", resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss // 1024, "MiB", file=sys.stderr)
sys.exit(r.returncode)' "$@"
        echo "$*: $(( $(date +%s) - t0 )) s wall" >&2
    }
    in_image uname -m
    in_image north-finder --version
    in_image north-finder check-config --config /etc/north-finder/blueos.yaml
    in_image python3 -c 'import gpiod, spidev, smbus2, numpy, scipy, sys
print("python", sys.version.split()[0], "numpy", numpy.__version__, "scipy", scipy.__version__)'
    measured north-finder replay /tmp/golden-recording --json
    measured north-finder run --laps 1 --json --out /tmp/runs
    ;;
health)
    # The image's HEALTHCHECK against a running service: the shipped config/sim.yaml (simulated rig and
    # autopilot, so no device is needed) in real time, with the page where the check asks
    # (127.0.0.1:8099, as config/blueos.yaml); then a container with no service, whose check must fail.
    py='import os, yaml
c = yaml.safe_load(open("/etc/north-finder/sim.yaml"))
c["simulation"]["real_time"] = True
c["recordings_dir"] = "/tmp/runs"
c["service"]["web"] = {"enabled": True, "bind": "127.0.0.1", "port": 8099}
yaml.safe_dump(c, open("/tmp/sim-web.yaml", "w"))
os.execvp("north-finder", ["north-finder", "run", "--config", "/tmp/sim-web.yaml"])'
    # shellcheck disable=SC2086
    ctr=$(podman run -d $RUN_OPTS --network host "$TAG" python3 -c "$py")
    trap 'podman rm -f "$ctr" >/dev/null' EXIT
    t0=$(date +%s)
    until podman healthcheck run "$ctr" >/dev/null 2>&1; do
        [ $(( $(date +%s) - t0 )) -lt 300 ] || { podman logs --tail 20 "$ctr" >&2; echo "not healthy in 300 s" >&2; exit 1; }
        sleep 5
    done
    echo "healthy after $(( $(date +%s) - t0 )) s: $(podman inspect --format '{{.State.Health.Status}}' "$ctr")"
    # What `docker stop` sends by default: SIGTERM, SIGKILL after 10 s.
    t0=$(date +%s)
    podman stop -t 10 "$ctr" >/dev/null
    echo "stopped in $(( $(date +%s) - t0 )) s, exit code $(podman inspect --format '{{.State.ExitCode}}' "$ctr")"
    podman rm "$ctr" >/dev/null
    # shellcheck disable=SC2086
    ctr=$(podman run -d $RUN_OPTS --network host "$TAG" sleep 300)
    trap 'podman rm -f -t 0 "$ctr" >/dev/null' EXIT
    if podman healthcheck run "$ctr" >/dev/null 2>&1; then echo "healthy with no service" >&2; exit 1; fi
    # (its status stays "starting": failures in the HEALTHCHECK's start period do not count)
    echo "no service: the check fails, status $(podman inspect --format '{{.State.Health.Status}}' "$ctr")"
    ;;
*) usage ;;
esac
