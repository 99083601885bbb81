//! Coarse alignment: accelerometer levelling (Groves 2nd ed., sec. 5.6.2,
//! eq. 5.101), extended to a vehicle in motion with GPS velocity (in-motion
//! alignment, Groves sec. 14.2.1 / 5.6.2: the specific force is compared with
//! the acceleration that GNSS velocity shows).
//!
//! ## Static levelling
//! Over a window in which the vehicle is unaccelerated, the mean specific
//! force points up: `f^b = C_n^b (0, 0, -g)`, so
//! `roll = atan2(-f_y, -f_z)`, `pitch = atan2(f_x, sqrt(f_y^2 + f_z^2))`.
//! Heading is not observable this way with a MEMS gyro; it comes from a
//! parameter or a hint.
//!
//! ## In-motion levelling
//! The window need not be unaccelerated. The gyro is integrated over the
//! window (trapezoid of consecutive samples, `C_b0_b(t)`, body at time t
//! relative to the body at the window's first sample `b0`, which is
//! inertially fixed), and the specific force is averaged in `b0`:
//! `m = mean(C_b0_b(t) f_b(t))`. The navigation equation (Groves eq. 5.54)
//! averaged over the window gives
//! `C_n_b0 m = r,  r = a_n + (2 w_ie + w_en) x v - g_n`
//! with `a_n` the mean NED acceleration, here the least-squares slope of the
//! GPS velocities inside the window ([`GpsSums`]). `C_n_b0` refers to the NED
//! frame at the mean sample time of the window (the NED frame turns at
//! `w_in = w_ie + w_en` against inertial space, ~7e-5 rad/s); the solution is
//! carried to the initialisation time with `C_b0_b(t)` and that turn.
//!
//! ## Error model (the initial covariance)
//! With `C = Exp(phi) C_hat` (convention of [`crate::ins::state`]) an error
//! `du` of `C m` and an error `dr` of `r` tilt the solution by
//! `phi = [r_hat x] (du - dr) / |r|` (the components perpendicular to `r`;
//! the rotation about `r` is the heading's). Static and level this is
//! `phi_N = u_E / g`, `phi_E = -u_N / g` ([`tilt_from_accel_error`]). So:
//! - accelerometer bias and scale factor: `du = mean(C_n_b(t)) db_a` (and
//!   `mean(C_n_b(t) diag(f_b)) ds_a`): exactly correlated with those states
//!   (the levelling absorbs them);
//! - accelerometer white noise: `sigma_f^2 / T` per axis;
//! - the GPS acceleration: covariance of the slope (see [`GpsSums::slope`]);
//! - gyro integration over the window (see [`gyro_tilt_variance`]).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::types::{ImuSample, TimeNs};

/// A window whose gyro-integrated rotation exceeds this counts as motion for
/// the levelling \[rad\] (0.6 deg; gyro noise of any grade integrates to far
/// less over seconds, a turning vehicle to far more).
pub const STILL_ROTATION_RAD: f64 = 0.01;

/// Horizontal GPS speed above which a window counts as motion \[m/s\]: 5
/// times the fixes' horizontal velocity sigma (a still vehicle's speed is
/// Rayleigh-distributed, P(> 5 sigma) = 4e-6 per fix), at least 0.5 m/s.
pub fn still_speed_m_s(vel_std_h: f64) -> f64 {
    (5.0 * vel_std_h).max(0.5)
}

/// Running sums of GPS velocities for a least-squares slope, times relative
/// to a reference (the window start) to keep the sums well conditioned.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GpsSums {
    pub n: u32,
    st: f64,
    stt: f64,
    sv: Vector3<f64>,
    stv: Vector3<f64>,
    /// Sums of sigma^2, t sigma^2, t^2 sigma^2 per axis (for the slope variance).
    ss: Vector3<f64>,
    sts: Vector3<f64>,
    stts: Vector3<f64>,
    /// Largest horizontal speed seen \[m/s\] and largest horizontal velocity std.
    pub max_speed_h: f64,
    pub max_std_h: f64,
    /// Mean velocity of the fixes (for the Coriolis term).
    pub mean_v: Vector3<f64>,
}

