//! The simulated robot: physics and sensors behind the same [`Driver`] interface as the bench
//! hardware.

mod as_built;
mod coil_step;
mod dynamics;
pub mod faults;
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
use crate::injection::{FaultFilter, InjectedFault};
use crate::rng::Rng;
use crate::robot::RobotDescription;
use faults::Injections;
use sensors::{CurrentSensor, Encoder};

/// A [`Driver`] whose robot is a [`Plant`], read through simulated encoders and current sensors.
#[derive(Debug, Clone)]
pub struct SimDriver {
    plant: Plant,
    encoders: [Encoder; 3],
    current_sensors: [CurrentSensor; 3],
    rng: Rng,
    /// The faults being acted out (a stalled link among them: reads time out, the physics goes
    /// on, unpowered once the supervisor has written zero).
    injections: Injections,
    /// What the sensors last reported: where a stuck one stays.
    last_counts: [i32; 3],
    last_current_counts: [u16; 3],
    /// The duty last commanded (before a saturated bridge).
    commanded: [i16; 3],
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
            injections: Injections::default(),
            last_counts: [0; 3],
            last_current_counts: [0; 3],
            commanded: [0; 3],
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
        self.plant.advance(period);
        if self.injections.link_stalled() {
            return Err(DriverError::Timeout {
                after_ms: READ_TIMEOUT_MS,
            });
        }
        let theta = self.plant.theta();
        let sensed = self.plant.sensed_current();
        // Written out per joint: `[_; 3].map` with a closure does not always inline, and this runs
        // every control cycle.
        let mut encoder_counts = [
            self.encoders[0].count(theta[0]),
            self.encoders[1].count(theta[1]),
            self.encoders[2].count(theta[2]),
        ];
        let (pwm, t) = (self.plant.pwm(), self.plant.time());
        let rng = &mut self.rng;
        let mut current_counts = if self.injections.is_empty() {
            [
                self.current_sensors[0].sample_driven(sensed[0], pwm[0], t, rng),
                self.current_sensors[1].sample_driven(sensed[1], pwm[1], t, rng),
                self.current_sensors[2].sample_driven(sensed[2], pwm[2], t, rng),
            ]
        } else {
            let offsets = self.injections.current_offsets(t);
            [0, 1, 2].map(|i| {
                self.current_sensors[i].sample_driven(sensed[i] + offsets[i], pwm[i], t, rng)
            })
        };
        if !self.injections.is_empty() {
            self.injections.encoders(&mut encoder_counts);
            self.injections.current_sensors(&mut current_counts);
        }
        self.last_counts = encoder_counts;
        self.last_current_counts = current_counts;
        let sigma = if self.plant.robot().simulation.noise {
            self.plant.robot().force_sensor.noise
        } else {
            0.0
        };
        let force = self.plant.sensor_force().map(|f| {
            let mut noisy = |i: usize| {
                f[i] + if sigma > 0.0 {
                    sigma * rng.normal()
                } else {
                    0.0
                }
            };
            [noisy(0), noisy(1), noisy(2)]
        });
        let angle = |i: usize| self.encoders[i].angle(encoder_counts[i]);
        let current = |i: usize| self.current_sensors[i].current(current_counts[i]);
        Ok(Measurement {
            theta: [angle(0), angle(1), angle(2)],
            current: [current(0), current(1), current(2)],
            encoder_counts,
            current_counts,
            force,
            board_loop: None,
        })
    }

    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError> {
        self.commanded = command.pwm;
        if self.injections.is_empty() {
            self.plant.set_pwm(command.pwm);
        } else {
            let max = i16::try_from(self.plant.robot().electronics.pwm_max).unwrap_or(i16::MAX);
            self.plant.set_pwm(self.injections.bridge(command.pwm, max));
        }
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
        match fault {
            SimFault::Stall => self.inject(InjectedFault::LinkStall),
            SimFault::Recover => {
                self.clear(&FaultFilter {
                    kind: Some(crate::injection::InjectedKind::LinkStall),
                    joint: None,
                });
            }
        }
    }

    fn inject(&mut self, fault: InjectedFault) {
        self.injections.inject(
            fault,
            self.plant.time(),
            &self.last_counts,
            &self.last_current_counts,
        );
        self.apply_plant_faults();
    }

    fn clear(&mut self, filter: &FaultFilter) -> usize {
        let n = self.injections.clear(filter);
        self.apply_plant_faults();
        n
    }

    fn injected(&self) -> Vec<InjectedFault> {
        self.injections.list()
    }
}

impl SimDriver {
    /// Hands the plant its share of the faults: springs, coils, and the bridges' duty now.
    fn apply_plant_faults(&mut self) {
        let (springs, coils) = (
            self.injections.springs_broken(),
            self.injections.coils_open(),
        );
        for i in 0..3 {
            self.plant.set_spring_broken(i, springs[i]);
            self.plant.set_coil_open(i, coils[i]);
        }
        let command = ActuatorCommand {
            pwm: self.commanded,
        };
        let _ = self.write(&command);
    }
}

#[cfg(test)]
mod tests;
