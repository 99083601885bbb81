//! The KF-GINS text formats (i2Nav-WHU; interfaces.md section 5), read and
//! written by `simulate` and `replay`.
//!
//! ## Data files
//!
//! Plain text, one epoch a line, fields separated by spaces, tabs or commas
//! (as KF-GINS splits them). Lines that are blank or start with `#` or `%`
//! are skipped when reading (an extension; `simulate` writes none, so its
//! files stay readable by KF-GINS itself). Time is strictly increasing.
//!
//! | file  | columns | content |
//! |-------|---------|---------|
//! | IMU   | 7 (or `imudatalen`; only the first 7 used) | `t dtheta_x dtheta_y dtheta_z dvel_x dvel_y dvel_z`: GPS seconds of week; angle \[rad\] and velocity \[m/s\] increments over the interval ending at `t`, body FRD |
//! | GNSS  | 7 or 13 | `t lat lon h std_n std_e std_d` (deg, deg, m, m); 13 columns: `t lat lon h vn ve vd std_n std_e std_d std_vn std_ve std_vd` (the velocity is ignored, as KF-GINS does, unless `replay --fuse-gnss-velocity`) |
//! | nav (truth, result) | 11 | `week sow lat lon h vn ve vd roll pitch yaw` (deg, m, m/s, deg; Z-Y-X Euler angles of body FRD in NED) |
//! | std (result) | 16 or 22 | `sow`, std of position N E D \[m\], velocity N E D \[m/s\], attitude error about N E D \[deg\], gyro bias \[deg/h\], accel bias \[mGal\], (21 states:) gyro and accel scale factor \[ppm\] |
//!
//! ## Printed precision (what `simulate` writes)
//!
//! | quantity | format | largest rounding error |
//! |----------|--------|------------------------|
//! | time | `%.9f` s | 0.5 ns (scenario times are whole ns: exact) |
//! | IMU increments | `%.16e` (17 significant digits) | none: f64 round-trips exactly |
//! | latitude, longitude | `%.12f` deg | 5e-13 deg = 5.6e-8 m |
//! | height | `%.8f` m | 5e-9 m |
//! | GNSS std | `%.8f` m | 5e-9 m |
//! | velocity | `%.9f` m/s | 5e-10 m/s |
//! | roll, pitch, yaw | `%.10f` deg | 5e-11 deg = 8.7e-13 rad |
//!
//! [`Precision`] holds these half-units for tests and tolerances.
//!
//! ## Time
//!
//! Scenario time t = 0 is `sow0` seconds into GPS week `week0` (default week
//! 2300, which began 2024-02-04 00:00:00 GPS time, and sow0 = 0): the files'
//! `t` and `sow` are `sow0 + t`; the week of the nav files increments when the
//! sow passes 604800 s. `simulate` refuses runs that would cross the end of
//! the week (KF-GINS's time is seconds of week and does not wrap).
//!
//! ## Options file (YAML)
//!
//! KF-GINS's `kf-gins.yaml` keys with its units, read as KF-GINS reads them
//! (`initpos` deg/deg/m, `initatt` deg, `imunoise.arw` deg/sqrt(h), `vrw`
//! m/s/sqrt(h), `gbstd` deg/h, `abstd` mGal, `gsstd`/`asstd` ppm, `corrtime`
//! h, `antlever` m, initial IMU-error stds `initbgstd` ... defaulting to the
//! noise block's). Every vector also accepts a scalar (same on the 3 axes).
//! Extensions (ignored by KF-GINS): `truthpath`; `gnssweek` (the week written
//! to the result file; KF-GINS writes 0); `gbcorrtime`, `abcorrtime`,
//! `gscorrtime`, `ascorrtime` \[h\] (one correlation time per error, default
//! `corrtime`; 0 = a random constant with the initial std, no process noise).
//! Relative paths are taken from the options file's directory when the
//! file exists there, else from the working directory (as KF-GINS does). `outputpath` is ignored (`--out`).
//! Unknown keys are reported as warnings. Conversions to SI happen once, in
//! [`Options::from_file_values`]; [`Options::to_yaml`] is the inverse.
//!
//! `initgyrbias` \[deg/h\], `initaccbias` \[mGal\], `initgyrscale`,
//! `initaccscale` \[ppm\] are the filter's initial IMU-error estimates (as in
//! KF-GINS), with the stds `initbgstd` ... The IMU model is KF-GINS's:
//! constant + Gauss-Markov ([`crate::config::BiasModel::ConstantPlusGm`]: no
//! estimate decays; `corrtime` shapes the in-run part's process noise).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;

use super::common::CliError;
use crate::config::units;
use crate::earth::Geodetic;
use crate::config::BiasModel;
use crate::ins::{FilterImuSpec, ImuErrors};

/// Seconds in a GPS week.
pub const SECONDS_PER_WEEK: f64 = 604_800.0;
/// Default GPS week of scenario time 0 (began 2024-02-04 00:00:00 GPS time).
pub const DEFAULT_WEEK: u32 = 2300;

/// 1 mGal = 1e-5 m/s^2 (KF-GINS's accelerometer-bias unit).
pub fn mgal_to_m_per_s2(mgal: f64) -> f64 {
    mgal * 1e-5
}
/// m/s^2 -> mGal.
pub fn m_per_s2_to_mgal(a: f64) -> f64 {
    a * 1e5
}
/// Hours -> seconds (KF-GINS's `corrtime`).
pub fn h_to_s(h: f64) -> f64 {
    h * units::S_PER_H
}
/// Seconds -> hours.
pub fn s_to_h(s: f64) -> f64 {
    s / units::S_PER_H
}

/// Half a unit in the last printed digit of each written quantity (see the
/// module table), in the file's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Precision {
    pub time_s: f64,
    pub latlon_deg: f64,
    pub height_m: f64,
    pub std_m: f64,
    pub vel_m_s: f64,
    pub att_deg: f64,
}

/// The precision of the files `simulate` and `replay` write.
pub const PRECISION: Precision = Precision { time_s: 5e-10, latlon_deg: 5e-13, height_m: 5e-9, std_m: 5e-9, vel_m_s: 5e-10, att_deg: 5e-11 };

