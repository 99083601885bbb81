//! `replay`: run the navigation filter on recorded data in the KF-GINS text
//! formats ([`super::kfgins`]) and write its solution in KF-GINS's result
//! format; with a truth file, print the RMSE and maximum of the errors.
//!
//! ```text
//! ins_gps_sim replay options.yaml [--truth truth.nav] [--states 21] [--std] [--out DIR]
//!     [--gnss-outage START:END]... [--gate-sigma N|off] [--no-reset] [--fuse-gnss-velocity]
//!     [--init-gyro-bias X,Y,Z] [--init-accel-bias ..] [--init-gyro-scale ..] [--init-accel-scale ..]
//!     [--init-gyro-bias-std ..] [--init-accel-bias-std ..] [--init-gyro-scale-std ..] [--init-accel-scale-std ..]
//! ```
//!
//! ## Processing (as KF-GINS does it)
//!
//! - The filter starts at the first IMU line at or after `starttime`, from
//!   the options' initial state and stds ([`crate::ins::Ins::initialise`]);
//!   the IMU-error estimates start at `initgyrbias`, `initaccbias`,
//!   `initgyrscale`, `initaccscale` (or the `--init-*` flags, same units)
//!   with the stds `initbgstd` ... (or `--init-*-std`). The bias model is
//!   KF-GINS's, constant + Gauss-Markov (no estimate decays by itself; the
//!   correlation time shapes the in-run part's process noise). The 15-state
//!   filter holds the scale factors at their initial values; a scale-factor
//!   std (`initsgstd`, `initsastd`, `--init-*-scale-std`) then is an error
//!   that asks for `--states 21` rather than being ignored.
//! - Each IMU line's increments cover the interval since the previous line:
//!   the filter receives the mean rates `dtheta / dt`, `dvel / dt` with
//!   [`ImuSampleModel::IntervalMean`], so its increment is the file's.
//!   A gap longer than 1.5 nominal periods (`1 / imudatarate`) is taken to
//!   carry one nominal period's increment (KF-GINS uses the nominal period
//!   for gaps of 0.1 s and more), held over the gap by the filter.
//! - GNSS lines after the start are fused (position only, with the lever arm
//!   and the file's stds; with `--fuse-gnss-velocity` also the velocity of a
//!   13-column file) right after the IMU line at or after their time;
//!   the filter extrapolates the prediction to the fix time. The quality
//!   checks of the node (EKF2_REQ_*) are off, as the file has no accuracy
//!   flags beyond the stds; the innovation gate (`--gate-sigma`, default 5,
//!   `off`) and the reset policy (`--no-reset` switches it off) stay on.
//!   GNSS lines inside a `--gnss-outage START:END` (seconds of week, both
//!   ends included) are left out.
//! - The solution is written after every IMU line (or every `--every`-th):
//!   `navresult.nav` (11 columns; the week is `gnssweek` of the options, 0
//!   if absent as KF-GINS writes), and with `--std` `navstd.txt`
//!   (KF-GINS's std columns; 16 for 15 states, 22 for 21).
//!
//! ## Errors against a truth
//!
//! With `--truth FILE` (or the options' `truthpath`; `--no-truth` ignores
//! it), every solution epoch is compared with the truth at the same time
//! (within 1 us, else linearly interpolated between truth lines at most 1 s
//! apart; attitude by slerp). Errors are estimate - truth: north, east,
//! down position \[m\] (the latitude/longitude/height difference in metres at
//! the truth), velocity \[m/s\], roll, pitch, yaw \[deg\] (differences wrapped
//! to +-180 deg). Printed: RMSE and max |error| per component, horizontal
//! and 3D RMSE; written: `replay_errors.csv` (decimated to ~5000 epochs),
//! `replay_summary.csv`, and `replay_errors.png` (each error with the
//! filter's +-3 sigma).

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use nalgebra::Vector3;

use super::common::{check_range, CliError, CommonArgs};
use super::csvio::{self, Cell};
use super::kfgins::{self, GnssLine, ImuLine, LineWriter, NavLine, Options};
use super::progress::{cancelled, Progress};
use super::table::{num, Table};
use crate::earth::wrap_pi;
use crate::frames::{euler_from_q, q_from_euler};
use crate::ins::state::{BA, BG, SA, SG};
use crate::ins::{FilterImuSpec, GpsAidingConfig, ImuSampleModel, InitState, Ins, InsConfig, NavState, StateSet};
use crate::plot::{self, Band, Figure, LegendPos, Panel, Scale, Series};
use crate::types::{FixStatus, GpsFix, ImuSample, JamState};

/// Number of error states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum States {
    /// Position, velocity, attitude, gyro and accelerometer biases.
    #[value(name = "15")]
    #[default]
    Fifteen,
    /// Plus gyro and accelerometer scale factors (KF-GINS's state).
    #[value(name = "21")]
    TwentyOne,
}

impl States {
    pub fn set(self) -> StateSet {
        match self {
            States::Fifteen => StateSet::Fifteen,
            States::TwentyOne => StateSet::TwentyOne,
        }
    }
}

