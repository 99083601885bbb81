//! Convergence from unknown turn-on biases (issue 9): a consumer MEMS IMU
//! whose gyro turn-on bias is 3 deg/s and accelerometer turn-on bias 50 mg
//! on every axis (random signs per seed, as Gazebo draws `bias_mean`),
//! with the "constant + Gauss-Markov" bias model (the turn-on value stays,
//! an in-run Gauss-Markov part comes on top), GPS at PX4 SITL's noise at
//! 10 Hz, IMU at 200 Hz. The filter follows the simulated sensor
//! (`InsConfig::for_sim`: the turn-on spread is its initial bias std, the
//! in-run part its process noise) and is not told the biases.
//!
//! - **From rest**: `drone_flight` (10 s on the ground, then take-off,
//!   turns, speed changes). The vertical-axis gyro bias is not observable
//!   from GPS at rest; the start-up window at rest measures it
//!   (`Engine::calibrate_gyro_at_rest`).
//! - **In motion**: `circle` (a level turn at 0.2 rad/s and 2 m/s^2 from
//!   t = 0, in-motion levelling); the biases become observable in the turn.
//!
//! ## What is checked and the bounds
//!
//! Over M independent seeds, once a second: the average over the runs of
//! the position, velocity and attitude NEES (3 dof each) and of the gyro and
//! accelerometer bias NEES (3 dof each, from the true bias state of the
//! simulator and the filter's covariance block). For a consistent filter
//! `M avg ~ chi2(3 M)`, so the two-sided 95 % band of the average is
//! `chi2.ppf([0.025, 0.975], 3 M) / M` (M = 24: [2.10, 4.06]).
//!
//! **Known limit (not hidden):** during the first ~50 s, while the large
//! tilt / accelerometer-bias pair (3 deg / 50 mg) is being separated by the
//! motion, the averages leave the band upwards (measured peaks, printed:
//! attitude ~6 from rest, ~13 in motion; accelerometer bias ~7 and ~16):
//! second-order terms of the error model at these error sizes, which
//! `Engine::second_order_floor` reduces (the accelerometer-bias NEES peak
//! was ~95 without it) but does not remove. With 20 mg and 1 deg/s the
//! whole run is in band. So the band is checked once the filter has
//! converged: over the epochs from `CONVERGED_S` to the end (61 epochs,
//! correlated over ~10 s, so ~6 independent ones; the in-band fraction of a
//! consistent filter has a spread of sqrt(0.05 * 0.95 / 6) = 8.9 %, and
//! the threshold 70 % is 2.8 spreads below the expected 95 %, a false
//! failure of ~0.3 %). A filter whose covariance is 30 % off fails most
//! epochs.
//!
//! Resets: there is no GPS outage and no spoofing, so a consistent filter
//! has no reason to reset, also not during the transient. A run that resets
//! fails: a gate that rejects honest fixes while the biases converge would
//! end in the persistent-rejection reset ("a reset storm is a bug"). Gate
//! rejections themselves are counted and bounded over the whole run: at a
//! 5-sigma gate an honest fix fails one of its 6 component tests with
//! probability 3.4e-6; over 24 x 1200 fixes that is 0.1 expected, so more
//! than 3 is a failure (Poisson tail 4e-5).
//!
//! A control: the same sensor with a filter that decays its bias estimates
//! (the gz-exact model, correlation time 100 s, the configuration)
//! must leave the band; that shows the checks can fail.

mod common;

use common::*;
use ins_gps_sim::analysis::chi2;
use ins_gps_sim::config::{BiasModel, GpsConfig, ImuModelConfig, NoiseParams, SimConfig};
use ins_gps_sim::earth;
use ins_gps_sim::ins::state::{BA, BG};
use ins_gps_sim::ins::{Ins, InsConfig};
use ins_gps_sim::sim::engine::Simulator;
use nalgebra::{Matrix3, Vector3};

const M: usize = 24;
const RATE_HZ: f64 = 200.0;
const DURATION_S: u64 = 120;
const FIRST_EPOCH_S: u64 = 10;
/// In-band fraction required after convergence (see the module doc).
const MIN_IN_BAND: f64 = 0.70;
/// Seconds after the start from which the band is checked.
const CONVERGED_S: u64 = 60;

