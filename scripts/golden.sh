#!/usr/bin/env bash
# Re-records the golden logs of the replay tests (tests/golden/*.lcmlog.gz): for each scenario,
# a short `fluentpick demo` run (the demonstration, one corrected round, one execution) in
# lockstep, gzip-compressed. Run it after a change that alters the closed-loop run on purpose;
# `fluentpick replay LOG --node NODE --bless` rewrites one node's expected outputs instead.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
cargo build --release --locked -p fluentpick
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
# One demonstration only: at the one-round limit the teacher would otherwise start over.
echo "restarts = 0" >"$out/teacher-model.toml"
for scenario in grocery table2-rigid-900g; do
    target/release/fluentpick demo --scenario "config/scenarios/$scenario.toml" \
        --teacher-model "$out/teacher-model.toml" \
        --max-rounds 1 --executions 1 --out "$out/$scenario" >/dev/null
    gzip -9 -n -c "$out/$scenario/demo.lcmlog" >"tests/golden/$scenario.lcmlog.gz"
    echo "tests/golden/$scenario.lcmlog.gz: $(stat -c %s "tests/golden/$scenario.lcmlog.gz") bytes"
done
