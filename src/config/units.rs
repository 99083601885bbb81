//! Datasheet units to SI: the one place where they are converted.
//!
//! Every function carries its units in its name: `deg_per_h_to_rad_per_s`
//! takes deg/h and returns rad/s. Nothing else in the crate multiplies by
//! `PI / 180` or `9.80665e-3` to undo a datasheet unit.
//!
//! The second half converts a datasheet noise specification (white-noise
//! density, turn-on bias, bias instability) into the Gazebo SDF noise
//! parameters ([`NoiseParams`]) of one axis at a given sample rate, following
//! the semantics of gz-sensors `GaussianNoiseModel.cc` (interfaces.md
//! section 1).
//!
//! Conventions for the random-walk figures (IEEE Std 952-1997; Groves,
//! *Principles of GNSS, Inertial, and Multisensor Integrated Navigation
//! Systems*, 2nd ed., section 4.4.3): an angle random walk `N` in deg/sqrt(h)
//! is the white-noise density of the rate, `N / 60` deg/s/sqrt(Hz), because
//! sqrt(h) = 60 sqrt(s); likewise a velocity random walk in m/s/sqrt(h) is
//! `VRW / 60` m/s^2/sqrt(Hz).

use std::f64::consts::PI;

use super::NoiseParams;
use crate::earth::G0;

/// One degree in radians.
pub const RAD_PER_DEG: f64 = PI / 180.0;
/// Seconds in one hour.
pub const S_PER_H: f64 = 3600.0;
/// sqrt(seconds in one hour): 1 sqrt(h) = 60 sqrt(s).
pub const SQRT_S_PER_SQRT_H: f64 = 60.0;
/// The standard gravity that datasheets mean by "g" [m/s^2] (CGPM 1901).
pub const STANDARD_GRAVITY: f64 = G0;

// ---------------------------------------------------------------- angles, rates

/// deg -> rad.
pub fn deg_to_rad(deg: f64) -> f64 {
    deg * RAD_PER_DEG
}

/// rad -> deg.
pub fn rad_to_deg(rad: f64) -> f64 {
    rad / RAD_PER_DEG
}

/// deg/s -> rad/s.
pub fn deg_per_s_to_rad_per_s(deg_per_s: f64) -> f64 {
    deg_per_s * RAD_PER_DEG
}

/// deg/h -> rad/s (gyro biases and bias instabilities).
pub fn deg_per_h_to_rad_per_s(deg_per_h: f64) -> f64 {
    deg_per_h * RAD_PER_DEG / S_PER_H
}

/// rad/s -> deg/h.
pub fn rad_per_s_to_deg_per_h(rad_per_s: f64) -> f64 {
    rad_per_s / RAD_PER_DEG * S_PER_H
}

/// Angle random walk deg/sqrt(h) -> rate noise density rad/s/sqrt(Hz)
/// (= rad/sqrt(s)).
pub fn deg_per_sqrt_h_to_rad_per_s_per_sqrt_hz(deg_per_sqrt_h: f64) -> f64 {
    deg_per_sqrt_h * RAD_PER_DEG / SQRT_S_PER_SQRT_H
}

/// Rate noise density rad/s/sqrt(Hz) -> angle random walk deg/sqrt(h).
pub fn rad_per_s_per_sqrt_hz_to_deg_per_sqrt_h(rad_per_s_per_sqrt_hz: f64) -> f64 {
    rad_per_s_per_sqrt_hz / RAD_PER_DEG * SQRT_S_PER_SQRT_H
}

/// Rate noise density deg/s/sqrt(Hz) -> rad/s/sqrt(Hz).
pub fn deg_per_s_per_sqrt_hz_to_rad_per_s_per_sqrt_hz(deg_per_s_per_sqrt_hz: f64) -> f64 {
    deg_per_s_per_sqrt_hz * RAD_PER_DEG
}

/// Rate noise density deg/h/sqrt(Hz) -> rad/s/sqrt(Hz) (FOG datasheets).
pub fn deg_per_h_per_sqrt_hz_to_rad_per_s_per_sqrt_hz(deg_per_h_per_sqrt_hz: f64) -> f64 {
    deg_per_h_per_sqrt_hz * RAD_PER_DEG / S_PER_H
}

