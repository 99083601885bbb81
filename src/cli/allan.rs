//! `allan`: the Allan-deviation analysis of Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy (Figure 7).
//!
//! A long static record is generated from the configured IMU (preset, SDF or
//! params file; default 2 h at the IMU rate, the vehicle at rest at the
//! default origin) or read from a CSV of real samples (`--csv`, format in
//! [`super::csvio`]). For each of the six axes the overlapping Allan
//! deviation is computed ([`crate::analysis::allan`]) and the three noise
//! terms are read off it with the IEEE 952 graphical method:
//!
//! - `N`, angle / velocity random walk: the slope -1/2 line at tau = 1 s;
//! - `B`, bias instability: the floor of the curve divided by 0.664;
//! - `K`, rate / acceleration random walk: the slope +1/2 line at tau = 3 s.
//!
//! Beside each fitted value the value the configuration implies is printed:
//! `N = stddev / sqrt(rate)` (SDF semantics: `stddev` is per sample);
//! `B` = the floor of the configured noise's theoretical Allan deviation
//! ([`crate::analysis::allan::theory::sdf_axis`]) / 0.664; `K` = the SDF
//! `dynamic_bias_stddev`, because a Gauss-Markov bias of driving density `sb`
//! is a rate random walk of density `sb` for tau much shorter than its
//! correlation time. A constant turn-on bias does not show in an Allan plot;
//! neither does quantization's white part (its slope is -1).
//!
//! Outputs: `allan.png` (gyro and accelerometer panels, log-log, measured
//! curves with their 1-sigma confidence bands, the configured theory dashed,
//! and the -1/2, 0, +1/2 slope guides through the fitted terms),
//! `allan.csv` (the curves) and `allan_fit.csv` (the terms, SI).

use std::path::{Path, PathBuf};

use clap::Args;

use super::common::{check_range, dbl, par_map, text, CliError, CommonArgs};
use super::csvio::{self, Cell, ImuRecord};
use super::progress::{cancelled, Progress};
use super::table::{num, Table};
use crate::analysis::allan::{self, AdevPoint, NoiseFit, BIAS_INSTABILITY_FACTOR};
use crate::config::{units, ImuModelConfig, NoiseParams, SimConfig};
use crate::plot::{self, Band, Figure, LegendPos, LineStyle, Panel, Scale, Series};
use crate::sim::engine::{SimEvent, Simulator};
use crate::types::ns_to_s;

/// Options of `allan`.
#[derive(Args, Debug, Clone)]
pub struct AllanArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Length of the simulated static record [s] (default 2 h).
    #[arg(long, default_value_t = 7200.0, value_name = "S", allow_negative_numbers = true)]
    pub duration: f64,
    /// IMU sample rate of the simulated record [Hz] (default: the
    /// configuration's, e.g. 250 Hz for x500).
    #[arg(long = "imu-rate", value_name = "HZ", allow_negative_numbers = true)]
    pub imu_rate: Option<f64>,
    /// Analyse this CSV of real IMU samples instead of simulating
    /// (columns t,gx,gy,gz,ax,ay,az with a header; s, rad/s, m/s^2).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Cluster times per decade.
    #[arg(long = "per-decade", default_value_t = 10, value_name = "N", allow_negative_numbers = true)]
    pub per_decade: usize,
    /// Also write the simulated record to this CSV (the `--csv` format).
    #[arg(long = "save-record", value_name = "FILE")]
    pub save_record: Option<PathBuf>,
}

/// Names of the six axes in record order.
pub const AXES: [&str; 6] = ["gyro x", "gyro y", "gyro z", "accel x", "accel y", "accel z"];

