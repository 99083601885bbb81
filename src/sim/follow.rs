//! Truth that follows a live vehicle: the pose stream of a running simulator
//! (Gazebo / PX4 SITL through `ros_gz_bridge`), optionally with its noiseless
//! IMU, turned into a [`TruthSource`] for the
//! [`Simulator`](crate::sim::engine::Simulator) so the noisy IMU, the GPS and
//! the INS run on the real flight.
//!
//! Pure core: no ROS, no clock. The adapter receives messages, converts them
//! into [`OdometrySample`] / [`ImuTruthSample`] and pushes them through a
//! [`FollowHandle`]; the simulation task drives the
//! [`Simulator`](crate::sim::engine::Simulator) with
//! [`Simulator::poll`](crate::sim::engine::Simulator::poll), which holds while
//! the truth for the next event has not arrived and skips events whose truth
//! never will.
//!
//! # How the ROS adapter calls this
//!
//! ```text
//! let follow = FollowTruth::new(&cfg.truth)?;          // cfg.truth.source == Topic
//! let handle = follow.handle();                         // Clone + Send; give copies to the tasks
//! let sim = Simulator::with_truth(cfg, Box::new(follow))?;
//!
//! // odometry subscription (nav_msgs/Odometry on truth.odometry_topic):
//! handle.push_odometry(&OdometrySample {
//!     stamp_ns: stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)?,
//!     position: msg.pose.pose.position,           // world frame (ENU for enu_flu)
//!     orientation: msg.pose.pose.orientation,     // Quaternion::new(w, x, y, z), body -> world
//!     linear_velocity: msg.twist.twist.linear,    // child (body) frame per REP-105
//!     angular_velocity: msg.twist.twist.angular,  // body frame
//! });                                               // then wake the simulation task
//! // IMU subscription (sensor_msgs/Imu on truth.imu_topic, if not empty):
//! handle.push_imu(&ImuTruthSample { stamp_ns, angular_velocity, linear_acceleration });
//! // IMU rate: imu_rate_hz, or with truth.resample_to_imu_rate == false the
//! // truth's own rate: once handle.truth_rate_hz() is known, set_config with it.
//! // simulation task, woken after each push:
//! loop { match sim.poll() {
//!     Poll::Event(ev) => publish(ev),                  // stamp = handle.ros_stamp_ns(ev.t_ns)
//!     Poll::Skipped { .. } => {}                        // counted in SimCounters::truth_unavailable
//!     Poll::Pending { .. } => break,                    // wait for the next push
//! } }
//! // diagnostics timer (ROS time `now`, i.e. /clock when use_sim_time):
//! if let Some(f) = handle.check_stale(now_ns) { warn!("{f}") }
//! let status = handle.status();                         // -> /diagnostics
//! ```
//!
//! Publish stamps with [`FollowHandle::ros_stamp_ns`] per event (not a fixed
//! `start + t`): it follows the re-anchoring after a restart. A push from
//! another thread between `poll`'s availability check and its `state_at`
//! can at worst (a restart clearing the buffers) make that sample rejected
//! as non-finite truth; it never makes a sample from bad data.
//!
//! Every `push_*` returns `Err(TruthFault)` for a sample it dropped (log it,
//! rate-limited; the counters in [`FollowStatus`] count it) and
//! `Ok(Accepted)` otherwise ([`Accepted::AfterGap`], [`Accepted::Resumed`]
//! and [`Accepted::Restarted`] are worth a log line).
//!
//! # Inputs and frames
//!
//! - Odometry: position of the body origin in the local world frame, the
//!   body attitude (rotates body vectors into the world), the linear
//!   velocity and the angular velocity. With [`FrameConvention::EnuFlu`]
//!   (ROS REP-103, Gazebo) the world is ENU and the body FLU; with
//!   [`FrameConvention::NedFrd`] NED and FRD. `nav_msgs/Odometry` carries
//!   its twist in the **child (body) frame** (REP-105, and Gazebo's
//!   `OdometryPublisher` does so); [`VelocityFrame::World`] accepts bridges
//!   that put it in the world frame instead. The twist is only used with
//!   [`VelocitySource::Twist`]; the angular velocity is never used (the rate
//!   comes from the attitude, so pose and rates stay consistent), but every
//!   field is checked: a non-finite value anywhere drops the sample. Gazebo's
//!   `OdometryPublisher` (gz-sim `systems/odometry_publisher`) makes its
//!   linear twist by differencing poses and averaging the last 10 physics
//!   steps (`RollingMean`, window 10), so it lags the pose by about 5 steps;
//!   hence the default [`VelocitySource::Position`].
//! - The local world frame is the tangent plane at the geodetic origin
//!   (`truth.origin_*`), x east / y north / z up for ENU, as gz-math's
//!   `SphericalCoordinates` defines Gazebo's world (heading 0). Positions
//!   map to WGS-84 exactly through ECEF: `r_e = r0_e + C_e_n0 p_n0`, with
//!   `n0` the NED frame at the origin and `C_e_n0` of Groves eq. 2.150.
//! - The odometry point is taken to be the IMU point (lever arm zero; PX4's
//!   x500 IMU sits at `base_link`).
//! - Noiseless IMU (`sensor_msgs/Imu`): angular velocity and linear
//!   acceleration in the body axes of the same convention (FLU for
//!   `enu_flu`). Gazebo's IMU reports specific force `R_bw (a_w - g_w)`, so
//!   the linear acceleration is used as the specific force as it is.
//!
//! # Truth at time t
//!
//! **At each odometry sample** `t_k` the derivatives come from a **local
//! polynomial least-squares fit** (Savitzky-Golay smoothing, generalised to
//! irregular stamps): the samples with stamps in `[t_k - W, t_k + W]` (`W` =
//! half of `truth.smoothing_window_s`) are fitted with a polynomial of degree
//! `d` (`truth.smoothing_degree`, 2..=4, default 3) in `s = t_j - t_k`, and
//! its slope and curvature at `s = 0` are taken:
//!
//! - velocity `v_n0` = slope of the position fit ([`VelocitySource::Position`],
//!   the default) or the twist itself ([`VelocitySource::Twist`]);
//!   acceleration `a_n0` = curvature of the position fit, or slope of the
//!   twist fit;
//! - body rate w.r.t. the world: rotation vectors `phi_j = log(q_k^-1 q_j)`
//!   are fitted, `omega_n0b_b = J_r(c0) c1 ~ c1 - c0 x c1 / 2` (Sola,
//!   *Quaternion kinematics for the error-state Kalman filter*, 2017, eq. 75
//!   for the right Jacobian `J_r`);
//! - position and attitude at a sample are the sample's own.
//!
//! The fit is exact for polynomial motion of degree <= d (so for linear
//! motion and for a constant-rate rotation about a fixed axis). Fitting at
//! the samples keeps the window symmetric for a regular stream, so even and
//! odd Taylor terms decouple. Truncation errors on a dense symmetric window,
//! from the least-squares projection of the first Taylor term the fit cannot
//! represent (`y^(n)` the n-th derivative of the fitted quantity; for the
//! body rate the rotation vector, `phi''' = omega'' + omega x omega' / 2`):
//! slope `y''' W^2 / 10` for degree 2, `y^(5) W^4 / 504` for degrees 3 and
//! 4; curvature `y'''' W^2 / 14` for degrees 2 and 3, O(W^4) for degree 4.
//! For a discrete window the factors are the exact projections
//! (`tests/follow_truth.rs` computes them for its windows). Degree 3 is the
//! default because it keeps the curvature unbiased by the jerk when a window
//! is asymmetric (a lost message): degree 2 then errs by about the window's
//! mean offset times the jerk.
//!
//! **Between samples** `t_i < t < t_{i+1}`: position and velocity are cubic
//! Hermite interpolants (values and derivatives at both ends), acceleration
//! and body rate linear, the attitude `q_i exp(phi(s))` with `phi` the cubic
//! Hermite from 0 to `log(q_i^-1 q_{i+1})` with end slopes `omega_i` and
//! `J_r^-1 omega_{i+1}`. All exact for linear motion and constant-rate
//! rotation; otherwise the interpolation error is `Delta^2 / 8` times the
//! second derivative (acceleration, rate) or `Delta^4 / 384` times the fourth
//! (position, velocity, attitude), `Delta` the sample spacing.
//!
//! **Delay, bandwidth, noise.** The truth at `t` needs the sample after `t`
//! and the samples up to `W` after it: it is ready at most `W + Delta` after
//! the sample at `t` arrived (40 ms + one period with the default 80 ms
//! window). Gain of the slope for a sinusoid of frequency `f` (dense
//! uniform window, `x = 2 pi f W`): degree 2, `3 (sin x - x cos x) / x^3`,
//! -3 dB at `f = 0.289 / W` (7.2 Hz for W = 40 ms); degree 3, -3 dB at
//! `0.624 / W` (15.6 Hz). The curvature (degrees 2 and 3) is -3 dB at
//! `0.344 / W` (8.6 Hz). With N samples of white noise `sigma` in the window
//! the slope has `sigma sqrt(3 / N) / W` (degree 2) or `sigma sqrt(18.75 / N)
//! / W` (degree 3), the curvature `sigma sqrt(45 / N) / W^2`. A wider window
//! and a lower degree trade lag, bandwidth and truncation for noise.
//! Gazebo's pose is noiseless, so the default window is short and the
//! degree 3.
//!
//! **Coverage.** The derivatives at `t_k` exist only when a sample at or
//! before `t_k - W` and one at or after `t_k + W` exist with no spacing
//! above `W` between them, and at least `d + 1` samples fall in the window
//! (so `2 W * rate >= d`: with 50 Hz odometry and degree 3, `W >= 40 ms`
//! gives 5 samples, 4 with one message lost). The truth at `t` is
//! [`TruthAvailability::Ready`] when both samples around it have their
//! derivatives (and, following an IMU, two IMU samples bracket `t`);
//! [`TruthAvailability::Pending`] while the data for that has not arrived;
//! [`TruthAvailability::Unavailable`] in a gap (spacing above `W`), within
//! `W` of the stream's start, or before data already discarded. Nothing is
//! extrapolated.
//!
//! # Specific force and angular rate
//!
//! The world frame `n0` is fixed to the Earth, so the Earth-frame navigation
//! equations apply directly (Groves 2nd ed., eqs. 5.27 and 5.36, resolved in
//! `n0` instead of ECEF; identical to the local-NED form
//! `omega_ib_b = omega_nb_b + C_bn (omega_ie_n + omega_en_n)`,
//! `f_ib_b = C_bn (dv_ned/dt + (2 omega_ie_n + omega_en_n) x v_ned - g_ned)`
//! after the transport-rate terms cancel):
//!
//! - `omega_ib_b = omega_n0b_b + C_b_n0 omega_ie_n0`
//! - `f_ib_b = C_b_n0 (a_n0 + 2 omega_ie_n0 x v_n0 - g_n0(r))`
//!
//! with `omega_ie_n0 = earth::omega_ie_ned(lat0)` and `g_n0(r) = C_n0_n
//! earth::gravity_ned(pos)` the WGS-84 normal gravity at the current position
//! rotated into `n0`.
//!
//! With a noiseless IMU the IMU is the truth for `f` and `omega` (linear
//! interpolation between its samples, which must bracket `t` with no spacing
//! above `W`). Gazebo's world is flat and does not rotate: its IMU reads
//! `f_gz = C_b_n0 (a_n0 - g_sim e_down)` and `omega_gz = omega_n0b_b`. With
//! `truth.imu_earth_terms` (default) the missing terms are added, so the IMU
//! truth satisfies the same navigation equations the INS integrates:
//! `omega_ib_b = omega_gz + C_b_n0 omega_ie_n0`, `f_ib_b = f_gz + C_b_n0
//! (g_sim e_down + 2 omega_ie_n0 x v_n0 - g_n0(r))` (`g_sim` =
//! `truth.sim_gravity_mps2`). Without it the IMU values pass unchanged.
//!
//! The reported [`TruthState`] is in the local NED at the current position:
//! `v_ned = C_n_n0 v_n0`, `q_nb = C_n_n0 q_n0b`.
//!
//! # Time base
//!
//! Stamps are `i64` ns of the adapter's ROS time (sim time when
//! `use_sim_time`). The first accepted odometry sample defines simulator
//! time 0: simulator time `t = stamp - offset` ([`FollowHandle::ros_stamp_ns`]
//! maps back for publishing). A gap keeps the time base (sensor samples in
//! the gap are missing, the schedule keeps its phase, stamps stay the truth
//! stamps). A **time reversal** drops the sample; if the backward stamps
//! keep coming, increasing, for `truth.timeout_s` of their own time (the
//! simulator was reset), the stream counts as restarted: the buffers are
//! cleared and the time base is re-anchored so that simulator time continues
//! `max(timeout, W)` to `max(timeout, W) + 1 s` after the newest old data,
//! shifted by whole seconds so the schedules keep their phase to the stamps
//! ([`Accepted::Restarted`]; the slots in between are skipped); the mapping
//! to ROS stamps follows the re-anchoring. A forward jump of the stamps by more than
//! [`MAX_FORWARD_GAP_NS`] (10 min) is re-anchored the same way
//! ([`Accepted::JumpedForward`]); shorter gaps keep the time base and the
//! schedule's phase. The vehicle usually jumps back to its spawn point on a restart:
//! consumers of the truth (the INS) see a position jump after a short gap.
//! A noiseless IMU stream must be stamped on the same clock as the odometry.
//!
//! # Faults
//!
//! A sample with a non-finite field, a non-unit quaternion, an absurd
//! position or velocity, a stamp older than or equal to the newest is dropped
//! and reported ([`TruthFault`], counted in [`FollowCounters`]); it never
//! reaches a sensor. A stream whose newest sample is older than
//! `truth.timeout_s` of ROS time is reported stale by
//! [`FollowHandle::check_stale`] once per episode; the simulator meanwhile
//! waits ([`TruthAvailability::Pending`]). `FollowTruth::state_at` at a time
//! that is not `Ready` returns an all-NaN state, which the engine rejects.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use nalgebra::{Matrix3, Matrix5, Quaternion, Rotation3, SMatrix, UnitQuaternion, Vector3};

