//! The same end-to-end scenarios on every side of the cable: the server on its simulator
//! (`--driver sim`), on the board emulator (`delta-server emulate-board` on a real pty), and on
//! the HIL (`delta-hil`: the real firmware in simavr against the plant, on its own pty). One
//! function per scenario takes the [`BoardSide`]; one `#[test]` per scenario and side, so a side
//! runs alone with `cargo test -p delta-server --test e2e sides::hil::` (or `sides::sim::`,
//! `sides::emulator::`). The push comes through `/api/push` on the simulator and through the
//! board's stdin (`push FX FY FZ`) on a serial side. Times are judged in loop or simulated time;
//! the wall clock only bounds the waits (longer on the HIL, which runs slower than real time).
//!
//! Where the HIL cannot run (no simavr, no firmware) its cases say so and pass, unless
//! `DELTA_HIL_REQUIRED` is set, as `cargo xtask test` does: see [`crate::common::board::Hil`].

use std::io::Write;
use std::process::{Command, Stdio};

use serde_json::Value;

use crate::common::board::BoardSide;
use crate::common::side::{OnSide, Watchdog};
use crate::common::{distance, fault_message, loop_time, vec3, wait_for};

/// How near the end-effector must come to its target to have settled, m: the board's dead band
/// and integer counts leave a few tenths of a millimetre.
const SETTLED: f64 = 0.5e-3;

/// Every joint's commanded PWM is zero in this state.
fn unpowered(state: &Value) -> bool {
    state["joints"]
        .as_array()
        .is_some_and(|j| j.iter().all(|j| j["pwm"] == 0))
}

impl OnSide {
    /// The first state for which `condition` holds, within this side's patience.
    fn wait(&self, what: &str, condition: impl Fn(&Value) -> bool) -> Value {
        wait_for(self.patience(), what, || {
            let state = self.server.state();
            if condition(&state) {
                Ok(state)
            } else {
                Err(state)
            }
        })
    }

    /// Waits for the end-effector to settle on its target.
    fn settled(&self) -> Value {
        self.server.wait_settled(SETTLED, self.patience())
    }

    fn post_ok(&self, path: &str, body: &str) -> Value {
        let (status, reply) = self.server.post(path, body);
        assert_eq!(status, 200, "{path} {body}: {reply}");
        reply
    }

    /// Waits until the board itself drives zero PWM (its `pwm` reply); at once on the simulator.
    fn board_unpowered(&mut self, what: &str) {
        if self.board.is_none() {
            return;
        }
        let patience = self.patience();
        wait_for(patience, what, || match self.board_pwm() {
            Some(pwm) if pwm != [0; 3] => Err(pwm),
            _ => Ok(()),
        });
    }
}

/// The server on `side`, up to `ready` with no fault, the board's watchdog lenient; `None` where
/// the HIL is skipped.
fn ready(side: BoardSide) -> Option<OnSide> {
    ready_with(side, Watchdog::Lenient)
}

/// [`ready`] with the given board watchdog.
fn ready_with(side: BoardSide, watchdog: Watchdog) -> Option<OnSide> {
    let on = OnSide::start(side, watchdog)?;
    let state = on.wait("start-up to ready", |s| s["startup"] == "ready");
    assert!(state["fault"].is_null(), "{state}");
    let driver = &state["driver"];
    match side {
        BoardSide::Sim => assert_eq!(driver["kind"], "sim", "{state}"),
        BoardSide::Emulator | BoardSide::Hil => {
            assert_eq!(driver["kind"], "serial", "{state}");
            assert_eq!(driver["inner_loop"], "board", "{state}");
        }
    }
    Some(on)
}

/// Start-up to `ready` (on serial: handshake, ACS712 calibration, homing on the end stops), then
/// the robot rises from its stops to the home target, the board running its joint loop.
fn starts_up_to_ready_and_holds_home(side: BoardSide) {
    let Some(mut on) = ready(side) else { return };
    let held = on.settled();
    assert!(held["fault"].is_null(), "{held}");
    if let Some(board) = on.board.as_mut() {
        // The board's own report: JointPid (mode 2), no fault bits, coils holding the springs.
        let state = board.command("state");
        let f: Vec<&str> = state.split_whitespace().collect();
        assert_eq!(
            (f.len(), f[0], f[2], f[3]),
            (7, "state", "2", "0"),
            "{state}"
        );
        let (_, pwm, _) = board.pwm();
        assert!(
            pwm.iter().any(|&p| p != 0),
            "holding takes current: {pwm:?}"
        );
        let link = on.server.metrics()["link"].clone();
        assert!(link["frames_rx"].as_u64().unwrap_or(0) > 100, "{link}");
    }
}