impl GpsSums {
    /// Add a velocity `v` at `t` seconds after the reference with per-axis 1-sigma `std`.
    pub fn add(&mut self, t: f64, v: &Vector3<f64>, std: &Vector3<f64>) {
        let s2 = std.component_mul(std);
        self.n += 1;
        self.st += t;
        self.stt += t * t;
        self.sv += v;
        self.stv += v * t;
        self.ss += s2;
        self.sts += s2 * t;
        self.stts += s2 * (t * t);
        self.max_speed_h = self.max_speed_h.max(v.xy().norm());
        self.max_std_h = self.max_std_h.max(std.x.max(std.y));
        self.mean_v = self.sv / self.n as f64;
    }

    /// Ordinary least-squares slope of velocity against time (the mean
    /// acceleration) and its per-axis variance; `None` with fewer than 2
    /// fixes or no time spread.
    ///
    /// `a = sum c_i v_i` with `c_i = (t_i - t_bar) / S`, `S = sum (t_i - t_bar)^2`,
    /// so for independent fixes `var a = sum c_i^2 sigma_i^2
    /// = (sum t^2 s^2 - 2 t_bar sum t s^2 + t_bar^2 sum s^2) / S^2`. For N
    /// equally spaced fixes `dt` apart with equal sigma, `S = dt^2 N (N^2 - 1) / 12`
    /// and `sd a = sigma sqrt(12 / (N (N^2 - 1))) / dt`: with N = 11 at 10 Hz
    /// this is 0.95 sigma per second, against `sqrt(2) sigma / T` = 1.41 sigma
    /// for the difference of the end velocities (the slope is used).
    pub fn slope(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        if self.n < 2 {
            return None;
        }
        let n = self.n as f64;
        let t_bar = self.st / n;
        let s = self.stt - n * t_bar * t_bar;
        if s.is_nan() || s <= 1e-12 {
            return None;
        }
        let a = (self.stv - self.sv * t_bar) / s;
        let var = (self.stts - self.sts * (2.0 * t_bar) + self.ss * (t_bar * t_bar)) / (s * s);
        let var = var.map(|x| x.max(0.0));
        (a.iter().chain(var.iter()).all(|x| x.is_finite())).then_some((a, var))
    }
}

/// What one complete alignment window measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignMean {
    /// Mean raw specific force in the body frame (no rotation compensation).
    pub f_b: Vector3<f64>,
    pub omega_b: Vector3<f64>,
    /// Samples averaged.
    pub n: u64,
    /// Effective averaging time n * mean dt \[s\].
    pub duration_s: f64,
    /// Mean specific force in the window's first body frame, `mean(C_b0_b f_b)`.
    pub f_b0: Vector3<f64>,
    /// `mean(C_b0_b)` and `mean(C_b0_b diag(f_b))` (bias and scale-factor Jacobians).
    pub mean_c: Matrix3<f64>,
    pub mean_cf: Matrix3<f64>,
    /// Attitude of `b0` relative to the aligner's anchor frame.
    pub q_a_b0: UnitQuaternion<f64>,
    pub t_start_ns: TimeNs,
    pub t_end_ns: TimeNs,
    /// Mean sample time \[ns\].
    pub t_mean_ns: TimeNs,
    /// Angle turned over the window \[rad\] (from the gyro).
    pub rotation_rad: f64,
    /// GPS velocities with times inside the window.
    pub gps: GpsSums,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Block {
    n: u64,
    start_ns: TimeNs,
    end_ns: TimeNs,
    sum_f: Vector3<f64>,
    sum_w: Vector3<f64>,
    sum_f_b0: Vector3<f64>,
    sum_c: Matrix3<f64>,
    sum_cf: Matrix3<f64>,
    sum_t_s: f64,
    q_a_b0: UnitQuaternion<f64>,
    gps: GpsSums,
}

