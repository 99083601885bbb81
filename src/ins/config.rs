//! Configuration of the navigation filter (`ins.*` parameters), SI units.
//!
//! The filter's *assumed* IMU ([`FilterImuSpec`]) is configured separately
//! from the simulated sensor (`config::ImuModelConfig`), so a filter that
//! believes a better IMU than it has can be studied. By default
//! (`imu_spec_from_sim = true`) it is derived from the simulated sensor with
//! [`FilterImuSpec::from_sim`]; see [`InsConfig::resolved`].

use serde::{Deserialize, Serialize};

use crate::config::{presets, BiasModel, ImuModelConfig, InsSettings, NoiseParams, SimConfig, INS_IMU_SPEC_CUSTOM, INS_IMU_SPEC_SIM};
use crate::ins::gaps::RealignConfig;
use crate::ins::state::StateSet;

/// The IMU the filter believes it has: densities of the white noises and
/// first-order Gauss-Markov models of the biases and scale factors, per body
/// axis x, y, z. SI units throughout.
///
/// Gauss-Markov model of an error `x` (KF-GINS, Groves sec. 14.2.6):
/// `dx/dt = -x / tau + w`, `E\[w w\] = q delta(t)` with `q = 2 sigma^2 / tau`,
/// so `sigma` is the steady-state standard deviation. `tau = 0` means a
/// random constant (`dx/dt = 0`, no process noise). `init_std` is the spread
/// at sensor switch-on (t = 0); if the filter starts later, the uncertainty is
/// propagated by the same model to the start time.
///
/// [`FilterImuSpec::bias_model`] says what the Gauss-Markov figures mean
/// (for the biases and the scale factors alike):
/// - [`BiasModel::GzExact`]: the whole error is one Gauss-Markov state that
///   starts with `init_std` and decays towards zero (gz-sensors); the
///   filter decays its estimates with `-1/tau` (exact for that sensor).
/// - [`BiasModel::ConstantPlusGm`]: a random constant with `init_std` plus
///   an in-run Gauss-Markov part (`gm_std`, `tau`) that starts at zero at
///   switch-on (a real sensor; KF-GINS's options). No estimate decays; see
///   [`crate::ins::eskf::ProcessModel`] for how the in-run part enters the
///   covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterImuSpec {
    /// How the bias and scale-factor errors evolve (see above).
    pub bias_model: BiasModel,
    /// Gyro white-noise density (angle random walk) \[rad/s/sqrt(Hz)\] = \[rad/sqrt(s)\].
    pub gyro_noise_density: [f64; 3],
    /// Accelerometer white-noise density (velocity random walk) \[m/s^2/sqrt(Hz)\] = \[m/s/sqrt(s)\].
    pub accel_noise_density: [f64; 3],
    /// Gyro bias at switch-on, 1 sigma \[rad/s\].
    pub gyro_bias_init_std: [f64; 3],
    /// Gyro bias Gauss-Markov steady-state sigma \[rad/s\].
    pub gyro_bias_gm_std: [f64; 3],
    /// Gyro bias correlation time \[s\]; 0 = random constant.
    pub gyro_bias_tau_s: [f64; 3],
    /// Accelerometer bias at switch-on, 1 sigma \[m/s^2\].
    pub accel_bias_init_std: [f64; 3],
    /// Accelerometer bias Gauss-Markov steady-state sigma \[m/s^2\].
    pub accel_bias_gm_std: [f64; 3],
    /// Accelerometer bias correlation time \[s\]; 0 = random constant.
    pub accel_bias_tau_s: [f64; 3],
    /// Gyro scale-factor error at switch-on, 1 sigma \[-\] (21-state filter).
    pub gyro_scale_init_std: [f64; 3],
    /// Gyro scale-factor Gauss-Markov sigma \[-\].
    pub gyro_scale_gm_std: [f64; 3],
    /// Gyro scale-factor correlation time \[s\]; 0 = random constant.
    pub gyro_scale_tau_s: [f64; 3],
    /// Accelerometer scale-factor error at switch-on, 1 sigma \[-\].
    pub accel_scale_init_std: [f64; 3],
    /// Accelerometer scale-factor Gauss-Markov sigma \[-\].
    pub accel_scale_gm_std: [f64; 3],
    /// Accelerometer scale-factor correlation time \[s\]; 0 = random constant.
    pub accel_scale_tau_s: [f64; 3],
}

