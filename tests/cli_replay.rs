//! `simulate` -> KF-GINS files -> `replay`: the files are faithful and the
//! replay reproduces the filter run in-process on the same samples; bad
//! input is reported with file and line.
//!
//! ## Tolerances (from the printed digits, `cli::kfgins::PRECISION`)
//!
//! The two paths differ only by the rounding of what is printed:
//! - inputs: IMU increments and times round-trip exactly (17 significant
//!   digits; whole-ns times with 9 decimals); the options file holds the
//!   initial state and IMU model in shortest round-trip form (exact, then one
//!   unit conversion: ~1e-16 relative); GNSS latitude/longitude are rounded to
//!   5e-13 deg = 5.6e-8 m, heights and stds to 5e-9 m;
//! - the in-process filter integrates the rate samples itself (the same
//!   third-order quadrature `simulate` uses for the increments, with the
//!   bias correction applied before instead of after it: ~1e-16 relative);
//! - outputs: the result file rounds latitude/longitude to 5e-13 deg, height
//!   to 5e-9 m, velocity to 5e-10 m/s, angles to 5e-11 deg.
//!
//! A perturbation `d` of the GNSS positions moves the filter's position by at
//! most `d` times the sum of the absolute weights the estimate gives past
//! fixes (about 1 for a converged position filter), and during a 20 s
//! outage by the velocity error it leaves (`K_v d`, `K_v` < 1/s, times 20 s).
//! An amplification bound of A = 100 on the input rounding covers both with a
//! wide margin: position tolerance `A * 5.6e-8 + 5.6e-8 ≈ 5.7e-6 m`;
//! velocity `A * 5.6e-8 / 1 s + 5e-10 ≈ 5.6e-6 m/s`; attitude (through the
//! velocity, `dv / (g * 1 s)`) `A * 5.6e-8 / 9.8 rad ≈ 3.3e-5 deg` plus
//! 5e-11 deg. A real mismatch between the two paths (a wrong increment, time
//! or lever arm) shows as millimetres or more. The measured maxima are
//! printed.

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::Vector3;

use ins_gps_sim::cli::kfgins::{self, GnssLine, GpsEpoch, Options, PRECISION};
use ins_gps_sim::cli::replay::{self, ReplayArgs, ReplayCommon};
use ins_gps_sim::cli::simulate::{self, Collect, SimulateSetup};
use ins_gps_sim::config::{JamMode, JamWindow, SimConfig};
use ins_gps_sim::ins::{ImuSampleModel, Ins, NavState, StateSet};
use ins_gps_sim::sim::engine::{SimEvent, Simulator};
use ins_gps_sim::types::{ns_to_s, FixStatus};

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ins_gps_sim_cli_replay_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 120 s of the drone flight, seed 7, x500 IMU at 250 Hz, GPS 10 Hz, a 20 s
/// denial at 60-80 s, a lever arm, and t = 0 at a non-zero second of week.
fn setup() -> SimulateSetup {
    let cfg = SimConfig {
        scenario: "drone_flight".into(),
        seed: 7,
        jam_windows: vec![JamWindow { start_s: 60.0, end_s: 80.0, mode: JamMode::Denied }],
        ..SimConfig::default()
    };
    SimulateSetup { cfg, duration_s: 120.0, lever_arm_b: Vector3::new(0.1, -0.2, -0.3), epoch: GpsEpoch { week0: 2300, sow0: 345_600.5 }, truth_every: 1 }
}

fn replay_args(options: &Path, out: &Path) -> ReplayArgs {
    ReplayArgs { common: ReplayCommon { out: Some(out.to_path_buf()), quiet: true, ..Default::default() }, ..ReplayArgs::new(options.to_path_buf()) }
}

