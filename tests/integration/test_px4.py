"""PX4 in the loop: a real PX4 v1.15.4 SITL (SIH quadrotor, EKF2) fed by the
node over the Micro XRCE-DDS Agent, all in this loopback-only network
namespace; checked through PX4's own topics (px4-listener inside PX4, and its
/fmu/out DDS topics read with Cyclone DDS through the kit's message types).

One PX4 boot and one node serve the module (PX4's boot and EKF2's alignment
take most of the time); the tests run in file order:

1. EKF2 fuses EV position, velocity, yaw and height (estimator_status_flags)
   and tracks the truth (vehicle_local_position_groundtruth);
2. the stamps are ROS time on the wire and keep the solution's age in PX4;
3. EKF2 uses the variances we send (estimator_aid_src_ev_pos/ev_vel/ev_yaw);
4. a GPS jam: at every moment PX4's horizontal error is at most 3 eph, or
   PX4 has set xy_valid false (it does, as on a GPS loss); then the release.

The PX4 parameters are the README's recipe ("With PX4 SITL over
uXRCE-DDS"), plus SIH's home moved to the node's scenario origin (47.397742 N,
8.545594 E, 488 m) so that PX4's ground truth and the node's truth are the
same point. The node runs `scenario:=stationary` (level, heading north, at
rest), as SIH's vehicle on the ground.
"""
import math
import statistics
import time

import pytest

from dds_types import DdsListener, DomainParticipant, VehicleOdometry_
from px4sitl import Px4Sitl
from rosprobe import NodeProcess, RosProbe

# The README's EKF2 recipe for this node (keep the two in step).
README_EKF2 = {
    "EKF2_EV_CTRL": 15,
    "EKF2_HGT_REF": 3,
    "EKF2_GPS_CTRL": 0,
    "SYS_HAS_GPS": 0,
    "SENS_EN_GPSSIM": 0,
    "EKF2_EV_DELAY": 5,
    "EKF2_EVP_NOISE": 0.01,
    "EKF2_EVV_NOISE": 0.01,
    # v1.15.4 takes the yaw floor unsquared (ev_yaw_control.cpp: max(var,
    # EKF2_EVA_NOISE, 0.01^2)): 0.0001 rad^2 lets the INS's heading variance through.
    "EKF2_EVA_NOISE": 0.0001,
    "EKF2_EV_QMIN": 1,
}
SIH_AT_SCENARIO_ORIGIN = {"SIH_LOC_LAT0": 473977420, "SIH_LOC_LON0": 85455940, "SIH_LOC_H0": 488.0}
# EKF2's floors: EKF2_EVP_NOISE^2, EKF2_EVV_NOISE^2, max(EKF2_EVA_NOISE, 0.01^2).
FLOOR_VAR = {"pos": 0.01**2, "vel": 0.01**2, "yaw": max(0.0001, 0.01**2)}

FUSION_TIMEOUT_S = 90.0  # from PX4 start; measured 22-32 s on an idle 2-core machine
JAM_S = 15.0  # > ins.gps.noaid_timeout_s (5 s) + EKF2_NOAID_TOUT (5 s) + margin, > outage_reset_timeout_s (7 s)
BAR = 3.0  # PX4's horizontal error at most BAR * eph while xy_valid
SETTLE_S = 10.0  # EKF2's start-up transient after EV fusion starts


