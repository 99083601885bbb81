#!/usr/bin/env bash
# Regenerates the README parameter table from the registry (between the markers).
set -euo pipefail
cd "$(dirname "$0")/.."
# Default features: the example is built by `cargo test` (tests/run_all.sh step 1).
table=$(cargo run -q --example params_table)
python3 - "$table" <<'PY'
import sys
t = sys.argv[1].rstrip() + "\n"
s = open("README.md").read()
a = s.index("<!-- params-table:start"); a = s.index("\n", a) + 1
b = s.index("<!-- params-table:end -->")
open("README.md", "w").write(s[:a] + t + s[b:])
PY
