//! What a client sends: the REST bodies and the WebSocket's tagged [`ClientMessage`], their kinds,
//! the replies to them, and their conversion into the supervisor's domain [`Command`].
//!
//! Every number a message carries goes through one check ([`ClientMessage::check_numbers`]): the
//! message lists its numbers with their names and ranges ([`ClientMessage::numeric_fields`]) and
//! [`check_fields`] refuses the first that is not finite or out of range, naming it and the range.

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::driver::SimFault;
use crate::injection::{FaultFilter, InjectedFault};
use crate::limits::{self, Field};
use crate::supervisor::{
    Command, CommandError, ComplianceRequest, GainsRequest, ModeRequest, TrajectoryRequest,
    WallRequest, check_fields,
};

/// `POST /api/jog` and `{"type": "jog"}`: move the target by this much, m. Missing axes are 0.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Jog {
    /// Along X, m.
    #[serde(default)]
    pub dx: f64,
    /// Along Y, m.
    #[serde(default)]
    pub dy: f64,
    /// Along Z, m.
    #[serde(default)]
    pub dz: f64,
}

/// `POST /api/target` and `{"type": "target"}`: go to this position, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// X, m.
    pub x: f64,
    /// Y, m.
    pub y: f64,
    /// Z, m.
    pub z: f64,
}

/// `POST /api/push` and `{"type": "push"}`: hold this force on the platform, N, until changed;
/// zeros release it. Only the simulator can push.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// Along X, N.
    #[serde(default)]
    pub fx: f64,
    /// Along Y, N.
    #[serde(default)]
    pub fy: f64,
    /// Along Z, N.
    #[serde(default)]
    pub fz: f64,
}

/// `POST /api/jog_velocity` and `{"type": "jog_velocity"}`: a continuous jog, m/s, which stops unless
/// refreshed within the deadman time (200 ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JogVelocity {
    /// m/s.
    #[serde(default)]
    pub vx: f64,
    /// m/s.
    #[serde(default)]
    pub vy: f64,
    /// m/s.
    #[serde(default)]
    pub vz: f64,
}

/// `POST /api/claim` and `{"type": "claim"}`: take control (one operator at a time).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    /// A name for others to see ("control is held by ...").
    #[serde(default)]
    pub name: Option<String>,
}

/// `POST /api/replay` and `{"type": "replay"}`: steer a replay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReplayControl {
    /// Play (at `speed`, when given).
    Play {
        /// Playback speed, 0.05..20.
        #[serde(default)]
        speed: Option<f64>,
    },
    /// Pause.
    Pause,
    /// Jump to a position, s from the start.
    Seek {
        /// s from the start.
        position: f64,
    },
}

impl ReplayControl {
    /// The numbers given, with their ranges.
    pub fn numeric_fields(&self) -> Vec<Field> {
        match self {
            ReplayControl::Play { speed } => speed
                .map(|s| limits::REPLAY_SPEED.field("speed", s))
                .into_iter()
                .collect(),
            ReplayControl::Pause => Vec::new(),
            ReplayControl::Seek { position } => {
                vec![limits::REPLAY_POSITION.field("position", *position)]
            }
        }
    }
}

/// `{"type": "traces"}`: every loop sample, in batches (about 30 a second).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TracesRequest {
    /// On or off.
    pub enabled: bool,
}

/// `POST /api/sim/fault` and `{"type": "sim_fault"}`: make the simulator act out a fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimFaultRequest {
    /// `stall` (the link goes silent) or `recover`.
    pub kind: SimFault,
}