/// What the configuration implies for one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Expected {
    /// White-noise density `stddev / sqrt(rate)`.
    pub n: f64,
    /// Floor (minimum) of the theoretical curve and its cluster time; `None`
    /// when the curve has no interior minimum in the analysed range.
    pub floor: Option<(f64, f64)>,
    /// Floor / 0.664.
    pub b: Option<f64>,
    /// `dynamic_bias_stddev` when a Gauss-Markov bias is configured.
    pub k: Option<f64>,
    /// Steady-state spread of the Gauss-Markov bias (the datasheet "bias
    /// instability" figure a preset converts from).
    pub gm_sigma: Option<f64>,
    /// Theoretical ADEV at the analysed cluster times.
    pub curve: Vec<f64>,
    /// The same graphical fit applied to the theoretical curve (with the
    /// measured points' confidence weights): what the method reads off the
    /// noise-free curve, including its own bias (a Gauss-Markov bias is a
    /// +1/2 slope only for tau << its correlation time).
    pub fit_of_curve: NoiseFit,
}

/// Result for one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisResult {
    pub name: &'static str,
    pub points: Vec<AdevPoint>,
    pub fit: NoiseFit,
    pub expected: Option<Expected>,
}

/// The whole analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanReport {
    /// Where the data came from (preset / SDF / CSV file).
    pub source: String,
    pub rate_hz: f64,
    pub n_samples: usize,
    pub duration_s: f64,
    pub seed: Option<u64>,
    pub axes: Vec<AxisResult>,
}

/// A static record from the configured IMU at rest (scenario `stationary`).
/// Polls Ctrl-C; `progress` counts samples.
pub fn static_record(cfg: &SimConfig, duration_s: f64, progress: Option<&Progress>) -> Result<ImuRecord, CliError> {
    let mut cfg = cfg.clone();
    cfg.scenario = "stationary".into();
    // GPS is irrelevant here; keep its events rare.
    cfg.gps_rate_hz = 0.1;
    let mut sim = Simulator::new(cfg.clone())?;
    let n = (duration_s * cfg.imu_rate_hz).floor() as usize + 1;
    let mut rec = ImuRecord::default();
    rec.t_s.reserve(n);
    for k in 0..3 {
        rec.gyro[k].reserve(n);
        rec.accel[k].reserve(n);
    }
    let mut dropped = 0u64;
    while rec.len() < n {
        match sim.step() {
            Ok(SimEvent::Imu { sample, .. }) => {
                rec.t_s.push(ns_to_s(sample.t_ns));
                for k in 0..3 {
                    rec.gyro[k].push(sample.gyro[k]);
                    rec.accel[k].push(sample.accel[k]);
                }
                if rec.len() % 65_536 == 0 {
                    if cancelled() {
                        return Err(CliError::Interrupted);
                    }
                    if let Some(p) = progress {
                        p.inc(65_536);
                    }
                }
            }
            Ok(SimEvent::Gps { .. }) => {}
            Err(_) => {
                dropped += 1;
                if dropped > 1000 {
                    return Err(CliError::Run("the IMU model keeps producing non-finite samples".into()));
                }
            }
        }
    }
    if let Some(p) = progress {
        p.inc(rec.len() as u64 % 65_536);
    }
    Ok(rec)
}

