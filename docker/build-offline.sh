#!/usr/bin/env bash
# Builds fluentpick:latest (or --tag) from docker/Dockerfile.offline: the base image of
# docker/base-image.sh plus a fluentpick binary built on the host.
#
#   docker/build-offline.sh BINARY [--tag NAME:TAG] [--base NAME:TAG]
#
# The binary must be built for the base's Debian release (the host's, when that is bookworm).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
tag="fluentpick:latest"
base="fluentpick-base:bookworm"
binary=""
die() { echo "build-offline.sh: $*" >&2; exit 1; }
while [ $# -gt 0 ]; do
    case "$1" in
        --tag) [ $# -ge 2 ] || die "--tag needs NAME:TAG"; tag="$2"; shift 2 ;;
        --base) [ $# -ge 2 ] || die "--base needs NAME:TAG"; base="$2"; shift 2 ;;
        -h|--help) sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) die "unknown argument '$1' (try --help)" ;;
        *) [ -z "$binary" ] || die "one binary only"; binary="$1"; shift ;;
    esac
done
[ -n "$binary" ] || die "give the fluentpick binary (e.g. target/release/fluentpick)"
[ -x "$binary" ] || die "$binary is not an executable"

context="$(mktemp -d)"
trap 'rm -rf "$context"' EXIT
cp "$root/docker/Dockerfile.offline" "$context/Dockerfile"
cp "$binary" "$context/fluentpick"
cp -r "$root/config" "$context/config"
docker build --quiet --build-arg "BASE=$base" -t "$tag" "$context" >/dev/null
echo "build-offline.sh: built $tag from $binary" >&2
