//! What every offline command shares: the configuration options (the same
//! presets, SDF and params files as the node), the output directory, the
//! error type, and a deterministic parallel map.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::config::args::{build_config, parse_scalar, LaunchArgs};
use crate::config::file::{load_params_file, NodeId};
use crate::config::params::ParamValue;
use crate::config::{ConfigError, JamMode, JamWindow, SimConfig};

/// Why a command failed. Every variant names what was wrong and where.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A configuration source (preset, SDF, params file, `-p`) was rejected.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A data file with a problem at a line (1-based).
    #[error("{file}:{line}: {reason}")]
    Input { file: String, line: usize, reason: String },
    /// A data file with a problem that is not at one line.
    #[error("{file}: {reason}")]
    InputFile { file: String, reason: String },
    /// A file or directory that cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// A command-line value out of range.
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// The simulator rejected the configuration.
    #[error("simulation: {0}")]
    Sim(#[from] crate::sim::engine::SimError),
    /// Something failed while running (a model error, a non-finite result).
    #[error("{0}")]
    Run(String),
    /// Stopped by Ctrl-C.
    #[error("interrupted")]
    Interrupted,
}

impl CliError {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        CliError::Io { path: path.display().to_string(), source }
    }

    /// An input file that cannot be read (missing, unreadable): bad input,
    /// exit code 2, naming the file.
    pub fn read(path: &Path, source: std::io::Error) -> Self {
        CliError::InputFile { file: path.display().to_string(), reason: format!("cannot read: {source}") }
    }

    /// Process exit code: 2 for bad input or usage, 130 for Ctrl-C, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Config(_) | CliError::Input { .. } | CliError::InputFile { .. } | CliError::Usage(_) => 2,
            CliError::Interrupted => 130,
            _ => 1,
        }
    }
}

/// Options every offline command takes: the configuration sources of the
/// node, the seed and the output directory.
///
/// Precedence as for the node (`config::args`): defaults < the command's own
/// defaults (scenario, rates) < IMU source (`--imu-preset` / `--imu-sdf`) <
/// params files in order < `-p` overrides < `--seed`.
#[derive(Args, Debug, Clone, Default)]
pub struct CommonArgs {
    /// IMU error model: a built-in preset (x500, consumer, tactical,
    /// navigation, adis16495) or the path of a preset YAML file.
    #[arg(long = "imu-preset", visible_alias = "preset", value_name = "NAME")]
    pub imu_preset: Option<String>,
    /// SDF file with a <sensor type="imu"> noise block (bare, model or world).
    #[arg(long = "imu-sdf", value_name = "FILE")]
    pub imu_sdf: Option<PathBuf>,
    /// ROS 2 params file (`ins_gps_sim: ros__parameters: {...}`), as the node
    /// reads it; may repeat, later files win.
    #[arg(long = "params-file", value_name = "FILE")]
    pub params_files: Vec<PathBuf>,
    /// Parameter override `name:=value` (as `-p` after `--ros-args`); may repeat.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub params: Vec<String>,
    /// Random seed (first seed of a multi-seed command).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory for PNG and CSV files (default ./ins_gps_sim_out/<command>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress line on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Write CSV files but no PNG.
    #[arg(long = "no-plot")]
    pub no_plot: bool,
}

impl CommonArgs {
    /// The output directory (created).
    pub fn out_dir(&self, command: &str) -> Result<PathBuf, CliError> {
        let dir = self.out.clone().unwrap_or_else(|| PathBuf::from("ins_gps_sim_out").join(command));
        std::fs::create_dir_all(&dir).map_err(|e| CliError::io(&dir, e))?;
        Ok(dir)
    }

    /// Whether a params file or `-p` sets `name` (read only to decide whether
    /// a command default applies; errors are reported by [`Self::config`]).
    pub fn user_sets(&self, name: &str) -> bool {
        let in_files = self.params_files.iter().any(|f| {
            load_params_file(f, &NodeId::default()).map(|entries| entries.iter().any(|e| e.name == name)).unwrap_or(false)
        });
        in_files || self.params.iter().any(|p| p.split_once(":=").is_some_and(|(n, _)| n.trim() == name))
    }

