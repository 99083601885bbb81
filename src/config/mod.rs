//! Configuration: the parameter tree of the simulator, in SI units.
//!
//! Datasheet units (deg/h, mg, ug/sqrt(Hz), ppm, deg/sqrt(h)) appear only in
//! the preset files under `params/` and are converted here, once
//! (`units.rs`). The runtime parameter registry (`params.rs`) maps the dotted
//! ROS parameter names onto these fields with their ranges and validation;
//! `sdf.rs` reads Gazebo `<noise>` blocks; `file.rs` reads the ROS 2
//! `node: ros__parameters:` YAML format.

use serde::{Deserialize, Serialize};

/// Gazebo SDF `<noise type="gaussian">` parameters of one axis, SI units,
/// exactly the SDF semantics (see interfaces.md section 1): `stddev` is a
/// per-sample standard deviation; `dynamic_bias_stddev` drives the
/// Gauss-Markov bias (steady-state spread `sb * sqrt(tau/2)`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseParams {
    pub mean: f64,
    pub stddev: f64,
    pub bias_mean: f64,
    pub bias_stddev: f64,
    pub dynamic_bias_stddev: f64,
    pub dynamic_bias_correlation_time: f64,
    /// Quantization step; 0 = none (SDF `precision`, type gaussian_quantized).
    pub precision: f64,
}

/// Deterministic MEMS errors of one sensor triad (seed 001, eq. 2), applied as
/// `y = (I + diag(scale_factor) + M) x [+ G a]` before the SDF noise.
/// Values are the actual errors of this unit (dimensionless / rad / (rad/s)/(m/s^2)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct TriadErrors {
    /// Scale-factor error per axis (fraction; 0.002 = 0.2 %).
    pub scale_factor: [f64; 3],
    /// Axis misalignment: small angles [rad] forming the off-diagonal of M,
    /// ordered (xy, xz, yx, yz, zx, zy): M[0][1], M[0][2], M[1][0], M[1][2], M[2][0], M[2][1].
    pub misalignment: [f64; 6],
}

/// How a sensor's bias evolves, in the simulator (`imu.bias_model`) and in
/// the filter's assumed IMU (`ins.imu.bias_model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BiasModel {
    /// gz-sensors exactly: one Gauss-Markov state whose initial value is the
    /// turn-on draw, `b <- exp(-dt/tau) b + N(0, sbd)`, so the turn-on bias
    /// decays towards zero with the correlation time (when a dynamic bias is
    /// configured; without one the turn-on bias is constant).
    #[default]
    GzExact,
    /// A real sensor (and KF-GINS's reading of its options): the turn-on
    /// bias is a random constant for the whole run, plus a separate in-run
    /// Gauss-Markov part (`dynamic_bias_*`) that starts at zero at switch-on.
    /// Nothing decays the turn-on value.
    ConstantPlusGm,
}

impl BiasModel {
    /// The parameter-file names, in declaration order.
    pub const NAMES: [&'static str; 2] = ["gz_exact", "constant_plus_gm"];

    pub fn name(self) -> &'static str {
        match self {
            BiasModel::GzExact => Self::NAMES[0],
            BiasModel::ConstantPlusGm => Self::NAMES[1],
        }
    }

    pub fn parse(s: &str) -> Option<BiasModel> {
        match s {
            "gz_exact" => Some(BiasModel::GzExact),
            "constant_plus_gm" => Some(BiasModel::ConstantPlusGm),
            _ => None,
        }
    }
}

/// The whole IMU error model, SI units, body FRD axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ImuModelConfig {
    /// How the turn-on bias and the dynamic bias combine (all six axes).
    pub bias_model: BiasModel,
    /// Gyro noise per axis x, y, z [rad/s].
    pub gyro: [NoiseParams; 3],
    /// Accelerometer noise per axis x, y, z [m/s^2].
    pub accel: [NoiseParams; 3],
    pub gyro_errors: TriadErrors,
    pub accel_errors: TriadErrors,
    /// Gyro g-sensitivity matrix G [(rad/s)/(m/s^2)], row-major, multiplies
    /// the true specific force.
    pub gyro_g_sensitivity: [f64; 9],
}

