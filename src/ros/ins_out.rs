//! The onboard INS solution (NED/FRD, [`InsOutput`], [`CoreInsStatus`]) ->
//! ROS messages. Pure functions, no DDS, no clock.
//!
//! Conventions of the published messages:
//! - **Origin**: the world (`map`, ENU) frame and the PX4 NED frame share one
//!   origin, the first truth position of the scenario (the same origin as
//!   `truth/odometry`), so `ins/odometry` and `truth/odometry` compare
//!   directly and PX4 gets a local NED position about a fixed point.
//!   Positions are curvilinear local offsets (`Geodetic::ned_from`).
//! - `ins/odometry` (nav_msgs/Odometry): pose of `frames.base` (FLU) in
//!   `frames.world` (ENU). Pose covariance 6x6 row-major (x, y, z, rotation
//!   about x, y, z): the filter's joint position / attitude-error covariance
//!   with both blocks re-expressed in ENU (`T P T^T`, T the NED->ENU axis
//!   swap; the attitude error is a rotation vector about the world axes, so
//!   it swaps like a vector). Twist in the body FLU frame: velocity w.r.t.
//!   the Earth with its covariance including the attitude uncertainty
//!   ([`InsOutput::vel_body_frd`]), angular rate w.r.t. the local-level frame
//!   (bias-corrected gyro minus Earth and transport rates, as
//!   `truth/odometry`) with the filter's assumed gyro white-noise variance
//!   plus its gyro-bias uncertainty on the diagonal.
//! - `/fmu/in/vehicle_visual_odometry` (px4_msgs/VehicleOdometry): see
//!   [`px4_odometry`].
//! - `ins/status`: `msg/msg/InsStatus.msg`; see [`ins_status`].
//! - `/diagnostics`: one DiagnosticStatus `ins_gps_sim: INS`; see [`diagnostics`].

use nalgebra::{Matrix3, Vector3};

use super::convert::omega_nb_b;
use super::msgs::{
    Covariance6, DiagnosticArray, DiagnosticStatus, Header, InsStatus, KeyValue, Odometry, Point, Pose,
    PoseWithCovariance, Quaternion, Time, Twist, TwistWithCovariance, Vector3 as RosVector3, VehicleOdometry,
};
use crate::earth::Geodetic;
use crate::frames;
use crate::ins::status::{ComponentStatus, QualityFail};
use crate::ins::{InsMode, InsOutput, InsStatus as CoreInsStatus, RejectReason};
use crate::types::{JamState, TimeNs, TruthState};

/// Name of the DiagnosticStatus on `/diagnostics`.
pub const DIAG_NAME: &str = "ins_gps_sim: INS";
/// `quality` sent to PX4 while aided (1..100 scale).
pub const QUALITY_AIDED: i8 = 100;
/// `quality` while dead reckoning with the horizontal position still valid.
pub const QUALITY_DEAD_RECKONING: i8 = 50;

/// NED->ENU axis swap.
fn t_ned_enu() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

fn rv(v: &Vector3<f64>) -> RosVector3 {
    RosVector3 { x: v.x, y: v.y, z: v.z }
}

fn put3(c: &mut Covariance6, r0: usize, c0: usize, m: &Matrix3<f64>) {
    for r in 0..3 {
        for k in 0..3 {
            c.0[(r0 + r) * 6 + c0 + k] = m[(r, k)];
        }
    }
}

/// The true yaw [rad] of a truth state (for the heading hint).
pub fn truth_yaw(t: &TruthState) -> f64 {
    frames::euler_from_q(&t.q_nb).2
}

/// Angular-rate variance per body axis [(rad/s)^2] that the twist
/// covariance reports: the filter's white-noise variance per sample plus the
/// gyro-bias variance (`FilterImuSpec`: density^2 * rate + GM or initial std^2).
pub fn gyro_rate_variance(spec: &crate::ins::FilterImuSpec, imu_rate_hz: f64) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        let white = spec.gyro_noise_density[i].powi(2) * imu_rate_hz;
        let bias = spec.gyro_bias_gm_std[i].max(spec.gyro_bias_init_std[i]).powi(2);
        white + bias
    })
}