/// GPS time of scenario time 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsEpoch {
    pub week0: u32,
    pub sow0: f64,
}

impl Default for GpsEpoch {
    fn default() -> Self {
        Self { week0: DEFAULT_WEEK, sow0: 0.0 }
    }
}

impl GpsEpoch {
    /// Seconds of week of scenario time `t_s` (not wrapped).
    pub fn sow(&self, t_s: f64) -> f64 {
        self.sow0 + t_s
    }
    /// (week, sow in [0, 604800)) of scenario time `t_s`.
    pub fn week_sow(&self, t_s: f64) -> (u32, f64) {
        let s = self.sow(t_s);
        let w = (s / SECONDS_PER_WEEK).floor();
        (self.week0 + w.max(0.0) as u32, s - w * SECONDS_PER_WEEK)
    }
}

/// One IMU line: increments over the interval ending at `t_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuLine {
    /// GPS seconds of week [s].
    pub t_s: f64,
    /// Angle increment, body FRD [rad].
    pub dtheta_b: Vector3<f64>,
    /// Velocity increment, body FRD [m/s].
    pub dvel_b: Vector3<f64>,
}

/// One GNSS line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssLine {
    pub t_s: f64,
    /// Antenna position (radians inside).
    pub pos: Geodetic,
    /// 1-sigma N, E, D [m].
    pub std_ned: Vector3<f64>,
    /// Antenna velocity N, E, D [m/s] and its 1-sigma [m/s] (13-column files).
    pub vel: Option<(Vector3<f64>, Vector3<f64>)>,
}

/// One nav line (truth or result).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavLine {
    pub week: u32,
    pub sow: f64,
    pub pos: Geodetic,
    pub v_ned: Vector3<f64>,
    /// Roll, pitch, yaw [rad].
    pub rpy: Vector3<f64>,
}

impl NavLine {
    /// Continuous time relative to `week0` [s].
    pub fn time_from_week(&self, week0: u32) -> f64 {
        (self.week as f64 - week0 as f64) * SECONDS_PER_WEEK + self.sow
    }
}

// ---------------------------------------------------------------- writing

/// A buffered text writer that names its file in errors.
pub struct LineWriter {
    path: PathBuf,
    w: BufWriter<std::fs::File>,
    line: String,
    pub lines: u64,
}

impl LineWriter {
    pub fn create(path: &Path) -> Result<Self, CliError> {
        let f = std::fs::File::create(path).map_err(|e| CliError::io(path, e))?;
        Ok(Self { path: path.to_path_buf(), w: BufWriter::with_capacity(1 << 16, f), line: String::with_capacity(256), lines: 0 })
    }
    fn flush_line(&mut self) -> Result<(), CliError> {
        self.line.push('\n');
        self.w.write_all(self.line.as_bytes()).map_err(|e| CliError::io(&self.path, e))?;
        self.line.clear();
        self.lines += 1;
        Ok(())
    }
    pub fn imu(&mut self, r: &ImuLine) -> Result<(), CliError> {
        let _ = write!(self.line, "{:.9}", r.t_s);
        for x in r.dtheta_b.iter().chain(r.dvel_b.iter()) {
            let _ = write!(self.line, " {x:.16e}");
        }
        self.flush_line()
    }
    pub fn gnss(&mut self, r: &GnssLine) -> Result<(), CliError> {
        let _ = write!(
            self.line,
            "{:.9} {:.12} {:.12} {:.8} {:.8} {:.8} {:.8}",
            r.t_s,
            r.pos.lat_rad.to_degrees(),
            r.pos.lon_rad.to_degrees(),
            r.pos.h_m,
            r.std_ned.x,
            r.std_ned.y,
            r.std_ned.z
        );
        self.flush_line()
    }
    pub fn nav(&mut self, r: &NavLine) -> Result<(), CliError> {
        let _ = write!(
            self.line,
            "{} {:.9} {:.12} {:.12} {:.8} {:.9} {:.9} {:.9} {:.10} {:.10} {:.10}",
            r.week,
            r.sow,
            r.pos.lat_rad.to_degrees(),
            r.pos.lon_rad.to_degrees(),
            r.pos.h_m,
            r.v_ned.x,
            r.v_ned.y,
            r.v_ned.z,
            // `+ 0.0` turns -0 into 0 (cosmetic; the value is the same).
            r.rpy.x.to_degrees() + 0.0,
            r.rpy.y.to_degrees() + 0.0,
            r.rpy.z.to_degrees() + 0.0
        );
        self.flush_line()
    }
    /// A line of numbers in `%.9e` (the std file).
    pub fn numbers(&mut self, first: f64, rest: &[f64]) -> Result<(), CliError> {
        let _ = write!(self.line, "{first:.9}");
        for x in rest {
            let _ = write!(self.line, " {x:.9e}");
        }
        self.flush_line()
    }
    pub fn finish(mut self) -> Result<u64, CliError> {
        self.w.flush().map_err(|e| CliError::io(&self.path, e))?;
        Ok(self.lines)
    }
}

// ---------------------------------------------------------------- reading

