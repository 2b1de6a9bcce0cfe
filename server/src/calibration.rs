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
use delta_core::supervisor::{Snapshot, Supervisor};
use tokio::sync::broadcast::{self, error::RecvError};

use crate::control_loop::{ControlLoop, LoopHandle};

/// How long the driver may take to reach [`Startup::Ready`] (handshake, sensor zeros, homing).
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(20);
/// Held at home once ready, before the sweep starts, s (as the simulator's sweep holds after
/// power-on): the joints settle and the feedforward's ramp is over.
pub const SETTLE: f64 = 1.0;

/// Runs the sweep for `robot` on `driver` in a control loop at `rate_hz` and fits the static model;
/// the loop is stopped (coils off) before it returns. `progress` is told about the start-up and
/// the sweep's start, for a person watching.
pub fn run(
    robot: &RobotDescription,
    driver: Box<dyn Driver>,
    rate_hz: f64,
    options: Options,
    mut progress: impl FnMut(&str),
) -> Result<(Fitted, Vec<Move>), CalibrationError> {
    let fail = |reason: String| CalibrationError::Sweep { reason };
    let supervisor = Supervisor::new(robot)
        .map_err(|e| fail(e.to_string()))?
        .with_period(1.0 / rate_hz);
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
    let result = ready.map_err(fail).and_then(|_| {
        progress("ready: holding home before the sweep");
        let settle = (SETTLE * rate_hz).round() as usize;
        for _ in 0..settle {
            cycles.next().map_err(fail)?;
        }
        progress("sweeping");
        calibration::drive(robot, options, rate_hz, |command| {
            if let Some(command) = command {
                cycles.apply(&runtime, command)
            } else {
                cycles.next()
            }
        })
    });
    control.shutdown();
    result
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
    ) -> Result<Snapshot, String> {
        let start = Instant::now();
        loop {
            let s = self.next()?;
            if let Some(fault) = &s.fault {
                return Err(format!("the robot faulted: {}", fault.message));
            }
            if done(&s) {
                return Ok(s);
            }
            if start.elapsed() > timeout {
                return Err(format!(
                    "not ready after {:.0} s (start-up at {:?})",
                    timeout.as_secs_f64(),
                    s.startup
                ));
            }
        }
    }
}
