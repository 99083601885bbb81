//! Progress on stderr and a Ctrl-C flag for long runs.
//!
//! [`install_ctrlc`] makes SIGINT set a flag instead of killing the process;
//! long loops poll [`cancelled`] (a relaxed atomic load, free) and stop
//! cleanly, so a command can still report what it finished. A second Ctrl-C
//! exits at once (code 130), for a loop that does not poll.
//!
//! [`Progress`] prints one self-overwriting line when stderr is a terminal
//! (throttled to 5 updates a second), and a plain line every 25 % otherwise
//! (logs stay short). It is `Sync`: worker threads share one.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, Once};
use std::time::{Duration, Instant};

static CANCEL: AtomicBool = AtomicBool::new(false);
static INSTALL: Once = Once::new();

/// Route Ctrl-C to the cancel flag (once per process; if another handler is
/// already installed, e.g. by an embedding program, this does nothing).
pub fn install_ctrlc() {
    INSTALL.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if CANCEL.swap(true, Ordering::SeqCst) {
                // Second Ctrl-C: the user really wants out.
                std::process::exit(130);
            }
            super::common::warn("\ninterrupted: stopping after the current step (Ctrl-C again to quit at once)");
        });
    });
}

/// Whether Ctrl-C was pressed.
#[inline]
pub fn cancelled() -> bool {
    CANCEL.load(Ordering::Relaxed)
}

/// Polls [`cancelled`] once every 8192 calls, for per-sample loops.
#[derive(Debug, Default)]
pub struct CancelPoll {
    calls: u64,
}

impl CancelPoll {
    /// `Err(Interrupted)` when Ctrl-C was pressed (seen at the next 8192th call).
    #[inline]
    pub fn check(&mut self) -> Result<(), super::common::CliError> {
        self.calls += 1;
        if self.calls % 8192 == 0 && cancelled() {
            Err(super::common::CliError::Interrupted)
        } else {
            Ok(())
        }
    }
}

/// Request cancellation (tests, embedding programs).
pub fn request_cancel() {
    CANCEL.store(true, Ordering::SeqCst);
}

/// Clear the flag (tests).
pub fn reset_cancel() {
    CANCEL.store(false, Ordering::SeqCst);
}

/// A progress counter with a throttled stderr line.
pub struct Progress {
    label: String,
    unit: &'static str,
    total: u64,
    done: AtomicU64,
    start: Instant,
    enabled: bool,
    tty: bool,
    state: Mutex<(Instant, u64)>,
}

impl Progress {
    /// `total` steps of `unit` (e.g. "samples", "runs"); `enabled = false`
    /// prints nothing.
    pub fn new(label: impl Into<String>, unit: &'static str, total: u64, enabled: bool) -> Self {
        let now = Instant::now();
        Self {
            label: label.into(),
            unit,
            total: total.max(1),
            done: AtomicU64::new(0),
            start: now,
            enabled,
            tty: std::io::stderr().is_terminal(),
            state: Mutex::new((now, 0)),
        }
    }

    /// Count `n` more steps done.
    pub fn inc(&self, n: u64) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if !self.enabled {
            return;
        }
        let Ok(mut st) = self.state.try_lock() else { return };
        let now = Instant::now();
        let quarter = done * 4 / self.total;
        let due = if self.tty { now.duration_since(st.0) >= Duration::from_millis(200) } else { quarter > st.1 && done < self.total };
        if due {
            st.0 = now;
            st.1 = quarter;
            self.print(done, false);
        }
    }

    fn print(&self, done: u64, last: bool) {
        let el = self.start.elapsed().as_secs_f64();
        let frac = (done as f64 / self.total as f64).min(1.0);
        let eta = if frac > 0.0 && !last { format!(", {:.0} s left", el * (1.0 - frac) / frac) } else { String::new() };
        let line = format!("{}: {:5.1} % ({done}/{} {}, {el:.1} s{eta})", self.label, 100.0 * frac, self.total, self.unit);
        let mut err = std::io::stderr().lock();
        if self.tty {
            let _ = write!(err, "\r{line}\x1b[K");
            if last {
                let _ = writeln!(err);
            }
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    /// Print the final line (done / total and the elapsed time).
    pub fn finish(&self) {
        if self.enabled {
            self.print(self.done.load(Ordering::Relaxed), true);
        }
    }

    pub fn done(&self) -> u64 {
        self.done.load(Ordering::Relaxed)
    }

    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }
}
