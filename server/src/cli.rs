//! Command-line interface of `delta-server`.

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Control loop and API of a VCA delta robot (simulated by default).
#[derive(Debug, Parser)]
#[command(name = "delta-server", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,

    #[command(flatten)]
    pub serve: ServeArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the control loop and serve the API and web UI (the default).
    Serve(ServeArgs),
    /// Print the robot's geometry, joint range and home as one JSON object.
    Info(RobotArg),
    /// Inverse kinematics: joint angles for platform position X Y Z (or one triple per stdin line).
    Ik(KinematicsArgs),
    /// Forward kinematics: platform position for joint angles T1 T2 T3 (or one triple per stdin line).
    Fk(KinematicsArgs),
    /// Static torque model: torque and current each joint needs to hold platform position X Y Z.
    Statics(KinematicsArgs),
    /// Run the papers' experiments in simulation and write CSV, PNG plots and summary.json.
    Report(ReportArgs),
    /// Serve a recording to the UI as if live, with pause, speed and seek.
    Replay(ReplayArgs),
    /// Tune the joint PIDs in simulation (Ziegler-Nichols from a relay test), print the table and
    /// optionally write the gains back into the robot's TOML.
    Tune(TuneArgs),
    /// Fit the robot's static model (torque constants, springs, friction) from a sweep of slow moves
    /// on the simulator, print it beside the plant's values and the false trips before and after,
    /// and optionally write the robot's TOML with a `[calibration]` section.
    Calibrate(CalibrateArgs),
    /// Emulate the board on a pseudo-terminal: its firmware's model against the physics, for
    /// `--driver serial:PATH` without hardware. Prints the port's path first; then takes
    /// `unplug`, `replug`, `stall MS`, `corrupt P`, `push FX FY FZ`, `pwm`, `state`, `plant` and
    /// `quit` on stdin, one per line, and answers each with one line.
    EmulateBoard(EmulateBoardArgs),
    /// Run the closed loop (supervisor, controllers and simulated robot at 1 kHz, on the 4 mm
    /// circle; no server) as fast as it can and print one JSON line: robot, sim_s, wall_s,
    /// real_time_factor, physics_hz (and control_hz, cpu_s: the thread's CPU time).
    BenchSim(BenchSimArgs),
}

#[derive(Debug, Clone, Args)]
pub struct BenchSimArgs {
    #[command(flatten)]
    pub robot: RobotArg,

    /// Simulated seconds to time (after a second of settling that is not timed). The default
    /// takes about 0.2 s of wall time: long enough that one preemption on a shared machine does
    /// not decide the figure.
    #[arg(long, default_value_t = 200.0, value_parser = seconds_in(0.001, 3600.0))]
    pub seconds: f64,
}

#[derive(Debug, Clone, Args)]
pub struct EmulateBoardArgs {
    #[command(flatten)]
    pub robot: RobotArg,

    /// Serial line rate, baud (8N1: a tenth of it in bytes per second each way), 300 to 2000000.
    #[arg(long, default_value_t = delta_core::link::rates::FIRMWARE_BAUD, value_parser = baud)]
    pub baud: u32,

    /// Where to keep the symlink to the port (default: a fresh temporary path).
    #[arg(long)]
    pub link: Option<PathBuf>,

    /// The link protocol version the board speaks (another than the server's, to test a mismatch).
    #[arg(long = "protocol-version", default_value_t = delta_core::link::LINK_VERSION)]
    pub protocol_version: u8,
}

#[derive(Debug, Clone, Args)]
pub struct TuneArgs {
    /// Which gains to write with --write: a Ziegler-Nichols rule, or `refined` (the best rule
    /// adjusted on the circle and the jog, as the paper adjusted by hand).
    #[arg(long, default_value = "refined", value_parser = ["classic", "some-overshoot", "no-overshoot", "refined"])]
    pub rule: String,

    /// Write the chosen gains into the robot description file (comments and layout kept).
    #[arg(long)]
    pub write: bool,

    /// Skip the refinement (quicker: the relay test and the rules only).
    #[arg(long)]
    pub quick: bool,

    #[command(flatten)]
    pub robot: RobotArg,
}

#[derive(Debug, Clone, Args)]
pub struct CalibrateArgs {
    /// Write the robot's description with the fitted `[calibration]` here (its comments and
    /// layout kept).
    #[arg(long)]
    pub out: Option<PathBuf>,

    /// Times each line of the sweep is travelled up and back.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=50))]
    pub repeats: u16,

