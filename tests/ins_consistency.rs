//! Filter consistency over Monte Carlo runs of the real simulator.
//!
//! GIVEN M = 30 seeds of the `drone_flight` scenario through the simulator
//! (Gazebo-SDF noisy tactical-grade IMU with turn-on and Gauss-Markov biases
//! at 250 Hz, white-noise GPS at PX4 SITL's levels at 10 Hz; variants: the
//! x500 default IMU (also with the denial), 21 states with scale-factor
//! errors, decimated covariance propagation), each with a filter that assumes the simulated
//! IMU (`InsConfig::for_sim`) and a heading hint = truth + N(0, 2 deg)
//! WHEN the filter runs for 600 s (the 360 s script and 240 s of loiter),
//! with and without a 60 s GPS denial (120-180 s)
//! THEN at >= 90 % of the 1 s epochs the average over the M runs of the
//! position, velocity and attitude NEES (3 dof each) lies in its 95 %
//! chi-square band, and likewise the average GPS position NIS (3 dof) at the
//! epochs where it was fused.
//!
//! ## The bands
//!
//! For a consistent filter each run's k-dof NEES is chi2(k); the M runs are
//! independent, so `M * avg ~ chi2(M k)` and the two-sided 95 % band of the
//! average is `chi2.ppf([0.025, 0.975], M k) / M` (Bar-Shalom, Li and
//! Kirubarajan 2001, sec. 5.4.2). With M = 30, k = 3: M k = 90 dof, band
//! [2.19, 3.94]. The quantiles are the crate's exact ones
//! ([`ins_gps_sim::analysis::chi2::average_band`]: bisection on the
//! regularised incomplete gamma function, as `montecarlo` prints them). For
//! the NIS, M is the number of runs that fused at that epoch.
//!
//! Epochs are evaluated once per second, right after the GPS epoch, starting
//! 10 s after start (a first transient while the heading converges is not
//! excluded otherwise). At a consistent filter each epoch falls outside the
//! band with probability 5 %, so the expected in-band fraction is 95 %.
//! Epochs are correlated (an excursion lasts ~10 s), so of the 590 epochs
//! only some 60 are effectively independent: the in-band fraction then has a
//! spread of about sqrt(0.05 * 0.95 / 60) = 2.8 %, and the 90 % threshold is
//! 1.8 of those below the expectation. An inconsistent filter (covariance
//! 30 % too small or too large) shifts the average out of the band at most
//! epochs and fails clearly. The mean NEES over all epochs is printed.

mod common;

use common::*;
use ins_gps_sim::analysis::chi2;
use ins_gps_sim::config::{GpsConfig, JamMode, JamWindow, SimConfig, TriadErrors};
use ins_gps_sim::ins::{Ins, InsConfig, StateSet};
use ins_gps_sim::rng;
use ins_gps_sim::sim::engine::Simulator;
use rand_distr::{Distribution, StandardNormal};

const M: usize = 30;
const DURATION_S: f64 = 600.0;
const FIRST_EPOCH_S: u64 = 10;

#[derive(Default, Clone)]
struct Epochs {
    /// Per epoch: sums of NEES (pos, vel, att) and their count.
    nees: Vec<[f64; 3]>,
    n: Vec<usize>,
    /// Per epoch: sum of the position NIS and count of runs that fused.
    nis: Vec<f64>,
    n_nis: Vec<usize>,
}

#[derive(Clone, Copy, PartialEq)]
enum Case {
    Plain,
    Jammed,
    /// 21 states, the IMU with scale-factor errors drawn per seed (sd 2e-3).
    ScaleFactors21,
    /// Covariance propagated every 20 ms (5 IMU samples) with `I + sum F dt`.
    CovDecimated,
    /// The node's default IMU: the x500 SDF block of Hybrid Navigation System Part 3 (`presets::X500_IMU`).
    X500,
    /// The x500 IMU with the 60 s GPS denial.
    X500Jammed,
}