impl Default for FilterImuSpec {
    /// The x500 SDF block of Hybrid Navigation System Part 3 (section 4) at 250 Hz: gyro stddev
    /// 4.36e-5 rad/s, accel 1.96e-4 m/s^2 per sample, dynamic bias 7.27e-6
    /// rad/s and 4.9e-5 m/s^2 driving, tau 400 s, no turn-on bias. Scale
    /// factors 0.1 % (a typical calibrated MEMS unit, Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy).
    fn default() -> Self {
        let n = |stddev: f64| NoiseParams { stddev, ..Default::default() };
        let g = NoiseParams { dynamic_bias_stddev: 7.27e-6, dynamic_bias_correlation_time: 400.0, ..n(4.36e-5) };
        let a = NoiseParams { dynamic_bias_stddev: 4.9e-5, dynamic_bias_correlation_time: 400.0, ..n(1.96e-4) };
        let imu = ImuModelConfig { gyro: [g; 3], accel: [a; 3], ..Default::default() };
        let mut s = Self::from_sim(&imu, 250.0);
        s.gyro_scale_init_std = [1e-3; 3];
        s.accel_scale_init_std = [1e-3; 3];
        s
    }
}

/// Per-axis derived quantities of one SDF noise block (see interfaces.md sec. 1).
fn sdf_axis(p: &NoiseParams, rate_hz: f64) -> (f64, f64, f64, f64) {
    // Per-sample white noise (plus quantization, variance step^2/12) -> density.
    let var = p.stddev * p.stddev + p.precision * p.precision / 12.0;
    let density = (var / rate_hz).sqrt();
    // gz-sensors draws the turn-on bias as +-N(bias_mean, bias_stddev) (random
    // sign): zero mean, variance mean^2 + stddev^2. The SDF white-noise `mean`
    // is a further constant offset the filter does not know.
    let init = (p.bias_mean * p.bias_mean + p.bias_stddev * p.bias_stddev + p.mean * p.mean).sqrt();
    // The dynamic bias acts on the same bias variable: bias <- e^{-dt/tau} bias + N(0, sbd),
    // i.e. dx/dt = -x/tau + w with E[w w] = sb^2: steady-state sigma = sb sqrt(tau/2).
    let (gm, tau) = if p.dynamic_bias_stddev > 0.0 && p.dynamic_bias_correlation_time > 0.0 {
        (p.dynamic_bias_stddev * (p.dynamic_bias_correlation_time / 2.0).sqrt(), p.dynamic_bias_correlation_time)
    } else {
        // No dynamic bias: the turn-on bias (and any `mean`) is a random constant.
        (0.0, 0.0)
    };
    (density, init, gm, tau)
}

impl FilterImuSpec {
    /// The spec that matches the simulated sensor exactly where the filter's
    /// model allows it (Gazebo SDF noise of interfaces.md sec. 1):
    /// - density = `stddev / sqrt(rate)` (SDF stddev is per sample), plus the
    ///   quantization variance `precision^2 / 12` per sample;
    /// - bias GM sigma = `dynamic_bias_stddev * sqrt(tau / 2)`, tau = SDF
    ///   correlation time (gz applies the dynamic model to the whole bias,
    ///   the turn-on value included, so a GM state is exact; with the
    ///   sensor's `constant_plus_gm` model the same figures describe its
    ///   in-run part, and the spec takes the sensor's bias model);
    /// - bias init std = `sqrt(bias_mean^2 + bias_stddev^2 + mean^2)`;
    /// - scale factors: the configured unit's errors are constants, so the
    ///   init std is `max(|scale_factor|, 1e-5)`, tau = 0 (random constant).
    ///
    /// Not modelled by the 15/21-state filter (and so not represented here):
    /// axis misalignment and g-sensitivity; with them switched on in the
    /// simulator the filter is mis-modelled by design.
    pub fn from_sim(imu: &ImuModelConfig, imu_rate_hz: f64) -> Self {
        let rate = if imu_rate_hz.is_finite() && imu_rate_hz > 0.0 { imu_rate_hz } else { 250.0 };
        let mut s = Self { bias_model: imu.bias_model, ..Self::zero() };
        for i in 0..3 {
            let (d, init, gm, tau) = sdf_axis(&imu.gyro[i], rate);
            s.gyro_noise_density[i] = d;
            s.gyro_bias_init_std[i] = init;
            s.gyro_bias_gm_std[i] = gm;
            s.gyro_bias_tau_s[i] = tau;
            let (d, init, gm, tau) = sdf_axis(&imu.accel[i], rate);
            s.accel_noise_density[i] = d;
            s.accel_bias_init_std[i] = init;
            s.accel_bias_gm_std[i] = gm;
            s.accel_bias_tau_s[i] = tau;
            s.gyro_scale_init_std[i] = imu.gyro_errors.scale_factor[i].abs().max(1e-5);
            s.accel_scale_init_std[i] = imu.accel_errors.scale_factor[i].abs().max(1e-5);
        }
        s
    }

