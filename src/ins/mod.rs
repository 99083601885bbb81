//! The navigation filter: strapdown mechanization and the INS/GPS error-state EKF.
//!
//! - [`state`]: the error-state layout (15 or 21 states) and sign conventions;
//! - [`mechanization`]: WGS-84 NED strapdown with coning/sculling (pure functions);
//! - [`eskf`]: the error model `F`, `Q`, covariance propagation, Joseph update;
//! - [`gps_aiding`]: GPS quality checks, lever-arm measurement models, gate, reset policy;
//! - [`align`]: accelerometer levelling;
//! - [`config`]: [`InsConfig`] (`ins.*` parameters) and the filter's assumed IMU;
//! - [`status`]: [`InsOutput`] and [`InsStatus`];
//! - [`filter`]: the facade [`Ins`].
//!
//! # Use
//!
//! ```
//! use ins_gps_sim::config::SimConfig;
//! use ins_gps_sim::ins::{Ins, InsConfig};
//! let sim = SimConfig::default();
//! // The filter assumes the simulated IMU unless `imu_spec_from_sim` is false.
//! let mut ins = Ins::new(InsConfig::for_sim(&sim)).expect("valid configuration");
//! // per IMU sample:  ins.handle_imu(&sample)   (errors are values, counted in status)
//! // per GPS epoch:   ins.handle_gps(&fix)      (returns what was done with it)
//! // outputs:         ins.output() -> Option<InsOutput>, ins.status() -> InsStatus
//! assert!(ins.output().is_none()); // not initialised before levelling + a good fix
//! ```
//!
//! # Decisions (where the issue left a choice)
//!
//! - **Sample model.** `ImuSample`s are point samples of the rate (the
//!   simulator samples the truth at `t_ns`). The increment of each interval is
//!   the integral of the quadratic through the last three samples (third-order
//!   Adams-Moulton), with the two-sample coning and sculling corrections:
//!   a 10-minute error-free drone flight at 250 Hz stays within 7 mm (the
//!   trapezoid gave 0.4 m; `rate * dt` gave metres). `ImuSampleModel::IntervalMean`
//!   (KF-GINS increments) is there for integrating IMUs and replayed data.
//! - **Biases** are first-order Gauss-Markov in the error state *and* their
//!   nominal estimate decays with the same time constant between updates:
//!   gz-sensors applies its dynamic-bias model to the whole bias, turn-on
//!   value included, so this is the exact model of the simulated sensor.
//! - **Covariance** is propagated as `Phi P Phi^T + Q` with `Phi = I + F dt`
//!   every IMU sample by default; `cov_predict_period_s` accumulates
//!   `I + sum F dt` and `Q` over a period (same NEES within noise at 20 ms;
//!   for the offline tools' throughput).
//! - **Dead reckoning** = no GPS horizontal position fused for more than
//!   `gps.dead_reckoning_timeout_s` (1 s, ten missed 10 Hz fixes). Horizontal
//!   position invalid after `gps.noaid_timeout_s` (5 s, EKF2_NOAID_TOUT).
//! - **Degraded (jammed) fixes** are refused by the quality checks (jamming
//!   reported, eph > 3 m, satellites < 6), as in EKF2; with the checks off
//!   they are fused with their honest stds.
//! - **Resets** (each increments `reset_counter` exactly once, u8 wrapping):
//!   the first usable fix after an outage that fails the gate (recovery);
//!   good fixes failing the gate continuously for `gps.gate_reset_timeout_s`
//!   (7 s, EKF2's `reset_timeout_max`: a 100 m spoof is rejected for 7 s and
//!   then followed); a re-initialisation after a filter restart.
//! - **Initialisation**: levelling over `init.align_time_s` (1 s), in motion
//!   too: the gyro-integrated mean specific force is levelled against the
//!   GPS velocity slope plus the Coriolis/transport-rate term when the window
//!   shows motion, statically otherwise ([`align`]), at the first fix that
//!   passes the checks for `gps.min_healthy_s` (1 s); heading from
//!   [`Ins::set_heading_hint`] (carried by the gyro from when it was given;
//!   the caller draws truth + error with [`align::heading_hint_from_truth`]
//!   when `init.heading_source = truth`) or `init.heading_rad`. The initial
//!   covariance carries the exact tilt / accelerometer-bias correlation of
//!   levelling, the GPS slope's and the gyro's errors, and the tilt that a
//!   heading error means in a banked start. [`Ins::initialise`] sets an
//!   explicit state (KF-GINS options, truth).
//! - **Faults**: non-finite, out-of-range, out-of-order inputs are rejected and
//!   counted; IMU gaps up to `max_imu_gap_s` are bridged (straight line
//!   between the samples around the gap, its error added to the covariance:
//!   [`gaps`]), longer ones restart the filter; a skipped update records its
//!   reason.
//! - **Heading** is checked against GPS velocity changes whenever the vehicle
//!   accelerates horizontally, and realigned when it is wrong beyond its
//!   covariance (at 3 sigma after a long gap or a reset, at 5 sigma otherwise;
//!   [`realign`]); a reset after persistent gate rejection raises the heading
//!   variance to the initial heading uncertainty.

pub mod align;
pub mod config;
pub mod eskf;
pub mod filter;
pub mod gaps;
pub mod gps_aiding;
pub mod mechanization;
pub mod realign;
pub mod state;
pub mod status;

pub use config::{FilterImuSpec, GpsAidingConfig, HeadingSource, ImuSampleModel, InitConfig, InsConfig};
pub use filter::{InitState, Ins, InsError};
pub use gaps::RealignConfig;
pub use mechanization::NavState;
pub use state::{ImuErrors, StateSet};
pub use status::{GpsAidStatus, InsMode, InsOutput, InsStatus, RejectReason};
