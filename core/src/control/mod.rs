//! Controllers: pure `update(&measurement, dt) -> command`, with no clocks and no I/O.

mod joint_pid;

pub use joint_pid::JointPid;

use crate::driver::{ActuatorCommand, Measurement};

/// A controller turns one cycle's measurement into that cycle's command.
pub trait Controller {
    /// One control cycle, `dt` seconds after the previous one.
    fn update(&mut self, measurement: &Measurement, dt: f64) -> ActuatorCommand;

    /// Forgets history (integrators, previous samples), as after an e-stop.
    fn reset(&mut self);
}
