//! ROS time: the system clock, or `/clock` when `use_sim_time` is true.
//!
//! - [`clock_task`] reads `/clock` (`rosgraph_msgs/Clock`, BEST_EFFORT
//!   reader, which matches reliable and best-effort writers: `ros_gz_bridge`,
//!   Gazebo's and rclpy's `/clock` publishers) into a watch channel of
//!   `Option<i64>` ns (`None` until the first message).
//! - [`RosClock`] is "now" for the node: the system clock, or the latest
//!   `/clock` value.
//! - [`SimTimePacing`] paces a built-in scenario on `/clock`: scenario time
//!   `t` is due when `clock >= origin + t`, `origin` the first `/clock`
//!   value ([`sim_time_due`]). Deadlines are absolute on the simulation's own
//!   clock, so the node follows a simulation that runs at 2x or 0.5x real
//!   time without drift, stops when `/clock` stops (paused simulation), and
//!   after a gap in `/clock` emits the overdue events back to back. A
//!   `/clock` that jumps backwards (simulation reset) holds the scenario
//!   until the clock is past the next event again.

use futures::StreamExt;
use ros2_client::Subscription;
use tokio::sync::watch;

use super::msgs::Clock;
use crate::types::TimeNs;

/// `/clock` value as ns (`builtin_interfaces/Time` folded: `sec * 1e9 + nanosec`).
pub fn clock_ns(m: &Clock) -> i64 {
    m.clock.to_nanos()
}

/// Whether scenario time `t_ns` is due at ROS time `clock_ns`, with scenario
/// time 0 at ROS time `origin_ns`: `clock >= origin + t` (no overflow: i128).
pub fn sim_time_due(clock_ns: i64, origin_ns: i64, t_ns: TimeNs) -> bool {
    i128::from(clock_ns) >= i128::from(origin_ns) + i128::from(t_ns)
}

/// Scenario time elapsed at ROS time `clock_ns` since `origin_ns` (0 before).
pub fn sim_elapsed_ns(clock_ns: i64, origin_ns: i64) -> TimeNs {
    u64::try_from(i128::from(clock_ns) - i128::from(origin_ns)).unwrap_or(0)
}

/// Read `/clock` until the subscription fails for good; every message
/// replaces the value in `tx` (the newest wins; values may go backwards
/// when the simulation is reset).
pub async fn clock_task(sub: Subscription<Clock>, tx: watch::Sender<Option<i64>>) {
    let mut errors = 0u64;
    let stream = sub.async_stream();
    futures::pin_mut!(stream);
    while let Some(r) = stream.next().await {
        match r {
            Ok((m, _)) => {
                let ns = clock_ns(&m);
                let first = tx.borrow().is_none();
                tx.send_replace(Some(ns));
                if first {
                    tracing::info!("first /clock: {:.3} s", ns as f64 * 1e-9);
                }
            }
            Err(e) => {
                errors += 1;
                if super::should_log(errors) {
                    tracing::warn!("reading /clock failed ({errors} so far): {e:?}");
                }
            }
        }
    }
}

/// The node's notion of "now" (ROS time).
#[derive(Debug, Clone)]
pub enum RosClock {
    /// The system clock (ns since the Unix epoch).
    Wall,
    /// `/clock`; `None` before its first message.
    Sim(watch::Receiver<Option<i64>>),
}

impl RosClock {
    /// Now [ns], `None` with sim time before the first `/clock`.
    pub fn now_ns(&self) -> Option<i64> {
        match self {
            RosClock::Wall => Some(ros2_client::builtin_interfaces::Time::now().to_nanos()),
            RosClock::Sim(rx) => *rx.borrow(),
        }
    }

    pub fn is_sim(&self) -> bool {
        matches!(self, RosClock::Sim(_))
    }

    /// Wait for the first value (immediately for the system clock) and return it.
    /// `None` if the `/clock` reader is gone.
    pub async fn first_ns(&mut self) -> Option<i64> {
        match self {
            RosClock::Wall => self.now_ns(),
            RosClock::Sim(rx) => rx.wait_for(|v| v.is_some()).await.ok().and_then(|v| *v),
        }
    }
}

