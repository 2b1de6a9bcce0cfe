//! The supervisor: everything around the controller that decides what the robot should do.
//!
//! It owns the Cartesian target (always reachable), the e-stop and fault latches, and the joint
//! controller, and runs one control cycle at a time against any [`Driver`]. It has no clock: the
//! server's loop thread calls [`Supervisor::cycle`] on its deadlines, tests call it as fast as they
//! like. Commands are applied between cycles; a refused command changes nothing.

use nalgebra::Vector3;

use crate::control::{Controller, JointPid};
use crate::driver::{ActuatorCommand, Driver, Measurement};
use crate::kinematics::{DeltaKinematics, KinematicsError};
use crate::protocol::{ClientMessage, JointState, JointStatus, Mode, State};
use crate::robot::RobotDescription;
use crate::sim::loads::spring;
use crate::statics::StaticModel;

/// Largest push accepted, N. The actuators can hold a few newtons at the platform (the stall torque
/// through J⁻ᵀ); 50 N is a person leaning on the robot, and more is a typo, not a test.
pub const MAX_PUSH_FORCE: f64 = 50.0;

/// A validated request to change what the robot does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Move the target by this much, m.
    Jog(Vector3<f64>),
    /// Move the target here, m.
    Target(Vector3<f64>),
    /// Target the home pose.
    Home,
    /// Latch the e-stop: coils off.
    Estop,
    /// Clear the e-stop and fault latches and hold where the robot is.
    Reset,
    /// Hold this force on the platform, N (simulator only).
    Push(Vector3<f64>),
}

impl TryFrom<&ClientMessage> for Command {
    type Error = CommandError;

    fn try_from(message: &ClientMessage) -> Result<Self, CommandError> {
        Ok(match message {
            ClientMessage::Jog(j) => {
                Command::Jog(finite_vector(["dx", "dy", "dz"], [j.dx, j.dy, j.dz])?)
            }
            ClientMessage::Target(t) => {
                Command::Target(finite_vector(["x", "y", "z"], [t.x, t.y, t.z])?)
            }
            ClientMessage::Home => Command::Home,
            ClientMessage::Estop => Command::Estop,
            ClientMessage::Reset => Command::Reset,
            ClientMessage::Push(f) => {
                let force = finite_vector(["fx", "fy", "fz"], [f.fx, f.fy, f.fz])?;
                if force.norm() > MAX_PUSH_FORCE {
                    return Err(CommandError::ForceTooLarge {
                        magnitude: force.norm(),
                        limit: MAX_PUSH_FORCE,
                    });
                }
                Command::Push(force)
            }
        })
    }
}

fn finite_vector(names: [&'static str; 3], values: [f64; 3]) -> Result<Vector3<f64>, CommandError> {
    for (field, value) in names.into_iter().zip(values) {
        if !value.is_finite() {
            return Err(CommandError::NonFinite { field });
        }
    }
    Ok(Vector3::from(values))
}

/// Why a command was refused. Nothing changed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CommandError {
    /// A number was NaN or infinite.
    #[error("{field} must be a finite number")]
    NonFinite {
        /// The offending field.
        field: &'static str,
    },
    /// The requested target is not in the workspace.
    #[error("target unreachable: {0}")]
    Unreachable(#[source] KinematicsError),
    /// The e-stop is latched.
    #[error("e-stop is latched: send reset first")]
    EstopLatched,
    /// A driver fault is latched.
    #[error("driver fault is latched ({reason}): send reset first")]
    Faulted {
        /// The fault.
        reason: String,
    },
    /// A push beyond [`MAX_PUSH_FORCE`].
    #[error("a push of {magnitude:.1} N is beyond the {limit} N accepted")]
    ForceTooLarge {
        /// The requested force's magnitude, N.
        magnitude: f64,
        /// The largest accepted, N.
        limit: f64,
    },
    /// The driver cannot do this (e.g. real hardware cannot be pushed by the server).
    #[error("{0}")]
    Unsupported(String),
}

/// What an accepted command did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The target afterwards, m.
    pub target: Vector3<f64>,
    /// True when a jog was cut short at the edge of the workspace.
    pub clamped: bool,
}

/// Targets, latches and the controller of one robot.
#[derive(Debug, Clone)]
pub struct Supervisor {
    robot: RobotDescription,
    kinematics: DeltaKinematics,
    statics: StaticModel,
    controller: JointPid,
    home: Vector3<f64>,
    target: Vector3<f64>,
    estop: bool,
    fault: Option<String>,
    seq: u64,
    t: f64,
    last: Measurement,
    ee: Vector3<f64>,
    force_ext: Vector3<f64>,
}

impl Supervisor {
    /// A supervisor for `robot`, targeting home.
    pub fn new(robot: &RobotDescription) -> Result<Self, KinematicsError> {
        let kinematics = DeltaKinematics::new(&robot.geometry);
        let home = kinematics.home()?;
        let mut controller = JointPid::new(robot);
        controller.set_target(home.theta());
        Ok(Self {
            robot: robot.clone(),
            kinematics,
            statics: StaticModel::new(robot),
            controller,
            home: home.p,
            target: home.p,
            estop: false,
            fault: None,
            seq: 0,
            t: 0.0,
            last: Measurement::default(),
            ee: home.p,
            force_ext: Vector3::zeros(),
        })
    }

    /// The robot being supervised.
    pub fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    /// Its kinematics.
    pub fn kinematics(&self) -> &DeltaKinematics {
        &self.kinematics
    }

