//! IMU gaps and lost samples: how the filter bridges an interval with no
//! samples, and what that bridge costs in covariance.
//!
//! # The bridge
//!
//! An interval is *lost* when it is longer than 1.5 nominal sample periods
//! (the nominal period is learned from the regular intervals, see
//! [`NominalPeriod`]). Over the part of the interval that no sample covers
//! the rate and specific force are taken as the straight line between the
//! sample before and the sample after (for [`ImuSampleModel::Point`] the
//! whole interval; for [`ImuSampleModel::IntervalMean`], whose sample is the
//! mean over the nominal period ending at its stamp, the interval minus that
//! period, which the new sample itself covers). The strapdown runs over the
//! bridge in sub-steps of at most `max(nominal, 10 ms)`, so a gap in a turn
//! keeps turning.
//!
//! # What the bridge costs
//!
//! The filter's process noise already covers the sensor noise over the
//! gap's length (it is accumulated per sub-step as for real samples). What
//! the samples would have shown is the other error: the true rate between
//! the two samples is not a straight line. Two terms, per body axis, of
//! the integrated angle (and the same for the velocity with the specific
//! force), for an unobserved stretch of length `T`:
//!
//! - **the change seen at the ends**, `d = w_after - w_before`: if the rate
//!   changed once at an unknown time `tau`, uniform in `[0, T]`, the angle is
//!   `w0 tau + w1 (T - tau)` and the straight line gives `(w0 + w1) T / 2`, an
//!   error `d (tau - T / 2)` of variance `d^2 T^2 / 12`;
//! - **changes the ends do not show** (a turn that starts and ends inside the
//!   gap): the rate as a Brownian bridge between the two samples with the
//!   diffusion `q` [rad^2/s^3] the vehicle showed before the gap
//!   ([`RateActivity`]); the integral of a Brownian bridge over `[0, T]` has
//!   variance `q T^3 / 12`.
//!
//! Their sum, divided by `T`, is added as extra white noise (body axes,
//! rotated into NED with the attitude of each sub-step) on the attitude and
//! velocity rows over the bridge, so the covariance propagation carries it
//! into position and couples it with everything else exactly as real noise.
//! Holding one sample instead (the earlier bridge) errs by `d T` and claimed
//! nothing of it.
//!
//! Neither term sees a manoeuvre that starts and ends inside the gap (a
//! bank into a coordinated turn: the rate is zero at both ends, and the
//! accelerometer reads `g / cos(bank)` along the body z axis either way).
//! So over a gap of `realign.gap_s` (0.5 s) or more the attitude also
//! random-walks by `realign.long_gap_att_std_rad` (10 deg) per axis (white
//! noise of PSD `sigma^2 / T` over the bridge, so the propagation gives the
//! velocity and position errors such a tilt makes, `g sigma T / sqrt(3)`,
//! and their correlation with it: without that correlation the first GPS
//! velocity after the gap is read as a tilt error of `dv / (g dt_gps)`, tens
//! of degrees, and the filter diverges): the tilt is
//! re-levelled by the GPS velocity (a tilt error `phi` makes a velocity error
//! growing as `g phi t`, strongly observable), and the heading by the EKF
//! under acceleration and by the heading check ([`crate::ins::realign`]),
//! which the gap arms.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::ins::config::ImuSampleModel;
use crate::types::TimeNs;

/// What the filter does after gaps and with its heading (`ins.realign.*`
/// in an `InsConfig` YAML file; not ROS parameters).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealignConfig {
    /// An IMU gap at least this long may hide any manoeuvre: the attitude
    /// random-walks by `long_gap_att_std_rad` per axis over it (GPS then
    /// re-levels, and the heading check realigns) and the heading check is
    /// armed \[s\].
    pub gap_s: f64,
    /// Attitude random walk over a gap of `gap_s` or more, 1 sigma per axis \[rad\].
    pub long_gap_att_std_rad: f64,
    /// The heading check from GPS velocity changes (see
    /// [`crate::ins::realign`]); off = no realignment ever.
    pub heading_check: bool,
    /// A heading estimate from GPS is used only when its 1 sigma is at most
    /// this \[rad\].
    pub max_estimate_std_rad: f64,
    /// Baseline of one GPS velocity change of the heading estimate \[s\].
    pub pair_s: f64,
    /// Window of GPS velocity changes the heading estimate uses \[s\].
    pub window_s: f64,
    /// Realign when armed (after a gap or a reset) and the filter's heading
    /// differs from the estimate by more than this many sigma of both.
    pub armed_sigma: f64,
    /// Realign when not armed at this many sigma (a heading the filter
    /// is overconfident about, whatever disturbed it).
    pub watch_sigma: f64,
    /// Peak hold of the vehicle's rate activity used for the bridge \[s\].
    pub activity_hold_s: f64,
}