/// Read a whitespace/comma separated numeric table: every data line must
/// have one of `columns` fields, all finite numbers, with the value in
/// column `time_col` (or the week-and-sow pair when `week_sow`) strictly
/// increasing. Returns (line number, values) per data line.
pub fn read_table(path: &Path, what: &str, columns: &[usize], time_col: usize, week_sow: bool) -> Result<Vec<(usize, Vec<f64>)>, CliError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| CliError::read(path, e))?;
    let mut out = Vec::with_capacity(text.len() / 100 + 1);
    let mut prev: Option<(f64, usize)> = None;
    let want = columns.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" or ");
    for (i, line) in text.lines().enumerate() {
        let lineno = i + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') || trimmed.starts_with('%') {
            continue;
        }
        let bad = |reason: String| CliError::Input { file: file.clone(), line: lineno, reason };
        let fields: Vec<&str> = trimmed.split(|c: char| c == ',' || c.is_ascii_whitespace()).filter(|s| !s.is_empty()).collect();
        if !columns.contains(&fields.len()) {
            return Err(bad(format!("{what}: expected {want} columns, got {}", fields.len())));
        }
        let mut v = Vec::with_capacity(fields.len());
        for (k, f) in fields.iter().enumerate() {
            let x: f64 = f.parse().map_err(|_| bad(format!("{what}: column {}: '{f}' is not a number", k + 1)))?;
            if !x.is_finite() {
                return Err(bad(format!("{what}: column {}: {f} is not finite", k + 1)));
            }
            v.push(x);
        }
        let t = if week_sow { v[0] * SECONDS_PER_WEEK + v[1] } else { v[time_col] };
        if let Some((pt, pl)) = prev {
            if t <= pt {
                return Err(bad(format!("{what}: time {} s is not after the previous line's (line {pl})", if week_sow { v[1] } else { t })));
            }
        }
        prev = Some((t, lineno));
        out.push((lineno, v));
    }
    if out.is_empty() {
        return Err(CliError::InputFile { file, reason: format!("{what}: no data lines") });
    }
    Ok(out)
}

/// Read an IMU file with `columns` columns per line (7, or KF-GINS's
/// `imudatalen`; only the first 7 are used).
pub fn read_imu(path: &Path, columns: usize) -> Result<Vec<(usize, ImuLine)>, CliError> {
    let rows = read_table(path, "IMU file", &[columns.max(7)], 0, false)?;
    Ok(rows
        .into_iter()
        .map(|(l, v)| (l, ImuLine { t_s: v[0], dtheta_b: Vector3::new(v[1], v[2], v[3]), dvel_b: Vector3::new(v[4], v[5], v[6]) }))
        .collect())
}

/// Read a GNSS file (7 or 13 columns). Latitude must be within +-90 deg and
/// the stds positive.
pub fn read_gnss(path: &Path) -> Result<Vec<(usize, GnssLine)>, CliError> {
    let file = path.display().to_string();
    let rows = read_table(path, "GNSS file", &[7, 13], 0, false)?;
    let mut out = Vec::with_capacity(rows.len());
    for (l, v) in rows {
        let s = if v.len() == 7 { 4 } else { 7 };
        let std_ned = Vector3::new(v[s], v[s + 1], v[s + 2]);
        if v[1].abs() > 90.0 {
            return Err(CliError::Input { file, line: l, reason: format!("GNSS file: latitude {} deg outside [-90, 90]", v[1]) });
        }
        if std_ned.iter().any(|x| *x <= 0.0) {
            return Err(CliError::Input { file, line: l, reason: format!("GNSS file: standard deviations must be > 0, got {} {} {}", std_ned.x, std_ned.y, std_ned.z) });
        }
        let vel = if v.len() == 13 {
            let sv = Vector3::new(v[10], v[11], v[12]);
            if sv.iter().any(|x| *x <= 0.0) {
                return Err(CliError::Input { file, line: l, reason: format!("GNSS file: velocity standard deviations must be > 0, got {} {} {}", sv.x, sv.y, sv.z) });
            }
            Some((Vector3::new(v[4], v[5], v[6]), sv))
        } else {
            None
        };
        out.push((l, GnssLine { t_s: v[0], pos: Geodetic::from_deg(v[1], v[2], v[3]), std_ned, vel }));
    }
    Ok(out)
}

/// Read a nav file (truth or result, 11 columns).
pub fn read_nav(path: &Path) -> Result<Vec<(usize, NavLine)>, CliError> {
    let file = path.display().to_string();
    let rows = read_table(path, "nav file", &[11], 1, true)?;
    let mut out = Vec::with_capacity(rows.len());
    for (l, v) in rows {
        if v[0] < 0.0 || v[0].fract() != 0.0 || v[0] > u32::MAX as f64 {
            return Err(CliError::Input { file, line: l, reason: format!("nav file: week {} is not a whole non-negative number", v[0]) });
        }
        if v[2].abs() > 90.0 {
            return Err(CliError::Input { file, line: l, reason: format!("nav file: latitude {} deg outside [-90, 90]", v[2]) });
        }
        out.push((
            l,
            NavLine {
                week: v[0] as u32,
                sow: v[1],
                pos: Geodetic::from_deg(v[2], v[3], v[4]),
                v_ned: Vector3::new(v[5], v[6], v[7]),
                rpy: Vector3::new(v[8].to_radians(), v[9].to_radians(), v[10].to_radians()),
            },
        ));
    }
    Ok(out)
}

// ---------------------------------------------------------------- options

/// A scalar (same on every axis) or a list.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum Num3 {
    One(f64),
    Many(Vec<f64>),
}

#[derive(Debug, Clone, Deserialize, Default)]
struct ImuNoiseFile {
    arw: Option<Num3>,
    vrw: Option<Num3>,
    gbstd: Option<Num3>,
    abstd: Option<Num3>,
    gsstd: Option<Num3>,
    asstd: Option<Num3>,
    corrtime: Option<f64>,
    #[serde(flatten)]
    other: BTreeMap<String, serde_yaml_ng::Value>,
}

#[derive(Debug, Clone, Deserialize, Default)]
struct OptionsFile {
    imupath: Option<String>,
    gnsspath: Option<String>,
    truthpath: Option<String>,
    outputpath: Option<String>,
    imudatalen: Option<f64>,
    imudatarate: Option<f64>,
    starttime: Option<f64>,
    endtime: Option<f64>,
    gnssweek: Option<f64>,
    initpos: Option<Num3>,
    initvel: Option<Num3>,
    initatt: Option<Num3>,
    initgyrbias: Option<Num3>,
    initaccbias: Option<Num3>,
    initgyrscale: Option<Num3>,
    initaccscale: Option<Num3>,
    initposstd: Option<Num3>,
    initvelstd: Option<Num3>,
    initattstd: Option<Num3>,
    initbgstd: Option<Num3>,
    initbastd: Option<Num3>,
    initsgstd: Option<Num3>,
    initsastd: Option<Num3>,
    gbcorrtime: Option<f64>,
    abcorrtime: Option<f64>,
    gscorrtime: Option<f64>,
    ascorrtime: Option<f64>,
    imunoise: Option<ImuNoiseFile>,
    antlever: Option<Num3>,
    #[serde(flatten)]
    other: BTreeMap<String, serde_yaml_ng::Value>,
}

