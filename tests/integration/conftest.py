"""Fixtures of the rclpy integration tests.

The whole session must run inside a loopback-only network namespace
(tests/integration/run.sh does that), so no DDS traffic leaves the machine.
One node process, configured by params/shared_node.yaml, serves most tests;
tests that need their own node start it on another ROS domain.
"""
import itertools
import os
from pathlib import Path

import pytest

from rosprobe import NodeProcess, RosProbe, node_binary
from sensor_msgs.msg import Imu, NavSatFix
from geometry_msgs.msg import TwistWithCovarianceStamped

HERE = Path(__file__).resolve().parent
PARAMS = HERE / "params"
# The params/ folder of the repository (user-facing files the README names).
REPO_PARAMS = HERE.parent.parent / "params"


def pytest_sessionstart(session):
    if os.environ.get("INS_GPS_SIM_NETNS") != "1":
        pytest.exit("run the integration tests through tests/integration/run.sh (loopback-only network namespace)", 2)
    if not node_binary().exists():
        pytest.exit(f"node binary {node_binary()} not built (cargo build)", 2)


@pytest.fixture(scope="session")
def base_domain() -> int:
    return int(os.environ.get("ROS_DOMAIN_ID", "77"))


@pytest.fixture(scope="session")
def spare_domains(base_domain):
    """Fresh domain ids for tests that start their own node."""
    return itertools.count(base_domain + 1)


SHARED_ARGS = ["--ros-args", "--params-file", str(PARAMS / "shared_node.yaml"), "-p", "SIM_GPS_ALT_STD:=0.7"]


@pytest.fixture(scope="session")
def shared_node(base_domain):
    node = NodeProcess(SHARED_ARGS, base_domain)
    node.wait_ready()
    yield node
    rc = node.stop()
    assert rc == 0, f"node exit code {rc} after SIGTERM:\n{node.log()}"


@pytest.fixture(scope="session")
def probe(shared_node, base_domain):
    p = RosProbe(base_domain)
    p.warm_up()
    p.record("/imu/data", Imu)
    p.record("/gps/fix", NavSatFix)
    p.record("/gps/vel", TwistWithCovarianceStamped)
    yield p
    p.close()


@pytest.fixture
def restore_params(probe):
    """Put back every parameter a test changes."""
    saved = {}

    def remember(*names):
        for n, v in probe.get_params(list(names)).items():
            saved.setdefault(n, v)

    yield remember
    if saved:
        results = probe.set_params_raw(list(saved.items()))
        assert all(r.successful for r in results), [r.reason for r in results]
