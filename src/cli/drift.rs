//! `drift`: Hybrid Navigation System Part 3's experiment done properly: how far each grade of IMU
//! dead-reckons without GPS.
//!
//! For each grade (a preset name, a preset YAML or an SDF file; default
//! `consumer`, `tactical`, `navigation`) and each of `--seeds` seeds, the
//! simulator flies the `straight_cruise` scenario (15 m/s due east, level)
//! and the IMU samples are integrated:
//!
//! - `--model 3d` (default): full WGS-84 strapdown (the INS mechanization,
//!   [`crate::ins::mechanization`], coning/sculling, gravity, Earth rate,
//!   transport rate) started from the true state at t = 0, GPS denied for the
//!   whole `--duration`. `--vertical hold` keeps height and vertical velocity
//!   at the truth (as a barometer would), isolating the horizontal channels;
//!   the default `free` is the pure inertial navigator, whose vertical
//!   channel diverges (it is reported too).
//! - `--model 1d`: Hybrid Navigation System Part 3's model: the forward accelerometer's error (bias
//!   plus white noise, from the same sensor model) integrated twice with the
//!   seed's Euler scheme, no gravity, no attitude.
//!
//! The closed forms printed beside the simulation are those of
//! [`super::theory`], evaluated with each seed's actual biases (Gazebo draws
//! the sign of a turn-on bias at random) and the white-noise densities:
//!
//! - 3D: `dp_N = b_N (1 - cos w t)/w^2 - g bg_E (t - sin(w t)/w)/w^2`, and
//!   `dp_E` likewise, `w = sqrt(g/(R + h))` (Schuler); noise variance
//!   `n_a^2/w^3 (wt/2 - sin 2wt / 4) + g^2 n_g^2/w^5 (3wt/2 - 2 sin wt + sin 2wt / 4)`;
//! - 1D: `p = b t^2 / 2`, `sigma = n t^(3/2) / sqrt(3)`.
//!
//! The table compares the root-mean-square error over seeds with the
//! closed form's `sqrt(mean over seeds of |bias part|^2 + var)`, the
//! expectation of the same quantity, at 60 s, 300 s and the end.
//!
//! Outputs: `drift.png` (error against time, log scale, one colour per grade:
//! mean over seeds with a mean +- sd band, closed form dashed), `drift.csv`
//! (those curves) and `drift_seeds.csv` (every seed at the table times).

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use nalgebra::{Matrix3, Vector3};

use super::common::{check_range, dbl, mean_sd, par_map, text, CliError, CommonArgs};
use super::csvio::{self, Cell};
use super::progress::{cancelled, CancelPoll, Progress};
use super::table::{num, sig, Table};
use super::theory::{self, HorizontalPrediction, NedErrors};
use crate::config::params::ParamValue;
use crate::config::SimConfig;
use crate::ins::config::ImuSampleModel;
use crate::ins::mechanization::{self, ImuIncrement, MechHistory, NavState, RateHistory};
use crate::plot::{self, fmt_tick, Band, Figure, LegendPos, LineStyle, NotesPos, Panel, Scale, Series};
use crate::sim::engine::{SimEvent, Simulator};
use crate::sim::imu::triad_matrix;
use crate::types::{ns_to_s, s_to_ns, ImuSample, TruthState};

/// Which integration model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DriftModel {
    /// Full 3D strapdown on WGS-84.
    #[value(name = "3d")]
    ThreeD,
    /// Hybrid Navigation System Part 3's 1D double integration.
    #[value(name = "1d")]
    OneD,
    /// Both, side by side.
    Both,
}

/// Vertical channel treatment of the 3D model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Vertical {
    /// Pure inertial (the vertical channel diverges).
    Free,
    /// Height and vertical velocity held at the truth (barometer-like).
    Hold,
}