    /// The home position, m.
    pub fn home(&self) -> Vector3<f64> {
        self.home
    }

    /// The present target, m.
    pub fn target(&self) -> Vector3<f64> {
        self.target
    }

    /// Applies a command between cycles; `driver` is the robot the loop drives (only a push talks to
    /// it). On error nothing changed.
    pub fn apply(
        &mut self,
        command: Command,
        driver: &mut dyn Driver,
    ) -> Result<Outcome, CommandError> {
        let mut clamped = false;
        match command {
            Command::Push(force) => {
                driver
                    .set_external_force(force.into())
                    .map_err(|e| CommandError::Unsupported(e.to_string()))?;
                self.force_ext = force;
            }
            Command::Estop => {
                self.estop = true;
                self.controller.reset();
            }
            Command::Reset => {
                if self.estop || self.fault.is_some() {
                    self.estop = false;
                    self.fault = None;
                    self.controller.reset();
                    // Hold where the robot is: the measured position, pulled onto the workspace.
                    let hold = self
                        .kinematics
                        .clamp_towards(&self.home, &self.ee)
                        .map_err(CommandError::Unreachable)?;
                    self.set_target(hold.p)?;
                }
            }
            Command::Home => {
                self.require_armed()?;
                self.set_target(self.home)?;
            }
            Command::Target(p) => {
                self.require_armed()?;
                self.set_target(p)?;
            }
            Command::Jog(delta) => {
                self.require_armed()?;
                let moved = self
                    .kinematics
                    .clamp_towards(&self.target, &(self.target + delta))
                    .map_err(CommandError::Unreachable)?;
                clamped = moved.clamped;
                self.set_target(moved.p)?;
            }
        }
        Ok(Outcome {
            target: self.target,
            clamped,
        })
    }

    fn require_armed(&self) -> Result<(), CommandError> {
        if self.estop {
            return Err(CommandError::EstopLatched);
        }
        if let Some(reason) = &self.fault {
            return Err(CommandError::Faulted {
                reason: reason.clone(),
            });
        }
        Ok(())
    }

    /// Sets a target after checking it; on error the old target stays.
    fn set_target(&mut self, p: Vector3<f64>) -> Result<(), CommandError> {
        let pose = self
            .kinematics
            .inverse(&p)
            .map_err(CommandError::Unreachable)?;
        self.target = p;
        self.controller.set_target(pose.theta());
        Ok(())
    }

    /// One control cycle `dt` seconds after the last: read, update, write. A driver error latches a
    /// fault and unpowers the coils; the returned state is always finite.
    pub fn cycle(&mut self, driver: &mut dyn Driver, dt: f64) -> State {
        self.seq += 1;
        if dt.is_finite() && dt > 0.0 {
            self.t += dt;
        }
        match driver.read(dt) {
            Ok(m) if m.theta.iter().chain(&m.current).all(|v| v.is_finite()) => self.last = m,
            Ok(_) => self.latch_fault("driver reported a non-finite measurement".into()),
            Err(e) => self.latch_fault(e.to_string()),
        }
        let pose = self.kinematics.assemble(&self.last.theta);
        if let Ok(pose) = &pose {
            self.ee = pose.p;
        }
        // The static model at the measured pose: what holding it should cost (VCA paper eq. 10).
        let expected = pose
            .and_then(|p| self.statics.at_pose(&p))
            .map_or([0.0; 3], |s| s.map(|j| j.current));
        let command = if self.estop || self.fault.is_some() {
            ActuatorCommand::OFF
        } else {
            self.controller.update(&self.last, dt)
        };
        if let Err(e) = driver.write(&command) {
            self.latch_fault(e.to_string());
            // Best effort: the link just failed, but try to leave the coils unpowered.
            let _ = driver.write(&ActuatorCommand::OFF);
        }
        self.state(&command, expected)
    }

    fn latch_fault(&mut self, reason: String) {
        if self.fault.is_none() {
            self.fault = Some(reason);
            self.controller.reset();
        }
    }

    /// The snapshot for the last cycle.
    fn state(&self, command: &ActuatorCommand, expected: [f64; 3]) -> State {
        let saturated = self.controller.saturated();
        let clamp = self.robot.electronics.current_clamp;
        let pwm_max = i32::from(self.robot.electronics.pwm_max);
        let targets = self.controller.target();
        let joints = [0, 1, 2].map(|i| {
            let current = self.last.current[i];
            let status = if self.fault.is_some() {
                JointStatus::Fault
            } else if self.estop {
                JointStatus::Estop
            } else if saturated[i]
                || i32::from(command.pwm[i]).abs() >= pwm_max
                || current.abs() >= clamp
            {
                JointStatus::Saturated
            } else {
                JointStatus::Tracking
            };
            JointState {
                theta: self.last.theta[i],
                theta_target: targets[i],
                current,
                current_limit: clamp,
                status,
                current_expected: expected[i],
                pwm: command.pwm[i],
                encoder_counts: self.last.encoder_counts[i],
                spring_force: spring(&self.robot, self.last.theta[i]).force,
            }
        });
        State {
            seq: self.seq,
            t: self.t,
            mode: Mode::Position,
            ee: self.ee.into(),
            target: self.target.into(),
            estop: self.estop,
            fault: self.fault.clone(),
            force_ext: self.force_ext.into(),
            joints,
        }
    }
}

#[cfg(test)]
mod tests;