    /// The `custom` assumed IMU of the `ins.imu.*` settings: the same on
    /// every axis; each bias starts with its Gauss-Markov steady-state
    /// sigma; scale factors as [`FilterImuSpec::default`] (0.1 %, random
    /// constants).
    pub fn custom(s: &InsSettings) -> Self {
        let d = Self::default();
        let tau = s.imu_bias_tau_s;
        // tau = 0: a random constant (no process noise, GM sigma unused).
        let gm = |x: f64| if tau > 0.0 { x } else { 0.0 };
        Self {
            gyro_noise_density: [s.imu_gyro_noise_density; 3],
            accel_noise_density: [s.imu_accel_noise_density; 3],
            gyro_bias_init_std: [s.imu_gyro_bias_std; 3],
            gyro_bias_gm_std: [gm(s.imu_gyro_bias_std); 3],
            gyro_bias_tau_s: [tau; 3],
            accel_bias_init_std: [s.imu_accel_bias_std; 3],
            accel_bias_gm_std: [gm(s.imu_accel_bias_std); 3],
            accel_bias_tau_s: [tau; 3],
            ..d
        }
    }

    /// All zero (a perfect IMU).
    pub fn zero() -> Self {
        Self {
            bias_model: BiasModel::GzExact,
            gyro_noise_density: [0.0; 3],
            accel_noise_density: [0.0; 3],
            gyro_bias_init_std: [0.0; 3],
            gyro_bias_gm_std: [0.0; 3],
            gyro_bias_tau_s: [0.0; 3],
            accel_bias_init_std: [0.0; 3],
            accel_bias_gm_std: [0.0; 3],
            accel_bias_tau_s: [0.0; 3],
            gyro_scale_init_std: [0.0; 3],
            gyro_scale_gm_std: [0.0; 3],
            gyro_scale_tau_s: [0.0; 3],
            accel_scale_init_std: [0.0; 3],
            accel_scale_gm_std: [0.0; 3],
            accel_scale_tau_s: [0.0; 3],
        }
    }

