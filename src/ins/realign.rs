//! Heading check and realignment from GPS velocity changes.
//!
//! Between two GPS velocities `pair_s` (1 s) apart the strapdown's own velocity change
//! `a = dv_ins` (specific force rotated with the filter's attitude, plus
//! gravity and Coriolis) and the GPS one `b = v_k - v_{k-1}` differ, in the
//! horizontal, by the rotation of the filter's heading error `dpsi`:
//! `b_h = R_D(dpsi) a_h + n`. Over a window of such pairs the least-squares
//! rotation is `dpsi = atan2(sum (a x b)_D / s^2, sum a . b / s^2)` with
//! variance `1 / sum |a_h|^2 / s^2` (small-angle linearisation of
//! `b = a + dpsi (e_D x a)`), where `s^2` per pair and horizontal axis is the
//! two GPS velocity variances plus what else makes `a` differ from `b`: the
//! tilt (`g sigma_tilt dt`), the accelerometer bias (`sigma_ba dt`) and
//! noise (`q_a dt`). It needs horizontal acceleration (a turn, a speed
//! change); at constant velocity `a = 0` carries no heading and nothing is
//! decided. This works for any vehicle: it does not assume that the body
//! points along the velocity (course over ground), which a multicopter does
//! not.
//!
//! The check is a chi-square test of the filter's heading against that
//! estimate, `dpsi^2 / (sigma_dpsi^2 + P_psipsi)` against `k^2`, with
//! `k = armed_sigma` (3) after an IMU gap past `realign.gap_s` or a reset of
//! position/velocity (when the heading is suspect), and `k = watch_sigma` (5)
//! otherwise (a heading the filter is sure of and which is wrong, whatever
//! made it so). When the test fails the heading is realigned: the attitude
//! is turned by `dpsi` about the down axis, its heading variance set to the
//! estimate's, its heading cross-covariances zeroed, and position and
//! velocity reset to the fix (one reset, `ResetReason::HeadingRealigned`).
//! When it passes with a usable estimate (sigma at most
//! `max_estimate_std_rad`) the check is disarmed.
//!
//! Each pair's `a` is kept in the filter's current heading: a fusion that
//! turns the attitude by `dphi_D` turns the stored `a` with it.

use std::collections::VecDeque;

use nalgebra::{Vector2, Vector3};

use crate::ins::gaps::RealignConfig;
use crate::types::TimeNs;

/// GPS velocities further apart than the pair baseline plus this do not form a pair \[s\].
pub const MAX_PAIR_S: f64 = 0.6;

/// Pairs a decision needs at least.
pub const MIN_PAIRS: usize = 3;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Pair {
    t_ns: TimeNs,
    a: Vector2<f64>,
    b: Vector2<f64>,
    var: f64,
}

/// The heading estimate of a window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingEstimate {
    /// Rotation to apply to the filter's heading \[rad\] (true = filter + dpsi).
    pub dpsi: f64,
    /// Its variance \[rad^2\].
    pub var: f64,
    pub pairs: usize,
}

/// What to do after a check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Not enough information (no acceleration, too few pairs).
    Undecided,
    /// The filter's heading agrees with the estimate.
    Consistent(HeadingEstimate),
    /// Realign the heading by the estimate.
    Realign(HeadingEstimate),
}

#[derive(Debug, Clone, Default)]
pub struct HeadingMonitor {
    /// Strapdown velocity change since the last GPS velocity (NED).
    dv_ins: Vector3<f64>,
    dt_ins: f64,
    last: Option<(TimeNs, Vector3<f64>, Vector3<f64>)>,
    pairs: VecDeque<Pair>,
    /// A gap or a reset made the heading suspect.
    pub armed: bool,
}

impl HeadingMonitor {
    /// Add one strapdown interval's velocity change.
    #[inline]
    pub fn add_ins(&mut self, dv_ned: &Vector3<f64>, dt: f64) {
        self.dv_ins += dv_ned;
        self.dt_ins += dt;
    }

    /// Forget everything measured (after a gap, a restart or a realignment).
    pub fn clear(&mut self) {
        let armed = self.armed;
        *self = Self { armed, ..Self::default() };
    }

