//! Truth from PX4 SIH's ground-truth topics (`truth.source = px4`): the
//! separate position and attitude streams of PX4 joined into the
//! [`OdometrySample`]s the follower ([`crate::sim::follow`]) takes.
//!
//! PX4 SIH publishes, at every simulation step (250 Hz; over DDS each topic
//! arrives at up to 100 Hz, polled separately by PX4's uXRCE-DDS client):
//!
//! - `vehicle_local_position_groundtruth`: NED position `x y z` and NED
//!   velocity `vx vy vz` w.r.t. SIH's home `ref_lat/ref_lon/ref_alt`;
//! - `vehicle_attitude_groundtruth`: `q` = \[w, x, y, z\], body FRD -> NED;
//! - `vehicle_angular_velocity_groundtruth`: body FRD rate.
//!
//! So the follower runs with `truth.frame = ned_frd` and
//! `truth.velocity_frame = world`, and the local frame's origin is the
//! message's `ref_*` ([`Px4Origin`]).
//!
//! **Joining.** Each position sample becomes one odometry sample at its own
//! stamp, with the attitude at that stamp: the attitude sample of the same
//! stamp (SIH stamps all its topics of one step alike), or else the
//! spherical-linear interpolation between the two attitude samples around
//! it, when they are at most [`MAX_ATTITUDE_GAP_US`] apart. A position waits
//! (at most [`MAX_PENDING`] of them) until an attitude at or after its stamp
//! has arrived; a position with no attitude around it is dropped and counted
//! ([`Px4TruthCounters::unpaired`]). The angular velocity is the newest
//! sample at or before the stamp (the follower checks it but takes the rate
//! from the attitude). Nothing is extrapolated.
//!
//! **Stamps.** `timestamp_sample` (else `timestamp`), in µs. Over DDS PX4
//! sends them as PX4 time plus the XRCE timesync offset, that is in the
//! agent's clock, µs since the Unix epoch: the ROS time of a node without
//! `use_sim_time`. A zero stamp or one beyond `i64` ns is dropped and
//! counted ([`Px4TruthCounters::bad_stamp`]); non-finite values pass on to
//! the follower, which drops and counts them.

use std::collections::VecDeque;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::sim::follow::OdometrySample;

/// Two attitude samples farther apart than this are not interpolated
/// between \[µs\] (five periods of the 100 Hz DDS stream).
pub const MAX_ATTITUDE_GAP_US: u64 = 50_000;
/// Positions waiting for their attitude; older ones are dropped (counted).
pub const MAX_PENDING: usize = 64;
/// Attitude and rate samples kept.
const KEEP: usize = 64;

/// One `vehicle_local_position_groundtruth` sample, as the adapter read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4LocalPosition {
    /// `timestamp_sample` (or `timestamp` when that is 0) \[µs\].
    pub stamp_us: u64,
    /// NED \[m\].
    pub position: Vector3<f64>,
    /// NED \[m/s\].
    pub velocity: Vector3<f64>,
    /// `ref_lat`, `ref_lon` \[deg\], `ref_alt` \[m\], when `xy_global` and
    /// `z_global` are set.
    pub origin: Option<Px4Origin>,
}

/// The geodetic origin of PX4's local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4Origin {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// SIH's `SIH_LOC_H0`: SIH's global altitude is AMSL and ellipsoidal alike
    /// (no geoid difference), so this is used as the ellipsoidal height.
    pub alt_m: f64,
}

impl Px4Origin {
    /// Finite and within the ranges of `truth.origin_*`.
    pub fn is_usable(&self) -> bool {
        self.lat_deg.is_finite()
            && self.lon_deg.is_finite()
            && self.alt_m.is_finite()
            && self.lat_deg.abs() <= crate::sim::trajectory::MAX_ORIGIN_LAT_DEG
            && self.lon_deg.abs() <= 180.0
            && (crate::sim::trajectory::ORIGIN_H_RANGE_M.0..=crate::sim::trajectory::ORIGIN_H_RANGE_M.1).contains(&self.alt_m)
    }

    /// Largest difference to `other`, in metres on the ground (latitude and
    /// longitude on a sphere of the WGS-84 semi-major axis) or of height.
    pub fn distance_m(&self, other: &Px4Origin) -> f64 {
        let r = crate::earth::A;
        let dn = (self.lat_deg - other.lat_deg).to_radians() * r;
        let de = (self.lon_deg - other.lon_deg).to_radians() * r * self.lat_deg.to_radians().cos();
        dn.hypot(de).max((self.alt_m - other.alt_m).abs())
    }
}