/// The filter run in-process on the simulator's samples: point rates (the
/// filter's own quadrature), the same initial state (unrounded), the fixes
/// the GNSS file holds (unrounded), the solution after each IMU sample and
/// the fix at its time.
fn in_process(s: &SimulateSetup, opts: &Options) -> Vec<(u64, NavState)> {
    let mut sim = Simulator::new(s.cfg.clone()).unwrap();
    sim.set_gps_lever_arm(s.lever_arm_b).unwrap();
    let mut cfg = replay::ins_config(opts, StateSet::Fifteen, 0.0);
    cfg.imu_sample_model = ImuSampleModel::Point;
    let mut ins = Ins::new(cfg).unwrap();
    let end_ns = (s.duration_s * 1e9) as u64;
    let mut out: Vec<(u64, NavState)> = Vec::new();
    let mut started = false;
    while sim.peek_next_time() <= end_ns {
        match sim.step().unwrap() {
            SimEvent::Imu { sample, .. } => {
                ins.handle_imu(&sample).unwrap();
                if !started {
                    ins.initialise(&replay::init_state(opts, sample.t_ns)).unwrap();
                    started = true;
                } else {
                    out.push((sample.t_ns, ins.output().unwrap().nav));
                }
            }
            SimEvent::Gps { fix, .. } => {
                // The GNSS file has no line without a fix; replay skips fixes at the start time.
                if fix.status != FixStatus::Fix || fix.t_ns == 0 {
                    continue;
                }
                ins.handle_gps(&replay::gnss_fix(&GnssLine { t_s: 0.0, pos: fix.pos, std_ned: fix.pos_std_ned, vel: None }, fix.t_ns));
                if let Some(last) = out.last_mut().filter(|l| l.0 == fix.t_ns) {
                    last.1 = ins.output().unwrap().nav;
                }
            }
        }
    }
    out
}

#[test]
fn replay_of_simulated_files_reproduces_the_in_process_filter() {
    // GIVEN the files `simulate` writes for the setup
    let s = setup();
    let dir = tmp_dir("repro");
    let rep = simulate::write_dataset(&s, &dir, None).unwrap();
    assert_eq!(rep.generated.gnss_no_fix, 200, "20 s of denial at 10 Hz");
    // WHEN replay runs on them
    let out = dir.join("replay");
    let r = replay::run(&replay_args(&dir.join(simulate::OPTIONS_FILE), &out)).unwrap();
    let result = kfgins::read_nav(&out.join(replay::NAV_FILE)).unwrap();
    // AND the filter runs in-process on the simulator's samples with the same options
    let opts = simulate::options_for(&s, &rep.generated.first_truth, Path::new("i"), Path::new("g"), Path::new("t"));
    let reference = in_process(&s, &opts);
    // THEN every epoch agrees within the tolerances derived in the module doc
    assert_eq!(result.len(), reference.len());
    assert_eq!(result.len() as u64, r.counts.epochs);
    let (a, m_ll) = (100.0, PRECISION.latlon_deg.to_radians() * 6.4e6);
    let tol_pos = a * m_ll + m_ll;
    let tol_vel = a * m_ll + PRECISION.vel_m_s;
    let tol_att = (a * m_ll / 9.8).to_degrees() + PRECISION.att_deg;
    let (mut dp, mut dv, mut da) = (0.0f64, 0.0f64, 0.0f64);
    for ((_, line), (t_ns, nav)) in result.iter().zip(&reference) {
        assert!((line.sow - s.epoch.sow(ns_to_s(*t_ns))).abs() <= PRECISION.time_s + 1e-9, "time {} vs {}", line.sow, t_ns);
        let mine = replay::solution_line(line.week, line.sow, nav);
        let e = replay::nav_errors(line, &mine);
        dp = dp.max(e[0].abs()).max(e[1].abs()).max(e[2].abs());
        dv = dv.max(e[3].abs()).max(e[4].abs()).max(e[5].abs());
        da = da.max(e[6].abs()).max(e[7].abs()).max(e[8].abs());
    }
    println!("max |replay - in-process|: position {dp:.3e} m (tol {tol_pos:.1e}), velocity {dv:.3e} m/s (tol {tol_vel:.1e}), attitude {da:.3e} deg (tol {tol_att:.1e})");
    assert!(dp <= tol_pos, "position differs by {dp} m");
    assert!(dv <= tol_vel, "velocity differs by {dv} m/s");
    assert!(da <= tol_att, "attitude differs by {da} deg");
    // AND the replay is a working navigation solution: it compared every epoch
    // with the truth, and the errors are those of a GPS-aided filter with a
    // 20 s outage (x500 IMU: metres at most, far from a broken replay's km).
    let st = r.stats.unwrap();
    assert_eq!(st.n, r.counts.epochs);
    assert_eq!(r.unmatched, 0);
    println!("replay RMSE: N {:.3} E {:.3} D {:.3} m, max N {:.3} E {:.3} m", st.rmse(0), st.rmse(1), st.rmse(2), st.max_abs[0], st.max_abs[1]);
    assert!(st.rmse(0) < 2.0 && st.rmse(1) < 2.0 && st.max_abs[2] < 5.0);
    assert!(out.join("replay_errors.png").exists());
}

