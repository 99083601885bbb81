//! IMU gaps in a turn and heading recovery (issue #9): GIVEN/WHEN/THEN tests
//! on the core with the test-support truth, a Gazebo-style noisy tactical
//! IMU and a white-noise GPS (PX4 SITL noise), fixed seeds.
//!
//! Bounds. A consistent filter's heading error is N(0, sigma_psi^2) at each
//! instant; over a run the errors are strongly correlated in time (they
//! change on the scale of the GPS correction time, seconds), so a run of
//! 40 s has at most a few dozen effectively independent values. The bound
//! |e_psi| <= 5 sigma_psi at every GPS epoch then fails a consistent filter
//! with probability below 50 * 5.7e-7 = 3e-5 per run. The bridge of the
//! old code (hold the new sample, no covariance for it) fails it by orders
//! of magnitude in a turn entered during the gap (see the figures in the
//! README, "IMU gaps and heading").

mod common;

use common::*;
use ins_gps_sim::ins::{FilterImuSpec, InitState, Ins, InsConfig, NavState};
use ins_gps_sim::types::{TruthSource, TruthState};
use nalgebra::{UnitQuaternion, Vector3};

const IMU_HZ: f64 = 250.0;
const GPS_HZ: f64 = 10.0;
const V: f64 = 5.0;
const G: f64 = 9.80665;

/// Smooth ramp 0 -> 1 over [0, 1] (`x^2 (3 - 2x)`), its integral and slope.
fn ramp(x: f64) -> (f64, f64, f64) {
    if x <= 0.0 {
        (0.0, 0.0, 0.0)
    } else if x >= 1.0 {
        (1.0, x - 0.5, 0.0)
    } else {
        (x * x * (3.0 - 2.0 * x), x * x * x - 0.5 * x * x * x * x, 6.0 * x * (1.0 - x))
    }
}

/// Level flight at `V` m/s along the heading, yaw rate switched on and off
/// smoothly (over `W` s) at the given times, coordinated bank
/// `atan(V r / g)` (so roll rate too while the yaw rate changes).
#[derive(Clone)]
struct Turns {
    /// (start, stop, rate) of each turn [s, s, rad/s].
    turns: Vec<(f64, f64, f64)>,
}

impl Turns {
    const W: f64 = 0.5;
    /// Yaw, yaw rate and its derivative at t.
    fn yaw(&self, t: f64) -> (f64, f64, f64) {
        let (mut y, mut r, mut dr) = (0.0, 0.0, 0.0);
        for &(on, off, rate) in &self.turns {
            for (t0, s) in [(on, 1.0), (off, -1.0)] {
                let (v, i, d) = ramp((t - t0) / Self::W);
                y += s * rate * Self::W * i;
                r += s * rate * v;
                dr += s * rate * d / Self::W;
            }
        }
        (y, r, dr)
    }
}

impl Kinematics for Turns {
    fn vel(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (y, r, _) = self.yaw(t);
        let v = Vector3::new(V * y.cos(), V * y.sin(), 0.0);
        (v, Vector3::new(-v.y * r, v.x * r, 0.0))
    }
    fn euler(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (y, r, dr) = self.yaw(t);
        let k = V / G;
        let roll = (k * r).atan();
        let droll = k * dr / (1.0 + (k * r) * (k * r));
        (Vector3::new(roll, 0.0, y), Vector3::new(droll, 0.0, r))
    }
}