/// Options of `drift`.
#[derive(Args, Debug, Clone)]
pub struct DriftArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// IMU grades to compare: preset names, preset YAML or SDF files, comma
    /// separated (default consumer,tactical,navigation; or the IMU given by
    /// --imu-preset / --imu-sdf).
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub grades: Option<Vec<String>>,
    /// Time without GPS [s].
    #[arg(long, default_value_t = 600.0, value_name = "S", allow_negative_numbers = true)]
    pub duration: f64,
    /// Number of seeds per grade (--seed, --seed + 1, ...).
    #[arg(long, default_value_t = 10, value_name = "N", allow_negative_numbers = true)]
    pub seeds: u64,
    /// Integration model.
    #[arg(long, value_enum, default_value = "3d")]
    pub model: DriftModel,
    /// Vertical channel of the 3D model.
    #[arg(long, value_enum, default_value = "free")]
    pub vertical: Vertical,
    /// IMU rate [Hz] (default 100 Hz, Hybrid Navigation System Part 3's dt = 0.01 s).
    #[arg(long = "imu-rate", value_name = "HZ", allow_negative_numbers = true)]
    pub imu_rate: Option<f64>,
    /// Interval of the recorded error curves [s].
    #[arg(long = "record-dt", default_value_t = 1.0, value_name = "S", allow_negative_numbers = true)]
    pub record_dt: f64,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
}

/// The default IMU rate of `drift` [Hz].
pub const DEFAULT_RATE_HZ: f64 = 100.0;

/// One integrated run.
#[derive(Debug, Clone, PartialEq)]
pub struct DriftRun {
    pub seed: u64,
    /// Record times since GPS loss [s].
    pub t_s: Vec<f64>,
    /// Horizontal error |estimate - truth| [m] (1D: |p|).
    pub horizontal_m: Vec<f64>,
    /// Height error estimate - truth [m] (3D, free vertical channel; 0 otherwise).
    pub vertical_m: Vec<f64>,
    /// Closed-form prediction at the record times.
    pub predicted: Vec<HorizontalPrediction>,
}

/// The constant errors and noise densities of the IMU in `cfg` on the truth
/// `truth` (level, unaccelerated flight), in body axes: accelerometer error,
/// gyro error, accelerometer and gyro white-noise densities.
pub fn body_errors(sim: &Simulator, truth: &TruthState) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let cfg = sim.config();
    let imu = sim.imu_model();
    let i3 = Matrix3::identity();
    let g_sens = Matrix3::from_row_slice(&cfg.imu.gyro_g_sensitivity);
    let b_a = (triad_matrix(&cfg.imu.accel_errors) - i3) * truth.f_ib_b + imu.accel_offset();
    let b_g = (triad_matrix(&cfg.imu.gyro_errors) - i3) * truth.omega_ib_b + g_sens * truth.f_ib_b + imu.gyro_offset();
    let rate = cfg.imu_rate_hz;
    let dens = |p: &[crate::config::NoiseParams; 3]| Vector3::new(p[0].stddev, p[1].stddev, p[2].stddev) / rate.sqrt();
    (b_a, b_g, dens(&cfg.imu.accel), dens(&cfg.imu.gyro))
}

struct Recorder {
    record_ns: u64,
    next_k: u64,
}

impl Recorder {
    fn due(&mut self, t_ns: u64) -> bool {
        if t_ns >= self.next_k.saturating_mul(self.record_ns) {
            self.next_k = t_ns / self.record_ns + 1;
            true
        } else {
            false
        }
    }
}

fn first_imu(sim: &mut Simulator) -> Result<(TruthState, ImuSample), CliError> {
    for _ in 0..1000 {
        if let Ok(SimEvent::Imu { truth, sample }) = sim.step() {
            return Ok((truth, sample));
        }
    }
    Err(CliError::Run("the simulator produced no IMU sample".into()))
}