/// A message from a client over the WebSocket.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ClientMessage {
    /// Relative move of the target.
    Jog(Jog),
    /// Absolute target.
    Target(Target),
    /// Target the home pose.
    Home,
    /// Latch the e-stop.
    Estop,
    /// Clear a latched e-stop or fault and hold where the robot is.
    Reset,
    /// Push the platform (simulator only).
    Push(Push),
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
    /// Continuous jog.
    JogVelocity(JogVelocity),
    /// Take control.
    Claim(Claim),
    /// Give control back.
    Release,
    /// Steer a replay.
    Replay(ReplayControl),
    /// Subscribe to (or leave) the full-rate traces.
    Traces(TracesRequest),
    /// Make the simulator act out a fault.
    SimFault(SimFaultRequest),
    /// Make the simulator act out a sensor, actuator or link fault (`POST /api/faults`).
    InjectFault(InjectedFault),
    /// Stop acting out injected faults (`DELETE /api/faults`).
    ClearFaults(FaultFilter),
}

/// The kind of a client message: its `"type"`, as acknowledgements and errors name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CommandKind {
    /// `jog`.
    Jog,
    /// `target`.
    Target,
    /// `home`.
    Home,
    /// `estop`.
    Estop,
    /// `reset`.
    Reset,
    /// `push`.
    Push,
    /// `mode`.
    Mode,
    /// `compliance`.
    Compliance,
    /// `gains`.
    Gains,
    /// `wall`.
    Wall,
    /// `trajectory`.
    Trajectory,
    /// `jog_velocity`.
    JogVelocity,
    /// `claim`.
    Claim,
    /// `release`.
    Release,
    /// `replay`.
    Replay,
    /// `traces`.
    Traces,
    /// `sim_fault`.
    SimFault,
    /// `inject_fault`.
    InjectFault,
    /// `clear_faults`.
    ClearFaults,
}

impl CommandKind {
    /// Every kind, in [`ClientMessage`]'s order.
    pub const ALL: [CommandKind; 19] = [
        CommandKind::Jog,
        CommandKind::Target,
        CommandKind::Home,
        CommandKind::Estop,
        CommandKind::Reset,
        CommandKind::Push,
        CommandKind::Mode,
        CommandKind::Compliance,
        CommandKind::Gains,
        CommandKind::Wall,
        CommandKind::Trajectory,
        CommandKind::JogVelocity,
        CommandKind::Claim,
        CommandKind::Release,
        CommandKind::Replay,
        CommandKind::Traces,
        CommandKind::SimFault,
        CommandKind::InjectFault,
        CommandKind::ClearFaults,
    ];

    /// The `"type"` string.
    pub fn name(self) -> &'static str {
        match self {
            CommandKind::Jog => "jog",
            CommandKind::Target => "target",
            CommandKind::Home => "home",
            CommandKind::Estop => "estop",
            CommandKind::Reset => "reset",
            CommandKind::Push => "push",
            CommandKind::Mode => "mode",
            CommandKind::Compliance => "compliance",
            CommandKind::Gains => "gains",
            CommandKind::Wall => "wall",
            CommandKind::Trajectory => "trajectory",
            CommandKind::JogVelocity => "jog_velocity",
            CommandKind::Claim => "claim",
            CommandKind::Release => "release",
            CommandKind::Replay => "replay",
            CommandKind::Traces => "traces",
            CommandKind::SimFault => "sim_fault",
            CommandKind::InjectFault => "inject_fault",
            CommandKind::ClearFaults => "clear_faults",
        }
    }
}

impl std::fmt::Display for CommandKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl ClientMessage {
    /// The message's kind (its `"type"`), for acknowledgements and errors.
    pub fn kind(&self) -> CommandKind {
        match self {
            ClientMessage::Jog(_) => CommandKind::Jog,
            ClientMessage::Target(_) => CommandKind::Target,
            ClientMessage::Home => CommandKind::Home,
            ClientMessage::Estop => CommandKind::Estop,
            ClientMessage::Reset => CommandKind::Reset,
            ClientMessage::Push(_) => CommandKind::Push,
            ClientMessage::Mode(_) => CommandKind::Mode,
            ClientMessage::Compliance(_) => CommandKind::Compliance,
            ClientMessage::Gains(_) => CommandKind::Gains,
            ClientMessage::Wall(_) => CommandKind::Wall,
            ClientMessage::Trajectory(_) => CommandKind::Trajectory,
            ClientMessage::JogVelocity(_) => CommandKind::JogVelocity,
            ClientMessage::Claim(_) => CommandKind::Claim,
            ClientMessage::Release => CommandKind::Release,
            ClientMessage::Replay(_) => CommandKind::Replay,
            ClientMessage::Traces(_) => CommandKind::Traces,
            ClientMessage::SimFault(_) => CommandKind::SimFault,
            ClientMessage::InjectFault(_) => CommandKind::InjectFault,
            ClientMessage::ClearFaults(_) => CommandKind::ClearFaults,
        }
    }

