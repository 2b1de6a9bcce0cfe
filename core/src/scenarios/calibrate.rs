//! `delta-server calibrate` on the simulator: the calibration sweep run on the rig, then the fits,
//! and the current limit judged with the nominal model and with the fitted one.

use super::Rig;
use crate::calibration::{self, CalibrationError, Fitted, Move, Options, Sweep, SweepStep};
use crate::robot::RobotDescription;

/// Control rate of the sweep, Hz.
const RATE_HZ: f64 = 1000.0;

/// Runs the sweep on `robot`'s simulated plant (its `[plant]` deviations included) and fits its
/// nominal model to what was measured.
pub fn run(
    robot: &RobotDescription,
    options: Options,
) -> Result<(Fitted, Vec<Move>), CalibrationError> {
    let fail = |reason: String| CalibrationError::Sweep { reason };
    let mut rig = Rig::new(robot, RATE_HZ).map_err(|e| fail(e.to_string()))?;
    // Power-on: the loop comes up, the joints settle at home.
    rig.run(1.0);
    let mut sweep = Sweep::new(robot, options)?;
    let cycles = (2.0 * sweep.duration_estimate() * RATE_HZ) as u64;
    for _ in 0..cycles {
        let Some(state) = rig.state.clone() else {
            return Err(fail("the loop gave no state".into()));
        };
        if let Some(fault) = &state.fault {
            return Err(fail(format!("the robot faulted: {}", fault.message)));
        }
        match sweep.step(&state) {
            SweepStep::Done => {
                let moves = sweep.into_moves();
                return Ok((calibration::fit(robot, &moves)?, moves));
            }
            SweepStep::Send(command) => {
                rig.apply(command).map_err(|e| fail(e.to_string()))?;
            }
            SweepStep::Wait => {}
        }
        rig.run(1.0 / RATE_HZ);
    }
    Err(fail(format!(
        "not done after {:.0} s of loop time",
        cycles as f64 / RATE_HZ
    )))
}