use crate::config::{FrameConvention, TruthConfig, VelocityFrame, VelocitySource};
use crate::earth::{self, Geodetic};
use crate::frames;
use crate::sim::trajectory::{validate_origin, InvalidOrigin};
use crate::types::{TimeNs, TruthAvailability, TruthSource, TruthState};

/// Positions farther than this from the origin are rejected \[m\] (the
/// tangent plane is meaningless beyond, and it keeps every output finite).
pub const MAX_POSITION_M: f64 = 1.0e6;
/// Faster velocities are rejected [m/s].
pub const MAX_VELOCITY_MPS: f64 = 1.0e4;
/// An odometry quaternion whose norm differs from 1 by more than this is
/// rejected; closer ones are normalised.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1.0e-2;
/// Most samples kept per stream; older ones are dropped (counted) when the
/// simulator does not consume them (about 260 s at 250 Hz).
pub const MAX_BUFFERED_SAMPLES: usize = 65_536;
/// A forward stamp jump longer than this (10 min) re-anchors the time base
/// (as a restart does) instead of keeping it: the simulator would otherwise
/// skip every sensor slot of the jump one by one.
pub const MAX_FORWARD_GAP_NS: u64 = 600_000_000_000;
/// Spacings used to estimate a stream's rate.
const RATE_WINDOW: usize = 32;

/// Smoothing degree range.
pub const SMOOTHING_DEGREE_RANGE: (u32, u32) = (2, 4);
/// Smoothing window range (full width) \[s\].
pub const SMOOTHING_WINDOW_RANGE_S: (f64, f64) = (0.002, 2.0);
/// Timeout range \[s\].
pub const TIMEOUT_RANGE_S: (f64, f64) = (0.001, 60.0);
/// Simulator gravity range [m/s^2].
pub const SIM_GRAVITY_RANGE: (f64, f64) = (0.0, 20.0);

/// ROS `builtin_interfaces/Time` (sec, nanosec) as ns; `None` if `nanosec`
/// is not below 1e9.
pub fn stamp_ns(sec: i32, nanosec: u32) -> Option<i64> {
    (nanosec < 1_000_000_000).then(|| i64::from(sec) * 1_000_000_000 + i64::from(nanosec))
}

