//! Cost of one 6-axis IMU sample with the full error model: white noise,
//! turn-on bias, Gauss-Markov dynamic bias, quantization on every axis, plus
//! scale factor, misalignment and gyro g-sensitivity. Target: < 200 ns.
//!
//! Run: `cargo bench --no-default-features --bench imu_sample`
//!
//! Two figures: criterion's usual wall-clock time, and (on Linux) the same
//! loop measured in the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), which
//! stays meaningful on a shared, loaded machine where wall time also counts
//! the time the thread waited for a core.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

use ins_gps_sim::config::{ImuModelConfig, NoiseParams, TriadErrors};
use ins_gps_sim::sim::imu::ImuModel;

fn full_model() -> ImuModelConfig {
    let gyro = NoiseParams {
        mean: 0.0,
        stddev: 4.36e-5,
        bias_mean: 1e-4,
        bias_stddev: 2e-5,
        dynamic_bias_stddev: 7.27e-6,
        dynamic_bias_correlation_time: 400.0,
        precision: 1e-7,
    };
    let accel = NoiseParams {
        mean: 0.0,
        stddev: 1.96e-4,
        bias_mean: 3e-3,
        bias_stddev: 1e-3,
        dynamic_bias_stddev: 4.9e-5,
        dynamic_bias_correlation_time: 400.0,
        precision: 1e-5,
    };
    let errors = |s: f64, m: f64| TriadErrors { scale_factor: [s, -s, 2.0 * s], misalignment: [m, -m, 2.0 * m, -2.0 * m, m, 0.5 * m] };
    ImuModelConfig {
        gyro: [gyro; 3],
        accel: [accel; 3],
        gyro_errors: errors(1e-3, 1e-3),
        accel_errors: errors(5e-4, 5e-4),
        gyro_g_sensitivity: [1e-5, 2e-6, -3e-6, 4e-6, 1e-5, 5e-6, -6e-6, 7e-6, 1e-5],
        ..Default::default()
    }
}

fn sample_loop<M: criterion::measurement::Measurement + 'static>(c: &mut Criterion<M>, name: &str) {
    let mut imu = ImuModel::new(&full_model(), 42).expect("valid config");
    let omega = Vector3::new(1e-2, -2e-2, 5e-3);
    let f = Vector3::new(0.1, -0.2, -9.81);
    let mut t_ns: u64 = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            t_ns += 4_000_000; // 250 Hz
            black_box(imu.measure(black_box(t_ns), black_box(&omega), black_box(&f)))
        })
    });
}

fn wall(c: &mut Criterion) {
    sample_loop(c, "imu_sample_full_error_model");
}

#[cfg(target_os = "linux")]
#[path = "common/cpu_time.rs"]
mod cpu_time;

#[cfg(target_os = "linux")]
fn cpu(c: &mut Criterion<cpu_time::ThreadCpuTime>) {
    sample_loop(c, "imu_sample_full_error_model_cpu_time");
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
