"""Follow mode (issue #5) on real ROS 2: the node follows a played-back truth
stream (truth_player.Player: a 5 m circle at 2 m/s climbing at 0.5 m/s, yaw
along the velocity) instead of a built-in scenario.

Each test starts its own node on its own ROS domain with `truth.source:=topic`
and a geodetic origin that is not the default (so a node ignoring
`truth.origin_*` fails the Earth-rate and gravity checks):

- (a) odometry only, wall time, perfect IMU: imu/data equals the closed-form
  specific force and angular rate of an ideal IMU on the WGS-84 Earth;
  truth/odometry and GPS against the truth; diagnostics OK while truth
  arrives, ERROR before it does.
- (b) odometry + noiseless Gazebo-style IMU: imu/data equals the same closed
  form, now to rounding (the IMU truth is used as it is, Earth terms added).
- (c) /clock at twice real time, use_sim_time:=true, x500 noise: stamps and
  rates in sim time, no drift from the simulation, no stale report while the
  simulation is paused; GPS and INS against the truth.
- (d) faults on a perfect-IMU node: a gap, a time reversal, a NaN pose; each
  raises WARN on /diagnostics with the right counter; nothing non-finite and
  nothing from bad data is ever published (every IMU sample of the whole run
  still equals the closed form).

The played vehicle rests for Circle.T0 = 4 s first (the INS levels on a
resting IMU, as a PX4 vehicle on the ground does; levelling while circling
would tilt it by atan(0.8 / 9.8) = 4.7 deg), then ramps smoothly into the
circle over Circle.TR = 2 s.

Tolerances of the perfect-IMU comparison (derivation in `fit_bounds`): the
truncation of the smoothing fit of src/sim/follow.rs for this trajectory and
window, plus the linear interpolation between odometry samples, plus a margin
FLOAT_MARGIN for floating-point rounding. Statistical bounds are at z = 5
(chi-square, Wilson-Hilferty) or Markov's inequality for time-correlated
filter errors (see test_ins.py).
"""
from __future__ import annotations

import math
import time
from contextlib import contextmanager
from math import factorial

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, NavSatFix

from conftest import PARAMS
from dds_types import DdsListener, DomainParticipant, InsStatus_, VehicleOdometry_
from rosprobe import NodeProcess, RosProbe, chi2_bounds, radii, stamp_ns
from test_ins import fraction_beyond, level_int, quat_err_enu
from truth_player import Circle, Origin, Player

# Not PX4's default origin (47.397742, 8.545594, 488), which is also the
# node's default: a node that ignores truth.origin_* gets the Earth rate and
# gravity of the wrong latitude (Earth-rate difference ~1e-5 rad/s, far above
# the tolerances below).
ORIGIN = Origin(35.0, -120.0, 100.0)
CIRCLE = Circle(R=5.0, V=2.0, VZ=0.5)
TIMEOUT_S = 0.5  # truth.timeout_s in every test
HALF_WINDOW_S = 0.04  # half of truth.smoothing_window_s (default 0.08 s)
DEGREE = 3  # truth.smoothing_degree (default)
TRUTH_DIAG = "ins_gps_sim: truth"
INS_DIAG = "ins_gps_sim: INS"
Z = 5.0

# Floating-point margin [m/s^2 or rad/s]. Doubles carry 1.1e-16 relative
# error; positions (<= 20 m) are exact to ~4e-15 m and the fit's curvature
# amplifies white errors eps by sqrt(45 / N) / W^2 (follow.rs docs: 3 / 0.0016
# ~ 2e3 for N = 5), so ~1e-11 m/s^2; rotation vectors of ~0.02 rad to ~1e-17
# rad give slopes to ~1e-15 rad/s. 1e-9 is 100x the larger of these.
FLOAT_MARGIN = 1e-9


# ---------------------------------------------------------------- derived tolerances


def projection(offsets_s: np.ndarray, deg: int, n: int) -> tuple[float, float]:
    """(slope, curvature) at s = 0 of the least-squares polynomial of degree
    `deg` through (s_j, s_j^n): the exact discrete projection of the Taylor
    term s^n that the fit cannot represent."""
    a = np.vander(offsets_s, deg + 1, increasing=True)
    c, *_ = np.linalg.lstsq(a, offsets_s**n, rcond=None)
    return float(c[1]), float(2.0 * c[2])


