//! The hardware boundary, as ros2_control draws it: a driver `read`s measurements and `write`s
//! commands; a controller turns one into the other; a loop owns both and times them. The simulator
//! is a driver like any other, so the loop cannot tell it from the bench robot.
//!
//! [`Driver`] holds only what hardware can do: read, write PWM, take a joint demand where the joint
//! loop runs on the board ([`InnerLoop::Board`]), take the loop's settings, e-stop, say what it is
//! and how far its start-up has come. What only a simulator can do (push the platform, act out a
//! fault) is [`SimControls`], which a driver offers through [`Driver::sim`]: the simulator does,
//! hardware answers `None`, so a hardware driver is never asked.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::control::{Compliance, JointTargets};
pub use crate::link::rates::InnerLoop;
use crate::robot::Control;

/// What the robot's sensors report in one cycle, raw and converted as the board's firmware does.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// θ1 of each leg, rad: the encoder count turned into an angle.
    pub theta: [f64; 3],
    /// Coil current of each actuator, A: the ADC reading turned into a current.
    pub current: [f64; 3],
    /// Quadrature encoder counts since power-on (whole counts: the resolution of `theta`).
    pub encoder_counts: [i32; 3],
    /// Raw ADC readings of the current sensors (whole counts: the resolution of `current`).
    pub current_counts: [u16; 3],
    /// The platform force sensor's reading, N, where one is fitted (the force the hand passes into the
    /// platform).
    pub force: Option<[f64; 3]>,
    /// What the board's own joint loop did, where the loop runs on the board
    /// ([`InnerLoop::Board`]): the PWM it applied and each joint's limit and saturation flags. The
    /// state reports these exactly as it reports the server's own loop.
    pub board_loop: Option<BoardLoop>,
}

/// One tick of the joint loop that runs on the board, as its telemetry reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoardLoop {
    /// The signed PWM duty the H-bridges got.
    pub pwm: [i16; 3],
    /// The current limit paused the joint's PID.
    pub limiting: [bool; 3],
    /// The joint's PWM is at ±pwm_max.
    pub saturated: [bool; 3],
    /// The board's clock at the tick the telemetry reports, µs (wraps every 71 minutes): when the
    /// measurement was taken, which the PC's own loop time says only to within a tick.
    pub board_time_us: u32,
}

/// What the motor drivers are told in one cycle: the H-bridge direction pins and 8-bit PWM of each
/// actuator, as one signed duty (`-pwm_max..=pwm_max`; the sign picks the direction).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ActuatorCommand {
    /// Signed PWM duty per actuator.
    pub pwm: [i16; 3],
}

impl ActuatorCommand {
    /// All coils unpowered: the safe state.
    pub const OFF: Self = Self { pwm: [0; 3] };
}

/// What the supervisor asks of the driver in one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Actuation {
    /// Coils unpowered, and kept so: an e-stop or a fault is latched. The driver powers nothing,
    /// not even for its own start-up (homing waits).
    Off,
    /// Nothing to track yet, but power is allowed: the driver's start-up may run its own motions
    /// (homing). A driver that is ready treats it as [`Actuation::Off`].
    Standby,
    /// This PWM (the server's own joint loop, or impedance mode's τ = Jᵀ F).
    Pwm(ActuatorCommand),
    /// The joint demand for a joint loop on the board ([`InnerLoop::Board`]): targets, the static
    /// model's currents, and whether the current limit may act.
    Joints(JointTargets),
}

/// What the joint loop is set to: gains, dead band, filter, feedforward, and the current limit.
/// A driver whose loop runs on the board sends it there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSettings {
    /// Gains, dead band, derivative filter, feedforward.
    pub control: Control,
    /// The current limit.
    pub compliance: Compliance,
}