/// One `vehicle_attitude_groundtruth` sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4Attitude {
    pub stamp_us: u64,
    /// \[w, x, y, z\], body FRD -> NED.
    pub q: [f64; 4],
}

/// One `vehicle_angular_velocity_groundtruth` sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4AngularVelocity {
    pub stamp_us: u64,
    /// Body FRD \[rad/s\].
    pub xyz: Vector3<f64>,
}

/// Running totals of the joining.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Px4TruthCounters {
    pub positions: u64,
    pub attitudes: u64,
    pub rates: u64,
    /// Odometry samples made.
    pub joined: u64,
    /// ... of them with an interpolated attitude.
    pub interpolated: u64,
    /// Positions dropped: no attitude around their stamp (or too many waiting).
    pub unpaired: u64,
    /// Samples dropped for a zero stamp or one beyond the range of i64 ns.
    pub bad_stamp: u64,
    /// Samples older than the newest of their stream (dropped here; the
    /// follower sees only increasing stamps from this joiner).
    pub out_of_order: u64,
}

/// Joins PX4's ground-truth streams into odometry samples (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct Px4TruthJoiner {
    pending: VecDeque<Px4LocalPosition>,
    attitudes: VecDeque<Px4Attitude>,
    rates: VecDeque<Px4AngularVelocity>,
    newest_position_us: Option<u64>,
    counters: Px4TruthCounters,
}

fn stamp_ns(us: u64) -> Option<i64> {
    if us == 0 {
        return None;
    }
    i64::try_from(us).ok()?.checked_mul(1000)
}

fn push_bounded<T>(q: &mut VecDeque<T>, v: T) {
    if q.len() >= KEEP {
        q.pop_front();
    }
    q.push_back(v);
}

impl Px4TruthJoiner {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn counters(&self) -> Px4TruthCounters {
        self.counters
    }

    /// Take a position sample; returns the odometry samples now complete.
    pub fn push_position(&mut self, p: Px4LocalPosition) -> Vec<OdometrySample> {
        self.counters.positions += 1;
        if stamp_ns(p.stamp_us).is_none() {
            self.counters.bad_stamp += 1;
            return Vec::new();
        }
        if self.newest_position_us.is_some_and(|n| p.stamp_us <= n) {
            // Also a duplicate: the follower would drop it anyway.
            self.counters.out_of_order += 1;
            return Vec::new();
        }
        self.newest_position_us = Some(p.stamp_us);
        if self.pending.len() >= MAX_PENDING {
            self.pending.pop_front();
            self.counters.unpaired += 1;
        }
        self.pending.push_back(p);
        self.drain()
    }

    /// Take an attitude sample; returns the odometry samples now complete.
    pub fn push_attitude(&mut self, a: Px4Attitude) -> Vec<OdometrySample> {
        self.counters.attitudes += 1;
        if stamp_ns(a.stamp_us).is_none() {
            self.counters.bad_stamp += 1;
            return Vec::new();
        }
        if self.attitudes.back().is_some_and(|b| a.stamp_us <= b.stamp_us) {
            self.counters.out_of_order += 1;
            return Vec::new();
        }
        push_bounded(&mut self.attitudes, a);
        self.drain()
    }

    /// Take an angular velocity sample.
    pub fn push_rate(&mut self, r: Px4AngularVelocity) {
        self.counters.rates += 1;
        if stamp_ns(r.stamp_us).is_none() {
            self.counters.bad_stamp += 1;
            return;
        }
        if self.rates.back().is_some_and(|b| r.stamp_us <= b.stamp_us) {
            self.counters.out_of_order += 1;
            return;
        }
        push_bounded(&mut self.rates, r);
    }

