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
use crate::ins::status::{ComponentStatus, GpsAidStatus, QualityFail};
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

/// `quality` once the horizontal position is invalid (no GPS aiding for
/// `ins.gps.noaid_timeout_s`): position and velocity are NaN then, the
/// attitude is still sent (see [`px4_odometry`]); `EKF2_EV_QMIN` 2 makes
/// EKF2 drop the yaw too.
pub const QUALITY_HPOS_INVALID: i8 = 1;

/// Position and velocity: two EKF2 channels of one INS error (see [`ev_variances`]).
pub const EV_PV_CHANNELS: f64 = 2.0;

/// What the PX4 variances are made of (see [`ev_variances`]): the message
/// rate, and the GPS measurements the INS fuses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvNoiseModel {
    /// Rate of the VehicleOdometry messages [Hz] (`odom_rate_hz`).
    pub odom_rate_hz: f64,
    /// GPS fix rate [Hz] (`gps_rate_hz`).
    pub gps_rate_hz: f64,
    /// Variance of each GPS measurement the INS fuses, N, E, D position
    /// [m^2] then N, E, D velocity [(m/s)^2] (the `SIM_GPS_*_STD` the receiver
    /// reports); `None` for a component the INS does not fuse
    /// (`ins.gps.fuse_vertical`, `ins.gps.fuse_velocity` false).
    pub gps_var: [Option<f64>; 6],
}

impl EvNoiseModel {
    /// The model of a configuration.
    pub fn of(cfg: &crate::config::SimConfig) -> EvNoiseModel {
        let g = &cfg.gps;
        let (p, a, v, vz) = (g.pos_std_m.powi(2), g.alt_std_m.powi(2), g.vxy_std_m_s.powi(2), g.vz_std_m_s.powi(2));
        let vert = cfg.ins.fuse_vertical;
        let vel = cfg.ins.fuse_velocity;
        EvNoiseModel {
            odom_rate_hz: cfg.ins_outputs.odom_rate_hz,
            gps_rate_hz: cfg.gps_rate_hz,
            gps_var: [
                Some(p),
                Some(p),
                vert.then_some(a),
                vel.then_some(v),
                vel.then_some(v),
                (vel && vert).then_some(vz),
            ],
        }
    }
}

/// The variances sent to EKF2 (position N, E, D; orientation about N, E, D;
/// velocity N, E, D): the INS's own variances, inflated for EKF2's
/// assumption that every message carries an independent error.
///
/// EKF2 fuses each external-vision sample as a measurement with independent
/// noise (its variance = the larger of ours and `EKF2_EV*_NOISE`). The INS
/// error is not independent from message to message: `n` messages that carry
/// the same error `e` (variance `P`) and are each sent with variance `P`
/// tell EKF2 that it knows the state to `P / n`, `n` times better than the
/// INS does, and EKF2 becomes over-confident (a small `eph` while it drifts).
/// Sending each with variance `n P` gives EKF2, over those `n` messages,
/// exactly the information the INS has. `n` is the message rate times the
/// time over which the error stays the same (its correlation time `tau`):
/// `R = P * max(1, odom_rate_hz * tau)`, with for each GPS-measured component
///
/// - `tau_aided = gps_var / (P * gps_rate_hz)`: how long the INS averages
///   fixes to hold its variance `P` (its information `1 / P` over the
///   information GPS gives per second, `gps_rate_hz / gps_var`). The aided
///   part of `R` is then `gps_var * odom_rate_hz / gps_rate_hz`: EKF2 gets
///   the GPS information rate the INS gets, spread over the messages.
/// - plus, after a missed fix, `t_dr = time_since_gps_fused - 1 / gps_rate_hz`:
///   the error dead-reckoned since the last fused fix is common to every
///   message since (it only grows), so it counts once per `t_dr`, not once
///   per message.
///
/// EKF2 also takes its EV position and EV velocity as independent of each
/// other, while the INS position error is largely the integral of its
/// velocity error: the two channels carry one error, so each gets half of
/// the information (the factor [`EV_PV_CHANNELS`] = 2 on both).
///
/// A velocity component the INS does not fuse takes the `tau_aided` of the
/// position on its axis, an unfused height that of the north position.
/// The orientation is not measured by GPS (the heading is observed only
/// through motion, and at rest hardly at all), so it gets only the
/// dead-reckoning term; while aided EKF2 still takes a nearly constant
/// heading error as independent: a known limit, which affects the heading
/// EKF2 reports, not its position (velocity and position are NED).
/// Every returned variance is at least the INS's own (twice it for position and
/// velocity) and finite for finite input.
pub fn ev_variances(o: &InsOutput, time_since_gps_fused_s: f64, m: &EvNoiseModel) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let d = o.cov_pva.diagonal();
    let f_odom = if m.odom_rate_hz.is_finite() { m.odom_rate_hz.max(0.0) } else { 0.0 };
    let f_gps = if m.gps_rate_hz.is_finite() && m.gps_rate_hz > 0.0 { m.gps_rate_hz } else { f64::INFINITY };
    let since = if time_since_gps_fused_s.is_finite() { time_since_gps_fused_s } else { 0.0 };
    let t_dr = (since - 1.0 / f_gps).max(0.0);
    // P [i] of pos N, E, D, vel N, E, D (cov_pva order: pos 0..3, vel 3..6).
    let tau_aided = |i: usize| -> Option<f64> {
        let p = d[i].max(f64::MIN_POSITIVE);
        m.gps_var[i].filter(|g| g.is_finite() && *g >= 0.0).map(|g| g / (p * f_gps))
    };
    let tau_pos: [f64; 3] = std::array::from_fn(|i| tau_aided(i).or_else(|| tau_aided(0)).unwrap_or(0.0));
    let inflate = |p: f64, tau: f64, channels: f64| -> f64 {
        let k = channels * (f_odom * (tau + t_dr)).max(1.0);
        let r = p * k;
        if r.is_finite() { r } else { p }
    };
    let pos = std::array::from_fn(|i| inflate(d[i], tau_pos[i], EV_PV_CHANNELS));
    let vel = std::array::from_fn(|i| inflate(d[3 + i], tau_aided(3 + i).unwrap_or(tau_pos[i]), EV_PV_CHANNELS));
    let att = std::array::from_fn(|i| inflate(d[6 + i], 0.0, 1.0));
    (pos, att, vel)
}

