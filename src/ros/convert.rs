//! Core samples (NED/FRD, SI, scenario time) -> ROS messages (ENU/FLU,
//! REP-103/105, ROS time). Pure functions: no DDS, no clock; every frame
//! change goes through [`crate::frames`].
//!
//! Conventions of the published messages:
//! - Stamps: `ros_time = ROS time at scenario start + scenario time` (the
//!   system clock, or the first `/clock` with `use_sim_time`), so stamps are
//!   exactly periodic and strictly monotonic; with a followed truth stream,
//!   the truth's own stamps ([`StampClock`]).
//! - `imu/data`: body FLU axes in `frames.imu`; no orientation
//!   (`orientation_covariance[0] = -1`); covariance diagonals are the per-axis
//!   white-noise variances `stddev^2` of the SDF noise model (as gz-sensors
//!   publishes them).
//! - `gps/fix`: latitude/longitude in degrees, altitude = WGS-84 ellipsoidal
//!   height (the `NavSatFix.msg` definition; not MSL), covariance ENU
//!   diagonal = applied 1-sigma^2, type DIAGONAL_KNOWN. Without a fix:
//!   status NO_FIX, NaN position, covariance type UNKNOWN with zeros.
//! - `gps/vel`: ENU velocity of the antenna w.r.t. the Earth, expressed in the
//!   axes of `frames.world` (the local ENU frame); linear covariance diagonal
//!   = applied sigma^2; angular velocity is not measured (zero, variance
//!   [`UNMEASURED_VARIANCE`]).
//! - `truth/odometry`: pose of `frames.base` (FLU) in `frames.world` (ENU,
//!   origin = the first truth position, curvilinear local offsets), twist in
//!   the body frame: velocity w.r.t. the Earth and angular rate w.r.t. the
//!   local-level frame (Earth rate and transport rate removed), zero covariance
//!   (it is the truth).

use nalgebra::{Matrix3, Vector3};

use super::msgs::{
    Covariance6, Header, Imu, NavSatFix, NavSatStatus, Odometry, Point, Pose, PoseWithCovariance, Quaternion, Time,
    Twist, TwistWithCovariance, TwistWithCovarianceStamped, Vector3 as RosVector3,
};
use crate::config::ImuModelConfig;
use crate::earth::{self, Geodetic};
use crate::frames;
use crate::sim::follow::{FollowHandle, ImuTruthSample, OdometrySample};
use crate::types::{FixStatus, GpsFix, ImuSample, TimeNs, TruthState};

/// Variance put on the diagonal for quantities a message carries but the
/// sensor does not measure (angular velocity in `gps/vel`) [unit^2].
pub const UNMEASURED_VARIANCE: f64 = 1e6;

/// Maps simulator time to ROS time.
///
/// - [`StampClock::Offset`]: a built-in scenario; `start_ns` is the ROS time
///   (ns since the Unix epoch, or the first `/clock` value with
///   `use_sim_time`) of scenario time 0: `stamp = start + t`.
/// - [`StampClock::Follow`]: a followed truth stream; the stamp of simulator
///   time `t` is the truth's own time base ([`FollowHandle::ros_stamp_ns`],
///   which follows the re-anchoring after a simulator restart), so the
///   outputs carry the stamps of the truth they were made from.
#[derive(Debug, Clone)]
pub enum StampClock {
    Offset { start_ns: i64 },
    Follow(FollowHandle),
}

impl StampClock {
    /// ROS time of simulator time `t_ns` [ns].
    pub fn stamp_ns(&self, t_ns: TimeNs) -> i64 {
        match self {
            StampClock::Offset { start_ns } => offset_stamp_ns(*start_ns, t_ns),
            // An event exists only after the first odometry sample, so the
            // time base exists; 0 would only mark a broken invariant.
            StampClock::Follow(h) => h.ros_stamp_ns(t_ns).unwrap_or(0),
        }
    }

    pub fn stamp(&self, t_ns: TimeNs) -> Time {
        Time::from_nanos(self.stamp_ns(t_ns))
    }

