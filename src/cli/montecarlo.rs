//! `montecarlo`: filter consistency over N seeded runs of a scenario.
//!
//! Run `i` (0-based) simulates the scenario with seed `--seed + i` (its own
//! sensor noise, turn-on biases, preset unit errors and initial-heading
//! error) and runs the navigation filter on it (`InsConfig::for_sim`: the
//! filter assumes the simulated IMU; heading hint = truth + N(0, 2 deg)).
//! Runs are spread over `--threads` worker threads (default all cores);
//! each is independent and the results are combined in run order, so the
//! output does not depend on the number of threads.
//!
//! ## Per epoch (every `--epoch` s, right after the GPS epoch at or after it)
//!
//! - the average over the runs of the NEES of position, velocity and
//!   attitude (3 dof each: `e^T P^-1 e` with the filter's 3x3 block), and of
//!   the GPS position NIS (3 dof) over the runs that fused at that epoch;
//! - their two-sided 95 % chi-square bands: for a consistent filter `M avg ~
//!   chi2(3 M)`, band `chi2.ppf([0.025, 0.975], 3 M) / M` (Bar-Shalom et al.
//!   2001 sec. 5.4.2; [`crate::analysis::chi2::average_band`], exact
//!   quantiles). At a consistent filter an epoch lies outside with
//!   probability 5 %;
//! - the error envelopes: RMS over the runs of the north, east and down
//!   position (and velocity, attitude) errors, beside the filter's 3-sigma
//!   as 3 sqrt(mean over runs of its variance).
//!
//! The NEES band statistics use the epochs at which every run has a
//! solution (initialised); the NIS statistics every epoch with at least one
//! fused fix (band for that many runs).
//!
//! ## Outputs
//!
//! `montecarlo.csv` (per epoch: averages, bands, envelopes), and
//! `montecarlo_summary.csv` (the band fractions and final RMS),
//! `montecarlo.png` (NEES with its band, NIS with its band, horizontal and
//! vertical error envelopes against 3 sigma; jamming windows shaded).
//! Printed: the band fractions (overall and, with jamming windows, inside and
//! outside them), the final RMS errors against 3 sigma, and the throughput
//! in IMU samples per second (simulation and filter together).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use nalgebra::{Matrix3, Vector3};

use super::common::{check_range, par_map, parse_jam, run_overrides, CliError, CommonArgs};
use super::csvio::{self, Cell};
use super::progress::{CancelPoll, Progress};
use super::replay::States;
use super::table::{num, Table};
use crate::analysis::chi2;
use crate::config::{JamWindow, SimConfig};
use crate::ins::align::heading_hint_from_truth;
use crate::ins::mechanization::rotvec_from_quat;
use crate::ins::{Ins, InsConfig, InsOutput};
use crate::plot::{self, fmt_tick, Band, Figure, LegendPos, LineStyle, Panel, Scale, Series};
use crate::sim::engine::{SimEvent, Simulator};
use crate::sim::jamming::window_contains;
use crate::types::{s_to_ns, TruthState};

/// Confidence of the NEES / NIS bands.
pub const BAND_CONFIDENCE: f64 = 0.95;

/// Options of `montecarlo`.
#[derive(Args, Debug, Clone)]
pub struct MonteCarloArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Number of runs (seeds --seed, --seed + 1, ...).
    #[arg(long, default_value_t = 100, value_name = "N", allow_negative_numbers = true)]
    pub runs: usize,
    /// Built-in scenario (stationary, straight_cruise, drone_flight, circle).
    #[arg(long, value_name = "NAME")]
    pub scenario: Option<String>,
    /// Duration of each run [s].
    #[arg(long, default_value_t = 600.0, value_name = "S", allow_negative_numbers = true)]
    pub duration: f64,
    /// IMU rate [Hz] (default: the configuration's, 250).
    #[arg(long = "imu-rate", value_name = "HZ", allow_negative_numbers = true)]
    pub imu_rate: Option<f64>,
    /// GPS rate [Hz] (default: the configuration's, 10).
    #[arg(long = "gps-rate", value_name = "HZ", allow_negative_numbers = true)]
    pub gps_rate: Option<f64>,
    /// GPS jamming window START:END[:denied|degraded] in seconds; may repeat.
    #[arg(long = "jam", value_name = "START:END[:MODE]", value_parser = parse_jam)]
    pub jam: Vec<JamWindow>,
    /// Evaluation period [s].
    #[arg(long, default_value_t = 1.0, value_name = "S", allow_negative_numbers = true)]
    pub epoch: f64,
    /// Error states of the filter: 15 or 21.
    #[arg(long, value_enum, default_value = "15")]
    pub states: States,
    /// Covariance propagation period of the filter [s] (0 = every IMU
    /// sample; e.g. 0.01 for throughput, see `ins.cov_predict_period_s`).
    #[arg(long = "cov-period", default_value_t = 0.0, value_name = "S", allow_negative_numbers = true)]
    pub cov_period: f64,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
}

/// Everything that defines the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct McSetup {
    /// The simulator configuration of each run (seed `base_seed + i`).
    pub configs: Vec<SimConfig>,
    /// The filter configuration of each run (for its simulated IMU).
    pub ins: Vec<InsConfig>,
    pub duration_s: f64,
    pub epoch_s: f64,
    pub base_seed: u64,
}

