//! The runtime parameter registry: one table that names every parameter, its
//! type, unit, range, default and whether it may change while running, and
//! maps it onto [`SimConfig`]. It is the single source of truth for the ROS
//! adapter (which declares these parameters and calls [`validate_runtime`] /
//! [`apply_runtime`] from its validator and set-action), for params files and
//! `-p` overrides ([`super::file`], [`super::args`]) and for the README
//! ([`markdown_table`]).
//!
//! Conventions:
//! - SI units (rad/s, m/s^2, s, m); names after the SDF elements
//!   (`imu.gyro.x.stddev`) and PX4 (`SIM_GPS_POS_STD`).
//! - **Integers where a double is expected are accepted** (`-p
//!   SIM_GPS_POS_STD:=5` means 5.0), when exactly representable (|i| <= 2^53).
//!   Doubles where an integer is expected are rejected (`seed:=1.5`).
//! - Rejection reasons name the parameter, the valid range and the bad value,
//!   and say which value stays: `SIM_GPS_POS_STD must be a finite number in
//!   [0, 100] m, got NaN; keeping 0.2`.
//! - Start-up-only parameters (`runtime: false`: `scenario`, `seed`,
//!   `imu_preset`, `imu_sdf`, `imu_sdf_sensor`) are set by params files and
//!   `-p` at start; at run time [`validate_runtime`] rejects any change to
//!   them with a reason saying so, and accepts re-setting the current value
//!   (ros2-client calls the set-action once per parameter at start-up).
//!
//! Adding a group of parameters (issue 3's `ins.*`): write a function
//! returning `Vec<Param>` built with [`Param::double`], [`Param::integer`],
//! [`Param::boolean`], [`Param::string`], and list it in [`SECTIONS`].

use std::collections::HashMap;
use std::fmt;
use std::sync::OnceLock;

use super::presets::{self, PRESETS};
use super::sdf::{self, GPS_RATE_RANGE_HZ, GPS_STD_RANGE, IMU_RATE_RANGE_HZ};
use super::{
    FrameConvention, ImuSource, JamMode, NoiseParams, SimConfig, TruthSourceKind, VelocityFrame, VelocitySource, INS_IMU_SPEC_CUSTOM, INS_IMU_SPEC_SIM,
};

/// A parameter value, as ROS 2 types it.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
}

impl ParamValue {
    pub fn kind(&self) -> ParamKind {
        match self {
            ParamValue::Bool(_) => ParamKind::Bool,
            ParamValue::Integer(_) => ParamKind::Integer,
            ParamValue::Double(_) => ParamKind::Double,
            ParamValue::String(_) => ParamKind::String,
        }
    }
}

/// Formats doubles so they read back exactly (`{:?}`-style shortest form,
/// with an exponent for very small or large magnitudes), strings in quotes.
impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(x) => write!(f, "{}", fmt_f64(*x)),
            ParamValue::String(s) => write!(f, "'{s}'"),
        }
    }
}

/// Shortest exact decimal form of `x` (`NaN`, `inf`, `-inf` for non-finite).
pub fn fmt_f64(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e9).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x:?}")
    }
}

fn fmt_bound(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-4 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The ROS 2 parameter type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    Bool,
    Integer,
    Double,
    String,
}

impl ParamKind {
    pub fn name(self) -> &'static str {
        match self {
            ParamKind::Bool => "bool",
            ParamKind::Integer => "integer",
            ParamKind::Double => "double",
            ParamKind::String => "string",
        }
    }
}

/// A parameter's description, for declaring it and documenting it.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    pub name: String,
    pub kind: ParamKind,
    /// The value in `SimConfig::default()`.
    pub default: ParamValue,
    /// SI unit ("" if dimensionless or not a number).
    pub unit: &'static str,
    /// The valid values, in words ("a finite number in [0, 100] m").
    pub range: String,
    pub description: String,
    /// Whether it may change while the node runs.
    pub runtime: bool,
}

/// What values a parameter accepts.
#[derive(Debug, Clone)]
pub enum Check {
    /// Any bool.
    Any,
    /// A finite double in `[lo, hi]`.
    Float { lo: f64, hi: f64 },
    /// An integer in `[lo, hi]`.
    Int { lo: i64, hi: i64 },
    /// One of these integers.
    IntOneOf(&'static [i64]),
    /// The filter's assumed IMU: `sim`, `custom`, a built-in preset or a preset file path.
    FilterImu,
    /// One of these strings.
    OneOf(&'static [&'static str]),
    /// A ROS frame id.
    FrameId,
    /// A built-in preset name or a preset file path.
    Preset,
    /// A file path, or empty for none.
    OptionalPath,
    /// Any string.
    AnyString,
}

type Getter = Box<dyn Fn(&SimConfig) -> ParamValue + Send + Sync>;
type Setter = Box<dyn Fn(&mut SimConfig, &ParamValue) -> Result<(), String> + Send + Sync>;

/// One registry entry.
pub struct Param {
    pub name: String,
    pub kind: ParamKind,
    pub unit: &'static str,
    pub description: String,
    pub runtime: bool,
    pub check: Check,
    get: Getter,
    set: Setter,
}

impl fmt::Debug for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Param").field("name", &self.name).field("kind", &self.kind).field("check", &self.check).finish()
    }
}

