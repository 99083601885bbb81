//! In-motion levelling (issue 3: "Initialisation: from the first good GPS fix
//! with attitude from a coarse alignment ... with initial covariances that say
//! so") on the `circle` scenario, which starts in a level right turn of
//! 2 m/s^2 (bank 11.5 deg, 0.2 rad/s). Levelling that assumes an unaccelerated
//! vehicle is off by the bank there while claiming ~0.05 deg.

mod common;

use common::*;
use ins_gps_sim::analysis::chi2;
use ins_gps_sim::config::{GpsConfig, SimConfig};
use ins_gps_sim::ins::{Ins, InsConfig};
use ins_gps_sim::sim::engine::Simulator;
use ins_gps_sim::sim::trajectory::{self, DEFAULT_ORIGIN};

/// GIVEN the circle with an error-free IMU at 250 Hz and error-free GPS at
/// 10 Hz (reported sigmas tiny; the filter's floors apply), the heading hint
/// exact at t = 0
/// WHEN the filter initialises (at the first fix after the 1 s window)
/// THEN the tilt error is inside the claimed 3 sigma and below 0.05 deg,
/// and the heading error below 0.05 deg although the vehicle turned 11.5 deg
/// between the hint and the start.
///
/// Error budget of the exact-data case: the GPS slope weights the window's
/// acceleration with the least-squares kernel (parabolic), the specific force
/// uniformly; for `a(t) = a0 + a2 t^2` they differ by `a2 T^2 / 30`, with
/// `a2 = w^2 |a| / 2 = 0.04` m/s^4: 1.3e-3 m/s^2 = 0.008 deg of tilt. The
/// gyro and accelerometer integration of exact samples at 250 Hz adds less
/// (second-order trapezoid, rotation 0.2 rad/s). 0.05 deg is 6 times that.
#[test]
fn error_free_circle_levels_to_the_truth_within_the_claimed_sigma() {
    let mut truth = trajectory::scenario("circle", DEFAULT_ORIGIN).expect("built-in scenario");
    let mut ins = Ins::new(InsConfig::default()).expect("valid config");
    let mut gps = WhiteGps::new(1);
    gps.pos_std = nalgebra::Vector3::repeat(1e-9);
    gps.vel_std = nalgebra::Vector3::repeat(1e-9);
    ins.set_heading_hint(yaw_of(&truth.state_at(0).q_nb));
    let mut checked = false;
    for k in 0..1000u64 {
        let t = truth.state_at(k * 4_000_000);
        let _ = ins.handle_imu(&perfect_imu(&t));
        if k % 25 == 0 {
            let was = ins.is_initialised();
            ins.handle_gps(&gps.fix(&t));
            if !was && ins.is_initialised() {
                let out = ins.output().expect("initialised");
                let e = errors(&out.nav, &t)[2];
                let sd = out.std_pos_vel_att()[2];
                println!("t = {} s: attitude error {:.4?} deg, claimed sd {:.4?} deg", t.t_ns as f64 * 1e-9, e.map(f64::to_degrees), sd.map(f64::to_degrees));
                for i in 0..3 {
                    assert!(e[i].abs() <= 3.0 * sd[i], "axis {i}: error {} outside 3 sigma {}", e[i], 3.0 * sd[i]);
                }
                assert!(e.xy().norm() < 0.05f64.to_radians(), "tilt error {} deg", e.xy().norm().to_degrees());
                assert!(e.z.abs() < 0.05f64.to_radians(), "heading error {} deg", e.z.to_degrees());
                checked = true;
            }
        }
    }
    assert!(checked, "the filter never initialised");
}

