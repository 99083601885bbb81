#!/usr/bin/env bash
# Every test of the project, in order; exits non-zero on the first failure.
#   1. cargo test                          core + adapter unit tests, every
#                                          integration test, the binaries
#                                          (feature `ros`, the default)
#   2. cargo test --no-default-features --lib
#                                          the core's unit tests without ROS
#   3. the integration tests name nothing of the ROS adapter (checked here),
#      (the library differs only by its `ros` module), so step 1 ran them on
#      the same core code as `cargo test
#      --no-default-features` would: they are not compiled a second time
#   4. the rclpy integration tests         pytest, inside a loopback-only network namespace
# One build configuration does the heavy work (step 1 also builds the node
# binary that step 4 starts); step 2 adds the core library once more,
# without the feature. Creates the Python venv (.venv-ros) first if it is
# missing. Tests leave nothing in the temp directory.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$repo/target}
export INS_GPS_SIM_VENV=${INS_GPS_SIM_VENV:-$repo/.venv-ros}

step() { printf '\n==== %s\n' "$*"; }

step "cargo test (core, adapter, integration tests, binaries; feature ros)"
cargo test
step "cargo test --no-default-features --lib (the core alone)"
cargo test --no-default-features --lib
step "integration tests independent of the ros feature"
if grep -lE 'ins_gps_sim::ros\b|cfg\(feature' tests/*.rs tests/*/mod.rs benches/*.rs examples/*.rs; then
    echo "the files above use the ROS adapter or the feature: they would need their own no-ROS build" >&2
    exit 1
fi
# The node binary (already built by step 1: this only checks it is fresh).
cargo build --bin ins_gps_sim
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
