//! The sweep driven by any loop: the simulator's rig ([`crate::scenarios::calibrate`]) or the
//! server's control loop on the serial driver (`delta-server calibrate --driver serial:PATH`). The
//! sweep is snapshot in, command out, so all a loop has to offer is "apply this command (if any)
//! and give me the next cycle's snapshot".

use super::{CalibrationError, Fitted, Move, Options, Sweep, SweepStep, fit};
use crate::robot::RobotDescription;
use crate::supervisor::{Command, Snapshot};

/// Runs the sweep for `robot` through `next`, which applies a command when given one and returns
/// the snapshot of the cycle after it, then fits `robot`'s static model to what was measured.
/// `rate_hz` is the loop's rate: the sweep gives up after twice its estimated duration. A fault,
/// a refused command or a loop that stops ends it with [`CalibrationError::Sweep`].
pub fn drive(
    robot: &RobotDescription,
    options: Options,
    rate_hz: f64,
    mut next: impl FnMut(Option<Command>) -> Result<Snapshot, String>,
) -> Result<(Fitted, Vec<Move>), CalibrationError> {
    let fail = |reason: String| CalibrationError::Sweep { reason };
    let mut sweep = Sweep::new(robot, options)?;
    let cycles = (2.0 * sweep.duration_estimate() * rate_hz) as u64;
    let mut state = next(None).map_err(fail)?;
    for _ in 0..cycles {
        if let Some(fault) = &state.fault {
            return Err(fail(format!("the robot faulted: {}", fault.message)));
        }
        state = match sweep.step(&state) {
            SweepStep::Done => {
                let moves = sweep.into_moves();
                return Ok((fit(robot, &moves)?, moves));
            }
            SweepStep::Send(command) => next(Some(command)).map_err(fail)?,
            SweepStep::Wait => next(None).map_err(fail)?,
        };
    }
    Err(fail(format!(
        "not done after {:.0} s of loop time",
        cycles as f64 / rate_hz
    )))
}
