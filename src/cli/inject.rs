//! `inject`: the error-injection experiments of Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy through the INS/GPS EKF.
//!
//! A 250 s flight (scenario `drone_flight`: take-off, climbs, turns, a figure
//! eight, loiter) with IMU and GPS at 100 Hz, through the navigation filter
//! ([`crate::ins::Ins`], 15-state error-state EKF), in three cases:
//!
//! - `normal`: the configured IMU (default the x500 SDF noise);
//! - `bias`: plus a constant bias of 0.05 m/s^2 on each accelerometer and
//!   0.001 deg/s on each gyro (body FRD axes, positive: the z accelerometer
//!   then reads less upward force and the INS sinks, as in the paper);
//! - `noise`: plus white noise of 0.17 mg/sqrt(Hz) on each accelerometer and
//!   0.03 deg/s/sqrt(Hz) on each gyro (per-sample stddev = density * sqrt(rate),
//!   added in quadrature to the configured noise),
//!
//! each with GPS and with GPS denied (jammed, no fix) from the moment the
//! errors appear. The errors are switched on at `--inject-at` (default 10 s:
//! the vehicle is still on the ground, the filter has levelled and is aided),
//! through the simulator's live reconfiguration, so the denied runs show what
//! the errors do to an otherwise converged solution; the bias acts for
//! `duration - inject_at` = 240 s, the time of the paper's "0.5 * 0.05 *
//! 240^2 = 1440 m".
//!
//! **What the filter knows.** By default the filter keeps the IMU model of the
//! *normal* sensor (its noise densities and bias uncertainties come from the
//! configured IMU): it does not know about the injected errors, which is the
//! paper's point. `--filter-knows` gives it the injected sensor's model
//! instead (bias uncertainty including the injected offset, the larger noise).
//!
//! Printed per case, as the paper's tables: mean, standard deviation and RMS
//! of the latitude, longitude (degrees) and altitude (metres) errors over the
//! flight (every IMU epoch after initialisation), and the same in metres
//! (north, east, height). For the denied runs also the final height error
//! beside the closed form of the vertical channel,
//! `dh = -b (cosh(w t) - 1) / w^2`, `w^2 = -dg/dh` (about 2 g / R), and the
//! same integral with the body bias projected through the flight's true
//! attitude (the bias is body-fixed, the vehicle banks and pitches).
//!
//! Outputs: `inject.png` (north, east and height errors against time for each
//! case, GPS-aided row and GPS-denied row, closed form dashed), `inject.csv`
//! (the error series at 10 Hz) and `inject_summary.csv` (the statistics).

use std::path::{Path, PathBuf};

use clap::Args;
use nalgebra::Vector3;

use super::common::{check_range, dbl, par_map, text, CliError, CommonArgs};
use super::csvio::{self, Cell};
use super::progress::{CancelPoll, Progress};
use super::table::{num, Table};
use super::theory;
use crate::config::params::ParamValue;
use crate::config::{units, JamMode, JamWindow, SimConfig};
use crate::ins::align::heading_hint_from_truth;
use crate::ins::config::HeadingSource;
use crate::ins::{Ins, InsConfig};
use crate::plot::{self, fmt_tick, Figure, LegendPos, LineStyle, Panel, Scale, Series};
use crate::sim::engine::{SimEvent, Simulator};
use crate::types::{ns_to_s, s_to_ns};

