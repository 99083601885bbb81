//! Following a live vehicle (`truth.source = topic`): the truth
//! subscriptions, the follow loop that drives the [`Simulator`] as truth
//! arrives, and the truth stream's `/diagnostics`.
//!
//! ```text
//!  truth.odometry_topic ─► odometry_task ─┐ push_* (FollowHandle)
//!  truth.imu_topic      ─► imu_task ──────┤──────────────► FollowTruth (inside the Simulator)
//!                                         └─ Notify ─► follow_task: sim.poll() ─► sinks (publish, estimator)
//!  /clock or system clock ─► truth_diagnostics_task: check_stale(now), status ─► /diagnostics
//! ```
//!
//! Readers are BEST_EFFORT, KEEP_LAST [`TRUTH_READER_DEPTH`]: they match
//! reliable and best-effort writers (`ros_gz_bridge`, rclpy defaults), and
//! the depth holds 0.4 s of a 250 Hz stream should the node lag.
//!
//! Nothing from bad data is published: every sample goes through the
//! follower's checks ([`crate::sim::follow`]), and the simulator only steps
//! on truth that is `Ready`.

use std::sync::Arc;

use futures::StreamExt;
use ros2_client::{qos::History, Publisher, QosProfile, Subscription};
use tokio::sync::{mpsc, watch, Notify};

use super::clock::RosClock;
use super::convert;
use super::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, Imu, KeyValue, Odometry, Time, VehicleAngularVelocity, VehicleAttitude, VehicleLocalPosition,
};
use super::should_log;
use super::tasks::{apply_config, EventBatch, Sinks, MAX_BATCH_EVENTS};
use crate::config::SimConfig;
use crate::sim::engine::{Poll, Simulator};
use crate::sim::follow::{Accepted, FollowHandle, FollowStatus, Stream, TruthFault};
use crate::sim::px4_truth::{Px4AngularVelocity, Px4Attitude, Px4LocalPosition, Px4Origin, Px4TruthJoiner};

/// History depth of the truth readers.
pub const TRUTH_READER_DEPTH: usize = 100;

/// `name` of the truth stream's `DiagnosticStatus`.
pub const TRUTH_DIAG_NAME: &str = "ins_gps_sim: truth";

/// Period of the truth diagnostics [s of ROS time] (and of wall time while
/// `/clock` has not started).
pub const TRUTH_DIAG_PERIOD_S: f64 = 1.0;

/// How often the diagnostics task looks at the stream [s of wall time]: the
/// latency of a level change.
pub const TRUTH_DIAG_POLL_S: f64 = 0.05;

/// Reader QoS of the truth topics (RELIABLE with `truth.reliable`) and
/// `/clock` (always BEST_EFFORT, which matches any writer).
pub fn truth_reader_qos(reliable: bool) -> QosProfile {
    let q = QosProfile::subscription_default().history(History::KeepLast { depth: TRUTH_READER_DEPTH });
    if reliable {
        q.reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
    } else {
        q.reliability_best_effort()
    }
}

fn log_accepted(stream: Stream, a: Accepted) {
    match a {
        Accepted::First => tracing::info!("{stream}: first sample; following the truth stream"),
        Accepted::AfterGap { gap_ns } => tracing::warn!("{stream}: gap of {:.3} s; no sensor output for the gap", gap_ns as f64 * 1e-9),
        Accepted::Resumed { gap_ns } => tracing::info!("{stream}: resumed after {:.3} s", gap_ns as f64 * 1e-9),
        Accepted::Restarted { t_ns } => {
            tracing::warn!("{stream}: the stream restarted at an earlier time (simulator reset); re-anchored at simulator time {:.3} s", t_ns as f64 * 1e-9)
        }
        Accepted::JumpedForward { gap_ns, t_ns } => tracing::warn!(
            "{stream}: stamps jumped forward by {:.3} s; re-anchored at simulator time {:.3} s",
            gap_ns as f64 * 1e-9,
            t_ns as f64 * 1e-9
        ),
        Accepted::Sample | Accepted::Ignored => {}
    }
}