/// `nav_msgs/Odometry` of the INS solution (ENU/FLU about `origin`).
pub fn ins_odometry(o: &InsOutput, origin: &Geodetic, world: &str, base: &str, gyro_var_frd: &Vector3<f64>, stamp: Time) -> Odometry {
    let t = t_ned_enu();
    let p_enu = frames::ned_to_enu(&o.nav.pos.ned_from(origin));
    let q = frames::q_enu_flu_from_q_ned_frd(&o.nav.q_nb);
    let p = &o.cov_pva;
    let pp: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let pa: Matrix3<f64> = p.fixed_view::<3, 3>(0, 6).into_owned();
    let aa: Matrix3<f64> = p.fixed_view::<3, 3>(6, 6).into_owned();
    let mut pose_cov = Covariance6::default();
    put3(&mut pose_cov, 0, 0, &(t * pp * t.transpose()));
    put3(&mut pose_cov, 0, 3, &(t * pa * t.transpose()));
    put3(&mut pose_cov, 3, 0, &(t * pa.transpose() * t.transpose()));
    put3(&mut pose_cov, 3, 3, &(t * aa * t.transpose()));

    let (v_b, v_cov) = o.vel_body_frd();
    let truth_like = TruthState {
        t_ns: o.nav.t_ns,
        pos: o.nav.pos,
        v_ned: o.nav.v_ned,
        q_nb: o.nav.q_nb,
        omega_ib_b: o.omega_ib_b,
        f_ib_b: o.f_ib_b,
    };
    let w_b = omega_nb_b(&truth_like);
    let mut twist_cov = Covariance6::default();
    put3(&mut twist_cov, 0, 0, &frames::cov_frd_to_flu(&v_cov));
    put3(&mut twist_cov, 3, 3, &frames::cov_frd_to_flu(&Matrix3::from_diagonal(gyro_var_frd)));
    Odometry {
        header: Header { stamp, frame_id: world.to_owned() },
        child_frame_id: base.to_owned(),
        pose: PoseWithCovariance {
            pose: Pose { position: Point { x: p_enu.x, y: p_enu.y, z: p_enu.z }, orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w } },
            covariance: pose_cov,
        },
        twist: TwistWithCovariance {
            twist: Twist { linear: rv(&frames::frd_to_flu(&v_b)), angular: rv(&frames::frd_to_flu(&w_b)) },
            covariance: twist_cov,
        },
    }
}

fn f3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// `px4_msgs/VehicleOdometry` of the INS solution (`None` before
/// initialisation): pose frame NED about `origin`, q = q_nb (w, x, y, z)
/// body FRD -> NED, velocity frame NED, angular velocity body FRD w.r.t. the
/// local-level frame (bias-corrected), variances = diagonals of the
/// position, attitude-error (about N, E, D: roll-ish, pitch-ish, yaw) and
/// velocity covariances. Before initialisation: position, velocity and q
/// NaN, quality 0. While the horizontal position is invalid: position NaN
/// (velocity and attitude still sent), quality 0. Quality 100 aided, 50
/// dead reckoning.
pub fn px4_odometry(o: Option<&InsOutput>, origin: &Geodetic, reset_counter: u8, timestamp_us: u64, timestamp_sample_us: u64) -> VehicleOdometry {
    let nan3 = [f32::NAN; 3];
    let mut m = VehicleOdometry {
        timestamp: timestamp_us,
        timestamp_sample: timestamp_sample_us,
        pose_frame: VehicleOdometry::POSE_FRAME_NED,
        position: nan3,
        q: [f32::NAN; 4],
        velocity_frame: VehicleOdometry::VELOCITY_FRAME_NED,
        velocity: nan3,
        angular_velocity: nan3,
        position_variance: nan3,
        orientation_variance: nan3,
        velocity_variance: nan3,
        reset_counter,
        quality: 0,
    };
    let Some(o) = o else { return m };
    let d = o.cov_pva.diagonal();
    if o.hpos_valid {
        m.position = f3(&o.nav.pos.ned_from(origin));
        m.quality = if o.dead_reckoning { QUALITY_DEAD_RECKONING } else { QUALITY_AIDED };
    }
    m.position_variance = [d[0] as f32, d[1] as f32, d[2] as f32];
    m.velocity = f3(&o.nav.v_ned);
    m.velocity_variance = [d[3] as f32, d[4] as f32, d[5] as f32];
    m.orientation_variance = [d[6] as f32, d[7] as f32, d[8] as f32];
    let q = frames::q_to_wxyz(&o.nav.q_nb);
    m.q = [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32];
    let tl = TruthState { t_ns: o.nav.t_ns, pos: o.nav.pos, v_ned: o.nav.v_ned, q_nb: o.nav.q_nb, omega_ib_b: o.omega_ib_b, f_ib_b: o.f_ib_b };
    m.angular_velocity = f3(&omega_nb_b(&tl));
    m.reset_counter = o.reset_counter;
    m
}