/// Options of `inject`.
#[derive(Args, Debug, Clone)]
pub struct InjectArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Built-in scenario (stationary, straight_cruise, drone_flight, circle;
    /// default drone_flight, the paper's kind of flight).
    #[arg(long, value_name = "NAME")]
    pub scenario: Option<String>,
    /// Flight time [s].
    #[arg(long, default_value_t = 250.0, value_name = "S", allow_negative_numbers = true)]
    pub duration: f64,
    /// When the injected errors start, and GPS is lost in the denied runs [s].
    #[arg(long = "inject-at", default_value_t = 10.0, value_name = "S", allow_negative_numbers = true)]
    pub inject_at: f64,
    /// Injected accelerometer bias, each axis [m/s^2].
    #[arg(long = "accel-bias", default_value_t = 0.05, value_name = "M_S2", allow_negative_numbers = true)]
    pub accel_bias: f64,
    /// Injected gyro bias, each axis [deg/s].
    #[arg(long = "gyro-bias", default_value_t = 0.001, value_name = "DEG_S", allow_negative_numbers = true)]
    pub gyro_bias: f64,
    /// Injected accelerometer white noise [mg/sqrt(Hz)].
    #[arg(long = "accel-noise", default_value_t = 0.17, value_name = "MG_RTHZ", allow_negative_numbers = true)]
    pub accel_noise: f64,
    /// Injected gyro white noise [deg/s/sqrt(Hz)].
    #[arg(long = "gyro-noise", default_value_t = 0.03, value_name = "DEG_S_RTHZ", allow_negative_numbers = true)]
    pub gyro_noise: f64,
    /// IMU rate [Hz] (default 100, the paper's).
    #[arg(long = "imu-rate", value_name = "HZ", allow_negative_numbers = true)]
    pub imu_rate: Option<f64>,
    /// GPS rate [Hz] (default 100, the paper's).
    #[arg(long = "gps-rate", value_name = "HZ", allow_negative_numbers = true)]
    pub gps_rate: Option<f64>,
    /// Give the filter the injected sensor's model (default: it keeps the
    /// normal sensor's and does not know about the injected errors).
    #[arg(long = "filter-knows")]
    pub filter_knows: bool,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
}

/// The injected error of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    Normal,
    Bias,
    Noise,
}

impl Case {
    pub const ALL: [Case; 3] = [Case::Normal, Case::Bias, Case::Noise];
    pub fn name(self) -> &'static str {
        match self {
            Case::Normal => "normal",
            Case::Bias => "bias",
            Case::Noise => "noise",
        }
    }
}

/// The injected errors in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Injection {
    /// [m/s^2] on each accelerometer axis.
    pub accel_bias: f64,
    /// [rad/s] on each gyro axis.
    pub gyro_bias: f64,
    /// [m/s^2/sqrt(Hz)].
    pub accel_density: f64,
    /// [rad/s/sqrt(Hz)].
    pub gyro_density: f64,
}

impl Injection {
    /// From the command-line (datasheet) units, converted once here.
    pub fn from_args(a: &InjectArgs) -> Self {
        Self {
            accel_bias: a.accel_bias,
            gyro_bias: units::deg_per_s_to_rad_per_s(a.gyro_bias),
            accel_density: units::mg_per_sqrt_hz_to_m_per_s2_per_sqrt_hz(a.accel_noise),
            gyro_density: units::deg_per_s_per_sqrt_hz_to_rad_per_s_per_sqrt_hz(a.gyro_noise),
        }
    }

    /// `cfg` with this case's errors added (SDF `mean` for a bias: a fixed
    /// sign, unlike a Gazebo turn-on bias; `stddev` in quadrature for noise).
    pub fn apply(&self, cfg: &SimConfig, case: Case) -> SimConfig {
        let mut c = cfg.clone();
        let rate = cfg.imu_rate_hz;
        for k in 0..3 {
            match case {
                Case::Normal => {}
                Case::Bias => {
                    c.imu.accel[k].mean += self.accel_bias;
                    c.imu.gyro[k].mean += self.gyro_bias;
                }
                Case::Noise => {
                    let a = units::white_stddev_per_sample(self.accel_density, rate);
                    let g = units::white_stddev_per_sample(self.gyro_density, rate);
                    c.imu.accel[k].stddev = c.imu.accel[k].stddev.hypot(a);
                    c.imu.gyro[k].stddev = c.imu.gyro[k].stddev.hypot(g);
                }
            }
        }
        c
    }
}

/// Running statistics of one error component.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Acc {
    n: u64,
    sum: f64,
    sum2: f64,
    max_abs: f64,
}

