#!/usr/bin/env bash
# Runs every fluentpick test on a fresh Debian machine: installs the system packages the tests and
# opt-in features need, the reference tools (./.venv), then the whole workspace test suite with the
# reference comparisons made mandatory (a missing reference tool fails the run instead of skipping).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

# libudev-dev + pkg-config: the `gamepad` feature (gilrs); iproute2: network namespaces for the
# multicast tests; python3-venv: the reference tools; a JDK: lcm-spy type jars; g++: ruckig;
# docker.io + debootstrap: the lab deployment brought up on a private engine (docker/); xvfb:
# lcm-spy's window in the spy test.
packages=(pkg-config libudev-dev iproute2 python3-venv default-jdk-headless g++ docker.io debootstrap xvfb)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    # An already installed JDK (any vendor) is enough for javac.
    if command -v javac >/dev/null; then
        missing=("${missing[@]/default-jdk-headless}")
    fi
    sudo=""; [[ $(id -u) -ne 0 ]] && sudo="sudo"
    if [[ -n "${missing[*]// /}" ]]; then
        echo "test.sh: installing ${missing[*]}" >&2
        $sudo apt-get update -qq
        # shellcheck disable=SC2068
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends ${missing[@]}
    fi
fi

scripts/venv.sh
export FLUENTPICK_REQUIRE_REFERENCE=1
export FLUENTPICK_VENV="$root/.venv"

cargo test --workspace --locked
# Opt-in features that need system libraries: build and test them too.
cargo test --locked -p fluentpick-teacher --features gamepad
