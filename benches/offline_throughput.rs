//! Throughput of the offline tools in IMU samples per second per core, for
//! the 15-state filter including the simulation (issue 4's target: >= 1 M
//! samples/s per core, so that 100 runs of 10 min at 1 kHz take about a
//! minute on two cores).
//!
//! Run: `cargo bench --no-default-features --bench offline_throughput`
//! (`-- --quick` for a shorter measurement).
//!
//! Measured on one thread, in that thread's CPU time (`/proc/thread-self/
//! schedstat`; wall time on a shared machine also counts waiting for a core):
//!
//! 1. `montecarlo` runs (drone_flight, x500 IMU at 1 kHz, GPS 10 Hz): the
//!    simulator and the filter, with the covariance propagated every sample
//!    and every 10 / 20 ms (`--cov-period`, `ins.cov_predict_period_s`);
//! 2. the parts: the simulator alone (truth + IMU + GPS models), the filter
//!    alone on recorded samples (every sample / 10 ms);
//! 3. `replay` of a simulated KF-GINS data set (parsing the text files,
//!    the filter, writing the result file).

use std::hint::black_box;
use std::time::Instant;

use ins_gps_sim::cli::kfgins::GpsEpoch;
use ins_gps_sim::cli::montecarlo::{self, thread_cpu_s, McSetup};
use ins_gps_sim::cli::replay::{self, ReplayArgs, States};
use ins_gps_sim::cli::simulate::{self, SimulateSetup};
use ins_gps_sim::config::SimConfig;
use ins_gps_sim::ins::{Ins, InsConfig};
use ins_gps_sim::sim::engine::{SimEvent, Simulator};
use ins_gps_sim::types::{GpsFix, ImuSample};

const RATE_HZ: f64 = 1000.0;

fn cfg(seed: u64) -> SimConfig {
    SimConfig { seed, imu_rate_hz: RATE_HZ, ..SimConfig::default() }
}

/// (samples, CPU s, wall s) of `f`, which returns its sample count.
fn measure(f: impl FnOnce() -> u64) -> (u64, f64, f64) {
    let (c0, w0) = (thread_cpu_s(), Instant::now());
    let n = f();
    let wall = w0.elapsed().as_secs_f64();
    let cpu = match (c0, thread_cpu_s()) {
        (Some(a), Some(b)) => b - a,
        _ => wall,
    };
    (n, cpu, wall)
}

