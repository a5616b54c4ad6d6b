#!/usr/bin/env bash
# Side-by-side bus benchmark against the reference LCM (PyPI lcm 1.5.3), inside a private
# network namespace (multicast never leaves it):
#   1. `fluentpick bench bus` (memq and udpm, fluentpick on both ends);
#   2. the reference C publisher (scripts/lcm_bench_pub.c, built against the wheel's liblcm)
#      sends 20,000 x 200 B at 10 kHz and 40 x 1 MiB at 20 Hz on the default URL, while the
#      reference lcm-logger and `fluentpick log record` both record it; then both logs are
#      analysed for loss and latency (log timestamp minus send time).
# Needs root (ip netns), gcc, and the venv (scripts/venv.sh). Usage: scripts/bench_bus.sh [N_SMALL N_LARGE]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
n_small="${1:-20000}"
n_large="${2:-40}"
[[ $(id -u) -eq 0 ]] || { echo "bench_bus.sh: needs root for ip netns" >&2; exit 1; }
"$root/scripts/venv.sh"
site="$(echo "$root"/.venv/lib/python3*/site-packages)"
[[ -f "$site/lib/liblcm.so" && -f "$site/include/lcm/lcm.h" ]] || { echo "liblcm not found in $site" >&2; exit 1; }

work="$(mktemp -d)"
ns="fp-benchsh-$$-0"
cleanup() {
    for p in ${logger_pid:-} ${record_pid:-}; do kill "$p" 2>/dev/null || true; done
    ip netns delete "$ns" 2>/dev/null || true
    rm -rf "$work"
}
trap cleanup EXIT

echo "== building" >&2
(cd "$root" && cargo build --release -q -p fluentpick)
fp="${CARGO_TARGET_DIR:-$root/target}/release/fluentpick"
gcc -O2 -Wall -o "$work/lcm_bench_pub" "$root/scripts/lcm_bench_pub.c" \
    -I"$site/include" -L"$site/lib" -llcm -Wl,-rpath,"$site/lib"

echo "== fluentpick bench bus (memq, and udpm in its own namespace)"
"$fp" bench bus --small "$n_small" --large "$n_large"

ip netns add "$ns"
ip -n "$ns" link set lo up
ip -n "$ns" route add 224.0.0.0/4 dev lo
inns() { ip netns exec "$ns" "$@"; }

echo
echo "== reference C publisher -> reference lcm-logger and fluentpick log record (default URL)"
# `ip netns exec` execs the program, so $! is the recorder itself (not a subshell)
ip netns exec "$ns" "$site/bin/lcm-logger" -f -q "$work/reference.lcm" & logger_pid=$!
ip netns exec "$ns" "$fp" log record "$work/fluentpick.lcm" 2>"$work/record.err" & record_pid=$!
sleep 2 # both subscribed (lcm-logger runs a self test first)
inns "$work/lcm_bench_pub" "" "$n_small" 10000 "$n_large" 20
sleep 1
kill -TERM "$logger_pid" "$record_pid"
wait "$logger_pid" || true
wait "$record_pid" || true
logger_pid="" record_pid=""
cat "$work/record.err" >&2
"$fp" bench bus --analyze "$work/reference.lcm" "$work/fluentpick.lcm" \
    --expect-small "$n_small" --expect-large "$n_large"
