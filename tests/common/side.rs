//! A server on one [`BoardSide`]: the simulator, or the serial driver on a board process (the
//! emulator or the HIL harness), started together and stopped together, with what differs
//! between the sides (how a push is applied, how long a wait may take) in one place.

use std::time::Duration;

use super::board::{BoardSide, Emulator, Hil};
use super::{Server, TIMEOUT, machine};

/// The lenient timeout, ms, of both ends of the link on a serial side: the server's
/// `--link-timeout-ms`, and the board's `--watchdog-ms` for the scenarios that do not test the
/// watchdog. On a loaded machine the 50 ms detections are not what a scenario tests: the HIL runs
/// slower than the wall clock, so its telemetry comes further apart in the server's time, and a
/// CI run saw the server's loop stall 794 ms in the middle of a HIL circle (simavr taking a core
/// of two, another test beside it), where the board's 50 ms watchdog, doing its job, ended the
/// lap. [`Watchdog::Board`] keeps the board's own default for the test of the watchdog itself.
pub const fn lenient_ms(side: BoardSide) -> &'static str {
    match side {
        BoardSide::Hil => "1000",
        _ => "500",
    }
}

/// Which watchdog the server sends the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Watchdog {
    /// [`lenient_ms`]: a scenario about something else.
    Lenient,
    /// The server's default (50 ms): the scenario tests the watchdog.
    Board,
}

/// A server on one side, with its board process where there is one; both stopped when dropped.
pub struct OnSide {
    pub side: BoardSide,
    pub server: Server,
    /// The emulator or the HIL harness (none on the simulator).
    pub board: Option<Emulator>,
    /// Held for as long as both run (a HIL side is heavy: simavr takes a core).
    _machine: machine::Machine,
}

impl OnSide {
    /// The server on `side`, started; `None` where the HIL cannot run here and may be skipped
    /// ([`Hil::find`]).
    pub fn start(side: BoardSide, watchdog: Watchdog) -> Option<Self> {
        let (machine, board) = match side {
            BoardSide::Sim => (machine::share(), None),
            BoardSide::Emulator => (machine::share(), Some(Emulator::start(&[]))),
            BoardSide::Hil => {
                let hil = Hil::find()?;
                let machine = machine::heavy();
                (machine, Some(Emulator::start_hil(&hil)))
            }
        };
        let server = match &board {
            None => Server::start(),
            Some(board) => {
                let port = format!("serial:{}", board.link.display());
                let mut args = vec!["--driver", &port, "--link-timeout-ms", lenient_ms(side)];
                if watchdog == Watchdog::Lenient {
                    args.extend(["--watchdog-ms", lenient_ms(side)]);
                }
                Server::start_with(&args)
            }
        };
        Some(Self {
            side,
            server,
            board,
            _machine: machine,
        })
    }

    /// How long a wall-clock wait for the robot may take here: the HIL runs slower than real
    /// time on a loaded machine (0.4-1.3x), and a deadline only turns a hang into a failure.
    pub fn patience(&self) -> Duration {
        match self.side {
            BoardSide::Hil => 3 * TIMEOUT,
            _ => TIMEOUT,
        }
    }

    /// A hand on the platform, N: `/api/push` on the simulator, `push FX FY FZ` on the board's
    /// stdin on a serial side (the server of a real board cannot push).
    pub fn push(&mut self, force: [f64; 3]) {
        let [fx, fy, fz] = force;
        match self.board.as_mut() {
            None => {
                let body = format!(r#"{{"fx": {fx}, "fy": {fy}, "fz": {fz}}}"#);
                let (status, reply) = self.server.post("/api/push", &body);
                assert_eq!(status, 200, "{reply}");
            }
            Some(board) => board.ok(&format!("push {fx} {fy} {fz}")),
        }
    }

    /// The PWM the board drives, by its own account (`pwm`); `None` on the simulator.
    pub fn board_pwm(&mut self) -> Option<[i16; 3]> {
        self.board.as_mut().map(|b| b.pwm().1)
    }
}