/// The options of a replay, SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    pub imu_path: Option<PathBuf>,
    pub gnss_path: Option<PathBuf>,
    pub truth_path: Option<PathBuf>,
    /// Columns of the IMU file (only the first 7 are used).
    pub imu_columns: usize,
    /// Nominal IMU rate [Hz] (the first interval's length and large gaps, as KF-GINS).
    pub imu_rate_hz: f64,
    /// First IMU time processed [s of week]; the filter starts at the first
    /// IMU line at or after it.
    pub start_s: f64,
    /// Last IMU time processed; `None` = to the end of the file.
    pub end_s: Option<f64>,
    /// Week written to the result file.
    pub week: u32,
    /// Initial state at the start.
    pub init_pos: Geodetic,
    pub init_v_ned: Vector3<f64>,
    /// Roll, pitch, yaw [rad].
    pub init_rpy: Vector3<f64>,
    pub init_pos_std_ned: Vector3<f64>,
    pub init_vel_std_ned: Vector3<f64>,
    /// Initial attitude-error std about N, E, D [rad] (KF-GINS's roll, pitch, yaw std).
    pub init_att_std: Vector3<f64>,
    /// The filter's IMU model (densities, Gauss-Markov biases and scale factors).
    pub imu: FilterImuSpec,
    /// Initial IMU-error estimates (`initgyrbias` ..., SI).
    pub init_imu_errors: ImuErrors,
    /// The scale-factor std keys the file gives explicitly with a non-zero
    /// value (`initsgstd`, `initsastd`): a 15-state filter cannot honour them.
    pub scale_std_keys: Vec<&'static str>,
    /// Antenna position in the body frame, FRD [m].
    pub lever_arm_b: Vector3<f64>,
}

/// An options file and the warnings its reading produced.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedOptions {
    pub options: Options,
    pub warnings: Vec<String>,
}

/// Line (1-based) of `key:` in the YAML text, for error messages.
fn key_line(text: &str, key: &str) -> Option<usize> {
    text.lines().position(|l| {
        let t = l.trim_start();
        t.strip_prefix(key).is_some_and(|r| r.trim_start().starts_with(':'))
    })
    .map(|i| i + 1)
}

impl Options {
    /// Read an options file. Relative paths inside are taken from the
    /// options file's directory when the file exists there, else from the
    /// working directory (as KF-GINS does).
    pub fn load(path: &Path) -> Result<LoadedOptions, CliError> {
        let text = std::fs::read_to_string(path).map_err(|e| CliError::read(path, e))?;
        let mut lo = Self::parse(&text, &path.display().to_string())?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let o = &mut lo.options;
        for p in [&mut o.imu_path, &mut o.gnss_path, &mut o.truth_path].into_iter().flatten() {
            if p.is_relative() && base.join(&*p).exists() {
                *p = base.join(&*p);
            }
        }
        Ok(lo)
    }

    /// Parse the text of an options file named `file` (for messages).
    pub fn parse(text: &str, file: &str) -> Result<LoadedOptions, CliError> {
        let raw: OptionsFile = serde_yaml_ng::from_str(text).map_err(|e| match e.location() {
            Some(loc) => CliError::Input { file: file.into(), line: loc.line(), reason: format!("options: {e}") },
            None => CliError::InputFile { file: file.into(), reason: format!("options: {e}") },
        })?;
        Self::from_file_values(raw, text, file)
    }