@pytest.fixture(scope="module")
def loop(spare_domains):
    domain = next(spare_domains)
    t0 = time.monotonic()
    node = NodeProcess(["--ros-args", "-p", "scenario:=stationary", "-p", "seed:=11"], domain)
    px4 = Px4Sitl({**README_EKF2, **SIH_AT_SCENARIO_ORIGIN}, domain_id=domain)
    dp = probe = None
    listeners = {}
    try:
        px4.start()
        node.wait_ready()
        dp = DomainParticipant(domain)
        listeners = {
            "odom": DdsListener(dp, "rt/fmu/in/vehicle_visual_odometry", VehicleOdometry_),
            "lpos": DdsListener(dp, "rt/fmu/out/vehicle_local_position", px4.idl_type("VehicleLocalPosition")),
            "truth": DdsListener(dp, "rt/fmu/out/vehicle_local_position_groundtruth", px4.idl_type("VehicleLocalPosition")),
            "flags": DdsListener(dp, "rt/fmu/out/estimator_status_flags", px4.idl_type("EstimatorStatusFlags")),
        }
        probe = RosProbe(domain, name="px4_probe")
        probe.warm_up()
        yield {"px4": px4, "node": node, "probe": probe, "t0": t0, **listeners}
    finally:
        for lst in listeners.values():
            lst.close()
        if probe is not None:
            probe.close()
        rc = node.stop()
        px4.stop()
        assert rc == 0, f"node exit code {rc}:\n{node.log()[-3000:]}"


def ev_all_fused(m) -> bool:
    return m.cs_ev_pos and m.cs_ev_vel and m.cs_ev_yaw and m.cs_ev_hgt


def nearest(items, t_mono):
    return min(items, key=lambda g: abs(g.t_mono - t_mono)) if items else None


def horizontal_error(lp, tr) -> float:
    return math.hypot(lp.x - tr.x, lp.y - tr.y)


def test_ekf2_fuses_ev_position_velocity_yaw_and_height(loop):
    px4 = loop["px4"]
    g = loop["flags"].wait_for(ev_all_fused, FUSION_TIMEOUT_S - (time.monotonic() - loop["t0"]), since=0.0)
    last = loop["flags"].latest()
    assert g is not None, (
        f"EKF2 did not fuse EV pos/vel/yaw/hgt within {FUSION_TIMEOUT_S} s; last flags "
        f"{ {k: getattr(last, k) for k in ('cs_ev_pos', 'cs_ev_vel', 'cs_ev_yaw', 'cs_ev_hgt', 'cs_tilt_align')} if last else None }"
        f"\n{px4.logs()}")
    t_fused = g.t_mono - px4.t_start_mono
    # EKF2's own start-up transient (it has just finished its tilt alignment
    # and reset to EV; eph falls faster than its error): reported, then
    # PX4's estimate against SIH's truth over 3 s once EKF2 has settled.
    time.sleep(SETTLE_S)
    start = [(horizontal_error(s.msg, nearest(loop["truth"].since(g.t_mono - 1.0), s.t_mono).msg), s.msg.eph)
             for s in loop["lpos"].since(g.t_mono) if s.msg.xy_valid][::10]
    t1 = time.monotonic()
    time.sleep(3.0)
    lpos, truth = loop["lpos"].since(t1), loop["truth"].since(t1 - 0.5)
    assert len(lpos) > 100 and truth, (len(lpos), len(truth))
    errs, ephs = [], []
    for s in lpos:
        tr = nearest(truth, s.t_mono).msg
        m = s.msg
        assert m.xy_valid and m.z_valid and m.v_xy_valid, m
        errs.append(horizontal_error(m, tr))
        ephs.append(m.eph)
        assert abs(m.z - tr.z) < 1.0, (m.z, tr.z)
    # EV-aided at rest: within a metre (the node's GPS-aided INS is within
    # decimetres), and within BAR eph (honest eph).
    assert max(errs) < 1.0, f"PX4 horizontal error up to {max(errs):.2f} m"
    ratio = max(e / p for e, p in zip(errs, ephs))
    assert ratio <= BAR, f"PX4 horizontal error / eph up to {ratio:.2f} while aided"
    flags = loop["flags"].latest()
    assert ev_all_fused(flags) and not flags.cs_gps, flags
    tr_max = max(e / p for e, p in start) if start else float("nan")
    print(f"\nPX4 boot (READY) {px4.boot_s:.1f} s; EKF2 fuses EV pos+vel+yaw+hgt {t_fused:.1f} s after PX4 start "
          f"(first {SETTLE_S:.0f} s: error/eph up to {tr_max:.1f}, error up to {max(e for e, _ in start):.2f} m); "
          f"aided: horizontal error median {statistics.median(errs):.3f} m max {max(errs):.3f} m, "
          f"eph median {statistics.median(ephs):.3f} m, max error/eph {ratio:.2f}")


