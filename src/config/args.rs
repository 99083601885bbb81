//! The command line, parsed the way ROS 2 users expect (ros2-client ignores
//! argv, so we do it), without any ROS dependency:
//!
//! ```text
//! ins_gps_sim [--params-file F] [--preset NAME] [--imu-sdf FILE] [--seed N] [--scenario S] ...
//!             [--ros-args [--params-file F] [-p name:=value] [-r __node:=name] [-r __ns:=/ns]
//!                         [-r from:=to] [--log-level L] [-e enclave] ... [--]]
//! ```
//!
//! - `--ros-args` sections may appear several times; `--` ends one.
//! - `-p` values are YAML scalars: `true`/`false`, integers, floats
//!   (`1e-4`, `.nan`), anything else a string; `-p name:=` is the empty string.
//! - Our own flags are shorthands for `-p`: `--preset` = `imu_preset`,
//!   `--imu-sdf` = `imu_sdf`, `--seed` = `seed`, `--scenario` = `scenario`;
//!   `--params-file` outside `--ros-args` is the same as inside. Both
//!   `--flag value` and `--flag=value` work.
//! - Everything else is left in [`LaunchArgs::rest`], in order, for the
//!   binary's own (clap) parser: subcommands and their options.
//!
//! **Precedence** ([`build_config`]): defaults < IMU source (`imu_preset` /
//! `imu_sdf`, whichever non-empty one is given last in this order) < params files in the
//! order given < `-p` overrides and our flags in the order given (as rcl:
//! `-p` beats any file). Seed and `imu_rate_hz` are resolved before the
//! preset is converted, so `-p imu_preset:=tactical -p imu_rate_hz:=1000`
//! converts the datasheet densities at 1000 Hz.

use std::path::PathBuf;

use serde_yaml_ng::Value;

use super::file::{self, yaml_scalar, FileParam, NodeId};
use super::params::{self, ParamValue};
use super::{ConfigError, SimConfig};