/// Why a driver could not read or write.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// The hardware did not answer in time.
    #[error("driver did not answer within {after_ms} ms")]
    Timeout {
        /// How long the driver waited, ms.
        after_ms: u64,
    },
    /// The link to the hardware failed.
    #[error("driver link failed: {message}")]
    Link {
        /// The underlying error.
        message: String,
    },
    /// The hardware answered with something the driver does not understand.
    #[error("driver protocol error: {message}")]
    Protocol {
        /// What was wrong.
        message: String,
    },
    /// The driver cannot do what was asked (e.g. a joint demand to a driver without a board loop).
    #[error("the {driver} driver cannot {what}")]
    Unsupported {
        /// The driver's name.
        driver: &'static str,
        /// What it cannot do.
        what: String,
    },
    /// No telemetry from the board within the link timeout.
    #[error("no telemetry from the board on {port} for {after_ms} ms (link timeout); reconnecting")]
    LinkTimeout {
        /// The port.
        port: String,
        /// How long since the last telemetry, ms.
        after_ms: u64,
    },
    /// The port went away (unplugged, or the board reset it).
    #[error("lost the serial port {port}: {reason}; reconnecting")]
    LinkLost {
        /// The port.
        port: String,
        /// What the operating system said.
        reason: String,
    },
    /// Too many corrupt frames.
    #[error(
        "{corrupt} of {frames} frames from the board were corrupt in {window_ms} ms (more than {threshold_percent}%): the link is not usable"
    )]
    CorruptFlood {
        /// Corrupt frames in the window.
        corrupt: u64,
        /// Frames (good and corrupt) in the window.
        frames: u64,
        /// The window, ms.
        window_ms: u64,
        /// The share above which the link is faulted, %.
        threshold_percent: u64,
    },
    /// The board speaks another version of the link protocol.
    #[error(
        "the board on {port} speaks link protocol version {board}, this server speaks {host}: flash the firmware built from this checkout (cargo xtask firmware)"
    )]
    VersionMismatch {
        /// The port.
        port: String,
        /// The board's version.
        board: u8,
        /// Ours.
        host: u8,
    },
    /// The board raised a fault.
    #[error("{message}")]
    Board {
        /// Which.
        fault: BoardFault,
        /// The joint concerned, where one is.
        joint: Option<usize>,
        /// For people.
        message: String,
    },
    /// A step of the start-up failed (calibration, homing).
    #[error("{message}")]
    Startup {
        /// The step.
        step: Startup,
        /// The joint concerned, where one is.
        joint: Option<usize>,
        /// For people.
        message: String,
    },
}

/// A fault the board latched (its `DL_FLT_*` bits), as the driver reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BoardFault {
    /// Its watchdog: nothing valid from the PC for `watchdog_ms` in a driving mode.
    Watchdog,
    /// A joint's filtered current beyond the overcurrent limit.
    Overcurrent,
    /// Its hardware e-stop input.
    Estop,
    /// A 1 kHz tick overran, or its UART receiver lost a byte.
    Overrun,
    /// An impossible quadrature step.
    Encoder,
    /// A current sensor read 0 or full scale.
    Adc,
    /// The board reset (brown-out, watchdog, power): its encoders no longer count from home.
    Reset,
}

/// The kind of robot a driver drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DriverKind {
    /// The physics simulator.
    #[default]
    Sim,
    /// The board on a serial link.
    Serial,
    /// A recording played back.
    Replay,
}

impl DriverKind {
    /// Its name in the API and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DriverKind::Sim => "sim",
            DriverKind::Serial => "serial",
            DriverKind::Replay => "replay",
        }
    }
}

/// What a driver is (the state's `driver`): `{"kind", "port"?, "baud"?, "inner_loop"?}`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
pub struct DriverInfo {
    /// The kind.
    pub kind: DriverKind,
    /// The serial port, as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub port: Option<String>,
    /// The serial link's baud rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baud: Option<u32>,
    /// Where the joint loop runs, on a serial link. Absent: in the server.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inner_loop: Option<InnerLoop>,
}

impl DriverInfo {
    /// The simulator.
    pub fn sim() -> Self {
        Self::default()
    }

    /// Where the joint loop runs: on the board only where the driver says so.
    pub fn loop_on_board(&self) -> bool {
        self.inner_loop == Some(InnerLoop::Board)
    }
}

/// How far a driver's start-up has come (the state's `startup`). Motion waits for `ready`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Startup {
    /// Opening the link: hello, versions, capabilities.
    Handshake,
    /// Measuring the current sensors' zero at rest.
    Calibrating,
    /// Driving each actuator onto its end stop to zero the encoders.
    Homing,
    /// Running.
    #[default]
    Ready,
}

