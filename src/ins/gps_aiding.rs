//! GPS position and velocity aiding: quality checks, measurement models with
//! a lever arm, the chi-square innovation gate, and the reset policy.
//!
//! ## Measurement models (true = estimate + error, see [`crate::ins::state`])
//!
//! Antenna position `r_a = r + C l` (`l` lever arm, body FRD, `C = C_b^n`):
//! innovation `y = z - (r_hat + C_hat l) = dr - (C_hat l x) phi + noise`, so
//! `H = \[I, 0, -(C_hat l x), 0, ...\]` (Groves eq. 14.119 with our signs).
//!
//! Antenna velocity `v_a = v + C (w_ib^b x l) - w_ie^n x (C l)` (Groves eq.
//! 14.121): `H_v = I`, `H_phi = -(C_hat (w x l) x) + (w_ie x)(C_hat l x)`,
//! `H_bg = C_hat (l x)`.
//!
//! ## Gate (PX4 EKF2)
//!
//! Per component, test ratio `= y^2 / (gate^2 S)`, `S = h P h^T + R`; the
//! horizontal position (N, E) is fused only if both pass, the vertical
//! position on its own, the 3D velocity only if all three pass. Default gate
//! 5 sigma (EKF2_GPS_P_GATE, EKF2_GPS_V_GATE).
//!
//! ## Quality checks (PX4 EKF2 `gps_checks`)
//!
//! eph <= EKF2_REQ_EPH (3 m), epv <= EKF2_REQ_EPV (5 m), speed accuracy <=
//! EKF2_REQ_SACC (0.5 m/s; taken as the largest per-axis velocity std),
//! satellites >= EKF2_REQ_NSATS (6), and (ours) no jamming reported. After a
//! failure, fixes must pass continuously for `min_healthy_s` before use.
//!
//! **Degraded (jammed "garbage") fixes** carry honest large stds (eph 20-40 m)
//! and few satellites: by default they fail the eph and satellite checks (and
//! the jamming check) and are not fused, as in EKF2. With the checks switched
//! off (req_* = 0, `reject_jammed = false`) they are fused with their
//! reported stds, which is statistically consistent but adds little.
//!
//! ## Dead reckoning and resets
//!
//! - Dead reckoning: no horizontal position fused for `dead_reckoning_timeout_s`
//!   (default 1 s = 10 missed 10 Hz fixes). Horizontal position invalid after
//!   `noaid_timeout_s` (EKF2_NOAID_TOUT, 5 s).
//! - Recovery: the first usable fix after an outage (no usable fix for longer
//!   than the dead-reckoning timeout) is fused if it passes the gate; if any
//!   group fails the gate, position and velocity are **reset** to the fix
//!   (covariance from the fix, cross-covariances zeroed).
//! - Recovery after a long outage: if no horizontal position was fused for
//!   longer than `outage_reset_timeout_s` (default 7 s), the first usable fix
//!   after the outage **resets** position and velocity to GPS even when it
//!   would pass the gate ([`ResetReason::AidingTimeout`]). This is PX4 EKF2's
//!   policy (ECL `EKF/control.cpp`, `controlGpsFusion`, PX4 v1.8-v1.13: when
//!   GPS is in use and horizontal position and velocity fusion have both
//!   timed out for `reset_timeout_max` = 7 s, `resetVelocity()` and
//!   `resetPosition()`, "GPS fusion timeout - reset to GPS"). Newer EKF2
//!   (`aid_sources/gnss/gps_control.cpp`) stops GNSS fusion after
//!   `reset_timeout_max` without data and restarts it by fusing when the
//!   test ratios are below 1, resetting otherwise; with an honest covariance
//!   after a long outage that restart fuses without a reset, which hides the
//!   event from PX4 (no `reset_counter` step although the solution may jump
//!   by metres), so we keep the explicit reset. Any outage longer than 7 s
//!   is also longer than EKF2_NOAID_TOUT (5 s): by default, every outage that
//!   made the horizontal position invalid for 2 s or more ends with one
//!   counted reset. Set `outage_reset_timeout_s` to `noaid_timeout_s` to reset
//!   after every outage that invalidated the position.
//! - While GPS is available (no outage), a fix failing the gate is
//!   **rejected** (a spoofed jump is not followed). If good fixes keep failing
//!   continuously for `gate_reset_timeout_s` (default 7 s, EKF2's
//!   `reset_timeout_max`), the filter concludes that its own solution is the
//!   one that is wrong and resets to GPS, as EKF2 does. A spoofer that jumps
//!   by 100 m and stays there is therefore rejected for 7 s and then followed
//!   (one reset); a real receiver cannot be told from a consistent spoofer by
//!   an INS alone.
//! - Every reset increments `reset_counter` (u8, wrapping, PX4 semantics)
//!   exactly once.

