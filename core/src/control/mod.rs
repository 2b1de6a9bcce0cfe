//! Controllers: pure `update(&measurement, ..., dt) -> command`, with no clocks and no I/O.
//!
//! - [`JointLoops`]: the VCA paper's incremental PID per joint with the current limit (position mode,
//!   and the inner loop of admittance), what it is set to ([`Compliance`], [`Gains`]) and what each
//!   joint is doing ([`JointStatus`]);
//! - [`haptics`]: the force-feedback paper's admittance and impedance per Cartesian axis, and the
//!   virtual wall with its stability guard.

pub mod fixed_point;
pub mod haptics;
mod incremental_pid;
mod joint_status;
#[cfg(test)]
mod pid_form_tests;
mod settings;

pub use incremental_pid::{FEEDFORWARD_RAMP, JointLoops, JointTargets};
pub use joint_status::JointStatus;
pub use settings::{Compliance, Gains};
