//! The offline demo: `delta-core`'s supervisor and simulator running inside the app, for a page
//! with no server behind it (`?demo`, or no server within [`FALLBACK_AFTER_S`] of loading) and for
//! `delta-app --demo`.
//!
//! [`LocalSim`] stands where the WebSocket would: it takes the same [`ClientMessage`]s and yields
//! the same [`ServerMessage`]s (a hello naming the robot, state frames at [`STATE_HZ`], trace
//! batches once asked for, an ack or an error frame for every command), so the rest of the UI
//! cannot tell it from `delta-server`. Robot commands take the server's own path
//! ([`Command::try_from`], then [`Supervisor::apply`]), so a refusal reads as the server's would.
//! The demo user is the only client, so there is nobody to hold control against: a claim is
//! granted and named in the state frames, a release clears it.
//!
//! Time: the app calls [`LocalSim::poll`] every frame with its clock (in the browser eframe's
//! frames are `requestAnimationFrame`). The elapsed time feeds an accumulator that runs fixed
//! 1 ms cycles, as the server's loop runs at 1 kHz; at most [`MAX_CATCH_UP_S`] of cycles run in one
//! frame, so a tab that was hidden for a minute does not spend its next frame simulating the
//! minute (the simulation falls behind the clock instead, as a starved server loop would).

mod banner;
#[cfg(test)]
mod tests;

pub use banner::{BANNER, show_banner};

use delta_core::driver::Driver as _;
use delta_core::kinematics::KinematicsError;
use delta_core::protocol::{
    self, Ack, ClientMessage, CommandKind, ErrorFrame, Hello, ServerMessage, State, TraceBatch,
    TraceSample,
};
use delta_core::robot::RobotDescription;
use delta_core::sim::SimDriver;
use delta_core::supervisor::{Command, Supervisor};

/// The control period, s: the server's default loop rate, 1 kHz.
pub const PERIOD_S: f64 = 1e-3;
/// State frames a second: the server's default stream rate.
pub const STATE_HZ: f64 = 60.0;
/// The most simulated time one poll catches up on, s.
pub const MAX_CATCH_UP_S: f64 = 0.1;
/// How long the page waits for a server before it runs the demo instead, s.
pub const FALLBACK_AFTER_S: f64 = 5.0;
/// The most characters of a name the server keeps for an operator.
const MAX_NAME_CHARS: usize = 64;

/// A simulated robot behind the [`crate::Connection`] interface.
pub struct LocalSim {
    supervisor: Supervisor,
    driver: SimDriver,
    hello: Hello,
    /// The latest cycle's state.
    state: State,
    /// The first poll has been (and with it the hello).
    started: bool,
    /// The app clock at the last poll, s; `None` before the first.
    last_now: Option<f64>,
    /// Simulated time owed to the loop, s (less than one period after a poll).
    owed: f64,
    /// Simulated time since the last state frame, s.
    since_frame: f64,
    /// Who claimed control, by name.
    operator: Option<String>,
    /// Full-rate samples are wanted.
    traces: bool,
    /// What the next poll hands over: the hello, replies, frames.
    pending: Vec<ServerMessage>,
    /// Samples since the last trace batch.
    samples: Vec<TraceSample>,
    /// Cycles dropped by the catch-up cap, in all (overruns, in the server's terms).
    skipped: u64,
}

impl LocalSim {
    /// The default robot (the paper's VCA delta), simulated.
    pub fn vca_delta() -> Result<Self, KinematicsError> {
        Self::new(&RobotDescription::vca_delta())
    }

    /// `robot`, simulated, at rest on its end stops and about to rise to home, as a freshly
    /// started `delta-server` has it.
    pub fn new(robot: &RobotDescription) -> Result<Self, KinematicsError> {
        let mut supervisor = Supervisor::new(robot)?.with_period(PERIOD_S);
        let mut driver = SimDriver::new(robot);
        let hello = Hello {
            protocol: protocol::PROTOCOL_VERSION,
            server: format!("delta-app {} (offline demo)", env!("CARGO_PKG_VERSION")),
            driver: driver.info().kind.name().to_owned(),
            robot: robot.clone(),
        };
        let state = State::from(supervisor.cycle(&mut driver, PERIOD_S));
        Ok(Self {
            supervisor,
            driver,
            hello,
            state,
            started: false,
            last_now: None,
            owed: 0.0,
            since_frame: 0.0,
            operator: None,
            traces: false,
            pending: Vec::new(),
            samples: Vec::new(),
            skipped: 0,
        })
    }

    /// The latest state (of the last cycle run).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// True once the first poll has handed over the hello.
    pub fn started(&self) -> bool {
        self.started
    }

    /// Cycles not run because a poll came later than [`MAX_CATCH_UP_S`] after the one before.
    pub fn skipped_cycles(&self) -> u64 {
        self.skipped
    }