/// Block averager with a continuous gyro integration: sums over the current
/// block; a block of at least the window length becomes the "last complete"
/// one. The attitude `C_a_b` of the body relative to an anchor frame `a`
/// (the body at the first sample after a reset) is integrated throughout, so
/// a window's solution can be carried to any later time, and a heading hint
/// given at one time can be applied at another.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Aligner {
    blk: Block,
    q_ab: UnitQuaternion<f64>,
    prev: Option<(TimeNs, Vector3<f64>)>,
    /// Time of the first sample after a reset.
    anchor_ns: Option<TimeNs>,
    last: Option<AlignMean>,
    hint: Option<(f64, UnitQuaternion<f64>, TimeNs)>,
}

impl Aligner {
    /// Forget the samples (and the windows). A heading hint is kept but
    /// re-anchored to the next sample: the rotation over an IMU gap is unknown.
    pub fn reset(&mut self) {
        let hint = self.hint.map(|(y, _, _)| y);
        *self = Self::default();
        if let Some(y) = hint {
            self.set_hint(y);
        }
    }

    /// Heading \[rad\] of the body at the latest sample (or at the next one
    /// if there is none yet).
    pub fn set_hint(&mut self, yaw_rad: f64) {
        let t = self.prev.map_or(0, |p| p.0);
        self.hint = Some((yaw_rad, self.q_ab, t));
    }

    /// The hint: yaw, the anchor-relative attitude when it was given, and the time.
    pub fn hint(&self) -> Option<(f64, UnitQuaternion<f64>, TimeNs)> {
        self.hint
    }

    pub fn clear_hint(&mut self) {
        self.hint = None;
    }

    /// Attitude of the body at the latest sample relative to the anchor.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.q_ab
    }

    /// Time of the latest sample.
    pub fn last_time(&self) -> Option<TimeNs> {
        self.prev.map(|p| p.0)
    }

    /// Add a (finite) raw sample; `window_s` the alignment time.
    pub fn add(&mut self, s: &ImuSample, window_s: f64) {
        if let Some((t0, w0)) = self.prev {
            let dt = (s.t_ns.saturating_sub(t0)) as f64 * 1e-9;
            let theta = (w0 + s.gyro) * (0.5 * dt);
            self.q_ab = UnitQuaternion::new_normalize((self.q_ab * UnitQuaternion::from_scaled_axis(theta)).into_inner());
        } else {
            self.anchor_ns = Some(s.t_ns);
            if let Some(h) = self.hint.as_mut() {
                h.2 = s.t_ns;
            }
        }
        self.prev = Some((s.t_ns, s.gyro));
        let b = &mut self.blk;
        if b.n == 0 {
            *b = Block { start_ns: s.t_ns, q_a_b0: self.q_ab, ..Default::default() };
        }
        let c = (b.q_a_b0.inverse() * self.q_ab).to_rotation_matrix().into_inner();
        b.sum_f += s.accel;
        b.sum_w += s.gyro;
        b.sum_f_b0 += c * s.accel;
        b.sum_c += c;
        b.sum_cf += c * Matrix3::from_diagonal(&s.accel);
        b.sum_t_s += (s.t_ns - b.start_ns) as f64 * 1e-9;
        b.n += 1;
        b.end_ns = s.t_ns;
        let span = (b.end_ns.saturating_sub(b.start_ns)) as f64 * 1e-9;
        if span + 1e-9 >= window_s {
            let n = b.n as f64;
            let dt_mean = if b.n > 1 { span / (n - 1.0) } else { 0.0 };
            let rot = (b.q_a_b0.inverse() * self.q_ab).angle();
            self.last = Some(AlignMean {
                f_b: b.sum_f / n,
                omega_b: b.sum_w / n,
                n: b.n,
                duration_s: n * dt_mean,
                f_b0: b.sum_f_b0 / n,
                mean_c: b.sum_c / n,
                mean_cf: b.sum_cf / n,
                q_a_b0: b.q_a_b0,
                t_start_ns: b.start_ns,
                t_end_ns: b.end_ns,
                t_mean_ns: b.start_ns + (b.sum_t_s / n * 1e9).round() as TimeNs,
                rotation_rad: rot,
                gps: b.gps,
            });
            self.blk = Block::default();
        }
    }

    /// Add a GPS velocity (NED, with its per-axis 1-sigma) at `t_ns`: it
    /// counts for the window whose time span holds it (the last complete one
    /// or the current one; a fix that arrives just after its window closed is
    /// still counted there).
    pub fn add_gps(&mut self, t_ns: TimeNs, v_ned: &Vector3<f64>, std: &Vector3<f64>) {
        if !v_ned.iter().chain(std.iter()).all(|x| x.is_finite()) {
            return;
        }
        if let Some(l) = self.last.as_mut() {
            if t_ns >= l.t_start_ns && t_ns <= l.t_end_ns {
                l.gps.add((t_ns - l.t_start_ns) as f64 * 1e-9, v_ned, std);
                return;
            }
        }
        let b = &mut self.blk;
        if b.n > 0 && t_ns >= b.start_ns {
            b.gps.add((t_ns - b.start_ns) as f64 * 1e-9, v_ned, std);
        }
    }

    /// The last complete window, if any.
    pub fn mean(&self) -> Option<AlignMean> {
        self.last
    }
}