def test_timestamps_are_ros_time_and_px4_keeps_their_age(loop):
    px4, odom, probe = loop["px4"], loop["odom"], loop["probe"]
    # PX4 maps a stamp t to min(t - offset, now), and its lockstep clock
    # advances in 4 ms steps: a solution younger than a few ms is clamped to
    # "now" like an unmappable stamp. A 19 ms publish batch (not a divisor of
    # the 20 ms output period, so the wake-ups drift over the output slots)
    # makes the node publish solutions 0-19 ms old, so that the mapping shows.
    batch = probe.get("publish_batch_ms")
    probe.set_ok("publish_batch_ms", 19.0)
    try:
        _check_timestamps(px4, odom)
    finally:
        probe.set_ok("publish_batch_ms", batch)


def _check_timestamps(px4, odom):
    # On the wire: ROS time (the system clock here) in microseconds.
    time.sleep(0.5)
    t1 = time.monotonic()
    wall_us_at = time.time_ns() / 1000 - time.monotonic() * 1e6  # arrival mono -> wall [us]
    time.sleep(2.0)
    got = odom.since(t1)
    assert len(got) > 50, len(got)
    ages = []
    for g in got:
        m = g.msg
        arrival_us = g.t_mono * 1e6 + wall_us_at
        assert abs(m.timestamp - arrival_us) < 1e6, f"timestamp {m.timestamp} vs ROS time {arrival_us:.0f} us"
        age = m.timestamp - m.timestamp_sample
        assert 0 <= age <= 200_000, f"timestamp_sample {age} us before timestamp"
        ages.append(age)
    # Inside PX4: vehicle_visual_odometry after the uXRCE-DDS client mapped
    # the stamps into PX4 time (t - offset; a stamp it cannot map is clamped
    # to the arrival time, which makes timestamp_sample == timestamp).
    samples = [s for _ in range(10) for s in px4.listener("vehicle_visual_odometry", n=1)]
    assert len(samples) >= 8, samples
    px4_ages = [s["timestamp"] - s["timestamp_sample"] for s in samples]
    # PX4's ages: never negative and never more than on the wire (both stamps
    # go through the same offset; timestamp may be clamped to PX4's now). A
    # stamp PX4 cannot map at all (the former microseconds since node start)
    # is clamped to the arrival time like a stamp newer than PX4's clock, so
    # the number of ages that survive (> 0) is reported, not asserted: on a
    # loaded machine PX4's lockstep clock (SIH, 4 ms steps) falls behind the
    # agent's and clamps them all.
    assert all(0 <= a <= max(ages) + 1000 for a in px4_ages), f"PX4 ages {px4_ages} us (wire {min(ages)}..{max(ages)} us)"
    # PX4's stamps are PX4 time near its now (the listener prints "x seconds ago").
    ts = px4.listen1("timesync_status") or {}
    print(f"\nwire: timestamp - timestamp_sample median {statistics.median(ages)} us (max {max(ages)}); "
          f"in PX4: {sorted(px4_ages)} us ({sum(a > 0 for a in px4_ages)}/{len(px4_ages)} kept); "
          f"timesync offset {ts.get('estimated_offset')} us, rtt {ts.get('round_trip_time')} us")


def sent_window(odom, t_from, t_to, field, idx):
    return [getattr(g.msg, field)[idx] for g in odom.since(t_from) if g.t_mono <= t_to]