/// One odometry message as the adapter received it (see the module docs for
/// frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometrySample {
    /// Header stamp [ns of ROS time].
    pub stamp_ns: i64,
    /// Body origin in the local world frame (ENU or NED) \[m\].
    pub position: Vector3<f64>,
    /// Attitude, rotating body vectors into the world frame (FLU->ENU or
    /// FRD->NED); need not be exactly normalised.
    pub orientation: Quaternion<f64>,
    /// Linear velocity w.r.t. the world, in the body frame (REP-105) or the
    /// world frame ([`VelocityFrame`]) [m/s].
    pub linear_velocity: Vector3<f64>,
    /// Angular velocity of the body w.r.t. the world, body axes [rad/s]
    /// (checked, not used).
    pub angular_velocity: Vector3<f64>,
}

/// One noiseless IMU message: body axes of the stream's convention (FLU or FRD).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuTruthSample {
    /// Header stamp [ns of ROS time].
    pub stamp_ns: i64,
    /// Angular velocity w.r.t. the (non-rotating) simulator world [rad/s].
    pub angular_velocity: Vector3<f64>,
    /// Specific force [m/s^2] (a resting IMU reads +g up).
    pub linear_acceleration: Vector3<f64>,
}

/// Which input stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    Odometry,
    Imu,
}

impl std::fmt::Display for Stream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stream::Odometry => "truth odometry",
            Stream::Imu => "truth IMU",
        })
    }
}

fn secs(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

/// A problem with the truth stream. Sample faults mean the sample was
/// dropped; [`TruthFault::Stale`] means no sample arrived for too long.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TruthFault {
    #[error("{stream} sample at {:.6} s dropped: non-finite {field}", secs(*.stamp_ns))]
    NonFinite { stream: Stream, stamp_ns: i64, field: &'static str },
    #[error("truth odometry sample at {:.6} s dropped: orientation quaternion has norm {norm} (not a rotation)", secs(*.stamp_ns))]
    BadQuaternion { stamp_ns: i64, norm: f64 },
    #[error("{stream} sample at {:.6} s dropped: |{field}| = {value} exceeds {limit}", secs(*.stamp_ns))]
    OutOfRange { stream: Stream, stamp_ns: i64, field: &'static str, value: f64, limit: f64 },
    #[error("{stream} sample at {:.6} s dropped: time went backwards by {:.6} s (newest {:.6} s)", secs(*.stamp_ns), secs(.newest_ns.saturating_sub(*.stamp_ns)), secs(*.newest_ns))]
    TimeReversal { stream: Stream, stamp_ns: i64, newest_ns: i64 },
    #[error("{stream} sample at {:.6} s dropped: same stamp as the previous sample", secs(*.stamp_ns))]
    DuplicateStamp { stream: Stream, stamp_ns: i64 },
    #[error("{}", stale_message(*.stream, *.newest_ns, *.now_ns, *.timeout_ns))]
    Stale { stream: Stream, newest_ns: i64, now_ns: i64, timeout_ns: u64 },
}

fn stale_message(stream: Stream, newest_ns: i64, now_ns: i64, timeout_ns: u64) -> String {
    let age = secs(now_ns.saturating_sub(newest_ns));
    let mut m = format!(
        "{stream} stale: no sample for {age:.3} s (newest stamp {:.3} s, now {:.3} s, timeout {:.3} s); no sensor output until it resumes",
        secs(newest_ns),
        secs(now_ns),
        timeout_ns as f64 * 1e-9
    );
    if age > 3600.0 {
        m.push_str("; the node clock and the truth stamps look like different time bases (with Gazebo set use_sim_time:=true)");
    }
    m
}

/// What happened to an accepted sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accepted {
    /// The first odometry sample: it defines simulator time 0.
    First,
    /// Appended.
    Sample,
    /// Appended after a spacing of `gap_ns`, more than the half window:
    /// simulator times in the gap get no truth.
    AfterGap { gap_ns: u64 },
    /// The first sample after the stream was reported stale, `gap_ns` after
    /// the previous one (a gap as above if more than the half window).
    Resumed { gap_ns: u64 },
    /// The stream restarted at an earlier time (simulator reset): buffers
    /// cleared, this sample starts again at simulator time `t_ns`.
    Restarted { t_ns: TimeNs },
    /// The stamps jumped forward by `gap_ns`, more than
    /// [`MAX_FORWARD_GAP_NS`]: re-anchored like a restart (this sample at
    /// simulator time `t_ns`) instead of skipping every sensor slot in between.
    JumpedForward { gap_ns: u64, t_ns: TimeNs },
    /// An IMU sample before the first odometry sample (no time base yet), or
    /// more than [`MAX_FORWARD_GAP_NS`] ahead of the newest odometry: not used.
    Ignored,
}

/// Running totals for diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FollowCounters {
    pub odometry_accepted: u64,
    pub imu_accepted: u64,
    pub non_finite: u64,
    pub bad_quaternion: u64,
    pub out_of_range: u64,
    pub time_reversals: u64,
    pub duplicate_stamps: u64,
    /// Spacings above the half window (or after a stale episode).
    pub gaps: u64,
    pub stale_episodes: u64,
    pub restarts: u64,
    /// Forward stamp jumps above [`MAX_FORWARD_GAP_NS`] (re-anchored).
    pub forward_jumps: u64,
    /// IMU samples before the first odometry sample or far ahead of it.
    pub imu_ignored: u64,
    /// Samples discarded unused because the buffer was full.
    pub overflow_dropped: u64,
    /// Simulator times refused because the window held fewer than degree + 1 samples.
    pub sparse_windows: u64,
}

impl FollowCounters {
    /// Samples dropped as faulty.
    pub fn rejected(&self) -> u64 {
        self.non_finite + self.bad_quaternion + self.out_of_range + self.time_reversals + self.duplicate_stamps
    }
}

/// A snapshot for `/diagnostics`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowStatus {
    /// An odometry sample has been accepted (the time base exists).
    pub started: bool,
    /// The odometry (or, when followed, the IMU) stream is stale now.
    pub stale: bool,
    pub newest_odometry_stamp_ns: Option<i64>,
    pub newest_imu_stamp_ns: Option<i64>,
    /// Latest simulator time whose truth is (or will be, once the window
    /// is full) computable from the buffered data, if any.
    pub valid_until_ns: Option<TimeNs>,
    /// Delay of the smoothing: truth at `t` needs samples up to `t + delay`.
    pub delay_ns: TimeNs,
    /// Estimated rates from recent stamps \[Hz\].
    pub odometry_rate_hz: Option<f64>,
    pub imu_rate_hz: Option<f64>,
    pub last_fault: Option<TruthFault>,
    pub counters: FollowCounters,
}

/// A `truth.*` setting that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FollowConfigError {
    #[error("truth.origin_*: {0}")]
    Origin(#[from] InvalidOrigin),
    #[error("truth.{name} = {value}: must be a finite number in [{lo}, {hi}]")]
    Range { name: &'static str, value: f64, lo: f64, hi: f64 },
    #[error("truth.smoothing_degree = {0}: must be an integer in [{lo}, {hi}]", lo = SMOOTHING_DEGREE_RANGE.0, hi = SMOOTHING_DEGREE_RANGE.1)]
    Degree(u32),
}

fn check(name: &'static str, value: f64, (lo, hi): (f64, f64)) -> Result<(), FollowConfigError> {
    if value.is_finite() && lo <= value && value <= hi {
        Ok(())
    } else {
        Err(FollowConfigError::Range { name, value, lo, hi })
    }
}

/// Check the `truth.*` values [`FollowTruth::new`] needs.
pub fn validate(cfg: &TruthConfig) -> Result<(), FollowConfigError> {
    let origin = Geodetic::from_deg(cfg.origin_lat_deg, cfg.origin_lon_deg, cfg.origin_alt_m);
    validate_origin(&origin)?;
    check("origin_lon_deg", cfg.origin_lon_deg, (-180.0, 180.0))?;
    check("timeout_s", cfg.timeout_s, TIMEOUT_RANGE_S)?;
    check("smoothing_window_s", cfg.smoothing_window_s, SMOOTHING_WINDOW_RANGE_S)?;
    check("sim_gravity_mps2", cfg.sim_gravity_mps2, SIM_GRAVITY_RANGE)?;
    if !(SMOOTHING_DEGREE_RANGE.0..=SMOOTHING_DEGREE_RANGE.1).contains(&cfg.smoothing_degree) {
        return Err(FollowConfigError::Degree(cfg.smoothing_degree));
    }
    Ok(())
}

/// Rotation from the local NED frame at (lat, lon) to ECEF, `C_e_n`
/// (Groves eq. 2.150: columns are north, east, down in ECEF).
pub fn c_e_n(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    Matrix3::new(-sl * co, -so, -cl * co, -sl * so, co, -cl * so, cl, 0.0, -sl)
}

/// Rotation vector of a unit quaternion (angle in [0, pi], accurate for small angles).
fn rot_log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    q.scaled_axis()
}

