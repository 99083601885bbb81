//! The IMU model: the MEMS deterministic errors of seed 001, eq. 2
//! (Titterton & Weston 2004, El-Diasty 2008), followed by the Gazebo SDF
//! noise on each of the six axes ([`GaussianNoise`], one independent process
//! per axis as in gz-sensors `ImuSensor.cc`):
//!
//! ```text
//! y_gyro  = (I + diag(SF_g) + M_g) omega_ib_b + G f_ib_b + noise_g
//! y_accel = (I + diag(SF_a) + M_a) f_ib_b               + noise_a
//! ```
//!
//! `SF` are the scale-factor errors, `M` the misalignment matrices with zero
//! diagonal, filled from [`TriadErrors::misalignment`] in the order
//! `(xy, xz, yx, yz, zx, zy)` = `M[0][1], M[0][2], M[1][0], M[1][2], M[2][0], M[2][1]`
//! (so `M[0][2] = a` makes the x axis read `a * z` of the input), `G` the gyro
//! g-sensitivity matrix (row-major). The bias `B` and stochastic terms `v` of
//! eq. 2 are the SDF noise: turn-on bias, Gauss-Markov dynamic bias, white
//! noise, quantization. All inputs and outputs are body FRD, SI units.
//!
//! Random streams: gyro axis k draws from `rng::substream(seed, IMU_GYRO, k)`,
//! accelerometer axis k from `substream(seed, IMU_ACCEL, k)`, and their turn-on
//! biases from `substream(seed, IMU_TURN_ON, k)` (gyro) and `k + 3` (accel).

use nalgebra::{Matrix3, Vector3};

use crate::config::{ImuModelConfig, NoiseParams, TriadErrors};
use crate::rng::{self, streams};
use crate::sim::noise::{self, GaussianNoise, InvalidNoise, NonFinite};
use crate::types::{ImuSample, TimeNs};

const AXES: [&str; 3] = ["x", "y", "z"];

/// A rejected IMU configuration, naming the parameter as the dotted ROS name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImuConfigError {
    #[error("imu.{sensor}.{axis}.{problem}")]
    Noise { sensor: &'static str, axis: &'static str, problem: InvalidNoise },
    #[error("imu.{field}[{index}] = {value}: must be finite")]
    NonFiniteTerm { field: &'static str, index: usize, value: f64 },
}

/// Check an IMU configuration without applying it.
pub fn validate(cfg: &ImuModelConfig) -> Result<(), ImuConfigError> {
    for (sensor, triad) in [("gyro", &cfg.gyro), ("accel", &cfg.accel)] {
        for (axis, p) in AXES.iter().zip(triad.iter()) {
            noise::validate(p).map_err(|source| ImuConfigError::Noise { sensor, axis, problem: source })?;
        }
    }
    let terms: [(&'static str, &[f64]); 5] = [
        ("gyro_errors.scale_factor", &cfg.gyro_errors.scale_factor),
        ("gyro_errors.misalignment", &cfg.gyro_errors.misalignment),
        ("accel_errors.scale_factor", &cfg.accel_errors.scale_factor),
        ("accel_errors.misalignment", &cfg.accel_errors.misalignment),
        ("gyro_g_sensitivity", &cfg.gyro_g_sensitivity),
    ];
    for (field, values) in terms {
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ImuConfigError::NonFiniteTerm { field, index, value });
        }
    }
    Ok(())
}

/// `I + diag(SF) + M` of one triad.
pub fn triad_matrix(e: &TriadErrors) -> Matrix3<f64> {
    let [xy, xz, yx, yz, zx, zy] = e.misalignment;
    let [sx, sy, sz] = e.scale_factor;
    Matrix3::new(
        1.0 + sx, xy, xz, //
        yx, 1.0 + sy, yz, //
        zx, zy, 1.0 + sz,
    )
}

/// Six-axis IMU with the full error model. Deterministic given the seed.
#[derive(Debug, Clone)]
pub struct ImuModel {
    cfg: ImuModelConfig,
    gyro: [GaussianNoise; 3],
    accel: [GaussianNoise; 3],
    t_gyro: Matrix3<f64>,
    t_accel: Matrix3<f64>,
    g_sens: Matrix3<f64>,
}

