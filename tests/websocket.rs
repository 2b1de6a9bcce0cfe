//! The WebSocket of the real server binary, with a real WebSocket client.

mod common;

use std::time::{Duration, Instant};

use common::ws::{Socket, next, next_of, send};
use common::{Server, distance, vec3};
use serde_json::json;
use tungstenite::Message;

fn connect(server: &Server) -> Socket {
    common::ws::connect(&server.ws_url())
}

#[test]
fn hello_then_state_frames_at_the_stream_rate() {
    let server = Server::start();
    let mut socket = connect(&server);
    let hello = next(&mut socket);
    assert_eq!(hello["type"], "hello", "{hello}");
    assert_eq!(hello["robot"]["name"], "vca-delta");
    assert_eq!(hello["driver"], "sim");

    let start = Instant::now();
    let mut last_seq = 0;
    let mut frames = 0;
    while start.elapsed() < Duration::from_secs(1) {
        let frame = next(&mut socket);
        assert_eq!(frame["type"], "state", "{frame}");
        let seq = frame["seq"].as_u64().expect("seq");
        assert!(seq > last_seq, "seq {seq} after {last_seq}");
        last_seq = seq;
        assert_eq!(frame["joints"].as_array().map(Vec::len), Some(3));
        frames += 1;
    }
    // 60 Hz by default; allow for scheduling on a loaded machine.
    assert!((40..=70).contains(&frames), "{frames} frames in 1 s");
}

#[test]
fn jog_over_the_websocket_moves_the_robot() {
    let server = Server::start();
    server.wait_settled(0.05e-3, Duration::from_secs(5));
    let mut socket = connect(&server);
    let before = next_of(&mut socket, "state");
    send(&mut socket, r#"{"type": "jog", "dy": -0.001}"#);
    let ack = next_of(&mut socket, "ack");
    assert_eq!(ack["command"], "jog");
    assert_eq!(ack["clamped"], false);
    let target = vec3(&ack["target"]);
    assert!(
        (target[1] - vec3(&before["target"])[1] + 0.001).abs() < 1e-12,
        "{ack}"
    );

    std::thread::sleep(Duration::from_secs(2));
    let state = server.state();
    let error = distance(&state["ee"], &state["target"]);
    assert!(
        error < 0.2e-3,
        "end-effector {:.3} mm from target",
        error * 1e3
    );
    assert_eq!(vec3(&state["target"]), target);
}

#[test]
fn garbage_gets_an_error_frame_and_the_stream_goes_on() {
    let server = Server::start();
    let mut socket = connect(&server);
    next_of(&mut socket, "hello");
    let target = next_of(&mut socket, "state")["target"].clone();
    let garbage = [
        "not json at all",
        "{\"type\": \"jog\", \"dx\": ",
        r#"{"type": "fly"}"#,
        r#"{"type": "jog", "dx": "far"}"#,
        r#"{"type": "jog", "dx": 1e999}"#,
        r#"{"type": "target", "x": 0, "y": 0, "z": 5}"#,
        r#"{"dx": 0.001}"#,
        "[]",
    ];
    for message in garbage {
        send(&mut socket, message);
        let error = next_of(&mut socket, "error");
        assert!(
            error["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{message}: {error}"
        );
    }
    socket
        .send(Message::binary(vec![1u8, 2, 3]))
        .expect("send binary");
    next_of(&mut socket, "error");

    // Still streaming, nothing changed.
    let state = next_of(&mut socket, "state");
    assert_eq!(state["target"], target);
    assert_eq!(server.state()["target"], target);
}

#[test]
fn estop_home_and_reset_over_the_websocket() {
    let server = Server::start();
    let mut socket = connect(&server);
    for (message, kind) in [("estop", "estop"), ("reset", "reset"), ("home", "home")] {
        send(&mut socket, &json!({"type": message}).to_string());
        let ack = next_of(&mut socket, "ack");
        assert_eq!(ack["command"], kind, "{ack}");
        if kind == "estop" {
            // The frame already on its way may predate the command by a cycle; one of the next few
            // shows the latch.
            let latched = (0..10).any(|_| next_of(&mut socket, "state")["estop"] == true);
            assert!(latched, "no state frame shows the e-stop");
        }
    }
    send(&mut socket, r#"{"type": "estop"}"#);
    next_of(&mut socket, "ack");
    send(&mut socket, r#"{"type": "jog", "dx": 0.001}"#);
    let error = next_of(&mut socket, "error");
    assert_eq!(error["command"], "jog");
    assert!(
        error["message"]
            .as_str()
            .is_some_and(|m| m.contains("e-stop")),
        "{error}"
    );
}

/// A client too slow for its stream is still heard: while the server's writes to a client that has
/// stopped reading wait on its full socket, each jog it sends moves the robot at once, until the
/// server gives the socket up as stalled. (One task used to read and write in turn: a jog lay
/// unread behind the waiting write and was lost with the socket. That is how the browser test's
/// key press went missing on slow machines.)
#[test]
fn a_client_that_does_not_read_is_still_heard() {
    const STEP: f64 = 1e-5;
    let server = Server::start();
    let x0 = vec3(&server.wait_settled(0.1e-3, Duration::from_secs(10))["target"])[0];
    // Every sample and the traces, never read: the socket's buffers fill within seconds, then the
    // server's writes wait, and after 3 s it closes the socket.
    let mut socket = common::ws::connect(&format!("{}?hz=1000&traces=true", server.ws_url()));
    let connected = || {
        let (status, body) = server.get("/api/metrics");
        assert_eq!(status, 200, "{body}");
        let metrics: serde_json::Value = serde_json::from_str(&body).expect("metrics");
        metrics["clients"]["connected"].as_u64().expect("connected") > 0
    };
    let start = Instant::now();
    let mut jogs = 0;
    while connected() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the server never gave the socket up"
        );
        send(&mut socket, &format!(r#"{{"type": "jog", "dx": {STEP}}}"#));
        jogs += 1;
        let sent = Instant::now();
        loop {
            let x = vec3(&server.state()["target"])[0];
            if (x - x0 - f64::from(jogs) * STEP).abs() < 1e-9 {
                break;
            }
            // The jog is read at once, or the connection is gone (the socket was given up just now).
            assert!(
                sent.elapsed() < Duration::from_secs(1) || !connected(),
                "jog {jogs} was not read within 1 s: target x {x} m, {x0} m at first"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        // Within the rate limit (200 commands a second).
        std::thread::sleep(Duration::from_millis(20));
    }
    eprintln!(
        "{jogs} jogs applied in {:.1} s before the server gave the socket up",
        start.elapsed().as_secs_f64()
    );
    drop(socket);
}