    fn fields(&self) -> [(&'static str, &[f64; 3]); 14] {
        [
            ("gyro_noise_density", &self.gyro_noise_density),
            ("accel_noise_density", &self.accel_noise_density),
            ("gyro_bias_init_std", &self.gyro_bias_init_std),
            ("gyro_bias_gm_std", &self.gyro_bias_gm_std),
            ("gyro_bias_tau_s", &self.gyro_bias_tau_s),
            ("accel_bias_init_std", &self.accel_bias_init_std),
            ("accel_bias_gm_std", &self.accel_bias_gm_std),
            ("accel_bias_tau_s", &self.accel_bias_tau_s),
            ("gyro_scale_init_std", &self.gyro_scale_init_std),
            ("gyro_scale_gm_std", &self.gyro_scale_gm_std),
            ("gyro_scale_tau_s", &self.gyro_scale_tau_s),
            ("accel_scale_init_std", &self.accel_scale_init_std),
            ("accel_scale_gm_std", &self.accel_scale_gm_std),
            ("accel_scale_tau_s", &self.accel_scale_tau_s),
        ]
    }

    /// Every value finite and `>= 0`; stds at most 1 (rad/s, m/s^2... a
    /// scale factor of 100 %) for gyro/scale and 10 m/s^2 for accel bias;
    /// correlation times at most 1e7 s.
    pub fn validate(&self, errs: &mut Vec<String>) {
        for (name, v) in self.fields() {
            let max = if name.ends_with("tau_s") {
                1e7
            } else if name.starts_with("accel_bias") || name.starts_with("accel_noise") {
                10.0
            } else {
                1.0
            };
            for (i, x) in v.iter().enumerate() {
                if !x.is_finite() || *x < 0.0 || *x > max {
                    errs.push(format!("ins.imu.{name}[{i}] = {x} must be in [0, {max}]"));
                }
            }
        }
    }
}

/// GPS aiding: lever arm, measurement gates, quality checks (PX4 EKF2
/// `EKF2_REQ_*`, `EKF2_*_GATE`), timeouts and reset policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpsAidingConfig {
    /// Antenna position relative to the IMU, body FRD \[m\].
    pub lever_arm_b: [f64; 3],
    /// Fuse the GPS velocity when the fix has one.
    pub fuse_velocity: bool,
    /// Fuse the GPS height (down position).
    pub fuse_vertical: bool,
    /// Innovation gate in standard deviations (EKF2_GPS_P_GATE / _V_GATE,
    /// default 5); `f64::INFINITY` = no gate (every fix is fused).
    pub gate_sigma: f64,
    /// Minimum position noise std used in R \[m\] (a floor on the reported std).
    pub pos_noise_floor_m: f64,
    /// Minimum velocity noise std used in R \[m/s\].
    pub vel_noise_floor_m_s: f64,
    /// Quality check: maximum horizontal accuracy eph (EKF2_REQ_EPH) \[m\]; 0 = off.
    pub req_eph_m: f64,
    /// Quality check: maximum vertical accuracy epv (EKF2_REQ_EPV) \[m\]; 0 = off.
    pub req_epv_m: f64,
    /// Quality check: maximum speed accuracy (EKF2_REQ_SACC) \[m/s\]; 0 = off.
    /// The fix's speed accuracy is taken as the largest per-axis velocity std.
    pub req_sacc_m_s: f64,
    /// Quality check: minimum satellites (EKF2_REQ_NSATS); 0 = off.
    pub req_nsats: u8,
    /// Quality check: reject fixes whose receiver reports jamming.
    pub reject_jammed: bool,
    /// After a quality failure, fixes must pass the checks for this long before
    /// they are used again \[s\] (EKF2 uses 10 s at start-up).
    pub min_healthy_s: f64,
    /// Largest |fix time - filter time| that is compensated (by extrapolating
    /// with the estimated velocity) \[s\]; older or newer fixes are rejected.
    pub max_time_offset_s: f64,
    /// No horizontal position fused for this long -> dead reckoning \[s\].
    pub dead_reckoning_timeout_s: f64,
    /// No horizontal position fused for this long -> horizontal position
    /// invalid (EKF2_NOAID_TOUT) \[s\].
    pub noaid_timeout_s: f64,
    /// Good fixes rejected by the innovation gate continuously for this long
    /// while the GPS was available -> reset to GPS (EKF2 resets after its
    /// `reset_timeout_max`, 7 s) \[s\].
    pub gate_reset_timeout_s: f64,
    /// GPS comes back after an outage (no usable fix for longer than
    /// `dead_reckoning_timeout_s`) during which no horizontal position was
    /// fused for longer than this -> position and velocity are reset to the
    /// first usable fix, whether or not it passes the gate (PX4 EKF2
    /// `reset_timeout_max`, 7 s; see [`crate::ins::gps_aiding`]) \[s\].
    pub outage_reset_timeout_s: f64,
    /// Apply the reset policy of [`crate::ins::gps_aiding`] (false: never
    /// reset position and velocity to a fix; a fix the gate rejects stays
    /// rejected, however long).
    pub resets: bool,
}

impl Default for GpsAidingConfig {
    fn default() -> Self {
        Self {
            lever_arm_b: [0.0; 3],
            fuse_velocity: true,
            fuse_vertical: true,
            gate_sigma: 5.0,
            pos_noise_floor_m: 0.01,
            vel_noise_floor_m_s: 0.005,
            req_eph_m: 3.0,
            req_epv_m: 5.0,
            req_sacc_m_s: 0.5,
            req_nsats: 6,
            reject_jammed: true,
            min_healthy_s: 1.0,
            max_time_offset_s: 0.2,
            dead_reckoning_timeout_s: 1.0,
            noaid_timeout_s: 5.0,
            gate_reset_timeout_s: 7.0,
            outage_reset_timeout_s: 7.0,
            resets: true,
        }
    }
}

