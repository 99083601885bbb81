//! The `ins_gps_sim` node: DDS context, parameters, publishers, tasks,
//! shutdown.

use std::sync::Arc;
use std::time::Duration;

use ros2_client::{
    qos::{Durability, History, WhenFull},
    Context, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;

use super::clock::{self, RosClock, SimTimePacing};
use super::convert::StampClock;
use super::env::{DiscoveryRange, RosEnv};
use super::msgs::{Clock, Imu, Odometry, RosMessage, VehicleAngularVelocity, VehicleAttitude, VehicleLocalPosition};
use super::param_services::ParamServices;
use super::params_bridge::LiveConfig;
use super::tasks::{self, InsPublishers, Pacer, Publishers, Sinks, EVENT_CHANNEL_CAPACITY};
use super::truth_in::{self, TruthDiagContext, Wakers};
use crate::config::{FrameConvention, SimConfig, TruthSourceKind, VelocityFrame};
use crate::sim::engine::Simulator;
use crate::sim::follow::{FollowHandle, FollowTruth};

/// Default node name (`/ins_gps_sim`).
pub const NODE_NAME: &str = "ins_gps_sim";

/// Topics, relative to the node namespace.
pub const TOPIC_IMU: &str = "imu/data";
pub const TOPIC_FIX: &str = "gps/fix";
pub const TOPIC_VEL: &str = "gps/vel";
pub const TOPIC_TRUTH: &str = "truth/odometry";
pub const TOPIC_INS_ODOM: &str = "ins/odometry";
pub const TOPIC_INS_STATUS: &str = "ins/status";
/// Relative, like the others, so it follows the node namespace: PX4's
/// uXRCE-DDS client reads `/fmu/in/vehicle_visual_odometry` (DDS
/// `rt/fmu/in/vehicle_visual_odometry`), and `/px4_N/fmu/in/...` for
/// instance N of a multi-vehicle SITL (its DDS namespace `px4_N`). A node in
/// namespace `/px4_1` therefore feeds PX4 instance 1; a node whose namespace
/// is not its PX4's remaps the topic
/// (`-r fmu/in/vehicle_visual_odometry:=/px4_1/fmu/in/vehicle_visual_odometry`).
pub const TOPIC_PX4_ODOM: &str = "fmu/in/vehicle_visual_odometry";
pub const TOPIC_DIAGNOSTICS: &str = "/diagnostics";
/// Simulated time (read with `use_sim_time`).
pub const TOPIC_CLOCK: &str = "/clock";

/// Writer QoS of every topic (sensors, truth, INS outputs and the PX4
/// odometry): RELIABLE, VOLATILE, KEEP_LAST 10.
/// A reliable writer matches both reliable readers (rclpy's default) and
/// best-effort readers (the sensor-data profile), so every subscriber gets
/// the stream (PX4's uXRCE-DDS readers of `/fmu/in/*` are BEST_EFFORT, so
/// they match too); with `WhenFull::Fail` a reader that stops acknowledging can
/// never stall the stream for the others (the sample is dropped and counted).
pub fn sensor_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Node name and namespace (after `-r __node:=` / `-r __ns:=` remapping)
/// and the topic remapping rules (`-r from:=to`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    pub namespace: String,
    pub name: String,
    pub remaps: Vec<(String, String)>,
}

impl Default for NodeIdentity {
    fn default() -> Self {
        NodeIdentity { namespace: "/".into(), name: NODE_NAME.into(), remaps: Vec::new() }
    }
}

impl NodeIdentity {
    fn absolute(&self, name: &str) -> String {
        if name.starts_with('/') {
            name.to_string()
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        }
    }

    /// Absolute name of a node-relative topic (`<ns>/imu/data`), after the
    /// remapping rules: a rule whose `from` names the topic (relative or
    /// absolute) replaces it with `to` (resolved in the node namespace).
    pub fn topic(&self, relative: &str) -> String {
        let abs = self.absolute(relative);
        for (from, to) in &self.remaps {
            if from == relative || self.absolute(from) == abs {
                return self.absolute(to);
            }
        }
        abs
    }
}

