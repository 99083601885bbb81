//! IMU grade presets: human-readable files in `params/`, in datasheet units,
//! embedded in the binary and converted to SI once ([`super::units`]).
//!
//! | name | file | what |
//! |---|---|---|
//! | `x500` (default) | `params/x500_imu.sdf` | the SDF noise block of seed 000 section 4 |
//! | `consumer` | `params/consumer.yaml` | low-cost MEMS, seed 000 section 3 |
//! | `tactical` | `params/tactical.yaml` | HG4930-class MEMS, seed 000 section 3 |
//! | `navigation` | `params/navigation.yaml` | FOG/RLG class, seed 000 section 3 |
//! | `adis16495` | `params/adis16495.yaml` | seed 001 Table 1 |
//!
//! A user preset is a YAML file of the same form; `imu_preset` accepts its
//! path (anything ending in `.yaml`/`.yml` or containing a `/`).
//!
//! ## Deterministic MEMS errors: magnitude from the file, sign from the seed
//!
//! A datasheet gives scale factor, misalignment and g-sensitivity as `+-x`
//! figures. A single number in a preset is such a figure: every element gets
//! magnitude `x` and a sign drawn **once per seed** from the dedicated stream
//! [`crate::rng::streams::IMU_UNIT`] (27 signs in a fixed order: gyro scale
//! factor x y z, gyro misalignment xy xz yx yz zx zy, gyro g-sensitivity
//! row-major, accel scale factor, accel misalignment), so each seed is one
//! unit off the production line, exactly reproducible, with the datasheet's
//! magnitude. This mirrors Gazebo's treatment of `bias_mean` (fixed
//! magnitude, random sign). A list gives the actual errors of one unit and is
//! used as written. [`preset`] (no seed) gives the all-positive unit.
//! The resulting [`ImuModelConfig`] always holds the actual errors.

use rand::Rng;
use serde::Deserialize;

use super::units::{self, AxisNoiseSpec};
use super::{sdf, BiasModel, ConfigError, ImuModelConfig, NoiseParams, TriadErrors};
use crate::rng;

/// Names of the built-in presets.
pub const PRESETS: &[&str] = &["x500", "consumer", "tactical", "navigation", "adis16495"];

/// The node's default IMU.
pub const DEFAULT_PRESET: &str = "x500";

const X500_SDF: &str = include_str!("../../params/x500_imu.sdf");
const CONSUMER_YAML: &str = include_str!("../../params/consumer.yaml");
const TACTICAL_YAML: &str = include_str!("../../params/tactical.yaml");
const NAVIGATION_YAML: &str = include_str!("../../params/navigation.yaml");
const ADIS16495_YAML: &str = include_str!("../../params/adis16495.yaml");

const fn x500_axis(stddev: f64, dynamic_bias_stddev: f64) -> NoiseParams {
    NoiseParams {
        mean: 0.0,
        stddev,
        bias_mean: 0.0,
        bias_stddev: 0.0,
        dynamic_bias_stddev,
        dynamic_bias_correlation_time: 400.0,
        precision: 0.0,
    }
}

/// The x500 IMU of `params/x500_imu.sdf` as a constant, so that
/// `SimConfig::default()` needs no parsing. A test pins it to the file.
pub const X500_IMU: ImuModelConfig = ImuModelConfig {
    bias_model: BiasModel::GzExact,
    gyro: [x500_axis(0.0000436, 0.00000727); 3],
    accel: [x500_axis(0.000196, 0.000049); 3],
    gyro_errors: TriadErrors { scale_factor: [0.0; 3], misalignment: [0.0; 6] },
    accel_errors: TriadErrors { scale_factor: [0.0; 3], misalignment: [0.0; 6] },
    gyro_g_sensitivity: [0.0; 9],
};

/// The update rate of the x500 block [Hz].
pub const X500_RATE_HZ: f64 = 250.0;