#[test]
fn round_trip_through_the_formats_changes_nothing_beyond_printed_precision() {
    // GIVEN the lines of a simulation in memory and the same lines through the files
    let mut s = setup();
    s.duration_s = 20.0;
    s.cfg.jam_windows = vec![JamWindow { start_s: 5.0, end_s: 8.0, mode: JamMode::Degraded }];
    let mut mem = Collect::default();
    let g = simulate::generate(&s, &mut mem, None).unwrap();
    assert!(g.gnss_degraded > 0);
    let dir = tmp_dir("roundtrip");
    let rep = simulate::write_dataset(&s, &dir, None).unwrap();
    let imu = kfgins::read_imu(&dir.join(simulate::IMU_FILE), 7).unwrap();
    let gnss = kfgins::read_gnss(&dir.join(simulate::GNSS_FILE)).unwrap();
    let truth = kfgins::read_nav(&dir.join(simulate::TRUTH_FILE)).unwrap();
    assert_eq!((imu.len(), gnss.len(), truth.len()), (mem.imu.len(), mem.gnss.len(), mem.truth.len()));
    // THEN each value differs by at most half a unit of its last printed
    // digit, plus the f64 rounding of the decimal conversion (2 ulp).
    let ulp = |x: f64| 2.0 * f64::EPSILON * x.abs();
    let p = PRECISION;
    for ((_, a), b) in imu.iter().zip(&mem.imu) {
        assert!((a.t_s - b.t_s).abs() <= p.time_s + ulp(b.t_s));
        assert_eq!(a.dtheta_b, b.dtheta_b, "17 significant digits round-trip exactly");
        assert_eq!(a.dvel_b, b.dvel_b);
    }
    let deg = |r: f64| r.to_degrees();
    for ((_, a), b) in gnss.iter().zip(&mem.gnss) {
        assert!((a.t_s - b.t_s).abs() <= p.time_s + ulp(b.t_s));
        assert!((deg(a.pos.lat_rad) - deg(b.pos.lat_rad)).abs() <= p.latlon_deg + ulp(90.0));
        assert!((deg(a.pos.lon_rad) - deg(b.pos.lon_rad)).abs() <= p.latlon_deg + ulp(180.0));
        assert!((a.pos.h_m - b.pos.h_m).abs() <= p.height_m + ulp(b.pos.h_m));
        assert!((a.std_ned - b.std_ned).amax() <= p.std_m + ulp(b.std_ned.amax()));
    }
    for ((_, a), b) in truth.iter().zip(&mem.truth) {
        assert_eq!(a.week, b.week);
        assert!((a.sow - b.sow).abs() <= p.time_s + ulp(b.sow));
        assert!((deg(a.pos.lat_rad) - deg(b.pos.lat_rad)).abs() <= p.latlon_deg + ulp(90.0));
        assert!((deg(a.pos.lon_rad) - deg(b.pos.lon_rad)).abs() <= p.latlon_deg + ulp(180.0));
        assert!((a.pos.h_m - b.pos.h_m).abs() <= p.height_m + ulp(b.pos.h_m));
        assert!((a.v_ned - b.v_ned).amax() <= p.vel_m_s + ulp(b.v_ned.amax()));
        for k in 0..3 {
            assert!((deg(a.rpy[k]) - deg(b.rpy[k])).abs() <= p.att_deg + ulp(360.0), "angle {k}: {} vs {}", deg(a.rpy[k]), deg(b.rpy[k]));
        }
    }
    // AND the options file reads back to the same options (shortest
    // round-trip numbers; one unit conversion each way: a few ulp).
    let written = kfgins::Options::load(&rep.files[3]).unwrap();
    assert!(written.warnings.is_empty(), "{:?}", written.warnings);
    let o = written.options;
    let want = simulate::options_for(&s, &g.first_truth, &dir.join(simulate::IMU_FILE), &dir.join(simulate::GNSS_FILE), &dir.join(simulate::TRUTH_FILE));
    assert_eq!((o.imu_path.as_ref(), o.gnss_path.as_ref(), o.truth_path.as_ref()), (want.imu_path.as_ref(), want.gnss_path.as_ref(), want.truth_path.as_ref()), "paths resolved from the options file's directory");
    let rel = |x: f64, y: f64| x == y || (x - y).abs() <= 1e-14 * x.abs().max(y.abs());
    assert!(rel(o.init_pos.lat_rad, want.init_pos.lat_rad) && rel(o.init_pos.lon_rad, want.init_pos.lon_rad) && o.init_pos.h_m == want.init_pos.h_m);
    assert!(rel(o.start_s, want.start_s) && o.week == want.week && o.imu_rate_hz == want.imu_rate_hz);
    assert_eq!(o.lever_arm_b, want.lever_arm_b);
    for (x, y) in [(o.imu.gyro_noise_density, want.imu.gyro_noise_density), (o.imu.accel_bias_gm_std, want.imu.accel_bias_gm_std), (o.imu.gyro_bias_tau_s, want.imu.gyro_bias_tau_s)] {
        assert!((0..3).all(|k| rel(x[k], y[k])), "{x:?} vs {y:?}");
    }
}

