//! The error-state model F is the linearisation of the mechanization.
//!
//! GIVEN a fast, manoeuvring nominal state and true IMU errors
//! WHEN each error-state component is perturbed by +-eps (central differences)
//! and both the true and the estimated state are propagated one IMU interval
//! by the strapdown step (with the measured IMU corrected by true resp.
//! estimated errors)
//! THEN the numerical transition matrix equals `expm(F dt)` to
//! `I + F dt + F^2 dt^2 / 2` accuracy, entry by entry, for 21 states.
//! This checks every block of F (signs included) against the mechanization
//! it is meant to describe, including the Earth-rate, transport-rate and
//! gravity-gradient terms.

use nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};

use ins_gps_sim::earth::Geodetic;
use ins_gps_sim::ins::config::{FilterImuSpec, ImuSampleModel};
use ins_gps_sim::ins::eskf::{ProcessModel, system_matrix};
use ins_gps_sim::ins::mechanization::{ImuIncrement, MechHistory, NavState, quat_from_rotvec, rotvec_from_quat, strapdown_step};
use ins_gps_sim::ins::state::{ATT, BA, BG, ImuErrors, P, SA, SG, V};

const N: usize = 21;

#[derive(Clone, Copy)]
struct Full {
    nav: NavState,
    err: ImuErrors,
}

/// true = est (+) dx
fn plus(est: &Full, dx: &SVector<f64, N>) -> Full {
    let b = |i: usize| Vector3::new(dx[i], dx[i + 1], dx[i + 2]);
    Full {
        nav: NavState {
            t_ns: est.nav.t_ns,
            pos: est.nav.pos.offset_ned(&b(P)),
            v_ned: est.nav.v_ned + b(V),
            q_nb: quat_from_rotvec(&b(ATT)) * est.nav.q_nb,
        },
        err: ImuErrors {
            gyro_bias: est.err.gyro_bias + b(BG),
            accel_bias: est.err.accel_bias + b(BA),
            gyro_scale: est.err.gyro_scale + b(SG),
            accel_scale: est.err.accel_scale + b(SA),
        },
    }
}

/// dx = true (-) est
fn minus(tru: &Full, est: &Full) -> SVector<f64, N> {
    let mut dx = SVector::<f64, N>::zeros();
    let mut put = |i: usize, v: Vector3<f64>| {
        dx[i] = v.x;
        dx[i + 1] = v.y;
        dx[i + 2] = v.z;
    };
    put(P, tru.nav.pos.ned_from(&est.nav.pos));
    put(V, tru.nav.v_ned - est.nav.v_ned);
    put(ATT, rotvec_from_quat(&(tru.nav.q_nb * est.nav.q_nb.inverse())));
    put(BG, tru.err.gyro_bias - est.err.gyro_bias);
    put(BA, tru.err.accel_bias - est.err.accel_bias);
    put(SG, tru.err.gyro_scale - est.err.gyro_scale);
    put(SA, tru.err.accel_scale - est.err.accel_scale);
    dx
}

fn step(s: &Full, w_meas: &Vector3<f64>, f_meas: &Vector3<f64>, dt: f64) -> Full {
    let w = s.err.correct_gyro(w_meas);
    let f = s.err.correct_accel(f_meas);
    let inc = ImuIncrement::from_two(ImuSampleModel::IntervalMean, &w, &f, &w, &f, dt);
    let (nav, _) = strapdown_step(&s.nav, &MechHistory::default(), &inc, s.nav.t_ns + (dt * 1e9) as u64);
    Full { nav, err: s.err }
}