/// How jamming shows at the receiver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum JamMode {
    /// No fix at all (NavSatFix NO_FIX, NaN position, no velocity).
    #[default]
    Denied,
    /// A much worse fix (PX4 failure injection "garbage").
    Degraded,
}

/// GPS receiver model, SI units. Field names follow the PX4 parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpsConfig {
    /// SIM_GPS_POS_STD: horizontal position noise, per axis (north, east) [m].
    pub pos_std_m: f64,
    /// SIM_GPS_ALT_STD: vertical position noise [m].
    pub alt_std_m: f64,
    /// SIM_GPS_VXY_STD: horizontal velocity noise per axis [m/s].
    pub vxy_std_m_s: f64,
    /// SIM_GPS_VZ_STD: vertical velocity noise [m/s].
    pub vz_std_m_s: f64,
    /// SIM_GPS_JAM.
    pub jam: bool,
    /// SIM_GPS_JAM_MODE.
    pub jam_mode: JamMode,
    /// Satellites reported when not jammed (PX4 SIM_GPS_USED default 10).
    pub num_sats: u8,
}

impl Default for GpsConfig {
    fn default() -> Self {
        Self {
            pos_std_m: 0.2,
            alt_std_m: 0.5,
            vxy_std_m_s: 0.06,
            vz_std_m_s: 0.158,
            jam: false,
            jam_mode: JamMode::Denied,
            num_sats: 10,
        }
    }
}

/// A scheduled jamming window in scenario time [s].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JamWindow {
    pub start_s: f64,
    pub end_s: f64,
    #[serde(default)]
    pub mode: JamMode,
}

/// ROS frame ids used by the adapter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrameIds {
    pub imu: String,
    pub gps: String,
    pub world: String,
    pub base: String,
}

impl Default for FrameIds {
    fn default() -> Self {
        Self { imu: "imu_link".into(), gps: "gps_link".into(), world: "map".into(), base: "base_link".into() }
    }
}

/// Where the IMU error model came from (parameters `imu_preset`, `imu_sdf`,
/// `imu_sdf_sensor`). Only informs; the model itself is [`SimConfig::imu`],
/// which later `imu.*` settings may have changed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuSource {
    /// Built-in preset name ([`presets::PRESETS`]) or path of a preset YAML
    /// file; empty when the model came from `sdf`.
    pub preset: String,
    /// Path of an SDF file (a `<sensor type="imu">` block or a whole
    /// model/world) the model was read from; empty if none.
    pub sdf: String,
    /// Name of the IMU sensor to take from `sdf` when it holds several.
    pub sdf_sensor: String,
}

impl Default for ImuSource {
    fn default() -> Self {
        Self { preset: presets::DEFAULT_PRESET.into(), sdf: String::new(), sdf_sensor: String::new() }
    }
}

/// Where the truth comes from (parameter `truth.source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TruthSourceKind {
    /// A built-in scenario (parameter `scenario`).
    #[default]
    Scenario,
    /// Follow a live vehicle: a `nav_msgs/Odometry` topic (and optionally a
    /// noiseless `sensor_msgs/Imu`), see [`crate::sim::follow`].
    Topic,
}

/// Axis convention of a followed truth stream (parameter `truth.frame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FrameConvention {
    /// ROS REP-103: world ENU, body FLU (what Gazebo and `ros_gz_bridge` publish).
    #[default]
    EnuFlu,
    /// World NED, body FRD (PX4 style).
    NedFrd,
}

/// Frame of the odometry's linear velocity (parameter `truth.velocity_frame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VelocityFrame {
    /// The child (body) frame, as REP-105 and `nav_msgs/Odometry` define it.
    #[default]
    Body,
    /// The world frame of the pose (some bridges and mocap drivers do this).
    World,
}

/// Where the followed truth's velocity comes from (parameter `truth.velocity_source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VelocitySource {
    /// Differentiate the pose's position (exact physics pose; no lag).
    #[default]
    Position,
    /// The odometry twist (Gazebo's OdometryPublisher averages it over 10
    /// physics steps, so it lags by about 5 steps).
    Twist,
}