impl McSetup {
    /// From the command line.
    pub fn from_args(a: &MonteCarloArgs) -> Result<Self, CliError> {
        if a.runs == 0 || a.runs > 100_000 {
            return Err(CliError::Usage(format!("--runs {}: must be in [1, 100000]", a.runs)));
        }
        check_range("--duration", a.duration, 1.0, 7.0 * 86_400.0)?;
        check_range("--epoch", a.epoch, 1e-3, a.duration)?;
        check_range("--cov-period", a.cov_period, 0.0, 0.1)?;
        let forced = run_overrides(a.scenario.as_deref(), a.imu_rate, a.gps_rate);
        let base_seed = a.common.base_seed()?;
        let mut configs = Vec::with_capacity(a.runs);
        for i in 0..a.runs as u64 {
            let seed = base_seed.checked_add(i).ok_or_else(|| CliError::Usage("--seed + --runs overflows u64".into()))?;
            let mut c = a.common.config_with(&[], None, Some(seed), &forced)?;
            c.jam_windows.extend(a.jam.iter().copied());
            if i == 0 {
                crate::sim::engine::validate(&c)?;
            }
            configs.push(c);
        }
        if a.epoch * configs[0].gps_rate_hz < 1.0 - 1e-9 {
            return Err(CliError::Usage(format!("--epoch {} s is shorter than the GPS period {} s", a.epoch, 1.0 / configs[0].gps_rate_hz)));
        }
        Ok(Self::new(configs, a.states, a.cov_period, a.duration, a.epoch, base_seed))
    }

    /// From explicit per-run configurations (their seeds are used as given).
    pub fn new(configs: Vec<SimConfig>, states: States, cov_period_s: f64, duration_s: f64, epoch_s: f64, base_seed: u64) -> Self {
        let ins = configs
            .iter()
            .map(|c| InsConfig { states: states.set(), cov_predict_period_s: cov_period_s, ..InsConfig::for_sim(c) })
            .collect();
        Self { configs, ins, duration_s, epoch_s, base_seed }
    }

    pub fn runs(&self) -> usize {
        self.configs.len()
    }

    /// Number of evaluation epochs (t = 0, epoch, 2 epoch, ... <= duration).
    pub fn n_epochs(&self) -> usize {
        (self.duration_s / self.epoch_s + 1e-9).floor() as usize + 1
    }

    /// Whether GPS is jammed (a window of the first run's configuration) at `t_s`.
    pub fn jammed_at(&self, t_s: f64) -> bool {
        self.configs.first().is_some_and(|c| c.jam_windows.iter().any(|w| window_contains(w, t_s)) || c.gps.jam)
    }
}

/// CPU time of the calling thread [s], from `/proc/thread-self/schedstat`
/// (Linux: time on the CPU in ns, first field); `None` elsewhere. Unlike
/// wall time it does not count waiting for a core on a shared machine.
pub fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// One run's per-epoch values (NaN where there was none).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunRecord {
    pub seed: u64,
    /// NEES of position, velocity, attitude.
    pub nees: Vec<[f64; 3]>,
    /// GPS position NIS of the fix at the epoch, if fused.
    pub nis: Vec<f64>,
    /// Errors estimate - truth: position N, E, D [m], velocity N, E, D [m/s],
    /// attitude rotation vector about N, E, D [rad].
    pub err: Vec<[f64; 9]>,
    /// The filter's variances of the same components.
    pub var: Vec<[f64; 9]>,
    pub imu_samples: u64,
    /// CPU time of the run's thread [s] (NaN where unavailable).
    pub cpu_s: f64,
}

/// NEES of the three 3-dof blocks, errors and variances of a solution.
pub fn epoch_values(out: &InsOutput, truth: &TruthState) -> ([f64; 3], [f64; 9], [f64; 9]) {
    let dp = out.nav.pos.ned_from(&truth.pos);
    let dv = out.nav.v_ned - truth.v_ned;
    let da = rotvec_from_quat(&(out.nav.q_nb * truth.q_nb.inverse()));
    let covs: [Matrix3<f64>; 3] = [out.cov_pos_ned(), out.cov_vel_ned(), out.cov_att_ned()];
    let errs: [Vector3<f64>; 3] = [dp, dv, da];
    let mut nees = [f64::NAN; 3];
    let mut e = [0.0; 9];
    let mut v = [0.0; 9];
    for k in 0..3 {
        if let Some(ch) = covs[k].cholesky() {
            nees[k] = errs[k].dot(&ch.solve(&errs[k]));
        }
        for i in 0..3 {
            e[3 * k + i] = errs[k][i];
            v[3 * k + i] = covs[k][(i, i)];
        }
    }
    (nees, e, v)
}