/// Push the result of one sample: log faults (rate-limited) and notable
/// acceptances, wake the follow loop and the diagnostics.
fn handle_push(stream: Stream, r: Result<Accepted, TruthFault>, faults: &mut u64, wake: &Wakers) {
    match r {
        Ok(a) => {
            log_accepted(stream, a);
            if a != Accepted::Ignored {
                wake.sim.notify_one();
            }
            if !matches!(a, Accepted::Sample | Accepted::Ignored) {
                wake.diag.notify_one();
            }
        }
        Err(f) => {
            *faults += 1;
            if should_log(*faults) {
                tracing::warn!("{f} ({} {stream} samples dropped so far)", *faults);
            }
            wake.diag.notify_one();
        }
    }
}

/// Who to wake after a push.
#[derive(Clone, Default)]
pub struct Wakers {
    /// The follow loop ([`follow_task`]).
    pub sim: Arc<Notify>,
    /// The diagnostics ([`truth_diagnostics_task`]).
    pub diag: Arc<Notify>,
}

/// Read the truth odometry subscription into the follower.
pub async fn odometry_task(sub: Subscription<Odometry>, handle: FollowHandle, wake: Wakers) {
    let (mut faults, mut errors) = (0u64, 0u64);
    let stream = sub.async_stream();
    futures::pin_mut!(stream);
    while let Some(r) = stream.next().await {
        match r {
            Ok((m, _)) => handle_push(Stream::Odometry, handle.push_odometry(&convert::odometry_sample(&m)), &mut faults, &wake),
            Err(e) => {
                errors += 1;
                if should_log(errors) {
                    tracing::warn!("reading the truth odometry failed ({errors} so far): {e:?}");
                }
            }
        }
    }
}

/// Read the noiseless truth IMU subscription into the follower.
pub async fn imu_task(sub: Subscription<Imu>, handle: FollowHandle, wake: Wakers) {
    let (mut faults, mut errors) = (0u64, 0u64);
    let stream = sub.async_stream();
    futures::pin_mut!(stream);
    while let Some(r) = stream.next().await {
        match r {
            Ok((m, _)) => handle_push(Stream::Imu, handle.push_imu(&convert::imu_truth_sample(&m)), &mut faults, &wake),
            Err(e) => {
                errors += 1;
                if should_log(errors) {
                    tracing::warn!("reading the truth IMU failed ({errors} so far): {e:?}");
                }
            }
        }
    }
}

/// PX4 ground-truth topic names under `prefix` (`/fmu/out`): local position,
/// attitude, angular velocity.
pub fn px4_truth_topics(prefix: &str) -> [String; 3] {
    let p = prefix.trim_end_matches('/');
    ["vehicle_local_position_groundtruth", "vehicle_attitude_groundtruth", "vehicle_angular_velocity_groundtruth"].map(|t| format!("{p}/{t}"))
}

/// A PX4 stamp: `timestamp_sample`, or `timestamp` when that is 0 \[µs\].
fn px4_stamp(timestamp: u64, timestamp_sample: u64) -> u64 {
    if timestamp_sample != 0 {
        timestamp_sample
    } else {
        timestamp
    }
}

/// `vehicle_local_position_groundtruth` as the joiner's input.
pub fn px4_local_position(m: &VehicleLocalPosition) -> Px4LocalPosition {
    let origin = (m.xy_global && m.z_global).then_some(Px4Origin { lat_deg: m.ref_lat, lon_deg: m.ref_lon, alt_m: f64::from(m.ref_alt) });
    Px4LocalPosition {
        stamp_us: px4_stamp(m.timestamp, m.timestamp_sample),
        position: nalgebra::Vector3::new(m.x, m.y, m.z).cast(),
        velocity: nalgebra::Vector3::new(m.vx, m.vy, m.vz).cast(),
        origin,
    }
}

/// `vehicle_attitude_groundtruth` as the joiner's input.
pub fn px4_attitude(m: &VehicleAttitude) -> Px4Attitude {
    Px4Attitude { stamp_us: px4_stamp(m.timestamp, m.timestamp_sample), q: m.q.map(f64::from) }
}

/// `vehicle_angular_velocity_groundtruth` as the joiner's input.
pub fn px4_rate(m: &VehicleAngularVelocity) -> Px4AngularVelocity {
    Px4AngularVelocity { stamp_us: px4_stamp(m.timestamp, m.timestamp_sample), xyz: nalgebra::Vector3::new(m.xyz[0], m.xyz[1], m.xyz[2]).cast() }
}