/// One 3D strapdown run from the true state (see the module documentation).
pub fn run_3d(cfg: &SimConfig, duration_s: f64, record_dt_s: f64, vertical: Vertical) -> Result<DriftRun, CliError> {
    let mut sim = Simulator::new(cfg.clone())?;
    let (truth0, s0) = first_imu(&mut sim)?;
    let (b_a, b_g, n_a, n_g) = body_errors(&sim, &truth0);
    let c_nb = truth0.q_nb.to_rotation_matrix().into_inner();
    let errs = NedErrors::from_body(&c_nb, &b_a, &b_g, &n_a, &n_g);
    let origin = truth0.pos;
    let mut nav = NavState { t_ns: truth0.t_ns, pos: truth0.pos, v_ned: truth0.v_ned, q_nb: truth0.q_nb };
    let mut hist = MechHistory::default();
    let mut prev = s0;
    let mut prev2: Option<ImuSample> = None;
    let mut rec = Recorder { record_ns: s_to_ns(record_dt_s).max(1), next_k: 1 };
    let mut run = DriftRun { seed: cfg.seed, t_s: vec![0.0], horizontal_m: vec![0.0], vertical_m: vec![0.0], predicted: vec![theory::horizontal(&errs, &origin, 0.0)] };
    let end_ns = s_to_ns(duration_s);
    let mut poll = CancelPoll::default();
    while sim.peek_next_time() <= end_ns {
        poll.check()?;
        let Ok(SimEvent::Imu { truth, sample }) = sim.step() else { continue };
        let dt = ns_to_s(sample.t_ns - prev.t_ns);
        if dt <= 0.0 {
            continue;
        }
        // The filter's increments: third-order (quadratic through three samples).
        let older = prev2.as_ref().map(|o: &ImuSample| (&o.gyro, &o.accel, ns_to_s(prev.t_ns - o.t_ns)));
        let rh = RateHistory { omega_prev: &prev.gyro, f_prev: &prev.accel, older };
        let inc = ImuIncrement::from_rates(ImuSampleModel::Point, &rh, &sample.gyro, &sample.accel, dt);
        let (mut next, _) = mechanization::strapdown_step(&nav, &hist, &inc, sample.t_ns);
        if vertical == Vertical::Hold {
            next.pos.h_m = truth.pos.h_m;
            next.v_ned.z = truth.v_ned.z;
        }
        mechanization::advance_history(&mut hist, &inc, &nav.v_ned, &next.v_ned);
        if !next.is_finite() {
            return Err(CliError::Run(format!("strapdown state not finite at t = {} s", ns_to_s(sample.t_ns))));
        }
        nav = next;
        prev2 = Some(prev);
        prev = sample;
        if rec.due(sample.t_ns) {
            let t = ns_to_s(sample.t_ns - truth0.t_ns);
            let d = nav.pos.ned_from(&truth.pos);
            run.t_s.push(t);
            run.horizontal_m.push(d.x.hypot(d.y));
            run.vertical_m.push(nav.pos.h_m - truth.pos.h_m);
            run.predicted.push(theory::horizontal(&errs, &origin, t));
        }
    }
    Ok(run)
}

/// One run of Hybrid Navigation System Part 3's 1D model on the forward accelerometer.
pub fn run_1d(cfg: &SimConfig, duration_s: f64, record_dt_s: f64) -> Result<DriftRun, CliError> {
    let mut sim = Simulator::new(cfg.clone())?;
    let (truth0, s0) = first_imu(&mut sim)?;
    let (b_a, _, n_a, _) = body_errors(&sim, &truth0);
    let (b, n) = (b_a.x, n_a.x);
    let pred = |t: f64| HorizontalPrediction { mean_ne: [theory::one_d_bias(b, t), 0.0], var_ne: [theory::one_d_noise_sigma(n, t).powi(2), 0.0], tilt_rad: 0.0 };
    let (mut v, mut p) = (0.0f64, 0.0f64);
    let mut prev_t = s0.t_ns;
    let mut rec = Recorder { record_ns: s_to_ns(record_dt_s).max(1), next_k: 1 };
    let mut run = DriftRun { seed: cfg.seed, t_s: vec![0.0], horizontal_m: vec![0.0], vertical_m: vec![0.0], predicted: vec![pred(0.0)] };
    let end_ns = s_to_ns(duration_s);
    let mut poll = CancelPoll::default();
    while sim.peek_next_time() <= end_ns {
        poll.check()?;
        let Ok(SimEvent::Imu { truth, sample }) = sim.step() else { continue };
        let dt = ns_to_s(sample.t_ns - prev_t);
        prev_t = sample.t_ns;
        // Hybrid Navigation System Part 3: v[i] = v[i-1] + a[i] dt; p[i] = p[i-1] + v[i] dt.
        let a = sample.accel.x - truth.f_ib_b.x;
        v += a * dt;
        p += v * dt;
        if rec.due(sample.t_ns) {
            let t = ns_to_s(sample.t_ns - truth0.t_ns);
            run.t_s.push(t);
            run.horizontal_m.push(p.abs());
            run.vertical_m.push(0.0);
            run.predicted.push(pred(t));
        }
    }
    Ok(run)
}