    /// The robot command this message asks for, its numbers not checked yet; `None` for the
    /// server's own messages (claim, release, replay, traces).
    pub(crate) fn to_command(&self) -> Option<Command> {
        Some(match self {
            ClientMessage::Jog(j) => Command::Jog(Vector3::new(j.dx, j.dy, j.dz)),
            ClientMessage::Target(t) => Command::Target(Vector3::new(t.x, t.y, t.z)),
            ClientMessage::Home => Command::Home,
            ClientMessage::Estop => Command::Estop,
            ClientMessage::Reset => Command::Reset,
            ClientMessage::Push(f) => Command::Push(Vector3::new(f.fx, f.fy, f.fz)),
            ClientMessage::Mode(m) => Command::Mode(*m),
            ClientMessage::Compliance(c) => Command::Compliance(*c),
            ClientMessage::Gains(g) => Command::Gains(*g),
            ClientMessage::Wall(w) => Command::Wall(*w),
            ClientMessage::Trajectory(t) => Command::Trajectory(t.clone()),
            ClientMessage::JogVelocity(v) => Command::JogVelocity(Vector3::new(v.vx, v.vy, v.vz)),
            ClientMessage::SimFault(f) => Command::Fault(f.kind),
            ClientMessage::InjectFault(f) => Command::Inject(*f),
            ClientMessage::ClearFaults(f) => Command::ClearFaults(*f),
            ClientMessage::Claim(_)
            | ClientMessage::Release
            | ClientMessage::Replay(_)
            | ClientMessage::Traces(_) => return None,
        })
    }

    /// Every number the message carries, named as on the wire, with its fixed range.
    pub fn numeric_fields(&self) -> Vec<Field> {
        match self {
            ClientMessage::Replay(r) => r.numeric_fields(),
            other => other
                .to_command()
                .map_or_else(Vec::new, |c| c.numeric_fields()),
        }
    }

    /// Checks every number of the message: the one check the server runs on everything a client
    /// sends, REST and WebSocket alike. Refuses the first number that is not finite or out of its
    /// range (and a push beyond the largest force), naming the field and the range.
    pub fn check_numbers(&self) -> Result<(), CommandError> {
        match self.to_command() {
            Some(command) => command.check_numbers(),
            None => check_fields(&self.numeric_fields()),
        }
    }
}

impl TryFrom<&ClientMessage> for Command {
    type Error = CommandError;

    /// The domain command a message asks for, its numbers checked; the server's own messages are
    /// refused.
    fn try_from(message: &ClientMessage) -> Result<Self, CommandError> {
        let command = message.to_command().ok_or_else(|| {
            CommandError::Unsupported(format!(
                "{} is for the server, not the robot",
                message.kind()
            ))
        })?;
        command.check_numbers()?;
        Ok(command)
    }
}

/// Reply to an accepted command (the REST answer has the same fields plus `"ok": true`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ack {
    /// The command's kind.
    pub command: CommandKind,
    /// The target after the command, m.
    pub target: [f64; 3],
    /// True when a jog was cut short at the edge of the workspace.
    pub clamped: bool,
}

/// Reply to a refused message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorFrame {
    /// Why, for people.
    pub message: String,
    /// The command's kind, when it could be read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<CommandKind>,
}
