//! Closed-form error growth of an unaided inertial navigator, for comparing
//! the simulations of `drift` and `inject` with theory.
//!
//! Conventions: errors are **estimate minus truth**; NED axes; biases are
//! constant (turn-on biases, `mean` offsets and the deterministic errors
//! evaluated on the constant specific force and rate of level, unaccelerated
//! flight); white noise of density `n` [unit/sqrt(Hz)] per axis.
//!
//! ## Horizontal channels: the Schuler loop
//!
//! Small-angle error equations of level, unaccelerated flight, started from
//! the true state (Titterton & Weston 2004, sec. 12.3; Groves 2nd ed.,
//! sec. 14.2.4; Earth-rate couplings neglected), with `eps` the attitude error
//! (estimated frame rotated by `eps`), `b` the accelerometer and `bg` the gyro
//! error resolved in NED:
//!
//! ```text
//! dv_N' = -g eps_E + b_N      eps_E' = bg_E + dv_N / (R_M + h)
//! dv_E' =  g eps_N + b_E      eps_N' = bg_N - dv_E / (R_E + h)
//! ```
//!
//! so each channel is a harmonic oscillator at the Schuler frequency
//! `w_N = sqrt(g / (R_M + h))`, `w_E = sqrt(g / (R_E + h))` (84.4 min):
//!
//! ```text
//! dp_N(t) = b_N (1 - cos w_N t) / w_N^2 - g bg_E (t - sin(w_N t) / w_N) / w_N^2
//! dp_E(t) = b_E (1 - cos w_E t) / w_E^2 + g bg_N (t - sin(w_E t) / w_E) / w_E^2
//! ```
//!
//! For `w t << 1` these are `b t^2 / 2` and `g bg t^3 / 6`. The tilt grows as
//! `bg t`; beyond about 0.1 rad the small-angle form is no longer accurate.
//! White noise adds a zero-mean error with variance (impulse responses
//! `sin(w s)/w` for a velocity impulse, `g (1 - cos w s)/w^2` for a tilt
//! impulse, squared and integrated):
//!
//! ```text
//! var_a = n_a^2 / w^3 (w t / 2 - sin(2 w t) / 4)                     (-> n_a^2 t^3 / 3)
//! var_g = g^2 n_g^2 / w^5 (3 w t / 2 - 2 sin(w t) + sin(2 w t) / 4)  (-> g^2 n_g^2 t^5 / 20)
//! ```
//!
//! Neglected: the Earth-rate couplings (Foucault rotation of the error and
//! the heading error's coupling into tilt, O(Omega t cos(lat) / 2), about
//! 1.5 % at 600 s), the vertical channel's coupling through Coriolis terms,
//! Gauss-Markov bias drift.
//!
//! ## Vertical channel
//!
//! Gravity weakens with height (`dg/dh = -w_v^2`, `w_v^2 = 2 g / R` to first
//! order; here the exact free-air gradient of WGS-84 normal gravity), so a
//! height error feeds itself: `dp_D'' = b_D + w_v^2 dp_D`, and
//!
//! ```text
//! dp_D(t) = b_D (cosh(w_v t) - 1) / w_v^2        (-> b_D t^2 / 2)
//! ```
//!
//! (Titterton & Weston sec. 3.5.4; Groves sec. 5.7.2). Height error is
//! `-dp_D`. For a bias that varies along the flight (a body-fixed bias seen
//! through a changing attitude) the response is the convolution with the
//! impulse response `sinh(w_v s)/w_v`: [`vertical_response_series`].
//!
//! ## The 1D model of Hybrid Navigation System Part 3
//!
//! Double integration without gravity or Earth: `p = b t^2 / 2`, and white
//! noise of density `n` gives `sigma_p = n t^(3/2) / sqrt(3)`.

use nalgebra::{Matrix3, Vector3};

use crate::earth::{self, Geodetic};

/// `(1 - cos x)`, without cancellation for small `x`.
fn one_minus_cos(x: f64) -> f64 {
    let s = (0.5 * x).sin();
    2.0 * s * s
}

