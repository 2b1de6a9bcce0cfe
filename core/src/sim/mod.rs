//! The simulated robot: physics and sensors behind the same [`Driver`] interface as the bench
//! hardware.

mod as_built;
mod dynamics;
pub mod friction;
pub mod loads;
mod plant;
pub mod pwm_ripple;
pub mod sensors;

pub use as_built::AsBuilt;
pub use dynamics::{Dynamics, Energy};
pub use plant::Plant;

use nalgebra::Vector3;

use crate::driver::{
    ActuatorCommand, Driver, DriverError, DriverInfo, Measurement, SimControls, SimFault,
};
use crate::rng::Rng;
use crate::robot::RobotDescription;
use sensors::{CurrentSensor, Encoder};

/// The substep the simulator is built around, s (10 kHz physics).
pub const DEFAULT_SUBSTEP: f64 = 1e-4;

/// A [`Driver`] whose robot is a [`Plant`], read through simulated encoders and current sensors.
#[derive(Debug, Clone)]
pub struct SimDriver {
    plant: Plant,
    encoders: [Encoder; 3],
    current_sensors: [CurrentSensor; 3],
    rng: Rng,
    /// Acting out a silent link: reads time out (the physics goes on, unpowered once the supervisor
    /// has written zero).
    stalled: bool,
}

/// How long a simulated silent link makes a read wait before timing out, ms (reported, not slept:
/// the simulator has no clock).
pub const READ_TIMEOUT_MS: u64 = 5;

impl SimDriver {
    /// A simulated `robot`, at rest on its lower end stops, powered on: the encoders count from
    /// here and the current sensors are calibrated with the coils off. Noise and seed come from the
    /// description's `[simulation]`.
    pub fn new(robot: &RobotDescription) -> Self {
        Self::with_plant(Plant::new(robot))
    }

    /// A simulator around `plant`, powered on where the plant is.
    pub fn with_plant(plant: Plant) -> Self {
        let robot = plant.robot().clone();
        let mut rng = Rng::new(robot.simulation.seed);
        let noise = robot.simulation.noise;
        let theta = plant.theta();
        Self {
            encoders: [0, 1, 2].map(|i| Encoder::new(&robot, i, theta[i])),
            current_sensors: [0, 1, 2].map(|i| CurrentSensor::new(&robot, i, noise, &mut rng)),
            plant,
            rng,
            stalled: false,
        }
    }

    /// The physics, for tests and tools that want more than a driver shows.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The physics, mutably (for tests that set up a motion).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }
}

impl Driver for SimDriver {
    fn info(&self) -> DriverInfo {
        DriverInfo::sim()
    }

    fn read(&mut self, period: f64) -> Result<Measurement, DriverError> {
        if period.is_finite() && period > 0.0 {
            let rate = self.plant.robot().simulation.physics_rate;
            let steps = (period * rate).ceil().clamp(1.0, 1e6);
            let h = period / steps;
            // `steps` is a whole number between 1 and a million.
            for _ in 0..steps as u32 {
                self.plant.step(h);
            }
        }
        if self.stalled {
            return Err(DriverError::Timeout {
                after_ms: READ_TIMEOUT_MS,
            });
        }
        let theta = self.plant.theta();
        let sensed = self.plant.sensed_current();
        let encoder_counts = [0, 1, 2].map(|i| self.encoders[i].count(theta[i]));
        let (pwm, t) = (self.plant.pwm(), self.plant.time());
        let current_counts = [0, 1, 2]
            .map(|i| self.current_sensors[i].sample_driven(sensed[i], pwm[i], t, &mut self.rng));
        let sigma = if self.plant.robot().simulation.noise {
            self.plant.robot().force_sensor.noise
        } else {
            0.0
        };
        let force = self.plant.sensor_force().map(|f| {
            let rng = &mut self.rng;
            [0, 1, 2].map(|i| {
                f[i] + if sigma > 0.0 {
                    sigma * rng.normal()
                } else {
                    0.0
                }
            })
        });
        Ok(Measurement {
            theta: [0, 1, 2].map(|i| self.encoders[i].angle(encoder_counts[i])),
            current: [0, 1, 2].map(|i| self.current_sensors[i].current(current_counts[i])),
            encoder_counts,
            current_counts,
            force,
            board_loop: None,
        })
    }

    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError> {
        self.plant.set_pwm(command.pwm);
        Ok(())
    }

    fn sim(&mut self) -> Option<&mut dyn SimControls> {
        Some(self)
    }
}

impl SimControls for SimDriver {
    fn set_external_force(&mut self, force: [f64; 3]) {
        self.plant.set_external_force(Vector3::from(force));
    }

    fn act_out(&mut self, fault: SimFault) {
        self.stalled = fault == SimFault::Stall;
    }
}

#[cfg(test)]
mod tests;
