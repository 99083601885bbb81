//! The node's tasks.
//!
//! ```text
//!  parameter set-action ──watch<SimConfig>──► simulation task ──mpsc<EventBatch>──► publish task ──► DDS
//!                                             (owns Simulator,  └─mpsc<EventBatch>──► estimator task ──► DDS
//!                                              its RNG, pacing)
//! ```
//!
//! - The **simulation task** owns the [`Simulator`] (and so its RNG): it
//!   paces events against a monotonic clock with absolute deadlines
//!   (`start + scenario time`, so the rate never drifts), applies a new
//!   configuration before the next sample whenever the watch channel has one,
//!   and hands the events to its sinks in batches: it wakes at most once per
//!   `publish_batch_ms` and sends every event due by then as one channel
//!   message per sink (wake-ups and thread hand-offs, not the computation,
//!   are the node's main CPU cost at 1 kHz). A full sink applies
//!   back-pressure; a late task catches up in batches of at most
//!   [`MAX_BATCH_EVENTS`].
//! - The **publish task** turns events into ROS messages ([`super::convert`])
//!   and publishes them.
//! - The **estimator task** ([`estimator_task`]) is another bounded sink of
//!   the same events ([`Sinks::add`]): it runs the onboard INS and publishes
//!   `ins/odometry`, `/fmu/in/vehicle_visual_odometry`, `ins/status` and
//!   `/diagnostics`.

use std::time::Duration;

use ros2_client::Publisher;
use tokio::sync::{mpsc, watch};
use tokio::time::Instant;

use super::clock::SimTimePacing;
use super::convert::{self, StampClock};
use super::ins_out;
use super::msgs::{DiagnosticArray, Imu, InsStatus as InsStatusMsg, NavSatFix, Odometry, TwistWithCovarianceStamped, VehicleOdometry};
use crate::ins::{align, Ins, InsConfig};
use crate::config::SimConfig;
use crate::earth::Geodetic;
use crate::sim::engine::{SimEvent, Simulator};
use crate::types::TimeNs;

/// Capacity of each event channel, in batches (a batch holds at most
/// [`MAX_BATCH_EVENTS`] events; with the default 4 ms batches at 1 kHz this
/// is about 0.5 s of IMU samples).
pub const EVENT_CHANNEL_CAPACITY: usize = 128;

/// Most events in one batch: a task that fell behind catches up in batches
/// of this size, so one hand-off never holds more than this.
pub const MAX_BATCH_EVENTS: usize = 64;

/// Events handed to the sinks at one wake-up of the simulation task, in
/// scenario-time order.
pub type EventBatch = Vec<SimEvent>;

/// Rate of `truth/odometry` [Hz] (at most the IMU rate): the truth of the
/// IMU samples that fall on this grid of scenario time. Ground-truth odometry
/// in Gazebo-based setups is commonly 50 Hz; publishing it at the IMU rate
/// would double the node's message load at 1 kHz.
pub const TRUTH_RATE_HZ: f64 = 50.0;

/// Pacing of a built-in scenario: scenario time `t` is due at `start + t`
/// on the monotonic clock, or, with `use_sim_time`, when `/clock` reaches
/// its first value + `t` ([`SimTimePacing`]).
#[derive(Debug, Clone)]
pub struct Pacer {
    pub start: Instant,
    pub sim: Option<SimTimePacing>,
}

impl Pacer {
    /// Monotonic pacing from `start`.
    pub fn wall(start: Instant) -> Pacer {
        Pacer { start, sim: None }
    }

    /// Deadline of `t_ns` on the monotonic clock (wall pacing only).
    pub fn deadline(&self, t_ns: TimeNs) -> Instant {
        self.start + Duration::from_nanos(t_ns)
    }

    /// Whether scenario time `t_ns` is due at the wall instant `now` (wall
    /// pacing) or now on `/clock` (sim time).
    pub fn is_due_at(&self, t_ns: TimeNs, now: Instant) -> bool {
        match &self.sim {
            Some(s) => s.is_due(t_ns),
            None => self.deadline(t_ns) <= now,
        }
    }

