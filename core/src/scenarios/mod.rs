//! Experiments from the papers, run on the simulator far faster than real time. Each returns its
//! data; the server's `report` turns it into CSV and plots, and the tests check it against what the
//! papers report.

pub mod calibrate;
pub mod faults;
pub mod fig7;
pub mod fig8;
pub mod fig9;
pub mod haptic;
pub mod score;
pub mod throughput;
pub mod trips;
pub mod tune;

use crate::driver::Driver;
use crate::robot::RobotDescription;
use crate::sim::SimDriver;
use crate::supervisor::{Command, CommandError, Snapshot, Supervisor};

/// The supervisor and a simulated robot, stepped together at a fixed control period.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The supervisor, as the server's loop runs it.
    pub supervisor: Supervisor,
    /// The simulated robot.
    pub sim: SimDriver,
    /// Control period, s.
    pub dt: f64,
    /// The last cycle's snapshot.
    pub state: Option<Snapshot>,
}

impl Rig {
    /// `robot` at power-on, controlled at `rate_hz`.
    pub fn new(
        robot: &RobotDescription,
        rate_hz: f64,
    ) -> Result<Self, crate::kinematics::KinematicsError> {
        Ok(Self {
            supervisor: Supervisor::new(robot)?,
            sim: SimDriver::new(robot),
            dt: 1.0 / rate_hz,
            state: None,
        })
    }

    /// Applies a command, as the loop does between cycles.
    pub fn apply(&mut self, command: Command) -> Result<crate::supervisor::Outcome, CommandError> {
        self.supervisor.apply(command, &mut self.sim)
    }

    /// Runs the loop for `seconds`, calling `each` with every snapshot.
    pub fn run_with(&mut self, seconds: f64, mut each: impl FnMut(&Snapshot)) {
        let cycles = (seconds / self.dt).round().max(0.0) as u64;
        for _ in 0..cycles {
            // Straight into place: a snapshot is some 600 bytes, and a copy a cycle shows in
            // `bench-sim`'s profile.
            let state = self.state.insert(
                self.supervisor
                    .cycle(&mut self.sim as &mut dyn Driver, self.dt),
            );
            each(state);
        }
    }

    /// Runs the loop for `seconds`.
    pub fn run(&mut self, seconds: f64) {
        self.run_with(seconds, |_| {});
    }

    /// Runs for `seconds` and returns each joint's mean measured and expected current, A.
    pub fn mean_currents(&mut self, seconds: f64) -> MeanCurrents {
        let (mut measured, mut expected, mut n) = ([0.0; 3], [0.0; 3], 0u32);
        self.run_with(seconds, |s| {
            for i in 0..3 {
                measured[i] += s.joints[i].current;
                expected[i] += s.joints[i].current_expected;
            }
            n += 1;
        });
        let n = f64::from(n.max(1));
        MeanCurrents {
            measured: measured.map(|m| m / n),
            expected: expected.map(|e| e / n),
        }
    }
}

/// Mean currents over a hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanCurrents {
    /// Mean measured current per joint, A.
    pub measured: [f64; 3],
    /// Mean current the static model expects per joint, A.
    pub expected: [f64; 3],
}