/// Options of `replay`.
#[derive(Args, Debug, Clone)]
pub struct ReplayArgs {
    /// KF-GINS options file (YAML): data paths, initial state, IMU noise, lever arm.
    #[arg(value_name = "OPTIONS_FILE")]
    pub options: PathBuf,
    /// IMU file (instead of the options' imupath).
    #[arg(long, value_name = "FILE")]
    pub imu: Option<PathBuf>,
    /// GNSS file (instead of the options' gnsspath).
    #[arg(long, value_name = "FILE")]
    pub gnss: Option<PathBuf>,
    /// Truth file (11 columns) to compare with (default: the options' truthpath, if any).
    #[arg(long, value_name = "FILE")]
    pub truth: Option<PathBuf>,
    /// Do not compare with the options' truthpath.
    #[arg(long = "no-truth")]
    pub no_truth: bool,
    /// Error states: 15, or 21 with scale factors (KF-GINS).
    #[arg(long, value_enum, default_value = "15")]
    pub states: States,
    /// Covariance propagation period [s] (0 = every IMU sample).
    #[arg(long = "cov-period", default_value_t = 0.0, value_name = "S")]
    pub cov_period: f64,
    /// Also write the standard deviations (navstd.txt).
    #[arg(long)]
    pub std: bool,
    /// Write every N-th epoch.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub every: u64,
    /// Start time [s of week] (instead of the options' starttime).
    #[arg(long, value_name = "S")]
    pub start: Option<f64>,
    /// End time [s of week] (instead of the options' endtime).
    #[arg(long, value_name = "S")]
    pub end: Option<f64>,
    /// GNSS outage: GNSS lines with START <= t <= END (seconds of week, the
    /// data's time) are not used; may repeat.
    #[arg(long = "gnss-outage", value_name = "START:END", value_parser = parse_outage)]
    pub gnss_outage: Vec<(f64, f64)>,
    /// Innovation gate [sigma] in [0.5, 100], or `off` (every fix fused).
    #[arg(long = "gate-sigma", value_name = "N|off", value_parser = parse_gate, default_value = "5")]
    pub gate_sigma: f64,
    /// Never reset position and velocity to a fix (the reset policy of the
    /// node is off; gate-rejected fixes stay rejected).
    #[arg(long = "no-reset")]
    pub no_reset: bool,
    /// Fuse the GNSS velocity too (13-column GNSS file; KF-GINS ignores it).
    #[arg(long = "fuse-gnss-velocity")]
    pub fuse_gnss_velocity: bool,
    /// Initial gyro bias estimate x,y,z [deg/h] (instead of the options' initgyrbias).
    #[arg(long = "init-gyro-bias", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_gyro_bias: Option<[f64; 3]>,
    /// Initial accelerometer bias estimate [mGal] (instead of initaccbias).
    #[arg(long = "init-accel-bias", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_accel_bias: Option<[f64; 3]>,
    /// Initial gyro scale-factor estimate [ppm] (instead of initgyrscale).
    #[arg(long = "init-gyro-scale", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_gyro_scale: Option<[f64; 3]>,
    /// Initial accelerometer scale-factor estimate [ppm] (instead of initaccscale).
    #[arg(long = "init-accel-scale", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_accel_scale: Option<[f64; 3]>,
    /// Initial gyro bias std [deg/h] (instead of initbgstd).
    #[arg(long = "init-gyro-bias-std", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_gyro_bias_std: Option<[f64; 3]>,
    /// Initial accelerometer bias std [mGal] (instead of initbastd).
    #[arg(long = "init-accel-bias-std", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_accel_bias_std: Option<[f64; 3]>,
    /// Initial gyro scale-factor std [ppm] (instead of initsgstd; needs --states 21).
    #[arg(long = "init-gyro-scale-std", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_gyro_scale_std: Option<[f64; 3]>,
    /// Initial accelerometer scale-factor std [ppm] (instead of initsastd; needs --states 21).
    #[arg(long = "init-accel-scale-std", value_name = "X,Y,Z", value_parser = parse_triple)]
    pub init_accel_scale_std: Option<[f64; 3]>,
    #[command(flatten)]
    pub common: ReplayCommon,
}

impl ReplayArgs {
    /// The defaults of the command line for `options` (for tests and benches).
    pub fn new(options: PathBuf) -> Self {
        Self {
            options,
            imu: None,
            gnss: None,
            truth: None,
            no_truth: false,
            states: States::Fifteen,
            cov_period: 0.0,
            std: false,
            every: 1,
            start: None,
            end: None,
            gnss_outage: Vec::new(),
            gate_sigma: 5.0,
            no_reset: false,
            fuse_gnss_velocity: false,
            init_gyro_bias: None,
            init_accel_bias: None,
            init_gyro_scale: None,
            init_accel_scale: None,
            init_gyro_bias_std: None,
            init_accel_bias_std: None,
            init_gyro_scale_std: None,
            init_accel_scale_std: None,
            common: ReplayCommon::default(),
        }
    }
}

/// The IMU-source and output options of `replay` (a subset of the other
/// commands' [`CommonArgs`]: no params files, `-p` or seed, which would
/// change nothing here).
#[derive(Args, Debug, Clone, Default)]
pub struct ReplayCommon {
    /// Replace the options' IMU noise by this IMU's as the filter models it:
    /// a built-in preset (x500, consumer, tactical, navigation, adis16495) or
    /// the path of a preset YAML file.
    #[arg(long = "imu-preset", visible_alias = "preset", value_name = "NAME")]
    pub imu_preset: Option<String>,
    /// Replace the options' IMU noise by this SDF <sensor type="imu"> block's.
    #[arg(long = "imu-sdf", value_name = "FILE")]
    pub imu_sdf: Option<PathBuf>,
    /// Output directory (default ./ins_gps_sim_out/replay).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress line on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Write CSV files but no PNG.
    #[arg(long = "no-plot")]
    pub no_plot: bool,
}