impl GpsAidingConfig {
    /// This configuration with the user-facing `ins.gps.*` settings.
    /// The EKF2 quality limits (`req_*`) apply only with
    /// `s.quality_checks`; otherwise they are 0 (off).
    pub fn with_settings(&self, s: &InsSettings) -> GpsAidingConfig {
        let q = |x: f64| if s.quality_checks { x } else { 0.0 };
        GpsAidingConfig {
            gate_sigma: s.gate_sigma,
            fuse_velocity: s.fuse_velocity,
            fuse_vertical: s.fuse_vertical,
            req_eph_m: q(s.req_eph_m),
            req_epv_m: q(s.req_epv_m),
            req_sacc_m_s: q(s.req_sacc_m_s),
            req_nsats: if s.quality_checks { s.req_nsats.min(u32::from(u8::MAX)) as u8 } else { 0 },
            reject_jammed: s.reject_jammed,
            dead_reckoning_timeout_s: s.dead_reckoning_timeout_s,
            noaid_timeout_s: s.noaid_timeout_s,
            gate_reset_timeout_s: s.gate_reset_timeout_s,
            outage_reset_timeout_s: s.outage_reset_timeout_s,
            ..*self
        }
    }

    pub fn validate(&self, errs: &mut Vec<String>) {
        let mut range = |name: &str, x: f64, lo: f64, hi: f64| {
            if !x.is_finite() || x < lo || x > hi {
                errs.push(format!("ins.gps.{name} = {x} must be in [{lo}, {hi}]"));
            }
        };
        for (i, l) in self.lever_arm_b.iter().enumerate() {
            range(&format!("lever_arm_b[{i}]"), *l, -100.0, 100.0);
        }
        if self.gate_sigma != f64::INFINITY {
            range("gate_sigma", self.gate_sigma, 0.5, 100.0);
        }
        range("pos_noise_floor_m", self.pos_noise_floor_m, 1e-4, 100.0);
        range("vel_noise_floor_m_s", self.vel_noise_floor_m_s, 1e-4, 100.0);
        range("req_eph_m", self.req_eph_m, 0.0, 1000.0);
        range("req_epv_m", self.req_epv_m, 0.0, 1000.0);
        range("req_sacc_m_s", self.req_sacc_m_s, 0.0, 100.0);
        range("req_nsats", self.req_nsats as f64, 0.0, 50.0);
        range("min_healthy_s", self.min_healthy_s, 0.0, 60.0);
        range("max_time_offset_s", self.max_time_offset_s, 0.0, 1.0);
        range("dead_reckoning_timeout_s", self.dead_reckoning_timeout_s, 0.05, 60.0);
        range("noaid_timeout_s", self.noaid_timeout_s, 0.1, 3600.0);
        range("gate_reset_timeout_s", self.gate_reset_timeout_s, 0.1, 3600.0);
        range("outage_reset_timeout_s", self.outage_reset_timeout_s, 0.1, 3600.0);
        if self.noaid_timeout_s < self.dead_reckoning_timeout_s {
            errs.push(format!(
                "ins.gps.noaid_timeout_s = {} must be >= ins.gps.dead_reckoning_timeout_s = {}",
                self.noaid_timeout_s, self.dead_reckoning_timeout_s
            ));
        }
    }
}

/// Where the initial heading comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HeadingSource {
    /// `init.heading_rad`.
    Parameter,
    /// The simulator's true heading plus an error drawn with sigma
    /// `init.heading_std_rad` ([`crate::ins::align::heading_hint_from_truth`]);
    /// the caller (node, offline tool), which sees the truth, passes it with
    /// [`crate::ins::Ins::set_heading_hint`].
    #[default]
    Truth,
}

/// Initialisation: coarse alignment and initial uncertainties.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitConfig {
    /// IMU data averaged for accelerometer levelling before the filter may
    /// start \[s\]. When the vehicle moves over this window, the mean
    /// acceleration comes from the GPS velocities in it (in-motion levelling,
    /// `ins::align`); at rest it is taken as zero.
    pub align_time_s: f64,
    /// Where the initial heading comes from.
    pub heading_source: HeadingSource,
    /// Initial heading used when no heading hint is given \[rad\].
    pub heading_rad: f64,
    /// 1-sigma error of the initial heading (config or hint) \[rad\]. The
    /// error-state model is linear: keep it below about 10 deg.
    pub heading_std_rad: f64,
    /// Extra 1-sigma tilt error added to the levelling error (vibration,
    /// motion during alignment) \[rad\].
    pub tilt_extra_std_rad: f64,
    /// Initial velocity std when the first fix has no velocity (velocity = 0) \[m/s\].
    pub vel_std_no_gps_m_s: f64,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self {
            align_time_s: 1.0,
            heading_source: HeadingSource::Truth,
            heading_rad: 0.0,
            heading_std_rad: 2.0_f64.to_radians(),
            tilt_extra_std_rad: 0.0,
            vel_std_no_gps_m_s: 2.0,
        }
    }
}

