//! GIVEN/WHEN/THEN scenario tests of the filter on the core (PX4 EKF2 test
//! style), with the test-support truth, a Gazebo-style noisy tactical IMU
//! and a white-noise GPS at PX4 SITL's noise levels.

mod common;

use common::*;
use ins_gps_sim::ins::status::{InsMode, QualityFail, RejectReason, ResetReason};
use ins_gps_sim::ins::{FilterImuSpec, InsConfig};
use nalgebra::Vector3;

const IMU_HZ: f64 = 250.0;
const GPS_HZ: f64 = 10.0;

fn harness(seed: u64) -> Harness<AnalyticTruth<Wavy>> {
    let imu = tactical_imu(IMU_HZ);
    let cfg = InsConfig { imu_spec_from_sim: false, imu: FilterImuSpec::from_sim(&imu, IMU_HZ), ..InsConfig::default() };
    Harness::new(AnalyticTruth::new(Wavy { v0: 30.0 }, ORIGIN), imu, cfg, IMU_HZ, GPS_HZ, seed)
}

#[test]
fn initialises_from_first_good_fix_after_levelling() {
    // GIVEN a filter fed IMU and GPS from t = 0
    let mut h = harness(1);
    // WHEN less than the alignment time has passed THEN it is not initialised
    h.run(0.9, GpsMode::Normal, |_| {});
    assert!(!h.ins.is_initialised());
    assert_eq!(h.ins.status().mode, InsMode::Aligning);
    // WHEN the alignment window (1 s) and GPS health time (1 s) have passed
    h.run(1.2, GpsMode::Normal, |_| {});
    // THEN it is initialised, and its initial errors are inside 4 sigma of its initial
    // covariance (per component; for a consistent filter P(fail) < 9 * 6.3e-5 = 6e-4)
    assert!(h.ins.is_initialised());
    let (e, s) = h.err_sigma().unwrap();
    for k in 0..3 {
        for i in 0..3 {
            assert!(e[k][i].abs() < 4.0 * s[k][i], "block {k} axis {i}: error {} sigma {}", e[k][i], s[k][i]);
        }
    }
}

#[test]
fn gps_loss_dead_reckons_honestly() {
    // GIVEN an aided, converged filter
    let mut h = harness(2);
    h.run(120.0, GpsMode::Normal, |_| {});
    let st = h.ins.status();
    assert_eq!(st.mode, InsMode::Aided);
    assert!(!st.dead_reckoning && st.hpos_valid);
    let sigma0 = h.err_sigma().unwrap().1[0];
    // WHEN the fix is lost for 60 s
    let mut dr_at = None;
    let mut invalid_at = None;
    let mut worst_ratio: f64 = 0.0;
    let mut sig_hist = Vec::new();
    let t_loss = h.t_s();
    h.run(60.0, GpsMode::Lost, |h| {
        let st = h.ins.status();
        let dt = h.t_s() - t_loss;
        if st.dead_reckoning && dr_at.is_none() {
            dr_at = Some(dt);
        }
        if !st.hpos_valid && invalid_at.is_none() {
            invalid_at = Some(dt);
        }
        let (e, s) = h.err_sigma().unwrap();
        for k in 0..3 {
            for i in 0..3 {
                worst_ratio = worst_ratio.max(e[k][i].abs() / s[k][i]);
            }
        }
        sig_hist.push(s[0].xy().norm());
    });
    // THEN dead reckoning is flagged after the 1 s timeout, horizontal position
    // invalid after 5 s (EKF2_NOAID_TOUT), and the mode says so
    let dr_at = dr_at.expect("dead reckoning flagged");
    assert!((1.0..1.2).contains(&dr_at), "dead reckoning flagged after {dr_at} s");
    let invalid_at = invalid_at.expect("position invalidated");
    assert!((5.0..5.2).contains(&invalid_at), "position invalid after {invalid_at} s");
    assert_eq!(h.ins.status().mode, InsMode::DeadReckoning);
    assert_eq!(h.ins.status().gps.fix_reject, Some(RejectReason::NoFix));
    // AND the horizontal position uncertainty grows monotonically, well above its aided value
    assert!(sig_hist.windows(2).all(|w| w[1] >= w[0]), "sigma not monotonic");
    let sigma_end = h.err_sigma().unwrap().1[0];
    assert!(sigma_end.xy().norm() > 5.0 * sigma0.xy().norm(), "{sigma0} -> {sigma_end}");
    // AND the true error stays within 3 sigma on every axis of position, velocity and attitude
    assert!(worst_ratio < 3.0, "worst |error| / sigma = {worst_ratio}");
    println!("60 s outage: horizontal sigma {:.2} -> {:.2} m, worst |e|/sigma {worst_ratio:.2}", sigma0.xy().norm(), sigma_end.xy().norm());
}