impl Acc {
    fn add(&mut self, x: f64) {
        if x.is_finite() {
            self.n += 1;
            self.sum += x;
            self.sum2 += x * x;
            self.max_abs = self.max_abs.max(x.abs());
        }
    }
    pub fn mean(&self) -> f64 {
        if self.n == 0 { f64::NAN } else { self.sum / self.n as f64 }
    }
    /// Population standard deviation (the paper's sigma over the flight).
    pub fn sigma(&self) -> f64 {
        let m = self.mean();
        (self.sum2 / self.n as f64 - m * m).max(0.0).sqrt()
    }
    pub fn rms(&self) -> f64 {
        if self.n == 0 { f64::NAN } else { (self.sum2 / self.n as f64).sqrt() }
    }
    pub fn max_abs(&self) -> f64 {
        self.max_abs
    }
}

/// One run (case x GPS availability).
#[derive(Debug, Clone, PartialEq)]
pub struct InjectRun {
    pub case: Case,
    pub gps_denied: bool,
    /// Statistics over the flight: latitude, longitude [deg], altitude [m].
    pub lat_deg: Acc,
    pub lon_deg: Acc,
    pub alt_m: Acc,
    /// The same horizontal errors in metres (north, east).
    pub north_m: Acc,
    pub east_m: Acc,
    /// Decimated series (10 Hz): time [s], north, east, height error [m].
    pub t_s: Vec<f64>,
    pub err_neh: Vec<[f64; 3]>,
    /// Height error at the end [m].
    pub final_height_err_m: f64,
    /// Closed-form height error (cosh, level) at the series times, for the
    /// denied bias run; empty otherwise.
    pub closed_cosh: Vec<f64>,
    /// Closed form with the body bias through the true attitude.
    pub closed_attitude: Vec<f64>,
    /// Time the filter initialised [s].
    pub init_s: f64,
    /// Vertical-channel frequency at the injection [rad/s] (NaN if none).
    pub w_v: f64,
    /// White-noise density of the down (z) accelerometer of this case [m/s^2/sqrt(Hz)].
    pub accel_z_density: f64,
}