/// Wait for the first `vehicle_local_position_groundtruth` with a usable
/// global reference and return its origin (the node builds the follower
/// with it). Logs every 5 s while waiting.
pub async fn px4_first_origin(sub: &Subscription<VehicleLocalPosition>, topic: &str) -> Px4Origin {
    let mut waited = 0u32;
    loop {
        match tokio::time::timeout(std::time::Duration::from_secs(5), sub.async_take()).await {
            Ok(Ok((m, _))) => {
                if let Some(o) = px4_local_position(&m).origin.filter(Px4Origin::is_usable) {
                    return o;
                }
            }
            Ok(Err(e)) => tracing::warn!("reading {topic} failed: {e:?}"),
            Err(_) => {
                waited += 5;
                tracing::info!("truth.source = px4: waiting for {topic} with a global reference ({waited} s so far)");
            }
        }
    }
}

/// Read PX4's ground-truth topics, join them into odometry samples
/// ([`Px4TruthJoiner`]) and push those into the follower. A change of the
/// messages' origin (`ref_lat/ref_lon/ref_alt`) by more than 1 m from the
/// one the follower uses is logged (the truth stays in the original frame).
pub async fn px4_truth_task(
    pos: Subscription<VehicleLocalPosition>,
    att: Subscription<VehicleAttitude>,
    rate: Subscription<VehicleAngularVelocity>,
    origin: Px4Origin,
    handle: FollowHandle,
    wake: Wakers,
) {
    let mut j = Px4TruthJoiner::new();
    let (mut faults, mut errors, mut moved) = (0u64, 0u64, 0u64);
    let (ps, as_, rs) = (pos.async_stream(), att.async_stream(), rate.async_stream());
    futures::pin_mut!(ps, as_, rs);
    let mut unpaired_seen = 0u64;
    loop {
        let out = tokio::select! {
            Some(r) = ps.next() => match r {
                Ok((m, _)) => {
                    let p = px4_local_position(&m);
                    if let Some(o) = p.origin {
                        if o.distance_m(&origin) > 1.0 {
                            moved += 1;
                            if should_log(moved) {
                                tracing::warn!("PX4's local origin moved to {:.7}, {:.7}, {:.2} m (follower uses {:.7}, {:.7}, {:.2} m; restart the node to take it)", o.lat_deg, o.lon_deg, o.alt_m, origin.lat_deg, origin.lon_deg, origin.alt_m);
                            }
                        }
                    }
                    j.push_position(p)
                }
                Err(e) => { errors += 1; if should_log(errors) { tracing::warn!("reading the PX4 truth position failed ({errors} so far): {e:?}"); } Vec::new() }
            },
            Some(r) = as_.next() => match r {
                Ok((m, _)) => j.push_attitude(px4_attitude(&m)),
                Err(e) => { errors += 1; if should_log(errors) { tracing::warn!("reading the PX4 truth attitude failed ({errors} so far): {e:?}"); } Vec::new() }
            },
            Some(r) = rs.next() => {
                if let Ok((m, _)) = r { j.push_rate(px4_rate(&m)); }
                Vec::new()
            },
            else => return,
        };
        for o in out {
            handle_push(Stream::Odometry, handle.push_odometry(&o), &mut faults, &wake);
        }
        let c = j.counters();
        if c.unpaired + c.bad_stamp + c.out_of_order > unpaired_seen {
            unpaired_seen = c.unpaired + c.bad_stamp + c.out_of_order;
            if should_log(unpaired_seen) {
                tracing::warn!(
                    "PX4 truth: {} positions without an attitude around them, {} bad stamps, {} out of order ({} joined)",
                    c.unpaired, c.bad_stamp, c.out_of_order, c.joined
                );
            }
        }
    }
}

/// The IMU rate to run at with `truth.resample_to_imu_rate == false`: the
/// truth stream's rate rounded to 0.1 Hz, once known and when it differs
/// from `current` by more than 1 %.
pub fn truth_rate_to_apply(resample: bool, truth_rate_hz: Option<f64>, current_hz: f64) -> Option<f64> {
    if resample {
        return None;
    }
    let r = (truth_rate_hz? * 10.0).round() / 10.0;
    (r.is_finite() && r > 0.0 && (r - current_hz).abs() > 0.01 * current_hz).then_some(r)
}

