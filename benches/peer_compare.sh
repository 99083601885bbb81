#!/usr/bin/env bash
# Side-by-side comparison with KF-GINS (issue 9): both filters on the same
# gnss-ins-sim data sets, one table per case. A bench command, not a test:
# nothing here passes or fails on the figures (it fails only when a step
# breaks or a sanity check of the data fails).
#
#   benches/peer_compare.sh [--case NAME]... [--variant blind|known]... [--repeat N] [--gnss-seeds N]
#
# --gnss-seeds N also runs every filter on N more GNSS noise realisations
# (same IMU data) and prints the spread of the figures and how often ours
# beats KF-GINS.
#
# Steps (every product lands in git-ignored folders of the clone):
#   1. .venv-peer/   Python venv with numpy (benches/peer/requirements.txt)
#   2. .peer/kf-gins KF-GINS built with cmake from ../shared/third_party/KF-GINS
#                    (GPL-3.0; an external tool run as a separate process)
#   3. cargo build --release --bin ins_gps_sim (or INS_GPS_SIM_BIN=PATH)
#   4. .peer/data/   data sets from ../shared/third_party/gnss-ins-sim
#                    (benches/peer/gen_data.py; reused while up to date)
#   5. both filters on every case and variant (benches/peer/run_bench.py);
#      the tables go to stdout and .peer/peer_compare.md, all figures to
#      .peer/peer_compare.json
#
# Environment: GNSS_INS_SIM and KF_GINS_SRC (the two source trees),
# PEER_DIR (default .peer), PEER_VENV (default .venv-peer), INS_GPS_SIM_BIN.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
export PEER_DIR=${PEER_DIR:-$repo/.peer}
venv=${PEER_VENV:-$repo/.venv-peer}
export GNSS_INS_SIM=${GNSS_INS_SIM:-$repo/../shared/third_party/gnss-ins-sim}
export KF_GINS_SRC=${KF_GINS_SRC:-$repo/../shared/third_party/KF-GINS}
mkdir -p "$PEER_DIR"

if ! "$venv/bin/python" -c 'import numpy' 2>/dev/null; then
    echo "peer_compare: creating $venv" >&2
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-cache-dir -r benches/peer/requirements.txt
fi
py="$venv/bin/python"

kfgins=$(benches/peer/build_kfgins.sh)

if [[ -n "${INS_GPS_SIM_BIN:-}" ]]; then
    ours=$INS_GPS_SIM_BIN
else
    echo "peer_compare: cargo build --release --bin ins_gps_sim" >&2
    nice cargo build --release --quiet --bin ins_gps_sim
    ours=${CARGO_TARGET_DIR:-$repo/target}/release/ins_gps_sim
fi
[[ -x "$ours" ]] || { echo "peer_compare: $ours is not an executable" >&2; exit 2; }

cases=()
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
    if [[ ${args[i]} == --case || ${args[i]} == --gnss-seeds ]]; then cases+=("${args[i]}" "${args[i + 1]:-}"); fi
done
nice "$py" benches/peer/gen_data.py --out "$PEER_DIR/data" "${cases[@]}"
"$py" benches/peer/run_bench.py --data "$PEER_DIR/data" --kf-gins "$kfgins" --ours "$ours" \
    --out "$PEER_DIR/runs" --markdown "$PEER_DIR/peer_compare.md" --json "$PEER_DIR/peer_compare.json" "$@"
echo "peer_compare: tables in $PEER_DIR/peer_compare.md, figures in $PEER_DIR/peer_compare.json" >&2