/// One circle run through the simulator (x500 default IMU, PX4 SITL GPS
/// noise), heading hint = truth at t = 0 + N(0, heading_std); calls `each`
/// after every GPS epoch with the filter and the truth.
fn run_circle(seed: u64, end_s: f64, mut each: impl FnMut(&Ins, &ins_gps_sim::types::TruthState, Option<f64>) -> bool) {
    let sim_cfg = SimConfig { scenario: "circle".into(), seed, imu_rate_hz: 250.0, gps_rate_hz: 10.0, gps: GpsConfig::default(), ..SimConfig::default() };
    let mut sim = Simulator::new(sim_cfg.clone()).expect("valid simulator config");
    let cfg = InsConfig::for_sim(&sim_cfg);
    let mut ins = Ins::new(cfg).expect("valid filter config");
    drive_ins(&mut sim, &mut ins, seed, (end_s * 1e9) as u64, |ins, truth, st| each(ins, truth, st.nis_pos));
}

/// GIVEN M = 200 seeds of the circle through the simulator
/// WHEN the filter initialises
/// THEN the average over the runs of the initial attitude NEES (3 dof, full
/// covariance, right at initialisation) lies in its two-sided 99.9 % band.
///
/// Band: each run's NEES is chi2(3) for a consistent initial covariance, the
/// runs are independent, so `M avg ~ chi2(3 M)`: band `chi2.ppf([0.0005,
/// 0.9995], 600) / 200` = [2.44, 3.61]; a consistent filter fails with
/// probability 1e-3. Before in-motion levelling the average was ~1e7.
#[test]
fn initial_attitude_covariance_is_consistent_in_a_turn() {
    const M: usize = 200;
    let mut sum = 0.0;
    let mut n = 0usize;
    for seed in 1..=M as u64 {
        let mut was = false;
        run_circle(seed, 5.0, |ins, truth, _| {
            if !was && ins.is_initialised() {
                let out = ins.output().expect("initialised");
                sum += nees(&out, truth)[2];
                n += 1;
                return false;
            }
            was = ins.is_initialised();
            true
        });
    }
    assert_eq!(n, M, "every run initialises within 5 s");
    let avg = sum / M as f64;
    let (lo, hi) = chi2::average_band(M, 3, 0.999).expect("band");
    println!("initial attitude NEES: average {avg:.3} over {M} runs, 99.9 % band [{lo:.3}, {hi:.3}]");
    assert!(avg >= lo && avg <= hi, "initial attitude NEES average {avg} outside [{lo}, {hi}]");
}