// ---------------------------------------------------------------- accelerations

/// mg -> m/s^2 (1 mg = 1e-3 standard gravity).
pub fn mg_to_m_per_s2(mg: f64) -> f64 {
    mg / 1e3 * STANDARD_GRAVITY
}

/// ug -> m/s^2 (1 ug = 1e-6 standard gravity).
pub fn ug_to_m_per_s2(ug: f64) -> f64 {
    ug / 1e6 * STANDARD_GRAVITY
}

/// m/s^2 -> mg.
pub fn m_per_s2_to_mg(m_per_s2: f64) -> f64 {
    m_per_s2 / STANDARD_GRAVITY * 1e3
}

/// m/s^2 -> ug.
pub fn m_per_s2_to_ug(m_per_s2: f64) -> f64 {
    m_per_s2 / STANDARD_GRAVITY * 1e6
}

/// Velocity random walk m/s/sqrt(h) -> acceleration noise density
/// m/s^2/sqrt(Hz) (= m/s/sqrt(s)).
pub fn m_per_s_per_sqrt_h_to_m_per_s2_per_sqrt_hz(m_per_s_per_sqrt_h: f64) -> f64 {
    m_per_s_per_sqrt_h / SQRT_S_PER_SQRT_H
}

/// Acceleration noise density m/s^2/sqrt(Hz) -> velocity random walk m/s/sqrt(h).
pub fn m_per_s2_per_sqrt_hz_to_m_per_s_per_sqrt_h(m_per_s2_per_sqrt_hz: f64) -> f64 {
    m_per_s2_per_sqrt_hz * SQRT_S_PER_SQRT_H
}

/// Acceleration noise density ug/sqrt(Hz) -> m/s^2/sqrt(Hz).
pub fn ug_per_sqrt_hz_to_m_per_s2_per_sqrt_hz(ug_per_sqrt_hz: f64) -> f64 {
    ug_to_m_per_s2(ug_per_sqrt_hz)
}

/// Acceleration noise density mg/sqrt(Hz) -> m/s^2/sqrt(Hz).
pub fn mg_per_sqrt_hz_to_m_per_s2_per_sqrt_hz(mg_per_sqrt_hz: f64) -> f64 {
    mg_to_m_per_s2(mg_per_sqrt_hz)
}

// ---------------------------------------------------------------- ratios

/// ppm -> fraction (1 ppm = 1e-6).
pub fn ppm_to_fraction(ppm: f64) -> f64 {
    ppm / 1e6
}

/// % -> fraction (1 % = 1e-2).
pub fn percent_to_fraction(percent: f64) -> f64 {
    percent / 100.0
}

/// Gyro g-sensitivity deg/h/g -> (rad/s)/(m/s^2).
pub fn deg_per_h_per_g_to_rad_per_s_per_m_per_s2(deg_per_h_per_g: f64) -> f64 {
    deg_per_h_to_rad_per_s(deg_per_h_per_g) / STANDARD_GRAVITY
}

/// Gyro g-sensitivity deg/s/g -> (rad/s)/(m/s^2).
pub fn deg_per_s_per_g_to_rad_per_s_per_m_per_s2(deg_per_s_per_g: f64) -> f64 {
    deg_per_s_to_rad_per_s(deg_per_s_per_g) / STANDARD_GRAVITY
}

// ---------------------------------------------------------------- noise densities <-> SDF

/// Per-sample standard deviation of white noise of density `density`
/// [unit/sqrt(Hz)] sampled at `rate_hz`: `sigma = density * sqrt(rate_hz)`.
///
/// A white process of two-sided PSD `N^2` averaged over one sample period
/// `dt` has variance `N^2 / dt` (Groves 2nd ed. eq. 4.18 ff.). The SDF
/// `stddev` is this per-sample value: gz-sensors draws `N(mean, stddev)`
/// once per sample, whatever the rate.
pub fn white_stddev_per_sample(density: f64, rate_hz: f64) -> f64 {
    density * rate_hz.sqrt()
}