impl ReplayCommon {
    fn as_common(&self) -> CommonArgs {
        CommonArgs { imu_preset: self.imu_preset.clone(), imu_sdf: self.imu_sdf.clone(), out: self.out.clone(), quiet: self.quiet, no_plot: self.no_plot, ..Default::default() }
    }
    pub fn out_dir(&self, command: &str) -> Result<PathBuf, CliError> {
        self.as_common().out_dir(command)
    }
}

/// `START:END` in seconds, START <= END, both finite.
pub fn parse_outage(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s.split_once(':').ok_or_else(|| format!("'{s}': expected START:END in seconds"))?;
    let p = |x: &str| x.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("'{s}': '{x}' is not a finite number of seconds"));
    let (a, b) = (p(a)?, p(b)?);
    if b < a {
        return Err(format!("'{s}': END must be >= START"));
    }
    Ok((a, b))
}

/// A gate in [0.5, 100] sigma, or `off` (infinite).
pub fn parse_gate(s: &str) -> Result<f64, String> {
    if s.trim().eq_ignore_ascii_case("off") {
        return Ok(f64::INFINITY);
    }
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && (0.5..=100.0).contains(&x) => Ok(x),
        _ => Err(format!("'{s}': expected a number of sigma in [0.5, 100] or 'off'")),
    }
}

/// Three comma-separated finite numbers (or one, for all three axes).
pub fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.iter().all(|x| x.is_finite()) && v.len() == 3 => Ok([v[0], v[1], v[2]]),
        Ok(v) if v.len() == 1 && v[0].is_finite() => Ok([v[0]; 3]),
        _ => Err(format!("'{s}': expected X,Y,Z (three finite numbers) or one number for all axes")),
    }
}

/// The replay's filter settings beyond the options file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayFilter {
    pub states: StateSet,
    pub cov_period_s: f64,
    pub gate_sigma: f64,
    pub resets: bool,
    pub fuse_velocity: bool,
}

impl ReplayFilter {
    /// KF-GINS-like defaults: 5-sigma gate, resets on, position only.
    pub fn new(states: StateSet, cov_period_s: f64) -> Self {
        Self { states, cov_period_s, gate_sigma: 5.0, resets: true, fuse_velocity: false }
    }
}

/// The filter configuration of a replay: the options' IMU model, lever arm,
/// position-only GNSS with the file's stds (noise floor at the minimum,
/// 0.1 mm), no quality checks (the files carry none), fusion from the first
/// fix (no healthy period), mean-rate samples.
pub fn ins_config(opts: &Options, states: StateSet, cov_period_s: f64) -> InsConfig {
    ins_config_with(opts, &ReplayFilter::new(states, cov_period_s))
}

/// [`ins_config`] with the gate, reset policy and velocity fusion of `f`.
pub fn ins_config_with(opts: &Options, f: &ReplayFilter) -> InsConfig {
    InsConfig {
        states: f.states,
        imu_spec_from_sim: false,
        imu: opts.imu,
        imu_sample_model: ImuSampleModel::IntervalMean,
        cov_predict_period_s: f.cov_period_s,
        gps: GpsAidingConfig {
            lever_arm_b: opts.lever_arm_b.into(),
            fuse_velocity: f.fuse_velocity,
            gate_sigma: f.gate_sigma,
            resets: f.resets,
            pos_noise_floor_m: 1e-4,
            vel_noise_floor_m_s: 1e-4,
            req_eph_m: 0.0,
            req_epv_m: 0.0,
            req_sacc_m_s: 0.0,
            req_nsats: 0,
            reject_jammed: false,
            min_healthy_s: 0.0,
            ..GpsAidingConfig::default()
        },
        ..InsConfig::default()
    }
}

/// The options' initial state at filter time `t_ns`.
pub fn init_state(opts: &Options, t_ns: u64) -> InitState {
    InitState {
        nav: NavState { t_ns, pos: opts.init_pos, v_ned: opts.init_v_ned, q_nb: q_from_euler(opts.init_rpy.x, opts.init_rpy.y, opts.init_rpy.z) },
        pos_std_ned: opts.init_pos_std_ned,
        vel_std_ned: opts.init_vel_std_ned,
        att_std_ned: opts.init_att_std,
        imu_errors: opts.init_imu_errors,
    }
}

/// The GNSS fix of a GNSS line at filter time `t_ns` (with the line's
/// velocity, if it has one; the filter fuses it only with `fuse_velocity`).
pub fn gnss_fix(l: &GnssLine, t_ns: u64) -> GpsFix {
    let (v_ned, vel_std_ned) = match l.vel {
        Some((v, s)) => (Some(v), s),
        None => (None, Vector3::zeros()),
    };
    GpsFix { t_ns, status: FixStatus::Fix, pos: l.pos, pos_std_ned: l.std_ned, v_ned, vel_std_ned, num_sats: 0, jam: JamState::Ok }
}

/// The nav line of a solution (yaw in [0, 360) deg).
pub fn solution_line(week: u32, sow: f64, nav: &NavState) -> NavLine {
    let (r, p, y) = euler_from_q(&nav.q_nb);
    NavLine { week, sow, pos: nav.pos, v_ned: nav.v_ned, rpy: Vector3::new(r, p, y.rem_euclid(std::f64::consts::TAU)) }
}

/// What the replay did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReplayCounts {
    /// IMU lines before the start (skipped), used, rejected by the filter.
    pub imu_skipped: u64,
    pub imu_used: u64,
    pub imu_rejected: u64,
    /// Intervals longer than 1.5 nominal periods.
    pub imu_gaps: u64,
    pub gnss_fed: u64,
    /// GNSS lines left out by `--gnss-outage`.
    pub gnss_in_outages: u64,
    /// GNSS epochs with the position fused.
    pub gnss_fused: u64,
    pub resets: u64,
    /// Solution epochs handed to the sink.
    pub epochs: u64,
    /// First and last IMU time processed [s of week].
    pub t_start: f64,
    pub t_end: f64,
}