/// Following a live truth stream (`truth.*` parameters; used when
/// `source == Topic`). SI units except the geodetic origin in degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TruthConfig {
    pub source: TruthSourceKind,
    /// `nav_msgs/Odometry` topic of the vehicle's true motion.
    pub odometry_topic: String,
    /// Axis convention of the odometry (and of the IMU's body axes).
    pub frame: FrameConvention,
    pub velocity_source: VelocitySource,
    /// Frame of the odometry twist's linear velocity (when `velocity_source == Twist`).
    pub velocity_frame: VelocityFrame,
    /// WGS-84 position of the local world frame's origin: latitude, longitude
    /// \[deg\] and ellipsoidal height \[m\] (Gazebo `<spherical_coordinates>`).
    pub origin_lat_deg: f64,
    pub origin_lon_deg: f64,
    pub origin_alt_m: f64,
    /// Noiseless `sensor_msgs/Imu` topic; empty = derive the IMU truth from the odometry.
    pub imu_topic: String,
    /// Add the Earth rate, Coriolis and transport terms and the WGS-84
    /// gravity correction to the followed IMU (Gazebo's world is flat and
    /// does not rotate).
    pub imu_earth_terms: bool,
    /// Gravity magnitude of the followed simulator's world [m/s^2] (Gazebo
    /// `<gravity>`, 9.8 in PX4's worlds).
    pub sim_gravity_mps2: f64,
    /// Sample the IMU at `imu_rate_hz` (true) or at the truth stream's own rate (false).
    pub resample_to_imu_rate: bool,
    /// Age of the newest truth sample after which the stream is reported
    /// stale, and the length of a consistent backward run of stamps after
    /// which the stream counts as restarted \[s\].
    pub timeout_s: f64,
    /// Full width of the local polynomial fit used to differentiate the truth \[s\].
    pub smoothing_window_s: f64,
    /// Degree of that polynomial (2..=4; 3 by default).
    pub smoothing_degree: u32,
}

impl Default for TruthConfig {
    fn default() -> Self {
        Self {
            source: TruthSourceKind::Scenario,
            odometry_topic: "/model/x500_0/odometry".into(),
            frame: FrameConvention::EnuFlu,
            velocity_source: VelocitySource::Position,
            velocity_frame: VelocityFrame::Body,
            origin_lat_deg: 47.397742,
            origin_lon_deg: 8.545594,
            origin_alt_m: 488.0,
            imu_topic: String::new(),
            imu_earth_terms: true,
            sim_gravity_mps2: 9.8,
            resample_to_imu_rate: true,
            timeout_s: 0.2,
            smoothing_window_s: 0.08,
            smoothing_degree: 3,
        }
    }
}

/// The simulator's full configuration.
///
/// `SimConfig::default()` is the node's default: the `drone_flight`
/// scenario with the x500 IMU noise of seed 000 ([`presets::X500_IMU`]) and
/// PX4's GPS noise defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Built-in scenario name (`stationary`, `straight_cruise`, `drone_flight`).
    pub scenario: String,
    pub seed: u64,
    pub imu_rate_hz: f64,
    pub gps_rate_hz: f64,
    pub imu: ImuModelConfig,
    /// Provenance of `imu` (preset / SDF file).
    pub imu_source: ImuSource,
    pub gps: GpsConfig,
    pub jam_windows: Vec<JamWindow>,
    pub frames: FrameIds,
    /// Truth source selection and following a live vehicle.
    pub truth: TruthConfig,
    /// The node's onboard-INS outputs (parameters `odom_rate_hz`,
    /// `px4_timestamp_zero`, `ins_heading_error_deg`).
    pub ins_outputs: InsOutputConfig,
    /// ROS `use_sim_time`: the node's clock is `/clock` (pacing, stamps and
    /// the truth stale check) instead of the system clock. Only the ROS
    /// adapter reads it.
    pub use_sim_time: bool,
    /// Pacing of the node's simulation task (parameter `publish_batch_ms`)
    /// \[ms\]: it wakes at most once per this period and emits every event due
    /// by then as one batch (stamps stay exact; an event leaves at most this
    /// late). 0 = one wake-up per event.
    pub publish_batch_ms: f64,
    /// The onboard navigation filter's settings (`ins.*` parameters), mapped
    /// onto `ins::InsConfig` by `InsConfig::for_sim`.
    pub ins: InsSettings,
}