    /// The attitude at `t`: `Some(Ok(q))` exact or interpolated,
    /// `Some(Err(()))` never available (drop), `None` not yet.
    fn attitude_at(&self, t: u64) -> Option<Result<(Quaternion<f64>, bool), ()>> {
        let newest = self.attitudes.back()?;
        if newest.stamp_us < t {
            return None;
        }
        let i = self.attitudes.partition_point(|a| a.stamp_us < t);
        let after = self.attitudes[i];
        let q = |a: &Px4Attitude| Quaternion::new(a.q[0], a.q[1], a.q[2], a.q[3]);
        if after.stamp_us == t {
            // Passed as received: the follower checks finiteness and the norm.
            return Some(Ok((q(&after), false)));
        }
        if i == 0 {
            return Some(Err(()));
        }
        let before = self.attitudes[i - 1];
        if after.stamp_us - before.stamp_us > MAX_ATTITUDE_GAP_US {
            return Some(Err(()));
        }
        let (q0, q1) = (q(&before), q(&after));
        if !(q0.coords.iter().chain(q1.coords.iter()).all(|x| x.is_finite()) && q0.norm() > 0.5 && q1.norm() > 0.5) {
            // Let the follower see and count the bad quaternion.
            return Some(Ok((if q0.coords.iter().all(|x| x.is_finite()) { q1 } else { q0 }, false)));
        }
        let (u0, u1) = (UnitQuaternion::from_quaternion(q0), UnitQuaternion::from_quaternion(q1));
        let s = (t - before.stamp_us) as f64 / (after.stamp_us - before.stamp_us) as f64;
        // try_slerp fails only for opposite rotations (180 deg apart within one gap):
        // take the nearer sample then.
        let u = u0.try_slerp(&u1, s, 1e-9).unwrap_or(if s < 0.5 { u0 } else { u1 });
        Some(Ok((*u.quaternion(), true)))
    }

    fn rate_at(&self, t: u64) -> Vector3<f64> {
        let i = self.rates.partition_point(|r| r.stamp_us <= t);
        if i > 0 {
            self.rates[i - 1].xyz
        } else {
            // None yet (or all after t): the follower does not use the rate.
            self.rates.front().map_or_else(Vector3::zeros, |r| r.xyz)
        }
    }