impl Param {
    /// A double parameter in `[lo, hi]` `unit`.
    pub fn double(
        name: impl Into<String>,
        unit: &'static str,
        (lo, hi): (f64, f64),
        description: impl Into<String>,
        get: impl Fn(&SimConfig) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut SimConfig, f64) + Send + Sync + 'static,
    ) -> Self {
        Param {
            name: name.into(),
            kind: ParamKind::Double,
            unit,
            description: description.into(),
            runtime: true,
            check: Check::Float { lo, hi },
            get: Box::new(move |c| ParamValue::Double(get(c))),
            set: Box::new(move |c, v| match v {
                ParamValue::Double(x) => {
                    set(c, *x);
                    Ok(())
                }
                _ => Err("internal: value not coerced".into()),
            }),
        }
    }

    /// An integer parameter in `[lo, hi]`.
    pub fn integer(
        name: impl Into<String>,
        unit: &'static str,
        (lo, hi): (i64, i64),
        description: impl Into<String>,
        get: impl Fn(&SimConfig) -> i64 + Send + Sync + 'static,
        set: impl Fn(&mut SimConfig, i64) + Send + Sync + 'static,
    ) -> Self {
        Param {
            name: name.into(),
            kind: ParamKind::Integer,
            unit,
            description: description.into(),
            runtime: true,
            check: Check::Int { lo, hi },
            get: Box::new(move |c| ParamValue::Integer(get(c))),
            set: Box::new(move |c, v| match v {
                ParamValue::Integer(x) => {
                    set(c, *x);
                    Ok(())
                }
                _ => Err("internal: value not coerced".into()),
            }),
        }
    }

    /// A bool parameter.
    pub fn boolean(
        name: impl Into<String>,
        description: impl Into<String>,
        get: impl Fn(&SimConfig) -> bool + Send + Sync + 'static,
        set: impl Fn(&mut SimConfig, bool) + Send + Sync + 'static,
    ) -> Self {
        Param {
            name: name.into(),
            kind: ParamKind::Bool,
            unit: "",
            description: description.into(),
            runtime: true,
            check: Check::Any,
            get: Box::new(move |c| ParamValue::Bool(get(c))),
            set: Box::new(move |c, v| match v {
                ParamValue::Bool(x) => {
                    set(c, *x);
                    Ok(())
                }
                _ => Err("internal: value not coerced".into()),
            }),
        }
    }

    /// A string parameter; `set` may fail (loading a file), leaving the
    /// configuration unchanged.
    pub fn string(
        name: impl Into<String>,
        check: Check,
        description: impl Into<String>,
        get: impl Fn(&SimConfig) -> String + Send + Sync + 'static,
        set: impl Fn(&mut SimConfig, &str) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        Param {
            name: name.into(),
            kind: ParamKind::String,
            unit: "",
            description: description.into(),
            runtime: true,
            check,
            get: Box::new(move |c| ParamValue::String(get(c))),
            set: Box::new(move |c, v| match v {
                ParamValue::String(x) => set(c, x),
                _ => Err("internal: value not coerced".into()),
            }),
        }
    }

    /// Replace the value check (e.g. [`Check::IntOneOf`] on an integer).
    pub fn with_check(mut self, check: Check) -> Self {
        self.check = check;
        self
    }

    /// Mark as settable only at start-up.
    pub fn startup_only(mut self) -> Self {
        self.runtime = false;
        self
    }

    /// The valid values in words.
    pub fn range_text(&self) -> String {
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        match &self.check {
            Check::Any => "true or false".into(),
            Check::Float { lo, hi } => format!("a finite number in [{}, {}]{unit}", fmt_bound(*lo), fmt_bound(*hi)),
            Check::Int { lo, hi } => format!("an integer in [{lo}, {hi}]{unit}"),
            Check::IntOneOf(v) => format!("one of {}", v.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", ")),
            Check::FilterImu => format!("sim (the simulated IMU), custom (the ins.imu.* values), a built-in preset ({}) or the path of a preset YAML file", PRESETS.join(", ")),
            Check::OneOf(v) => format!("one of {}", v.join(", ")),
            Check::FrameId => "a ROS frame id: non-empty; letters, digits, '_' and '/'; not starting or ending with '/'".into(),
            Check::Preset => format!("a built-in preset ({}), the path of a preset YAML file, or empty (model from imu_sdf)", PRESETS.join(", ")),
            Check::OptionalPath => "the path of an SDF file, or empty for none".into(),
            Check::AnyString => "any string".into(),
        }
    }

    /// The current value.
    pub fn get(&self, cfg: &SimConfig) -> ParamValue {
        (self.get)(cfg)
    }

    /// Coerce `value` to this parameter's type and check it; the reason on
    /// failure names the parameter, the range and the bad value.
    fn check_value(&self, value: &ParamValue) -> Result<ParamValue, String> {
        let fail = |got: String| Err(format!("{} must be {}, got {got}", self.name, self.range_text()));
        let v = match (self.kind, value) {
            (ParamKind::Double, ParamValue::Integer(i)) if i.unsigned_abs() <= (1u64 << 53) => ParamValue::Double(*i as f64),
            (k, v) if k == v.kind() => v.clone(),
            (_, v) => return fail(format!("the {} {v}", v.kind().name())),
        };
        let ok = match (&self.check, &v) {
            (Check::Any, _) | (Check::AnyString, _) => true,
            (Check::Float { lo, hi }, ParamValue::Double(x)) => x.is_finite() && *lo <= *x && *x <= *hi,
            (Check::Int { lo, hi }, ParamValue::Integer(x)) => lo <= x && x <= hi,
            (Check::IntOneOf(opts), ParamValue::Integer(x)) => opts.contains(x),
            (Check::FilterImu, ParamValue::String(s)) => {
                s == INS_IMU_SPEC_SIM || s == INS_IMU_SPEC_CUSTOM || PRESETS.contains(&s.as_str()) || (presets::is_preset_path(s) && !s.ends_with(".sdf"))
            }
            (Check::OneOf(opts), ParamValue::String(s)) => opts.contains(&s.as_str()),
            (Check::FrameId, ParamValue::String(s)) => valid_frame_id(s),
            (Check::Preset, ParamValue::String(s)) => s.is_empty() || PRESETS.contains(&s.as_str()) || (presets::is_preset_path(s) && !s.ends_with(".sdf")),
            (Check::OptionalPath, ParamValue::String(_)) => true,
            _ => false,
        };
        if ok {
            Ok(v)
        } else {
            fail(v.to_string())
        }
    }
}

/// ROS frame id rules (tf2: no leading slash; REP-105 style names).
pub fn valid_frame_id(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('/')
        && !s.ends_with('/')
        && !s.contains("//")
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
}

/// A group of parameters.
pub type Section = fn() -> Vec<Param>;

/// All groups, in table order. Append new sections here.
pub const SECTIONS: &[Section] = &[general_params, gps_params, imu_params, truth_params, ins_params];

struct Registry {
    params: Vec<Param>,
    index: HashMap<String, usize>,
}

fn registry() -> &'static Registry {
    static REG: OnceLock<Registry> = OnceLock::new();
    REG.get_or_init(|| {
        let params: Vec<Param> = SECTIONS.iter().flat_map(|s| s()).collect();
        let index = params.iter().enumerate().map(|(i, p)| (p.name.clone(), i)).collect();
        Registry { params, index }
    })
}

/// All registry entries, in table order.
pub fn params() -> &'static [Param] {
    &registry().params
}

/// The entry named `name`.
pub fn find(name: &str) -> Option<&'static Param> {
    let r = registry();
    r.index.get(name).map(|&i| &r.params[i])
}

/// Every parameter's description, with defaults from `SimConfig::default()`.
pub fn specs() -> Vec<ParamSpec> {
    let d = SimConfig::default();
    params()
        .iter()
        .map(|p| ParamSpec {
            name: p.name.clone(),
            kind: p.kind,
            default: p.get(&d),
            unit: p.unit,
            range: p.range_text(),
            description: p.description.clone(),
            runtime: p.runtime,
        })
        .collect()
}

/// The current value of `name`.
pub fn get(cfg: &SimConfig, name: &str) -> Option<ParamValue> {
    find(name).map(|p| p.get(cfg))
}