    /// The configuration: `defaults` (the command's own, lowest precedence
    /// after the built-in defaults), then the IMU source given here (or
    /// `imu_source` to force one, e.g. a drift grade), params files, `-p`,
    /// `--seed`, then `forced` (values the command must fix, highest).
    pub fn config_with(
        &self,
        defaults: &[(&str, ParamValue)],
        imu_source: Option<(&str, &str)>,
        seed: Option<u64>,
        forced: &[(&str, ParamValue)],
    ) -> Result<SimConfig, CliError> {
        let mut overrides: Vec<(String, ParamValue)> = Vec::new();
        for (n, v) in defaults {
            overrides.push(((*n).to_string(), v.clone()));
        }
        // The command's defaults must lose against the user's files, which
        // come before all overrides in config::args: drop those a file sets.
        overrides.retain(|(n, _)| !self.user_sets(n));
        match imu_source {
            Some((key, value)) => overrides.push((key.into(), ParamValue::String(value.into()))),
            None => {
                if let Some(p) = &self.imu_preset {
                    overrides.push(("imu_preset".into(), ParamValue::String(p.clone())));
                }
                if let Some(p) = &self.imu_sdf {
                    overrides.push(("imu_sdf".into(), ParamValue::String(p.display().to_string())));
                }
            }
        }
        for rule in &self.params {
            let (name, text) = rule
                .split_once(":=")
                .ok_or_else(|| CliError::Usage(format!("-p expects 'name:=value', got '{rule}'")))?;
            let v = parse_scalar(text).map_err(|reason| ConfigError::CommandLine { param: name.into(), reason })?;
            overrides.push((name.trim().to_string(), v));
        }
        if let Some(s) = seed.or(self.seed) {
            overrides.push(("seed".into(), ParamValue::Integer(s as i64)));
        }
        for (n, v) in forced {
            overrides.push(((*n).to_string(), v.clone()));
        }
        let launch = LaunchArgs { params_files: self.params_files.clone(), overrides, ..Default::default() };
        Ok(build_config(&launch)?)
    }

    /// [`Self::config_with`] with the user's IMU source and seed.
    pub fn config(&self, defaults: &[(&str, ParamValue)], forced: &[(&str, ParamValue)]) -> Result<SimConfig, CliError> {
        self.config_with(defaults, None, None, forced)
    }

    /// The first seed: `--seed`, else the seed the files set, else 1.
    pub fn base_seed(&self) -> Result<u64, CliError> {
        match self.seed {
            Some(s) => Ok(s),
            None => Ok(self.config(&[], &[])?.seed),
        }
    }
}

/// Print a line on stdout, ignoring errors (a closed pipe, `| head`, must
/// not abort a command: `println!` would panic).
pub fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

/// Print a line on stderr, ignoring errors.
pub fn warn(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// Say `wrote <path>` for each file written (stdout, pipe-safe like [`say`]).
pub fn say_wrote(files: &[PathBuf]) {
    for f in files {
        say(&format!("wrote {}", f.display()));
    }
}

/// A double parameter value.
pub fn dbl(x: f64) -> ParamValue {
    ParamValue::Double(x)
}

/// A string parameter value.
pub fn text(s: &str) -> ParamValue {
    ParamValue::String(s.into())
}

/// Check that `x` is finite and in `[lo, hi]`, naming the option.
pub fn check_range(option: &str, x: f64, lo: f64, hi: f64) -> Result<(), CliError> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(())
    } else {
        Err(CliError::Usage(format!("{option} = {x}: must be in [{lo}, {hi}]")))
    }
}