def fit_bounds(step_s: float, circle: Circle = CIRCLE) -> dict[str, float]:
    """Error bounds of the node's derived truth for the circle.

    The fit at an odometry sample uses the samples at offsets s_j in [-W, W]
    (W = HALF_WINDOW_S, step_s apart). Position p(t) = p(0) + sum_n p^(n)(0)
    s^n / n!; the fit is linear and exact for n <= DEGREE, so the error of
    its slope (velocity) and curvature (acceleration) is sum_{n > DEGREE}
    p^(n)(0) / n! * projection(s^n). For the circle |p^(n)| = R w^n (n >= 2,
    the climb being linear), so by the triangle inequality
      |dv| <= sum_n R w^n |slope_n| / n!,  |da| <= sum_n R w^n |curv_n| / n!
    (summed to n = 14: the terms fall by ~(w W)^2 = 2.6e-4 per two orders).
    Between samples the node interpolates the acceleration linearly: the
    error adds step^2 / 8 * max|a''| = step^2 / 8 * R w^4 (follow.rs docs).
    The attitude is a constant-rate rotation about a fixed axis, which both
    the rotation-vector fit and the Hermite attitude interpolant represent
    exactly, so the body rate, C_b_n0 and the Earth-rate term are exact up
    to rounding. The specific force then errs by |da| plus the Coriolis term's
    2 Omega |dv| and the gravity gradient (3.1e-6 s^-2) times the position
    interpolation error (step^4 / 384 * R w^4 < 1e-10 m), both < 1e-12.
    The reader is best effort, so the bound also covers a window that lost
    one message (any offset but the centre: then there is no fit there): the
    same sum over the remaining offsets, with the interpolation step doubled.
    For the test's 20 ms step that is 4.27e-5 m/s^2 against 2.53e-5 for the
    full window; a full window reaches its bound on the circle (both error
    terms have the same sign), so a single lost message must not fail it.
    Two lost in one window would exceed it: at loopback rates that would be a
    node or transport fault worth a failure.
    """
    k = int(round(HALF_WINDOW_S / step_s))
    full = np.arange(-k, k + 1) * step_s
    w, r = circle.omega, circle.R
    windows = [(full, step_s)] + [(np.delete(full, i), 2.0 * step_s) for i in range(len(full)) if i != k]
    dv_max = da_max = 0.0
    for offsets, gap in windows:
        dv = da = 0.0
        for n in range(DEGREE + 1, 15):
            s1, c2 = projection(offsets, DEGREE, n)
            dv += r * w**n * abs(s1) / factorial(n)
            da += r * w**n * abs(c2) / factorial(n)
        dv_max = max(dv_max, dv)
        da_max = max(da_max, da + gap**2 / 8.0 * r * w**4)
    return {"dv": dv_max + FLOAT_MARGIN, "da": da_max + 2 * 7.3e-5 * dv_max + FLOAT_MARGIN, "dw": FLOAT_MARGIN}


def ramp_velocity_error(step_s: float, circle: Circle = CIRCLE) -> float:
    """Largest velocity error of the node's fit over the whole played
    trajectory, start-up ramp included: the least-squares polynomial of
    degree DEGREE through the samples in [-W, W] (follow.rs "Truth at time
    t"), evaluated here on the closed-form positions at every sample of the
    first 10 s. The ramp's discontinuous fourth derivative at its ends (the
    quintic smoothstep) dominates: ~3.3e-6 m/s at t = T0. It matters only
    through the Coriolis term when the IMU truth is given (case b)."""
    k = int(round(HALF_WINDOW_S / step_s))
    offsets = np.arange(-k, k + 1) * step_s
    pinv = np.linalg.pinv(np.vander(offsets, DEGREE + 1, increasing=True))
    worst = 0.0
    for i in range(int(round(10.0 / step_s))):
        t = i * step_s
        y = np.array([circle.position(t + s) - circle.position(t) for s in offsets])
        worst = max(worst, float(np.linalg.norm((pinv @ y)[1] - circle.velocity(t))))
    return worst


# ---------------------------------------------------------------- running a case


def origin_args(origin: Origin = ORIGIN) -> list[str]:
    return ["-p", f"truth.origin_lat_deg:={origin.lat_deg}", "-p", f"truth.origin_lon_deg:={origin.lon_deg}",
            "-p", f"truth.origin_alt_m:={origin.alt_m}"]


def follow_args(*extra: str, zero_noise: bool = True) -> list[str]:
    files = ["--params-file", str(PARAMS / "follow_zero_noise.yaml")] if zero_noise else []
    return ["--ros-args", *files, "-p", "truth.source:=topic", "-p", f"truth.timeout_s:={TIMEOUT_S}",
            "-p", "seed:=11", *origin_args(), *extra]


class Case:
    """The node, a probe recording everything it publishes, and the player."""

    def __init__(self, domain: int, node_args: list[str], **player_kw):
        self.domain = domain
        self.node = NodeProcess(node_args, domain)
        self.node.wait_ready()
        self.probe = RosProbe(domain, name="follow_probe")
        self.probe.warm_up()
        for topic, typ in (("/imu/data", Imu), ("/gps/fix", NavSatFix), ("/gps/vel", TwistWithCovarianceStamped),
                           ("/truth/odometry", Odometry), ("/ins/odometry", Odometry),
                           ("/diagnostics", DiagnosticArray)):
            self.probe.record(topic, typ)
        self.dp = DomainParticipant(domain)
        self.px4 = DdsListener(self.dp, "rt/fmu/in/vehicle_visual_odometry", VehicleOdometry_, best_effort=True)
        self.status = DdsListener(self.dp, "rt/ins/status", InsStatus_, best_effort=True)
        self.player = Player(domain, CIRCLE, **player_kw)

    def rec(self, topic):
        return self.probe.recorders[topic]

    def msgs(self, topic, since=0.0):
        return [r.msg for r in self.rec(topic).since(since)]

    def close(self):
        self.player.stop()
        self.px4.close()
        self.status.close()
        self.probe.close()
        rc = self.node.stop()
        assert rc == 0, f"node exit code {rc}:\n{self.node.log()[-3000:]}"


