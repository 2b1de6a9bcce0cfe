//! The closed loop that `delta-server bench-sim` and the `sim` bench time: the supervisor, its
//! controllers and the simulated robot at 1 kHz, following the VCA paper's 4 mm circle (Fig. 8)
//! without end, with nothing else running. The clock is the caller's: this crate has none.

use super::Rig;
use crate::kinematics::KinematicsError;
use crate::robot::RobotDescription;
use crate::supervisor::{Command, TrajectoryRequest};

/// The control rate the loop runs at, Hz.
pub const CONTROL_RATE: f64 = 1000.0;

/// The circle's radius, m, and seconds per revolution (Fig. 8).
const CIRCLE: (f64, f64) = (4e-3, 4.0);

/// A rig on the endless circle, already lifted off its stops and on its way round.
#[derive(Debug, Clone)]
pub struct CircleLoop {
    rig: Rig,
    /// Seconds simulated by [`CircleLoop::run`] so far.
    simulated: f64,
    /// The plant's mechanical steps when timing began.
    steps_before: u64,
}

impl CircleLoop {
    /// `robot` at power-on, settled for a second, then sent round the circle about home (the
    /// approach to its start is part of what is run next).
    pub fn new(robot: &RobotDescription) -> Result<Self, KinematicsError> {
        let mut rig = Rig::new(robot, CONTROL_RATE)?;
        rig.run(1.0);
        let request = TrajectoryRequest::Circle {
            center: None,
            radius: CIRCLE.0,
            period: CIRCLE.1,
            revolutions: None,
        };
        rig.apply(Command::Trajectory(request))
            .map_err(|e| KinematicsError::Unreachable {
                leg: None,
                reason: e.to_string(),
            })?;
        let steps_before = rig.sim.plant().steps();
        Ok(Self {
            rig,
            simulated: 0.0,
            steps_before,
        })
    }

    /// Runs the loop for `seconds` of simulated time (whole control cycles).
    pub fn run(&mut self, seconds: f64) {
        let cycles = (seconds * CONTROL_RATE).round().max(0.0);
        self.rig.run(cycles / CONTROL_RATE);
        self.simulated += cycles / CONTROL_RATE;
    }

    /// Seconds simulated by [`CircleLoop::run`] so far.
    pub fn simulated(&self) -> f64 {
        self.simulated
    }

    /// Mechanical physics steps per simulated second over the runs so far, Hz.
    pub fn physics_rate(&self) -> f64 {
        let steps = self.rig.sim.plant().steps() - self.steps_before;
        if self.simulated > 0.0 {
            steps as f64 / self.simulated
        } else {
            0.0
        }
    }

    /// The rig, for a look at where the loop has got to.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_follows_the_circle_and_counts_its_steps() {
        let robot = RobotDescription::vca_delta();
        let mut load = CircleLoop::new(&robot).expect("circle");
        load.run(2.0);
        assert!((load.simulated() - 2.0).abs() < 1e-12);
        let state = load.rig().state.as_ref().expect("a snapshot");
        assert!(state.fault.is_none() && !state.estop, "{state:?}");
        let home = load.rig().supervisor.home();
        let off = (nalgebra::Vector3::from(state.ee) - home).xy().norm();
        assert!(
            (off - 4e-3).abs() < 0.5e-3,
            "on the circle: {off} m off home"
        );
        let rate = load.physics_rate();
        assert!((CONTROL_RATE..=1e6).contains(&rate), "physics at {rate} Hz");
    }
}
