//! Replay of KF-GINS files with holes (lost IMU lines): the reader hands the
//! filter the increment of the line after the hole over its own nominal
//! period, and the filter bridges the hole like any IMU gap
//! (`ins::gaps`): straight line between the lines around it, the bridge
//! error in the covariance.
//!
//! Bound: the yaw error against the truth stays inside 5 sigma of the
//! filter's yaw std at every epoch (a consistent filter's error is Gaussian
//! with that sigma; the errors are correlated over seconds, so the few
//! dozen effectively independent epochs of the run fail the bound with
//! probability below 1e-4).

use std::path::PathBuf;

use ins_gps_sim::cli::kfgins::{self, GpsEpoch};
use ins_gps_sim::cli::replay::{self, TruthTrack};
use ins_gps_sim::cli::simulate::{self, SimulateSetup};
use ins_gps_sim::config::SimConfig;
use ins_gps_sim::ins::StateSet;
use nalgebra::Vector3;

/// A temporary directory removed when dropped.
struct TmpDir(PathBuf);

impl TmpDir {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("ins_gps_sim_replay_holes_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Self(d)
    }
}

impl Drop for TmpDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn wrap_deg(a: f64) -> f64 {
    (a + 180.0).rem_euclid(360.0) - 180.0
}

/// GIVEN 60 s of the drone flight as KF-GINS files (x500 IMU at 250 Hz, GPS
/// 10 Hz), WHEN the IMU lines of holes of 0.1, 0.5 and 1.5 s in the
/// yaw-in-place ramp (36-39 s: the yaw rate changes by 5 deg/s^2) are removed and the files replayed, THEN each hole is counted
/// once as a gap and bridged (no filter restart), the yaw error stays
/// inside 5 sigma at every epoch, and the horizontal position is within
/// 1 m from 5 s after the hole.
#[test]
fn replay_bridges_holes_in_the_imu_file_consistently() {
    let dir = TmpDir::new("holes");
    let cfg = SimConfig { scenario: "drone_flight".into(), seed: 9, ..SimConfig::default() };
    let s = SimulateSetup { cfg, duration_s: 60.0, lever_arm_b: Vector3::zeros(), epoch: GpsEpoch { week0: 2300, sow0: 100.0 }, truth_every: 1 };
    let rep = simulate::write_dataset(&s, &dir.0, None).unwrap();
    let opts = simulate::options_for(&s, &rep.generated.first_truth, &dir.0.join(simulate::IMU_FILE), &dir.0.join(simulate::GNSS_FILE), &dir.0.join(simulate::TRUTH_FILE));
    let imu = kfgins::read_imu(&dir.0.join(simulate::IMU_FILE), 7).unwrap();
    let gnss = kfgins::read_gnss(&dir.0.join(simulate::GNSS_FILE)).unwrap();
    let truth_lines: Vec<_> = kfgins::read_nav(&dir.0.join(simulate::TRUTH_FILE)).unwrap().into_iter().map(|(_, l)| l).collect();
    let t0 = imu[0].1.t_s;
    for len in [0.1, 0.5, 1.5] {
        let hole = (t0 + 37.0, t0 + 37.0 + len);
        let holed: Vec<_> = imu.iter().filter(|(_, l)| !(l.t_s > hole.0 && l.t_s < hole.1)).copied().collect();
        assert!(holed.len() < imu.len());
        let cfg = replay::ins_config(&opts, StateSet::Fifteen, 0.0);
        let mut track = TruthTrack::new(truth_lines.clone());
        let (mut worst, mut pos_late, mut bridged, mut restarts) = (0.0f64, 0.0f64, 0, 0);
        let counts = replay::replay(&opts, cfg, &holed, "imu.txt", &gnss, 1, None, |t, ins| {
            let Some(out) = ins.output() else { return Ok(()) };
            let Some(tr) = track.at(t) else { return Ok(()) };
            let mine = replay::solution_line(tr.week, tr.sow, &out.nav);
            let e = replay::nav_errors(&mine, &tr);
            let sigma_yaw = out.cov_att_ned()[(2, 2)].sqrt().to_degrees();
            worst = worst.max(wrap_deg(e[8]).abs() / sigma_yaw);
            if t > hole.1 + 5.0 {
                pos_late = pos_late.max(e[0].hypot(e[1]));
            }
            let c = ins.status().counters;
            (bridged, restarts) = (c.imu_bridged, c.gap_restarts);
            Ok(())
        })
        .unwrap();
        println!("hole {len} s: yaw error up to {worst:.2} sigma, horizontal error from 5 s after {pos_late:.3} m, counts {counts:?}");
        assert_eq!(counts.imu_gaps, 1, "hole {len} s");
        assert_eq!(bridged, 1, "hole {len} s: bridged intervals");
        assert_eq!(restarts, 0);
        assert!(worst < 5.0, "hole {len} s: yaw error reached {worst:.2} sigma");
        assert!(pos_late < 1.0, "hole {len} s: {pos_late:.3} m");
    }
}
