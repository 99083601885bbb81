#!/usr/bin/env bash
# Unit tests of the peer-comparison harness (compare.py, gen_data.py's
# sanity check): numpy only, a few seconds. Creates .venv-peer if missing.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
venv=${PEER_VENV:-$repo/.venv-peer}
if ! "$venv/bin/python" -c 'import numpy' 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-cache-dir -r "$here/requirements.txt"
fi
cd "$here"
export PYTHONDONTWRITEBYTECODE=1
"$venv/bin/python" -m unittest discover -s "$here" -p 'test_*.py' -v