    /// Which robot the sweep drives: `sim` (the description's simulated plant, faster than real
    /// time), or `serial:PATH` for the board on a serial port (in real time, through the server's
    /// control loop). Over serial the joint loop runs in the server whatever `--inner-loop`
    /// says: the board's own loop reports its PWM every other tick only, too little to see the
    /// back-EMF in (docs/MODELS.md, "Calibration over the serial link").
    #[arg(long, default_value = "sim")]
    pub driver: DriverChoice,

    #[command(flatten)]
    pub serial: SerialArgs,

    /// The server's loop rate for a sweep over serial, Hz: the joint loop's, and the rate of the
    /// samples the fit gets. Its period must cover the link's round trip (a board answers a Ping
    /// after its next 1 kHz tick: p99 2.0-2.2 ms on the emulator); where the start-up's
    /// measurement says it does not, the sweep falls back to the fastest slower rate of whole
    /// board ticks that it does (200, 167, ... Hz), down to 100 Hz, and says which it ran at.
    /// The default, every fourth tick, is the rate whose fit is least biased (docs/MODELS.md,
    /// "Calibration over the serial link").
    #[arg(long, default_value_t = 250.0, value_parser = rate_in(10.0, 1000.0))]
    pub rate: f64,

    #[command(flatten)]
    pub robot: RobotArg,
}

#[derive(Debug, Clone, Args)]
pub struct ReportArgs {
    /// Directory to write into (created if missing).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,

    /// The robot of the VCA paper's figures (Figs. 7-9, the current limit): a shipped robot's name
    /// or a path to a TOML file.
    #[arg(long, default_value = delta_assets::DEFAULT)]
    pub robot: String,

    /// The robot of the force-feedback paper's figures (Figs. 14-17): a shipped robot's name or a
    /// path to a TOML file.
    #[arg(long = "haptic-robot", default_value = delta_assets::HAPTIC)]
    pub haptic_robot: String,
}

#[derive(Debug, Clone, Args)]
pub struct RobotArg {
    /// Robot description: a shipped robot's name (vca-delta, haptic-delta) or a path to a TOML file.
    #[arg(long, default_value = delta_assets::DEFAULT)]
    pub robot: String,
}

/// Which robot the loop drives: `sim`, or `serial:PATH` (the board on a serial port).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DriverChoice {
    /// The physics simulator.
    Sim,
    /// The board on this serial port (`/dev/ttyACM0`, or the emulator's link).
    Serial(String),
}

impl std::str::FromStr for DriverChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s.split_once(':') {
            None if s == "sim" => Ok(Self::Sim),
            Some(("serial", path)) if !path.is_empty() => Ok(Self::Serial(path.to_owned())),
            Some(("serial", _)) => Err("serial needs a port: serial:/dev/ttyACM0".into()),
            _ => Err(format!(
                "`{s}` is not a driver: sim, or serial:PATH (serial:/dev/ttyACM0)"
            )),
        }
    }
}

/// Where the joint loop runs on a serial link.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum InnerLoopArg {
    /// On the board (its 1 kHz PID and current limit); the server streams setpoints.
    Board,
    /// In the server, which streams PWM: for fast links only (the round trip is measured at start).
    Pc,
}

/// The serial driver's options (ignored by the simulator).
#[derive(Debug, Clone, Args)]
pub struct SerialArgs {
    /// Serial baud rate (8N1).
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u32).range(9600..=4_000_000))]
    pub baud: u32,

    /// Where the joint loop runs: on the board, or in the server.
    #[arg(long = "inner-loop", value_enum, default_value_t = InnerLoopArg::Board)]
    pub inner_loop: InnerLoopArg,

    /// No telemetry for this long is a link fault, ms.
    #[arg(long = "link-timeout-ms", default_value_t = 50, value_parser = clap::value_parser!(u64).range(5..=10_000))]
    pub link_timeout_ms: u64,

    /// The board's link watchdog, sent in its `Config`: in a driving mode, nothing valid from the
    /// server for this long and the board unpowers its coils (fault WATCHDOG), ms; 10 to 1000, the
    /// range the board accepts. Longer rides out a stalled machine; shorter stops the coils sooner.
    #[arg(long = "watchdog-ms", default_value_t = delta_core::link::config::DEFAULT_WATCHDOG_MS, value_parser = clap::value_parser!(u16).range(10..=1000))]
    pub watchdog_ms: u16,

    /// How long to wait for the board's hello at start, ms (a stock Mega spends 1-2 s in its
    /// bootloader after the port opens).
    #[arg(long = "handshake-timeout-ms", default_value_t = 3000, value_parser = clap::value_parser!(u64).range(100..=60_000))]
    pub handshake_timeout_ms: u64,
}

