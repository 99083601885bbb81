//! The GPS receiver model: truth plus noise set by the `SIM_GPS_*` parameters,
//! and the two jamming behaviours.
//!
//! ## Normal fix
//!
//! Position error in metres, independent per epoch (white), drawn in the local
//! NED frame: north and east N(0, `pos_std_m`) each, down N(0, `alt_std_m`),
//! and converted to latitude/longitude/height **at the current position** with
//! the WGS-84 radii of curvature ([`Geodetic::offset_ned`]). (gz-sensors'
//! NavSat adds its horizontal noise in degrees, gz-sensors#325; this does
//! not.) Velocity NED error N(0, `vxy_std_m_s`) north and east, N(0,
//! `vz_std_m_s`) down. The reported `pos_std_ned` / `vel_std_ned` are exactly
//! the standard deviations applied. Zero standard deviations give the truth
//! exactly. `num_sats` is the configured count; as with PX4's `SIM_GPS_USED`,
//! fewer than 4 satellites means no fix.
//!
//! ## Jamming (see [`crate::sim::jamming`] for when it is on)
//!
//! - `Denied`: no fix at all: status `NoFix`, NaN position, no velocity,
//!   0 satellites, standard deviations `+inf` (unknown, so any accuracy gate
//!   rejects the epoch; never NaN, on which comparisons silently pass).
//! - `Degraded`: after PX4's GNSS failure injection "garbage"
//!   (`FailureInjectionGnss.cpp`, interfaces.md section 2), a fix that is
//!   still reported but much worse: eph 20-40 m, epv 30-54 m, 2-6 satellites,
//!   velocity jitter of PX4's +-2 m/s class. Unlike PX4, whose uniform jitter
//!   does not match the eph it reports, the covariances here are honest: at
//!   the start of each degraded episode (each rising edge of `Degraded`) the
//!   model draws `eph ~ U[20, 40] m` and `epv ~ U[30, 54] m` from the jamming
//!   stream and applies N(0, eph/sqrt(2)) north and east (so
//!   `sqrt(std_n^2 + std_e^2) = eph`, PX4's definition) and N(0, epv) down for
//!   the whole episode; the velocity error is N(0, 2/sqrt(3) m/s) per
//!   horizontal axis (the variance of PX4's uniform +-2 m/s) and 1.5 times that
//!   down. Never less than the normal configured noise. The satellite count is
//!   drawn per epoch in 2..=6. PX4's optional initial 1-6 s blackout is not
//!   modelled here: schedule a `Denied` window before a `Degraded` one for that.
//!
//!   **White, not correlated.** Real jammed-receiver errors are time
//!   correlated. They are kept white here on purpose: a `NavSatFix`
//!   covariance describes one epoch and every consumer (PX4 EKF2, our ESKF)
//!   treats epochs as independent, so a correlated error with a marginally
//!   correct std would still make a consistent filter overconfident. With white
//!   errors the reported covariance is the complete truth about the error,
//!   and normalised errors have unit variance.
//!
//! ## Antenna lever arm
//!
//! By default the antenna is at the IMU point. With
//! [`GpsModel::set_lever_arm`] (`l_b`, body FRD, m) the receiver measures the
//! antenna: position `r + C_nb l_b` (converted at the IMU position) and
//! velocity `v + C_nb (omega_eb_b x l_b)`, `omega_eb_b = omega_ib_b - C_bn
//! omega_ie_n` (the usual lever-arm relations, Groves 2nd ed., chapter 14; the
//! transport rate is left out of `omega_eb_b`, about 1e-6 rad/s at 10 m/s).
//!
//! Random streams: position noise from `GPS_POS`, velocity from `GPS_VEL`
//! (three standard normals each per epoch, always drawn, whatever the mode, so
//! jamming never shifts the noise sequence of later epochs), episode and
//! satellite draws from `GPS_JAM`.

use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::config::{GpsConfig, JamMode};
use crate::rng::{self, streams};
use crate::sim::noise::NonFinite;
use crate::types::{FixStatus, GpsFix, JamState, TruthState};

/// Degraded-mode (jamming "garbage") constants, after PX4 `FailureInjectionGnss.cpp`.
pub mod degraded {
    /// Horizontal accuracy eph \[m\] is drawn uniformly in this range per episode.
    pub const EPH_RANGE_M: (f64, f64) = (20.0, 40.0);
    /// Vertical accuracy epv \[m\] range per episode.
    pub const EPV_RANGE_M: (f64, f64) = (30.0, 54.0);
    /// Satellites used, drawn per epoch in this inclusive range.
    pub const SATS_RANGE: (u8, u8) = (2, 6);
    /// Horizontal velocity error std per axis [m/s]: the std of U[-2, 2].
    pub const VEL_STD_H_M_S: f64 = 1.154_700_538_379_251_5; // 2 / sqrt(3)
    /// Vertical velocity error std [m/s].
    pub const VEL_STD_V_M_S: f64 = 1.5 * VEL_STD_H_M_S;
}