/// What `p` at `rate_hz` implies, at the cluster times `taus`.
pub fn expected_axis(p: &NoiseParams, rate_hz: f64, measured: &[AdevPoint]) -> Expected {
    let taus: Vec<f64> = measured.iter().map(|q| q.tau_s).collect();
    let curve: Vec<f64> = taus.iter().map(|&t| allan::theory::sdf_axis(p, rate_hz, t)).collect();
    let theory_points: Vec<AdevPoint> = measured.iter().zip(&curve).map(|(q, &adev)| AdevPoint { adev, ..*q }).collect();
    let fit_of_curve = allan::fit_noise_terms(&theory_points);
    let gm = p.dynamic_bias_stddev > 0.0 && p.dynamic_bias_correlation_time > 0.0;
    // The floor on a fine grid over the analysed range; interior minima only.
    let floor = match (taus.first(), taus.last()) {
        (Some(&t0), Some(&t1)) if t1 > t0 && gm => {
            let (l0, l1) = (t0.log10(), t1.log10());
            let steps = ((l1 - l0) * 500.0).ceil().max(2.0) as usize;
            let grid: Vec<(f64, f64)> = (0..=steps)
                .map(|i| {
                    let t = 10f64.powf(l0 + (l1 - l0) * i as f64 / steps as f64);
                    (t, allan::theory::sdf_axis(p, rate_hz, t))
                })
                .collect();
            let (imin, &(tmin, amin)) = grid.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).unwrap_or((0, &(t0, f64::NAN)));
            (imin > 0 && imin < steps).then_some((amin, tmin))
        }
        _ => None,
    };
    Expected {
        n: p.stddev / rate_hz.sqrt(),
        b: floor.map(|(a, _)| a / BIAS_INSTABILITY_FACTOR),
        floor,
        k: gm.then_some(p.dynamic_bias_stddev),
        gm_sigma: gm.then(|| units::gm_steady_state_stddev(p.dynamic_bias_stddev, p.dynamic_bias_correlation_time)),
        curve,
        fit_of_curve,
    }
}

/// Analyse a record: ADEV and fits per axis, beside `configured` if given.
pub fn analyse(rec: &ImuRecord, rate_hz: f64, per_decade: usize, configured: Option<&ImuModelConfig>) -> Result<Vec<AxisResult>, CliError> {
    let ms = allan::log_spaced_m(rec.len(), per_decade.max(1));
    let columns: Vec<(usize, &Vec<f64>)> = (0..6).map(|i| (i, if i < 3 { &rec.gyro[i] } else { &rec.accel[i - 3] })).collect();
    let results = par_map(columns, 0, |(i, col)| -> Result<AxisResult, CliError> {
        let points = allan::overlapping_adev(col, rate_hz, &ms).map_err(|e| CliError::Run(format!("{}: {e}", AXES[i])))?;
        let fit = allan::fit_noise_terms(&points);
        let expected = configured.map(|imu| {
            let p = if i < 3 { &imu.gyro[i] } else { &imu.accel[i - 3] };
            expected_axis(p, rate_hz, &points)
        });
        Ok(AxisResult { name: AXES[i], points, fit, expected })
    });
    results.into_iter().collect()
}

// ------------------------------------------------------------ units

/// rad/s/sqrt(s) -> deg/h/sqrt(h).
fn gyro_k_datasheet(k: f64) -> f64 {
    units::rad_per_s_to_deg_per_h(k) * units::SQRT_S_PER_SQRT_H
}
/// m/s^2/sqrt(s) -> ug/sqrt(h).
fn accel_k_datasheet(k: f64) -> f64 {
    units::m_per_s2_to_ug(k) * units::SQRT_S_PER_SQRT_H
}

struct UnitSet {
    n_si: &'static str,
    n_ds: &'static str,
    b_si: &'static str,
    b_ds: &'static str,
    k_si: &'static str,
    k_ds: &'static str,
    n: fn(f64) -> f64,
    b: fn(f64) -> f64,
    k: fn(f64) -> f64,
}

const GYRO_UNITS: UnitSet = UnitSet {
    n_si: "rad/s/sqrt(Hz)",
    n_ds: "deg/sqrt(h)",
    b_si: "rad/s",
    b_ds: "deg/h",
    k_si: "rad/s/sqrt(s)",
    k_ds: "deg/h/sqrt(h)",
    n: units::rad_per_s_per_sqrt_hz_to_deg_per_sqrt_h,
    b: units::rad_per_s_to_deg_per_h,
    k: gyro_k_datasheet,
};

const ACCEL_UNITS: UnitSet = UnitSet {
    n_si: "m/s^2/sqrt(Hz)",
    n_ds: "m/s/sqrt(h)",
    b_si: "m/s^2",
    b_ds: "ug",
    k_si: "m/s^2/sqrt(s)",
    k_ds: "ug/sqrt(h)",
    n: units::m_per_s2_per_sqrt_hz_to_m_per_s_per_sqrt_h,
    b: units::m_per_s2_to_ug,
    k: accel_k_datasheet,
};

