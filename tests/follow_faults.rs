//! Faulty truth: gaps and staleness, time reversal, duplicates, non-finite and
//! absurd values, a restarted stream; nothing bad reaches a sensor sample,
//! and the truth resumes when good data returns.

mod follow_support;

use follow_support::*;
use ins_gps_sim::config::{FrameConvention, SimConfig, TruthConfig, VelocityFrame, VelocitySource};
use ins_gps_sim::sim::engine::{Poll, Sensor, SimEvent, Simulator};
use ins_gps_sim::sim::follow::{self, Accepted, FollowConfigError, FollowTruth, ImuTruthSample, OdometrySample, Stream, TruthFault};
use ins_gps_sim::types::{TimeNs, TruthAvailability, TruthSource};
use nalgebra::{Quaternion, Vector3};

const RATE: f64 = 50.0;

fn cfg() -> TruthConfig {
    follow_config(FrameConvention::EnuFlu, VelocitySource::Position, VelocityFrame::Body, false)
}

fn odo(t: f64) -> OdometrySample {
    odometry(&Circle::default(), t, FrameConvention::EnuFlu, VelocityFrame::Body)
}

fn sample_times(t0: f64, t1: f64) -> Vec<f64> {
    let (k0, k1) = ((t0 * RATE).round() as i64, (t1 * RATE).round() as i64);
    (k0..=k1).map(|k| k as f64 / RATE).collect()
}

fn sim_cfg() -> SimConfig {
    SimConfig { imu: ins_gps_sim::config::ImuModelConfig::default(), truth: cfg(), ..Default::default() }
}

/// Poll until the simulator waits; returns the events and the skipped slots.
fn drain(sim: &mut Simulator) -> (Vec<SimEvent>, Vec<(TimeNs, Sensor)>) {
    let (mut ev, mut skipped) = (Vec::new(), Vec::new());
    loop {
        match sim.poll() {
            Poll::Event(Ok(e)) => ev.push(e),
            Poll::Event(Err(e)) => panic!("rejected sample: {e}"),
            Poll::Skipped { t_ns, sensor } => skipped.push((t_ns, sensor)),
            Poll::Pending { .. } => return (ev, skipped),
        }
    }
}

fn all_finite(e: &SimEvent) -> bool {
    match e {
        SimEvent::Imu { sample, .. } => sample.is_finite(),
        SimEvent::Gps { fix, .. } => fix.pos.is_finite() && fix.v_ned.is_some_and(|v| v.iter().all(|x| x.is_finite())),
    }
}