/// Upper bound of the tilt variance per axis that the gyro integration over
/// a span adds: a bias error `b` (1 sigma `sigma_b`) turns the integrated
/// attitude by at most `|b| dt`; over the window the mean specific force
/// takes `T/2` of it and the carry to the end the full `T`, which with
/// rotation need not cancel, so `1.5 sigma_b T` bounds it. The angle random
/// walk `N` adds `N^2 T` (same bound). Over `carry_s` after the window the
/// error is `sigma_b carry + N sqrt(carry)`.
pub fn gyro_tilt_variance(sigma_b: f64, arw: f64, window_s: f64, carry_s: f64) -> f64 {
    let w = window_s.max(0.0);
    let c = carry_s.max(0.0);
    (1.5 * sigma_b * w).powi(2) + 2.0 * arw * arw * w + (sigma_b * c).powi(2) + arw * arw * c
}

/// `J` with `phi = J w` for an error `w = du - dr` (of the rotated mean
/// specific force `du` or of the reference `r`, see the module doc) when
/// levelling against the NED vector `r` with the heading held: `phi x r = w_perp`
/// with `phi_D = 0` gives `phi_E = (w_perp)_N / r_D`, `phi_N = -(w_perp)_E / r_D`,
/// `w_perp = (I - r_hat r_hat^T) w`. For `r = (0, 0, -g)` this is
/// [`tilt_from_accel_error`]. Zero if `r` is (near) horizontal.
pub fn tilt_jacobian(r_n: &Vector3<f64>) -> Matrix3<f64> {
    let n = r_n.norm();
    if !(n > 1.0 && n.is_finite() && r_n.z.abs() > 1.0) {
        return Matrix3::zeros();
    }
    let rh = r_n / n;
    let perp = Matrix3::identity() - rh * rh.transpose();
    let k = Matrix3::new(0.0, -1.0 / r_n.z, 0.0, 1.0 / r_n.z, 0.0, 0.0, 0.0, 0.0, 0.0);
    k * perp
}

/// Roll and pitch \[rad\] from a mean specific force (body FRD); `None` if the
/// force is too small to define the vertical (free fall, bad data).
pub fn level(f_b: &Vector3<f64>) -> Option<(f64, f64)> {
    if !f_b.iter().all(|x| x.is_finite()) || f_b.norm() <= 1.0 {
        return None;
    }
    let roll = (-f_b.y).atan2(-f_b.z);
    let pitch = f_b.x.atan2((f_b.y * f_b.y + f_b.z * f_b.z).sqrt());
    Some((roll, pitch))
}

