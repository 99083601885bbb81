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
#   4. the peer-comparison harness         Python unit tests (numpy venv .venv-peer)
#   5. the rclpy integration tests         pytest, inside a loopback-only network
#                                          namespace (with PX4 SITL for test_px4*)
#   6. the fast subset of 5 with the ROS 2 Jazzy rclpy wheels (.venv-ros-jazzy)
# One build configuration does the heavy work (step 1 also builds the node
# binary that step 5 starts); step 2 adds the core library once more,
# without the feature. Creates the Python venvs (.venv-ros, .venv-ros-jazzy)
# first if they are missing or older than their requirements file. Tests
# leave nothing in the temp directory.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$repo/target}
export INS_GPS_SIM_VENV=${INS_GPS_SIM_VENV:-$repo/.venv-ros}
jazzy_venv=${INS_GPS_SIM_VENV_JAZZY:-$repo/.venv-ros-jazzy}

# venv_stale VENV REQUIREMENTS: missing, or made from another requirements file.
venv_stale() {
    [[ ! -x "$1/bin/python" ]] || [[ "$(cat "$1/.requirements.sha256" 2>/dev/null)" != "$(sha256sum "$2" | cut -d' ' -f1)" ]]
}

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
step "peer-comparison harness (benches/peer/test.sh)"
benches/peer/test.sh
if venv_stale "$INS_GPS_SIM_VENV" tests/integration/requirements.txt; then
    step "Python venv for rclpy (ROS 2 Kilted)"
    tests/integration/setup_venv.sh "$INS_GPS_SIM_VENV"
fi
if venv_stale "$jazzy_venv" tests/integration/requirements-jazzy.txt; then
    step "Python venv for rclpy (ROS 2 Jazzy)"
    tests/integration/setup_venv.sh --jazzy "$jazzy_venv"
fi

# pytest_run LABEL VENV [PYTEST ARGS]: exit 5 (no test collected) is a failure.
pytest_run() {
    local label=$1 venv=$2 rc=0
    shift 2
    step "$label"
    INS_GPS_SIM_VENV=$venv tests/integration/run.sh "$@" || rc=$?
    if [[ $rc -eq 5 ]]; then
        echo "pytest collected no tests: failing" >&2
        exit 1
    fi
    if [[ $rc -ne 0 ]]; then
        exit $rc
    fi
}
pytest_run "rclpy integration tests, ROS 2 Kilted (network namespace, loopback only)" "$INS_GPS_SIM_VENV"
# The second distribution: the parameter services, start-up and the topic
# tool (discovery, every topic type; not its PNG output: no matplotlib in that
# venv) with Jazzy's rclpy 7.1.6.
pytest_run "rclpy integration tests, ROS 2 Jazzy: fast subset" "$jazzy_venv" \
    test_startup.py test_params.py test_topics_tool.py -k "not png"
