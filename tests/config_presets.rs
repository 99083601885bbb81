//! Presets: each converts to the SI numbers worked out by hand in the comments
//! (at the x500 rate, 250 Hz, so sqrt(rate) = 15.811388).

mod tmp_support;
use tmp_support::TempDir;

use ins_gps_sim::config::presets::{self, PRESETS, X500_IMU};
use ins_gps_sim::config::{sdf, ImuModelConfig, NoiseParams, SimConfig};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1e-30)
}

fn assert_axes(axes: &[NoiseParams; 3], stddev: f64, bias_mean: f64, what: &str) {
    for (i, p) in axes.iter().enumerate() {
        assert!(close(p.stddev, stddev), "{what}[{i}].stddev {} != {stddev}", p.stddev);
        assert!(close(p.bias_mean, bias_mean), "{what}[{i}].bias_mean {} != {bias_mean}", p.bias_mean);
    }
}

fn no_deterministic_errors(m: &ImuModelConfig) {
    assert_eq!(m.gyro_errors.scale_factor, [0.0; 3]);
    assert_eq!(m.accel_errors.misalignment, [0.0; 6]);
    assert_eq!(m.gyro_g_sensitivity, [0.0; 9]);
}

#[test]
fn consumer() {
    let m = presets::preset("consumer", 250.0).unwrap();
    // gyro: bias 360 deg/h = 0.1 deg/s = 1.7453293e-3 rad/s;
    //       ARW 0.3 deg/sqrt(h) = 0.3 * (pi/180) / 60 = 8.7266e-5 rad/s/sqrt(Hz) -> * 15.8114 = 1.3798039e-3 rad/s.
    assert_axes(&m.gyro, 0.001_379_803_925_805_013_8, 0.001_745_329_251_994_329_6, "gyro");
    // accel: bias 2 mg = 0.0196133 m/s^2; VRW 0.1 m/s/sqrt(h) = 1.6667e-3 m/s^2/sqrt(Hz) -> * 15.8114 = 0.0263523 m/s^2.
    assert_axes(&m.accel, 0.026_352_313_834_736_494, 0.019_613_3, "accel");
    no_deterministic_errors(&m);
    assert_eq!(m.gyro[0].dynamic_bias_stddev, 0.0);
}

#[test]
fn tactical() {
    let m = presets::preset("tactical", 250.0).unwrap();
    // gyro: 1 deg/h = 4.8481368e-6 rad/s; ARW 0.05 deg/sqrt(h) -> 1.4544e-5 * 15.8114 = 2.2996732e-4 rad/s.
    assert_axes(&m.gyro, 0.000_229_967_320_967_502_33, 4.848_136_811_095_36e-6, "gyro");
    // accel: 0.05 mg = 4.903325e-4 m/s^2; VRW 0.02 -> 3.3333e-4 * 15.8114 = 5.2704628e-3 m/s^2.
    assert_axes(&m.accel, 0.005_270_462_766_947_298, 0.000_490_332_5, "accel");
    no_deterministic_errors(&m);
}

#[test]
fn navigation() {
    let m = presets::preset("navigation", 250.0).unwrap();
    // gyro: 0.01 deg/h = 4.8481368e-8 rad/s; ARW 0.002 -> 5.8178e-7 * 15.8114 = 9.1986928e-6 rad/s.
    assert_axes(&m.gyro, 9.198_692_838_700_095e-6, 4.848_136_811_095_36e-8, "gyro");
    // accel: 0.005 mg = 4.903325e-5 m/s^2; VRW 0.005 -> 8.3333e-5 * 15.8114 = 1.3176157e-3 m/s^2.
    assert_axes(&m.accel, 0.001_317_615_691_736_824_6, 4.903_325e-5, "accel");
    no_deterministic_errors(&m);
}