#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("ROS environment: {0}")]
    Env(String),
    #[error("simulation: {0}")]
    Sim(String),
    #[error("ROS 2: {0}")]
    Ros(String),
    #[error("runtime: {0}")]
    Runtime(#[from] std::io::Error),
}

fn ros_err(what: &str) -> impl Fn(&dyn std::fmt::Debug) -> NodeError + '_ {
    move |e| NodeError::Ros(format!("{what}: {e:?}"))
}

fn make_subscription<M: RosMessage + serde::de::DeserializeOwned + 'static>(node: &mut Node, topic: &str, reliable: bool) -> Result<Subscription<M>, NodeError> {
    let name = Name::parse(topic).map_err(|e| ros_err("topic name")(&e))?;
    let qos = truth_in::truth_reader_qos(reliable);
    let t = node.create_topic(&name, M::type_name(), &qos).map_err(|e| ros_err(topic)(&e))?;
    node.create_subscription::<M>(&t, Some(qos)).map_err(|e| ros_err(topic)(&e))
}

fn make_publisher<M: RosMessage + serde::Serialize>(node: &mut Node, topic: &str) -> Result<Publisher<M>, NodeError> {
    let name = Name::parse(topic).map_err(|e| ros_err("topic name")(&e))?;
    let t = node.create_topic(&name, M::type_name(), &sensor_qos()).map_err(|e| ros_err(topic)(&e))?;
    node.create_publisher::<M>(&t, None).map_err(|e| ros_err(topic)(&e))
}

/// Run the node until Ctrl-C or SIGTERM. Blocks; builds its own tokio runtime.
pub fn run(cfg: SimConfig, id: NodeIdentity) -> Result<(), NodeError> {
    let env = RosEnv::from_env().map_err(NodeError::Env)?;
    if let Some(note) = super::env::distro_note(std::env::var("ROS_DISTRO").ok().as_deref()) {
        tracing::warn!("{note}");
    }
    // Two workers: the tasks are light, but a publish or parameter callback
    // that blocks briefly must not hold up the simulation's pacing.
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    rt.block_on(run_async(cfg, id, env))
}

/// The truth source of the run: a built-in scenario, or the follower of a
/// truth topic with its handle.
fn make_simulator(cfg: &SimConfig) -> Result<(Simulator, Option<FollowHandle>), NodeError> {
    let sim_err = |e: &dyn std::fmt::Display| NodeError::Sim(e.to_string());
    match cfg.truth.source {
        TruthSourceKind::Scenario => Ok((Simulator::new(cfg.clone()).map_err(|e| sim_err(&e))?, None)),
        TruthSourceKind::Topic => {
            if cfg.truth.odometry_topic.is_empty() {
                return Err(NodeError::Sim("truth.source = topic needs truth.odometry_topic".into()));
            }
            let f = FollowTruth::new(&cfg.truth).map_err(|e| sim_err(&e))?;
            let h = f.handle();
            Ok((Simulator::with_truth(cfg.clone(), Box::new(f)).map_err(|e| sim_err(&e))?, Some(h)))
        }
        TruthSourceKind::Px4 => {
            // PX4's frames: world NED, body FRD, velocity in the world frame.
            let mut truth = cfg.truth.clone();
            truth.frame = FrameConvention::NedFrd;
            truth.velocity_frame = VelocityFrame::World;
            let f = FollowTruth::new(&truth).map_err(|e| sim_err(&e))?;
            let h = f.handle();
            Ok((Simulator::with_truth(cfg.clone(), Box::new(f)).map_err(|e| sim_err(&e))?, Some(h)))
        }
    }
}