impl InitConfig {
    pub fn validate(&self, errs: &mut Vec<String>) {
        let mut range = |name: &str, x: f64, lo: f64, hi: f64| {
            if !x.is_finite() || x < lo || x > hi {
                errs.push(format!("ins.init.{name} = {x} must be in [{lo}, {hi}]"));
            }
        };
        range("align_time_s", self.align_time_s, 0.0, 600.0);
        range("heading_rad", self.heading_rad, -std::f64::consts::TAU, std::f64::consts::TAU);
        range("heading_std_rad", self.heading_std_rad, 1e-6, std::f64::consts::PI);
        range("tilt_extra_std_rad", self.tilt_extra_std_rad, 0.0, 0.5);
        range("vel_std_no_gps_m_s", self.vel_std_no_gps_m_s, 1e-3, 1000.0);
    }
}

/// How a measured rate sample relates to the true rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ImuSampleModel {
    /// The sample is the rate at its timestamp (a simulator sampling the
    /// truth): the increment over `\[t_{k-1}, t_k\]` is the trapezoid of the two
    /// samples, which with the two-sample coning/sculling corrections is
    /// second-order accurate with no time shift.
    #[default]
    Point,
    /// The sample is the mean rate over the interval ending at its timestamp
    /// (an integrating IMU): the increment is `rate * dt` (KF-GINS).
    IntervalMean,
}

/// The whole filter configuration (`ins.*`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InsConfig {
    /// 15 or 21 error states.
    pub states: StateSet,
    /// Derive [`InsConfig::imu`] from the simulated sensor (see [`InsConfig::resolved`]).
    pub imu_spec_from_sim: bool,
    /// The filter's assumed IMU (used as is when `imu_spec_from_sim` is false).
    pub imu: FilterImuSpec,
    pub imu_sample_model: ImuSampleModel,
    /// IMU samples with an angular rate norm above this are rejected as
    /// out of range \[rad/s\] (100 rad/s = 5700 deg/s, beyond any MEMS range).
    pub max_gyro_rad_s: f64,
    /// IMU samples with a specific-force norm above this are rejected \[m/s^2\] (~200 g).
    pub max_accel_m_s2: f64,
    /// IMU intervals longer than this are gaps: the coning/sculling history is
    /// restarted and the gap is reported \[s\].
    pub max_imu_dt_s: f64,
    /// Gaps up to this long are bridged (straight line between the samples
    /// around the gap, its error in the covariance: [`crate::ins::gaps`]);
    /// longer ones restart the filter \[s\].
    pub max_imu_gap_s: f64,
    /// Covariance propagation period \[s\]. 0 = every IMU sample. Larger values
    /// accumulate the transition matrix `I + sum F dt` and propagate once per
    /// period (and always before a GPS update or an output).
    pub cov_predict_period_s: f64,
    pub gps: GpsAidingConfig,
    pub init: InitConfig,
    /// IMU-gap and heading-realignment settings ([`crate::ins::gaps`], [`crate::ins::realign`]).
    pub realign: RealignConfig,
}

impl Default for InsConfig {
    fn default() -> Self {
        Self {
            states: StateSet::Fifteen,
            imu_spec_from_sim: true,
            imu: FilterImuSpec::default(),
            imu_sample_model: ImuSampleModel::Point,
            max_gyro_rad_s: 100.0,
            max_accel_m_s2: 2000.0,
            max_imu_dt_s: 0.5,
            max_imu_gap_s: 10.0,
            cov_predict_period_s: 0.0,
            gps: GpsAidingConfig::default(),
            init: InitConfig::default(),
            realign: RealignConfig::default(),
        }
    }
}

impl InsConfig {
    /// This configuration with `imu` filled in from the simulated sensor when
    /// `imu_spec_from_sim` is set (scale-factor stds keep a floor of the
    /// configured ones' minimum, 1e-5).
    pub fn resolved(&self, sim: &SimConfig) -> InsConfig {
        let mut c = *self;
        if c.imu_spec_from_sim {
            c.imu = FilterImuSpec::from_sim(&sim.imu, sim.imu_rate_hz);
        }
        c
    }

