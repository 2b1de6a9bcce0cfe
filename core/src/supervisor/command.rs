//! Commands: what a client may ask of the supervisor, checked for finite numbers on the way in, and
//! why a command is refused. Range checks that need the robot (the workspace, the wall's stability
//! bound) happen when the supervisor applies the command.

use nalgebra::Vector3;

use crate::kinematics::KinematicsError;
use crate::protocol::{
    ClientMessage, ComplianceRequest, GainsRequest, Mode, ModeRequest, TrajectoryRequest,
    WallRequest,
};

/// Largest push accepted, N. The actuators can hold a few newtons at the platform (the stall torque
/// through J⁻ᵀ); 50 N is a person leaning on the robot, and more is a typo, not a test.
pub const MAX_PUSH_FORCE: f64 = 50.0;

/// A request to change what the robot does, its numbers known to be finite.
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
    /// Continuous jog, m/s.
    JogVelocity(Vector3<f64>),
    /// Stop moving and hold where the robot is, in position mode (the operator went away).
    Hold,
    /// Act out a driver fault (simulator only).
    Fault(crate::driver::SimFault),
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
            ClientMessage::Mode(m) => {
                finite_options(&[
                    ("mass", m.mass),
                    ("damping", m.damping),
                    ("stiffness", m.stiffness),
                ])?;
                Command::Mode(*m)
            }
            ClientMessage::Compliance(c) => {
                finite_options(&[("margin", c.margin)])?;
                Command::Compliance(*c)
            }
            ClientMessage::Gains(g) => {
                finite_options(&[("kp", g.kp), ("ki", g.ki), ("kd", g.kd)])?;
                Command::Gains(*g)
            }
            ClientMessage::Wall(w) => {
                finite_options(&[
                    ("z", w.z),
                    ("stiffness", w.stiffness),
                    ("damping", w.damping),
                    ("inertia", w.inertia),
                ])?;
                Command::Wall(*w)
            }
            ClientMessage::Trajectory(t) => {
                check_trajectory(t)?;
                Command::Trajectory(t.clone())
            }
            ClientMessage::JogVelocity(v) => {
                Command::JogVelocity(finite_vector(["vx", "vy", "vz"], [v.vx, v.vy, v.vz])?)
            }
            ClientMessage::Claim(_)
            | ClientMessage::Release
            | ClientMessage::Replay(_)
            | ClientMessage::Traces(_) => {
                return Err(CommandError::Unsupported(format!(
                    "{} is for the server, not the robot",
                    message.kind()
                )));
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

fn finite_options(values: &[(&'static str, Option<f64>)]) -> Result<(), CommandError> {
    match values
        .iter()
        .find(|(_, v)| v.is_some_and(|v| !v.is_finite()))
    {
        Some((field, _)) => Err(CommandError::NonFinite { field }),
        None => Ok(()),
    }
}

fn check_trajectory(t: &TrajectoryRequest) -> Result<(), CommandError> {
    match t {
        TrajectoryRequest::Circle {
            center,
            radius,
            period,
            revolutions,
        } => {
            if let Some(c) = center {
                finite_vector(["center", "center", "center"], *c)?;
            }
            finite_options(&[
                ("radius", Some(*radius)),
                ("period", Some(*period)),
                ("revolutions", *revolutions),
            ])
        }
        TrajectoryRequest::Line { to, speed } => {
            finite_vector(["to", "to", "to"], *to)?;
            finite_options(&[("speed", *speed)])
        }
        TrajectoryRequest::Waypoints { points, speed } => {
            for p in points {
                finite_vector(["points", "points", "points"], *p)?;
            }
            finite_options(&[("speed", *speed)])
        }
        TrajectoryRequest::Home { speed } => finite_options(&[("speed", *speed)]),
        TrajectoryRequest::Stop => Ok(()),
    }
}

/// Checks `value` against `[min, max]`.
pub(super) fn in_range(
    field: &'static str,
    value: f64,
    min: f64,
    max: f64,
    unit: &'static str,
) -> Result<f64, CommandError> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(CommandError::OutOfRange {
            field,
            value,
            min,
            max,
            unit,
        })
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
    #[error("{field} = {value} {unit} is outside the allowed range [{min}, {max}] {unit}")]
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
    /// The driver or robot cannot do this (e.g. real hardware cannot be pushed by the server).
    #[error("{0}")]
    Unsupported(String),
    /// The command does not apply in the current mode.
    #[error("{command} needs {needs} mode; the robot is in {mode} mode")]
    WrongMode {
        /// The command.
        command: &'static str,
        /// The mode it needs.
        needs: &'static str,
        /// The mode the robot is in.
        mode: &'static str,
    },
}

impl CommandError {
    pub(super) fn wrong_mode(command: &'static str, mode: Mode) -> Self {
        CommandError::WrongMode {
            command,
            needs: Mode::Position.name(),
            mode: mode.name(),
        }
    }
}