/// PX4 `SIM_GPS_USED`: fewer satellites than this means no fix.
pub const MIN_SATS_FOR_FIX: u8 = 4;

/// A rejected GPS configuration value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: must be finite and >= 0")]
pub struct GpsConfigError {
    pub field: &'static str,
    pub value: f64,
}

/// Check the noise values of a GPS configuration.
pub fn validate(cfg: &GpsConfig) -> Result<(), GpsConfigError> {
    for (field, value) in [
        ("SIM_GPS_POS_STD", cfg.pos_std_m),
        ("SIM_GPS_ALT_STD", cfg.alt_std_m),
        ("SIM_GPS_VXY_STD", cfg.vxy_std_m_s),
        ("SIM_GPS_VZ_STD", cfg.vz_std_m_s),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(GpsConfigError { field, value });
        }
    }
    Ok(())
}

/// Noise of the current degraded episode (per-axis standard deviations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DegradedEpisode {
    /// Drawn horizontal accuracy eph [m]; north and east std are eph/sqrt(2).
    pub eph_m: f64,
    /// Drawn vertical accuracy epv [m].
    pub epv_m: f64,
}

/// The GPS receiver. Deterministic given the seed.
#[derive(Debug, Clone)]
pub struct GpsModel {
    cfg: GpsConfig,
    rng_pos: ChaCha8Rng,
    rng_vel: ChaCha8Rng,
    rng_jam: ChaCha8Rng,
    episode: Option<DegradedEpisode>,
    lever_arm_b: Vector3<f64>,
}

impl GpsModel {
    pub fn new(cfg: &GpsConfig, seed: u64) -> Result<Self, GpsConfigError> {
        validate(cfg)?;
        Ok(Self {
            cfg: *cfg,
            rng_pos: rng::stream(seed, streams::GPS_POS),
            rng_vel: rng::stream(seed, streams::GPS_VEL),
            rng_jam: rng::stream(seed, streams::GPS_JAM),
            episode: None,
            lever_arm_b: Vector3::zeros(),
        })
    }

    /// Put the antenna at `l_b` [m] from the IMU, body FRD (default zero).
    /// Rejected if not finite.
    pub fn set_lever_arm(&mut self, l_b: Vector3<f64>) -> Result<(), NonFinite> {
        if !l_b.iter().all(|v| v.is_finite()) {
            return Err(NonFinite { what: "GPS lever arm" });
        }
        self.lever_arm_b = l_b;
        Ok(())
    }

    pub fn lever_arm(&self) -> Vector3<f64> {
        self.lever_arm_b
    }

    /// True antenna position and velocity for an IMU truth state.
    pub fn antenna_truth(&self, truth: &TruthState) -> (crate::earth::Geodetic, Vector3<f64>) {
        if self.lever_arm_b == Vector3::zeros() {
            return (truth.pos, truth.v_ned);
        }
        let l = &self.lever_arm_b;
        let omega_eb_b = truth.omega_ib_b - truth.q_nb.inverse_transform_vector(&crate::earth::omega_ie_ned(truth.pos.lat_rad));
        let pos = truth.pos.offset_ned(&(truth.q_nb * l));
        let v = truth.v_ned + truth.q_nb * omega_eb_b.cross(l);
        (pos, v)
    }

    /// Change the configuration live, from the next epoch. Invalid values are
    /// rejected and the old configuration stays. A running degraded episode
    /// keeps its drawn accuracy.
    pub fn set_config(&mut self, cfg: &GpsConfig) -> Result<(), GpsConfigError> {
        validate(cfg)?;
        self.cfg = *cfg;
        Ok(())
    }

    pub fn config(&self) -> &GpsConfig {
        &self.cfg
    }

    /// The current degraded episode, if one is running.
    pub fn degraded_episode(&self) -> Option<DegradedEpisode> {
        self.episode
    }