#[test]
fn numerical_transition_matches_f() {
    // GIVEN a fast climbing, turning vehicle at 60 deg latitude with IMU errors
    let est = Full {
        nav: NavState {
            t_ns: 0,
            pos: Geodetic::from_deg(60.0, 10.0, 3000.0),
            v_ned: Vector3::new(180.0, -120.0, -15.0),
            q_nb: UnitQuaternion::from_euler_angles(0.3, -0.1, -0.6),
        },
        err: ImuErrors {
            gyro_bias: Vector3::new(1e-4, -2e-4, 5e-5),
            accel_bias: Vector3::new(0.02, -0.01, 0.03),
            gyro_scale: Vector3::new(1e-3, -5e-4, 2e-4),
            accel_scale: Vector3::new(-2e-3, 1e-3, 5e-4),
        },
    };
    let w_meas = Vector3::new(0.2, -0.1, 0.3);
    let f_meas = Vector3::new(2.0, 1.5, -11.0);
    let dt = 0.002;
    let est1 = step(&est, &w_meas, &f_meas, dt);
    // Perturbation sizes per block: small enough to be linear, large enough for round-off.
    let eps = [10.0, 0.1, 1e-4, 1e-5, 1e-3, 1e-4, 1e-4];
    let mut phi_num = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        let mut dx = SVector::<f64, N>::zeros();
        dx[j] = eps[j / 3];
        let tp = step(&plus(&est, &dx), &w_meas, &f_meas, dt);
        let tm = step(&plus(&est, &(-dx)), &w_meas, &f_meas, dt);
        let col = (minus(&tp, &est1) - minus(&tm, &est1)) / (2.0 * eps[j / 3]);
        phi_num.set_column(j, &col);
    }
    // The analytic F at the same state (Earth terms and corrected IMU of the step).
    let w = est.err.correct_gyro(&w_meas);
    let f = est.err.correct_accel(&f_meas);
    let inc = ImuIncrement::from_two(ImuSampleModel::IntervalMean, &w, &f, &w, &f, dt);
    let (_, terms) = strapdown_step(&est.nav, &MechHistory::default(), &inc, 2_000_000);
    let mut spec = FilterImuSpec::zero();
    spec.gyro_bias_tau_s = [0.0; 3];
    let fm = system_matrix(&est.nav.v_ned, &terms, &ProcessModel::new(&spec), &est.err).to_dense::<N>();
    let phi2 = SMatrix::<f64, N, N>::identity() + fm * dt + fm * fm * (dt * dt / 2.0);
    // THEN entry-wise agreement. Scale each entry by the perturbation sizes so
    // the comparison is in "units of eps": |dPhi_ij| eps_j / eps_i.
    let mut worst = (0.0, 0, 0);
    for i in 0..N {
        for j in 0..N {
            let scale = eps[j / 3] / eps[i / 3];
            let d = (phi_num[(i, j)] - phi2[(i, j)]).abs() * scale;
            if d > worst.0 {
                worst = (d, i, j);
            }
        }
    }
    // Bound: 1e-9 in these units. The smallest physical entries of F dt here
    // are the 1/R terms of the position block (v dt / R ~ 5e-8), so they are
    // checked to 2 %; the round-off floor of the numerical Jacobian is ~4e-11
    // (a geodetic latitude ulp is 1.4e-9 m), third-order terms of expm are
    // (|F| dt)^3 / 6 ~ 1e-12.
    let (d, i, j) = worst;
    println!("worst mismatch {d:.3e} at ({i}, {j}): num {} vs F {}", phi_num[(i, j)], phi2[(i, j)]);
    assert!(d < 1e-9, "Phi mismatch {d:e} at ({i},{j}): numerical {} vs analytic {}", phi_num[(i, j)], phi2[(i, j)]);
    // AND the couplings that carry the physics are really there (non-trivial test).
    let schuler = phi_num[(ATT + 1, V)]; // d(phi_E)/d(dv_N) * ... = dt / (R_M + h)
    assert!((schuler - dt / 6.39e6).abs() < 0.01 * dt / 6.39e6, "Schuler coupling {schuler}");
    let grav = phi_num[(V + 2, P + 2)] / dt; // 2 g / R
    assert!((grav - 2.0 * 9.82 / 6.38e6).abs() < 0.01 * grav, "gravity gradient {grav}");
}