/// Every parameter with its current value, in table order.
pub fn all_values(cfg: &SimConfig) -> Vec<(String, ParamValue)> {
    params().iter().map(|p| (p.name.clone(), p.get(cfg))).collect()
}

fn unknown(name: &str) -> String {
    let mut best: Option<(usize, &str)> = None;
    for p in params() {
        let d = if p.name.eq_ignore_ascii_case(name) { 0 } else { levenshtein(&p.name, name) };
        if d <= 3 && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, &p.name));
        }
    }
    match best {
        Some((_, s)) => format!("unknown parameter '{name}'; did you mean '{s}'?"),
        None => format!("unknown parameter '{name}'"),
    }
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

fn keeping(p: &Param, cfg: &SimConfig) -> String {
    format!("; keeping {}", p.get(cfg))
}

/// Check `value` for `name` (start-up semantics: every parameter may be set).
pub fn validate(cfg: &SimConfig, name: &str, value: &ParamValue) -> Result<(), String> {
    let p = find(name).ok_or_else(|| unknown(name))?;
    p.check_value(value).map(|_| ()).map_err(|e| e + &keeping(p, cfg))
}

/// Validate, then set. On `Err` the configuration is unchanged.
pub fn apply(cfg: &mut SimConfig, name: &str, value: &ParamValue) -> Result<(), String> {
    let p = find(name).ok_or_else(|| unknown(name))?;
    let v = p.check_value(value).map_err(|e| e + &keeping(p, cfg))?;
    let mut next = cfg.clone();
    (p.set)(&mut next, &v).map_err(|e| format!("{name}: {e}{}", keeping(p, cfg)))?;
    *cfg = next;
    Ok(())
}

fn runtime_gate(p: &Param, cfg: &SimConfig, value: &ParamValue) -> Result<(), String> {
    if p.runtime {
        return Ok(());
    }
    let same = p.check_value(value).is_ok_and(|v| v == p.get(cfg));
    if same {
        Ok(())
    } else {
        Err(format!(
            "{} can only be set at start-up (in a params file or with -p {}:=...), not while running; keeping {}",
            p.name,
            p.name,
            p.get(cfg)
        ))
    }
}

/// Check a change requested while running: start-up-only parameters may only
/// be "set" to their current value.
pub fn validate_runtime(cfg: &SimConfig, name: &str, value: &ParamValue) -> Result<(), String> {
    let p = find(name).ok_or_else(|| unknown(name))?;
    runtime_gate(p, cfg, value)?;
    validate(cfg, name, value)
}

/// [`validate_runtime`], then set. On `Err` the configuration is unchanged.
pub fn apply_runtime(cfg: &mut SimConfig, name: &str, value: &ParamValue) -> Result<(), String> {
    let p = find(name).ok_or_else(|| unknown(name))?;
    runtime_gate(p, cfg, value)?;
    if !p.runtime {
        return Ok(()); // same value: nothing to do (and no file reload)
    }
    apply(cfg, name, value)
}

/// Check that every current value of the parameters whose names start with
/// `prefix` is in range (after loading a preset or an SDF).
pub fn check_prefix(cfg: &SimConfig, prefix: &str) -> Result<(), String> {
    for p in params().iter().filter(|p| p.name.starts_with(prefix)) {
        p.check_value(&p.get(cfg))?;
    }
    Ok(())
}

/// The parameter table in Markdown, for the README.
pub fn markdown_table() -> String {
    let mut s = String::from("| Parameter | Type | Default | Unit | Valid values | Run time | Description |\n|---|---|---|---|---|---|---|\n");
    for p in specs() {
        let default = match &p.default {
            ParamValue::String(v) if v.is_empty() => "\"\"".to_string(),
            ParamValue::String(v) => format!("`{v}`"),
            v => format!("`{v}`"),
        };
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} |\n",
            p.name,
            p.kind.name(),
            default,
            p.unit,
            p.range.replace('|', "\\|"),
            if p.runtime { "yes" } else { "start-up only" },
            p.description.replace('|', "\\|"),
        ));
    }
    s
}

/// A shorter table for the README: the per-axis `imu.*` rows are folded into
/// one row per field (`imu.gyro.{x,y,z}.stddev`), showing the x-axis default.
/// Rows fold only when type, unit, range and run-time flag agree.
pub fn markdown_table_compact() -> String {
    let specs = specs();
    let mut s = String::from("| Parameter | Type | Default | Unit | Valid values | Run time | Description |\n|---|---|---|---|---|---|---|\n");
    let mut done = vec![false; specs.len()];
    for i in 0..specs.len() {
        if done[i] {
            continue;
        }
        let p = &specs[i];
        let (pattern, desc) = match fold_key(&p.name) {
            Some((prefix, axis, suffix)) => {
                let mut axes = vec![axis.to_string()];
                for (j, q) in specs.iter().enumerate().skip(i + 1) {
                    if let Some((pp, a, ss)) = fold_key(&q.name) {
                        if pp == prefix && ss == suffix && q.kind == p.kind && q.unit == p.unit && q.range == p.range && q.runtime == p.runtime {
                            axes.push(a.to_string());
                            done[j] = true;
                        }
                    }
                }
                let desc = fold_description(&p.description, axis);
                (format!("{prefix}{{{}}}{suffix}", axes.join(",")), desc)
            }
            None => (p.name.clone(), p.description.clone()),
        };
        done[i] = true;
        let default = match &p.default {
            ParamValue::String(v) if v.is_empty() => "\"\"".to_string(),
            ParamValue::String(v) => format!("`{v}`"),
            v => format!("`{v}`"),
        };
        s.push_str(&format!(
            "| `{pattern}` | {} | {default} | {} | {} | {} | {} |\n",
            p.kind.name(),
            p.unit,
            p.range.replace('|', "\\|"),
            if p.runtime { "yes" } else { "start-up only" },
            desc.replace('|', "\\|"),
        ));
    }
    s
}

/// `imu.gyro.x.stddev` -> ("imu.gyro.", "x", ".stddev");
/// `imu.gyro.misalignment.xy` -> ("imu.gyro.misalignment.", "xy", "").
fn fold_key(name: &str) -> Option<(&str, &str, &str)> {
    let parts: Vec<&str> = name.split('.').collect();
    if parts.first() != Some(&"imu") || parts.len() != 4 {
        return None;
    }
    let is_axis = |s: &str| !s.is_empty() && s.len() <= 2 && s.chars().all(|c| matches!(c, 'x' | 'y' | 'z'));
    let start_of = |k: usize| parts[..k].iter().map(|p| p.len() + 1).sum::<usize>();
    if is_axis(parts[2]) {
        let a = start_of(2);
        Some((&name[..a], parts[2], &name[a + parts[2].len()..]))
    } else if is_axis(parts[3]) {
        let a = start_of(3);
        Some((&name[..a], parts[3], ""))
    } else {
        None
    }
}