/// A tiny valid data set: 5 IMU lines, 2 GNSS lines, options.
fn tiny(dir: &Path) -> PathBuf {
    let mut imu = String::new();
    for k in 0..5 {
        let t = 100.0 + 0.01 * k as f64;
        imu.push_str(&format!("{t:.3} 1e-6 0 0 0 0 -0.0980665\n"));
    }
    std::fs::write(dir.join("imu.txt"), imu).unwrap();
    std::fs::write(dir.join("gnss.txt"), "100.01 47.0 8.0 400.0 0.2 0.2 0.5\n100.03 47.0 8.0 400.0 0.2 0.2 0.5\n").unwrap();
    std::fs::write(dir.join("truth.nav"), "2300 100.02 47.0 8.0 400.0 0 0 0 0 0 0\n").unwrap();
    let setup = setup();
    let t = ins_gps_sim::types::TruthState {
        t_ns: 0,
        pos: ins_gps_sim::earth::Geodetic::from_deg(47.0, 8.0, 400.0),
        v_ned: Vector3::zeros(),
        q_nb: nalgebra::UnitQuaternion::identity(),
        omega_ib_b: Vector3::zeros(),
        f_ib_b: Vector3::zeros(),
    };
    let mut o = simulate::options_for(&setup, &t, Path::new("imu.txt"), Path::new("gnss.txt"), Path::new("truth.nav"));
    o.imu_rate_hz = 100.0;
    o.start_s = 100.0;
    let p = dir.join("options.yaml");
    std::fs::write(&p, o.to_yaml(&[])).unwrap();
    p
}

