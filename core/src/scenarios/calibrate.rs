//! `delta-server calibrate` on the simulator: the calibration sweep run on the rig, then the fits,
//! and the current limit judged with the nominal model and with the fitted one.

use super::Rig;
use crate::calibration::{self, CalibrationError, Fitted, Move, Options};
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
    rig.supervisor = rig.supervisor.for_calibration_sweep();
    // Power-on: the loop comes up, the joints settle at home.
    rig.run(1.0);
    let mut first = true;
    calibration::drive(robot, options, RATE_HZ, |command| {
        if let Some(command) = command {
            rig.apply(command).map_err(|e| e.to_string())?;
        }
        // The first snapshot is the power-on's last; every later one a cycle after the command.
        if !std::mem::take(&mut first) {
            rig.run(1.0 / RATE_HZ);
        }
        rig.state
            .clone()
            .ok_or_else(|| "the loop gave no state".to_owned())
    })
}