/// Correct a levelled attitude for a known non-vertical specific force.
/// In unaccelerated motion over the Earth the accelerometer reads
/// `f^n = (2 w_ie + w_en) x v - g` (Groves eq. 5.54 with dv/dt = 0), not
/// `-g`: at 30 m/s the Coriolis term alone tilts the apparent vertical by
/// ~3e-4 rad. Given the attitude `q_level` that makes `C f^b` vertical,
/// return the one that makes it point along `f_n_expected`.
pub fn compensate_motion(q_level: &UnitQuaternion<f64>, f_n_expected: &Vector3<f64>) -> UnitQuaternion<f64> {
    let down = Vector3::new(0.0, 0.0, -1.0);
    match UnitQuaternion::rotation_between(&down, f_n_expected) {
        Some(r) if f_n_expected.norm() > 1.0 => r * q_level,
        _ => *q_level,
    }
}

/// The attitude `C_n_b0` that maps the mean specific force `m_b0` onto the
/// NED vector `r_n` (tilt), with the heading chosen so that the body at the
/// hint time, `C_n_b0 C_b0_bh`, has yaw `yaw_rad`. The rotation about `r_n`
/// is found by fixed-point iteration (rotating about `r_n` changes that yaw
/// by about the same angle when `r_n` is near vertical; bounded, 30 steps).
/// `None` if either vector is too short to define a direction.
pub fn solve_attitude(m_b0: &Vector3<f64>, r_n: &Vector3<f64>, yaw_rad: f64, q_b0_bh: &UnitQuaternion<f64>) -> Option<UnitQuaternion<f64>> {
    let (roll, pitch) = level(m_b0)?;
    if r_n.norm().is_nan() || r_n.norm() <= 1.0 || !r_n.iter().all(|x| x.is_finite()) || !yaw_rad.is_finite() {
        return None;
    }
    let mut q = compensate_motion(&crate::frames::q_from_euler(roll, pitch, 0.0), r_n);
    let axis = nalgebra::Unit::new_normalize(-r_n);
    for _ in 0..30 {
        let e = crate::earth::wrap_pi(yaw_rad - crate::frames::euler_from_q(&(q * q_b0_bh)).2);
        q = UnitQuaternion::from_axis_angle(&axis, e) * q;
        if e.abs() < 1e-13 {
            break;
        }
    }
    Some(q)
}

/// A heading hint "from the truth with a configurable error": the true
/// heading plus a draw of N(0, `error_std_rad`) from the seed's `INIT` stream
/// (deterministic per seed, independent of every sensor stream). For the node
/// and the offline tools when `init.heading_source` is `Truth`.
pub fn heading_hint_from_truth(truth_yaw_rad: f64, error_std_rad: f64, seed: u64) -> f64 {
    use rand_distr::{Distribution, StandardNormal};
    let mut r = crate::rng::stream(seed, crate::rng::streams::INIT);
    let z: f64 = StandardNormal.sample(&mut r);
    crate::earth::wrap_pi(truth_yaw_rad + error_std_rad * z)
}

