"""launch_scripts/topics.py (list, echo, plot) against the shared node.

The shared node runs the `stationary` scenario at the default rates (IMU
250 Hz, GPS 10 Hz, truth and INS 50 Hz), so the rates, the resting specific
force and the PX4 message layout are known in advance."""
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from rosprobe import REPO

TOOL = REPO / "launch_scripts" / "topics.py"


def run_tool(*args, domain, timeout=60):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([sys.executable, str(TOOL), *args], capture_output=True, text=True,
                          env=env, timeout=timeout)


def test_list_shows_every_topic_with_its_type_and_measured_rate(shared_node, base_domain):
    r = run_tool("list", "--duration", "3", domain=base_domain)
    assert r.returncode == 0, (r.stdout, r.stderr)
    rows = {}
    for line in r.stdout.splitlines():
        if line.startswith("#"):
            continue
        topic, type_name, *rest = line.split()
        rows[topic] = (type_name, rest)
    expected = {
        "/imu/data": ("sensor_msgs/msg/Imu", 250.0),
        "/gps/fix": ("sensor_msgs/msg/NavSatFix", 10.0),
        "/gps/vel": ("geometry_msgs/msg/TwistWithCovarianceStamped", 10.0),
        "/truth/odometry": ("nav_msgs/msg/Odometry", 50.0),
        "/ins/odometry": ("nav_msgs/msg/Odometry", 50.0),
        "/fmu/in/vehicle_visual_odometry": ("px4_msgs/msg/VehicleOdometry", 50.0),
        "/ins/status": ("ins_gps_sim_msgs/msg/InsStatus", None),
        "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", None),
    }
    for topic, (type_name, hz) in expected.items():
        assert topic in rows, f"{topic} missing from:\n{r.stdout}"
        assert rows[topic][0] == type_name, (topic, rows[topic])
        if hz is not None:
            # The rate from arrival times over 3 s: a 250 Hz stream paced on
            # absolute deadlines gives 749/3 s within the jitter of the first
            # and last arrival (a few ms); 10 % leaves room for a loaded CI.
            assert rows[topic][1][1] == "Hz", (topic, rows[topic])
            measured = float(rows[topic][1][0])
            assert abs(measured - hz) < 0.1 * hz, (topic, measured, hz)
    assert "/rosout" not in rows and "/parameter_events" not in rows


def _yaml_value(out: str, key: str) -> str:
    for line in out.splitlines():
        if line.strip().startswith(key + ":"):
            return line.split(":", 1)[1].strip()
    raise AssertionError(f"{key} not in:\n{out}")


def test_echo_prints_the_last_imu_message(shared_node, base_domain):
    r = run_tool("echo", "imu/data", domain=base_domain)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert r.stdout.startswith("# /imu/data [sensor_msgs/msg/Imu]"), r.stdout
    assert _yaml_value(r.stdout, "frame_id") == "imu_link"
    # At rest the IMU reads +g on z (FLU): 9.79-9.81 m/s^2 plus noise (x500
    # accelerometer white noise and bias are well under 0.1 m/s^2).
    lines = r.stdout.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("linear_acceleration:"))
    z = float(next(line for line in lines[i:] if line.strip().startswith("z:")).split(":")[1])
    assert 9.6 < z < 10.0, r.stdout
    assert _yaml_value(r.stdout, "orientation_covariance").startswith("[-1.0,"), r.stdout


def test_echo_reads_px4_vehicle_odometry_through_the_dds_types(shared_node, base_domain):
    r = run_tool("echo", "/fmu/in/vehicle_visual_odometry", "--count", "2", domain=base_domain)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert "[px4_msgs/msg/VehicleOdometry]" in r.stdout.splitlines()[0]
    assert r.stdout.count("---") == 2, r.stdout
    assert _yaml_value(r.stdout, "pose_frame") == "1"  # NED
    q = [float(x) for x in _yaml_value(r.stdout, "q").strip("[]").split(",")]
    assert len(q) == 4 and abs(sum(x * x for x in q) - 1.0) < 1e-5, q
    assert int(_yaml_value(r.stdout, "timestamp")) > 0


def test_plot_writes_a_sparkline_statistics_and_a_png(shared_node, base_domain):
    with tempfile.TemporaryDirectory(prefix="ins_gps_sim_topics_") as d:
        png = Path(d) / "az.png"
        r = run_tool("plot", "imu/data", "linear_acceleration.z", "--duration", "2", "--png", str(png),
                     domain=base_domain)
        assert r.returncode == 0, (r.stdout, r.stderr)
        head, spark, stats, plot = r.stdout.splitlines()
        n = int(head.split(": ")[1].split()[0])
        # 2 s at 250 Hz = 500 samples, less the arrival jitter at both ends.
        assert 450 <= n <= 510, head
        assert len(spark) == 72 and set(spark) <= set("▁▂▃▄▅▆▇█"), spark
        values = dict(zip(stats.split()[0::2], map(float, stats.split()[1::2])))
        assert values["min"] <= values["mean"] <= values["max"] and 9.6 < values["mean"] < 10.0, stats
        assert values["std"] > 0, stats  # noise is on
        assert plot == f"plot: {png}"
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
        assert sorted(p.name for p in Path(d).iterdir()) == ["az.png"]  # no temporary file left


def test_plot_of_a_px4_field_and_clear_errors(shared_node, base_domain):
    r = run_tool("plot", "/fmu/in/vehicle_visual_odometry", "position[2]", "--duration", "1", domain=base_domain)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert "[px4_msgs/msg/VehicleOdometry] position[2]:" in r.stdout
    # A field the message does not have: named, with what it has, exit 1.
    r = run_tool("plot", "imu/data", "linear_acceleration.w", "--duration", "1", domain=base_domain)
    assert r.returncode == 1 and "no field 'w'" in r.stderr and "x, y, z" in r.stderr, r.stderr
    r = run_tool("--timeout", "1", "echo", "/no/such/topic", domain=base_domain)
    assert r.returncode == 1 and "topic /no/such/topic not found within 1.0 s" in r.stderr, r.stderr
    r = run_tool("--node", "/nobody", "--timeout", "1", "list", domain=base_domain)
    assert r.returncode == 1 and "node /nobody not found within 1.0 s" in r.stderr, r.stderr


@pytest.mark.parametrize("args, message", [
    (["plot", "imu/data", "a..b"], "is not NAME or NAME[INDEX]"),
    (["list", "--duration", "0"], "--duration 0.0: must be a positive"),
    (["echo", "imu/data", "--count", "0"], "--count 0: must be at least 1"),
])
def test_bad_arguments_are_refused_before_any_ros_traffic(args, message, base_domain):
    r = run_tool(*args, domain=base_domain, timeout=30)
    assert r.returncode == 2 and message in r.stderr, r.stderr