    /// Whether the wake-up for `t_ns` has come: `t_ns` is due on `/clock`
    /// (sim time), or the wall clock has reached `wall_wake` (its deadline,
    /// or later when batching wake-ups). [`Pacer::wait_for`] waits for it.
    pub fn ready(&self, t_ns: TimeNs, wall_wake: Instant) -> bool {
        match &self.sim {
            Some(s) => s.is_due(t_ns),
            None => wall_wake <= Instant::now(),
        }
    }

    /// Wait until `t_ns` is due on `/clock` (sim time), or on the wall clock
    /// until `wall_wake` (its deadline, or later when batching wake-ups).
    pub async fn wait_for(&mut self, t_ns: TimeNs, wall_wake: Instant) {
        match &mut self.sim {
            Some(s) => s.wait_until(t_ns).await,
            None => tokio::time::sleep_until(wall_wake).await,
        }
    }

    /// Scenario time elapsed on the pacing clock [us].
    pub fn elapsed_us(&self) -> u64 {
        match &self.sim {
            Some(s) => s.elapsed_ns() / 1000,
            None => self.start.elapsed().as_micros() as u64,
        }
    }
}

/// Where the simulation task sends its events, in batches.
#[derive(Default)]
pub struct Sinks {
    senders: Vec<mpsc::Sender<EventBatch>>,
}

impl Sinks {
    /// A new bounded sink (`capacity` batches); the receiver gets every
    /// event from now on.
    pub fn add(&mut self, capacity: usize) -> mpsc::Receiver<EventBatch> {
        let (tx, rx) = mpsc::channel(capacity);
        self.senders.push(tx);
        rx
    }

    /// Send one batch to every sink (waiting while one is full): one channel
    /// message per sink, the last sink gets the batch itself (no copy).
    /// Sinks whose receiver is gone are dropped; `false` when none is left.
    pub async fn send_batch(&mut self, batch: EventBatch) -> bool {
        let mut closed = Vec::new();
        let n = self.senders.len();
        let mut batch = Some(batch);
        for (i, s) in self.senders.iter().enumerate() {
            let b = if i + 1 == n { batch.take() } else { batch.clone() };
            if s.send(b.unwrap_or_default()).await.is_err() {
                closed.push(i);
            }
        }
        for i in closed.into_iter().rev() {
            self.senders.remove(i);
        }
        !self.senders.is_empty()
    }
}

/// Wake-up period of the simulation task from `publish_batch_ms` (`None` =
/// one wake-up per event).
fn batch_period(cfg: &SimConfig) -> Option<Duration> {
    let ms = cfg.publish_batch_ms;
    (ms.is_finite() && ms > 0.0).then(|| Duration::from_secs_f64(ms * 1e-3))
}

/// Run the simulation until every sink is closed. Never returns an error: a
/// configuration the engine refuses is logged and the previous one stays.
///
/// Pacing: the task wakes at `max(deadline of the next event, previous
/// wake-up + publish_batch_ms)` and then emits every event that is due
/// (deadline <= now) as one batch. So no event leaves before its scenario
/// time, each leaves at most `publish_batch_ms` (plus timer slack) after it,
/// stamps stay exact (they are scenario times), and at 1 kHz with 4 ms
/// batches the node wakes 250 times a second instead of 1000. With
/// `publish_batch_ms = 0` every event is its own wake-up.
pub async fn simulation_task(mut sim: Simulator, mut cfg_rx: watch::Receiver<SimConfig>, mut pacer: Pacer, mut sinks: Sinks) {
    let mut cfg_open = true;
    let mut batch = batch_period(&cfg_rx.borrow());
    let mut earliest_wake = pacer.start;
    loop {
        if cfg_open && cfg_rx.has_changed().unwrap_or(false) {
            batch = apply_config(&mut sim, &mut cfg_rx);
        }
        let t = sim.peek_next_time();
        // Wall pacing: the deadline, or later to batch; sim time: when /clock reaches t.
        let wake = pacer.deadline(t).max(earliest_wake);
        if !pacer.ready(t, wake) {
            if cfg_open {
                tokio::select! {
                    _ = pacer.wait_for(t, wake) => {}
                    changed = cfg_rx.changed() => {
                        // `changed()` marks the value seen: apply it now, then
                        // re-plan (a new rate may move the next event).
                        match changed {
                            Ok(()) => batch = apply_config(&mut sim, &mut cfg_rx),
                            Err(_) => cfg_open = false,
                        }
                        continue;
                    }
                }
            } else {
                pacer.wait_for(t, wake).await;
            }
        }
        let now = Instant::now();
        // On the wake-up grid (not `now + period`), so timer slack does not
        // accumulate.
        earliest_wake = batch.map_or(wake, |p| wake + p);
        let mut events = EventBatch::with_capacity(8);
        // At least one event per wake-up (the one that was due), then all
        // others that are due, up to the batch limit.
        loop {
            match sim.step() {
                Ok(ev) => events.push(ev),
                // A non-finite truth or sample is dropped by the engine,
                // counted, and never published.
                Err(e) => {
                    let n = sim.counters().rejected_non_finite;
                    if super::should_log(n) {
                        tracing::warn!("{e} ({n} dropped so far)");
                    }
                }
            }
            if events.len() >= MAX_BATCH_EVENTS || !pacer.is_due_at(sim.peek_next_time(), now) {
                break;
            }
        }
        if !events.is_empty() && !sinks.send_batch(events).await {
            return;
        }
    }
}