/// Apply the configuration in `cfg_rx`, with the truth stream's rate as the
/// IMU rate when not resampling.
fn apply_follow_config(sim: &mut Simulator, cfg_rx: &mut watch::Receiver<SimConfig>, handle: &FollowHandle) {
    apply_config(sim, cfg_rx);
    follow_truth_rate(sim, handle);
}

fn follow_truth_rate(sim: &mut Simulator, handle: &FollowHandle) {
    let c = sim.config();
    if let Some(r) = truth_rate_to_apply(c.truth.resample_to_imu_rate, handle.truth_rate_hz(), c.imu_rate_hz) {
        let mut next = c.clone();
        next.imu_rate_hz = r;
        match sim.set_config(next) {
            Ok(()) => tracing::info!("truth.resample_to_imu_rate = false: IMU at the truth rate, {r} Hz"),
            Err(e) => tracing::warn!("cannot run the IMU at the truth rate {r} Hz: {e}"),
        }
    }
}

/// The follow loop: step the simulator as far as the truth allows, hand every
/// event to the sinks, then wait for more truth (or a configuration change).
/// Ends when every sink is closed.
pub async fn follow_task(mut sim: Simulator, mut cfg_rx: watch::Receiver<SimConfig>, handle: FollowHandle, wake: Arc<Notify>, mut sinks: Sinks) {
    let mut cfg_open = true;
    let mut since_yield = 0u32;
    // Events ready now go out as one batch (one channel message per sink),
    // sent when the truth runs out (Pending) or the batch is full.
    let mut events = EventBatch::new();
    loop {
        if cfg_open && cfg_rx.has_changed().unwrap_or(false) {
            apply_follow_config(&mut sim, &mut cfg_rx, &handle);
        }
        let polled = sim.poll();
        let flush = !events.is_empty() && (events.len() >= MAX_BATCH_EVENTS || matches!(polled, Poll::Pending { .. }));
        if flush && !sinks.send_batch(std::mem::take(&mut events)).await {
            return;
        }
        match polled {
            Poll::Event(Ok(ev)) => {
                since_yield = 0;
                events.push(ev);
            }
            // Truth that failed the engine's finiteness check: dropped and counted.
            Poll::Event(Err(e)) => {
                let n = sim.counters().rejected_non_finite;
                if should_log(n) {
                    tracing::warn!("{e} ({n} dropped so far)");
                }
            }
            Poll::Skipped { .. } => {
                // A long gap is skipped slot by slot: let the other tasks run.
                since_yield += 1;
                if since_yield >= 1024 {
                    since_yield = 0;
                    tokio::task::yield_now().await;
                }
            }
            Poll::Pending { .. } => {
                follow_truth_rate(&mut sim, &handle);
                if cfg_open {
                    tokio::select! {
                        _ = wake.notified() => {}
                        changed = cfg_rx.changed() => match changed {
                            Ok(()) => apply_follow_config(&mut sim, &mut cfg_rx, &handle),
                            Err(_) => cfg_open = false,
                        },
                    }
                } else {
                    wake.notified().await;
                }
            }
        }
    }
}

/// What the truth diagnostics need besides the follower's status.
#[derive(Debug, Clone)]
pub struct TruthDiagContext {
    pub odometry_topic: String,
    pub imu_topic: String,
    pub hardware_id: String,
    pub timeout_ns: i64,
    pub use_sim_time: bool,
}

/// Memory of the diagnostics between updates.
#[derive(Debug, Clone, Default)]
pub struct TruthDiagState {
    /// Rejected-sample count at the last update.
    pub rejected_seen: u64,
    /// ROS time of the last new rejection [ns].
    pub last_fault_at_ns: Option<i64>,
    /// The fault of the current stale episode.
    pub stale_fault: Option<TruthFault>,
}

