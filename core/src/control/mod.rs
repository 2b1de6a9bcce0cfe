//! Controllers: pure `update(&measurement, ..., dt) -> command`, with no clocks and no I/O.
//!
//! - [`JointLoops`]: the VCA paper's incremental PID per joint with the current limit (position mode,
//!   and the inner loop of admittance);
//! - [`haptics`]: the force-feedback paper's admittance and impedance per Cartesian axis, and the
//!   virtual wall with its stability guard.

pub mod haptics;
mod incremental_pid;

pub use incremental_pid::{JointLoops, JointTargets};
