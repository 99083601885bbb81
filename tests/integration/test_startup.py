"""Start-up: no arguments, the top-level --params-file form, bad files, clean exit.

Each test starts its own node on a domain of its own, so the shared node is
not disturbed."""
import signal
import time

import pytest
from sensor_msgs.msg import Imu

from conftest import PARAMS
from rosprobe import NodeProcess, RosProbe


@pytest.fixture
def own_node(spare_domains):
    started = []

    def start(args, env=None):
        d = next(spare_domains)
        node = NodeProcess(args, d, env=env)
        started.append(node)
        return node, d

    yield start
    for n in started:
        if n.proc.poll() is None:
            n.proc.kill()
            n.proc.wait(5)


def test_no_arguments_runs_the_default_scenario_and_exits_cleanly_on_sigint(own_node):
    node, domain = own_node([])
    ready = node.wait_ready()
    assert "node=/ins_gps_sim" in ready and f"domain={domain}" in ready, ready
    assert "scenario=drone_flight" in ready, ready
    for t in ("/imu/data", "/gps/fix", "/gps/vel", "/truth/odometry"):
        assert t in ready, ready
    p = RosProbe(domain)
    try:
        p.warm_up()
        got = p.get_params(["scenario", "imu_rate_hz", "gps_rate_hz", "SIM_GPS_POS_STD", "SIM_GPS_JAM"])
        assert got == {"scenario": "drone_flight", "imu_rate_hz": 250.0, "gps_rate_hz": 10.0,
                       "SIM_GPS_POS_STD": 0.2, "SIM_GPS_JAM": False}, got
        rec = p.record("/imu/data", Imu)
        assert rec.wait_for(lambda m: True, 10.0), "no IMU from the default node"
    finally:
        p.close()
    assert node.stop(signal.SIGINT) == 0, node.log()


def test_top_level_params_file_form(own_node):
    node, domain = own_node(["--params-file", str(PARAMS / "rate100.yaml")])
    node.wait_ready()
    p = RosProbe(domain)
    try:
        p.warm_up()
        assert p.get_params(["imu_rate_hz", "gps_rate_hz"]) == {"imu_rate_hz": 100.0, "gps_rate_hz": 5.0}
        rec = p.record("/imu/data", Imu)
        assert rec.wait_for(lambda m: True, 10.0)
        got = rec.collect(2.0)
        rate = (len(got) - 1) / (got[-1].t_mono - got[0].t_mono)
        assert abs(rate / 100.0 - 1) < 0.05, rate
    finally:
        p.close()
    assert node.stop() == 0, node.log()


@pytest.mark.parametrize("fname,must_name", [
    ("bad_yaml.yaml", []),
    ("bad_range.yaml", ["SIM_GPS_POS_STD", "100"]),
    ("bad_name.yaml", ["SIM_GPS_NOT_A_PARAMETER"]),
])
def test_malformed_params_file_stops_start_up_naming_file_and_parameter(own_node, fname, must_name):
    path = PARAMS / fname
    node, _ = own_node(["--ros-args", "--params-file", str(path)])
    rc = node.wait_exit(20)
    err = "\n".join(node.stderr)
    assert rc != 0, err
    assert not node.ready_line, "node became READY with a malformed file"
    assert fname in err, err
    for word in must_name:
        assert word in err, err
    assert "panicked" not in err and "RUST_BACKTRACE" not in err, err


def test_malformed_sdf_stops_start_up_naming_file_element_and_problem(own_node):
    path = PARAMS / "bad_noise.sdf"
    node, _ = own_node(["--ros-args", "-p", f"imu_sdf:={path}"])
    rc = node.wait_exit(20)
    err = "\n".join(node.stderr)
    assert rc != 0 and not node.ready_line, err
    assert "bad_noise.sdf" in err and "angular_velocity/x/noise/stddev" in err and "fast" in err, err
    assert "panicked" not in err, err


def test_bad_ros_domain_id_is_refused(own_node):
    node, _ = own_node([], env={"ROS_DOMAIN_ID": "banana"})
    rc = node.wait_exit(20)
    err = "\n".join(node.stderr)
    assert rc != 0 and "ROS_DOMAIN_ID" in err, err


GOOD_STARTS = [
    ("ROS_DISTRO unset", {"ROS_DISTRO": ""}, []),
    ("jazzy", {"ROS_DISTRO": "jazzy"}, []),
    ("kilted", {"ROS_DISTRO": "kilted"}, []),
    # use_sim_time opens the node's /clock reader (ros2-client's spinner used
    # to open a second one of another type: RustDDS "Inconsistent topic" ERROR).
    ("use_sim_time", {"ROS_DISTRO": "kilted"}, ["--ros-args", "-p", "use_sim_time:=true"]),
]


@pytest.mark.parametrize("label,env,args", GOOD_STARTS, ids=[g[0] for g in GOOD_STARTS])
def test_a_good_start_logs_no_error_no_warning_and_no_colour(own_node, label, env, args):
    # The node's own default filter (RUST_LOG empty = unset); stderr is a pipe, not a terminal.
    node, domain = own_node(args, env={"RUST_LOG": "", **env})
    node.wait_ready()
    p = RosProbe(domain)
    try:
        p.warm_up()
        assert p.get("scenario") == "drone_flight"
    finally:
        p.close()
    time.sleep(1.0)
    assert node.stop(signal.SIGINT) == 0, node.log()
    log = node.log()
    assert "\x1b[" not in log, "ANSI colour codes in a redirected log"
    bad = [line for line in log.splitlines() if " WARN " in line or " ERROR " in line]
    assert not bad, f"{label}: {bad}"
    assert "INFO" in log, log
