//! The parameter registry: defaults, validation reasons, apply atomicity,
//! start-up-only parameters.

use ins_gps_sim::config::params::{self, Check, ParamKind, ParamValue};
use ins_gps_sim::config::{presets, JamMode, SimConfig};

#[test]
fn defaults_are_the_simconfig_defaults_and_the_issue_numbers() {
    let d = SimConfig::default();
    for spec in params::specs() {
        assert_eq!(Some(spec.default.clone()), params::get(&d, &spec.name), "{}", spec.name);
        assert_eq!(spec.default.kind(), spec.kind, "{}", spec.name);
        // Every default is itself valid.
        params::validate(&d, &spec.name, &spec.default).unwrap_or_else(|e| panic!("{e}"));
    }
    let want = [
        ("SIM_GPS_POS_STD", ParamValue::Double(0.2)),
        ("SIM_GPS_ALT_STD", ParamValue::Double(0.5)),
        ("SIM_GPS_VXY_STD", ParamValue::Double(0.06)),
        ("SIM_GPS_VZ_STD", ParamValue::Double(0.158)),
        ("SIM_GPS_JAM", ParamValue::Bool(false)),
        ("SIM_GPS_JAM_MODE", ParamValue::String("denied".into())),
        ("SIM_GPS_USED", ParamValue::Integer(10)),
        ("imu_rate_hz", ParamValue::Double(250.0)),
        ("gps_rate_hz", ParamValue::Double(10.0)),
        ("imu_preset", ParamValue::String("x500".into())),
        ("imu.gyro.x.stddev", ParamValue::Double(0.0000436)),
        ("imu.accel.z.dynamic_bias_stddev", ParamValue::Double(0.000049)),
        ("imu.gyro.y.dynamic_bias_correlation_time", ParamValue::Double(400.0)),
        ("imu_frame_id", ParamValue::String("imu_link".into())),
    ];
    for (name, v) in want {
        assert_eq!(params::get(&d, name), Some(v), "{name}");
    }
}

/// Values of the wrong type for a parameter of kind `k`.
fn wrong_types(k: ParamKind) -> Vec<ParamValue> {
    let all = [ParamValue::Bool(true), ParamValue::Integer(3), ParamValue::Double(0.5), ParamValue::String("x".into())];
    all.into_iter()
        .filter(|v| v.kind() != k && !(k == ParamKind::Double && v.kind() == ParamKind::Integer))
        .collect()
}

/// Bad values inside the type (out of range, non-finite, malformed strings).
fn bad_values(p: &params::Param) -> Vec<ParamValue> {
    match &p.check {
        Check::Float { lo, hi } => {
            let span = (hi - lo).max(1.0);
            vec![
                ParamValue::Double(f64::NAN),
                ParamValue::Double(f64::INFINITY),
                ParamValue::Double(f64::NEG_INFINITY),
                ParamValue::Double(lo - 1e-3 * span),
                ParamValue::Double(hi + 1e-3 * span),
            ]
        }
        Check::Int { lo, hi } => {
            let mut v = Vec::new();
            if *lo > i64::MIN {
                v.push(ParamValue::Integer(lo - 1));
            }
            if *hi < i64::MAX {
                v.push(ParamValue::Integer(hi + 1));
            }
            v
        }
        Check::OneOf(_) => vec![ParamValue::String("sometimes".into()), ParamValue::String(String::new())],
        Check::FrameId => ["", "/imu_link", "imu link", "a//b", "imu/"].iter().map(|s| ParamValue::String((*s).into())).collect(),
        Check::Preset => vec![ParamValue::String("bogus".into()), ParamValue::String("model.sdf".into())],
        Check::IntOneOf(opts) => (opts.iter().min().unwrap() - 1..=opts.iter().max().unwrap() + 1).filter(|i| !opts.contains(i)).map(ParamValue::Integer).collect(),
        Check::FilterImu => vec![ParamValue::String("bogus".into()), ParamValue::String(String::new()), ParamValue::String("model.sdf".into())],
        Check::Any | Check::AnyString | Check::OptionalPath => vec![],
    }
}