/// Runs of one grade and model, aggregated over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct GradeResult {
    pub grade: String,
    pub model: DriftModel,
    pub runs: Vec<DriftRun>,
}

/// Statistics over seeds at one record index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub t_s: f64,
    pub mean: f64,
    pub sd: f64,
    pub rms: f64,
    /// `sqrt(mean over seeds of the predicted mean square)`.
    pub closed_rms: f64,
    /// Mean over seeds of the bias-driven prediction's norm.
    pub closed_bias: f64,
    /// Mean over seeds of the predicted noise sigma.
    pub closed_sigma: f64,
    pub tilt_rad: f64,
    /// Mean height error (3D free vertical channel).
    pub vertical_mean: f64,
}

impl GradeResult {
    /// Number of record points common to all runs.
    pub fn len(&self) -> usize {
        self.runs.iter().map(|r| r.t_s.len()).min().unwrap_or(0)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn stats(&self, i: usize) -> Stats {
        let h: Vec<f64> = self.runs.iter().map(|r| r.horizontal_m[i]).collect();
        let (mean, sd) = mean_sd(&h);
        let ms = self.runs.iter().map(|r| r.predicted[i].mean_square()).sum::<f64>() / self.runs.len().max(1) as f64;
        let avg = |f: &dyn Fn(&DriftRun) -> f64| self.runs.iter().map(f).sum::<f64>() / self.runs.len().max(1) as f64;
        Stats {
            t_s: self.runs.first().map_or(f64::NAN, |r| r.t_s[i]),
            mean,
            sd,
            rms: super::common::rms(&h),
            closed_rms: ms.sqrt(),
            closed_bias: avg(&|r| r.predicted[i].bias_norm()),
            closed_sigma: avg(&|r| r.predicted[i].noise_sigma()),
            tilt_rad: avg(&|r| r.predicted[i].tilt_rad),
            vertical_mean: avg(&|r| r.vertical_m[i]),
        }
    }
    /// Index of the record time nearest `t`.
    pub fn index_at(&self, t: f64) -> Option<usize> {
        let r = self.runs.first()?;
        let n = self.len();
        (0..n).min_by(|&a, &b| (r.t_s[a] - t).abs().total_cmp(&(r.t_s[b] - t).abs()))
    }
}

fn model_name(m: DriftModel) -> &'static str {
    match m {
        DriftModel::ThreeD => "3d",
        DriftModel::OneD => "1d",
        DriftModel::Both => "both",
    }
}

/// The IMU source parameter for a grade name.
fn grade_source(g: &str) -> (&'static str, &str) {
    if g.ends_with(".sdf") {
        ("imu_sdf", g)
    } else {
        ("imu_preset", g)
    }
}

/// Label of a grade: a preset file's `name:` (see `presets::label`).
fn grade_label(g: &str) -> String {
    crate::config::presets::label(g)
}

/// Everything `drift` computed.
#[derive(Debug, Clone, PartialEq)]
pub struct DriftReport {
    pub results: Vec<GradeResult>,
    pub duration_s: f64,
    pub rate_hz: f64,
    pub scenario: String,
    pub vertical: Vertical,
    /// Whether Ctrl-C stopped the runs (results hold the finished ones).
    pub interrupted: bool,
}