/// GIVEN truth for 2 s, WHEN it stops, THEN the simulator waits (no sample
/// past the truth), the stream is reported stale once, after the timeout and
/// not before; WHEN it resumes 3 s later, THEN exactly the slots of the gap
/// (and of the first W of the stream) are skipped, every other slot is
/// produced, and the schedule keeps its phase.
#[test]
fn gap_goes_stale_then_resumes() {
    let follow = FollowTruth::new(&cfg()).unwrap();
    let h = follow.handle();
    let mut sim = Simulator::with_truth(sim_cfg(), Box::new(follow)).unwrap();
    // Before any truth: waiting, not skipping.
    assert!(matches!(sim.poll(), Poll::Pending { t_ns: 0 }));
    let (mut events, mut skipped) = (Vec::new(), Vec::new());
    for t in sample_times(0.0, 2.0) {
        h.push_odometry(&odo(t)).unwrap();
        let (e, s) = drain(&mut sim);
        events.extend(e);
        skipped.extend(s);
    }
    let w_ns = (cfg().smoothing_window_s / 2.0 * 1e9).round() as TimeNs;
    let last_before = events.last().unwrap().t_ns();
    let valid = h.status().valid_until_ns.unwrap();
    assert_eq!(valid, 2_000_000_000 - w_ns);
    assert!(last_before <= valid, "{last_before} {valid}");
    // WHEN no more truth arrives: still pending, no sample.
    assert!(matches!(sim.poll(), Poll::Pending { .. }));
    let newest = stamp(2.0);
    let timeout_ns = (cfg().timeout_s * 1e9) as i64;
    assert_eq!(h.check_stale(newest + timeout_ns), None, "not stale at exactly the timeout");
    let f = h.check_stale(newest + timeout_ns + 1_000_000).expect("stale after the timeout");
    assert!(matches!(f, TruthFault::Stale { stream: Stream::Odometry, .. }), "{f}");
    assert!(f.to_string().contains("stale"), "{f}");
    assert_eq!(h.check_stale(newest + 2 * timeout_ns), None, "reported once per episode");
    assert!(h.status().stale);
    assert_eq!(h.counters().stale_episodes, 1);
    assert!(matches!(sim.poll(), Poll::Pending { .. }));

    // WHEN the truth resumes at 5 s.
    let times = sample_times(5.0, 8.0);
    let first = h.push_odometry(&odo(times[0])).unwrap();
    assert!(matches!(first, Accepted::Resumed { gap_ns } if gap_ns == 3_000_000_000), "{first:?}");
    assert!(!h.status().stale);
    let (e, s) = drain(&mut sim);
    events.extend(e);
    skipped.extend(s);
    for &t in &times[1..] {
        h.push_odometry(&odo(t)).unwrap();
        let (e, s) = drain(&mut sim);
        events.extend(e);
        skipped.extend(s);
    }
    let resume_ns = 5_000_000_000 + w_ns;
    assert!(events.iter().all(|e| e.t_ns() <= last_before || e.t_ns() >= resume_ns));
    assert!(events.iter().any(|e| e.t_ns() == resume_ns), "output resumes at 5 s + W");
    // Every slot up to the last event is either produced or skipped, and the
    // skipped ones are exactly those in [0, W) and in the gap.
    let end = events.last().unwrap().t_ns();
    for (sensor, period) in [(Sensor::Imu, 4_000_000u64), (Sensor::Gps, 100_000_000)] {
        let made: Vec<TimeNs> = events
            .iter()
            .filter(|e| matches!((e, sensor), (SimEvent::Imu { .. }, Sensor::Imu) | (SimEvent::Gps { .. }, Sensor::Gps)))
            .map(|e| e.t_ns())
            .collect();
        let skip: Vec<TimeNs> = skipped.iter().filter(|s| s.1 == sensor).map(|s| s.0).collect();
        let mut all: Vec<TimeNs> = made.iter().chain(&skip).copied().collect();
        all.sort_unstable();
        let slots: Vec<TimeNs> = (0..).map(|k| k * period).take_while(|&t| t <= end).collect();
        assert_eq!(all, slots, "{sensor:?}: every slot once, same phase");
        assert!(skip.iter().all(|&t| t < w_ns || (t > last_before && t < resume_ns)), "{sensor:?}");
    }
    assert_eq!(sim.counters().truth_unavailable, skipped.len() as u64);
    assert!(events.iter().all(all_finite));
    assert_eq!(h.counters().gaps, 1);
}

/// Run the same stream into two followers, one with a bad sample inserted;
/// the bad one must be refused and leave the truth bit-identical.
fn refused_without_trace(bad: OdometrySample, at: f64) -> TruthFault {
    let clean = FollowTruth::new(&cfg()).unwrap();
    let dirty = FollowTruth::new(&cfg()).unwrap();
    let mut fault = None;
    for t in sample_times(0.0, 2.0) {
        clean.handle().push_odometry(&odo(t)).unwrap();
        dirty.handle().push_odometry(&odo(t)).unwrap();
        if (t - at).abs() < 1e-9 {
            fault = Some(dirty.handle().push_odometry(&bad).unwrap_err());
        }
    }
    let (mut a, mut b) = (clean, dirty);
    for k in 0..400u64 {
        let t = k * 4_000_000;
        assert_eq!(a.availability(t), b.availability(t));
        if a.availability(t) == TruthAvailability::Ready {
            assert_eq!(a.state_at(t), b.state_at(t), "t = {t}");
        }
    }
    assert_eq!(b.handle().counters().odometry_accepted, a.handle().counters().odometry_accepted);
    fault.unwrap()
}

/// A stamp before the newest is a time reversal: refused, counted, no trace.
/// The same stamp again is a duplicate.
#[test]
fn time_reversal_and_duplicate_are_dropped() {
    let f = refused_without_trace(odo(0.5), 1.0);
    assert!(matches!(f, TruthFault::TimeReversal { stream: Stream::Odometry, stamp_ns, newest_ns } if stamp_ns == stamp(0.5) && newest_ns == stamp(1.0)), "{f}");
    assert!(f.to_string().contains("backwards by 0.5"), "{f}");
    let f = refused_without_trace(Circle { radius: 6.0, ..Default::default() }.odometry_at(1.0), 1.0);
    assert!(matches!(f, TruthFault::DuplicateStamp { .. }), "{f}");

    let t = FollowTruth::new(&cfg()).unwrap();
    let h = t.handle();
    h.push_odometry(&odo(0.0)).unwrap();
    h.push_odometry(&odo(0.02)).unwrap();
    assert!(h.push_odometry(&odo(0.01)).is_err());
    assert!(h.push_odometry(&odo(0.02)).is_err());
    let c = h.counters();
    assert_eq!((c.time_reversals, c.duplicate_stamps, c.rejected(), c.odometry_accepted), (1, 1, 2, 2));
    assert!(matches!(h.status().last_fault, Some(TruthFault::DuplicateStamp { .. })));
}