    /// PX4 `(timestamp, timestamp_sample)` [us] of an INS output made at
    /// simulator time `sample_t_ns` and published when the pacing clock
    /// (system clock, or `/clock` with `use_sim_time`) has run `elapsed_us`
    /// since scenario start: both in ROS time, microseconds, as PX4's own
    /// ROS 2 examples stamp their messages (`get_clock()->now()`), so that
    /// PX4's uXRCE-DDS client maps them into PX4 time with its timesync
    /// (`t - offset`, offset = agent clock - PX4 clock) and
    /// `timestamp - timestamp_sample` stays the solution's age.
    ///
    /// - Scenario: `timestamp` = ROS time now (`start + elapsed`),
    ///   `timestamp_sample` = the ROS stamp of the solution (`start + t`).
    /// - Follow: both are the truth stamp of the output, the time base of the
    ///   truth stream (sim time of Gazebo / PX4 SITL with `use_sim_time`):
    ///   the output is made as soon as its truth is there.
    ///
    /// `timestamp` is never before `timestamp_sample`; negative times give 0.
    pub fn px4_times_us(&self, elapsed_us: u64, sample_t_ns: TimeNs) -> (u64, u64) {
        let sample_us = u64::try_from(self.stamp_ns(sample_t_ns) / 1000).unwrap_or(0);
        match self {
            StampClock::Offset { start_ns } => {
                let start_us = u64::try_from(*start_ns / 1000).unwrap_or(0);
                (start_us.saturating_add(elapsed_us).max(sample_us), sample_us)
            }
            StampClock::Follow(_) => (sample_us, sample_us),
        }
    }
}

/// `start + t` [ns], saturating.
pub fn offset_stamp_ns(start_ns: i64, t_ns: TimeNs) -> i64 {
    start_ns.saturating_add(t_ns.min(i64::MAX as u64) as i64)
}

fn v(v: &Vector3<f64>) -> RosVector3 {
    RosVector3 { x: v.x, y: v.y, z: v.z }
}

fn diag9(m: &Matrix3<f64>) -> [f64; 9] {
    // Row-major 3x3 as in the .msg files.
    let mut out = [0.0; 9];
    for r in 0..3 {
        for c in 0..3 {
            out[r * 3 + c] = m[(r, c)];
        }
    }
    out
}

/// Per-axis white-noise variances of the gyro and the accelerometer, body FRD
/// axes [(rad/s)^2], [(m/s^2)^2]: the SDF `stddev^2` of each axis.
pub fn imu_variances(imu: &ImuModelConfig) -> (Vector3<f64>, Vector3<f64>) {
    let g = Vector3::from_fn(|i, _| imu.gyro[i].stddev.powi(2));
    let a = Vector3::from_fn(|i, _| imu.accel[i].stddev.powi(2));
    (g, a)
}

/// `sensor_msgs/Imu` from a measured sample (FRD) and the per-axis FRD variances.
pub fn imu_msg(s: &ImuSample, gyro_var_frd: &Vector3<f64>, accel_var_frd: &Vector3<f64>, frame_id: &str, stamp: Time) -> Imu {
    let mut orientation_covariance = [0.0; 9];
    orientation_covariance[0] = -1.0;
    let gyro_cov = frames::cov_frd_to_flu(&Matrix3::from_diagonal(gyro_var_frd));
    let accel_cov = frames::cov_frd_to_flu(&Matrix3::from_diagonal(accel_var_frd));
    Imu {
        header: Header { stamp, frame_id: frame_id.to_owned() },
        orientation: Quaternion::IDENTITY,
        orientation_covariance,
        angular_velocity: v(&frames::frd_to_flu(&s.gyro)),
        angular_velocity_covariance: diag9(&gyro_cov),
        linear_acceleration: v(&frames::frd_to_flu(&s.accel)),
        linear_acceleration_covariance: diag9(&accel_cov),
    }
}