/// The text of a built-in preset file (SDF for `x500`, YAML otherwise).
pub fn embedded_text(name: &str) -> Option<&'static str> {
    match name {
        "x500" => Some(X500_SDF),
        "consumer" => Some(CONSUMER_YAML),
        "tactical" => Some(TACTICAL_YAML),
        "navigation" => Some(NAVIGATION_YAML),
        "adis16495" => Some(ADIS16495_YAML),
        _ => None,
    }
}

/// Whether an `imu_preset` value names a file rather than a built-in preset.
pub fn is_preset_path(name: &str) -> bool {
    name.contains('/') || name.ends_with(".yaml") || name.ends_with(".yml") || name.ends_with(".sdf")
}

/// A preset resolved into SI.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedPreset {
    pub imu: ImuModelConfig,
    /// The rate the preset fixes (SDF `update_rate`), if any. Datasheet
    /// presets fix none: they are converted at the run's rate.
    pub update_rate_hz: Option<f64>,
}

/// The preset `name` (built-in name or file path) at `imu_rate_hz`, with the
/// deterministic errors at their datasheet magnitude and positive sign.
pub fn preset(name: &str, imu_rate_hz: f64) -> Result<ImuModelConfig, ConfigError> {
    load(name, imu_rate_hz, None).map(|p| p.imu)
}

/// The preset `name` at `imu_rate_hz` for the unit of seed `seed` (signs of
/// the deterministic errors drawn from the seed; see the module docs).
pub fn preset_for_seed(name: &str, imu_rate_hz: f64, seed: u64) -> Result<ImuModelConfig, ConfigError> {
    load(name, imu_rate_hz, Some(seed)).map(|p| p.imu)
}

/// Load and convert a preset; `seed: None` gives all-positive signs.
pub fn load(name: &str, imu_rate_hz: f64, seed: Option<u64>) -> Result<LoadedPreset, ConfigError> {
    let preset_err = |reason: String| ConfigError::Preset { name: name.into(), reason };
    if name == "x500" {
        let s = sdf::parse_sdf(X500_SDF, "params/x500_imu.sdf (embedded)", None)?;
        return Ok(LoadedPreset { imu: s.imu.imu, update_rate_hz: s.imu.update_rate_hz });
    }
    let (text, label): (std::borrow::Cow<str>, String) = if let Some(t) = embedded_text(name) {
        (t.into(), format!("params/{name}.yaml (embedded)"))
    } else if is_preset_path(name) {
        if name.ends_with(".sdf") {
            return Err(preset_err("this is an SDF file: give it as imu_sdf, not imu_preset".into()));
        }
        let t = std::fs::read_to_string(name).map_err(|source| ConfigError::Io { file: name.into(), source })?;
        (t.into(), name.to_string())
    } else {
        return Err(preset_err(format!("unknown preset; built-in presets: {}; or give the path of a preset YAML file", PRESETS.join(", "))));
    };
    let file = parse_preset_yaml(&text, &label)?;
    let imu = file.to_imu_model(imu_rate_hz, seed).map_err(|reason| ConfigError::Preset { name: label.clone(), reason })?;
    Ok(LoadedPreset { imu, update_rate_hz: None })
}

/// Parse a datasheet preset file.
pub fn parse_preset_yaml(text: &str, file: &str) -> Result<DatasheetPreset, ConfigError> {
    serde_yaml_ng::from_str(text).map_err(|e| {
        let loc = e.location();
        ConfigError::Yaml { file: file.into(), line: loc.as_ref().map(|l| l.line()), col: loc.as_ref().map(|l| l.column()), reason: e.to_string() }
    })
}

/// A number for every element, or a list with one value per element.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Figure {
    /// A datasheet figure: the same magnitude for every element (for the
    /// deterministic errors: sign drawn per seed).
    All(f64),
    /// One value per element, used as written.
    Each(Vec<f64>),
}

/// A datasheet preset file (`params/*.yaml`). Keys carry their units.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasheetPreset {
    pub name: String,
    /// How the simulated turn-on bias and bias instability combine (default
    /// `gz_exact`, Gazebo's model; see [`BiasModel`]).
    #[serde(default)]
    pub bias_model: BiasModel,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub sources: Vec<String>,
    #[serde(default)]
    pub gyro: GyroSpec,
    #[serde(default)]
    pub accel: AccelSpec,
}