trait OdometryAt {
    fn odometry_at(&self, t: f64) -> OdometrySample;
}
impl OdometryAt for Circle {
    fn odometry_at(&self, t: f64) -> OdometrySample {
        odometry(self, t, FrameConvention::EnuFlu, VelocityFrame::Body)
    }
}

/// NaN or infinity in any field of an odometry or IMU sample: refused,
/// counted (+1 each), no trace.
#[test]
fn non_finite_values_are_dropped() {
    let mut n = 0;
    for bad_value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for field in 0..13 {
            let mut s = odo(1.0);
            match field {
                0..=2 => s.position[field] = bad_value,
                3..=6 => s.orientation.coords[field - 3] = bad_value,
                7..=9 => s.linear_velocity[field - 7] = bad_value,
                _ => s.angular_velocity[field - 10] = bad_value,
            }
            // The good sample at 1.0 is replaced by the bad one in the dirty stream.
            let clean = FollowTruth::new(&cfg()).unwrap();
            let dirty = FollowTruth::new(&cfg()).unwrap();
            for t in sample_times(0.0, 2.0) {
                if (t - 1.0).abs() > 1e-9 {
                    clean.handle().push_odometry(&odo(t)).unwrap();
                    dirty.handle().push_odometry(&odo(t)).unwrap();
                } else {
                    let f = dirty.handle().push_odometry(&s).unwrap_err();
                    assert!(matches!(f, TruthFault::NonFinite { stream: Stream::Odometry, .. }), "{f}");
                    assert!(f.to_string().contains("non-finite"), "{f}");
                }
            }
            assert_eq!(dirty.handle().counters().non_finite, 1);
            let (mut a, mut b) = (clean, dirty);
            for k in 0..500u64 {
                let t = k * 4_000_000;
                assert_eq!(a.availability(t), b.availability(t), "field {field}");
                if a.availability(t) == TruthAvailability::Ready {
                    let s = b.state_at(t);
                    assert_eq!(a.state_at(t), s);
                }
            }
            n += 1;
        }
    }
    assert_eq!(n, 39);

    // IMU: each of the 6 values.
    let c = follow_config(FrameConvention::EnuFlu, VelocitySource::Position, VelocityFrame::Body, true);
    let t = FollowTruth::new(&c).unwrap();
    let h = t.handle();
    h.push_odometry(&odo(0.0)).unwrap();
    let good = ImuTruthSample { stamp_ns: stamp(0.0), angular_velocity: Vector3::new(0.1, 0.2, 0.3), linear_acceleration: Vector3::new(0.0, 0.0, 9.8) };
    for field in 0..6 {
        let mut s = good;
        if field < 3 {
            s.angular_velocity[field] = f64::NAN;
        } else {
            s.linear_acceleration[field - 3] = f64::NAN;
        }
        assert!(matches!(h.push_imu(&s), Err(TruthFault::NonFinite { stream: Stream::Imu, .. })));
    }
    assert_eq!(h.counters().non_finite, 6);
    assert_eq!(h.counters().imu_accepted, 0);
    assert_eq!(h.push_imu(&good), Ok(Accepted::Sample));
}

/// Not a rotation, or absurd position / velocity: refused.
#[test]
fn absurd_values_are_dropped() {
    let zero_q = OdometrySample { orientation: Quaternion::new(0.0, 0.0, 0.0, 0.0), ..odo(1.0) };
    assert!(matches!(refused_without_trace(zero_q, 0.98), TruthFault::BadQuaternion { norm, .. } if norm == 0.0));
    let mut two = odo(1.0);
    two.orientation *= 2.0;
    assert!(matches!(refused_without_trace(two, 0.98), TruthFault::BadQuaternion { .. }));
    let far = OdometrySample { position: Vector3::new(2e6, 0.0, 0.0), ..odo(1.0) };
    assert!(matches!(refused_without_trace(far, 0.98), TruthFault::OutOfRange { field: "position", .. }));
    let fast = OdometrySample { linear_velocity: Vector3::new(0.0, 2e4, 0.0), ..odo(1.0) };
    assert!(matches!(refused_without_trace(fast, 0.98), TruthFault::OutOfRange { field: "linear velocity", .. }));
    // A slightly unnormalised quaternion (1e-3) is fine: normalised.
    let t = FollowTruth::new(&cfg()).unwrap();
    let mut s = odo(0.0);
    s.orientation *= 1.001;
    assert_eq!(t.handle().push_odometry(&s), Ok(Accepted::First));
}

