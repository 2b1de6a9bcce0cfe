//! `delta-server calibrate --driver serial:PATH`: the calibration sweep (`delta_core::calibration`)
//! run in the server's own control loop ([`ControlLoop`], its named thread, its deadlines), so any
//! driver serves: the board over the serial link (or the board emulator on a pty), in real time.
//! The sweep's snapshot in, command out runs on this thread: each command goes through the loop's
//! command queue as an API call's would, and the snapshots come from the loop's sample broadcast,
//! every cycle in order.

use std::sync::Arc;
use std::time::{Duration, Instant};

use delta_core::calibration::{self, CalibrationError, Fitted, Move, Options};
use delta_core::driver::{Driver, Startup};
use delta_core::protocol::State;
use delta_core::robot::RobotDescription;
use delta_core::supervisor::{FaultKind, Snapshot, Supervisor};
use tokio::sync::broadcast::{self, error::RecvError};

use crate::control_loop::{ControlLoop, LoopHandle};

/// How long the driver may take to reach [`Startup::Ready`] (handshake, sensor zeros, homing).
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(20);
/// Held at home once ready, before the sweep starts, s (as the simulator's sweep holds after
/// power-on): the joints settle and the feedforward's ramp is over.
pub const SETTLE: f64 = 1.0;

/// The slowest loop rate [`run_at_fastest`] falls back to, Hz: below it a sweep's samples are too
/// few per move (at 100 Hz still 20-50 a move) and the joint loop too slow to track the lines.
pub const RATE_FLOOR_HZ: f64 = 100.0;

/// The rates [`run_at_fastest`] tries, fastest first: `rate_hz`, then every whole number of the
/// board's 1 kHz ticks per period beyond it (250, 200, 167, ... Hz), down to [`RATE_FLOOR_HZ`].
pub fn fallback_rates(rate_hz: f64) -> Vec<f64> {
    let mut rates = vec![rate_hz];
    let first_ticks = (1000.0 / rate_hz).floor() as u32 + 1;
    for ticks in first_ticks.. {
        let rate = 1000.0 / f64::from(ticks);
        if rate < RATE_FLOOR_HZ - 1e-9 {
            break;
        }
        rates.push(rate);
    }
    rates
}

/// The sweep at the fastest of [`fallback_rates`] whose period the link admits: a driver whose
/// handshake refuses the PC's joint loop (the serial driver does when the round trip's p99, over
/// its 50 start-up Pings, is longer than the loop period: [`OpenError::Handshake`], or a
/// handshake fault in the loop's start-up) is opened again, by `open`, at the next slower rate; below [`RATE_FLOOR_HZ`] the last refusal is the error. Returns the rate it ran at
/// with the fit; `progress` is told of each fallback.
pub fn run_at_fastest(
    robot: &RobotDescription,
    mut open: impl FnMut(f64) -> Result<Box<dyn Driver>, OpenError>,
    rate_hz: f64,
    options: Options,
    mut progress: impl FnMut(&str),
) -> Result<(Fitted, Vec<Move>, f64), CalibrationError> {
    let rates = fallback_rates(rate_hz);
    let mut refused = None;
    for (n, &rate) in rates.iter().enumerate() {
        if let Some(reason) = refused.take() {
            progress(&format!(
                "the link refused the {:.0} Hz loop ({reason}); falling back to {rate:.0} Hz",
                rates[n - 1]
            ));
        }
        let driver = match open(rate) {
            Ok(driver) => driver,
            Err(OpenError::Handshake(reason)) => {
                refused = Some(reason);
                continue;
            }
            Err(OpenError::Other(reason)) => return Err(CalibrationError::Sweep { reason }),
        };
        match attempt(robot, driver, rate, options, &mut progress) {
            Ok((fitted, moves)) => return Ok((fitted, moves, rate)),
            Err(Attempt::HandshakeRefused(reason)) => refused = Some(reason),
            Err(Attempt::Failed(e)) => return Err(e),
        }
    }
    Err(CalibrationError::Sweep {
        reason: format!(
            "the link admits no loop rate from {rate_hz:.0} Hz down to {RATE_FLOOR_HZ:.0} Hz: {}",
            refused.unwrap_or_default()
        ),
    })
}

/// Why [`run_at_fastest`]'s `open` gave no driver.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OpenError {
    /// The board answered, but its handshake refused this rate (the serial driver's, for the
    /// PC's joint loop, when the round trip is longer than the loop period): a slower one may
    /// pass.
    Handshake(String),
    /// Anything else (no port, no board): no rate helps.
    Other(String),
}

/// How one try at a rate ended, where it did not end with a fit.
enum Attempt {
    /// The driver's handshake failed (for the serial driver with the PC's joint loop: most
    /// often a round trip longer than the loop period); a slower rate may pass.
    HandshakeRefused(String),
    /// Anything else.
    Failed(CalibrationError),
}