impl Default for RealignConfig {
    fn default() -> Self {
        Self {
            gap_s: 0.5,
            long_gap_att_std_rad: 10f64.to_radians(),
            heading_check: true,
            max_estimate_std_rad: 3f64.to_radians(),
            pair_s: 1.0,
            window_s: 6.0,
            armed_sigma: 3.0,
            watch_sigma: 5.0,
            activity_hold_s: 10.0,
        }
    }
}

impl RealignConfig {
    pub fn validate(&self, errs: &mut Vec<String>) {
        let mut range = |name: &str, x: f64, lo: f64, hi: f64| {
            if !x.is_finite() || x < lo || x > hi {
                errs.push(format!("ins.realign.{name} = {x} must be in [{lo}, {hi}]"));
            }
        };
        range("gap_s", self.gap_s, 0.0, 3600.0);
        range("long_gap_att_std_rad", self.long_gap_att_std_rad, 0.0, 1.0);
        range("max_estimate_std_rad", self.max_estimate_std_rad, 1e-4, 0.5);
        range("pair_s", self.pair_s, 0.0, 10.0);
        range("window_s", self.window_s, 0.2, 600.0);
        range("armed_sigma", self.armed_sigma, 1.0, 100.0);
        range("watch_sigma", self.watch_sigma, 1.0, 100.0);
        range("activity_hold_s", self.activity_hold_s, 0.0, 3600.0);
    }
}

/// The nominal sample period, learned from the intervals that are not lost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NominalPeriod {
    dt: Option<f64>,
}

impl NominalPeriod {
    /// The period \[s\], `None` before the first regular interval.
    pub fn get(&self) -> Option<f64> {
        self.dt
    }

    /// Whether an interval `dt` lost samples (longer than 1.5 periods).
    pub fn is_lost(&self, dt: f64) -> bool {
        self.dt.is_some_and(|n| dt > 1.5 * n)
    }

    /// Learn from an interval that is not lost (`max_dt` bounds the first).
    pub fn update(&mut self, dt: f64, max_dt: f64) {
        match self.dt {
            None if dt <= max_dt => self.dt = Some(dt),
            Some(n) if dt < 0.5 * n => self.dt = Some(dt),
            Some(n) if dt <= 1.5 * n => self.dt = Some(0.95 * n + 0.05 * dt),
            _ => {}
        }
    }
}

/// Block length of the rate-activity estimate \[s\].
pub const ACTIVITY_BLOCK_S: f64 = 0.1;

/// The diffusion `q` of the vehicle's angular rate and specific force
/// (per body axis) from the differences of their 0.1 s block means, with
/// the white-noise part the filter's spec explains removed, peak-held over
/// `activity_hold_s`: `q = max(0, d^2 - s_k^2 - s_{k-1}^2) / dt_k`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RateActivity {
    sum_w: Vector3<f64>,
    sum_f: Vector3<f64>,
    n: u32,
    t_first: Option<TimeNs>,
    t_last: TimeNs,
    prev: Option<(f64, Vector3<f64>, Vector3<f64>, f64)>,
    /// Peak-held diffusion of the rate \[rad^2/s^3\] and specific force \[m^2/s^5\].
    pub q_w: Vector3<f64>,
    pub q_f: Vector3<f64>,
}