/// GIVEN a stream for 3 s, WHEN the simulator restarts (stamps start again
/// from the beginning), THEN the first backward samples are refused as time
/// reversals until they have run forward for the timeout; then the stream is
/// re-anchored: simulator time continues after the old data, stamps map to
/// the new stream, the truth is the new flight's, and samples resume.
#[test]
fn restarted_stream_is_reanchored() {
    let follow = FollowTruth::new(&cfg()).unwrap();
    let h = follow.handle();
    let mut sim = Simulator::with_truth(sim_cfg(), Box::new(follow)).unwrap();
    for t in sample_times(0.0, 3.0) {
        h.push_odometry(&odo(t)).unwrap();
        drain(&mut sim);
    }
    let before = sim.now_ns();
    let timeout = cfg().timeout_s;
    let mut restarted_at = None;
    let mut reversals = 0;
    let mut events_after = Vec::new();
    for t in sample_times(0.0, 4.0) {
        match h.push_odometry(&odo(t)) {
            Err(TruthFault::TimeReversal { .. }) => {
                assert!(restarted_at.is_none());
                reversals += 1;
            }
            Ok(Accepted::Restarted { t_ns }) => {
                assert!((t - timeout).abs() < 1e-9, "restart after the timeout's worth of stamps, at {t}");
                assert!(t_ns > 3_000_000_000, "simulator time continues: {t_ns}");
                restarted_at = Some((t, t_ns));
            }
            Ok(Accepted::Sample) => assert!(restarted_at.is_some()),
            other => panic!("{t}: {other:?}"),
        }
        let (e, _) = drain(&mut sim);
        assert!(e.iter().all(all_finite));
        events_after.extend(e);
    }
    let (t_restart, t_ns_restart) = restarted_at.expect("restart detected");
    assert_eq!(reversals as f64, (timeout * RATE).round());
    let c = h.counters();
    assert_eq!((c.restarts, c.time_reversals), (1, reversals));
    // Stamps: the new stream's after the restart, the old one's before.
    assert_eq!(h.ros_stamp_ns(t_ns_restart), Some(stamp(t_restart)));
    assert_eq!(h.ros_stamp_ns(1_000_000_000), Some(stamp(1.0)), "old times keep the old mapping");
    assert!(sim.now_ns() > before);
    // The truth after the restart is the new flight at the new stamps.
    let after: Vec<SimEvent> = events_after.into_iter().filter(|e| e.t_ns() > t_ns_restart).collect();
    assert!(after.len() > 500, "{}", after.len());
    for e in &after {
        let SimEvent::Imu { truth, .. } = e else { continue };
        let t = t_of_stamp(h.ros_stamp_ns(truth.t_ns).unwrap());
        let x = expected(&Circle::default(), t);
        assert!((truth.pos.to_ecef() - x.r_e).norm() < 1e-6, "t = {t}");
        assert!((truth.f_ib_b - x.f_ib_b).norm() < 1e-4, "t = {t}");
    }
}

/// `state_at` where the truth is not ready gives NaN, and `Simulator::step`
/// (the driver that does not poll) rejects it instead of making a sample.
#[test]
fn step_without_poll_never_uses_bad_truth() {
    let follow = FollowTruth::new(&cfg()).unwrap();
    let h = follow.handle();
    for t in sample_times(0.0, 1.0) {
        h.push_odometry(&odo(t)).unwrap();
    }
    let mut sim = Simulator::with_truth(sim_cfg(), Box::new(follow)).unwrap();
    // t = 0 is unavailable (within W of the start): step rejects it.
    let r = sim.step();
    assert!(r.is_err(), "{r:?}");
    assert_eq!(sim.counters().rejected_non_finite, 1);
    // An IMU sample before the first odometry is ignored, not an error.
    let c = follow_config(FrameConvention::EnuFlu, VelocitySource::Position, VelocityFrame::Body, true);
    let t = FollowTruth::new(&c).unwrap();
    let imu = ImuTruthSample { stamp_ns: 5, angular_velocity: Vector3::zeros(), linear_acceleration: Vector3::zeros() };
    assert_eq!(t.handle().push_imu(&imu), Ok(Accepted::Ignored));
    assert_eq!(t.handle().counters().imu_ignored, 1);
}