fn fold_description(desc: &str, axis: &str) -> String {
    desc.replace(&format!(" {axis}:"), ":")
        .replace(&format!(" {axis} "), " ")
        .replace(&format!("[{}][{}]", &axis[..1], &axis[axis.len() - 1..]), "[i][j]")
        .replace(&format!("on gyro {} per unit specific force along {}", &axis[..1], &axis[axis.len() - 1..]), "on gyro i per unit specific force along j")
}

// ------------------------------------------------------------------ sections

/// Load the preset `name` into a copy of `cfg` (rate and seed from `cfg`).
fn set_preset(cfg: &mut SimConfig, name: &str) -> Result<(), String> {
    if name.is_empty() {
        cfg.imu_source.preset = String::new();
        return Ok(());
    }
    let lp = presets::load(name, cfg.imu_rate_hz, Some(cfg.seed)).map_err(|e| e.to_string())?;
    let mut next = cfg.clone();
    next.imu = lp.imu;
    if let Some(r) = lp.update_rate_hz {
        next.imu_rate_hz = r;
    }
    next.imu_source = ImuSource { preset: name.into(), sdf: String::new(), sdf_sensor: cfg.imu_source.sdf_sensor.clone() };
    check_prefix(&next, "imu.")?;
    *cfg = next;
    Ok(())
}

/// Load the SDF `path` into a copy of `cfg`: IMU noise, its update_rate, and
/// navsat noise and rate when present.
fn set_sdf(cfg: &mut SimConfig, path: &str) -> Result<(), String> {
    let mut next = cfg.clone();
    next.imu_source.sdf = path.into();
    if path.is_empty() {
        *cfg = next;
        return Ok(());
    }
    let sensor = Some(cfg.imu_source.sdf_sensor.as_str()).filter(|s| !s.is_empty());
    let s = sdf::load_sdf(std::path::Path::new(path), sensor).map_err(|e| e.to_string())?;
    for w in &s.warnings {
        tracing::warn!("{w}");
    }
    next.imu = s.imu.imu;
    if let Some(r) = s.imu.update_rate_hz {
        next.imu_rate_hz = r;
    }
    if let Some(nav) = &s.navsat {
        nav.apply_to(&mut next.gps);
        if let Some(r) = nav.update_rate_hz {
            next.gps_rate_hz = r;
        }
    }
    next.imu_source.preset = String::new();
    check_prefix(&next, "imu.")?;
    check_prefix(&next, "SIM_GPS")?;
    *cfg = next;
    Ok(())
}

/// Valid `publish_batch_ms` \[ms\]: up to 20 ms of added latency (PX4 EKF2
/// compensates a fixed delay with `EKF2_EV_DELAY`).
pub const PUBLISH_BATCH_RANGE_MS: (f64, f64) = (0.0, 20.0);

fn general_params() -> Vec<Param> {
    vec![
        Param::string(
            "scenario",
            Check::OneOf(crate::sim::trajectory::SCENARIOS),
            "Built-in truth scenario",
            |c| c.scenario.clone(),
            |c, v| {
                c.scenario = v.into();
                Ok(())
            },
        )
        .startup_only(),
        Param::integer("seed", "", (0, i64::MAX), "Seed of all random streams; same seed and parameters give the same samples bit for bit", |c| c.seed as i64, |c, v| c.seed = v as u64)
            .startup_only(),
        Param::double(
            "imu_rate_hz",
            "Hz",
            IMU_RATE_RANGE_HZ,
            "IMU sample rate. SDF stddev values are per sample, so changing the rate keeps them (and changes the noise density)",
            |c| c.imu_rate_hz,
            |c, v| c.imu_rate_hz = v,
        ),
        Param::double("gps_rate_hz", "Hz", GPS_RATE_RANGE_HZ, "GPS fix rate (independent of the IMU rate)", |c| c.gps_rate_hz, |c, v| c.gps_rate_hz = v),
        Param::double(
            "publish_batch_ms",
            "ms",
            PUBLISH_BATCH_RANGE_MS,
            "The node wakes at most once per this period and publishes every sample due by then (stamps stay exact; a sample leaves at most this late); 0 = one wake-up per sample",
            |c| c.publish_batch_ms,
            |c, v| c.publish_batch_ms = v,
        ),
        Param::string(
            "imu_preset",
            Check::Preset,
            "IMU error model: a built-in preset or a preset YAML file; sets every imu.* value (datasheet presets are converted at imu_rate_hz with deterministic-error signs from seed; x500 also sets imu_rate_hz to its SDF update_rate)",
            |c| c.imu_source.preset.clone(),
            set_preset,
        )
        .startup_only(),
        Param::string(
            "imu_sdf",
            Check::OptionalPath,
            "SDF file with a <sensor type=\"imu\"> (bare block, model or world); sets every imu.* noise value, imu_rate_hz from update_rate, and GPS noise from a navsat sensor",
            |c| c.imu_source.sdf.clone(),
            set_sdf,
        )
        .startup_only(),
        Param::string(
            "imu_sdf_sensor",
            Check::AnyString,
            "Name of the IMU sensor to read when imu_sdf holds several (empty: the only one)",
            |c| c.imu_source.sdf_sensor.clone(),
            |c, v| {
                c.imu_source.sdf_sensor = v.into();
                Ok(())
            },
        )
        .startup_only(),
        Param::boolean(
            "use_sim_time",
            "ROS simulated time: pace the scenario, stamp every output and judge the truth stream's age by /clock (rosgraph_msgs/Clock) instead of the system clock",
            |c| c.use_sim_time,
            |c, v| c.use_sim_time = v,
        )
        .startup_only(),
        Param::string("imu_frame_id", Check::FrameId, "frame_id of imu/data", |c| c.frames.imu.clone(), |c, v| {
            c.frames.imu = v.into();
            Ok(())
        }),
        Param::string("gps_frame_id", Check::FrameId, "frame_id of gps/fix and gps/vel", |c| c.frames.gps.clone(), |c, v| {
            c.frames.gps = v.into();
            Ok(())
        }),
        Param::string("world_frame_id", Check::FrameId, "World (ENU) frame of odometry", |c| c.frames.world.clone(), |c, v| {
            c.frames.world = v.into();
            Ok(())
        }),
        Param::string("base_frame_id", Check::FrameId, "Body (FLU) frame of odometry (child_frame_id)", |c| c.frames.base.clone(), |c, v| {
            c.frames.base = v.into();
            Ok(())
        }),
    ]
}