async fn run_async(mut cfg: SimConfig, id: NodeIdentity, env: RosEnv) -> Result<(), NodeError> {
    // The simulation first: a bad scenario, noise model or truth setting
    // stops start-up before anything appears on the network.
    let (mut sim, mut follow) = make_simulator(&cfg)?;

    let (live, sim_cfg_rx) = LiveConfig::new(cfg.clone());
    let context: Context = env.context().map_err(NodeError::Ros)?;
    let node_name = NodeName::new(&id.namespace, &id.name).map_err(|e| ros_err("node name")(&e))?;
    let opts = live.declare(NodeOptions::new().enable_rosout(true).start_parameter_services(false));
    let mut node = context.new_node(node_name, opts).map_err(|e| NodeError::Ros(format!("cannot create the node: {e}")))?;
    // No ros2-client spinner: the node serves the parameter services itself
    // (descriptors, use_sim_time refused at run time) and has no use for the
    // spinner's graph events or its /clock reader (see param_services).
    let param_services = ParamServices::new(&mut node, live.clone()).map_err(NodeError::Ros)?;

    let topics = [TOPIC_IMU, TOPIC_FIX, TOPIC_VEL, TOPIC_TRUTH].map(|t| id.topic(t));
    let pubs = Publishers {
        imu: make_publisher(&mut node, &topics[0])?,
        fix: make_publisher(&mut node, &topics[1])?,
        vel: make_publisher(&mut node, &topics[2])?,
        truth: make_publisher(&mut node, &topics[3])?,
    };

    let ins_topics = [TOPIC_INS_ODOM, TOPIC_PX4_ODOM, TOPIC_INS_STATUS, TOPIC_DIAGNOSTICS].map(|t| id.topic(t));
    let ins_pubs = InsPublishers {
        odom: make_publisher(&mut node, &ins_topics[0])?,
        px4: make_publisher(&mut node, &ins_topics[1])?,
        status: make_publisher(&mut node, &ins_topics[2])?,
        diag: make_publisher(&mut node, &ins_topics[3])?,
    };
    let hardware_id = format!("ins_gps_sim {}", node.fully_qualified_name());

    // Background readers (aborted at shutdown).
    let mut readers: Vec<JoinHandle<()>> = Vec::new();
    // ROS time: /clock with use_sim_time (ros2-client's own /clock reader
    // has another DDS type and never matches a ROS 2 /clock writer).
    let ros_clock = if cfg.use_sim_time {
        let (tx, rx) = watch::channel(None);
        let sub = make_subscription::<Clock>(&mut node, &id.topic(TOPIC_CLOCK), false)?;
        readers.push(tokio::spawn(clock::clock_task(sub, tx)));
        RosClock::Sim(rx)
    } else {
        RosClock::Wall
    };

    // truth.source = px4: PX4's ground-truth readers; the follower is rebuilt
    // with the origin of PX4's local frame from the first message.
    let mut px4_truth = None;
    if cfg.truth.source == TruthSourceKind::Px4 {
        let topics = truth_in::px4_truth_topics(&cfg.truth.px4_topic_prefix).map(|t| id.topic(&t));
        let pos = make_subscription::<VehicleLocalPosition>(&mut node, &topics[0], false)?;
        let att = make_subscription::<VehicleAttitude>(&mut node, &topics[1], false)?;
        let rate = make_subscription::<VehicleAngularVelocity>(&mut node, &topics[2], false)?;
        tracing::info!("truth.source = px4: waiting for {} to take the origin of PX4's local frame", topics[0]);
        let origin = tokio::select! {
            o = truth_in::px4_first_origin(&pos, &topics[0]) => Some(o),
            r = shutdown_signal() => {
                tracing::info!("shutting down before PX4's ground truth arrived: {r}");
                None
            }
        };
        let Some(origin) = origin else {
            // The parameter services have not started yet: tear down here,
            // the readers and writers before the participant.
            drop((pos, att, rate, pubs, ins_pubs));
            for r in readers {
                r.abort();
                let _ = r.await;
            }
            drop(param_services);
            drop(node);
            drop(context);
            drop(live);
            return Ok(());
        };
        tracing::info!(
            "PX4 local frame origin: {:.7} deg, {:.7} deg, {:.2} m (truth.origin_* set to it)",
            origin.lat_deg,
            origin.lon_deg,
            origin.alt_m
        );
        cfg.truth.origin_lat_deg = origin.lat_deg;
        cfg.truth.origin_lon_deg = origin.lon_deg;
        cfg.truth.origin_alt_m = origin.alt_m;
        (sim, follow) = make_simulator(&cfg)?;
        // The parameter services read the start-up values from `live`, so
        // `ros2 param get` shows the origin taken from PX4.
        live.set_startup(cfg.clone());
        px4_truth = Some((pos, att, rate, origin, topics[0].clone()));
    }

    // Follow mode: the truth readers and the truth diagnostics.
    let wakers = Wakers::default();
    let mut truth_topics: Option<(String, String)> = None;
    let mut diag_stop: Option<mpsc::Sender<()>> = None;
    let mut truth_diag: Option<JoinHandle<u64>> = None;
    if let Some(h) = &follow {
        let odom_topic = if let Some((pos, att, rate, origin, topic)) = px4_truth.take() {
            readers.push(tokio::spawn(truth_in::px4_truth_task(pos, att, rate, origin, h.clone(), wakers.clone())));
            topic
        } else {
            let odom_topic = id.topic(&cfg.truth.odometry_topic);
            let sub = make_subscription::<Odometry>(&mut node, &odom_topic, cfg.truth.reliable)?;
            readers.push(tokio::spawn(truth_in::odometry_task(sub, h.clone(), wakers.clone())));
            odom_topic
        };
        let imu_topic = if cfg.truth.imu_topic.is_empty() || cfg.truth.source == TruthSourceKind::Px4 { String::new() } else { id.topic(&cfg.truth.imu_topic) };
        if !imu_topic.is_empty() {
            let sub = make_subscription::<Imu>(&mut node, &imu_topic, cfg.truth.reliable)?;
            readers.push(tokio::spawn(truth_in::imu_task(sub, h.clone(), wakers.clone())));
        }
        let ctx = TruthDiagContext {
            odometry_topic: odom_topic.clone(),
            imu_topic: imu_topic.clone(),
            hardware_id: hardware_id.clone(),
            timeout_ns: (cfg.truth.timeout_s * 1e9).round() as i64,
            use_sim_time: cfg.use_sim_time,
        };
        let diag_pub = make_publisher(&mut node, &ins_topics[3])?;
        let (stop_tx, stop_rx) = mpsc::channel(1);
        diag_stop = Some(stop_tx);
        truth_diag = Some(tokio::spawn(truth_in::truth_diagnostics_task(h.clone(), ros_clock.clone(), diag_pub, ctx, wakers.diag.clone(), stop_rx)));
        truth_topics = Some((odom_topic, imu_topic));
    }

    let range = match env.range {
        DiscoveryRange::Localhost => "localhost",
        DiscoveryRange::Subnet => "subnet",
    };
    let mut extra = String::new();
    if let Some((o, i)) = &truth_topics {
        let kind = if cfg.truth.source == TruthSourceKind::Px4 { "px4" } else { "topic" };
        extra.push_str(&format!(" truth={kind}:{o}"));
        if !i.is_empty() {
            extra.push_str(&format!(" truth_imu={i}"));
        }
    }
    if cfg.use_sim_time {
        extra.push_str(" use_sim_time=true");
    }
    // The truth: the built-in scenario, or (follow mode) the truth topic,
    // named in `extra`; the scenario parameter does not apply then.
    let source = if truth_topics.is_some() { String::new() } else { format!(" scenario={}", cfg.scenario) };
    println!(
        "READY node={} domain={} discovery={range}{source} imu_rate_hz={} gps_rate_hz={} topics={}{extra}",
        node.fully_qualified_name(),
        node.domain_id(),
        cfg.imu_rate_hz,
        cfg.gps_rate_hz,
        topics.iter().chain(ins_topics.iter()).cloned().collect::<Vec<_>>().join(",")
    );
    tracing::info!("node {} running", node.fully_qualified_name());
    let node = Arc::new(node);
    let spin = tokio::spawn(param_services.run(node.clone()));

    // Scenario time 0 and its ROS stamp: now on the system clock, or the
    // first /clock with use_sim_time (waited for here, so the scenario
    // starts with the simulation). A followed truth brings its own stamps.
    let (clock, pacer) = match &follow {
        Some(h) => (StampClock::Follow(h.clone()), Pacer::wall(tokio::time::Instant::now())),
        None => match &ros_clock {
            RosClock::Wall => (
                StampClock::Offset { start_ns: ros2_client::builtin_interfaces::Time::now().to_nanos() },
                Pacer::wall(tokio::time::Instant::now()),
            ),
            RosClock::Sim(rx) => {
                tracing::info!("use_sim_time: waiting for the first /clock");
                let mut rc = ros_clock.clone();
                let first = tokio::select! {
                    f = rc.first_ns() => f,
                    r = shutdown_signal() => {
                        tracing::info!("shutting down before /clock started: {r}");
                        None
                    }
                };
                let Some(origin_ns) = first else {
                    // The writers go before the participant (else RustDDS
                    // logs "Cannot remove Writer" ERRORs at exit).
                    drop((pubs, ins_pubs));
                    return teardown(node, spin, context, live, readers).await;
                };
                (
                    StampClock::Offset { start_ns: origin_ns },
                    Pacer { start: tokio::time::Instant::now(), sim: Some(SimTimePacing { rx: rx.clone(), origin_ns }) },
                )
            }
        },
    };

    let mut sinks = Sinks::default();
    let pub_rx = sinks.add(EVENT_CHANNEL_CAPACITY);
    let publish = tokio::spawn(tasks::publish_task(pub_rx, pubs, live.subscribe(), clock.clone()));
    let est_rx = sinks.add(EVENT_CHANNEL_CAPACITY);
    let estimator = tokio::spawn(tasks::estimator_task(est_rx, ins_pubs, live.subscribe(), clock, pacer.clone(), hardware_id));
    let simulation = match &follow {
        Some(h) => tokio::spawn(truth_in::follow_task(sim, sim_cfg_rx, h.clone(), wakers.sim.clone(), sinks)),
        None => tokio::spawn(tasks::simulation_task(sim, sim_cfg_rx, pacer, sinks)),
    };

    let reason = wait_for_shutdown(simulation).await;
    tracing::info!("shutting down: {reason}");
    // Dropping the sim task's sinks ends the publish task; collect its counts.
    match tokio::time::timeout(Duration::from_secs(2), publish).await {
        Ok(Ok(stats)) => tracing::info!(
            "published imu={} fix={} no_fix={} vel={} truth={} failed={}",
            stats.imu,
            stats.fix,
            stats.no_fix,
            stats.vel,
            stats.truth,
            stats.failed
        ),
        _ => tracing::warn!("publish task did not finish in time"),
    }
    match tokio::time::timeout(Duration::from_secs(2), estimator).await {
        Ok(Ok(s)) => tracing::info!(
            "INS published odometry={} px4={} status={} diagnostics={} imu_refused={} failed={}",
            s.odom,
            s.px4,
            s.status,
            s.diag,
            s.imu_errors,
            s.failed
        ),
        _ => tracing::warn!("estimator task did not finish in time"),
    }
    drop(diag_stop);
    if let Some(d) = truth_diag {
        match tokio::time::timeout(Duration::from_secs(2), d).await {
            Ok(Ok(n)) => tracing::info!("truth diagnostics published={n}"),
            _ => tracing::warn!("truth diagnostics task did not finish in time"),
        }
    }
    if let Some(h) = &follow {
        let c = h.counters();
        tracing::info!(
            "truth odometry={} imu={} rejected={} gaps={} stale_episodes={} restarts={}",
            c.odometry_accepted,
            c.imu_accepted,
            c.rejected(),
            c.gaps,
            c.stale_episodes,
            c.restarts
        );
    }
    teardown(node, spin, context, live, readers).await
}