@contextmanager
def case(spare_domains, node_args, **player_kw):
    c = Case(next(spare_domains), node_args, **player_kw)
    try:
        yield c
    finally:
        c.close()


# ---------------------------------------------------------------- diagnostics


def status_of(msg: DiagnosticArray, name: str):
    """(level, message, values) of the named status in one array, or None."""
    for s in msg.status:
        if s.name == name:
            return level_int(s.level), s.message, {kv.key: kv.value for kv in s.values}
    return None


def truth_diags(c: Case, since=0.0):
    """[(t_mono, stamp_ns, level, message, values)] of the truth status."""
    out = []
    for r in c.rec("/diagnostics").since(since):
        s = status_of(r.msg, TRUTH_DIAG)
        if s is not None:
            out.append((r.t_mono, stamp_ns(r.msg), *s))
    return out


def wait_truth_diag(c: Case, pred, timeout: float, since=None):
    """First truth status (level, message, values) satisfying pred(level, message, values)."""
    def test(m):
        s = status_of(m, TRUTH_DIAG)
        return s is not None and pred(*s)
    r = c.rec("/diagnostics").wait_for(test, timeout, since=since)
    return None if r is None else (r.t_mono, *status_of(r.msg, TRUTH_DIAG))


def count(values: dict, key: str) -> int:
    assert key in values, f"diagnostics value {key!r} missing: {sorted(values)}"
    return int(float(values[key]))


def is_true(v: str) -> bool:
    return v.strip().lower() in ("true", "1", "yes")


def wait_ins_aided(c: Case, timeout: float = 25.0):
    def aided(m):
        s = status_of(m, INS_DIAG)
        return s is not None and s[0] == 0
    r = c.rec("/diagnostics").wait_for(aided, timeout, since=0.0)
    assert r is not None, f"INS not aided within {timeout} s:\n{c.node.log()[-3000:]}"
    return r.t_mono


# ---------------------------------------------------------------- checks


def vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def check_imu_closed_form(c: Case, tol: dict, msgs=None, derived: bool = True) -> int:
    """imu/data samples against the ideal IMU on the WGS-84 Earth at their
    stamps. With `derived` (no IMU truth stream) the circle's bound `tol`
    applies where the whole fit window and interpolation bracket lie in the
    steady circle (t >= T0 + TR + W + step); at rest (t <= T0 - W - step) the
    fit is exact (constant position and attitude): FLOAT_MARGIN; the start-up
    ramp in between is not compared. Without `derived` every sample is
    compared with `tol`. Returns the number compared."""
    msgs = c.msgs("/imu/data") if msgs is None else msgs
    assert msgs, "no imu/data"
    edge = HALF_WINDOW_S + 0.02
    worst_f = worst_w = 0.0
    bad = []
    n = 0
    for m in msgs:
        t = c.player.t_of(stamp_ns(m))
        if not derived or t >= CIRCLE.steady_from() + edge:
            tf, tw = tol["da"], tol["dw"]
        elif t <= CIRCLE.T0 - edge:
            tf = tw = FLOAT_MARGIN
        else:
            continue
        n += 1
        f_true, w_true = CIRCLE.true_imu(t, ORIGIN)
        ef = float(np.linalg.norm(vec(m.linear_acceleration) - f_true))
        ew = float(np.linalg.norm(vec(m.angular_velocity) - w_true))
        worst_f, worst_w = max(worst_f, ef), max(worst_w, ew)
        if ef > tf or ew > tw:
            bad.append((round(t, 3), ef, ew))
    assert not bad, (f"{len(bad)}/{n} IMU samples off the closed form (tolerance f {tol['da']:.2e} m/s^2, "
                     f"w {tol['dw']:.1e} rad/s; at rest {FLOAT_MARGIN}); worst f {worst_f:.3e}, w {worst_w:.3e}; "
                     f"first (t, ef, ew): {bad[:5]}")
    print(f"IMU vs closed form: {n} of {len(msgs)} samples compared, max |df| {worst_f:.3e} m/s^2 "
          f"(tol {tol['da']:.3e}), max |dw| {worst_w:.3e} rad/s (tol {tol['dw']:.1e})")
    return n


def wait_player_time(c: Case, t_s: float, timeout: float = 30.0):
    """Sleep until the player's clock has reached closed-form time t_s."""
    deadline = time.monotonic() + timeout
    while c.player.t_of(c.player.now_stamp_ns()) < t_s:
        assert time.monotonic() < deadline, f"player did not reach t = {t_s} s"
        time.sleep(0.02)