    fn from_file_values(raw: OptionsFile, text: &str, file: &str) -> Result<LoadedOptions, CliError> {
        let mut warnings = Vec::new();
        let err = |key: &str, reason: String| match key_line(text, key) {
            Some(line) => CliError::Input { file: file.into(), line, reason: format!("{key}: {reason}") },
            None => CliError::InputFile { file: file.into(), reason: format!("{key}: {reason}") },
        };
        let v3 = |key: &str, v: &Option<Num3>, required: bool, default: [f64; 3]| -> Result<[f64; 3], CliError> {
            let a = match v {
                None if required => return Err(err(key, "missing (3 values)".into())),
                None => default,
                Some(Num3::One(x)) => [*x; 3],
                Some(Num3::Many(xs)) if xs.len() == 3 => [xs[0], xs[1], xs[2]],
                Some(Num3::Many(xs)) => return Err(err(key, format!("expected 3 values, got {}", xs.len()))),
            };
            if a.iter().any(|x| !x.is_finite()) {
                return Err(err(key, format!("values must be finite, got {a:?}")));
            }
            Ok(a)
        };
        let nonneg = |key: &str, a: [f64; 3]| -> Result<[f64; 3], CliError> {
            if a.iter().any(|x| *x < 0.0) {
                return Err(err(key, format!("values must be >= 0, got {a:?}")));
            }
            Ok(a)
        };
        for k in raw.other.keys() {
            warnings.push(format!("{file}: unknown key '{k}' ignored"));
        }
        let rate = raw.imudatarate.ok_or_else(|| err("imudatarate", "missing (IMU rate in Hz)".into()))?;
        if !(rate.is_finite() && rate > 0.0 && rate <= 1e6) {
            return Err(err("imudatarate", format!("{rate} Hz: must be in (0, 1e6]")));
        }
        let imu_columns = match raw.imudatalen {
            None => 7,
            Some(n) if n.fract() == 0.0 && (7.0..=64.0).contains(&n) => n as usize,
            Some(n) => return Err(err("imudatalen", format!("{n}: must be a whole number in [7, 64]"))),
        };
        let start_s = raw.starttime.unwrap_or(f64::NEG_INFINITY);
        if start_s.is_nan() {
            return Err(err("starttime", "not a number".into()));
        }
        let end_s = match raw.endtime {
            Some(e) if e < 0.0 => None,
            Some(e) if e.is_finite() && e >= start_s => Some(e),
            Some(e) => return Err(err("endtime", format!("{e}: must be -1 (to the end) or >= starttime"))),
            None => None,
        };
        let week = match raw.gnssweek {
            None => 0,
            Some(w) if w >= 0.0 && w.fract() == 0.0 && w <= u32::MAX as f64 => w as u32,
            Some(w) => return Err(err("gnssweek", format!("{w}: must be a whole number >= 0"))),
        };
        let pos = v3("initpos", &raw.initpos, true, [0.0; 3])?;
        if pos[0].abs() > 90.0 {
            return Err(err("initpos", format!("latitude {} deg outside [-90, 90]", pos[0])));
        }
        let vel = v3("initvel", &raw.initvel, true, [0.0; 3])?;
        let att = v3("initatt", &raw.initatt, true, [0.0; 3])?;
        let ib = v3("initgyrbias", &raw.initgyrbias, false, [0.0; 3])?;
        let ia = v3("initaccbias", &raw.initaccbias, false, [0.0; 3])?;
        let is_g = v3("initgyrscale", &raw.initgyrscale, false, [0.0; 3])?;
        let is_a = v3("initaccscale", &raw.initaccscale, false, [0.0; 3])?;
        for (key, s) in [("initgyrscale", is_g), ("initaccscale", is_a)] {
            if s.iter().any(|x| x.abs() >= 5e5) {
                return Err(err(key, format!("{s:?} ppm: must be within +-500000 ppm (+-50 %)")));
            }
        }
        let init_imu_errors = ImuErrors {
            gyro_bias: Vector3::from(ib.map(units::deg_per_h_to_rad_per_s)),
            accel_bias: Vector3::from(ia.map(mgal_to_m_per_s2)),
            gyro_scale: Vector3::from(is_g.map(units::ppm_to_fraction)),
            accel_scale: Vector3::from(is_a.map(units::ppm_to_fraction)),
        };
        if init_imu_errors.gyro_bias.iter().any(|x| x.abs() > 1.0) || init_imu_errors.accel_bias.iter().any(|x| x.abs() > 10.0) {
            return Err(err(if init_imu_errors.gyro_bias.iter().any(|x| x.abs() > 1.0) { "initgyrbias" } else { "initaccbias" }, "beyond 1 rad/s (206265 deg/h) or 10 m/s^2 (1e6 mGal)".into()));
        }
        let pstd = nonneg("initposstd", v3("initposstd", &raw.initposstd, true, [0.0; 3])?)?;
        let vstd = nonneg("initvelstd", v3("initvelstd", &raw.initvelstd, true, [0.0; 3])?)?;
        let astd = nonneg("initattstd", v3("initattstd", &raw.initattstd, true, [0.0; 3])?)?;
        let noise = raw.imunoise.clone().ok_or_else(|| err("imunoise", "missing (arw, vrw, gbstd, abstd, gsstd, asstd, corrtime)".into()))?;
        for k in noise.other.keys() {
            warnings.push(format!("{file}: unknown key 'imunoise.{k}' ignored"));
        }
        let req = |key: &str, v: &Option<Num3>| -> Result<[f64; 3], CliError> { nonneg(key, v3(key, v, true, [0.0; 3])?) };
        let arw = req("arw", &noise.arw)?;
        let vrw = req("vrw", &noise.vrw)?;
        let gbstd = req("gbstd", &noise.gbstd)?;
        let abstd = req("abstd", &noise.abstd)?;
        let gsstd = req("gsstd", &noise.gsstd)?;
        let asstd = req("asstd", &noise.asstd)?;
        let corr = noise.corrtime.ok_or_else(|| err("corrtime", "missing (correlation time in hours)".into()))?;
        let corr_of = |key: &str, v: Option<f64>| -> Result<f64, CliError> {
            let c = v.unwrap_or(corr);
            if !(c.is_finite() && c >= 0.0) {
                return Err(err(key, format!("{c} h: must be >= 0")));
            }
            Ok(h_to_s(c))
        };
        let tau_gb = corr_of("corrtime", None)?;
        let tau_gb = if raw.gbcorrtime.is_some() { corr_of("gbcorrtime", raw.gbcorrtime)? } else { tau_gb };
        let tau_ab = corr_of("abcorrtime", raw.abcorrtime)?;
        let tau_gs = corr_of("gscorrtime", raw.gscorrtime)?;
        let tau_as = corr_of("ascorrtime", raw.ascorrtime)?;
        let bgstd0 = nonneg("initbgstd", v3("initbgstd", &raw.initbgstd, false, gbstd)?)?;
        let bastd0 = nonneg("initbastd", v3("initbastd", &raw.initbastd, false, abstd)?)?;
        let sgstd0 = nonneg("initsgstd", v3("initsgstd", &raw.initsgstd, false, gsstd)?)?;
        let sastd0 = nonneg("initsastd", v3("initsastd", &raw.initsastd, false, asstd)?)?;
        let lever = v3("antlever", &raw.antlever, true, [0.0; 3])?;
        let map = |a: [f64; 3], f: fn(f64) -> f64| a.map(f);
        // A correlation time of 0 is a random constant: no Gauss-Markov sigma.
        let gm = |a: [f64; 3], f: fn(f64) -> f64, tau: f64| if tau > 0.0 { a.map(f) } else { [0.0; 3] };
        let scale_std_keys: Vec<&'static str> = [("initsgstd", &raw.initsgstd), ("initsastd", &raw.initsastd)]
            .into_iter()
            .filter(|(_, v)| match v {
                Some(Num3::One(x)) => *x != 0.0,
                Some(Num3::Many(xs)) => xs.iter().any(|x| *x != 0.0),
                None => false,
            })
            .map(|(k, _)| k)
            .collect();
        let imu = FilterImuSpec {
            bias_model: BiasModel::ConstantPlusGm,
            gyro_noise_density: map(arw, units::deg_per_sqrt_h_to_rad_per_s_per_sqrt_hz),
            accel_noise_density: map(vrw, units::m_per_s_per_sqrt_h_to_m_per_s2_per_sqrt_hz),
            gyro_bias_init_std: map(bgstd0, units::deg_per_h_to_rad_per_s),
            gyro_bias_gm_std: gm(gbstd, units::deg_per_h_to_rad_per_s, tau_gb),
            gyro_bias_tau_s: [tau_gb; 3],
            accel_bias_init_std: map(bastd0, mgal_to_m_per_s2),
            accel_bias_gm_std: gm(abstd, mgal_to_m_per_s2, tau_ab),
            accel_bias_tau_s: [tau_ab; 3],
            gyro_scale_init_std: map(sgstd0, units::ppm_to_fraction),
            gyro_scale_gm_std: gm(gsstd, units::ppm_to_fraction, tau_gs),
            gyro_scale_tau_s: [tau_gs; 3],
            accel_scale_init_std: map(sastd0, units::ppm_to_fraction),
            accel_scale_gm_std: gm(asstd, units::ppm_to_fraction, tau_as),
            accel_scale_tau_s: [tau_as; 3],
        };
        let mut errs = Vec::new();
        imu.validate(&mut errs);
        if !errs.is_empty() {
            return Err(err("imunoise", errs.join("; ")));
        }
        let path = |p: &Option<String>| p.as_ref().filter(|s| !s.is_empty()).map(PathBuf::from);
        // `outputpath` is accepted and ignored: results go to `--out`.
        let _ = raw.outputpath;
        let options = Options {
            imu_path: path(&raw.imupath),
            gnss_path: path(&raw.gnsspath),
            truth_path: path(&raw.truthpath),
            imu_columns,
            imu_rate_hz: rate,
            start_s,
            end_s,
            week,
            init_pos: Geodetic::from_deg(pos[0], pos[1], pos[2]),
            init_v_ned: Vector3::from(vel),
            init_rpy: Vector3::from(att.map(f64::to_radians)),
            init_pos_std_ned: Vector3::from(pstd),
            init_vel_std_ned: Vector3::from(vstd),
            init_att_std: Vector3::from(astd.map(f64::to_radians)),
            imu,
            init_imu_errors,
            scale_std_keys,
            lever_arm_b: Vector3::from(lever),
        };
        Ok(LoadedOptions { options, warnings })
    }