/// Inverse of [`white_stddev_per_sample`]: the density implied by a
/// per-sample `stddev` at `rate_hz`.
pub fn density_from_stddev_per_sample(stddev: f64, rate_hz: f64) -> f64 {
    stddev / rate_hz.sqrt()
}

/// The SDF `dynamic_bias_stddev` `sb` that gives a first-order Gauss-Markov
/// bias of steady-state standard deviation `sigma_ss` with correlation time
/// `tau_s`: `sb = sigma_ss * sqrt(2 / tau)`.
///
/// gz-sensors propagates `b <- exp(-dt/tau) b + N(0, sb^2 tau/2 (1 - exp(-2dt/tau)))`,
/// whose stationary variance is `sb^2 tau / 2` (interfaces.md section 1;
/// Gelb, *Applied Optimal Estimation*, table 3.8-1, with driving PSD
/// `q = sb^2`, variance `q tau / 2`).
///
/// **Mapping chosen for datasheet "bias instability" figures:** the figure is
/// taken as the steady-state 1-sigma spread of the Gauss-Markov bias,
/// `sigma_ss = B`. This is how KF-GINS models in-run bias (its options give
/// the GM sigma and correlation time, interfaces.md section 5). It also keeps
/// the Allan plot honest: the Allan deviation of such a process peaks at
/// `0.617 sigma_ss` (= `0.437 sb sqrt(tau)`) near `1.89 tau`
/// ([`GM_ALLAN_PEAK_RATIO`], [`GM_ALLAN_PEAK_TAU_RATIO`]), while an IEEE
/// flicker floor of coefficient `B` shows as `0.664 B`
/// ([`FLICKER_ALLAN_FACTOR`]), so the simulated floor is 7 % below the
/// datasheet's. Compare Allan plots with [`gm_allan_deviation`].
pub fn dynamic_bias_stddev_from_instability(sigma_ss: f64, tau_s: f64) -> f64 {
    sigma_ss * (2.0 / tau_s).sqrt()
}

/// Steady-state standard deviation of the SDF dynamic bias:
/// `sb * sqrt(tau / 2)`.
pub fn gm_steady_state_stddev(dynamic_bias_stddev: f64, tau_s: f64) -> f64 {
    dynamic_bias_stddev * (tau_s / 2.0).sqrt()
}

/// Allan variance of a stationary first-order Gauss-Markov process of
/// steady-state standard deviation `sigma_ss` and correlation time `tau_c_s`,
/// at averaging time `tau_s`:
///
/// `AVAR(T) = 2 sigma^2 (tau_c/T) [1 - (tau_c/(2T)) (3 - 4 e^(-T/tau_c) + e^(-2T/tau_c))]`
///
/// (from `AVAR = Var(mean over T) - Cov(two adjacent means)` with the
/// autocorrelation `sigma^2 exp(-|t|/tau_c)`;
/// IEEE Std 952-1997 annex C; El-Sheimy, Hou, Niu, "Analysis and modeling of
/// inertial sensors using Allan variance", IEEE Trans. Instrum. Meas. 57(1),
/// 2008). Returns the Allan **deviation**.
pub fn gm_allan_deviation(sigma_ss: f64, tau_c_s: f64, tau_s: f64) -> f64 {
    if !(tau_c_s > 0.0 && tau_s > 0.0) {
        return 0.0;
    }
    let r = tau_c_s / tau_s;
    let x = tau_s / tau_c_s;
    let bracket = 1.0 - 0.5 * r * (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp());
    (2.0 * sigma_ss * sigma_ss * r * bracket).max(0.0).sqrt()
}

