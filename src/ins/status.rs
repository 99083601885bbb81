//! What the filter reports: [`InsOutput`] (the solution with covariances,
//! for `nav_msgs/Odometry` and PX4 `VehicleOdometry`) and [`InsStatus`]
//! (health, per-measurement innovations and test ratios, flags, counters;
//! for `ins/status` and `/diagnostics`), in the spirit of PX4 EKF2's
//! `estimator_aid_src_*` and `estimator_status` messages.

use nalgebra::{Matrix3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::ins::eskf::UpdateSkip;
use crate::ins::mechanization::NavState;
use crate::ins::state::ImuErrors;
use crate::types::{JamState, TimeNs};

/// The navigation solution with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InsOutput {
    /// Position (of the IMU), velocity NED, attitude q_nb, at `nav.t_ns`.
    pub nav: NavState,
    /// Joint covariance of (position error N,E,D \[m\], velocity error NED
    /// \[m/s\], attitude error phi NED \[rad\]), 9x9, in that order. The attitude
    /// error is a rotation vector about the NED axes (world frame).
    pub cov_pva: SMatrix<f64, 9, 9>,
    /// Bias- and scale-corrected angular rate omega_ib^b, body FRD \[rad/s\]
    /// (includes Earth rate, as a gyro reads).
    pub omega_ib_b: Vector3<f64>,
    /// Corrected specific force, body FRD \[m/s^2\].
    pub f_ib_b: Vector3<f64>,
    /// Estimated IMU errors.
    pub imu_errors: ImuErrors,
    /// PX4 `reset_counter` semantics: increments once per position/velocity reset.
    pub reset_counter: u8,
    /// Horizontal position valid (aided within `noaid_timeout_s`).
    pub hpos_valid: bool,
    pub dead_reckoning: bool,
}

impl InsOutput {
    /// Position covariance, NED \[m^2\].
    pub fn cov_pos_ned(&self) -> Matrix3<f64> {
        self.cov_pva.fixed_view::<3, 3>(0, 0).into_owned()
    }
    /// Velocity covariance, NED \[m^2/s^2\].
    pub fn cov_vel_ned(&self) -> Matrix3<f64> {
        self.cov_pva.fixed_view::<3, 3>(3, 3).into_owned()
    }
    /// Attitude-error covariance about the NED axes \[rad^2\].
    pub fn cov_att_ned(&self) -> Matrix3<f64> {
        self.cov_pva.fixed_view::<3, 3>(6, 6).into_owned()
    }
    /// Attitude-error covariance about the body FRD axes \[rad^2\]
    /// (`C_bn P_phi C_nb`).
    pub fn cov_att_body(&self) -> Matrix3<f64> {
        let c = self.nav.q_nb.to_rotation_matrix().into_inner();
        c.transpose() * self.cov_att_ned() * c
    }
    /// Body-frame velocity `v_b = C_bn v_n` and its covariance, including the
    /// attitude uncertainty: `v_b = C_bn^hat (I + phi x)^T v_n`, so
    /// `d v_b = C_bn (dv + v_n x phi)` to first order.
    pub fn vel_body_frd(&self) -> (Vector3<f64>, Matrix3<f64>) {
        let c_bn = self.nav.q_nb.to_rotation_matrix().into_inner().transpose();
        let v = self.nav.v_ned;
        let sk = Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0);
        // J = C_bn [I, (v x)] acting on (dv, phi).
        let mut j = SMatrix::<f64, 3, 6>::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&c_bn);
        j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(c_bn * sk));
        let cov = self.cov_pva.fixed_view::<6, 6>(3, 3).into_owned();
        (c_bn * v, j * cov * j.transpose())
    }
    /// 1-sigma position, velocity and attitude errors (sqrt of the diagonals).
    pub fn std_pos_vel_att(&self) -> [Vector3<f64>; 3] {
        let d = self.cov_pva.diagonal();
        let s = |i: usize| Vector3::new(d[i].max(0.0).sqrt(), d[i + 1].max(0.0).sqrt(), d[i + 2].max(0.0).sqrt());
        [s(0), s(3), s(6)]
    }
}