/// Run `index` of the setup.
pub fn run_one(setup: &McSetup, index: usize, progress: Option<&Progress>) -> Result<RunRecord, CliError> {
    let cpu0 = thread_cpu_s();
    let cfg = setup.configs[index].clone();
    let ins_cfg = setup.ins[index];
    let seed = cfg.seed;
    let mut sim = Simulator::new(cfg)?;
    let mut ins = Ins::new(ins_cfg).map_err(|e| CliError::Run(e.to_string()))?;
    let n = setup.n_epochs();
    let mut rec = RunRecord { seed, nees: vec![[f64::NAN; 3]; n], nis: vec![f64::NAN; n], err: vec![[f64::NAN; 9]; n], var: vec![[f64::NAN; 9]; n], imu_samples: 0, cpu_s: f64::NAN };
    let end_ns = s_to_ns(setup.duration_s);
    let epoch_ns = s_to_ns(setup.epoch_s).max(1);
    let mut next_epoch = 0usize;
    let mut heading_set = false;
    let mut poll = CancelPoll::default();
    let mut last_second = 0u64;
    while sim.peek_next_time() <= end_ns {
        poll.check()?;
        match sim.step() {
            Ok(SimEvent::Imu { truth, sample }) => {
                if !heading_set {
                    let yaw = crate::frames::euler_from_q(&truth.q_nb).2;
                    ins.set_heading_hint(heading_hint_from_truth(yaw, ins_cfg.init.heading_std_rad, seed));
                    heading_set = true;
                }
                let _ = ins.handle_imu(&sample);
                rec.imu_samples += 1;
                if let Some(p) = progress {
                    let s = sample.t_ns / 1_000_000_000;
                    if s > last_second {
                        p.inc(s - last_second);
                        last_second = s;
                    }
                }
            }
            Ok(SimEvent::Gps { truth, fix }) => {
                let st = ins.handle_gps(&fix);
                if next_epoch < n && fix.t_ns >= next_epoch as u64 * epoch_ns {
                    // The epoch this fix falls in (earlier ones without a fix stay NaN).
                    let k = ((fix.t_ns / epoch_ns) as usize).min(n - 1);
                    if let Some(out) = ins.output() {
                        let (nees, e, v) = epoch_values(&out, &truth);
                        rec.nees[k] = nees;
                        rec.err[k] = e;
                        rec.var[k] = v;
                    }
                    if let Some(nis) = st.nis_pos {
                        rec.nis[k] = nis;
                    }
                    next_epoch = k + 1;
                }
            }
            Err(_) => {}
        }
    }
    if let Some(p) = progress {
        let total = (setup.duration_s.floor() as u64).max(1);
        p.inc(total.saturating_sub(last_second));
    }
    if let (Some(a), Some(b)) = (cpu0, thread_cpu_s()) {
        rec.cpu_s = b - a;
    }
    Ok(rec)
}

/// The combined values at one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochStats {
    pub t_s: f64,
    /// Runs with a solution (all three NEES finite).
    pub n_nees: usize,
    pub nees: [f64; 3],
    pub nees_band: Option<(f64, f64)>,
    /// Runs that fused a GPS position at this epoch.
    pub n_nis: usize,
    pub nis: f64,
    pub nis_band: Option<(f64, f64)>,
    /// RMS over runs of the 9 errors (attitude in rad).
    pub rms: [f64; 9],
    /// 3 sqrt(mean variance) of the 9 components.
    pub sigma3: [f64; 9],
    pub jammed: bool,
}

/// Combine the runs epoch by epoch (in run order: deterministic).
pub fn aggregate(setup: &McSetup, runs: &[RunRecord]) -> Vec<EpochStats> {
    let n = setup.n_epochs();
    (0..n)
        .map(|k| {
            let t_s = k as f64 * setup.epoch_s;
            let (mut n_nees, mut nees) = (0usize, [0.0; 3]);
            let (mut n_nis, mut nis) = (0usize, 0.0);
            let (mut n_err, mut s2, mut sv) = (0usize, [0.0; 9], [0.0; 9]);
            for r in runs {
                let v = r.nees[k];
                if v.iter().all(|x| x.is_finite()) {
                    n_nees += 1;
                    for i in 0..3 {
                        nees[i] += v[i];
                    }
                }
                if r.nis[k].is_finite() {
                    n_nis += 1;
                    nis += r.nis[k];
                }
                if r.err[k].iter().all(|x| x.is_finite()) {
                    n_err += 1;
                    for i in 0..9 {
                        s2[i] += r.err[k][i] * r.err[k][i];
                        sv[i] += r.var[k][i];
                    }
                }
            }
            let avg = |s: f64, m: usize| if m > 0 { s / m as f64 } else { f64::NAN };
            EpochStats {
                t_s,
                n_nees,
                nees: nees.map(|s| avg(s, n_nees)),
                nees_band: chi2::average_band(n_nees, 3, BAND_CONFIDENCE),
                n_nis,
                nis: avg(nis, n_nis),
                nis_band: chi2::average_band(n_nis, 3, BAND_CONFIDENCE),
                rms: s2.map(|s| avg(s, n_err).sqrt()),
                sigma3: sv.map(|s| 3.0 * avg(s, n_err).max(0.0).sqrt()),
                jammed: setup.jammed_at(t_s),
            }
        })
        .collect()
}

/// How many values lie below, inside and above their bands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BandStats {
    pub total: usize,
    pub inside: usize,
    pub below: usize,
    pub above: usize,
}