    /// The filter for a simulator configuration: the defaults with the
    /// user's `ins.*` settings ([`crate::config::InsSettings`]) applied and
    /// the assumed IMU resolved. If the assumed IMU cannot be resolved (a
    /// preset file that went away), falls back to the simulated IMU; use
    /// [`InsConfig::try_for_sim`] to see why.
    pub fn for_sim(sim: &SimConfig) -> InsConfig {
        InsConfig::try_for_sim(sim).unwrap_or_else(|_| {
            let mut c = InsConfig::default();
            c.apply_settings(&sim.ins);
            c.imu_spec_from_sim = true;
            let mut c = c.resolved(sim);
            c.imu.bias_model = BiasModel::parse(&sim.ins.imu_bias_model).unwrap_or(sim.imu.bias_model);
            c
        })
    }

    /// [`InsConfig::for_sim`], with `Err` when `ins.imu_spec` names a preset
    /// that cannot be loaded. Not validated (that is [`InsConfig::validate`],
    /// done by `Ins::new`).
    pub fn try_for_sim(sim: &SimConfig) -> Result<InsConfig, String> {
        let mut c = InsConfig::default();
        c.apply_settings(&sim.ins);
        match sim.ins.imu_spec.as_str() {
            INS_IMU_SPEC_SIM => c.imu_spec_from_sim = true,
            INS_IMU_SPEC_CUSTOM => {
                c.imu_spec_from_sim = false;
                c.imu = FilterImuSpec { bias_model: sim.imu.bias_model, ..FilterImuSpec::custom(&sim.ins) };
            }
            preset => {
                let rate = sim.imu_rate_hz;
                let model = presets::preset_for_seed(preset, rate, sim.seed).map_err(|e| format!("ins.imu_spec: {e}"))?;
                c.imu_spec_from_sim = false;
                c.imu = FilterImuSpec::from_sim(&model, rate);
            }
        }
        let mut c = c.resolved(sim);
        match sim.ins.imu_bias_model.as_str() {
            // The filter follows the simulated sensor's model, whatever spec it assumes.
            INS_IMU_SPEC_SIM => c.imu.bias_model = sim.imu.bias_model,
            m => c.imu.bias_model = BiasModel::parse(m).ok_or_else(|| format!("ins.imu.bias_model: unknown model '{m}' (sim, gz_exact, constant_plus_gm)"))?,
        }
        Ok(c)
    }

    /// Copy the user-facing settings (all but the assumed IMU).
    pub fn apply_settings(&mut self, s: &InsSettings) {
        self.states = if s.states == 21 { StateSet::TwentyOne } else { StateSet::Fifteen };
        self.cov_predict_period_s = s.cov_predict_period_s;
        self.gps = self.gps.with_settings(s);
    }

