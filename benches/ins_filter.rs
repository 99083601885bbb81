//! Criterion benchmarks of the INS/GPS filter: the predict step (strapdown
//! mechanization + covariance propagation, per IMU sample; target < 1 us for
//! 15 states) and the GPS update (position + velocity, 6 scalar Joseph updates).
//!
//! Run: `cargo bench --no-default-features --bench ins_filter`
//!
//! Each benchmark is reported twice: criterion's wall-clock time, and (on
//! Linux) the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`, names ending in
//! `_cpu`), which stays meaningful on a shared, loaded machine where wall
//! time also counts the time the thread waited for a core.

use criterion::measurement::Measurement;
use criterion::{BatchSize, Criterion, black_box, criterion_group, criterion_main};
use nalgebra::Vector3;

use ins_gps_sim::earth::{self, Geodetic};
use ins_gps_sim::ins::{Ins, InsConfig, StateSet};
use ins_gps_sim::types::{FixStatus, GpsFix, ImuSample, JamState};

const DT_NS: u64 = 4_000_000; // 250 Hz

fn origin() -> Geodetic {
    Geodetic::from_deg(47.397742, 8.545594, 488.0)
}

/// A stationary IMU sample with a small rotation so no code path is trivially skipped.
fn sample(k: u64) -> ImuSample {
    let g = earth::normal_gravity(origin().lat_rad, origin().h_m);
    let x = k as f64 * 1e-3;
    ImuSample {
        t_ns: k * DT_NS,
        gyro: Vector3::new(0.01 * x.sin(), -0.02 * x.cos(), 0.015) + earth::omega_ie_ned(origin().lat_rad),
        accel: Vector3::new(0.05 * x.cos(), 0.03 * x.sin(), -g),
    }
}

fn fix(t_ns: u64) -> GpsFix {
    GpsFix {
        t_ns,
        status: FixStatus::Fix,
        pos: origin(),
        pos_std_ned: Vector3::new(0.2, 0.2, 0.5),
        v_ned: Some(Vector3::zeros()),
        vel_std_ned: Vector3::new(0.06, 0.06, 0.158),
        num_sats: 10,
        jam: JamState::Ok,
    }
}

/// An initialised filter and the index of the next sample.
fn ready(states: StateSet, cov_period_s: f64) -> (Ins, u64) {
    let cfg = InsConfig { states, cov_predict_period_s: cov_period_s, ..InsConfig::default() };
    let mut ins = Ins::new(cfg).expect("valid config");
    let mut k = 0;
    while !ins.is_initialised() {
        let _ = ins.handle_imu(&sample(k));
        if k % 25 == 0 {
            ins.handle_gps(&fix(k * DT_NS));
        }
        k += 1;
    }
    (ins, k)
}

fn bench_predict<M: Measurement + 'static>(c: &mut Criterion<M>, sfx: &str) {
    for (name, states, period) in [
        ("predict_15_every_sample", StateSet::Fifteen, 0.0),
        ("predict_21_every_sample", StateSet::TwentyOne, 0.0),
        ("predict_15_cov_10ms", StateSet::Fifteen, 0.01),
    ] {
        let (mut ins, mut k) = ready(states, period);
        c.bench_function(&format!("{name}{sfx}"), |b| {
            b.iter(|| {
                let s = sample(k);
                k += 1;
                black_box(ins.handle_imu(black_box(&s)))
            })
        });
    }
}

fn bench_gps<M: Measurement + 'static>(c: &mut Criterion<M>, sfx: &str) {
    for (name, states) in [("gps_update_15", StateSet::Fifteen), ("gps_update_21", StateSet::TwentyOne)] {
        let (ins, k) = ready(states, 0.0);
        let t = (k - 1) * DT_NS;
        c.bench_function(&format!("{name}{sfx}"), |b| {
            b.iter_batched(|| ins.clone(), |mut f| black_box(f.handle_gps(black_box(&fix(t)))), BatchSize::SmallInput)
        });
    }
}

/// The parts of the predict step on their own.
fn bench_parts<M: Measurement + 'static>(c: &mut Criterion<M>, sfx: &str) {
    use ins_gps_sim::ins::FilterImuSpec;
    use ins_gps_sim::ins::config::ImuSampleModel;
    use ins_gps_sim::ins::eskf::{self, ProcessModel, ProcessNoise, SystemBlocks};
    use ins_gps_sim::ins::mechanization::{ImuIncrement, MechHistory, NavState, strapdown_step};
    use ins_gps_sim::ins::state::{Covariance, ImuErrors};
    let nav = NavState { t_ns: 0, pos: origin(), v_ned: Vector3::new(10.0, 5.0, -1.0), q_nb: nalgebra::UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3) };
    let s0 = sample(0);
    let s1 = sample(1);
    let inc = ImuIncrement::from_two(ImuSampleModel::Point, &s0.gyro, &s0.accel, &s1.gyro, &s1.accel, 0.004);
    let hist = MechHistory { valid: true, prev: inc, prev_dv_ned: Vector3::new(1e-3, 0.0, 0.0) };
    c.bench_function(&format!("part_strapdown_step{sfx}"), |b| b.iter(|| black_box(strapdown_step(black_box(&nav), &hist, black_box(&inc), 4_000_000))));
    let (_, terms) = strapdown_step(&nav, &hist, &inc, 4_000_000);
    let pm = ProcessModel::new(&FilterImuSpec::default());
    let err = ImuErrors::default();
    c.bench_function(&format!("part_system_matrix{sfx}"), |b| b.iter(|| black_box(eskf::system_matrix(black_box(&nav.v_ned), black_box(&terms), &pm, &err))));
    let f = eskf::system_matrix(&nav.v_ned, &terms, &pm, &err);
    let mut s = SystemBlocks::zero();
    s.add_scaled(&f, 0.004);
    let mut q = ProcessNoise::zero();
    q.accumulate(&terms.c_nb, &pm, 0.004);
    let mut p = Covariance::<15>::identity();
    c.bench_function(&format!("part_propagate_covariance_15{sfx}"), |b| b.iter(|| black_box(eskf::propagate_covariance(&mut p, black_box(&s), &q))));
    let mut p = Covariance::<21>::identity();
    c.bench_function(&format!("part_propagate_covariance_21{sfx}"), |b| b.iter(|| black_box(eskf::propagate_covariance(&mut p, black_box(&s), &q))));
}

fn wall(c: &mut Criterion) {
    bench_predict(c, "");
    bench_gps(c, "");
    bench_parts(c, "");
}

#[cfg(target_os = "linux")]
#[path = "common/cpu_time.rs"]
mod cpu_time;

#[cfg(target_os = "linux")]
fn cpu(c: &mut Criterion<cpu_time::ThreadCpuTime>) {
    bench_predict(c, "_cpu");
    bench_gps(c, "_cpu");
    bench_parts(c, "_cpu");
}

#[cfg(target_os = "linux")]
criterion_group! {
    name = cpu_benches;
    config = Criterion::default().with_measurement(cpu_time::ThreadCpuTime);
    targets = cpu
}
criterion_group!(benches, wall);

#[cfg(target_os = "linux")]
criterion_main!(benches, cpu_benches);
#[cfg(not(target_os = "linux"))]
criterion_main!(benches);