const JAM_MODES: &[&str] = &["denied", "degraded"];

fn gps_params() -> Vec<Param> {
    vec![
        Param::double("SIM_GPS_POS_STD", "m", GPS_STD_RANGE, "GPS horizontal position noise, standard deviation per axis (north, east)", |c| c.gps.pos_std_m, |c, v| {
            c.gps.pos_std_m = v
        }),
        Param::double("SIM_GPS_ALT_STD", "m", GPS_STD_RANGE, "GPS vertical position noise, standard deviation", |c| c.gps.alt_std_m, |c, v| c.gps.alt_std_m = v),
        Param::double("SIM_GPS_VXY_STD", "m/s", GPS_STD_RANGE, "GPS horizontal velocity noise, standard deviation per axis", |c| c.gps.vxy_std_m_s, |c, v| {
            c.gps.vxy_std_m_s = v
        }),
        Param::double("SIM_GPS_VZ_STD", "m/s", GPS_STD_RANGE, "GPS vertical velocity noise, standard deviation", |c| c.gps.vz_std_m_s, |c, v| c.gps.vz_std_m_s = v),
        Param::boolean("SIM_GPS_JAM", "Jam the GPS now (effect chosen by SIM_GPS_JAM_MODE)", |c| c.gps.jam, |c, v| c.gps.jam = v),
        Param::string(
            "SIM_GPS_JAM_MODE",
            Check::OneOf(JAM_MODES),
            "Jamming effect: denied = no fix (NO_FIX, NaN position, no velocity); degraded = PX4 'garbage' fix (eph 20-40 m, few satellites)",
            |c| match c.gps.jam_mode {
                JamMode::Denied => "denied".into(),
                JamMode::Degraded => "degraded".into(),
            },
            |c, v| {
                c.gps.jam_mode = if v == "degraded" { JamMode::Degraded } else { JamMode::Denied };
                Ok(())
            },
        ),
        Param::integer(
            "SIM_GPS_USED",
            "satellites",
            (0, 50),
            "Satellites reported when not jammed (PX4 name); fewer than 4 gives no fix, as in PX4",
            |c| i64::from(c.gps.num_sats),
            |c, v| c.gps.num_sats = v.clamp(0, 50) as u8,
        ),
    ]
}

/// Valid `odom_rate_hz` [Hz]: PX4 EKF2 wants 30-50 Hz; up to 200 Hz for
/// other consumers (and never above the IMU rate: the outputs follow IMU samples).
pub const ODOM_RATE_RANGE_HZ: (f64, f64) = (1.0, 200.0);
/// Valid `ins_heading_error_deg` [deg]: the error-state model is linear, so
/// the initial heading error must stay small.
pub const HEADING_ERROR_RANGE_DEG: (f64, f64) = (0.01, 10.0);

fn ins_params() -> Vec<Param> {
    vec![
        Param::double(
            "odom_rate_hz",
            "Hz",
            ODOM_RATE_RANGE_HZ,
            "Rate of the onboard INS outputs ins/odometry, /fmu/in/vehicle_visual_odometry and ins/status (at most the IMU rate)",
            |c| c.ins_outputs.odom_rate_hz,
            |c, v| c.ins_outputs.odom_rate_hz = v,
        ),
        Param::boolean(
            "px4_timestamp_zero",
            "Send timestamp = timestamp_sample = 0 in VehicleOdometry so PX4 stamps it on arrival (else microseconds since node start)",
            |c| c.ins_outputs.px4_timestamp_zero,
            |c, v| c.ins_outputs.px4_timestamp_zero = v,
        ),
        Param::double(
            "ins_heading_error_deg",
            "deg",
            HEADING_ERROR_RANGE_DEG,
            "1-sigma error of the INS initial heading, drawn around the true heading from the seed (also the filter's initial heading std)",
            |c| c.ins_outputs.heading_error_deg,
            |c, v| c.ins_outputs.heading_error_deg = v,
        )
        .startup_only(),
    ]
    .into_iter()
    .chain(ins_filter_params())
    .collect()
}

/// Valid `ins.gps.*` timeouts \[s\] (as `ins::config::GpsAidingConfig::validate`).
pub const INS_DR_TIMEOUT_RANGE_S: (f64, f64) = (0.05, 60.0);
pub const INS_TIMEOUT_RANGE_S: (f64, f64) = (0.1, 3600.0);