    /// Check every field; `Err` lists each violation with its allowed range.
    pub fn validate(&self) -> Result<(), String> {
        let mut errs = Vec::new();
        self.imu.validate(&mut errs);
        self.gps.validate(&mut errs);
        self.init.validate(&mut errs);
        self.realign.validate(&mut errs);
        let mut range = |name: &str, x: f64, lo: f64, hi: f64| {
            if !x.is_finite() || x < lo || x > hi {
                errs.push(format!("ins.{name} = {x} must be in [{lo}, {hi}]"));
            }
        };
        range("max_gyro_rad_s", self.max_gyro_rad_s, 1.0, 1e4);
        range("max_accel_m_s2", self.max_accel_m_s2, 20.0, 1e5);
        range("max_imu_dt_s", self.max_imu_dt_s, 1e-4, 10.0);
        range("max_imu_gap_s", self.max_imu_gap_s, 0.0, 3600.0);
        range("cov_predict_period_s", self.cov_predict_period_s, 0.0, 0.1);
        if errs.is_empty() {
            Ok(())
        } else {
            Err(errs.join("; "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = InsConfig::default();
        c.validate().unwrap();
        let s = serde_yaml_ng::to_string(&c).unwrap();
        let back: InsConfig = serde_yaml_ng::from_str(&s).unwrap();
        assert_eq!(back, c);
        // Partial files fill in defaults.
        let p: InsConfig = serde_yaml_ng::from_str("gps: {gate_sigma: 3.0}\nstates: twenty_one\n").unwrap();
        assert_eq!(p.gps.gate_sigma, 3.0);
        assert_eq!(p.states, StateSet::TwentyOne);
        assert_eq!(p.gps.req_eph_m, 3.0);
    }

    #[test]
    fn default_settings_give_the_default_filter() {
        // The node's defaults must not change the filter the core tests pin.
        // (but for the EKF2 quality limits, which the node applies only with
        // ins.gps.quality_checks, off by default).
        let sim = SimConfig::default();
        let mut want = InsConfig::default().resolved(&sim);
        (want.gps.req_eph_m, want.gps.req_epv_m, want.gps.req_sacc_m_s, want.gps.req_nsats) = (0.0, 0.0, 0.0, 0);
        assert_eq!(InsConfig::try_for_sim(&sim).unwrap(), want);
        let mut sim_q = sim.clone();
        sim_q.ins.quality_checks = true;
        assert_eq!(InsConfig::try_for_sim(&sim_q).unwrap(), InsConfig::default().resolved(&sim_q));
        // The `custom` defaults are the x500 spec.
        let c = FilterImuSpec::custom(&InsSettings::default());
        let d = FilterImuSpec::default();
        for (a, b) in [(c.gyro_noise_density[0], d.gyro_noise_density[0]), (c.accel_noise_density[2], d.accel_noise_density[2])] {
            assert!((a - b).abs() <= 1e-12 * b, "{a} vs {b}");
        }
        assert!((c.gyro_bias_gm_std[1] - d.gyro_bias_gm_std[1]).abs() <= 1e-12 * d.gyro_bias_gm_std[1]);
        assert!((c.accel_bias_gm_std[0] - d.accel_bias_gm_std[0]).abs() <= 1e-12 * d.accel_bias_gm_std[0]);
        assert_eq!(c.accel_bias_tau_s, d.accel_bias_tau_s);
    }

    #[test]
    fn settings_map_onto_the_filter() {
        let mut sim = SimConfig::default();
        sim.ins.states = 21;
        sim.ins.gate_sigma = 3.0;
        sim.ins.fuse_velocity = false;
        sim.ins.req_nsats = 8;
        sim.ins.quality_checks = true;
        sim.ins.outage_reset_timeout_s = 4.0;
        sim.ins.cov_predict_period_s = 0.01;
        sim.ins.imu_spec = "navigation".into();
        let c = InsConfig::try_for_sim(&sim).unwrap();
        assert_eq!(c.states, StateSet::TwentyOne);
        assert_eq!((c.gps.gate_sigma, c.gps.fuse_velocity, c.gps.req_nsats, c.gps.outage_reset_timeout_s), (3.0, false, 8, 4.0));
        assert_eq!(c.cov_predict_period_s, 0.01);
        // A navigation-grade spec is far quieter than the simulated x500.
        let x500 = FilterImuSpec::from_sim(&sim.imu, sim.imu_rate_hz);
        assert!(!c.imu_spec_from_sim && c.imu.accel_bias_init_std[0] < x500.accel_bias_gm_std[0]);
        sim.ins.imu_spec = "no_such_grade".into();
        assert!(InsConfig::try_for_sim(&sim).unwrap_err().contains("ins.imu_spec"));
    }

    #[test]
    fn validation_names_field_and_range() {
        let mut c = InsConfig::default();
        c.gps.gate_sigma = -1.0;
        c.imu.gyro_noise_density[1] = f64::NAN;
        c.gps.noaid_timeout_s = 0.5;
        let e = c.validate().unwrap_err();
        assert!(e.contains("ins.gps.gate_sigma = -1 must be in [0.5, 100]"), "{e}");
        assert!(e.contains("ins.imu.gyro_noise_density[1]"), "{e}");
        assert!(e.contains("noaid_timeout_s"), "{e}");
    }

    #[test]
    fn from_sim_converts_sdf_semantics() {
        // GIVEN an SDF block with per-sample stddev, turn-on bias and dynamic bias
        let g = NoiseParams {
            stddev: 1e-3,
            bias_mean: 3e-4,
            bias_stddev: 4e-4,
            dynamic_bias_stddev: 2e-5,
            dynamic_bias_correlation_time: 200.0,
            ..Default::default()
        };
        let imu = ImuModelConfig { gyro: [g; 3], ..Default::default() };
        let s = FilterImuSpec::from_sim(&imu, 400.0);
        // THEN density = stddev / sqrt(rate), GM sigma = sb sqrt(tau/2), init = hypot(mean, std)
        assert!((s.gyro_noise_density[0] - 1e-3 / 20.0).abs() < 1e-15);
        assert!((s.gyro_bias_gm_std[2] - 2e-5 * 10.0).abs() < 1e-15);
        assert_eq!(s.gyro_bias_tau_s[1], 200.0);
        assert!((s.gyro_bias_init_std[0] - 5e-4).abs() < 1e-15);
        assert_eq!(s.accel_bias_tau_s[0], 0.0);
    }
}
