//! How the setpoint moves in position mode: a shaper that keeps it within the speed and acceleration
//! limits, and the trajectories (circle, lines through waypoints) that lead it.

mod progress;
mod shaper;
mod trajectory;

pub use progress::{TrajectoryKind, TrajectoryState};
pub use shaper::Shaper;
pub use trajectory::{Path, Trajectory};