def earth_terms_matter(tol: dict):
    """The comparison can tell a node without Earth terms from one with them:
    the Coriolis term 2 Omega x v (1.5e-4 m/s^2 here) and the Earth rate
    (7.3e-5 rad/s) are each well above the tolerances (4.3e-5 m/s^2 with one lost message, 1e-9 rad/s)."""
    coriolis = 2.0 * np.cross(ORIGIN.omega_ie_enu(), CIRCLE.velocity(CIRCLE.steady_from() + 1.0))
    assert np.linalg.norm(coriolis) > 3 * tol["da"], (np.linalg.norm(coriolis), tol)
    assert np.linalg.norm(ORIGIN.omega_ie_enu()) > 3 * tol["dw"]


def check_gps(c: Case, msgs_fix=None, msgs_vel=None) -> tuple[int, int]:
    """GPS fixes and velocities against the truth at their stamps, normalised
    by the reported covariance. The node's GPS errors are white N(0, sigma^2)
    per axis with the reported sigma (src/sim/gps.rs), so for n fixes the
    sum of the 3n squared normalised errors is chi-square(3n); accepted
    between its quantiles at -Z and +Z. Truth position: the ENU point through
    ECEF to WGS-84 (exact); errors in metres with the radii of curvature at
    the truth (linearisation error ~ sigma^2 / R_earth, < 1e-8 m)."""
    fixes = c.msgs("/gps/fix") if msgs_fix is None else msgs_fix
    vels = c.msgs("/gps/vel") if msgs_vel is None else msgs_vel
    assert len(fixes) >= 20, f"{len(fixes)} fixes"
    ss = 0.0
    for m in fixes:
        assert m.status.status >= 0, f"no fix at {stamp_ns(m)}"
        t = c.player.t_of(stamp_ns(m))
        lat, lon, h = ORIGIN.geodetic(CIRCLE.position(t))
        rm, re = radii(lat)
        dn = (math.radians(m.latitude) - lat) * (rm + h)
        de = (math.radians(m.longitude) - lon) * (re + h) * math.cos(lat)
        du = m.altitude - h
        cov = m.position_covariance
        ss += de * de / cov[0] + dn * dn / cov[4] + du * du / cov[8]
    lo, hi = chi2_bounds(3 * len(fixes), Z)
    assert lo < ss < hi, f"GPS position: sum of normalised squared errors {ss:.1f} over {len(fixes)} fixes, accepted ({lo:.1f}, {hi:.1f})"
    # Velocity: ENU over ground = the truth's ENU velocity rotated from the
    # origin's ENU axes into those at the fix (< |p| / R_earth ~ 1e-6 rad,
    # i.e. 2e-6 m/s against sigma >= 0.06 m/s: neglected).
    sv = 0.0
    for m in vels:
        t = c.player.t_of(stamp_ns(m))
        d = vec(m.twist.twist.linear) - CIRCLE.velocity(t)
        cov = m.twist.covariance
        sv += d[0] ** 2 / cov[0] + d[1] ** 2 / cov[7] + d[2] ** 2 / cov[14]
    assert len(vels) >= 20, f"{len(vels)} gps/vel"
    lo, hi = chi2_bounds(3 * len(vels), Z)
    assert lo < sv < hi, f"GPS velocity: sum of normalised squared errors {sv:.1f} over {len(vels)}, accepted ({lo:.1f}, {hi:.1f})"
    print(f"GPS: position chi2 {ss:.1f} / {3 * len(fixes)} dof, velocity chi2 {sv:.1f} / {3 * len(vels)} dof")
    return len(fixes), len(vels)


MAX_FRACTION_BEYOND = 0.05  # Markov: P(fraction beyond 4 sigma > 5 %) <= 6.3e-5 / 0.05 = 1.3e-3 (test_ins.py)


def check_ins(c: Case, since: float, rate_hz: float = 50.0, seconds: float = 0.0):
    """ins/odometry against the node's truth/odometry paired by stamp (same
    frame, same grid), each error over the reported sigma; at most 5 % of
    epochs beyond 4 sigma per component (Markov bound, as test_ins.py)."""
    est = {stamp_ns(m): m for m in c.msgs("/ins/odometry", since)}
    tru = {stamp_ns(m): m for m in c.msgs("/truth/odometry", since)}
    common = sorted(set(est) & set(tru))
    assert len(common) >= 0.8 * rate_hz * seconds, f"{len(common)} paired INS/truth samples (ins {len(est)}, truth {len(tru)})"
    z = {k: [] for k in ("px", "py", "pz", "rx", "ry", "rz", "vx", "vy", "vz")}
    for s in common:
        e, t = est[s], tru[s]
        cp, ct = e.pose.covariance, e.twist.covariance
        pe, pt = vec(e.pose.pose.position), vec(t.pose.pose.position)
        ve, vt = vec(e.twist.twist.linear), vec(t.twist.twist.linear)
        rv = quat_err_enu(e.pose.pose.orientation, t.pose.pose.orientation)
        for i, a in enumerate("xyz"):
            z["p" + a].append((pe[i] - pt[i]) / math.sqrt(cp[i * 7]))
            z["r" + a].append(rv[i] / math.sqrt(cp[(3 + i) * 7]))
            z["v" + a].append((ve[i] - vt[i]) / math.sqrt(ct[i * 7]))
    bad = {k: fraction_beyond(v) for k, v in z.items() if fraction_beyond(v) > MAX_FRACTION_BEYOND}
    assert not bad, f"fraction of INS epochs beyond 4 sigma: {bad}"
    print("INS: max |z| " + ", ".join(f"{k} {max(abs(x) for x in v):.2f}" for k, v in z.items()) + f" over {len(common)} epochs")


