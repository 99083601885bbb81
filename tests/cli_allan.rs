//! `allan`: the fitted noise terms of a simulated 2 h static record against
//! the configured ones. Fixed seeds.

use ins_gps_sim::cli::allan;
use ins_gps_sim::cli::common::{text, CommonArgs};

fn preset_config(preset: &str, seed: u64) -> ins_gps_sim::config::SimConfig {
    let common = CommonArgs { imu_preset: Some(preset.into()), seed: Some(seed), ..Default::default() };
    common.config(&[], &[("scenario", text("stationary"))]).expect("preset config")
}

/// GIVEN the x500 IMU (Hybrid Navigation System Part 3's SDF block: white noise plus a Gauss-Markov
/// bias, tau = 400 s, on all six axes) at its 250 Hz, seed 7
/// WHEN a 2 h static record is analysed
/// THEN on every axis
/// - the fitted random walk N (slope -1/2 at tau = 1 s) is within 5 % of
///   stddev / sqrt(rate). Sampling: N is read off points with >= 50 degrees
///   of freedom, weighted towards the shortest tau where the relative sd is
///   below 0.1 % (rel_sigma of the fit, printed), so 5 % is > 50 sd;
/// - the bias-instability floor is within 15 % of the floor of the
///   configured noise's theoretical Allan deviation (the tolerance;
///   the floor is a minimum over correlated noisy points, with no simple
///   sampling law; at tau = 0.5 s a point has ~14 000 degrees of freedom,
///   rel sd 0.6 %);
/// - the rate random walk K read off the +1/2 region agrees with the same
///   fit applied to the noise-free theoretical curve (which includes the
///   method's own bias: a Gauss-Markov bias is a +1/2 slope only for
///   tau << tau_c) within 5 times the fit's relative sd (an upper bound for
///   correlated points, see `LineFit::rel_sigma`), and with the configured
///   dynamic_bias_stddev within 15 %.
#[test]
fn x500_terms_match_the_configuration() {
    let cfg = preset_config("x500", 7);
    assert_eq!(cfg.imu_rate_hz, 250.0);
    let rec = allan::static_record(&cfg, 7200.0, None).expect("record");
    assert_eq!(rec.len(), 1_800_001);
    let axes = allan::analyse(&rec, cfg.imu_rate_hz, 10, Some(&cfg.imu)).expect("analysis");
    for a in &axes {
        let e = a.expected.as_ref().expect("configured");
        let white = a.fit.white.expect("white-noise region");
        let rel_n = white.value / e.n - 1.0;
        let floor = a.fit.bias_instability.expect("floor");
        let (floor_theory, _) = e.floor.expect("theoretical floor");
        let rel_b = floor.adev_min / floor_theory - 1.0;
        let k = a.fit.rate_random_walk.expect("random-walk region");
        let k_theory = e.fit_of_curve.rate_random_walk.expect("theory random-walk region");
        let rel_k = k.value / k_theory.value - 1.0;
        let rel_k_cfg = k.value / e.k.expect("configured K") - 1.0;
        eprintln!(
            "{}: N {:+.4} (fit rel sd {:.1e}), B floor {:+.4}, K vs theory fit {:+.4} (rel sd {:.3}), K vs sb {:+.4}",
            a.name, rel_n, white.rel_sigma, rel_b, rel_k, k.rel_sigma, rel_k_cfg
        );
        assert!(rel_n.abs() < 0.05, "{}: N {} vs {}", a.name, white.value, e.n);
        assert!(rel_b.abs() < 0.15, "{}: floor {} vs {}", a.name, floor.adev_min, floor_theory);
        assert!(rel_k.abs() < 5.0 * k.rel_sigma, "{}: K {} vs theory fit {} (rel sd {})", a.name, k.value, k_theory.value, k.rel_sigma);
        assert!(rel_k_cfg.abs() < 0.15, "{}: K {} vs dynamic_bias_stddev {:?}", a.name, k.value, e.k);
    }
}

/// GIVEN the adis16495 preset (Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy Table 1: ARW 0.09 deg/sqrt(h),
/// VRW 0.008 m/s/sqrt(h)) at 250 Hz, seed 11, 2 h
/// THEN the fitted angle and velocity random walks, in datasheet units, are
/// within 5 % of the table's figures (bound as above).
#[test]
fn adis16495_random_walks_match_table_1() {
    let cfg = preset_config("adis16495", 11);
    let rec = allan::static_record(&cfg, 7200.0, None).expect("record");
    let axes = allan::analyse(&rec, cfg.imu_rate_hz, 10, Some(&cfg.imu)).expect("analysis");
    for a in &axes {
        let n = a.fit.white.expect("white region").value;
        let (ds, table) = if a.name.starts_with("gyro") {
            (ins_gps_sim::config::units::rad_per_s_per_sqrt_hz_to_deg_per_sqrt_h(n), 0.09)
        } else {
            (ins_gps_sim::config::units::m_per_s2_per_sqrt_hz_to_m_per_s_per_sqrt_h(n), 0.008)
        };
        assert!((ds / table - 1.0).abs() < 0.05, "{}: {ds} vs {table}", a.name);
    }
}