/// Value, first and second derivative at s = 0 of a local polynomial fit.
#[derive(Debug, Clone, Copy)]
struct Fit {
    value: Vector3<f64>,
    d1: Vector3<f64>,
    d2: Vector3<f64>,
}

/// Least-squares polynomial of degree `deg` (<= 4) through `(s_k, y_k)`, `s`
/// in seconds, scaled by `w` for conditioning. `None` if singular.
fn poly_fit(points: &[(f64, Vector3<f64>)], deg: usize, w: f64) -> Option<Fit> {
    let n = deg + 1;
    let mut m = Matrix5::<f64>::zeros();
    let mut rhs = SMatrix::<f64, 5, 3>::zeros();
    for (s, y) in points {
        let tau = s / w;
        let mut pw = [1.0; 9];
        for k in 1..9 {
            pw[k] = pw[k - 1] * tau;
        }
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] += pw[i + j];
            }
            for c in 0..3 {
                rhs[(i, c)] += pw[i] * y[c];
            }
        }
    }
    for i in n..5 {
        m[(i, i)] = 1.0;
    }
    let c = m.cholesky()?.solve(&rhs);
    let row = |i: usize| Vector3::new(c[(i, 0)], c[(i, 1)], c[(i, 2)]);
    let fit = Fit { value: row(0), d1: row(1) / w, d2: row(2) * (2.0 / (w * w)) };
    (fit.value.iter().chain(fit.d1.iter()).chain(fit.d2.iter()).all(|x| x.is_finite())).then_some(fit)
}

/// An odometry sample in the internal frames: world `n0` = NED at the
/// origin, body FRD.
#[derive(Debug, Clone, Copy)]
struct OdomPoint {
    t: TimeNs,
    p_n0: Vector3<f64>,
    /// Twist velocity resolved in n0.
    v_n0: Vector3<f64>,
    q_n0b: UnitQuaternion<f64>,
    /// Derivatives at this sample, once its window is complete.
    node: Option<Node>,
}

/// Velocity, acceleration (n0) and body rate w.r.t. n0 (FRD) at a sample.
#[derive(Debug, Clone, Copy)]
struct Node {
    v_n0: Vector3<f64>,
    a_n0: Vector3<f64>,
    omega_n0b_b: Vector3<f64>,
}

/// A checked odometry sample in n0 / FRD: position, twist velocity, attitude.
type Converted = (Vector3<f64>, Vector3<f64>, UnitQuaternion<f64>);

/// The sample at or before a time with its node, and the next one if the
/// time is between samples.
type NodePair = (usize, Node, Option<(usize, Node)>);

/// The motion at one time, in n0.
#[derive(Debug, Clone, Copy)]
struct Kinematics {
    p_n0: Vector3<f64>,
    v_n0: Vector3<f64>,
    a_n0: Vector3<f64>,
    q_n0b: UnitQuaternion<f64>,
    omega_n0b_b: Vector3<f64>,
}

#[derive(Debug, Clone, Copy)]
struct ImuPoint {
    t: TimeNs,
    omega_b: Vector3<f64>,
    f_b: Vector3<f64>,
}

/// Settings in internal units.
#[derive(Debug, Clone)]
struct Settings {
    frame: FrameConvention,
    velocity_source: VelocitySource,
    velocity_frame: VelocityFrame,
    follow_imu: bool,
    earth_terms: bool,
    sim_gravity: f64,
    timeout_ns: TimeNs,
    half_window_ns: TimeNs,
    degree: usize,
    origin: Geodetic,
    r0_e: Vector3<f64>,
    c_e_n0: Matrix3<f64>,
    omega_ie_n0: Vector3<f64>,
}

/// A backward run of stamps that may be a restarted stream.
#[derive(Debug, Clone, Copy)]
struct ReversalRun {
    first_ns: i64,
    last_ns: i64,
}

#[derive(Debug)]
struct Core {
    s: Settings,
    /// (first simulator time, offset): stamp = t + offset from that time on.
    anchors: Vec<(TimeNs, i64)>,
    odom: VecDeque<OdomPoint>,
    imu: VecDeque<ImuPoint>,
    newest_odom_stamp: Option<i64>,
    newest_imu_stamp: Option<i64>,
    /// Newest simulator times ever accepted per stream (survive restarts).
    newest_odom_t: Option<TimeNs>,
    newest_imu_t: Option<TimeNs>,
    run: Option<ReversalRun>,
    odom_stale: bool,
    /// ROS time of the last [`Self::check_stale`]: a sample already older
    /// than the timeout at that time does not end a stale episode.
    last_check_ns: Option<i64>,
    imu_stale: bool,
    odom_spacings: VecDeque<u64>,
    imu_spacings: VecDeque<u64>,
    last_fault: Option<TruthFault>,
    counters: FollowCounters,
}

/// Why the truth is not ready at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NotReady {
    Pending,
    Unavailable,
}

fn push_spacing(q: &mut VecDeque<u64>, dt: u64) {
    if q.len() == RATE_WINDOW {
        q.pop_front();
    }
    q.push_back(dt);
}