#[test]
fn bad_input_names_the_file_and_line() {
    let dir = tmp_dir("errors");
    let opts = tiny(&dir);
    let out = dir.join("out");
    // The tiny set itself replays.
    let ok = replay::compute(&replay_args(&opts, &out)).unwrap();
    assert_eq!(ok.counts.imu_used, 4);
    assert_eq!(ok.stats.unwrap().n, 1);
    let good_imu = std::fs::read_to_string(dir.join("imu.txt")).unwrap();
    let good_gnss = std::fs::read_to_string(dir.join("gnss.txt")).unwrap();
    let cases: Vec<(&str, String, String)> = vec![
        ("imu.txt", good_imu.replacen("100.020 1e-6 0 0 0 0 -0.0980665", "100.020 1e-6 0 0 0 -0.0980665", 1), "imu.txt:3: IMU file: expected 7 columns, got 6".into()),
        ("imu.txt", good_imu.replacen("100.030", "100.015", 1), "imu.txt:4: IMU file: time 100.015 s is not after the previous line's (line 3)".into()),
        ("imu.txt", good_imu.replacen("100.010 1e-6", "100.010 NaN", 1), "imu.txt:2: IMU file: column 2: NaN is not finite".into()),
        ("imu.txt", good_imu.replacen("100.010 1e-6", "100.010 1e-6x", 1), "imu.txt:2: IMU file: column 2: '1e-6x' is not a number".into()),
        ("gnss.txt", good_gnss.replacen("0.5\n", "nan\n", 1), "gnss.txt:1: GNSS file: column 7: nan is not finite".into()),
        ("gnss.txt", good_gnss.replacen("100.03", "100.00", 1), "gnss.txt:2: GNSS file: time 100 s is not after".into()),
        ("gnss.txt", good_gnss.replacen(" 0.5\n", "\n", 1), "gnss.txt:1: GNSS file: expected 7 or 13 columns, got 6".into()),
        ("truth.nav", "2300 100.02 47.0 8.0 400.0 0 0 0 0 0\n".into(), "truth.nav:1: nav file: expected 11 columns, got 10".into()),
    ];
    for (file, text, want) in cases {
        std::fs::write(dir.join(file), &text).unwrap();
        let e = replay::compute(&replay_args(&opts, &out)).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&format!("{}", dir.join(want.split(':').next().unwrap()).display())), "{msg}");
        assert!(msg.contains(&want), "want '{want}' in: {msg}");
        assert_eq!(e.exit_code(), 2, "{msg}");
        // Restore.
        std::fs::write(dir.join("imu.txt"), &good_imu).unwrap();
        std::fs::write(dir.join("gnss.txt"), &good_gnss).unwrap();
        std::fs::write(dir.join("truth.nav"), "2300 100.02 47.0 8.0 400.0 0 0 0 0 0 0\n").unwrap();
    }
    // A missing file is named.
    let mut a = replay_args(&opts, &out);
    a.gnss = Some(dir.join("nope.txt"));
    let msg = replay::compute(&a).unwrap_err().to_string();
    assert!(msg.contains("nope.txt") && msg.contains("No such file"), "{msg}");
    let msg = replay::compute(&replay_args(&dir.join("missing.yaml"), &out)).unwrap_err().to_string();
    assert!(msg.contains("missing.yaml") && msg.contains("No such file"), "{msg}");
    // An options file with a bad line.
    let text = std::fs::read_to_string(&opts).unwrap().replace("initvel: [ 0.0, 0.0, 0.0 ]", "initvel: [ 0.0, 0.0 ]");
    std::fs::write(dir.join("bad.yaml"), &text).unwrap();
    let line = text.lines().position(|l| l.starts_with("initvel")).unwrap() + 1;
    let msg = replay::compute(&replay_args(&dir.join("bad.yaml"), &out)).unwrap_err().to_string();
    assert!(msg.contains(&format!("bad.yaml:{line}: initvel: expected 3 values, got 2")), "{msg}");
}