#[test]
fn adis16495() {
    let m = presets::preset("adis16495", 250.0).unwrap();
    // gyro ARW 0.09 deg/sqrt(h) -> 2.618e-5 rad/s/sqrt(Hz) * 15.8114 = 4.1394118e-4 rad/s; no constant bias.
    assert_axes(&m.gyro, 0.000_413_941_177_741_504_16, 0.0, "gyro");
    for p in &m.gyro {
        // bias instability 0.8 deg/h = 3.8785094e-6 rad/s = Gauss-Markov steady state, tau 100 s:
        // dynamic_bias_stddev = 3.8785094e-6 * sqrt(2/100) = 5.4850407e-7; starts stationary (bias_stddev).
        assert!(close(p.bias_stddev, 3.878_509_448_876_288e-6));
        assert!(close(p.dynamic_bias_stddev, 5.485_040_664_393_045e-7));
        assert_eq!(p.dynamic_bias_correlation_time, 100.0);
    }
    // accel VRW 0.008 -> 1.3333e-4 * 15.8114 = 2.1081851e-3 m/s^2.
    assert_axes(&m.accel, 0.002_108_185_106_778_919_7, 0.0, "accel");
    for p in &m.accel {
        // 3.2 ug = 3.138128e-5 m/s^2; * sqrt(0.02) = 4.4379832e-6.
        assert!(close(p.bias_stddev, 3.138_128e-5));
        assert!(close(p.dynamic_bias_stddev, 4.437_983_178_062_755e-6));
    }
    // Deterministic errors, positive signs without a seed:
    // SF 0.2 % = 2e-3 and 0.01 % = 1e-4; misalignment 0.05 deg = 8.7266463e-4 rad, 0.035 deg = 6.1086524e-4 rad;
    // g-sensitivity 0.006 deg/s/g = 1.0471976e-4 rad/s / 9.80665 = 1.0678443e-5 (rad/s)/(m/s^2).
    assert!(m.gyro_errors.scale_factor.iter().all(|&v| close(v, 2e-3)));
    assert!(m.accel_errors.scale_factor.iter().all(|&v| close(v, 1e-4)));
    assert!(m.gyro_errors.misalignment.iter().all(|&v| close(v, 8.726_646_259_971_648e-4)));
    assert!(m.accel_errors.misalignment.iter().all(|&v| close(v, 6.108_652_381_980_154e-4)));
    assert!(m.gyro_g_sensitivity.iter().all(|&v| close(v, 1.067_844_321_145_955e-5)));
}

#[test]
fn white_noise_follows_the_rate() {
    // Densities are fixed, so the per-sample stddev scales with sqrt(rate): x2 from 250 to 1000 Hz.
    let a = presets::preset("tactical", 250.0).unwrap();
    let b = presets::preset("tactical", 1000.0).unwrap();
    assert!(close(b.gyro[0].stddev, 2.0 * a.gyro[0].stddev));
    assert!(close(b.accel[2].stddev, 2.0 * a.accel[2].stddev));
    assert_eq!(a.accel[2].bias_mean, b.accel[2].bias_mean);
}

#[test]
fn signs_are_drawn_per_seed_with_the_datasheet_magnitude() {
    let nominal = presets::preset("adis16495", 250.0).unwrap();
    let s1 = presets::preset_for_seed("adis16495", 250.0, 1).unwrap();
    let s1b = presets::preset_for_seed("adis16495", 250.0, 1).unwrap();
    assert_eq!(s1, s1b, "same seed, same unit");
    let flat = |m: &ImuModelConfig| -> Vec<f64> {
        let mut v = Vec::new();
        v.extend(m.gyro_errors.scale_factor);
        v.extend(m.gyro_errors.misalignment);
        v.extend(m.gyro_g_sensitivity);
        v.extend(m.accel_errors.scale_factor);
        v.extend(m.accel_errors.misalignment);
        v
    };
    let n = flat(&nominal);
    let mut any_negative = false;
    let mut units = Vec::new();
    for seed in 0..8 {
        let u = flat(&presets::preset_for_seed("adis16495", 250.0, seed).unwrap());
        for (a, b) in u.iter().zip(&n) {
            assert_eq!(a.abs(), *b, "magnitude is the datasheet figure");
        }
        any_negative |= u.iter().any(|v| *v < 0.0);
        units.push(u);
    }
    // 27 fair signs: P(all positive for one seed) = 2^-27; P(two seeds identical) = 2^-27.
    assert!(any_negative);
    units.sort_by(|a, b| a.partial_cmp(b).unwrap());
    units.dedup();
    assert_eq!(units.len(), 8, "different seeds give different units");
    // The noise part does not depend on the seed (Gazebo draws the bias sign at run time).
    assert_eq!(s1.gyro, nominal.gyro);
}

#[test]
fn x500_embedded_file_equals_the_constant_and_the_default() {
    assert_eq!(presets::preset("x500", 250.0).unwrap(), X500_IMU);
    assert_eq!(SimConfig::default().imu, X500_IMU);
    assert_eq!(SimConfig::node_default().imu_source.preset, "x500");
    let lp = presets::load("x500", 100.0, Some(3)).unwrap();
    assert_eq!(lp.update_rate_hz, Some(250.0));
    assert_eq!(lp.imu, X500_IMU);
    // The shipped file on disk is the one embedded.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("params/x500_imu.sdf");
    assert_eq!(sdf::load_sdf(&path, None).unwrap().imu.imu, X500_IMU);
}