/// Gyro datasheet figures. Give at most one unit variant of each quantity.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GyroSpec {
    /// Angle random walk [deg/sqrt(h)].
    pub arw_deg_per_sqrt_h: Option<Figure>,
    /// Rate noise density [deg/s/sqrt(Hz)].
    pub noise_density_deg_per_s_per_sqrt_hz: Option<Figure>,
    /// Rate noise density [deg/h/sqrt(Hz)].
    pub noise_density_deg_per_h_per_sqrt_hz: Option<Figure>,
    /// Constant turn-on bias [deg/h].
    pub bias_deg_per_h: Option<Figure>,
    /// Constant turn-on bias [deg/s].
    pub bias_deg_per_s: Option<Figure>,
    /// In-run bias instability [deg/h] (Gauss-Markov steady-state spread).
    pub bias_instability_deg_per_h: Option<Figure>,
    /// In-run bias instability [deg/s].
    pub bias_instability_deg_per_s: Option<Figure>,
    /// Correlation time of the bias instability [s].
    pub bias_correlation_time_s: Option<Figure>,
    /// Scale-factor error [ppm].
    pub scale_factor_ppm: Option<Figure>,
    /// Scale-factor error [%].
    pub scale_factor_percent: Option<Figure>,
    /// Axis misalignment [deg], elements xy xz yx yz zx zy.
    pub misalignment_deg: Option<Figure>,
    /// G-sensitivity [deg/s/g], 9 elements row-major.
    pub g_sensitivity_deg_per_s_per_g: Option<Figure>,
    /// G-sensitivity [deg/h/g], 9 elements row-major.
    pub g_sensitivity_deg_per_h_per_g: Option<Figure>,
}

/// Accelerometer datasheet figures. Give at most one unit variant of each.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AccelSpec {
    /// Velocity random walk [m/s/sqrt(h)].
    pub vrw_m_per_s_per_sqrt_h: Option<Figure>,
    /// Noise density [ug/sqrt(Hz)].
    pub noise_density_ug_per_sqrt_hz: Option<Figure>,
    /// Noise density [mg/sqrt(Hz)].
    pub noise_density_mg_per_sqrt_hz: Option<Figure>,
    /// Constant turn-on bias [mg].
    pub bias_mg: Option<Figure>,
    /// Constant turn-on bias [ug].
    pub bias_ug: Option<Figure>,
    /// In-run bias instability [mg].
    pub bias_instability_mg: Option<Figure>,
    /// In-run bias instability [ug].
    pub bias_instability_ug: Option<Figure>,
    /// Correlation time of the bias instability [s].
    pub bias_correlation_time_s: Option<Figure>,
    /// Scale-factor error [ppm].
    pub scale_factor_ppm: Option<Figure>,
    /// Scale-factor error [%].
    pub scale_factor_percent: Option<Figure>,
    /// Axis misalignment [deg], elements xy xz yx yz zx zy.
    pub misalignment_deg: Option<Figure>,
}

type Conv = fn(f64) -> f64;

/// The one given variant of a quantity, converted, as `N` values plus
/// whether it was a single figure (signs to be drawn).
fn pick<const N: usize>(group: &str, variants: &[(&str, &Option<Figure>, Conv)]) -> Result<Option<([f64; N], bool)>, String> {
    let given: Vec<_> = variants.iter().filter(|(_, v, _)| v.is_some()).collect();
    if given.len() > 1 {
        let names: Vec<String> = given.iter().map(|(n, _, _)| format!("{group}.{n}")).collect();
        return Err(format!("give only one of {}", names.join(", ")));
    }
    let Some((key, Some(fig), conv)) = given.first().map(|t| **t) else { return Ok(None) };
    let mut out = [0.0; N];
    let single = match fig {
        Figure::All(v) => {
            out = [conv(*v); N];
            true
        }
        Figure::Each(list) => {
            if list.len() != N {
                return Err(format!("{group}.{key}: expected one number or a list of {N}, got a list of {}", list.len()));
            }
            for (o, v) in out.iter_mut().zip(list) {
                *o = conv(*v);
            }
            false
        }
    };
    if let Some(bad) = out.iter().find(|v| !v.is_finite()) {
        return Err(format!("{group}.{key}: values must be finite, got {bad}"));
    }
    Ok(Some((out, single)))
}