/// Parse a jamming window `START:END[:MODE]` (seconds of scenario time,
/// mode `denied` (default) or `degraded`).
pub fn parse_jam(s: &str) -> Result<JamWindow, String> {
    let parts: Vec<&str> = s.split(':').map(str::trim).collect();
    if !(2..=3).contains(&parts.len()) {
        return Err(format!("'{s}': expected START:END[:denied|degraded] in seconds"));
    }
    let num = |p: &str, what: &str| p.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("'{s}': {what} '{p}' is not a number"));
    let start_s = num(parts[0], "start")?;
    let end_s = num(parts[1], "end")?;
    if !(start_s >= 0.0 && end_s > start_s) {
        return Err(format!("'{s}': need 0 <= START < END"));
    }
    let mode = match parts.get(2).map(|m| m.to_ascii_lowercase()) {
        None => JamMode::Denied,
        Some(m) if m == "denied" => JamMode::Denied,
        Some(m) if m == "degraded" => JamMode::Degraded,
        Some(m) => return Err(format!("'{s}': mode '{m}' is not 'denied' or 'degraded'")),
    };
    Ok(JamWindow { start_s, end_s, mode })
}

/// The parameters a run command's own options force over every file and
/// `-p`: `--scenario`, `--imu-rate`, `--gps-rate` (each only when given).
pub fn run_overrides(scenario: Option<&str>, imu_rate_hz: Option<f64>, gps_rate_hz: Option<f64>) -> Vec<(&'static str, ParamValue)> {
    let mut forced = Vec::new();
    if let Some(s) = scenario {
        forced.push(("scenario", text(s)));
    }
    if let Some(r) = imu_rate_hz {
        forced.push(("imu_rate_hz", ParamValue::Double(r)));
    }
    if let Some(r) = gps_rate_hz {
        forced.push(("gps_rate_hz", ParamValue::Double(r)));
    }
    forced
}

/// Map `f` over `items` on up to `threads` threads (0 = all cores), keeping
/// the order of the results. Each item is independent (its own seed), so the
/// results do not depend on the number of threads.
pub fn par_map<T, R, F>(items: Vec<T>, threads: usize, f: F) -> Vec<R>
where
    T: Send,
    R: Send,
    F: Fn(T) -> R + Sync,
{
    let n = items.len();
    let threads = if threads == 0 { std::thread::available_parallelism().map_or(1, |p| p.get()) } else { threads };
    let threads = threads.min(n).max(1);
    if threads == 1 {
        return items.into_iter().map(f).collect();
    }
    let queue = std::sync::Mutex::new(items.into_iter().enumerate());
    let results = std::sync::Mutex::new(Vec::with_capacity(n));
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                // A poisoned lock means another worker panicked; stop taking work.
                let next = match queue.lock() {
                    Ok(mut q) => q.next(),
                    Err(_) => None,
                };
                let Some((i, item)) = next else { break };
                let r = f(item);
                if let Ok(mut v) = results.lock() {
                    v.push((i, r));
                }
            });
        }
    });
    let mut v = results.into_inner().unwrap_or_else(|p| p.into_inner());
    v.sort_by_key(|(i, _)| *i);
    v.into_iter().map(|(_, r)| r).collect()
}

/// Mean and (n-1) standard deviation; (NaN, NaN) for no data, sd 0 for one value.
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
    (m, var.sqrt())
}

/// Root mean square; NaN for no data.
pub fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn par_map_keeps_order() {
        let v: Vec<u64> = (0..50).collect();
        let r = par_map(v.clone(), 4, |x| x * x);
        assert_eq!(r, v.iter().map(|x| x * x).collect::<Vec<_>>());
        assert!(par_map(Vec::<u8>::new(), 3, |x| x).is_empty());
    }

    #[test]
    fn stats() {
        let (m, s) = mean_sd(&[1.0, 2.0, 3.0]);
        assert_eq!((m, s), (2.0, 1.0));
        assert!((rms(&[3.0, 4.0]) - (12.5f64).sqrt()).abs() < 1e-15);
        assert!(mean_sd(&[]).0.is_nan());
    }
}