/// A 3 mm jog along x: the end-effector moves by it and settles on the new target.
fn jogs_and_settles(side: BoardSide) {
    let Some(on) = ready(side) else { return };
    let before = on.settled();
    let reply = on.post_ok("/api/jog", r#"{"dx": 0.003}"#);
    assert_eq!(reply["clamped"], false, "{reply}");
    let target = vec3(&reply["target"]);
    let after = on.settled();
    assert_eq!(vec3(&after["target"]), target, "{after}");
    assert!(after["fault"].is_null(), "{after}");
    let moved = distance(&after["ee"], &before["ee"]);
    assert!(
        (moved - 3e-3).abs() < SETTLED,
        "moved {:.3} mm for a 3 mm jog: {after}",
        moved * 1e3
    );
}

/// One lap of a 3 mm circle in 3 s of loop time: the end-effector follows it round (its path
/// spans the circle in x and y) and stays near the moving target, then settles when it stops.
fn follows_a_circle(side: BoardSide) {
    const RADIUS: f64 = 0.003;
    const PERIOD: f64 = 3.0;
    let Some(on) = ready(side) else { return };
    on.settled();
    on.post_ok(
        "/api/trajectory",
        &format!(r#"{{"kind": "circle", "radius": {RADIUS}, "period": {PERIOD}}}"#),
    );
    let first = on.server.state();
    assert_eq!(first["trajectory"]["kind"], "circle", "{first}");
    let end = loop_time(&first) + PERIOD;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut worst: f64 = 0.0;
    let last = wait_for(on.patience(), "a lap of the circle in loop time", || {
        let s = on.server.state();
        let ee = vec3(&s["ee"]);
        for i in 0..2 {
            lo[i] = lo[i].min(ee[i]);
            hi[i] = hi[i].max(ee[i]);
        }
        worst = worst.max(distance(&s["ee"], &s["target"]));
        if loop_time(&s) >= end { Ok(s) } else { Err(s) }
    });
    assert_eq!(
        last["trajectory"]["kind"], "circle",
        "still circling: {last}"
    );
    assert!(last["fault"].is_null(), "{last}");
    let span = [hi[0] - lo[0], hi[1] - lo[1]];
    eprintln!(
        "{side:?}: circle of {} mm: path spans {:.2} × {:.2} mm, worst tracking error {:.2} mm",
        RADIUS * 1e3,
        span[0] * 1e3,
        span[1] * 1e3,
        worst * 1e3
    );
    assert!(
        span.iter().all(|&s| s > 1.5 * RADIUS),
        "the path spans {:.2} × {:.2} mm of a {} mm circle",
        span[0] * 1e3,
        span[1] * 1e3,
        2e3 * RADIUS
    );
    assert!(worst < 2e-3, "{:.2} mm behind the target", worst * 1e3);
    on.post_ok("/api/trajectory", r#"{"kind": "stop"}"#);
    assert_eq!(on.server.state()["trajectory"]["kind"], "none");
    on.settled();
}

/// A 5 N push down: a joint's current limit pauses its PID and the platform gives way, with no
/// fault; released, it returns to its target.
fn yields_to_a_push_and_recovers(side: BoardSide) {
    let Some(mut on) = ready(side) else { return };
    let held = on.settled();
    on.push([0.0, 0.0, -5.0]);
    let yielded = on.wait("a joint limiting under the push", |s| {
        s["joints"]
            .as_array()
            .is_some_and(|j| j.iter().any(|j| j["status"] == "limiting"))
    });
    assert!(yielded["fault"].is_null(), "{yielded}");
    let gave = on.wait("the platform to give way", |s| {
        distance(&s["ee"], &held["ee"]) > 0.2e-3
    });
    assert!(gave["fault"].is_null(), "{gave}");
    on.push([0.0; 3]);
    // Released: every joint's PID runs again and the platform is back at its target (the held
    // position itself is only known within SETTLED of the target).
    let back = on.wait("every joint tracking again, back at the target", |s| {
        s["joints"]
            .as_array()
            .is_some_and(|j| j.iter().all(|j| j["status"] == "tracking"))
            && distance(&s["ee"], &s["target"]) < SETTLED
    });
    assert!(back["fault"].is_null(), "{back}");
    assert_eq!(back["target"], held["target"], "{held} → {back}");
}

/// E-stop: zero PWM commanded, and driven by the board itself; a motion command is refused until
/// Reset, after which the robot goes home and holds it again.
fn estops_and_resets(side: BoardSide) {
    let Some(mut on) = ready(side) else { return };
    on.settled();
    on.post_ok("/api/estop", "");
    let latched = on.wait("zero PWM after the e-stop", |s| {
        s["estop"] == true && unpowered(s)
    });
    assert_eq!(latched["estop"], true);
    on.board_unpowered("the board's PWM at zero after the e-stop");
    let (status, reply) = on.server.post("/api/jog", r#"{"dz": 0.001}"#);
    assert_eq!(status, 409, "{reply}");
    on.post_ok("/api/reset", "");
    on.wait("re-armed", |s| s["estop"] == false);
    on.post_ok("/api/home", "");
    let home = on.settled();
    assert!(home["fault"].is_null(), "{home}");
    if let Some(pwm) = on.board_pwm() {
        assert!(pwm.iter().any(|&p| p != 0), "driving again: {pwm:?}");
    }
}

/// Issue 11's watchdog: the server frozen (SIGSTOP), the firmware zeroes its PWM within 60 ms of
/// simulated time, read from the harness's `pwm` replies; thawed (SIGCONT), the server reports
/// the fault and holds zero current until Reset.
fn the_firmwares_watchdog_stops_the_coils_when_the_server_freezes(side: BoardSide) {
    let Some(mut on) = ready_with(side, Watchdog::Board) else {
        return;
    };
    on.settled();
    // The freeze on cue from a shell already running (its `kill` a builtin), so that little
    // simulated time passes between the last moment the server is known to run and the freeze.
    let mut freezer = Command::new("sh")
        .args(["-c", &format!("read go && kill -STOP {}", on.server.pid())])
        .stdin(Stdio::piped())
        .spawn()
        .expect("sh");
    let board = on.board.as_mut().expect("a board process");
    // The last simulated time at which the server is known to run: the freeze comes after it.
    let (running_at, driving, _) = board.pwm();
    assert!(driving.iter().any(|&p| p != 0), "holding: {driving:?}");
    let cue = freezer.stdin.as_mut().expect("the freezer's stdin");
    writeln!(cue, "go").expect("cue the freeze");
    assert!(freezer.wait().expect("the freezer").success(), "kill -STOP");
    let board = on.board.as_mut().expect("a board process");
    let patience = 3 * crate::common::TIMEOUT;
    let zero_at = wait_for(patience, "the firmware's PWM at zero", || {
        let (t, pwm, since) = board.pwm();
        if pwm == [0; 3] {
            Ok(since)
        } else {
            Err((t, pwm))
        }
    });
    let (now, _, _) = board.pwm();
    on.server.signal("CONT");
    let delay = zero_at - running_at;
    eprintln!(
        "watchdog: PWM zero at most {:.1} ms of simulated time after the server froze",
        delay * 1e3
    );
    assert!(
        delay <= 0.060,
        "PWM zero {:.1} ms of simulated time after the freeze",
        delay * 1e3
    );
    assert!(now >= zero_at);

    let faulted = on.wait("the server to report the fault", |s| !s["fault"].is_null());
    eprintln!("watchdog: the server reports {}", faulted["fault"]);
    // The firmware's own watchdog, as the board's telemetry says (not the server's link timeout).
    assert_eq!(faulted["fault"]["kind"], "board_watchdog", "{faulted}");
    assert!(fault_message(&faulted).is_some(), "{faulted}");
    assert!(unpowered(&faulted), "zero current commanded: {faulted}");
    // Held at zero: half a second on by the loop's clock, still faulted and unpowered, the board
    // too.
    let later = on.server.wait_loop_time(loop_time(&faulted) + 0.5);
    assert!(!later["fault"].is_null() && unpowered(&later), "{later}");
    assert_eq!(on.board_pwm(), Some([0; 3]), "the board holds zero too");
    on.post_ok("/api/reset", "");
    on.wait("the fault cleared by Reset", |s| s["fault"].is_null());
    let back = on.settled();
    assert!(back["fault"].is_null(), "{back}");
}

/// One `#[test]` per scenario on `$side`.
macro_rules! every_scenario_on {
    ($side:ident) => {
        use crate::common::board::BoardSide;

        #[test]
        fn starts_up_to_ready_and_holds_home() {
            super::starts_up_to_ready_and_holds_home(BoardSide::$side);
        }

        #[test]
        fn jogs_and_settles() {
            super::jogs_and_settles(BoardSide::$side);
        }

        #[test]
        fn follows_a_circle() {
            super::follows_a_circle(BoardSide::$side);
        }

        #[test]
        fn yields_to_a_push_and_recovers() {
            super::yields_to_a_push_and_recovers(BoardSide::$side);
        }
    };
}

mod sim {
    every_scenario_on!(Sim);

    #[test]
    fn estops_and_resets() {
        super::estops_and_resets(BoardSide::Sim);
    }
}

mod emulator {
    every_scenario_on!(Emulator);

    #[test]
    fn estops_and_resets() {
        super::estops_and_resets(BoardSide::Emulator);
    }
}

mod hil {
    every_scenario_on!(Hil);

    /// The drop onto the stops after the e-stop, with the server's Reset re-arming the board
    /// mid-fall, once raised ENCODER in about one run of twenty: the firmware applied the
    /// re-arming `Config` with interrupts off for 870 cycles, longer than an encoder at the
    /// drop's speed takes between edges (see docs/FIRMWARE.md, "Encoders").
    #[test]
    fn estops_and_resets() {
        super::estops_and_resets(BoardSide::Hil);
    }

    #[test]
    fn the_firmwares_watchdog_stops_the_coils_when_the_server_freezes() {
        super::the_firmwares_watchdog_stops_the_coils_when_the_server_freezes(BoardSide::Hil);
    }
}