/// Pacing a scenario on `/clock` (see the module docs).
#[derive(Debug, Clone)]
pub struct SimTimePacing {
    pub rx: watch::Receiver<Option<i64>>,
    /// `/clock` value at scenario time 0 [ns].
    pub origin_ns: i64,
}

impl SimTimePacing {
    pub fn is_due(&self, t_ns: TimeNs) -> bool {
        self.rx.borrow().is_some_and(|c| sim_time_due(c, self.origin_ns, t_ns))
    }

    /// Wait until scenario time `t_ns` is due (forever if `/clock` is gone).
    pub async fn wait_until(&mut self, t_ns: TimeNs) {
        loop {
            if self.rx.borrow_and_update().is_some_and(|c| sim_time_due(c, self.origin_ns, t_ns)) {
                return;
            }
            if self.rx.changed().await.is_err() {
                std::future::pending::<()>().await;
            }
        }
    }

    /// Scenario time elapsed on `/clock` [ns].
    pub fn elapsed_ns(&self) -> TimeNs {
        self.rx.borrow().map_or(0, |c| sim_elapsed_ns(c, self.origin_ns))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::super::msgs::Time;

    #[test]
    fn clock_message_to_ns() {
        assert_eq!(clock_ns(&Clock { clock: Time::new(12, 345_000_000) }), 12_345_000_000);
        assert_eq!(clock_ns(&Clock { clock: Time::new(0, 0) }), 0);
    }

    #[test]
    fn due_when_clock_reaches_origin_plus_t() {
        let origin = 5_000_000_000;
        assert!(sim_time_due(origin, origin, 0));
        assert!(!sim_time_due(origin + 3_999_999, origin, 4_000_000));
        assert!(sim_time_due(origin + 4_000_000, origin, 4_000_000));
        // No overflow at the ends of the ranges.
        assert!(!sim_time_due(i64::MAX, 0, u64::MAX));
        assert!(sim_time_due(i64::MAX, i64::MIN, u64::MAX));
        assert_eq!(sim_elapsed_ns(origin - 1, origin), 0);
        assert_eq!(sim_elapsed_ns(origin + 7, origin), 7);
    }

    /// Replays a /clock at `speed` times real time (100 Hz of wall time,
    /// `speed * 10 ms` per tick), with a pause, against a 250 Hz schedule, the
    /// way the simulation task uses `sim_time_due`: the events emitted by
    /// each tick are exactly those with `origin + t <= clock` (no drift: the
    /// count after N ticks is floor(clock elapsed / 4 ms) + 1, whatever the
    /// speed), and none while the clock is paused.
    #[test]
    fn pacing_follows_clock_speed_and_pauses() {
        for speed in [0.5, 1.0, 2.0] {
            let origin = 1_000_000_000_i64;
            let period = 4_000_000u64;
            let mut next = 0u64;
            let mut emitted = 0u64;
            let mut clock = origin;
            for tick in 0..1000 {
                // Paused between ticks 300 and 500.
                if !(300..500).contains(&tick) {
                    clock += (10_000_000.0 * speed) as i64;
                }
                let before = emitted;
                while sim_time_due(clock, origin, next) {
                    emitted += 1;
                    next += period;
                }
                if (301..500).contains(&tick) {
                    assert_eq!(emitted, before, "no event while /clock is paused");
                }
                let elapsed = (clock - origin) as u64;
                assert_eq!(emitted, elapsed / period + 1, "speed {speed} tick {tick}");
            }
        }
    }

    #[tokio::test]
    async fn sim_time_pacing_waits_for_the_clock() {
        let (tx, rx) = watch::channel(Some(100));
        let mut p = SimTimePacing { rx, origin_ns: 100 };
        assert!(p.is_due(0) && !p.is_due(10));
        let waiter = tokio::spawn(async move {
            p.wait_until(10).await;
            p.elapsed_ns()
        });
        tokio::task::yield_now().await;
        tx.send_replace(Some(105));
        tokio::task::yield_now().await;
        assert!(!waiter.is_finished());
        tx.send_replace(Some(112));
        let elapsed = tokio::time::timeout(std::time::Duration::from_secs(5), waiter).await.unwrap().unwrap();
        assert_eq!(elapsed, 12);
    }
}