/// Run the filter over the data. `sink(t, ins)` is called after every
/// `every`-th IMU line (after the GNSS fixes up to its time), with the file
/// time of that line. `imu_file` names the IMU file in errors.
#[allow(clippy::too_many_arguments)]
pub fn replay(
    opts: &Options,
    cfg: InsConfig,
    imu: &[(usize, ImuLine)],
    imu_file: &str,
    gnss: &[(usize, GnssLine)],
    every: u64,
    progress: Option<&Progress>,
    mut sink: impl FnMut(f64, &Ins) -> Result<(), CliError>,
) -> Result<ReplayCounts, CliError> {
    let mut counts = ReplayCounts::default();
    let i0 = imu.partition_point(|(_, l)| l.t_s < opts.start_s);
    let Some((_, first)) = imu.get(i0) else {
        return Err(CliError::InputFile { file: imu_file.into(), reason: format!("no IMU line at or after the start time {} s", opts.start_s) });
    };
    counts.imu_skipped = i0 as u64;
    let t_ref = first.t_s;
    let nominal_dt = 1.0 / opts.imu_rate_hz;
    let to_ns = |t: f64| ((t - t_ref) * 1e9).round().max(0.0) as u64;
    let mut ins = Ins::new(cfg).map_err(|e| CliError::Run(e.to_string()))?;
    // The first line starts the filter; its increment is never integrated.
    let dt0 = if i0 > 0 { first.t_s - imu[i0 - 1].1.t_s } else { nominal_dt };
    let dt0 = if dt0 > 0.0 && dt0 <= 1.5 * nominal_dt { dt0 } else { nominal_dt };
    let s0 = ImuSample { t_ns: 0, gyro: first.dtheta_b / dt0, accel: first.dvel_b / dt0 };
    ins.handle_imu(&s0).map_err(|e| CliError::Input { file: imu_file.into(), line: imu[i0].0, reason: format!("first IMU line rejected by the filter: {e}") })?;
    ins.initialise(&init_state(opts, 0)).map_err(|e| CliError::Run(format!("initial state from the options: {e}")))?;
    counts.t_start = t_ref;
    counts.t_end = t_ref;
    let mut j = gnss.partition_point(|(_, g)| g.t_s <= t_ref);
    let mut prev_ns = 0u64;
    let mut last_resets = 0u64;
    for (n, (line, l)) in imu[i0 + 1..].iter().enumerate() {
        let k = n as u64;
        if opts.end_s.is_some_and(|e| l.t_s > e) {
            break;
        }
        if n % 8192 == 8191 {
            if cancelled() {
                return Err(CliError::Interrupted);
            }
            if let Some(p) = progress {
                p.inc(8192);
            }
        }
        let t_ns = to_ns(l.t_s);
        if t_ns <= prev_ns {
            return Err(CliError::Input { file: imu_file.into(), line: *line, reason: format!("time {} s is less than 1 ns after the previous line's", l.t_s) });
        }
        let mut dt = (t_ns - prev_ns) as f64 * 1e-9;
        if dt > 1.5 * nominal_dt {
            counts.imu_gaps += 1;
            dt = nominal_dt;
        }
        prev_ns = t_ns;
        let s = ImuSample { t_ns, gyro: l.dtheta_b / dt, accel: l.dvel_b / dt };
        match ins.handle_imu(&s) {
            Ok(()) => counts.imu_used += 1,
            Err(crate::ins::InsError::ImuGapBridged { .. }) => counts.imu_used += 1,
            Err(_) => counts.imu_rejected += 1,
        }
        counts.t_end = l.t_s;
        while let Some((_, g)) = gnss.get(j) {
            let g_ns = to_ns(g.t_s);
            if g_ns > t_ns {
                break;
            }
            let st = ins.handle_gps(&gnss_fix(g, g_ns));
            counts.gnss_fed += 1;
            if st.pos.iter().any(|c| c.fused) {
                counts.gnss_fused += 1;
            }
            if st.reset {
                last_resets += 1;
            }
            j += 1;
        }
        if k % every == 0 && ins.is_initialised() {
            sink(l.t_s, &ins)?;
            counts.epochs += 1;
        }
    }
    counts.resets = last_resets;
    if let Some(p) = progress {
        // The lines counted in batches above, and the first one.
        let n = imu.len() - i0;
        p.inc((n as u64).saturating_sub(p.done()));
    }
    Ok(counts)
}

/// Truth lines in time order with interpolation.
#[derive(Debug, Clone)]
pub struct TruthTrack {
    week0: u32,
    t: Vec<f64>,
    lines: Vec<NavLine>,
    k: usize,
}

/// Truth lines closer than this to a solution time are used as they are [s].
pub const TRUTH_MATCH_S: f64 = 1e-6;
/// Truth lines further apart than this are not interpolated between [s].
pub const TRUTH_MAX_GAP_S: f64 = 1.0;

impl TruthTrack {
    pub fn new(lines: Vec<NavLine>) -> Self {
        let week0 = lines.first().map_or(0, |l| l.week);
        let t = lines.iter().map(|l| l.time_from_week(week0)).collect();
        Self { week0, t, lines, k: 0 }
    }