    /// One receiver epoch for the truth `truth` under the jamming state `jam`
    /// (from [`crate::sim::jamming::jam_at`]). Non-finite truth is rejected.
    pub fn measure(&mut self, truth: &TruthState, jam: Option<JamMode>) -> Result<GpsFix, NonFinite> {
        if !truth.pos.is_finite() {
            return Err(NonFinite { what: "truth position" });
        }
        if !truth.v_ned.iter().all(|v| v.is_finite()) {
            return Err(NonFinite { what: "truth velocity" });
        }
        if self.lever_arm_b != Vector3::zeros()
            && !(truth.omega_ib_b.iter().all(|v| v.is_finite()) && truth.q_nb.coords.iter().all(|v| v.is_finite()))
        {
            return Err(NonFinite { what: "truth attitude or rate" });
        }
        // Unit draws first, always, whatever the mode.
        let zp = Vector3::new(self.normal_pos(), self.normal_pos(), self.normal_pos());
        let zv = Vector3::new(self.normal_vel(), self.normal_vel(), self.normal_vel());

        let c = &self.cfg;
        // gps_ideal: zero noise (the draws above still happen, so the
        // streams stay aligned when it is switched back).
        let k = if c.ideal { 0.0 } else { 1.0 };
        let normal_pos_std = Vector3::new(c.pos_std_m, c.pos_std_m, c.alt_std_m) * k;
        let normal_vel_std = Vector3::new(c.vxy_std_m_s, c.vxy_std_m_s, c.vz_std_m_s) * k;

        let (pos_std, vel_std, num_sats, jam_state) = match jam {
            Some(JamMode::Denied) => {
                self.episode = None;
                return Ok(no_fix(truth.t_ns, JamState::Denied));
            }
            Some(JamMode::Degraded) => {
                let ep = match self.episode {
                    Some(ep) => ep,
                    None => {
                        let ep = DegradedEpisode {
                            eph_m: self.rng_jam.random_range(degraded::EPH_RANGE_M.0..=degraded::EPH_RANGE_M.1),
                            epv_m: self.rng_jam.random_range(degraded::EPV_RANGE_M.0..=degraded::EPV_RANGE_M.1),
                        };
                        self.episode = Some(ep);
                        ep
                    }
                };
                let h = ep.eph_m / std::f64::consts::SQRT_2;
                let pos_std = Vector3::new(h, h, ep.epv_m).sup(&normal_pos_std);
                let vel_std =
                    Vector3::new(degraded::VEL_STD_H_M_S, degraded::VEL_STD_H_M_S, degraded::VEL_STD_V_M_S).sup(&normal_vel_std);
                let sats = self.rng_jam.random_range(degraded::SATS_RANGE.0..=degraded::SATS_RANGE.1);
                (pos_std, vel_std, sats, JamState::Degraded)
            }
            None => {
                self.episode = None;
                if c.num_sats < MIN_SATS_FOR_FIX {
                    return Ok(GpsFix { num_sats: c.num_sats, ..no_fix(truth.t_ns, JamState::Ok) });
                }
                (normal_pos_std, normal_vel_std, c.num_sats, JamState::Ok)
            }
        };

        let d_ned = pos_std.component_mul(&zp);
        let dv_ned = vel_std.component_mul(&zv);
        let (antenna_pos, antenna_v) = self.antenna_truth(truth);
        let pos = antenna_pos.offset_ned(&d_ned);
        let v_ned = antenna_v + dv_ned;
        if !pos.is_finite() || !v_ned.iter().all(|v| v.is_finite()) {
            return Err(NonFinite { what: "GPS output" });
        }
        Ok(GpsFix {
            t_ns: truth.t_ns,
            status: FixStatus::Fix,
            pos,
            pos_std_ned: pos_std,
            v_ned: Some(v_ned),
            vel_std_ned: vel_std,
            num_sats,
            jam: jam_state,
        })
    }

    fn normal_pos(&mut self) -> f64 {
        self.rng_pos.sample(StandardNormal)
    }
    fn normal_vel(&mut self) -> f64 {
        self.rng_vel.sample(StandardNormal)
    }
}