/// Run the experiment (no printing besides progress).
pub fn compute(args: &DriftArgs) -> Result<DriftReport, CliError> {
    let common = &args.common;
    check_range("--duration", args.duration, 1.0, 7.0 * 86_400.0)?;
    check_range("--record-dt", args.record_dt, 1e-3, args.duration)?;
    if args.seeds == 0 || args.seeds > 100_000 {
        return Err(CliError::Usage(format!("--seeds = {}: must be in [1, 100000]", args.seeds)));
    }
    let grades: Vec<String> = match &args.grades {
        Some(g) if !g.is_empty() => g.iter().map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect(),
        _ => match (&common.imu_preset, &common.imu_sdf) {
            (Some(p), _) => vec![p.clone()],
            (None, Some(s)) => vec![s.display().to_string()],
            _ => vec!["consumer".into(), "tactical".into(), "navigation".into()],
        },
    };
    let models: Vec<DriftModel> = match args.model {
        DriftModel::Both => vec![DriftModel::ThreeD, DriftModel::OneD],
        m => vec![m],
    };
    let base_seed = common.base_seed()?;
    let defaults: Vec<(&str, ParamValue)> = vec![("imu_rate_hz", dbl(DEFAULT_RATE_HZ)), ("scenario", text("straight_cruise")), ("gps_rate_hz", dbl(1.0))];
    let forced: Vec<(&str, ParamValue)> = args.imu_rate.map(|r| vec![("imu_rate_hz", dbl(r))]).unwrap_or_default();
    // Build (and so validate) every configuration before running anything.
    let mut jobs = Vec::new();
    for (gi, g) in grades.iter().enumerate() {
        for &m in &models {
            for k in 0..args.seeds {
                let seed = base_seed.wrapping_add(k);
                let cfg = common.config_with(&defaults, Some(grade_source(g)), Some(seed), &forced)?;
                jobs.push((gi, m, cfg));
            }
        }
    }
    let rate_hz = jobs.first().map_or(DEFAULT_RATE_HZ, |j| j.2.imu_rate_hz);
    let scenario = jobs.first().map_or_else(|| "straight_cruise".to_string(), |j| j.2.scenario.clone());
    let progress = Progress::new("drift", "runs", jobs.len() as u64, !common.quiet);
    let (duration, record_dt, vertical) = (args.duration, args.record_dt, args.vertical);
    let outcomes = par_map(jobs, args.threads, |(gi, m, cfg)| {
        if cancelled() {
            return (gi, m, Err(CliError::Interrupted));
        }
        let r = match m {
            DriftModel::OneD => run_1d(&cfg, duration, record_dt),
            _ => run_3d(&cfg, duration, record_dt, vertical),
        };
        progress.inc(1);
        (gi, m, r)
    });
    progress.finish();
    let mut results: Vec<GradeResult> = Vec::new();
    let mut interrupted = false;
    for (gi, m, r) in outcomes {
        let run = match r {
            Ok(run) => run,
            Err(CliError::Interrupted) => {
                interrupted = true;
                continue;
            }
            Err(e) => return Err(e),
        };
        let label = grade_label(&grades[gi]);
        match results.iter_mut().find(|g| g.grade == label && g.model == m) {
            Some(g) => g.runs.push(run),
            None => results.push(GradeResult { grade: label, model: m, runs: vec![run] }),
        }
    }
    Ok(DriftReport { results, duration_s: args.duration, rate_hz, scenario, vertical, interrupted })
}