/// `x - sin x`, series below 0.1.
fn x_minus_sin(x: f64) -> f64 {
    if x.abs() < 0.1 {
        let x2 = x * x;
        x * x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))
    } else {
        x - x.sin()
    }
}

/// `x/2 - sin(2x)/4` (= `x^3/3 - x^5/15 + 2x^7/315 ...`).
fn va(x: f64) -> f64 {
    if x.abs() < 0.1 {
        let x2 = x * x;
        x * x2 * (1.0 / 3.0 - x2 / 15.0 + 2.0 * x2 * x2 / 315.0)
    } else {
        x / 2.0 - (2.0 * x).sin() / 4.0
    }
}

/// `3x/2 - 2 sin x + sin(2x)/4` (= `x^5/20 - x^7/168 + x^9/2880 ...`).
fn vg(x: f64) -> f64 {
    if x.abs() < 0.1 {
        let x2 = x * x;
        x2 * x2 * x * (1.0 / 20.0 - x2 / 168.0 + x2 * x2 / 2880.0)
    } else {
        1.5 * x - 2.0 * x.sin() + (2.0 * x).sin() / 4.0
    }
}

/// Schuler frequencies of the north and east channels [rad/s] at `pos`:
/// `sqrt(g / (R_M + h))`, `sqrt(g / (R_E + h))` with WGS-84 normal gravity.
pub fn schuler_omegas(pos: &Geodetic) -> (f64, f64) {
    let g = earth::normal_gravity(pos.lat_rad, pos.h_m);
    let (rm, re) = earth::radii(pos.lat_rad);
    ((g / (rm + pos.h_m)).sqrt(), (g / (re + pos.h_m)).sqrt())
}

/// Vertical-channel frequency `sqrt(-dg/dh)` [rad/s] at `pos` (exact
/// free-air gradient of WGS-84 normal gravity; about `sqrt(2 g / R)`).
pub fn vertical_omega(pos: &Geodetic) -> f64 {
    let dgdh = (earth::normal_gravity(pos.lat_rad, pos.h_m + 1.0) - earth::normal_gravity(pos.lat_rad, pos.h_m - 1.0)) / 2.0;
    (-dgdh).max(0.0).sqrt()
}

/// Position error of one Schuler channel from a constant specific-force
/// error `b` [m/s^2]: `b (1 - cos w t) / w^2`.
pub fn accel_bias_response(b: f64, w: f64, t: f64) -> f64 {
    b * one_minus_cos(w * t) / (w * w)
}

/// Position error of one Schuler channel from a constant tilt rate `bg`
/// [rad/s]: `g bg (t - sin(w t)/w) / w^2`.
pub fn tilt_rate_response(g: f64, bg: f64, w: f64, t: f64) -> f64 {
    g * bg * x_minus_sin(w * t) / (w * w * w)
}

/// Variance of one Schuler channel's position error from white
/// accelerometer noise of density `n_a`.
pub fn accel_noise_variance(n_a: f64, w: f64, t: f64) -> f64 {
    n_a * n_a * va(w * t) / (w * w * w)
}

/// Variance from white gyro noise of density `n_g` (about the perpendicular
/// horizontal axis).
pub fn gyro_noise_variance(g: f64, n_g: f64, w: f64, t: f64) -> f64 {
    let w5 = w * w * w * w * w;
    g * g * n_g * n_g * vg(w * t) / w5
}

/// Vertical position error (down) from a constant down specific-force error:
/// `b (cosh(w t) - 1) / w^2`.
pub fn vertical_bias_response(b: f64, w: f64, t: f64) -> f64 {
    let x = w * t;
    // cosh x - 1 = 2 sinh^2(x/2), no cancellation.
    let s = (0.5 * x).sinh();
    b * 2.0 * s * s / (w * w)
}

/// Standard deviation of the vertical error from white down specific-force
/// noise of density `n`: `n sqrt((sinh(2 w t)/(4 w) - t/2) / w^2)`
/// (-> `n t^(3/2) / sqrt(3)` for `w t << 1`).
pub fn vertical_noise_sigma(n: f64, w: f64, t: f64) -> f64 {
    let x = w * t;
    let f = if x.abs() < 0.1 {
        let x2 = x * x;
        x * x2 * (1.0 / 3.0 + x2 / 15.0 + 2.0 * x2 * x2 / 315.0)
    } else {
        (2.0 * x).sinh() / 4.0 - x / 2.0
    };
    n * (f / (w * w * w)).max(0.0).sqrt()
}