#[test]
fn every_parameter_rejects_bad_values_with_range_name_and_value_and_keeps_cfg() {
    let mut checked = 0;
    for p in params::params() {
        let range = p.range_text();
        let mut bad = wrong_types(p.kind);
        bad.extend(bad_values(p));
        for v in bad {
            let mut cfg = SimConfig::default();
            let before = cfg.clone();
            let e = params::validate(&cfg, &p.name, &v).expect_err(&format!("{} accepted {v:?}", p.name));
            assert!(e.starts_with(&format!("{} must be ", p.name)), "{e}");
            assert!(e.contains(&range), "reason names the range: {e}");
            assert!(e.contains("got "), "reason names the value: {e}");
            assert!(e.contains(&format!("keeping {}", p.get(&cfg))), "reason names the kept value: {e}");
            let e2 = params::apply(&mut cfg, &p.name, &v).unwrap_err();
            assert_eq!(e, e2);
            assert_eq!(cfg, before, "{} changed the config on error", p.name);
            checked += 1;
        }
    }
    assert!(checked > 400, "{checked}");
}

#[test]
fn bad_value_reasons_read_well() {
    let cfg = SimConfig::default();
    let r = |n: &str, v: ParamValue| params::validate(&cfg, n, &v).unwrap_err();
    assert_eq!(r("SIM_GPS_POS_STD", ParamValue::Double(f64::NAN)), "SIM_GPS_POS_STD must be a finite number in [0, 100] m, got NaN; keeping 0.2");
    assert_eq!(r("SIM_GPS_VZ_STD", ParamValue::Double(-1.0)), "SIM_GPS_VZ_STD must be a finite number in [0, 100] m/s, got -1.0; keeping 0.158");
    assert_eq!(r("SIM_GPS_JAM", ParamValue::String("yes".into())), "SIM_GPS_JAM must be true or false, got the string 'yes'; keeping false");
    assert_eq!(r("SIM_GPS_JAM_MODE", ParamValue::String("off".into())), "SIM_GPS_JAM_MODE must be one of denied, degraded, got 'off'; keeping 'denied'");
    assert_eq!(r("SIM_GPS_USED", ParamValue::Integer(51)), "SIM_GPS_USED must be an integer in [0, 50] satellites, got 51; keeping 10");
    assert_eq!(r("seed", ParamValue::Double(1.5)), "seed must be an integer in [0, 9223372036854775807], got the double 1.5; keeping 1");
    assert_eq!(r("imu_rate_hz", ParamValue::Double(f64::INFINITY)), "imu_rate_hz must be a finite number in [1, 2000] Hz, got inf; keeping 250.0");
    assert!(r("nope", ParamValue::Bool(true)).starts_with("unknown parameter 'nope'"));
}