/// Peak of [`gm_allan_deviation`] divided by `sigma_ss` (computed
/// numerically; pinned by a unit test).
pub const GM_ALLAN_PEAK_RATIO: f64 = 0.6174;
/// Averaging time of that peak divided by the correlation time.
pub const GM_ALLAN_PEAK_TAU_RATIO: f64 = 1.893;
/// Allan-deviation floor of flicker (bias-instability) noise of coefficient
/// `B`: `B * sqrt(2 ln 2 / pi)` (IEEE Std 952-1997, table C.1).
pub const FLICKER_ALLAN_FACTOR: f64 = 0.664_282_470_267_960_1;

/// One axis of a datasheet noise specification, already in SI
/// (rad/s or m/s^2 based). Zero means "not specified / absent".
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisNoiseSpec {
    /// White-noise density [unit/sqrt(Hz)] (ARW or VRW converted).
    pub white_density: f64,
    /// Constant turn-on bias magnitude [unit]; Gazebo gives it a random sign.
    pub turn_on_bias: f64,
    /// In-run bias instability [unit], taken as the Gauss-Markov
    /// steady-state spread (see [`dynamic_bias_stddev_from_instability`]).
    pub bias_instability: f64,
    /// Correlation time of the bias instability [s].
    pub bias_correlation_time_s: f64,
    /// How the turn-on bias and the instability combine.
    pub model: super::BiasModel,
}

