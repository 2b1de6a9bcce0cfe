//! The wire protocol between `delta-server` and its clients (the app, scripts, tests).
//!
//! JSON everywhere. REST bodies are the bare structs ([`Jog`], [`Target`]); WebSocket messages are
//! tagged by a `"type"` field ([`ClientMessage`], [`ServerMessage`]). All quantities are SI: metres,
//! radians, amperes, seconds. Fields are only ever added, so clients ignore the ones they do not know.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use crate::control::haptics::Wall;
use crate::robot::RobotDescription;

/// Bumped when a change would break an existing client.
pub const PROTOCOL_VERSION: u32 = 1;

/// One snapshot of the robot, as the control loop took it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct State {
    /// Increases by one every control cycle.
    pub seq: u64,
    /// Seconds since the control loop started.
    pub t: f64,
    /// Wall-clock time at which the loop took this sample, ns since the Unix epoch (0 where no clock
    /// was read, as in simulations run faster than real time).
    #[serde(default)]
    pub t_ns: u64,
    /// The active control mode.
    pub mode: Mode,
    /// End-effector (platform centre) position from the measured joint angles, m.
    pub ee: [f64; 3],
    /// The Cartesian target the controller tracks, m.
    pub target: [f64; 3],
    /// E-stop latched: coils unpowered until `reset`.
    pub estop: bool,
    /// Why the driver faulted, while a fault is latched.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault: Option<String>,
    /// External force applied to the platform by `push` (simulator only), N.
    #[serde(default)]
    pub force_ext: [f64; 3],
    /// The point the joint loops track now (the target, shaped by the speed and acceleration
    /// limits, or the virtual position in admittance mode), m.
    #[serde(default)]
    pub setpoint: [f64; 3],
    /// The platform force sensor's reading, N, where one is fitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_sensor: Option<[f64; 3]>,
    /// The current limit.
    #[serde(default)]
    pub compliance: Compliance,
    /// The virtual wall.
    #[serde(default)]
    pub wall: Wall,
    /// The trajectory being followed.
    #[serde(default)]
    pub trajectory: TrajectoryState,
    /// The joint PIDs' gains.
    #[serde(default)]
    pub gains: Gains,
    /// Who holds control (filled in by the server), if anyone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operator: Option<String>,
    /// Where a replay is (filled in by `delta-server replay`); absent when live.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayStatus>,
    /// The three legs, in leg order (0 along +X, then +120°, +240°).
    pub joints: [JointState; 3],
}

/// One actuated joint.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct JointState {
    /// Measured θ1, rad.
    pub theta: f64,
    /// θ1 the controller is driving towards, rad.
    pub theta_target: f64,
    /// Measured coil current, A.
    pub current: f64,
    /// The current this joint may draw now, A.
    pub current_limit: f64,
    /// What the joint is doing.
    pub status: JointStatus,
    /// The current the static model (VCA paper eq. 10) expects to hold the measured pose, A.
    #[serde(default)]
    pub current_expected: f64,
    /// Signed PWM duty written this cycle (the sign is the H-bridge direction).
    #[serde(default)]
    pub pwm: i16,
    /// Encoder counts since power-on.
    #[serde(default)]
    pub encoder_counts: i32,
    /// Tension of the leg's spring at the measured angle (model), N.
    #[serde(default)]
    pub spring_force: f64,
    /// The current limit has paused this joint's PID.
    #[serde(default)]
    pub paused: bool,
}

/// The current limit's settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Compliance {
    /// On or off.
    pub enabled: bool,
    /// A joint whose measured current leaves expected ± margin pauses, A.
    pub margin: f64,
}

/// Where a replay is.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ReplayStatus {
    /// Position in the recording, s from its start.
    pub position: f64,
    /// Length of the recording, s.
    pub duration: f64,
    /// Playback speed (1 is real time).
    pub speed: f64,
    /// Paused.
    pub paused: bool,
}