/// Runs the sweep for `robot` on `driver` in a control loop at `rate_hz` and fits the static model;
/// the loop is stopped (coils off) before it returns. `progress` is told about the start-up and
/// the sweep's start, for a person watching.
fn attempt(
    robot: &RobotDescription,
    driver: Box<dyn Driver>,
    rate_hz: f64,
    options: Options,
    progress: &mut impl FnMut(&str),
) -> Result<(Fitted, Vec<Move>), Attempt> {
    let fail = |reason: String| Attempt::Failed(CalibrationError::Sweep { reason });
    let supervisor = Supervisor::new(robot)
        .map_err(|e| fail(e.to_string()))?
        .with_period(1.0 / rate_hz)
        .for_calibration_sweep();
    let control = ControlLoop::spawn(supervisor, driver, rate_hz)
        .map_err(|e| fail(format!("cannot start the control loop: {e}")))?;
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| {
            fail(format!(
                "cannot start a runtime for the loop's replies: {e}"
            ))
        })?;
    let mut cycles = Cycles::new(control.handle());
    let ready = cycles.until(STARTUP_TIMEOUT, |s| s.startup == Startup::Ready);
    let result = match ready {
        Err(Stop::HandshakeRefused(reason)) => Err(Attempt::HandshakeRefused(reason)),
        Err(Stop::Other(reason)) => Err(fail(reason)),
        Ok(_) => {
            progress(&format!(
                "ready at {rate_hz:.0} Hz: holding home before the sweep"
            ));
            let settle = (SETTLE * rate_hz).round() as usize;
            let settled: Result<(), String> = (0..settle).try_for_each(|_| cycles.next().map(drop));
            if settled.is_ok() {
                progress("sweeping");
            }
            settled
                .map_err(|reason| CalibrationError::Sweep { reason })
                .and_then(|()| {
                    calibration::drive(robot, options, rate_hz, |command| {
                        if let Some(command) = command {
                            cycles.apply(&runtime, command)
                        } else {
                            cycles.next()
                        }
                    })
                })
                .map_err(Attempt::Failed)
        }
    };
    control.shutdown();
    result
}

/// Why [`Cycles::until`] gave up.
enum Stop {
    /// The driver faulted in its handshake (the step before sensor zeros and homing).
    HandshakeRefused(String),
    /// A fault at another step, the loop stopping, or the timeout.
    Other(String),
}

/// The loop's cycles, one snapshot each, in order.
struct Cycles {
    handle: LoopHandle,
    samples: broadcast::Receiver<Arc<State>>,
    /// The next snapshot handed out must be newer than this one.
    after: u64,
}

impl Cycles {
    fn new(handle: LoopHandle) -> Self {
        Self {
            samples: handle.samples(),
            after: handle.state().snapshot.seq,
            handle,
        }
    }

    /// The next cycle's snapshot (a subscriber that fell behind skips to the oldest it still has).
    fn next(&mut self) -> Result<Snapshot, String> {
        loop {
            match self.samples.blocking_recv() {
                Ok(state) if state.snapshot.seq > self.after => {
                    self.after = state.snapshot.seq;
                    return Ok(state.snapshot.clone());
                }
                Ok(_) | Err(RecvError::Lagged(_)) => {}
                Err(RecvError::Closed) => return Err("the control loop stopped".into()),
            }
        }
    }

    /// Applies `command` in the loop, and the snapshot of the cycle that applied it (the loop
    /// answers after publishing that cycle's state).
    fn apply(
        &mut self,
        runtime: &tokio::runtime::Runtime,
        command: delta_core::supervisor::Command,
    ) -> Result<Snapshot, String> {
        runtime
            .block_on(self.handle.submit(command))
            .map_err(|e| e.to_string())?;
        let state = self.handle.state();
        self.after = self.after.max(state.snapshot.seq);
        Ok(state.snapshot.clone())
    }

    /// Cycles until one satisfies `done`, for at most `timeout`.
    fn until(
        &mut self,
        timeout: Duration,
        mut done: impl FnMut(&Snapshot) -> bool,
    ) -> Result<Snapshot, Stop> {
        let start = Instant::now();
        loop {
            let s = self.next().map_err(Stop::Other)?;
            if let Some(fault) = &s.fault {
                let message = format!("the robot faulted: {}", fault.message);
                // A handshake that fails is the driver's `Startup { step: Handshake }`, which
                // the supervisor files as a protocol fault.
                return Err(
                    if s.startup == Startup::Handshake && fault.kind == FaultKind::DriverProtocol {
                        Stop::HandshakeRefused(fault.message.clone())
                    } else {
                        Stop::Other(message)
                    },
                );
            }
            if done(&s) {
                return Ok(s);
            }
            if start.elapsed() > timeout {
                return Err(Stop::Other(format!(
                    "not ready after {:.0} s (start-up at {:?})",
                    timeout.as_secs_f64(),
                    s.startup
                )));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fallback_rates_are_whole_board_ticks_down_to_the_floor() {
        let rounded = |rate: f64| -> Vec<i64> {
            fallback_rates(rate)
                .iter()
                .map(|r| r.round() as i64)
                .collect()
        };
        assert_eq!(
            rounded(1000.0 / 3.0),
            [333, 250, 200, 167, 143, 125, 111, 100]
        );
        assert_eq!(rounded(300.0), [300, 250, 200, 167, 143, 125, 111, 100]);
        assert_eq!(
            rounded(1000.0),
            [1000, 500, 333, 250, 200, 167, 143, 125, 111, 100]
        );
        assert_eq!(rounded(100.0), [100]);
        assert_eq!(
            rounded(50.0),
            [50],
            "a rate below the floor is tried as asked"
        );
    }
}