#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub listen: ListenArgs,

    #[command(flatten)]
    pub robot: RobotArg,

    /// Which robot the control loop drives: `sim`, or `serial:PATH` for the board on a serial port.
    #[arg(long, default_value = "sim")]
    pub driver: DriverChoice,

    #[command(flatten)]
    pub serial: SerialArgs,

    /// Control loop rate, Hz.
    #[arg(long, default_value_t = 1000.0, value_parser = rate_in(10.0, 20_000.0))]
    pub rate: f64,

    #[command(flatten)]
    pub access: AccessArgs,

    /// Record every loop sample and accepted command into this new MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,

    /// Also serve the live robot to Foxglove (its WebSocket protocol) here, e.g. 127.0.0.1:8765;
    /// port 0 picks a free port (printed). Loopback only, and not with --private: the Foxglove
    /// server cannot check the token (docs/SERVER.md, "Foxglove").
    #[arg(long, value_name = "ADDR")]
    pub foxglove: Option<SocketAddr>,
}

#[derive(Clone, Args)]
pub struct AccessArgs {
    /// The token clients must show to control the robot (default: none on 127.0.0.1 or [::1], a
    /// random one printed at start on any other address).
    #[arg(long)]
    pub token: Option<String>,

    /// Require the token for everything but the web page and its files: state, streams, metrics.
    #[arg(long)]
    pub private: bool,

    /// Another origin (scheme://host:port) whose pages may open the WebSocket and send commands.
    #[arg(long = "allow-origin")]
    pub allow_origin: Vec<String>,

    /// Seconds a peer (an IP address; IPv6 by its /64) is locked out after 5 wrong tokens within
    /// 60 s: every request from it is answered 429 with Retry-After meanwhile, right token or not.
    #[arg(long = "token-lockout-s", default_value_t = 15, value_parser = clap::value_parser!(u32).range(1..=3600))]
    pub token_lockout_s: u32,
}

impl std::fmt::Debug for AccessArgs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the token itself.
        f.debug_struct("AccessArgs")
            .field("token", &self.token.as_ref().map(|_| "<redacted>"))
            .field("private", &self.private)
            .field("allow_origin", &self.allow_origin)
            .field("token_lockout_s", &self.token_lockout_s)
            .finish()
    }
}

#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// The recording (MCAP) to serve.
    pub file: PathBuf,

    #[command(flatten)]
    pub listen: ListenArgs,

    #[command(flatten)]
    pub access: AccessArgs,
}

/// Where and how fast to serve, for `serve` and `replay` alike.
#[derive(Debug, Clone, Args)]
pub struct ListenArgs {
    /// Address to listen on; port 0 picks a free port (the chosen address is printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,

    /// WebSocket state stream rate, Hz.
    #[arg(long = "stream-hz", default_value_t = 60.0, value_parser = rate_in(1.0, 1000.0))]
    pub stream_hz: f64,

    /// Directory of the built web front end (default: web/dist of this checkout).
    #[arg(long = "web-dir")]
    pub web_dir: Option<PathBuf>,

    /// Connections open at once, WebSockets included; one past the cap is closed at once,
    /// unanswered. (Each request's headers must also arrive within 10 s, or its connection is
    /// closed.)
    #[arg(long = "max-connections", default_value_t = 256, value_parser = clap::value_parser!(u16).range(1..))]
    pub max_connections: u16,
}

#[derive(Debug, Clone, Args)]
#[command(allow_negative_numbers = true)]
pub struct KinematicsArgs {
    /// Three numbers; without them, read one triple per line from stdin.
    #[arg(num_args = 0..=3, allow_negative_numbers = true)]
    pub values: Vec<String>,

    /// Positions in millimetres instead of metres (input and output).
    #[arg(long)]
    pub mm: bool,

    /// Angles in degrees instead of radians (input and output).
    #[arg(long)]
    pub deg: bool,

    #[command(flatten)]
    pub robot: RobotArg,
}

fn baud(s: &str) -> Result<u32, String> {
    let max = delta_core::link::rates::MAX_BAUD;
    match s.parse::<u32>() {
        Ok(b) if (300..=max).contains(&b) => Ok(b),
        _ => Err(format!(
            "must be a whole number of baud from 300 to {max} (the ATmega2560's fastest)"
        )),
    }
}

fn seconds_in(min: f64, max: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |s: &str| {
        let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
        if v.is_finite() && (min..=max).contains(&v) {
            Ok(v)
        } else {
            Err(format!("must be between {min} and {max} s"))
        }
    }
}

fn rate_in(min: f64, max: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |s: &str| {
        let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
        if v.is_finite() && (min..=max).contains(&v) {
            Ok(v)
        } else {
            Err(format!("must be between {min} and {max} Hz"))
        }
    }
}