/// The onboard filter's settings (`ins.*`, [`super::InsSettings`]). The
/// filter's structure (states, assumed IMU, covariance period) is fixed when
/// it starts; the GPS-aiding settings are read at every fix and may change
/// while running.
fn ins_filter_params() -> Vec<Param> {
    let custom = "; used when ins.imu_spec = custom";
    vec![
        Param::integer(
            "ins.states",
            "",
            (15, 21),
            "Error states of the filter: 15 (position, velocity, attitude, gyro and accel bias) or 21 (plus gyro and accel scale factors)",
            |c| i64::from(c.ins.states),
            |c, v| c.ins.states = v as u32,
        )
        .with_check(Check::IntOneOf(&[15, 21]))
        .startup_only(),
        Param::string(
            "ins.imu_spec",
            Check::FilterImu,
            "The IMU the filter believes it has (its process noise): sim = the simulated sensor; a preset = that grade (converted at imu_rate_hz); custom = the ins.imu.* values. A filter that believes a better IMU than it has is over-confident",
            |c| c.ins.imu_spec.clone(),
            |c, v| {
                if v != INS_IMU_SPEC_SIM && v != INS_IMU_SPEC_CUSTOM {
                    presets::load(v, c.imu_rate_hz, Some(c.seed)).map_err(|e| e.to_string())?;
                }
                c.ins.imu_spec = v.into();
                Ok(())
            },
        )
        .startup_only(),
        Param::double(
            "ins.imu.gyro_noise_density",
            "rad/s/sqrt(Hz)",
            (0.0, 1.0),
            format!("Assumed gyro white-noise density (angle random walk){custom}"),
            |c| c.ins.imu_gyro_noise_density,
            |c, v| c.ins.imu_gyro_noise_density = v,
        )
        .startup_only(),
        Param::double(
            "ins.imu.accel_noise_density",
            "m/s^2/sqrt(Hz)",
            (0.0, 10.0),
            format!("Assumed accelerometer white-noise density (velocity random walk){custom}"),
            |c| c.ins.imu_accel_noise_density,
            |c, v| c.ins.imu_accel_noise_density = v,
        )
        .startup_only(),
        Param::double(
            "ins.imu.gyro_bias_std",
            "rad/s",
            (0.0, 1.0),
            format!("Assumed gyro bias, 1 sigma at switch-on and Gauss-Markov steady state{custom}"),
            |c| c.ins.imu_gyro_bias_std,
            |c, v| c.ins.imu_gyro_bias_std = v,
        )
        .startup_only(),
        Param::double(
            "ins.imu.accel_bias_std",
            "m/s^2",
            (0.0, 10.0),
            format!("Assumed accelerometer bias, 1 sigma at switch-on and Gauss-Markov steady state{custom}"),
            |c| c.ins.imu_accel_bias_std,
            |c, v| c.ins.imu_accel_bias_std = v,
        )
        .startup_only(),
        Param::double(
            "ins.imu.bias_tau_s",
            "s",
            (0.0, 1e7),
            format!("Assumed bias correlation time, 0 = random constant{custom}"),
            |c| c.ins.imu_bias_tau_s,
            |c, v| c.ins.imu_bias_tau_s = v,
        )
        .startup_only(),
        Param::string(
            "ins.imu.bias_model",
            Check::OneOf(INS_BIAS_MODELS),
            "The filter's bias model: sim = the simulated sensor's imu.bias_model; gz_exact = the estimates decay with the correlation time (exact for Gazebo's bias); constant_plus_gm = no estimate decays, the correlation time shapes only the process noise of the in-run part",
            |c| c.ins.imu_bias_model.clone(),
            |c, v| {
                c.ins.imu_bias_model = v.into();
                Ok(())
            },
        )
        .startup_only(),
        Param::double(
            "ins.cov_predict_period_s",
            "s",
            (0.0, 0.1),
            "Covariance propagation period of the filter (the transition matrix is accumulated in between); 0 = every IMU sample",
            |c| c.ins.cov_predict_period_s,
            |c, v| c.ins.cov_predict_period_s = v,
        )
        .startup_only(),
        Param::double(
            "ins.gps.gate_sigma",
            "sigma",
            (0.5, 100.0),
            "GPS innovation gate in standard deviations (EKF2_GPS_P_GATE, EKF2_GPS_V_GATE)",
            |c| c.ins.gate_sigma,
            |c, v| c.ins.gate_sigma = v,
        ),
        Param::boolean("ins.gps.fuse_velocity", "Fuse the GPS velocity", |c| c.ins.fuse_velocity, |c, v| c.ins.fuse_velocity = v),
        Param::boolean("ins.gps.fuse_vertical", "Fuse the GPS height", |c| c.ins.fuse_vertical, |c, v| c.ins.fuse_vertical = v),
        Param::double(
            "ins.gps.req_eph_m",
            "m",
            (0.0, 1000.0),
            "GPS quality check: largest horizontal accuracy eph used (EKF2_REQ_EPH); 0 = off",
            |c| c.ins.req_eph_m,
            |c, v| c.ins.req_eph_m = v,
        ),
        Param::double(
            "ins.gps.req_epv_m",
            "m",
            (0.0, 1000.0),
            "GPS quality check: largest vertical accuracy epv used (EKF2_REQ_EPV); 0 = off",
            |c| c.ins.req_epv_m,
            |c, v| c.ins.req_epv_m = v,
        ),
        Param::double(
            "ins.gps.req_sacc_m_s",
            "m/s",
            (0.0, 100.0),
            "GPS quality check: largest speed accuracy used (EKF2_REQ_SACC; the largest per-axis velocity std); 0 = off",
            |c| c.ins.req_sacc_m_s,
            |c, v| c.ins.req_sacc_m_s = v,
        ),
        Param::integer(
            "ins.gps.req_nsats",
            "satellites",
            (0, 50),
            "GPS quality check: fewest satellites used (EKF2_REQ_NSATS); 0 = off",
            |c| i64::from(c.ins.req_nsats),
            |c, v| c.ins.req_nsats = v.clamp(0, 50) as u32,
        ),
        Param::boolean(
            "ins.gps.reject_jammed",
            "GPS quality check: do not use fixes whose receiver reports jamming",
            |c| c.ins.reject_jammed,
            |c, v| c.ins.reject_jammed = v,
        ),
        Param::double(
            "ins.gps.dead_reckoning_timeout_s",
            "s",
            INS_DR_TIMEOUT_RANGE_S,
            "No GPS horizontal position fused for this long: dead reckoning (must not exceed ins.gps.noaid_timeout_s)",
            |c| c.ins.dead_reckoning_timeout_s,
            |c, v| c.ins.dead_reckoning_timeout_s = v,
        ),
        Param::double(
            "ins.gps.noaid_timeout_s",
            "s",
            INS_TIMEOUT_RANGE_S,
            "No GPS horizontal position fused for this long: horizontal position invalid, NaN position to PX4 (EKF2_NOAID_TOUT)",
            |c| c.ins.noaid_timeout_s,
            |c, v| c.ins.noaid_timeout_s = v,
        ),
        Param::double(
            "ins.gps.gate_reset_timeout_s",
            "s",
            INS_TIMEOUT_RANGE_S,
            "Good fixes rejected by the gate continuously for this long: reset position and velocity to GPS (EKF2 reset_timeout_max)",
            |c| c.ins.gate_reset_timeout_s,
            |c, v| c.ins.gate_reset_timeout_s = v,
        ),
        Param::double(
            "ins.gps.outage_reset_timeout_s",
            "s",
            INS_TIMEOUT_RANGE_S,
            "GPS back after an outage with no horizontal position fused for longer than this: reset position and velocity to the first good fix, one counted reset (EKF2 'GPS fusion timeout - reset to GPS', reset_timeout_max)",
            |c| c.ins.outage_reset_timeout_s,
            |c, v| c.ins.outage_reset_timeout_s = v,
        ),
    ]
}

#[derive(Clone, Copy)]
enum NoiseField {
    Mean,
    Stddev,
    BiasMean,
    BiasStddev,
    DynBiasStddev,
    DynBiasTau,
    Precision,
}

impl NoiseField {
    const ALL: [NoiseField; 7] =
        [NoiseField::Mean, NoiseField::Stddev, NoiseField::BiasMean, NoiseField::BiasStddev, NoiseField::DynBiasStddev, NoiseField::DynBiasTau, NoiseField::Precision];

