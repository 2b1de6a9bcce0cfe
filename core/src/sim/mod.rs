//! The simulated robot: physics behind the same [`Driver`] interface as the bench hardware.

pub mod loads;
mod plant;

pub use plant::Plant;

use crate::driver::{ActuatorCommand, Driver, DriverError, Measurement};
use crate::robot::RobotDescription;

/// Longest physics substep, s: 10 kHz physics under a 1 kHz control loop.
pub const MAX_SUBSTEP: f64 = 1e-4;

/// A [`Driver`] whose robot is a [`Plant`].
#[derive(Debug, Clone)]
pub struct SimDriver {
    plant: Plant,
}

impl SimDriver {
    /// A simulated `robot`, at rest on its lower end stops.
    pub fn new(robot: &RobotDescription) -> Self {
        Self {
            plant: Plant::new(robot),
        }
    }

    /// The physics, for tests and tools that want more than a driver shows.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }
}

impl Driver for SimDriver {
    fn name(&self) -> &'static str {
        "sim"
    }

    fn read(&mut self, period: f64) -> Result<Measurement, DriverError> {
        if period.is_finite() && period > 0.0 {
            let steps = (period / MAX_SUBSTEP).ceil().max(1.0);
            let h = period / steps;
            // `steps` is a small positive whole number (10 at 1 kHz).
            for _ in 0..steps as u32 {
                self.plant.step(h);
            }
        }
        Ok(Measurement {
            theta: self.plant.theta,
            current: self.plant.current,
        })
    }

    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError> {
        let max = i16::try_from(self.plant.robot().electronics.pwm_max).unwrap_or(i16::MAX);
        self.plant.pwm = command.pwm.map(|d| d.clamp(-max, max));
        Ok(())
    }
}
