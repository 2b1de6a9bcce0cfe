//! The WebSocket of the real server binary, with a real WebSocket client.

use std::time::{Duration, Instant};

use crate::common::ws::{Socket, next, next_of, send};
use crate::common::{Server, distance, vec3};
use serde_json::json;
use tungstenite::Message;

fn connect(server: &Server) -> Socket {
    crate::common::ws::connect(&server.ws_url())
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