use nalgebra::{Matrix3, SVector, Vector3};

use crate::earth::Geodetic;
use crate::ins::config::GpsAidingConfig;
use crate::ins::state::{ATT, BG, P, V};
use crate::ins::status::{QualityFail, RejectReason, ResetReason};
use crate::types::{FixStatus, GpsFix, JamState, TimeNs};

#[inline]
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Speed accuracy of a fix: the largest per-axis velocity std \[m/s\].
pub fn speed_accuracy(fix: &GpsFix) -> f64 {
    fix.vel_std_ned.x.max(fix.vel_std_ned.y).max(fix.vel_std_ned.z)
}

/// Validity and quality of a fix. `Err` says why it cannot be used.
pub fn check_fix(fix: &GpsFix, cfg: &GpsAidingConfig) -> Result<(), RejectReason> {
    if fix.status == FixStatus::NoFix {
        return Err(RejectReason::NoFix);
    }
    let finite3 = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if !fix.pos.is_finite() || !finite3(&fix.pos_std_ned) || fix.pos_std_ned.iter().any(|s| *s < 0.0) {
        return Err(RejectReason::NonFinite);
    }
    if let Some(v) = &fix.v_ned {
        if cfg.fuse_velocity && (!finite3(v) || !finite3(&fix.vel_std_ned) || fix.vel_std_ned.iter().any(|s| *s < 0.0)) {
            return Err(RejectReason::NonFinite);
        }
    }
    let pos_ok = fix.pos.lat_rad.abs() <= std::f64::consts::FRAC_PI_2 && (-2e4..=1e6).contains(&fix.pos.h_m) && fix.pos_std_ned.iter().all(|s| *s <= 1e6);
    let vel_ok = match fix.v_ned {
        Some(v) if cfg.fuse_velocity => v.norm() <= 1e4 && fix.vel_std_ned.iter().all(|s| *s <= 1e6),
        _ => true,
    };
    if !pos_ok || !vel_ok {
        return Err(RejectReason::OutOfRange);
    }
    if cfg.reject_jammed && fix.jam != JamState::Ok {
        return Err(RejectReason::Quality(QualityFail::Jammed));
    }
    if cfg.req_eph_m > 0.0 && fix.eph() > cfg.req_eph_m {
        return Err(RejectReason::Quality(QualityFail::Eph));
    }
    if cfg.req_epv_m > 0.0 && fix.epv() > cfg.req_epv_m {
        return Err(RejectReason::Quality(QualityFail::Epv));
    }
    if cfg.req_sacc_m_s > 0.0 && fix.v_ned.is_some() && speed_accuracy(fix) > cfg.req_sacc_m_s {
        return Err(RejectReason::Quality(QualityFail::Sacc));
    }
    if cfg.req_nsats > 0 && fix.num_sats < cfg.req_nsats {
        return Err(RejectReason::Quality(QualityFail::NumSats));
    }
    Ok(())
}

/// PX4 test ratio `y^2 / (gate^2 S)` (0 with an infinite gate: no gate).
#[inline]
pub fn test_ratio(y: f64, s: f64, gate_sigma: f64) -> f64 {
    if gate_sigma == f64::INFINITY {
        0.0
    } else if s > 0.0 && s.is_finite() {
        y * y / (gate_sigma * gate_sigma * s)
    } else {
        f64::INFINITY
    }
}

