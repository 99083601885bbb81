"""Parameters through the rcl_interfaces services: start-up values, rejections."""
import math

import pytest


def test_params_file_and_p_override_take_effect(probe):
    got = probe.get_params(["scenario", "seed", "SIM_GPS_VZ_STD", "SIM_GPS_ALT_STD", "SIM_GPS_POS_STD"])
    # From params/shared_node.yaml:
    assert got["scenario"] == "stationary"
    assert got["seed"] == 7
    assert got["SIM_GPS_VZ_STD"] == 0.3
    # The file says 0.6; `-p SIM_GPS_ALT_STD:=0.7` on the command line wins.
    assert got["SIM_GPS_ALT_STD"] == 0.7
    # Untouched: the default.
    assert got["SIM_GPS_POS_STD"] == 0.2


def test_every_parameter_is_declared(probe):
    names = set(probe.list_parameters())
    for n in ("SIM_GPS_POS_STD", "SIM_GPS_ALT_STD", "SIM_GPS_VXY_STD", "SIM_GPS_VZ_STD", "SIM_GPS_JAM",
              "SIM_GPS_JAM_MODE", "imu_rate_hz", "gps_rate_hz", "scenario", "seed", "imu.gyro.x.stddev",
              "imu.accel.z.stddev", "imu_frame_id"):
        assert n in names, f"{n} not declared; have {sorted(names)}"


BAD_POS_STD = [
    ("NaN", math.nan),
    ("+inf", math.inf),
    ("-inf", -math.inf),
    ("negative", -1.0),
    ("above range", 101.0),
    ("string", "five"),
    ("integer", 5),
    ("bool", True),
    ("array", [1.0, 2.0]),
]


@pytest.mark.parametrize("label,value", BAD_POS_STD, ids=[b[0] for b in BAD_POS_STD])
def test_bad_values_rejected_with_range_and_old_value_kept(probe, label, value):
    before = probe.get("SIM_GPS_POS_STD")
    ok, reason = probe.set("SIM_GPS_POS_STD", value)
    assert not ok, f"{label} {value!r} accepted"
    # The reason names the parameter and the valid range [0, 100].
    assert "SIM_GPS_POS_STD" in reason and "100" in reason, reason
    assert probe.get("SIM_GPS_POS_STD") == before


def test_undeclared_parameter_rejected(probe):
    ok, reason = probe.set("SIM_GPS_NO_SUCH_PARAM", 1.0)
    assert not ok
    assert "SIM_GPS_NO_SUCH_PARAM" in reason, reason
    assert probe.get("SIM_GPS_NO_SUCH_PARAM") is None


def test_bad_jam_mode_and_rate_rejected(probe):
    ok, reason = probe.set("SIM_GPS_JAM_MODE", "sometimes")
    assert not ok and "denied" in reason and "degraded" in reason, reason
    assert probe.get("SIM_GPS_JAM_MODE") == "denied"
    ok, reason = probe.set("SIM_GPS_JAM", "yes")
    assert not ok and "SIM_GPS_JAM" in reason, reason
    assert probe.get("SIM_GPS_JAM") is False
    for bad in (0.0, -250.0, math.nan):
        ok, reason = probe.set("imu_rate_hz", bad)
        assert not ok and "imu_rate_hz" in reason, (bad, reason)
    assert probe.get("imu_rate_hz") == 250.0


def test_scenario_change_at_run_time_rejected_with_reason(probe):
    ok, reason = probe.set("scenario", "straight_cruise")
    assert not ok
    assert "start-up" in reason, reason
    assert probe.get("scenario") == "stationary"


def test_one_bad_value_in_a_request_leaves_the_good_ones_applied_individually(probe, restore_params):
    # set_parameters (not atomic) judges each parameter on its own.
    restore_params("SIM_GPS_VXY_STD")
    results = probe.set_params_raw([("SIM_GPS_VXY_STD", 0.5), ("SIM_GPS_POS_STD", -3.0)])
    assert [r.successful for r in results] == [True, False]
    assert probe.get("SIM_GPS_VXY_STD") == 0.5
    assert probe.get("SIM_GPS_POS_STD") == 0.2


def _set_param_tool(*args, domain):
    import os
    import subprocess
    import sys
    from rosprobe import REPO
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    return subprocess.run([sys.executable, str(REPO / "launch_scripts" / "set_param.py"), *args],
                          capture_output=True, text=True, timeout=60, env=env)