#[test]
fn gps_back_after_a_long_outage_resets_once_even_inside_the_gate() {
    // GIVEN an aided filter that then dead-reckons for 20 s (longer than
    // outage_reset_timeout_s = 7 s, EKF2 reset_timeout_max)
    let mut h = harness(4);
    h.run(60.0, GpsMode::Normal, |_| {});
    h.run(20.0, GpsMode::Lost, |_| {});
    let st = h.ins.status();
    assert!(st.dead_reckoning && !st.hpos_valid);
    let counter0 = st.reset_counter;
    let sigma_dr = h.err_sigma().unwrap().1[0].xy().norm();
    // WHEN the GPS comes back at the true position (so it would pass the gate)
    let mut resets_seen = Vec::new();
    let mut ratios = Vec::new();
    h.run(10.0, GpsMode::Normal, |h| {
        let st = h.ins.status();
        if st.gps.reset {
            resets_seen.push(h.t_s());
            ratios.extend(st.gps.pos.iter().chain(st.gps.vel.iter()).map(|c| c.test_ratio));
        }
    });
    // THEN the first usable fix (after min_healthy_s = 1 s of passing checks)
    // was inside the gate (test ratios < 1) and still reset position and
    // velocity, exactly once: counter +1, reason AidingTimeout
    let st = h.ins.status();
    assert_eq!(resets_seen.len(), 1, "resets at {resets_seen:?}");
    assert!((resets_seen[0] - 81.0).abs() < 0.15, "reset at {}", resets_seen[0]);
    assert!(ratios.iter().all(|r| *r < 1.0), "test ratios at the reset {ratios:?}");
    assert_eq!(st.reset_counter, counter0.wrapping_add(1));
    assert_eq!(st.last_reset_reason, Some(ResetReason::AidingTimeout));
    // AND dead reckoning is over, the position valid, the fixes fused, the
    // uncertainty back to the aided level
    assert!(!st.dead_reckoning && st.hpos_valid);
    assert_eq!(st.mode, InsMode::Aided);
    assert!(st.gps.pos.iter().all(|c| c.fused));
    let (e, s) = h.err_sigma().unwrap();
    assert!(s[0].xy().norm() < 0.2 * sigma_dr, "sigma {} after, {sigma_dr} in dead reckoning", s[0].xy().norm());
    assert!(e[0].norm() < 2.0, "error after recovery {}", e[0].norm());
}