def check_ekf2_variances(loop, label, which=("pos", "vel", "yaw")):
    """EKF2's observation variances (estimator_aid_src_ev_*) against what the
    node sent in the second before: each lies within [min, max] of ours (with
    EKF2's floor) over that second, give or take 1 % for float32 and EKF2's
    delayed time horizon. Returns the figures."""
    px4, odom = loop["px4"], loop["odom"]
    out = {}
    for topic, field, idxs, floor in (("estimator_aid_src_ev_pos", "position_variance", (0, 1), FLOOR_VAR["pos"]),
                                      ("estimator_aid_src_ev_vel", "velocity_variance", (0, 1, 2), FLOOR_VAR["vel"]),
                                      ("estimator_aid_src_ev_yaw", "orientation_variance", (2,), FLOOR_VAR["yaw"])):
        if topic.rsplit("_", 1)[1] not in which:
            continue
        t_call = time.monotonic()
        s = px4.listener(topic, n=1)
        assert s, f"{topic} not published"
        obs = s[0]["observation_variance"]
        obs = obs if isinstance(obs, list) else [obs]
        for j, i in enumerate(idxs):
            sent = sent_window(odom, t_call - 1.0, t_call + 0.5, field, i)
            assert sent, f"no VehicleOdometry in the second before {topic}"
            lo, hi = max(min(sent), floor), max(max(sent), floor)
            assert 0.99 * lo <= obs[j] <= 1.01 * hi, f"{label}: {topic}[{j}] = {obs[j]:.4g}, we sent {lo:.4g}..{hi:.4g}"
            out[f"{topic.rsplit('_', 1)[1]}[{j}]"] = (obs[j], lo, hi)
    return out


def test_ekf2_uses_the_variances_we_send(loop):
    figs = check_ekf2_variances(loop, "aided")
    inn = loop["px4"].listen1("estimator_innovation_variances")
    assert inn is not None
    # Innovation variance = state variance + observation variance >= observation variance.
    for j in range(2):
        assert inn["ev_hpos"][j] >= 0.99 * figs[f"pos[{j}]"][0], (inn["ev_hpos"], figs)
    print("\naided, EKF2 observation variance (sent min..max): "
          + ", ".join(f"{k} {v[0]:.4g} ({v[1]:.4g}..{v[2]:.4g})" for k, v in figs.items())
          + f"; ev_hpos innovation variance {inn['ev_hpos']}")