def check_truth_odometry(c: Case, tol: dict):
    """The node's truth/odometry: body-frame velocity and yaw of the closed
    form. Velocity, where the fit window lies in the steady circle or at rest
    (see check_imu_closed_form): the fit's slope bound (C_b_n v_ned = C_b_n0
    v_n0 exactly; the Hermite interpolation adds step^4 / 384 R w^5 ~ 2e-11).
    Yaw, everywhere: the local level frame at the vehicle differs from the
    origin's by < |p| / R_earth (< 5e-6 rad within 30 m): 1e-5 rad."""
    msgs = c.msgs("/truth/odometry")
    assert msgs
    edge = HALF_WINDOW_S + 0.02
    for m in msgs:
        t = c.player.t_of(stamp_ns(m))
        if t >= CIRCLE.steady_from() + edge or t <= CIRCLE.T0 - edge:
            dv = np.linalg.norm(vec(m.twist.twist.linear) - CIRCLE.velocity_body(t))
            assert dv <= tol["dv"], f"truth/odometry velocity off by {dv:.2e} m/s at t = {t:.3f} s (tolerance {tol['dv']:.2e})"
        q = m.pose.pose.orientation
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
        dy = math.remainder(yaw - CIRCLE.yaw(t), 2 * math.pi)
        assert abs(dy) < 1e-5, f"truth/odometry yaw off by {dy:.2e} rad at t = {t:.3f} s"


def finite(*xs) -> bool:
    return all(math.isfinite(float(x)) for x in xs)


def check_all_finite(c: Case):
    """No non-finite number in any published message. VehicleOdometry and
    ins/status carry NaN by definition before the filter is initialised
    (everything, quality 0) and when the horizontal position is invalid
    (position and velocity, quality 1), and ins/status has NaN for never-fused quantities; those are checked
    where the message says the value is valid."""
    for m in c.msgs("/imu/data"):
        assert finite(*vec(m.angular_velocity), *vec(m.linear_acceleration), *m.angular_velocity_covariance,
                      *m.linear_acceleration_covariance), m
    for m in c.msgs("/gps/fix"):
        if m.status.status >= 0:
            assert finite(m.latitude, m.longitude, m.altitude, *m.position_covariance), m
    for m in c.msgs("/gps/vel"):
        assert finite(*vec(m.twist.twist.linear), *vec(m.twist.twist.angular), *m.twist.covariance), m
    for topic in ("/truth/odometry", "/ins/odometry"):
        for m in c.msgs(topic):
            p, q = m.pose.pose.position, m.pose.pose.orientation
            assert finite(p.x, p.y, p.z, q.w, q.x, q.y, q.z, *vec(m.twist.twist.linear), *vec(m.twist.twist.angular),
                          *m.pose.covariance, *m.twist.covariance), (topic, m)
    for r in c.rec("/diagnostics").since(0.0):
        for s in r.msg.status:
            for kv in s.values:
                try:
                    x = float(kv.value)
                except ValueError:
                    continue
                # The age of a stream that has not delivered a sample yet
                # (the IMU when none is followed), or its rate before two
                # samples, is honestly unknown: NaN, and only then; so is any
                # age before the node has a ROS time (use_sim_time before the
                # first /clock: the array is then stamped 0).
                if s.name == TRUTH_DIAG and kv.key.endswith(("age_s", "rate_hz")) and not math.isfinite(x):
                    vals = {k.key: k.value for k in s.values}
                    stream = "imu_received" if kv.key.startswith("imu") else "odometry_received"
                    limit = 1 if kv.key.endswith("age_s") else 2
                    no_clock = kv.key.endswith("age_s") and stamp_ns(r.msg) == 0
                    assert no_clock or count(vals, stream) < limit, \
                        f"{s.name}: {kv.key} = {kv.value} with {stream} = {vals[stream]}, stamp {stamp_ns(r.msg)}"
                    continue
                # The INS status reports NaN for what it has no value of yet
                # before its first GPS fusion (time_since_gps_fused_s: "NaN if
                # never fused", msg/msg/InsStatus.msg).
                if s.name == INS_DIAG and not math.isfinite(x):
                    vals = {k.key: k.value for k in s.values}
                    assert count(vals, "gps_fused") == 0, f"{s.name}: {kv.key} = {kv.value} after GPS was fused"
                    continue
                assert math.isfinite(x), f"{s.name}: {kv.key} = {kv.value}"
    for g in c.px4.since(0.0):
        m = g.msg
        if m.quality > 0:  # initialised: the attitude always
            assert finite(*m.q, *m.angular_velocity, *m.orientation_variance), m
        if m.quality > 1:  # horizontal position valid: position and velocity too
            assert finite(*m.position, *m.velocity, *m.position_variance, *m.velocity_variance), m
    for g in c.status.since(0.0):
        m = g.msg
        if m.initialised:
            assert finite(*m.position_std, *m.velocity_std, *m.attitude_std, *m.gyro_bias, *m.accel_bias), m