/// The matrix `A` with `phi = A u` for a NED vector `u = C db_a` (see the
/// module doc): `phi_N = u_E / g`, `phi_E = -u_N / g`, `phi_D = 0`.
pub fn tilt_from_accel_error(g: f64) -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0 / g, 0.0, -1.0 / g, 0.0, 0.0, 0.0, 0.0, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::q_from_euler;

    #[test]
    fn levelling_recovers_roll_and_pitch() {
        for &(r, p) in &[(0.0, 0.0), (0.1, -0.2), (-0.5, 0.3), (2.0, 0.1)] {
            let q = q_from_euler(r, p, 1.3);
            let f_b = q.inverse() * Vector3::new(0.0, 0.0, -9.81);
            let (r2, p2) = level(&f_b).unwrap();
            assert!((r2 - r).abs() < 1e-12 && (p2 - p).abs() < 1e-12, "{r} {p} -> {r2} {p2}");
        }
        assert!(level(&Vector3::new(0.0, 0.0, 0.1)).is_none());
        assert!(level(&Vector3::new(f64::NAN, 0.0, -9.8)).is_none());
    }

    #[test]
    fn levelling_error_matches_the_bias_model() {
        // GIVEN a level vehicle heading 40 deg and a small accelerometer bias
        let q = q_from_euler(0.0, 0.0, 40f64.to_radians());
        let c = q.to_rotation_matrix().into_inner();
        let g = 9.81;
        let b = Vector3::new(2e-3, -3e-3, 1e-3);
        let f_b = q.inverse() * Vector3::new(0.0, 0.0, -g) + b;
        // WHEN levelled (the filter's bias estimate is 0, so db = b - 0 = b)
        let (r, p) = level(&f_b).unwrap();
        let q_hat = q_from_euler(r, p, 40f64.to_radians());
        // THEN the attitude error phi (C = Exp(phi) C_hat) equals A C db to first order
        let phi = crate::ins::mechanization::rotvec_from_quat(&(q * q_hat.inverse()));
        let pred = tilt_from_accel_error(g) * (c * b);
        // (first order: the residual is of the order of phi^2 / phi = 4e-4 relative)
        assert!((phi.xy() - pred.xy()).norm() < 2e-3 * pred.norm(), "{phi} vs {pred}");
    }

    #[test]
    fn motion_compensation_removes_the_coriolis_tilt() {
        use crate::earth;
        // GIVEN level flight north at 100 m/s, whose accelerometer reads the Coriolis term
        let pos = earth::Geodetic::from_deg(47.0, 8.0, 500.0);
        let v = Vector3::new(100.0, 0.0, 0.0);
        let f_n = (2.0 * earth::omega_ie_ned(pos.lat_rad) + earth::omega_en_ned(&pos, &v)).cross(&v) - earth::gravity_ned(&pos);
        let q = q_from_euler(0.0, 0.0, 0.0);
        let f_b = q.inverse() * f_n;
        // WHEN levelled without and with compensation
        let (r, p) = level(&f_b).unwrap();
        let q_raw = q_from_euler(r, p, 0.0);
        let q_comp = compensate_motion(&q_raw, &f_n);
        // THEN the raw levelling is off by ~1e-3 rad and the compensated one is exact
        assert!(q_raw.angle_to(&q) > 5e-4, "{}", q_raw.angle_to(&q));
        assert!(q_comp.angle_to(&q) < 1e-9, "{}", q_comp.angle_to(&q));
    }

    #[test]
    fn heading_hint_is_deterministic_per_seed() {
        let a = heading_hint_from_truth(1.0, 0.1, 7);
        assert_eq!(a, heading_hint_from_truth(1.0, 0.1, 7));
        assert_ne!(a, heading_hint_from_truth(1.0, 0.1, 8));
        assert!((a - 1.0).abs() < 0.6);
        assert_eq!(heading_hint_from_truth(1.0, 0.0, 7), 1.0);
    }

    #[test]
    fn block_average_uses_last_complete_window() {
        let mut a = Aligner::default();
        for k in 0..=250u64 {
            let s = ImuSample { t_ns: k * 4_000_000, gyro: Vector3::zeros(), accel: Vector3::new(0.0, 0.0, -9.8 - k as f64 * 1e-3) };
            a.add(&s, 1.0);
        }
        let m = a.mean().unwrap();
        assert_eq!(m.n, 251);
        assert!((m.f_b.z + 9.8 + 0.125).abs() < 1e-12);
        assert!((m.duration_s - 1.004).abs() < 1e-9);
    }

    #[test]
    fn slope_and_its_variance_match_the_closed_form() {
        // GIVEN N = 11 fixes 0.1 s apart on v(t) = v0 + a t with sigma 0.06
        let (a, v0) = (Vector3::new(0.5, -2.0, 0.1), Vector3::new(10.0, 1.0, 0.0));
        let sd = Vector3::new(0.06, 0.06, 0.158);
        let mut g = GpsSums::default();
        for i in 0..11 {
            let t = 0.1 * i as f64;
            g.add(t, &(v0 + a * t), &sd);
        }
        // THEN the slope is exact and its sd is sigma sqrt(12 / (N (N^2 - 1))) / dt
        let (a_hat, var) = g.slope().unwrap();
        assert!((a_hat - a).norm() < 1e-10, "{a_hat}");
        let k = (12.0f64 / (11.0 * 120.0)).sqrt() / 0.1;
        for i in 0..3 {
            assert!((var[i].sqrt() - sd[i] * k).abs() < 1e-12, "{} vs {}", var[i].sqrt(), sd[i] * k);
        }
        assert!(GpsSums::default().slope().is_none());
    }

    #[test]
    fn attitude_solution_maps_the_force_and_keeps_the_hinted_heading() {
        // GIVEN a banked body (roll 0.2, pitch -0.1, yaw 1.0) whose mean force
        // in b0 is C_b0_n r, and a hint given at a body turned 0.3 rad in yaw
        let q_nb0 = q_from_euler(0.2, -0.1, 1.0);
        let r = Vector3::new(1.5, -1.0, -9.81);
        let m = q_nb0.inverse() * r;
        let q_b0_bh = UnitQuaternion::from_euler_angles(0.0, 0.0, -0.3);
        let yaw_h = crate::frames::euler_from_q(&(q_nb0 * q_b0_bh)).2;
        // WHEN solved
        let q = solve_attitude(&m, &r, yaw_h, &q_b0_bh).unwrap();
        // THEN it is the true attitude
        assert!(q.angle_to(&q_nb0) < 1e-10, "{}", q.angle_to(&q_nb0));
        assert!(solve_attitude(&Vector3::zeros(), &r, 0.0, &q_b0_bh).is_none());
    }

    #[test]
    fn tilt_jacobian_is_the_levelling_one_for_a_vertical_force() {
        let g = 9.81;
        let j = tilt_jacobian(&Vector3::new(0.0, 0.0, -g));
        assert!((j - tilt_from_accel_error(g)).norm() < 1e-15);
        assert_eq!(tilt_jacobian(&Vector3::new(9.81, 0.0, 0.0)), Matrix3::zeros());
    }

    #[test]
    fn rotation_is_integrated_and_the_hint_is_anchored() {
        // GIVEN a yaw rate of 0.2 rad/s for 1 s at 250 Hz, the hint given at t = 0
        let mut a = Aligner::default();
        a.set_hint(0.5);
        for k in 0..=250u64 {
            let s = ImuSample { t_ns: k * 4_000_000, gyro: Vector3::new(0.0, 0.0, 0.2), accel: Vector3::new(0.0, 0.0, -9.8) };
            a.add(&s, 1.0);
        }
        let m = a.mean().unwrap();
        assert!((m.rotation_rad - 0.2).abs() < 1e-12, "{}", m.rotation_rad);
        assert!((a.attitude().angle() - 0.2).abs() < 1e-12);
        let (y, q, t) = a.hint().unwrap();
        assert_eq!((y, t), (0.5, 0));
        assert!(q.angle() < 1e-15);
        // the specific force along the yaw axis is unchanged by the rotation
        assert!((m.f_b0 - Vector3::new(0.0, 0.0, -9.8)).norm() < 1e-12);
        // a reset keeps the hint's heading and re-anchors it
        a.reset();
        assert_eq!(a.hint().map(|h| h.0), Some(0.5));
    }
}