def test_jam_px4_error_within_3_eph_or_xy_invalid_then_recovers(loop):
    """GPS denied for JAM_S: the INS dead-reckons (quality 50, growing
    variances) and after its no-aiding timeout (5 s) sends no position and
    velocity (quality 1); EKF2 then has no horizontal aiding and sets
    xy_valid false after EKF2_NOAID_TOUT (5 s), as on a GPS loss. The bar at
    every PX4 sample of the jam: horizontal error <= 3 eph, or xy_valid
    false. Then the release: one reset, EKF2 back on EV."""
    px4, probe, odom, lpos, truth, flags = (loop[k] for k in ("px4", "probe", "odom", "lpos", "truth", "flags"))
    assert ev_all_fused(flags.latest()), "EV fusion not active before the jam"
    reset0 = odom.latest().reset_counter
    t_jam = time.monotonic()
    probe.set_ok("SIM_GPS_JAM", True)
    var_figs = []
    try:
        # EKF2's observation variances while the INS dead-reckons (quality
        # 50, 1-5 s), and the heading's after the position is invalid.
        for at, which in ((3.0, ("pos", "vel", "yaw")), (8.0, ("yaw",))):
            time.sleep(max(0.0, at - (time.monotonic() - t_jam)))
            var_figs.append((at, check_ekf2_variances(loop, f"jammed {at:.0f} s", which)))
        time.sleep(max(0.0, JAM_S - (time.monotonic() - t_jam)))
    finally:
        t_on = time.monotonic()
        probe.set_ok("SIM_GPS_JAM", False)
    # The jam lasts until the INS has a fix again: its reset at the release
    # (about 1.1 s after it) ends the outage; EKF2's reset to it follows.
    rst = odom.wait_for(lambda m: m.reset_counter != reset0, 5.0, since=t_on)
    assert rst is not None, "no reset_counter step on the PX4 odometry after the release"
    assert (rst.msg.reset_counter - reset0) % 256 == 1
    q1 = odom.wait_for(lambda m: m.quality == 1, 0.5, since=t_jam)
    assert q1 is not None and 4.0 <= q1.t_mono - t_jam <= 7.0, "quality 1 not sent 5 s into the jam"
    t_q1 = q1.t_mono - t_jam
    worst, t_invalid, n = (0.0, None, None), None, 0
    series, next_t = [], 0.0
    truth_all = truth.since(t_jam - 1.0)
    for s in lpos.since(t_jam):
        if s.t_mono > rst.t_mono:
            break
        m = s.msg
        tr = nearest(truth_all, s.t_mono).msg
        err = horizontal_error(m, tr)
        n += 1
        if s.t_mono - t_jam >= next_t:
            series.append(f"{s.t_mono - t_jam:.0f}s {err:.2f}/{m.eph:.2f}{'' if m.xy_valid else ' invalid'}")
            next_t += 2.0
        assert m.z_valid, f"PX4 height invalid {s.t_mono - t_jam:.1f} s into the jam"
        if not m.xy_valid:
            t_invalid = t_invalid if t_invalid is not None else s.t_mono - t_jam
            continue
        r = err / m.eph if m.eph > 0 else math.inf
        if r > worst[0]:
            worst = (r, s.t_mono - t_jam, (err, m.eph))
    print("\nPX4 horizontal error / eph [m] during the jam: " + ", ".join(series))
    assert n > 100 * JAM_S * 0.5, f"only {n} vehicle_local_position samples during the jam"
    assert worst[0] <= BAR, (f"PX4 horizontal error {worst[2][0]:.2f} m = {worst[0]:.2f} eph "
                             f"(eph {worst[2][1]:.2f} m) at {worst[1]:.1f} s into the jam with xy_valid")
    # EKF2 fuses EV height, position and velocity while the INS sends them;
    # xy_valid false within EKF2_NOAID_TOUT (5 s) + 2 s after quality 1.
    dr = [g.msg for g in flags.since(t_jam) if g.t_mono < t_jam + t_q1 - 0.3]
    assert dr and all(f.cs_ev_pos and f.cs_ev_vel and f.cs_ev_hgt for f in dr), "EV fusion stopped while dead reckoning"
    assert t_invalid is not None and t_invalid <= t_q1 + 5.0 + 2.0, f"xy_valid false at {t_invalid} s (quality 1 at {t_q1:.1f} s)"
    # Release: EKF2 back on EV.
    back = lpos.wait_for(lambda m: m.xy_valid, 10.0, since=rst.t_mono)
    assert back is not None, "PX4 position not valid after the release"
    time.sleep(3.0)
    lp, tr = lpos.latest(), truth.latest()
    assert ev_all_fused(flags.latest()), flags.latest()
    assert horizontal_error(lp, tr) < 1.0, f"PX4 {horizontal_error(lp, tr):.2f} m off 3 s after the reset"
    print(f"jam {JAM_S:.0f} s: max PX4 horizontal error / eph while xy_valid {worst[0]:.2f} at {worst[1]:.1f} s "
          f"(error {worst[2][0]:.2f} m, eph {worst[2][1]:.2f} m); quality 1 at {t_q1:.1f} s, PX4 xy_valid false at "
          f"{t_invalid:.1f} s; reset +1 {rst.t_mono - t_on:.2f} s after release, xy_valid again "
          f"{back.t_mono - rst.t_mono:.2f} s after it")
    for at, figs in var_figs:
        print(f"  jammed {at:.0f} s, EKF2 observation variance (sent min..max): "
              + ", ".join(f"{k} {v[0]:.4g} ({v[1]:.4g}..{v[2]:.4g})" for k, v in figs.items()))