/// `sensor_msgs/NavSatFix` from a receiver epoch.
pub fn navsat_fix(fix: &GpsFix, frame_id: &str, stamp: Time) -> NavSatFix {
    let header = Header { stamp, frame_id: frame_id.to_owned() };
    let has_fix = fix.status == FixStatus::Fix && fix.pos.is_finite() && fix.pos_std_ned.iter().all(|x| x.is_finite());
    if !has_fix {
        return NavSatFix {
            header,
            status: NavSatStatus { status: NavSatStatus::STATUS_NO_FIX, service: NavSatStatus::SERVICE_GPS },
            latitude: f64::NAN,
            longitude: f64::NAN,
            altitude: f64::NAN,
            position_covariance: [0.0; 9],
            position_covariance_type: NavSatFix::COVARIANCE_TYPE_UNKNOWN,
        };
    }
    let var_ned = fix.pos_std_ned.map(|s| s * s);
    let cov_enu = frames::cov_ned_to_enu(&Matrix3::from_diagonal(&var_ned));
    NavSatFix {
        header,
        status: NavSatStatus { status: NavSatStatus::STATUS_FIX, service: NavSatStatus::SERVICE_GPS },
        latitude: fix.pos.lat_rad.to_degrees(),
        longitude: fix.pos.lon_rad.to_degrees(),
        altitude: fix.pos.h_m,
        position_covariance: diag9(&cov_enu),
        position_covariance_type: NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN,
    }
}

/// `geometry_msgs/TwistWithCovarianceStamped` (ENU) from a receiver epoch, or
/// `None` when the epoch has no velocity solution (no fix / jammed).
pub fn gps_velocity(fix: &GpsFix, world_frame_id: &str, stamp: Time) -> Option<TwistWithCovarianceStamped> {
    if fix.status != FixStatus::Fix {
        return None;
    }
    let v_ned = fix.v_ned.filter(|x| x.iter().all(|c| c.is_finite()))?;
    if !fix.vel_std_ned.iter().all(|x| x.is_finite()) {
        return None;
    }
    let var_enu = frames::cov_ned_to_enu(&Matrix3::from_diagonal(&fix.vel_std_ned.map(|s| s * s)));
    let mut cov = Covariance6::diagonal([0.0, 0.0, 0.0, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE]);
    for r in 0..3 {
        for c in 0..3 {
            cov.0[r * 6 + c] = var_enu[(r, c)];
        }
    }
    Some(TwistWithCovarianceStamped {
        header: Header { stamp, frame_id: world_frame_id.to_owned() },
        twist: TwistWithCovariance {
            twist: Twist { linear: v(&frames::ned_to_enu(&v_ned)), angular: RosVector3::default() },
            covariance: cov,
        },
    })
}

/// Body angular rate w.r.t. the local-level (world) frame, FRD [rad/s]:
/// `omega_nb_b = omega_ib_b - C_bn (omega_ie_n + omega_en_n)` (Groves eq. 5.51 rearranged).
pub fn omega_nb_b(t: &TruthState) -> Vector3<f64> {
    let w_in_n = earth::omega_ie_ned(t.pos.lat_rad) + earth::omega_en_ned(&t.pos, &t.v_ned);
    t.omega_ib_b - t.q_nb.inverse() * w_in_n
}

/// `nav_msgs/Odometry` of the truth: ENU/FLU, position relative to `origin`.
pub fn truth_odometry(t: &TruthState, origin: &Geodetic, world_frame_id: &str, body_frame_id: &str, stamp: Time) -> Odometry {
    let p_enu = frames::ned_to_enu(&t.pos.ned_from(origin));
    let q = frames::q_enu_flu_from_q_ned_frd(&t.q_nb);
    let v_b_frd = t.q_nb.inverse() * t.v_ned;
    Odometry {
        header: Header { stamp, frame_id: world_frame_id.to_owned() },
        child_frame_id: body_frame_id.to_owned(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point { x: p_enu.x, y: p_enu.y, z: p_enu.z },
                orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
            },
            covariance: Covariance6::default(),
        },
        twist: TwistWithCovariance {
            twist: Twist { linear: v(&frames::frd_to_flu(&v_b_frd)), angular: v(&frames::frd_to_flu(&omega_nb_b(t))) },
            covariance: Covariance6::default(),
        },
    }
}