impl RateActivity {
    /// Add a sample; `q_gyro`, `q_accel` are the white-noise PSDs.
    pub fn add(&mut self, t_ns: TimeNs, w: &Vector3<f64>, f: &Vector3<f64>, q_gyro: &Vector3<f64>, q_accel: &Vector3<f64>, hold_s: f64) {
        let t0 = *self.t_first.get_or_insert(t_ns);
        self.sum_w += w;
        self.sum_f += f;
        self.n += 1;
        self.t_last = t_ns;
        let dur = t_ns.saturating_sub(t0) as f64 * 1e-9;
        if dur + 1e-12 < ACTIVITY_BLOCK_S || self.n < 2 {
            return;
        }
        let n = self.n as f64;
        let (mw, mf) = (self.sum_w / n, self.sum_f / n);
        let tc = (t0 as f64 * 1e-9) + 0.5 * dur;
        // Variance of a block mean of white noise of PSD q over `dur`.
        let span = dur.max(1e-6);
        if let Some((tp, pw, pf, pspan)) = self.prev {
            let dt = (tc - tp).max(1e-6);
            let decay = if hold_s > 0.0 { (-dt / hold_s).exp() } else { 0.0 };
            for i in 0..3 {
                let dw = mw[i] - pw[i];
                let df = mf[i] - pf[i];
                let qw = ((dw * dw - q_gyro[i] / span - q_gyro[i] / pspan) / dt).max(0.0);
                let qf = ((df * df - q_accel[i] / span - q_accel[i] / pspan) / dt).max(0.0);
                self.q_w[i] = qw.max(self.q_w[i] * decay);
                self.q_f[i] = qf.max(self.q_f[i] * decay);
            }
        }
        self.prev = Some((tc, mw, mf, span));
        self.sum_w = Vector3::zeros();
        self.sum_f = Vector3::zeros();
        self.n = 0;
        self.t_first = None;
    }

    /// Forget the running block (after a gap); the held diffusion stays.
    pub fn break_continuity(&mut self) {
        let (q_w, q_f) = (self.q_w, self.q_f);
        *self = Self { q_w, q_f, ..Self::default() };
    }
}

/// The unobserved stretch of a lost interval of length `dt` \[s\]: all of
/// it for point samples, all but the new sample's own period for interval
/// means.
pub fn unobserved_s(model: ImuSampleModel, dt: f64, nominal: f64) -> f64 {
    match model {
        ImuSampleModel::Point => dt,
        ImuSampleModel::IntervalMean => (dt - nominal).max(0.0),
    }
}

/// Variance (per body axis) of the integral over an unobserved stretch `t`
/// of a quantity that is `a` before and `b` after it, bridged by the
/// straight line, with diffusion `q` (module docs): `d^2 t^2 / 12 + q t^3 / 12`.
pub fn bridge_variance(a: &Vector3<f64>, b: &Vector3<f64>, q: &Vector3<f64>, t: f64) -> Vector3<f64> {
    let d = b - a;
    d.component_mul(&d) * (t * t / 12.0) + q * (t * t * t / 12.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_at_unknown_time_has_the_uniform_variance() {
        // Monte Carlo over the step time (deterministic grid): mean squared
        // error of the straight line equals d^2 T^2 / 12.
        let (w0, w1, t) = (0.1, 0.5, 1.5);
        let n = 100_000;
        let mse: f64 = (0..n)
            .map(|k| {
                let tau = (k as f64 + 0.5) / n as f64 * t;
                let e = w0 * tau + w1 * (t - tau) - 0.5 * (w0 + w1) * t;
                e * e
            })
            .sum::<f64>()
            / n as f64;
        let v = bridge_variance(&Vector3::repeat(w0), &Vector3::repeat(w1), &Vector3::zeros(), t);
        assert!((mse - v.x).abs() < 1e-6 * v.x, "{mse} vs {}", v.x);
    }

    #[test]
    fn nominal_period_learns_and_flags_lost_intervals() {
        let mut p = NominalPeriod::default();
        assert!(!p.is_lost(1.0));
        p.update(0.004, 0.5);
        assert!(!p.is_lost(0.005));
        assert!(p.is_lost(0.0061));
        p.update(0.0041, 0.5);
        assert!((p.get().unwrap() - 0.004005).abs() < 1e-9);
        // A faster rate is taken at once.
        p.update(0.001, 0.5);
        assert_eq!(p.get(), Some(0.001));
    }

    #[test]
    fn activity_of_a_constant_rate_is_zero_and_of_a_ramp_positive() {
        let q0 = Vector3::repeat(1e-8);
        let mut a = RateActivity::default();
        for k in 0..1000 {
            a.add(k * 4_000_000, &Vector3::new(0.4, 0.0, 0.0), &Vector3::zeros(), &q0, &q0, 10.0);
        }
        assert_eq!(a.q_w, Vector3::zeros());
        // A rate ramp of 1 rad/s^2: block means differ by 0.1 rad/s per 0.1 s.
        for k in 1000..1500 {
            let t = k as f64 * 0.004 - 4.0;
            a.add(k * 4_000_000, &Vector3::new(0.4 + t, 0.0, 0.0), &Vector3::zeros(), &q0, &q0, 10.0);
        }
        assert!((a.q_w.x - 0.1).abs() < 0.02, "{}", a.q_w.x);
        a.break_continuity();
        assert!(a.q_w.x > 0.05);
    }
}