    fn drain(&mut self) -> Vec<OdometrySample> {
        let mut out = Vec::new();
        while let Some(p) = self.pending.front().copied() {
            match self.attitude_at(p.stamp_us) {
                None => break,
                Some(Err(())) => {
                    self.counters.unpaired += 1;
                }
                Some(Ok((q, interpolated))) => {
                    self.counters.joined += 1;
                    self.counters.interpolated += u64::from(interpolated);
                    out.push(OdometrySample {
                        stamp_ns: stamp_ns(p.stamp_us).unwrap_or(i64::MAX),
                        position: p.position,
                        orientation: q,
                        linear_velocity: p.velocity,
                        angular_velocity: self.rate_at(p.stamp_us),
                    });
                }
            }
            self.pending.pop_front();
        }
        // Attitudes older than the one before the oldest waiting position are no longer needed.
        if let Some(p) = self.pending.front() {
            let i = self.attitudes.partition_point(|a| a.stamp_us < p.stamp_us);
            for _ in 0..i.saturating_sub(1) {
                self.attitudes.pop_front();
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pos(t: u64, x: f64) -> Px4LocalPosition {
        Px4LocalPosition { stamp_us: t, position: Vector3::new(x, 2.0, -3.0), velocity: Vector3::new(1.0, 0.0, 0.0), origin: None }
    }

    fn yaw(t: u64, psi: f64) -> Px4Attitude {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, psi);
        Px4Attitude { stamp_us: t, q: [q.w, q.i, q.j, q.k] }
    }

    fn yaw_of(q: &Quaternion<f64>) -> f64 {
        UnitQuaternion::from_quaternion(*q).euler_angles().2
    }

    #[test]
    fn same_stamp_joins_directly_and_keeps_the_fields() {
        let mut j = Px4TruthJoiner::new();
        j.push_rate(Px4AngularVelocity { stamp_us: 1_000_000, xyz: Vector3::new(0.1, 0.2, 0.3) });
        assert!(j.push_position(pos(1_000_000, 5.0)).is_empty(), "waits for its attitude");
        let out = j.push_attitude(yaw(1_000_000, 0.5));
        assert_eq!(out.len(), 1);
        let o = out[0];
        assert_eq!(o.stamp_ns, 1_000_000_000);
        assert_eq!(o.position, Vector3::new(5.0, 2.0, -3.0));
        assert_eq!(o.linear_velocity, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(o.angular_velocity, Vector3::new(0.1, 0.2, 0.3));
        assert!((yaw_of(&o.orientation) - 0.5).abs() < 1e-12);
        assert_eq!(j.counters().interpolated, 0);
        // Attitude first, position after: joined at once.
        j.push_attitude(yaw(1_010_000, 0.6));
        assert_eq!(j.push_position(pos(1_010_000, 6.0)).len(), 1);
    }

    #[test]
    fn attitude_between_samples_is_interpolated() {
        let mut j = Px4TruthJoiner::new();
        j.push_attitude(yaw(1_000_000, 0.0));
        assert!(j.push_position(pos(1_004_000, 1.0)).is_empty());
        assert!(j.push_position(pos(1_008_000, 2.0)).is_empty());
        let out = j.push_attitude(yaw(1_010_000, 0.1));
        assert_eq!(out.len(), 2);
        // Constant-rate rotation about one axis: slerp is exact.
        assert!((yaw_of(&out[0].orientation) - 0.04).abs() < 1e-12);
        assert!((yaw_of(&out[1].orientation) - 0.08).abs() < 1e-12);
        assert_eq!(j.counters().interpolated, 2);
        assert_eq!(j.counters().joined, 2);
    }

    #[test]
    fn positions_without_an_attitude_around_them_are_dropped_and_counted() {
        let mut j = Px4TruthJoiner::new();
        j.push_attitude(yaw(2_000_000, 0.0));
        // Before the first attitude: never joinable.
        assert!(j.push_position(pos(1_990_000, 1.0)).is_empty());
        assert_eq!(j.counters().unpaired, 1);
        // A gap in the attitude stream longer than MAX_ATTITUDE_GAP_US.
        assert!(j.push_position(pos(2_030_000, 1.0)).is_empty());
        assert!(j.push_attitude(yaw(2_000_000 + MAX_ATTITUDE_GAP_US + 1, 0.0)).is_empty());
        assert_eq!(j.counters().unpaired, 2);
        assert_eq!(j.counters().joined, 0);
    }

    #[test]
    fn bad_stamps_and_reversals_are_dropped() {
        let mut j = Px4TruthJoiner::new();
        assert!(j.push_position(pos(0, 1.0)).is_empty());
        assert!(j.push_position(pos(u64::MAX, 1.0)).is_empty());
        j.push_attitude(yaw(0, 0.0));
        assert_eq!(j.counters().bad_stamp, 3);
        j.push_attitude(yaw(1_000_000, 0.0));
        assert_eq!(j.push_position(pos(1_000_000, 1.0)).len(), 1);
        assert!(j.push_position(pos(1_000_000, 1.0)).is_empty());
        assert!(j.push_attitude(yaw(999_000, 0.0)).is_empty());
        assert_eq!(j.counters().out_of_order, 2);
    }

    #[test]
    fn non_finite_attitude_reaches_the_follower_to_be_counted() {
        let mut j = Px4TruthJoiner::new();
        j.push_attitude(yaw(1_000_000, 0.0));
        j.push_attitude(Px4Attitude { stamp_us: 1_010_000, q: [f64::NAN, 0.0, 0.0, 0.0] });
        let out = j.push_position(pos(1_005_000, 1.0));
        assert_eq!(out.len(), 1);
        assert!(out[0].orientation.coords.iter().any(|x| x.is_nan()));
    }

    #[test]
    fn waiting_positions_are_bounded() {
        let mut j = Px4TruthJoiner::new();
        for k in 0..(MAX_PENDING as u64 + 10) {
            assert!(j.push_position(pos(1_000_000 + k * 1000, 0.0)).is_empty());
        }
        assert_eq!(j.counters().unpaired, 10);
        let out = j.push_attitude(yaw(1_000_000 + MAX_PENDING as u64 * 1000 + 9000, 0.0));
        // Only the last one has an attitude at its stamp; the others none before.
        assert_eq!(out.len(), 1);
        assert_eq!(j.counters().unpaired, 10 + MAX_PENDING as u64 - 1);
    }

    #[test]
    fn origin_checks() {
        let home = Px4Origin { lat_deg: 45.467116, lon_deg: -73.757837, alt_m: 32.34 };
        assert!(home.is_usable());
        assert!(!Px4Origin { lat_deg: f64::NAN, ..home }.is_usable());
        assert!(!Px4Origin { lat_deg: 95.0, ..home }.is_usable());
        let north = Px4Origin { lat_deg: home.lat_deg + 1e-5, ..home };
        assert!((home.distance_m(&north) - 1.113).abs() < 0.01, "{}", home.distance_m(&north));
    }
}