#[test]
fn every_builtin_preset_loads_and_files_on_disk_match() {
    for name in PRESETS {
        presets::preset(name, 250.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        if *name != "x500" {
            let path = format!("{}/params/{name}.yaml", env!("CARGO_MANIFEST_DIR"));
            assert_eq!(presets::preset(&path, 250.0).unwrap(), presets::preset(name, 250.0).unwrap(), "{name}");
        }
    }
}

#[test]
fn user_preset_files_and_their_errors() {
    let dir = TempDir::new("presets");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    // Per-axis lists are used as written (the actual errors of one unit).
    let ok = write(
        "unit.yaml",
        "name: my_unit\ngyro:\n  noise_density_deg_per_s_per_sqrt_hz: 0.002\n  scale_factor_ppm: [100, -200, 300]\naccel:\n  noise_density_ug_per_sqrt_hz: [17, 17, 20]\n  bias_ug: 50\n",
    );
    let m = presets::preset_for_seed(&ok, 100.0, 9).unwrap();
    // 0.002 deg/s/sqrt(Hz) = 3.4906585e-5 rad/s/sqrt(Hz) * sqrt(100) = 3.4906585e-4 rad/s.
    assert!(close(m.gyro[1].stddev, 3.490_658_503_988_659e-4));
    assert_eq!(m.gyro_errors.scale_factor, [1e-4, -2e-4, 3e-4], "100 ppm / 1e6 rounds exactly");
    // 20 ug/sqrt(Hz) * 9.80665e-6 * 10 = 1.96133e-3 m/s^2.
    assert!(close(m.accel[2].stddev, 1.961_33e-3));
    assert!(close(m.accel[0].bias_mean, 50e-6 * 9.80665));

    let cases = [
        ("two.yaml", "name: x\naccel:\n  bias_mg: 1\n  bias_ug: 3\n", "give only one of accel.bias_mg, accel.bias_ug"),
        ("len.yaml", "name: x\ngyro:\n  misalignment_deg: [1, 2]\n", "expected one number or a list of 6"),
        ("unknown.yaml", "name: x\ngyro:\n  bias_rad: 1\n", "unknown field `bias_rad`"),
        ("tau.yaml", "name: x\ngyro:\n  bias_instability_deg_per_h: 1\n", "correlation time"),
        ("neg.yaml", "name: x\ngyro:\n  arw_deg_per_sqrt_h: -1\n", "must be >= 0"),
    ];
    for (file, text, want) in cases {
        let p = write(file, text);
        let e = presets::preset(&p, 250.0).unwrap_err().to_string();
        assert!(e.contains(want), "{file}: {e}");
        assert!(e.contains(&p), "names the file: {e}");
    }
    let e = presets::preset("bogus", 250.0).unwrap_err().to_string();
    assert!(e.contains("unknown preset") && e.contains("tactical, navigation"), "{e}");
    let e = presets::preset("model.sdf", 250.0).unwrap_err().to_string();
    assert!(e.contains("imu_sdf"), "{e}");
    let e = presets::preset("/nonexistent/p.yaml", 250.0).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/p.yaml") && e.contains("cannot read"), "{e}");
}

#[test]
fn the_ideal_preset_has_no_error_term_at_all() {
    use ins_gps_sim::config::NoiseParams;
    let zero = NoiseParams { mean: 0.0, stddev: 0.0, bias_mean: 0.0, bias_stddev: 0.0, dynamic_bias_stddev: 0.0, dynamic_bias_correlation_time: 0.0, precision: 0.0 };
    for rate in [100.0, 1000.0] {
        let m = presets::preset_for_seed("ideal", rate, 5).unwrap();
        assert_eq!((m.gyro, m.accel), ([zero; 3], [zero; 3]), "{rate} Hz");
        assert!(m.gyro_errors.scale_factor.iter().chain(m.gyro_errors.misalignment.iter()).all(|x| *x == 0.0));
        assert!(m.accel_errors.scale_factor.iter().chain(m.accel_errors.misalignment.iter()).all(|x| *x == 0.0));
        assert!(m.gyro_g_sensitivity.iter().all(|x| *x == 0.0));
    }
}