/// Name of [`InsSettings::imu_spec`] for "the filter assumes the simulated IMU".
pub const INS_IMU_SPEC_SIM: &str = "sim";
/// Name of [`InsSettings::imu_spec`] for "the filter assumes `ins.imu.*`".
pub const INS_IMU_SPEC_CUSTOM: &str = "custom";

/// The user-facing settings of the onboard navigation filter (issue 3),
/// SI units. Everything else of `ins::InsConfig` keeps its default.
///
/// The filter's *assumed* IMU (`imu_spec`) is separate from the simulated
/// one, so a filter that believes a better (or worse) IMU than it has can be
/// studied:
/// - `"sim"` (default): exactly the simulated sensor's noise model;
/// - a preset name or preset file (as `imu_preset`): that grade's model,
///   converted at `imu_rate_hz`;
/// - `"custom"`: the `imu_*` values below, the same on every axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InsSettings {
    /// Error states: 15 (position, velocity, attitude, gyro and accel bias) or
    /// 21 (plus gyro and accel scale factors).
    pub states: u32,
    /// The filter's assumed IMU: `"sim"`, a preset, or `"custom"`.
    pub imu_spec: String,
    /// `custom`: gyro white-noise density (angle random walk) \[rad/s/sqrt(Hz)\].
    pub imu_gyro_noise_density: f64,
    /// `custom`: accelerometer white-noise density (velocity random walk) \[m/s^2/sqrt(Hz)\].
    pub imu_accel_noise_density: f64,
    /// `custom`: gyro bias 1 sigma, at switch-on and Gauss-Markov steady state \[rad/s\].
    pub imu_gyro_bias_std: f64,
    /// `custom`: accelerometer bias 1 sigma \[m/s^2\].
    pub imu_accel_bias_std: f64,
    /// `custom`: bias correlation time \[s\]; 0 = random constant.
    pub imu_bias_tau_s: f64,
    /// The filter's bias model: `"sim"` (default: the simulated sensor's
    /// `imu.bias_model`), `"gz_exact"` or `"constant_plus_gm"`
    /// ([`BiasModel`]); applies to every `imu_spec`.
    pub imu_bias_model: String,
    /// Innovation gate \[sigma\] (EKF2_GPS_P_GATE / EKF2_GPS_V_GATE).
    pub gate_sigma: f64,
    /// Fuse the GPS velocity.
    pub fuse_velocity: bool,
    /// Fuse the GPS height.
    pub fuse_vertical: bool,
    /// Quality checks (PX4 EKF2_REQ_EPH, _EPV, _SACC, _NSATS); 0 = off.
    pub req_eph_m: f64,
    pub req_epv_m: f64,
    pub req_sacc_m_s: f64,
    pub req_nsats: u32,
    /// Reject fixes whose receiver reports jamming.
    pub reject_jammed: bool,
    /// No horizontal position fused for this long -> dead reckoning \[s\].
    pub dead_reckoning_timeout_s: f64,
    /// ... -> horizontal position invalid (EKF2_NOAID_TOUT) \[s\].
    pub noaid_timeout_s: f64,
    /// Good fixes rejected by the gate for this long -> reset to GPS \[s\].
    pub gate_reset_timeout_s: f64,
    /// GPS back after an outage during which no horizontal position was
    /// fused for longer than this -> reset position and velocity to GPS
    /// (EKF2 `reset_timeout_max`, 7 s) \[s\].
    pub outage_reset_timeout_s: f64,
    /// Covariance propagation period \[s\]; 0 = every IMU sample.
    pub cov_predict_period_s: f64,
}