impl ImuModel {
    /// Build the IMU and draw its turn-on biases from `seed`.
    pub fn new(cfg: &ImuModelConfig, seed: u64) -> Result<Self, ImuConfigError> {
        validate(cfg)?;
        let axis = |p: &NoiseParams, stream: u64, k: u8, turn_on_index: u8| {
            GaussianNoise::with_model(p, cfg.bias_model, rng::substream(seed, stream, k), rng::substream(seed, streams::IMU_TURN_ON, turn_on_index))
        };
        let mk = |triad: &[NoiseParams; 3], stream: u64, turn_on_base: u8| -> Result<[GaussianNoise; 3], InvalidNoise> {
            Ok([
                axis(&triad[0], stream, 0, turn_on_base)?,
                axis(&triad[1], stream, 1, turn_on_base + 1)?,
                axis(&triad[2], stream, 2, turn_on_base + 2)?,
            ])
        };
        // validate() has passed, so these cannot fail; map anyway, never unwrap.
        let gyro = mk(&cfg.gyro, streams::IMU_GYRO, 0)
            .map_err(|source| ImuConfigError::Noise { sensor: "gyro", axis: "?", problem: source })?;
        let accel = mk(&cfg.accel, streams::IMU_ACCEL, 3)
            .map_err(|source| ImuConfigError::Noise { sensor: "accel", axis: "?", problem: source })?;
        Ok(Self {
            cfg: *cfg,
            gyro,
            accel,
            t_gyro: triad_matrix(&cfg.gyro_errors),
            t_accel: triad_matrix(&cfg.accel_errors),
            g_sens: Matrix3::from_row_slice(&cfg.gyro_g_sensitivity),
        })
    }

    /// Change the configuration live: validated as a whole (on error nothing
    /// changes), then applied from the next sample. The noise processes keep
    /// their state (see [`GaussianNoise::set_params`]: only a change of an
    /// axis' `bias_mean`/`bias_stddev` redraws that axis' turn-on bias).
    pub fn set_config(&mut self, cfg: &ImuModelConfig) -> Result<(), ImuConfigError> {
        validate(cfg)?;
        for (sensor, noises, params) in [("gyro", &mut self.gyro, &cfg.gyro), ("accel", &mut self.accel, &cfg.accel)] {
            for ((n, p), axis) in noises.iter_mut().zip(params.iter()).zip(AXES) {
                n.set_params(p).map_err(|source| ImuConfigError::Noise { sensor, axis, problem: source })?;
                n.set_bias_model(cfg.bias_model);
            }
        }
        self.cfg = *cfg;
        self.t_gyro = triad_matrix(&cfg.gyro_errors);
        self.t_accel = triad_matrix(&cfg.accel_errors);
        self.g_sens = Matrix3::from_row_slice(&cfg.gyro_g_sensitivity);
        Ok(())
    }

    pub fn config(&self) -> &ImuModelConfig {
        &self.cfg
    }

    /// Measure the true angular rate and specific force (body FRD, SI) at
    /// `t_ns`. Non-finite input is rejected before any state changes.
    #[inline]
    pub fn measure(&mut self, t_ns: TimeNs, omega_ib_b: &Vector3<f64>, f_ib_b: &Vector3<f64>) -> Result<ImuSample, NonFinite> {
        if !omega_ib_b.iter().all(|v| v.is_finite()) {
            return Err(NonFinite { what: "gyro input" });
        }
        if !f_ib_b.iter().all(|v| v.is_finite()) {
            return Err(NonFinite { what: "accelerometer input" });
        }
        let w = self.t_gyro * omega_ib_b + self.g_sens * f_ib_b;
        let f = self.t_accel * f_ib_b;
        let g = &mut self.gyro;
        let a = &mut self.accel;
        let gyro = Vector3::new(g[0].apply(t_ns, w.x)?, g[1].apply(t_ns, w.y)?, g[2].apply(t_ns, w.z)?);
        let accel = Vector3::new(a[0].apply(t_ns, f.x)?, a[1].apply(t_ns, f.y)?, a[2].apply(t_ns, f.z)?);
        Ok(ImuSample { t_ns, gyro, accel })
    }