/// Text of a reject reason, as `msg/msg/InsStatus.msg` documents it
/// (`gate`, `no_fix`, `quality:eph`, `numerical:...`).
pub fn reject_text(r: &RejectReason) -> String {
    match r {
        RejectReason::NoFix => "no_fix".into(),
        RejectReason::NonFinite => "non_finite".into(),
        RejectReason::OutOfRange => "out_of_range".into(),
        RejectReason::Quality(q) => format!(
            "quality:{}",
            match q {
                QualityFail::Eph => "eph",
                QualityFail::Epv => "epv",
                QualityFail::Sacc => "sacc",
                QualityFail::NumSats => "num_sats",
                QualityFail::Jammed => "jammed",
            }
        ),
        RejectReason::NotYetHealthy => "not_yet_healthy".into(),
        RejectReason::TimeOffset => "time_offset".into(),
        RejectReason::Gate => "gate".into(),
        RejectReason::Numerical(u) => format!("numerical:{u}"),
        RejectReason::NotUsed => "not_used".into(),
        RejectReason::NotInitialised => "not_initialised".into(),
    }
}

fn mode_code(m: InsMode) -> u8 {
    match m {
        InsMode::Aligning => InsStatus::MODE_ALIGNING,
        InsMode::WaitingForGps => InsStatus::MODE_WAITING_FOR_GPS,
        InsMode::Aided => InsStatus::MODE_AIDED,
        InsMode::DeadReckoning => InsStatus::MODE_DEAD_RECKONING,
    }
}

fn jam_code(j: Option<JamState>) -> u8 {
    match j {
        None | Some(JamState::Ok) => InsStatus::JAM_NONE,
        Some(JamState::Denied) => InsStatus::JAM_DENIED,
        Some(JamState::Degraded) => InsStatus::JAM_DEGRADED,
    }
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn ns_to_s(t: TimeNs) -> f64 {
    t as f64 * 1e-9
}

/// `ins_gps_sim_msgs/InsStatus` of a filter status snapshot.
pub fn ins_status(s: &CoreInsStatus, frame_id: &str, stamp: Time) -> InsStatus {
    let comps: Vec<&ComponentStatus> = s.gps.pos.iter().chain(s.gps.vel.iter()).collect();
    let c = &s.counters;
    InsStatus {
        header: Header { stamp, frame_id: frame_id.to_owned() },
        mode: mode_code(s.mode),
        initialised: s.initialised,
        dead_reckoning: s.dead_reckoning,
        horizontal_position_valid: s.hpos_valid,
        jamming_state: jam_code(s.jam_state),
        reset_counter: s.reset_counter,
        time_since_gps_fused: s.time_since_gps_fused_s.unwrap_or(f64::NAN),
        gps_stamp: ns_to_s(s.gps.t_ns),
        innovation: std::array::from_fn(|i| comps[i].innovation),
        innovation_variance: std::array::from_fn(|i| comps[i].innovation_variance),
        test_ratio: std::array::from_fn(|i| comps[i].test_ratio),
        fused: std::array::from_fn(|i| comps[i].fused),
        reject_reason: std::array::from_fn(|i| comps[i].reject.as_ref().map(reject_text).unwrap_or_default()),
        fix_reject_reason: s.gps.fix_reject.as_ref().map(reject_text).unwrap_or_default(),
        nis_position: s.gps.nis_pos.unwrap_or(f64::NAN),
        nis_velocity: s.gps.nis_vel.unwrap_or(f64::NAN),
        position_std: v3(&s.pos_std_ned),
        velocity_std: v3(&s.vel_std_ned),
        attitude_std: v3(&s.att_std_ned),
        gyro_bias: v3(&s.imu_errors.gyro_bias),
        accel_bias: v3(&s.imu_errors.accel_bias),
        imu_samples: c.imu_samples,
        imu_rejected: c.imu_non_finite + c.imu_out_of_range + c.imu_non_monotonic,
        gps_fused: c.gps_fused,
        gps_rejected: c.gps_non_finite + c.gps_out_of_range + c.gps_quality_rejected + c.gps_time_rejected + c.gps_gate_rejected,
        updates_skipped: c.updates_skipped,
        imu_gaps: c.imu_gaps,
        imu_bridged: c.imu_bridged,
        long_gaps: c.long_gaps,
        heading_realigns: c.heading_realigns,
        last_imu_gap: s.last_imu_gap_s,
        heading_check_armed: s.heading_check_armed,
    }
}

/// Diagnostic level and message of a status: ERROR when initialised and the
/// horizontal position is invalid; WARN while dead reckoning or not yet
/// initialised; OK otherwise.
pub fn diag_level(s: &CoreInsStatus) -> (u8, String) {
    if s.initialised && !s.hpos_valid {
        (DiagnosticStatus::ERROR, "horizontal position invalid (no GPS aiding beyond the no-aiding timeout)".into())
    } else if s.dead_reckoning {
        (DiagnosticStatus::WARN, "dead reckoning (no GPS fused)".into())
    } else if !s.initialised {
        (DiagnosticStatus::WARN, format!("not initialised ({})", mode_name(s.mode)))
    } else {
        (DiagnosticStatus::OK, "GPS aided".into())
    }
}

fn mode_name(m: InsMode) -> &'static str {
    match m {
        InsMode::Aligning => "aligning",
        InsMode::WaitingForGps => "waiting_for_gps",
        InsMode::Aided => "aided",
        InsMode::DeadReckoning => "dead_reckoning",
    }
}