/// The parsed command line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaunchArgs {
    /// `--params-file` arguments, in order.
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value` and our shorthand flags, in order.
    pub overrides: Vec<(String, ParamValue)>,
    /// Node name and namespace after `-r __node:=` / `-r __ns:=`.
    pub node: NodeId,
    /// Other remapping rules `from:=to` (topic remaps), for the ROS adapter.
    pub remaps: Vec<(String, String)>,
    /// `--log-level` arguments as given (`debug` or `name:=debug`).
    pub log_levels: Vec<String>,
    /// `-e/--enclave`.
    pub enclave: Option<String>,
    /// Arguments that are neither ROS arguments nor our flags, in order.
    pub rest: Vec<String>,
}

const ROS_FLAGS_NO_VALUE: &[&str] = &[
    "--enable-rosout-logs",
    "--disable-rosout-logs",
    "--enable-stdout-logs",
    "--disable-stdout-logs",
    "--enable-external-lib-logs",
    "--disable-external-lib-logs",
];
const ROS_FLAGS_IGNORED_VALUE: &[&str] = &["--log-file-name", "--log-config-file"];

/// Our shorthand flags and the parameter each sets.
pub const SHORTHANDS: &[(&str, &str)] = &[("--preset", "imu_preset"), ("--imu-sdf", "imu_sdf"), ("--seed", "seed"), ("--scenario", "scenario")];

fn args_err(reason: String) -> ConfigError {
    ConfigError::Args { reason }
}

/// Parse a `-p` value as a YAML scalar.
pub fn parse_scalar(text: &str) -> Result<ParamValue, String> {
    if text.is_empty() {
        return Ok(ParamValue::String(String::new()));
    }
    let v: Value = serde_yaml_ng::from_str(text).map_err(|e| format!("'{text}' is not a YAML scalar: {e}"))?;
    yaml_scalar(&v).map_err(|e| format!("'{text}': {e}"))
}

fn split_rule<'a>(flag: &str, rule: &'a str) -> Result<(&'a str, &'a str), ConfigError> {
    rule.split_once(":=").ok_or_else(|| args_err(format!("{flag} expects 'name:=value', got '{rule}'")))
}

fn valid_node_name(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|f| f.is_ascii_alphabetic() || f == '_') && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

impl LaunchArgs {
    /// Parse the arguments **after** the program name
    /// (`std::env::args().skip(1)`).
    pub fn parse<I, S>(args: I) -> Result<Self, ConfigError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let args: Vec<String> = args.into_iter().map(Into::into).collect();
        let mut out = LaunchArgs::default();
        let mut i = 0;
        let mut in_ros = false;
        let value = |i: &mut usize, flag: &str| -> Result<String, ConfigError> {
            *i += 1;
            args.get(*i).cloned().ok_or_else(|| args_err(format!("{flag} needs a value")))
        };
        while i < args.len() {
            let a = args[i].as_str();
            if a == "--ros-args" {
                in_ros = true;
            } else if in_ros {
                match a {
                    "--" => in_ros = false,
                    "--params-file" => out.params_files.push(value(&mut i, a)?.into()),
                    "-p" | "--param" => {
                        let rule = value(&mut i, a)?;
                        let (name, text) = split_rule(a, &rule)?;
                        let v = parse_scalar(text).map_err(|reason| ConfigError::CommandLine { param: name.into(), reason })?;
                        out.overrides.push((name.into(), v));
                    }
                    "-r" | "--remap" => {
                        let rule = value(&mut i, a)?;
                        let (from, to) = split_rule(a, &rule)?;
                        // A node-specific rule "node:from:=to" applies only to that node.
                        let (target, from) = match from.split_once(':') {
                            Some((n, f)) if !f.starts_with(':') => (Some(n), f),
                            _ => (None, from),
                        };
                        if target.is_some_and(|n| n != out.node.name) {
                            // for another node: not ours
                        } else if from == "__node" || from == "__name" {
                            if !valid_node_name(to) {
                                return Err(args_err(format!("invalid node name '{to}' in -r {rule}: letters, digits and '_', not starting with a digit")));
                            }
                            out.node.name = to.into();
                        } else if from == "__ns" {
                            let ns = if to.starts_with('/') { to.to_string() } else { format!("/{to}") };
                            if ns.len() > 1 && !ns[1..].split('/').all(valid_node_name) {
                                return Err(args_err(format!("invalid namespace '{to}' in -r {rule}")));
                            }
                            out.node.namespace = ns;
                        } else {
                            out.remaps.push((from.into(), to.into()));
                        }
                    }
                    "--log-level" => out.log_levels.push(value(&mut i, a)?),
                    "-e" | "--enclave" => out.enclave = Some(value(&mut i, a)?),
                    f if ROS_FLAGS_NO_VALUE.contains(&f) => {}
                    f if ROS_FLAGS_IGNORED_VALUE.contains(&f) => {
                        value(&mut i, a)?;
                    }
                    other => return Err(args_err(format!("unknown ROS argument '{other}' after --ros-args (end the ROS arguments with --)"))),
                }
            } else {
                let (flag, inline) = match a.split_once('=') {
                    Some((f, v)) if f.starts_with("--") => (f, Some(v.to_string())),
                    _ => (a, None),
                };
                let take = |i: &mut usize| -> Result<String, ConfigError> { inline.clone().map_or_else(|| value(i, flag), Ok) };
                if flag == "--params-file" {
                    out.params_files.push(take(&mut i)?.into());
                } else if let Some((_, param)) = SHORTHANDS.iter().find(|(f, _)| *f == flag) {
                    let text = take(&mut i)?;
                    let v = if *param == "seed" {
                        parse_scalar(&text).map_err(|reason| ConfigError::CommandLine { param: (*param).into(), reason })?
                    } else {
                        ParamValue::String(text)
                    };
                    out.overrides.push(((*param).into(), v));
                } else {
                    out.rest.push(a.to_string());
                }
            }
            i += 1;
        }
        Ok(out)
    }

    /// The log level for this node: the last `--log-level L` or
    /// `--log-level <node>:=L`.
    pub fn log_level(&self) -> Option<&str> {
        self.log_levels.iter().rev().find_map(|l| match l.split_once(":=") {
            Some((name, level)) if name == self.node.name => Some(level),
            Some(_) => None,
            None => Some(l.as_str()),
        })
    }
}

/// Where a setting came from, for error messages.
#[derive(Debug, Clone)]
enum Origin {
    File { file: String, line: Option<usize> },
    CommandLine,
}

struct Setting {
    origin: Origin,
    name: String,
    value: ParamValue,
}

impl Setting {
    fn err(&self, reason: String) -> ConfigError {
        match &self.origin {
            Origin::File { file, line } => ConfigError::ParamsFile { file: file.clone(), param: self.name.clone(), line: *line, reason },
            Origin::CommandLine => ConfigError::CommandLine { param: self.name.clone(), reason },
        }
    }
}

const SOURCE_KEYS: &[&str] = &["imu_preset", "imu_sdf", "imu_sdf_sensor"];

/// Build the configuration: defaults, then the IMU source, then params files
/// in order, then command-line overrides in order (see the module docs).
pub fn build_config(args: &LaunchArgs) -> Result<SimConfig, ConfigError> {
    let mut settings: Vec<Setting> = Vec::new();
    for path in &args.params_files {
        let file = path.display().to_string();
        let entries: Vec<FileParam> = file::load_params_file(path, &args.node)?;
        settings.extend(entries.into_iter().map(|e| Setting { origin: Origin::File { file: file.clone(), line: e.line }, name: e.name, value: e.value }));
    }
    settings.extend(args.overrides.iter().map(|(n, v)| Setting { origin: Origin::CommandLine, name: n.clone(), value: v.clone() }));
    build_from(settings)
}

/// [`build_config`] on already-read settings: `(name, value)` pairs in
/// precedence order (lowest first). For offline tools and tests.
pub fn build_config_from_values(values: &[(String, ParamValue)]) -> Result<SimConfig, ConfigError> {
    build_from(values.iter().map(|(n, v)| Setting { origin: Origin::CommandLine, name: n.clone(), value: v.clone() }).collect())
}

/// A registry reason as a start-up error: nothing is kept at start-up (the
/// program stops), so the run-time "; keeping <old value>" is dropped.
pub fn startup_reason(r: String) -> String {
    match r.find("; keeping ") {
        Some(i) => r[..i].to_string(),
        None => r,
    }
}

fn build_from(settings: Vec<Setting>) -> Result<SimConfig, ConfigError> {
    let mut cfg = SimConfig::default();
    for s in &settings {
        if params::find(&s.name).is_none() {
            // validate() gives the "unknown parameter ... did you mean" reason.
            return Err(s.err(startup_reason(params::validate(&cfg, &s.name, &s.value).err().unwrap_or_default())));
        }
    }
    let last = |name: &str| settings.iter().rev().find(|s| s.name == name);
    // What the IMU source depends on first: seed (signs), rate (conversion), sensor name.
    for key in ["seed", "imu_rate_hz", "imu_sdf_sensor"] {
        if let Some(s) = last(key) {
            params::apply(&mut cfg, &s.name, &s.value).map_err(|r| s.err(startup_reason(r)))?;
        }
    }
    // The IMU source: the last non-empty imu_preset / imu_sdf (an empty one means "none").
    let empty = |v: &ParamValue| matches!(v, ParamValue::String(s) if s.is_empty());
    if let Some(s) = settings.iter().rev().find(|s| (s.name == "imu_preset" || s.name == "imu_sdf") && !empty(&s.value)) {
        params::apply(&mut cfg, &s.name, &s.value).map_err(|r| s.err(startup_reason(r)))?;
    }
    for s in settings.iter().filter(|s| !SOURCE_KEYS.contains(&s.name.as_str())) {
        params::apply(&mut cfg, &s.name, &s.value).map_err(|r| s.err(startup_reason(r)))?;
    }
    if let Err(r) = params::check_consistency(&cfg) {
        // Blame the setting of either timeout that came last.
        return Err(match settings.iter().rev().find(|s| s.name == "ins.gps.noaid_timeout_s" || s.name == "ins.gps.dead_reckoning_timeout_s") {
            Some(s) => s.err(r),
            None => ConfigError::CommandLine { param: "ins.gps.noaid_timeout_s".into(), reason: r },
        });
    }
    Ok(cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalars() {
        assert_eq!(parse_scalar("true").unwrap(), ParamValue::Bool(true));
        assert_eq!(parse_scalar("5").unwrap(), ParamValue::Integer(5));
        assert_eq!(parse_scalar("-5").unwrap(), ParamValue::Integer(-5));
        assert_eq!(parse_scalar("5.0").unwrap(), ParamValue::Double(5.0));
        assert_eq!(parse_scalar("1e-4").unwrap(), ParamValue::Double(1e-4));
        assert!(matches!(parse_scalar(".nan").unwrap(), ParamValue::Double(x) if x.is_nan()));
        assert_eq!(parse_scalar("degraded").unwrap(), ParamValue::String("degraded".into()));
        assert_eq!(parse_scalar("params/x500_imu.sdf").unwrap(), ParamValue::String("params/x500_imu.sdf".into()));
        assert_eq!(parse_scalar("").unwrap(), ParamValue::String(String::new()));
        assert!(parse_scalar("[1, 2]").is_err());
    }

    #[test]
    fn node_remap_and_rest() {
        let a = LaunchArgs::parse(["run", "--ros-args", "-r", "__node:=sim2", "-r", "__ns:=drone1", "-r", "imu/data:=imu", "--log-level", "debug", "--", "--out", "x"]).unwrap();
        assert_eq!(a.node, NodeId { name: "sim2".into(), namespace: "/drone1".into() });
        assert_eq!(a.remaps, vec![("imu/data".to_string(), "imu".to_string())]);
        assert_eq!(a.log_level(), Some("debug"));
        assert_eq!(a.rest, vec!["run", "--out", "x"]);
        assert!(LaunchArgs::parse(["--ros-args", "--bogus"]).unwrap_err().to_string().contains("unknown ROS argument '--bogus'"));
        assert!(LaunchArgs::parse(["--ros-args", "-p", "x=1"]).unwrap_err().to_string().contains("name:=value"));
        assert!(LaunchArgs::parse(["--ros-args", "-p"]).unwrap_err().to_string().contains("needs a value"));
    }
}