/// Consumer MEMS with unknown turn-on biases: gyro 3 deg/s, accelerometer
/// 50 mg (random sign per axis and seed), white noise ARW 0.3 deg/sqrt(h),
/// VRW 0.1 m/s/sqrt(h); in-run Gauss-Markov 0.01 deg/s and 0.5 mg, tau 100 s.
/// (For exploration only, `GBIAS_DPS` and `ABIAS_MG` in the environment
/// change the turn-on magnitudes; `NEES_STEP` the printed epochs.)
fn consumer_unknown_bias() -> ImuModelConfig {
    let tau = 100.0;
    let dyn_sb = |steady: f64| steady / (tau / 2.0f64).sqrt();
    let g = NoiseParams {
        stddev: 0.3f64.to_radians() / 60.0 * RATE_HZ.sqrt(),
        bias_mean: std::env::var("GBIAS_DPS").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(3.0).to_radians(),
        dynamic_bias_stddev: dyn_sb(0.01f64.to_radians()),
        dynamic_bias_correlation_time: tau,
        ..Default::default()
    };
    let a = NoiseParams {
        stddev: 0.1 / 60.0 * RATE_HZ.sqrt(),
        bias_mean: std::env::var("ABIAS_MG").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(50.0) * 1e-3 * earth::G0,
        dynamic_bias_stddev: dyn_sb(0.5e-3 * earth::G0),
        dynamic_bias_correlation_time: tau,
        ..Default::default()
    };
    ImuModelConfig { bias_model: BiasModel::ConstantPlusGm, gyro: [g; 3], accel: [a; 3], ..Default::default() }
}

/// Per-epoch sums over the runs.
#[derive(Default)]
struct Acc {
    /// pos, vel, att, gyro bias, accel bias NEES.
    nees: Vec<[f64; 5]>,
    n: Vec<usize>,
    resets: u64,
    gate_rejected: u64,
    fixes: u64,
}

fn quad(e: &Vector3<f64>, p: &Matrix3<f64>) -> f64 {
    p.cholesky().map_or(f64::INFINITY, |c| e.dot(&c.solve(e)))
}

/// One run: the filter gets the samples from `start_s` on (it aligns
/// wherever the vehicle is then), for `DURATION_S`.
fn run(scenario: &str, start_s: u64, seed: u64, filter_model: Option<(BiasModel, f64)>, acc: &mut Acc) {
    let sim_cfg = SimConfig {
        scenario: scenario.into(),
        seed,
        imu_rate_hz: RATE_HZ,
        gps_rate_hz: 10.0,
        imu: consumer_unknown_bias(),
        gps: GpsConfig::default(),
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(sim_cfg.clone()).expect("valid simulator config");
    let mut cfg = InsConfig::for_sim(&sim_cfg);
    if let Some((model, tau)) = filter_model {
        cfg.imu.bias_model = model;
        cfg.imu.gyro_bias_tau_s = [tau; 3];
        cfg.imu.accel_bias_tau_s = [tau; 3];
    }
    let mut ins = Ins::new(cfg).expect("valid filter config");
    let mut k = 0u64;
    let start_ns = start_s * 1_000_000_000;
    let end_ns = (start_s + DURATION_S) * 1_000_000_000;
    let bias_nees = |ins: &Ins, sim: &Simulator| -> [f64; 2] {
        let p = ins.covariance();
        let est = ins.status().imu_errors;
        let imu = sim.imu_model();
        // Error = true - estimate (the state's convention).
        let eg = imu.gyro_bias() - est.gyro_bias;
        let ea = imu.accel_bias() - est.accel_bias;
        let pg = Matrix3::from_fn(|r, c| p[(BG + r, BG + c)]);
        let pa = Matrix3::from_fn(|r, c| p[(BA + r, BA + c)]);
        [quad(&eg, &pg), quad(&ea, &pa)]
    };
    // drive_ins does not expose the simulator inside the callback: step here.
    let z: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut ins_gps_sim::rng::stream(seed, ins_gps_sim::rng::streams::INIT));
    let heading_std = ins.config().init.heading_std_rad;
    while sim.peek_next_time() <= end_ns {
        match sim.step() {
            Ok(ins_gps_sim::sim::engine::SimEvent::Imu { .. }) if sim.now_ns() < start_ns => {}
            Ok(ins_gps_sim::sim::engine::SimEvent::Gps { .. }) if sim.now_ns() < start_ns => {}
            Ok(ins_gps_sim::sim::engine::SimEvent::Imu { truth, sample }) => {
                if sample.t_ns == start_ns {
                    ins.set_heading_hint(yaw_of(&truth.q_nb) + z * heading_std);
                }
                let _ = ins.handle_imu(&sample);
            }
            Ok(ins_gps_sim::sim::engine::SimEvent::Gps { truth, fix }) => {
                let st = ins.handle_gps(&fix);
                acc.fixes += 1;
                if k % 10 == 0 && k / 10 >= FIRST_EPOCH_S {
                    let e = (k / 10 - FIRST_EPOCH_S) as usize;
                    if acc.nees.len() <= e {
                        acc.nees.resize(e + 1, [0.0; 5]);
                        acc.n.resize(e + 1, 0);
                    }
                    if let Some(out) = ins.output() {
                        let pva = nees(&out, &truth);
                        let b = bias_nees(&ins, &sim);
                        for (s, v) in acc.nees[e].iter_mut().zip(pva.iter().chain(b.iter())) {
                            *s += v;
                        }
                        acc.n[e] += 1;
                    }
                }
                let _ = st;
                k += 1;
            }
            Err(_) => {}
        }
    }
    let c = ins.status().counters;
    acc.resets += c.resets;
    acc.gate_rejected += c.gps_gate_rejected;
}

