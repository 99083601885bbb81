#!/usr/bin/env bash
# Every test of the project, in order; exits non-zero on the first failure.
#   1. cargo test --no-default-features   the pure core alone
#   2. cargo test --lib --bins            the ROS adapter's tests (feature `ros`)
#   3. cargo build                        the node binary
#   4. the peer-comparison harness        Python unit tests (numpy venv .venv-peer)
#   5. the rclpy integration tests        pytest, inside a loopback-only network namespace
# Creates the Python venv (.venv-ros) first if it is missing.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$repo/target}
export INS_GPS_SIM_VENV=${INS_GPS_SIM_VENV:-$repo/.venv-ros}

step() { printf '\n==== %s\n' "$*"; }

step "cargo test --no-default-features (core)"
cargo test --no-default-features
# The core's integration tests do not depend on the feature and ran above;
# here the adapter's own tests (lib and binary) with the feature on.
step "cargo test --lib --bins (with the ros feature)"
cargo test --lib --bins
step "cargo build (node binary)"
cargo build --bin ins_gps_sim
step "peer-comparison harness (benches/peer/test.sh)"
benches/peer/test.sh
if [[ ! -x "$INS_GPS_SIM_VENV/bin/python" ]]; then
    step "Python venv for rclpy"
    tests/integration/setup_venv.sh "$INS_GPS_SIM_VENV"
fi
step "rclpy integration tests (network namespace, loopback only)"
rc=0
tests/integration/run.sh || rc=$?
if [[ $rc -eq 5 ]]; then
    echo "pytest collected no tests: failing" >&2
    exit 1
fi
exit $rc
