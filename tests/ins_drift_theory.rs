//! Accuracy against theory: free-inertial drift over 600 s on `straight_cruise`.
//!
//! GIVEN the simulator's `straight_cruise` (15 m/s due east, level) with an
//! IMU of each grade preset (`consumer`, `tactical`, `navigation`: constant
//! turn-on biases with Gazebo's random sign, white noise), and the filter initialised
//! at the truth (zero initial error) with GPS denied throughout
//! WHEN it dead-reckons for 600 s
//! THEN the horizontal error is what the biases and noise predict.
//!
//! ## The closed form (single-axis Schuler loop; Titterton & Weston 2004,
//! sec. 12.3; Groves sec. 14.2.4)
//!
//! With the error conventions of `ins::state` (true - estimate), level
//! unaccelerated flight, biases `b_a^n = C b_a^b`, `b_g^n = C b_g^b` (NED):
//!
//! ```text
//! dx_N(t) = -b_aN / w_N^2 (1 - cos w_N t) + g b_gE / w_N^2 (t - sin(w_N t) / w_N)
//! dx_E(t) = -b_aE / w_E^2 (1 - cos w_E t) - g b_gN / w_E^2 (t - sin(w_E t) / w_E)
//! ```
//!
//! `w_N^2 = g / (R_M + h)`, `w_E^2 = g / (R_N + h)` (Schuler, period 84 min;
//! at 600 s `w t = 0.74`, so the t^2/2 and t^3/6 short-time forms would be 5 %
//! and 9 % too large). White noise adds a zero-mean part with variance (the
//! same loop's impulse responses `sin(w s)/w` for a velocity impulse and
//! `R (1 - cos w s)` for a tilt impulse, integrated):
//!
//! ```text
//! var = VRW^2 / w^2 (t/2 - sin(2wt)/(4w)) + ARW^2 R^2 (3t/2 - 2 sin(wt)/w + sin(2wt)/(4w))
//! ```
//!
//! Neglected: the Earth-rate coupling between the axes (Foucault, ~1.6 % of
//! the bias-driven error at 600 s), the vertical channel (unaided, diverging;
//! it does not enter the horizontal equations to first order), heading error
//! (none: started at the truth; in unaccelerated flight it does not move the
//! position).
//!
//! ## The bounds
//!
//! Tactical and navigation grade (tilt stays below 3e-3 rad: linear regime):
//! the normalised residuals `r = (dx - dx_pred) / sigma_noise` of N seeds and
//! both horizontal axes are N(0, 1) if the theory and the strapdown agree,
//! so `sum r^2 ~ chi2(2N)`; the test requires it inside the exact two-sided
//! 99.8 % interval (false-failure probability 0.2 % per grade). The neglected
//! Foucault term (< 30 m for tactical, against a noise sigma of ~280 m) is far
//! inside that.
//! Consumer grade (0.1 deg/s gyro bias: the tilt reaches 1 rad, the linear
//! theory no longer holds): the error is required to be of the predicted size,
//! within a factor of 2, and the grades to be ordered.

mod common;

use common::*;
use ins_gps_sim::config::{SimConfig, presets};
use ins_gps_sim::analysis::chi2::quantile as chi2_ppf;
use ins_gps_sim::earth;
use ins_gps_sim::ins::{InitState, Ins, InsConfig, NavState};
use ins_gps_sim::sim::engine::{SimEvent, Simulator};
use nalgebra::Vector3;

const RATE_HZ: f64 = 250.0;
const T_S: f64 = 600.0;
const SEEDS: u64 = 8;

/// A grade preset (`params/<name>.yaml`) and its datasheet white-noise figures
/// for the noise part of the prediction (the biases come from the seed's
/// actual draw in the simulator).
struct Grade {
    name: &'static str,
    arw_deg_rt_h: f64,
    vrw_m_s_rt_h: f64,
}

const GRADES: [Grade; 3] = [
    Grade { name: "consumer", arw_deg_rt_h: 0.3, vrw_m_s_rt_h: 0.1 },
    Grade { name: "tactical", arw_deg_rt_h: 0.05, vrw_m_s_rt_h: 0.02 },
    Grade { name: "navigation", arw_deg_rt_h: 0.002, vrw_m_s_rt_h: 0.005 },
];

impl Grade {
    fn arw(&self) -> f64 {
        self.arw_deg_rt_h.to_radians() / 60.0
    }
    fn vrw(&self) -> f64 {
        self.vrw_m_s_rt_h / 60.0
    }
    fn imu(&self) -> ins_gps_sim::config::ImuModelConfig {
        let imu = presets::preset(self.name, RATE_HZ).expect("built-in preset");
        // The preset's white noise is the datasheet figure used in the prediction.
        for (p, d) in imu.gyro.iter().map(|p| (p, self.arw())).chain(imu.accel.iter().map(|p| (p, self.vrw()))) {
            assert!((p.stddev / RATE_HZ.sqrt() - d).abs() < 1e-6 * d, "{}: preset noise {} vs {}", self.name, p.stddev, d);
            assert_eq!(p.dynamic_bias_stddev, 0.0, "the closed form assumes constant biases");
        }
        imu
    }
}

