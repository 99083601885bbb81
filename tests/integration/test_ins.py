"""The onboard INS on real ROS 2: ins/odometry against truth/odometry, the PX4
VehicleOdometry wire format through an independent decoder (Cyclone DDS with
hand-written IDL), and GPS jamming seen on /diagnostics and ins/status.

One dedicated node (default scenario drone_flight, x500 IMU at 250 Hz, seed 7)
on its own ROS domain serves this module; the jamming tests run last.

Statistical bounds on time series of a filter's errors cannot assume
independent samples (the errors are strongly correlated in time). They use
Markov's inequality instead, which needs no independence: if the filter is
consistent, each normalised error z = e / sigma is N(0, 1), so
P(|z| > 4) = 6.3e-5 for every sample, and the fraction F of samples with
|z| > 4 has E[F] = 6.3e-5. Then P(F > 0.05) <= 6.3e-5 / 0.05 = 1.3e-3 per
checked quantity. The tests accept at most 5 % of samples beyond 4 sigma.
"""
import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry

from dds_types import (JAM_DENIED, MODE_DEAD_RECKONING, POSE_FRAME_NED, VELOCITY_FRAME_NED, DdsListener,
                       DomainParticipant, InsStatus_, VehicleOdometry_)
from rosprobe import NodeProcess, RosProbe, stamp_ns

P_BEYOND_4SD = 6.3e-5
MAX_FRACTION_BEYOND = 0.05  # Markov: false-failure probability <= P_BEYOND_4SD / 0.05 = 1.3e-3
DIAG_NAME = "ins_gps_sim: INS"
DR_TIMEOUT_S = 1.0  # ins.gps.dead_reckoning_timeout_s
NOAID_TIMEOUT_S = 5.0  # ins.gps.noaid_timeout_s (EKF2_NOAID_TOUT)
GPS_PERIOD_S = 0.1  # 10 Hz fixes


@pytest.fixture(scope="module")
def ins(spare_domains):
    domain = next(spare_domains)
    node = NodeProcess(["--ros-args", "-p", "seed:=7"], domain)
    node.wait_ready()
    probe = RosProbe(domain, name="ins_probe")
    probe.warm_up()
    probe.record("/ins/odometry", Odometry)
    probe.record("/truth/odometry", Odometry)
    probe.record("/diagnostics", DiagnosticArray)
    dp = DomainParticipant(domain)
    px4 = DdsListener(dp, "rt/fmu/in/vehicle_visual_odometry", VehicleOdometry_, best_effort=True)
    status = DdsListener(dp, "rt/ins/status", InsStatus_, best_effort=True)
    yield {"node": node, "probe": probe, "px4": px4, "status": status}
    px4.close()
    status.close()
    probe.close()
    rc = node.stop()
    assert rc == 0, f"node exit code {rc}:\n{node.log()}"


def wait_converged(ins, timeout=20.0):
    """Wait for the filter to be initialised and aided (ins/status), then 3 s more."""
    g = ins["status"].wait_for(lambda m: m.initialised and m.mode == 2, timeout, since=0.0)
    assert g is not None, f"INS not aided within {timeout} s:\n{ins['node'].log()[-3000:]}"
    time.sleep(3.0)


def quat_err_enu(q_est, q_true):
    """Rotation vector [rad] of q_est * q_true^-1 (world-frame error), in the world (ENU) axes."""
    w1, x1, y1, z1 = q_est.w, q_est.x, q_est.y, q_est.z
    w2, x2, y2, z2 = q_true.w, -q_true.x, -q_true.y, -q_true.z
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (0.0, 0.0, 0.0)
    a = 2.0 * math.atan2(s, w)
    return (a * x / s, a * y / s, a * z / s)


def fraction_beyond(z):
    return sum(1 for v in z if abs(v) > 4.0) / len(z)