def strictly_increasing(stamps: list[int]) -> bool:
    return all(b > a for a, b in zip(stamps, stamps[1:]))


# ---------------------------------------------------------------- (a) odometry only, wall time


def test_a_odometry_only_wall_time(spare_domains):
    tol = fit_bounds(0.02)
    earth_terms_matter(tol)
    with case(spare_domains, follow_args(), step_ns=20_000_000) as c:
        # Before any truth: ERROR on the truth status (published once per
        # second of ROS time: wait up to 2.5 s).
        pre = wait_truth_diag(c, lambda lvl, msg, v: True, 2.5, since=0.0)
        assert pre is not None, f"no '{TRUTH_DIAG}' status before truth arrived:\n{c.node.log()[-2000:]}"
        assert pre[1] == 2, f"truth status before any truth: level {pre[1]} ({pre[2]!r}), expected ERROR (2)"
        c.player.start()
        t_aided = wait_ins_aided(c)
        wait_player_time(c, CIRCLE.steady_from() + 1.0)
        time.sleep(8.0)
        t_end = time.monotonic()
        # Diagnostics: OK over the whole aided window, counters consistent.
        d = [x for x in truth_diags(c, t_aided) if x[0] <= t_end]
        assert len(d) >= 6, f"{len(d)} truth statuses in 8 s (1 Hz expected)"
        assert all(x[2] == 0 for x in d), [(x[2], x[3]) for x in d if x[2] != 0]
        v = d[-1][4]
        assert count(v, "odometry_received") >= 0.9 * 50 * 8, v
        assert count(v, "imu_received") == 0, v
        for k in ("rejected_non_finite", "time_reversals", "gaps", "restarts"):
            assert count(v, k) == 0, (k, v)
        assert not is_true(v["stale"]), v
        assert 0.0 <= float(v["age_s"]) < TIMEOUT_S, v
        n = check_imu_closed_form(c, tol)
        assert n >= 0.9 * 100 * 8, f"only {n} IMU samples compared"
        assert strictly_increasing([stamp_ns(m) for m in c.msgs("/imu/data")])
        check_truth_odometry(c, tol)
        check_gps(c)
        # No INS consistency check here: with every IMU noise term zero the
        # filter's process noise is zero and its covariance collapses (roll /
        # pitch sigma ~1e-8 rad after a few seconds) below what the derived
        # truth can support (|df| up to 2.5e-5 m/s^2, i.e. ~2.6e-6 rad of
        # tilt), so normalised errors of ~300 would test a degenerate filter,
        # not the follow mode. The INS is checked with the x500 noise in (c).
        check_all_finite(c)


# ---------------------------------------------------------------- (b) with a noiseless IMU


def test_b_with_noiseless_imu(spare_domains):
    # The node's 100 Hz IMU samples fall on the truth IMU's stamps (both on a
    # 10 ms grid from the first odometry stamp), so the IMU truth is used as
    # it is: f = f_gz + C_b_n0 (g_sim e_down + 2 Omega x v - g(r)), w = w_gz +
    # C_b_n0 Omega, at every sample, ramp included. The derived quantities
    # left are v in the Coriolis term, 2 Omega |dv| with |dv| from
    # ramp_velocity_error (~4.8e-10 m/s^2), the attitude between odometry
    # samples (exact when steady, Hermite error < 1e-8 rad on the ramp,
    # multiplying |g_sim - g| ~ 3e-3 m/s^2: < 3e-11) and the position in g(r)
    # (< 1e-9 m * 3.1e-6 s^-2): so 2 Omega |dv| + FLOAT_MARGIN.
    dv_ramp = ramp_velocity_error(0.02)
    tol = {"da": 2 * 7.2921e-5 * dv_ramp + FLOAT_MARGIN, "dw": FLOAT_MARGIN, "dv": fit_bounds(0.02)["dv"]}
    args = follow_args("-p", "truth.imu_topic:=/x500_0/imu", "-p", "truth.imu_earth_terms:=true")
    with case(spare_domains, args, imu_topic="/x500_0/imu", step_ns=10_000_000, odom_every=2) as c:
        c.player.start()
        ok = wait_truth_diag(c, lambda lvl, msg, v: lvl == 0 and count(v, "imu_received") > 0, 10.0, since=0.0)
        assert ok is not None, f"truth status never OK with the IMU:\n{c.node.log()[-3000:]}"
        time.sleep(6.0)
        v = truth_diags(c)[-1][4]
        assert count(v, "imu_received") >= 0.9 * 100 * 6, v
        n = check_imu_closed_form(c, tol, derived=False)
        assert n >= 0.9 * 100 * 6
        check_truth_odometry(c, tol)
        check_gps(c)
        check_all_finite(c)