/// `px4_msgs/VehicleOdometry` of the INS solution (`None` before
/// initialisation): pose frame NED about `origin`, q = q_nb (w, x, y, z)
/// body FRD -> NED, velocity frame NED, angular velocity body FRD w.r.t. the
/// local-level frame (bias-corrected); variances from [`ev_variances`] (the
/// INS's position, attitude-error (about N, E, D: roll-ish, pitch-ish, yaw)
/// and velocity variances, inflated for EKF2's independent-noise
/// assumption).
///
/// Validity: before initialisation everything is NaN and quality 0. Once
/// initialised, attitude and angular velocity are always sent (the heading
/// variance grows while dead reckoning). Position and velocity are sent
/// while the horizontal position is valid, also while dead reckoning
/// (quality [`QUALITY_DEAD_RECKONING`], variances growing); once the INS
/// declares it invalid (no GPS for `ins.gps.noaid_timeout_s`, quality
/// [`QUALITY_HPOS_INVALID`]) both are NaN: the dead-reckoned position and
/// velocity are then no aiding at all, and EKF2 must see the loss as it
/// sees a GPS loss (no horizontal aiding: inertial dead reckoning, then
/// `xy_valid` false after `EKF2_NOAID_TOUT`), not keep a velocity-aided
/// position that looks valid. The height goes with them: EKF2 (v1.14-v1.16,
/// `EKF2::UpdateExtVisionSample`) takes an EV position only when all three
/// components are finite, so a height alone cannot be sent; and in a GPS
/// denial the INS height is unaided as well (the INS fuses GPS height).
/// Keeping a finite horizontal position with an ever larger variance, to
/// keep the height, was tried with PX4 v1.15.4 SIH: EKF2 then ignores it
/// and drifts on its own IMU with `xy_valid` true, and its error exceeded
/// 3 `eph` (3.6-3.9) 17-21 s into a jam. `timestamp` / `timestamp_sample`
/// are passed through ([`super::convert::StampClock::px4_times_us`]).
pub fn px4_odometry(
    o: Option<&InsOutput>,
    origin: &Geodetic,
    reset_counter: u8,
    timestamp_us: u64,
    timestamp_sample_us: u64,
    time_since_gps_fused_s: f64,
    noise: &EvNoiseModel,
) -> VehicleOdometry {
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
    let (pv, av, vv) = ev_variances(o, time_since_gps_fused_s, noise);
    m.quality = match (o.hpos_valid, o.dead_reckoning) {
        (false, _) => QUALITY_HPOS_INVALID,
        (true, true) => QUALITY_DEAD_RECKONING,
        (true, false) => QUALITY_AIDED,
    };
    if o.hpos_valid {
        m.position = f3(&o.nav.pos.ned_from(origin));
        m.position_variance = pv.map(|x| x as f32);
        m.velocity = f3(&o.nav.v_ned);
        m.velocity_variance = vv.map(|x| x as f32);
    }
    m.orientation_variance = av.map(|x| x as f32);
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

/// Why the last fix was not used, with the value and limit of a failed
/// quality check (`quality:eph (eph 7.07 m > ins.gps.req_eph_m 3.0 m)`);
/// empty when it was used.
pub fn fix_reject_text(g: &GpsAidStatus) -> String {
    match (&g.fix_reject, &g.quality) {
        (Some(RejectReason::Quality(_)), Some(d)) => format!("{} ({})", reject_text(&RejectReason::Quality(d.check)), d.text()),
        (Some(r), _) => reject_text(r),
        (None, _) => String::new(),
    }
}

/// Why GPS is not being fused, for `/diagnostics`: the whole fix's reason,
/// or the components' (e.g. `gate`); empty when the last fix was fused.
pub fn gps_not_fused_text(g: &GpsAidStatus) -> String {
    let t = fix_reject_text(g);
    if !t.is_empty() {
        return t;
    }
    let mut rs: Vec<String> = g.pos.iter().chain(g.vel.iter()).filter(|c| !c.fused).filter_map(|c| c.reject.as_ref().map(reject_text)).collect();
    rs.dedup();
    rs.join(", ")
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
        fix_reject_reason: fix_reject_text(&s.gps),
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
    let why = gps_not_fused_text(&s.gps);
    let why = if why.is_empty() { String::new() } else { format!("; GPS not fused: {why}") };
    if s.initialised && !s.hpos_valid {
        (DiagnosticStatus::ERROR, format!("horizontal position invalid (no GPS aiding beyond the no-aiding timeout{why})"))
    } else if s.dead_reckoning {
        (DiagnosticStatus::WARN, format!("dead reckoning (no GPS fused{why})"))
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
        kv("gps_not_fused_reason", gps_not_fused_text(&s.gps)),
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

    /// A model with no time inflation: one message per fix, nothing fused
    /// (position and velocity still count as two channels: x 2).
    fn no_inflation() -> EvNoiseModel {
        EvNoiseModel { odom_rate_hz: 1.0, gps_rate_hz: 1.0, gps_var: [None; 6] }
    }

    #[test]
    fn px4_is_ned_with_diagonal_variances() {
        let o = output(0.3);
        let m = px4_odometry(Some(&o), &origin(), 0, 10, 9, 0.0, &no_inflation());
        assert_eq!((m.pose_frame, m.velocity_frame), (1, 1));
        assert!((m.position[0] - 10.0).abs() < 1e-3 && (m.position[1] + 20.0).abs() < 1e-3 && (m.position[2] + 5.0).abs() < 1e-3);
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
        assert!((m.q[0] - q.w as f32).abs() < 1e-6 && (m.q[3] - q.k as f32).abs() < 1e-6);
        assert_eq!(m.position_variance, [2.0, 8.0, 18.0]);
        assert_eq!(m.orientation_variance, [1e-4, 2e-4, 3e-4]);
        assert_eq!(m.velocity_variance, [0.02, 0.04, 0.06]);
        assert_eq!(m.reset_counter, 3);
        assert_eq!(m.quality, QUALITY_AIDED);
        assert_eq!((m.timestamp, m.timestamp_sample), (10, 9));
    }

    #[test]
    fn px4_validity_and_quality() {
        let none = px4_odometry(None, &origin(), 2, 0, 0, f64::NAN, &no_inflation());
        assert!(none.q[0].is_nan() && none.position.iter().all(|x| x.is_nan()) && none.velocity[0].is_nan());
        assert_eq!((none.quality, none.reset_counter), (0, 2));
        let mut o = output(0.0);
        o.dead_reckoning = true;
        let m = px4_odometry(Some(&o), &origin(), 0, 0, 0, 2.0, &no_inflation());
        assert_eq!(m.quality, QUALITY_DEAD_RECKONING);
        assert!(m.position.iter().chain(&m.velocity).chain(&m.q).all(|x| x.is_finite()), "{m:?}");
        // Horizontal position invalid: no position, no velocity (EKF2 sees
        // no horizontal aiding), attitude still sent with its variance.
        o.hpos_valid = false;
        let m = px4_odometry(Some(&o), &origin(), 0, 0, 0, 6.0, &no_inflation());
        assert_eq!(m.quality, QUALITY_HPOS_INVALID);
        assert!(m.position.iter().chain(&m.velocity).chain(&m.position_variance).all(|x| x.is_nan()), "{m:?}");
        assert!(m.q.iter().chain(&m.angular_velocity).all(|x| x.is_finite()), "{m:?}");
        assert!(m.orientation_variance.iter().all(|x| x.is_finite() && *x > 0.0));
    }

    #[test]
    fn ev_variances_spread_the_gps_information_and_count_a_dead_reckoned_error_once() {
        let o = output(0.0);
        let gps = [0.04, 0.04, 0.25, 0.0036, 0.0036, 0.025];
        let m = EvNoiseModel { odom_rate_hz: 50.0, gps_rate_hz: 10.0, gps_var: gps.map(Some) };
        // Aided (fused 0.05 s ago): R = 2 max(P, gps_var * 50 / 10).
        let (p, a, v) = ev_variances(&o, 0.05, &m);
        let d = o.cov_pva.diagonal();
        for i in 0..3 {
            assert!((p[i] - 2.0 * (gps[i] * 5.0).max(d[i])).abs() < 1e-12, "pos {i}: {p:?}");
            assert!((v[i] - 2.0 * (gps[3 + i] * 5.0).max(d[3 + i])).abs() < 1e-12, "vel {i}: {v:?}");
            assert_eq!(a[i], d[6 + i], "attitude is not inflated while aided");
        }
        // 2.1 s since the last fused fix: 2 s of dead-reckoned error, common to
        // the 100 messages since -> + 100 P (x 2 channels).
        let (p2, a2, v2) = ev_variances(&o, 2.1, &m);
        for i in 0..3 {
            let want = 2.0 * (gps[i] * 5.0 + 100.0 * d[i]).max(d[i]);
            assert!((p2[i] - want).abs() < 1e-9 * want, "pos {i}: {} vs {want}", p2[i]);
            assert!(v2[i] > v[i] && (a2[i] - 100.0 * d[6 + i]).abs() < 1e-12);
        }
        // Unfused velocity takes the position's correlation time; never below P.
        let m2 = EvNoiseModel { gps_var: [Some(0.04), Some(0.04), Some(0.25), None, None, None], ..m };
        let (_, _, v3) = ev_variances(&o, 0.0, &m2);
        assert!((v3[0] - 2.0 * d[3] * (50.0 * 0.04 / (d[0] * 10.0)).max(1.0)).abs() < 1e-12, "{v3:?}");
        let slow = EvNoiseModel { odom_rate_hz: 1.0, gps_rate_hz: 10.0, gps_var: [Some(1e-9); 6] };
        let (p4, a4, v4) = ev_variances(&o, 0.0, &slow);
        assert_eq!((p4[0], a4[0], v4[0]), (2.0 * d[0], d[6], 2.0 * d[3]));
        // Non-finite inputs never give a non-finite variance for finite P.
        let bad = EvNoiseModel { odom_rate_hz: f64::NAN, gps_rate_hz: 0.0, gps_var: [Some(f64::INFINITY); 6] };
        let (p5, a5, v5) = ev_variances(&o, f64::NAN, &bad);
        assert!(p5.iter().chain(&a5).chain(&v5).all(|x| x.is_finite()), "{p5:?} {a5:?} {v5:?}");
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

    #[test]
    fn a_quality_rejection_says_which_limit_and_value() {
        use crate::ins::status::QualityDetail;
        let mut s = CoreInsStatus { initialised: true, hpos_valid: true, dead_reckoning: true, ..Default::default() };
        s.gps.fix_reject = Some(RejectReason::Quality(QualityFail::Eph));
        s.gps.quality = Some(QualityDetail { check: QualityFail::Eph, value: 5.0, limit: 3.0, jam: JamState::Ok });
        let m = ins_status(&s, "map", Time::ZERO);
        assert_eq!(m.fix_reject_reason, "quality:eph (eph 5.00 m > ins.gps.req_eph_m 3.0 m)");
        let d = diagnostics(&s, "sim", Time::ZERO);
        assert_eq!(d.status[0].level, DiagnosticStatus::WARN);
        assert!(d.status[0].message.contains("eph 5.00 m > ins.gps.req_eph_m 3.0 m"), "{}", d.status[0].message);
        let v = d.status[0].values.iter().find(|kv| kv.key == "gps_not_fused_reason").unwrap();
        assert!(v.value.contains("ins.gps.req_eph_m"), "{}", v.value);
    }
}