    /// Per-axis white-noise variance of the gyro, stddev^2 [(rad/s)^2]
    /// (the sensor_msgs/Imu covariance diagonal, as gz-sensors publishes).
    pub fn gyro_variance(&self) -> Vector3<f64> {
        Vector3::new(self.gyro[0].variance(), self.gyro[1].variance(), self.gyro[2].variance())
    }

    /// Per-axis white-noise variance of the accelerometer [(m/s^2)^2].
    pub fn accel_variance(&self) -> Vector3<f64> {
        Vector3::new(self.accel[0].variance(), self.accel[1].variance(), self.accel[2].variance())
    }

    /// Current gyro bias state per axis (turn-on + dynamic) [rad/s].
    pub fn gyro_bias(&self) -> Vector3<f64> {
        Vector3::new(self.gyro[0].bias(), self.gyro[1].bias(), self.gyro[2].bias())
    }

    /// Current accelerometer bias state per axis [m/s^2].
    pub fn accel_bias(&self) -> Vector3<f64> {
        Vector3::new(self.accel[0].bias(), self.accel[1].bias(), self.accel[2].bias())
    }

    /// Current expected gyro output offset, `mean + bias`, per axis [rad/s].
    pub fn gyro_offset(&self) -> Vector3<f64> {
        Vector3::new(self.gyro[0].offset(), self.gyro[1].offset(), self.gyro[2].offset())
    }

    /// Current expected accelerometer output offset, `mean + bias` [m/s^2].
    pub fn accel_offset(&self) -> Vector3<f64> {
        Vector3::new(self.accel[0].offset(), self.accel[1].offset(), self.accel[2].offset())
    }

    /// The noise process of gyro axis `k` (0 = x) for detailed inspection.
    pub fn gyro_axis(&self, k: usize) -> Option<&GaussianNoise> {
        self.gyro.get(k)
    }

    /// The noise process of accelerometer axis `k` (0 = x).
    pub fn accel_axis(&self, k: usize) -> Option<&GaussianNoise> {
        self.accel.get(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_free_imu_is_exact() {
        let mut imu = ImuModel::new(&ImuModelConfig::default(), 1).unwrap();
        let w = Vector3::new(0.1, -0.2, 0.3);
        let f = Vector3::new(1.0, 2.0, -9.8);
        let s = imu.measure(5, &w, &f).unwrap();
        assert_eq!(s.gyro, w);
        assert_eq!(s.accel, f);
        assert_eq!(s.t_ns, 5);
    }

    #[test]
    fn misalignment_ordering() {
        let e = TriadErrors { scale_factor: [0.0; 3], misalignment: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] };
        let m = triad_matrix(&e);
        assert_eq!((m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 2)], m[(2, 0)], m[(2, 1)]), (1.0, 2.0, 3.0, 4.0, 5.0, 6.0));
        assert_eq!((m[(0, 0)], m[(1, 1)], m[(2, 2)]), (1.0, 1.0, 1.0));
    }

    #[test]
    fn rejects_bad_input_and_config_atomically() {
        let mut cfg = ImuModelConfig::default();
        cfg.gyro[1].stddev = 0.1;
        let mut imu = ImuModel::new(&cfg, 1).unwrap();
        assert!(imu.measure(0, &Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::zeros()).is_err());
        assert!(imu.measure(0, &Vector3::zeros(), &Vector3::new(0.0, f64::INFINITY, 0.0)).is_err());
        let mut bad = cfg;
        bad.gyro[0].stddev = 5.0;
        bad.accel[2].bias_stddev = -1.0;
        let e = imu.set_config(&bad).unwrap_err();
        assert_eq!(e.to_string(), "imu.accel.z.bias_stddev = -1: must be >= 0");
        assert_eq!(imu.gyro_variance(), Vector3::new(0.0, 0.1 * 0.1, 0.0), "nothing applied");
        let mut bad = cfg;
        bad.gyro_g_sensitivity[4] = f64::NAN;
        assert!(matches!(imu.set_config(&bad), Err(ImuConfigError::NonFiniteTerm { index: 4, .. })));
    }
}