impl TruthDiagState {
    /// Take in a status snapshot at ROS time `now_ns` (`None` before the
    /// first `/clock`): note new rejections.
    pub fn observe(&mut self, s: &FollowStatus, now_ns: Option<i64>) {
        let rejected = s.counters.rejected();
        if rejected > self.rejected_seen {
            self.rejected_seen = rejected;
            // Without a ROS time yet, the fault counts as now once there is one.
            self.last_fault_at_ns = Some(now_ns.unwrap_or(i64::MIN));
        }
        if !s.stale {
            self.stale_fault = None;
        }
    }
}

fn age_s(now_ns: Option<i64>, newest_ns: Option<i64>) -> String {
    match (now_ns, newest_ns) {
        (Some(n), Some(t)) => format!("{:.3}", (i128::from(n) - i128::from(t)) as f64 * 1e-9),
        _ => "nan".into(),
    }
}

fn rate(r: Option<f64>) -> String {
    r.map_or_else(|| "nan".into(), |r| format!("{r:.1}"))
}

/// The truth stream's `DiagnosticStatus` at ROS time `now_ns`:
/// - ERROR before any odometry was accepted ("waiting for truth on <topic>");
/// - WARN while the stream is stale, or when a sample was rejected within
///   the last `truth.timeout_s` (the message is the fault);
/// - OK otherwise.
pub fn truth_status(s: &FollowStatus, st: &TruthDiagState, now_ns: Option<i64>, ctx: &TruthDiagContext) -> DiagnosticStatus {
    let recent_fault = match (st.last_fault_at_ns, now_ns) {
        (Some(_), None) => true,
        (Some(at), Some(now)) => at == i64::MIN || i128::from(now) - i128::from(at) <= i128::from(ctx.timeout_ns),
        (None, _) => false,
    };
    let newest_fault = s.last_fault.filter(|f| !matches!(f, TruthFault::Stale { .. }));
    let (level, message) = if !s.started {
        let mut m = format!("waiting for truth on {}", ctx.odometry_topic);
        if recent_fault {
            if let Some(f) = newest_fault {
                m.push_str(&format!("; {f}"));
            }
        }
        (DiagnosticStatus::ERROR, m)
    } else if s.stale {
        let m = match st.stale_fault.or(s.last_fault.filter(|f| matches!(f, TruthFault::Stale { .. }))) {
            Some(f) => f.to_string(),
            None => format!("truth on {} stale", ctx.odometry_topic),
        };
        (DiagnosticStatus::WARN, m)
    } else if recent_fault && newest_fault.is_some() {
        (DiagnosticStatus::WARN, newest_fault.map(|f| f.to_string()).unwrap_or_default())
    } else {
        let at = |r: Option<f64>| r.map_or_else(String::new, |r| format!(" at {r:.1} Hz"));
        let imu = if ctx.imu_topic.is_empty() { String::new() } else { format!(", IMU {}{}", ctx.imu_topic, at(s.imu_rate_hz)) };
        (DiagnosticStatus::OK, format!("following truth on {}{}{imu}", ctx.odometry_topic, at(s.odometry_rate_hz)))
    };
    let c = &s.counters;
    let kv = |k: &str, v: String| KeyValue { key: k.into(), value: v };
    let values = vec![
        kv("odometry_topic", ctx.odometry_topic.clone()),
        kv("imu_topic", ctx.imu_topic.clone()),
        kv("odometry_received", c.odometry_accepted.to_string()),
        kv("imu_received", c.imu_accepted.to_string()),
        kv("rejected_non_finite", c.non_finite.to_string()),
        kv("rejected_bad_quaternion", c.bad_quaternion.to_string()),
        kv("rejected_out_of_range", c.out_of_range.to_string()),
        kv("time_reversals", c.time_reversals.to_string()),
        kv("duplicate_stamps", c.duplicate_stamps.to_string()),
        kv("gaps", c.gaps.to_string()),
        kv("stale_episodes", c.stale_episodes.to_string()),
        kv("restarts", c.restarts.to_string()),
        kv("forward_jumps", c.forward_jumps.to_string()),
        kv("imu_ignored", c.imu_ignored.to_string()),
        kv("overflow_dropped", c.overflow_dropped.to_string()),
        kv("stale", s.stale.to_string()),
        kv("age_s", age_s(now_ns, s.newest_odometry_stamp_ns)),
        kv("imu_age_s", age_s(now_ns, s.newest_imu_stamp_ns)),
        kv("odometry_rate_hz", rate(s.odometry_rate_hz)),
        kv("imu_rate_hz", rate(s.imu_rate_hz)),
        kv("delay_s", format!("{:.3}", s.delay_ns as f64 * 1e-9)),
        kv("use_sim_time", ctx.use_sim_time.to_string()),
    ];
    DiagnosticStatus { level, name: TRUTH_DIAG_NAME.into(), message, hardware_id: ctx.hardware_id.clone(), values }
}