/// An epoch without a solution.
fn no_fix(t_ns: u64, jam: JamState) -> GpsFix {
    GpsFix {
        t_ns,
        status: FixStatus::NoFix,
        pos: crate::earth::Geodetic::nan(),
        pos_std_ned: Vector3::repeat(f64::INFINITY),
        v_ned: None,
        vel_std_ned: Vector3::repeat(f64::INFINITY),
        num_sats: 0,
        jam,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::trajectory::{self, DEFAULT_ORIGIN};

    fn truth() -> TruthState {
        trajectory::scenario("stationary", DEFAULT_ORIGIN).unwrap().state_at(0)
    }

    #[test]
    fn zero_noise_is_truth_exactly() {
        let cfg = GpsConfig { pos_std_m: 0.0, alt_std_m: 0.0, vxy_std_m_s: 0.0, vz_std_m_s: 0.0, ..Default::default() };
        let mut g = GpsModel::new(&cfg, 3).unwrap();
        let t = truth();
        for _ in 0..10 {
            let f = g.measure(&t, None).unwrap();
            assert_eq!(f.pos, t.pos);
            assert_eq!(f.v_ned, Some(t.v_ned));
            assert_eq!(f.status, FixStatus::Fix);
            assert_eq!(f.jam, JamState::Ok);
            assert_eq!(f.pos_std_ned, Vector3::zeros());
        }
    }

    #[test]
    fn the_ideal_switch_gives_the_truth_whatever_the_stds() {
        let noisy = GpsConfig { pos_std_m: 5.0, ..Default::default() };
        let mut a = GpsModel::new(&GpsConfig { ideal: true, ..noisy }, 7).unwrap();
        let t = truth();
        let f = a.measure(&t, None).unwrap();
        assert_eq!(f.pos_std_ned, Vector3::zeros());
        assert_eq!(f.vel_std_ned, Vector3::zeros());
        assert_eq!(f.pos.ned_from(&t.pos), Vector3::zeros());
        assert_eq!(f.v_ned, Some(t.v_ned));
        // Switched back at run time: the noise returns, on the same stream as a
        // model that never had the switch.
        a.set_config(&noisy).unwrap();
        let mut b = GpsModel::new(&noisy, 7).unwrap();
        b.measure(&t, None).unwrap();
        assert_eq!(a.measure(&t, None).unwrap(), b.measure(&t, None).unwrap());
    }

    #[test]
    fn few_satellites_is_no_fix_and_bad_config_rejected() {
        let mut g = GpsModel::new(&GpsConfig { num_sats: 3, ..Default::default() }, 1).unwrap();
        let f = g.measure(&truth(), None).unwrap();
        assert_eq!(f.status, FixStatus::NoFix);
        assert_eq!(f.num_sats, 3);
        assert!(g.set_config(&GpsConfig { pos_std_m: f64::NAN, ..Default::default() }).is_err());
        assert!(g.set_config(&GpsConfig { vz_std_m_s: -0.1, ..Default::default() }).is_err());
        assert_eq!(g.config().num_sats, 3);
        let mut bad = truth();
        bad.pos.lat_rad = f64::NAN;
        assert!(g.measure(&bad, None).is_err());
    }

    #[test]
    fn lever_arm_moves_the_antenna() {
        let cfg = GpsConfig { pos_std_m: 0.0, alt_std_m: 0.0, vxy_std_m_s: 0.0, vz_std_m_s: 0.0, ..Default::default() };
        let mut g = GpsModel::new(&cfg, 3).unwrap();
        let mut t = truth();
        // Yawed 90 deg (nose east), antenna 1 m forward and 0.5 m up (FRD z = -0.5).
        t.q_nb = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let ie_b = t.q_nb.inverse_transform_vector(&crate::earth::omega_ie_ned(t.pos.lat_rad));
        t.omega_ib_b = ie_b + Vector3::new(0.0, 0.0, 0.2); // yawing at 0.2 rad/s
        g.set_lever_arm(Vector3::new(1.0, 0.0, -0.5)).unwrap();
        let f = g.measure(&t, None).unwrap();
        let d = f.pos.ned_from(&t.pos);
        assert!((d - Vector3::new(0.0, 1.0, -0.5)).norm() < 1e-6, "{d}");
        // omega x l = (0, 0, 0.2) x (1, 0, -0.5) = (0, 0.2, 0) body = right = south in NED.
        let v = f.v_ned.unwrap() - t.v_ned;
        assert!((v - Vector3::new(-0.2, 0.0, 0.0)).norm() < 1e-12, "{v}");
        assert!(g.set_lever_arm(Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    }

    #[test]
    fn degraded_episode_is_kept_then_redrawn() {
        let mut g = GpsModel::new(&GpsConfig::default(), 9).unwrap();
        let t = truth();
        let a = g.measure(&t, Some(JamMode::Degraded)).unwrap();
        let b = g.measure(&t, Some(JamMode::Degraded)).unwrap();
        assert_eq!(a.pos_std_ned, b.pos_std_ned);
        assert!((a.eph() - g.degraded_episode().unwrap().eph_m).abs() < 1e-12);
        g.measure(&t, None).unwrap();
        assert!(g.degraded_episode().is_none());
        let c = g.measure(&t, Some(JamMode::Degraded)).unwrap();
        assert_ne!(a.pos_std_ned, c.pos_std_ned);
    }
}