struct Outcome {
    err_ne: Vector3<f64>,
    pred_ne: Vector3<f64>,
    sigma_ne: Vector3<f64>,
}

fn run(grade: &Grade, seed: u64) -> Outcome {
    let sim_cfg = SimConfig { scenario: "straight_cruise".into(), seed, imu_rate_hz: RATE_HZ, gps_rate_hz: 1.0, imu: grade.imu(), ..SimConfig::default() };
    let mut sim = Simulator::new(sim_cfg.clone()).expect("valid simulator config");
    let mut ins = Ins::new(InsConfig::for_sim(&sim_cfg)).expect("valid filter config");
    let end_ns = (T_S * 1e9) as u64;
    let mut last = None;
    while sim.peek_next_time() <= end_ns {
        // GPS events are dropped: denied throughout.
        if let Ok(SimEvent::Imu { truth, sample }) = sim.step() {
            let _ = ins.handle_imu(&sample);
            if sample.t_ns == 0 {
                let nav = NavState { t_ns: 0, pos: truth.pos, v_ned: truth.v_ned, q_nb: truth.q_nb };
                let tiny = Vector3::repeat(1e-6);
                ins.initialise(&InitState { nav, pos_std_ned: tiny, vel_std_ned: tiny, att_std_ned: tiny, imu_errors: Default::default() }).expect("valid init");
            }
            last = Some(truth);
        }
    }
    let truth = last.expect("samples");
    let out = ins.output().expect("initialised");
    let e = errors(&out.nav, &truth)[0];

    // Closed form with this seed's actual biases (constant: no dynamic bias).
    let c = truth.q_nb.to_rotation_matrix().into_inner();
    let b_a = c * sim.imu_model().accel_offset();
    let b_g = c * sim.imu_model().gyro_offset();
    let pos = truth.pos;
    let g = earth::normal_gravity(pos.lat_rad, pos.h_m);
    let (rm, rn) = earth::radii(pos.lat_rad);
    let axis = |r: f64, b_acc: f64, b_tilt: f64| {
        let w = (g / r).sqrt();
        let t = T_S;
        let pred = -b_acc / (w * w) * (1.0 - (w * t).cos()) + b_tilt * r * (t - (w * t).sin() / w);
        let var_a = grade.vrw().powi(2) / (w * w) * (t / 2.0 - (2.0 * w * t).sin() / (4.0 * w));
        let var_g = (grade.arw() * r).powi(2) * (1.5 * t - 2.0 * (w * t).sin() / w + (2.0 * w * t).sin() / (4.0 * w));
        (pred, (var_a + var_g).sqrt())
    };
    let (pn, sn) = axis(rm + pos.h_m, b_a.x, b_g.y);
    let (pe, se) = axis(rn + pos.h_m, b_a.y, -b_g.x);
    Outcome { err_ne: Vector3::new(e.x, e.y, 0.0), pred_ne: Vector3::new(pn, pe, 0.0), sigma_ne: Vector3::new(sn, se, 0.0) }
}

#[test]
fn free_inertial_drift_matches_schuler_closed_form() {
    let mut mean_err = Vec::new();
    for grade in &GRADES {
        let outs: Vec<Outcome> = (1..=SEEDS).map(|s| run(grade, s)).collect();
        let mean = |f: &dyn Fn(&Outcome) -> f64| outs.iter().map(f).sum::<f64>() / outs.len() as f64;
        let m_err = mean(&|o| o.err_ne.norm());
        let m_pred = mean(&|o| o.pred_ne.norm());
        let m_sig = mean(&|o| o.sigma_ne.norm());
        let chi2: f64 = outs.iter().map(|o| ((o.err_ne - o.pred_ne).component_div(&o.sigma_ne.map(|s| s.max(1e-12)))).xy().norm_squared()).sum();
        let dof = 2 * outs.len();
        let (lo, hi) = (chi2_ppf(0.001, dof as f64), chi2_ppf(0.999, dof as f64));
        println!(
            "{:10}: horizontal error after {T_S} s: mean {m_err:10.2} m, predicted {m_pred:10.2} m (noise sigma {m_sig:.2} m); sum r^2 = {chi2:.1} (chi2({dof}) 99.8 % [{lo:.1}, {hi:.1}])",
            grade.name
        );
        if grade.name == "consumer" {
            // Beyond the linear regime: the size only.
            assert!(m_err > 0.5 * m_pred && m_err < 2.0 * m_pred, "consumer: {m_err} m vs predicted {m_pred} m");
        } else {
            assert!(chi2 > lo && chi2 < hi, "{}: sum r^2 = {chi2} outside [{lo}, {hi}]", grade.name);
        }
        mean_err.push(m_err);
    }
    assert!(mean_err[0] > mean_err[1] && mean_err[1] > mean_err[2], "grades not ordered: {mean_err:?}");
}

#[test]
fn exact_chi2_quantiles() {
    // scipy.stats.chi2.ppf(0.001, 16) = 3.9416, ppf(0.999, 16) = 39.2524
    assert!((chi2_ppf(0.001, 16.0) - 3.9416).abs() < 1e-3);
    assert!((chi2_ppf(0.999, 16.0) - 39.2524).abs() < 1e-3);
}