/// The joint PIDs' gains (the VCA paper's eq. 11), PWM counts per encoder count.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Gains {
    /// PWM/count, per joint.
    pub kp: [f64; 3],
    /// PWM/(count·s), per joint.
    pub ki: [f64; 3],
    /// PWM·s/count, per joint.
    pub kd: [f64; 3],
    /// Eq. 12's threshold, counts.
    pub dead_band: u32,
    /// Static-model feedforward on.
    pub feedforward: bool,
}

impl From<&crate::robot::Control> for Gains {
    fn from(c: &crate::robot::Control) -> Self {
        Self {
            kp: c.kp,
            ki: c.ki,
            kd: c.kd,
            dead_band: c.dead_band,
            feedforward: c.feedforward,
        }
    }
}

/// The trajectory being followed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrajectoryState {
    /// `none`, `circle`, `waypoints` or `velocity` (a continuous jog).
    pub kind: String,
    /// Seconds since it started.
    pub elapsed: f64,
}

impl Default for TrajectoryState {
    fn default() -> Self {
        Self {
            kind: "none".into(),
            elapsed: 0.0,
        }
    }
}

/// What a joint is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum JointStatus {
    /// Following its target.
    #[default]
    Tracking,
    /// Paused by the current limit: yielding to an external force.
    Limiting,
    /// Output at the PWM or current limit of the driver.
    Saturated,
    /// Unpowered by the e-stop.
    Estop,
    /// Unpowered after a driver fault.
    Fault,
}

/// Control modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The VCA paper's joint PIDs on the angles from inverse kinematics of the setpoint.
    #[default]
    Position,
    /// The measured force drives a virtual mass-damper whose position the joint PIDs track.
    Admittance,
    /// The measured position drives a virtual spring-damper whose force the actuators display.
    Impedance,
}

impl Mode {
    /// The mode's name in the API.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Position => "position",
            Mode::Admittance => "admittance",
            Mode::Impedance => "impedance",
        }
    }
}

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

/// `POST /api/mode` and `{"type": "mode"}`: switch control mode, optionally with its virtual dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModeRequest {
    /// The mode.
    pub mode: Mode,
    /// Admittance: virtual mass, kg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Admittance or impedance: virtual damping, N·s/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Impedance: virtual stiffness towards where the mode was entered, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
}

/// `POST /api/compliance` and `{"type": "compliance"}`: the current limit. Missing fields stay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ComplianceRequest {
    /// On or off.
    #[serde(default)]
    pub enabled: Option<bool>,
    /// Margin, A.
    #[serde(default)]
    pub margin: Option<f64>,
}

/// `POST /api/gains` and `{"type": "gains"}`: joint PID gains (PWM counts per encoder count). `joint`
/// picks one joint (0-2); without it every joint. Missing fields stay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GainsRequest {
    /// Which joint, 0-2; all when missing.
    #[serde(default)]
    pub joint: Option<usize>,
    /// PWM/count.
    #[serde(default)]
    pub kp: Option<f64>,
    /// PWM/(count·s).
    #[serde(default)]
    pub ki: Option<f64>,
    /// PWM·s/count.
    #[serde(default)]
    pub kd: Option<f64>,
    /// Counts (eq. 12), for every joint.
    #[serde(default)]
    pub dead_band: Option<u32>,
    /// Static-model feedforward on or off, for every joint.
    #[serde(default)]
    pub feedforward: Option<bool>,
}

/// `POST /api/wall` and `{"type": "wall"}`. Missing numbers stay as they were.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WallRequest {
    /// On or off.
    pub enabled: bool,
    /// Height of the surface, m.
    #[serde(default)]
    pub z: Option<f64>,
    /// N/m.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// N·s/m.
    #[serde(default)]
    pub damping: Option<f64>,
    /// kg.
    #[serde(default)]
    pub inertia: Option<f64>,
}