def test_ins_odometry_agrees_with_truth_within_its_covariance(ins):
    wait_converged(ins)
    probe = ins["probe"]
    t0 = time.monotonic()
    time.sleep(10.0)
    est = {stamp_ns(r.msg): r.msg for r in probe.recorders["/ins/odometry"].since(t0)}
    tru = {stamp_ns(r.msg): r.msg for r in probe.recorders["/truth/odometry"].since(t0)}
    # Both are published on the same 50 Hz grid of scenario time with the
    # stamp of the same IMU sample: pair them by stamp.
    common = sorted(set(est) & set(tru))
    assert len(common) >= 0.8 * 50 * 10, f"{len(common)} paired samples in 10 s (ins {len(est)}, truth {len(tru)})"
    m0 = est[common[0]]
    assert m0.header.frame_id == "map" and m0.child_frame_id == "base_link"
    z = {k: [] for k in ("px", "py", "pz", "rx", "ry", "rz", "vx", "vy", "vz")}
    for s in common:
        e, t = est[s], tru[s]
        c = e.pose.covariance
        pe, pt = e.pose.pose.position, t.pose.pose.position
        for i, (a, b, k) in enumerate(((pe.x, pt.x, "px"), (pe.y, pt.y, "py"), (pe.z, pt.z, "pz"))):
            sd = math.sqrt(c[i * 7])
            assert sd > 0 and math.isfinite(sd)
            z[k].append((a - b) / sd)
        r = quat_err_enu(e.pose.pose.orientation, t.pose.pose.orientation)
        for i, k in enumerate(("rx", "ry", "rz")):
            z[k].append(r[i] / math.sqrt(c[(3 + i) * 7]))
        ve, vt = e.twist.twist.linear, t.twist.twist.linear
        tc = e.twist.covariance
        for i, (a, b, k) in enumerate(((ve.x, vt.x, "vx"), (ve.y, vt.y, "vy"), (ve.z, vt.z, "vz"))):
            z[k].append((a - b) / math.sqrt(tc[i * 7]))
        # Symmetric pose covariance.
        for i in range(6):
            for j in range(6):
                assert c[i * 6 + j] == pytest.approx(c[j * 6 + i], rel=1e-9, abs=1e-15)
    bad = {k: fraction_beyond(v) for k, v in z.items() if fraction_beyond(v) > MAX_FRACTION_BEYOND}
    assert not bad, f"fraction of samples beyond 4 sigma: {bad}"
    # Not vacuous: the reported uncertainty is that of a GPS-aided INS
    # (horizontal sigma under 1 m, heading sigma under 5 deg).
    last = est[common[-1]].pose.covariance
    assert math.sqrt(last[0]) < 1.0 and math.sqrt(last[7]) < 1.0, last[:8]
    assert math.sqrt(last[35]) < math.radians(5.0)