/// One run of the experiment. `inj` is applied at `inject_at_s`; with
/// `gps_denied` the GPS is jammed (no fix) from then on.
#[allow(clippy::too_many_arguments)]
pub fn run_case(base: &SimConfig, inj: &Injection, case: Case, gps_denied: bool, duration_s: f64, inject_at_s: f64, filter_knows: bool) -> Result<InjectRun, CliError> {
    let mut base = base.clone();
    if gps_denied {
        base.jam_windows.push(JamWindow { start_s: inject_at_s, end_s: duration_s + 1e6, mode: JamMode::Denied });
    }
    let injected = inj.apply(&base, case);
    let ins_cfg = InsConfig::for_sim(if filter_knows { &injected } else { &base });
    let mut sim = Simulator::new(base.clone())?;
    let mut ins = Ins::new(ins_cfg).map_err(|e| CliError::Run(e.to_string()))?;
    let end_ns = s_to_ns(duration_s);
    let inject_ns = s_to_ns(inject_at_s);
    let mut switched = case == Case::Normal;
    let mut run = InjectRun {
        case,
        gps_denied,
        lat_deg: Acc::default(),
        lon_deg: Acc::default(),
        alt_m: Acc::default(),
        north_m: Acc::default(),
        east_m: Acc::default(),
        t_s: Vec::new(),
        err_neh: Vec::new(),
        final_height_err_m: f64::NAN,
        closed_cosh: Vec::new(),
        closed_attitude: Vec::new(),
        init_s: f64::NAN,
        w_v: f64::NAN,
        accel_z_density: injected.imu.accel[2].stddev / injected.imu_rate_hz.sqrt(),
    };
    let record_ns = 100_000_000u64; // 10 Hz series
    let mut next_record = 0u64;
    // For the attitude-projected closed form: the down component of the body
    // bias vector along the flight, from the injection on.
    let b_body = Vector3::repeat(inj.accel_bias);
    let (mut bd_t, mut bd) = (Vec::new(), Vec::new());
    let mut w_v = None;
    let mut heading_set = false;
    let mut poll = CancelPoll::default();
    while sim.peek_next_time() <= end_ns {
        poll.check()?;
        if !switched && sim.peek_next_time() >= inject_ns {
            sim.set_config(injected.clone())?;
            switched = true;
        }
        match sim.step() {
            Ok(SimEvent::Imu { truth, sample }) => {
                if !heading_set {
                    // The filter's initial heading, as the node does: with
                    // `init.heading_source = truth` (default) the true heading
                    // plus an error of `init.heading_std_rad` drawn from the seed.
                    let init = ins.config().init;
                    if init.heading_source == HeadingSource::Truth {
                        let yaw = crate::frames::euler_from_q(&truth.q_nb).2;
                        ins.set_heading_hint(heading_hint_from_truth(yaw, init.heading_std_rad, base.seed));
                    }
                    heading_set = true;
                }
                let _ = ins.handle_imu(&sample);
                let t = ns_to_s(sample.t_ns);
                if sample.t_ns >= inject_ns {
                    let c = truth.q_nb.to_rotation_matrix().into_inner();
                    bd_t.push(t - inject_at_s);
                    bd.push((c * b_body).z);
                    w_v.get_or_insert_with(|| theory::vertical_omega(&truth.pos));
                }
                let Some(out) = ins.output() else { continue };
                if run.init_s.is_nan() {
                    run.init_s = t;
                }
                let nav = out.nav;
                let d = nav.pos.ned_from(&truth.pos);
                let dh = nav.pos.h_m - truth.pos.h_m;
                run.lat_deg.add((nav.pos.lat_rad - truth.pos.lat_rad).to_degrees());
                run.lon_deg.add(crate::earth::wrap_pi(nav.pos.lon_rad - truth.pos.lon_rad).to_degrees());
                run.alt_m.add(dh);
                run.north_m.add(d.x);
                run.east_m.add(d.y);
                run.final_height_err_m = dh;
                if sample.t_ns >= next_record {
                    next_record = (sample.t_ns / record_ns + 1) * record_ns;
                    run.t_s.push(t);
                    run.err_neh.push([d.x, d.y, dh]);
                }
            }
            Ok(SimEvent::Gps { fix, .. }) => {
                let _ = ins.handle_gps(&fix);
            }
            Err(_) => {}
        }
    }
    run.w_v = w_v.unwrap_or(f64::NAN);
    if case == Case::Bias && gps_denied {
        if let Some(w) = w_v {
            let series = theory::vertical_response_series(&bd_t, &bd, w);
            for &t in &run.t_s {
                let tau = t - inject_at_s;
                if tau < 0.0 {
                    run.closed_cosh.push(0.0);
                    run.closed_attitude.push(0.0);
                    continue;
                }
                // Height error = -down error.
                run.closed_cosh.push(-theory::vertical_bias_response(inj.accel_bias, w, tau));
                let i = bd_t.partition_point(|&x| x < tau).min(series.len().saturating_sub(1));
                run.closed_attitude.push(series.get(i).map_or(f64::NAN, |x| -x));
            }
        }
    }
    Ok(run)
}

/// Everything `inject` computed.
#[derive(Debug, Clone, PartialEq)]
pub struct InjectReport {
    pub runs: Vec<InjectRun>,
    pub duration_s: f64,
    pub inject_at_s: f64,
    pub imu_rate_hz: f64,
    pub gps_rate_hz: f64,
    pub imu_source: String,
    pub scenario: String,
    pub injection: Injection,
    pub filter_knows: bool,
    pub seed: u64,
}

impl InjectReport {
    pub fn find(&self, case: Case, denied: bool) -> Option<&InjectRun> {
        self.runs.iter().find(|r| r.case == case && r.gps_denied == denied)
    }
}