/// Apply the newest configuration; returns the wake-up period it asks for.
pub(crate) fn apply_config(sim: &mut Simulator, cfg_rx: &mut watch::Receiver<SimConfig>) -> Option<Duration> {
    let cfg = cfg_rx.borrow_and_update().clone();
    let batch = batch_period(&cfg);
    if let Err(e) = sim.set_config(cfg) {
        tracing::error!("simulation refused the new configuration, keeping the previous one: {e}");
    }
    batch
}

/// The node's publishers.
pub struct Publishers {
    pub imu: Publisher<Imu>,
    pub fix: Publisher<NavSatFix>,
    pub vel: Publisher<TwistWithCovarianceStamped>,
    pub truth: Publisher<Odometry>,
}

/// Counts of what the publish task sent, for the shutdown log.
#[derive(Debug, Default, Clone, Copy)]
pub struct PublishStats {
    pub imu: u64,
    pub fix: u64,
    pub no_fix: u64,
    pub vel: u64,
    pub truth: u64,
    pub failed: u64,
}

/// What the publish task needs from the configuration, refreshed on change.
struct View {
    gyro_var: nalgebra::Vector3<f64>,
    accel_var: nalgebra::Vector3<f64>,
    frames: crate::config::FrameIds,
}

impl View {
    fn new(cfg: &SimConfig) -> View {
        let (gyro_var, accel_var) = convert::imu_variances(&cfg.imu);
        View { gyro_var, accel_var, frames: cfg.frames.clone() }
    }
}

async fn publish<M: serde::Serialize>(p: &Publisher<M>, m: M, what: &str, failed: &mut u64) -> bool {
    match p.async_publish(m).await {
        Ok(()) => true,
        Err(e) => {
            *failed += 1;
            // Rate-limit: the first few, then every 1000th.
            if super::should_log(*failed) {
                tracing::warn!("publishing {what} failed ({} failures so far): {e}", *failed);
            }
            false
        }
    }
}