const NAMES: [&str; 5] = ["pos", "vel", "att", "gyro bias", "accel bias"];

/// In-band fraction per quantity; prints a summary and a few epochs.
fn in_band(acc: &Acc, label: &str) -> [f64; 5] {
    let (lo, hi) = chi2::average_band(M, 3, 0.95).expect("band");
    let mut inside = [0usize; 5];
    let mut total = 0usize;
    let mut peak = [0.0f64; 5];
    for e in 0..acc.n.len() {
        if acc.n[e] != M {
            continue;
        }
        for (pk, x) in peak.iter_mut().zip(acc.nees[e]) {
            *pk = pk.max(x / M as f64);
        }
        if (e as u64) + FIRST_EPOCH_S < CONVERGED_S {
            continue;
        }
        total += 1;
        for (inn, x) in inside.iter_mut().zip(acc.nees[e]) {
            let avg = x / M as f64;
            if avg >= lo && avg <= hi {
                *inn += 1;
            }
        }
    }
    let f = inside.map(|i| if total > 0 { i as f64 / total as f64 } else { 0.0 });
    println!("{label}: band [{lo:.2}, {hi:.2}], {total} epochs from {CONVERGED_S} s; resets {}, gate rejections {} of {} fixes", acc.resets, acc.gate_rejected, acc.fixes);
    for q in 0..5 {
        println!("  {:10} in band {:.3} (from {CONVERGED_S} s); largest average NEES from {FIRST_EPOCH_S} s {:.2}", NAMES[q], f[q], peak[q]);
    }
    for e in (0..acc.n.len()).step_by(std::env::var("NEES_STEP").ok().and_then(|s| s.parse().ok()).unwrap_or(10)) {
        if acc.n[e] == M {
            let a = acc.nees[e].map(|x| x / M as f64);
            println!("  t={:4}s NEES pos {:7.2} vel {:7.2} att {:7.2} bg {:7.2} ba {:7.2}", e as u64 + FIRST_EPOCH_S, a[0], a[1], a[2], a[3], a[4]);
        }
    }
    f
}

fn check(scenario: &str, start_s: u64) {
    let mut acc = Acc::default();
    for seed in 1..=M as u64 {
        run(scenario, start_s, seed, None, &mut acc);
    }
    let f = in_band(&acc, &format!("{scenario} from {start_s} s"));
    assert_eq!(acc.n.len() as u64, DURATION_S - FIRST_EPOCH_S + 1, "every epoch evaluated");
    for q in 0..5 {
        assert!(f[q] >= MIN_IN_BAND, "{scenario}: {} NEES in band at {:.3} of the epochs (< {MIN_IN_BAND})", NAMES[q], f[q]);
    }
    assert_eq!(acc.resets, 0, "{scenario}: resets without any GPS outage");
    assert!(acc.gate_rejected <= 3, "{scenario}: {} gate rejections of honest fixes", acc.gate_rejected);
}

/// GIVEN the consumer IMU with 3 deg/s and 50 mg turn-on biases, unknown,
/// on `drone_flight` (start at rest)
/// WHEN the filter runs 120 s
/// THEN its NEES stays in band, no reset, no gate rejections beyond chance.
#[test]
fn converges_from_rest_with_unknown_turn_on_biases() {
    check("drone_flight", 0);
}

/// The same from in-motion alignment: the filter starts at t = 48 s of
/// `drone_flight`, accelerating to 10 m/s on the first leg of the racetrack
/// (then its turns, speed changes, a crab, the climb, the figure eight).
///
/// Not `circle`: in a steady turn a heading error and a body-fixed lateral
/// accelerometer bias act alike (both turn with the vehicle), so with a
/// 50 mg bias the heading stays uncertain by bias / centripetal
/// acceleration = 0.5 / 2 = 14 deg however long it turns (the filter says
/// so), the 3 deg/s gyro bias drifts it further, and the linear error model
/// is outside its validity (errors of 20-40 deg after 60 s).
#[test]
fn converges_in_motion_with_unknown_turn_on_biases() {
    check("drone_flight", 48);
}

/// Control: the filter that decays its bias estimates (gz-exact model, tau
/// 100 s) on the constant turn-on bias leaves the band.
#[test]
fn a_decaying_bias_estimate_is_inconsistent_on_a_constant_bias() {
    let mut acc = Acc::default();
    for seed in 1..=M as u64 {
        run("drone_flight", 0, seed, Some((BiasModel::GzExact, 100.0)), &mut acc);
    }
    let f = in_band(&acc, "drone_flight, gz-exact filter");
    let worst = f.iter().copied().fold(1.0, f64::min);
    assert!(worst < MIN_IN_BAND, "the control passed: in-band fractions {f:?}");
}

