//! `drift`: the 1D model, the Schuler loop of the 3D strapdown, and the grade
//! presets against the closed forms of `cli::theory`. Fixed seeds.

use ins_gps_sim::cli::common::CommonArgs;
use ins_gps_sim::cli::drift::{self, DriftArgs, DriftModel, Vertical};
use ins_gps_sim::cli::theory;
use ins_gps_sim::config::{ImuModelConfig, NoiseParams, SimConfig};
use ins_gps_sim::sim::trajectory::DEFAULT_ORIGIN;

/// An error-free IMU except a fixed-sign offset `b` [m/s^2] on accelerometer x
/// (SDF `mean`: unlike a Gazebo turn-on bias its sign is not randomised).
fn accel_x_offset_config(b: f64, rate_hz: f64) -> SimConfig {
    let mut imu = ImuModelConfig::default();
    imu.accel[0] = NoiseParams { mean: b, ..Default::default() };
    SimConfig { scenario: "straight_cruise".into(), seed: 3, imu_rate_hz: rate_hz, gps_rate_hz: 1.0, imu, ..SimConfig::default() }
}

/// GIVEN a constant accelerometer bias and no noise
/// WHEN Hybrid Navigation System Part 3's 1D double integration runs for 100 s at 100 Hz
/// THEN the error is 0.5 b t^2 within 1 %.
///
/// Bound: the seed's Euler scheme (v += a dt, then p += v dt) gives
/// p_n = b dt^2 n (n + 1) / 2 = 0.5 b t^2 (1 + 1/n), a relative excess of
/// 1/n <= 1e-3 from t = 10 s on (n = 1000 steps), far inside 1 %; a wrong
/// integration (t^2 instead of t^2/2, or a missing step) fails it.
#[test]
fn one_d_constant_bias_is_half_b_t_squared() {
    let b = 0.01;
    let run = drift::run_1d(&accel_x_offset_config(b, 100.0), 100.0, 1.0).expect("1d run");
    for t in [10.0, 50.0, 100.0] {
        let i = run.t_s.iter().position(|&x| (x - t).abs() < 1e-9).expect("record time");
        let expect = 0.5 * b * t * t;
        let rel = run.horizontal_m[i] / expect - 1.0;
        assert!(rel.abs() < 0.01, "t = {t}: {} m vs {expect} m ({rel:+.2e})", run.horizontal_m[i]);
        // The closed form the command prints is the same number.
        assert!((run.predicted[i].bias_norm() / expect - 1.0).abs() < 1e-12);
    }
}

/// GIVEN straight_cruise (15 m/s due east, level: body x points east) and an
/// accelerometer-x offset of 1e-3 m/s^2, nothing else
/// WHEN the 3D strapdown dead-reckons for 2400 s (half the Schuler period is
/// 2532 s) with the height held at the truth
/// THEN the horizontal error is b (1 - cos(w t)) / w^2 within 5 % at 600, 1200,
/// 1800 and 2400 s, with w = sqrt(g / (R_E + h)) (east channel: the transverse
/// radius at the origin, WGS-84 normal gravity there)
/// AND the short-time form 0.5 b t^2 is more than 10 % off from 1800 s on, so
/// the test tells the Schuler loop from the 1D model.
///
/// Why the height is held: the closed form is the horizontal channel alone;
/// the free vertical channel diverges (e-folding time 570 s) and after half an
/// hour its velocity error couples into the east channel through the Coriolis
/// term 2 Omega cos(lat) v_D at the percent level. A second run with the free
/// vertical channel is checked at 600 s, where that coupling is < 0.1 %.
/// What remains neglected: the Earth-rate (Foucault) coupling, which rotates
/// the error at Omega sin(lat) = 5.4e-5 rad/s and changes its length only at
/// second order, (Omega sin(lat) / w)^2 = 0.2 %. 5 % is the tolerance.
#[test]
fn three_d_horizontal_accel_bias_follows_the_schuler_loop() {
    let b = 1e-3;
    let cfg = accel_x_offset_config(b, 20.0);
    let run = drift::run_3d(&cfg, 2400.0, 600.0, Vertical::Hold).expect("3d run");
    let (_, w_e) = theory::schuler_omegas(&DEFAULT_ORIGIN);
    for (i, &t) in run.t_s.iter().enumerate().skip(1) {
        let schuler = theory::accel_bias_response(b, w_e, t);
        let rel = run.horizontal_m[i] / schuler - 1.0;
        assert!(rel.abs() < 0.05, "t = {t}: {} m vs Schuler {schuler} m ({rel:+.3})", run.horizontal_m[i]);
        if t >= 1800.0 {
            let one_d = 0.5 * b * t * t;
            assert!((run.horizontal_m[i] / one_d - 1.0).abs() > 0.10, "t = {t}: indistinguishable from 0.5 b t^2");
        }
    }
    assert_eq!(run.t_s.len(), 5);
    let free = drift::run_3d(&cfg, 600.0, 600.0, Vertical::Free).expect("3d run, free vertical");
    let schuler = theory::accel_bias_response(b, w_e, 600.0);
    assert!((free.horizontal_m[1] / schuler - 1.0).abs() < 0.05, "free vertical at 600 s: {} vs {schuler}", free.horizontal_m[1]);
}

