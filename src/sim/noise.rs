//! One axis of the Gazebo SDF `<noise type="gaussian">` model, exactly as
//! gz-sensors implements it (`src/GaussianNoiseModel.cc`, `Load` and
//! `ApplyImpl`; summarised in `shared/reference/interfaces.md` section 1).
//!
//! ## The algorithm
//!
//! At turn-on (construction), once:
//!
//! ```text
//! b = bias_stddev > 0 ? N(bias_mean, bias_stddev) : bias_mean
//! with probability 0.5: b = -b            (the sign is always randomised)
//! ```
//!
//! Every sample, with `dt` the time since the previous sample of this axis
//! (taken from the sample times, integer ns):
//!
//! ```text
//! white = stddev > 0 ? N(mean, stddev) : mean
//! if dynamic_bias_stddev > 0 and dynamic_bias_correlation_time > 0 and dt > 0:
//!     phi = exp(-dt / tau)
//!     sbd = sqrt(-sb^2 * tau / 2 * expm1(-2 dt / tau))
//!     b   = phi * b + N(0, sbd)
//! y = x + b + white
//! if precision != 0: y = round(y / precision) * precision
//! ```
//!
//! **How the dynamic bias combines with the turn-on bias.** gz-sensors keeps
//! a *single* bias state: the turn-on draw is only its initial value, and the
//! Gauss-Markov update multiplies the whole state by `phi`. So when the
//! dynamic bias is enabled the turn-on bias is not a constant: it decays
//! towards zero with the correlation time (after `5 tau` less than 1 % of it
//! is left) while the random part builds up to its steady-state spread
//! `sb * sqrt(tau / 2)`. When the dynamic bias is disabled the turn-on bias is
//! constant. This module reproduces that exactly. Internally the state is
//! kept as two parts, `turn_on` (the decaying initial value) and `dynamic`
//! (the driven part); both are multiplied by `phi` and only `dynamic` gets the
//! driving noise, so their sum evolves exactly as gz-sensors' single state.
//! The split only serves live reconfiguration and reporting.
//!
//! ## The "constant + Gauss-Markov" model ([`BiasModel::ConstantPlusGm`])
//!
//! Beside the gz-exact model, [`GaussianNoise::with_model`] offers what a
//! real sensor (and KF-GINS's error model) does: the turn-on draw is a random
//! constant for the whole run, and the dynamic bias is a separate in-run
//! Gauss-Markov process that starts at zero at switch-on. The only change in
//! the algorithm above is that `turn_on` is not multiplied by `phi`; the
//! random draws are the same, so both models share every realisation of the
//! white noise, the drive and the turn-on value.
//!
//! ## Differences from gz-sensors (deliberate)
//!
//! - Quantization applies for any `precision > 0`. gz-sensors compares the
//!   precision with 0 at a tolerance of 1e-6 and so silently ignores steps
//!   below 1e-6, which in SI rad/s or m/s^2 are realistic ADC resolutions.
//! - Random draws are consumed at a fixed rate: two standard normals per
//!   sample from the sample stream (white noise, dynamic-bias drive) and a
//!   normal plus a uniform per turn-on draw from a separate turn-on stream,
//!   whether or not a term is enabled. Every realisation is the same unit
//!   draws scaled by the parameters, so changing one parameter (live or between
//!   runs) never shifts the random sequence of anything else. The
//!   distributions are those of gz-sensors.
//! - Non-finite input is rejected with [`NonFinite`] and leaves the state
//!   untouched; parameters are validated ([`InvalidNoise`]). No NaN comes out.
//! - Time going backwards is treated as `dt = 0` (the bias does not move,
//!   and the process clock stays at the latest time seen).
//!
//! ## Live reconfiguration ([`GaussianNoise::set_params`])
//!
//! Changing `bias_mean` or `bias_stddev` redraws the turn-on bias from the new
//! distribution (with a random sign), as if the sensor were switched on again
//! at that moment; the dynamic part is kept. Any other change (`mean`,
//! `stddev`, `dynamic_bias_*`, `precision`) keeps the whole state and applies
//! from the next sample. Disabling the dynamic bias (`dynamic_bias_stddev = 0`
//! or `correlation_time = 0`) freezes the bias at its current value, which is
//! what gz-sensors' single state would do.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::config::{BiasModel, NoiseParams};
use crate::types::TimeNs;