fn id(v: f64) -> f64 {
    v
}

impl DatasheetPreset {
    /// Convert to SI at `imu_rate_hz`. `seed` draws the signs of single-figure
    /// deterministic errors; `None` leaves them positive.
    pub fn to_imu_model(&self, imu_rate_hz: f64, seed: Option<u64>) -> Result<ImuModelConfig, String> {
        // 27 signs in the documented order; drawn all at once so that the
        // presence of one key never shifts the signs of another.
        let mut signs = [1.0f64; 27];
        if let Some(seed) = seed {
            let mut r = rng::stream(seed, rng::streams::IMU_UNIT);
            for s in signs.iter_mut() {
                *s = if r.random::<bool>() { 1.0 } else { -1.0 };
            }
        }
        let apply_signs = |vals: Option<([f64; 9], bool)>, first: usize, n: usize| -> Vec<f64> {
            match vals {
                None => vec![0.0; n],
                Some((v, true)) => (0..n).map(|i| v[i] * signs[first + i]).collect(),
                Some((v, false)) => v[..n].to_vec(),
            }
        };
        let g = &self.gyro;
        let a = &self.accel;
        let mut imu = ImuModelConfig { bias_model: self.bias_model, ..ImuModelConfig::default() };

        let gyro_white = pick::<3>(
            "gyro",
            &[
                ("arw_deg_per_sqrt_h", &g.arw_deg_per_sqrt_h, units::deg_per_sqrt_h_to_rad_per_s_per_sqrt_hz as Conv),
                ("noise_density_deg_per_s_per_sqrt_hz", &g.noise_density_deg_per_s_per_sqrt_hz, units::deg_per_s_per_sqrt_hz_to_rad_per_s_per_sqrt_hz),
                ("noise_density_deg_per_h_per_sqrt_hz", &g.noise_density_deg_per_h_per_sqrt_hz, units::deg_per_h_per_sqrt_hz_to_rad_per_s_per_sqrt_hz),
            ],
        )?;
        let gyro_bias = pick::<3>("gyro", &[("bias_deg_per_h", &g.bias_deg_per_h, units::deg_per_h_to_rad_per_s as Conv), ("bias_deg_per_s", &g.bias_deg_per_s, units::deg_per_s_to_rad_per_s)])?;
        let gyro_bi = pick::<3>(
            "gyro",
            &[
                ("bias_instability_deg_per_h", &g.bias_instability_deg_per_h, units::deg_per_h_to_rad_per_s as Conv),
                ("bias_instability_deg_per_s", &g.bias_instability_deg_per_s, units::deg_per_s_to_rad_per_s),
            ],
        )?;
        let gyro_tau = pick::<3>("gyro", &[("bias_correlation_time_s", &g.bias_correlation_time_s, id as Conv)])?;
        imu.gyro = axes("gyro", imu_rate_hz, self.bias_model, gyro_white, gyro_bias, gyro_bi, gyro_tau)?;

        let accel_white = pick::<3>(
            "accel",
            &[
                ("vrw_m_per_s_per_sqrt_h", &a.vrw_m_per_s_per_sqrt_h, units::m_per_s_per_sqrt_h_to_m_per_s2_per_sqrt_hz as Conv),
                ("noise_density_ug_per_sqrt_hz", &a.noise_density_ug_per_sqrt_hz, units::ug_per_sqrt_hz_to_m_per_s2_per_sqrt_hz),
                ("noise_density_mg_per_sqrt_hz", &a.noise_density_mg_per_sqrt_hz, units::mg_per_sqrt_hz_to_m_per_s2_per_sqrt_hz),
            ],
        )?;
        let accel_bias = pick::<3>("accel", &[("bias_mg", &a.bias_mg, units::mg_to_m_per_s2 as Conv), ("bias_ug", &a.bias_ug, units::ug_to_m_per_s2)])?;
        let accel_bi = pick::<3>(
            "accel",
            &[("bias_instability_mg", &a.bias_instability_mg, units::mg_to_m_per_s2 as Conv), ("bias_instability_ug", &a.bias_instability_ug, units::ug_to_m_per_s2)],
        )?;
        let accel_tau = pick::<3>("accel", &[("bias_correlation_time_s", &a.bias_correlation_time_s, id as Conv)])?;
        imu.accel = axes("accel", imu_rate_hz, self.bias_model, accel_white, accel_bias, accel_bi, accel_tau)?;

        let pad = |v: Option<([f64; 3], bool)>| v.map(|(x, s)| ([x[0], x[1], x[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], s));
        let pad6 = |v: Option<([f64; 6], bool)>| v.map(|(x, s)| ([x[0], x[1], x[2], x[3], x[4], x[5], 0.0, 0.0, 0.0], s));

        let sf = pick::<3>("gyro", &[("scale_factor_ppm", &g.scale_factor_ppm, units::ppm_to_fraction as Conv), ("scale_factor_percent", &g.scale_factor_percent, units::percent_to_fraction)])?;
        imu.gyro_errors.scale_factor.copy_from_slice(&apply_signs(pad(sf), 0, 3));
        let mis = pick::<6>("gyro", &[("misalignment_deg", &g.misalignment_deg, units::deg_to_rad as Conv)])?;
        imu.gyro_errors.misalignment.copy_from_slice(&apply_signs(pad6(mis), 3, 6));
        let gs = pick::<9>(
            "gyro",
            &[
                ("g_sensitivity_deg_per_s_per_g", &g.g_sensitivity_deg_per_s_per_g, units::deg_per_s_per_g_to_rad_per_s_per_m_per_s2 as Conv),
                ("g_sensitivity_deg_per_h_per_g", &g.g_sensitivity_deg_per_h_per_g, units::deg_per_h_per_g_to_rad_per_s_per_m_per_s2),
            ],
        )?;
        imu.gyro_g_sensitivity.copy_from_slice(&apply_signs(gs, 9, 9));
        let sf = pick::<3>("accel", &[("scale_factor_ppm", &a.scale_factor_ppm, units::ppm_to_fraction as Conv), ("scale_factor_percent", &a.scale_factor_percent, units::percent_to_fraction)])?;
        imu.accel_errors.scale_factor.copy_from_slice(&apply_signs(pad(sf), 18, 3));
        let mis = pick::<6>("accel", &[("misalignment_deg", &a.misalignment_deg, units::deg_to_rad as Conv)])?;
        imu.accel_errors.misalignment.copy_from_slice(&apply_signs(pad6(mis), 21, 6));
        Ok(imu)
    }
}

fn axes(
    group: &str,
    rate_hz: f64,
    model: BiasModel,
    white: Option<([f64; 3], bool)>,
    bias: Option<([f64; 3], bool)>,
    instability: Option<([f64; 3], bool)>,
    tau: Option<([f64; 3], bool)>,
) -> Result<[NoiseParams; 3], String> {
    let v = |x: Option<([f64; 3], bool)>, i: usize| x.map_or(0.0, |(a, _)| a[i]);
    let mut out = [NoiseParams::default(); 3];
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let spec = AxisNoiseSpec { white_density: v(white, i), turn_on_bias: v(bias, i), bias_instability: v(instability, i), bias_correlation_time_s: v(tau, i), model };
        out[i] = units::noise_params_from_spec(&spec, rate_hz).map_err(|e| format!("{group} {axis}: {e}"))?;
    }
    Ok(out)
}