impl BandStats {
    /// Count `(value, band)` pairs; pairs with a non-finite value or no band
    /// are not counted. Bounds are inclusive.
    pub fn count<'a>(items: impl IntoIterator<Item = (f64, Option<(f64, f64)>)> + 'a) -> Self {
        let mut s = Self::default();
        for (v, band) in items {
            let Some((lo, hi)) = band else { continue };
            if !v.is_finite() {
                continue;
            }
            s.total += 1;
            if v < lo {
                s.below += 1;
            } else if v > hi {
                s.above += 1;
            } else {
                s.inside += 1;
            }
        }
        s
    }
    /// Fraction inside; NaN without epochs.
    pub fn fraction_inside(&self) -> f64 {
        if self.total == 0 { f64::NAN } else { self.inside as f64 / self.total as f64 }
    }
}

/// Which epochs a band statistic covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Window {
    All,
    Jammed,
    Clear,
}

impl Window {
    fn name(self) -> &'static str {
        match self {
            Window::All => "all epochs",
            Window::Jammed => "GPS jammed",
            Window::Clear => "GPS clear",
        }
    }
    fn keeps(self, e: &EpochStats) -> bool {
        match self {
            Window::All => true,
            Window::Jammed => e.jammed,
            Window::Clear => !e.jammed,
        }
    }
}

/// Band statistics of the position, velocity, attitude NEES and the NIS
/// over the epochs of `window` (NEES: epochs where all `runs` have a solution).
pub fn band_stats(epochs: &[EpochStats], runs: usize, window: Window) -> [BandStats; 4] {
    let kept = || epochs.iter().filter(move |e| window.keeps(e));
    let nees = |i: usize| BandStats::count(kept().filter(|e| e.n_nees == runs).map(|e| (e.nees[i], e.nees_band)));
    [nees(0), nees(1), nees(2), BandStats::count(kept().map(|e| (e.nis, e.nis_band)))]
}

/// Everything `montecarlo` computed.
#[derive(Debug, Clone, PartialEq)]
pub struct McReport {
    pub scenario: String,
    pub imu_source: String,
    pub imu_rate_hz: f64,
    pub gps_rate_hz: f64,
    pub states: usize,
    pub cov_period_s: f64,
    pub runs_requested: usize,
    pub runs: Vec<RunRecord>,
    pub epochs: Vec<EpochStats>,
    pub jam_windows: Vec<JamWindow>,
    pub duration_s: f64,
    pub base_seed: u64,
    pub threads: usize,
    pub wall_s: f64,
    pub interrupted: bool,
}

impl McReport {
    pub fn imu_samples(&self) -> u64 {
        self.runs.iter().map(|r| r.imu_samples).sum()
    }
    /// CPU time of all runs [s] (NaN if unavailable).
    pub fn cpu_s(&self) -> f64 {
        self.runs.iter().map(|r| r.cpu_s).sum()
    }
}

/// Resolve the thread count (0 = all cores).
pub fn thread_count(threads: usize) -> usize {
    if threads == 0 { std::thread::available_parallelism().map_or(1, |p| p.get()) } else { threads }
}

/// Run all runs of `setup` on `threads` threads and combine them.
pub fn compute_setup(setup: &McSetup, threads: usize, quiet: bool) -> Result<McReport, CliError> {
    let runs_n = setup.runs();
    let progress = Progress::new("montecarlo", "run-seconds", (runs_n as u64) * (setup.duration_s.floor() as u64).max(1), !quiet);
    let start = Instant::now();
    let threads = thread_count(threads).min(runs_n).max(1);
    let outcomes = par_map((0..runs_n).collect(), threads, |i| run_one(setup, i, Some(&progress)));
    let wall_s = start.elapsed().as_secs_f64();
    progress.finish();
    let mut runs = Vec::with_capacity(runs_n);
    let mut interrupted = false;
    for o in outcomes {
        match o {
            Ok(r) => runs.push(r),
            Err(CliError::Interrupted) => interrupted = true,
            Err(e) => return Err(e),
        }
    }
    if runs.is_empty() {
        return Err(CliError::Interrupted);
    }
    let epochs = aggregate(setup, &runs);
    let c = &setup.configs[0];
    let imu_source = if !c.imu_source.sdf.is_empty() { format!("SDF {}", c.imu_source.sdf) } else { format!("preset {}", crate::config::presets::label(&c.imu_source.preset)) };
    Ok(McReport {
        scenario: c.scenario.clone(),
        imu_source,
        imu_rate_hz: c.imu_rate_hz,
        gps_rate_hz: c.gps_rate_hz,
        states: setup.ins[0].states.len(),
        cov_period_s: setup.ins[0].cov_predict_period_s,
        runs_requested: runs_n,
        runs,
        epochs,
        jam_windows: c.jam_windows.clone(),
        duration_s: setup.duration_s,
        base_seed: setup.base_seed,
        threads,
        wall_s,
        interrupted,
    })
}

/// Build the setup from the command line and run it.
pub fn compute(args: &MonteCarloArgs) -> Result<McReport, CliError> {
    let setup = McSetup::from_args(args)?;
    compute_setup(&setup, args.threads, args.common.quiet)
}

