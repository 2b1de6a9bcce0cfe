//! Waiting for things to happen, never for time to pass: every wait polls a condition at short
//! intervals and fails after a generous deadline with a message saying what did not happen. The
//! deadlines are far above what any test needs on a busy two-core machine; they only turn a hang
//! into a failure that names its cause.

use std::fmt::Debug;
use std::time::{Duration, Instant};

/// How long a test waits for something that should take well under a second.
pub const TIMEOUT: Duration = Duration::from_secs(20);

/// How often a condition is checked again.
pub const POLL: Duration = Duration::from_millis(10);

/// Checks `check` until it gives a value, up to `timeout`; panics saying `what` did not happen,
/// with the last thing `check` saw.
pub fn wait_for<T, Seen: Debug>(
    timeout: Duration,
    what: &str,
    check: impl FnMut() -> Result<T, Seen>,
) -> T {
    poll_for(POLL, timeout, what, check)
}

/// [`wait_for`], checking only `every` so often (a wait of many seconds that should not load the
/// server it asks).
pub fn poll_for<T, Seen: Debug>(
    every: Duration,
    timeout: Duration,
    what: &str,
    mut check: impl FnMut() -> Result<T, Seen>,
) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        let seen = match check() {
            Ok(value) => return value,
            Err(seen) => seen,
        };
        assert!(
            Instant::now() < deadline,
            "timed out after {timeout:?} waiting for {what}; last seen: {seen:?}"
        );
        std::thread::sleep(every);
    }
}

/// Checks `condition` until it holds, up to `timeout`; panics saying `what` did not happen.
pub fn wait_until(timeout: Duration, what: &str, mut condition: impl FnMut() -> bool) {
    wait_for(timeout, what, || if condition() { Ok(()) } else { Err(()) });
}

/// Checks `condition` at every [`POLL`] for `duration`; panics as soon as it does not hold. For
/// what must stay true (a paused replay stays put), the one wait that lasts a set time.
pub fn holds_for(duration: Duration, what: &str, mut condition: impl FnMut() -> bool) {
    let end = Instant::now() + duration;
    loop {
        assert!(condition(), "{what} no longer holds");
        if Instant::now() >= end {
            return;
        }
        std::thread::sleep(POLL);
    }
}

/// Paces a client that sends at a fixed rate (a jog stream refreshing its deadman): deadlines a
/// period apart on the clock, so time spent sending does not stretch the period. This is the
/// load a test applies, not a wait for something to happen.
pub struct Ticker {
    period: Duration,
    next: Instant,
}

impl Ticker {
    /// The first tick is due at once.
    pub fn every(period: Duration) -> Self {
        Self {
            period,
            next: Instant::now(),
        }
    }

    /// Waits for the next deadline; one already past (a busy machine) is not made up for.
    pub fn tick(&mut self) {
        let now = Instant::now();
        if self.next > now {
            std::thread::sleep(self.next - now);
        }
        self.next = self.next.max(now) + self.period;
    }
}