/// The two tables (gyro, accelerometer) of fitted and configured terms.
pub fn tables(report: &AllanReport) -> Vec<Table> {
    let mut out = Vec::new();
    for (sensor, first, u) in [("Gyro", 0usize, &GYRO_UNITS), ("Accelerometer", 3usize, &ACCEL_UNITS)] {
        let axes = &report.axes[first..first + 3];
        let has_cfg = axes.iter().any(|a| a.expected.is_some());
        let mut headers = vec!["term", "unit"];
        let labels: Vec<String> = ["x", "y", "z"]
            .iter()
            .flat_map(|a| if has_cfg { vec![format!("{a} fit"), format!("{a} config")] } else { vec![format!("{a} fit")] })
            .collect();
        headers.extend(labels.iter().map(String::as_str));
        let title = format!(
            "{sensor}: overlapping Allan deviation of {} ({} samples, {:.0} s at {} Hz{})",
            report.source,
            report.n_samples,
            report.duration_s,
            plot::fmt_tick(report.rate_hz),
            report.seed.map_or(String::new(), |s| format!(", seed {s}"))
        );
        let mut t = Table::new(title, &headers);
        let row = |t: &mut Table, term: &str, unit: &str, fit: &dyn Fn(&AxisResult) -> Option<f64>, cfg: &dyn Fn(&Expected) -> Option<f64>| {
            let mut cells = vec![term.to_string(), unit.to_string()];
            for a in axes {
                cells.push(fit(a).map_or("-".into(), num));
                if has_cfg {
                    cells.push(a.expected.as_ref().and_then(cfg).map_or("-".into(), num));
                }
            }
            t.row(cells);
        };
        let (fn_, fb, fk) = (u.n, u.b, u.k);
        row(&mut t, "N random walk (slope -1/2)", u.n_si, &|a| a.fit.white.map(|l| l.value), &|e| Some(e.n));
        row(&mut t, "", u.n_ds, &|a| a.fit.white.map(|l| fn_(l.value)), &|e| Some(fn_(e.n)));
        row(&mut t, "B bias instability (floor/0.664)", u.b_si, &|a| a.fit.bias_instability.map(|f| f.value), &|e| e.b);
        row(&mut t, "", u.b_ds, &|a| a.fit.bias_instability.map(|f| fb(f.value)), &|e| e.b.map(fb));
        row(&mut t, "  floor at tau", "s", &|a| a.fit.bias_instability.map(|f| f.tau_s), &|e| e.floor.map(|f| f.1));
        row(&mut t, "K rate random walk (slope +1/2)", u.k_si, &|a| a.fit.rate_random_walk.map(|l| l.value), &|e| e.k);
        row(&mut t, "", u.k_ds, &|a| a.fit.rate_random_walk.map(|l| fk(l.value)), &|e| e.k.map(fk));
        if has_cfg {
            row(&mut t, "GM bias sigma (config)", u.b_ds, &|_| None, &|e| e.gm_sigma.map(fb));
            t.note("config: N = stddev/sqrt(rate); B = floor of the configured noise's theoretical ADEV / 0.664;");
            t.note("        K = dynamic_bias_stddev (a Gauss-Markov bias acts as a rate random walk for tau << its correlation time).");
        }
        t.note("fit: IEEE 952 graphical method; '-' = the curve has no such region.");
        out.push(t);
    }
    out
}

