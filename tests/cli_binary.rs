//! The offline commands end to end through the dev binary `ins_gps_offline`
//! (the same `cli::Command` the main binary embeds): plot files are written
//! and are real PNGs of the stated size, and bad input gives an error that
//! names the file (and line) with exit code 2, never a panic.

mod tmp_support;
use tmp_support::TempDir;

use std::path::Path;
use std::process::{Command, Output};

use ins_gps_sim::plot::png_dimensions;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ins_gps_offline"))
}

fn tmpdir(name: &str) -> TempDir {
    TempDir::new(&format!("cli_{name}"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run ins_gps_offline")
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A PNG of the given size whose file is larger than `min_kb` (a blank or
/// text-less image of these sizes compresses to a few KB; real curves,
/// bands, labels and legends make tens of KB).
fn assert_png(path: &Path, w: u32, h: u32, min_kb: u64) {
    let len = std::fs::metadata(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).len();
    assert!(len > min_kb * 1024, "{}: only {len} bytes", path.display());
    assert_eq!(png_dimensions(path).expect("PNG header"), (w, h), "{}", path.display());
}

#[test]
fn allan_writes_plot_and_csv() {
    let out = tmpdir("allan");
    let o = run(&["allan", "--imu-preset", "x500", "--duration", "600", "--seed", "3", "--quiet", "--out", out.to_str().unwrap()]);
    let (so, se) = text(&o);
    assert!(o.status.success(), "stdout {so}\nstderr {se}");
    assert!(so.contains("Gyro: overlapping Allan deviation of preset x500"), "{so}");
    assert!(so.contains("N random walk"), "{so}");
    assert_png(&out.join("allan.png"), 1600, 700, 30);
    let csv = std::fs::read_to_string(out.join("allan.csv")).expect("allan.csv");
    assert!(csv.starts_with("tau_s,gyro_x_adev,"), "{}", &csv[..60.min(csv.len())]);
    assert!(csv.lines().count() > 30);
    assert!(out.join("allan_fit.csv").exists());
}

#[test]
fn drift_writes_plot_for_both_models() {
    let out = tmpdir("drift");
    let o = run(&["drift", "--duration", "120", "--seeds", "2", "--model", "both", "--quiet", "--out", out.to_str().unwrap()]);
    let (so, se) = text(&o);
    assert!(o.status.success(), "stdout {so}\nstderr {se}");
    for g in ["consumer", "tactical", "navigation"] {
        assert!(so.contains(g), "{so}");
    }
    assert_png(&out.join("drift.png"), 1800, 750, 40);
    assert!(std::fs::read_to_string(out.join("drift.csv")).expect("drift.csv").lines().count() > 6 * 100);
}

#[test]
fn inject_writes_plot() {
    let out = tmpdir("inject");
    let o = run(&["inject", "--duration", "40", "--quiet", "--out", out.to_str().unwrap()]);
    let (so, se) = text(&o);
    assert!(o.status.success(), "stdout {so}\nstderr {se}");
    assert!(so.contains("GPS denied from 10 s") && so.contains("Vertical channel"), "{so}");
    assert_png(&out.join("inject.png"), 2100, 1100, 60);
    assert!(out.join("inject_summary.csv").exists() && out.join("inject.csv").exists());
}

#[test]
fn allan_reads_a_csv_record() {
    // A 60 s record at 100 Hz written by the library, read back by the command.
    let out = tmpdir("allan_csv");
    let csv = out.join("imu.csv");
    let rec = ins_gps_sim::cli::csvio::ImuRecord {
        t_s: (0..6000).map(|i| i as f64 * 0.01).collect(),
        gyro: std::array::from_fn(|k| (0..6000).map(|i| 1e-4 * (((i * 7919 + k * 31) % 101) as f64 - 50.0)).collect()),
        accel: std::array::from_fn(|k| (0..6000).map(|i| 1e-3 * (((i * 104729 + k * 17) % 97) as f64 - 48.0)).collect()),
    };
    ins_gps_sim::cli::csvio::write_imu_csv(&csv, &rec).expect("write csv");
    let o = run(&["allan", "--csv", csv.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()]);
    let (so, se) = text(&o);
    assert!(o.status.success(), "stdout {so}\nstderr {se}");
    assert!(so.contains(&format!("of {}", csv.display())) && so.contains("at 100 Hz"), "{so}");
    assert_png(&out.join("allan.png"), 1600, 700, 20);
}

/// Exit code 2 and a message naming the file and line on stderr.
fn assert_input_error(args: &[&str], needle: &str) {
    let o = run(args);
    let (so, se) = text(&o);
    assert_eq!(o.status.code(), Some(2), "args {args:?}\nstdout {so}\nstderr {se}");
    assert!(se.contains(needle), "args {args:?}: stderr does not contain '{needle}':\n{se}");
    assert!(!se.contains("panicked"), "{se}");
}

#[test]
fn bad_input_names_file_and_line() {
    let dir = tmpdir("errors");
    let missing = dir.join("missing.csv");
    assert_input_error(&["allan", "--csv", missing.to_str().unwrap(), "--out", dir.to_str().unwrap()], &missing.display().to_string());

    let write = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, body).expect("write");
        p
    };
    let header = "t,gx,gy,gz,ax,ay,az\n";
    let good = "0.00,0,0,0,0,0,-9.8\n0.01,0,0,0,0,0,-9.8\n";
    let cols = write("cols.csv", &format!("{header}{good}0.02,0,0,0,0,-9.8\n"));
    assert_input_error(&["allan", "--csv", cols.to_str().unwrap()], &format!("{}:4: expected 7 columns", cols.display()));
    let nan = write("nan.csv", &format!("{header}{good}0.02,0,nan,0,0,0,-9.8\n"));
    assert_input_error(&["allan", "--csv", nan.to_str().unwrap()], &format!("{}:4: column 'gy'", nan.display()));
    let mono = write("mono.csv", &format!("{header}{good}0.005,0,0,0,0,0,-9.8\n"));
    assert_input_error(&["allan", "--csv", mono.to_str().unwrap()], &format!("{}:4: time 0.005 s is not after", mono.display()));

    // Configuration sources name their file too.
    let params = dir.join("nope.yaml");
    assert_input_error(&["drift", "--params-file", params.to_str().unwrap(), "--duration", "10", "--seeds", "1"], &params.display().to_string());
    let bad_params = write("bad.yaml", "ins_gps_sim:\n  ros__parameters:\n    SIM_GPS_POS_STD: -3.0\n");
    assert_input_error(&["inject", "--params-file", bad_params.to_str().unwrap(), "--duration", "20"], &format!("{}:3", bad_params.display()));
    assert_input_error(&["allan", "--imu-preset", "no_such_grade", "--duration", "10"], "no_such_grade");
    // Out-of-range options.
    assert_input_error(&["drift", "--duration=-5"], "--duration = -5");
    assert_input_error(&["inject", "--inject-at", "300"], "--inject-at = 300");
}