def test_set_param_tool_sets_gets_and_reports_rejections(probe, base_domain, restore_params):
    restore_params("SIM_GPS_POS_STD", "SIM_GPS_JAM")
    # An integer typed on the command line becomes the double the node expects.
    r = _set_param_tool("set", "SIM_GPS_POS_STD", "3", domain=base_domain)
    assert r.returncode == 0, r.stderr
    assert probe.get("SIM_GPS_POS_STD") == 3.0
    r = _set_param_tool("get", "SIM_GPS_POS_STD", domain=base_domain)
    assert r.returncode == 0 and "SIM_GPS_POS_STD = 3.0" in r.stdout, (r.stdout, r.stderr)
    # Rejected: the node's reason is printed, the exit status is 1.
    r = _set_param_tool("set", "SIM_GPS_POS_STD", "101", domain=base_domain)
    assert r.returncode == 1 and "REJECTED" in r.stderr and "100" in r.stderr, (r.stdout, r.stderr)
    assert probe.get("SIM_GPS_POS_STD") == 3.0
    r = _set_param_tool("--jam", "on", domain=base_domain)
    assert r.returncode == 0, r.stderr
    assert probe.get("SIM_GPS_JAM") is True


def test_use_sim_time_is_refused_at_run_time_and_reads_back_what_is_in_effect(probe):
    ok, reason = probe.set("use_sim_time", True)
    assert not ok and "start-up" in reason and "use_sim_time" in reason, reason
    assert probe.get("use_sim_time") is False


def test_noaid_timeout_below_dead_reckoning_timeout_refused_with_reason(probe):
    ok, reason = probe.set("ins.gps.noaid_timeout_s", 0.5)
    assert not ok, "noaid_timeout_s 0.5 < dead_reckoning_timeout_s 1.0 accepted"
    assert "ins.gps.dead_reckoning_timeout_s" in reason and "keeping 5.0" in reason, reason
    assert probe.get("ins.gps.noaid_timeout_s") == 5.0


def test_set_parameters_atomically_checks_the_combination(probe, restore_params):
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParametersAtomically
    from rosprobe import to_parameter_value
    restore_params("ins.gps.noaid_timeout_s", "ins.gps.dead_reckoning_timeout_s")

    def atomic(pairs):
        req = SetParametersAtomically.Request(parameters=[Parameter(name=n, value=to_parameter_value(v)) for n, v in pairs])
        return probe._call(SetParametersAtomically, "set_parameters_atomically", req).result

    # Lowering both together is consistent as a whole: accepted, both applied.
    r = atomic([("ins.gps.dead_reckoning_timeout_s", 0.4), ("ins.gps.noaid_timeout_s", 0.8)])
    assert r.successful, r.reason
    assert probe.get_params(["ins.gps.dead_reckoning_timeout_s", "ins.gps.noaid_timeout_s"]) == {
        "ins.gps.dead_reckoning_timeout_s": 0.4, "ins.gps.noaid_timeout_s": 0.8}
    # One bad value: nothing is applied.
    r = atomic([("ins.gps.noaid_timeout_s", 3.0), ("SIM_GPS_POS_STD", -1.0)])
    assert not r.successful and "SIM_GPS_POS_STD" in r.reason, r.reason
    assert probe.get("ins.gps.noaid_timeout_s") == 0.8


def test_describe_parameters_gives_description_unit_range_and_read_only(probe):
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import DescribeParameters
    names = ["SIM_GPS_POS_STD", "SIM_GPS_USED", "use_sim_time", "scenario", "ins.gps.quality_checks"]
    r = probe._call(DescribeParameters, "describe_parameters", DescribeParameters.Request(names=names))
    d = {x.name: x for x in r.descriptors}
    pos = d["SIM_GPS_POS_STD"]
    assert pos.type == ParameterType.PARAMETER_DOUBLE
    assert "[m]" in pos.description and "missing" not in pos.description, pos.description
    assert [(x.from_value, x.to_value) for x in pos.floating_point_range] == [(0.0, 100.0)]
    assert not pos.read_only
    sats = d["SIM_GPS_USED"]
    assert [(x.from_value, x.to_value) for x in sats.integer_range] == [(0, 50)]
    for n in ("use_sim_time", "scenario"):
        assert d[n].read_only and "Start-up only" in d[n].description, (n, d[n])
    assert d["ins.gps.quality_checks"].type == ParameterType.PARAMETER_BOOL