/// Three scalar measurement rows with their innovations and noise variances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Meas3<const N: usize> {
    pub h: [SVector<f64, N>; 3],
    pub y: Vector3<f64>,
    pub r: Vector3<f64>,
}

/// Antenna position measurement. `dt_off_s` = fix time - filter time: the
/// prediction is extrapolated with the estimated velocity.
#[allow(clippy::too_many_arguments)]
pub fn position_measurement<const N: usize>(
    pos: &Geodetic,
    v_ned: &Vector3<f64>,
    c_nb: &Matrix3<f64>,
    lever_b: &Vector3<f64>,
    fix: &GpsFix,
    dt_off_s: f64,
    floor_m: f64,
) -> Meas3<N> {
    let cl = c_nb * lever_b;
    let pred = pos.offset_ned(&(cl + v_ned * dt_off_s));
    let y = fix.pos.ned_from(&pred);
    let h_att = -skew(&cl);
    let mut h = [SVector::<f64, N>::zeros(); 3];
    for (i, hi) in h.iter_mut().enumerate() {
        hi[P + i] = 1.0;
        for k in 0..3 {
            hi[ATT + k] = h_att[(i, k)];
        }
    }
    let r = fix.pos_std_ned.map(|s| s.max(floor_m).powi(2));
    Meas3 { h, y, r }
}

/// Antenna velocity measurement (fix must carry a velocity).
#[allow(clippy::too_many_arguments)]
pub fn velocity_measurement<const N: usize>(
    v_ned: &Vector3<f64>,
    c_nb: &Matrix3<f64>,
    omega_ib_b: &Vector3<f64>,
    omega_ie_n: &Vector3<f64>,
    lever_b: &Vector3<f64>,
    z_v_ned: &Vector3<f64>,
    std_ned: &Vector3<f64>,
    floor_m_s: f64,
) -> Meas3<N> {
    let cl = c_nb * lever_b;
    let c_wl = c_nb * omega_ib_b.cross(lever_b);
    let pred = v_ned + c_wl - omega_ie_n.cross(&cl);
    let y = z_v_ned - pred;
    let h_att = -skew(&c_wl) + skew(omega_ie_n) * skew(&cl);
    let h_bg = c_nb * skew(lever_b);
    let mut h = [SVector::<f64, N>::zeros(); 3];
    for (i, hi) in h.iter_mut().enumerate() {
        hi[V + i] = 1.0;
        for k in 0..3 {
            hi[ATT + k] = h_att[(i, k)];
            hi[BG + k] = h_bg[(i, k)];
        }
    }
    let r = std_ned.map(|s| s.max(floor_m_s).powi(2));
    Meas3 { h, y, r }
}

/// Timers of the aiding logic (all in fix time).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AidingTimers {
    /// Last horizontal-position fusion (or initialisation / reset).
    pub last_hpos_fused_ns: Option<TimeNs>,
    /// Last fix that reached the gate (passed the checks, healthy, in time).
    pub last_usable_ns: Option<TimeNs>,
    /// Start of the current run of fixes passing the quality checks.
    pub healthy_since_ns: Option<TimeNs>,
    /// Start of continuous gate rejection per group: horizontal position,
    /// vertical position, velocity.
    pub reject_since_ns: [Option<TimeNs>; 3],
}

/// Gate groups.
pub const G_HPOS: usize = 0;
pub const G_VPOS: usize = 1;
pub const G_VEL: usize = 2;

fn secs(a: TimeNs, b: TimeNs) -> f64 {
    (a as f64 - b as f64) * 1e-9
}

impl AidingTimers {
    /// Record a fix that passed the checks; `Err(NotYetHealthy)` until the
    /// checks have passed for `min_healthy_s`.
    pub fn on_quality_pass(&mut self, now: TimeNs, cfg: &GpsAidingConfig) -> Result<(), RejectReason> {
        let since = *self.healthy_since_ns.get_or_insert(now);
        if secs(now, since) + 1e-9 < cfg.min_healthy_s {
            Err(RejectReason::NotYetHealthy)
        } else {
            Ok(())
        }
    }