fn rate_of(q: &VecDeque<u64>) -> Option<f64> {
    if q.is_empty() {
        return None;
    }
    let mut v: Vec<u64> = q.iter().copied().collect();
    v.sort_unstable();
    let med = v[v.len() / 2];
    (med > 0).then(|| 1e9 / med as f64)
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Core {
    fn new(s: Settings) -> Self {
        Core {
            s,
            anchors: Vec::new(),
            odom: VecDeque::new(),
            imu: VecDeque::new(),
            newest_odom_stamp: None,
            newest_imu_stamp: None,
            newest_odom_t: None,
            newest_imu_t: None,
            run: None,
            odom_stale: false,
            last_check_ns: None,
            imu_stale: false,
            odom_spacings: VecDeque::new(),
            imu_spacings: VecDeque::new(),
            last_fault: None,
            counters: FollowCounters::default(),
        }
    }

    fn fault(&mut self, f: TruthFault) -> TruthFault {
        match f {
            TruthFault::NonFinite { .. } => self.counters.non_finite += 1,
            TruthFault::BadQuaternion { .. } => self.counters.bad_quaternion += 1,
            TruthFault::OutOfRange { .. } => self.counters.out_of_range += 1,
            TruthFault::TimeReversal { .. } => self.counters.time_reversals += 1,
            TruthFault::DuplicateStamp { .. } => self.counters.duplicate_stamps += 1,
            TruthFault::Stale { .. } => self.counters.stale_episodes += 1,
        }
        self.last_fault = Some(f);
        f
    }

    fn offset(&self) -> Option<i64> {
        self.anchors.last().map(|a| a.1)
    }

    /// Simulator time of a stamp under the current time base (None before
    /// the base exists or before its time 0).
    fn to_t(&self, stamp: i64) -> Option<TimeNs> {
        let off = self.offset()?;
        let d = i128::from(stamp) - i128::from(off);
        u64::try_from(d).ok()
    }

    fn ros_stamp(&self, t: TimeNs) -> Option<i64> {
        let idx = self.anchors.partition_point(|a| a.0 <= t);
        let (_, off) = self.anchors.get(idx.checked_sub(1)?)?;
        i64::try_from(i128::from(t) + i128::from(*off)).ok()
    }

    /// Convert and check an odometry sample.
    fn convert_odom(&self, o: &OdometrySample) -> Result<Converted, TruthFault> {
        let st = Stream::Odometry;
        let nf = |field| TruthFault::NonFinite { stream: st, stamp_ns: o.stamp_ns, field };
        if !finite3(&o.position) {
            return Err(nf("position"));
        }
        if !o.orientation.coords.iter().all(|x| x.is_finite()) {
            return Err(nf("orientation"));
        }
        if !finite3(&o.linear_velocity) {
            return Err(nf("linear velocity"));
        }
        if !finite3(&o.angular_velocity) {
            return Err(nf("angular velocity"));
        }
        let norm = o.orientation.norm();
        if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
            return Err(TruthFault::BadQuaternion { stamp_ns: o.stamp_ns, norm });
        }
        let pn = o.position.norm();
        if pn > MAX_POSITION_M {
            return Err(TruthFault::OutOfRange { stream: st, stamp_ns: o.stamp_ns, field: "position", value: pn, limit: MAX_POSITION_M });
        }
        let vn = o.linear_velocity.norm();
        if vn > MAX_VELOCITY_MPS {
            return Err(TruthFault::OutOfRange { stream: st, stamp_ns: o.stamp_ns, field: "linear velocity", value: vn, limit: MAX_VELOCITY_MPS });
        }
        let q_world_body = UnitQuaternion::new_normalize(o.orientation);
        let (p_n0, q_n0b) = match self.s.frame {
            FrameConvention::EnuFlu => (frames::enu_to_ned(&o.position), frames::q_ned_frd_from_q_enu_flu(&q_world_body)),
            FrameConvention::NedFrd => (o.position, q_world_body),
        };
        let v_n0 = match (self.s.frame, self.s.velocity_frame) {
            (FrameConvention::EnuFlu, VelocityFrame::Body) => q_n0b * frames::flu_to_frd(&o.linear_velocity),
            (FrameConvention::EnuFlu, VelocityFrame::World) => frames::enu_to_ned(&o.linear_velocity),
            (FrameConvention::NedFrd, VelocityFrame::Body) => q_n0b * o.linear_velocity,
            (FrameConvention::NedFrd, VelocityFrame::World) => o.linear_velocity,
        };
        Ok((p_n0, v_n0, q_n0b))
    }

    fn push_odometry(&mut self, o: &OdometrySample) -> Result<Accepted, TruthFault> {
        let (p_n0, v_n0, mut q_n0b) = self.convert_odom(o).map_err(|f| self.fault(f))?;
        let st = Stream::Odometry;
        let outcome;
        let t = match (self.newest_odom_stamp, self.to_t(o.stamp_ns)) {
            (None, _) => {
                // The first sample: simulator time 0.
                self.anchors.push((0, o.stamp_ns));
                outcome = Accepted::First;
                0
            }
            (Some(newest), t_opt) => {
                if o.stamp_ns == newest {
                    return Err(self.fault(TruthFault::DuplicateStamp { stream: st, stamp_ns: o.stamp_ns }));
                }
                if o.stamp_ns < newest {
                    return self.backward_odometry(o, newest, p_n0, v_n0, q_n0b);
                }
                // Forward (so t_opt exists: stamp > newest >= offset).
                let t = t_opt.unwrap_or(0);
                let prev_t = self.newest_odom_t.unwrap_or(0);
                let dt = t.saturating_sub(prev_t);
                if dt > MAX_FORWARD_GAP_NS {
                    // A jump the simulator should not skip slot by slot.
                    let t = self.reanchor(o.stamp_ns);
                    self.counters.forward_jumps += 1;
                    outcome = Accepted::JumpedForward { gap_ns: dt, t_ns: t };
                    t
                } else {
                    push_spacing(&mut self.odom_spacings, dt);
                    outcome = self.spacing_outcome(dt, self.odom_stale && !self.still_stale(o.stamp_ns));
                    t
                }
            }
        };
        let stays_stale = self.odom_stale && self.still_stale(o.stamp_ns);
        self.run = None;
        // Keep the quaternion on the hemisphere of the previous sample.
        if let Some(last) = self.odom.back() {
            if last.q_n0b.coords.dot(&q_n0b.coords) < 0.0 {
                q_n0b = UnitQuaternion::new_unchecked(-q_n0b.into_inner());
            }
        }
        self.append_odom(OdomPoint { t, p_n0, v_n0, q_n0b, node: None });
        self.newest_odom_stamp = Some(o.stamp_ns);
        self.newest_odom_t = Some(t);
        self.odom_stale = stays_stale;
        self.counters.odometry_accepted += 1;
        Ok(outcome)
    }

    /// Classify a spacing `dt` before an accepted sample (counting gaps).
    fn spacing_outcome(&mut self, dt: u64, was_stale: bool) -> Accepted {
        let gap = dt > self.s.half_window_ns;
        if gap {
            self.counters.gaps += 1;
        }
        match (was_stale, gap) {
            (true, _) => Accepted::Resumed { gap_ns: dt },
            (false, true) => Accepted::AfterGap { gap_ns: dt },
            (false, false) => Accepted::Sample,
        }
    }

    fn append_odom(&mut self, p: OdomPoint) {
        if self.odom.len() >= MAX_BUFFERED_SAMPLES {
            self.odom.pop_front();
            self.counters.overflow_dropped += 1;
        }
        self.odom.push_back(p);
    }

    /// An odometry stamp before the newest: a glitch (dropped) or, when the
    /// backward stamps keep increasing for `timeout`, a restarted stream.
    fn backward_odometry(
        &mut self,
        o: &OdometrySample,
        newest: i64,
        p_n0: Vector3<f64>,
        v_n0: Vector3<f64>,
        q_n0b: UnitQuaternion<f64>,
    ) -> Result<Accepted, TruthFault> {
        let run = match self.run {
            Some(r) if o.stamp_ns > r.last_ns => ReversalRun { first_ns: r.first_ns, last_ns: o.stamp_ns },
            _ => ReversalRun { first_ns: o.stamp_ns, last_ns: o.stamp_ns },
        };
        self.run = Some(run);
        let span = u64::try_from(i128::from(run.last_ns) - i128::from(run.first_ns)).unwrap_or(0);
        if span < self.s.timeout_ns {
            return Err(self.fault(TruthFault::TimeReversal { stream: Stream::Odometry, stamp_ns: o.stamp_ns, newest_ns: newest }));
        }
        let t = self.reanchor(o.stamp_ns);
        self.counters.restarts += 1;
        self.append_odom(OdomPoint { t, p_n0, v_n0, q_n0b, node: None });
        self.newest_odom_stamp = Some(o.stamp_ns);
        self.newest_odom_t = Some(t);
        self.odom_stale = false;
        self.counters.odometry_accepted += 1;
        Ok(Accepted::Restarted { t_ns: t })
    }

    /// A new time base in which `stamp_ns` comes more than `max(timeout, W)`
    /// and at most 1 s more after all old data, at a simulator time whose
    /// offset differs from the old one by whole seconds (so the sensor
    /// schedules keep their phase to the stamps for any rate that divides a
    /// second). The buffers are cleared (nothing is interpolated across).
    /// Returns the simulator time of `stamp_ns`.
    fn reanchor(&mut self, stamp_ns: i64) -> TimeNs {
        const SECOND: i128 = 1_000_000_000;
        let old = self.newest_odom_t.unwrap_or(0).max(self.newest_imu_t.unwrap_or(0));
        let t_min = i128::from(old) + i128::from(self.s.timeout_ns.max(self.s.half_window_ns)) + 1;
        let r = (i128::from(stamp_ns) - i128::from(self.offset().unwrap_or(0))).rem_euclid(SECOND);
        let t_wide = t_min + (r - t_min).rem_euclid(SECOND);
        let t = TimeNs::try_from(t_wide).unwrap_or(TimeNs::MAX);
        let offset = i64::try_from(i128::from(stamp_ns) - i128::from(t)).unwrap_or(i64::MIN);
        self.anchors.push((t, offset));
        self.odom.clear();
        self.imu.clear();
        self.odom_spacings.clear();
        self.imu_spacings.clear();
        self.newest_imu_stamp = None;
        self.run = None;
        self.counters.gaps += 1;
        t
    }

    fn push_imu(&mut self, m: &ImuTruthSample) -> Result<Accepted, TruthFault> {
        let st = Stream::Imu;
        if !finite3(&m.angular_velocity) {
            return Err(self.fault(TruthFault::NonFinite { stream: st, stamp_ns: m.stamp_ns, field: "angular velocity" }));
        }
        if !finite3(&m.linear_acceleration) {
            return Err(self.fault(TruthFault::NonFinite { stream: st, stamp_ns: m.stamp_ns, field: "linear acceleration" }));
        }
        if self.offset().is_none() {
            self.counters.imu_ignored += 1;
            return Ok(Accepted::Ignored);
        }
        let newest_t = self.newest_imu_t;
        let t = match self.to_t(m.stamp_ns) {
            Some(t) if newest_t.is_none_or(|n| t > n) => t,
            Some(t) if newest_t == Some(t) => return Err(self.fault(TruthFault::DuplicateStamp { stream: st, stamp_ns: m.stamp_ns })),
            _ => {
                let newest_ns = self.newest_imu_stamp.or_else(|| newest_t.and_then(|n| self.ros_stamp(n))).unwrap_or(m.stamp_ns);
                if newest_t.is_none() {
                    // Before simulator time 0: no base for it.
                    self.counters.imu_ignored += 1;
                    return Ok(Accepted::Ignored);
                }
                return Err(self.fault(TruthFault::TimeReversal { stream: st, stamp_ns: m.stamp_ns, newest_ns }));
            }
        };
        if self.newest_odom_t.is_some_and(|o| t > o.saturating_add(MAX_FORWARD_GAP_NS)) {
            // Far ahead of the odometry (a jump the odometry has not made yet).
            self.counters.imu_ignored += 1;
            return Ok(Accepted::Ignored);
        }
        let mut outcome = Accepted::Sample;
        if let Some(prev) = self.imu.back().map(|p| p.t) {
            let dt = t - prev;
            push_spacing(&mut self.imu_spacings, dt);
            outcome = self.spacing_outcome(dt, self.imu_stale && !self.still_stale(m.stamp_ns));
        }
        let (omega_b, f_b) = match self.s.frame {
            FrameConvention::EnuFlu => (frames::flu_to_frd(&m.angular_velocity), frames::flu_to_frd(&m.linear_acceleration)),
            FrameConvention::NedFrd => (m.angular_velocity, m.linear_acceleration),
        };
        if self.imu.len() >= MAX_BUFFERED_SAMPLES {
            self.imu.pop_front();
            self.counters.overflow_dropped += 1;
        }
        self.imu.push_back(ImuPoint { t, omega_b, f_b });
        self.newest_imu_stamp = Some(m.stamp_ns);
        self.newest_imu_t = Some(t);
        self.imu_stale = self.imu_stale && self.still_stale(m.stamp_ns);
        self.counters.imu_accepted += 1;
        Ok(outcome)
    }

    /// Whether a sample stamped `stamp_ns` was already older than the
    /// timeout at the last check: a lagging stream that catches up with a
    /// backlog of old samples stays stale (one episode, one warning) until a
    /// sample arrives that is fresh. Before any check: not stale.
    fn still_stale(&self, stamp_ns: i64) -> bool {
        self.last_check_ns.is_some_and(|now| i128::from(now) - i128::from(stamp_ns) > i128::from(self.s.timeout_ns))
    }

    fn check_stale(&mut self, now_ns: i64) -> Option<TruthFault> {
        let timeout = self.s.timeout_ns;
        self.last_check_ns = Some(now_ns);
        let is_old = |newest: i64| i128::from(now_ns) - i128::from(newest) > i128::from(timeout);
        // A stream kept stale by its backlog whose newest sample is now
        // fresh (e.g. the clock went back with a restarted simulator) ends
        // its episode here.
        if self.odom_stale && self.newest_odom_stamp.is_some_and(|n| !is_old(n)) {
            self.odom_stale = false;
        }
        if self.imu_stale && self.newest_imu_stamp.is_some_and(|n| !is_old(n)) {
            self.imu_stale = false;
        }
        if let Some(newest) = self.newest_odom_stamp {
            if !self.odom_stale && is_old(newest) {
                self.odom_stale = true;
                return Some(self.fault(TruthFault::Stale { stream: Stream::Odometry, newest_ns: newest, now_ns, timeout_ns: timeout }));
            }
        }
        if self.s.follow_imu {
            if let Some(newest) = self.newest_imu_stamp {
                if !self.imu_stale && is_old(newest) {
                    self.imu_stale = true;
                    return Some(self.fault(TruthFault::Stale { stream: Stream::Imu, newest_ns: newest, now_ns, timeout_ns: timeout }));
                }
            }
        }
        None
    }

    /// Indices `[lo, hi)` of the odometry samples in `[t - W, t + W]`, if
    /// that window is covered (see the module docs, "Coverage").
    fn window(&mut self, t: TimeNs) -> Result<(usize, usize), NotReady> {
        let w = self.s.half_window_ns;
        let (Some(front), Some(back)) = (self.odom.front(), self.odom.back()) else {
            return Err(NotReady::Pending);
        };
        let t_hi = t.saturating_add(w);
        if back.t < t_hi {
            return Err(NotReady::Pending);
        }
        let t_lo = t.checked_sub(w).ok_or(NotReady::Unavailable)?;
        if front.t > t_lo {
            return Err(NotReady::Unavailable);
        }
        // Last sample at or before t_lo, first at or after t_hi.
        let i0 = self.odom.partition_point(|p| p.t <= t_lo) - 1;
        let i1 = self.odom.partition_point(|p| p.t < t_hi);
        for k in i0..i1 {
            if self.odom[k + 1].t - self.odom[k].t > w {
                return Err(NotReady::Unavailable);
            }
        }
        let lo = if self.odom[i0].t == t_lo { i0 } else { i0 + 1 };
        let hi = if self.odom[i1].t == t_hi { i1 + 1 } else { i1 };
        if hi - lo < self.s.degree + 1 {
            self.counters.sparse_windows += 1;
            return Err(NotReady::Unavailable);
        }
        Ok((lo, hi))
    }

    /// The derivatives at odometry sample `k` (computed once, then cached).
    fn node(&mut self, k: usize) -> Result<Node, NotReady> {
        if let Some(n) = self.odom[k].node {
            return Ok(n);
        }
        let c = self.odom[k];
        let (lo, hi) = self.window(c.t)?;
        let (deg, w) = (self.s.degree, self.s.half_window_ns as f64 * 1e-9);
        let q_inv = c.q_n0b.inverse();
        let ds = |p: &OdomPoint| (p.t as f64 - c.t as f64) * 1e-9;
        let win = self.odom.range(lo..hi);
        let att: Vec<(f64, Vector3<f64>)> = win.clone().map(|p| (ds(p), rot_log(&(q_inv * p.q_n0b)))).collect();
        let af = poly_fit(&att, deg, w).ok_or(NotReady::Unavailable)?;
        let (v_n0, a_n0) = match self.s.velocity_source {
            VelocitySource::Position => {
                let pos: Vec<(f64, Vector3<f64>)> = win.map(|p| (ds(p), p.p_n0 - c.p_n0)).collect();
                let pf = poly_fit(&pos, deg, w).ok_or(NotReady::Unavailable)?;
                (pf.d1, pf.d2)
            }
            VelocitySource::Twist => {
                let vel: Vec<(f64, Vector3<f64>)> = win.map(|p| (ds(p), p.v_n0 - c.v_n0)).collect();
                let vf = poly_fit(&vel, deg, w).ok_or(NotReady::Unavailable)?;
                (c.v_n0, vf.d1)
            }
        };
        // Body rate from the rotation-vector fit: omega = J_r(c0) c1 (c0 ~ 0
        // here, the reference being the sample itself).
        let omega_n0b_b = af.d1 - 0.5 * af.value.cross(&af.d1);
        let n = Node { v_n0, a_n0, omega_n0b_b };
        self.odom[k].node = Some(n);
        Ok(n)
    }

    /// Odometry samples around `t`: `(i, None)` when `t` is sample `i`'s
    /// time, else `(i, Some(i + 1))` with `t_i < t < t_{i+1}`.
    fn bracket(&self, t: TimeNs) -> Result<(usize, Option<usize>), NotReady> {
        let (Some(front), Some(back)) = (self.odom.front(), self.odom.back()) else {
            return Err(NotReady::Pending);
        };
        if back.t < t {
            return Err(NotReady::Pending);
        }
        if front.t > t {
            return Err(NotReady::Unavailable);
        }
        let i = self.odom.partition_point(|p| p.t <= t) - 1;
        if self.odom[i].t == t {
            return Ok((i, None));
        }
        if self.odom[i + 1].t - self.odom[i].t > self.s.half_window_ns {
            return Err(NotReady::Unavailable);
        }
        Ok((i, Some(i + 1)))
    }

    /// Nodes at both ends of the bracket of `t`.
    fn nodes(&mut self, t: TimeNs) -> Result<NodePair, NotReady> {
        let (i, j) = self.bracket(t)?;
        let ni = self.node(i);
        let nj = j.map(|j| self.node(j).map(|n| (j, n))).transpose();
        match (ni, nj) {
            (Ok(ni), Ok(nj)) => Ok((i, ni, nj)),
            (Err(NotReady::Unavailable), _) | (_, Err(NotReady::Unavailable)) => Err(NotReady::Unavailable),
            _ => Err(NotReady::Pending),
        }
    }

    /// Index `i` with `imu[i].t <= t <= imu[i + 1].t` (or the last sample at `t`).
    fn imu_bracket(&self, t: TimeNs) -> Result<usize, NotReady> {
        let (Some(front), Some(back)) = (self.imu.front(), self.imu.back()) else {
            return Err(NotReady::Pending);
        };
        if back.t < t {
            return Err(NotReady::Pending);
        }
        if front.t > t {
            return Err(NotReady::Unavailable);
        }
        let i = self.imu.partition_point(|p| p.t <= t) - 1;
        if self.imu[i].t != t && self.imu[i + 1].t - self.imu[i].t > self.s.half_window_ns {
            return Err(NotReady::Unavailable);
        }
        Ok(i)
    }

    fn readiness(&mut self, t: TimeNs) -> Result<(), NotReady> {
        let odom = self.nodes(t).map(|_| ());
        if !self.s.follow_imu {
            return odom;
        }
        let imu = self.imu_bracket(t).map(|_| ());
        match (odom, imu) {
            (Ok(()), Ok(())) => Ok(()),
            (Err(NotReady::Unavailable), _) | (_, Err(NotReady::Unavailable)) => Err(NotReady::Unavailable),
            _ => Err(NotReady::Pending),
        }
    }

    /// Kinematics in n0 at `t`: position, velocity, acceleration, attitude,
    /// body rate w.r.t. n0 (see the module docs, "Between samples").
    fn kinematics(&mut self, t: TimeNs) -> Result<Kinematics, NotReady> {
        let (i, ni, nj) = self.nodes(t)?;
        let a = self.odom[i];
        let Some((j, nj)) = nj else {
            return Ok(Kinematics { p_n0: a.p_n0, v_n0: ni.v_n0, a_n0: ni.a_n0, q_n0b: a.q_n0b, omega_n0b_b: ni.omega_n0b_b });
        };
        let b = self.odom[j];
        let dt = (b.t - a.t) as f64 * 1e-9;
        let u = (t - a.t) as f64 / (b.t - a.t) as f64;
        let (u2, u3) = (u * u, u * u * u);
        let (h00, h10, h01, h11) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
        let hermite = |y0: Vector3<f64>, m0: Vector3<f64>, y1: Vector3<f64>, m1: Vector3<f64>| y0 * h00 + m0 * (h10 * dt) + y1 * h01 + m1 * (h11 * dt);
        let lerp = |y0: Vector3<f64>, y1: Vector3<f64>| y0 + (y1 - y0) * u;
        // Attitude: cubic Hermite of the rotation vector from sample a, with
        // end slopes the body rates (d phi/ds = J_r(phi)^-1 omega, to second order).
        let phi_end = rot_log(&(a.q_n0b.inverse() * b.q_n0b));
        let jr_inv = |phi: &Vector3<f64>, w: &Vector3<f64>| w + 0.5 * phi.cross(w) + phi.cross(&phi.cross(w)) / 12.0;
        let phi = hermite(Vector3::zeros(), ni.omega_n0b_b, phi_end, jr_inv(&phi_end, &nj.omega_n0b_b));
        Ok(Kinematics {
            p_n0: hermite(a.p_n0, ni.v_n0, b.p_n0, nj.v_n0),
            v_n0: hermite(ni.v_n0, ni.a_n0, nj.v_n0, nj.a_n0),
            a_n0: lerp(ni.a_n0, nj.a_n0),
            q_n0b: a.q_n0b * UnitQuaternion::from_scaled_axis(phi),
            omega_n0b_b: lerp(ni.omega_n0b_b, nj.omega_n0b_b),
        })
    }

    fn evaluate(&mut self, t: TimeNs) -> Result<TruthState, NotReady> {
        let k = self.kinematics(t)?;
        let imu = if self.s.follow_imu { Some(self.imu_bracket(t)?) } else { None };
        let s = &self.s;
        // Geodetic position, local NED.
        let r_e = s.r0_e + s.c_e_n0 * k.p_n0;
        let pos = Geodetic::from_ecef(&r_e);
        let c_n_n0 = c_e_n(pos.lat_rad, pos.lon_rad).transpose() * s.c_e_n0;
        let q_n_n0 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(c_n_n0));
        let g_n0 = c_n_n0.transpose() * earth::gravity_ned(&pos);
        let c_b_n0 = k.q_n0b.inverse();
        let coriolis_n0 = 2.0 * s.omega_ie_n0.cross(&k.v_n0);

        let (omega_ib_b, f_ib_b) = match imu {
            None => (k.omega_n0b_b + c_b_n0 * s.omega_ie_n0, c_b_n0 * (k.a_n0 + coriolis_n0 - g_n0)),
            Some(i) => {
                let p = self.imu[i];
                let (om, f) = match self.imu.get(i + 1) {
                    Some(q) if p.t < t => {
                        let u = (t - p.t) as f64 / (q.t - p.t) as f64;
                        (p.omega_b + (q.omega_b - p.omega_b) * u, p.f_b + (q.f_b - p.f_b) * u)
                    }
                    _ => (p.omega_b, p.f_b),
                };
                if s.earth_terms {
                    let g_sim_n0 = Vector3::new(0.0, 0.0, s.sim_gravity);
                    (om + c_b_n0 * s.omega_ie_n0, f + c_b_n0 * (g_sim_n0 + coriolis_n0 - g_n0))
                } else {
                    (om, f)
                }
            }
        };
        let state = TruthState { t_ns: t, pos, v_ned: c_n_n0 * k.v_n0, q_nb: q_n_n0 * k.q_n0b, omega_ib_b, f_ib_b };
        if !state_is_finite(&state) {
            return Err(NotReady::Unavailable);
        }
        Ok(state)
    }

    /// Drop samples no query at or after `t` needs.
    fn prune(&mut self, t: TimeNs) {
        if let Ok((i, _)) = self.bracket(t) {
            let t_lo = self.odom[i].t.saturating_sub(self.s.half_window_ns);
            while self.odom.len() >= 2 && self.odom[1].t <= t_lo {
                self.odom.pop_front();
            }
        }
        while self.imu.len() >= 2 && self.imu[1].t <= t {
            self.imu.pop_front();
        }
    }

    fn valid_until(&self) -> Option<TimeNs> {
        // The last sample whose window can be full.
        let edge = self.odom.back()?.t.checked_sub(self.s.half_window_ns)?;
        let k = self.odom.partition_point(|p| p.t <= edge).checked_sub(1)?;
        let o = self.odom[k].t;
        if self.s.follow_imu {
            Some(o.min(self.imu.back()?.t))
        } else {
            Some(o)
        }
    }

    fn status(&self) -> FollowStatus {
        FollowStatus {
            started: self.offset().is_some(),
            stale: self.odom_stale || (self.s.follow_imu && self.imu_stale),
            newest_odometry_stamp_ns: self.newest_odom_stamp,
            newest_imu_stamp_ns: self.newest_imu_stamp,
            valid_until_ns: self.valid_until(),
            delay_ns: self.s.half_window_ns,
            odometry_rate_hz: rate_of(&self.odom_spacings),
            imu_rate_hz: rate_of(&self.imu_spacings),
            last_fault: self.last_fault,
            counters: self.counters,
        }
    }
}