# ---------------------------------------------------------------- (c) /clock at twice real time


def test_c_sim_time_at_twice_real_time(spare_domains):
    speed = 2.0
    imu_rate = 100.0
    args = follow_args("-p", "use_sim_time:=true", "-p", f"imu_rate_hz:={imu_rate}", zero_noise=False)
    with case(spare_domains, args, step_ns=20_000_000, clock_speed=speed) as c:
        c.player.start()
        t_aided = wait_ins_aided(c)
        # A window of wall time: rates in wall and in sim time.
        w0, s0 = time.monotonic(), c.player.now_stamp_ns()
        time.sleep(5.0)
        w1, s1 = time.monotonic(), c.player.now_stamp_ns()
        achieved = (s1 - s0) * 1e-9 / (w1 - w0)  # the player's real speed-up
        assert achieved > 1.5, f"player ran at only {achieved:.2f}x real time (machine too loaded?)"
        imu = [r for r in c.rec("/imu/data").since(w0) if r.t_mono <= w1]
        stamps = [stamp_ns(r.msg) for r in imu]
        assert strictly_increasing(stamps)
        rate_sim = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9)
        assert abs(rate_sim / imu_rate - 1) < 0.02, f"IMU rate in sim time {rate_sim:.2f} Hz"
        # Stamps are exactly periodic in sim time (10 ms), no gap.
        assert {b - a for a, b in zip(stamps, stamps[1:])} == {10_000_000}, "IMU stamps not 10 ms apart"
        rate_wall = len(imu) / (w1 - w0)
        assert abs(rate_wall / (imu_rate * achieved) - 1) < 0.1, \
            f"IMU arrivals {rate_wall:.1f}/s of wall time at a {achieved:.2f}x clock (expected {imu_rate * achieved:.1f})"
        # Stamps are sim time, and the node keeps up with it: the newest IMU
        # stamp lags the newest truth by the smoothing delay (W + one odometry
        # period = 60 ms of sim time) plus delivery (<~0.1 s wall = 0.2 s sim).
        lag_s = (s1 - stamps[-1]) * 1e-9
        assert 0.0 <= lag_s < 0.06 + 0.3, f"IMU lags the simulation by {lag_s:.3f} s of sim time"
        assert all(abs(stamp_ns(r.msg) - s1) < 60e9 for r in imu)  # sim time (starts at 100 s), not wall time
        diags = truth_diags(c, w0)
        diags = [x for x in diags if x[0] <= w1]
        assert diags and all(x[2] == 0 for x in diags), [(x[2], x[3]) for x in diags]
        assert all(s0 - 2e9 <= x[1] <= s1 + 1e9 for x in diags), "diagnostics not stamped in sim time"
        # Once per second of ROS (= sim) time: ~2 per wall second at 2x.
        assert len(diags) >= 0.7 * achieved * (w1 - w0), f"{len(diags)} truth statuses in {w1 - w0:.1f} s wall at {achieved:.2f}x"

        # The simulation pauses for 1.5 s of wall time (> truth.timeout_s):
        # sim time stands still, so the truth is not stale and no output comes.
        c.player.freeze()
        t_f = time.monotonic()
        time.sleep(1.5)
        t_u = time.monotonic()
        c.player.unfreeze()
        during = [r for r in c.rec("/imu/data").since(t_f + 0.3) if r.t_mono <= t_u]
        assert not during, f"{len(during)} IMU samples while the simulation was paused"
        paused = [x for x in truth_diags(c, t_f) if x[0] <= t_u + 0.2]
        assert all(x[2] == 0 for x in paused), f"truth status while paused: {[(x[2], x[3]) for x in paused]}"
        back = c.rec("/imu/data").wait_for(lambda m: True, 2.0, since=t_u)
        assert back is not None, "IMU did not resume after the pause"
        time.sleep(3.0)
        v = truth_diags(c)[-1][4]
        assert count(v, "gaps") == 0 and count(v, "restarts") == 0 and not is_true(v["stale"]), v
        check_gps(c)
        check_ins(c, t_aided, seconds=5.0)
        check_all_finite(c)


# ---------------------------------------------------------------- (d) faults