    pub fn on_quality_fail(&mut self) {
        self.healthy_since_ns = None;
    }

    /// Seconds since horizontal position was last fused.
    pub fn since_hpos_fused_s(&self, now: TimeNs) -> Option<f64> {
        self.last_hpos_fused_ns.map(|t| secs(now, t))
    }

    /// Decide what to do with a usable fix given which gate groups passed
    /// (`present\[g\]` false for groups not fused at all). Updates the
    /// rejection timers and the last-usable time. Returns `Some(reason)` when
    /// position and velocity must be reset to the fix instead of fusing it.
    pub fn decide(&mut self, now: TimeNs, present: [bool; 3], pass: [bool; 3], cfg: &GpsAidingConfig) -> Option<ResetReason> {
        let outage = self.last_usable_ns.is_none_or(|t| secs(now, t) > cfg.dead_reckoning_timeout_s);
        let dead_reckoning = self.since_hpos_fused_s(now).is_none_or(|s| s > cfg.dead_reckoning_timeout_s);
        self.last_usable_ns = Some(now);
        let mut any_fail = false;
        let mut persistent = false;
        for g in 0..3 {
            if present[g] && !pass[g] {
                any_fail = true;
                let since = *self.reject_since_ns[g].get_or_insert(now);
                if secs(now, since) + 1e-9 >= cfg.gate_reset_timeout_s {
                    persistent = true;
                }
            } else {
                self.reject_since_ns[g] = None;
            }
        }
        let long_outage = outage && self.since_hpos_fused_s(now).is_some_and(|s| s > cfg.outage_reset_timeout_s);
        let reason = if !cfg.resets {
            None
        } else if long_outage {
            Some(ResetReason::AidingTimeout)
        } else if !any_fail {
            None
        } else if outage && dead_reckoning {
            Some(ResetReason::RecoveryAfterOutage)
        } else if persistent {
            Some(ResetReason::PersistentRejection)
        } else {
            None
        };
        if reason.is_some() {
            self.reject_since_ns = [None; 3];
            self.last_hpos_fused_ns = Some(now);
        }
        reason
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix() -> GpsFix {
        GpsFix {
            t_ns: 0,
            status: FixStatus::Fix,
            pos: Geodetic::from_deg(47.0, 8.0, 500.0),
            pos_std_ned: Vector3::new(0.2, 0.2, 0.5),
            v_ned: Some(Vector3::zeros()),
            vel_std_ned: Vector3::new(0.06, 0.06, 0.158),
            num_sats: 10,
            jam: JamState::Ok,
        }
    }

    #[test]
    fn quality_checks_follow_ekf2_thresholds() {
        let c = GpsAidingConfig::default();
        assert_eq!(check_fix(&fix(), &c), Ok(()));
        let mut f = fix();
        f.pos_std_ned = Vector3::new(2.2, 2.2, 0.5); // eph 3.11 > 3
        assert_eq!(check_fix(&f, &c), Err(RejectReason::Quality(QualityFail::Eph)));
        let mut f = fix();
        f.num_sats = 5;
        assert_eq!(check_fix(&f, &c), Err(RejectReason::Quality(QualityFail::NumSats)));
        let mut f = fix();
        f.vel_std_ned.z = 0.6;
        assert_eq!(check_fix(&f, &c), Err(RejectReason::Quality(QualityFail::Sacc)));
        let mut f = fix();
        f.pos_std_ned.z = 5.1;
        assert_eq!(check_fix(&f, &c), Err(RejectReason::Quality(QualityFail::Epv)));
        let mut f = fix();
        f.pos.h_m = f64::NAN;
        assert_eq!(check_fix(&f, &c), Err(RejectReason::NonFinite));
        let mut f = fix();
        f.pos.lat_rad = 2.0;
        assert_eq!(check_fix(&f, &c), Err(RejectReason::OutOfRange));
        let mut f = fix();
        f.v_ned = Some(Vector3::new(3e4, 0.0, 0.0));
        assert_eq!(check_fix(&f, &c), Err(RejectReason::OutOfRange));
        let mut f = fix();
        f.status = FixStatus::NoFix;
        assert_eq!(check_fix(&f, &c), Err(RejectReason::NoFix));
        // A degraded ("garbage") fix: honest 30 m std, 4 satellites, jamming reported.
        let mut f = fix();
        f.pos_std_ned = Vector3::new(21.0, 21.0, 40.0);
        f.num_sats = 4;
        f.jam = JamState::Degraded;
        assert_eq!(check_fix(&f, &c), Err(RejectReason::Quality(QualityFail::Jammed)));
        let c2 = GpsAidingConfig { reject_jammed: false, ..c };
        assert_eq!(check_fix(&f, &c2), Err(RejectReason::Quality(QualityFail::Eph)));
        let c3 = GpsAidingConfig { reject_jammed: false, req_eph_m: 0.0, req_epv_m: 0.0, req_nsats: 0, ..c };
        assert_eq!(check_fix(&f, &c3), Ok(()));
    }

    #[test]
    fn reset_policy() {
        let c = GpsAidingConfig::default();
        let s = |x: f64| (x * 1e9) as TimeNs;
        let all = [true; 3];
        let mut t = AidingTimers { last_hpos_fused_ns: Some(s(10.0)), last_usable_ns: Some(s(10.0)), ..Default::default() };
        // Healthy, a gate failure is rejected...
        assert_eq!(t.decide(s(10.1), all, [false, true, true], &c), None);
        // ... continuously until gate_reset_timeout_s, then reset once.
        for k in 2..70 {
            assert_eq!(t.decide(s(10.0 + 0.1 * k as f64), all, [false, true, true], &c), None, "k={k}");
        }
        assert_eq!(t.decide(s(17.15), all, [false, true, true], &c), Some(ResetReason::PersistentRejection));
        assert_eq!(t.decide(s(17.2), all, all, &c), None);
        // An outage of 3 s, then a fix failing the gate: immediate reset.
        assert_eq!(t.decide(s(20.2), all, [false, true, true], &c), Some(ResetReason::RecoveryAfterOutage));
        // After an outage a passing fix is fused normally.
        t.last_hpos_fused_ns = Some(s(20.2));
        assert_eq!(t.decide(s(25.0), all, all, &c), None);
    }

    #[test]
    fn a_long_outage_ends_with_one_reset_even_inside_the_gate() {
        // GIVEN a filter that last fused at 10 s, then no usable fix (jammed)
        let c = GpsAidingConfig::default();
        let s = |x: f64| (x * 1e9) as TimeNs;
        let all = [true; 3];
        let fresh = || AidingTimers { last_hpos_fused_ns: Some(s(10.0)), last_usable_ns: Some(s(10.0)), ..Default::default() };
        // WHEN GPS comes back after 6.9 s (shorter than outage_reset_timeout_s) inside the gate
        // THEN it is fused, no reset
        assert_eq!(fresh().decide(s(16.9), all, all, &c), None);
        // WHEN it comes back after 7.1 s inside the gate
        // THEN position and velocity are reset once, and the next fix is fused normally
        let mut t = fresh();
        assert_eq!(t.decide(s(17.1), all, all, &c), Some(ResetReason::AidingTimeout));
        assert_eq!(t.decide(s(17.2), all, all, &c), None);
        assert_eq!(t.decide(s(17.3), all, [false, true, true], &c), None);
        // AND fixes that were usable but gate-rejected (no outage) are not an
        // outage: they follow the persistent-rejection rule.
        let mut t = fresh();
        for k in 1..=71 {
            let r = t.decide(s(10.0 + 0.1 * k as f64), all, [false, true, true], &c);
            assert_ne!(r, Some(ResetReason::AidingTimeout), "k={k}");
        }
        // A shorter configured timeout applies.
        let c2 = GpsAidingConfig { outage_reset_timeout_s: 3.0, ..c };
        assert_eq!(fresh().decide(s(13.5), all, all, &c2), Some(ResetReason::AidingTimeout));
    }
}