    /// The options file text (KF-GINS layout and units, comments with the
    /// units; numbers in the shortest form that reads back to the same f64).
    /// `header` lines go first as comments.
    pub fn to_yaml(&self, header: &[String]) -> String {
        let n = |x: f64| -> String {
            // Display never uses an exponent and round-trips exactly.
            let s = format!("{}", x + 0.0);
            if s.contains('.') || s.contains("inf") || s.contains("NaN") { s } else { format!("{s}.0") }
        };
        let v = |a: [f64; 3]| format!("[ {}, {}, {} ]", n(a[0]), n(a[1]), n(a[2]));
        let s = &self.imu;
        let conv = |a: [f64; 3], f: fn(f64) -> f64| v(a.map(f));
        let path = |p: &Option<PathBuf>| p.as_ref().map_or_else(|| "\"\"".to_string(), |p| format!("\"{}\"", p.display()));
        // One correlation time per error; `corrtime` is the gyro bias's.
        let tau_h = |t: &[f64; 3]| s_to_h(t[0]);
        let (tgb, tab, tgs, tas) = (tau_h(&s.gyro_bias_tau_s), tau_h(&s.accel_bias_tau_s), tau_h(&s.gyro_scale_tau_s), tau_h(&s.accel_scale_tau_s));
        // KF-GINS's noise block gives the Gauss-Markov sigma; for a random
        // constant (tau 0) it holds the initial std instead.
        let gm_or_init = |gm: &[f64; 3], init: &[f64; 3], tau: &[f64; 3]| if tau[0] > 0.0 { *gm } else { *init };
        let mut o = String::new();
        for h in header {
            let _ = writeln!(o, "# {h}");
        }
        let _ = writeln!(o, "imupath: {}", path(&self.imu_path));
        let _ = writeln!(o, "gnsspath: {}", path(&self.gnss_path));
        let _ = writeln!(o, "outputpath: \".\"");
        let _ = writeln!(o, "imudatalen: {}", self.imu_columns);
        let rate = if self.imu_rate_hz.fract() == 0.0 { format!("{}", self.imu_rate_hz as u64) } else { n(self.imu_rate_hz) };
        let _ = writeln!(o, "imudatarate: {rate}   # [Hz]");
        let _ = writeln!(o, "starttime: {}   # [s of week]", n(self.start_s));
        let _ = writeln!(o, "endtime: {}", self.end_s.map_or_else(|| "-1".into(), n));
        let _ = writeln!(o, "initpos: [ {}, {}, {} ]   # latitude, longitude [deg], height [m]", n(self.init_pos.lat_rad.to_degrees()), n(self.init_pos.lon_rad.to_degrees()), n(self.init_pos.h_m));
        let _ = writeln!(o, "initvel: {}   # north, east, down [m/s]", v(self.init_v_ned.into()));
        let _ = writeln!(o, "initatt: {}   # roll, pitch, yaw (Z-Y-X) [deg]", v(self.init_rpy.map(f64::to_degrees).into()));
        let e = &self.init_imu_errors;
        let _ = writeln!(o, "initgyrbias: {}   # [deg/h]", conv(e.gyro_bias.into(), units::rad_per_s_to_deg_per_h));
        let _ = writeln!(o, "initaccbias: {}   # [mGal]", conv(e.accel_bias.into(), m_per_s2_to_mgal));
        let _ = writeln!(o, "initgyrscale: {}  # [ppm]", conv(e.gyro_scale.into(), |x| x * 1e6));
        let _ = writeln!(o, "initaccscale: {}  # [ppm]", conv(e.accel_scale.into(), |x| x * 1e6));
        let _ = writeln!(o, "initposstd: {}   # north, east, down [m]", v(self.init_pos_std_ned.into()));
        let _ = writeln!(o, "initvelstd: {}   # [m/s]", v(self.init_vel_std_ned.into()));
        let _ = writeln!(o, "initattstd: {}   # roll, pitch, yaw [deg]", v(self.init_att_std.map(f64::to_degrees).into()));
        let _ = writeln!(o, "initbgstd: {}   # [deg/h]", conv(s.gyro_bias_init_std, units::rad_per_s_to_deg_per_h));
        let _ = writeln!(o, "initbastd: {}   # [mGal]", conv(s.accel_bias_init_std, m_per_s2_to_mgal));
        let _ = writeln!(o, "initsgstd: {}   # [ppm]", conv(s.gyro_scale_init_std, |x| x * 1e6));
        let _ = writeln!(o, "initsastd: {}   # [ppm]", conv(s.accel_scale_init_std, |x| x * 1e6));
        let _ = writeln!(o, "imunoise:");
        let _ = writeln!(o, "  arw: {}   # [deg/sqrt(h)]", conv(s.gyro_noise_density, units::rad_per_s_per_sqrt_hz_to_deg_per_sqrt_h));
        let _ = writeln!(o, "  vrw: {}   # [m/s/sqrt(h)]", conv(s.accel_noise_density, units::m_per_s2_per_sqrt_hz_to_m_per_s_per_sqrt_h));
        let _ = writeln!(o, "  gbstd: {}   # [deg/h]", conv(gm_or_init(&s.gyro_bias_gm_std, &s.gyro_bias_init_std, &s.gyro_bias_tau_s), units::rad_per_s_to_deg_per_h));
        let _ = writeln!(o, "  abstd: {}   # [mGal]", conv(gm_or_init(&s.accel_bias_gm_std, &s.accel_bias_init_std, &s.accel_bias_tau_s), m_per_s2_to_mgal));
        let _ = writeln!(o, "  gsstd: {}   # [ppm]", conv(gm_or_init(&s.gyro_scale_gm_std, &s.gyro_scale_init_std, &s.gyro_scale_tau_s), |x| x * 1e6));
        let _ = writeln!(o, "  asstd: {}   # [ppm]", conv(gm_or_init(&s.accel_scale_gm_std, &s.accel_scale_init_std, &s.accel_scale_tau_s), |x| x * 1e6));
        let _ = writeln!(o, "  corrtime: {}   # [h]", n(tgb));
        let _ = writeln!(o, "antlever: {}   # forward, right, down [m]", v(self.lever_arm_b.into()));
        let _ = writeln!(o, "# extensions of ins_gps_sim (KF-GINS ignores them):");
        let _ = writeln!(o, "truthpath: {}", path(&self.truth_path));
        let _ = writeln!(o, "gnssweek: {}", self.week);
        let _ = writeln!(o, "# correlation time per error [h]; 0 = random constant (std = the init std)");
        let _ = writeln!(o, "gbcorrtime: {}", n(tgb));
        let _ = writeln!(o, "abcorrtime: {}", n(tab));
        let _ = writeln!(o, "gscorrtime: {}", n(tgs));
        let _ = writeln!(o, "ascorrtime: {}", n(tas));
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> Options {
        let imu = FilterImuSpec { gyro_bias_init_std: [1e-5, 2e-5, 3e-5], accel_scale_tau_s: [0.0; 3], accel_scale_gm_std: [0.0; 3], ..FilterImuSpec::default() };
        Options {
            imu_path: Some("imu.txt".into()),
            gnss_path: Some("gnss.txt".into()),
            truth_path: Some("truth.nav".into()),
            imu_columns: 7,
            imu_rate_hz: 250.0,
            start_s: 1234.5,
            end_s: None,
            week: 2300,
            init_pos: Geodetic::from_deg(47.397742, 8.545594, 488.123),
            init_v_ned: Vector3::new(1.0, -2.5, 0.125),
            init_rpy: Vector3::new(0.01, -0.02, 2.9),
            init_pos_std_ned: Vector3::new(0.05, 0.05, 0.1),
            init_vel_std_ned: Vector3::new(0.02, 0.02, 0.02),
            init_att_std: Vector3::new(1e-3, 1e-3, 5e-3),
            imu,
            init_imu_errors: ImuErrors { gyro_bias: Vector3::new(1e-4, -2e-4, 3e-4), accel_bias: Vector3::new(0.01, 0.0, -0.02), gyro_scale: Vector3::new(1e-3, 0.0, 0.0), accel_scale: Vector3::new(0.0, -5e-4, 0.0) },
            scale_std_keys: vec!["initsgstd", "initsastd"],
            lever_arm_b: Vector3::new(0.1, -0.2, -0.3),
        }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    #[test]
    fn options_round_trip() {
        let o = opts();
        let text = o.to_yaml(&["test".into()]);
        let back = Options::parse(&text, "t.yaml").unwrap();
        assert!(back.warnings.is_empty(), "{:?}", back.warnings);
        let b = back.options;
        assert_eq!((b.imu_rate_hz, b.start_s, b.end_s, b.week, b.imu_columns), (250.0, 1234.5, None, 2300, 7));
        assert_eq!(b.imu_path, o.imu_path);
        // Unit conversions there and back: equal to a few ulp.
        let close = |x: f64, y: f64| x == y || rel(x, y) < 1e-14;
        assert!(close(b.init_pos.lat_rad, o.init_pos.lat_rad) && close(b.init_pos.h_m, o.init_pos.h_m));
        assert!(close(b.init_rpy.z, o.init_rpy.z) && close(b.init_att_std.z, o.init_att_std.z));
        for (x, y) in [
            (b.imu.gyro_noise_density, o.imu.gyro_noise_density),
            (b.imu.accel_noise_density, o.imu.accel_noise_density),
            (b.imu.gyro_bias_gm_std, o.imu.gyro_bias_gm_std),
            (b.imu.gyro_bias_init_std, o.imu.gyro_bias_init_std),
            (b.imu.accel_bias_gm_std, o.imu.accel_bias_gm_std),
            (b.imu.gyro_bias_tau_s, o.imu.gyro_bias_tau_s),
            (b.imu.accel_scale_init_std, o.imu.accel_scale_init_std),
            (b.imu.accel_scale_gm_std, o.imu.accel_scale_gm_std),
            (b.imu.accel_scale_tau_s, o.imu.accel_scale_tau_s),
        ] {
            for k in 0..3 {
                assert!(close(x[k], y[k]), "{x:?} vs {y:?}");
            }
        }
        assert_eq!(b.lever_arm_b, o.lever_arm_b);
        for (x, y) in [
            (b.init_imu_errors.gyro_bias, o.init_imu_errors.gyro_bias),
            (b.init_imu_errors.accel_bias, o.init_imu_errors.accel_bias),
            (b.init_imu_errors.gyro_scale, o.init_imu_errors.gyro_scale),
            (b.init_imu_errors.accel_scale, o.init_imu_errors.accel_scale),
        ] {
            for k in 0..3 {
                assert!(close(x[k], y[k]), "{x:?} vs {y:?}");
            }
        }
        assert_eq!(b.imu.bias_model, BiasModel::ConstantPlusGm, "KF-GINS options mean constant + Gauss-Markov");
    }

    #[test]
    fn reads_kf_gins_own_options() {
        // The key set and units of KF-GINS's dataset/kf-gins.yaml (values illustrative).
        let text = [
            "imupath: \"./dataset/imu.txt\"",
            "gnsspath: \"./dataset/gnss.txt\"",
            "outputpath: \"./dataset\"",
            "imudatalen: 7",
            "imudatarate: 200",
            "starttime: 456300",
            "endtime: -1",
            "initpos: [ 30.4447873701, 114.4718632047, 20.899 ]",
            "initvel: [ 0.0, 0.0, 0.0 ]",
            "initatt: [ 0.85, -2.03, 185.7 ]",
            "initgyrbias: [ 0, 0, 0 ]    # [deg/h]",
            "initaccbias: [ 0, 0, 0 ]",
            "initgyrscale: [ 0, 0, 0 ]",
            "initaccscale: [ 0, 0, 0 ]",
            "initposstd: [ 0.005, 0.004, 0.008 ]",
            "initvelstd: [ 0.003, 0.004, 0.004 ]",
            "initattstd: [ 0.003, 0.003, 0.023 ]",
            "#initbgstd: [ 1, 1, 1 ]",
            "imunoise:",
            "  arw: [0.003, 0.003, 0.003]",
            "  vrw: [0.03, 0.03, 0.03]",
            "  gbstd: [0.027, 0.027, 0.027]",
            "  abstd: [15.0, 15.0, 15.0]",
            "  gsstd: [300.0, 300.0, 300.0]",
            "  asstd: [300.0, 300.0, 300.0]",
            "  corrtime: 4.0",
            "antlever:  [ 0.136, -0.301, -0.184 ]",
        ]
        .join("\n");
        let lo = Options::parse(&text, "kf-gins.yaml").unwrap();
        let o = lo.options;
        assert_eq!(o.imu_rate_hz, 200.0);
        assert_eq!(o.start_s, 456300.0);
        assert!((o.imu.gyro_noise_density[0] - 0.003_f64.to_radians() / 60.0).abs() < 1e-18);
        assert!((o.imu.accel_noise_density[1] - 0.03 / 60.0).abs() < 1e-18);
        assert!((o.imu.gyro_bias_gm_std[2] - 0.027_f64.to_radians() / 3600.0).abs() < 1e-18);
        assert!((o.imu.accel_bias_init_std[0] - 15e-5).abs() < 1e-18, "init std defaults to the noise block's");
        assert_eq!(o.imu.gyro_bias_tau_s, [4.0 * 3600.0; 3]);
        assert!((o.init_rpy.z - 185.7_f64.to_radians()).abs() < 1e-15);
        assert_eq!(o.lever_arm_b, Vector3::new(0.136, -0.301, -0.184));
        assert!(lo.warnings.is_empty(), "{:?}", lo.warnings);
    }

    #[test]
    fn option_errors_name_file_line_and_key() {
        let good = opts().to_yaml(&[]);
        let cases = [
            (good.replace("initvel: [ 1.0, -2.5, 0.125 ]", "initvel: [ 1.0, -2.5 ]"), "initvel: expected 3 values, got 2"),
            (good.replace("imudatarate: 250", "imudatarate: -5"), "imudatarate: -5 Hz"),
            (good.replace("initposstd: [ 0.05, 0.05, 0.1 ]", "initposstd: [ 0.05, -0.05, 0.1 ]"), "initposstd: values must be >= 0"),
            (good.replace("  corrtime:", "  corrtimes:"), "corrtime: missing"),
            (good.replace("initatt:", "initatt: [1, 2\nx:"), "t.yaml:"),
        ];
        for (text, want) in cases {
            let e = Options::parse(&text, "t.yaml").unwrap_err().to_string();
            assert!(e.contains(want), "want '{want}' in: {e}");
            assert!(e.starts_with("t.yaml:"), "{e}");
        }
        let e = Options::parse(&good.replace("initvel: [ 1.0, -2.5, 0.125 ]", "initvel: [ 1.0, -2.5 ]"), "t.yaml").unwrap_err().to_string();
        let line = good.lines().position(|l| l.starts_with("initvel")).unwrap() + 1;
        assert!(e.starts_with(&format!("t.yaml:{line}: ")), "{e}");
        let w = Options::parse(&format!("{good}colour: blue\n"), "t.yaml").unwrap();
        assert!(w.warnings.iter().any(|x| x.contains("unknown key 'colour'")));
    }

    #[test]
    fn gps_time() {
        let g = GpsEpoch { week0: 2300, sow0: 604_790.0 };
        assert_eq!(g.week_sow(5.0), (2300, 604_795.0));
        assert_eq!(g.week_sow(15.0), (2301, 5.0));
        assert_eq!(GpsEpoch::default().week_sow(12.25), (2300, 12.25));
    }
}
