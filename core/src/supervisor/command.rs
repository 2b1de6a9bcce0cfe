//! Commands: what may be asked of the supervisor, the one check every number of every command goes
//! through, and why a command is refused.
//!
//! Every command lists its numbers ([`Command::numeric_fields`]) with their names as the wire spells
//! them and the fixed ranges of [`crate::limits`]; [`check_fields`] refuses the first that is not
//! finite or not in range, before anything changes. Range checks that need the robot (the workspace,
//! the speed limit, the wall's stability bound) happen as the supervisor applies the command, through
//! the same [`check`].

use nalgebra::Vector3;

use super::{
    ComplianceRequest, Fault, GainsRequest, Mode, ModeRequest, PlannedTrajectory,
    TrajectoryRequest, WallRequest,
};
use crate::driver::SimFault;
use crate::injection::{FaultFilter, InjectedFault};
use crate::kinematics::KinematicsError;
use crate::limits::{self, Field, Limit, MAX_PUSH_FORCE};

/// A request to change what the robot does.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Move the target by this much, m.
    Jog(Vector3<f64>),
    /// Move the target here, m.
    Target(Vector3<f64>),
    /// Target the home pose.
    Home,
    /// Latch the e-stop: coils off.
    Estop,
    /// Clear the e-stop and fault latches and hold where the robot is, in position mode.
    Reset,
    /// Hold this force on the platform, N (simulator only).
    Push(Vector3<f64>),
    /// Switch control mode.
    Mode(ModeRequest),
    /// Set the current limit.
    Compliance(ComplianceRequest),
    /// Set joint gains.
    Gains(GainsRequest),
    /// Set the virtual wall.
    Wall(WallRequest),
    /// Start or stop a trajectory.
    Trajectory(TrajectoryRequest),
    /// Start or stop a trajectory checked beforehand by the supervisor's
    /// [`PathPlanner`](super::PathPlanner), off the control loop: only its approach is left to check.
    PlannedTrajectory(PlannedTrajectory),
    /// Continuous jog, m/s.
    JogVelocity(Vector3<f64>),
    /// Stop moving and hold where the robot is, in position mode (the operator went away).
    Hold,
    /// Act out a driver fault (simulator only; the former `/api/sim/fault`).
    Fault(SimFault),
    /// Act out a fault at a sensor, actuator or the link (simulator only).
    Inject(InjectedFault),
    /// Stop acting out injected faults (simulator only).
    ClearFaults(FaultFilter),
}

fn vector(names: [&'static str; 3], v: &Vector3<f64>, limit: Limit) -> Vec<Field> {
    names
        .into_iter()
        .zip(v.iter())
        .map(|(name, &value)| limit.field(name, value))
        .collect()
}

impl Command {
    /// Every number the command carries, named as on the wire, with its fixed range.
    pub fn numeric_fields(&self) -> Vec<Field> {
        match self {
            Command::Jog(d) => vector(["dx", "dy", "dz"], d, limits::DISPLACEMENT),
            Command::Target(p) => vector(["x", "y", "z"], p, limits::POSITION),
            Command::Push(f) => vector(["fx", "fy", "fz"], f, limits::PUSH_FORCE),
            Command::JogVelocity(v) => vector(["vx", "vy", "vz"], v, limits::VELOCITY),
            Command::Mode(m) => m.numeric_fields(),
            Command::Compliance(c) => c.numeric_fields(),
            Command::Gains(g) => g.numeric_fields(),
            Command::Wall(w) => w.numeric_fields(),
            Command::Trajectory(t) => t.numeric_fields(),
            Command::Inject(f) => f.numeric_fields(),
            Command::ClearFaults(f) => f.numeric_fields(),
            // A planned trajectory's numbers were checked when it was planned.
            Command::Home
            | Command::Estop
            | Command::Reset
            | Command::Hold
            | Command::Fault(_)
            | Command::PlannedTrajectory(_) => Vec::new(),
        }
    }

    /// Checks every number of the command (and a push's magnitude); nothing is applied.
    pub fn check_numbers(&self) -> Result<(), CommandError> {
        check_fields(&self.numeric_fields())?;
        if let Command::Push(force) = self
            && force.norm() > MAX_PUSH_FORCE
        {
            return Err(CommandError::ForceTooLarge {
                magnitude: force.norm(),
                limit: MAX_PUSH_FORCE,
            });
        }
        Ok(())
    }
}

/// Checks one number against its range; returns it when it passes.
pub fn check(field: Field) -> Result<f64, CommandError> {
    let Field { name, value, limit } = field;
    if !value.is_finite() {
        Err(CommandError::NonFinite { field: name })
    } else if limit.range().contains(&value) {
        Ok(value)
    } else {
        Err(CommandError::OutOfRange {
            field: name,
            value,
            min: limit.min,
            max: limit.max,
            unit: limit.unit,
        })
    }
}

/// Checks every number, in order; the first that fails is the error.
pub fn check_fields(fields: &[Field]) -> Result<(), CommandError> {
    fields.iter().try_for_each(|f| check(*f).map(|_| ()))
}

/// A number for people: plain where that is short, in exponent form where it is huge or tiny.
struct Number(f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && !(1e-4..1e6).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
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
    /// A number outside what is allowed.
    #[error(
        "{field} = {} {unit} is outside the allowed range [{}, {}] {unit}",
        Number(*.value),
        Number(*.min),
        Number(*.max)
    )]
    OutOfRange {
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
        /// Unit of all three.
        unit: &'static str,
    },
    /// The requested target (or a point of the requested path) is not in the workspace.
    #[error("target unreachable: {0}")]
    Unreachable(#[source] KinematicsError),
    /// The e-stop is latched.
    #[error("e-stop is latched: send reset first")]
    EstopLatched,
    /// A driver fault is latched.
    #[error("driver fault is latched ({fault}): send reset first")]
    Faulted {
        /// The fault.
        fault: Fault,
    },
    /// A push beyond [`MAX_PUSH_FORCE`].
    #[error("a push of {magnitude:.1} N is beyond the {limit} N accepted")]
    ForceTooLarge {
        /// The requested force's magnitude, N.
        magnitude: f64,
        /// The largest accepted, N.
        limit: f64,
    },
    /// The driver or robot cannot do this (e.g. real hardware cannot be pushed by the server).
    #[error("{0}")]
    Unsupported(String),
    /// The driver's start-up (handshake, calibration, homing) has not finished.
    #[error(
        "the robot is starting up ({step}): motion waits until start-up is ready (see the state's `startup`)"
    )]
    StartingUp {
        /// The step it is in.
        step: crate::driver::Startup,
    },
    /// Reset while the simulator still acts out an injected fault, or the plausibility monitor
    /// still sees one.
    #[error(
        "the fault is still present ({what}): remove it first (DELETE /api/faults), then reset"
    )]
    FaultPresent {
        /// What is still there.
        what: String,
    },
    /// The command does not apply in the current mode.
    #[error("{command} needs {needs} mode; the robot is in {mode} mode")]
    WrongMode {
        /// The command, as the wire names it.
        command: &'static str,
        /// The mode it needs.
        needs: Mode,
        /// The mode the robot is in.
        mode: Mode,
    },
}