def yaw_of(w, x, y, z):
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def test_px4_vehicle_odometry_wire_format(ins):
    wait_converged(ins)
    t0 = time.monotonic()
    time.sleep(5.0)
    px4 = ins["px4"].since(t0)
    truth = ins["probe"].recorders["/truth/odometry"].since(t0 - 0.5)
    # 50 Hz for 5 s over loopback with a best-effort reader: allow 20 % loss.
    assert len(px4) >= 0.8 * 250, f"{len(px4)} VehicleOdometry samples in 5 s"
    prev = None
    n_close = n_checked = 0
    for g in px4:
        m = g.msg
        assert m.pose_frame == POSE_FRAME_NED and m.velocity_frame == VELOCITY_FRAME_NED
        qn = math.sqrt(sum(c * c for c in m.q))
        assert abs(qn - 1.0) < 1e-5, m.q  # float32 rounding
        for v in (*m.position_variance, *m.orientation_variance, *m.velocity_variance):
            assert math.isfinite(v) and v > 0, m
        assert all(math.isfinite(v) for v in (*m.position, *m.velocity, *m.angular_velocity)), m
        assert m.quality == 100
        if prev is not None:
            assert m.timestamp_sample > prev.timestamp_sample and m.timestamp > prev.timestamp
            # Microseconds at 50 Hz: 20000 us per sample (one lost sample doubles it).
            assert (m.timestamp_sample - prev.timestamp_sample) % 20000 == 0
            assert m.reset_counter >= prev.reset_counter
        prev = m
        # The truth published at (nearly) the same moment: both come from the
        # same IMU sample, through two tasks, so arrival differs by milliseconds.
        near = min(truth, key=lambda r: abs(r.t_mono - g.t_mono)) if truth else None
        if near is None or abs(near.t_mono - g.t_mono) > 0.005:
            continue
        n_checked += 1
        tp = near.msg.pose.pose.position
        n_true, e_true, d_true = tp.y, tp.x, -tp.z  # ENU -> NED
        tv = near.msg.pose.pose.orientation
        yaw_true_ned = math.pi / 2 - yaw_of(tv.w, tv.x, tv.y, tv.z)
        yaw_err = math.remainder(yaw_of(*m.q) - yaw_true_ned, 2 * math.pi)
        speed = math.sqrt(sum(v * v for v in m.velocity))
        # 4 sigma plus the motion over the 5 ms pairing window.
        ok = all(abs(a - b) < 4 * math.sqrt(var) + speed * 0.005 + 1e-3
                 for a, b, var in zip(m.position, (n_true, e_true, d_true), m.position_variance))
        ok = ok and abs(yaw_err) < 4 * math.sqrt(m.orientation_variance[2]) + 1e-3
        n_close += ok
    assert n_checked >= 50, f"only {n_checked} samples paired with the truth"
    assert n_close >= (1 - MAX_FRACTION_BEYOND) * n_checked, f"{n_close}/{n_checked} within 4 sigma of the truth"


def level_int(v):
    if isinstance(v, (bytes, bytearray)):
        return v[0]
    return int(v)


def diag(msg):
    for s in msg.status:
        if s.name == DIAG_NAME:
            return level_int(s.level), {kv.key: kv.value for kv in s.values}
    return None, {}