impl Startup {
    /// Its name in the API.
    pub fn name(self) -> &'static str {
        match self {
            Startup::Handshake => "handshake",
            Startup::Calibrating => "calibrating",
            Startup::Homing => "homing",
            Startup::Ready => "ready",
        }
    }
}

impl std::fmt::Display for Startup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The link's quality in a few numbers, small enough for every state frame (the full figures are
/// in `GET /api/metrics`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct LinkQuality {
    /// Telemetry frames received per second of the board's clock.
    pub telemetry_hz: f64,
    /// Frames dropped for a bad CRC, since start.
    pub crc_errors: u64,
    /// Other frames dropped (framing, version, length, lost whole), since start.
    pub dropped: u64,
    /// Reconnections since start.
    pub reconnects: u64,
    /// Below the expected telemetry rate, corrupting, reconnecting or slow to answer.
    pub degraded: bool,
}

/// A fault a simulator can be told to act out, to exercise the watchdog and the safe states.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum SimFault {
    /// The link goes silent: every read times out, as a pulled cable would.
    Stall,
    /// The link answers again.
    Recover,
}

/// What only a simulator can do. Hardware is pushed by real hands and fails by itself.
pub trait SimControls {
    /// Applies a force (N, robot frame) to the platform until changed: the hand of a person pushing
    /// the robot.
    fn set_external_force(&mut self, force: [f64; 3]);

    /// Acts out a link fault (the former `/api/sim/fault`): `Stall` injects
    /// [`InjectedFault::LinkStall`](crate::injection::InjectedFault::LinkStall), `Recover` clears it.
    fn act_out(&mut self, fault: SimFault);

    /// Starts acting out `fault` from the next read (replacing one of the same kind and joint).
    fn inject(&mut self, fault: crate::injection::InjectedFault);

    /// Stops acting out the faults `filter` matches; returns how many.
    fn clear(&mut self, filter: &crate::injection::FaultFilter) -> usize;

    /// The faults being acted out.
    fn injected(&self) -> Vec<crate::injection::InjectedFault>;
}

/// A robot, real or simulated.
pub trait Driver: Send {
    /// What it is (kind, port, baud, where the joint loop runs).
    fn info(&self) -> DriverInfo;

    /// How far its start-up has come; a simulator is ready at once.
    fn startup(&self) -> Startup {
        Startup::Ready
    }

    /// Measurements at the start of a cycle. `period` is the time since the previous `read`, s; a
    /// simulator advances its physics by it under the last written command, hardware ignores it.
    fn read(&mut self, period: f64) -> Result<Measurement, DriverError>;

    /// Commands the actuators until the next `write`.
    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError>;

    /// This cycle's demand. By default PWM goes to [`Driver::write`], `Off` and `Standby` write
    /// zero PWM, and a joint demand is refused: only a driver whose loop runs on the board takes it.
    fn actuate(&mut self, actuation: &Actuation) -> Result<(), DriverError> {
        match actuation {
            Actuation::Off | Actuation::Standby => self.write(&ActuatorCommand::OFF),
            Actuation::Pwm(command) => self.write(command),
            Actuation::Joints(_) => Err(DriverError::Unsupported {
                driver: self.info().kind.name(),
                what: "run a joint loop of its own".into(),
            }),
        }
    }

    /// The joint loop's settings changed (gains, dead band, the current limit): a driver whose loop
    /// runs on the board sends them there, or refuses what the board cannot hold.
    fn configure(&mut self, settings: &LoopSettings) -> Result<(), DriverError> {
        let _ = settings;
        Ok(())
    }

    /// The e-stop was pressed: hardware stops its coils at once, before the next cycle's zero.
    fn estop(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    /// The link's quality, for a driver with a link.
    fn link_quality(&self) -> Option<LinkQuality> {
        None
    }

    /// The simulator's extras, for a simulator; hardware has none.
    fn sim(&mut self) -> Option<&mut dyn SimControls> {
        None
    }
}