#[test]
fn gps_back_with_50m_jump_resets_once() {
    // GIVEN an aided filter that then dead-reckons for 5 s (shorter than
    // outage_reset_timeout_s, so only the gate decides)
    let mut h = harness(3);
    h.run(60.0, GpsMode::Normal, |_| {});
    h.run(5.0, GpsMode::Lost, |_| {});
    let st = h.ins.status();
    assert!(st.dead_reckoning);
    let counter0 = st.reset_counter;
    let jump = Vector3::new(40.0, -30.0, 0.0); // 50 m
    // WHEN the GPS comes back 50 m away from where the vehicle is
    let mut resets_seen = Vec::new();
    h.run(30.0, GpsMode::Offset(jump), |h| {
        let st = h.ins.status();
        if st.gps.reset {
            resets_seen.push(h.t_s());
        }
    });
    // THEN exactly one reset happened (on the first usable fix), the counter went up by one,
    let st = h.ins.status();
    assert_eq!(resets_seen.len(), 1, "resets at {resets_seen:?}");
    assert_eq!(st.reset_counter, counter0.wrapping_add(1));
    assert_eq!(st.last_reset_reason, Some(ResetReason::RecoveryAfterOutage));
    // AND the filter then follows the (shifted) GPS: fused, aided, near truth + jump
    assert_eq!(st.mode, InsMode::Aided);
    assert!(st.gps.pos.iter().all(|c| c.fused));
    let (e, _) = h.err_sigma().unwrap();
    assert!((e[0] + jump).norm() < 1.0, "error vs shifted GPS {}", (e[0] + jump).norm());
}

#[test]
fn gps_back_without_jump_is_fused_without_reset() {
    // GIVEN a 5.5 s outage (past EKF2_NOAID_TOUT; with the 1 s min_healthy_s the first
    // usable fix comes 6.5 s after the last fused one, inside outage_reset_timeout_s = 7 s)
    // WHEN the GPS comes back consistent THEN it is fused, no reset
    let mut h = harness(4);
    h.run(60.0, GpsMode::Normal, |_| {});
    h.run(5.5, GpsMode::Lost, |_| {});
    assert!(!h.ins.status().hpos_valid);
    let c0 = h.ins.status().reset_counter;
    h.run(5.0, GpsMode::Normal, |_| {});
    let st = h.ins.status();
    assert_eq!(st.reset_counter, c0);
    assert_eq!(st.mode, InsMode::Aided);
    assert!(st.gps.pos.iter().all(|c| c.fused));
}

#[test]
fn spoofed_100m_jump_while_healthy_is_rejected_then_followed_after_timeout() {
    // GIVEN an aided, converged filter
    let mut h = harness(5);
    h.run(60.0, GpsMode::Normal, |_| {});
    let c0 = h.ins.status().reset_counter;
    let t0 = h.t_s();
    let spoof = Vector3::new(0.0, 100.0, 0.0);
    // WHEN the GPS position jumps by 100 m (velocity still consistent) and stays
    let mut max_err: f64 = 0.0;
    let mut min_tr: f64 = f64::INFINITY;
    let mut reset_t = Vec::new();
    h.run(10.0, GpsMode::Offset(spoof), |h| {
        let st = h.ins.status();
        let dt = h.t_s() - t0;
        if st.gps.reset {
            reset_t.push(dt);
        } else if dt < 6.9 {
            // THEN while healthy the jump is rejected by the gate, velocity still fused,
            assert_eq!(st.gps.pos[1].reject, Some(RejectReason::Gate), "at {dt}");
            assert!(st.gps.vel.iter().all(|c| c.fused), "velocity at {dt}");
            min_tr = min_tr.min(st.gps.pos[1].test_ratio);
            // and the solution stays with the truth, not the spoofer
            max_err = max_err.max(h.err_sigma().unwrap().0[0].norm());
        }
    });
    assert!(min_tr > 1.0 && max_err < 2.0, "test ratio {min_tr}, error {max_err} m");
    // AND dead reckoning is flagged (no position aiding) but nothing was reset for 7 s;
    // THEN after gate_reset_timeout_s (7 s) of continuous rejection the filter
    // resets to the GPS exactly once (EKF2 policy), and follows it.
    assert_eq!(reset_t.len(), 1, "{reset_t:?}");
    assert!((7.0..7.2).contains(&reset_t[0]), "reset at {}", reset_t[0]);
    let st = h.ins.status();
    assert_eq!(st.reset_counter, c0.wrapping_add(1));
    assert_eq!(st.last_reset_reason, Some(ResetReason::PersistentRejection));
}