    /// Takes `message` as the server would, and queues its reply for the next poll. Always true:
    /// the demo is always "connected".
    pub fn send(&mut self, message: ClientMessage) -> bool {
        let reply = self.answer(&message);
        self.pending.push(reply);
        true
    }

    /// Runs the loop up to app time `now`, s, and hands over what came out: on the first poll the
    /// hello, then the replies to commands, state frames and trace batches, oldest first.
    pub fn poll(&mut self, now: f64) -> Vec<ServerMessage> {
        if !self.started {
            self.started = true;
            // Before anything else, as the server sends its hello first.
            self.pending
                .insert(0, ServerMessage::Hello(self.hello.clone()));
            self.push_state();
        }
        let elapsed = match self.last_now {
            Some(last) if now.is_finite() && now > last => now - last,
            _ => 0.0,
        };
        if now.is_finite() {
            self.last_now = Some(now.max(self.last_now.unwrap_or(now)));
        }
        self.run_for(elapsed);
        if self.traces && !self.samples.is_empty() {
            let batch = TraceBatch {
                samples: std::mem::take(&mut self.samples),
                lost: 0,
            };
            self.pending.push(ServerMessage::Trace(batch));
        }
        std::mem::take(&mut self.pending)
    }

    /// Runs whole cycles for `elapsed` seconds of simulated time (at most [`MAX_CATCH_UP_S`]),
    /// carrying the remainder to the next call, and queues a state frame whenever one is due.
    pub fn run_for(&mut self, elapsed: f64) {
        let wanted = self.owed + elapsed.max(0.0);
        let capped = wanted.min(MAX_CATCH_UP_S);
        let cycles = (capped / PERIOD_S + 1e-9).floor();
        self.skipped += ((wanted - capped) / PERIOD_S).round() as u64;
        self.owed = capped - cycles * PERIOD_S;
        for _ in 0..cycles as u64 {
            self.cycle();
        }
    }

    /// One control cycle, as the server's loop runs it.
    fn cycle(&mut self) {
        let snapshot = self.supervisor.cycle(&mut self.driver, PERIOD_S);
        let mut state = State::from(snapshot);
        state.operator = self.operator.clone();
        if self.traces {
            self.samples.push(TraceSample::from(&state));
        }
        self.state = state;
        self.since_frame += PERIOD_S;
        if self.since_frame + 1e-9 >= 1.0 / STATE_HZ {
            self.since_frame = 0.0;
            self.push_state();
        }
    }

    fn push_state(&mut self) {
        self.pending.push(ServerMessage::State(self.state.clone()));
    }

    /// The server's reply to `message` (`server/src/http/ws.rs`): an ack with the target after
    /// it, or an error frame naming the command; a refused command changes nothing.
    fn answer(&mut self, message: &ClientMessage) -> ServerMessage {
        let kind = message.kind();
        let result = match message {
            ClientMessage::Claim(claim) => {
                self.operator = Some(operator_name(claim.name.as_deref()));
                Ok(self.ack(kind, false))
            }
            ClientMessage::Release => {
                self.operator = None;
                Ok(self.ack(kind, false))
            }
            ClientMessage::Traces(request) => {
                self.traces = request.enabled;
                self.samples.clear();
                Ok(self.ack(kind, false))
            }
            ClientMessage::Replay(_) => {
                Err("this is the offline demo, not a replay of a recording".to_owned())
            }
            robot => Command::try_from(robot)
                .and_then(|command| self.supervisor.apply(command, &mut self.driver))
                .map(|outcome| {
                    ServerMessage::Ack(Ack {
                        command: kind,
                        target: outcome.target.into(),
                        clamped: outcome.clamped,
                    })
                })
                .map_err(|e| e.to_string()),
        };
        result.unwrap_or_else(|message| {
            ServerMessage::Error(ErrorFrame {
                message,
                command: Some(kind),
            })
        })
    }

    fn ack(&self, command: CommandKind, clamped: bool) -> ServerMessage {
        ServerMessage::Ack(Ack {
            command,
            target: self.supervisor.target().into(),
            clamped,
        })
    }
}

/// True when a URL's query (`?a=b&demo`, with or without the `?`) names `demo`, with any value
/// but `0` or `false`.
pub fn query_asks_for_demo(search: &str) -> bool {
    search
        .trim_start_matches('?')
        .split('&')
        .filter_map(|pair| {
            let mut parts = pair.splitn(2, '=');
            (parts.next() == Some("demo")).then(|| parts.next().unwrap_or(""))
        })
        .any(|value| !matches!(value, "0" | "false"))
}

/// The operator's name as the server keeps it: trimmed and shortened; "demo" when blank (the
/// server names a nameless client after its address, which the demo has none of).
fn operator_name(name: Option<&str>) -> String {
    match name.map(str::trim).filter(|n| !n.is_empty()) {
        Some(name) => name.chars().take(MAX_NAME_CHARS).collect(),
        None => "demo".to_owned(),
    }
}