/// `POST /api/trajectory` and `{"type": "trajectory"}`, tagged by `"kind"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryRequest {
    /// A horizontal circle (the VCA paper's Fig. 8: radius 4 mm).
    Circle {
        /// Centre, m; home when missing.
        #[serde(default)]
        center: Option<[f64; 3]>,
        /// Radius, m.
        radius: f64,
        /// Seconds per revolution.
        period: f64,
        /// How many revolutions; until `stop` when missing.
        #[serde(default)]
        revolutions: Option<f64>,
    },
    /// A straight line to a point.
    Line {
        /// The end, m.
        to: [f64; 3],
        /// Cruise speed, m/s; the speed limit when missing.
        #[serde(default)]
        speed: Option<f64>,
    },
    /// Straight lines through points in turn.
    Waypoints {
        /// The points, m.
        points: Vec<[f64; 3]>,
        /// Cruise speed, m/s; the speed limit when missing.
        #[serde(default)]
        speed: Option<f64>,
    },
    /// A straight line home.
    Home {
        /// Cruise speed, m/s.
        #[serde(default)]
        speed: Option<f64>,
    },
    /// Stop where the setpoint is.
    Stop,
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

/// `{"type": "traces"}`: every loop sample, in batches (about 30 a second).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TracesRequest {
    /// On or off.
    pub enabled: bool,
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
}

impl ClientMessage {
    /// The message's `"type"`, for acknowledgements and errors.
    pub fn kind(&self) -> &'static str {
        match self {
            ClientMessage::Jog(_) => "jog",
            ClientMessage::Target(_) => "target",
            ClientMessage::Home => "home",
            ClientMessage::Estop => "estop",
            ClientMessage::Reset => "reset",
            ClientMessage::Push(_) => "push",
            ClientMessage::Mode(_) => "mode",
            ClientMessage::Compliance(_) => "compliance",
            ClientMessage::Gains(_) => "gains",
            ClientMessage::Wall(_) => "wall",
            ClientMessage::Trajectory(_) => "trajectory",
            ClientMessage::JogVelocity(_) => "jog_velocity",
            ClientMessage::Claim(_) => "claim",
            ClientMessage::Release => "release",
            ClientMessage::Replay(_) => "replay",
            ClientMessage::Traces(_) => "traces",
        }
    }
}

/// A message from the server over the WebSocket.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// First frame on every connection: what the server drives.
    Hello(Hello),
    /// A state snapshot, sent at the stream rate.
    State(State),
    /// A command was accepted.
    Ack(Ack),
    /// A message was refused; nothing changed.
    Error(ErrorFrame),
    /// State frames this client was too slow to take were dropped.
    Dropped(Dropped),
    /// A batch of full-rate loop samples (after `{"type": "traces", "enabled": true}`).
    Trace(TraceBatch),
}

/// Frames dropped for a slow client.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dropped {
    /// Dropped since the last notice.
    pub frames: u64,
    /// Dropped on this connection in all.
    pub total: u64,
}

/// A batch of loop samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceBatch {
    /// The samples, oldest first.
    pub samples: Vec<TraceSample>,
    /// Samples lost since the last batch (the client fell behind).
    pub lost: u64,
}

/// One loop sample, trimmed to what a plot needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TraceSample {
    /// Loop cycle.
    pub seq: u64,
    /// s since the loop started.
    pub t: f64,
    /// Wall clock, ns since the Unix epoch.
    pub t_ns: u64,
    /// Measured current per joint, A.
    pub current: [f64; 3],
    /// Expected current per joint, A.
    pub current_expected: [f64; 3],
    /// θ1 per joint, rad.
    pub theta: [f64; 3],
    /// PWM per joint.
    pub pwm: [i16; 3],
}

impl From<&State> for TraceSample {
    fn from(s: &State) -> Self {
        Self {
            seq: s.seq,
            t: s.t,
            t_ns: s.t_ns,
            current: s.joints.map(|j| j.current),
            current_expected: s.joints.map(|j| j.current_expected),
            theta: s.joints.map(|j| j.theta),
            pwm: s.joints.map(|j| j.pwm),
        }
    }
}

/// What the server drives, sent once per connection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// [`PROTOCOL_VERSION`] of the server.
    pub protocol: u32,
    /// The server's crate version.
    pub server: String,
    /// Which driver the loop owns (`sim`, `serial`).
    pub driver: String,
    /// The full robot description, so clients can draw it.
    pub robot: RobotDescription,
}