/// Why a GPS measurement component was not fused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// The receiver had no fix.
    NoFix,
    /// The fix was not finite (NaN/inf position, std or velocity).
    NonFinite,
    /// The fix is finite but physically implausible (|lat| > 90 deg, height
    /// outside -20..1000 km, speed above 10 km/s, a std above 1e6).
    OutOfRange,
    /// A quality check failed.
    Quality(QualityFail),
    /// Quality checks pass but not yet for `min_healthy_s`.
    NotYetHealthy,
    /// The fix is too far from the filter time.
    TimeOffset,
    /// The innovation failed the chi-square gate (test ratio > 1).
    Gate,
    /// The update was skipped for a numerical reason.
    Numerical(UpdateSkip),
    /// Not configured to be fused (e.g. `fuse_velocity = false`) or absent.
    NotUsed,
    /// The filter was waiting for alignment; the fix was used (or not) for init.
    NotInitialised,
}

/// The first quality check a fix failed (PX4 EKF2 `gps_check_fail_status` style).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QualityFail {
    /// Horizontal accuracy eph above `req_eph_m`.
    Eph,
    /// Vertical accuracy epv above `req_epv_m`.
    Epv,
    /// Speed accuracy above `req_sacc_m_s`.
    Sacc,
    /// Fewer satellites than `req_nsats`.
    NumSats,
    /// The receiver reports jamming.
    Jammed,
}

/// A failed quality check with the fix's value and the configured limit, so
/// the reason can be said exactly (`eph 7.07 m > ins.gps.req_eph_m 3.0 m`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QualityDetail {
    pub check: QualityFail,
    /// The fix's value (eph, epv, speed accuracy, satellites; 1 for jammed).
    pub value: f64,
    /// The configured limit (the `ins.gps.req_*` value).
    pub limit: f64,
    /// The jamming state the receiver reported (for [`QualityFail::Jammed`]).
    pub jam: JamState,
}

impl QualityDetail {
    /// Why the fix was not used, in words, naming the parameter that decided it.
    pub fn text(&self) -> String {
        let lim = |x: f64| if x == x.trunc() { format!("{x:.1}") } else { format!("{x}") };
        match self.check {
            QualityFail::Eph => format!("eph {:.2} m > ins.gps.req_eph_m {} m", self.value, lim(self.limit)),
            QualityFail::Epv => format!("epv {:.2} m > ins.gps.req_epv_m {} m", self.value, lim(self.limit)),
            QualityFail::Sacc => format!("speed accuracy {:.3} m/s > ins.gps.req_sacc_m_s {} m/s", self.value, lim(self.limit)),
            QualityFail::NumSats => format!("{} satellites < ins.gps.req_nsats {}", self.value, self.limit),
            QualityFail::Jammed => format!("the receiver reports jamming ({}) and ins.gps.reject_jammed is true", format!("{:?}", self.jam).to_lowercase()),
        }
    }
}

/// Status of one fused (or not) measurement component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ComponentStatus {
    /// Innovation `z - h(x)` (a priori, before any fusion of this epoch).
    pub innovation: f64,
    /// Innovation variance `H P H^T + R` (a priori).
    pub innovation_variance: f64,
    /// PX4 test ratio `innovation^2 / (gate^2 * innovation_variance)`; > 1 fails the gate.
    pub test_ratio: f64,
    pub fused: bool,
    pub reject: Option<RejectReason>,
}

/// What was done with one GPS epoch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct GpsAidStatus {
    /// Time of the fix.
    pub t_ns: TimeNs,
    /// Position components N, E, D (antenna, NED metres).
    pub pos: [ComponentStatus; 3],
    /// Velocity components N, E, D.
    pub vel: [ComponentStatus; 3],
    /// Normalised innovation squared of the 3D position (chi-square, 3 dof) when fused.
    pub nis_pos: Option<f64>,
    /// NIS of the 3D velocity (3 dof) when fused.
    pub nis_vel: Option<f64>,
    /// Why the whole fix was not used, if it was not.
    pub fix_reject: Option<RejectReason>,
    /// For a failed quality check: the value and the limit that decided it.
    pub quality: Option<QualityDetail>,
    /// This epoch reset position and velocity to the fix.
    pub reset: bool,
    /// This epoch initialised the filter.
    pub initialised: bool,
}

/// Why the last reset happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResetReason {
    /// First good fix after a GPS outage failed the gate.
    RecoveryAfterOutage,
    /// Good fixes failed the gate continuously for `gate_reset_timeout_s`.
    PersistentRejection,
    /// First good fix after an outage in which no horizontal position was
    /// fused for longer than `outage_reset_timeout_s`: position and velocity
    /// are reset to the fix even if it would pass the gate (PX4 EKF2 "GPS
    /// fusion timeout - reset to GPS").
    AidingTimeout,
    /// The filter was initialised again after a restart (IMU gap longer than
    /// `max_imu_gap_s`, or a numerical fault): the whole state jumped.
    Reinitialised,
    /// The heading check ([`crate::ins::realign`]) found the heading wrong
    /// beyond its covariance and turned it to the GPS estimate; position
    /// and velocity were reset to the fix with it.
    HeadingRealigned,
}