/// Run the six runs (no printing besides progress).
pub fn compute(args: &InjectArgs) -> Result<InjectReport, CliError> {
    check_range("--duration", args.duration, 1.0, 86_400.0)?;
    check_range("--inject-at", args.inject_at, 0.0, args.duration)?;
    check_range("--accel-bias", args.accel_bias, -100.0, 100.0)?;
    check_range("--gyro-bias", args.gyro_bias, -100.0, 100.0)?;
    check_range("--accel-noise", args.accel_noise, 0.0, 1e4)?;
    check_range("--gyro-noise", args.gyro_noise, 0.0, 100.0)?;
    let defaults: Vec<(&str, ParamValue)> = vec![("imu_rate_hz", dbl(100.0)), ("scenario", text("drone_flight"))];
    let mut forced: Vec<(&str, ParamValue)> = Vec::new();
    if let Some(r) = args.imu_rate {
        forced.push(("imu_rate_hz", dbl(r)));
    }
    if let Some(sc) = &args.scenario {
        forced.push(("scenario", text(sc)));
    }
    let mut base = args.common.config(&defaults, &forced)?;
    // The node's parameter registry caps gps_rate_hz at 50 Hz (a receiver's
    // rate); the paper fuses GPS at 100 Hz, which the simulator supports, so
    // the rate is set here directly (validated by the simulator).
    match args.gps_rate {
        Some(r) => base.gps_rate_hz = r,
        None if !args.common.user_sets("gps_rate_hz") => base.gps_rate_hz = 100.0,
        None => {}
    }
    check_range("--gps-rate", base.gps_rate_hz, 0.1, 1000.0)?;
    let inj = Injection::from_args(args);
    // Validate the injected configurations up front.
    for case in Case::ALL {
        crate::sim::engine::validate(&inj.apply(&base, case))?;
    }
    let jobs: Vec<(Case, bool)> = [false, true].iter().flat_map(|&d| Case::ALL.iter().map(move |&c| (c, d))).collect();
    let progress = Progress::new("inject", "runs", jobs.len() as u64, !args.common.quiet);
    let outcomes = par_map(jobs, args.threads, |(case, denied)| {
        let r = run_case(&base, &inj, case, denied, args.duration, args.inject_at, args.filter_knows);
        progress.inc(1);
        r
    });
    progress.finish();
    let runs = outcomes.into_iter().collect::<Result<Vec<_>, _>>()?;
    let imu_source = if !base.imu_source.preset.is_empty() {
        format!("preset {}", crate::config::presets::label(&base.imu_source.preset))
    } else if !base.imu_source.sdf.is_empty() {
        format!("SDF {}", base.imu_source.sdf)
    } else {
        "configured IMU".into()
    };
    Ok(InjectReport {
        runs,
        duration_s: args.duration,
        inject_at_s: args.inject_at,
        imu_rate_hz: base.imu_rate_hz,
        gps_rate_hz: base.gps_rate_hz,
        imu_source,
        scenario: base.scenario.clone(),
        injection: inj,
        filter_knows: args.filter_knows,
        seed: base.seed,
    })
}