/// Reply to an accepted command (the REST answer has the same fields plus `"ok": true`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ack {
    /// The command's `"type"`.
    pub command: String,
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
    /// The command's `"type"`, when it could be read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn client_messages_are_tagged() {
        let m: ClientMessage = serde_json::from_str(r#"{"type":"jog","dx":0.001}"#).expect("jog");
        assert_eq!(
            m,
            ClientMessage::Jog(Jog {
                dx: 0.001,
                dy: 0.0,
                dz: 0.0
            })
        );
        let m: ClientMessage = serde_json::from_str(r#"{"type":"home"}"#).expect("home");
        assert_eq!(m, ClientMessage::Home);
        assert_eq!(
            serde_json::to_string(&ClientMessage::Target(Target {
                x: 0.0,
                y: 0.0,
                z: 0.1
            }))
            .expect("ser"),
            r#"{"type":"target","x":0.0,"y":0.0,"z":0.1}"#
        );
    }

    #[test]
    fn nested_trajectory_messages() {
        let m: ClientMessage = serde_json::from_str(
            r#"{"type":"trajectory","kind":"circle","radius":0.004,"period":4}"#,
        )
        .expect("circle");
        assert_eq!(
            m,
            ClientMessage::Trajectory(TrajectoryRequest::Circle {
                center: None,
                radius: 0.004,
                period: 4.0,
                revolutions: None
            })
        );
        let m: ClientMessage =
            serde_json::from_str(r#"{"type":"trajectory","kind":"stop"}"#).expect("stop");
        assert_eq!(m, ClientMessage::Trajectory(TrajectoryRequest::Stop));
        assert!(
            serde_json::from_str::<ClientMessage>(
                r#"{"type":"trajectory","kind":"circle","radius":1,"period":1,"spin":2}"#
            )
            .is_err()
        );
        let m: ClientMessage =
            serde_json::from_str(r#"{"type":"mode","mode":"impedance"}"#).expect("mode");
        assert!(matches!(
            m,
            ClientMessage::Mode(ModeRequest {
                mode: Mode::Impedance,
                ..
            })
        ));
    }

    #[test]
    fn mistakes_are_refused() {
        for bad in [
            r#"{"type":"jog","dX":0.001}"#,
            r#"{"type":"jog","dx":"1"}"#,
            r#"{"type":"target","x":0.0,"y":0.0}"#,
            r#"{"type":"fly"}"#,
            r#"{"dx":0.001}"#,
        ] {
            assert!(
                serde_json::from_str::<ClientMessage>(bad).is_err(),
                "{bad} accepted"
            );
        }
    }

    #[test]
    fn state_frames_carry_the_type_and_all_fields() {
        let joint = JointState {
            theta: 0.1,
            theta_target: 0.1,
            current: 1.0,
            current_limit: 6.0,
            status: JointStatus::Tracking,
            current_expected: 1.0,
            pwm: 100,
            encoder_counts: 127,
            spring_force: 1.5,
            paused: false,
        };
        let state = State {
            seq: 7,
            t: 0.007,
            t_ns: 1_700_000_000_000_000_000,
            mode: Mode::Position,
            ee: [0.0, 0.0, 0.16],
            target: [0.0, 0.0, 0.16],
            estop: false,
            fault: None,
            force_ext: [0.0; 3],
            setpoint: [0.0, 0.0, 0.16],
            force_sensor: None,
            compliance: Compliance {
                enabled: true,
                margin: 0.3,
            },
            wall: Wall::disabled(0.15),
            trajectory: TrajectoryState::default(),
            gains: Gains::default(),
            operator: None,
            replay: None,
            joints: [joint; 3],
        };
        let v: serde_json::Value =
            serde_json::to_value(ServerMessage::State(state.clone())).expect("to value");
        assert_eq!(v["type"], "state");
        assert_eq!(v["seq"], 7);
        assert_eq!(v["joints"][2]["status"], "tracking");
        for key in [
            "theta",
            "theta_target",
            "current",
            "current_limit",
            "status",
        ] {
            assert!(v["joints"][0].get(key).is_some(), "{key}");
        }
        let back: ServerMessage = serde_json::from_value(v).expect("from value");
        assert_eq!(back, ServerMessage::State(state));
    }
}