def test_d_gap_reversal_nan_raise_warn_and_never_reach_the_outputs(spare_domains):
    tol = fit_bounds(0.02)
    with case(spare_domains, follow_args(), step_ns=20_000_000) as c:
        p = c.player
        p.start()
        ok = wait_truth_diag(c, lambda lvl, msg, v: lvl == 0, 10.0, since=0.0)
        assert ok is not None, f"truth status never OK:\n{c.node.log()[-3000:]}"
        wait_player_time(c, CIRCLE.steady_from() + 1.0)

        # 1. A gap of 2 s (> truth.timeout_s = 0.5 s): WARN with stale true
        #    before the stream resumes, then OK once the gap is older than the
        #    timeout; the outputs resume.
        last_before = p.now_stamp_ns()
        t_gap = time.monotonic()
        p.pause()
        stale = wait_truth_diag(c, lambda lvl, msg, v: lvl == 1 and is_true(v.get("stale", "")), 2.0, since=t_gap)
        time.sleep(max(0.0, t_gap + 2.0 - time.monotonic()))
        t_res = time.monotonic()
        p.resume()
        assert stale is not None, f"no WARN stale during a 2 s truth gap: {[(x[2], x[3]) for x in truth_diags(c, t_gap)]}"
        assert stale[0] - t_gap >= TIMEOUT_S - 0.1, "stale reported before truth.timeout_s"
        assert "stale" in stale[2].lower(), stale[2]
        time.sleep(0.1)
        with p.lock:
            first_after = min(x.stamp_ns for x in p.log if x.kind == "odom" and x.stamp_ns > last_before + 1_500_000_000)
        ok = wait_truth_diag(c, lambda lvl, msg, v: lvl == 0, 1.0 + TIMEOUT_S + 1.0, since=t_res)
        assert ok is not None, f"truth status not OK after the gap: {[(x[2], x[3]) for x in truth_diags(c, t_res)]}"
        assert count(ok[3], "gaps") >= 1, ok[3]
        assert c.rec("/imu/data").wait_for(lambda m: stamp_ns(m) > first_after, 2.0, since=t_res), "IMU did not resume"
        in_gap = [stamp_ns(m) for m in c.msgs("/imu/data") if last_before < stamp_ns(m) < first_after]
        assert not in_gap, f"{len(in_gap)} IMU samples stamped inside the truth gap"
        time.sleep(1.5)

        # 2. One sample stamped 1 s back (and 100 m off): WARN, counted, unused.
        def reversed_sample(prev):
            t = p.t_of(prev - 1_000_000_000)
            return p.odometry(prev - 1_000_000_000, position=CIRCLE.position(t) + np.array([100.0, 0.0, 0.0]))
        t_rev = time.monotonic()
        p.inject_after_next(reversed_sample)
        rev = wait_truth_diag(c, lambda lvl, msg, v: lvl == 1 and count(v, "time_reversals") >= 1, 2.0, since=t_rev)
        assert rev is not None, f"no WARN for a time reversal: {[(x[2], x[3]) for x in truth_diags(c, t_rev)]}"
        assert "backward" in rev[2].lower() or "revers" in rev[2].lower(), rev[2]
        ok = wait_truth_diag(c, lambda lvl, msg, v: lvl == 0, 1.0 + TIMEOUT_S + 1.0, since=rev[0])
        assert ok is not None, "truth status not OK after the reversal"
        time.sleep(0.5)

        # 3. A NaN in the pose: WARN, counted as non-finite, dropped.
        def nan_sample(prev):
            return p.odometry(prev + 5_000_000, position=np.array([math.nan, 0.0, 0.0]))
        t_nan = time.monotonic()
        p.inject_after_next(nan_sample)
        nan = wait_truth_diag(c, lambda lvl, msg, v: lvl == 1 and count(v, "rejected_non_finite") >= 1, 2.0, since=t_nan)
        assert nan is not None, f"no WARN for a NaN pose: {[(x[2], x[3]) for x in truth_diags(c, t_nan)]}"
        assert "non-finite" in nan[2].lower() or "nan" in nan[2].lower(), nan[2]
        ok = wait_truth_diag(c, lambda lvl, msg, v: lvl == 0, 1.0 + TIMEOUT_S + 1.0, since=nan[0])
        assert ok is not None, "truth status not OK after the NaN sample"
        time.sleep(1.0)

        # Nothing from bad data: every IMU sample of the whole run equals the
        # closed form (a sample made from the 100 m-off or NaN pose could not),
        # stamps strictly increase, GPS stays within its noise of the truth.
        stamps = [stamp_ns(m) for m in c.msgs("/imu/data")]
        assert strictly_increasing(stamps), "IMU stamps not strictly increasing"
        check_imu_closed_form(c, tol)
        check_gps(c)
        check_all_finite(c)
        v = truth_diags(c)[-1][4]
        print(f"truth diagnostics at the end: {v}")
        assert count(v, "time_reversals") == 1 and count(v, "rejected_non_finite") == 1 and count(v, "restarts") == 0, v