fn state_is_finite(t: &TruthState) -> bool {
    t.pos.is_finite()
        && t.v_ned.iter().chain(t.omega_ib_b.iter()).chain(t.f_ib_b.iter()).chain(t.q_nb.coords.iter()).all(|x| x.is_finite())
}

fn nan_state(t_ns: TimeNs) -> TruthState {
    let nan = Vector3::repeat(f64::NAN);
    TruthState {
        t_ns,
        pos: Geodetic::nan(),
        v_ned: nan,
        q_nb: UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, f64::NAN, f64::NAN, f64::NAN)),
        omega_ib_b: nan,
        f_ib_b: nan,
    }
}

type Shared = Arc<Mutex<Core>>;

fn lock(s: &Shared) -> MutexGuard<'_, Core> {
    s.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A [`TruthSource`] following a pushed odometry (and optionally IMU)
/// stream. Give it to
/// [`Simulator::with_truth`](crate::sim::engine::Simulator::with_truth); push through a
/// [`FollowHandle`].
#[derive(Debug)]
pub struct FollowTruth {
    shared: Shared,
}

/// The push / status side of a [`FollowTruth`]; cheap to clone, `Send + Sync`.
#[derive(Debug, Clone)]
pub struct FollowHandle {
    shared: Shared,
}