fn config() -> (ins_gps_sim::config::ImuModelConfig, InsConfig) {
    let imu = tactical_imu(IMU_HZ);
    let cfg = InsConfig { imu_spec_from_sim: false, imu: FilterImuSpec::from_sim(&imu, IMU_HZ), ..InsConfig::default() };
    (imu, cfg)
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Heading error (true - estimate) [rad] and its 1 sigma.
fn heading(ins: &Ins, t: &TruthState) -> Option<(f64, f64)> {
    let out = ins.output()?;
    let e = errors(&out.nav, t)[2].z;
    Some((e, out.cov_att_ned()[(2, 2)].sqrt()))
}

/// What a run saw after its gap.
#[derive(Debug, Default)]
struct GapRun {
    /// Largest |heading error| / sigma at any GPS epoch after initialisation.
    worst_ratio: f64,
    /// Heading error and sigma at the first GPS epoch after the gap [deg].
    after_gap: (f64, f64),
    /// Largest horizontal error from 5 s after the gap to the end [m].
    pos_err_late: f64,
    resets: u64,
    realigns: u64,
    final_heading_err_deg: f64,
}

/// Fly `kin` for `t_end` s; no IMU sample and no GPS fix in `[gap.0, gap.1)`.
fn fly(kin: Turns, gap: (f64, f64), t_end: f64, seed: u64, setup: impl FnOnce(&mut Harness<AnalyticTruth<Turns>>)) -> GapRun {
    let (imu, cfg) = config();
    let mut h = Harness::new(AnalyticTruth::new(kin, ORIGIN), imu, cfg, IMU_HZ, GPS_HZ, seed);
    setup(&mut h);
    let mut r = GapRun::default();
    let mut first_after = true;
    let n = (t_end * IMU_HZ).round() as u64;
    let resets0 = h.ins.status().counters.resets;
    while h.k < n {
        let t = h.k as f64 / IMU_HZ;
        if t >= gap.0 && t < gap.1 {
            // The truth advances (so it is there after the gap), nothing reaches the filter.
            let _ = h.truth.state_at(h.k * h.dt_ns);
            h.k += 1;
            continue;
        }
        if !h.step(GpsMode::Normal) || !h.ins.is_initialised() {
            continue;
        }
        let (e, s) = heading(&h.ins, &h.last_truth).unwrap();
        r.worst_ratio = r.worst_ratio.max(e.abs() / s);
        if t >= gap.1 && first_after {
            first_after = false;
            r.after_gap = (e.to_degrees(), s.to_degrees());
        }
        if t >= gap.1 + 5.0 {
            let (err, _) = h.err_sigma().unwrap();
            r.pos_err_late = r.pos_err_late.max(err[0].xy().norm());
        }
        r.final_heading_err_deg = wrap(e).to_degrees();
    }
    let c = h.ins.status().counters;
    r.resets = c.resets - resets0;
    r.realigns = c.heading_realigns;
    r
}

/// GIVEN a steady 0.4 rad/s turn at 5 m/s (11.5 deg bank), aided for 20 s,
/// WHEN the IMU and GPS stop for 0.05 to 3 s in the turn, THEN the heading
/// error stays inside 5 sigma throughout (see the module docs), the
/// horizontal position is within 1 m from 5 s after the gap, and at most
/// one reset happens (the first fix after a long gap may reset position).
#[test]
fn gaps_of_various_lengths_in_a_steady_turn_stay_consistent() {
    for (i, len) in [0.05, 0.3, 0.7, 1.5, 3.0].into_iter().enumerate() {
        let kin = Turns { turns: vec![(10.0, 1e9, 0.4)] };
        let r = fly(kin, (25.0, 25.0 + len), 40.0, 40 + i as u64, |_| {});
        println!("steady turn, gap {len} s: {r:?}");
        assert!(r.worst_ratio < 5.0, "gap {len} s: heading error reached {:.2} sigma ({r:?})", r.worst_ratio);
        assert!(r.pos_err_late < 1.0, "gap {len} s: horizontal error {:.2} m 5 s after the gap", r.pos_err_late);
        assert!(r.resets <= 1, "gap {len} s: {} resets", r.resets);
    }
}

/// GIVEN straight flight, WHEN the IMU and GPS stop for 0.7 / 1.5 / 3 s
/// while a 0.4 rad/s turn starts (the rate and the bank change inside the
/// gap: 0 before it, 0.4 rad/s after), THEN the heading error stays inside
/// 5 sigma throughout and the position is within 1 m from 5 s after the gap
/// with at most one reset. Holding the first new sample over the gap (the
/// old bridge) would claim a heading std of 0.05 deg against an error of
/// about 0.4 rad/s times the gap part before the turn.
#[test]
fn gaps_over_a_turn_entry_stay_consistent_and_recover() {
    for (i, len) in [0.7, 1.5, 3.0].into_iter().enumerate() {
        let t_on = 25.0 + 0.5 * len - 0.5 * Turns::W;
        let kin = Turns { turns: vec![(t_on, 1e9, 0.4)] };
        let r = fly(kin, (25.0, 25.0 + len), 40.0, 50 + i as u64, |_| {});
        println!("turn entry in gap {len} s: {r:?}");
        assert!(r.worst_ratio < 5.0, "gap {len} s: heading error reached {:.2} sigma ({r:?})", r.worst_ratio);
        assert!(r.pos_err_late < 1.0, "gap {len} s: horizontal error {:.2} m 5 s after the gap", r.pos_err_late);
        assert!(r.resets <= 1, "gap {len} s: {} resets", r.resets);
    }
}

/// GIVEN straight flight, WHEN a whole 45 deg turn happens inside a 4 s gap
/// (straight at both ends: the samples around the gap do not show it; the
/// gap's attitude random walk gives the heading about 10 deg of sigma, so
/// this is a 4.5 sigma error) and the vehicle turns again 6 s later, THEN
/// the heading is recovered in that turn: from 5 s after its start the
/// heading error is below 2 deg and the position within 1 m, and the resets
/// stop (`reset_counter`, which also steps at a realignment, at most 3 in 70 s, never once every 7 s). The EKF's own
/// convergence from a 4.5 sigma error leaves its heading std somewhat
/// optimistic (measured: 1.6 deg at 5.3 sigma); the bound of 8 sigma on
/// that is a regression bound, not a consistency claim (README, "IMU gaps
/// and heading").
#[test]
fn a_turn_hidden_in_a_gap_is_recovered_at_the_next_turn() {
    let rate = 45f64.to_radians() / 1.5;
    let kin = Turns { turns: vec![(26.0, 27.5, rate), (34.0, 36.0, 0.3)] };
    let (imu, cfg) = config();
    let mut h = Harness::new(AnalyticTruth::new(kin, ORIGIN), imu, cfg, IMU_HZ, GPS_HZ, 61);
    let (gap0, gap1) = (25.0, 29.0);
    let n = (70.0 * IMU_HZ) as u64;
    let mut err_after = (0.0f64, 0.0f64);
    let mut pos_late: f64 = 0.0;
    while h.k < n {
        let t = h.k as f64 / IMU_HZ;
        if (gap0..gap1).contains(&t) {
            let _ = h.truth.state_at(h.k * h.dt_ns);
            h.k += 1;
            continue;
        }
        if h.step(GpsMode::Normal) && h.ins.is_initialised() && t >= 39.0 {
            let (e, s) = heading(&h.ins, &h.last_truth).unwrap();
            err_after.0 = err_after.0.max(e.abs().to_degrees());
            err_after.1 = err_after.1.max(e.abs() / s);
            pos_late = pos_late.max(h.err_sigma().unwrap().0[0].xy().norm());
        }
    }
    let c = h.ins.status().counters;
    println!("hidden turn: err after {err_after:?} (deg, sigma), pos {pos_late:.2} m, {c:?}");
    assert!(err_after.0 < 2.0 && err_after.1 < 8.0, "heading after the second turn: {err_after:?}");
    assert!(pos_late < 1.0, "horizontal error {pos_late:.2} m");
    let steps = h.ins.status().reset_counter;
    assert!(steps <= 3, "reset_counter stepped {steps} times ({c:?})");
}

/// GIVEN a filter started with a 30 deg heading error and a claimed heading
/// std of 0.01 deg (any disturbance that left the heading wrong and the
/// covariance sure of it), WHEN the vehicle turns, THEN the heading is
/// realigned from GPS velocity changes: within 10 s of the turn's start the
/// error is below 2 deg and inside 3 sigma, and the resets do not repeat
/// (`reset_counter`, realignments included, at most 3 in 60 s instead of a step every 7 s).
#[test]
fn an_overconfident_wrong_heading_recovers_in_the_next_turn() {
    let kin = Turns { turns: vec![(20.0, 26.0, 0.3), (40.0, 44.0, -0.3)] };
    let (imu, cfg) = config();
    let mut h = Harness::new(AnalyticTruth::new(kin, ORIGIN), imu, cfg, IMU_HZ, GPS_HZ, 71);
    // Start explicitly with the wrong heading.
    let t0 = h.truth.state_at(0);
    h.step(GpsMode::Normal);
    let (r, p, y) = t0.q_nb.euler_angles();
    let nav = NavState { t_ns: 0, pos: t0.pos, v_ned: t0.v_ned, q_nb: UnitQuaternion::from_euler_angles(r, p, y + 30f64.to_radians()) };
    let s = Vector3::repeat(0.01f64.to_radians());
    h.ins.initialise(&InitState { nav, pos_std_ned: Vector3::repeat(0.5), vel_std_ned: Vector3::repeat(0.1), att_std_ned: s, imu_errors: Default::default() }).unwrap();
    let mut worst_late = (0.0f64, 0.0f64);
    h.run(60.0, GpsMode::Normal, |h| {
        if h.t_s() >= 30.0 {
            let (e, s) = heading(&h.ins, &h.last_truth).unwrap();
            worst_late.0 = worst_late.0.max(wrap(e).abs().to_degrees());
            worst_late.1 = worst_late.1.max(wrap(e).abs() / s);
        }
    });
    let c = h.ins.status().counters;
    println!("overconfident heading: late {worst_late:?} (deg, sigma), {c:?}");
    assert!(c.heading_realigns >= 1, "{c:?}");
    assert!(worst_late.0 < 2.0 && worst_late.1 < 3.0, "{worst_late:?}");
    let steps = h.ins.status().reset_counter;
    assert!(steps <= 3, "reset_counter stepped {steps} times ({c:?})");
}