fn args(grades: &[&str], seeds: u64) -> DriftArgs {
    DriftArgs {
        common: CommonArgs { quiet: true, seed: Some(100), ..Default::default() },
        grades: Some(grades.iter().map(|s| s.to_string()).collect()),
        duration: 600.0,
        seeds,
        model: DriftModel::ThreeD,
        vertical: Vertical::Free,
        // Datasheet presets are converted at the run's rate, so the noise
        // densities (and the physics) do not depend on it; 50 Hz halves the cost.
        imu_rate: Some(50.0),
        record_dt: 60.0,
        threads: 0,
    }
}

/// GIVEN the consumer, tactical and navigation presets, 8 seeds each
/// WHEN each dead-reckons 600 s on straight_cruise in the 3D strapdown
/// THEN at 60 s, 300 s and 600 s the mean squared horizontal error over the
/// seeds matches the closed form's expectation (each seed's drawn biases,
/// Schuler loop, plus the white-noise variance).
///
/// Bound (linear theory, per seed s with bias part m_s and noise covariance
/// diag(v_N, v_E)): |e|^2 has mean |m|^2 + v_N + v_E and variance
/// 4 (m_N^2 v_N + m_E^2 v_E) + 2 (v_N^2 + v_E^2) (Gaussian noise); the mean
/// over seeds has the variance of the sum over N^2. Allowed: 5 sd of that
/// (false failure < 1e-6 per check for a normal statistic; with 8 seeds the
/// chi-square-like tail is heavier, about 1e-4) plus a model term for what
/// the closed form neglects:
/// - tactical, navigation: Earth-rate couplings, O(Omega t cos(lat)/2) =
///   1.5 % of the amplitude at 600 s, i.e. 3 % of the square; 4 % allowed;
/// - consumer (0.1 deg/s gyro bias: the tilt is 0.15 rad at 60 s and 0.74 rad
///   at 300 s, the heading error 6 deg and 30 deg): the large-angle terms,
///   g sin(theta) for g theta (-theta^2/20 on the t^3-weighted error, 3.7 % of
///   the amplitude at 300 s) and the drive direction turning with the heading
///   error (about -phi^2/10, 2.7 %), 13 % of the square in all; allowed 3 % at
///   60 s and 15 % at 300 s; at 600 s (tilt 1.5 rad) the small-angle form
///   does not hold and only the order of magnitude is checked (within 2x).
#[test]
fn grades_grow_as_the_closed_form_predicts() {
    let rep = drift::compute(&args(&["consumer", "tactical", "navigation"], 8)).expect("drift runs");
    assert_eq!(rep.results.len(), 3);
    for g in &rep.results {
        assert_eq!(g.runs.len(), 8);
        for t in [60.0, 300.0, 600.0] {
            let i = g.index_at(t).expect("record time");
            let n = g.runs.len() as f64;
            let mse_sim = g.runs.iter().map(|r| r.horizontal_m[i].powi(2)).sum::<f64>() / n;
            let mse_pred = g.runs.iter().map(|r| r.predicted[i].mean_square()).sum::<f64>() / n;
            let var_sum: f64 = g
                .runs
                .iter()
                .map(|r| {
                    let p = &r.predicted[i];
                    4.0 * (p.mean_ne[0].powi(2) * p.var_ne[0] + p.mean_ne[1].powi(2) * p.var_ne[1]) + 2.0 * (p.var_ne[0].powi(2) + p.var_ne[1].powi(2))
                })
                .sum();
            let sd = var_sum.sqrt() / n;
            let model = match (g.grade.as_str(), t as u32) {
                ("consumer", 60) => 0.03,
                ("consumer", 300) => 0.15,
                ("consumer", _) => {
                    let ratio = mse_sim.sqrt() / mse_pred.sqrt();
                    assert!((0.5..2.0).contains(&ratio), "consumer at {t} s: RMS ratio {ratio}");
                    continue;
                }
                _ => 0.04,
            };
            let bound = 5.0 * sd + model * mse_pred;
            eprintln!("{} t={t}: MSE sim {mse_sim:.4e} pred {mse_pred:.4e} (ratio {:.4}), bound {bound:.3e}", g.grade, mse_sim / mse_pred);
            assert!((mse_sim - mse_pred).abs() < bound, "{} at {t} s: MSE {mse_sim:.4e} vs {mse_pred:.4e} (bound {bound:.3e})", g.grade);
        }
        // And the error grows: each recorded time exceeds the previous one on average.
        let means: Vec<f64> = (1..g.len()).map(|i| g.stats(i).mean).collect();
        assert!(means.windows(2).all(|w| w[1] > w[0]), "{}: not growing: {means:?}", g.grade);
    }
    // The grades are ordered at the end.
    let end: Vec<f64> = rep.results.iter().map(|g| g.stats(g.len() - 1).mean).collect();
    assert!(end[0] > 10.0 * end[1] && end[1] > 10.0 * end[2], "{end:?}");
}