#[test]
fn degraded_jammed_fixes_are_rejected_by_quality_checks() {
    // GIVEN an aided filter
    let mut h = harness(6);
    h.run(30.0, GpsMode::Normal, |_| {});
    let q0 = h.ins.status().counters.gps_quality_rejected;
    // WHEN the receiver is jammed into "garbage" fixes (honest 30 m stds, 4 sats) for 10 s
    h.run(10.0, GpsMode::Garbage, |_| {});
    // THEN every one is rejected by the quality check (jamming reported), counted,
    // and the filter dead-reckons, with the jamming state visible
    let st = h.ins.status();
    assert_eq!(st.gps.fix_reject, Some(RejectReason::Quality(QualityFail::Jammed)));
    assert_eq!(st.counters.gps_quality_rejected - q0, 100);
    assert!(st.dead_reckoning);
    assert_eq!(st.jam_state, Some(ins_gps_sim::types::JamState::Degraded));
    // AND when the jamming ends, fixes are used again after min_healthy_s (1 s)
    h.run(0.5, GpsMode::Normal, |_| {});
    assert_eq!(h.ins.status().gps.fix_reject, Some(RejectReason::NotYetHealthy));
    h.run(1.0, GpsMode::Normal, |_| {});
    assert!(h.ins.status().gps.pos.iter().all(|c| c.fused));
}

// ---------------------------------------------------------------- end to end on the simulator

mod e2e {
    use super::common::*;
    use ins_gps_sim::config::{JamMode, JamWindow, SimConfig, TriadErrors};
    use ins_gps_sim::ins::status::{InsMode, QualityFail, RejectReason};
    use ins_gps_sim::ins::{Ins, InsConfig, InsStatus, StateSet};
    use ins_gps_sim::sim::engine::{SimEvent, Simulator};
    use ins_gps_sim::types::TruthState;
    use nalgebra::Vector3;

    /// Run the simulator and the filter to `t_end_s`, calling `each` after every GPS epoch.
    fn run(sim: &mut Simulator, ins: &mut Ins, t_end_s: f64, mut each: impl FnMut(&Ins, &TruthState, f64)) {
        let end = (t_end_s * 1e9) as u64;
        while sim.peek_next_time() <= end {
            match sim.step() {
                Ok(SimEvent::Imu { truth, sample }) => {
                    if sample.t_ns == 0 {
                        ins.set_heading_hint(yaw_of(&truth.q_nb));
                    }
                    let _ = ins.handle_imu(&sample);
                }
                Ok(SimEvent::Gps { truth, fix }) => {
                    ins.handle_gps(&fix);
                    each(ins, &truth, fix.t_ns as f64 * 1e-9);
                }
                Err(_) => {}
            }
        }
    }

    fn within_3_sigma(ins: &Ins, truth: &TruthState) -> f64 {
        let out = ins.output().expect("initialised");
        let e = errors(&out.nav, truth);
        let s = out.std_pos_vel_att();
        (0..3).flat_map(|k| (0..3).map(move |i| (k, i))).map(|(k, i)| e[k][i].abs() / s[k][i]).fold(0.0, f64::max)
    }