    /// The truth at `t_s` (seconds of the first truth line's week); calls
    /// must come in non-decreasing time for the cursor to be efficient.
    pub fn at(&mut self, t_s: f64) -> Option<NavLine> {
        let n = self.t.len();
        if n == 0 {
            return None;
        }
        if self.k >= n || self.t[self.k] > t_s {
            self.k = self.t.partition_point(|&x| x <= t_s).saturating_sub(1);
        }
        while self.k + 1 < n && self.t[self.k + 1] <= t_s {
            self.k += 1;
        }
        let k = self.k;
        if (self.t[k] - t_s).abs() <= TRUTH_MATCH_S {
            return Some(self.lines[k]);
        }
        if k + 1 < n && (self.t[k + 1] - t_s).abs() <= TRUTH_MATCH_S {
            return Some(self.lines[k + 1]);
        }
        if k + 1 >= n || self.t[k] > t_s || self.t[k + 1] - self.t[k] > TRUTH_MAX_GAP_S {
            return None;
        }
        let (a, b) = (&self.lines[k], &self.lines[k + 1]);
        let f = (t_s - self.t[k]) / (self.t[k + 1] - self.t[k]);
        let lerp = |x: f64, y: f64| x + f * (y - x);
        let dlon = wrap_pi(b.pos.lon_rad - a.pos.lon_rad);
        let qa = q_from_euler(a.rpy.x, a.rpy.y, a.rpy.z);
        let qb = q_from_euler(b.rpy.x, b.rpy.y, b.rpy.z);
        let q = qa.try_slerp(&qb, f, 1e-12).unwrap_or(qa);
        let (r, p, y) = euler_from_q(&q);
        Some(NavLine {
            week: a.week,
            sow: a.sow + f * (self.t[k + 1] - self.t[k]),
            pos: crate::earth::Geodetic::new(lerp(a.pos.lat_rad, b.pos.lat_rad), a.pos.lon_rad + f * dlon, lerp(a.pos.h_m, b.pos.h_m)),
            v_ned: a.v_ned + (b.v_ned - a.v_ned) * f,
            rpy: Vector3::new(r, p, y),
        })
    }

    pub fn week0(&self) -> u32 {
        self.week0
    }
}

/// Names and units of the 9 error components.
pub const COMPONENTS: [(&str, &str); 9] = [
    ("north", "m"),
    ("east", "m"),
    ("down", "m"),
    ("v north", "m/s"),
    ("v east", "m/s"),
    ("v down", "m/s"),
    ("roll", "deg"),
    ("pitch", "deg"),
    ("yaw", "deg"),
];

/// Errors of `est` against `truth` (estimate - truth): N, E, D [m], velocity
/// N, E, D [m/s], roll, pitch, yaw [deg] wrapped to +-180.
pub fn nav_errors(est: &NavLine, truth: &NavLine) -> [f64; 9] {
    let d = est.pos.ned_from(&truth.pos);
    let dv = est.v_ned - truth.v_ned;
    let da = |a: f64, b: f64| wrap_pi(a - b).to_degrees();
    [d.x, d.y, d.z, dv.x, dv.y, dv.z, da(est.rpy.x, truth.rpy.x), da(est.rpy.y, truth.rpy.y), da(est.rpy.z, truth.rpy.z)]
}

/// RMSE and maximum |error| per component.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorStats {
    pub n: u64,
    sum2: [f64; 9],
    pub max_abs: [f64; 9],
}

impl ErrorStats {
    pub fn add(&mut self, e: &[f64; 9]) {
        self.n += 1;
        for (i, x) in e.iter().enumerate() {
            self.sum2[i] += x * x;
            self.max_abs[i] = self.max_abs[i].max(x.abs());
        }
    }
    pub fn rmse(&self, i: usize) -> f64 {
        if self.n == 0 { f64::NAN } else { (self.sum2[i] / self.n as f64).sqrt() }
    }
    /// Horizontal and 3D position RMSE [m].
    pub fn rmse_h_3d(&self) -> (f64, f64) {
        if self.n == 0 {
            return (f64::NAN, f64::NAN);
        }
        let n = self.n as f64;
        (((self.sum2[0] + self.sum2[1]) / n).sqrt(), ((self.sum2[0] + self.sum2[1] + self.sum2[2]) / n).sqrt())
    }
}

/// One decimated epoch of the error series: time since start [s], errors,
/// the filter's 1 sigma (position, velocity NED; attitude about body x, y
/// and z, which are roll, pitch and yaw for a near-level vehicle) [m, m/s, deg].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorEpoch {
    pub t_s: f64,
    pub err: [f64; 9],
    pub sigma: [f64; 9],
}

/// Everything `replay` computed.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    pub options_file: PathBuf,
    pub states: StateSet,
    pub counts: ReplayCounts,
    pub imu_lines: usize,
    pub gnss_lines: usize,
    /// Errors against the truth, if one was given.
    pub truth_file: Option<PathBuf>,
    pub stats: Option<ErrorStats>,
    /// Solution epochs without a truth to compare with.
    pub unmatched: u64,
    pub series: Vec<ErrorEpoch>,
    pub warnings: Vec<String>,
    pub files: Vec<PathBuf>,
}

/// Result file names.
pub const NAV_FILE: &str = "navresult.nav";
pub const STD_FILE: &str = "navstd.txt";