impl FollowTruth {
    /// From the `truth.*` configuration (validated with [`validate`]). The
    /// noiseless IMU is followed when `cfg.imu_topic` is not empty.
    pub fn new(cfg: &TruthConfig) -> Result<Self, FollowConfigError> {
        validate(cfg)?;
        let origin = Geodetic::from_deg(cfg.origin_lat_deg, cfg.origin_lon_deg, cfg.origin_alt_m);
        let s = Settings {
            frame: cfg.frame,
            velocity_source: cfg.velocity_source,
            velocity_frame: cfg.velocity_frame,
            follow_imu: !cfg.imu_topic.is_empty(),
            earth_terms: cfg.imu_earth_terms,
            sim_gravity: cfg.sim_gravity_mps2,
            timeout_ns: (cfg.timeout_s * 1e9).round() as TimeNs,
            half_window_ns: (cfg.smoothing_window_s * 0.5e9).round() as TimeNs,
            degree: cfg.smoothing_degree as usize,
            origin,
            r0_e: origin.to_ecef(),
            c_e_n0: c_e_n(origin.lat_rad, origin.lon_rad),
            omega_ie_n0: earth::omega_ie_ned(origin.lat_rad),
        };
        Ok(Self { shared: Arc::new(Mutex::new(Core::new(s))) })
    }

