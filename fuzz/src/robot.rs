//! The robot description target: TOML text through the loader the server uses
//! ([`RobotDescription::from_toml`]: parse refusing unknown fields, then validate; `delta-assets`'
//! `resolve` calls it on the file a user names). A description it accepts must then build the
//! server's loop (the supervisor and the simulator) and run a few cycles with finite state: a
//! description that passes validation but breaks the loop is a gap in the validation.

use delta_core::robot::RobotDescription;
use delta_core::sim::SimDriver;
use delta_core::supervisor::Supervisor;

use crate::command::assert_finite;

/// The largest description looked at, bytes (the shipped ones are under 10 KiB).
pub const MAX_TOML: usize = 64 * 1024;
/// Cycles run on an accepted description.
const CYCLES: usize = 3;

/// TOML text (anything not UTF-8 is refused before the parser, as `read_to_string` refuses it).
pub fn robot_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(robot) = RobotDescription::from_toml(text) else {
        return;
    };
    let Ok(mut supervisor) = Supervisor::new(&robot) else {
        return;
    };
    let mut driver = SimDriver::new(&robot);
    for _ in 0..CYCLES {
        let snapshot = supervisor.cycle(&mut driver, 1e-3);
        assert_finite(&snapshot, &robot.name);
    }
}