/// The initial IMU-error flags over the options file's values (file units:
/// deg/h, mGal, ppm).
fn apply_init_flags(args: &ReplayArgs, opts: &mut Options) -> Result<(), CliError> {
    use crate::config::units::{deg_per_h_to_rad_per_s, ppm_to_fraction};
    let v = |a: [f64; 3], f: fn(f64) -> f64| Vector3::from(a.map(f));
    let e = &mut opts.init_imu_errors;
    if let Some(a) = args.init_gyro_bias {
        e.gyro_bias = v(a, deg_per_h_to_rad_per_s);
    }
    if let Some(a) = args.init_accel_bias {
        e.accel_bias = v(a, kfgins::mgal_to_m_per_s2);
    }
    if let Some(a) = args.init_gyro_scale {
        e.gyro_scale = v(a, ppm_to_fraction);
    }
    if let Some(a) = args.init_accel_scale {
        e.accel_scale = v(a, ppm_to_fraction);
    }
    if e.gyro_scale.iter().chain(e.accel_scale.iter()).any(|s| s.abs() >= 0.5) {
        return Err(CliError::Usage("--init-gyro-scale / --init-accel-scale: must be within +-500000 ppm".into()));
    }
    let s = &mut opts.imu;
    for (flag, val, slot, f) in [
        ("--init-gyro-bias-std", args.init_gyro_bias_std, &mut s.gyro_bias_init_std, deg_per_h_to_rad_per_s as fn(f64) -> f64),
        ("--init-accel-bias-std", args.init_accel_bias_std, &mut s.accel_bias_init_std, kfgins::mgal_to_m_per_s2),
        ("--init-gyro-scale-std", args.init_gyro_scale_std, &mut s.gyro_scale_init_std, ppm_to_fraction),
        ("--init-accel-scale-std", args.init_accel_scale_std, &mut s.accel_scale_init_std, ppm_to_fraction),
    ] {
        if let Some(a) = val {
            if a.iter().any(|x| *x < 0.0) {
                return Err(CliError::Usage(format!("{flag}: stds must be >= 0, got {a:?}")));
            }
            *slot = a.map(f);
        }
    }
    let mut errs = Vec::new();
    opts.imu.validate(&mut errs);
    if !errs.is_empty() {
        return Err(CliError::Usage(format!("--init-*-std: {}", errs.join("; "))));
    }
    Ok(())
}