    /// A handle for pushing samples and reading the status.
    pub fn handle(&self) -> FollowHandle {
        FollowHandle { shared: self.shared.clone() }
    }

    /// The geodetic origin of the local world frame.
    pub fn origin(&self) -> Geodetic {
        lock(&self.shared).s.origin
    }
}

impl FollowHandle {
    /// Ingest one odometry sample (see the module docs for frames).
    pub fn push_odometry(&self, sample: &OdometrySample) -> Result<Accepted, TruthFault> {
        lock(&self.shared).push_odometry(sample)
    }

    /// Ingest one noiseless IMU sample (used when following the IMU).
    pub fn push_imu(&self, sample: &ImuTruthSample) -> Result<Accepted, TruthFault> {
        lock(&self.shared).push_imu(sample)
    }

    /// Report the stream stale if its newest stamp is older than the timeout
    /// at ROS time `now_ns` (same time base as the stamps). Returns the fault
    /// once per stale episode (the episode ends with the next sample).
    pub fn check_stale(&self, now_ns: i64) -> Option<TruthFault> {
        lock(&self.shared).check_stale(now_ns)
    }

    /// Whether the truth at simulator time `t_ns` is ready (as the simulator sees it).
    pub fn availability(&self, t_ns: TimeNs) -> TruthAvailability {
        to_availability(lock(&self.shared).readiness(t_ns))
    }

    /// ROS stamp \[ns\] of simulator time `t_ns` (follows re-anchoring after
    /// restarts); `None` before the first odometry sample.
    pub fn ros_stamp_ns(&self, t_ns: TimeNs) -> Option<i64> {
        lock(&self.shared).ros_stamp(t_ns)
    }

    /// The geodetic origin of the local world frame (for publishing the
    /// truth odometry in the same world frame the truth came in).
    pub fn origin(&self) -> Geodetic {
        lock(&self.shared).s.origin
    }

    /// Simulator time of a ROS stamp under the current time base.
    pub fn sim_time_ns(&self, stamp_ns: i64) -> Option<TimeNs> {
        lock(&self.shared).to_t(stamp_ns)
    }

    /// The sample rate of the stream that sets the IMU truth: the followed
    /// IMU, or else the odometry \[Hz\] (median of recent spacings). For
    /// `truth.resample_to_imu_rate == false` the adapter sets `imu_rate_hz` to this.
    pub fn truth_rate_hz(&self) -> Option<f64> {
        let c = lock(&self.shared);
        if c.s.follow_imu {
            rate_of(&c.imu_spacings)
        } else {
            rate_of(&c.odom_spacings)
        }
    }

    pub fn status(&self) -> FollowStatus {
        lock(&self.shared).status()
    }

    pub fn counters(&self) -> FollowCounters {
        lock(&self.shared).counters
    }
}

fn to_availability(r: Result<(), NotReady>) -> TruthAvailability {
    match r {
        Ok(()) => TruthAvailability::Ready,
        Err(NotReady::Pending) => TruthAvailability::Pending,
        Err(NotReady::Unavailable) => TruthAvailability::Unavailable,
    }
}

impl TruthSource for FollowTruth {
    /// The truth at `t_ns`; all NaN when it is not [`TruthAvailability::Ready`].
    fn state_at(&mut self, t_ns: TimeNs) -> TruthState {
        let mut c = lock(&self.shared);
        match c.evaluate(t_ns) {
            Ok(s) => {
                c.prune(t_ns);
                s
            }
            Err(_) => nan_state(t_ns),
        }
    }

    fn name(&self) -> &str {
        "topic"
    }

    fn availability(&self, t_ns: TimeNs) -> TruthAvailability {
        to_availability(lock(&self.shared).readiness(t_ns))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poly_fit_is_exact_for_quadratics() {
        let pts: Vec<(f64, Vector3<f64>)> = [-0.03, -0.011, 0.0, 0.007, 0.02, 0.04]
            .iter()
            .map(|&s: &f64| (s, Vector3::new(1.0 + 2.0 * s + 3.0 * s * s, -s, 5.0 * s * s)))
            .collect();
        for deg in 2..=4 {
            let f = poly_fit(&pts, deg, 0.04).unwrap();
            assert!((f.value - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12, "{deg}");
            assert!((f.d1 - Vector3::new(2.0, -1.0, 0.0)).norm() < 1e-9, "{deg}");
            assert!((f.d2 - Vector3::new(6.0, 0.0, 10.0)).norm() < 1e-6, "{deg}");
        }
        // Too few points for the degree: singular, no fit.
        assert!(poly_fit(&pts[..2], 2, 0.04).is_none());
    }

    #[test]
    fn c_e_n_is_a_rotation_with_down_towards_the_centre() {
        let o = Geodetic::from_deg(47.4, 8.5, 500.0);
        let c = c_e_n(o.lat_rad, o.lon_rad);
        assert!((c * c.transpose() - Matrix3::identity()).norm() < 1e-15);
        assert!((c.determinant() - 1.0).abs() < 1e-15);
        // 10 m up along -D moves the geodetic height by 10 m.
        let up = o.to_ecef() - c * Vector3::new(0.0, 0.0, 10.0);
        assert!((Geodetic::from_ecef(&up).h_m - 510.0).abs() < 1e-6);
    }

    #[test]
    fn stamps() {
        assert_eq!(stamp_ns(2, 5), Some(2_000_000_005));
        assert_eq!(stamp_ns(-1, 0), Some(-1_000_000_000));
        assert_eq!(stamp_ns(0, 1_000_000_000), None);
    }
}