    /// The filter's attitude turned by `dpsi` about down: keep the stored
    /// strapdown changes in the current heading.
    pub fn rotate(&mut self, dpsi: f64) {
        if dpsi == 0.0 {
            return;
        }
        let (s, c) = dpsi.sin_cos();
        let r = |v: &Vector2<f64>| Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y);
        for p in self.pairs.iter_mut() {
            p.a = r(&p.a);
        }
        let h = r(&Vector2::new(self.dv_ins.x, self.dv_ins.y));
        self.dv_ins.x = h.x;
        self.dv_ins.y = h.y;
    }

    /// A GPS velocity `v` (1 sigma `std`) at `t_ns`. A pair is closed once
    /// `pair_s` has passed since the last one (longer baselines: the
    /// velocity change grows with the baseline, the GPS noise does not).
    /// What else separates the strapdown change from the GPS one enters its
    /// variance per horizontal axis as `extra_dt2 * dt^2 + extra_dt * dt`.
    #[allow(clippy::too_many_arguments)]
    pub fn add_gps(&mut self, t_ns: TimeNs, v: &Vector3<f64>, std: &Vector3<f64>, extra_dt2: f64, extra_dt: f64, pair_s: f64, window_s: f64) {
        if !(v.iter().chain(std.iter()).all(|x| x.is_finite()) && extra_dt2.is_finite() && extra_dt.is_finite()) {
            return;
        }
        if let Some((tl, vl, sl)) = self.last {
            let dt = (t_ns as f64 - tl as f64) * 1e-9;
            if dt <= 0.0 {
                // Out of order or repeated: not a velocity change.
                return;
            }
            if dt + 1e-9 < pair_s {
                return;
            }
            if dt <= pair_s + MAX_PAIR_S && self.dt_ins > 0.0 {
                let var = 0.5 * (std.x * std.x + std.y * std.y + sl.x * sl.x + sl.y * sl.y) + extra_dt2 * dt * dt + extra_dt * dt;
                self.pairs.push_back(Pair { t_ns, a: Vector2::new(self.dv_ins.x, self.dv_ins.y), b: Vector2::new(v.x - vl.x, v.y - vl.y), var });
            }
        }
        self.last = Some((t_ns, *v, *std));
        self.dv_ins = Vector3::zeros();
        self.dt_ins = 0.0;
        let w_ns = (window_s * 1e9) as TimeNs;
        while self.pairs.front().is_some_and(|p| t_ns.saturating_sub(p.t_ns) > w_ns) {
            self.pairs.pop_front();
        }
    }

    /// The window's estimate, if it has any information.
    pub fn estimate(&self) -> Option<HeadingEstimate> {
        let (mut sd, mut sc, mut info) = (0.0, 0.0, 0.0);
        for p in &self.pairs {
            if p.var.is_nan() || p.var <= 0.0 {
                continue;
            }
            sd += p.a.dot(&p.b) / p.var;
            sc += (p.a.x * p.b.y - p.a.y * p.b.x) / p.var;
            info += p.a.norm_squared() / p.var;
        }
        (info > 0.0 && info.is_finite()).then(|| HeadingEstimate { dpsi: sc.atan2(sd), var: 1.0 / info, pairs: self.pairs.len() })
    }

    /// Check the filter's heading (variance `p_psi`) against the window.
    pub fn check(&mut self, p_psi: f64, cfg: &RealignConfig) -> Decision {
        let Some(e) = self.estimate() else { return Decision::Undecided };
        if e.pairs < MIN_PAIRS || e.var > cfg.max_estimate_std_rad.powi(2) {
            return Decision::Undecided;
        }
        let k = if self.armed { cfg.armed_sigma } else { cfg.watch_sigma };
        let chi2 = e.dpsi * e.dpsi / (e.var + p_psi.max(0.0));
        if chi2 > k * k {
            Decision::Realign(e)
        } else {
            self.armed = false;
            Decision::Consistent(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN a vehicle turning (acceleration rotating in the horizontal)
    /// seen by a filter whose heading is 20 deg off, WHEN the pairs are
    /// noise-free, THEN the estimate is the 20 deg and the check realigns.
    #[test]
    fn recovers_a_heading_error_from_a_turn() {
        let err = 20f64.to_radians();
        let mut m = HeadingMonitor::default();
        let cfg = RealignConfig::default();
        let mut v = Vector3::new(5.0, 0.0, 0.0);
        for k in 0..30 {
            let th = k as f64 * 0.04;
            // True acceleration 2 m/s^2 perpendicular to the velocity, 0.1 s.
            let a_true = Vector3::new(-th.sin(), th.cos(), 0.0) * 2.0 * 0.1;
            // The filter sees it rotated by -err (its heading is err short).
            let (s, c) = (-err).sin_cos();
            let a_ins = Vector3::new(c * a_true.x - s * a_true.y, s * a_true.x + c * a_true.y, 0.0);
            m.add_ins(&a_ins, 0.1);
            v += a_true;
            m.add_gps(k * 100_000_000, &v, &Vector3::repeat(0.02), 0.0, 0.0, 0.0, 3.0);
        }
        let e = m.estimate().unwrap();
        assert!((e.dpsi - err).abs() < 1e-9, "{}", e.dpsi.to_degrees());
        assert!(matches!(m.check(1e-6, &cfg), Decision::Realign(_)));
        // A filter that says it does not know its heading is consistent.
        m.armed = true;
        assert!(matches!(m.check(0.5, &cfg), Decision::Consistent(_)));
        assert!(!m.armed);
    }

    #[test]
    fn constant_velocity_decides_nothing() {
        let mut m = HeadingMonitor::default();
        for k in 0..30 {
            m.add_ins(&Vector3::zeros(), 0.1);
            m.add_gps(k * 100_000_000, &Vector3::new(5.0, 0.0, 0.0), &Vector3::repeat(0.05), 0.0, 0.0, 1.0, 3.0);
        }
        assert_eq!(m.check(1e-6, &RealignConfig::default()), Decision::Undecided);
    }
}
