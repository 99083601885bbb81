//! The MEMS deterministic error terms of seed 001 eq. 2 on a stationary IMU,
//! and live reconfiguration of the IMU model.

use ins_gps_sim::config::{ImuModelConfig, NoiseParams, TriadErrors};
use ins_gps_sim::earth;
use ins_gps_sim::sim::imu::ImuModel;
use ins_gps_sim::sim::trajectory::{self, DEFAULT_ORIGIN};
use ins_gps_sim::types::TruthState;
use nalgebra::Vector3;

fn stationary_truth() -> TruthState {
    trajectory::scenario("stationary", DEFAULT_ORIGIN).unwrap().state_at(1_000_000_000)
}

fn g() -> f64 {
    earth::normal_gravity(DEFAULT_ORIGIN.lat_rad, DEFAULT_ORIGIN.h_m)
}

/// A resting, level IMU with a z scale-factor error reads g (1 + SF) up.
#[test]
fn scale_factor_on_z_reads_g_times_one_plus_sf() {
    let t = stationary_truth();
    let sf = 0.002;
    let cfg = ImuModelConfig {
        accel_errors: TriadErrors { scale_factor: [0.0, 0.0, sf], ..Default::default() },
        ..Default::default()
    };
    let mut imu = ImuModel::new(&cfg, 1).unwrap();
    let s = imu.measure(t.t_ns, &t.omega_ib_b, &t.f_ib_b).unwrap();
    // FRD: up is -z.
    assert!((-s.accel.z - g() * (1.0 + sf)).abs() < 1e-12, "{} vs {}", -s.accel.z, g() * (1.0 + sf));
    assert_eq!(s.accel.x, t.f_ib_b.x);
    assert_eq!(s.accel.y, t.f_ib_b.y);
    assert_eq!(s.gyro, t.omega_ib_b, "accelerometer errors do not touch the gyro");
}

/// Misalignment couples axes by the configured angle: with M[0][2] = a
/// (the `xz` term) the x accelerometer sees a * f_z = -a g of the vertical
/// specific force, and a gyro misalignment M[1][0] = b puts b * omega_x into y.
#[test]
fn misalignment_couples_axes_by_the_angle() {
    let t = stationary_truth();
    let a = 1e-3; // about 0.057 deg
    let b = 2e-3;
    let cfg = ImuModelConfig {
        accel_errors: TriadErrors { misalignment: [0.0, a, 0.0, 0.0, 0.0, 0.0], ..Default::default() },
        gyro_errors: TriadErrors { misalignment: [0.0, 0.0, b, 0.0, 0.0, 0.0], ..Default::default() },
        ..Default::default()
    };
    let mut imu = ImuModel::new(&cfg, 1).unwrap();
    let s = imu.measure(t.t_ns, &t.omega_ib_b, &t.f_ib_b).unwrap();
    assert!((s.accel.x - (t.f_ib_b.x + a * t.f_ib_b.z)).abs() < 1e-15);
    // f_x itself is only the ~4e-6 m/s^2 north component of gravity at 488 m.
    assert!((s.accel.x + a * g()).abs() < 1e-5, "x reads {} for -a g = {}", s.accel.x, -a * g());
    assert_eq!(s.accel.z, t.f_ib_b.z);
    assert!((s.gyro.y - (t.omega_ib_b.y + b * t.omega_ib_b.x)).abs() < 1e-20);
    // The coupling angle, recovered from the reading: atan(x / |z|).
    assert!(((s.accel.x / -s.accel.z).atan() + a).abs() < 1e-6);
}

/// Gyro g-sensitivity adds G f to the gyro: at rest G[0][2] = k turns the
/// +g reaction (f_z = -g) into a false rate of -k g on x.
#[test]
fn g_sensitivity_adds_g_times_f_to_the_gyro() {
    let t = stationary_truth();
    let k = 1e-5; // (rad/s)/(m/s^2), about 2 deg/h/g
    let mut gs = [0.0; 9];
    gs[2] = k; // row 0, column 2
    gs[7] = -2.0 * k; // row 2, column 1
    let cfg = ImuModelConfig { gyro_g_sensitivity: gs, ..Default::default() };
    let mut imu = ImuModel::new(&cfg, 1).unwrap();
    let s = imu.measure(t.t_ns, &t.omega_ib_b, &t.f_ib_b).unwrap();
    assert!((s.gyro.x - (t.omega_ib_b.x + k * t.f_ib_b.z)).abs() < 1e-18);
    assert!((s.gyro.x - t.omega_ib_b.x + k * g()).abs() < 1e-10);
    assert!((s.gyro.z - (t.omega_ib_b.z - 2.0 * k * t.f_ib_b.y)).abs() < 1e-18);
    assert_eq!(s.accel, t.f_ib_b, "g-sensitivity is a gyro term only");
}

