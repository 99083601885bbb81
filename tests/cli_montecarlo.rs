//! `montecarlo` on a small case: 8 runs x 60 s of the drone flight with a
//! 10 s GPS denial. The outputs exist and are non-trivial, the band
//! statistics agree with an independent recomputation from the runs, and the
//! result does not depend on the number of threads.

mod tmp_support;
use tmp_support::TempDir;

use std::process::Command;

use ins_gps_sim::analysis::chi2;
use ins_gps_sim::cli::montecarlo::{self, band_stats, McSetup, Window};
use ins_gps_sim::cli::replay::States;
use ins_gps_sim::config::{JamMode, JamWindow, SimConfig};
use ins_gps_sim::plot::png_dimensions;

const RUNS: usize = 8;
const DURATION_S: f64 = 60.0;

fn tmp_dir(name: &str) -> TempDir {
    TempDir::new(&format!("cli_mc_{name}"))
}

fn setup() -> McSetup {
    let configs = (0..RUNS as u64)
        .map(|i| SimConfig { seed: 11 + i, jam_windows: vec![JamWindow { start_s: 30.0, end_s: 40.0, mode: JamMode::Denied }], ..SimConfig::default() })
        .collect();
    McSetup::new(configs, States::Fifteen, 0.0, DURATION_S, 1.0, 11)
}

#[test]
fn small_run_outputs_band_statistics_and_thread_independence() {
    let s = setup();
    // WHEN the runs go on 1 and on 2 threads
    let one = montecarlo::compute_setup(&s, 1, true).unwrap();
    let two = montecarlo::compute_setup(&s, 2, true).unwrap();
    assert!(!one.interrupted && one.runs.len() == RUNS);
    let (d1, d2) = (tmp_dir("t1"), tmp_dir("t2"));
    let f1 = montecarlo::write_outputs(&one, &d1, false).unwrap();
    let f2 = montecarlo::write_outputs(&two, &d2, false).unwrap();
    // THEN the CSV files are identical byte for byte (every number printed
    // in its shortest round-trip form, so any difference would show)
    for name in ["montecarlo.csv", "montecarlo_summary.csv"] {
        let a = std::fs::read(d1.join(name)).unwrap();
        let b = std::fs::read(d2.join(name)).unwrap();
        assert!(a == b, "{name} differs between 1 and 2 threads");
    }
    for (a, b) in one.runs.iter().zip(&two.runs) {
        assert_eq!(a.seed, b.seed);
        assert_eq!(a.imu_samples, b.imu_samples);
    }
    // AND the files are there and non-trivial
    assert_eq!(f1.len(), 3);
    let csv = std::fs::read_to_string(d1.join("montecarlo.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 61, "header + epochs 0..=60 s");
    let png = d1.join("montecarlo.png");
    assert_eq!(png_dimensions(&png).unwrap(), (1800, 1250));
    let size = std::fs::metadata(&png).unwrap().len();
    assert!(size > 50_000, "PNG of {size} bytes is suspiciously small");
    assert!(f2.iter().all(|f| f.exists()));

    // AND the band statistics are those of an independent recomputation from
    // the runs: average of the 3-dof position NEES over the runs at each epoch
    // where all runs have a solution, band chi2.ppf(0.025/0.975, 3 M) / M.
    let (lo, hi) = (chi2::quantile(0.025, 3.0 * RUNS as f64) / RUNS as f64, chi2::quantile(0.975, 3.0 * RUNS as f64) / RUNS as f64);
    let (mut total, mut inside, mut jam_total, mut jam_inside) = (0, 0, 0, 0);
    for k in 0..s.n_epochs() {
        let v: Vec<f64> = one.runs.iter().map(|r| r.nees[k][0]).collect();
        if !v.iter().all(|x| x.is_finite()) || !one.runs.iter().all(|r| r.nees[k].iter().all(|x| x.is_finite())) {
            continue;
        }
        let avg = v.iter().sum::<f64>() / RUNS as f64;
        let ok = avg >= lo && avg <= hi;
        total += 1;
        inside += ok as usize;
        let t = k as f64;
        if (30.0..40.0).contains(&t) {
            jam_total += 1;
            jam_inside += ok as usize;
        }
    }
    let b = band_stats(&one.epochs, RUNS, Window::All);
    assert_eq!((b[0].total, b[0].inside), (total, inside));
    let j = band_stats(&one.epochs, RUNS, Window::Jammed);
    assert_eq!((j[0].total, j[0].inside), (jam_total, jam_inside));
    assert_eq!(jam_total, 10, "epochs 30..39 s are jammed");
    // The filter initialises at the fix at 1 s (1 s of levelling and 1 s of
    // healthy GPS, both from t = 0): epoch 0 is excluded, epochs 1..=60 count.
    assert_eq!(total, 60, "NEES epochs");
    // No NIS while GPS is denied.
    assert!(one.epochs.iter().filter(|e| e.jammed).all(|e| e.n_nis == 0));
    println!(
        "position NEES inside its band at {inside}/{total} epochs; velocity {}/{}, attitude {}/{}, NIS {}/{}",
        b[1].inside, b[1].total, b[2].inside, b[2].total, b[3].inside, b[3].total
    );
}

#[test]
fn the_binary_runs_and_rejects_bad_options() {
    let dir = tmp_dir("bin");
    let exe = env!("CARGO_BIN_EXE_ins_gps_offline");
    let o = Command::new(exe)
        .args(["montecarlo", "--runs", "2", "--duration", "5", "--jam", "2:3", "--quiet", "--no-plot", "--out", &dir.display().to_string()])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("position NEES") && out.contains("IMU samples / s"), "{out}");
    assert!(dir.join("montecarlo.csv").exists() && !dir.join("montecarlo.png").exists());
    for bad in [vec!["--jam", "5:2"], vec!["--runs", "0"], vec!["--epoch", "0.01"]] {
        let mut args = vec!["montecarlo", "--quiet", "--out", dir.to_str().unwrap()];
        args.extend(bad.iter().copied());
        let o = Command::new(exe).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