/// Load, run, write; no printing besides progress and warnings.
pub fn compute(args: &ReplayArgs) -> Result<ReplayReport, CliError> {
    check_range("--cov-period", args.cov_period, 0.0, 0.1)?;
    if args.every == 0 {
        return Err(CliError::Usage("--every must be >= 1".into()));
    }
    let lo = Options::load(&args.options)?;
    let mut opts = lo.options;
    let mut warnings = lo.warnings;
    if let Some(s) = args.start {
        opts.start_s = s;
    }
    if let Some(e) = args.end {
        opts.end_s = Some(e);
    }
    if args.common.imu_preset.is_some() || args.common.imu_sdf.is_some() {
        let cfg = args.common.as_common().config(&[], &[("imu_rate_hz", crate::config::params::ParamValue::Double(opts.imu_rate_hz))])?;
        // The noise figures of that IMU, read as the options file's are (constant + Gauss-Markov).
        opts.imu = FilterImuSpec { bias_model: opts.imu.bias_model, ..FilterImuSpec::from_sim(&cfg.imu, opts.imu_rate_hz) };
        warnings.push(format!("IMU noise from {} instead of the options file", args.common.imu_preset.clone().unwrap_or_else(|| "the SDF file".into())));
    }
    apply_init_flags(args, &mut opts)?;
    let states = args.states.set();
    if states == StateSet::Fifteen {
        // A 15-state filter holds the scale factors fixed at their initial
        // values: an uncertainty for them cannot be honoured.
        let mut keys: Vec<String> = opts.scale_std_keys.iter().map(|k| format!("{}: {k}", args.options.display())).collect();
        for (flag, v) in [("--init-gyro-scale-std", &args.init_gyro_scale_std), ("--init-accel-scale-std", &args.init_accel_scale_std)] {
            if v.is_some_and(|a| a.iter().any(|x| *x != 0.0)) {
                keys.push(flag.into());
            }
        }
        if !keys.is_empty() {
            return Err(CliError::Usage(format!(
                "{}: a scale-factor std needs the 21-state filter (--states 21); the 15-state filter keeps the scale factors at their initial values",
                keys.join(", ")
            )));
        }
    }
    let opt_file = args.options.display().to_string();
    let imu_path = args.imu.clone().or(opts.imu_path.clone()).ok_or_else(|| CliError::InputFile { file: opt_file.clone(), reason: "imupath: missing (or give --imu)".into() })?;
    let gnss_path = args.gnss.clone().or(opts.gnss_path.clone()).ok_or_else(|| CliError::InputFile { file: opt_file.clone(), reason: "gnsspath: missing (or give --gnss)".into() })?;
    let truth_path = if args.no_truth { None } else { args.truth.clone().or(opts.truth_path.clone()) };
    let imu = kfgins::read_imu(&imu_path, opts.imu_columns)?;
    let mut gnss = kfgins::read_gnss(&gnss_path)?;
    if args.fuse_gnss_velocity {
        if let Some((line, _)) = gnss.iter().find(|(_, g)| g.vel.is_none()) {
            return Err(CliError::Input { file: gnss_path.display().to_string(), line: *line, reason: "--fuse-gnss-velocity needs the 13-column GNSS format (with velocity and its std)".into() });
        }
    }
    let gnss_lines = gnss.len();
    gnss.retain(|(_, g)| !args.gnss_outage.iter().any(|(a, b)| *a <= g.t_s && g.t_s <= *b));
    let gnss_in_outages = (gnss_lines - gnss.len()) as u64;
    let truth = match &truth_path {
        Some(p) => Some(TruthTrack::new(kfgins::read_nav(p)?.into_iter().map(|(_, l)| l).collect())),
        None => None,
    };
    let dir = args.common.out_dir("replay")?;
    let nav_path = dir.join(NAV_FILE);
    let std_path = dir.join(STD_FILE);
    let mut nav_w = LineWriter::create(&nav_path)?;
    let mut std_w = if args.std { Some(LineWriter::create(&std_path)?) } else { None };
    let filter = ReplayFilter { states, cov_period_s: args.cov_period, gate_sigma: args.gate_sigma, resets: !args.no_reset, fuse_velocity: args.fuse_gnss_velocity };
    let cfg = ins_config_with(&opts, &filter);
    let mut truth = truth;
    let mut stats = ErrorStats::default();
    let mut unmatched = 0u64;
    let mut series = Vec::new();
    let i0 = imu.partition_point(|(_, l)| l.t_s < opts.start_s);
    let n_epochs = imu.len().saturating_sub(i0 + 1) as u64 / args.every;
    let decim = (n_epochs / 5000).max(1);
    let mut k = 0u64;
    let progress = Progress::new("replay", "IMU lines", imu.len().saturating_sub(i0) as u64, !args.common.quiet);
    let week = opts.week;
    let mut counts = replay(&opts, cfg, &imu, &imu_path.display().to_string(), &gnss, args.every, Some(&progress), |t, ins| {
        let Some(out) = ins.output() else { return Ok(()) };
        let line = solution_line(week, t, &out.nav);
        nav_w.nav(&line)?;
        let [sp, sv, sa] = out.std_pos_vel_att();
        if let Some(w) = std_w.as_mut() {
            let p = ins.covariance();
            let sd = |i: usize| p[(i, i)].max(0.0).sqrt();
            let mut v: Vec<f64> = sp.iter().chain(sv.iter()).copied().collect();
            v.extend(sa.iter().map(|x| x.to_degrees()));
            v.extend((BG..BG + 3).map(|i| crate::config::units::rad_per_s_to_deg_per_h(sd(i))));
            v.extend((BA..BA + 3).map(|i| kfgins::m_per_s2_to_mgal(sd(i))));
            if ins.num_states() == 21 {
                v.extend((SG..SA + 3).map(|i| sd(i) * 1e6));
            }
            w.numbers(t, &v)?;
        }
        if let Some(tr) = truth.as_mut() {
            match tr.at(t) {
                Some(tl) => {
                    let e = nav_errors(&line, &tl);
                    stats.add(&e);
                    if k % decim == 0 {
                        let cb = out.cov_att_body();
                        let s = [sp.x, sp.y, sp.z, sv.x, sv.y, sv.z, cb[(0, 0)].max(0.0).sqrt().to_degrees(), cb[(1, 1)].max(0.0).sqrt().to_degrees(), cb[(2, 2)].max(0.0).sqrt().to_degrees()];
                        series.push(ErrorEpoch { t_s: t - opts.start_s.max(imu[i0].1.t_s), err: e, sigma: s });
                    }
                    k += 1;
                }
                None => unmatched += 1,
            }
        }
        Ok(())
    })?;
    progress.finish();
    counts.gnss_in_outages = gnss_in_outages;
    let mut files = vec![nav_path];
    nav_w.finish()?;
    if let Some(w) = std_w {
        w.finish()?;
        files.push(std_path);
    }
    Ok(ReplayReport {
        options_file: args.options.clone(),
        states,
        counts,
        imu_lines: imu.len(),
        gnss_lines,
        truth_file: truth_path,
        stats: truth.is_some().then_some(stats),
        unmatched,
        series,
        warnings,
        files,
    })
}

/// The error table.
pub fn table(rep: &ReplayReport) -> Option<Table> {
    let s = rep.stats.as_ref()?;
    let truth = rep.truth_file.as_ref().map_or_else(String::new, |p| p.display().to_string());
    let mut t = Table::new(format!("Errors against {truth} (estimate - truth), {} epochs", s.n), &["component", "RMSE", "max |error|", "unit"]);
    for (i, (name, unit)) in COMPONENTS.iter().enumerate() {
        t.row(vec![(*name).into(), num(s.rmse(i)), num(s.max_abs[i]), (*unit).into()]);
    }
    let (h, d3) = s.rmse_h_3d();
    t.row(vec!["horizontal".into(), num(h), "-".into(), "m".into()]);
    t.row(vec!["3D".into(), num(d3), "-".into(), "m".into()]);
    if rep.unmatched > 0 {
        t.note(format!("{} solution epochs had no truth within 1 s and were not compared", rep.unmatched));
    }
    t.note("position errors in metres at the truth (north, east, down); yaw and roll differences wrapped to +-180 deg");
    Some(t)
}

/// The error figure: 3 x 3 panels, each error with the filter's +-3 sigma.
pub fn figure(rep: &ReplayReport) -> Figure {
    let mut panels = Vec::new();
    let titles = ["north position", "east position", "down position", "north velocity", "east velocity", "down velocity", "roll", "pitch", "yaw"];
    for (i, (_, unit)) in COMPONENTS.iter().enumerate() {
        let mut p = Panel::new(format!("{} error", titles[i]), "time since start [s]", format!("{} error [{unit}]", titles[i])).scales(Scale::Linear, Scale::Linear).legend(LegendPos::UpperRight);
        let x: Vec<f64> = rep.series.iter().map(|e| e.t_s).collect();
        let s3: Vec<f64> = rep.series.iter().map(|e| 3.0 * e.sigma[i]).collect();
        p.push_band(Band::new("filter +-3 sigma", x.clone(), s3.iter().map(|s| -s).collect(), s3, plot::palette(7)));
        p.push(Series::new("estimate - truth", rep.series.iter().map(|e| (e.t_s, e.err[i])).collect(), plot::palette(i / 3)).width(1));
        if i > 0 {
            p.legend = LegendPos::None;
        }
        panels.push(p);
    }
    let s = rep.stats.unwrap_or_default();
    let (h, d3) = s.rmse_h_3d();
    let title = format!(
        "replay of {}: {}-state filter, position RMSE horizontal {} m, 3D {} m",
        rep.options_file.display(),
        rep.states.len(),
        num(h),
        num(d3)
    );
    Figure::new(title, 3, panels).size(2100, 1500)
}

