//! The command targets: what a client sends, through the server's one command path as far as it is
//! pure. The server (`server/src/commands.rs`, `http/ws.rs`, `http/api.rs`) parses a WebSocket text
//! message as a [`ClientMessage`] and a REST body as the route's body type, both with
//! `json_body::parse` (`serde_json::from_slice` after refusing an empty body), checks every number
//! ([`ClientMessage::check_numbers`]), converts it ([`Command::try_from`]) and hands it to the loop,
//! which applies it to the [`Supervisor`] between cycles. Here the same calls run on a supervisor
//! and simulator of the paper's robot, a few cycles after each command, and every state after must
//! be finite. What is not pure (the token, the operator lease, the rate limit: `server/src/clients`)
//! is left to the end-to-end tests and the soak.

use std::sync::OnceLock;

use delta_core::protocol::{
    Claim, ClientMessage, ComplianceRequest, GainsRequest, Jog, JogVelocity, ModeRequest, Push,
    ReplayControl, SimFaultRequest, Snapshot, Target, TrajectoryRequest, WallRequest,
};
use delta_core::robot::RobotDescription;
use delta_core::sim::SimDriver;
use delta_core::supervisor::{Command, Supervisor};
use serde::de::DeserializeOwned;

/// The server's limit on a WebSocket message and a request body (`MAX_MESSAGE`, `MAX_BODY`), bytes.
pub const MAX_MESSAGE: usize = 16 * 1024;
/// Messages of one WebSocket input run in turn on one robot; more are ignored.
const MAX_LINES: usize = 32;
/// Control cycles run after each command.
const CYCLES: usize = 5;
/// The loop's period, s.
const DT: f64 = 1e-3;

/// The command routes with a JSON body, in the order the first byte of a [`rest_body`] input picks
/// them (byte modulo the count). `/api/record` takes a server type and a file path: the e2e tests'.
pub const ROUTES: [&str; 12] = [
    "/api/jog",
    "/api/target",
    "/api/push",
    "/api/mode",
    "/api/compliance",
    "/api/gains",
    "/api/wall",
    "/api/trajectory",
    "/api/jog_velocity",
    "/api/replay",
    "/api/claim",
    "/api/sim/fault",
];

/// WebSocket text messages, one per line (as many as [`MAX_LINES`]), run in turn on one robot, as
/// one connection's messages are.
pub fn ws_command(data: &[u8]) {
    let mut rig = Rig::new();
    for line in data.split(|&b| b == b'\n').take(MAX_LINES) {
        if let Ok(message) = parse::<ClientMessage>(line) {
            rig.handle(&message);
        }
    }
}

/// A REST body: the first byte picks the route from [`ROUTES`], the rest is the body, parsed as
/// that route's type and turned into its [`ClientMessage`] as `api::command` does.
pub fn rest_body(data: &[u8]) {
    let Some((&route, body)) = data.split_first() else {
        return;
    };
    let message = match usize::from(route) % ROUTES.len() {
        0 => parse::<Jog>(body).map(ClientMessage::Jog),
        1 => parse::<Target>(body).map(ClientMessage::Target),
        2 => parse::<Push>(body).map(ClientMessage::Push),
        3 => parse::<ModeRequest>(body).map(ClientMessage::Mode),
        4 => parse::<ComplianceRequest>(body).map(ClientMessage::Compliance),
        5 => parse::<GainsRequest>(body).map(ClientMessage::Gains),
        6 => parse::<WallRequest>(body).map(ClientMessage::Wall),
        7 => parse::<TrajectoryRequest>(body).map(ClientMessage::Trajectory),
        8 => parse::<JogVelocity>(body).map(ClientMessage::JogVelocity),
        9 => parse::<ReplayControl>(body).map(ClientMessage::Replay),
        // `api::claim`: an empty body is a claim without a name.
        10 if body.iter().all(u8::is_ascii_whitespace) => {
            Ok(ClientMessage::Claim(Claim::default()))
        }
        10 => parse::<Claim>(body).map(ClientMessage::Claim),
        _ => parse::<SimFaultRequest>(body).map(ClientMessage::SimFault),
    };
    if let Ok(message) = message {
        Rig::new().handle(&message);
    }
}