    fn name(self) -> &'static str {
        match self {
            NoiseField::Mean => "mean",
            NoiseField::Stddev => "stddev",
            NoiseField::BiasMean => "bias_mean",
            NoiseField::BiasStddev => "bias_stddev",
            NoiseField::DynBiasStddev => "dynamic_bias_stddev",
            NoiseField::DynBiasTau => "dynamic_bias_correlation_time",
            NoiseField::Precision => "precision",
        }
    }

    fn slot(self, p: &mut NoiseParams) -> &mut f64 {
        match self {
            NoiseField::Mean => &mut p.mean,
            NoiseField::Stddev => &mut p.stddev,
            NoiseField::BiasMean => &mut p.bias_mean,
            NoiseField::BiasStddev => &mut p.bias_stddev,
            NoiseField::DynBiasStddev => &mut p.dynamic_bias_stddev,
            NoiseField::DynBiasTau => &mut p.dynamic_bias_correlation_time,
            NoiseField::Precision => &mut p.precision,
        }
    }

    fn value(self, p: &NoiseParams) -> f64 {
        let mut q = *p;
        *self.slot(&mut q)
    }

    fn describe(self) -> &'static str {
        match self {
            NoiseField::Mean => "white-noise mean (SDF mean)",
            NoiseField::Stddev => "white noise, per-sample standard deviation (SDF stddev)",
            NoiseField::BiasMean => "turn-on bias magnitude; its sign is drawn per seed (SDF bias_mean)",
            NoiseField::BiasStddev => "spread of the turn-on bias draw (SDF bias_stddev)",
            NoiseField::DynBiasStddev => "Gauss-Markov bias driving stddev; steady state = value*sqrt(tau/2) (SDF dynamic_bias_stddev)",
            NoiseField::DynBiasTau => "Gauss-Markov bias correlation time; 0 = off (SDF dynamic_bias_correlation_time)",
            NoiseField::Precision => "output quantization step; 0 = none (SDF precision)",
        }
    }
}

/// Values of `ins.imu.bias_model`: follow the simulated sensor, or a model.
const INS_BIAS_MODELS: &[&str] = &["sim", "gz_exact", "constant_plus_gm"];

fn imu_params() -> Vec<Param> {
    let mut v = Vec::new();
    v.push(
        Param::string(
            "imu.bias_model",
            Check::OneOf(&crate::config::BiasModel::NAMES),
            "How turn-on and dynamic bias combine on every axis: gz_exact = Gazebo's single Gauss-Markov state (the turn-on bias decays with the correlation time); constant_plus_gm = a random constant turn-on bias plus a separate in-run Gauss-Markov bias starting at zero (a real sensor, KF-GINS)",
            |c| c.imu.bias_model.name().into(),
            |c, v| {
                c.imu.bias_model = crate::config::BiasModel::parse(v).ok_or_else(|| format!("imu.bias_model: unknown model '{v}'"))?;
                Ok(())
            },
        )
        .startup_only(),
    );
    // (group, unit, |value| range, non-negative range, quantization range)
    for (gi, group, unit, signed, nonneg) in [(0usize, "gyro", "rad/s", (-1.0, 1.0), (0.0, 1.0)), (1, "accel", "m/s^2", (-10.0, 10.0), (0.0, 10.0))] {
        let sensor = if gi == 0 { "Gyro" } else { "Accelerometer" };
        for (ai, axis) in ["x", "y", "z"].iter().enumerate() {
            for f in NoiseField::ALL {
                let (u, range) = match f {
                    NoiseField::Mean | NoiseField::BiasMean => (unit, signed),
                    NoiseField::DynBiasTau => ("s", (0.0, 1e6)),
                    _ => (unit, nonneg),
                };
                let sel = move |c: &SimConfig| if gi == 0 { c.imu.gyro[ai] } else { c.imu.accel[ai] };
                v.push(Param::double(
                    format!("imu.{group}.{axis}.{}", f.name()),
                    u,
                    range,
                    format!("{sensor} {axis}: {}", f.describe()),
                    move |c| f.value(&sel(c)),
                    move |c, x| {
                        let p = if gi == 0 { &mut c.imu.gyro[ai] } else { &mut c.imu.accel[ai] };
                        *f.slot(p) = x;
                    },
                ));
            }
        }
        for (ai, axis) in ["x", "y", "z"].iter().enumerate() {
            v.push(Param::double(
                format!("imu.{group}.scale_factor.{axis}"),
                "",
                (-0.1, 0.1),
                format!("{sensor} {axis} scale-factor error, fraction (0.002 = 0.2 %)"),
                move |c| if gi == 0 { c.imu.gyro_errors.scale_factor[ai] } else { c.imu.accel_errors.scale_factor[ai] },
                move |c, x| if gi == 0 { c.imu.gyro_errors.scale_factor[ai] = x } else { c.imu.accel_errors.scale_factor[ai] = x },
            ));
        }
        for (mi, m) in ["xy", "xz", "yx", "yz", "zx", "zy"].iter().enumerate() {
            v.push(Param::double(
                format!("imu.{group}.misalignment.{m}"),
                "rad",
                (-0.1, 0.1),
                format!("{sensor} axis misalignment, element M[{}][{}] of y = (I + S + M) x", &m[0..1], &m[1..2]),
                move |c| if gi == 0 { c.imu.gyro_errors.misalignment[mi] } else { c.imu.accel_errors.misalignment[mi] },
                move |c, x| if gi == 0 { c.imu.gyro_errors.misalignment[mi] = x } else { c.imu.accel_errors.misalignment[mi] = x },
            ));
        }
        if gi == 0 {
            for (k, e) in ["xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"].iter().enumerate() {
                v.push(Param::double(
                    format!("imu.gyro.g_sensitivity.{e}"),
                    "(rad/s)/(m/s^2)",
                    (-1e-2, 1e-2),
                    format!("Gyro g-sensitivity G[{}][{}]: rate error on gyro {} per unit specific force along {}", &e[0..1], &e[1..2], &e[0..1], &e[1..2]),
                    move |c| c.imu.gyro_g_sensitivity[k],
                    move |c, x| c.imu.gyro_g_sensitivity[k] = x,
                ));
            }
        }
    }
    v
}

const TRUTH_SOURCES: &[&str] = &["scenario", "topic"];
const TRUTH_FRAMES: &[&str] = &["enu_flu", "ned_frd"];
const VELOCITY_FRAMES: &[&str] = &["body", "world"];
const VELOCITY_SOURCES: &[&str] = &["position", "twist"];