fn pct(x: f64) -> String {
    if x.is_finite() { format!("{:.1} %", 100.0 * x) } else { "-".into() }
}

/// The summary tables: band fractions, final errors, throughput.
pub fn tables(rep: &McReport) -> Vec<Table> {
    let m = rep.runs.len();
    let mut out = Vec::new();
    let jams: Vec<String> = rep.jam_windows.iter().map(|w| format!("{}-{} s {:?}", fmt_tick(w.start_s), fmt_tick(w.end_s), w.mode).to_lowercase()).collect();
    let title = format!(
        "montecarlo: {} runs of {} {} s (seeds {}..{}), IMU {} at {} Hz, GPS {} Hz, {}-state filter{}, jamming: {}",
        m,
        rep.scenario,
        fmt_tick(rep.duration_s),
        rep.base_seed,
        rep.base_seed + m as u64 - 1,
        rep.imu_source,
        fmt_tick(rep.imu_rate_hz),
        fmt_tick(rep.gps_rate_hz),
        rep.states,
        if rep.cov_period_s > 0.0 { format!(", covariance every {} s", fmt_tick(rep.cov_period_s)) } else { String::new() },
        if jams.is_empty() { "none".into() } else { jams.join(", ") }
    );
    let mut t = Table::new(title, &["statistic", "window", "epochs", "inside 95 % band", "below", "above", "mean of average"]);
    let windows: Vec<Window> = if rep.jam_windows.is_empty() { vec![Window::All] } else { vec![Window::All, Window::Clear, Window::Jammed] };
    let names = ["position NEES", "velocity NEES", "attitude NEES", "GPS position NIS"];
    for w in windows {
        let b = band_stats(&rep.epochs, m, w);
        for (i, name) in names.iter().enumerate() {
            if b[i].total == 0 && w == Window::Jammed && i == 3 {
                continue;
            }
            let vals: Vec<f64> = rep
                .epochs
                .iter()
                .filter(|e| w.keeps(e))
                .filter_map(|e| if i < 3 { (e.n_nees == m).then_some(e.nees[i]) } else { Some(e.nis) })
                .filter(|v| v.is_finite())
                .collect();
            let mean = if vals.is_empty() { f64::NAN } else { vals.iter().sum::<f64>() / vals.len() as f64 };
            t.row(vec![(*name).into(), w.name().into(), b[i].total.to_string(), pct(b[i].fraction_inside()), pct(b[i].below as f64 / b[i].total.max(1) as f64), pct(b[i].above as f64 / b[i].total.max(1) as f64), num(mean)]);
        }
    }
    if let Some(e) = rep.epochs.iter().find(|e| e.nees_band.is_some() && e.n_nees == m) {
        let (lo, hi) = e.nees_band.unwrap_or((f64::NAN, f64::NAN));
        t.note(format!("band of the average of {m} runs of a 3-dof NEES: chi2.ppf(0.025 / 0.975, {}) / {m} = [{}, {}]; expected: 95 % inside, mean 3", 3 * m, num(lo), num(hi)));
    }
    t.note("NEES: epochs where every run has a solution; NIS: epochs with at least one fused fix (band for that many runs)");
    out.push(t);

    if let Some(last) = rep.epochs.iter().rev().find(|e| e.rms[0].is_finite()) {
        let mut f = Table::new(format!("Errors at t = {} s over {m} runs: RMS over runs against the filter's 3 sigma", fmt_tick(last.t_s)), &["component", "RMS error", "3 sigma", "max RMS over time", "unit"]);
        let names = ["north", "east", "down", "v north", "v east", "v down", "attitude N", "attitude E", "attitude D"];
        for (i, name) in names.iter().enumerate() {
            let (scale, unit) = if i >= 6 { (1f64.to_degrees(), "deg") } else if i >= 3 { (1.0, "m/s") } else { (1.0, "m") };
            let max = rep.epochs.iter().map(|e| e.rms[i]).filter(|x| x.is_finite()).fold(f64::NAN, f64::max);
            f.row(vec![(*name).into(), num(last.rms[i] * scale), num(last.sigma3[i] * scale), num(max * scale), unit.into()]);
        }
        f.note("3 sigma = 3 sqrt(mean over runs of the filter's variance); attitude as rotation-vector error about N, E, D");
        out.push(f);
    }

    let samples = rep.imu_samples();
    let mut p = Table::new(format!("Throughput (simulation + {}-state filter)", rep.states), &["quantity", "value"]);
    p.row(vec!["IMU samples".into(), samples.to_string()]);
    p.row(vec!["wall time [s]".into(), num(rep.wall_s)]);
    p.row(vec!["worker threads".into(), rep.threads.to_string()]);
    p.row(vec!["IMU samples / s".into(), num(samples as f64 / rep.wall_s)]);
    p.row(vec!["IMU samples / s per thread (wall)".into(), num(samples as f64 / rep.wall_s / rep.threads as f64)]);
    p.row(vec!["CPU time of the runs [s]".into(), num(rep.cpu_s())]);
    p.row(vec!["IMU samples / CPU-second (per core)".into(), num(samples as f64 / rep.cpu_s())]);
    p.note("per core = samples / thread CPU time (excludes waiting for a core on a shared machine); per thread (wall) includes it");
    if rep.interrupted {
        p.note(format!("INTERRUPTED: {} of {} runs completed", rep.runs.len(), rep.runs_requested));
    }
    out.push(p);
    out
}