/// Publish every event until the simulation task ends.
pub async fn publish_task(
    mut rx: mpsc::Receiver<EventBatch>,
    pubs: Publishers,
    mut cfg_rx: watch::Receiver<SimConfig>,
    clock: StampClock,
) -> PublishStats {
    let mut stats = PublishStats::default();
    let mut view = View::new(&cfg_rx.borrow_and_update());
    // The world (map) frame origin: the first truth position.
    let mut origin: Option<Geodetic> = None;
    let truth_period_ns = (1e9 / TRUTH_RATE_HZ).round() as TimeNs;
    let mut next_truth_ns: TimeNs = 0;
    while let Some(batch) = rx.recv().await {
        if cfg_rx.has_changed().unwrap_or(false) {
            view = View::new(&cfg_rx.borrow_and_update());
        }
        for ev in batch {
            match ev {
                SimEvent::Imu { truth, sample } => {
                    let stamp = clock.stamp(sample.t_ns);
                    let m = convert::imu_msg(&sample, &view.gyro_var, &view.accel_var, &view.frames.imu, stamp);
                    if publish(&pubs.imu, m, "imu/data", &mut stats.failed).await {
                        stats.imu += 1;
                    }
                    let o = *origin.get_or_insert(truth.pos);
                    if truth.t_ns >= next_truth_ns {
                        // Next slot on the absolute grid after this sample.
                        next_truth_ns = (truth.t_ns / truth_period_ns + 1) * truth_period_ns;
                        let m = convert::truth_odometry(&truth, &o, &view.frames.world, &view.frames.base, clock.stamp(truth.t_ns));
                        if publish(&pubs.truth, m, "truth/odometry", &mut stats.failed).await {
                            stats.truth += 1;
                        }
                    }
                }
                SimEvent::Gps { truth, fix } => {
                    origin.get_or_insert(truth.pos);
                    let stamp = clock.stamp(fix.t_ns);
                    let m = convert::navsat_fix(&fix, &view.frames.gps, stamp);
                    let has_fix = m.status.status >= 0;
                    if publish(&pubs.fix, m, "gps/fix", &mut stats.failed).await {
                        if has_fix {
                            stats.fix += 1;
                        } else {
                            stats.no_fix += 1;
                        }
                    }
                    if let Some(m) = convert::gps_velocity(&fix, &view.frames.world, stamp) {
                        if publish(&pubs.vel, m, "gps/vel", &mut stats.failed).await {
                            stats.vel += 1;
                        }
                    }
                }
            }
        }
    }
    stats
}

/// Publishers of the onboard INS.
pub struct InsPublishers {
    pub odom: Publisher<Odometry>,
    pub px4: Publisher<VehicleOdometry>,
    pub status: Publisher<InsStatusMsg>,
    pub diag: Publisher<DiagnosticArray>,
}

/// Counts of what the estimator task sent.
#[derive(Debug, Default, Clone, Copy)]
pub struct EstimatorStats {
    pub odom: u64,
    pub px4: u64,
    pub status: u64,
    pub diag: u64,
    pub imu_errors: u64,
    pub failed: u64,
}

/// Period of `/diagnostics` [s] while the level does not change (a level
/// change is published at once).
pub const DIAG_PERIOD_S: f64 = 1.0;