def test_jamming_raises_dead_reckoning_then_invalid_position_and_recovery(ins):
    wait_converged(ins)
    probe, status = ins["probe"], ins["status"]
    diags = probe.recorders["/diagnostics"]
    before = status.latest()
    assert before.mode == 2 and not before.dead_reckoning and before.horizontal_position_valid
    assert diag(diags.since(0.0)[-1].msg)[0] == 0, "diagnostics not OK while aided"
    reset0 = before.reset_counter

    t_jam = time.monotonic()
    probe.set_ok("SIM_GPS_JAM", True)
    # The last fix fused at most one GPS period before the jam; dead
    # reckoning starts DR_TIMEOUT_S after it: allow 1 s of margin for the
    # parameter call, the output period and delivery.
    g = status.wait_for(lambda m: m.dead_reckoning, DR_TIMEOUT_S + 1.0, since=t_jam)
    assert g is not None, "ins/status did not raise dead_reckoning"
    assert g.t_mono - t_jam >= DR_TIMEOUT_S - GPS_PERIOD_S - 0.2, "dead reckoning raised before its timeout"
    assert g.msg.mode == MODE_DEAD_RECKONING and g.msg.horizontal_position_valid
    assert g.msg.jamming_state == JAM_DENIED or g.msg.fix_reject_reason == "no_fix", g.msg
    w = diags.wait_for(lambda m: diag(m)[0] == 1, DR_TIMEOUT_S + 1.0, since=t_jam)
    assert w is not None, "diagnostics did not go WARN"
    std_dr_start = g.msg.position_std[0]

    # Horizontal position invalid after the no-aiding timeout -> ERROR.
    e = diags.wait_for(lambda m: diag(m)[0] == 2, NOAID_TIMEOUT_S + 1.5, since=t_jam)
    assert e is not None, "diagnostics did not go ERROR after the no-aiding timeout"
    assert e.t_mono - t_jam >= NOAID_TIMEOUT_S - GPS_PERIOD_S - 0.2
    inv = status.wait_for(lambda m: not m.horizontal_position_valid, 1.0, since=e.t_mono - 0.5)
    assert inv is not None
    # PX4 gets quality 1 now: no position and no velocity (EKF2 must see the
    # loss of horizontal aiding), the attitude still, with its variance
    # inflated for EKF2's independent-noise assumption (after 4 s or more
    # without a fix every message since carries the same dead-reckoned
    # error: at least 50 Hz * 4 s = 200 times the INS variance, asserted
    # with a factor 2 to spare for the status sample's timing).
    time.sleep(0.2)
    last_px4 = ins["px4"].latest()
    st = status.latest()
    assert last_px4.quality == 1, last_px4
    assert all(math.isnan(v) for v in (*last_px4.position, *last_px4.velocity)), last_px4
    assert all(math.isfinite(v) for v in last_px4.q), last_px4
    assert last_px4.orientation_variance[2] >= 100 * st.attitude_std[2] ** 2, (last_px4.orientation_variance, st.attitude_std)
    # Dead reckon for 12 s in all (longer than ins.gps.outage_reset_timeout_s,
    # 7 s by default); the covariance grows, and the error grows with it: the
    # true error stays inside 4 sigma (Markov bound as above).
    time.sleep(max(0.0, 12.0 - (time.monotonic() - t_jam)))
    during = status.latest()
    assert during.dead_reckoning and during.position_std[0] > std_dr_start, (std_dr_start, during.position_std)
    check_error_within_sigma(ins, time.monotonic() - 3.0)
    px4_reset0 = ins["px4"].latest().reset_counter

    t_on = time.monotonic()
    probe.set_ok("SIM_GPS_JAM", False)
    # Next fix within 0.1 s; fused after gps.min_healthy_s (1 s) of healthy fixes.
    ok = status.wait_for(lambda m: not m.dead_reckoning and m.horizontal_position_valid, 3.0, since=t_on)
    assert ok is not None, "dead reckoning not lowered after unjamming"
    assert ok.msg.jamming_state == 0
    d = diags.wait_for(lambda m: diag(m)[0] == 0, 3.0, since=t_on)
    assert d is not None, "diagnostics not back to OK"
    # The outage was longer than ins.gps.outage_reset_timeout_s (7 s, EKF2
    # reset_timeout_max): the recovery reset position and velocity to GPS,
    # counted exactly once on ins/status and on the PX4 odometry.
    after, px4_after = check_one_reset(ins, t_on, reset0, px4_reset0)
    print(f"reset counter {reset0} -> {after} (PX4 {px4_reset0} -> {px4_after}); DR raised after {g.t_mono - t_jam:.2f} s, "
          f"ERROR after {e.t_mono - t_jam:.2f} s, recovered {ok.t_mono - t_on:.2f} s after unjam; "
          f"pos std N {std_dr_start:.2f} -> {during.position_std[0]:.2f} m")


def check_error_within_sigma(ins, t0):
    """ins/odometry against truth/odometry (paired by stamp) since t0: at most
    5 % of the position samples beyond 4 sigma (Markov bound, module doc)."""
    probe = ins["probe"]
    est = {stamp_ns(r.msg): r.msg for r in probe.recorders["/ins/odometry"].since(t0)}
    tru = {stamp_ns(r.msg): r.msg for r in probe.recorders["/truth/odometry"].since(t0)}
    common = sorted(set(est) & set(tru))
    assert len(common) >= 50, f"{len(common)} paired samples"
    z = []
    for k in common:
        c = est[k].pose.covariance
        pe, pt = est[k].pose.pose.position, tru[k].pose.pose.position
        z += [(a - b) / math.sqrt(c[i * 7]) for i, (a, b) in enumerate(((pe.x, pt.x), (pe.y, pt.y), (pe.z, pt.z)))]
    assert fraction_beyond(z) <= MAX_FRACTION_BEYOND, f"{fraction_beyond(z):.3f} of position errors beyond 4 sigma"