/// GIVEN M = 30 seeds of the circle through the simulator
/// WHEN the filter runs for 180 s
/// THEN at >= 80 % of the 1 s epochs from t = 1 s (the initialisation
/// transient included) the average over the runs of the position, velocity
/// and attitude NEES lies in its 95 % band, and the GPS position NIS too.
///
/// Bands as in `tests/ins_consistency.rs`: `chi2.ppf([0.025, 0.975], 3 M) / M`
/// (for the NIS, M = the runs that fused at that epoch, at least M / 2). At a
/// consistent filter each epoch is outside with probability 5 %; epochs are
/// correlated over ~10 s, so the 180 epochs are ~18 independent ones and the
/// in-band fraction has a spread of sqrt(0.05 * 0.95 / 18) = 5.1 %: 80 % is
/// 2.9 spreads below the expected 95 % (false failure ~0.2 %). Without
/// in-motion levelling the attitude NEES was outside at 100 % of the epochs
/// of the first minute (average ~1e7).
#[test]
fn consistent_on_the_circle_from_the_start() {
    const M: usize = 30;
    const END_S: u64 = 180;
    let mut nees_sum = vec![[0.0f64; 3]; END_S as usize + 1];
    let mut nees_n = vec![0usize; END_S as usize + 1];
    let mut nis_sum = vec![0.0f64; END_S as usize + 1];
    let mut nis_n = vec![0usize; END_S as usize + 1];
    for seed in 1..=M as u64 {
        let mut k = 0u64;
        run_circle(seed, END_S as f64, |ins, truth, nis| {
            if k % 10 == 0 && k >= 10 {
                let e = (k / 10) as usize;
                if let Some(out) = ins.output() {
                    for (s, v) in nees_sum[e].iter_mut().zip(nees(&out, truth)) {
                        *s += v;
                    }
                    nees_n[e] += 1;
                }
                if let Some(x) = nis {
                    nis_sum[e] += x;
                    nis_n[e] += 1;
                }
            }
            k += 1;
            true
        });
    }
    let (lo, hi) = chi2::average_band(M, 3, 0.95).expect("band");
    let mut inside = [0usize; 4];
    let mut total = [0usize; 4];
    let mut mean = [0.0f64; 3];
    for e in 1..=END_S as usize {
        if nees_n[e] == M {
            for q in 0..3 {
                let avg = nees_sum[e][q] / M as f64;
                mean[q] += avg;
                total[q] += 1;
                inside[q] += (avg >= lo && avg <= hi) as usize;
            }
        }
        if nis_n[e] >= M / 2 {
            let (l, h) = chi2::average_band(nis_n[e], 3, 0.95).expect("band");
            let avg = nis_sum[e] / nis_n[e] as f64;
            total[3] += 1;
            inside[3] += (avg >= l && avg <= h) as usize;
        }
    }
    let frac: Vec<f64> = (0..4).map(|q| inside[q] as f64 / total[q].max(1) as f64).collect();
    println!(
        "circle, {M} runs, {END_S} s: in band pos {:.3} vel {:.3} att {:.3} NIS {:.3} ({} / {} epochs); mean NEES {:.2} {:.2} {:.2}",
        frac[0],
        frac[1],
        frac[2],
        frac[3],
        total[0],
        total[3],
        mean[0] / total[0].max(1) as f64,
        mean[1] / total[1].max(1) as f64,
        mean[2] / total[2].max(1) as f64
    );
    assert!(total[0] as u64 >= END_S - 2, "every run has a solution from ~1 s on ({} epochs)", total[0]);
    let names = ["position NEES", "velocity NEES", "attitude NEES", "GPS position NIS"];
    for q in 0..4 {
        assert!(frac[q] >= 0.8, "{} in its 95 % band at only {:.1} % of epochs", names[q], 100.0 * frac[q]);
    }
}

/// GIVEN the circle with an error-free IMU and a GPS whose velocity the
/// filter does not use (`gps.fuse_velocity = false`)
/// WHEN the filter initialises (static levelling: off by the 11.5 deg bank)
/// THEN the IMU motion check inflates the tilt sigma so that the error is
/// inside 3 sigma (the level-turn acceleration `sqrt(|f|^2 - g^2)` = 2 m/s^2
/// gives 11.5 deg per axis).
#[test]
fn without_gps_velocity_a_turning_start_is_inflated_honestly() {
    let mut truth = trajectory::scenario("circle", DEFAULT_ORIGIN).expect("built-in scenario");
    let mut cfg = InsConfig::default();
    cfg.gps.fuse_velocity = false;
    let mut ins = Ins::new(cfg).expect("valid config");
    let mut gps = WhiteGps::new(1);
    gps.pos_std = nalgebra::Vector3::repeat(1e-9);
    gps.vel_std = nalgebra::Vector3::repeat(1e-9);
    ins.set_heading_hint(yaw_of(&truth.state_at(0).q_nb));
    for k in 0..1000u64 {
        let t = truth.state_at(k * 4_000_000);
        let _ = ins.handle_imu(&perfect_imu(&t));
        if k % 25 == 0 {
            ins.handle_gps(&gps.fix(&t));
            if let Some(out) = ins.output() {
                let e = errors(&out.nav, &t)[2];
                let sd = out.std_pos_vel_att()[2];
                println!("no GPS velocity: attitude error {:.3?} deg, claimed sd {:.3?} deg", e.map(f64::to_degrees), sd.map(f64::to_degrees));
                assert!(e.xy().norm() > 5f64.to_radians(), "static levelling is off by the bank here");
                for i in 0..2 {
                    assert!(e[i].abs() <= 3.0 * sd[i], "axis {i}: error {} outside 3 sigma {}", e[i], 3.0 * sd[i]);
                }
                return;
            }
        }
    }
    panic!("the filter never initialised");
}
