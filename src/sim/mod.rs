//! Simulation: truth trajectories, sensor noise and error models, GPS and jamming.

pub mod engine;
pub mod follow;
pub mod gps;
pub mod imu;
pub mod jamming;
pub mod noise;
pub mod px4_truth;
pub mod trajectory;
