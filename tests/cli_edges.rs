//! The offline commands' edges a new user trips over (issue 12, item 7),
//! through the real binary: each bad input stops at once with exit status 2
//! and one line naming the option or file and the reason.

mod tmp_support;

use std::process::{Command, Output};

use tmp_support::TempDir;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ins_gps_offline")).args(args).output().expect("run ins_gps_offline")
}

fn node(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ins_gps_sim"));
    c.args(args).env_remove("RUST_LOG").env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run ins_gps_sim")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit status 2, `needle` in stderr, no panic.
fn usage_error(o: &Output, needle: &str) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {e}");
    assert!(e.contains(needle), "stderr does not contain '{needle}':\n{e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn negative_numbers_reach_the_range_check_instead_of_clap_calling_them_flags() {
    for cmd in ["drift", "inject", "montecarlo", "simulate", "allan"] {
        let o = run(&[cmd, "--duration", "-5", "--quiet"]);
        let e = usage_error(&o, "--duration");
        assert!(!e.contains("unexpected argument"), "{cmd}: {e}");
        assert!(e.contains("-5"), "{cmd}: {e}");
    }
}

#[test]
fn allan_per_decade_zero_is_refused_not_made_one() {
    let d = TempDir::new("edges_pd");
    let o = run(&["allan", "--per-decade", "0", "--duration", "10", "--out", d.to_str().unwrap(), "--quiet"]);
    usage_error(&o, "--per-decade 0: must be an integer in [1, 100]");
}

#[test]
fn outputs_are_checked_before_the_computation() {
    let d = TempDir::new("edges_out");
    // A file where the output folder should be: create_dir_all fails.
    let blocker = d.file("not_a_dir", "x");
    let out = format!("{blocker}/sub");
    // 2 h of allan would take minutes: a fast failure shows the check came first.
    let t0 = std::time::Instant::now();
    let o = run(&["allan", "--out", &out, "--quiet"]);
    usage_error(&o, "cannot write there");
    assert!(t0.elapsed().as_secs_f64() < 60.0, "failed only after {:?}", t0.elapsed());
    for cmd in ["drift", "inject", "montecarlo"] {
        usage_error(&run(&[cmd, "--out", &out, "--quiet"]), "--out");
    }
    // --save-record in a folder that does not exist yet: created, the record written.
    let rec = d.join("new/deeper/rec.csv");
    let o = run(&["allan", "--duration", "20", "--save-record", rec.to_str().unwrap(), "--out", d.to_str().unwrap(), "--quiet", "--no-plot"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::metadata(&rec).is_ok_and(|m| m.len() > 1000), "record not written");
    // ... and one that can never be written fails before simulating.
    let bad = format!("{blocker}/rec.csv");
    usage_error(&run(&["allan", "--save-record", &bad, "--out", d.to_str().unwrap(), "--quiet"]), "rec.csv");
}

#[test]
fn a_garbage_preset_file_gives_a_short_error() {
    let d = TempDir::new("edges_garbage");
    let junk: String = (0..1400).map(|i| char::from(b'a' + (i % 26) as u8)).collect();
    let f = d.file("junk.yaml", &junk);
    let e = usage_error(&run(&["drift", "--imu-preset", &f, "--duration", "10", "--seeds", "1", "--quiet"]), "junk.yaml");
    let line = e.lines().find(|l| l.contains("junk.yaml")).unwrap();
    assert!(line.len() < 400, "{} characters: {line}", line.len());
}

#[test]
fn flag_errors_do_not_talk_like_the_running_node() {
    let e = usage_error(&run(&["drift", "-p", "imu_rate_hz:=5000", "--duration", "10", "--quiet"]), "imu_rate_hz");
    assert!(!e.contains("keeping"), "{e}");
    let e = usage_error(&run(&["allan", "--imu-rate", "-3", "--duration", "10", "--quiet"]), "imu_rate_hz");
    assert!(!e.contains("keeping"), "{e}");
}

#[test]
fn inject_takes_a_scenario() {
    let d = TempDir::new("edges_inject");
    let o = run(&["inject", "--scenario", "straight_cruise", "--duration", "20", "--inject-at", "5", "--out", d.to_str().unwrap(), "--quiet", "--no-plot"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("straight_cruise"));
    usage_error(&run(&["inject", "--scenario", "no_such", "--duration", "20", "--quiet"]), "no_such");
}

#[test]
fn drift_seeds_csv_has_each_time_once() {
    for dur in ["60", "300"] {
        let d = TempDir::new("edges_drift");
        let o = run(&["drift", "--duration", dur, "--seeds", "2", "--grades", "tactical", "--model", "1d", "--out", d.to_str().unwrap(), "--quiet", "--no-plot"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let csv = std::fs::read_to_string(d.join("drift_seeds.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().skip(1).collect();
        let mut uniq = rows.clone();
        uniq.sort();
        uniq.dedup();
        assert_eq!(rows.len(), uniq.len(), "--duration {dur}: repeated rows\n{csv}");
        // 2 seeds x (60 s, and 300 s when the run is longer, and the end).
        assert_eq!(rows.len(), if dur == "60" { 2 } else { 4 }, "--duration {dur}\n{csv}");
    }
}

#[test]
fn a_preset_file_is_labelled_by_its_name() {
    let d = TempDir::new("edges_label");
    let f = d.file("some_file_name.yaml", "name: my_grade\ngyro:\n  arw_deg_per_sqrt_h: 0.1\naccel:\n  vrw_m_per_s_per_sqrt_h: 0.05\n");
    let o = run(&["drift", "--grades", &f, "--duration", "20", "--seeds", "1", "--model", "1d", "--out", d.to_str().unwrap(), "--quiet", "--no-plot"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("drift.csv")).unwrap();
    assert!(csv.contains("my_grade") && !csv.contains("some_file_name"), "{csv}");
}

#[test]
fn missing_input_files_are_bad_input() {
    usage_error(&run(&["replay", "/nonexistent.yaml", "--quiet"]), "/nonexistent.yaml");
}

#[test]
fn help_texts_name_the_sources_by_title() {
    for cmd in ["allan", "drift", "inject"] {
        let o = run(&[cmd, "--help"]);
        let t = String::from_utf8_lossy(&o.stdout);
        assert!(!t.contains("seed 00") && !t.contains("Seed 00"), "{cmd} --help:\n{t}");
    }
    let o = run(&["--help"]);
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(!t.contains("seed 00") && !t.contains("Seed 00"), "{t}");
}

#[test]
fn node_help_lists_the_node_options() {
    let o = node(&["node", "--help"], &[]);
    assert!(o.status.success());
    let t = String::from_utf8_lossy(&o.stdout);
    for want in ["--params-file", "--ros-args", "ROS_DOMAIN_ID", "RUST_LOG", "--log-level"] {
        assert!(t.contains(want), "node --help lacks {want}:\n{t}");
    }
}

#[test]
fn the_node_refuses_bad_log_settings_and_a_bad_domain_with_status_2() {
    usage_error(&node(&["--ros-args", "--log-level", "verbose"], &[]), "--log-level 'verbose'");
    usage_error(&node(&[], &[("RUST_LOG", "verbose")]), "RUST_LOG 'verbose'");
    usage_error(&node(&[], &[("RUST_LOG", "info,rustdds=loud")]), "rustdds=loud");
    usage_error(&node(&[], &[("ROS_DOMAIN_ID", "999")]), "ROS_DOMAIN_ID");
    // A start-up combination the filter cannot use: refused before any DDS traffic.
    usage_error(&node(&["--ros-args", "-p", "ins.gps.noaid_timeout_s:=0.5"], &[]), "ins.gps.dead_reckoning_timeout_s");
}