    #[test]
    fn simulator_jamming_windows_denied_then_degraded() {
        // GIVEN the drone flight with a tactical IMU, GPS denied 100-130 s and degraded 200-220 s
        let sim_cfg = SimConfig {
            scenario: "drone_flight".into(),
            seed: 21,
            imu: tactical_imu(250.0),
            jam_windows: vec![
                JamWindow { start_s: 100.0, end_s: 130.0, mode: JamMode::Denied },
                JamWindow { start_s: 200.0, end_s: 220.0, mode: JamMode::Degraded },
            ],
            ..SimConfig::default()
        };
        let mut sim = Simulator::new(sim_cfg.clone()).unwrap();
        let mut ins = Ins::new(InsConfig::for_sim(&sim_cfg)).unwrap();
        let mut log: Vec<(f64, InsStatus, f64)> = Vec::new();
        // WHEN it flies 260 s
        run(&mut sim, &mut ins, 260.0, |ins, truth, t| {
            if ins.is_initialised() {
                let st = ins.status();
                let r = if st.dead_reckoning { within_3_sigma(ins, truth) } else { 0.0 };
                log.push((t, st, r));
            }
        });
        let first = |pred: &dyn Fn(&InsStatus) -> bool, from: f64| log.iter().find(|(t, s, _)| *t >= from && pred(s)).map(|(t, _, _)| *t);
        // THEN dead reckoning is flagged at the first epoch more than 1 s after the last
        // fused fix (the window starts at a fix time, so that fix is the one 0.1 s before),
        // position invalid likewise after 5 s,
        for start in [100.0, 200.0] {
            let dr = first(&|s| s.dead_reckoning, start).unwrap();
            assert!((dr - (start + 1.0)).abs() < 0.05, "dead reckoning at {dr}");
            let inv = first(&|s| !s.hpos_valid, start).unwrap();
            assert!((inv - (start + 5.0)).abs() < 0.05, "invalid at {inv}");
        }
        // the degraded fixes are refused by the quality checks, with the jamming state visible,
        let during = log.iter().find(|(t, _, _)| *t > 210.0).unwrap();
        assert_eq!(during.1.gps.fix_reject, Some(RejectReason::Quality(QualityFail::Jammed)));
        assert_eq!(during.1.jam_state, Some(ins_gps_sim::types::JamState::Degraded));
        // GPS is used again within min_healthy_s (1 s) of each window's end; both windows
        // are longer than outage_reset_timeout_s (7 s), so each ends with exactly one
        // reset to GPS (EKF2 "GPS fusion timeout - reset to GPS"), although the receiver
        // is honest and the drift inside the gate,
        let resets: Vec<f64> = log.iter().filter(|(_, s, _)| s.gps.reset).map(|(t, _, _)| *t).collect();
        assert_eq!(resets.len(), 2, "resets at {resets:?}");
        for (end, r) in [130.0, 220.0].into_iter().zip(&resets) {
            let back = first(&|s| s.mode == InsMode::Aided, end).unwrap();
            assert!(back <= end + 1.15, "aided again at {back}");
            assert!((end..=end + 1.15).contains(r), "reset at {r} after the window ending at {end}");
        }
        assert_eq!(ins.status().reset_counter, 2);
        assert_eq!(ins.status().last_reset_reason, Some(ins_gps_sim::ins::status::ResetReason::AidingTimeout));
        // and while dead reckoning the true error stayed within 3 sigma on every axis
        // (the errors vary slowly then: a few independent samples per window, so for a
        // consistent filter a 3-sigma excursion is a < 5 % event; the aided phases, with
        // thousands of nearly independent epochs, are covered by ins_consistency)
        let worst = log.iter().map(|(_, _, r)| *r).fold(0.0, f64::max);
        assert!(worst > 0.0 && worst < 3.0, "worst |error| / sigma while dead reckoning {worst}");
    }

