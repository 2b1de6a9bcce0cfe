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
    controller: JointPid,
    home: Vector3<f64>,
    target: Vector3<f64>,
    estop: bool,
    fault: Option<String>,
    seq: u64,
    t: f64,
    last: Measurement,
    ee: Vector3<f64>,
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
            controller,
            home: home.p,
            target: home.p,
            estop: false,
            fault: None,
            seq: 0,
            t: 0.0,
            last: Measurement::default(),
            ee: home.p,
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

    /// Applies a command between cycles. On error nothing changed.
    pub fn apply(&mut self, command: Command) -> Result<Outcome, CommandError> {
        let mut clamped = false;
        match command {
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
        if let Ok(pose) = self.kinematics.assemble(&self.last.theta) {
            self.ee = pose.p;
        }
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
        self.state(&command)
    }

    fn latch_fault(&mut self, reason: String) {
        if self.fault.is_none() {
            self.fault = Some(reason);
            self.controller.reset();
        }
    }

    /// The snapshot for the last cycle.
    fn state(&self, command: &ActuatorCommand) -> State {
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
            joints,
        }
    }
}

#[cfg(test)]
mod tests;