/// A received truth `nav_msgs/Odometry` as the follower's input: the header
/// stamp, the pose (world frame of `truth.frame`) and the twist (body frame
/// per REP-105, or the world frame with `truth.velocity_frame = world`) as
/// they are; frames and every check are the follower's
/// ([`crate::sim::follow`]).
pub fn odometry_sample(m: &Odometry) -> OdometrySample {
    let p = m.pose.pose.position;
    let q = m.pose.pose.orientation;
    let (l, a) = (m.twist.twist.linear, m.twist.twist.angular);
    OdometrySample {
        stamp_ns: m.header.stamp.to_nanos(),
        position: Vector3::new(p.x, p.y, p.z),
        orientation: nalgebra::Quaternion::new(q.w, q.x, q.y, q.z),
        linear_velocity: Vector3::new(l.x, l.y, l.z),
        angular_velocity: Vector3::new(a.x, a.y, a.z),
    }
}

/// A received noiseless `sensor_msgs/Imu` as the follower's input (body axes
/// of `truth.frame`; orientation and covariances are not used).
pub fn imu_truth_sample(m: &Imu) -> ImuTruthSample {
    let (w, f) = (m.angular_velocity, m.linear_acceleration);
    ImuTruthSample {
        stamp_ns: m.header.stamp.to_nanos(),
        angular_velocity: Vector3::new(w.x, w.y, w.z),
        linear_acceleration: Vector3::new(f.x, f.y, f.z),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::JamState;
    use nalgebra::UnitQuaternion;

    fn origin() -> Geodetic {
        Geodetic::from_deg(47.397742, 8.545594, 488.0)
    }

    fn truth(yaw: f64, v_ned: Vector3<f64>) -> TruthState {
        let pos = origin();
        let q_nb = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let w_in = earth::omega_ie_ned(pos.lat_rad) + earth::omega_en_ned(&pos, &v_ned);
        TruthState {
            t_ns: 0,
            pos,
            v_ned,
            q_nb,
            // A yaw rate of 0.1 rad/s about body down on top of the Earth and transport rates.
            omega_ib_b: Vector3::new(0.0, 0.0, 0.1) + q_nb.inverse() * w_in,
            f_ib_b: Vector3::new(0.0, 0.0, -9.81),
        }
    }

    #[test]
    fn stamps_are_offset_scenario_time() {
        let c = StampClock::Offset { start_ns: 1_700_000_000_000_000_000 };
        assert_eq!(c.stamp(4_000_000).to_nanos(), 1_700_000_000_004_000_000);
        // ROS time in microseconds: now = start + elapsed, sample = start + t.
        assert_eq!(c.px4_times_us(4_003, 4_000_000), (1_700_000_000_004_003, 1_700_000_000_004_000));
        // Never published before its sample time.
        assert_eq!(c.px4_times_us(7, 4_000_000), (1_700_000_000_004_000, 1_700_000_000_004_000));
    }

    #[test]
    fn imu_is_flu_with_sdf_variances() {
        let s = ImuSample { t_ns: 0, gyro: Vector3::new(0.1, 0.2, 0.3), accel: Vector3::new(0.0, 0.0, -9.81) };
        let m = imu_msg(&s, &Vector3::new(1e-6, 2e-6, 3e-6), &Vector3::new(4e-4, 5e-4, 6e-4), "imu_link", Time::ZERO);
        assert_eq!(m.orientation_covariance[0], -1.0);
        assert_eq!((m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z), (0.1, -0.2, -0.3));
        // Resting IMU reads +g up: +z in FLU.
        assert_eq!(m.linear_acceleration.z, 9.81);
        assert_eq!([m.angular_velocity_covariance[0], m.angular_velocity_covariance[4], m.angular_velocity_covariance[8]], [1e-6, 2e-6, 3e-6]);
        assert_eq!(m.linear_acceleration_covariance[8], 6e-4);
        assert_eq!(m.linear_acceleration_covariance[1], 0.0);
    }

    fn fix(status: FixStatus) -> GpsFix {
        GpsFix {
            t_ns: 0,
            status,
            pos: if status == FixStatus::Fix { origin() } else { Geodetic::nan() },
            pos_std_ned: Vector3::new(1.0, 2.0, 3.0),
            v_ned: Some(Vector3::new(1.0, 2.0, -0.5)),
            vel_std_ned: Vector3::new(0.1, 0.2, 0.3),
            num_sats: 10,
            jam: JamState::Ok,
        }
    }

    #[test]
    fn navsatfix_enu_covariance_and_degrees() {
        let m = navsat_fix(&fix(FixStatus::Fix), "gps_link", Time::ZERO);
        assert_eq!(m.status.status, NavSatStatus::STATUS_FIX);
        assert_eq!(m.status.service, NavSatStatus::SERVICE_GPS);
        assert!((m.latitude - 47.397742).abs() < 1e-12 && (m.longitude - 8.545594).abs() < 1e-12);
        assert_eq!(m.altitude, 488.0);
        // ENU: east variance (from NED y) first.
        assert_eq!([m.position_covariance[0], m.position_covariance[4], m.position_covariance[8]], [4.0, 1.0, 9.0]);
        assert_eq!(m.position_covariance_type, NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN);
    }

    #[test]
    fn no_fix_is_nan_and_has_no_velocity() {
        let mut f = fix(FixStatus::NoFix);
        f.v_ned = None;
        let m = navsat_fix(&f, "gps_link", Time::ZERO);
        assert_eq!(m.status.status, NavSatStatus::STATUS_NO_FIX);
        assert!(m.latitude.is_nan() && m.longitude.is_nan() && m.altitude.is_nan());
        assert!(gps_velocity(&f, "map", Time::ZERO).is_none());
        // Even a NoFix epoch that carries a velocity publishes none.
        assert!(gps_velocity(&fix(FixStatus::NoFix), "map", Time::ZERO).is_none());
    }

    #[test]
    fn gps_velocity_is_enu() {
        let m = gps_velocity(&fix(FixStatus::Fix), "map", Time::ZERO).unwrap();
        let l = m.twist.twist.linear;
        assert_eq!((l.x, l.y, l.z), (2.0, 1.0, 0.5));
        let c = m.twist.covariance;
        assert!((c.at(0, 0) - 0.04).abs() < 1e-15 && (c.at(1, 1) - 0.01).abs() < 1e-15 && (c.at(2, 2) - 0.09).abs() < 1e-15);
        assert_eq!(c.at(3, 3), UNMEASURED_VARIANCE);
        assert_eq!(m.header.frame_id, "map");
    }

    #[test]
    fn truth_odometry_rep103() {
        // Heading east (yaw 90 deg in NED), flying east at 5 m/s and climbing 1 m/s.
        let t = truth(std::f64::consts::FRAC_PI_2, Vector3::new(0.0, 5.0, -1.0));
        let o = truth_odometry(&t, &origin(), "map", "base_link", Time::ZERO);
        // At the origin.
        let p = o.pose.pose.position;
        assert!(p.x.abs() < 1e-9 && p.y.abs() < 1e-9 && p.z.abs() < 1e-9);
        // Facing east in ENU is yaw 0: identity quaternion.
        let q = o.pose.pose.orientation;
        assert!((q.w.abs() - 1.0).abs() < 1e-12, "{q:?}");
        // Body FLU velocity: forward 5, up 1.
        let l = o.twist.twist.linear;
        assert!((l.x - 5.0).abs() < 1e-12 && l.y.abs() < 1e-12 && (l.z - 1.0).abs() < 1e-12, "{l:?}");
        // Yaw rate +0.1 about body down (FRD) is -0.1 about body up (FLU), Earth rate removed.
        let w = o.twist.twist.angular;
        assert!(w.x.abs() < 1e-15 && w.y.abs() < 1e-15 && (w.z + 0.1).abs() < 1e-15, "{w:?}");
        assert_eq!(o.header.frame_id, "map");
        assert_eq!(o.child_frame_id, "base_link");
    }

    #[test]
    fn truth_offset_position_enu() {
        let mut t = truth(0.0, Vector3::zeros());
        t.pos = origin().offset_ned(&Vector3::new(10.0, -20.0, -5.0));
        let o = truth_odometry(&t, &origin(), "map", "base_link", Time::ZERO);
        let p = o.pose.pose.position;
        assert!((p.x + 20.0).abs() < 1e-6 && (p.y - 10.0).abs() < 1e-6 && (p.z - 5.0).abs() < 1e-6, "{p:?}");
    }

    #[test]
    fn odometry_message_to_follow_sample() {
        let mut m = truth_odometry(&truth(0.3, Vector3::new(1.0, 2.0, -0.5)), &origin(), "map", "base_link", Time::new(12, 500_000_000));
        m.pose.pose.position = Point { x: 1.5, y: -2.0, z: 3.25 };
        m.pose.pose.orientation = Quaternion { x: 0.1, y: 0.2, z: 0.3, w: 0.9 };
        m.twist.twist = Twist { linear: RosVector3 { x: 4.0, y: 5.0, z: 6.0 }, angular: RosVector3 { x: 0.01, y: 0.02, z: 0.03 } };
        let s = odometry_sample(&m);
        assert_eq!(s.stamp_ns, 12_500_000_000);
        assert_eq!(s.position, Vector3::new(1.5, -2.0, 3.25));
        // nalgebra's Quaternion::new takes (w, i, j, k).
        assert_eq!((s.orientation.w, s.orientation.i, s.orientation.j, s.orientation.k), (0.9, 0.1, 0.2, 0.3));
        assert_eq!(s.linear_velocity, Vector3::new(4.0, 5.0, 6.0));
        assert_eq!(s.angular_velocity, Vector3::new(0.01, 0.02, 0.03));
        // Non-finite values pass through unchanged: the follower rejects them.
        m.pose.pose.position.x = f64::NAN;
        assert!(odometry_sample(&m).position.x.is_nan());
    }

    #[test]
    fn odometry_sample_round_trips_through_the_follower() {
        // The node's own truth/odometry (ENU/FLU) fed back to a follower at
        // the same origin reproduces the stamp base and is accepted.
        use crate::config::TruthConfig;
        use crate::sim::follow::{Accepted, FollowTruth};
        let cfg = TruthConfig { origin_lat_deg: 47.397742, origin_lon_deg: 8.545594, origin_alt_m: 488.0, ..TruthConfig::default() };
        let f = FollowTruth::new(&cfg).unwrap();
        let h = f.handle();
        let m = truth_odometry(&truth(0.3, Vector3::new(1.0, 2.0, -0.5)), &origin(), "map", "base_link", Time::new(100, 0));
        assert_eq!(h.push_odometry(&odometry_sample(&m)), Ok(Accepted::First));
        assert_eq!(h.ros_stamp_ns(0), Some(100_000_000_000));
        // Follow mode: stamps and PX4 times are in the truth's time base.
        let c = StampClock::Follow(h.clone());
        assert_eq!(c.stamp_ns(4_000_000), 100_004_000_000);
        assert_eq!(c.px4_times_us(7, 4_000_000), (100_004_000, 100_004_000));
        let mut bad = m.clone();
        bad.header.stamp = Time::new(100, 20_000_000);
        bad.pose.pose.orientation.w = f64::NAN;
        assert!(h.push_odometry(&odometry_sample(&bad)).is_err());
    }

    #[test]
    fn imu_message_to_follow_sample() {
        let s = ImuSample { t_ns: 0, gyro: Vector3::new(0.1, 0.2, 0.3), accel: Vector3::new(0.0, 0.0, -9.81) };
        let m = imu_msg(&s, &Vector3::zeros(), &Vector3::zeros(), "imu_link", Time::new(3, 4));
        let t = imu_truth_sample(&m);
        assert_eq!(t.stamp_ns, 3_000_000_004);
        // The message is FLU; the sample keeps the message's axes.
        assert_eq!(t.angular_velocity, Vector3::new(0.1, -0.2, -0.3));
        assert_eq!(t.linear_acceleration, Vector3::new(0.0, 0.0, 9.81));
    }
}