/// A non-finite value met on the way in or out of a sensor model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("non-finite {what}")]
pub struct NonFinite {
    /// What was not finite (e.g. "gyro input", "truth position").
    pub what: &'static str,
}

/// A rejected noise parameter: which field, its value and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct InvalidNoise {
    /// SDF element name (`stddev`, `bias_mean`, ...).
    pub field: &'static str,
    pub value: f64,
    pub reason: &'static str,
}

/// Check a parameter set: all finite; `stddev`, `bias_stddev`,
/// `dynamic_bias_stddev`, `dynamic_bias_correlation_time` and `precision`
/// non-negative (SDF `noise.sdf` constraints; a correlation time of 0
/// disables the dynamic bias, as in gz-sensors).
pub fn validate(p: &NoiseParams) -> Result<(), InvalidNoise> {
    let fields: [(&'static str, f64, bool); 7] = [
        ("mean", p.mean, false),
        ("stddev", p.stddev, true),
        ("bias_mean", p.bias_mean, false),
        ("bias_stddev", p.bias_stddev, true),
        ("dynamic_bias_stddev", p.dynamic_bias_stddev, true),
        ("dynamic_bias_correlation_time", p.dynamic_bias_correlation_time, true),
        ("precision", p.precision, true),
    ];
    for (field, value, non_negative) in fields {
        if !value.is_finite() {
            return Err(InvalidNoise { field, value, reason: "must be finite" });
        }
        if non_negative && value < 0.0 {
            return Err(InvalidNoise { field, value, reason: "must be >= 0" });
        }
    }
    Ok(())
}

/// Exact discretisation of the first-order Gauss-Markov process
/// `db/dt = -b/tau + w`, `w` white with density `sb` (gz-sensors, after
/// RotorS and the Kalibr IMU noise model): over `dt_s` the state is multiplied
/// by `phi = exp(-dt/tau)` and gets an independent N(0, sbd^2) increment,
/// `sbd = sqrt(-sb^2 tau/2 expm1(-2 dt/tau))`. The stationary variance is
/// `sbd^2 / (1 - phi^2) = sb^2 tau / 2` for every `dt`.
pub fn gauss_markov_step(dt_s: f64, sb: f64, tau_s: f64) -> (f64, f64) {
    let phi = (-dt_s / tau_s).exp();
    let sbd = (-sb * sb * tau_s / 2.0 * (-2.0 * dt_s / tau_s).exp_m1()).sqrt();
    (phi, sbd)
}

/// One axis of the gz-sensors Gaussian noise model with its own random
/// streams. See the module documentation for the exact algorithm.
#[derive(Debug, Clone)]
pub struct GaussianNoise {
    params: NoiseParams,
    model: BiasModel,
    /// Decaying turn-on part of the bias state.
    turn_on: f64,
    /// Driven (Gauss-Markov) part of the bias state.
    dynamic: f64,
    /// The value of the last turn-on draw (before any decay).
    turn_on_drawn: f64,
    last_t_ns: Option<TimeNs>,
    /// Cached Gauss-Markov coefficients for `coef_dt_ns` (0 = none cached).
    coef_dt_ns: TimeNs,
    coef_phi: f64,
    coef_sbd: f64,
    sample_rng: ChaCha8Rng,
    turn_on_rng: ChaCha8Rng,
}

impl GaussianNoise {
    /// Turn the sensor axis on: validate the parameters and draw the turn-on
    /// bias from `turn_on_rng`. Per-sample draws come from `sample_rng`.
    pub fn new(params: &NoiseParams, sample_rng: ChaCha8Rng, turn_on_rng: ChaCha8Rng) -> Result<Self, InvalidNoise> {
        Self::with_model(params, BiasModel::GzExact, sample_rng, turn_on_rng)
    }

    /// [`GaussianNoise::new`] with a choice of bias model (see the module doc).
    pub fn with_model(params: &NoiseParams, model: BiasModel, sample_rng: ChaCha8Rng, turn_on_rng: ChaCha8Rng) -> Result<Self, InvalidNoise> {
        validate(params)?;
        let mut n = Self {
            params: *params,
            model,
            turn_on: 0.0,
            dynamic: 0.0,
            turn_on_drawn: 0.0,
            last_t_ns: None,
            coef_dt_ns: 0,
            coef_phi: 1.0,
            coef_sbd: 0.0,
            sample_rng,
            turn_on_rng,
        };
        n.draw_turn_on();
        Ok(n)
    }

    fn draw_turn_on(&mut self) {
        let z: f64 = self.turn_on_rng.sample(StandardNormal);
        let u: f64 = self.turn_on_rng.random();
        let p = &self.params;
        let mut b = if p.bias_stddev > 0.0 { p.bias_mean + p.bias_stddev * z } else { p.bias_mean };
        if u < 0.5 {
            b = -b;
        }
        self.turn_on = b;
        self.turn_on_drawn = b;
    }

    #[inline]
    fn dynamic_enabled(&self) -> bool {
        self.params.dynamic_bias_stddev > 0.0 && self.params.dynamic_bias_correlation_time > 0.0
    }

    /// Apply the noise to the true value `x` sampled at `t_ns`.
    ///
    /// A non-finite `x` is rejected and changes nothing (the next sample's
    /// `dt` then spans the gap). The output is finite unless the arithmetic
    /// overflows, which is also reported as [`NonFinite`].
    #[inline]
    pub fn apply(&mut self, t_ns: TimeNs, x: f64) -> Result<f64, NonFinite> {
        if !x.is_finite() {
            return Err(NonFinite { what: "noise input" });
        }
        let (dt_ns, now_ns) = match self.last_t_ns {
            Some(last) => (t_ns.saturating_sub(last), t_ns.max(last)),
            None => (0, t_ns),
        };
        self.last_t_ns = Some(now_ns);
        let z_white: f64 = self.sample_rng.sample(StandardNormal);
        let z_bias: f64 = self.sample_rng.sample(StandardNormal);

        if dt_ns > 0 && self.dynamic_enabled() {
            if dt_ns != self.coef_dt_ns {
                let (phi, sbd) = gauss_markov_step(
                    dt_ns as f64 * 1e-9,
                    self.params.dynamic_bias_stddev,
                    self.params.dynamic_bias_correlation_time,
                );
                self.coef_dt_ns = dt_ns;
                self.coef_phi = phi;
                self.coef_sbd = sbd;
            }
            if self.model == BiasModel::GzExact {
                self.turn_on *= self.coef_phi;
            }
            self.dynamic = self.coef_phi * self.dynamic + self.coef_sbd * z_bias;
        }

        let p = &self.params;
        let white = if p.stddev > 0.0 { p.mean + p.stddev * z_white } else { p.mean };
        let mut y = x + (self.turn_on + self.dynamic) + white;
        if p.precision > 0.0 {
            y = (y / p.precision).round() * p.precision;
        }
        if y.is_finite() {
            Ok(y)
        } else {
            Err(NonFinite { what: "noise output" })
        }
    }

    /// Change the parameters live (see the module documentation for what is
    /// kept). Invalid parameters are rejected and the old ones stay.
    pub fn set_params(&mut self, params: &NoiseParams) -> Result<(), InvalidNoise> {
        validate(params)?;
        let old = self.params;
        self.params = *params;
        if old.dynamic_bias_stddev != params.dynamic_bias_stddev
            || old.dynamic_bias_correlation_time != params.dynamic_bias_correlation_time
        {
            self.coef_dt_ns = 0;
        }
        if old.bias_mean != params.bias_mean || old.bias_stddev != params.bias_stddev {
            self.draw_turn_on();
        }
        Ok(())
    }

    pub fn params(&self) -> &NoiseParams {
        &self.params
    }

    pub fn bias_model(&self) -> BiasModel {
        self.model
    }

    /// Switch the bias model from the next sample on (the bias state is kept).
    pub fn set_bias_model(&mut self, model: BiasModel) {
        self.model = model;
    }

    /// The current bias state (turn-on part plus dynamic part), what
    /// gz-sensors calls `Bias()`. Excludes the white-noise `mean`.
    pub fn bias(&self) -> f64 {
        self.turn_on + self.dynamic
    }

    /// The current constant-in-expectation offset of the output: `mean + bias`.
    pub fn offset(&self) -> f64 {
        self.params.mean + self.bias()
    }

    /// The last turn-on draw, before any decay.
    pub fn turn_on_bias(&self) -> f64 {
        self.turn_on_drawn
    }

    /// The driven (Gauss-Markov) part of the bias alone.
    pub fn dynamic_bias(&self) -> f64 {
        self.dynamic
    }

    /// Per-sample white-noise variance `stddev^2` (what gz-sensors publishes
    /// as the IMU covariance diagonal).
    pub fn variance(&self) -> f64 {
        self.params.stddev * self.params.stddev
    }

    /// Steady-state standard deviation of the dynamic bias, `sb sqrt(tau/2)`
    /// (0 when disabled).
    pub fn dynamic_bias_steady_std(&self) -> f64 {
        if self.dynamic_enabled() {
            self.params.dynamic_bias_stddev * (self.params.dynamic_bias_correlation_time / 2.0).sqrt()
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    fn noise(p: NoiseParams, seed: u64) -> GaussianNoise {
        GaussianNoise::new(&p, rng::substream(seed, 1, 0), rng::substream(seed, 3, 0)).unwrap()
    }

    #[test]
    fn zero_params_is_identity() {
        let mut n = noise(NoiseParams::default(), 1);
        for k in 0..100u64 {
            let x = k as f64 * 0.37 - 5.0;
            assert_eq!(n.apply(k * 4_000_000, x).unwrap(), x);
        }
    }

    #[test]
    fn constant_turn_on_bias_has_random_sign_and_exact_magnitude() {
        let p = NoiseParams { bias_mean: 0.25, ..Default::default() };
        let mut seen = [false, false];
        for seed in 0..64 {
            let mut n = noise(p, seed);
            let y = n.apply(0, 1.0).unwrap();
            assert!((y - 1.25).abs() < 1e-15 || (y - 0.75).abs() < 1e-15, "{y}");
            seen[(y > 1.0) as usize] = true;
            // Without a dynamic bias the bias never moves.
            assert_eq!(n.apply(1_000_000_000, 1.0).unwrap(), y);
        }
        assert!(seen[0] && seen[1]);
    }

    #[test]
    fn first_sample_does_not_move_the_dynamic_bias() {
        let p = NoiseParams {
            bias_mean: 1.0,
            dynamic_bias_stddev: 10.0,
            dynamic_bias_correlation_time: 0.5,
            ..Default::default()
        };
        let mut n = noise(p, 7);
        let b0 = n.bias();
        assert_eq!(b0.abs(), 1.0);
        n.apply(123, 0.0).unwrap();
        assert_eq!(n.bias(), b0);
        // The same time again: dt = 0, no move either.
        n.apply(123, 0.0).unwrap();
        assert_eq!(n.bias(), b0);
        n.apply(10_000_123, 0.0).unwrap();
        assert_ne!(n.bias(), b0);
    }

    #[test]
    fn turn_on_bias_decays_with_the_gauss_markov_state() {
        // gz-sensors keeps one state: with sb > 0 the turn-on value decays as exp(-t/tau).
        let p = NoiseParams {
            bias_mean: 2.0,
            dynamic_bias_stddev: 1e-12,
            dynamic_bias_correlation_time: 1.0,
            ..Default::default()
        };
        let mut n = noise(p, 3);
        let b0 = n.bias();
        for k in 0..=100u64 {
            n.apply(k * 10_000_000, 0.0).unwrap();
        }
        let expect = b0 * (-1.0f64).exp();
        assert!((n.bias() - expect).abs() < 1e-9, "{} vs {}", n.bias(), expect);
    }

    #[test]
    fn constant_plus_gm_keeps_the_turn_on_bias_and_shares_the_draws() {
        // GIVEN the same streams, a turn-on bias and a dynamic bias, in both models
        let p = NoiseParams { bias_mean: 2.0, dynamic_bias_stddev: 0.01, dynamic_bias_correlation_time: 1.0, ..Default::default() };
        let mk = |m| GaussianNoise::with_model(&p, m, rng::substream(3, 1, 0), rng::substream(3, 3, 0)).unwrap();
        let (mut gz, mut c) = (mk(BiasModel::GzExact), mk(BiasModel::ConstantPlusGm));
        let b0 = c.bias();
        // WHEN 1 s (one correlation time) of samples goes by
        for k in 0..=100u64 {
            gz.apply(k * 10_000_000, 0.0).unwrap();
            c.apply(k * 10_000_000, 0.0).unwrap();
        }
        // THEN the dynamic parts are identical, the constant model keeps the
        // whole turn-on value and gz-exact keeps exp(-1) of it
        assert_eq!(gz.dynamic_bias(), c.dynamic_bias());
        assert_ne!(c.dynamic_bias(), 0.0);
        assert_eq!(c.bias() - c.dynamic_bias(), b0);
        let gz_turn_on = gz.bias() - gz.dynamic_bias();
        assert!((gz_turn_on - b0 * (-1.0f64).exp()).abs() < 1e-9, "{gz_turn_on}");
        assert_eq!(c.bias_model(), BiasModel::ConstantPlusGm);
    }

    #[test]
    fn time_going_backwards_does_not_move_or_rewind_the_bias_clock() {
        let p = NoiseParams { dynamic_bias_stddev: 1.0, dynamic_bias_correlation_time: 1e9, ..Default::default() };
        let mut a = noise(p, 4);
        let mut b = noise(p, 4);
        for t in [0u64, 10, 5, 15] {
            a.apply(t, 0.0).unwrap();
        }
        for t in [0u64, 10, 10, 15] {
            b.apply(t, 0.0).unwrap();
        }
        assert_eq!(a.bias(), b.bias());
    }

    #[test]
    fn gm_coefficients_match_closed_form() {
        let (phi, sbd) = gauss_markov_step(0.01, 0.3, 2.0);
        assert!((phi - (-0.005f64).exp()).abs() < 1e-15);
        let var = sbd * sbd / (1.0 - phi * phi);
        assert!((var - 0.3 * 0.3 * 2.0 / 2.0).abs() < 1e-12);
    }

    #[test]
    fn quantization_rounds_to_grid() {
        let p = NoiseParams { stddev: 1.0, precision: 0.125, ..Default::default() };
        let mut n = noise(p, 2);
        for k in 0..1000u64 {
            let y = n.apply(k, 0.3).unwrap();
            let q = y / 0.125;
            assert_eq!(q, q.round(), "{y}");
        }
    }

    #[test]
    fn rejects_non_finite_and_invalid() {
        let mut n = noise(NoiseParams { stddev: 1.0, ..Default::default() }, 1);
        assert!(n.apply(0, f64::NAN).is_err());
        assert!(n.apply(0, f64::INFINITY).is_err());
        assert!(n.apply(0, 1.0).unwrap().is_finite());
        let bad = NoiseParams { stddev: -1.0, ..Default::default() };
        let e = n.set_params(&bad).unwrap_err();
        assert_eq!(e.field, "stddev");
        let bad = NoiseParams { dynamic_bias_correlation_time: f64::NAN, ..Default::default() };
        assert!(n.set_params(&bad).is_err());
        assert_eq!(n.params().stddev, 1.0, "old parameters stay");
        assert!(GaussianNoise::new(&bad, rng::stream(1, 1), rng::stream(1, 3)).is_err());
    }

    #[test]
    fn set_params_keeps_or_redraws_state_as_documented() {
        let p = NoiseParams {
            bias_mean: 1.0,
            bias_stddev: 0.1,
            dynamic_bias_stddev: 0.5,
            dynamic_bias_correlation_time: 10.0,
            ..Default::default()
        };
        let mut n = noise(p, 11);
        for k in 0..1000u64 {
            n.apply(k * 10_000_000, 0.0).unwrap();
        }
        let (t0, d0) = (n.bias() - n.dynamic_bias(), n.dynamic_bias());
        // A white-noise change keeps everything.
        n.set_params(&NoiseParams { stddev: 3.0, ..p }).unwrap();
        assert_eq!((n.bias() - n.dynamic_bias(), n.dynamic_bias()), (t0, d0));
        // A bias_mean change redraws the turn-on part only.
        n.set_params(&NoiseParams { stddev: 3.0, bias_mean: 5.0, ..p }).unwrap();
        assert_eq!(n.dynamic_bias(), d0);
        assert!((n.turn_on_bias().abs() - 5.0).abs() < 1.0);
        assert_eq!(n.bias(), n.turn_on_bias() + d0);
    }

    #[test]
    fn same_streams_same_output_and_scaling_is_common_random_numbers() {
        let p = NoiseParams { stddev: 1.0, ..Default::default() };
        let mut a = noise(p, 5);
        let mut b = noise(NoiseParams { stddev: 2.0, ..p }, 5);
        for k in 0..100u64 {
            let ya = a.apply(k, 0.0).unwrap();
            let yb = b.apply(k, 0.0).unwrap();
            assert_eq!(2.0 * ya, yb);
        }
    }
}