/// Write the CSV and PNG of the errors (when there is a truth).
pub fn write_outputs(rep: &ReplayReport, dir: &Path, no_plot: bool) -> Result<Vec<PathBuf>, CliError> {
    let mut files = Vec::new();
    let Some(s) = rep.stats.as_ref() else { return Ok(files) };
    let mut header = vec!["t_s".to_string()];
    for (name, unit) in COMPONENTS {
        header.push(format!("err_{}_{unit}", name.replace(' ', "_")));
    }
    for (name, unit) in COMPONENTS {
        header.push(format!("sigma_{}_{unit}", name.replace(' ', "_")));
    }
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<Cell>> = rep.series.iter().map(|e| std::iter::once(e.t_s).chain(e.err).chain(e.sigma).map(Cell::from).collect()).collect();
    let p = dir.join("replay_errors.csv");
    csvio::write_csv(&p, &h, &rows)?;
    files.push(p);
    let mut rows = Vec::new();
    for (i, (name, unit)) in COMPONENTS.iter().enumerate() {
        rows.push(vec![Cell::from(*name), Cell::from(*unit), s.rmse(i).into(), s.max_abs[i].into(), Cell::from(s.n)]);
    }
    let p = dir.join("replay_summary.csv");
    csvio::write_csv(&p, &["component", "unit", "rmse", "max_abs", "epochs"], &rows)?;
    files.push(p);
    if !no_plot && !rep.series.is_empty() {
        let p = dir.join("replay_errors.png");
        plot::save_png(&figure(rep), &p)?;
        files.push(p);
    }
    Ok(files)
}

/// Run `replay`: print the summary and the error table, write the files.
pub fn run(args: &ReplayArgs) -> Result<ReplayReport, CliError> {
    let mut rep = compute(args)?;
    for w in &rep.warnings {
        super::common::warn(&format!("warning: {w}"));
    }
    let c = &rep.counts;
    super::common::say(&format!(
        "replay {}: {}-state filter, IMU lines {} (used {}, rejected {}, gaps {}, before the start {}), t = {} .. {} s; GNSS lines {} (in outages {}, fed {}, position fused {}), resets {}",
        rep.options_file.display(),
        rep.states.len(),
        rep.imu_lines,
        c.imu_used,
        c.imu_rejected,
        c.imu_gaps,
        c.imu_skipped,
        c.t_start,
        c.t_end,
        rep.gnss_lines,
        c.gnss_in_outages,
        c.gnss_fed,
        c.gnss_fused,
        c.resets
    ));
    if let Some(t) = table(&rep) {
        super::common::say(&t.render());
    }
    let dir = args.common.out_dir("replay")?;
    let more = write_outputs(&rep, &dir, args.common.no_plot)?;
    rep.files.extend(more);
    super::common::say_wrote(&rep.files);
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::earth::Geodetic;

    fn line(sow: f64, lat: f64, yaw_deg: f64) -> NavLine {
        NavLine { week: 2300, sow, pos: Geodetic::from_deg(lat, 8.0, 400.0), v_ned: Vector3::new(sow, 0.0, 0.0), rpy: Vector3::new(0.0, 0.0, yaw_deg.to_radians()) }
    }

    #[test]
    fn truth_track_matches_and_interpolates() {
        let mut t = TruthTrack::new(vec![line(10.0, 47.0, 350.0), line(10.5, 47.001, 10.0), line(20.0, 47.002, 20.0)]);
        assert_eq!(t.at(10.0).unwrap().sow, 10.0);
        let m = t.at(10.25).unwrap();
        assert!((m.pos.lat_rad.to_degrees() - 47.0005).abs() < 1e-12);
        assert!((m.v_ned.x - 10.25).abs() < 1e-12);
        // Yaw interpolated across north: 350 -> 10 deg passes 0.
        assert!(wrap_pi(m.rpy.z).abs() < 1e-9, "{}", m.rpy.z.to_degrees());
        assert!(t.at(15.0).is_none(), "9.5 s gap is not interpolated");
        assert!(t.at(9.0).is_none() && t.at(21.0).is_none());
        assert_eq!(t.at(20.0 + 5e-7).unwrap().sow, 20.0);
    }

    #[test]
    fn errors_wrap_yaw_and_accumulate() {
        let a = line(1.0, 47.0, 359.5);
        let b = line(1.0, 47.0, 0.5);
        let e = nav_errors(&a, &b);
        assert!((e[8] + 1.0).abs() < 1e-9, "{}", e[8]);
        let mut s = ErrorStats::default();
        s.add(&[3.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        s.add(&[-3.0, -4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0]);
        assert_eq!(s.rmse(0), 3.0);
        assert_eq!(s.max_abs[8], 2.0);
        assert_eq!(s.rmse_h_3d(), (5.0, 5.0));
    }
}
