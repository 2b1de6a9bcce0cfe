//! `--driver serial:PATH` on a real pseudo-terminal: a board (`delta_core::host_link::test_board`,
//! on `delta_core::link`'s encoders) answers on its master side at 1 kHz
//! (`delta_pty::ClockedBoard`); the server opens the slave side by its path as it would `/dev/ttyACM0`. Then the
//! serial-only cases on the board emulator (`delta-server emulate-board`): unplug and replug,
//! corrupt frames, the telemetry rate, a wrong protocol version, `--inner-loop pc` refused. The
//! scenarios every driver shares (start-up, jog, circle, push, e-stop) are in `sides.rs`, on the
//! simulator, the emulator and the HIL alike.

use std::time::{Duration, Instant};

use delta_core::host_link::test_board::TestBoard;
use delta_core::link::LINK_VERSION;
use delta_pty::{ClockedBoard, Pty};

use crate::common::board::{BoardSide, Emulator};
use crate::common::side::lenient_ms;
use crate::common::{Server, TIMEOUT, run, wait_for};

/// A pty for the board, and its slave's path for the server.
fn pty() -> (Pty, String) {
    let pty = Pty::open().expect("openpty");
    let path = pty.slave_path().to_string_lossy().into_owned();
    (pty, path)
}

#[test]
fn a_board_on_a_pty_is_handshaken_calibrated_homed_and_its_link_measured() {
    let (pty, path) = pty();
    let _board = ClockedBoard::start(pty, TestBoard::new(LINK_VERSION)).expect("board");
    let port = format!("serial:{path}");
    // A lenient link timeout: this test shares a loaded machine, and what it checks is the
    // start-up and the figures, not the 50 ms detection (the session's tests check that in board
    // time).
    let server = Server::start_with(&["--driver", &port, "--link-timeout-ms", "1000"]);
    let state = server.wait_state("start-up to ready", |s| s["startup"] == "ready");
    assert_eq!(
        state["driver"],
        serde_json::json!({"kind": "serial", "port": path, "baud": 1000000, "inner_loop": "board"}),
        "{state}"
    );
    assert!(state["fault"].is_null(), "{state}");
    // A push is the simulator's: refused, naming the driver.
    let (status, body) = server.post("/api/push", r#"{"fx": 1.0}"#);
    assert_eq!(status, 409, "{body}");
    assert!(
        body.to_string().contains("serial driver cannot push"),
        "{body}"
    );
    // So are injected faults: the board's emulator acts out link faults on its stdin.
    let (status, body) = server.post("/api/faults", r#"{"kind": "coil_open", "joint": 0}"#);
    assert_eq!(status, 409, "{body}");
    assert!(
        body.to_string().contains("only the simulator can"),
        "{body}"
    );
    let link = wait_for(TIMEOUT, "link metrics with telemetry", || {
        let m = server.metrics();
        if m["link"]["telemetry_hz"].as_f64().unwrap_or(0.0) > 0.0 {
            Ok(m)
        } else {
            Err(m)
        }
    });
    let link = &link["link"];
    for key in [
        "frames_rx",
        "frames_tx",
        "bytes_rx",
        "bytes_tx",
        "crc_errors",
        "dropped",
        "telemetry_hz",
        "reconnects",
    ] {
        assert!(link[key].is_number(), "missing link.{key}: {link}");
    }
    assert!(link["rtt_us"]["p50"].is_number() && link["rtt_us"]["p99"].is_number());
    assert!(link["frames_rx"].as_u64().unwrap_or(0) > 100, "{link}");
    assert_eq!(link["crc_errors"], 0, "{link}");
}

#[test]
fn a_silent_port_is_a_start_up_error_naming_the_port() {
    let (_pty, path) = pty();
    let started = Instant::now();
    let out = run(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--driver",
        &format!("serial:{path}"),
        "--handshake-timeout-ms",
        "500",
    ]);
    let took = started.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a silent board, yet it served");
    assert!(stderr.contains(&path), "{stderr}");
    assert!(took >= Duration::from_millis(500), "{took:?}: {stderr}");
    assert!(
        !String::from_utf8_lossy(&out.stdout).contains("listening"),
        "it must not listen before the board answers"
    );
}

#[test]
fn a_board_of_another_version_is_a_start_up_error_naming_both() {
    let (pty, path) = pty();
    let other = LINK_VERSION + 1;
    let _board = ClockedBoard::start(pty, TestBoard::new(other)).expect("board");
    let out = run(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--driver",
        &format!("serial:{path}"),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "served a board of version {other}");
    assert!(
        stderr.contains(&format!("version {other}"))
            && stderr.contains(&format!("speaks {LINK_VERSION}"))
            && stderr.contains(&path),
        "{stderr}"
    );
}

#[test]
fn a_port_that_does_not_exist_is_named() {
    let out = run(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--driver",
        "serial:/dev/delta-no-such-port",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("cannot open the serial port /dev/delta-no-such-port"),
        "{stderr}"
    );
}

#[test]
fn the_driver_option_is_checked() {
    let out = run(&["serve", "--addr", "127.0.0.1:0", "--driver", "serial:"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("serial needs a port"), "{stderr}");
    let out = run(&["serve", "--addr", "127.0.0.1:0", "--driver", "usb"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("not a driver"), "{stderr}");
    // The board's watchdog within the range it accepts, on `serve` and `calibrate` alike.
    for (command, ms) in [("serve", "9"), ("serve", "1001"), ("calibrate", "5")] {
        let out = run(&[command, "--driver", "serial:/dev/null", "--watchdog-ms", ms]);
        assert!(!out.status.success(), "{command} --watchdog-ms {ms}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("--watchdog-ms") && stderr.contains("10..=1000"),
            "{stderr}"
        );
    }
}

/// The server on the board emulator's port (`delta-server emulate-board`, the real binary: the
/// board's model at 1 kHz against the physics), with a link timeout lenient enough for a loaded
/// machine where that is not what is tested.
fn on_the_emulator(extra: &[&str]) -> (Emulator, Server) {
    let emulator = Emulator::start(&[]);
    let port = format!("serial:{}", emulator.link.display());
    let mut args = vec!["--driver", port.as_str()];
    args.extend_from_slice(extra);
    let server = Server::start_with(&args);
    (emulator, server)
}

#[test]
fn on_the_emulator_an_unplug_is_a_fault_and_a_replug_reconnects_holding_zero_until_reset() {
    let (mut emulator, server) = on_the_emulator(&["--link-timeout-ms", "500"]);
    server.wait_state("start-up to ready", |s| s["startup"] == "ready");
    server.wait_settled(0.5e-3, Duration::from_secs(20));
    let before = server.state();
    let (unplugged_at, driving, _) = emulator.pwm();
    assert!(
        driving.iter().any(|&p| p != 0),
        "holding against the springs: {driving:?}"
    );
    emulator.ok("unplug");
    let faulted = server.wait_state("a link fault after unplug", |s| !s["fault"].is_null());
    let kind = faulted["fault"]["kind"]
        .as_str()
        .unwrap_or_default()
        .to_owned();
    assert!(kind == "link_lost" || kind == "link_timeout", "{faulted}");
    // Detected in loop time: the cycles between the last good state and the fault.
    let cycles = crate::common::seq(&faulted) - crate::common::seq(&before);
    assert!(cycles > 0, "{faulted}");
    assert!(
        faulted["joints"]
            .as_array()
            .is_some_and(|j| j.iter().all(|j| j["pwm"] == 0)),
        "zero current commanded: {faulted}"
    );
    // The board stops its coils by itself (its watchdog) within 100 ms of simulated time.
    let stopped_at = wait_for(TIMEOUT, "the board's PWM at zero", || {
        let (_, pwm, since) = emulator.pwm();
        if pwm == [0; 3] { Ok(since) } else { Err(pwm) }
    });
    assert!(
        stopped_at - unplugged_at < 0.1,
        "zero current {:.3} s after the unplug",
        stopped_at - unplugged_at
    );
    emulator.ok("replug");
    let metrics = wait_for(TIMEOUT, "a reconnection", || {
        let m = server.metrics();
        if m["link"]["reconnects"].as_u64().unwrap_or(0) >= 1 {
            Ok(m)
        } else {
            Err(m)
        }
    });
    assert!(metrics["link"]["reconnects"].as_u64() >= Some(1));
    let back = server.wait_state("start-up again to ready", |s| s["startup"] == "ready");
    assert!(
        !back["fault"].is_null(),
        "the fault holds until Reset: {back}"
    );
    let (status, _) = server.post("/api/reset", "");
    assert_eq!(status, 200);
    server.wait_state("the fault cleared", |s| s["fault"].is_null());
    server.wait_settled(0.5e-3, Duration::from_secs(20));
}

#[test]
fn on_the_emulator_the_boards_watchdog_is_the_one_watchdog_ms_sends() {
    let (mut emulator, server) =
        on_the_emulator(&["--link-timeout-ms", "500", "--watchdog-ms", "300"]);
    server.wait_state("start-up to ready", |s| s["startup"] == "ready");
    server.wait_settled(0.5e-3, Duration::from_secs(20));
    let (unplugged_at, driving, _) = emulator.pwm();
    assert!(
        driving.iter().any(|&p| p != 0),
        "holding against the springs: {driving:?}"
    );
    emulator.ok("unplug");
    // In the board's time: it heard the server until about `unplugged_at` (a frame every few
    // ms), and stops its coils 300 ms after the last, not the default 50 ms.
    let stopped_at = wait_for(TIMEOUT, "the board's PWM at zero", || {
        let (_, pwm, since) = emulator.pwm();
        if pwm == [0; 3] { Ok(since) } else { Err(pwm) }
    });
    let after = stopped_at - unplugged_at;
    assert!(
        (0.25..0.5).contains(&after),
        "zero current {after:.3} s after the unplug"
    );
}

#[test]
fn on_the_emulator_corrupt_frames_are_counted_and_survived() {
    // The sides' lenient watchdog and link timeout: this test is about corrupt frames, and the board's
    // 50 ms can trip on a loaded machine that stalls the emulator's process (the watchdog's own
    // tests keep theirs). A fault and a reconnect were seen here once beside a cold build, of a
    // kind the assertion did not print then; it names the fault now.
    let lenient = lenient_ms(BoardSide::Emulator);
    let (mut emulator, server) =
        on_the_emulator(&["--link-timeout-ms", lenient, "--watchdog-ms", lenient]);
    server.wait_state("start-up to ready", |s| s["startup"] == "ready");
    server.wait_settled(0.5e-3, Duration::from_secs(20));
    emulator.ok("corrupt 0.05");
    let counted = wait_for(TIMEOUT, "CRC errors counted", || {
        let m = server.metrics();
        if m["link"]["crc_errors"].as_u64().unwrap_or(0) >= 20 {
            Ok(m)
        } else {
            Err(m)
        }
    });
    let fault = &server.state()["fault"];
    assert!(fault.is_null(), "fault {fault}; metrics {counted}");
    // Still tracking: a new target is reached through the noise.
    let ee = crate::common::vec3(&server.state()["ee"]);
    let body = format!(
        r#"{{"x": {}, "y": {}, "z": {}}}"#,
        ee[0],
        ee[1] + 0.003,
        ee[2]
    );
    let (status, reply) = server.post("/api/target", &body);
    assert_eq!(status, 200, "{reply}");
    let settled = server.wait_settled(0.5e-3, Duration::from_secs(20));
    assert!(settled["fault"].is_null(), "{settled}");
    emulator.ok("corrupt 0");
}

#[test]
fn on_the_emulator_at_1_mbaud_the_telemetry_rate_is_the_one_serial_md_computes() {
    use delta_core::link::rates::{InnerLoop, budget};
    let (_emulator, server) = on_the_emulator(&["--link-timeout-ms", "500"]);
    server.wait_state("start-up to ready", |s| s["startup"] == "ready");
    let computed = budget(InnerLoop::Board, 1_000_000, 1000).telemetry_hz;
    // Measured on the board's clock (its µs stamps), over its last second: a loaded machine
    // delays the frames, not the count per second of board time.
    let metrics = wait_for(TIMEOUT, "a full second of telemetry", || {
        let m = server.metrics();
        let hz = m["link"]["telemetry_hz"].as_f64().unwrap_or(0.0);
        if (hz - computed).abs() <= 0.1 * computed {
            Ok(m)
        } else {
            Err(m)
        }
    });
    let link = &metrics["link"];
    assert_eq!(
        link["telemetry_expected_hz"].as_f64(),
        Some(computed),
        "{link}"
    );
}

#[test]
fn a_board_emulated_in_another_protocol_version_is_a_start_up_error_naming_both() {
    let emulator = Emulator::start(&["--protocol-version", "2"]);
    let out = run(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--driver",
        &format!("serial:{}", emulator.link.display()),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "served a version-2 board");
    assert!(
        stderr.contains("version 2") && stderr.contains(&format!("speaks {LINK_VERSION}")),
        "{stderr}"
    );
}

#[test]
fn inner_loop_pc_is_refused_giving_the_round_trip_where_the_link_cannot_keep_the_loop_rate() {
    // The emulated board answers a Ping at its next 1 kHz tick, and each frame takes its bytes'
    // time at 1 Mbaud: the round trip's p99 exceeds a 1 kHz loop's 1 ms period by construction.
    let emulator = Emulator::start(&[]);
    let out = run(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--driver",
        &format!("serial:{}", emulator.link.display()),
        "--inner-loop",
        "pc",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "served --inner-loop pc: {stderr}");
    assert!(
        stderr.contains("--inner-loop pc")
            && stderr.contains("p50")
            && stderr.contains("p99")
            && stderr.contains("1000 µs"),
        "{stderr}"
    );
}