/// The filter's mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InsMode {
    /// Collecting IMU data for levelling.
    #[default]
    Aligning,
    /// Levelled, waiting for the first good fix.
    WaitingForGps,
    /// Running with GPS fused recently.
    Aided,
    /// No GPS fused for longer than `dead_reckoning_timeout_s`.
    DeadReckoning,
}

/// Counters of everything that was rejected or repaired (monotonic).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct InsCounters {
    pub imu_samples: u64,
    pub imu_non_finite: u64,
    /// Samples beyond `max_gyro_rad_s` / `max_accel_m_s2`.
    pub imu_out_of_range: u64,
    pub imu_non_monotonic: u64,
    pub imu_gaps: u64,
    pub gps_fixes: u64,
    pub gps_no_fix: u64,
    pub gps_non_finite: u64,
    pub gps_out_of_range: u64,
    pub gps_quality_rejected: u64,
    pub gps_time_rejected: u64,
    /// Epochs with at least one component fused.
    pub gps_fused: u64,
    /// Components rejected by the innovation gate.
    pub gps_gate_rejected: u64,
    /// Scalar updates skipped for numerical reasons.
    pub updates_skipped: u64,
    pub resets: u64,
    /// Covariance diagonals floored.
    pub cov_floored: u64,
    /// Non-finite state or covariance found and the filter restarted.
    pub numeric_restarts: u64,
    /// Filter restarts after an IMU gap longer than `max_imu_gap_s`.
    pub gap_restarts: u64,
    /// Intervals that lost samples (longer than 1.5 nominal periods) and were
    /// bridged with their bridge error added to the covariance ([`crate::ins::gaps`]).
    pub imu_bridged: u64,
    /// Bridged gaps at least `realign.gap_s` long (each arms the heading check).
    pub long_gaps: u64,
    /// Heading realignments from GPS velocity ([`crate::ins::realign`]); each
    /// also resets position and velocity to the fix and steps `reset_counter`,
    /// but is not counted in `resets` (the aiding policy's resets).
    pub heading_realigns: u64,
    /// Heading variance raised to the initial heading uncertainty at a reset
    /// after persistent gate rejection.
    pub heading_inflations: u64,
    /// Specific-force error variances raised to their second-order floor
    /// (large attitude and accelerometer-bias errors at once; `Engine::second_order_floor`).
    pub second_order_floored: u64,
}

/// A snapshot of the filter's health.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct InsStatus {
    /// Filter time (last IMU sample).
    pub t_ns: TimeNs,
    pub mode: InsMode,
    pub initialised: bool,
    /// No horizontal position fused for longer than `dead_reckoning_timeout_s`.
    pub dead_reckoning: bool,
    /// Horizontal position aided within `noaid_timeout_s` (EKF2_NOAID_TOUT).
    pub hpos_valid: bool,
    /// Jamming state reported by the last fix.
    pub jam_state: Option<JamState>,
    /// Time of the last fix that reported jamming.
    pub last_jam_t_ns: Option<TimeNs>,
    pub reset_counter: u8,
    pub last_reset_reason: Option<ResetReason>,
    /// Status of the last GPS epoch.
    pub gps: GpsAidStatus,
    /// Seconds since a GPS horizontal position was last fused (or the filter
    /// initialised/reset); `None` before initialisation.
    pub time_since_gps_fused_s: Option<f64>,
    /// 1-sigma position error N, E, D \[m\].
    pub pos_std_ned: Vector3<f64>,
    /// 1-sigma velocity error N, E, D \[m/s\].
    pub vel_std_ned: Vector3<f64>,
    /// 1-sigma attitude error about N, E, D \[rad\] (about D = heading).
    pub att_std_ned: Vector3<f64>,
    pub imu_errors: ImuErrors,
    pub counters: InsCounters,
    /// The last numerical skip, if any.
    pub last_update_skip: Option<UpdateSkip>,
    /// Length of the last bridged IMU interval that lost samples \[s\] (0 if none).
    pub last_imu_gap_s: f64,
    /// The heading check is armed (after a long gap or a reset): the next
    /// manoeuvre with GPS velocity decides whether the heading is realigned.
    pub heading_check_armed: bool,
}