#[test]
fn the_binary_reports_bad_input_with_exit_code_2() {
    let dir = tmp_dir("binary");
    let opts = tiny(&dir);
    let good = std::fs::read_to_string(dir.join("imu.txt")).unwrap();
    std::fs::write(dir.join("imu.txt"), good.replacen("100.030", "100.030 7", 1)).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ins_gps_offline"))
        .args(["replay", &opts.display().to_string(), "--quiet", "--out", &dir.join("out").display().to_string()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("imu.txt:4: IMU file: expected 7 columns, got 8"), "{err}");
    // Nothing panicked.
    assert!(!err.contains("panicked"), "{err}");
}

/// Removes its directory when dropped (the test leaves nothing behind).
struct TmpDir(PathBuf);
impl Drop for TmpDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The GNSS file of `dir` rewritten in the 13-column format with the truth
/// velocity at each fix time (std 0.06 / 0.06 / 0.158 m/s).
fn gnss_with_velocity(dir: &Path) -> PathBuf {
    let gnss = kfgins::read_gnss(&dir.join(simulate::GNSS_FILE)).unwrap();
    let mut truth = replay::TruthTrack::new(kfgins::read_nav(&dir.join(simulate::TRUTH_FILE)).unwrap().into_iter().map(|(_, l)| l).collect());
    let mut text = String::new();
    for (_, g) in &gnss {
        let v = truth.at(g.t_s).expect("truth at every fix").v_ned;
        text.push_str(&format!(
            "{:.9} {:.12} {:.12} {:.8} {:.9} {:.9} {:.9} {} {} {} 0.06 0.06 0.158\n",
            g.t_s,
            g.pos.lat_rad.to_degrees(),
            g.pos.lon_rad.to_degrees(),
            g.pos.h_m,
            v.x,
            v.y,
            v.z,
            g.std_ned.x,
            g.std_ned.y,
            g.std_ned.z
        ));
    }
    let p = dir.join("gnss13.txt");
    std::fs::write(&p, text).unwrap();
    p
}

/// GIVEN 40 s of the drone flight in the KF-GINS formats (GPS 10 Hz from
/// sow 345600.5)
/// WHEN replay runs with the issue-9 flags
/// THEN each flag does what it says, and what cannot be honoured is an error.
#[test]
fn replay_flags_outage_gate_reset_velocity_and_initial_errors() {
    let mut s = setup();
    s.duration_s = 40.0;
    s.cfg.jam_windows.clear();
    let dir = TmpDir(tmp_dir("flags"));
    let d = &dir.0;
    simulate::write_dataset(&s, d, None).unwrap();
    let opts = d.join(simulate::OPTIONS_FILE);
    let out = d.join("out");
    let base = || replay_args(&opts, &out);

    // --gnss-outage: the 100 fixes of 10 s (t = 10 .. 20 s) are left out; the
    // outage is longer than outage_reset_timeout_s (7 s): one reset.
    let outage = (345_610.45, 345_620.45);
    let r = replay::compute(&ReplayArgs { gnss_outage: vec![outage], ..base() }).unwrap();
    assert_eq!(r.counts.gnss_in_outages, 100);
    assert_eq!(r.counts.gnss_fed, r.gnss_lines as u64 - 100 - 1, "all others fed (the first, at the start time, is not)");
    assert_eq!(r.counts.resets, 1);
    // --no-reset: the same outage ends without a reset; the gate off too.
    let r = replay::compute(&ReplayArgs { gnss_outage: vec![outage], no_reset: true, ..base() }).unwrap();
    assert_eq!(r.counts.resets, 0);
    let r_off = replay::compute(&ReplayArgs { gnss_outage: vec![outage], no_reset: true, gate_sigma: f64::INFINITY, ..base() }).unwrap();
    assert_eq!((r_off.counts.resets, r_off.counts.gnss_fused), (0, r_off.counts.gnss_fed), "no gate: every fix fused");
    assert_eq!(replay::parse_gate("off"), Ok(f64::INFINITY));
    assert_eq!(replay::parse_gate("3"), Ok(3.0));
    assert!(replay::parse_gate("0.1").is_err() && replay::parse_gate("x").is_err());
    assert_eq!(replay::parse_outage("10:20.5"), Ok((10.0, 20.5)));
    assert!(replay::parse_outage("20:10").is_err() && replay::parse_outage("10").is_err() && replay::parse_outage("a:b").is_err());

    // --fuse-gnss-velocity needs a 13-column file: an error naming the file.
    let e = replay::compute(&ReplayArgs { fuse_gnss_velocity: true, ..base() }).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("gnss.txt:1: --fuse-gnss-velocity needs the 13-column GNSS format"), "{e}");
    // With velocities the velocity error is smaller than without them (same data).
    let g13 = gnss_with_velocity(d);
    let pos_only = replay::compute(&ReplayArgs { gnss: Some(g13.clone()), ..base() }).unwrap();
    let with_vel = replay::compute(&ReplayArgs { gnss: Some(g13), fuse_gnss_velocity: true, ..base() }).unwrap();
    let vel_rmse = |r: &replay::ReplayReport| (3..6).map(|i| r.stats.as_ref().unwrap().rmse(i).powi(2)).sum::<f64>().sqrt();
    println!("velocity RMSE: position only {:.4} m/s, with GNSS velocity {:.4} m/s", vel_rmse(&pos_only), vel_rmse(&with_vel));
    assert!(vel_rmse(&with_vel) < vel_rmse(&pos_only));

    // Initial IMU errors: from the options file or from the flags, the same run.
    let text = std::fs::read_to_string(&opts).unwrap();
    let with_bias = text.replace("initgyrbias: [ 0.0, 0.0, 0.0 ]", "initgyrbias: [ 36.0, -72.0, 108.0 ]");
    assert_ne!(with_bias, text);
    let opts_b = d.join("options_bias.yaml");
    std::fs::write(&opts_b, &with_bias).unwrap();
    let nav = |a: ReplayArgs| {
        replay::compute(&a).unwrap();
        std::fs::read_to_string(out.join(replay::NAV_FILE)).unwrap()
    };
    let from_file = nav(replay_args(&opts_b, &out));
    let from_flag = nav(ReplayArgs { init_gyro_bias: Some([36.0, -72.0, 108.0]), ..base() });
    let none = nav(base());
    assert_eq!(from_file, from_flag);
    assert_ne!(from_file, none, "the initial bias changes the solution");
    let o = Options::load(&opts_b).unwrap().options;
    assert!((o.init_imu_errors.gyro_bias.y - (-72.0f64).to_radians() / 3600.0).abs() < 1e-18);

    // A scale-factor std cannot be honoured by 15 states: an error naming it; 21 states take it.
    let e = replay::compute(&ReplayArgs { init_gyro_scale_std: Some([100.0; 3]), ..base() }).unwrap_err();
    assert!(e.to_string().contains("--init-gyro-scale-std") && e.to_string().contains("--states 21"), "{e}");
    assert_eq!(e.exit_code(), 2);
    replay::compute(&ReplayArgs { init_gyro_scale_std: Some([100.0; 3]), states: replay::States::TwentyOne, ..base() }).unwrap();
    let with_sgstd = text.replace("initsgstd: [ 0.0, 0.0, 0.0 ]", "initsgstd: [ 300.0, 300.0, 300.0 ]");
    assert_ne!(with_sgstd, text);
    std::fs::write(&opts_b, &with_sgstd).unwrap();
    let e = replay::compute(&replay_args(&opts_b, &out)).unwrap_err();
    assert!(e.to_string().contains("initsgstd"), "{e}");

    // A missing options file is bad input (exit 2), named.
    let e = replay::compute(&replay_args(&d.join("nope.yaml"), &out)).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("nope.yaml"), "{e}");
}

#[test]
fn replay_does_not_offer_options_that_do_nothing() {
    let o = Command::new(env!("CARGO_BIN_EXE_ins_gps_offline")).args(["replay", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{help}");
    for absent in ["--params-file", "--seed", "--param"] {
        assert!(!help.contains(absent), "replay --help offers {absent}:\n{help}");
    }
    for present in ["--gnss-outage", "--gate-sigma", "--no-reset", "--fuse-gnss-velocity", "--init-gyro-bias", "--init-accel-scale-std", "--imu-preset"] {
        assert!(help.contains(present), "replay --help lacks {present}:\n{help}");
    }
}