/// `/diagnostics` with one status for the INS.
pub fn diagnostics(s: &CoreInsStatus, hardware_id: &str, stamp: Time) -> DiagnosticArray {
    let (level, message) = diag_level(s);
    let kv = |k: &str, v: String| KeyValue { key: k.into(), value: v };
    let hstd = s.pos_std_ned.x.hypot(s.pos_std_ned.y);
    let values = vec![
        kv("mode", mode_name(s.mode).into()),
        kv("initialised", s.initialised.to_string()),
        kv("dead_reckoning", s.dead_reckoning.to_string()),
        kv("horizontal_position_valid", s.hpos_valid.to_string()),
        kv("jamming_state", format!("{:?}", s.jam_state.unwrap_or(JamState::Ok)).to_lowercase()),
        kv("reset_counter", s.reset_counter.to_string()),
        kv("time_since_gps_fused_s", s.time_since_gps_fused_s.map(|t| format!("{t:.3}")).unwrap_or_else(|| "nan".into())),
        kv("horizontal_position_std_m", format!("{hstd:.3}")),
        kv("vertical_position_std_m", format!("{:.3}", s.pos_std_ned.z)),
        kv("heading_std_deg", format!("{:.3}", s.att_std_ned.z.to_degrees())),
        kv("gps_fused", s.counters.gps_fused.to_string()),
        kv("imu_gaps", s.counters.imu_gaps.to_string()),
        kv("imu_bridged", s.counters.imu_bridged.to_string()),
        kv("long_gaps", s.counters.long_gaps.to_string()),
        kv("last_imu_gap_s", format!("{:.3}", s.last_imu_gap_s)),
        kv("heading_realigns", s.counters.heading_realigns.to_string()),
        kv("heading_check_armed", s.heading_check_armed.to_string()),
    ];
    DiagnosticArray {
        header: Header { stamp, frame_id: String::new() },
        status: vec![DiagnosticStatus { level, name: DIAG_NAME.into(), message, hardware_id: hardware_id.into(), values }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ins::mechanization::NavState;
    use crate::ins::state::ImuErrors;
    use nalgebra::{SMatrix, UnitQuaternion};

    fn origin() -> Geodetic {
        Geodetic::from_deg(47.397742, 8.545594, 488.0)
    }

    fn output(yaw: f64) -> InsOutput {
        let mut cov = SMatrix::<f64, 9, 9>::zeros();
        // Position N, E, D variances 1, 4, 9; attitude about N, E, D 1e-4, 2e-4, 3e-4.
        for (i, v) in [1.0, 4.0, 9.0, 0.01, 0.02, 0.03, 1e-4, 2e-4, 3e-4].iter().enumerate() {
            cov[(i, i)] = *v;
        }
        // A north-position / down-attitude correlation.
        cov[(0, 8)] = 1e-3;
        cov[(8, 0)] = 1e-3;
        InsOutput {
            nav: NavState {
                t_ns: 0,
                pos: origin().offset_ned(&Vector3::new(10.0, -20.0, -5.0)),
                v_ned: Vector3::new(1.0, 2.0, -0.5),
                q_nb: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            },
            cov_pva: cov,
            omega_ib_b: Vector3::zeros(),
            f_ib_b: Vector3::new(0.0, 0.0, -9.81),
            imu_errors: ImuErrors::default(),
            reset_counter: 3,
            hpos_valid: true,
            dead_reckoning: false,
        }
    }

    #[test]
    fn odometry_is_enu_with_swapped_covariance() {
        let o = output(std::f64::consts::FRAC_PI_2);
        let m = ins_odometry(&o, &origin(), "map", "base_link", &Vector3::new(1e-6, 2e-6, 3e-6), Time::ZERO);
        let p = m.pose.pose.position;
        assert!((p.x + 20.0).abs() < 1e-6 && (p.y - 10.0).abs() < 1e-6 && (p.z - 5.0).abs() < 1e-6, "{p:?}");
        // Facing east: identity in ENU/FLU.
        assert!((m.pose.pose.orientation.w.abs() - 1.0).abs() < 1e-12);
        let c = m.pose.covariance;
        // x = east (NED var 4), y = north (1), z = up (9); rotations about E, N, U.
        assert_eq!([c.at(0, 0), c.at(1, 1), c.at(2, 2)], [4.0, 1.0, 9.0]);
        assert_eq!([c.at(3, 3), c.at(4, 4), c.at(5, 5)], [2e-4, 1e-4, 3e-4]);
        // north pos (ENU y) with down rotation (ENU z rotation, sign flipped).
        assert_eq!(c.at(1, 5), -1e-3);
        assert_eq!(c.at(5, 1), -1e-3);
        assert_eq!(c.at(0, 5), 0.0);
        // Symmetric.
        for r in 0..6 {
            for k in 0..6 {
                assert_eq!(c.at(r, k), c.at(k, r));
            }
        }
        // Body FLU velocity of v_ned (1, 2, -0.5) facing east: forward 2, left 1, up 0.5.
        let l = m.twist.twist.linear;
        assert!((l.x - 2.0).abs() < 1e-12 && (l.y - 1.0).abs() < 1e-12 && (l.z - 0.5).abs() < 1e-12, "{l:?}");
        assert_eq!(m.twist.covariance.at(5, 5), 3e-6);
    }

    #[test]
    fn px4_is_ned_with_diagonal_variances() {
        let o = output(0.3);
        let m = px4_odometry(Some(&o), &origin(), 0, 10, 9);
        assert_eq!((m.pose_frame, m.velocity_frame), (1, 1));
        assert!((m.position[0] - 10.0).abs() < 1e-3 && (m.position[1] + 20.0).abs() < 1e-3 && (m.position[2] + 5.0).abs() < 1e-3);
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
        assert!((m.q[0] - q.w as f32).abs() < 1e-6 && (m.q[3] - q.k as f32).abs() < 1e-6);
        assert_eq!(m.position_variance, [1.0, 4.0, 9.0]);
        assert_eq!(m.orientation_variance, [1e-4, 2e-4, 3e-4]);
        assert_eq!(m.reset_counter, 3);
        assert_eq!(m.quality, QUALITY_AIDED);
        assert_eq!((m.timestamp, m.timestamp_sample), (10, 9));
    }

    #[test]
    fn px4_invalid_states() {
        let none = px4_odometry(None, &origin(), 2, 0, 0);
        assert!(none.q[0].is_nan() && none.position[0].is_nan());
        assert_eq!((none.quality, none.reset_counter), (0, 2));
        let mut o = output(0.0);
        o.hpos_valid = false;
        o.dead_reckoning = true;
        let m = px4_odometry(Some(&o), &origin(), 0, 0, 0);
        assert!(m.position.iter().all(|x| x.is_nan()));
        assert!(m.velocity.iter().all(|x| x.is_finite()) && m.q[0].is_finite());
        assert_eq!(m.quality, 0);
        o.hpos_valid = true;
        assert_eq!(px4_odometry(Some(&o), &origin(), 0, 0, 0).quality, QUALITY_DEAD_RECKONING);
    }

    #[test]
    fn diagnostic_levels() {
        let mut s = CoreInsStatus { initialised: true, hpos_valid: true, ..Default::default() };
        assert_eq!(diag_level(&s).0, DiagnosticStatus::OK);
        s.dead_reckoning = true;
        assert_eq!(diag_level(&s).0, DiagnosticStatus::WARN);
        s.hpos_valid = false;
        assert_eq!(diag_level(&s).0, DiagnosticStatus::ERROR);
        let d = diagnostics(&s, "sim", Time::ZERO);
        assert_eq!(d.status[0].name, DIAG_NAME);
        assert!(d.status[0].values.iter().any(|kv| kv.key == "reset_counter"));
    }

    #[test]
    fn status_reasons() {
        let mut s = CoreInsStatus::default();
        s.gps.pos[1].reject = Some(RejectReason::Quality(QualityFail::Eph));
        s.gps.fix_reject = Some(RejectReason::NoFix);
        let m = ins_status(&s, "map", Time::ZERO);
        assert_eq!(m.reject_reason[1], "quality:eph");
        assert_eq!(m.reject_reason[0], "");
        assert_eq!(m.fix_reject_reason, "no_fix");
        assert!(m.time_since_gps_fused.is_nan() && m.nis_position.is_nan());
    }
}