/// Shade the jamming windows over `[lo, hi]` in a panel (grey: denied,
/// olive: degraded; one legend entry per mode).
fn shade_jamming(p: &mut Panel, windows: &[JamWindow], duration_s: f64, lo: f64, hi: f64) {
    let mut labelled = [false; 2];
    for w in windows {
        let (a, b) = (w.start_s.max(0.0), w.end_s.min(duration_s));
        if b <= a || !(lo.is_finite() && hi.is_finite()) {
            continue;
        }
        let (k, name, color) = match w.mode {
            crate::config::JamMode::Denied => (0, "GPS jammed (denied)", plot::GREY_RGB),
            crate::config::JamMode::Degraded => (1, "GPS jammed (degraded)", plot::palette(8)),
        };
        let (x, l, h) = (vec![a, b], vec![lo, lo], vec![hi, hi]);
        let band = if labelled[k] { Band::unlabelled(x, l, h, color) } else { Band::new(name, x, l, h, color) };
        labelled[k] = true;
        p.push_band(Band { opacity: 0.15, ..band });
    }
}

fn finite_range(values: impl Iterator<Item = f64>, positive: bool) -> (f64, f64) {
    values.filter(|v| v.is_finite() && (!positive || *v > 0.0)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
}

/// Log scale when the positive values span more than `decades` decades.
fn auto_scale(lo: f64, hi: f64, decades: f64) -> Scale {
    if lo > 0.0 && hi.is_finite() && (hi / lo).log10() > decades { Scale::Log } else { Scale::Linear }
}

/// The lower end of a shading over a panel: 0 on a linear axis from 0.
fn shade_lo(scale: Scale, lo: f64) -> f64 {
    if scale == Scale::Linear { lo.min(0.0) } else { lo }
}

/// The figure: NEES with band, NIS with band, horizontal and down error envelopes.
pub fn figure(rep: &McReport) -> Figure {
    let m = rep.runs.len();
    let e = &rep.epochs;
    let full: Vec<&EpochStats> = e.iter().filter(|x| x.n_nees == m).collect();
    // NEES panel (log y: jammed epochs of an inconsistent filter can be large).
    let x: Vec<f64> = full.iter().map(|x| x.t_s).collect();
    let lo: Vec<f64> = full.iter().map(|x| x.nees_band.map_or(f64::NAN, |b| b.0)).collect();
    let hi: Vec<f64> = full.iter().map(|x| x.nees_band.map_or(f64::NAN, |b| b.1)).collect();
    let (ylo, yhi) = finite_range(full.iter().flat_map(|x| x.nees).chain(lo.iter().copied()).chain(hi.iter().copied()), true);
    let ys = auto_scale(ylo, yhi, 1.5);
    let mut nees = Panel::new(format!("Average NEES over {m} runs (3 dof each)"), "time [s]", "average NEES [-]").scales(Scale::Linear, ys).legend(LegendPos::UpperLeft);
    for (i, name) in ["position", "velocity", "attitude"].iter().enumerate() {
        nees.push(Series::new(*name, full.iter().map(|x| (x.t_s, x.nees[i])).collect(), plot::palette(i)).width(2));
    }
    nees.push(Series::new("3 (expected)", vec![(0.0, 3.0), (rep.duration_s, 3.0)], plot::BLACK_RGB).style(LineStyle::Dotted).width(1));
    shade_jamming(&mut nees, &rep.jam_windows, rep.duration_s, shade_lo(ys, ylo), yhi);
    nees.push_band(Band::new("95 % chi-square band", x, lo, hi, plot::palette(2)));

    let fused: Vec<&EpochStats> = e.iter().filter(|x| x.n_nis > 0).collect();
    let lo: Vec<f64> = fused.iter().map(|x| x.nis_band.map_or(f64::NAN, |b| b.0)).collect();
    let hi: Vec<f64> = fused.iter().map(|x| x.nis_band.map_or(f64::NAN, |b| b.1)).collect();
    let (ylo, yhi) = finite_range(fused.iter().map(|x| x.nis).chain(lo.iter().copied()).chain(hi.iter().copied()), true);
    let ys = auto_scale(ylo, yhi, 1.5);
    let mut nis = Panel::new("Average GPS position NIS (3 dof) over the runs that fused", "time [s]", "average NIS [-]").scales(Scale::Linear, ys).legend(LegendPos::UpperLeft);
    nis.push(Series::new("position NIS", fused.iter().map(|x| (x.t_s, x.nis)).collect(), plot::palette(3)).style(LineStyle::Markers).width(1));
    nis.push(Series::new("3 (expected)", vec![(0.0, 3.0), (rep.duration_s, 3.0)], plot::BLACK_RGB).style(LineStyle::Dotted).width(1));
    shade_jamming(&mut nis, &rep.jam_windows, rep.duration_s, shade_lo(ys, ylo), yhi);
    nis.push_band(Band::new("95 % chi-square band", fused.iter().map(|x| x.t_s).collect(), lo, hi, plot::palette(2)));

    let env = |title: &str, comps: &[(usize, &str)]| {
        let have: Vec<&EpochStats> = e.iter().filter(|x| x.rms[0].is_finite()).collect();
        let (ylo, yhi) = finite_range(have.iter().flat_map(|x| comps.iter().flat_map(move |(i, _)| [x.rms[*i], x.sigma3[*i]])), true);
        // Envelopes: log unless the values are within half a decade (they
        // start at the initial uncertainty and grow by decades in outages).
        let ys = auto_scale(ylo, yhi, 0.5);
        let mut p = Panel::new(title, "time [s]", "position error [m]").scales(Scale::Linear, ys).legend(LegendPos::UpperLeft);
        let (mut slo, mut shi) = (shade_lo(ys, ylo), yhi);
        if ys == Scale::Log {
            // Whole decades, so that every decade carries tick labels.
            (slo, shi) = (10f64.powf(ylo.log10().floor()), 10f64.powf(yhi.log10().ceil()));
            p.y_range = Some((slo, shi));
        }
        for (ci, (i, name)) in comps.iter().enumerate() {
            p.push(Series::new(format!("{name}: RMS over runs"), have.iter().map(|x| (x.t_s, x.rms[*i])).collect(), plot::palette(ci)).width(2));
            p.push(Series::new(format!("{name}: filter 3 sigma"), have.iter().map(|x| (x.t_s, x.sigma3[*i])).collect(), plot::palette(ci)).style(LineStyle::Dashed).width(2));
        }
        shade_jamming(&mut p, &rep.jam_windows, rep.duration_s, slo, shi);
        p
    };
    let horiz = env("Horizontal position error envelope", &[(0, "north"), (1, "east")]);
    let down = env("Vertical position error envelope", &[(2, "down")]);
    let title = format!(
        "Monte Carlo consistency: {m} runs of {} {} s, IMU {} at {} Hz, GPS {} Hz, {}-state filter",
        rep.scenario,
        fmt_tick(rep.duration_s),
        rep.imu_source,
        fmt_tick(rep.imu_rate_hz),
        fmt_tick(rep.gps_rate_hz),
        rep.states
    );
    Figure::new(title, 2, vec![nees, nis, horiz, down]).size(1800, 1250)
}

/// Write `montecarlo.csv`, `montecarlo_summary.csv` and `montecarlo.png`.
pub fn write_outputs(rep: &McReport, dir: &Path, no_plot: bool) -> Result<Vec<PathBuf>, CliError> {
    let mut files = Vec::new();
    let comps = ["n", "e", "d", "vn", "ve", "vd", "att_n", "att_e", "att_d"];
    let mut header: Vec<String> = [
        "t_s", "jammed", "runs_nees", "nees_pos", "nees_vel", "nees_att", "nees_band_lo", "nees_band_hi", "runs_nis", "nis_pos", "nis_band_lo", "nis_band_hi",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for c in comps {
        let unit = if c.starts_with("att") { "rad" } else if c.starts_with('v') { "m_s" } else { "m" };
        header.push(format!("rms_{c}_{unit}"));
        header.push(format!("sigma3_{c}_{unit}"));
    }
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    let band = |b: Option<(f64, f64)>| b.unwrap_or((f64::NAN, f64::NAN));
    let rows: Vec<Vec<Cell>> = rep
        .epochs
        .iter()
        .map(|e| {
            let (nl, nh) = band(e.nees_band);
            let (sl, sh) = band(e.nis_band);
            let mut r: Vec<Cell> = vec![
                e.t_s.into(),
                Cell::from(if e.jammed { "1" } else { "0" }),
                Cell::from(e.n_nees as u64),
                e.nees[0].into(),
                e.nees[1].into(),
                e.nees[2].into(),
                nl.into(),
                nh.into(),
                Cell::from(e.n_nis as u64),
                e.nis.into(),
                sl.into(),
                sh.into(),
            ];
            for i in 0..9 {
                r.push(e.rms[i].into());
                r.push(e.sigma3[i].into());
            }
            r
        })
        .collect();
    let p = dir.join("montecarlo.csv");
    csvio::write_csv(&p, &h, &rows)?;
    files.push(p);
    let m = rep.runs.len();
    let mut rows = Vec::new();
    for w in [Window::All, Window::Clear, Window::Jammed] {
        let b = band_stats(&rep.epochs, m, w);
        for (i, name) in ["nees_pos", "nees_vel", "nees_att", "nis_pos"].iter().enumerate() {
            rows.push(vec![Cell::from(*name), Cell::from(w.name()), Cell::from(b[i].total as u64), Cell::from(b[i].inside as u64), Cell::from(b[i].below as u64), Cell::from(b[i].above as u64), b[i].fraction_inside().into()]);
        }
    }
    let p = dir.join("montecarlo_summary.csv");
    csvio::write_csv(&p, &["statistic", "epochs", "count", "inside", "below", "above", "fraction_inside"], &rows)?;
    files.push(p);
    if !no_plot {
        let p = dir.join("montecarlo.png");
        plot::save_png(&figure(rep), &p)?;
        files.push(p);
    }
    Ok(files)
}

/// Run `montecarlo`: compute, print, write. After Ctrl-C the completed runs
/// are still reported and written, then the command exits as interrupted.
pub fn run(args: &MonteCarloArgs) -> Result<(McReport, Vec<PathBuf>), CliError> {
    // An unwritable --out must fail before the computation, not after it.
    args.common.check_out("montecarlo")?;
    let rep = compute(args)?;
    for t in tables(&rep) {
        super::common::say(&t.render());
    }
    let dir = args.common.out_dir("montecarlo")?;
    let files = write_outputs(&rep, &dir, args.common.no_plot)?;
    super::common::say_wrote(&files);
    if rep.interrupted {
        return Err(CliError::Interrupted);
    }
    Ok((rep, files))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_counting() {
        // GIVEN values against bands, including the bounds, a NaN and a missing band
        let b = Some((2.0, 4.0));
        let items = vec![(1.9, b), (2.0, b), (3.0, b), (4.0, b), (4.1, b), (5.0, b), (f64::NAN, b), (3.0, None)];
        let s = BandStats::count(items);
        // THEN bounds count as inside, NaN and band-less values are not counted
        assert_eq!(s, BandStats { total: 6, inside: 3, below: 1, above: 2 });
        assert!((s.fraction_inside() - 0.5).abs() < 1e-15);
        assert!(BandStats::default().fraction_inside().is_nan());
    }

    fn synthetic_setup(runs: usize, epochs: usize) -> McSetup {
        let cfg = SimConfig { jam_windows: vec![JamWindow { start_s: 2.0, end_s: 4.0, mode: crate::config::JamMode::Denied }], ..SimConfig::default() };
        McSetup::new(vec![cfg; runs], States::Fifteen, 0.0, (epochs - 1) as f64, 1.0, 1)
    }

    #[test]
    fn aggregation_and_band_fractions() {
        // GIVEN 2 runs over 6 epochs with known values
        let setup = synthetic_setup(2, 6);
        let mk = |nees: [f64; 6], nis: [f64; 6], err: f64| RunRecord {
            seed: 0,
            nees: nees.iter().map(|&v| [v, 2.0 * v, 3.0]).collect(),
            nis: nis.to_vec(),
            err: vec![[err; 9]; 6],
            var: vec![[4.0; 9]; 6],
            imu_samples: 0,
            cpu_s: 0.0,
        };
        let nan = f64::NAN;
        let runs = vec![mk([3.0, 3.0, 0.1, 20.0, nan, 3.0], [3.0, nan, nan, nan, 2.0, 3.0], 1.0), mk([3.0, 4.0, 0.1, 20.0, 3.0, 3.0], [3.0, 3.0, nan, nan, nan, 3.0], -3.0)];
        let e = aggregate(&setup, &runs);
        // THEN averages, counts and envelopes are those of the runs
        assert_eq!(e[1].nees[0], 3.5);
        assert_eq!(e[1].nees[1], 7.0);
        assert_eq!(e[4].n_nees, 1);
        assert_eq!((e[0].n_nis, e[1].n_nis, e[2].n_nis), (2, 1, 0));
        assert!(e[2].nis.is_nan() && e[2].nis_band.is_none());
        assert!((e[0].rms[0] - 5f64.sqrt()).abs() < 1e-12, "RMS of 1 and -3");
        assert!((e[0].sigma3[4] - 6.0).abs() < 1e-12, "3 sqrt(4)");
        assert!(!e[1].jammed && e[2].jammed && e[3].jammed && !e[4].jammed);
        // The band of the average of 2 runs: chi2(6) / 2 = [0.6186, 7.2221].
        let (lo, hi) = e[0].nees_band.unwrap();
        assert!((lo - 1.2373 / 2.0).abs() < 1e-3 && (hi - 14.4494 / 2.0).abs() < 1e-3, "{lo} {hi}");
        // Position NEES at epochs with both runs (0, 1, 2, 3, 5): 3, 3.5 inside, 0.1 below, 20 above, 3 inside.
        let b = band_stats(&e, 2, Window::All);
        assert_eq!(b[0], BandStats { total: 5, inside: 3, below: 1, above: 1 });
        // Velocity NEES (2x): 6, 7 inside; 0.2 below; 40 above; 6 inside.
        assert_eq!(b[1], BandStats { total: 5, inside: 3, below: 1, above: 1 });
        // NIS: epochs 0 (avg 3, 2 runs), 1 (3, 1 run), 4 (2, 1 run), 5 (3): all inside.
        assert_eq!(b[3], BandStats { total: 4, inside: 4, below: 0, above: 0 });
        // The jammed epochs 2 and 3 hold the two outliers.
        let j = band_stats(&e, 2, Window::Jammed);
        assert_eq!(j[0], BandStats { total: 2, inside: 0, below: 1, above: 1 });
        let c = band_stats(&e, 2, Window::Clear);
        assert_eq!(c[0], BandStats { total: 3, inside: 3, below: 0, above: 0 });
    }
}