/// Why a body was refused: `json_body::parse`'s two classes (400 and 422).
#[derive(Debug)]
pub enum Refused {
    /// Empty, or not JSON (the server's 400).
    Malformed(String),
    /// JSON of the wrong shape (422).
    Invalid(String),
}

/// `json_body::parse` without the HTTP status: refuse a blank body, then `serde_json::from_slice`,
/// classified as the server classifies it (its message is built too: it goes to the client).
pub fn parse<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, Refused> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(Refused::Malformed("expected a JSON body".into()));
    }
    serde_json::from_slice(bytes).map_err(|e| match e.classify() {
        serde_json::error::Category::Data => Refused::Invalid(format!("invalid request: {e}")),
        _ => Refused::Malformed(format!("malformed JSON: {e}")),
    })
}

/// A supervisor and simulator of the paper's robot, as the server's loop holds them.
struct Rig {
    supervisor: Supervisor,
    driver: SimDriver,
}

impl Rig {
    /// A fresh robot: a copy of one built once (building it is most of an input's time).
    fn new() -> Self {
        static TEMPLATE: OnceLock<(Supervisor, SimDriver)> = OnceLock::new();
        let (supervisor, driver) = TEMPLATE.get_or_init(|| {
            let robot = RobotDescription::vca_delta();
            let supervisor = match Supervisor::new(&robot) {
                Ok(s) => s,
                Err(e) => panic!("the paper's robot has no supervisor: {e}"),
            };
            (supervisor, SimDriver::new(&robot))
        });
        Self {
            supervisor: supervisor.clone(),
            driver: driver.clone(),
        }
    }

    /// One message through the command path; refusals are typed errors and change nothing
    /// checked here beyond the state staying finite.
    fn handle(&mut self, message: &ClientMessage) {
        // An accepted message has a kind and serialises back into a message (a recording does so).
        let _ = message.kind();
        let text = match serde_json::to_string(message) {
            Ok(t) => t,
            Err(e) => panic!("{message:?} does not serialise: {e}"),
        };
        assert!(
            serde_json::from_str::<ClientMessage>(&text).is_ok(),
            "{message:?} serialises as {text}, which does not parse back"
        );
        let numbers = message.check_numbers();
        let Ok(command) = Command::try_from(message) else {
            return;
        };
        assert!(
            numbers.is_ok(),
            "Command::try_from accepted {message:?}, which check_numbers refused: {numbers:?}"
        );
        // The loop applies it between cycles; an error is the command's answer.
        let _ = self.supervisor.apply(command, &mut self.driver);
        for _ in 0..CYCLES {
            let snapshot = self.supervisor.cycle(&mut self.driver, DT);
            assert_finite(&snapshot, message);
        }
    }
}

/// Every number of a state frame is finite: the numbers a client plots, checked one by one, then
/// the whole snapshot through JSON (serde_json writes a non-finite number as `null`, which does not
/// read back as a number).
pub fn assert_finite(snapshot: &Snapshot, after: &impl std::fmt::Debug) {
    let joints = snapshot.joints.iter().flat_map(|j| {
        [
            j.theta,
            j.theta_target,
            j.current,
            j.current_limit,
            j.current_expected,
            j.spring_force,
        ]
    });
    let all = snapshot
        .ee
        .iter()
        .chain(&snapshot.target)
        .chain(&snapshot.setpoint)
        .chain(&snapshot.force_ext)
        .copied()
        .chain(joints);
    for (i, x) in all.enumerate() {
        assert!(
            x.is_finite(),
            "number {i} of the state is {x} after {after:?}"
        );
    }
    let back = serde_json::to_value(snapshot).and_then(serde_json::from_value::<Snapshot>);
    assert!(
        back.is_ok(),
        "the state after {after:?} does not survive JSON (a non-finite number?): {back:?}"
    );
}