fn fit_rows(report: &AllanReport) -> Vec<Vec<Cell>> {
    report
        .axes
        .iter()
        .map(|a| {
            let e = a.expected.as_ref();
            vec![
                Cell::from(a.name),
                a.fit.white.map_or(f64::NAN, |l| l.value).into(),
                e.map_or(f64::NAN, |e| e.n).into(),
                a.fit.bias_instability.map_or(f64::NAN, |f| f.value).into(),
                e.and_then(|e| e.b).unwrap_or(f64::NAN).into(),
                a.fit.bias_instability.map_or(f64::NAN, |f| f.tau_s).into(),
                e.and_then(|e| e.floor).map_or(f64::NAN, |f| f.1).into(),
                a.fit.rate_random_walk.map_or(f64::NAN, |l| l.value).into(),
                e.and_then(|e| e.k).unwrap_or(f64::NAN).into(),
            ]
        })
        .collect()
}

/// Write `allan.csv`, `allan_fit.csv` and (unless `no_plot`) `allan.png` to `dir`.
pub fn write_outputs(report: &AllanReport, dir: &Path, no_plot: bool) -> Result<Vec<PathBuf>, CliError> {
    let mut files = Vec::new();
    let curves = dir.join("allan.csv");
    let mut header = vec!["tau_s".to_string()];
    for a in AXES {
        let k = a.replace(' ', "_");
        header.push(format!("{k}_adev"));
        header.push(format!("{k}_rel_sigma"));
        header.push(format!("{k}_config_adev"));
    }
    let npts = report.axes.iter().map(|a| a.points.len()).min().unwrap_or(0);
    let rows: Vec<Vec<Cell>> = (0..npts)
        .map(|i| {
            let mut r = vec![Cell::Num(report.axes[0].points[i].tau_s)];
            for a in &report.axes {
                r.push(a.points[i].adev.into());
                r.push(a.points[i].rel_sigma.into());
                r.push(a.expected.as_ref().and_then(|e| e.curve.get(i).copied()).unwrap_or(f64::NAN).into());
            }
            r
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    csvio::write_csv(&curves, &h, &rows)?;
    files.push(curves);
    let fit = dir.join("allan_fit.csv");
    csvio::write_csv(&fit, &["axis", "N_fit", "N_config", "B_fit", "B_config", "floor_tau_fit_s", "floor_tau_config_s", "K_fit", "K_config"], &fit_rows(report))?;
    files.push(fit);
    if !no_plot {
        let png = dir.join("allan.png");
        plot::save_png(&figure(report), &png)?;
        files.push(png);
    }
    Ok(files)
}

fn mean_of(v: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = v.collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The figure: gyro and accelerometer panels in the style of Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy Fig. 7.
pub fn figure(report: &AllanReport) -> Figure {
    let mut panels = Vec::new();
    for (sensor, first, unit) in [("Gyroscopes", 0usize, "rad/s"), ("Accelerometers", 3usize, "m/s^2")] {
        let axes = &report.axes[first..first + 3];
        let mut p = Panel::new(sensor, "cluster time tau [s]", format!("Allan deviation [{unit}]"))
            .scales(Scale::Log, Scale::Log)
            .legend(LegendPos::LowerLeft);
        for (k, a) in axes.iter().enumerate() {
            let c = plot::palette(k);
            let x: Vec<f64> = a.points.iter().map(|q| q.tau_s).collect();
            p.push_band(Band::unlabelled(
                x.clone(),
                a.points.iter().map(|q| q.adev * (1.0 - q.rel_sigma).max(0.05)).collect(),
                a.points.iter().map(|q| q.adev * (1.0 + q.rel_sigma)).collect(),
                c,
            ));
            p.push(Series::new(format!("{} measured (band: 1 sigma)", &a.name[a.name.len() - 1..]), a.points.iter().map(|q| (q.tau_s, q.adev)).collect(), c));
        }
        // Configured theory: one dashed curve if the axes agree, else one per axis.
        let curves: Vec<Vec<(f64, f64)>> = axes
            .iter()
            .filter_map(|a| a.expected.as_ref().map(|e| a.points.iter().zip(&e.curve).map(|(q, &y)| (q.tau_s, y)).collect()))
            .collect();
        let same = curves.windows(2).all(|w| w[0] == w[1]);
        for (k, c) in curves.iter().enumerate() {
            if same && k > 0 {
                break;
            }
            let (label, color) = if same { ("configured (theory)".to_string(), plot::BLACK_RGB) } else { (format!("{} configured", ["x", "y", "z"][k]), plot::palette(k)) };
            p.push(Series::new(label, c.clone(), color).style(LineStyle::Dashed));
        }
        // Slope guides through the mean fitted terms, over their fit regions
        // extended by half a decade each way.
        let g = plot::GREY_RGB;
        let ext = 10f64.sqrt();
        let data_lo = axes.iter().filter_map(|a| a.points.first().map(|q| q.tau_s)).fold(f64::INFINITY, f64::min);
        let data_hi = axes.iter().filter_map(|a| a.points.last().map(|q| q.tau_s)).fold(0.0, f64::max);
        let span = |f: &dyn Fn(&AxisResult) -> Option<(f64, f64)>| -> Option<(f64, f64)> {
            let lo = axes.iter().filter_map(|a| f(a).map(|r| r.0)).fold(f64::INFINITY, f64::min);
            let hi = axes.iter().filter_map(|a| f(a).map(|r| r.1)).fold(0.0, f64::max);
            (lo.is_finite() && hi > 0.0).then_some(((lo / ext).max(data_lo), (hi * ext).min(data_hi)))
        };
        if let (Some(n), Some((t0, t1))) = (mean_of(axes.iter().filter_map(|a| a.fit.white.map(|l| l.value))), span(&|a| a.fit.white.map(|l| (l.tau_min_s, l.tau_max_s)))) {
            p.push(Series::new(format!("slope -1/2: N = {}", num(n)), plot::loglog_line(1.0, n, -0.5, t0, t1), g).style(LineStyle::Dotted));
        }
        let floor = mean_of(axes.iter().filter_map(|a| a.fit.bias_instability.map(|f| f.adev_min)));
        let floor_tau = mean_of(axes.iter().filter_map(|a| a.fit.bias_instability.map(|f| f.tau_s.ln()))).map(f64::exp);
        if let (Some(fl), Some(ft)) = (floor, floor_tau) {
            p.push(
                Series::new(format!("slope 0: B = {}", num(fl / BIAS_INSTABILITY_FACTOR)), vec![(ft / 10.0, fl), (ft * 10.0, fl)], g)
                    .style(LineStyle::Dotted)
                    .width(3),
            );
        }
        if let (Some(k), Some((t0, t1))) =
            (mean_of(axes.iter().filter_map(|a| a.fit.rate_random_walk.map(|l| l.value))), span(&|a| a.fit.rate_random_walk.map(|l| (l.tau_min_s, l.tau_max_s))))
        {
            p.push(Series::new(format!("slope +1/2: K = {}", num(k)), plot::loglog_line(3.0, k, 0.5, t0, t1), g).style(LineStyle::Dotted));
        }
        // Room under the curves for the legend (lower left).
        let ys = axes.iter().flat_map(|a| a.points.iter().map(|q| q.adev)).filter(|v| *v > 0.0 && v.is_finite());
        let (lo, hi) = ys.fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(v), h.max(v)));
        if lo.is_finite() && hi > lo {
            p.y_range = Some((lo / 5.0, hi * 1.6));
        }
        panels.push(p);
    }
    let title = format!("Allan deviation: {}, {:.0} s at {} Hz", report.source, report.duration_s, plot::fmt_tick(report.rate_hz));
    Figure::new(title, 2, panels).size(1600, 700)
}

/// Run `allan` and print its tables. Returns the report and written files.
pub fn run(args: &AllanArgs) -> Result<(AllanReport, Vec<PathBuf>), CliError> {
    let common = &args.common;
    if !(1..=100).contains(&args.per_decade) {
        return Err(CliError::Usage(format!("--per-decade {}: must be an integer in [1, 100]", args.per_decade)));
    }
    let per_decade = args.per_decade;
    // Outputs are checked before the computation (an unwritable --out or a
    // --save-record in a folder that does not exist yet must not fail after
    // a 2 h record was simulated).
    common.check_out("allan")?;
    if let Some(path) = &args.save_record {
        super::common::check_writable(path, false).map_err(|r| CliError::Usage(format!("--save-record {}: {r}", path.display())))?;
    }
    let (report, configured) = match &args.csv {
        Some(path) => {
            let (rec, timing) = csvio::read_imu_csv(path)?;
            if rec.len() < 10 {
                return Err(CliError::InputFile { file: path.display().to_string(), reason: format!("{} samples: need at least 10", rec.len()) });
            }
            if timing.gaps > 0 || timing.max_rel_jitter > 0.1 {
                super::common::warn(&format!(
                    "warning: {}: irregular sampling ({} gaps longer than 1.5 intervals, largest interval deviation {:.0} %); the Allan deviation assumes uniform samples",
                    path.display(),
                    timing.gaps,
                    100.0 * timing.max_rel_jitter
                ));
            }
            // Compare with a configuration only if the user named an IMU source.
            let explicit = common.imu_preset.is_some() || common.imu_sdf.is_some() || !common.params_files.is_empty() || !common.params.is_empty();
            let cfg = if explicit { Some(common.config(&[], &[("imu_rate_hz", dbl(timing.rate_hz))])?) } else { None };
            let axes = analyse(&rec, timing.rate_hz, per_decade, cfg.as_ref().map(|c| &c.imu))?;
            let duration = rec.t_s[rec.len() - 1] - rec.t_s[0];
            (AllanReport { source: path.display().to_string(), rate_hz: timing.rate_hz, n_samples: rec.len(), duration_s: duration, seed: None, axes }, cfg)
        }
        None => {
            check_range("--duration", args.duration, 1.0, 30.0 * 86_400.0)?;
            let forced: Vec<(&str, _)> = args.imu_rate.map(|r| vec![("imu_rate_hz", dbl(r))]).unwrap_or_default();
            let mut forced = forced;
            forced.push(("scenario", text("stationary")));
            let cfg = common.config(&[], &forced)?;
            let n = (args.duration * cfg.imu_rate_hz).floor() as u64 + 1;
            if n > 200_000_000 {
                return Err(CliError::Usage(format!("--duration {} s at {} Hz is {n} samples; at most 2e8", args.duration, cfg.imu_rate_hz)));
            }
            let progress = Progress::new("allan: simulating the static record", "samples", n, !common.quiet);
            let rec = static_record(&cfg, args.duration, Some(&progress))?;
            progress.finish();
            if let Some(path) = &args.save_record {
                if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
                    std::fs::create_dir_all(parent).map_err(|e| CliError::io(parent, e))?;
                }
                csvio::write_imu_csv(path, &rec)?;
                super::common::say(&format!("wrote {}", path.display()));
            }
            let source = if !cfg.imu_source.preset.is_empty() {
                format!("preset {}", crate::config::presets::label(&cfg.imu_source.preset))
            } else if !cfg.imu_source.sdf.is_empty() {
                format!("SDF {}", cfg.imu_source.sdf)
            } else {
                "the configured IMU".into()
            };
            let axes = analyse(&rec, cfg.imu_rate_hz, per_decade, Some(&cfg.imu))?;
            (AllanReport { source, rate_hz: cfg.imu_rate_hz, n_samples: rec.len(), duration_s: args.duration, seed: Some(cfg.seed), axes }, Some(cfg))
        }
    };
    let _ = configured;
    for t in tables(&report) {
        super::common::say(&t.render());
    }
    let dir = common.out_dir("allan")?;
    let files = write_outputs(&report, &dir, common.no_plot)?;
    super::common::say_wrote(&files);
    Ok((report, files))
}
