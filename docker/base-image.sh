#!/usr/bin/env bash
# Makes the Debian base image of docker/Dockerfile.offline without an image registry: a minimal
# Debian from the Debian archive (debootstrap --variant=minbase), imported into the engine.
#
#   docker/base-image.sh [--rootfs DIR] [--tag NAME:TAG] [--mirror URL]
#
# The root filesystem is kept in DIR (default target/lab/rootfs-bookworm) and reused while it is
# complete, so a second run only imports. Needs root (debootstrap), debootstrap and docker; the
# engine is the one of $DOCKER_HOST.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
release=bookworm
rootfs="$root/target/lab/rootfs-$release"
tag="fluentpick-base:$release"
mirror="http://deb.debian.org/debian"

die() { echo "base-image.sh: $*" >&2; exit 1; }
while [ $# -gt 0 ]; do
    case "$1" in
        --rootfs) [ $# -ge 2 ] || die "--rootfs needs a directory"; rootfs="$2"; shift 2 ;;
        --tag) [ $# -ge 2 ] || die "--tag needs NAME:TAG"; tag="$2"; shift 2 ;;
        --mirror) [ $# -ge 2 ] || die "--mirror needs a URL"; mirror="$2"; shift 2 ;;
        -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) die "unknown argument '$1' (try --help)" ;;
    esac
done
command -v debootstrap >/dev/null || die "debootstrap not found (apt-get install debootstrap)"
command -v docker >/dev/null || die "docker not found (apt-get install docker.io)"

# The marker is written last: an interrupted debootstrap is started again, not imported.
marker="$rootfs/.fluentpick-complete"
if [ ! -f "$marker" ]; then
    rm -rf "$rootfs"
    mkdir -p "$(dirname "$rootfs")"
    echo "base-image.sh: debootstrap $release into $rootfs (about a minute)" >&2
    debootstrap --variant=minbase "$release" "$rootfs" "$mirror" >"$rootfs.log" 2>&1 \
        || die "debootstrap failed, see $rootfs.log"
    # The image needs no package cache or lists; apt-get update brings the lists back.
    rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
    touch "$marker"
fi
tar --numeric-owner --exclude=./.fluentpick-complete -C "$rootfs" -c . \
    | docker import --change 'CMD ["/bin/bash"]' - "$tag" >/dev/null
echo "base-image.sh: imported $tag" >&2