/// All terms together equal the matrix form of eq. 2 plus the noise offsets.
#[test]
fn full_model_matches_eq_2() {
    let w = Vector3::new(0.3, -0.1, 0.05);
    let f = Vector3::new(1.5, -0.7, -9.6);
    let ge = TriadErrors { scale_factor: [1e-3, -2e-3, 3e-3], misalignment: [1e-3, -1e-3, 2e-3, -2e-3, 5e-4, 7e-4] };
    let ae = TriadErrors { scale_factor: [-4e-4, 5e-4, 6e-4], misalignment: [3e-4, 2e-4, -1e-4, 4e-4, -5e-4, 6e-4] };
    let gs = [1e-5, 2e-5, 3e-5, -1e-5, -2e-5, -3e-5, 4e-5, 5e-5, 6e-5];
    let bias = NoiseParams { bias_mean: 0.01, ..Default::default() };
    let cfg = ImuModelConfig { gyro: [bias; 3], accel: [bias; 3], gyro_errors: ge, accel_errors: ae, gyro_g_sensitivity: gs, ..Default::default() };
    let mut imu = ImuModel::new(&cfg, 4).unwrap();
    let s = imu.measure(0, &w, &f).unwrap();
    let tg = ins_gps_sim::sim::imu::triad_matrix(&ge);
    let ta = ins_gps_sim::sim::imu::triad_matrix(&ae);
    let gm = nalgebra::Matrix3::from_row_slice(&gs);
    let expect_g = tg * w + gm * f + imu.gyro_offset();
    let expect_a = ta * f + imu.accel_offset();
    assert!((s.gyro - expect_g).norm() < 1e-15);
    assert!((s.accel - expect_a).norm() < 1e-14);
    for b in imu.gyro_bias().iter().chain(imu.accel_bias().iter()) {
        assert_eq!(b.abs(), 0.01);
    }
}

/// A live change of stddev applies from the next sample and keeps the bias
/// state; the spread before and after matches each stddev (sample sd of N
/// normal values has sd sigma/sqrt(2(N-1)); 5 sd bounds).
#[test]
fn live_noise_change_applies_from_next_sample_and_keeps_state() {
    let p = NoiseParams {
        stddev: 0.01,
        bias_mean: 0.2,
        dynamic_bias_stddev: 1e-3,
        dynamic_bias_correlation_time: 100.0,
        ..Default::default()
    };
    let cfg = ImuModelConfig { gyro: [p; 3], accel: [p; 3], ..Default::default() };
    let mut imu = ImuModel::new(&cfg, 12).unwrap();
    let n = 50_000u64;
    let spread = |imu: &mut ImuModel, k0: u64| -> f64 {
        // Subtract the (slowly moving) bias state to isolate the white part.
        let v: Vec<f64> = (k0..k0 + n)
            .map(|k| {
                let s = imu.measure(k * 4_000_000, &Vector3::zeros(), &Vector3::zeros()).unwrap();
                s.gyro.x - imu.gyro_bias().x
            })
            .collect();
        let m = v.iter().sum::<f64>() / n as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    };
    let s1 = spread(&mut imu, 0);
    assert!((s1 - 0.01).abs() < 5.0 * 0.01 / (2.0 * (n - 1) as f64).sqrt(), "{s1}");
    let bias_before = imu.gyro_bias();
    let mut cfg2 = cfg;
    cfg2.gyro[0].stddev = 0.05;
    imu.set_config(&cfg2).unwrap();
    assert_eq!(imu.gyro_bias(), bias_before, "state kept across the change");
    assert_eq!(imu.gyro_variance().x, 0.05 * 0.05);
    let s2 = spread(&mut imu, n);
    assert!((s2 - 0.05).abs() < 5.0 * 0.05 / (2.0 * (n - 1) as f64).sqrt(), "{s2}");
}

/// Determinism: the same seed gives the same samples bit for bit, another
/// seed different ones.
#[test]
fn same_seed_same_samples() {
    let p = NoiseParams { stddev: 0.1, bias_stddev: 0.1, dynamic_bias_stddev: 0.01, dynamic_bias_correlation_time: 5.0, ..Default::default() };
    let cfg = ImuModelConfig { gyro: [p; 3], accel: [p; 3], ..Default::default() };
    let run = |seed: u64| -> Vec<u64> {
        let mut imu = ImuModel::new(&cfg, seed).unwrap();
        (0..1000u64)
            .flat_map(|k| {
                let s = imu.measure(k * 1_000_000, &Vector3::new(0.1, 0.2, 0.3), &Vector3::new(0.0, 0.0, -9.8)).unwrap();
                s.gyro.iter().chain(s.accel.iter()).map(|v| v.to_bits()).collect::<Vec<_>>()
            })
            .collect()
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}
