#!/usr/bin/env bash
# Creates (or refreshes) the project-local Python environment ./.venv with the reference tools:
# PyPI `lcm` (lcm-gen, lcm-logger, lcm-logplayer, lcm-spy, Python bindings) and scikit-learn.
# Idempotent: does nothing when .venv already matches scripts/requirements.txt.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
req="$root/scripts/requirements.txt"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$req" | cut -d' ' -f1)"
if [[ -x "$venv/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
    exit 0
fi
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req"
echo "$want" > "$stamp"
echo "venv: $venv ready" >&2