fn run(seed: u64, case: Case, duration_s: f64, acc: &mut Epochs) {
    let x500 = matches!(case, Case::X500 | Case::X500Jammed);
    let mut imu = if x500 { SimConfig::default().imu } else { tactical_imu(250.0) };
    if case == Case::ScaleFactors21 {
        let mut r = rng::stream(seed, 200);
        let mut d = || -> f64 {
            let z: f64 = StandardNormal.sample(&mut r);
            2e-3 * z
        };
        imu.gyro_errors = TriadErrors { scale_factor: [d(), d(), d()], ..Default::default() };
        imu.accel_errors = TriadErrors { scale_factor: [d(), d(), d()], ..Default::default() };
    }
    let sim_cfg = SimConfig {
        scenario: "drone_flight".into(),
        seed,
        imu_rate_hz: 250.0,
        gps_rate_hz: 10.0,
        imu,
        gps: GpsConfig::default(),
        jam_windows: if matches!(case, Case::Jammed | Case::X500Jammed) { vec![JamWindow { start_s: 120.0, end_s: 180.0, mode: JamMode::Denied }] } else { vec![] },
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(sim_cfg.clone()).expect("valid simulator config");
    let mut cfg = InsConfig::for_sim(&sim_cfg);
    if case == Case::CovDecimated {
        cfg.cov_predict_period_s = 0.02;
    }
    if case == Case::ScaleFactors21 {
        cfg.states = StateSet::TwentyOne;
        cfg.imu.gyro_scale_init_std = [2e-3; 3];
        cfg.imu.accel_scale_init_std = [2e-3; 3];
    }
    let mut ins = Ins::new(cfg).expect("valid filter config");
    let mut gps_k = 0u64;
    drive_ins(&mut sim, &mut ins, seed, (duration_s * 1e9) as u64, |ins, truth, st| {
        if gps_k % 10 == 0 && gps_k / 10 >= FIRST_EPOCH_S {
            let e = (gps_k / 10 - FIRST_EPOCH_S) as usize;
            if acc.nees.len() <= e {
                acc.nees.resize(e + 1, [0.0; 3]);
                acc.n.resize(e + 1, 0);
                acc.nis.resize(e + 1, 0.0);
                acc.n_nis.resize(e + 1, 0);
            }
            if let Some(out) = ins.output() {
                for (sum, v) in acc.nees[e].iter_mut().zip(nees(&out, truth)) {
                    *sum += v;
                }
                acc.n[e] += 1;
            }
            if let Some(nis) = st.nis_pos {
                acc.nis[e] += nis;
                acc.n_nis[e] += 1;
            }
        }
        gps_k += 1;
        true
    });
}

/// Fraction of epochs whose average lies in the 95 % band, per quantity
/// (pos, vel, att NEES; position NIS), with a printed summary.
fn in_band_fractions(acc: &Epochs, label: &str) -> [f64; 4] {
    let band = |m: usize| chi2::average_band(m, 3, 0.95).expect("m >= 1 run");
    let mut inside = [0usize; 4];
    let mut total = [0usize; 4];
    for e in 0..acc.n.len() {
        if acc.n[e] == M {
            let (lo, hi) = band(M);
            for k in 0..3 {
                let avg = acc.nees[e][k] / M as f64;
                total[k] += 1;
                if avg >= lo && avg <= hi {
                    inside[k] += 1;
                }
            }
        }
        if acc.n_nis[e] >= M / 2 {
            let (lo, hi) = band(acc.n_nis[e]);
            let avg = acc.nis[e] / acc.n_nis[e] as f64;
            total[3] += 1;
            if avg >= lo && avg <= hi {
                inside[3] += 1;
            }
        }
    }
    let f = |k: usize| if total[k] > 0 { inside[k] as f64 / total[k] as f64 } else { 0.0 };
    let mean = |k: usize| {
        let (s, n) = (0..acc.n.len()).filter(|&e| acc.n[e] == M).fold((0.0, 0), |(s, n), e| (s + acc.nees[e][k] / M as f64, n + 1));
        s / n as f64
    };
    println!(
        "{label}: in band pos {:.3} vel {:.3} att {:.3} NIS {:.3} ({} NEES epochs, {} NIS epochs); mean NEES {:.2} {:.2} {:.2}; band(90 dof) {:?}",
        f(0),
        f(1),
        f(2),
        f(3),
        total[0],
        total[3],
        mean(0),
        mean(1),
        mean(2),
        band(M)
    );
    for e in (0..acc.n.len()).step_by(20) {
        if acc.n[e] == M {
            let nis = if acc.n_nis[e] > 0 { acc.nis[e] / acc.n_nis[e] as f64 } else { f64::NAN };
            println!(
                "  t={:4}s NEES {:6.2} {:6.2} {:6.2} NIS {:6.2}",
                e as u64 + FIRST_EPOCH_S,
                acc.nees[e][0] / M as f64,
                acc.nees[e][1] / M as f64,
                acc.nees[e][2] / M as f64,
                nis
            );
        }
    }
    [f(0), f(1), f(2), f(3)]
}

#[test]
fn chi2_quantiles_are_accurate() {
    // Reference values (scipy.stats.chi2.ppf): 90 dof 65.6466 / 118.1359, 45 dof 28.3662 / 65.4102.
    for &(p, k, q) in &[(0.025, 90.0, 65.6466), (0.975, 90.0, 118.1359), (0.025, 45.0, 28.3662), (0.975, 45.0, 65.4102)] {
        let got = chi2::quantile(p, k);
        assert!((got - q).abs() < 1e-4, "chi2({p}, {k}) = {got}, expected {q}");
    }
    assert!((chi2::normal_quantile(0.975) - 1.959964).abs() < 1e-6);
}

fn check(case: Case, duration_s: f64) {
    let mut acc = Epochs::default();
    for seed in 1..=M as u64 {
        run(seed, case, duration_s, &mut acc);
    }
    let label = match case {
        Case::Plain => "without jamming",
        Case::Jammed => "with 60 s denial",
        Case::ScaleFactors21 => "21 states, scale-factor errors",
        Case::CovDecimated => "covariance every 20 ms",
        Case::X500 => "x500 SDF IMU (node default)",
        Case::X500Jammed => "x500 SDF IMU with 60 s denial",
    };
    let f = in_band_fractions(&acc, label);
    let names = ["position NEES", "velocity NEES", "attitude NEES", "GPS position NIS"];
    for k in 0..4 {
        assert!(f[k] >= 0.9, "{label}: {} in its 95 % band at only {:.1} % of epochs", names[k], 100.0 * f[k]);
    }
}

#[test]
fn consistent_without_jamming() {
    check(Case::Plain, DURATION_S);
}

#[test]
fn consistent_with_60s_denial() {
    check(Case::Jammed, DURATION_S);
}

/// The 21-state filter on an IMU whose scale factors are wrong by N(0, 2e-3)
/// per axis and seed (the filter is told that spread).
#[test]
fn consistent_21_states_with_scale_factor_errors() {
    check(Case::ScaleFactors21, DURATION_S);
}

/// The throughput option of the offline tools: covariance propagated once per
/// 20 ms from the accumulated transition matrix.
#[test]
fn consistent_with_decimated_covariance_propagation() {
    check(Case::CovDecimated, DURATION_S);
}

/// The node's default IMU (x500 SDF noise of Hybrid Navigation System Part 3: dynamic bias only).
#[test]
fn consistent_with_the_default_x500_imu() {
    check(Case::X500, DURATION_S);
}

/// The node's default IMU through the 60 s denial (the filter must be neither
/// optimistic nor conservative while dead reckoning on it).
#[test]
fn consistent_with_the_default_x500_imu_and_60s_denial() {
    check(Case::X500Jammed, DURATION_S);
}

/// Average position NEES over `seeds` at the end of a 60 s GPS denial
/// (60-120 s of `drone_flight`, x500 IMU at 250 Hz), with the filter
/// configured through the node's settings (`SimConfig::ins`, `InsConfig::for_sim`).
fn nees_at_end_of_denial(imu_spec: &str, seeds: std::ops::RangeInclusive<u64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for seed in seeds {
        let mut sim_cfg = SimConfig {
            scenario: "drone_flight".into(),
            seed,
            jam_windows: vec![JamWindow { start_s: 60.0, end_s: 120.0, mode: JamMode::Denied }],
            ..SimConfig::default()
        };
        sim_cfg.ins.imu_spec = imu_spec.into();
        let mut sim = Simulator::new(sim_cfg.clone()).expect("valid simulator config");
        let cfg = InsConfig::try_for_sim(&sim_cfg).expect("the spec resolves");
        let mut ins = Ins::new(cfg).expect("valid filter config");
        let last = drive_ins(&mut sim, &mut ins, seed, 119_900_000_000, |_, _, _| true);
        if let (Some(out), Some(t)) = (ins.output(), last) {
            sum += nees(&out, &t)[0];
            n += 1;
        }
    }
    assert!(n > 0);
    sum / n as f64
}

/// GIVEN the simulated x500 IMU and a filter told (`ins.imu_spec =
/// navigation`) that it has a navigation-grade IMU, M = 10 seeds
/// WHEN GPS is denied for 60 s
/// THEN the average position NEES at the end of the denial is far above its
/// 95 % chi-square band (the filter is over-confident: its covariance grows
/// with the assumed 0.005 mg bias while the x500's ~0.07 mg bias acts);
/// AND the same runs with `ins.imu_spec = sim` stay below the band's upper
/// 99.9 % point (the control: it is the belief, not the scenario).
///
/// Band: M runs of a consistent 3-dof NEES give `M avg ~ chi2(3M)`, so the
/// upper 97.5 % point of the average is `chi2.ppf(0.975, 30) / 10` = 4.70 and
/// the 99.9 % point 5.97 (`analysis::chi2::quantile`). The
/// over-confident filter must exceed 3x the 97.5 % point; the control, which
/// is consistent by the tests above, exceeds the 99.9 % point with
/// probability 1e-3.
#[test]
fn a_filter_that_believes_a_better_imu_is_over_confident() {
    const RUNS: u64 = 10;
    let dof = 3.0 * RUNS as f64;
    let hi_975 = chi2::quantile(0.975, dof) / RUNS as f64;
    let hi_999 = chi2::quantile(0.999, dof) / RUNS as f64;
    let believes_better = nees_at_end_of_denial("navigation", 1..=RUNS);
    let honest = nees_at_end_of_denial("sim", 1..=RUNS);
    println!("position NEES at the end of a 60 s denial: filter assumes navigation grade {believes_better:.1}, assumes the simulated x500 {honest:.2}; band upper 97.5 % {hi_975:.2}, 99.9 % {hi_999:.2}");
    assert!(believes_better > 3.0 * hi_975, "over-confident filter NEES {believes_better} not above 3 x {hi_975}");
    assert!(honest < hi_999, "control NEES {honest} above {hi_999}");
}