/// The estimator task: feeds every IMU sample and GPS fix of the simulation
/// to the onboard [`Ins`] and publishes its solution on the scenario-time
/// grid of `odom_rate_hz` (after the IMU sample that reaches each slot).
///
/// The filter is configured once at start ([`InsConfig::try_for_sim`], initial
/// heading std = `ins_heading_error_deg`); while it is not initialised, every
/// IMU sample refreshes the heading hint: the true heading plus one error
/// drawn from the seed ([`align::heading_hint_from_truth`]), so the hint
/// follows the vehicle until the filter starts and its error is fixed.
/// `px4_timestamp_zero`, `odom_rate_hz` and the `ins.gps.*` settings
/// ([`Ins::set_gps_aiding`]) are read live.
pub async fn estimator_task(
    mut rx: mpsc::Receiver<EventBatch>,
    pubs: InsPublishers,
    mut cfg_rx: watch::Receiver<SimConfig>,
    clock: StampClock,
    pacer: Pacer,
    hardware_id: String,
) -> EstimatorStats {
    let mut stats = EstimatorStats::default();
    let cfg = cfg_rx.borrow_and_update().clone();
    let mut ins_cfg = InsConfig::try_for_sim(&cfg).unwrap_or_else(|e| {
        tracing::error!("{e}; the filter assumes the simulated IMU");
        InsConfig::for_sim(&cfg)
    });
    ins_cfg.init.heading_std_rad = cfg.ins_outputs.heading_error_deg.to_radians();
    let gyro_var = ins_out::gyro_rate_variance(&ins_cfg.imu, cfg.imu_rate_hz);
    let mut ins = match Ins::new(ins_cfg) {
        Ok(i) => Some(i),
        Err(e) => {
            tracing::error!("onboard INS disabled: {e}");
            None
        }
    };
    let mut out = cfg.ins_outputs;
    let mut ev_noise = ins_out::EvNoiseModel::of(&cfg);
    let mut settings = cfg.ins.clone();
    let mut frames = cfg.frames.clone();
    let heading_std = ins_cfg.init.heading_std_rad;
    let seed = cfg.seed;
    let mut origin: Option<Geodetic> = None;
    let mut next_odom_ns: TimeNs = 0;
    let mut next_diag_ns: TimeNs = 0;
    let mut last_level: Option<u8> = None;
    // Keep draining even without a filter: the simulation must not stall.
    while let Some(batch) = rx.recv().await {
        if cfg_rx.has_changed().unwrap_or(false) {
            let c = cfg_rx.borrow_and_update();
            out = c.ins_outputs;
            frames = c.frames.clone();
            ev_noise = ins_out::EvNoiseModel::of(&c);
            if c.ins != settings {
                settings = c.ins.clone();
                if let Some(ins) = ins.as_mut() {
                    // Only the GPS-aiding settings are live (the registry
                    // refuses run-time changes of the others).
                    let gps = ins.config().gps.with_settings(&settings);
                    if let Err(e) = ins.set_gps_aiding(&gps) {
                        tracing::error!("INS kept its GPS-aiding settings: {e}");
                    }
                }
            }
        }
        let Some(ins) = ins.as_mut() else { continue };
        for ev in batch {
            match ev {
                SimEvent::Imu { truth, sample } => {
                    let o = *origin.get_or_insert(truth.pos);
                    if !ins.is_initialised() {
                        ins.set_heading_hint(align::heading_hint_from_truth(ins_out::truth_yaw(&truth), heading_std, seed));
                    }
                    if let Err(e) = ins.handle_imu(&sample) {
                        stats.imu_errors += 1;
                        if super::should_log(stats.imu_errors) {
                            tracing::warn!("INS refused an IMU sample: {e} ({} so far)", stats.imu_errors);
                        }
                    }
                    if sample.t_ns < next_odom_ns {
                        continue;
                    }
                    let period_ns = ((1e9 / out.odom_rate_hz.max(1e-3)).round() as TimeNs).max(1);
                    next_odom_ns = (sample.t_ns / period_ns + 1) * period_ns;
                    let stamp = clock.stamp(sample.t_ns);
                    let solution = ins.output();
                    let status = ins.status();
                    if let Some(sol) = solution.as_ref() {
                        let m = ins_out::ins_odometry(sol, &o, &frames.world, &frames.base, &gyro_var, clock.stamp(sol.nav.t_ns));
                        if publish(&pubs.odom, m, "ins/odometry", &mut stats.failed).await {
                            stats.odom += 1;
                        }
                    }
                    let (ts, ts_sample) = if out.px4_timestamp_zero {
                        (0, 0)
                    } else {
                        let sample_ns = solution.as_ref().map_or(sample.t_ns, |s| s.nav.t_ns);
                        clock.px4_times_us(pacer.elapsed_us(), sample_ns)
                    };
                    let since = status.time_since_gps_fused_s.unwrap_or(f64::NAN);
                    let m = ins_out::px4_odometry(solution.as_ref(), &o, status.reset_counter, ts, ts_sample, since, &ev_noise);
                    if publish(&pubs.px4, m, "fmu/in/vehicle_visual_odometry", &mut stats.failed).await {
                        stats.px4 += 1;
                    }
                    let m = ins_out::ins_status(&status, &frames.world, stamp);
                    if publish(&pubs.status, m, "ins/status", &mut stats.failed).await {
                        stats.status += 1;
                    }
                    let level = ins_out::diag_level(&status).0;
                    if last_level != Some(level) || sample.t_ns >= next_diag_ns {
                        last_level = Some(level);
                        next_diag_ns = sample.t_ns + (DIAG_PERIOD_S * 1e9) as TimeNs;
                        let m = ins_out::diagnostics(&status, &hardware_id, stamp);
                        if publish(&pubs.diag, m, "/diagnostics", &mut stats.failed).await {
                            stats.diag += 1;
                        }
                    }
                }
                SimEvent::Gps { truth, fix } => {
                    origin.get_or_insert(truth.pos);
                    ins.handle_gps(&fix);
                }
            }
        }
    }
    stats
}