/// Vertical error (down) for a time-varying down specific-force error
/// `b_d[i]` at times `t[i]` (piecewise linear, starting from zero error at
/// `t[0]`): the exact solution of `x'' = w^2 x + b(t)`, integrated by
/// the trapezoid rule on each step with the `cosh`/`sinh` propagator.
pub fn vertical_response_series(t: &[f64], b_d: &[f64], w: f64) -> Vec<f64> {
    let n = t.len().min(b_d.len());
    let mut out = Vec::with_capacity(n);
    let (mut x, mut v) = (0.0f64, 0.0f64);
    for i in 0..n {
        if i > 0 {
            let h = t[i] - t[i - 1];
            let b = 0.5 * (b_d[i] + b_d[i - 1]);
            // Exact step for constant b over h.
            let (ch, sh) = ((w * h).cosh(), (w * h).sinh());
            let xp = -b / (w * w); // particular solution
            let (x0, v0) = (x - xp, v);
            x = xp + x0 * ch + v0 * sh / w;
            v = x0 * w * sh + v0 * ch;
        }
        out.push(x);
    }
    out
}

/// 1D double integration (Hybrid Navigation System Part 3): mean error of a constant bias.
pub fn one_d_bias(b: f64, t: f64) -> f64 {
    0.5 * b * t * t
}

/// 1D double integration: standard deviation from white noise of density `n`.
pub fn one_d_noise_sigma(n: f64, t: f64) -> f64 {
    n * (t * t * t / 3.0).sqrt()
}

/// Constant IMU errors and noise of a level, unaccelerated run, resolved in NED.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NedErrors {
    /// Accelerometer error, NED [m/s^2].
    pub b_a: Vector3<f64>,
    /// Gyro error, NED [rad/s].
    pub b_g: Vector3<f64>,
    /// Accelerometer white-noise variance density per NED axis [(m/s^2)^2/Hz].
    pub q_a: Vector3<f64>,
    /// Gyro white-noise variance density per NED axis [(rad/s)^2/Hz].
    pub q_g: Vector3<f64>,
}

impl NedErrors {
    /// From body-frame errors and per-axis densities, through `c_nb`.
    pub fn from_body(c_nb: &Matrix3<f64>, b_a_b: &Vector3<f64>, b_g_b: &Vector3<f64>, n_a_b: &Vector3<f64>, n_g_b: &Vector3<f64>) -> Self {
        let sq = |v: &Vector3<f64>| v.component_mul(v);
        let c2 = c_nb.component_mul(c_nb);
        Self { b_a: c_nb * b_a_b, b_g: c_nb * b_g_b, q_a: c2 * sq(n_a_b), q_g: c2 * sq(n_g_b) }
    }
}

/// The closed-form horizontal prediction at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizontalPrediction {
    /// Bias-driven (mean) error north, east [m].
    pub mean_ne: [f64; 2],
    /// Noise variance north, east [m^2].
    pub var_ne: [f64; 2],
    /// Tilt from the gyro errors, `|bg_horizontal| t` [rad].
    pub tilt_rad: f64,
}

impl HorizontalPrediction {
    /// Expected squared horizontal error `|mean|^2 + var_N + var_E`.
    pub fn mean_square(&self) -> f64 {
        self.mean_ne[0].powi(2) + self.mean_ne[1].powi(2) + self.var_ne[0] + self.var_ne[1]
    }
    /// Norm of the bias-driven part.
    pub fn bias_norm(&self) -> f64 {
        self.mean_ne[0].hypot(self.mean_ne[1])
    }
    /// Standard deviation of the noise part (both axes).
    pub fn noise_sigma(&self) -> f64 {
        (self.var_ne[0] + self.var_ne[1]).sqrt()
    }
}