    #[test]
    fn antenna_lever_arm_is_compensated() {
        // GIVEN an antenna 0.5 m forward, 0.2 m right and 0.3 m up of the IMU, known to the filter
        let l = Vector3::new(0.5, 0.2, -0.3);
        let sim_cfg = SimConfig { scenario: "drone_flight".into(), seed: 5, imu: tactical_imu(250.0), ..SimConfig::default() };
        let mut sim = Simulator::new(sim_cfg.clone()).unwrap();
        sim.set_gps_lever_arm(l).unwrap();
        let mut cfg = InsConfig::for_sim(&sim_cfg);
        cfg.gps.lever_arm_b = [l.x, l.y, l.z];
        let mut ins = Ins::new(cfg).unwrap();
        // WHEN it flies the manoeuvring script
        let (mut nis_sum, mut n) = (0.0, 0usize);
        run(&mut sim, &mut ins, 300.0, |ins, _, t| {
            if let (Some(nis), true) = (ins.status().gps.nis_pos, t > 20.0) {
                nis_sum += nis;
                n += 1;
            }
        });
        // THEN the position NIS averages to its 3 dof: n epochs of chi2(3) (white GPS noise,
        // independent epochs) have mean 3 with sd sqrt(6 / n); the bound is 4 sd
        let mean = nis_sum / n as f64;
        let sd = (6.0 / n as f64).sqrt();
        assert!((mean - 3.0).abs() < 4.0 * sd, "mean NIS {mean} over {n} epochs (sd {sd})");
        // AND an uncompensated lever arm (filter told 0) is visibly inconsistent
        let mut sim = Simulator::new(sim_cfg.clone()).unwrap();
        sim.set_gps_lever_arm(l * 4.0).unwrap();
        let mut ins = Ins::new(InsConfig::for_sim(&sim_cfg)).unwrap();
        let (mut s2, mut n2) = (0.0, 0usize);
        run(&mut sim, &mut ins, 300.0, |ins, _, t| {
            if let (Some(nis), true) = (ins.status().gps.nis_pos, t > 20.0) {
                s2 += nis;
                n2 += 1;
            }
        });
        assert!(s2 / n2 as f64 > 3.0 + 8.0 * (6.0 / n2 as f64).sqrt(), "uncompensated mean NIS {}", s2 / n2 as f64);
    }

    #[test]
    fn twenty_one_states_estimate_scale_factors() {
        // GIVEN an IMU with 0.3 % / -0.2 % / 0.1 % gyro and 0.2 % / 0.3 % / -0.25 % accel scale errors
        let mut imu = tactical_imu(250.0);
        imu.gyro_errors = TriadErrors { scale_factor: [3e-3, -2e-3, 1e-3], ..Default::default() };
        imu.accel_errors = TriadErrors { scale_factor: [2e-3, 3e-3, -2.5e-3], ..Default::default() };
        let sim_cfg = SimConfig { scenario: "drone_flight".into(), seed: 8, imu, ..SimConfig::default() };
        let mut cfg = InsConfig::for_sim(&sim_cfg);
        cfg.states = StateSet::TwentyOne;
        // The filter is told the spread of the scale errors (3e-3), not their values.
        cfg.imu.gyro_scale_init_std = [3e-3; 3];
        cfg.imu.accel_scale_init_std = [3e-3; 3];
        let mut sim = Simulator::new(sim_cfg.clone()).unwrap();
        let mut ins = Ins::new(cfg).unwrap();
        assert_eq!(ins.num_states(), 21);
        // WHEN it flies the 360 s script
        run(&mut sim, &mut ins, 360.0, |_, _, _| {});
        // THEN the scale factors of the axes the script excites (gyro z in the turns and
        // yaws, accel z against gravity) are estimated within 3 sigma and their sigma has
        // shrunk (the 21-state consistency over 30 seeds is in ins_consistency)
        let p = ins.covariance();
        let e = ins.status().imu_errors;
        use ins_gps_sim::ins::state::{SA, SG};
        for (est, truth, idx) in [(e.gyro_scale.z, 1e-3, SG + 2), (e.accel_scale.z, -2.5e-3, SA + 2)] {
            let sd = p[(idx, idx)].sqrt();
            assert!((est - truth).abs() < 3.0 * sd, "scale {idx}: est {est} truth {truth} sd {sd}");
            assert!(sd < 0.5 * 3e-3, "scale {idx} sd {sd} did not shrink");
        }
    }
}