fn report(name: &str, (n, cpu, wall): (u64, f64, f64)) {
    println!("{name:58} {n:>9} samples  {:>7.3} s CPU  {:>7.3} s wall  {:>6.3} M samples/s per core (CPU)  ({:.0} ns/sample)", cpu, wall, n as f64 / cpu / 1e6, cpu / n as f64 * 1e9);
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let duration_s = if quick { 60.0 } else { 300.0 };
    println!("offline throughput, drone_flight at {RATE_HZ} Hz IMU, 10 Hz GPS, {duration_s} s per run, one thread\n");

    // 1. Monte Carlo runs: simulation + filter.
    for cov in [0.0, 0.01, 0.02] {
        let setup = McSetup::new(vec![cfg(1), cfg(2)], States::Fifteen, cov, duration_s, 1.0, 1);
        let r = measure(|| (0..setup.runs()).map(|i| montecarlo::run_one(&setup, i, None).unwrap().imu_samples).sum());
        report(&format!("montecarlo run, 15 states, covariance every {}", if cov == 0.0 { "sample".into() } else { format!("{} ms", cov * 1e3) }), r);
    }
    let setup = McSetup::new(vec![cfg(1)], States::TwentyOne, 0.0, duration_s, 1.0, 1);
    report("montecarlo run, 21 states, covariance every sample", measure(|| montecarlo::run_one(&setup, 0, None).unwrap().imu_samples));

    // 2. The parts.
    let end_ns = (duration_s * 1e9) as u64;
    let mut imu: Vec<ImuSample> = Vec::new();
    let mut gps: Vec<(usize, GpsFix)> = Vec::new();
    let r = measure(|| {
        let mut sim = Simulator::new(cfg(3)).unwrap();
        let mut n = 0;
        while sim.peek_next_time() <= end_ns {
            match sim.step() {
                Ok(SimEvent::Imu { sample, .. }) => {
                    imu.push(sample);
                    n += 1;
                }
                Ok(SimEvent::Gps { fix, .. }) => gps.push((imu.len(), fix)),
                Err(_) => {}
            }
        }
        n
    });
    report("simulator alone (truth, IMU and GPS models)", r);
    for cov in [0.0, 0.01] {
        let ins_cfg = InsConfig { cov_predict_period_s: cov, ..InsConfig::for_sim(&cfg(3)) };
        let r = measure(|| {
            let mut ins = Ins::new(ins_cfg).unwrap();
            ins.set_heading_hint(0.0);
            let mut g = 0;
            for (k, s) in imu.iter().enumerate() {
                let _ = ins.handle_imu(s);
                while g < gps.len() && gps[g].0 == k + 1 {
                    black_box(ins.handle_gps(&gps[g].1));
                    g += 1;
                }
            }
            black_box(ins.nav());
            imu.len() as u64
        });
        report(&format!("filter alone, 15 states, covariance every {}", if cov == 0.0 { "sample".into() } else { format!("{} ms", cov * 1e3) }), r);
    }

    // 3. Replay of a simulated data set (text parsing + filter + result file).
    let dir = std::env::temp_dir().join(format!("ins_gps_sim_bench_replay_{}", std::process::id()));
    let s = SimulateSetup { cfg: cfg(4), duration_s: duration_s.min(120.0), lever_arm_b: Default::default(), epoch: GpsEpoch::default(), truth_every: 10 };
    simulate::write_dataset(&s, &dir, None).unwrap();
    let args = ReplayArgs {
        no_truth: true,
        common: replay::ReplayCommon { out: Some(dir.join("out")), quiet: true, no_plot: true, ..Default::default() },
        ..ReplayArgs::new(dir.join(simulate::OPTIONS_FILE))
    };
    let r = measure(|| replay::compute(&args).unwrap().counts.imu_used);
    report("replay (parse KF-GINS files, filter, write result)", r);
    let _ = std::fs::remove_dir_all(&dir);

    // 4. Issue 9's replay target: 87,450 samples (200 Hz, 437.25 s), 5 Hz
    // GNSS, as the KF-GINS comparison data; at most 0.15 s of CPU. The whole
    // command (parse, filter, result file, truth comparison) with 15 and 21
    // states (KF-GINS's), each the best of 3 (the machine is shared).
    let dir = std::env::temp_dir().join(format!("ins_gps_sim_bench_replay437_{}", std::process::id()));
    let c = SimConfig { seed: 5, imu_rate_hz: 200.0, gps_rate_hz: 5.0, ..SimConfig::default() };
    let s = SimulateSetup { cfg: c, duration_s: 437.245, lever_arm_b: Default::default(), epoch: GpsEpoch::default(), truth_every: 1 };
    simulate::write_dataset(&s, &dir, None).unwrap();
    for states in [States::Fifteen, States::TwentyOne] {
        let args = ReplayArgs {
            states,
            common: replay::ReplayCommon { out: Some(dir.join("out")), quiet: true, no_plot: true, ..Default::default() },
            ..ReplayArgs::new(dir.join(simulate::OPTIONS_FILE))
        };
        let best = (0..3)
            .map(|_| measure(|| replay::compute(&args).unwrap().counts.imu_used + 1))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        report(&format!("replay 200 Hz x 437 s, {} states, with truth (target <= 0.15 s CPU)", if states == States::Fifteen { 15 } else { 21 }), best);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