/// `truth.*`: where the truth comes from, and following a live vehicle
/// ([`crate::sim::follow`]). All start-up only.
fn truth_params() -> Vec<Param> {
    use crate::sim::follow::{SIM_GRAVITY_RANGE, SMOOTHING_DEGREE_RANGE, SMOOTHING_WINDOW_RANGE_S, TIMEOUT_RANGE_S};
    let max_lat = crate::sim::trajectory::MAX_ORIGIN_LAT_DEG;
    let (deg_lo, deg_hi) = SMOOTHING_DEGREE_RANGE;
    vec![
        Param::string(
            "truth.source",
            Check::OneOf(TRUTH_SOURCES),
            "Truth: scenario = the built-in scenario; topic = follow a live vehicle from truth.odometry_topic (and truth.imu_topic)",
            |c| match c.truth.source {
                TruthSourceKind::Scenario => "scenario".into(),
                TruthSourceKind::Topic => "topic".into(),
            },
            |c, v| {
                c.truth.source = if v == "topic" { TruthSourceKind::Topic } else { TruthSourceKind::Scenario };
                Ok(())
            },
        ),
        Param::string("truth.odometry_topic", Check::AnyString, "nav_msgs/Odometry of the vehicle's true motion (Gazebo OdometryPublisher via ros_gz_bridge)", |c| c.truth.odometry_topic.clone(), |c, v| {
            c.truth.odometry_topic = v.into();
            Ok(())
        }),
        Param::string(
            "truth.frame",
            Check::OneOf(TRUTH_FRAMES),
            "Axes of the truth streams: enu_flu = ROS REP-103 world ENU, body FLU (Gazebo); ned_frd = world NED, body FRD",
            |c| match c.truth.frame {
                FrameConvention::EnuFlu => "enu_flu".into(),
                FrameConvention::NedFrd => "ned_frd".into(),
            },
            |c, v| {
                c.truth.frame = if v == "ned_frd" { FrameConvention::NedFrd } else { FrameConvention::EnuFlu };
                Ok(())
            },
        ),
        Param::string(
            "truth.velocity_source",
            Check::OneOf(VELOCITY_SOURCES),
            "Truth velocity: position = differentiate the pose (no lag); twist = the odometry twist (Gazebo averages it over 10 physics steps)",
            |c| match c.truth.velocity_source {
                VelocitySource::Position => "position".into(),
                VelocitySource::Twist => "twist".into(),
            },
            |c, v| {
                c.truth.velocity_source = if v == "twist" { VelocitySource::Twist } else { VelocitySource::Position };
                Ok(())
            },
        ),
        Param::string(
            "truth.velocity_frame",
            Check::OneOf(VELOCITY_FRAMES),
            "Frame of the odometry twist's linear velocity: body = child frame (REP-105, Gazebo); world = the pose's frame",
            |c| match c.truth.velocity_frame {
                VelocityFrame::Body => "body".into(),
                VelocityFrame::World => "world".into(),
            },
            |c, v| {
                c.truth.velocity_frame = if v == "world" { VelocityFrame::World } else { VelocityFrame::Body };
                Ok(())
            },
        ),
        Param::double(
            "truth.origin_lat_deg",
            "deg",
            (-max_lat, max_lat),
            "WGS-84 latitude of the truth world frame's origin (Gazebo <spherical_coordinates>)",
            |c| c.truth.origin_lat_deg,
            |c, v| c.truth.origin_lat_deg = v,
        ),
        Param::double("truth.origin_lon_deg", "deg", (-180.0, 180.0), "WGS-84 longitude of the truth world frame's origin", |c| c.truth.origin_lon_deg, |c, v| {
            c.truth.origin_lon_deg = v
        }),
        Param::double(
            "truth.origin_alt_m",
            "m",
            crate::sim::trajectory::ORIGIN_H_RANGE_M,
            "WGS-84 ellipsoidal height of the truth world frame's origin",
            |c| c.truth.origin_alt_m,
            |c, v| c.truth.origin_alt_m = v,
        ),
        Param::string("truth.imu_topic", Check::AnyString, "Noiseless sensor_msgs/Imu of the followed vehicle; empty = derive specific force and rate from the odometry", |c| c.truth.imu_topic.clone(), |c, v| {
            c.truth.imu_topic = v.into();
            Ok(())
        }),
        Param::boolean(
            "truth.imu_earth_terms",
            "Add Earth rate, Coriolis and the WGS-84 gravity correction to the followed IMU (Gazebo's world is flat and does not rotate)",
            |c| c.truth.imu_earth_terms,
            |c, v| c.truth.imu_earth_terms = v,
        ),
        Param::double("truth.sim_gravity_mps2", "m/s^2", SIM_GRAVITY_RANGE, "Gravity magnitude of the followed simulator's world (Gazebo <gravity>)", |c| c.truth.sim_gravity_mps2, |c, v| {
            c.truth.sim_gravity_mps2 = v
        }),
        Param::boolean(
            "truth.resample_to_imu_rate",
            "Followed truth: sample the IMU at imu_rate_hz (true) or at the truth stream's own rate (false)",
            |c| c.truth.resample_to_imu_rate,
            |c, v| c.truth.resample_to_imu_rate = v,
        ),
        Param::double(
            "truth.timeout_s",
            "s",
            TIMEOUT_RANGE_S,
            "Followed truth older than this is reported stale; backward stamps consistent for this long count as a simulator restart",
            |c| c.truth.timeout_s,
            |c, v| c.truth.timeout_s = v,
        ),
        Param::double(
            "truth.smoothing_window_s",
            "s",
            SMOOTHING_WINDOW_RANGE_S,
            "Full width of the local polynomial fit that differentiates the followed truth; delays the truth by half of it (plus one sample period), and must hold truth.smoothing_degree + 1 samples",
            |c| c.truth.smoothing_window_s,
            |c, v| c.truth.smoothing_window_s = v,
        ),
        Param::integer(
            "truth.smoothing_degree",
            "",
            (i64::from(deg_lo), i64::from(deg_hi)),
            "Degree of that polynomial (higher: smaller truncation error and wider bandwidth, more noise)",
            |c| i64::from(c.truth.smoothing_degree),
            move |c, v| c.truth.smoothing_degree = v.clamp(i64::from(deg_lo), i64::from(deg_hi)) as u32,
        ),
    ]
    .into_iter()
    .map(Param::startup_only)
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique() {
        let mut names: Vec<&str> = params().iter().map(|p| p.name.as_str()).collect();
        let n = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
        // 13 general (with use_sim_time and publish_batch_ms) + 7 GPS + imu.bias_model + 2 x (21 noise
        // + 3 SF + 6 misalignment) + 9 g-sensitivity + 15 truth + 3 INS outputs + 21 INS filter (9
        // structure with ins.imu.bias_model, 12 GPS aiding).
        assert_eq!(n, 13 + 7 + 1 + 2 * 30 + 9 + 15 + 3 + 21);
    }

    #[test]
    fn reason_format_matches_the_issue() {
        let cfg = SimConfig::default();
        let e = validate(&cfg, "SIM_GPS_POS_STD", &ParamValue::Double(f64::NAN)).unwrap_err();
        assert_eq!(e, "SIM_GPS_POS_STD must be a finite number in [0, 100] m, got NaN; keeping 0.2");
    }

    #[test]
    fn suggestions() {
        assert!(unknown("sim_gps_pos_std").contains("did you mean 'SIM_GPS_POS_STD'"));
        assert!(unknown("imu.gyro.x.stdev").contains("imu.gyro.x.stddev"));
        assert!(!unknown("completely_different_thing").contains("did you mean"));
    }
}
