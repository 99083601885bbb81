//! # ins_gps_sim
//!
//! A faithful, controllable IMU and GPS simulation (the Gazebo SDF noise model
//! plus the fuller MEMS error model of scale factor, misalignment and
//! g-sensitivity) and an onboard strapdown INS/GPS error-state EKF, for
//! studying what GPS jamming does to navigation.
//!
//! ## Architecture
//!
//! The **core** (everything but [`ros`]) is pure: no ROS, no tokio, no wall
//! clock. Time advances explicitly in integer nanoseconds ([`types::TimeNs`]),
//! randomness comes from seeded streams ([`rng`]). The **ROS adapter**
//! ([`ros`], feature `ros`, on by default) is the only place that imports
//! `ros2-client` and `tokio`. `cargo test --no-default-features` builds and
//! tests the core alone.
//!
//! ## Conventions
//!
//! - Navigation frame `n` is local-level **NED**; body frame `b` is **FRD**.
//!   ROS ENU/FLU appears only at the adapter edge ([`frames`]).
//! - Quaternions are Hamilton; `q_nb` rotates body vectors into NED.
//! - Names carry frames: `v_ned`, `omega_ib_b` (body rate w.r.t. inertial,
//!   resolved in body), `f_ib_b` (specific force), `q_nb`.
//! - SI inside. Datasheet units exist only in `params/` files and are
//!   converted once in [`config`].
//! - Earth: WGS-84 with normal gravity ([`earth`]).

pub mod analysis;
pub mod cli;
pub mod config;
pub mod earth;
pub mod frames;
pub mod ins;
pub mod logging;
pub mod plot;
pub mod rng;
pub mod sim;
pub mod types;

#[cfg(feature = "ros")]
pub mod ros;
