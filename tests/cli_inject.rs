//! `inject`: Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy's experiments through the INS/GPS EKF. Fixed seed.

use ins_gps_sim::cli::common::CommonArgs;
use ins_gps_sim::cli::inject::{self, Case, InjectArgs};
use ins_gps_sim::cli::theory;

fn default_args() -> InjectArgs {
    InjectArgs {
        common: CommonArgs { quiet: true, seed: Some(5), ..Default::default() },
        scenario: None,
        duration: 250.0,
        inject_at: 10.0,
        accel_bias: 0.05,
        gyro_bias: 0.001,
        accel_noise: 0.17,
        gyro_noise: 0.03,
        imu_rate: None,
        gps_rate: None,
        filter_knows: false,
        threads: 0,
    }
}

/// GIVEN the paper's flight (drone_flight, IMU and GPS at 100 Hz, x500 IMU)
/// WHEN a bias of 0.05 m/s^2 appears on every accelerometer (and 0.001 deg/s
/// on every gyro) at 10 s and GPS is lost at the same moment
/// THEN after the 240 s the bias acts, the height error is within 5 % of the
/// vertical channel's closed form -b (cosh(w t) - 1) / w^2 (w^2 = -dg/dh,
/// about 2 g / R; 1461 m here, against the paper's 0.5 b t^2 = 1440 m).
///
/// Budget of the 5 % (the tolerance):
/// 1. the bias is body-fixed and the vehicle pitches and banks (up to 16
///    deg), so its down component varies: the same closed form integrated
///    over the true attitude (`closed_attitude`: computed from the truth,
///    deterministic) differs from the level one by a few percent (checked to
///    stay below 4 %);
/// 2. the sensor's own errors: the normal run with GPS denied drifts a few
///    metres in height (x500 Gauss-Markov bias, 7e-4 m/s^2 steady state:
///    ~20 m 1-sigma over 240 s, 1.4 %). It cancels in the bias-minus-normal
///    difference (same seed, same noise draws);
/// 3. couplings the closed form leaves out, bounded from the flight:
///    the gyro-bias tilt eps = b_g t times the horizontal specific force;
///    integrating by parts, |int int eps f_h| <= b_g v_max T^2 / 2
///    = 1.75e-5 * 14 m/s * 240^2 / 2 = 7 m; and the Coriolis term
///    2 Omega cos(lat) dv_E with dv_E <= |b_h| t (|b_h| = 0.05 sqrt 2):
///    <= 2 Omega cos(lat) |b_h| T^3 / 6 = 16 m; with the cosh amplification
///    (x1.1) at most 25 m = 1.8 % of 1420 m.
///
/// So the bias-minus-normal difference must match the attitude form within
/// 2 % (item 3), and the raw error the level cosh form within 5 %.
#[test]
fn bias_with_gps_denied_follows_the_vertical_channel() {
    let rep = inject::compute(&default_args()).expect("inject runs");
    let bias = rep.find(Case::Bias, true).expect("bias denied run");
    let normal = rep.find(Case::Normal, true).expect("normal denied run");
    let tau = 240.0;
    let w = bias.w_v;
    let cosh = -theory::vertical_bias_response(0.05, w, tau);
    let sim = bias.final_height_err_m;
    let attitude = *bias.closed_attitude.last().expect("closed form series");
    eprintln!("height error at the end: sim {sim:.1} m, closed form {cosh:.1} m (attitude {attitude:.1} m), normal {:.1} m", normal.final_height_err_m);
    assert!((attitude / cosh - 1.0).abs() < 0.04, "attitude projection {attitude} vs level {cosh}");
    assert!((sim / cosh - 1.0).abs() < 0.05, "height error {sim} m vs closed form {cosh} m");
    let diff = sim - normal.final_height_err_m;
    assert!((diff / attitude - 1.0).abs() < 0.02, "bias minus normal {diff} vs attitude closed form {attitude}");
    // With GPS the same bias stays bounded: the filter keeps the height near the fixes.
    let aided = rep.find(Case::Bias, false).expect("bias aided run");
    assert!(aided.alt_m.rms() < 10.0, "aided height RMS {}", aided.alt_m.rms());
    assert!(bias.alt_m.rms() > 100.0 * aided.alt_m.rms());
}

/// GIVEN the noise case (0.17 mg/sqrt(Hz), 0.03 deg/s/sqrt(Hz) added)
/// THEN with GPS the solution stays at the GPS noise level, and with GPS
/// denied the height error at the end is of the size the white noise
/// predicts: |dh| < 5 sigma, sigma = n sqrt((sinh(2wt)/(4w) - t/2)/w^2)
/// (3.6 m for 240 s) plus the normal run's own error; it is a zero-mean
/// Gaussian error, so 5 sigma bounds it with probability 1 - 6e-7.
#[test]
fn white_noise_case_is_the_size_theory_predicts() {
    let rep = inject::compute(&default_args()).expect("inject runs");
    let noise = rep.find(Case::Noise, true).expect("noise denied run");
    let normal = rep.find(Case::Normal, true).expect("normal denied run");
    let sigma = theory::vertical_noise_sigma(noise.accel_z_density, noise.w_v, 240.0);
    assert!((3.0..4.5).contains(&sigma), "{sigma}");
    assert!(noise.final_height_err_m.abs() < 5.0 * sigma + normal.final_height_err_m.abs() + 1.0, "{} vs sigma {sigma}", noise.final_height_err_m);
    let aided = rep.find(Case::Noise, false).expect("noise aided run");
    assert!(aided.alt_m.rms() < 1.0 && aided.north_m.rms() < 1.0 && aided.east_m.rms() < 1.0, "{:?}", aided.alt_m);
}