/// The Schuler-loop prediction of the horizontal error at `t` [s] after
/// losing GPS at `pos` (see the module documentation).
pub fn horizontal(e: &NedErrors, pos: &Geodetic, t: f64) -> HorizontalPrediction {
    let g = earth::normal_gravity(pos.lat_rad, pos.h_m);
    let (wn, we) = schuler_omegas(pos);
    let n = accel_bias_response(e.b_a.x, wn, t) - tilt_rate_response(g, e.b_g.y, wn, t);
    let east = accel_bias_response(e.b_a.y, we, t) + tilt_rate_response(g, e.b_g.x, we, t);
    let var_n = accel_noise_variance(e.q_a.x.sqrt(), wn, t) + gyro_noise_variance(g, e.q_g.y.sqrt(), wn, t);
    let var_e = accel_noise_variance(e.q_a.y.sqrt(), we, t) + gyro_noise_variance(g, e.q_g.x.sqrt(), we, t);
    HorizontalPrediction { mean_ne: [n, east], var_ne: [var_n, var_e], tilt_rad: e.b_g.x.hypot(e.b_g.y) * t }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_match_closed_forms_at_the_switch() {
        for f in [(x_minus_sin as fn(f64) -> f64, (|x: f64| x - x.sin()) as fn(f64) -> f64), (va, |x| x / 2.0 - (2.0 * x).sin() / 4.0), (vg, |x| 1.5 * x - 2.0 * x.sin() + (2.0 * x).sin() / 4.0)] {
            let x = 0.0999999;
            assert!((f.0(x) / f.1(x) - 1.0).abs() < 1e-7, "{} {}", f.0(x), f.1(x));
        }
    }

    #[test]
    fn short_time_limits() {
        let (w, t, b) = (1.24e-3, 1.0, 0.01);
        assert!((accel_bias_response(b, w, t) / (0.5 * b * t * t) - 1.0).abs() < 1e-6);
        assert!((tilt_rate_response(9.8, 1e-5, w, t) / (9.8 * 1e-5 * t * t * t / 6.0) - 1.0).abs() < 1e-6);
        assert!((accel_noise_variance(2e-3, w, t) / (4e-6 * t * t * t / 3.0) - 1.0).abs() < 1e-6);
        assert!((gyro_noise_variance(9.8, 1e-4, w, t) / (9.8f64.powi(2) * 1e-8 * t.powi(5) / 20.0) - 1.0).abs() < 1e-6);
        assert!((vertical_bias_response(b, 1.75e-3, t) / (0.5 * b * t * t) - 1.0).abs() < 1e-6);
        assert!((vertical_noise_sigma(2e-3, 1.75e-3, t) / (2e-3 * (t * t * t / 3.0).sqrt()) - 1.0).abs() < 1e-6);
        let (x, w): (f64, f64) = (0.0999999, 1.0);
        let closed = ((2.0 * x).sinh() / 4.0 - x / 2.0).sqrt();
        assert!((vertical_noise_sigma(1.0, w, x) / closed - 1.0).abs() < 1e-7);
    }

    #[test]
    fn vertical_series_equals_cosh_for_constant_bias() {
        let w = 1.7567e-3;
        let t: Vec<f64> = (0..=2400).map(|i| i as f64 * 0.1).collect();
        let b = vec![0.05; t.len()];
        let x = vertical_response_series(&t, &b, w);
        let last = *x.last().unwrap();
        assert!((last / vertical_bias_response(0.05, w, 240.0) - 1.0).abs() < 1e-9, "{last}");
    }

    #[test]
    fn schuler_period_and_vertical_rate() {
        let pos = Geodetic::from_deg(47.4, 8.5, 500.0);
        let (wn, we) = schuler_omegas(&pos);
        let period_min = 2.0 * std::f64::consts::PI / wn / 60.0;
        assert!((84.0..85.0).contains(&period_min), "{period_min}");
        assert!(we < wn); // R_E > R_M
        let wv = vertical_omega(&pos);
        let r = earth::R_MEAN;
        assert!((wv / (2.0 * 9.8073 / r).sqrt() - 1.0).abs() < 0.01, "{wv}");
    }
}