/// The summary table: per grade at 60 s, 300 s and the end.
pub fn table(report: &DriftReport) -> Table {
    let title = format!(
        "Horizontal position error without GPS: {}, {} Hz IMU, {:.0} s{}",
        report.scenario,
        fmt_tick(report.rate_hz),
        report.duration_s,
        if report.vertical == Vertical::Hold { ", vertical channel held at the truth" } else { "" }
    );
    let mut t = Table::new(
        title,
        &["model", "grade", "seeds", "t [s]", "mean [m]", "sd [m]", "RMS [m]", "closed form RMS [m]", "RMS/closed", "bias part [m]", "noise sigma [m]", "tilt [deg]", "height err [m]"],
    );
    for g in &report.results {
        let mut times = vec![60.0, 300.0];
        times.retain(|&x| x < report.duration_s - 1e-9);
        times.push(report.duration_s);
        let mut seen = Vec::new();
        for tt in times {
            let Some(i) = g.index_at(tt) else { continue };
            if seen.contains(&i) {
                continue;
            }
            seen.push(i);
            let s = g.stats(i);
            let three_d = g.model == DriftModel::ThreeD;
            t.row(vec![
                model_name(g.model).into(),
                g.grade.clone(),
                g.runs.len().to_string(),
                format!("{:.0}", s.t_s),
                num(s.mean),
                num(s.sd),
                num(s.rms),
                num(s.closed_rms),
                sig(s.rms / s.closed_rms, 3),
                num(s.closed_bias),
                num(s.closed_sigma),
                if three_d { sig(s.tilt_rad.to_degrees(), 3) } else { "-".into() },
                if three_d && report.vertical == Vertical::Free { num(s.vertical_mean) } else { "-".into() },
            ]);
        }
    }
    t.note("mean, sd, RMS: horizontal error over seeds. closed form RMS = sqrt(mean over seeds of |bias part|^2 + noise variance),");
    t.note("  evaluated with each seed's drawn biases (Gazebo turn-on biases have a random sign) and the white-noise densities.");
    t.note("3d: Schuler loop dp = b (1 - cos wt)/w^2 + g bg (t - sin(wt)/w)/w^2 per horizontal axis, w = sqrt(g/(R+h)), 84 min period;");
    t.note("    noise var = n_a^2/w^3 (wt/2 - sin(2wt)/4) + g^2 n_g^2/w^5 (3wt/2 - 2 sin(wt) + sin(2wt)/4); small-angle: valid while tilt << 0.1 rad.");
    t.note("1d: Hybrid Navigation System Part 3's double integration of the forward accelerometer: p = b t^2/2, sigma = n t^1.5/sqrt(3).");
    if report.vertical == Vertical::Free {
        t.note("height err: mean height error of the free (unstable) vertical channel, b_D (cosh(w_v t) - 1)/w_v^2, w_v^2 = 2g/R.");
    }
    t
}

/// The figure: error against time, one colour per grade, a panel per model.
pub fn figure(report: &DriftReport) -> Figure {
    let mut panels = Vec::new();
    let mut models: Vec<DriftModel> = Vec::new();
    for g in &report.results {
        if !models.contains(&g.model) {
            models.push(g.model);
        }
    }
    for m in models {
        let title = match m {
            DriftModel::OneD => "1D double integration (Hybrid Navigation System Part 3's model)".to_string(),
            _ => format!("3D strapdown, WGS-84{}", if report.vertical == Vertical::Hold { " (height held)" } else { "" }),
        };
        let mut p = Panel::new(title, "time since GPS loss [s]", "horizontal position error [m]")
            .scales(Scale::Linear, Scale::Log)
            .legend(LegendPos::LowerRight)
            .notes_at(NotesPos::UpperLeft);
        for (k, g) in report.results.iter().filter(|g| g.model == m).enumerate() {
            let c = plot::palette(k);
            let n = g.len();
            let stats: Vec<Stats> = (1..n).map(|i| g.stats(i)).collect();
            let t: Vec<f64> = stats.iter().map(|s| s.t_s).collect();
            p.push_band(Band::unlabelled(
                t.clone(),
                stats.iter().map(|s| (s.mean - s.sd).max(s.mean * 0.02)).collect(),
                stats.iter().map(|s| s.mean + s.sd).collect(),
                c,
            ));
            p.push(Series::new(format!("{}: mean of {} seeds, band +-1 sd", g.grade, g.runs.len()), stats.iter().map(|s| (s.t_s, s.mean)).collect(), c));
            p.push(Series::unlabelled(stats.iter().map(|s| (s.t_s, s.closed_rms)).collect(), c).style(LineStyle::Dashed));
        }
        // One legend entry for all dashed curves (a single point draws nothing).
        if let Some(&pt) = p.series.iter().rev().find_map(|s| s.points.iter().find(|q| q.1 > 0.0)) {
            p.push(Series::new("closed form (RMS over seeds), dashed", vec![pt], plot::BLACK_RGB).style(LineStyle::Dashed));
        }
        match m {
            DriftModel::OneD => {
                p.note("p = b t^2/2 + white noise, sigma = n t^1.5/sqrt(3)");
            }
            _ => {
                p.note("Schuler: dp = b (1-cos wt)/w^2 + g bg (t - sin(wt)/w)/w^2");
                p.note("w = sqrt(g/(R+h)): 84 min period");
            }
        }
        panels.push(p);
    }
    let seeds = report.results.first().map_or(0, |g| g.runs.len());
    let title = format!("Dead-reckoning drift by IMU grade without GPS: {}, {} Hz IMU, {} seeds", report.scenario, fmt_tick(report.rate_hz), seeds);
    let cols = panels.len().max(1);
    let fig = Figure::new(title, cols, panels);
    if cols == 1 {
        fig
    } else {
        fig.size(1800, 750)
    }
}