impl Default for InsSettings {
    /// The defaults of `ins::InsConfig`; the `custom` IMU values are the x500
    /// SDF block of seed 000 at 250 Hz (`ins::config::FilterImuSpec::default`):
    /// densities 4.36e-5 / sqrt(250) and 1.96e-4 / sqrt(250), bias sigma
    /// `dynamic_bias_stddev * sqrt(tau / 2)` with tau = 400 s.
    fn default() -> Self {
        Self {
            states: 15,
            imu_spec: INS_IMU_SPEC_SIM.into(),
            imu_gyro_noise_density: 4.36e-5 / 250f64.sqrt(),
            imu_accel_noise_density: 1.96e-4 / 250f64.sqrt(),
            imu_gyro_bias_std: 7.27e-6 * 200f64.sqrt(),
            imu_accel_bias_std: 4.9e-5 * 200f64.sqrt(),
            imu_bias_tau_s: 400.0,
            imu_bias_model: INS_IMU_SPEC_SIM.into(),
            gate_sigma: 5.0,
            fuse_velocity: true,
            fuse_vertical: true,
            req_eph_m: 3.0,
            req_epv_m: 5.0,
            req_sacc_m_s: 0.5,
            req_nsats: 6,
            reject_jammed: true,
            dead_reckoning_timeout_s: 1.0,
            noaid_timeout_s: 5.0,
            gate_reset_timeout_s: 7.0,
            outage_reset_timeout_s: 7.0,
            cov_predict_period_s: 0.0,
        }
    }
}

/// Outputs of the node's onboard INS (issue 3, "Outputs").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InsOutputConfig {
    /// Rate of `ins/odometry`, `/fmu/in/vehicle_visual_odometry` and
    /// `ins/status` [Hz] (on the scenario-time grid, at most the IMU rate).
    pub odom_rate_hz: f64,
    /// Send `timestamp = timestamp_sample = 0` to PX4 so it stamps the
    /// message on arrival (instead of the node's microseconds since start).
    pub px4_timestamp_zero: bool,
    /// 1-sigma error of the initial heading drawn around the true heading
    /// (`ins::align::heading_hint_from_truth`) [deg]; also the filter's
    /// initial heading std.
    pub heading_error_deg: f64,
}

impl Default for InsOutputConfig {
    fn default() -> Self {
        Self { odom_rate_hz: 50.0, px4_timestamp_zero: false, heading_error_deg: 2.0 }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            scenario: "drone_flight".into(),
            seed: 1,
            imu_rate_hz: 250.0,
            gps_rate_hz: 10.0,
            imu: presets::X500_IMU,
            imu_source: ImuSource::default(),
            gps: GpsConfig::default(),
            jam_windows: Vec::new(),
            frames: FrameIds::default(),
            truth: TruthConfig::default(),
            ins_outputs: InsOutputConfig::default(),
            use_sim_time: false,
            publish_batch_ms: 4.0,
            ins: InsSettings::default(),
        }
    }
}

impl SimConfig {
    /// The node's default configuration (same as `SimConfig::default()`).
    pub fn node_default() -> Self {
        Self::default()
    }
}

/// A problem in the configuration: which file (or the command line), which
/// element or parameter, where, and why. Start-up stops on any of these.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// An SDF file that cannot be used. `element` is the element path from
    /// the document root (`sensor/imu/angular_velocity/x/noise/stddev`).
    #[error("{file}:{line}:{col}: <{element}>: {reason}")]
    Sdf { file: String, element: String, line: u32, col: u32, reason: String },
    /// A ROS 2 params file (or preset file) whose structure is wrong
    /// (YAML syntax, missing `ros__parameters`, ...).
    #[error("{file}{}: {reason}", loc(.line, .col))]
    Yaml { file: String, line: Option<usize>, col: Option<usize>, reason: String },
    /// A parameter in a params file that is unknown, of the wrong type or out
    /// of range.
    #[error("{file}{}: parameter '{param}': {reason}", loc(.line, &None))]
    ParamsFile { file: String, param: String, line: Option<usize>, reason: String },
    /// A parameter given on the command line (`-p name:=value`, `--seed`, ...).
    #[error("command line: parameter '{param}': {reason}")]
    CommandLine { param: String, reason: String },
    /// A malformed command line.
    #[error("command line: {reason}")]
    Args { reason: String },
    /// An IMU preset (built-in or file) that cannot be converted.
    #[error("IMU preset '{name}': {reason}")]
    Preset { name: String, reason: String },
    /// A file that cannot be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
}

fn loc(line: &Option<usize>, col: &Option<usize>) -> String {
    match (line, col) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

pub mod args;
pub mod file;
pub mod params;
pub mod presets;
pub mod sdf;
pub mod units;
