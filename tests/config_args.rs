//! Command-line parsing and the precedence of configuration sources.

mod tmp_support;
use tmp_support::TempDir;

use ins_gps_sim::config::args::{build_config, LaunchArgs};
use ins_gps_sim::config::params::ParamValue;
use ins_gps_sim::config::{presets, ConfigError, SimConfig};

/// A params file in its own self-deleting directory (keep the guard alive).
fn tmp_file(name: &str, text: &str) -> (TempDir, String) {
    let d = TempDir::new("args");
    let f = d.file(name, text);
    (d, f)
}

#[test]
fn ros_args_with_params_file_and_overrides() {
    let (_tf, f) = tmp_file("a.yaml", "/**:\n  ros__parameters:\n    SIM_GPS_POS_STD: 3.0\n    SIM_GPS_JAM_MODE: degraded\n");
    let a = LaunchArgs::parse(["--ros-args", "--params-file", &f, "-p", "SIM_GPS_POS_STD:=1", "-p", "SIM_GPS_JAM:=true"]).unwrap();
    assert_eq!(a.params_files, vec![std::path::PathBuf::from(&f)]);
    assert_eq!(a.overrides, vec![("SIM_GPS_POS_STD".to_string(), ParamValue::Integer(1)), ("SIM_GPS_JAM".to_string(), ParamValue::Bool(true))]);
    assert!(a.rest.is_empty());
    let cfg = build_config(&a).unwrap();
    assert_eq!(cfg.gps.pos_std_m, 1.0, "-p beats the file, integer accepted for a double");
    assert!(cfg.gps.jam);
    assert_eq!(cfg.gps.jam_mode, ins_gps_sim::config::JamMode::Degraded, "from the file");
}

#[test]
fn no_arguments_is_the_node_default() {
    let a = LaunchArgs::parse(Vec::<String>::new()).unwrap();
    assert_eq!(build_config(&a).unwrap(), SimConfig::default());
}

#[test]
fn precedence_files_in_order_then_overrides_in_order() {
    let (_tf1, f1) = tmp_file("p1.yaml", "/**:\n  ros__parameters:\n    SIM_GPS_ALT_STD: 1.0\n    SIM_GPS_VZ_STD: 1.0\n    imu_preset: tactical\n");
    let (_tf2, f2) = tmp_file("p2.yaml", "ins_gps_sim:\n  ros__parameters:\n    SIM_GPS_ALT_STD: 2.0\n    imu:\n      gyro:\n        x:\n          stddev: 0.5\n");
    // The -p override appears before the second --params-file on the line and still wins.
    let a = LaunchArgs::parse(["--params-file", &f1, "--ros-args", "-p", "SIM_GPS_ALT_STD:=9.0", "--params-file", &f2, "-p", "SIM_GPS_ALT_STD:=7.5"]).unwrap();
    let cfg = build_config(&a).unwrap();
    assert_eq!(cfg.gps.alt_std_m, 7.5, "last -p");
    assert_eq!(cfg.gps.vz_std_m_s, 1.0, "file 1");
    // The preset from file 1 is the base; file 2's single value overrides one field of it.
    let tactical = presets::preset_for_seed("tactical", 250.0, 1).unwrap();
    assert_eq!(cfg.imu.gyro[0].stddev, 0.5);
    assert_eq!(cfg.imu.gyro[1], tactical.gyro[1]);
    assert_eq!(cfg.imu.accel, tactical.accel);
}

#[test]
fn preset_is_converted_at_the_final_rate_and_seed() {
    let a = LaunchArgs::parse(["--preset", "adis16495", "--seed=9", "--ros-args", "-p", "imu_rate_hz:=1000"]).unwrap();
    assert_eq!(a.overrides[0], ("imu_preset".to_string(), ParamValue::String("adis16495".into())));
    assert_eq!(a.overrides[1], ("seed".to_string(), ParamValue::Integer(9)));
    let cfg = build_config(&a).unwrap();
    assert_eq!(cfg.imu_rate_hz, 1000.0);
    assert_eq!(cfg.seed, 9);
    assert_eq!(cfg.imu, presets::preset_for_seed("adis16495", 1000.0, 9).unwrap());
}