/// Truth configuration errors name the setting.
#[test]
fn config_validation() {
    assert!(follow::validate(&cfg()).is_ok());
    let bad = TruthConfig { origin_lat_deg: 95.0, ..cfg() };
    assert!(matches!(FollowTruth::new(&bad), Err(FollowConfigError::Origin(_))));
    let bad = TruthConfig { smoothing_window_s: f64::NAN, ..cfg() };
    let e = FollowTruth::new(&bad).unwrap_err().to_string();
    assert!(e.contains("truth.smoothing_window_s"), "{e}");
    let bad = TruthConfig { smoothing_degree: 7, ..cfg() };
    assert!(matches!(FollowTruth::new(&bad), Err(FollowConfigError::Degree(7))));
    let bad = TruthConfig { timeout_s: 0.0, ..cfg() };
    assert!(FollowTruth::new(&bad).unwrap_err().to_string().contains("truth.timeout_s"));
}

/// One lost message (40 ms spacing at 50 Hz, = W) is bridged: the truth stays
/// ready and close to the closed form. Two lost (60 ms > W) make a gap,
/// reported by `push_odometry` without any stale check: the times whose
/// interpolation or window would span it are unavailable, the rest ready.
#[test]
fn lost_messages_bridged_or_gap() {
    let circle = Circle::default();
    let w = cfg().smoothing_window_s / 2.0;
    for (lost, gap) in [(vec![1.0], false), (vec![1.0, 1.02], true)] {
        let mut truth = FollowTruth::new(&cfg()).unwrap();
        let h = truth.handle();
        for t in sample_times(0.0, 2.0) {
            if lost.iter().any(|l| (l - t).abs() < 1e-9) {
                continue;
            }
            let r = h.push_odometry(&odo(t)).unwrap();
            let after_loss = (t - lost.last().unwrap() - 0.02).abs() < 1e-9;
            assert_eq!(matches!(r, Accepted::AfterGap { .. }), gap && after_loss, "t = {t}: {r:?}");
        }
        assert_eq!(h.counters().gaps, u64::from(gap));
        let (t_before, t_after) = (lost[0] - 0.02, lost.last().unwrap() + 0.02);
        for k in 10..=490u64 {
            let t_ns = k * 4_000_000;
            let t = t_ns as f64 * 1e-9;
            // With a gap, unavailable where the bracket spans it or the window
            // of a bracketing sample would: the open interval
            // (t_before - W, t_after + W) (at its ends t is a sample whose
            // window just reaches the gap's edge sample).
            let blocked = gap && t > t_before - w + 1e-9 && t < t_after + w - 1e-9;
            let a = truth.availability(t_ns);
            if blocked {
                assert_eq!(a, TruthAvailability::Unavailable, "t = {t}");
                continue;
            }
            assert_eq!(a, TruthAvailability::Ready, "t = {t}");
            let s = truth.state_at(t_ns);
            let x = expected(&circle, t);
            assert!((s.f_ib_b - x.f_ib_b).norm() < 2e-3 && (s.omega_ib_b - x.omega_ib_b).norm() < 1e-3, "t = {t}: {} {}", (s.f_ib_b - x.f_ib_b).norm(), (s.omega_ib_b - x.omega_ib_b).norm());
        }
    }
}

