//! The ROS 2 adapter: the only module that uses ros2-client and tokio.
//!
//! - [`msgs`]: the ROS message types as serde structs (CDR field order).
//! - [`convert`]: pure conversions of core samples (NED/FRD) to messages
//!   (ENU/FLU, REP-103/105) and the stamp clock.
//! - [`ins_out`]: the onboard INS solution and status -> `ins/odometry`,
//!   PX4 `VehicleOdometry`, `ins/status`, `/diagnostics` (pure).
//! - [`env`]: `ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`,
//!   `ROS_AUTOMATIC_DISCOVERY_RANGE` -> the DDS participant.
//! - [`params_bridge`]: ROS parameters <-> [`crate::config::SimConfig`]
//!   (declare, validate, apply, watch channel to the simulation).
//! - [`tasks`]: the simulation task (owns the simulator, paces it) and the
//!   publish task, joined by bounded channels.
//! - [`clock`]: ROS time, `/clock` and `use_sim_time` pacing.
//! - [`truth_in`]: following a live vehicle (`truth.source = topic`): truth
//!   subscriptions, the follow loop, the truth stream's `/diagnostics`.
//! - [`node`]: puts it together; [`node::run`] is what the binary calls.

pub mod clock;
pub mod convert;
pub mod env;
pub mod ins_out;
pub mod msgs;
pub mod node;
pub mod param_services;
pub mod params_bridge;
pub mod tasks;
pub mod truth_in;

pub use node::{run, NodeError, NodeIdentity, NODE_NAME};

/// Log-line limiter for repeated faults: the first 5, then every 1000th
/// occurrence (`n` counts from 1).
pub(crate) fn should_log(n: u64) -> bool {
    n <= 5 || n % 1000 == 0
}