/// The tables: per GPS availability, the paper's units and metres; and the
/// denied bias run against the closed forms.
pub fn tables(rep: &InjectReport) -> Vec<Table> {
    let mut out = Vec::new();
    let knows = if rep.filter_knows { "the filter knows the injected errors" } else { "the filter does not know the injected errors" };
    for denied in [false, true] {
        let gps = if denied { format!("GPS denied from {} s", fmt_tick(rep.inject_at_s)) } else { "GPS-aided".to_string() };
        let title = format!(
            "{gps}: {} {:.0} s, IMU {} Hz ({}), GPS {} Hz, errors injected at {} s, seed {}; {knows}",
            rep.scenario,
            rep.duration_s,
            fmt_tick(rep.imu_rate_hz),
            rep.imu_source,
            fmt_tick(rep.gps_rate_hz),
            fmt_tick(rep.inject_at_s),
            rep.seed
        );
        let mut t = Table::new(
            title,
            &["case", "lat mean [deg]", "lat sigma", "lat RMS", "lon mean [deg]", "lon sigma", "lon RMS", "alt mean [m]", "alt sigma", "alt RMS", "max |alt|"],
        );
        for case in Case::ALL {
            let Some(r) = rep.find(case, denied) else { continue };
            t.row(vec![
                case.name().into(),
                num(r.lat_deg.mean()),
                num(r.lat_deg.sigma()),
                num(r.lat_deg.rms()),
                num(r.lon_deg.mean()),
                num(r.lon_deg.sigma()),
                num(r.lon_deg.rms()),
                num(r.alt_m.mean()),
                num(r.alt_m.sigma()),
                num(r.alt_m.rms()),
                num(r.alt_m.max_abs()),
            ]);
        }
        t.note("statistics over the flight from filter initialisation (every IMU epoch); errors = estimate - truth; sigma over time.");
        out.push(t);
        let mut m = Table::new(
            format!("{gps}, in metres"),
            &["case", "north mean [m]", "north sigma", "north RMS", "east mean [m]", "east sigma", "east RMS", "height mean [m]", "height sigma", "height RMS", "height at end"],
        );
        for case in Case::ALL {
            let Some(r) = rep.find(case, denied) else { continue };
            m.row(vec![
                case.name().into(),
                num(r.north_m.mean()),
                num(r.north_m.sigma()),
                num(r.north_m.rms()),
                num(r.east_m.mean()),
                num(r.east_m.sigma()),
                num(r.east_m.rms()),
                num(r.alt_m.mean()),
                num(r.alt_m.sigma()),
                num(r.alt_m.rms()),
                num(r.final_height_err_m),
            ]);
        }
        out.push(m);
    }
    if let Some(r) = rep.find(Case::Bias, true) {
        let b = rep.injection.accel_bias;
        let tau = rep.duration_s - rep.inject_at_s;
        let normal_end = rep.find(Case::Normal, true).map_or(f64::NAN, |n| n.final_height_err_m);
        let mut t = Table::new(
            format!("Vertical channel, GPS denied, bias {} m/s^2 acting for {} s", fmt_tick(b), fmt_tick(tau)),
            &["quantity", "height error [m]"],
        );
        let cosh = r.closed_cosh.last().copied().unwrap_or(f64::NAN);
        let att = r.closed_attitude.last().copied().unwrap_or(f64::NAN);
        t.row(vec!["simulated (bias case, end)".into(), num(r.final_height_err_m)]);
        t.row(vec!["simulated, bias minus normal case (same seed)".into(), num(r.final_height_err_m - normal_end)]);
        t.row(vec!["closed form -b (cosh(w t) - 1)/w^2, level".into(), num(cosh)]);
        t.row(vec!["closed form, body bias through the true attitude".into(), num(att)]);
        t.row(vec!["paper's estimate -b t^2/2 (no gravity feedback)".into(), num(-theory::one_d_bias(b, tau))]);
        t.row(vec!["simulated / closed form (cosh)".into(), num(r.final_height_err_m / cosh)]);
        if let Some(nz) = rep.find(Case::Noise, true) {
            t.row(vec!["noise case: simulated (end)".into(), num(nz.final_height_err_m)]);
            t.row(vec!["noise case: closed-form 1 sigma (z white noise)".into(), num(theory::vertical_noise_sigma(nz.accel_z_density, nz.w_v, tau))]);
        }
        t.note("w^2 = -dg/dh of WGS-84 normal gravity at the flight (about 2 g / R): the vertical channel's positive feedback.");
        t.note("noise 1 sigma = n sqrt((sinh(2wt)/(4w) - t/2)/w^2) ~ n t^1.5/sqrt(3), n the z accelerometer's total white-noise density.");
        out.push(t);
    }
    out
}

