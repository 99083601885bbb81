//! ROS 2 params files: the shipped example, round trips, node sections and
//! error messages naming file, line, parameter and reason.

use ins_gps_sim::config::args::build_config_from_values;
use ins_gps_sim::config::file::{self, parse_params_yaml, NodeId};
use ins_gps_sim::config::params::{self, ParamValue};
use ins_gps_sim::config::{ConfigError, SimConfig};

fn node() -> NodeId {
    NodeId::default()
}

fn values(entries: &[file::FileParam]) -> Vec<(String, ParamValue)> {
    entries.iter().map(|e| (e.name.clone(), e.value.clone())).collect()
}

#[test]
fn shipped_params_file_holds_the_defaults() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("params/ins_gps_sim.yaml");
    let entries = file::load_params_file(&path, &node()).unwrap();
    let d = SimConfig::default();
    assert!(entries.len() >= 18, "{}", entries.len());
    for e in &entries {
        let default = params::get(&d, &e.name).unwrap_or_else(|| panic!("unknown {}", e.name));
        // Integers in the file are fine for doubles (e.g. 250 for imu_rate_hz); compare as applied.
        let mut c = d.clone();
        params::apply(&mut c, &e.name, &e.value).unwrap();
        assert_eq!(params::get(&c, &e.name).unwrap(), default, "{} in the shipped file is not the default", e.name);
        assert!(e.line.is_some(), "{} located", e.name);
    }
    // It must not pin imu.* values (that would override -p imu_preset:=...).
    assert!(entries.iter().all(|e| !e.name.starts_with("imu.")));
    assert_eq!(build_config_from_values(&values(&entries)).unwrap(), d);
}

#[test]
fn round_trip_of_a_changed_config() {
    let mut vals = vec![
        ("seed".to_string(), ParamValue::Integer(77)),
        ("imu_preset".into(), ParamValue::String("adis16495".into())),
        ("imu_rate_hz".into(), ParamValue::Double(400.0)),
        ("SIM_GPS_POS_STD".into(), ParamValue::Double(5.0)),
        ("SIM_GPS_JAM".into(), ParamValue::Bool(true)),
        ("SIM_GPS_JAM_MODE".into(), ParamValue::String("degraded".into())),
        ("scenario".into(), ParamValue::String("straight_cruise".into())),
        ("world_frame_id".into(), ParamValue::String("odom".into())),
    ];
    let cfg = build_config_from_values(&vals).unwrap();
    let mut cfg2 = cfg.clone();
    params::apply(&mut cfg2, "imu.gyro.z.stddev", &ParamValue::Double(1.0 / 3.0 * 1e-3)).unwrap();
    vals.clear();
    let text = file::config_to_params_yaml(&cfg2);
    let entries = parse_params_yaml(&text, "roundtrip.yaml", &node()).unwrap();
    assert_eq!(entries.len(), params::params().len());
    let back = build_config_from_values(&values(&entries)).unwrap();
    assert_eq!(back, cfg2);
    assert_ne!(back, SimConfig::default());
}

#[test]
fn node_sections() {
    let body = "  ros__parameters:\n    SIM_GPS_POS_STD: 3.0\n";
    for key in ["ins_gps_sim", "/ins_gps_sim", "/**", "\"/**\"", "/**/ins_gps_sim"] {
        let v = parse_params_yaml(&format!("{key}:\n{body}"), "f.yaml", &node()).unwrap();
        assert_eq!(v.len(), 1, "{key}");
    }
    // Namespaced node, nested form and flat form.
    let ns = NodeId { name: "sim".into(), namespace: "/drone1".into() };
    assert_eq!(parse_params_yaml(&format!("/drone1/sim:\n{body}"), "f", &ns).unwrap().len(), 1);
    assert_eq!(parse_params_yaml("drone1:\n  sim:\n    ros__parameters:\n      seed: 4\n", "f", &ns).unwrap()[0].value, ParamValue::Integer(4));
    // Other nodes' sections are skipped; only-other-nodes is an error.
    let two = format!("other_node:\n  ros__parameters:\n    foo: 1\n/ins_gps_sim:\n{body}");
    assert_eq!(parse_params_yaml(&two, "f", &node()).unwrap().len(), 1);
    let e = parse_params_yaml(&format!("other_node:\n{body}"), "f.yaml", &node()).unwrap_err().to_string();
    assert!(e.contains("f.yaml") && e.contains("no section for node '/ins_gps_sim'") && e.contains("other_node"), "{e}");
}

fn err_of(text: &str) -> ConfigError {
    let entries = match parse_params_yaml(text, "p.yaml", &node()) {
        Ok(e) => e,
        Err(e) => return e,
    };
    let mut cfg = SimConfig::default();
    file::apply_params(&mut cfg, &entries, "p.yaml").unwrap_err()
}

#[test]
fn errors_name_file_line_parameter_and_reason() {
    let e = err_of("/**:\n  ros__parameters:\n    seed: 1\n    SIM_GPS_POS_STD: .nan\n").to_string();
    assert_eq!(e, "p.yaml:4: parameter 'SIM_GPS_POS_STD': SIM_GPS_POS_STD must be a finite number in [0, 100] m, got NaN");
    let e = err_of("/**:\n  ros__parameters:\n    imu:\n      gyro:\n        x:\n          stdev: 1e-4\n").to_string();
    assert!(e.starts_with("p.yaml:6: parameter 'imu.gyro.x.stdev': unknown parameter") && e.contains("did you mean 'imu.gyro.x.stddev'"), "{e}");
    let e = err_of("/**:\n  ros__parameters:\n    SIM_GPS_JAM: \"yes\"\n").to_string();
    assert!(e.starts_with("p.yaml:3: parameter 'SIM_GPS_JAM'") && e.contains("true or false"), "{e}");
    let e = err_of("/**:\n  ros__parameters:\n    SIM_GPS_USED: [1, 2]\n").to_string();
    assert!(e.starts_with("p.yaml:3: parameter 'SIM_GPS_USED': arrays are not supported"), "{e}");
    let e = err_of("/**:\n  ros__parameters:\n    seed:\n").to_string();
    assert!(e.contains("parameter 'seed': no value"), "{e}");
    let e = err_of("/**:\n  ros__parameters:\n    seed: 1\n   bad indent: [\n").to_string();
    assert!(e.starts_with("p.yaml:4:"), "YAML syntax error with its line: {e}");
    let e = err_of("/**:\n  SIM_GPS_JAM: true\n").to_string();
    assert!(e.contains("p.yaml:2") && e.contains("not a node section"), "{e}");
    let e = err_of("- a\n- b\n").to_string();
    assert!(e.contains("p.yaml") && e.contains("mapping"), "{e}");
    let e = file::load_params_file(std::path::Path::new("/nonexistent/p.yaml"), &node()).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/p.yaml") && e.contains("cannot read"), "{e}");
}

#[test]
fn dotted_keys_and_flow_maps_are_the_same_names() {
    let a = parse_params_yaml("/**:\n  ros__parameters:\n    imu.gyro.x.stddev: 0.001\n", "f", &node()).unwrap();
    let b = parse_params_yaml("/**:\n  ros__parameters:\n    imu: {gyro: {x: {stddev: 0.001}}}\n", "f", &node()).unwrap();
    assert_eq!(values(&a), values(&b));
    assert_eq!(a[0].line, Some(3));
}