/// When the next periodic publication is due.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DiagSchedule {
    /// ROS time of the next one [ns] (once there is a ROS time).
    pub next_ros_ns: Option<i64>,
}

impl DiagSchedule {
    /// Whether to publish now: at a level change, or one period of ROS time
    /// after the last publication. Without a ROS time (no `/clock` yet)
    /// `wall_due` decides (one period of wall time).
    pub fn due(&mut self, level_changed: bool, now_ns: Option<i64>, wall_due: bool, period_ns: i64) -> bool {
        let due = level_changed
            || match (now_ns, self.next_ros_ns) {
                (Some(now), Some(next)) => now >= next,
                (Some(_), None) => true,
                (None, _) => wall_due,
            };
        if due {
            // A clock that went backwards (simulator reset) restarts the period.
            self.next_ros_ns = now_ns.map(|n| n.saturating_add(period_ns));
        } else if let (Some(now), Some(next)) = (now_ns, self.next_ros_ns) {
            if next - now > period_ns {
                self.next_ros_ns = Some(now.saturating_add(period_ns));
            }
        }
        due
    }
}

/// Publish the truth stream's diagnostics on `/diagnostics` (a separate
/// `DiagnosticArray` with one status), check the stream for staleness at ROS
/// time (`/clock` with `use_sim_time`), and log stale episodes. Ends when
/// `stop` is closed.
pub async fn truth_diagnostics_task(
    handle: FollowHandle,
    clock: RosClock,
    publisher: Publisher<DiagnosticArray>,
    ctx: TruthDiagContext,
    wake: Arc<Notify>,
    mut stop: mpsc::Receiver<()>,
) -> u64 {
    let period_ns = (TRUTH_DIAG_PERIOD_S * 1e9) as i64;
    let mut tick = tokio::time::interval(std::time::Duration::from_secs_f64(TRUTH_DIAG_POLL_S));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut st = TruthDiagState::default();
    let mut sched = DiagSchedule::default();
    let mut last_level: Option<u8> = None;
    let mut last_wall = tokio::time::Instant::now();
    let (mut published, mut failed) = (0u64, 0u64);
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = wake.notified() => {}
            _ = stop.recv() => return published,
        }
        let now = clock.now_ns();
        if let Some(n) = now {
            if let Some(f) = handle.check_stale(n) {
                tracing::warn!("{f}");
                st.stale_fault = Some(f);
            }
        }
        let s = handle.status();
        st.observe(&s, now);
        let status = truth_status(&s, &st, now, &ctx);
        let changed = last_level != Some(status.level);
        let wall_due = last_wall.elapsed().as_secs_f64() >= TRUTH_DIAG_PERIOD_S;
        if !sched.due(changed, now, wall_due, period_ns) {
            continue;
        }
        if changed && last_level.is_some() {
            match status.level {
                DiagnosticStatus::OK => tracing::info!("truth: {}", status.message),
                _ => tracing::warn!("truth: {}", status.message),
            }
        }
        last_level = Some(status.level);
        last_wall = tokio::time::Instant::now();
        let m = DiagnosticArray { header: Header { stamp: Time::from_nanos(now.unwrap_or(0)), frame_id: String::new() }, status: vec![status] };
        match publisher.async_publish(m).await {
            Ok(()) => published += 1,
            Err(e) => {
                failed += 1;
                if should_log(failed) {
                    tracing::warn!("publishing the truth diagnostics failed ({failed} so far): {e}");
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TruthConfig;
    use crate::sim::follow::{FollowTruth, OdometrySample};
    use nalgebra::{Quaternion, Vector3};

    fn ctx() -> TruthDiagContext {
        TruthDiagContext {
            odometry_topic: "/model/x500_0/odometry".into(),
            imu_topic: String::new(),
            hardware_id: "ins_gps_sim /ins_gps_sim".into(),
            timeout_ns: 200_000_000,
            use_sim_time: true,
        }
    }

    fn odom(stamp_ns: i64, x: f64) -> OdometrySample {
        OdometrySample {
            stamp_ns,
            position: Vector3::new(x, 0.0, 10.0),
            orientation: Quaternion::new(1.0, 0.0, 0.0, 0.0),
            linear_velocity: Vector3::new(1.0, 0.0, 0.0),
            angular_velocity: Vector3::zeros(),
        }
    }

    fn value<'a>(d: &'a DiagnosticStatus, k: &str) -> &'a str {
        &d.values.iter().find(|kv| kv.key == k).unwrap_or_else(|| panic!("no key {k}")).value
    }

    #[test]
    fn levels_follow_the_stream() {
        let f = FollowTruth::new(&TruthConfig::default()).unwrap();
        let h = f.handle();
        let c = ctx();
        let mut st = TruthDiagState::default();
        let t0 = 50_000_000_000;

        // Nothing yet: ERROR, waiting.
        let s = h.status();
        st.observe(&s, Some(t0));
        let d = truth_status(&s, &st, Some(t0), &c);
        assert_eq!(d.level, DiagnosticStatus::ERROR);
        assert_eq!(d.message, "waiting for truth on /model/x500_0/odometry");
        assert_eq!(d.name, TRUTH_DIAG_NAME);
        assert_eq!(d.hardware_id, c.hardware_id);
        for k in ["odometry_topic", "imu_topic", "odometry_received", "imu_received", "rejected_non_finite", "time_reversals", "gaps", "restarts", "stale", "age_s"] {
            value(&d, k);
        }
        assert_eq!(value(&d, "age_s"), "nan");

        // 50 Hz samples: OK.
        for k in 0..10 {
            h.push_odometry(&odom(t0 + k * 20_000_000, k as f64 * 0.02)).unwrap();
        }
        let now = t0 + 9 * 20_000_000 + 5_000_000;
        let s = h.status();
        st.observe(&s, Some(now));
        let d = truth_status(&s, &st, Some(now), &c);
        assert_eq!(d.level, DiagnosticStatus::OK, "{}", d.message);
        assert_eq!(value(&d, "odometry_received"), "10");
        assert_eq!(value(&d, "age_s"), "0.005");
        assert_eq!(value(&d, "stale"), "false");

        // A NaN sample: WARN naming the fault, for timeout_s of ROS time.
        let mut bad = odom(t0 + 200_000_000, 0.2);
        bad.position.y = f64::NAN;
        assert!(h.push_odometry(&bad).is_err());
        let s = h.status();
        st.observe(&s, Some(now));
        let d = truth_status(&s, &st, Some(now), &c);
        assert_eq!(d.level, DiagnosticStatus::WARN);
        assert!(d.message.contains("non-finite"), "{}", d.message);
        assert_eq!(value(&d, "rejected_non_finite"), "1");
        // Good samples keep coming; the fault ages out after timeout_s.
        for k in 10..30 {
            h.push_odometry(&odom(t0 + k * 20_000_000, k as f64 * 0.02)).unwrap();
        }
        let later = now + 150_000_000;
        let s = h.status();
        st.observe(&s, Some(later));
        assert_eq!(truth_status(&s, &st, Some(later), &c).level, DiagnosticStatus::WARN, "fault counted from when it was seen");
        let later = t0 + 29 * 20_000_000 + 1_000_000;
        assert!(later - now > c.timeout_ns);
        let d = truth_status(&s, &st, Some(later), &c);
        assert_eq!(d.level, DiagnosticStatus::OK, "{}", d.message);

        // Time reversal: WARN, counted.
        assert!(h.push_odometry(&odom(t0, 0.0)).is_err());
        let s = h.status();
        st.observe(&s, Some(later));
        let d = truth_status(&s, &st, Some(later), &c);
        assert_eq!(d.level, DiagnosticStatus::WARN);
        assert!(d.message.contains("backwards"), "{}", d.message);
        assert_eq!(value(&d, "time_reversals"), "1");

        // Stale: no sample for more than timeout_s of ROS time.
        let stale_now = t0 + 29 * 20_000_000 + 500_000_000;
        let f = h.check_stale(stale_now).expect("stale");
        st.stale_fault = Some(f);
        let s = h.status();
        st.observe(&s, Some(stale_now));
        let d = truth_status(&s, &st, Some(stale_now), &c);
        assert_eq!(d.level, DiagnosticStatus::WARN);
        assert!(d.message.contains("stale"), "{}", d.message);
        assert_eq!(value(&d, "stale"), "true");
        assert_eq!(value(&d, "age_s"), "0.500");
    }

    #[test]
    fn schedule_publishes_on_change_and_once_per_period() {
        let p = 1_000_000_000;
        let mut s = DiagSchedule::default();
        // No ROS time yet: wall time decides, a change always publishes.
        assert!(s.due(true, None, false, p));
        assert!(!s.due(false, None, false, p));
        assert!(s.due(false, None, true, p));
        // ROS time: once per period of it.
        assert!(s.due(false, Some(10 * p), false, p));
        assert!(!s.due(false, Some(10 * p + p / 2), true, p));
        assert!(s.due(true, Some(10 * p + p / 2), false, p));
        assert!(!s.due(false, Some(11 * p), false, p));
        assert!(s.due(false, Some(11 * p + p / 2), false, p));
        // Paused clock: nothing more.
        assert!(!s.due(false, Some(11 * p + p / 2), true, p));
        // Clock reset backwards: the period restarts from the new time.
        assert!(!s.due(false, Some(p), false, p));
        assert!(s.due(false, Some(2 * p), false, p));
    }

    #[test]
    fn px4_messages_convert_to_the_joiner_inputs() {
        let m = VehicleLocalPosition {
            timestamp: 2_000,
            timestamp_sample: 1_500,
            x: 1.0,
            y: -2.0,
            z: -3.5,
            vx: 0.5,
            vy: 0.25,
            vz: -1.0,
            xy_global: true,
            z_global: true,
            ref_lat: 45.467116,
            ref_lon: -73.757837,
            ref_alt: 32.34,
            ..Default::default()
        };
        let p = px4_local_position(&m);
        assert_eq!(p.stamp_us, 1_500);
        assert_eq!(p.position, nalgebra::Vector3::new(1.0, -2.0, -3.5));
        assert_eq!(p.velocity, nalgebra::Vector3::new(0.5, 0.25, -1.0));
        let o = p.origin.unwrap();
        assert_eq!((o.lat_deg, o.lon_deg), (45.467116, -73.757837));
        assert!((o.alt_m - 32.34).abs() < 1e-5);
        // No global reference: no origin; no timestamp_sample: timestamp.
        let p = px4_local_position(&VehicleLocalPosition { xy_global: false, timestamp_sample: 0, ..m });
        assert_eq!((p.origin, p.stamp_us), (None, 2_000));
        let a = px4_attitude(&VehicleAttitude { timestamp: 9, timestamp_sample: 7, q: [0.5, 0.5, -0.5, 0.5], ..Default::default() });
        assert_eq!((a.stamp_us, a.q), (7, [0.5, 0.5, -0.5, 0.5]));
        let r = px4_rate(&VehicleAngularVelocity { timestamp: 9, timestamp_sample: 0, xyz: [0.1, 0.2, 0.3], ..Default::default() });
        assert_eq!(r.stamp_us, 9);
        assert!((r.xyz - nalgebra::Vector3::new(0.1, 0.2, 0.3)).norm() < 1e-6);
        assert_eq!(px4_truth_topics("/px4_1/fmu/out/")[1], "/px4_1/fmu/out/vehicle_attitude_groundtruth");
    }

    #[test]
    fn truth_rate_is_applied_only_without_resampling() {
        assert_eq!(truth_rate_to_apply(true, Some(50.0), 250.0), None);
        assert_eq!(truth_rate_to_apply(false, None, 250.0), None);
        assert_eq!(truth_rate_to_apply(false, Some(49.996), 250.0), Some(50.0));
        assert_eq!(truth_rate_to_apply(false, Some(250.3), 250.0), None);
    }
}