def check_one_reset(ins, t_on, reset0, px4_reset0, settle_s=3.0):
    """After unjamming at t_on: the reset counter of ins/status and of the PX4
    odometry both step by exactly one, never back, and stay there for
    settle_s more seconds; the status sample with the new count is no longer
    dead reckoning. Returns the final counters."""
    status, px4 = ins["status"], ins["px4"]
    r = status.wait_for(lambda m: m.reset_counter != reset0, 3.0, since=t_on)
    assert r is not None, f"no reset after the outage (counter stays {reset0})"
    assert not r.msg.dead_reckoning and r.msg.horizontal_position_valid, r.msg
    time.sleep(settle_s)
    seen = [g.msg.reset_counter for g in status.since(t_on)]
    seen_px4 = [g.msg.reset_counter for g in px4.since(t_on)]
    for name, vals, c0 in (("ins/status", seen, reset0), ("VehicleOdometry", seen_px4, px4_reset0)):
        assert vals, f"no {name} samples"
        assert all((b - a) % 256 in (0, 1) for a, b in zip([c0] + vals, vals)), f"{name} counter {c0} -> {vals}"
        assert (vals[-1] - c0) % 256 == 1, f"{name} reset counter {c0} -> {vals[-1]}, expected exactly one reset"
    return seen[-1], seen_px4[-1]


def test_short_outage_timeouts_set_live_give_one_reset(ins):
    """The ins.gps.* timeouts are live: with dead reckoning after 0.5 s, the
    position invalid after 1 s and a reset after 2 s without fusion, a 3.5 s
    jam raises dead reckoning, grows the covariance, and ends with exactly one
    counted reset (ins/status and PX4 reset_counter)."""
    wait_converged(ins)
    probe, status = ins["probe"], ins["status"]
    names = ["ins.gps.dead_reckoning_timeout_s", "ins.gps.noaid_timeout_s", "ins.gps.outage_reset_timeout_s"]
    saved = probe.get_params(names)
    try:
        for n, v in zip(names, (0.5, 1.0, 2.0)):
            probe.set_ok(n, v)
        time.sleep(0.5)
        before = status.latest()
        assert before.mode == 2 and not before.dead_reckoning, before
        reset0, px4_reset0 = before.reset_counter, ins["px4"].latest().reset_counter
        t_jam = time.monotonic()
        probe.set_ok("SIM_GPS_JAM", True)
        g = status.wait_for(lambda m: m.dead_reckoning, 0.5 + 1.0, since=t_jam)
        assert g is not None, "ins/status did not raise dead_reckoning within the 0.5 s timeout + 1 s"
        inv = status.wait_for(lambda m: not m.horizontal_position_valid, 1.0 + 1.0, since=t_jam)
        assert inv is not None, "position not invalidated within the 1 s timeout + 1 s"
        time.sleep(max(0.0, 3.5 - (time.monotonic() - t_jam)))
        during = status.latest()
        assert during.dead_reckoning and during.position_std[0] > g.msg.position_std[0], (g.msg.position_std, during.position_std)
        assert during.reset_counter == reset0
        t_on = time.monotonic()
        probe.set_ok("SIM_GPS_JAM", False)
        after, px4_after = check_one_reset(ins, t_on, reset0, px4_reset0)
        print(f"short timeouts: reset counter {reset0} -> {after} (PX4 {px4_reset0} -> {px4_after}); "
              f"pos std N {g.msg.position_std[0]:.2f} -> {during.position_std[0]:.2f} m")
    finally:
        probe.set_ok("SIM_GPS_JAM", False)
        results = probe.set_params_raw(list(saved.items()))
        assert all(r.successful for r in results), [r.reason for r in results]