#[test]
fn good_values_apply_and_integers_are_accepted_for_doubles() {
    let mut cfg = SimConfig::default();
    params::apply(&mut cfg, "SIM_GPS_POS_STD", &ParamValue::Integer(5)).unwrap();
    assert_eq!(cfg.gps.pos_std_m, 5.0);
    assert_eq!(params::get(&cfg, "SIM_GPS_POS_STD"), Some(ParamValue::Double(5.0)));
    params::apply(&mut cfg, "SIM_GPS_JAM", &ParamValue::Bool(true)).unwrap();
    params::apply(&mut cfg, "SIM_GPS_JAM_MODE", &ParamValue::String("degraded".into())).unwrap();
    assert!(cfg.gps.jam);
    assert_eq!(cfg.gps.jam_mode, JamMode::Degraded);
    params::apply(&mut cfg, "SIM_GPS_USED", &ParamValue::Integer(3)).unwrap();
    assert_eq!(cfg.gps.num_sats, 3);
    params::apply(&mut cfg, "imu.accel.y.bias_mean", &ParamValue::Double(-0.01)).unwrap();
    assert_eq!(cfg.imu.accel[1].bias_mean, -0.01);
    params::apply(&mut cfg, "imu.gyro.misalignment.zx", &ParamValue::Double(1e-3)).unwrap();
    assert_eq!(cfg.imu.gyro_errors.misalignment[4], 1e-3);
    params::apply(&mut cfg, "imu.gyro.g_sensitivity.yz", &ParamValue::Double(2e-5)).unwrap();
    assert_eq!(cfg.imu.gyro_g_sensitivity[5], 2e-5);
    params::apply(&mut cfg, "imu.accel.scale_factor.z", &ParamValue::Double(1e-4)).unwrap();
    assert_eq!(cfg.imu.accel_errors.scale_factor[2], 1e-4);
    params::apply(&mut cfg, "base_frame_id", &ParamValue::String("drone1/base_link".into())).unwrap();
    assert_eq!(cfg.frames.base, "drone1/base_link");
    // Boundaries are inclusive.
    params::apply(&mut cfg, "SIM_GPS_ALT_STD", &ParamValue::Double(100.0)).unwrap();
    params::apply(&mut cfg, "SIM_GPS_ALT_STD", &ParamValue::Double(0.0)).unwrap();
    // Every parameter round-trips its own value through get/apply.
    let d = SimConfig::default();
    let mut c = d.clone();
    for (name, v) in params::all_values(&d) {
        params::apply(&mut c, &name, &v).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(c, d);
}

#[test]
fn each_imu_parameter_reaches_its_own_field() {
    // Set every imu.* parameter to a distinct in-range value, read all back.
    let mut cfg = SimConfig::default();
    // (imu.bias_model, the one string among them, has its own test below.)
    let names: Vec<String> = params::params().iter().filter(|p| p.name.starts_with("imu.") && p.name != "imu.bias_model").map(|p| p.name.clone()).collect();
    for (i, n) in names.iter().enumerate() {
        params::apply(&mut cfg, n, &ParamValue::Double(1e-6 * (i + 1) as f64)).unwrap();
    }
    for (i, n) in names.iter().enumerate() {
        assert_eq!(params::get(&cfg, n), Some(ParamValue::Double(1e-6 * (i + 1) as f64)), "{n}");
    }
    assert_eq!(names.len(), 69);
}

#[test]
fn bias_model_parameters_parse_and_reject() {
    // GIVEN the defaults: Gazebo's model in the simulator, the filter follows it
    let mut cfg = SimConfig::default();
    assert_eq!(params::get(&cfg, "imu.bias_model"), Some(ParamValue::String("gz_exact".into())));
    assert_eq!(params::get(&cfg, "ins.imu.bias_model"), Some(ParamValue::String("sim".into())));
    // WHEN the simulator switches to constant + Gauss-Markov THEN the filter follows
    params::apply(&mut cfg, "imu.bias_model", &ParamValue::String("constant_plus_gm".into())).unwrap();
    assert_eq!(cfg.imu.bias_model, ins_gps_sim::config::BiasModel::ConstantPlusGm);
    let f = ins_gps_sim::ins::InsConfig::try_for_sim(&cfg).unwrap();
    assert_eq!(f.imu.bias_model, ins_gps_sim::config::BiasModel::ConstantPlusGm);
    // AND an explicit filter model wins
    params::apply(&mut cfg, "ins.imu.bias_model", &ParamValue::String("gz_exact".into())).unwrap();
    assert_eq!(ins_gps_sim::ins::InsConfig::try_for_sim(&cfg).unwrap().imu.bias_model, ins_gps_sim::config::BiasModel::GzExact);
    // AND an unknown model is refused, naming the parameter, keeping the old value
    let before = cfg.clone();
    let e = params::apply(&mut cfg, "imu.bias_model", &ParamValue::String("decaying".into())).unwrap_err();
    assert!(e.contains("imu.bias_model") && e.contains("gz_exact") && e.contains("constant_plus_gm"), "{e}");
    let e = params::apply(&mut cfg, "ins.imu.bias_model", &ParamValue::String("none".into())).unwrap_err();
    assert!(e.contains("ins.imu.bias_model") && e.contains("sim"), "{e}");
    assert_eq!(cfg, before);
}

#[test]
fn startup_only_parameters_say_so_at_run_time() {
    let mut cfg = SimConfig::default();
    for (name, v) in [
        ("scenario", ParamValue::String("stationary".into())),
        ("seed", ParamValue::Integer(2)),
        ("imu_preset", ParamValue::String("tactical".into())),
        ("imu_sdf", ParamValue::String("params/x500_imu.sdf".into())),
        ("imu_sdf_sensor", ParamValue::String("imu_b".into())),
    ] {
        let before = cfg.clone();
        let e = params::apply_runtime(&mut cfg, name, &v).unwrap_err();
        assert!(e.contains("can only be set at start-up") && e.contains(name) && e.contains("keeping"), "{e}");
        assert_eq!(cfg, before);
        // Re-setting the current value is accepted (the ROS set-action fires once at start).
        let cur = params::get(&cfg, name).unwrap();
        params::validate_runtime(&cfg, name, &cur).unwrap();
        params::apply_runtime(&mut cfg, name, &cur).unwrap();
        assert_eq!(cfg, before);
        // At start-up they apply.
        params::validate(&cfg, name, &v).unwrap();
    }
    // scenario, seed, imu_preset, imu_sdf, imu_sdf_sensor, use_sim_time, ins_heading_error_deg + the 15 truth.*
    // + imu.bias_model + the 9 filter-structure ins.* (states, imu_spec, 6 ins.imu.*, cov_predict_period_s).
    assert_eq!(params::specs().iter().filter(|s| !s.runtime).count(), 7 + 15 + 1 + 9);
    // Runtime parameters go through, bad values still explained.
    params::apply_runtime(&mut cfg, "SIM_GPS_POS_STD", &ParamValue::Double(5.0)).unwrap();
    assert_eq!(cfg.gps.pos_std_m, 5.0);
    let e = params::apply_runtime(&mut cfg, "SIM_GPS_POS_STD", &ParamValue::Double(-5.0)).unwrap_err();
    assert!(e.contains("[0, 100]") && e.contains("keeping 5.0"), "{e}");
}

#[test]
fn imu_preset_sets_every_imu_value() {
    let mut cfg = SimConfig::default();
    params::apply(&mut cfg, "seed", &ParamValue::Integer(42)).unwrap();
    params::apply(&mut cfg, "imu_rate_hz", &ParamValue::Integer(1000)).unwrap();
    params::apply(&mut cfg, "imu_preset", &ParamValue::String("adis16495".into())).unwrap();
    assert_eq!(cfg.imu, presets::preset_for_seed("adis16495", 1000.0, 42).unwrap());
    assert_eq!(cfg.imu_source.preset, "adis16495");
    assert_eq!(cfg.imu_rate_hz, 1000.0, "datasheet presets keep the rate");
    // x500 brings its SDF update_rate.
    params::apply(&mut cfg, "imu_preset", &ParamValue::String("x500".into())).unwrap();
    assert_eq!(cfg.imu_rate_hz, 250.0);
    assert_eq!(cfg.imu, presets::X500_IMU);
    // A failing load leaves everything as it was.
    let before = cfg.clone();
    let e = params::apply(&mut cfg, "imu_preset", &ParamValue::String("/nonexistent/p.yaml".into())).unwrap_err();
    assert!(e.contains("imu_preset") && e.contains("/nonexistent/p.yaml") && e.contains("keeping 'x500'"), "{e}");
    assert_eq!(cfg, before);
    let e = params::apply(&mut cfg, "imu_sdf", &ParamValue::String("/nonexistent/m.sdf".into())).unwrap_err();
    assert!(e.contains("/nonexistent/m.sdf"), "{e}");
    assert_eq!(cfg, before);
}

#[test]
fn imu_sdf_sets_noise_rate_and_source() {
    let mut cfg = SimConfig::default();
    params::apply(&mut cfg, "imu_preset", &ParamValue::String("consumer".into())).unwrap();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/params/x500_imu.sdf");
    params::apply(&mut cfg, "imu_rate_hz", &ParamValue::Double(100.0)).unwrap();
    params::apply(&mut cfg, "imu_sdf", &ParamValue::String(path.into())).unwrap();
    assert_eq!(cfg.imu, presets::X500_IMU);
    assert_eq!(cfg.imu_rate_hz, 250.0);
    assert_eq!(cfg.imu_source.sdf, path);
    assert_eq!(cfg.imu_source.preset, "");
    params::validate(&cfg, "imu_preset", &ParamValue::String(String::new())).unwrap();
}

#[test]
fn markdown_table_lists_every_parameter_once() {
    let t = params::markdown_table();
    for s in params::specs() {
        // Rows start with the name (a default value may look like a name: truth.source = `scenario`).
        assert_eq!(t.lines().filter(|l| l.starts_with(&format!("| `{}` |", s.name))).count(), 1, "{}", s.name);
    }
    assert!(t.contains("| `SIM_GPS_POS_STD` | double | `0.2` | m | a finite number in [0, 100] m | yes |"));
    assert!(t.contains("| `scenario` | string | `drone_flight` |"));
    assert!(t.contains("start-up only"));
}

#[test]
fn compact_table_folds_axes() {
    let t = params::markdown_table_compact();
    let rows = t.lines().filter(|l| l.starts_with("| `")).count();
    // 13 general + 7 GPS + imu.bias_model + 2 sensors x (7 noise fields + scale factor + misalignment)
    // + g-sensitivity + 15 truth + 3 INS outputs + 21 INS filter.
    assert_eq!(rows, 13 + 7 + 1 + 2 * 9 + 1 + 15 + 3 + 21, "{t}");
    assert!(t.contains("| `imu.gyro.{x,y,z}.stddev` | double | `4.36e-5` | rad/s | a finite number in [0, 1] rad/s | yes | Gyro: white noise"), "{t}");
    assert!(t.contains("| `imu.accel.misalignment.{xy,xz,yx,yz,zx,zy}` |"), "{t}");
    assert!(t.contains("| `imu.gyro.g_sensitivity.{xx,xy,xz,yx,yy,yz,zx,zy,zz}` |"), "{t}");
    assert!(t.contains("G[i][j]"), "{t}");
}

#[test]
fn ins_filter_parameters_parse_reject_and_say_which_are_live() {
    let d = SimConfig::default();
    let mut cfg = d.clone();
    // GIVEN the defaults THEN they are the filter's (EKF2-like) defaults
    for (name, v) in [
        ("ins.states", ParamValue::Integer(15)),
        ("ins.imu_spec", ParamValue::String("sim".into())),
        ("ins.gps.gate_sigma", ParamValue::Double(5.0)),
        ("ins.gps.req_nsats", ParamValue::Integer(6)),
        ("ins.gps.noaid_timeout_s", ParamValue::Double(5.0)),
        ("ins.gps.outage_reset_timeout_s", ParamValue::Double(7.0)),
        ("ins.cov_predict_period_s", ParamValue::Double(0.0)),
    ] {
        assert_eq!(params::get(&d, name), Some(v), "{name}");
    }
    // WHEN good values are applied at start-up THEN they land in SimConfig::ins
    params::apply(&mut cfg, "ins.states", &ParamValue::Integer(21)).unwrap();
    params::apply(&mut cfg, "ins.imu_spec", &ParamValue::String("tactical".into())).unwrap();
    params::apply(&mut cfg, "ins.imu.gyro_noise_density", &ParamValue::Double(1e-5)).unwrap();
    params::apply(&mut cfg, "ins.gps.fuse_vertical", &ParamValue::Bool(false)).unwrap();
    params::apply(&mut cfg, "ins.gps.req_eph_m", &ParamValue::Integer(0)).unwrap();
    params::apply(&mut cfg, "ins.gps.outage_reset_timeout_s", &ParamValue::Double(2.5)).unwrap();
    assert_eq!((cfg.ins.states, cfg.ins.imu_spec.as_str(), cfg.ins.fuse_vertical), (21, "tactical", false));
    assert_eq!((cfg.ins.imu_gyro_noise_density, cfg.ins.req_eph_m, cfg.ins.outage_reset_timeout_s), (1e-5, 0.0, 2.5));
    // WHEN a bad value is given THEN the reason names the range and the old value stays
    let r = |n: &str, v: ParamValue| params::validate(&d, n, &v).unwrap_err();
    assert_eq!(r("ins.states", ParamValue::Integer(18)), "ins.states must be one of 15, 21, got 18; keeping 15");
    assert!(r("ins.imu_spec", ParamValue::String("platinum".into())).starts_with("ins.imu_spec must be sim (the simulated IMU), custom"));
    assert!(r("ins.gps.gate_sigma", ParamValue::Double(0.1)).contains("[0.5, 100]"));
    assert!(r("ins.gps.noaid_timeout_s", ParamValue::Double(f64::NAN)).contains("keeping 5.0"));
    // A preset file that cannot be loaded is refused by the setter.
    let mut c2 = d.clone();
    let e = params::apply(&mut c2, "ins.imu_spec", &ParamValue::String("/nonexistent/grade.yaml".into())).unwrap_err();
    assert!(e.starts_with("ins.imu_spec: "), "{e}");
    assert_eq!(c2, d);
    // Structure is start-up only; GPS aiding is live.
    let live = |n: &str| params::find(n).unwrap().runtime;
    for n in ["ins.states", "ins.imu_spec", "ins.imu.accel_bias_std", "ins.imu.bias_tau_s", "ins.cov_predict_period_s"] {
        assert!(!live(n), "{n}");
        let e = params::validate_runtime(&d, n, &ParamValue::Integer(21)).unwrap_err();
        assert!(e.contains("can only be set at start-up"), "{e}");
    }
    for n in ["ins.gps.gate_sigma", "ins.gps.fuse_velocity", "ins.gps.req_sacc_m_s", "ins.gps.dead_reckoning_timeout_s", "ins.gps.outage_reset_timeout_s"] {
        assert!(live(n), "{n}");
    }
    let mut c3 = d.clone();
    params::apply_runtime(&mut c3, "ins.gps.gate_sigma", &ParamValue::Double(3.0)).unwrap();
    assert_eq!(c3.ins.gate_sigma, 3.0);
}