/// Tear down in order while the DDS participant still runs: the readers,
/// the parameter services (which hold the other handle of the node), the
/// node, then the participant (the last context handle).
async fn teardown(node: Arc<Node>, spin: JoinHandle<()>, context: Context, live: LiveConfig, readers: Vec<JoinHandle<()>>) -> Result<(), NodeError> {
    for r in readers {
        r.abort();
        let _ = r.await;
    }
    spin.abort();
    let _ = spin.await;
    drop(node);
    drop(context);
    drop(live);
    Ok(())
}

/// Ctrl-C or SIGTERM.
async fn shutdown_signal() -> &'static str {
    #[cfg(unix)]
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    #[cfg(unix)]
    let sigterm = async {
        match term.as_mut() {
            Some(s) => {
                s.recv().await;
            }
            None => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let sigterm = std::future::pending::<()>();
    tokio::select! {
        _ = tokio::signal::ctrl_c() => "SIGINT",
        _ = sigterm => "SIGTERM",
    }
}

/// Wait for Ctrl-C, SIGTERM or the end of the simulation task (which aborts
/// the latter so its sinks close).
async fn wait_for_shutdown(mut simulation: JoinHandle<()>) -> &'static str {
    let abort = simulation.abort_handle();
    let reason = tokio::select! {
        r = shutdown_signal() => r,
        _ = &mut simulation => "simulation ended",
    };
    abort.abort();
    reason
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics_resolve_in_the_namespace_and_follow_remaps() {
        let mut id = NodeIdentity::default();
        assert_eq!(id.topic(TOPIC_IMU), "/imu/data");
        id.namespace = "/uav1".into();
        assert_eq!(id.topic(TOPIC_IMU), "/uav1/imu/data");
        id.remaps = vec![("imu/data".into(), "sensors/imu".into()), ("/uav1/gps/fix".into(), "/fix".into())];
        assert_eq!(id.topic(TOPIC_IMU), "/uav1/sensors/imu");
        assert_eq!(id.topic(TOPIC_FIX), "/fix");
        assert_eq!(id.topic(TOPIC_VEL), "/uav1/gps/vel");
    }

    #[test]
    fn px4_topic_follows_the_namespace_or_a_remap() {
        let mut id = NodeIdentity::default();
        // No namespace: the topic PX4 (single vehicle) reads.
        assert_eq!(id.topic(TOPIC_PX4_ODOM), "/fmu/in/vehicle_visual_odometry");
        // Namespace px4_1: PX4 instance 1 of a multi-vehicle SITL.
        id.namespace = "/px4_1".into();
        assert_eq!(id.topic(TOPIC_PX4_ODOM), "/px4_1/fmu/in/vehicle_visual_odometry");
        assert_eq!(id.topic(TOPIC_DIAGNOSTICS), "/diagnostics");
        // Another namespace, remapped to the vehicle's PX4 (relative or absolute rule).
        id.namespace = "/uav2".into();
        id.remaps = vec![("fmu/in/vehicle_visual_odometry".into(), "/px4_2/fmu/in/vehicle_visual_odometry".into())];
        assert_eq!(id.topic(TOPIC_PX4_ODOM), "/px4_2/fmu/in/vehicle_visual_odometry");
        id.remaps = vec![("/uav2/fmu/in/vehicle_visual_odometry".into(), "/fmu/in/vehicle_visual_odometry".into())];
        assert_eq!(id.topic(TOPIC_PX4_ODOM), "/fmu/in/vehicle_visual_odometry");
    }
}