/// Convert one axis of a datasheet specification into SDF noise parameters
/// at `rate_hz`:
///
/// - `stddev = white_density * sqrt(rate_hz)` ([`white_stddev_per_sample`]);
/// - `bias_mean = turn_on_bias` (gz-sensors randomises its sign per run);
/// - a bias instability `B` with correlation time `tau` gives
///   `dynamic_bias_stddev = B sqrt(2/tau)`, `dynamic_bias_correlation_time = tau`
///   and `bias_stddev = B`, so the process *starts* in its stationary
///   distribution (gz-sensors seeds the Gauss-Markov state with the turn-on
///   draw `N(bias_mean, bias_stddev)`) instead of ramping up from zero.
///
/// Because gz-sensors keeps the turn-on bias and the Gauss-Markov bias in one
/// state, a turn-on bias combined with an instability would decay with `tau`;
/// with the gz-exact model that combination is rejected rather than silently
/// mis-modelled. With [`super::BiasModel::ConstantPlusGm`] both may be given:
/// `bias_mean` is the constant turn-on bias, `bias_stddev = 0`, and the
/// instability drives the separate in-run part, which starts at zero at
/// switch-on (it is not seeded with a stationary draw: the seeding would be
/// a second constant).
pub fn noise_params_from_spec(spec: &AxisNoiseSpec, rate_hz: f64) -> Result<NoiseParams, String> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(format!("IMU rate must be a finite number > 0 Hz, got {rate_hz}"));
    }
    let check = |what: &str, v: f64| -> Result<(), String> {
        if !v.is_finite() {
            Err(format!("{what} must be finite, got {v}"))
        } else if v < 0.0 {
            Err(format!("{what} must be >= 0, got {v}"))
        } else {
            Ok(())
        }
    };
    check("white-noise density", spec.white_density)?;
    if !spec.turn_on_bias.is_finite() {
        return Err(format!("bias must be finite, got {}", spec.turn_on_bias));
    }
    check("bias instability", spec.bias_instability)?;
    check("bias correlation time", spec.bias_correlation_time_s)?;
    let mut p = NoiseParams {
        stddev: white_stddev_per_sample(spec.white_density, rate_hz),
        bias_mean: spec.turn_on_bias,
        ..NoiseParams::default()
    };
    if spec.bias_instability > 0.0 {
        if spec.bias_correlation_time_s <= 0.0 {
            return Err("a bias instability needs a bias correlation time > 0 s".into());
        }
        if spec.model == super::BiasModel::GzExact {
            if spec.turn_on_bias != 0.0 {
                return Err("a constant turn-on bias and a bias instability cannot both be given for one axis with bias_model gz_exact: \
                     the Gazebo noise model keeps them in one Gauss-Markov state, so the constant part would decay (use bias_model constant_plus_gm)"
                    .into());
            }
            p.bias_stddev = spec.bias_instability;
        }
        p.dynamic_bias_stddev = dynamic_bias_stddev_from_instability(spec.bias_instability, spec.bias_correlation_time_s);
        p.dynamic_bias_correlation_time = spec.bias_correlation_time_s;
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    #[test]
    fn hand_checked_conversions() {
        // 1 deg/h = (pi/180)/3600 rad/s = 4.8481368e-6 rad/s.
        assert!(close(deg_per_h_to_rad_per_s(1.0), 4.848_136_811_095_36e-6, 1e-12));
        // 0.09 deg/sqrt(h) = 0.09 * 0.0174533 / 60 = 2.6180e-5 rad/s/sqrt(Hz).
        assert!(close(deg_per_sqrt_h_to_rad_per_s_per_sqrt_hz(0.09), 2.617_993_877_991_494e-5, 1e-12));
        // 2 mg = 2e-3 * 9.80665 = 0.0196133 m/s^2.
        assert!(close(mg_to_m_per_s2(2.0), 0.019_613_3, 1e-12));
        // 17 ug/sqrt(Hz) = 1.6671305e-4 m/s^2/sqrt(Hz).
        assert!(close(ug_per_sqrt_hz_to_m_per_s2_per_sqrt_hz(17.0), 1.667_130_5e-4, 1e-12));
        // 0.1 m/s/sqrt(h) = 0.1/60 = 1.6667e-3 m/s^2/sqrt(Hz).
        assert!(close(m_per_s_per_sqrt_h_to_m_per_s2_per_sqrt_hz(0.1), 1.0 / 600.0, 1e-12));
        assert!(close(ppm_to_fraction(250.0), 2.5e-4, 1e-12));
        assert!(close(percent_to_fraction(0.2), 2e-3, 1e-12));
        // 0.006 deg/s/g = 1.047198e-4 rad/s / 9.80665 = 1.067844e-5 (rad/s)/(m/s^2).
        assert!(close(deg_per_s_per_g_to_rad_per_s_per_m_per_s2(0.006), 1.067_844_3e-5, 1e-7));
        assert!(close(deg_per_h_per_g_to_rad_per_s_per_m_per_s2(3600.0), deg_per_s_per_g_to_rad_per_s_per_m_per_s2(1.0), 1e-12));
        assert!(close(mg_per_sqrt_hz_to_m_per_s2_per_sqrt_hz(1.0), ug_per_sqrt_hz_to_m_per_s2_per_sqrt_hz(1000.0), 1e-12));
        assert!(close(deg_per_h_per_sqrt_hz_to_rad_per_s_per_sqrt_hz(3600.0), deg_per_s_per_sqrt_hz_to_rad_per_s_per_sqrt_hz(1.0), 1e-12));
        // Round trips.
        assert!(close(rad_per_s_to_deg_per_h(deg_per_h_to_rad_per_s(0.8)), 0.8, 1e-12));
        assert!(close(rad_per_s_per_sqrt_hz_to_deg_per_sqrt_h(deg_per_sqrt_h_to_rad_per_s_per_sqrt_hz(0.09)), 0.09, 1e-12));
        assert!(close(m_per_s2_per_sqrt_hz_to_m_per_s_per_sqrt_h(m_per_s_per_sqrt_h_to_m_per_s2_per_sqrt_hz(0.008)), 0.008, 1e-12));
        assert!(close(m_per_s2_to_mg(mg_to_m_per_s2(0.05)), 0.05, 1e-12));
        assert!(close(m_per_s2_to_ug(ug_to_m_per_s2(3.2)), 3.2, 1e-12));
        assert!(close(rad_to_deg(deg_to_rad(0.035)), 0.035, 1e-12));
    }

    #[test]
    fn white_noise_scales_with_sqrt_rate() {
        // density 1e-3 at 400 Hz -> 1e-3 * 20 = 0.02 per sample.
        assert!(close(white_stddev_per_sample(1e-3, 400.0), 0.02, 1e-12));
        assert!(close(density_from_stddev_per_sample(0.02, 400.0), 1e-3, 1e-12));
    }

    #[test]
    fn gauss_markov_mapping_round_trips() {
        let sb = dynamic_bias_stddev_from_instability(3e-5, 100.0);
        assert!(close(gm_steady_state_stddev(sb, 100.0), 3e-5, 1e-12));
        // The x500 block: 7.27e-6 * sqrt(400/2) = 1.0281e-4 rad/s steady state.
        assert!(close(gm_steady_state_stddev(7.27e-6, 400.0), 1.028_133e-4, 1e-5));
    }

    #[test]
    fn gm_allan_peak_constants() {
        // Scan T/tau_c on a fine log grid for the maximum of the closed form.
        let (mut best_x, mut best) = (0.0, 0.0);
        for i in 0..200_000 {
            let x = 10f64.powf(-1.0 + 2.0 * i as f64 / 200_000.0);
            let v = gm_allan_deviation(1.0, 1.0, x);
            if v > best {
                best = v;
                best_x = x;
            }
        }
        assert!((best - GM_ALLAN_PEAK_RATIO).abs() < 1e-4, "peak {best}");
        assert!((best_x - GM_ALLAN_PEAK_TAU_RATIO).abs() < 2e-3, "at {best_x}");
        // Short averaging times (series expansion): AVAR -> sigma^2 (2x/3 - x^2/2), x = T/tau_c.
        assert!(close(gm_allan_deviation(1.0, 1.0, 1e-3), (2e-3f64 / 3.0 - 0.5e-6).sqrt(), 1e-4));
        // Long times: white-like -> sqrt(2 sigma^2 tau_c / T).
        assert!(close(gm_allan_deviation(1.0, 1.0, 1e4), (2.0f64 / 1e4).sqrt(), 1e-3));
        assert!((FLICKER_ALLAN_FACTOR - (2.0 * 2f64.ln() / PI).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn spec_to_sdf() {
        let spec = AxisNoiseSpec { white_density: 1e-3, turn_on_bias: 0.02, ..Default::default() };
        let p = noise_params_from_spec(&spec, 100.0).unwrap();
        assert!(close(p.stddev, 1e-2, 1e-12));
        assert_eq!(p.bias_mean, 0.02);
        assert_eq!((p.bias_stddev, p.dynamic_bias_stddev, p.dynamic_bias_correlation_time), (0.0, 0.0, 0.0));

        let spec = AxisNoiseSpec { white_density: 0.0, bias_instability: 1e-5, bias_correlation_time_s: 200.0, ..Default::default() };
        let p = noise_params_from_spec(&spec, 100.0).unwrap();
        assert_eq!(p.bias_stddev, 1e-5);
        assert!(close(gm_steady_state_stddev(p.dynamic_bias_stddev, p.dynamic_bias_correlation_time), 1e-5, 1e-12));

        let both = AxisNoiseSpec { turn_on_bias: 1.0, bias_instability: 1.0, bias_correlation_time_s: 1.0, ..Default::default() };
        assert!(noise_params_from_spec(&both, 100.0).unwrap_err().contains("cannot both"));
        // With the constant + Gauss-Markov model both are kept: the constant
        // turn-on bias and an in-run part that starts at zero.
        let p = noise_params_from_spec(&AxisNoiseSpec { model: crate::config::BiasModel::ConstantPlusGm, ..both }, 100.0).unwrap();
        assert_eq!((p.bias_mean, p.bias_stddev, p.dynamic_bias_correlation_time), (1.0, 0.0, 1.0));
        assert!(p.dynamic_bias_stddev > 0.0);
        let no_tau = AxisNoiseSpec { bias_instability: 1.0, ..Default::default() };
        assert!(noise_params_from_spec(&no_tau, 100.0).unwrap_err().contains("correlation time"));
        assert!(noise_params_from_spec(&AxisNoiseSpec { white_density: -1.0, ..Default::default() }, 100.0).is_err());
        assert!(noise_params_from_spec(&AxisNoiseSpec { white_density: f64::NAN, ..Default::default() }, 100.0).is_err());
        assert!(noise_params_from_spec(&AxisNoiseSpec::default(), 0.0).is_err());
    }
}