/// A forward jump of the stamps by 11.6 days (a bogus clock, or a clock
/// switch): re-anchored, so the simulator skips only the slots of a short
/// gap instead of every slot of the jump; the output resumes with the jumped
/// stamps and the schedule keeps its phase to them. An IMU sample that runs
/// that far ahead of the odometry is ignored.
#[test]
fn huge_forward_jump_is_reanchored() {
    const JUMP: i64 = 1_000_000_000_000_000;
    let follow = FollowTruth::new(&cfg()).unwrap();
    let h = follow.handle();
    let mut sim = Simulator::with_truth(sim_cfg(), Box::new(follow)).unwrap();
    for t in sample_times(0.0, 2.0) {
        h.push_odometry(&odo(t)).unwrap();
        drain(&mut sim);
    }
    let mut jumped = None;
    let (mut events, mut skipped) = (Vec::new(), 0usize);
    for t in sample_times(2.02, 4.0) {
        let r = h.push_odometry(&OdometrySample { stamp_ns: stamp(t) + JUMP, ..odo(t) }).unwrap();
        if let Accepted::JumpedForward { gap_ns, t_ns } = r {
            assert_eq!(gap_ns as i64, JUMP + 20_000_000);
            jumped = Some(t_ns);
        }
        let (e, s) = drain(&mut sim);
        events.extend(e);
        skipped += s.len();
    }
    let t_jump = jumped.expect("re-anchored");
    assert_eq!(h.counters().forward_jumps, 1);
    assert_eq!(h.ros_stamp_ns(t_jump), Some(stamp(2.02) + JUMP));
    // Skipped: the slots of at most max(timeout, W) + 1 s + W, at 250 + 10
    // Hz, not of 11.6 days.
    let w = cfg().smoothing_window_s / 2.0;
    let most = ((cfg().timeout_s + 1.0 + 2.0 * w) * 260.0) as usize + 3;
    assert!(skipped <= most, "skipped {skipped}, at most {most} expected");
    assert!(events.len() > 300 && events.iter().all(all_finite));
    let w_ns = (w * 1e9).round() as TimeNs;
    assert_eq!(events.first().unwrap().t_ns().div_ceil(4_000_000) * 4_000_000, events.first().unwrap().t_ns());
    assert!(events.first().unwrap().t_ns() >= t_jump + w_ns);
    for e in &events {
        let stamp_ns = h.ros_stamp_ns(e.t_ns()).unwrap();
        // Same phase to the stamps as before the jump: IMU on the stamps' 4 ms grid.
        assert_eq!((stamp_ns - STAMP0_NS - JUMP).rem_euclid(4_000_000), 0);
        let t = t_of_stamp(stamp_ns - JUMP);
        if let SimEvent::Gps { truth, .. } = e {
            assert!((truth.pos.to_ecef() - expected(&Circle::default(), t).r_e).norm() < 1e-6);
        }
    }
    // IMU far ahead of the odometry: ignored.
    let c = follow_config(FrameConvention::EnuFlu, VelocitySource::Position, VelocityFrame::Body, true);
    let f = FollowTruth::new(&c).unwrap();
    f.handle().push_odometry(&odo(0.0)).unwrap();
    let imu = ImuTruthSample { stamp_ns: stamp(0.0) + JUMP, angular_velocity: Vector3::zeros(), linear_acceleration: Vector3::zeros() };
    assert_eq!(f.handle().push_imu(&imu), Ok(Accepted::Ignored));
}

/// GIVEN a stream reported stale (1 s behind), WHEN it catches up with its
/// backlog (samples already older than the timeout when they arrive, checked
/// in between as the diagnostics timer does), THEN it stays one stale
/// episode (no flapping: the flag was cleared by each old sample before, and
/// one 1 s lag gave 40 episodes), and it ends with the first fresh sample.
#[test]
fn a_lagging_stream_catching_up_is_one_stale_episode() {
    let follow = FollowTruth::new(&cfg()).unwrap();
    let h = follow.handle();
    for t in sample_times(0.0, 2.0) {
        h.push_odometry(&odo(t)).unwrap();
    }
    let timeout_ns = (cfg().timeout_s * 1e9) as i64;
    // ROS time runs on to 4.0 s while nothing arrives: stale once.
    let mut now = stamp(4.0);
    assert!(h.check_stale(now).is_some());
    // The backlog 2.02 .. 3.5 s arrives over the next 0.08 s, 10 samples per
    // check; each sample is older than the timeout at arrival.
    let backlog = sample_times(2.02, 3.5);
    for chunk in backlog.chunks(10) {
        for &t in chunk {
            let a = h.push_odometry(&odo(t)).unwrap();
            assert!(!matches!(a, Accepted::Resumed { .. }), "an old sample does not resume the stream: {a:?}");
            assert!(h.status().stale);
        }
        now += 10_000_000;
        assert_eq!(h.check_stale(now), None, "no new episode while catching up");
    }
    // The first fresh sample (within the timeout of the last check) ends it.
    let t_fresh = 3.9;
    assert!(i128::from(now) - i128::from(stamp(t_fresh)) <= i128::from(timeout_ns));
    let a = h.push_odometry(&odo(t_fresh)).unwrap();
    assert!(matches!(a, Accepted::Resumed { .. }), "{a:?}");
    assert!(!h.status().stale);
    assert_eq!(h.counters().stale_episodes, 1);
}