#[test]
fn an_explicit_rate_beats_the_sdf_update_rate() {
    let sdf = concat!(env!("CARGO_MANIFEST_DIR"), "/params/x500_imu.sdf");
    let cfg = build_config(&LaunchArgs::parse(["--imu-sdf", sdf]).unwrap()).unwrap();
    assert_eq!((cfg.imu_rate_hz, cfg.imu_source.sdf.as_str(), cfg.imu_source.preset.as_str()), (250.0, sdf, ""));
    let cfg = build_config(&LaunchArgs::parse(["--imu-sdf", sdf, "--ros-args", "-p", "imu_rate_hz:=500.0"]).unwrap()).unwrap();
    assert_eq!(cfg.imu_rate_hz, 500.0);
    assert_eq!(cfg.imu, presets::X500_IMU, "SDF stddev is per sample: unchanged by the rate");
}

#[test]
fn our_flags_and_the_rest() {
    let a = LaunchArgs::parse(["drift", "--grades", "tactical", "--scenario", "straight_cruise", "--out=/tmp/x.png"]).unwrap();
    assert_eq!(a.rest, vec!["drift", "--grades", "tactical", "--out=/tmp/x.png"]);
    assert_eq!(a.overrides, vec![("scenario".to_string(), ParamValue::String("straight_cruise".into()))]);
}

#[test]
fn command_line_errors_say_which_parameter_and_why() {
    let e = build_config(&LaunchArgs::parse(["--ros-args", "-p", "SIM_GPS_POS_STD:=-1"]).unwrap()).unwrap_err();
    assert!(matches!(e, ConfigError::CommandLine { .. }));
    assert_eq!(e.to_string(), "command line: parameter 'SIM_GPS_POS_STD': SIM_GPS_POS_STD must be a finite number in [0, 100] m, got -1.0");
    let e = build_config(&LaunchArgs::parse(["--ros-args", "-p", "a:=1"]).unwrap()).unwrap_err().to_string();
    assert_eq!(e, "command line: parameter 'a': unknown parameter 'a'");
    let e = build_config(&LaunchArgs::parse(["--seed", "-3"]).unwrap()).unwrap_err().to_string();
    assert!(e.contains("seed must be an integer in [0, "), "{e}");
    let e = build_config(&LaunchArgs::parse(["--preset", "gold"]).unwrap()).unwrap_err().to_string();
    assert!(e.contains("imu_preset must be a built-in preset (x500, consumer"), "{e}");
    let e = build_config(&LaunchArgs::parse(["--params-file", "/nonexistent/f.yaml"]).unwrap()).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/f.yaml"), "{e}");
    let (_tf, f) = tmp_file("bad.yaml", "/**:\n  ros__parameters:\n    SIM_GPS_USED: 99\n");
    let e = build_config(&LaunchArgs::parse(["--params-file", &f]).unwrap()).unwrap_err().to_string();
    assert_eq!(e, format!("{f}:3: parameter 'SIM_GPS_USED': SIM_GPS_USED must be an integer in [0, 50] satellites, got 99"));
    assert!(LaunchArgs::parse(["--params-file"]).unwrap_err().to_string().contains("--params-file needs a value"));
    assert!(LaunchArgs::parse(["--ros-args", "-r", "__node:=9bad"]).unwrap_err().to_string().contains("invalid node name"));
}

#[test]
fn node_name_remap_selects_the_params_section() {
    let (_tf, f) = tmp_file("named.yaml", "/drone1/sim2:\n  ros__parameters:\n    SIM_GPS_POS_STD: 4.0\n");
    let a = LaunchArgs::parse(["--ros-args", "-r", "__node:=sim2", "-r", "__ns:=/drone1", "--params-file", &f]).unwrap();
    assert_eq!(a.node.fully_qualified(), "/drone1/sim2");
    assert_eq!(build_config(&a).unwrap().gps.pos_std_m, 4.0);
    // Without the remap the section is not ours: an error, not silence.
    let e = build_config(&LaunchArgs::parse(["--params-file", &f]).unwrap()).unwrap_err().to_string();
    assert!(e.contains("no section for node '/ins_gps_sim'"), "{e}");
}