/// The figure: rows GPS-aided / denied, columns north / east / height error.
pub fn figure(rep: &InjectReport) -> Figure {
    let mut panels = Vec::new();
    for denied in [false, true] {
        let gps = if denied { "GPS denied" } else { "GPS-aided" };
        for (k, (what, unit)) in [("north (latitude) error", "m"), ("east (longitude) error", "m"), ("height (altitude) error", "m")].iter().enumerate() {
            let mut p = Panel::new(format!("{gps}: {what}"), "time [s]", format!("{what} [{unit}]")).scales(Scale::Linear, Scale::Linear).legend(LegendPos::LowerLeft);
            for (ci, case) in Case::ALL.iter().enumerate() {
                let Some(r) = rep.find(*case, denied) else { continue };
                let pts: Vec<(f64, f64)> = r.t_s.iter().zip(&r.err_neh).map(|(&t, e)| (t, e[k])).collect();
                p.push(Series::new(case.name(), pts, plot::palette(ci)).width(2));
            }
            if let (2, Some(r)) = (k, rep.find(Case::Bias, true).filter(|r| denied && !r.closed_cosh.is_empty())) {
                let c: Vec<(f64, f64)> = r.t_s.iter().zip(&r.closed_cosh).map(|(&t, &v)| (t, v)).collect();
                p.push(Series::new("bias: closed form -b (cosh(wt) - 1)/w^2", c, plot::BLACK_RGB).style(LineStyle::Dashed));
            }
            panels.push(p);
        }
    }
    let title = format!(
        "Error injection (Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy): {} {:.0} s, IMU and GPS at {} / {} Hz, errors from {} s",
        rep.scenario,
        rep.duration_s,
        fmt_tick(rep.imu_rate_hz),
        fmt_tick(rep.gps_rate_hz),
        fmt_tick(rep.inject_at_s)
    );
    Figure::new(title, 3, panels).size(2100, 1100)
}

/// Write `inject.csv`, `inject_summary.csv` and `inject.png`.
pub fn write_outputs(rep: &InjectReport, dir: &Path, no_plot: bool) -> Result<Vec<PathBuf>, CliError> {
    let mut files = Vec::new();
    let mut rows = Vec::new();
    for r in &rep.runs {
        for (i, (&t, e)) in r.t_s.iter().zip(&r.err_neh).enumerate() {
            rows.push(vec![
                Cell::from(r.case.name()),
                Cell::from(if r.gps_denied { "denied" } else { "aided" }),
                t.into(),
                e[0].into(),
                e[1].into(),
                e[2].into(),
                r.closed_cosh.get(i).copied().unwrap_or(f64::NAN).into(),
                r.closed_attitude.get(i).copied().unwrap_or(f64::NAN).into(),
            ]);
        }
    }
    let p = dir.join("inject.csv");
    csvio::write_csv(&p, &["case", "gps", "t_s", "north_err_m", "east_err_m", "height_err_m", "closed_form_height_m", "closed_form_attitude_height_m"], &rows)?;
    files.push(p);
    let mut rows = Vec::new();
    for r in &rep.runs {
        for (name, unit, a) in [("lat", "deg", &r.lat_deg), ("lon", "deg", &r.lon_deg), ("alt", "m", &r.alt_m), ("north", "m", &r.north_m), ("east", "m", &r.east_m)] {
            rows.push(vec![
                Cell::from(r.case.name()),
                Cell::from(if r.gps_denied { "denied" } else { "aided" }),
                Cell::from(name),
                Cell::from(unit),
                a.mean().into(),
                a.sigma().into(),
                a.rms().into(),
                a.max_abs().into(),
            ]);
        }
    }
    let p = dir.join("inject_summary.csv");
    csvio::write_csv(&p, &["case", "gps", "component", "unit", "mean", "sigma", "rms", "max_abs"], &rows)?;
    files.push(p);
    if !no_plot {
        let p = dir.join("inject.png");
        plot::save_png(&figure(rep), &p)?;
        files.push(p);
    }
    Ok(files)
}

/// Run `inject`, print the tables, write the files.
pub fn run(args: &InjectArgs) -> Result<(InjectReport, Vec<PathBuf>), CliError> {
    // An unwritable --out must fail before the computation, not after it.
    args.common.check_out("inject")?;
    let rep = compute(args)?;
    for t in tables(&rep) {
        super::common::say(&t.render());
    }
    let dir = args.common.out_dir("inject")?;
    let files = write_outputs(&rep, &dir, args.common.no_plot)?;
    super::common::say_wrote(&files);
    Ok((rep, files))
}