/// Write `drift.csv`, `drift_seeds.csv` and `drift.png`.
pub fn write_outputs(report: &DriftReport, dir: &Path, no_plot: bool) -> Result<Vec<PathBuf>, CliError> {
    let mut files = Vec::new();
    let mut rows = Vec::new();
    for g in &report.results {
        for i in 0..g.len() {
            let s = g.stats(i);
            rows.push(vec![
                Cell::from(model_name(g.model)),
                Cell::from(g.grade.as_str()),
                s.t_s.into(),
                s.mean.into(),
                s.sd.into(),
                s.rms.into(),
                s.closed_rms.into(),
                s.closed_bias.into(),
                s.closed_sigma.into(),
                s.tilt_rad.into(),
                s.vertical_mean.into(),
            ]);
        }
    }
    let p = dir.join("drift.csv");
    csvio::write_csv(
        &p,
        &["model", "grade", "t_s", "mean_m", "sd_m", "rms_m", "closed_form_rms_m", "closed_form_bias_m", "closed_form_noise_sigma_m", "tilt_rad", "height_error_mean_m"],
        &rows,
    )?;
    files.push(p);
    let mut rows = Vec::new();
    for g in &report.results {
        // The table's times: 60 s and 300 s when shorter than the run, and
        // its end, each once (a run of 60 s or 300 s gave its last row twice).
        let mut times = vec![60.0, 300.0];
        times.retain(|&x| x < report.duration_s - 1e-9);
        times.push(report.duration_s);
        let mut idx: Vec<usize> = times.iter().filter_map(|&tt| g.index_at(tt)).collect();
        idx.dedup();
        for r in &g.runs {
            for &i in &idx {
                let pr = &r.predicted[i];
                rows.push(vec![
                    Cell::from(model_name(g.model)),
                    Cell::from(g.grade.as_str()),
                    Cell::from(r.seed),
                    r.t_s[i].into(),
                    r.horizontal_m[i].into(),
                    r.vertical_m[i].into(),
                    pr.mean_ne[0].into(),
                    pr.mean_ne[1].into(),
                    pr.noise_sigma().into(),
                ]);
            }
        }
    }
    let p = dir.join("drift_seeds.csv");
    csvio::write_csv(&p, &["model", "grade", "seed", "t_s", "horizontal_m", "height_error_m", "closed_form_north_m", "closed_form_east_m", "closed_form_noise_sigma_m"], &rows)?;
    files.push(p);
    if !no_plot {
        let p = dir.join("drift.png");
        plot::save_png(&figure(report), &p)?;
        files.push(p);
    }
    Ok(files)
}

/// Run `drift`, print the table, write the files.
pub fn run(args: &DriftArgs) -> Result<(DriftReport, Vec<PathBuf>), CliError> {
    // An unwritable --out must fail before the computation, not after it.
    args.common.check_out("drift")?;
    let report = compute(args)?;
    if report.results.is_empty() {
        return Err(CliError::Interrupted);
    }
    super::common::say(&table(&report).render());
    let dir = args.common.out_dir("drift")?;
    let files = write_outputs(&report, &dir, args.common.no_plot)?;
    super::common::say_wrote(&files);
    if report.interrupted {
        super::common::say("interrupted: the table and files cover the runs that finished");
        return Err(CliError::Interrupted);
    }
    Ok((report, files))
}
